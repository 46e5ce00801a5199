"""agents.splits, benchmarks.studies.margins and benchmarks.tune_classical: seed splits disjoint, batched
side-by-side designs == each alone, the margin logic, and tiny script runs."""

import json
import math

import numpy as np
import pytest

from baselines import make_controller
from agents import splits, tracks
from benchmarks import tune_classical
from benchmarks.studies import margins

SHORT = {"episode_duration": 12.0}


def test_splits_are_disjoint_from_tracks_and_training():
    splits.check_disjoint()


def test_an_overlapping_split_is_refused(monkeypatch):
    monkeypatch.setattr(splits, "VALIDATION_SEED", tracks.REALISTIC_SEED)
    with pytest.raises(AssertionError, match="validation seeds"):
        splits.check_disjoint()


def test_designs_side_by_side_equal_each_alone_and_a_refused_design_is_none():
    seeds = splits.split_seeds(splits.VALIDATION_SEED, 0, 3)  # 6, 8, 6 Hz
    designs = [{"k": 0}, {"k": 2, "anti_windup": True}, {"k": 0, "r": 1e13}]  # above MAX_WEIGHT: refused
    makers = [lambda env, d=d: make_controller("servo", env, **d) for d in designs]
    together = splits.evaluate_many(makers, "BAUVYaw-v0", seeds, splits.VALIDATION_SEED, SHORT)
    assert together[2] is None and len(together[0]) == len(seeds)
    for maker, rows in zip(makers[:2], together[:2]):
        np.testing.assert_equal(splits.evaluate(maker, "BAUVYaw-v0", seeds, splits.VALIDATION_SEED, SHORT), rows)  # NaN == NaN
    assert together[0] != together[1]


def test_margin_is_the_last_level_before_the_first_miss():
    makers = {"servo k=2": lambda env: make_controller("servo", env, k=2)}
    seeds = splits.split_seeds(splits.MARGINS_SEED, 0, 2)
    # no delay: the k = 2 servo reaches the set point; a 0.5 s transport delay (64 steps at 8 Hz) loses it
    out = margins.sweep("yaw", "actuator_delay_steps", (0, 64, 128), makers, seeds, episode_duration=45.0)  # the yaw reference settles in ~29 s
    result = out["servo k=2"]
    assert result["reached"][0] >= margins.REACHED and result["reached"][64] < margins.REACHED
    assert (result["margin"], result["first_fail"]) == (0, 64)
    assert 128 not in result["reached"]  # not climbed past the first failure
    row = margins.table({"yaw": {"delay": out, "noise": {"servo k=2": {"margin": math.radians(1.0), "first_fail": None}}}})
    assert "| yaw | servo k=2 | 100% | 0 | 64 | > 1 deg | none |" in row


def test_tune_script_tiny_run_keeps_the_default_when_it_wins_and_counts_episodes(tmp_path):
    out = tmp_path / "t.json"
    argv = ["--rows", "servo k=0", "--planes", "yaw", "--tracks", "nominal", "--screen", "2", "--confirm", "2",
            "--candidates", "1", "1", "--finalists", "1", "--episode-duration", "12", "--workers", "0", "--out", str(out)]
    assert tune_classical.main(argv) == 0
    result = json.loads(out.read_text())["results"][0]
    refused = sum(c["screen"] is None for c in result["candidates"])
    finalists = 1 + min(1, 2 - refused)
    assert result["episodes"] == 2 * (3 - refused) + 2 * finalists
    assert result["validation"]["mean_return"] >= result["default_validation"]["mean_return"]
    assert result["design"]["k"] == 0
    from benchmarks import tuned_store

    store = tuned_store.from_data(json.loads(tune_classical.store_text([result], "python -m benchmarks.tune_classical ...", "stamp")))
    assert store["tuned"][("servo k=0", "yaw", "nominal")] == result["design"]


def test_policies_option_selects_rows_and_refuses_unknown_labels(capsys):
    assert {"mpc", "ppo", "servo k=2 (thesis)"} <= set(margins.policies("dive")) & set(margins.policies("yaw"))
    assert margins.parse_args(["--policies", "mpc", "--out", "x.json"]).policies == ["mpc"]
    with pytest.raises(SystemExit):
        margins.parse_args(["--policies", "mpc", "nope", "--out", "x.json"])
    assert "unknown ['nope']" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # the docs table holds every row: a subset would drop the others
        margins.parse_args(["--policies", "mpc", "--write-docs", "--out", "x.json"])
