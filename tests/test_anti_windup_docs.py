"""docs/controllers.md's anti-windup table is what `python -m benchmarks.studies.tuned_checks anti-windup --write-docs` writes
(issue 14, sec. 3): one full run's stamp and structure; the table's cells from stand-in results; a bad flag is refused."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from agents import splits
from benchmarks.studies import tuned_checks

STAMP = (r"`python -m benchmarks\.studies\.tuned_checks anti-windup --write-docs`, commit [0-9a-f]{7,}, \d{4}-\d\d-\d\d \d\d:\d\d UTC, "
         r"\d+ s wall, load average [\d.]+ at the start and [\d.]+ at the end \(\d+ cores\):")


def _section() -> str:
    page = (Path(__file__).resolve().parents[1] / tuned_checks.DOCS_PATH).read_text(encoding="utf-8")
    assert page.count(tuned_checks.AW_BEGIN) == 1 and page.count(tuned_checks.AW_END) == 1
    return page.split(tuned_checks.AW_BEGIN, 1)[1].split(tuned_checks.AW_END, 1)[0].strip("\n")


def section_problems(section: str) -> list[str]:
    """How the section differs in structure from a full run's (its stamp, header, row labels and cells; empty: no way)."""
    stamp, _, table = section.partition("\n\n")
    problems = [] if re.fullmatch(STAMP, stamp) else [f"stamp {stamp!r}"]
    lines = table.splitlines()
    if tuple(lines[:2]) != tuned_checks.AW_HEADER:
        problems.append(f"header {lines[:2]}")
    labels = [label.format(n=tuned_checks.AW_EPISODES) for label in tuned_checks.AW_ROWS]
    if [line.split(" | ")[0].lstrip("| ") for line in lines[2:]] != labels:
        problems.append(f"rows {lines[2:]}")
    step = r"overshoot [\d.]+ %, (leaves the envelope|completes)"
    start = rf"\d+/{tuned_checks.AW_EPISODES} fail, \d+/{tuned_checks.AW_EPISODES} reach the set point, mean return -?[\d.]+"
    for line, cell in zip(lines[2:], (step, start, start)):
        if not re.fullmatch(rf"\| [^|]+ \| {cell} \| {cell} \|", line):
            problems.append(f"cells of {line!r}")
    return problems


def test_the_docs_table_is_one_full_run_of_the_command():
    assert section_problems(_section()) == []


def test_the_section_check_finds_each_kind_of_change():
    section = _section()
    for changed in (section.replace("--write-docs`", "`", 1), section.replace("| case |", "| design |", 1),
                    section.replace("20 episodes", "2 episodes", 1), section.replace(" fail,", " failed,", 1),
                    section.rsplit("\n", 1)[0]):
        assert changed != section and section_problems(changed)


def test_the_table_cells_come_from_the_runs():
    step = [{"overshoot_pct": 83.7, "failed": 1.0}, {"overshoot_pct": 6.54, "failed": 0.0}]
    scores = {f"servo {d}": splits.Score(-100.0 * (i + 1), 0.25 * i, 1.0 - 0.25 * i, 4) for i, d in enumerate(tuned_checks.AW_DESIGNS)}
    lines = tuned_checks.anti_windup_table(step, scores).splitlines()
    assert tuple(lines[:2]) == tuned_checks.AW_HEADER
    assert lines[2] == ("| k = 2, 2 m step, fin limited to 20 deg (seed 1) | overshoot 83.7 %, leaves the envelope | "
                        "overshoot 6.54 %, completes |")
    assert lines[3] == ("| k = 2, +-0.5 m start depth (the held-out condition), 4 episodes | 4/4 fail, 0/4 reach the set "
                        "point, mean return -100 | 3/4 fail, 1/4 reach the set point, mean return -200 |")
    assert lines[4] == ("| k = 0, the same 4 episodes | 2/4 fail, 2/4 reach the set point, mean return -300 | 1/4 fail, "
                        "3/4 reach the set point, mean return -400 |")


def test_write_docs_is_for_the_anti_windup_check_only(capsys):
    with pytest.raises(SystemExit) as stop:
        tuned_checks.main(["preview", "--write-docs"])
    assert stop.value.code == 2 and "anti-windup table only" in capsys.readouterr().err


def test_write_docs_replaces_only_its_section(tmp_path, monkeypatch):
    docs = tmp_path / "controllers.md"
    docs.write_text(f"before\n\n{tuned_checks.AW_BEGIN}\nold\n{tuned_checks.AW_END}\n\nafter\n")
    step = [{"overshoot_pct": 50.0, "failed": 1.0}, {"overshoot_pct": 5.0, "failed": 0.0}]
    scores = {f"servo {d}": splits.Score(-1.0, 1.0, 0.0, tuned_checks.AW_EPISODES) for d in tuned_checks.AW_DESIGNS}
    monkeypatch.setattr(tuned_checks, "DOCS_PATH", str(docs))
    monkeypatch.setattr(tuned_checks, "limited_step", lambda: step)
    monkeypatch.setattr(tuned_checks, "anti_windup", lambda: scores)
    assert tuned_checks.main(["anti-windup", "--write-docs"]) == 0
    text = docs.read_text()
    section = text.split(tuned_checks.AW_BEGIN + "\n", 1)[1].split("\n" + tuned_checks.AW_END, 1)[0]
    assert text.startswith(f"before\n\n{tuned_checks.AW_BEGIN}\n") and text.endswith(f"{tuned_checks.AW_END}\n\nafter\n")
    assert section.split("\n\n", 1)[1] == tuned_checks.anti_windup_table(step, scores)
    assert section_problems(section.replace(" (+ uncommitted changes)", "")) == []
