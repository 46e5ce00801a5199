"""The default envs keep their numbers: a stored trajectory of each, compared with a stated tolerance.

tests/data/default_trajectories.npz holds 600 steps of each default env under a fixed action sequence, written by
tests/data/make_default_trajectories.py; default_trajectories.json beside it records the versions and the CPU that
wrote it. The sums on the stepping path run in a fixed order (bauv_gym.ordered), but libm's sin, cos and exp may
still differ in the last bit between machines, so the comparison is relative 1e-10 (1e-6 for the float32 observations): a last-bit difference stays
near 1e-13 over 600 steps, while a change of 1e-6 in one parameter moves the trajectory by far more (the negative
control). Bit-for-bit equality is checked only between two runs on one machine (test_rerun_is_bit_identical).
"""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401  (registration)

pytestmark = pytest.mark.portable

STORED = os.path.join(os.path.dirname(__file__), "data", "default_trajectories.npz")
RTOL = 1e-10  # relative, per element, of the float64 arrays (rewards, info, final state)
RTOL_FLOAT32 = 1e-6  # the float32 observations: a last-bit change of the float64 state can flip one float32 rounding
ATOL_FRACTION = 1e-12  # absolute floor, as a fraction of the array's largest magnitude (for elements near zero)


def replay(env_id: str, observation: str, **env_kwargs) -> dict[str, np.ndarray]:
    """600 steps of a fixed smooth action sequence from reset(seed=123): observations, rewards, info and final state."""
    env = gym.make(env_id, observation=observation, **env_kwargs)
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


def assert_matches_stored(replayed: dict[str, np.ndarray]) -> None:
    with np.load(STORED) as stored:
        for name, value in replayed.items():
            expected = stored[name]
            atol = ATOL_FRACTION * float(np.max(np.abs(expected)))
            rtol = RTOL_FLOAT32 if expected.dtype == np.float32 else RTOL
            np.testing.assert_allclose(value, expected, rtol=rtol, atol=atol, err_msg=name)


@pytest.mark.parametrize("observation", ["output", "state"])
@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_default_env_reproduces_stored_trajectory(env_id, observation):
    assert_matches_stored(replay(env_id, observation))


@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_negative_control_a_1e6_change_of_one_parameter_fails(env_id):
    # fin_uncertainty scales the fin draw: 0.25 -> 0.25 (1 + 1e-6) moves every fin force by about 1e-7 relative
    perturbed = replay(env_id, "state", fin_uncertainty=0.25 * (1.0 + 1e-6))
    with pytest.raises(AssertionError):
        assert_matches_stored(perturbed)


@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_rerun_is_bit_identical(env_id):
    first, second = replay(env_id, "state"), replay(env_id, "state")
    for name in first:
        np.testing.assert_array_equal(first[name], second[name], err_msg=name)
