"""benchmarks.studies.fidelity_readings on a tiny budget: the table's rows and columns, the fit's range, the mechanism."""

import math

import pytest

from benchmarks.studies import fidelity_readings as fr

EPISODE_S = 1.0  # 8 fin periods: enough for the table's shape and the mechanism, not for the figures


@pytest.fixture(scope="module")
def quick_report():
    return fr.report(EPISODE_S, quick=True)


def test_every_thesis_figure_is_a_row(quick_report):
    body, _, _ = quick_report
    rows = [line for line in body.splitlines() if line.startswith("| ")]
    labels = [row.split(" (")[0].removeprefix("| ") for row in rows[1:]]
    figures = fr.thesis_figures()
    assert labels[: len(figures)] == [f.label for f in figures]
    assert {"3.I error", "3.I force", "3.I moment", "4.VIII error", "5.VII error", "6.II force", "6.II moment"} <= set(labels)
    assert len(figures) == 1 + 8 + 6 + 5 * 2  # errors of ch. 3, 4, 5; force and moment of 3.I, 4.I, 5.I, 6.I, 6.II
    assert sum("worst max(r, 1/r)" in row for row in rows) == 2 and sum("median r" in row for row in rows) == 2
    assert all("no ratio" in row for row in rows if row.startswith("| 4."))  # 2 m against the thesis's 25 m


def test_columns_are_scale_times_plotted_load(quick_report):
    body, s_star, _ = quick_report
    head = body.splitlines()[0].split(" | ")
    assert head[1] == "thesis"
    readings = [cell.strip(" |") for cell in head[2:]]
    assert len(readings) == 3 * len(fr.PLOTS)
    assert readings[0] == "s = 1: f_d per fin" and readings[-1] == "s = 0: mean beta f_b0"
    assert any(f"s* {s_star:.2f}" in cell for cell in readings)
    pipes = body.splitlines()[0].count("|")
    assert all(row.count("|") == pipes for row in body.splitlines() if row.startswith("| "))


def test_fit_in_range(quick_report):
    _, s_star, summary = quick_report
    assert fr.SCALE_BOUNDS[0] <= s_star <= fr.SCALE_BOUNDS[1]
    assert math.isfinite(fr.error_objective(fr.thesis_figures(), s_star, EPISODE_S))
    assert all(worst >= 1.0 for worst, _ in summary.values())


def test_open_loop_yaw_ripple_is_linear_in_the_scale():
    full = fr.open_loop_yaw_ripple_deg(1.0)
    assert full == pytest.approx(0.042, abs=0.002)  # the printed ripple at 8 Hz, against the thesis's ~0.01 deg error
    assert fr.open_loop_yaw_ripple_deg(0.0) == 0.0
    assert fr.open_loop_yaw_ripple_deg(0.5) == pytest.approx(0.5 * full, rel=1e-9)


def test_ripple_zero_leaves_the_mean_load_and_a_smaller_error():
    none, full = fr.run("3.I/2 kHz", 0.0, EPISODE_S), fr.run("3.I/2 kHz", 1.0, EPISODE_S)
    assert none.loads.fin_force == pytest.approx(none.loads.bias_mean_force)  # f_d = beta f_b0 (a_0 = 0)
    assert none.loads.ripple_force == 0.0
    assert none.error < 0.1 * full.error


def test_write_docs_refuses_quick():
    with pytest.raises(SystemExit):
        fr.parse_args(["--quick", "--write-docs"])


def test_the_committed_table_has_a_quick_runs_rows_and_columns(quick_report):
    """docs/results/fidelity_readings.md is the full command's output: its stamp, the rows and columns of a quick run."""
    import re

    with open(fr.DOCS_PATH, encoding="utf-8") as handle:
        page = handle.read()
    stamp = page.splitlines()[2]
    assert re.fullmatch(r"`python -m benchmarks\.studies\.fidelity_readings --write-docs`, commit [0-9a-f]{7,}.*, "
                        r"\d{4}-\d\d-\d\d \d\d:\d\d UTC, \d+ s wall, .*\.", stamp), stamp
    first = lambda text: [r.split(" | ")[0] for r in text.splitlines() if r.startswith("| ")]  # noqa: E731
    assert first(page) == first(quick_report[0])
    head = lambda text: re.sub(r"s\* [\d.]+", "s*", text.splitlines()[0])  # noqa: E731
    assert head(page.split("\n\n", 3)[3]) == head(quick_report[0])
