"""Sensor noise and bias on what the policy observes (never on the plant).

measured x_i = x_i + b_i + sigma_i n_i(k), with b_i ~ N(0, bias_std_i^2) drawn per episode and
n_i(k) ~ N(0, 1) drawn per step, both from the env's own generator: the per-step draws come in
blocks of NOISE_BLOCK_STEPS steps (one `standard_normal` call per block, at reset and every
NOISE_BLOCK_STEPS steps after), so the single env and each vehicle of the vector env consume the
generator identically and `reset(seed=...)` reproduces an episode bit for bit.
"""

from __future__ import annotations

import numpy as np

NOISE_BLOCK_STEPS = 256


def noise_block(rng: np.random.Generator, n_channels: int) -> np.ndarray:
    """Standard normal draws for the next NOISE_BLOCK_STEPS steps, shape (steps, channels)."""
    return rng.standard_normal((NOISE_BLOCK_STEPS, n_channels))


def measured_state(x: np.ndarray, bias: np.ndarray, noise_std: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """x + b + sigma n, componentwise on axis 0 (x shape (n,) or (n, N))."""
    return x + bias + noise_std * noise
