"""Hostile inputs to the envs (issue 12 defects 1, 2 and the env parts of 8): clean errors, clean ends."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401  (registration)
from bauv_gym.envs import BAUVYawEnv


def test_huge_linear_step_terminates_cleanly_with_the_vector_envs_reward():
    kwargs = {"model": "linear", "control_period": 500.0, "episode_duration": 1e4}
    single = gym.make("BAUVYaw-v0", **kwargs)
    single.reset(seed=0)
    with np.errstate(all="raise"):  # no floating-point error escapes the step either
        obs, reward, terminated, truncated, info = single.step(np.array([0.5], dtype=np.float32))
    assert terminated and not truncated and np.all(np.isfinite(obs)) and math.isfinite(reward)
    vector = gym.make_vec("BAUVYaw-v0", num_envs=1, **kwargs)
    vector.reset(seed=0)
    _, vector_reward, vector_terminated, _, _ = vector.step(np.array([[0.5]], dtype=np.float32))
    assert vector_terminated[0] and reward == pytest.approx(float(vector_reward[0]), rel=1e-12)
    assert single.unwrapped.time == 500.0  # one step, once


def test_huge_initial_state_is_refused_not_an_overflow():
    env = gym.make("BAUVYaw-v0", observation="state")
    with pytest.raises(ValueError, match="envelope"):
        env.reset(seed=0, options={"initial_state": [0, 0, 1e160, 0, 0]})


def test_a_refused_action_changes_nothing():
    env = BAUVYawEnv(observation="state", realism="realistic")
    env.reset(seed=0)
    env.step(np.array([0.1], dtype=np.float32))
    before = (env.state, env.time, env._clipped_actions, env._actuator.delay_line.copy(), env._current)
    for bad in (np.array([np.nan]), np.array([1.0, 2.0]), "0.1", np.array([1j]), np.array([True])):
        with pytest.raises(ValueError):
            env.step(bad)
    after = (env.state, env.time, env._clipped_actions, env._actuator.delay_line, env._current)
    np.testing.assert_array_equal(before[0], after[0])
    assert before[1:3] == after[1:3] and before[4] == after[4]
    np.testing.assert_array_equal(before[3], after[3])


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"target_range": 1.0}, "target_range"),
        ({"target_range": (1.0, 2.0, 3.0)}, "target_range"),
        ({"target_range": (500.0, 600.0)}, "envelope"),
        ({"substeps": float("nan")}, "substeps"),
        ({"substeps": True}, "substeps"),
        ({"max_bias_angle": 4.0}, "max_bias_angle"),
        ({"fin_frequency": 1e6}, "fin_frequency"),
        ({"episode_duration": 1e9}, "episode_duration"),
        ({"observation": ["state"]}, "observation"),
    ],
)
def test_bad_constructor_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("BAUVDive-v0", **kwargs)


def test_targets_outside_the_envelope_never_misreport():
    env = gym.make("BAUVDive-v0")
    for target in (150.0, 1e6, -101.0):
        with pytest.raises(ValueError, match=r"\|z\| <= 100"):
            env.reset(seed=0, options={"target": target})
    obs, info = env.reset(seed=0, options={"target": 99.0})
    assert obs[0] - obs[1] == pytest.approx(obs[2]) and info["target"] == 99.0


def test_bad_reset_options_and_stepping_before_reset():
    env = gym.make("BAUVDive-v0")
    with pytest.raises(ValueError, match="options"):
        env.reset(seed=0, options="target")
    with pytest.raises(RuntimeError, match="reset"):
        gym.make("BAUVDive-v0").unwrapped.step(np.array([0.0], dtype=np.float32))
    with pytest.raises(ValueError, match="target"):
        env.reset(seed=0, options={"target": "deep"})
    with pytest.raises(ValueError, match="initial_state"):
        env.reset(seed=0, options={"initial_state": "rest"})


@pytest.mark.parametrize("action", [0.1, np.zeros((4, 2)), np.zeros(3), np.array(["a"] * 8), np.zeros(8, dtype=complex), np.zeros(8, dtype=bool)])
def test_vector_actions_must_be_one_real_angle_per_env(action):
    env = gym.make_vec("BAUVDive-v0", num_envs=8)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        env.step(action)


@pytest.mark.parametrize("seed", [1.5, "3", [0, 1], -1, True, [0, "1", 2]])
def test_vector_seeds_must_be_integers(seed):
    env = gym.make_vec("BAUVDive-v0", num_envs=3)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=seed)


def test_vector_options_must_be_a_dict():
    env = gym.make_vec("BAUVDive-v0", num_envs=3)
    with pytest.raises(ValueError, match="options"):
        env.reset(seed=0, options="target")
