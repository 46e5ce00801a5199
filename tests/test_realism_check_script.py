"""benchmarks.studies.realism_check: a tiny run writes its rows and a table per plane; bad arguments stop it first."""

from __future__ import annotations

import json

import pytest

from benchmarks.studies import realism_check


def test_tiny_run_writes_rows_and_tables(tmp_path, capsys):
    out = tmp_path / "check.json"
    assert realism_check.main(["--episodes", "1", "--policies", "servo k=0", "--workers", "1", "--out", str(out)]) == 0
    payload = json.loads(out.read_text())
    assert {(r["plane"], r["realism"]) for r in payload["rows"]} == {(p, r) for p in ("dive", "yaw") for r in ("thesis", "realistic")}
    thesis = [r for r in payload["rows"] if r["realism"] == "thesis"]
    assert all(r["failed"] == 0.0 and r["rms_error_steady"] > 0 for r in thesis)  # servo k=0 holds the thesis env
    printed = capsys.readouterr().out
    assert "| dive policy |" in printed and "| yaw policy |" in printed and "| servo k=0 |" in printed


@pytest.mark.parametrize("argv", [["--policies", "nosuch"], ["--episodes", "0"], ["--workers", "-1"]])
def test_bad_arguments_exit_before_any_work(argv, tmp_path):
    with pytest.raises(SystemExit) as stop:
        realism_check.main([*argv, "--out", str(tmp_path / "x.json")])
    assert stop.value.code == 2 and not (tmp_path / "x.json").exists()


# --write-docs: docs/model.md's two realism_check sections are whole runs of the command (issue 14, sec. 3)
STAMP = (r"`python -m benchmarks\.studies\.realism_check [^`]*--write-docs[^`]*`, commit [0-9a-f]{7,}( \(\+ uncommitted changes\))?, \d{4}-\d\d-\d\d \d\d:\d\d UTC: "
         r"\d+ episodes in \d+ s wall, load average [\d.]+ at the start and [\d.]+ at the end \(\d+ cores\)\.")


def _section(text: str, ablation: bool) -> str:
    begin, end = realism_check.MARKERS[ablation]
    assert text.count(begin) == 1 and text.count(end) == 1
    return text.split(begin, 1)[1].split(end, 1)[0].strip("\n")


def section_problems(section: str, ablation: bool) -> list[str]:
    """How a section differs in structure from what a full `--write-docs` run writes (empty: it does not)."""
    import re

    stamp, _, body = section.partition("\n\n")
    problems = [] if re.fullmatch(STAMP, stamp) else [f"stamp {stamp!r}"]
    if ("--ablation" in stamp) != ablation:
        problems.append("the stamp's command is the other mode's")
    tables = body.split("\n\n")
    table = realism_check._ablation_table if ablation else realism_check._table
    for plane, text in zip(("dive", "yaw"), tables):
        lines = text.splitlines()
        if lines[:2] != table([], plane).splitlines():
            problems.append(f"{plane}: header {lines[:2]}")
        expected = [label for label, (_, _, planes) in realism_check.POLICIES.items() if plane in planes]
        if [line.split(" | ")[0].lstrip("| ") for line in lines[2:]] != expected:
            problems.append(f"{plane}: rows {lines[2:]}")
        width = lines[0].count("|")
        problems += [f"{plane}: cells of {line!r}" for line in lines[2:] if line.count("|") != width]
    if len(tables) != 2:
        problems.append(f"{len(tables)} tables")
    return problems


@pytest.mark.parametrize("ablation", [False, True], ids=["preset", "ablation"])
def test_the_docs_sections_are_full_runs_of_the_command(ablation):
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / realism_check.DOCS_PATH).read_text(encoding="utf-8")
    section = _section(page, ablation)
    assert section_problems(section, ablation) == [] and "uncommitted" not in section.split("\n", 1)[0]


def test_the_section_check_finds_each_kind_of_change():
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / realism_check.DOCS_PATH).read_text(encoding="utf-8")
    section = _section(page, False)
    for changed in (section.replace("| mpc |", "| mpc2 |", 1), section.replace(" | failed |", " | lost |", 1),
                    section.replace("--write-docs", "", 1), section.replace("| servo k=0 | ", "| servo k=0 | 1 | ", 1),
                    section.rsplit("\n\n", 1)[0]):
        assert changed != section and section_problems(changed, False)
    assert section_problems(section, True)  # the preset's section is not the ablation's


def _fake_job(job):
    """realism_check.run_job's rows without running an episode: policy i fails on env setting j iff (i + j) is odd."""
    label, plane, realism, episodes, _ = job
    i = list(realism_check.POLICIES).index(label)
    settings = list(realism_check.ablation_parts(plane)) + list(realism_check.REALISMS)
    failed = float((i + settings.index(realism)) % 2)
    return {"rows": [{"policy": label, "plane": plane, "realism": realism, "seed": realism_check.SEED_BASE + e,
                      "failed": failed, "reached_5pct": 1.0 - failed,
                      "rms_error_steady": float("nan") if failed else 0.01 * (i + 1)} for e in range(episodes)]}


@pytest.mark.parametrize("ablation", [False, True], ids=["preset", "ablation"])
def test_write_docs_replaces_only_its_section(ablation, tmp_path, monkeypatch):
    docs = tmp_path / "model.md"
    other_begin, other_end = realism_check.MARKERS[not ablation]
    begin, end = realism_check.MARKERS[ablation]
    docs.write_text(f"# page\n\nbefore\n\n{begin}\nold table\n{end}\n\nbetween\n\n{other_begin}\nkept\n{other_end}\n\nafter\n")
    monkeypatch.setattr(realism_check, "DOCS_PATH", str(docs))
    monkeypatch.setattr(realism_check, "run_job", _fake_job)
    argv = ["--episodes", "2", "--workers", "1", "--out", str(tmp_path / "c.json"), "--write-docs"] + ["--ablation"] * ablation
    assert realism_check.main(argv) == 0
    text = docs.read_text()
    section = _section(text, ablation)
    assert section_problems(section, ablation) == []
    report = json.loads((tmp_path / "c.json").read_text())["report"]
    assert section.split("\n\n", 1)[1] == report
    assert text.split(begin)[0] == "# page\n\nbefore\n\n" and f"{end}\n\nbetween\n\n{other_begin}\nkept\n{other_end}\n\nafter\n" in text
    if ablation:
        assert "| servo k=0 | 0/2 | 2/2 |" in report  # (0 + 0) even, (0 + 1) odd
    else:
        assert "| servo k=0 | - | 100 % | 0 % | 0.01 (median of 2) | 0 % | 100 % |" in report  # thesis odd, realistic even


def test_write_docs_refuses_a_policy_subset(tmp_path, monkeypatch):
    docs = tmp_path / "model.md"
    docs.write_text("unchanged\n")
    monkeypatch.setattr(realism_check, "DOCS_PATH", str(docs))
    with pytest.raises(SystemExit) as stop:
        realism_check.main(["--policies", "servo k=0", "--write-docs", "--out", str(tmp_path / "x.json")])
    assert stop.value.code == 2 and docs.read_text() == "unchanged\n" and not (tmp_path / "x.json").exists()
