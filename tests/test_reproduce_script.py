"""benchmarks.reproduce on a tiny budget: it writes its files, lists every thesis case, and
reports a missing controller instead of crashing."""

import csv
import json
import os

import math

import numpy as np
import pytest

from benchmarks import fidelity, reproduce
from bauv_gym.evaluation import Trajectory


def test_every_thesis_case_is_listed_with_its_source_section():
    expected = {f"3.{r}" for r in ("I", "II", "III")}
    expected |= {f"{ch}.{r}" for ch in (4, 5) for r in ("I", "II", "III", "IV", "V", "VI", "VII", "VIII")}
    expected |= {"6.I", "6.II"}
    thesis_setting = {c.case_id for c in reproduce.CASES if not c.variant}
    assert thesis_setting == expected
    for case in reproduce.CASES:
        assert case.thesis is not None and case.thesis.section.startswith(case.case_id.split(".")[0] + ".")
        assert case.variant or "/" not in case.case_id  # every changed setting is labelled


@pytest.mark.slow
def test_quick_run_writes_markdown_csv_json_figures_and_trajectories(tmp_path, capsys):
    out = str(tmp_path / "rep")
    cases = "3.I/ours,4.VII/ours,5.I,6.I"
    results = reproduce.main(["--out", out, "--quick", "--cases", cases, "--save-trajectories"])
    ids = [r.case_id for r in results]
    assert ids == ["3.I/ours", "4.VII/ours", "5.I", "5.I/1536 Hz", "6.I", "6.I/ours"]  # a case id selects its variants
    for name in ("reproduce.md", "reproduce.csv", "reproduce.json"):
        assert os.path.getsize(os.path.join(out, name)) > 0
    assert not [f for f in os.listdir(out) if ".tmp" in f]  # atomic writes leave no temporaries
    with open(os.path.join(out, "reproduce.json")) as handle:
        data = json.load(handle)
    assert [c["case_id"] for c in data["cases"]] == ids
    assert data["thesis"]["4.VII/ours"]["error"] == 0.004  # sec. 4.6 case VII
    with open(os.path.join(out, "reproduce.csv"), newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["case_id"] for r in rows] == ids
    for r in results:
        if r.status.startswith("not available"):
            continue
        slug = reproduce._slug(r.case_id)
        for ext in ("png", "npz", "csv"):
            assert os.path.getsize(os.path.join(out, f"{slug}.{ext}")) > 0
    assert "| 4.VII/ours |" in capsys.readouterr().out  # the table is printed


def test_missing_controller_is_reported_not_faked(tmp_path, monkeypatch):
    monkeypatch.setattr(reproduce, "controller_names", lambda: ("adaptive-yaw", "servo"))
    results = reproduce.main(["--out", str(tmp_path), "--quick", "--cases", "6", "--no-figures"])
    assert [r.case_id for r in results] == ["6.I", "6.I/ours", "6.II", "6.II/ours"]
    assert all(r.status.startswith("not available") and r.ours_error is None for r in results)


def test_unknown_case_filter_exits():
    with pytest.raises(SystemExit):
        reproduce.main(["--out", "unused", "--cases", "9.IX"])


def test_near_continuous_rows_for_every_servo_case():
    for chapter in (4, 5):
        thesis = [c for c in reproduce.CASES if c.chapter == chapter and not c.variant]
        fast = [c for c in reproduce.CASES if c.chapter == chapter and c.steps_per_fin_period]
        assert len(fast) == len(thesis) == 8
        for c in fast:
            assert c.fin_frequency * c.steps_per_fin_period >= 1000.0 and "Hz" in c.variant
            assert c.design == next(t.design for t in thesis if t.case_id == c.case_id.split("/")[0])  # thesis weights


def test_steady_oscillation_separates_the_lag_from_the_ripple():
    per_period, f = 16, 8.0
    t = np.arange(0, 20 * f * per_period + 1) / (f * per_period)
    lag = 0.05 * np.exp(-0.14 * t)  # a reference still moving: slow, not periodic
    error = lag + 0.01 * np.sin(2 * math.pi * f * t + 0.3)
    zeros = np.zeros_like(t)
    traj = Trajectory(t, zeros, zeros, error, zeros, zeros[:, None], zeros, zeros, 0.0, False, 1.0, 1.0)
    split = reproduce.steady_oscillation(traj, per_period, f)
    assert split.amplitude == pytest.approx(0.01, rel=0.02)
    window = t >= t[-1] - reproduce.STEADY_S + 1e-9
    assert split.offset == pytest.approx(np.mean(lag[window]), rel=0.02)
    assert np.max(np.abs(error[window])) > split.amplitude + 0.5 * split.offset  # e_ss counts the lag too


def test_run_stamp_names_the_commit():
    assert reproduce.run_stamp().startswith("commit ") and "UTC" in reproduce.run_stamp()


def test_fidelity_ch3_orbit_and_ch6_zero_count():
    clipped, calm = fidelity.yaw_orbit(16, 20.0), fidelity.yaw_orbit(16, 4.0)
    assert clipped.radius_harmonics < 1 and clipped.radius_mean_gain < 1  # stable: not an instability
    assert max(clipped.beta_max_deg, -clipped.beta_min_deg) > 70 > max(calm.beta_max_deg, -calm.beta_min_deg)
    text = fidelity.zeros_section()
    assert "at 8 of 16 phases" in text and "| 0 | -1.2260, 0.7317, 1.1296 | 2 |" in text


def test_fidelity_load_split_rebuilds_the_env_force():
    case = next(c for c in reproduce.CASES if c.case_id == "6.I/ours")
    _, traj, base = reproduce.run_case(case, 0.5)
    split = fidelity.load_split(traj, base)
    assert split.reconstruction_error < 1e-6 and split.net_force == pytest.approx(2 * split.fin_force)


@pytest.mark.parametrize("flags, named", [(["--quick"], "--quick"), (["--cases", "4.III"], "--cases '4.III'"),
                                          (["--quick", "--cases", "5"], "--quick or --cases '5'")])
def test_write_docs_refuses_a_partial_run(flags, named, capsys):
    with pytest.raises(SystemExit):
        reproduce.parse_args(["--out", "unused", "--write-docs", *flags])
    assert f"not with {named}" in capsys.readouterr().err


def _docs_copy(tmp_path, monkeypatch) -> tuple[str, str]:
    """A copy of docs/reproduce.md for --write-docs, and a 'full' case list of two short runs (no design checks)."""
    committed = open(reproduce.DOCS_PATH, encoding="utf-8").read()
    path = tmp_path / "reproduce.md"
    path.write_text(committed)
    monkeypatch.setattr(reproduce, "DOCS_PATH", str(path))
    monkeypatch.setattr(reproduce, "CASES", [c for c in reproduce.CASES if c.case_id in ("3.I/ours", "6.I/ours")])
    monkeypatch.setattr(reproduce, "EPISODE_S", 1.0)
    monkeypatch.setattr(reproduce, "trap_evidence", lambda: "## Design checks: stub\n")
    return str(path), committed


def _outside(text: str) -> tuple[str, str]:
    before, rest = text.split(reproduce.DOCS_BEGIN, 1)
    return before, rest.split(reproduce.DOCS_END, 1)[1]


def test_write_docs_replaces_only_the_marked_section_with_the_stamped_report(tmp_path, monkeypatch):
    path, committed = _docs_copy(tmp_path, monkeypatch)
    out = tmp_path / "run"
    reproduce.main(["--out", str(out), "--write-docs", "--no-figures"])
    page = open(path, encoding="utf-8").read()
    assert _outside(page) == _outside(committed)  # the prose around the markers is kept
    section = page.split(reproduce.DOCS_BEGIN, 1)[1].split(reproduce.DOCS_END, 1)[0]
    report = (out / "reproduce.md").read_text()
    assert report.startswith(reproduce.TITLE + "\n\n") and section.strip() == report.split("\n\n", 1)[1].strip()
    stamp = section.strip().splitlines()[0]
    assert stamp.startswith(f"`python -m benchmarks.reproduce --out {out} --write-docs --no-figures`, commit ")
    assert " UTC: 2 runs and the design checks in " in stamp and "load average" in stamp
    assert [line.split("|")[1].strip() for line in section.splitlines() if line.startswith("| ") and "---" not in line] == \
        ["case", "3.I/ours", "6.I/ours"]
    assert "## Design checks: stub" in section
    assert not [f for f in os.listdir(tmp_path) if ".tmp" in f]  # written atomically


def test_write_docs_leaves_the_docs_when_a_case_cannot_run(tmp_path, monkeypatch):
    path, committed = _docs_copy(tmp_path, monkeypatch)
    monkeypatch.setattr(reproduce, "controller_names", lambda: ("servo", "adaptive-yaw"))  # 6.I/ours cannot run
    with pytest.raises(SystemExit, match=r"1 cases could not run \(6\.I/ours\)"):
        reproduce.main(["--out", str(tmp_path / "run"), "--write-docs", "--no-figures"])
    assert open(path, encoding="utf-8").read() == committed
