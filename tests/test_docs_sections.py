"""docs/controllers.md's margins section is what `python -m benchmarks.studies.margins --write-docs` writes (issue 14,
sec. 3): one full run's stamp, the command's columns, one row per policy the command lists for each plane, in
its order, and cells of the forms its table prints. The full run takes about 20 minutes, so nothing is
recomputed here; a policy added to (or dropped from) benchmarks.studies.margins fails until the section is rewritten.
"""

from __future__ import annotations

import os
import re

import pytest

from agents import splits
from benchmarks.studies import margins

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LEVEL = {"dive": r"(none|> ?)?[\d.e-]+ m|none", "yaw": r"(none|> ?)?[\d.e-]+ deg|none"}


def _section() -> str:
    with open(os.path.join(ROOT, margins.DOCS_PATH), encoding="utf-8") as handle:
        page = handle.read()
    assert page.count(margins.BEGIN) == 1 and page.count(margins.END) == 1
    return page.split(margins.BEGIN, 1)[1].split(margins.END, 1)[0]


def margins_problems(section: str) -> list[str]:
    """How the section differs from what a full `benchmarks.studies.margins --write-docs` run writes (empty: no way)."""
    lines = section.strip().splitlines()
    problems = []
    if not re.fullmatch(r"`python -m benchmarks\.studies\.margins [^`]*--write-docs[^`]*` \(\d{4}-\d\d-\d\d \d\d:\d\d UTC, git "
                        r"[0-9a-f]{7,}, \d+ s, \d+ episodes a level\):", lines[0]) or "--policies" in lines[0] \
            or "--planes" in lines[0]:
        problems.append(f"not one full run's stamp: {lines[0][:200]}")
    rows = [line for line in lines if line.startswith("|")]
    header = margins.table({}).splitlines()
    if rows[:2] != header:
        return problems + [f"header {rows[:2]} is not the command's {header}"]
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in rows[2:]]
    listed = [(plane, label) for plane in splits.PLANES for label in margins.policies(plane)]
    if [tuple(c[:2]) for c in cells] != listed:
        problems.append(f"rows {[tuple(c[:2]) for c in cells]} are not the command's {listed}")
    for c in cells:
        if len(c) != 7 or not re.fullmatch(r"\d+%", c[2]) or not all(re.fullmatch(r"none|> ?\d+|\d+", x) for x in c[3:5]) \
                or not all(re.fullmatch(LEVEL.get(c[0], "$^"), x) for x in c[5:7]):
            problems.append(f"row {c} is not of the command's form")
    return problems


def test_the_margins_section_is_one_full_run_of_the_command():
    assert margins_problems(_section()) == []


@pytest.mark.parametrize("planted", ["a row gone", "a column gone", "a policy renamed", "a merged run's stamp",
                                     "a cell of another form"])
def test_the_margins_check_finds_each_kind_of_change(planted):
    section = _section()
    rows = [line for line in section.splitlines() if line.startswith("| ")]
    if planted == "a row gone":
        changed = section.replace(rows[3] + "\n", "", 1)
    elif planted == "a column gone":
        changed = "\n".join(line.rsplit("|", 2)[0] + "|" if line.startswith("|") else line for line in section.splitlines())
    elif planted == "a policy renamed":
        changed = section.replace("| dive | mpc |", "| dive | mpc2 |", 1)
    elif planted == "a merged run's stamp":
        first = section.strip().splitlines()[0]
        changed = section.replace(first, first.replace("--write-docs", "--policies mpc --write-docs"), 1)
    else:
        changed = section.replace(rows[2], rows[2].replace("%", " percent", 1), 1)
    assert changed != section
    assert margins_problems(changed)
