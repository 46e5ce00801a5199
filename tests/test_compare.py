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
    from helpers import interrupt

    out = tmp_path / "out"
    status, err, stopped = interrupt(["benchmarks.compare", "--quick", "--workers", "2", "--out", str(out),
                                      "--policies", "zero", "servo"], after=8.0)  # the quick run takes about 40 s
    assert status == 130 and stopped < 10.0, err[-2000:]
    assert "interrupted; no partial result written" in err
    assert not out.exists()
