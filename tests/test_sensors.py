"""bauv_gym.sensors: the sensor model against typed-out arithmetic beside each case."""

import numpy as np

from bauv_gym.sensors import NOISE_BLOCK_STEPS, measured_state, noise_block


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
