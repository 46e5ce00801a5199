"""bauv_gym.task: the shared end of a control step and the reward, against typed-out arithmetic, not calls into the library.

end_of_step is what both envs and the vector env call after RK4: termination, reward and the terminated state made finite,
per vehicle. The reward is the formula documented in the envs' "Rewards" section:

    r = -T_c [min((e / e_s)^2, 100) + 0.01 (beta / beta_max)^2],  minus 100 (t_end - t) on termination,

e_s = 0.5 m (dive) / 0.05 rad (yaw), beta_max = 70 deg, T_c = 1 / (16 f) by default.
"""

import math

import gymnasium as gym
import numpy as np
import pytest

from bauv_gym.envs import RewardParams, ScalarOps, step_reward
from bauv_gym.task import HUGE_STATE, all_finite, end_of_step, square


BETA_MAX = math.radians(70.0)
P_8HZ = RewardParams(error_scale=0.5, max_bias_angle=BETA_MAX, control_period=1 / 128, episode_duration=60.0)  # the envs' defaults (the task tests below use their own P)

CASES = [
    # (error, finite, terminated, beta, time, expected)
    (0.1, True, False, 0.0, 1.0, -(0.04) / 128),  # (0.1 / 0.5)^2 = 0.04
    (0.1, True, False, BETA_MAX / 2, 1.0, -(0.04 + 0.01 * 0.25) / 128),  # effort 0.01 * 0.5^2
    (-0.25, True, False, -BETA_MAX, 3.0, -(0.25 + 0.01) / 128),  # sign of e and beta does not matter
    (0.0, True, False, BETA_MAX, 0.5, -0.01 / 128),  # effort alone
    (4.0, True, False, 0.0, 2.0, -64.0 / 128),  # (4 / 0.5)^2 = 64, below the cap
    (6.0, True, False, 0.0, 2.0, -100.0 / 128),  # 144 capped at 100
    (0.1, False, True, 0.0, 10.0, -100.0 / 128 - 100.0 * 50.0),  # not finite: capped cost, + penalty
    (0.1, True, True, BETA_MAX / 2, 10.0, -(0.04 + 0.0025) / 128 - 5000.0),  # termination at 10 s of 60
    (0.1, True, True, 0.0, 59.5, -0.04 / 128 - 50.0),  # 0.5 s left
    (0.1, True, True, 0.0, 61.0, -0.04 / 128),  # past t_end: no negative penalty
]


@pytest.mark.parametrize("error, finite, terminated, beta, time, expected", CASES)
@pytest.mark.parametrize("xp", [np, ScalarOps], ids=["numpy", "scalar"])
def test_step_reward_exact_values(error, finite, terminated, beta, time, expected, xp):
    got = float(step_reward(error, finite, terminated, beta, time, P_8HZ, xp))
    assert got == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_step_reward_batched_equals_the_scalar_cases():
    cols = list(zip(*CASES))
    got = step_reward(*(np.array(c) for c in cols[:5]), P_8HZ, np)
    np.testing.assert_allclose(got, cols[5], rtol=1e-12, atol=1e-15)


def test_documented_scales_of_both_envs():
    for env_id, e_s in (("BAUVDive-v0", 0.5), ("BAUVYaw-v0", 0.05)):
        env = gym.make(env_id).unwrapped
        assert env._reward_params == RewardParams(e_s, BETA_MAX, 1 / 128, 60.0)


@pytest.mark.parametrize("env_id, out, e_s", [("BAUVDive-v0", 2, 0.5), ("BAUVYaw-v0", 2, 0.05)])
def test_one_env_step_reward(env_id, out, e_s):
    """First step from x(0) = 0: the reward from the state the env reached, the G_c reference
    at T_c (independent closed form in tests/helpers.py) and the applied beta."""
    from helpers import g_c_step_closed_form

    env = gym.make(env_id)
    env.reset(seed=0, options={"target": 0.4, "fin_scale": 1.0})
    beta = 0.3
    _, reward, terminated, truncated, info = env.step(np.array([beta], dtype=np.float32))
    assert not (terminated or truncated)
    T = 1 / 128
    error = env.unwrapped.state[out] - 0.4 * g_c_step_closed_form(T)
    beta32 = float(np.float32(beta))
    expected = -T * ((error / e_s) ** 2 + 0.01 * (beta32 / BETA_MAX) ** 2)
    assert reward == pytest.approx(expected, rel=1e-9)
    assert info["bias_angle"] == beta32
    # the effort term is a visible share here; a 10x weight would change the reward by > 50 %
    assert 0.01 * (beta32 / BETA_MAX) ** 2 > 0.5 * (error / e_s) ** 2


def test_terminating_step_reward_carries_the_remaining_time_penalty():
    env = gym.make("BAUVDive-v0", episode_duration=5.0)
    env.reset(seed=0, options={"target": 0.0, "fin_scale": 1.0, "initial_state": [4.99, 0.0, 0.0, 0.0]})
    _, reward, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
    w_after = env.unwrapped.state[0]
    assert terminated and abs(w_after) > 5.0  # heave speed leaves the +-5 m/s envelope
    e = env.unwrapped.state[2] - info["reference"]
    expected = -(1 / 128) * min((e / 0.5) ** 2, 100.0) - 100.0 * (5.0 - 1 / 128)
    assert reward == pytest.approx(expected, rel=1e-12)


# ----- end_of_step, all_finite, square -----
# e_s = 0.5, beta_max = 1 rad, T_c = 0.1 s, 10 s episodes
P = RewardParams(error_scale=0.5, max_bias_angle=1.0, control_period=0.1, episode_duration=10.0)
ENVELOPE = np.array([1.0, 2.0, 3.0])


def test_end_of_step_three_vehicles_by_hand():
    # components on axis 0 (n = 3, output index 2), one column a vehicle
    x = np.array([
        [0.5, 1.5, np.nan],     # vehicle 1 leaves |x0| <= 1; vehicle 2 is not finite
        [-1.0, -5e6, 0.0],      # vehicle 1 also beyond HUGE_STATE there
        [0.3, 0.6, 0.2],        # the output
    ])
    beta = np.array([0.5, -1.0, 0.0])
    reward, terminated = end_of_step(x, ENVELOPE[:, None], 2, 0.1, 4.0, beta, P)
    np.testing.assert_array_equal(terminated, [False, True, True])
    # 0: e = 0.2, (0.2 / 0.5)^2 = 0.16, effort 0.01 * 0.5^2 = 0.0025 -> -0.1 * 0.1625
    # 1: e = 0.5 -> 1.0, effort 0.01 -> -0.1 * 1.01, terminated at 4 s of 10: -100 * 6 = -600
    # 2: not finite -> the cap 100 (its output error alone would cost 0.04), effort 0 -> -10 - 600
    np.testing.assert_allclose(reward, [-0.01625, -0.101 - 600.0, -610.0], rtol=1e-12)
    # only the terminated vehicles are made finite, NaN -> 0 and beyond 1e6 -> -1e6
    np.testing.assert_array_equal(x, [[0.5, 1.5, 0.0], [-1.0, -HUGE_STATE, 0.0], [0.3, 0.6, 0.2]])


def test_end_of_step_one_vehicle_keeps_an_inside_state_and_clips_an_outside_one():
    x = np.array([0.0, 2.0, -0.4])  # |x1| = 2 is on the envelope: inside
    reward, terminated = end_of_step(x, ENVELOPE, 2, -0.2, 9.0, -0.5, P)
    assert not terminated
    # e = -0.2 -> 0.16, effort 0.0025, no penalty
    assert float(reward) == pytest.approx(-0.01625, rel=1e-12)
    np.testing.assert_array_equal(x, [0.0, 2.0, -0.4])

    x = np.array([0.0, np.inf, 3.5])  # +inf and |x2| > 3: outside, not finite
    reward, terminated = end_of_step(x, ENVELOPE, 2, 0.0, 9.5, 0.0, P)
    assert terminated
    # cap 100 -> -10, 0.5 s left -> -50
    assert float(reward) == pytest.approx(-60.0, rel=1e-12)
    np.testing.assert_array_equal(x, [0.0, HUGE_STATE, 3.5])

    # the first component against its own bound: |x0| = 1.5 > 1 leaves, though it is below the others' 2 and 3
    reward, terminated = end_of_step(np.array([1.5, 0.0, 0.1]), ENVELOPE, 2, 0.1, 9.0, 0.0, P)
    assert terminated and float(reward) == pytest.approx(-100.0, rel=1e-12)  # e = 0: no cost; 1 s left -> -100


def test_all_finite_is_per_vehicle_over_every_component():
    x = np.array([[1.0, np.inf, 1.0, 0.0], [np.nan, 0.0, 1.0, -np.inf]])
    np.testing.assert_array_equal(all_finite(x), [False, False, True, False])
    assert all_finite(np.array([1.0, -2.0, 3.0]))
    assert not all_finite(np.array([1.0, -2.0, np.nan]))


def test_square_is_the_power_two():
    assert square(3.0) == 9.0
    assert square(-0.5) == 0.25
    np.testing.assert_array_equal(square(np.array([2.0, -3.0])), [4.0, 9.0])
