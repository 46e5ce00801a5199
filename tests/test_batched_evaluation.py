"""The batched driver (`run_episodes` on the native vector env, `Controller.batch`) against the
single-env driver (`run_episode`): the same cases give the same trajectories and metrics."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401
from baselines import make_controller
from bauv_gym.evaluation import effort_metrics, episode_metrics, run_episode, run_episodes

DURATION = 4.0  # s: 512 steps at 8 Hz fins
SEEDS = [3, 4, 5, 6]
OPTIONS = {
    "BAUVDive-v0": [None, {"target": -1.5}, {"fin_scale": np.full((9, 4), 0.8)}, {"initial_state": (0.0, 0.0, 0.5, 0.0)}],
    "BAUVYaw-v0": [None, {"target": math.radians(-10.0)}, {"fin_scale": 1.2}, {"initial_state": (0.0, 0.1, 0.0, 0.0, 0.0)}],
}
# the shipped (median) seed of benchmarks.compare's `ppo` row (agents/recipes/{dive,yaw}-seeds.json), run as it runs them
MODELS = {"BAUVDive-v0": "agents/models/dive/model.zip", "BAUVYaw-v0": "agents/models/yaw/model.zip"}


def _policy(name: str, env, design: dict):
    if name == "ppo":
        from agents import load_policy

        return load_policy(MODELS[env.unwrapped.spec.id], env)
    return make_controller(name, env, **design)


def _agents_train_model(folder) -> str:
    """An untrained PPO of agents.train's agent view with the train.json fields agents.load_policy reads."""
    import json

    from stable_baselines3 import PPO

    from agents.train import Args, make_agent_env

    args = Args(episode_duration=2.0)
    path = str(folder / "model.zip")
    PPO("MlpPolicy", make_agent_env("BAUVDive-v0", args, 8.0), n_steps=32, batch_size=32, device="cpu").save(path)
    (folder / "train.json").write_text(json.dumps({"args": {"repeat": args.repeat, "bias_limit": args.bias_limit}}))
    return path


def _metrics(traj, base) -> dict:
    return {**episode_metrics(traj, base.spec_plane.name, base.control_period, base.episode_duration),
            **effort_metrics(traj, base.control_period, base.fin_frequency, base.episode_duration)}


def _both_drivers(env_id: str, name: str, design: dict, mode: str, **kwargs):
    env = gym.make(env_id, observation=mode, episode_duration=DURATION, **kwargs)
    policy = _policy(name, env, design)
    options = OPTIONS[env_id]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        singles = [run_episode(env, policy, seed=s, options=o) for s, o in zip(SEEDS, options)]
        vector_env = gym.make_vec(env_id, num_envs=len(SEEDS), observation=mode, episode_duration=DURATION, **kwargs)
        batched = run_episodes(vector_env, policy, SEEDS, options)
    return env.unwrapped, singles, batched


CASES = [
    ("BAUVDive-v0", "zero", {}, "output"),
    ("BAUVDive-v0", "servo", {"k": 0}, "state"),
    ("BAUVDive-v0", "servo", {"k": 2}, "state"),
    ("BAUVDive-v0", "adaptive-dive", {}, "output"),
    ("BAUVDive-v0", "ppo", {}, "state"),
    ("BAUVYaw-v0", "servo", {"k": 2}, "state"),
    ("BAUVYaw-v0", "adaptive-yaw", {}, "state"),
    ("BAUVYaw-v0", "ppo", {}, "state"),
]


@pytest.mark.parametrize("realism", [None, "realistic"])
@pytest.mark.parametrize("env_id,name,design,mode", CASES)
def test_batched_driver_gives_the_single_env_metrics(env_id, name, design, mode, realism):
    kwargs = {} if realism is None else {"realism": realism}
    base, singles, batched = _both_drivers(env_id, name, design, mode, **kwargs)
    for single, batch in zip(singles, batched):
        assert batch.t.shape == single.t.shape  # the same episode length, early ends included
        np.testing.assert_allclose(batch.state, single.state, rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.fin_angle, single.fin_angle, rtol=0, atol=1e-12)
        a, b = _metrics(single, base), _metrics(batch, base)
        assert a.keys() == b.keys()
        for key in a:
            assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-9, nan_ok=True), key
        assert (batch.terminated, batch.target) == (single.terminated, single.target)


def test_batch_with_early_ends_keeps_each_episode_apart():
    """Realistic dive servo k=2 loses some vehicles within seconds: the others run on unchanged."""
    base, singles, batched = _both_drivers("BAUVDive-v0", "servo", {"k": 2}, "state", realism="realistic")
    lengths = {traj.t.size for traj in singles}
    assert len(lengths) > 1 or any(t.terminated for t in singles), "the case must mix early ends and full episodes"
    assert [t.t.size for t in batched] == [t.t.size for t in singles]
    assert [t.episode_return for t in batched] == pytest.approx([t.episode_return for t in singles], rel=1e-12)


def test_batch_policy_checks_its_input(tmp_path):
    env = gym.make("BAUVDive-v0", observation="state")
    batch = make_controller("servo", env, k=0).batch(3)
    with pytest.raises(ValueError, match=r"shape \(3, 9\)"):
        batch.act(np.zeros((2, 9)))
    with pytest.raises(ValueError, match="n=0"):
        make_controller("servo", env, k=0).batch(0)
    from agents import load_policy

    with pytest.raises(ValueError, match="n=0"):
        load_policy(_agents_train_model(tmp_path), env).batch(0)  # a vectorised batch, the same check
    with pytest.raises(ValueError, match="3 seeds and 3 options for a vector env of num_envs=2"):
        run_episodes(gym.make_vec("BAUVDive-v0", num_envs=2, observation="state"), make_controller("servo", env, k=0),
                     [1, 2, 3], [None] * 3)


def test_numpy_actor_matches_sb3_predict():
    """The float64 network of agents.load_policy gives SB3's deterministic action to float32 precision."""
    from stable_baselines3 import PPO

    from agents.loader import NumpyActor

    model = PPO.load(MODELS["BAUVDive-v0"], device="cpu")
    actor = NumpyActor.of(model)
    features = np.random.default_rng(0).uniform(-3, 3, size=(64, model.observation_space.shape[0])).astype(np.float32)
    expected, _ = model.predict(features, deterministic=True)
    got = actor(features)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(actor(features[:1]), actor(features)[:1])  # one row alone = in a batch
