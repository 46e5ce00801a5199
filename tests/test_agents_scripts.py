"""Scripts on a tiny budget: PPO training, model evaluation, and the comparison benchmark."""

import json
import os
import shutil

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    from agents.train import main

    models = tmp_path_factory.mktemp("models")
    for env_id, sub in (("BAUVDive-v0", "dive"), ("BAUVYaw-v0", "yaw")):
        main(["--env-id", env_id, "--total-timesteps", "1024", "--n-envs", "2", "--n-steps", "256",
              "--batch-size", "64", "--n-epochs", "2", "--eval-freq", "512", "--n-eval-episodes", "1",
              "--checkpoint-freq", "512", "--episode-duration", "2.0", "--progress-bar", "false",
              "--out", str(models / sub)])
    return models


def test_training_writes_model_record_curve_and_logs(trained):
    for sub, env_id in (("dive", "BAUVDive-v0"), ("yaw", "BAUVYaw-v0")):
        out = trained / sub
        assert (out / "model.zip").stat().st_size > 1000
        record = json.loads((out / "train.json").read_text())
        assert record["args"]["env_id"] == env_id and record["timesteps"] >= 1024
        assert record["wall_time_s"] > 0 and "agents.train" in record["command"]
        assert len(record["eval_curve"]["timesteps"]) >= 1
        assert (out / "curve.png").stat().st_size > 1000
        assert any(name.startswith("PPO") for name in os.listdir(out / "runs"))  # TensorBoard run
        assert os.listdir(out / "runs" / "checkpoints")


def test_ppo_policy_matches_training_wrapper(trained):
    """The evaluation policy and the training wrapper produce the same actions on the same episode."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    from agents.policy import PPOPolicy
    from agents.train import Args, make_agent_env

    path = str(trained / "dive" / "model.zip")
    model = PPO.load(path, device="cpu")
    args = Args(episode_duration=2.0)
    wrapped = make_agent_env("BAUVDive-v0", args, 8.0)
    feats, _ = wrapped.reset(seed=4)
    raw = gym.make("BAUVDive-v0", observation="state", episode_duration=2.0)
    policy = PPOPolicy(raw, model_path=path)
    obs, _ = raw.reset(seed=4)
    policy.reset()
    for _ in range(10):
        a, _ = model.predict(feats, deterministic=True)
        feats, *_ = wrapped.step(a)
        for _ in range(args.repeat):
            beta = policy.act(obs)
            obs, *_ = raw.step(beta)
        np.testing.assert_allclose(raw.unwrapped.state, wrapped.unwrapped.state, rtol=0, atol=1e-12)


def test_evaluate_command(trained, capsys):
    from agents.evaluate import main

    assert main([str(trained / "yaw" / "model.zip"), "--episodes", "2"]) == 0
    assert "steady RMS error" in capsys.readouterr().out


def test_compare_writes_table_csv_json_and_plots(trained, tmp_path):
    from benchmarks.compare import main

    out = tmp_path / "compare"
    assert main(["--out", str(out), "--draws", "1", "--fin-frequencies", "8", "--policies", "zero", "ppo",
                 "--models", str(trained), "--episode-duration", "21", "--workers", "1"]) == 0
    data = json.loads((out / "compare.json").read_text())
    episodes = data["episodes"]
    assert len(episodes) == 2 * 4 * 2  # 2 envs x (3 fixed + 1 draw) x 2 policies
    assert {e["policy"] for e in episodes} == {"zero", "ppo"}
    assert data["settings"]["git_commit"] and data["settings"]["env_kwargs"] == {"episode_duration": 21.0}
    # same draws for every policy: identical (seed, target, fin scale) sets
    by_policy = {p: sorted((e["env_id"], e["seed"], e["target"], e["fin_scale"]) for e in episodes if e["policy"] == p)
                 for p in ("zero", "ppo")}
    assert by_policy["zero"] == by_policy["ppo"]
    assert "| ppo |" in (out / "compare.md").read_text()
    assert len((out / "compare.csv").read_text().strip().splitlines()) == 1 + len(episodes)
    for png in ("rms_steady.png", "trajectories.png"):
        assert (out / png).stat().st_size > 1000
    assert not [p for p in os.listdir(out) if ".tmp" in p]


def test_staged_training_curve(trained, tmp_path):
    """A second stage continues the first (--init-model) and the staged curve plots both."""
    from agents.curves import plot_stages
    from agents.train import main

    first = trained / "yaw"
    second = tmp_path / "yaw2"
    main(["--env-id", "BAUVYaw-v0", "--total-timesteps", "512", "--n-envs", "1", "--n-steps", "256",
          "--batch-size", "64", "--n-epochs", "1", "--eval-freq", "256", "--n-eval-episodes", "1",
          "--episode-duration", "2.0", "--progress-bar", "false", "--reward-kind", "sqrt",
          "--init-model", str(first / "model.zip"), "--out", str(second)])
    rec1 = json.loads((first / "train.json").read_text())
    rec2 = json.loads((second / "train.json").read_text())
    assert rec2["timesteps"] > rec1["timesteps"]  # continued, not restarted
    (second / "stages").mkdir()
    shutil.copy(first / "train.json", second / "stages" / "stage1.json")
    shutil.copy(second / "train.json", second / "stages" / "stage2.json")
    png = plot_stages(str(second))
    assert os.path.getsize(png) > 1000
