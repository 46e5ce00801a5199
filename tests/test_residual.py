"""Residual RL (bauv_gym.residual): a = 0 is the base controller's own episode; the native VecEnv
equals DummyVecEnv over single residual envs; bad settings are refused."""

import math

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401
from baselines.residual_envs import base_design_arguments
from bauv_gym.residual import ResidualConfig, residual_angle

RESIDUAL_IDS = ("BAUVDiveResidualRL-v0", "BAUVYawResidualRL-v0", "BAUVDiveRealisticResidualRL-v0", "BAUVYawRealisticResidualRL-v0")


def _base_episode(raw_id, design, plane, seed, **kwargs):
    from baselines import make_controller
    from bauv_gym.evaluation import run_episode

    raw = gym.make(raw_id, observation="state", **kwargs)
    return run_episode(raw, make_controller("servo", raw, **base_design_arguments(design, plane)), seed=seed)


def _zero_action_run(env):
    """(per agent step: bias angle of its last control step, output, observed base angle; total env reward)."""
    obs, _ = env.reset(seed=4)
    rows, total, base = [], 0.0, env.unwrapped
    observed = [float(obs[-1])]
    while True:
        obs, _, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        total += info["env_reward"]
        rows.append((info["bias_angle"], float(base.state[base.spec_plane.output_index])))
        observed.append(float(obs[-1]))
        if terminated or truncated:
            return np.array(rows), np.array(observed), total, terminated


@pytest.mark.parametrize("env_id, raw_id, design, plane", [
    ("BAUVDiveResidualRL-v0", "BAUVDive-v0", "thesis", "dive"),
    ("BAUVYawRealisticResidualRL-v0", "BAUVYawRealistic-v0", "tuned-realistic", "yaw"),
    ("BAUVDiveRealisticResidualRL-v0", "BAUVDiveRealistic-v0", "tuned-realistic", "dive"),
])
def test_zero_action_is_the_base_controllers_episode(env_id, raw_id, design, plane):
    """With a = 0 every control step's bias angle, the output and the return are the base's alone on
    the raw env (repeat 1: each step; repeat 3, which does not divide the episode: every third step
    and the cut-short last one), and the observation's last feature is the base's next angle / base_scale."""
    traj = _base_episode(raw_id, design, plane, 4, episode_duration=6.0)
    steps = len(traj.t) - 1
    rows, observed, total, terminated = _zero_action_run(gym.make(env_id, repeat=1, episode_duration=6.0))
    assert not terminated and len(rows) == steps
    np.testing.assert_allclose(rows[:, 0], traj.beta[1:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rows[:, 1], traj.output[1:], rtol=0, atol=1e-9)
    assert total == pytest.approx(traj.episode_return, rel=0, abs=1e-9)
    scale = ResidualConfig(bias_limit=0.1).base_scale
    np.testing.assert_allclose(observed[:-1], np.clip(traj.beta[1:] / scale, -10, 10), rtol=0, atol=1e-6)

    rows, _, total, _ = _zero_action_run(gym.make(env_id, repeat=3, episode_duration=6.0))
    last = np.r_[np.arange(3, steps + 1, 3), [steps] if steps % 3 else []].astype(int)
    np.testing.assert_allclose(rows[:, 0], traj.beta[last], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rows[:, 1], traj.output[last], rtol=0, atol=1e-9)
    assert total == pytest.approx(traj.episode_return, rel=0, abs=1e-9)


def test_correction_is_added_and_clipped():
    beta = residual_angle(np.array([0.0, 1.2, -1.2]), np.array([[0.5], [1.0], [-3.0]]), 0.05, 1.22)
    np.testing.assert_allclose(beta[:, 0], [0.025, 1.22, -1.22], rtol=0, atol=1e-7)
    assert beta.shape == (3, 1) and beta.dtype == np.float32


@pytest.mark.parametrize("env_id, repeat, duration, steps, base_design, mid_repeat_ends", [
    ("BAUVDiveResidualRL-v0", 8, 4.0, 120, {"k": 0, "r": 100.0}, True),  # a slow base: the corrections push it out
    ("BAUVYawResidualRL-v0", 3, 3.0, 300, "thesis", False),  # the thesis base holds on against +-1 rad: truncations only
    ("BAUVDiveRealisticResidualRL-v0", 5, 4.0, 200, "tuned-realistic", True),
    ("BAUVYawRealisticResidualRL-v0", 8, 3.0, 150, "tuned-realistic", True)])
def test_vec_env_matches_dummy_vec_env(env_id, repeat, duration, steps, base_design, mid_repeat_ends):
    """BAUVVecEnv (the base as one batch) equals DummyVecEnv of single residual envs: obs, rewards,
    dones, terminal observations. Full corrections of one sign end episodes by termination (mid-repeat
    included), vehicle 0 (small actions) by truncation, so the base restarts vehicle by vehicle."""
    pytest.importorskip("stable_baselines3")
    from test_sb3_vecenv import _compare, _pair

    n = 4
    native, dummy = _pair(env_id, n, seed=3, repeat=repeat, episode_duration=duration, correction_limit=1.0,
                          base_design=base_design)
    assert native.observation_space == dummy.observation_space and native.base.policy.n == n
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, size=(steps, n, 1)).astype(np.float32)
    actions[:, 0] *= 0.02
    actions[:, 1:] = np.where(actions[:, 1:] > -0.5, 1.0, -1.0)
    dones, truncs, mid_repeat = _compare(native, dummy, actions)
    assert truncs >= 1 and (dones > truncs and mid_repeat >= 1) == mid_repeat_ends, (dones, truncs, mid_repeat)


def test_reset_where_resets_only_the_masked_columns():
    from baselines import make_controller

    env = gym.make("BAUVDive-v0", observation="state")
    batch = make_controller("servo", env, k=0).batch(3)
    batch.reset()
    obs = np.tile(env.reset(seed=0)[0], (3, 1))
    obs[:, 2] = [0.1, 0.2, 0.3]  # tracking errors
    for _ in range(4):
        batch.act(obs)
    before = batch._members[0].x_s.copy()
    batch.reset_where(np.array([False, True, False]))
    after = batch._members[0].x_s
    np.testing.assert_array_equal(after[:, [0, 2]], before[:, [0, 2]])
    assert np.all(after[:, 1] == 0) and np.all(before[:, 1] != 0)


@pytest.mark.parametrize("name, observation", [("servo", "state"), ("adaptive-dive", "output")])
def test_reset_where_restarts_exactly_the_masked_episodes(name, observation):
    """After reset_where, the masked episodes act as fresh ones and the others as if nothing happened
    (servo: one vectorised copy; adaptive-dive: one copy per episode)."""
    from baselines import make_controller

    envs = [gym.make("BAUVDive-v0", observation=observation) for _ in range(3)]
    controller = make_controller(name, envs[0])
    assert controller.vectorised == (name == "servo")
    rows = [env.reset(seed=seed)[0] for seed, env in enumerate(envs)]
    observations = [np.array(rows)]
    for _ in range(5):
        observations.append(np.array([env.step(np.zeros(1, dtype=np.float32))[0] for env in envs]))
    restarted, kept, fresh = (controller.batch(3) for _ in range(3))
    for batch in (restarted, kept, fresh):
        batch.reset()
    for obs in observations[:5]:
        restarted.act(obs)
        kept.act(obs)
    mask = np.array([False, True, False])
    restarted.reset_where(mask)
    after, continued, first = restarted.act(observations[5]), kept.act(observations[5]), fresh.act(observations[5])
    np.testing.assert_array_equal(after[~mask], continued[~mask])
    np.testing.assert_array_equal(after[mask], first[mask])
    assert after[1] != continued[1]  # the restart shows in the action


def test_reset_where_refuses_a_bad_mask():
    from baselines import make_controller

    batch = make_controller("servo", gym.make("BAUVDive-v0", observation="state"), k=0).batch(3)
    batch.reset()
    for mask in (np.array([True, False]), np.array([0, 1, 0])):
        with pytest.raises(ValueError, match=r"it must be a bool array of shape \(3,\)"):
            batch.reset_where(mask)


def test_reset_where_refuses_a_state_without_a_batch_axis():
    """A vectorised controller whose episode state is shared by the batch (a step counter) cannot restart one episode."""
    from baselines.base import Controller

    class Counter(Controller):
        name, planes, observation_mode, observes, vectorised = "counter", ("dive",), "state", "nothing", True

        def _design(self):
            pass

        def _reset(self):
            self.steps = 0
            self.last = np.zeros(self.batch_shape)

        def _act(self, obs):
            self.steps += 1
            return self.last

    batch = Counter(gym.make("BAUVDive-v0", observation="state")).batch(2)
    batch.reset()
    batch.reset_where(np.array([True, False]))  # nothing has moved yet: nothing to restart
    batch.act(np.zeros((2, 9)))
    with pytest.raises(ValueError, match="controller 'counter': its state 'steps' has no batch axis of 2"):
        batch.reset_where(np.array([True, False]))


@pytest.mark.parametrize("kwargs, message", [
    ({"correction_limit": 0.0}, "correction_limit=0.0 is not valid; it must lie in (0, 1.2217"),
    ({"correction_limit": 2.0}, "correction_limit=2.0 is not valid; it must lie in (0, 1.2217"),
    ({"correction_limit": True}, "correction_limit=True is not valid; it must lie in (0, 1.2217"),
    ({"correction_limit": np.True_}, "correction_limit=np.True_ is not valid; it must lie in (0, 1.2217"),
    ({"correction_limit": math.nan}, "correction_limit=nan is not valid; it must lie in (0, 1.2217"),
    ({"correction_limit": "wide"}, "correction_limit='wide' is not valid; it must lie in (0, 1.2217"),
    ({"base_scale": -1.0}, "base_scale=-1.0 is not valid; it must lie in (0, inf) rad"),
    ({"base_scale": 0}, "base_scale=0 is not valid; it must lie in (0, inf) rad"),
    ({"base_scale": math.inf}, "base_scale=inf is not valid; it must lie in (0, inf) rad"),
    ({"observe_base": "yes"}, "observe_base='yes' is not valid; it must be True or False"),
    ({"base_design": "best"}, "base_design='best' is not valid; choose one of ('thesis', 'tuned-nominal', 'tuned-realistic')"),
    ({"base_design": {"k": -1}}, "k=-1"),
    ({"repeat": 0}, "repeat=0 is not valid"),
    ({"observation": "output"}, "the RL view is built on observation='state'"),
])
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(ValueError) as err:
        gym.make("BAUVDiveResidualRL-v0", **kwargs)
    assert message in str(err.value)


def test_numeric_settings_are_kept_as_floats():
    config = gym.make("BAUVDiveResidualRL-v0", correction_limit=np.float32(0.04), base_scale=1).get_wrapper_attr("config")
    assert type(config.correction_limit) is float and config.correction_limit == float(np.float32(0.04))
    assert type(config.base_scale) is float and config.base_scale == 1.0


def test_ids_spaces_and_defaults():
    from bauv_gym.residual import CORRECTION_LIMITS

    for env_id in RESIDUAL_IDS:
        env = gym.make(env_id)
        wrapper = env.unwrapped
        config = env.get_wrapper_attr("config")
        realistic = "Realistic" in env_id
        assert config.correction_limit == CORRECTION_LIMITS[wrapper.spec_plane.name]
        assert config.base_design == ("tuned-realistic" if realistic else "thesis")
        assert env.action_space.shape == (1,) and env.observation_space.shape == ((9 if "Dive" in env_id else 8) + realistic + 1,)
    assert gym.make("BAUVDiveResidualRL-v0", observe_base=False).observation_space.shape == (9,)


def test_replays_on_the_raw_env_equal_the_residual_view(tmp_path):
    """agents.load_policy with model.predict (agents.evaluate, agents.trial) and with the float64 actor
    (benchmarks.compare, agents.validate; alone and batched) run a residual model on the raw env as the residual id runs it: same return
    as the id driven by model.predict, same bias angles, which differ from the base's alone."""
    pytest.importorskip("stable_baselines3")
    import json

    from stable_baselines3 import PPO

    from agents import load_policy
    from agents.loader import TrainedEnv, make_eval_env
    from bauv_gym.evaluation import run_episode, run_episodes

    env_id, short = "BAUVYawRealisticResidualRL-v0", {"episode_duration": 2.0}
    env = gym.make(env_id, **short)
    model = PPO("MlpPolicy", env, seed=0, n_steps=64, batch_size=32, n_epochs=1, device="cpu").learn(64)
    path = str(tmp_path / "model.zip")
    model.save(path)
    with open(tmp_path / "trial.json", "w") as fh:
        json.dump({"env_id": env_id, "algo": "ppo", "env_kwargs": short, "spec": {"seed": 0}}, fh)
    raw, _ = make_eval_env(TrainedEnv(env_id, dict(short)))
    reference = load_policy(path, raw, actor="sb3")
    seeds = [3, 4]
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        total = 0.0
        while True:
            obs, _, terminated, truncated, info = env.step(model.predict(obs, deterministic=True)[0])
            total += info["env_reward"]
            if terminated or truncated:
                break
        assert run_episode(raw, reference, seed=seed).episode_return == pytest.approx(total, rel=1e-9, abs=1e-12)
    expected = [run_episode(raw, reference, seed=s).fin_angle for s in seeds]
    base_alone = [_base_episode("BAUVYawRealistic-v0", "tuned-realistic", "yaw", s, **short).fin_angle for s in seeds]
    ours = load_policy(path, gym.make("BAUVYawRealistic-v0", observation="state", **short), actor="numpy")
    alone = [run_episode(gym.make("BAUVYawRealistic-v0", observation="state", **short), ours, seed=s).fin_angle for s in seeds]
    vector = gym.make_vec("BAUVYawRealistic-v0", num_envs=2, observation="state", **short)
    batched = run_episodes(vector, ours.batch(2), seeds, [None] * 2)
    for e, a, b, base in zip(expected, alone, batched, base_alone):
        assert np.abs(e - base).max() > 1e-4  # the correction acts
        np.testing.assert_allclose(a, e, atol=1e-6)
        np.testing.assert_allclose(b.fin_angle, e, atol=1e-6)


@pytest.mark.parametrize("action", [np.array([0.5, 0.9]), np.zeros((1, 2)), np.zeros(0)])
def test_a_mis_shaped_action_is_refused(action):
    env = gym.make("BAUVDiveResidualRL-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(1,\)") as raised:
        env.step(action)
    assert str(action.shape) in str(raised.value)
    env.step(np.array([0.5], dtype=np.float32))
