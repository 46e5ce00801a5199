"""Oracle: the shared end of a control step (bauv_gym.task) and the sensor model (bauv_gym.sensors).

Expected values are typed-out arithmetic beside each case, not calls into the library.
end_of_step is what both envs and the vector env call after RK4: termination, reward and the
terminated state made finite, per vehicle.
"""

import numpy as np
import pytest

from bauv_gym.sensors import NOISE_BLOCK_STEPS, measured_state, noise_block
from bauv_gym.task import HUGE_STATE, RewardParams, all_finite, end_of_step, square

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


def test_measured_state_adds_bias_and_scaled_noise():
    x = np.array([1.0, -2.0])
    # x + b + sigma n: 1 + 0.1 + 0.5 * 2 = 2.1; -2 + 0 + 0 * 7 = -2
    np.testing.assert_allclose(measured_state(x, np.array([0.1, 0.0]), np.array([0.5, 0.0]), np.array([2.0, 7.0])), [2.1, -2.0])
    # (n, N): the per-component bias and std broadcast over vehicles when given as columns
    x = np.zeros((2, 3))
    noise = np.arange(6.0).reshape(2, 3)
    got = measured_state(x, np.array([[1.0], [-1.0]]), np.array([[0.1], [1.0]]), noise)
    np.testing.assert_allclose(got, [[1.0, 1.1, 1.2], [2.0, 3.0, 4.0]])


def test_noise_block_is_one_standard_normal_draw_of_256_steps():
    assert NOISE_BLOCK_STEPS == 256
    block = noise_block(np.random.default_rng(7), 3)
    assert block.shape == (256, 3)
    # one call rng.standard_normal((steps, channels)): the generator's stream in row-major order
    np.testing.assert_array_equal(block, np.random.default_rng(7).standard_normal((256, 3)))
