"""The default envs keep the numbers they had before the realism layer (a stored trajectory).

tests/data/default_trajectories.npz was written by tests/data/make_default_trajectories.py (with
`replay` below) at commit 7b58800, before any realism feature existed; every feature is off by
default, so the default envs must reproduce it bit for bit.
"""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401  (registration)

STORED = os.path.join(os.path.dirname(__file__), "data", "default_trajectories.npz")


def replay(env_id: str, observation: str) -> dict[str, np.ndarray]:
    """600 steps of a fixed smooth action sequence from reset(seed=123): observations, rewards, info and final state."""
    env = gym.make(env_id, observation=observation)
    obs, _ = env.reset(seed=123)
    rows, rewards, infos = [obs], [], []
    for k in range(600):
        action = np.array([0.15 * np.sin(0.05 * k) + 0.05 * np.cos(0.31 * k)], dtype=np.float32)
        obs, reward, terminated, _, info = env.step(action)
        assert not terminated
        rows.append(obs)
        rewards.append(reward)
        infos.append((info["fin_force"], info["fin_moment"], info["tracking_error"]))
    key = f"{env_id}_{observation}"
    return {key + "_obs": np.array(rows), key + "_reward": np.array(rewards), key + "_info": np.array(infos),
            key + "_state": env.unwrapped.state}


@pytest.mark.parametrize("observation", ["output", "state"])
@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_default_env_reproduces_stored_trajectory(env_id, observation):
    stored = np.load(STORED)
    for name, value in replay(env_id, observation).items():
        np.testing.assert_array_equal(value, stored[name], err_msg=name)
