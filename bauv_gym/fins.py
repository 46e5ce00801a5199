"""Periodic fin force and moment, thesis eq. 2.4-2.7 (dive) and 2.11 (yaw)."""

from __future__ import annotations

import numpy as np

from .ordered import matmul
from .params import NUM_HARMONICS, FinCoefficients


def fourier_basis(omega: float, t: np.ndarray | float) -> np.ndarray:
    """Eq. 2.6: phi(t) = [1, sin wt, cos wt, ..., sin Mwt, cos Mwt], shape t.shape + (2M+1,)."""
    t = np.asarray(t, dtype=float)
    n = np.arange(1, NUM_HARMONICS + 1)
    angle = omega * t[..., None] * n
    phi = np.empty(t.shape + (2 * NUM_HARMONICS + 1,))
    phi[..., 0] = 1.0
    phi[..., 1::2] = np.sin(angle)
    phi[..., 2::2] = np.cos(angle)
    return phi


def fin_load_table(fins: FinCoefficients, omega: float, t: np.ndarray | float) -> np.ndarray:
    """phi(t) . (f_a, f_b, m_a, m_b), shape t.shape + (4,).

    With columns L, eq. 2.7 reads f = L0 + beta L1, m = L2 + beta L3. Tabulating L
    once lets the integrator evaluate the fins without trigonometry.
    """
    return matmul(fourier_basis(omega, t), fins.as_matrix())  # in index order: the same bits on every CPU


def fin_load(table_row, bias_angle):
    """Eq. 2.7 / 2.11: one fin's force f (N) and moment m (N m) at bias angle beta (rad)."""
    force = table_row[..., 0] + bias_angle * table_row[..., 1]
    moment = table_row[..., 2] + bias_angle * table_row[..., 3]
    return force, moment


def net_fin_load(fin_force, fin_moment, d_cg):
    """Sec. 2.2 / 2.4: both fins together, f_p = -2 f and m_p = 2 (d_cg f + m)."""
    return -2.0 * fin_force, 2.0 * (d_cg * fin_force + fin_moment)
