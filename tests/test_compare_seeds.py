"""benchmarks.compare's multi-seed rows: every training seed's model as a batched controller
(agents.load_policy), and the IQM over seeds with agents.aggregate's interval."""

import json
import math
import os

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")


def _episode(ret, failed=False, rms=0.01, reached=True):
    return {"return": ret, "failed": failed, "rms_error_steady": math.nan if failed else rms, "reached_5pct": reached}


def test_over_seeds_is_the_iqm_of_the_seeds_scores():
    """Five seeds whose mean returns are 1, 2, 3, 4, 100: the IQM trims one seed at each end (3, not the mean 22);
    steady RMS is each seed's median over its completed episodes; the median seed is the one scoring 3."""
    from agents.aggregate import iqm_interval
    from agents.seeds import over_seeds

    by_seed = {10 + k: [_episode(r - 1.0, rms=rms), _episode(r + 1.0, rms=3 * rms)] for k, (r, rms) in
               enumerate([(1.0, 0.01), (2.0, 0.02), (3.0, 0.03), (4.0, 0.04), (100.0, 0.05)])}
    by_seed[14][0] = _episode(99.0, failed=True)  # seed 14: one failed episode (its steady RMS: the other one's)
    out = over_seeds(by_seed, reps=200)
    assert out["seeds"] == [10, 11, 12, 13, 14] and out["episodes_per_seed"] == [2] * 5
    assert out["per_seed"]["return"] == [1.0, 2.0, 3.0, 4.0, 100.0]
    assert out["return"]["iqm"] == pytest.approx(3.0) and out["return"]["n_seeds"] == 5
    assert out["return"]["low"] <= 3.0 <= out["return"]["high"] < 100.0
    assert out["return"] == iqm_interval([1.0, 2.0, 3.0, 4.0, 100.0], reps=200)._asdict()  # the same interval as agents.aggregate
    assert out["per_seed"]["rms_error_steady_median"] == pytest.approx([0.02, 0.04, 0.06, 0.08, 0.15])
    assert out["rms_error_steady_median"]["iqm"] == pytest.approx(0.06)
    assert out["per_seed"]["failed"] == [0.0, 0.0, 0.0, 0.0, 0.5] and out["failed"]["iqm"] == 0.0
    assert out["median_seed"] == 12
    with pytest.raises(ValueError, match="episodes of every seed"):
        over_seeds({0: [_episode(1.0)], 1: []})


def test_seed_rows_aggregate_over_seeds_and_the_tables_show_the_shipped_seed():
    from benchmarks import compare_report

    rows = []
    for seed, ret in enumerate([5.0, 1.0, 2.0, 3.0, 4.0]):
        for case in range(3):
            rows.append({"track": "nominal", "env_id": "BAUVYaw-v0", "policy": "rl", "case": f"c{case}", "seed": case,
                         "train_seed": seed, "shipped": seed == 3, "observes": "x", "ranked": True,
                         **_episode(ret + case - 1.0), **{name: 0.1 for name, _, _ in compare_report.METRICS if name not in
                                                          ("return", "rms_error_steady", "reached_5pct")}})
    (seeds,) = compare_report.seed_aggregate(rows, ["rl"], n_resamples=200)
    assert seeds["return"]["iqm"] == pytest.approx(3.0) and seeds["shipped_seed"] == 3 and seeds["median_seed"] == 3
    aggs, _ = compare_report.aggregate(rows, ["rl"], n_resamples=200)
    assert [a["episodes"] for a in aggs] == [3]  # the per-episode row: the shipped seed's episodes only
    assert aggs[0]["metrics"]["return"]["mean"] == pytest.approx(3.0)
    table = compare_report.seed_table([seeds], "nominal")
    assert "| rl | yaw | 5 | 3 | 3 [" in table and "| 3 | 5, 1, 2, 3, 4 |" in table
    assert table.splitlines()[0].count("|") == table.splitlines()[2].count("|")


def _policy_env(duration=1.0, **kwargs):
    import gymnasium as gym

    import bauv_gym  # noqa: F401

    return gym.make("BAUVYaw-v0", observation="state", episode_duration=duration, **kwargs)


def write_seed_folder(folder, seeds=(0, 1, 2), shipped=1, env_id="BAUVYawRL-v0"):
    """A multi-seed agent's folder as agents.recipe installs it, with untrained PPO models (one per seed)."""
    from stable_baselines3 import PPO

    from bauv_gym.sb3 import make_vec_env

    venv = make_vec_env(env_id, n_envs=1, seed=0, episode_duration=1.0)
    for seed in seeds:
        target = os.path.join(folder, "seeds", f"seed{seed}")
        os.makedirs(target)
        PPO("MlpPolicy", venv, seed=seed, n_steps=32, batch_size=32, device="cpu").save(os.path.join(target, "model.zip"))
        record = {"env_id": env_id, "algo": "ppo", "env_kwargs": {}, "spec": {"seed": seed, "n_envs": 4}}
        with open(os.path.join(target, "trial.json"), "w") as fh:
            json.dump(record, fh)
    venv.close()
    with open(os.path.join(folder, "seeds", f"seed{shipped}", "trial.json")) as src, open(os.path.join(folder, "trial.json"), "w") as dst:
        dst.write(src.read())


def test_the_float64_actor_acts_as_model_predict_alone_and_in_a_batch(tmp_path):
    """load_policy's float64 actor (vectorised) gives model.predict's bias angles on the RL view (actor="sb3"),
    episode for episode, alone and in a batch."""
    from agents import load_policy
    from agents.loader import TrainedEnv, make_eval_env
    from agents.seeds import seed_models
    from bauv_gym.evaluation import run_episode, run_episodes

    write_seed_folder(str(tmp_path), seeds=(0,), shipped=0)
    path = seed_models(str(tmp_path))[0]
    env, _ = make_eval_env(TrainedEnv("BAUVYawRL-v0"), episode_duration=1.0)
    reference = load_policy(path, env, actor="sb3")
    ours = load_policy(path, _policy_env(), actor="numpy")
    assert ours.vectorised and not reference.vectorised
    seeds = [3, 4, 5]
    expected = [run_episode(env, reference, seed=s).fin_angle for s in seeds]
    alone = [run_episode(_policy_env(), ours, seed=s).fin_angle for s in seeds]
    import gymnasium as gym

    vector = gym.make_vec("BAUVYaw-v0", num_envs=3, observation="state", episode_duration=1.0)
    batched = run_episodes(vector, ours.batch(3), seeds, [None] * 3)
    for e, a, b in zip(expected, alone, batched):
        assert np.abs(e).max() > 1e-4  # the untrained policy does act
        np.testing.assert_allclose(a, e, atol=1e-6)
        np.testing.assert_allclose(b.fin_angle, e, atol=1e-6)
    with pytest.raises(ValueError, match="trained on the yaw plane"):
        import gymnasium as gym

        load_policy(path, gym.make("BAUVDive-v0", observation="state"))
    with pytest.raises(ValueError, match="no seeds/seed<k>/model.zip"):
        seed_models(str(tmp_path / "nothing"))


def test_a_tiny_benchmark_run_scores_every_seed(tmp_path):
    """benchmarks.compare with a multi-seed agent: every seed runs every case, compare.json holds the IQM over
    seeds per track and plane, compare.md its table; the per-episode row is the shipped seed's."""
    from agents.policy_table import SEED_MODEL_DIRS
    from benchmarks.compare import main

    models = tmp_path / "models"
    write_seed_folder(str(models / SEED_MODEL_DIRS["BAUVYaw-v0"]), seeds=(0, 1, 2), shipped=1)
    out = tmp_path / "out"
    argv = ["--out", str(out), "--track", "nominal", "--quick", "--workers", "1", "--policies", "ppo-rl", "zero",
            "--episode-duration", "1.5", "--bootstrap", "100", "--models", str(models)]
    assert main(argv) == 0
    data = json.loads((out / "compare.json").read_text())
    mine = [e for e in data["episodes"] if e["policy"] == "ppo-rl" and "unavailable" not in e]
    zero = sorted((e["case"], e["seed"]) for e in data["episodes"] if e["policy"] == "zero" and e["env_id"] == "BAUVYaw-v0")
    for seed in (0, 1, 2):
        assert sorted((e["case"], e["seed"]) for e in mine if e["train_seed"] == seed) == zero
    assert {e["env_id"] for e in data["episodes"] if e["policy"] == "ppo-rl" and "unavailable" in e} == {"BAUVDive-v0"}
    (seeds,) = data["seed_aggregates"]
    assert seeds["seeds"] == [0, 1, 2] and seeds["shipped_seed"] == 1 and seeds["return"]["method"] == "rliable stratified bootstrap"
    (row,) = [a for a in data["aggregates"] if a["policy"] == "ppo-rl"]
    assert row["episodes"] == len(zero)
    text = (out / "compare.md").read_text()
    assert "### nominal: multi-seed agents over their training seeds" in text
