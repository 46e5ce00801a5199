"""benchmarks.compare: compare.json is strict JSON (no NaN or Infinity tokens), the non-finite values noted."""

import json
import math

import numpy as np
import pytest


def _strict_load(text: str):
    def refuse(token):
        raise ValueError(f"non-strict JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def test_non_finite_values_become_null_with_a_note():
    from benchmarks.compare import strict_json_text

    data = {"aggregates": [{"policy": "servo", "rms_error_steady": float("nan"), "n": 3}],
            "episodes": [{"overshoot_pct": np.float64(np.inf), "rms": np.float32(0.5), "max": -math.inf, "ok": 1.0}],
            "settings": {"seed": 0}}
    out = _strict_load(strict_json_text(data))
    assert out["aggregates"][0] == {"policy": "servo", "rms_error_steady": None, "n": 3}
    assert out["episodes"][0] == {"overshoot_pct": None, "rms": 0.5, "max": None, "ok": 1.0}
    assert out["notes"]["non_finite"] == {"aggregates[0].rms_error_steady": "nan", "episodes[0].overshoot_pct": "inf",
                                          "episodes[0].max": "-inf"}
    assert "null" in out["notes"]["why_null"]
    assert "notes" not in _strict_load(strict_json_text({"a": [1.0, 2]}))  # nothing to note
    assert math.isnan(json.loads(json.dumps({"x": float("nan")}))["x"])  # the negative control: json.dumps writes NaN


def test_fin_ripple_scale_reaches_every_case_and_the_settings():
    import argparse

    from benchmarks.compare import build_cases, env_kwargs_of

    default = argparse.Namespace(episode_duration=None, fin_ripple_scale=1.0)
    assert env_kwargs_of(default) == {}  # the default adds nothing: its cases (and their seeds' records) stay as they were
    half = argparse.Namespace(episode_duration=2.0, fin_ripple_scale=0.5)
    assert env_kwargs_of(half) == {"episode_duration": 2.0, "fin_ripple_scale": 0.5}
    args = argparse.Namespace(**vars(half), track="all", draws=2, fin_frequencies=[8.0], seed=0, held_out_per_condition=1,
                              realistic_episodes=2, models="agents/models")
    cases = build_cases(args)
    assert {c.track for c in cases} == {"nominal", "held-out", "realistic"}
    assert all(dict(c.env_kwargs)["fin_ripple_scale"] == 0.5 for c in cases)


def test_fin_ripple_scale_out_of_range_is_refused(capsys):
    import pytest

    from benchmarks.compare import main

    with pytest.raises(SystemExit) as stop:
        main(["--fin-ripple-scale", "5", "--out", "unused-out"])
    assert stop.value.code == 2 and "--fin-ripple-scale" in capsys.readouterr().err


@pytest.mark.slow
def test_ctrl_c_stops_the_workers_exits_130_and_writes_nothing(tmp_path):
    # a real process tree: the parent and its two pool workers, sent SIGINT as a terminal's Ctrl-C sends it (the group)
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, BAUV_GYM_DISABLE_JIT="1")
    proc = subprocess.Popen([sys.executable, "-m", "benchmarks.compare", "--quick", "--workers", "2", "--out", str(out),
                             "--policies", "zero", "servo"], cwd=root, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(8.0)  # the workers are up and stepping episodes (the quick run takes about 40 s)
    assert proc.poll() is None
    os.killpg(proc.pid, signal.SIGINT)
    start = time.monotonic()
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError("the interrupted run went on for 30 s") from None
    assert time.monotonic() - start < 10.0
    assert proc.returncode == 130, err[-2000:]
    assert "interrupted; no partial result written" in err
    assert not out.exists()
    assert _live_in_group(proc.pid, wait=5.0) == [], "a worker outlived the interrupted run"


def _live_in_group(pgid: int, wait: float) -> list[int]:
    """The processes of group `pgid` that still run (not zombies awaiting their reaper), after up to `wait` s."""
    import os
    import signal
    import time

    deadline = time.monotonic() + wait
    while True:
        live = []
        for name in os.listdir("/proc"):
            try:
                with open(f"/proc/{name}/stat") as stat:
                    fields = stat.read().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":  # fields: state, ppid, pgrp, ...
                live.append(int(name))
        if not live or time.monotonic() > deadline:
            break
        time.sleep(0.2)
    if live:
        os.killpg(pgid, signal.SIGKILL)
    return live
