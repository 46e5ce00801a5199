"""agents.evaluate on any SB3 zip: the RL view replayed on the raw env, the env id from --env-id or a record."""

import json
import math
import re

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

SHORT = {"episode_duration": 2.0}


def _train(algo: str, env_id: str, path, steps: int = 128, **kwargs):
    import gymnasium as gym

    import bauv_gym  # noqa: F401
    from agents.loader import algorithm_class, policy_name

    on_policy = {"n_steps": 64, "batch_size": 32, "n_epochs": 2}
    extra = {"ppo": on_policy, "ppo_lstm": on_policy, "a2c": {"n_steps": 8}}.get(algo, {"learning_starts": 10})
    env = gym.make(env_id, **SHORT, **kwargs)
    model = algorithm_class(algo)(policy_name(algo), env, seed=0, device="cpu", **extra).learn(steps)
    model.save(str(path))
    return model, env


def _rl_view_rollout(model, env, seed: int) -> tuple[float, int]:
    """The raw env's return and control steps of one episode on the RL id itself, actions from predict."""
    obs, _ = env.reset(seed=seed)
    total, steps, state, start = 0.0, 0, None, True
    while True:
        action, state = model.predict(obs, state=state, episode_start=np.array([start]), deterministic=True)
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        total, steps = total + info["env_reward"], steps + info["env_steps"]
        if terminated or truncated:
            return total, steps


@pytest.mark.parametrize("algo, env_id, kwargs", [("sac", "BAUVYawRL-v0", {}), ("ppo", "BAUVDiveRealisticRL-v0", {}),
                                                  ("ppo_lstm", "BAUVDiveRL-v0", {}),
                                                  ("sac", "BAUVDiveRL-v0", {"observe_position": False})])
def test_sb3_policy_on_the_raw_env_replays_the_rl_view(tmp_path, algo, env_id, kwargs):
    """Same seed: the raw env's return and episode length under agents.load_policy equal those of the RL id
    driven by model.predict (features, error integral, repeat, applied angle on the realistic id,
    the LSTM state of RecurrentPPO, the shift-invariant features)."""
    if algo == "ppo_lstm":
        pytest.importorskip("sb3_contrib")
    from agents import load_policy
    from agents.loader import TrainedEnv, algorithm_of, make_eval_env
    from bauv_gym.evaluation import run_episode

    path = tmp_path / f"{algo}.zip"
    model, env = _train(algo, env_id, path, **kwargs)
    assert algorithm_of(str(path)) == algo
    trained = TrainedEnv(env_id, dict(SHORT, **kwargs))
    raw, config = make_eval_env(trained)
    policy = load_policy(str(path), raw, record=trained, actor="sb3")
    for seed in (3, 4):
        expected, steps = _rl_view_rollout(model, env, seed)
        traj = run_episode(raw, policy, seed=seed)
        assert len(traj.t) - 1 == steps
        assert traj.episode_return == pytest.approx(expected, rel=1e-9, abs=1e-12)
        assert np.all(np.abs(traj.beta[1:]) <= config.bias_limit + 1e-7)


def test_a_model_of_a_raw_id_acts_on_the_raw_observation(tmp_path):
    """No RL view: agents.load_policy passes the raw observation through and commands the bias angle itself,
    with model.predict and with the float64 actor."""
    from agents import load_policy
    from agents.loader import TrainedEnv, make_eval_env
    from bauv_gym.evaluation import run_episode

    model, env = _train("ppo", "BAUVYaw-v0", tmp_path / "raw.zip", steps=64)
    raw, config = make_eval_env(TrainedEnv("BAUVYaw-v0", dict(SHORT)))
    assert config is None and raw.observation_mode == "output"
    policy = load_policy(str(tmp_path / "raw.zip"), raw, actor="sb3")
    obs, _ = env.reset(seed=2)
    total, betas = 0.0, []
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        betas.append(info["bias_angle"])
        if terminated or truncated:
            break
    traj = run_episode(raw, policy, seed=2)
    assert traj.episode_return == pytest.approx(total, rel=1e-9)
    assert np.allclose(traj.beta[1:], betas)
    float64 = run_episode(raw, load_policy(str(tmp_path / "raw.zip"), raw, actor="numpy"), seed=2)
    np.testing.assert_allclose(float64.beta, traj.beta, rtol=0, atol=1e-6)


def test_algorithm_is_read_from_the_zip(tmp_path):
    from agents.loader import algorithm_of

    for algo in ("a2c", "td3"):
        _train(algo, "BAUVYawRL-v0", tmp_path / f"{algo}.zip", steps=16)
        assert algorithm_of(str(tmp_path / f"{algo}.zip")) == algo
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a stable-baselines3 model zip"):
        algorithm_of(str(tmp_path / "junk.zip"))


def _episode_returns(out: str) -> list[float]:
    return [float(m.group(1)) for m in re.finditer(r"^episode \d+: .*?return (\S+),", out, re.M)]


def test_evaluate_command_scores_any_zip(tmp_path, capsys):
    """--env-id for a bare zip; a trial.json record gives the id and env kwargs; the printed returns
    and the --json record are the raw env's under agents.load_policy."""
    from agents.evaluate import main
    from agents import load_policy
    from agents.loader import TrainedEnv, make_eval_env
    from bauv_gym.evaluation import run_episode

    run = tmp_path / "run"
    run.mkdir()
    _train("sac", "BAUVYawRL-v0", run / "model.zip")
    bare = tmp_path / "bare.zip"
    bare.write_bytes((run / "model.zip").read_bytes())

    with pytest.raises(SystemExit) as exit_info:  # no record, no --env-id
        main([str(bare), "--episodes", "1"])
    assert exit_info.value.code == 2
    assert "pass --env-id" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # not an id
        main([str(bare), "--env-id", "BAUVNope-v0"])
    assert "not registered" in capsys.readouterr().err

    (run / "trial.json").write_text(json.dumps({"env_id": "BAUVYawRL-v0", "env_kwargs": SHORT, "algo": "sac"}))
    with pytest.raises(SystemExit):  # a record and another --env-id
        main([str(run / "model.zip"), "--env-id", "BAUVDiveRL-v0"])
    assert "differs from 'BAUVYawRL-v0'" in capsys.readouterr().err

    record = tmp_path / "eval.json"
    assert main([str(run / "model.zip"), "--episodes", "2", "--seed", "7", "--json", str(record)]) == 0
    printed = _episode_returns(capsys.readouterr().out)
    raw, config = make_eval_env(TrainedEnv("BAUVYawRL-v0", dict(SHORT)), fin_frequency=8.0)
    assert raw.episode_duration == 2.0  # the record's env kwargs applied
    policy = load_policy(str(run / "model.zip"), raw, actor="sb3")
    expected = [run_episode(raw, policy, seed=s).episode_return for s in (7, 8)]
    assert printed == pytest.approx(expected, rel=1e-3)
    saved = json.loads(record.read_text())
    assert saved["seeds"] == [7, 8] and [r["return"] for r in saved["episodes"]] == pytest.approx(expected, rel=1e-9)
    assert saved["mean"]["return"] == pytest.approx(np.mean(expected))
    assert not math.isnan(saved["mean"]["failed"])
    # an existing --json is refused before any episode, and kept; --force replaces it
    with pytest.raises(SystemExit) as stop:
        main([str(run / "model.zip"), "--episodes", "2", "--seed", "9", "--json", str(record)])
    assert stop.value.code == 2 and "exists; pass --force to replace it" in capsys.readouterr().err
    assert json.loads(record.read_text())["seeds"] == [7, 8]
    assert main([str(run / "model.zip"), "--episodes", "1", "--seed", "9", "--json", str(record), "--force"]) == 0
    assert json.loads(record.read_text())["seeds"] == [9]
    capsys.readouterr()  # that run's printout

    # a bare zip with --env-id runs the id's default 60 s episodes
    assert main([str(bare), "--env-id", "BAUVYawRL-v0", "--episodes", "1", "--seed", "7"]) == 0
    assert len(_episode_returns(capsys.readouterr().out)) == 1


def test_observation_shape_mismatch_is_an_error(tmp_path):
    from agents import load_policy
    from agents.loader import TrainedEnv, make_eval_env

    _train("sac", "BAUVYawRL-v0", tmp_path / "yaw.zip", steps=16)
    raw, _ = make_eval_env(TrainedEnv("BAUVDiveRL-v0"))  # 9 features; the yaw model expects 8
    with pytest.raises(ValueError, match="expects observations of shape"):
        load_policy(str(tmp_path / "yaw.zip"), raw, record=TrainedEnv("BAUVDiveRL-v0"))
    with pytest.raises(ValueError, match="actor='nope' is not valid"):
        load_policy(str(tmp_path / "yaw.zip"), raw, actor="nope")


def test_a_raw_id_model_with_normalised_observations_sees_them_normalised(tmp_path):
    """A raw-id model trained under VecNormalize(norm_obs=True): agents.load_policy feeds it the observation
    normalised with the saved statistics, as training did (the same actions as predict on
    VecNormalize.normalize_obs of the raw observation)."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import bauv_gym  # noqa: F401
    from agents import load_policy
    from agents.loader import TrainedEnv, make_eval_env
    from bauv_gym.evaluation import run_episode

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("BAUVYaw-v0", **SHORT)]), norm_obs=True, norm_reward=False)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", n_steps=64, batch_size=32, n_epochs=2).learn(128)
    model.save(str(tmp_path / "norm.zip"))
    venv.save(str(tmp_path / "vecnormalize.pkl"))
    assert np.any(np.abs(venv.obs_rms.mean) > 1e-2)  # statistics that move the observation
    trained = TrainedEnv("BAUVYaw-v0", dict(SHORT), vecnormalize=str(tmp_path / "vecnormalize.pkl"))
    raw, _ = make_eval_env(trained)
    policy = load_policy(str(tmp_path / "norm.zip"), raw, record=trained, actor="sb3")
    env = gym.make("BAUVYaw-v0", **SHORT)
    obs, _ = env.reset(seed=2)
    betas = []
    while True:
        action, _ = model.predict(venv.normalize_obs(obs.astype(np.float32)), deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        betas.append(info["bias_angle"])
        if terminated or truncated:
            break
    traj = run_episode(raw, policy, seed=2)
    assert np.allclose(traj.beta[1:], betas)
