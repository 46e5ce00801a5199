"""The tables docs/reproduce.md and docs/model.md copy from a command are what the command prints
today (issue 14, sec. 3). Only the cheap, deterministic ones are recomputed here (a few seconds):
benchmarks.fidelity's ch. 3 loop table and ch. 6 zero table, and benchmarks.sampled_model's poles
and zeros; for benchmarks.reproduce, whose full run takes minutes, a quick run of one case must give
the committed table's columns and sections."""

from __future__ import annotations

import os
import re

import pytest

from bauv_gym.params import FINS_SEC_6_4, DiveHull, DivePlant
from benchmarks import fidelity, reproduce, sampled_model

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _read(name: str) -> str:
    with open(os.path.join(ROOT, name), encoding="utf-8") as handle:
        return handle.read()


def _table_rows(text: str, heading: str) -> list[str]:
    """The table lines of the section that starts with the line `heading`."""
    lines = text.split(heading, 1)[1].splitlines()[1:]
    rows, started = [], False
    for line in lines:
        if line.startswith("|"):
            rows.append(line)
            started = True
        elif started or line.startswith("#"):
            break
    return rows


@pytest.mark.parametrize("section", ["chatter", "zeros"])
def test_the_fidelity_tables_are_what_the_command_prints(section):
    printed = fidelity.SECTIONS[section]()
    heading = printed.splitlines()[0]
    assert heading.startswith("### ")
    committed = _table_rows(_read("docs/reproduce.md"), heading)
    assert committed and committed == _table_rows(printed, heading)


def test_the_sampled_model_table_is_what_the_command_prints():
    plant = DivePlant(hull=DiveHull(), fins=FINS_SEC_6_4, d_cg=0.02, fin_frequency=8.0)
    poles, zeros = sampled_model.poles_and_zeros(plant)
    page = _read("docs/model.md")
    assert f"| poles | {sampled_model._fmt(poles)} | {sampled_model._fmt(sampled_model.THESIS_POLES)} |" in page
    assert f"| zeros | {sampled_model._fmt(zeros)} | {sampled_model._fmt(sampled_model.THESIS_ZEROS)} |" in page


def _cells(row: str) -> list[str]:
    return [cell.strip() for cell in row.strip().strip("|").split("|")]


@pytest.fixture
def numpy_kernels(monkeypatch):
    """The numpy step functions (as tests/test_oracle_vector.py): a 3 s run needs no numba compile."""
    from bauv_gym import envs

    use_kernels = envs.BAUVEnv._use_kernels
    monkeypatch.setattr(envs.BAUVEnv, "_use_kernels", lambda self, jit=None: use_kernels(self, False if jit is None else jit))


def test_a_quick_reproduce_run_has_the_committed_columns_and_sections(tmp_path, numpy_kernels):
    """docs/reproduce.md's section is `benchmarks.reproduce --write-docs` output: the full command's stamp, the
    columns and headings a quick run prints, one row per case of the full list, the same extras per case."""
    reproduce.main(["--out", str(tmp_path), "--quick", "--cases", "3.I,4.III/ours", "--no-figures"])
    written = (tmp_path / "reproduce.md").read_text().split("\n", 1)[1]  # below the title, as --write-docs writes it
    page = _read("docs/reproduce.md")
    assert page.count(reproduce.DOCS_BEGIN) == 1 and page.count(reproduce.DOCS_END) == 1
    committed = page.split(reproduce.DOCS_BEGIN, 1)[1].split(reproduce.DOCS_END, 1)[0]
    stamp = committed.strip().splitlines()[0]
    assert re.fullmatch(r"`python -m benchmarks\.reproduce [^`]*--write-docs[^`]*`, commit [0-9a-f]{7,}, "
                        r"\d{4}-\d\d-\d\d \d\d:\d\d UTC: %d runs and the design checks in \d+ s wall, load average "
                        r"[\d.]+ at the start and [\d.]+ at the end \(\d+ cores\)\." % len(reproduce.CASES), stamp), stamp
    assert "--quick" not in stamp and "--cases" not in stamp
    lines, committed_lines = written.splitlines(), committed.splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("| case |"))
    header, rule = lines[at], lines[at + 1]
    assert header in committed_lines and committed_lines[committed_lines.index(header) + 1] == rule
    rows = []
    for line in committed.split(header, 1)[1].splitlines()[2:]:
        if not line.startswith("| "):
            break
        assert len(_cells(line)) == len(_cells(header)), line  # no cell missing
        rows.append(_cells(line)[0])
    assert rows == [case.case_id for case in reproduce.CASES]  # one row per case the command lists, in its order
    headings = [line for line in committed_lines if line.startswith("## ")]
    assert [h for h in headings if not h.startswith("## Design checks")] == [l for l in lines if l.startswith("## ")]
    checks = committed.split("## Design checks", 1)[1].split("\n## ", 1)[0]
    assert len([line for line in checks.splitlines() if line.startswith("* Trap ")]) == 3 + 2 * 4  # trap 3, 1, 1 in sim, 2 x 8

    def extras(text: str) -> dict[str, list[str]]:
        block = text.split("## Per-run extras", 1)[1]
        return {line[2:].split(": ", 1)[0]: [kv.split(" = ")[0] for kv in line.split(": ", 1)[1].split(", ")]
                for line in block.splitlines() if line.startswith("* ")}

    quick = extras(written)
    assert quick and all(extras(committed).get(case) == names for case, names in quick.items()), quick
