"""Scripts on a tiny budget: PPO training, model evaluation, and the comparison benchmark."""

import json
import math
import os
import re
import shutil

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    from agents.train import main

    models = tmp_path_factory.mktemp("models")
    with pytest.MonkeyPatch.context() as patch:
        # the SubprocVecEnv children are fresh processes: the numpy path spares each a kernel compile for 1024 steps
        patch.setenv("BAUV_GYM_DISABLE_JIT", "1")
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
    """The evaluation policy sees the training wrapper's features bit for bit and acts as SB3's
    predict does (to float32 precision: the policy runs the network in float64, agents.loader.NumpyActor)."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    from agents import load_policy
    from agents.train import Args, make_agent_env
    from bauv_gym.wrappers import bias_angle

    path = str(trained / "dive" / "model.zip")
    model = PPO.load(path, device="cpu")
    args = Args(episode_duration=2.0)
    wrapped = make_agent_env("BAUVDive-v0", args, 8.0)
    feats, _ = wrapped.reset(seed=4)
    raw = gym.make("BAUVDive-v0", observation="state", episode_duration=2.0)
    policy = load_policy(path, raw)
    obs, _ = raw.reset(seed=4)
    policy.reset()
    for _ in range(10):
        a, _ = model.predict(feats, deterministic=True)
        beta_sb3 = bias_angle(a, args.bias_limit)[0]  # as the training wrapper converts it
        for i in range(args.repeat):
            beta = policy.act(obs)
            if i == 0:
                np.testing.assert_array_equal(policy._replay.features(np.asarray(obs, dtype=np.float32)), feats)
                np.testing.assert_allclose(beta, beta_sb3, rtol=0, atol=1e-6)
            obs, *_ = raw.step(np.array([beta_sb3]))  # both envs take SB3's action: the same episode
        feats, *_ = wrapped.step(a)
        np.testing.assert_allclose(raw.unwrapped.state, wrapped.unwrapped.state, rtol=0, atol=1e-12)


def _episode_lines(out):
    """(return, steady RMS, failed) from the command's per-episode lines."""
    rows = []
    for line in out.splitlines():
        m = re.match(r"episode \d+: .*return (\S+), steady RMS error (\S+), reached 5 % (\w+), failed (\w+)", line)
        if m:
            rows.append((float(m.group(1)), float(m.group(2)), m.group(4) == "True"))
    return rows


def _rollout(env, policy, seed):
    """An episode by hand: (return, RMS of the tracking error over the last 20 s or nan, terminated)."""
    obs, info = env.reset(seed=seed)
    policy.reset()
    total, errors = 0.0, []
    while True:
        obs, r, term, trunc, info = env.step(policy.act(obs))
        total += r
        if info["time"] >= 40.0 - 1e-9:
            errors.append(info["tracking_error"])
        if term or trunc:
            break
    steady = float(np.sqrt(np.mean(np.square(errors)))) if not term else float("nan")
    return total, steady, term


def test_evaluate_command(trained, capsys, monkeypatch):
    """Its printed returns and steady RMS errors are those of the episodes it ran (nan only when the
    episode failed), for the tiny PPO model and for a policy that completes its episodes."""
    import gymnasium as gym

    import agents.loader
    from agents.evaluate import main
    from baselines import make_controller

    path = str(trained / "yaw" / "model.zip")
    assert main([path, "--episodes", "2"]) == 0
    rows = _episode_lines(capsys.readouterr().out)
    assert len(rows) == 2
    env = gym.make("BAUVYaw-v0", observation="state")
    policy = agents.loader.load_policy(path, env)
    for seed, (ret, steady, failed) in enumerate(rows):
        exp_ret, exp_steady, exp_failed = _rollout(env, policy, seed)
        assert ret == pytest.approx(exp_ret, rel=1e-3) and failed == exp_failed
        assert math.isnan(steady) == failed
        if not failed:
            assert steady == pytest.approx(exp_steady, rel=1e-3)

    # the tiny model fails its 60 s episodes; the servoregulator completes them, so the steady RMS is a number
    monkeypatch.setattr(agents.loader, "load_policy", lambda path, env, **_: make_controller("servo", env))
    assert main([path, "--episodes", "1", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    (ret, steady, failed), = _episode_lines(out)
    exp_ret, exp_steady, exp_failed = _rollout(env, make_controller("servo", env), 3)
    assert not failed and not exp_failed
    assert steady == pytest.approx(exp_steady, rel=1e-3) and ret == pytest.approx(exp_ret, rel=1e-3)
    assert math.isfinite(steady) and "rms_error_steady: mean nan" not in out


def test_compare_writes_table_csv_json_and_plots(tmp_path):
    from test_compare_seeds import write_seed_folder

    from agents.policy_table import MODEL_DIRS
    from benchmarks.compare import main

    models = tmp_path / "models"
    for env_id, sub in MODEL_DIRS.items():  # the `ppo` row is a multi-seed agent (agents/recipes/*-seeds.json): one seed here
        write_seed_folder(str(models / sub), seeds=(0,), shipped=0, env_id=env_id.replace("-v0", "RL-v0"))
    out = tmp_path / "compare"
    assert main(["--out", str(out), "--track", "nominal", "--draws", "1", "--fin-frequencies", "8", "--policies", "zero", "ppo",
                 "--models", str(models), "--episode-duration", "21", "--workers", "1"]) == 0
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
