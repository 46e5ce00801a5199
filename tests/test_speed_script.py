"""Smoke test of benchmarks/speed.py on its --quick budget: it runs and writes the JSON it promises."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _table_rows(text: str) -> list[str]:
    """The 'what' column of the speed section's table, digits dropped (a quick run has other sizes)."""
    from benchmarks.speed import DOCS_BEGIN, DOCS_END

    section = text.split(DOCS_BEGIN, 1)[1].split(DOCS_END, 1)[0]
    rows = [line.split("|")[1].strip() for line in section.splitlines() if line.startswith("| ") and "---" not in line]
    return [_digits_dropped(row) for row in rows]


def _digits_dropped(row: str) -> str:
    return re.sub(r"#( / #)+", "#", re.sub(r"[\d,]+", "#", row))  # a quick run lists fewer sizes


THROUGHPUT_ROW = _digits_dropped("SB3 PPO `BAUVDiveRL-v0`, native VecEnv N = 64 vs `SubprocVecEnv` of 4")  # the PPO throughput row (issue 10)


@pytest.mark.slow
def test_speed_quick_writes_json(tmp_path):
    out = tmp_path / "nested" / "speed.json"
    from benchmarks.speed import DOCS_FILE

    docs_root = tmp_path / "root"  # a copy of the file --write-docs edits
    (docs_root / DOCS_FILE).parent.mkdir(parents=True)
    (docs_root / DOCS_FILE).write_text((ROOT / DOCS_FILE).read_text())
    # The numpy path skips numba's compilation, which would dominate a run this short.
    env = dict(os.environ, BAUV_GYM_DISABLE_JIT="1")
    result = subprocess.run(
        [sys.executable, "-m", "benchmarks.speed", "--quick", "--out", str(out), "--write-docs", "--docs-root", str(docs_root)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=180,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "ratios and targets" in result.stdout
    payload = json.loads(out.read_text())
    assert sorted(p.name for p in out.parent.iterdir()) == ["speed.json"]  # no temporary file left behind
    assert payload["args"]["quick"] is True and payload["machine"]["numba_jit"] is False
    single = payload["single_env"]["steps_per_s"]
    for name in ("Pendulum-v1", "BAUVDive-v0", "BAUVYaw-v0", "BAUVDive-v0 linear", "BAUVYaw-v0 linear"):
        assert math.isfinite(single[name]) and single[name] > 0
    assert set(payload["vector_env"]["BAUVDive-v0"]) == {"1", "64"}
    assert payload["vector_env"]["Pendulum-v1 SyncVectorEnv N=64"]["env_steps_per_s"] > 0
    assert all(v > 0 for v in payload["ppo"]["frames_per_s"].values())
    throughput = payload["ppo_throughput"]  # the --quick settings: native N = 64, SubprocVecEnv of 4, 8 steps each, batches 32, 16
    assert throughput["batches"] == [32, 16] and throughput["settings"]["n_steps"] == 8 and throughput["env_id"] == "BAUVDiveRL-v0"
    for batch in ("32", "16"):
        entry = throughput["by_batch"][batch]
        native, subproc = entry["rows"]
        assert (native["pipeline"], native["n_envs"], subproc["pipeline"], subproc["n_envs"]) == ("native", 64, "subproc", 4)
        assert native["learner_steps"] == 8 * 64 and subproc["learner_steps"] == 8 * 4
        for row in (native, subproc):
            assert row["settings"]["batch_size"] == int(batch) and row["settings"]["n_epochs"] == 10
            assert row["frames_per_s"] == row["learner_steps"] / row["wall_s"] and 0 < row["rollout_s"] + row["update_s"] <= row["wall_s"]
            assert math.isfinite(row["cpu_us_per_frame"]) and row["cpu_us_per_frame"] > 0
        assert entry["native_vs_subproc"] == native["frames_per_s"] / subproc["frames_per_s"]
        assert entry["native_vs_subproc_cpu"] == subproc["cpu_us_per_frame"] / native["cpu_us_per_frame"]
    ratios = payload["ratios"]
    assert ratios["ppo_native64_vs_subproc4"] == throughput["by_batch"]["32"]["native_vs_subproc"]
    assert payload["targets"]["ppo_native64_vs_subproc4"]["target"] == 10.0
    assert ratios["single_nonlinear_vs_pendulum"] == single["BAUVDive-v0"] / single["Pendulum-v1"]
    for target in payload["targets"].values():
        assert target["met"] == (target["measured"] >= target["target"])
    # --write-docs: the same table structure as the committed docs, stamped with this run
    # (the throughput row, last, is new: committed tables written before it lack it until the next --write-docs)
    for name in (DOCS_FILE,):
        written, committed = (docs_root / name).read_text(), (ROOT / name).read_text()
        rows = _table_rows(written)
        assert rows[-1].startswith(THROUGHPUT_ROW), rows[-1]
        assert rows == [row for row in _table_rows(committed) if not row.startswith(THROUGHPUT_ROW)] + rows[-1:]
        assert "--quick: a tiny budget" in written and payload["git_commit"][:7] in written
        line = next(line for line in written.splitlines() if line.startswith("| SB3 PPO `BAUVDiveRL-v0`"))
        assert "batch 32: " in line and "; batch 16: " in line and "CPU s per frame" in line and "batch 32: >= 10.0: " in line


@pytest.mark.slow
def test_linear_bounds_prints_the_parts_of_a_linear_step(capsys):
    """benchmarks.studies.linear_bounds: every part measured, finite and positive, and the plant update alone cheaper than the
    whole kernel (its no-op clones run the same loop); bad arguments are refused before anything runs."""
    import pytest

    from bauv_gym import accel
    from benchmarks.studies import linear_bounds

    with pytest.raises(SystemExit):
        linear_bounds.main(["--rounds", "0"])
    if not accel.JIT_ENABLED:
        pytest.skip("needs numba")
    results = linear_bounds.main(["--rounds", "1", "--num-envs", "1024"])
    assert len(results) == 6 and all(math.isfinite(v) and v > 0 for v in results.values())
    assert results["plant update alone (vector_hold_update)"] < results["step kernel alone"]
    assert "ns of CPU per vehicle" in capsys.readouterr().out


def test_speed_only_first_step_writes_the_start_up_rows(tmp_path):
    """--only first-step: the four time-to-first-step rows alone, each a new process against a Pendulum-v1 process, with
    their upper limits (met: at most the limit)."""
    from benchmarks.speed import FIRST_STEP_LIMITS

    out = tmp_path / "first-step.json"
    env = dict(os.environ, BAUV_GYM_DISABLE_JIT="1")  # the rows' mechanics on the numpy path: no compilation in a smoke test
    result = subprocess.run([sys.executable, "-m", "benchmarks.speed", "--only", "first-step", "--quick", "--out", str(out)],
                            cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "time to first step" in result.stdout
    first = json.loads(out.read_text())["first_step"]
    assert set(first["limits"]) == set(FIRST_STEP_LIMITS) and first["numba_jit"] is False
    assert set(first["seconds"]) == {"pendulum", "single warm", "single cold", "vector64 warm", "vector64 cold"}
    for name, row in first["limits"].items():
        assert row["limit"] == FIRST_STEP_LIMITS[name] and row["measured"] == first["ratios"][name] > 0
        assert row["met"] == (row["measured"] <= row["limit"])
    bad = subprocess.run([sys.executable, "-m", "benchmarks.speed", "--only", "everything", "--out", str(tmp_path / "x.json")],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--only" in bad.stderr
