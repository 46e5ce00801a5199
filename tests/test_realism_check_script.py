"""benchmarks.realism_check: a tiny run writes its rows and a table per plane; bad arguments stop it first."""

from __future__ import annotations

import json

import pytest

from benchmarks import realism_check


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
