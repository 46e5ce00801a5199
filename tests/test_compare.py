"""benchmarks.compare: compare.json is strict JSON (no NaN or Infinity tokens), the non-finite values noted."""

import json
import math

import numpy as np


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
