"""README.md is the product page: short, the two set-up commands first, an example that runs and prints what the page
says, and a leaderboard whose every row is a copy of a row of the generated summary (docs/results/summary.md, written
by `python -m benchmarks.compare --write-docs`), so a re-run that changes a number fails here until the README follows.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest
from helpers import table_after, table_cells

from benchmarks import compare_report

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MAX_LINES = 150
PLANES = {"Dive (depth, m):": "dive", "Yaw (heading, deg):": "yaw"}
# the summary's columns the README keeps (it drops the plane, which its table heading names, and the effort columns)
KEPT = ("track", "policy", "episodes", "steady RMS, median [95 % CI]", "failures [95 % CI]", "return, mean")


def _read(*parts: str) -> str:
    with open(os.path.join(ROOT, *parts), encoding="utf-8") as handle:
        return handle.read()


def summary_rows() -> dict[tuple[str, str, str], dict[str, str]]:
    """The generated summary table's rows by (track, plane, policy), each by column name."""
    page = _read(compare_report.SUMMARY_PATH)
    assert page.count(compare_report.SUMMARY_BEGIN) == 1 and page.count(compare_report.SUMMARY_END) == 1
    section = page.split(compare_report.SUMMARY_BEGIN, 1)[1].split(compare_report.SUMMARY_END, 1)[0]
    lines = [line for line in section.splitlines() if line.startswith("| ")]
    header = table_cells(lines[0])
    assert header[:3] == ["track", "plane", "policy"], header
    rows = {}
    for line in lines[1:]:
        cells = table_cells(line)
        if cells[0] == "track":  # the next table (the multi-seed one) starts
            break
        rows[tuple(cells[:3])] = dict(zip(header, cells))
    return rows


def leaderboard_problems(readme: str, summary: dict) -> list[str]:
    """How the README's leaderboard differs from the summary's rows (empty: every row is a copy)."""
    problems = []
    for anchor, plane in PLANES.items():
        table = table_after(readme, anchor)
        if not table or table[0] != list(KEPT):
            problems.append(f"{plane}: header {table[:1]} is not {list(KEPT)}")
            continue
        if not table[2:]:
            problems.append(f"{plane}: no rows")
        for row in table[2:]:
            source = summary.get((row[0], plane, row[1]))
            if source is None:
                problems.append(f"{plane}: {row[:2]} is no row of the summary")
            elif row != [source[name] for name in KEPT]:
                problems.append(f"{plane}: {row} is not the summary's {[source[name] for name in KEPT]}")
        if {row[0] for row in table[2:]} != {"nominal", "held-out", "realistic"}:
            problems.append(f"{plane}: not every track has a row")
    return problems


def test_the_readme_is_short_and_starts_with_the_two_commands():
    readme = _read("README.md")
    assert len(readme.splitlines()) <= MAX_LINES
    first_block = readme.split("```sh\n", 1)[1].split("```", 1)[0]
    assert readme.index("```sh\n") < readme.index("## ", readme.index("## Quickstart") + 1)
    assert [line.split()[:2] for line in first_block.splitlines()] == [["make", "benchmark"], ["make", "test"]]


def test_the_leaderboard_copies_the_generated_summary():
    assert leaderboard_problems(_read("README.md"), summary_rows()) == []


@pytest.mark.parametrize("planted", ["a number", "a CI bound", "a policy renamed", "a track swapped", "a column gone"])
def test_the_leaderboard_check_finds_each_kind_of_change(planted):
    readme, summary = _read("README.md"), summary_rows()
    dive = readme.split("Dive (depth, m):", 1)[1]
    row = next(line for line in dive.splitlines() if line.startswith("| realistic | servo k=2 tuned |"))
    if planted == "a number":
        changed = row.replace("| -73.5 |", "| -73.6 |")
    elif planted == "a CI bound":
        changed = row.replace("[0.0216,", "[0.0215,")
    elif planted == "a policy renamed":
        changed = row.replace("servo k=2 tuned", "servo k=2")
    elif planted == "a track swapped":
        changed = row.replace("| realistic |", "| nominal |", 1)
    else:
        changed = row.rsplit("|", 2)[0] + "|"
    assert changed != row
    assert leaderboard_problems(readme.replace(row, changed), summary)


def test_the_example_runs_and_prints_what_the_readme_says():
    """The README's python block, run as it stands (numpy kernels: no JIT compile; the same numbers to 1e-12)."""
    readme = _read("README.md")
    code = readme.split("## Example", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    assert len(code.strip().splitlines()) <= 10
    quoted = re.search(r"It prints `([^`]+)`", readme).group(1)
    env = dict(os.environ, BAUV_GYM_DISABLE_JIT="1")
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == quoted
