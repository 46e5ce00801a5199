"""The tables docs/reproduce.md and docs/model.md copy from a command are what the command prints
today (issue 14, sec. 3). Only the cheap, deterministic ones are recomputed here (a few seconds):
benchmarks.fidelity's ch. 3 loop table and ch. 6 zero table, and benchmarks.sampled_model's poles
and zeros; for benchmarks.reproduce, whose full run takes minutes, a quick run of one case must give
the committed table's columns and sections."""

from __future__ import annotations

import os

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


def test_a_quick_reproduce_run_has_the_committed_columns_and_sections(tmp_path):
    reproduce.main(["--out", str(tmp_path), "--quick", "--cases", "4.III/ours", "--no-figures"])
    written = (tmp_path / "reproduce.md").read_text()
    committed = _read("docs/reproduce.md")
    header = next(line for line in written.splitlines() if line.startswith("| case |"))
    assert header in committed.splitlines()
    for heading in (line for line in written.splitlines() if line.startswith("## ")):
        assert heading in committed.splitlines(), heading
    # the committed table has one row per case the command lists, in its order
    rows = []
    for line in committed.split(header, 1)[1].splitlines()[2:]:
        if not line.startswith("| "):
            break
        rows.append(line.split("|")[1].strip())
    assert rows == [case.case_id for case in reproduce.CASES]
