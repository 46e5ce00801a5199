"""The default envs keep the numbers they had before the realism layer (a stored trajectory).

tests/data/default_trajectories.npz was written by tests/data/make_default_trajectories.py at
commit 7b58800 (before any realism feature existed); every feature is off by default, so the
default envs must reproduce it bit for bit.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401  (registration)

STORED = np.load(__file__.replace("test_default_unchanged.py", "data/default_trajectories.npz"))


@pytest.mark.parametrize("observation", ["output", "state"])
@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_default_env_reproduces_stored_trajectory(env_id, observation):
    key = f"{env_id}_{observation}"
    env = gym.make(env_id, observation=observation)
    obs, _ = env.reset(seed=123)
    rows, rewards, infos = [obs], [], []
    for k in range(600):
        action = np.array([0.15 * np.sin(0.05 * k) + 0.05 * np.cos(0.31 * k)], dtype=np.float32)
        obs, reward, _, _, info = env.step(action)
        rows.append(obs)
        rewards.append(reward)
        infos.append((info["fin_force"], info["fin_moment"], info["tracking_error"]))
    np.testing.assert_array_equal(np.array(rows), STORED[key + "_obs"])
    np.testing.assert_array_equal(np.array(rewards), STORED[key + "_reward"])
    np.testing.assert_array_equal(np.array(infos), STORED[key + "_info"])
    np.testing.assert_array_equal(env.unwrapped.state, STORED[key + "_state"])
