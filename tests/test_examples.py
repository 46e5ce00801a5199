"""examples/*.py run as a user runs them (a subprocess, tiny budgets), and print what they claim."""

import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# baselines/ and agents/ from this checkout, installed or not; the numpy kernels (the same numbers), since a tiny budget
# costs less than the JIT compile each new process would pay
ENV = {**os.environ, "PYTHONPATH": ROOT, "BAUV_GYM_DISABLE_JIT": "1"}


def run_example(name: str, *args: str, cwd: str = ROOT) -> str:
    result = subprocess.run([sys.executable, os.path.join(ROOT, "examples", name), *args], cwd=cwd, env=ENV,
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


def episodes(stdout: str) -> list[dict]:
    """The per-episode lines: `seed S: return R, steady RMS error E m, failed F`."""
    pattern = r"seed (\d+): (?:target \S+, )?return (\S+), steady RMS error (\S+?)(?: m)?, failed (True|False)"
    rows = [{"seed": int(s), "return": float(r), "rms": float(e), "failed": f == "True"}
            for s, r, e, f in re.findall(pattern, stdout)]
    assert rows, stdout
    return rows


@pytest.mark.slow
def test_run_controller_tracks_the_set_point():
    rows = episodes(run_example("run_controller.py", "--controller", "servo", "--episodes", "1", "--duration", "30"))
    assert [r["seed"] for r in rows] == [0]
    assert not rows[0]["failed"] and rows[0]["rms"] < 0.1  # 0.056 m at 30 s (the zero policy drifts about 12 m)


@pytest.mark.slow
def test_own_policy_holds_depth():
    rows = episodes(run_example("own_policy.py", "--episodes", "2", "--duration", "30"))
    assert [r["seed"] for r in rows] == [0, 1]
    assert all(not r["failed"] and r["rms"] < 0.05 for r in rows)  # 0.017 and 0.003 m when written


def test_vector_batch_counts_its_autoresets():
    out = run_example("vector_batch.py", "--num-envs", "8", "--steps", "256", "--duration", "1")
    assert "observations (8, 9), actions (8, 1)" in out
    # 1 s = 128 control steps: each vehicle ends once in 256 steps (the 129th step is its autoreset), none fails
    assert "episodes ended 8, failed 0" in out


@pytest.mark.slow
def test_train_ppo_scores_as_agents_evaluate_does(tmp_path):
    out = run_example("train_ppo.py", "--timesteps", "256", "--episodes", "1", "--out", str(tmp_path), cwd=str(tmp_path))
    (row,) = episodes(out)
    model = tmp_path / "model.zip"
    assert model.is_file() and row["seed"] == 1000
    # the same raw-env episode, scored by the project's own command for saved SB3 models
    result = subprocess.run([sys.executable, "-m", "agents.evaluate", str(model), "--env-id", "BAUVDiveRL-v0",
                             "--episodes", "1", "--seed", "1000"], cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    (evaluated,) = re.findall(r"episode 0: .*return (\S+),", result.stdout)
    assert float(evaluated) == pytest.approx(row["return"], abs=0.01)
