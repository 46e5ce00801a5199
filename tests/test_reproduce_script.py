"""benchmarks.reproduce on a tiny budget: it writes its files, lists every thesis case, and
reports a missing controller instead of crashing."""

import csv
import json
import os

import pytest

from benchmarks import reproduce


def test_every_thesis_case_is_listed_with_its_source_section():
    expected = {f"3.{r}" for r in ("I", "II", "III")}
    expected |= {f"{ch}.{r}" for ch in (4, 5) for r in ("I", "II", "III", "IV", "V", "VI", "VII", "VIII")}
    expected |= {"6.I", "6.II"}
    thesis_setting = {c.case_id for c in reproduce.CASES if not c.variant}
    assert thesis_setting == expected
    for case in reproduce.CASES:
        assert case.thesis is not None and case.thesis.section.startswith(case.case_id.split(".")[0] + ".")
        assert case.variant or "/" not in case.case_id  # every changed setting is labelled


def test_quick_run_writes_markdown_csv_json_figures_and_trajectories(tmp_path, capsys):
    out = str(tmp_path / "rep")
    cases = "3.I/ours,4.VII/ours,5.I,6.I"
    results = reproduce.main(["--out", out, "--quick", "--cases", cases, "--save-trajectories"])
    ids = [r.case_id for r in results]
    assert ids == ["3.I/ours", "4.VII/ours", "5.I", "6.I", "6.I/ours"]  # a case id selects its variants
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
