"""Linearised plants (sec. 2.1, 2.3, 4.2) and the exact sampled model (eq. 6.4)."""

from __future__ import annotations

from collections import OrderedDict
from typing import NamedTuple

import numpy as np

from .fins import fourier_basis
from .params import NUM_HARMONICS, DivePlant, YawPlant, dive_coefficients, yaw_coefficients


class LinearModel(NamedTuple):
    """x_dot = A x + B_v (f, m) + ...; design input B = B_v (f_b[0], m_b[0]) (sec. 4.2).

    For yaw the state is (v, r, psi): X and Y do not feed back (sec. 2.3).
    """

    A: np.ndarray  # (n, n)
    B_v: np.ndarray  # (n, 2), input: one fin's force f (N) and moment m (N m)
    B: np.ndarray  # (n,), d x_dot / d beta of the fin mean (first Fourier term)
    C: np.ndarray  # (n,), output row: depth or yaw


class SampledModel(NamedTuple):
    """Eq. 6.4: x[k+1] = A_d x[k] + B_d beta_k + D_d, y = C x, over one hold period."""

    A_d: np.ndarray
    B_d: np.ndarray
    D_d: np.ndarray
    C: np.ndarray
    period: float


def _fin_input_map(d_cg: float) -> np.ndarray:
    """(f, m) of one fin -> (f_p, m_p) of both, sec. 2.2: f_p = -2 f, m_p = 2(d_cg f + m)."""
    return np.array([[-2.0, 0.0], [2.0 * d_cg, 2.0]])


def linear_model(plant: DivePlant | YawPlant) -> LinearModel:
    """Analytic Jacobian at x = 0, beta = 0 (sec. 2.1 for dive, sec. 2.3 for yaw)."""
    if isinstance(plant, DivePlant):
        c = dive_coefficients(plant)
        u = c.speed
        inv = np.array([[c.inv11, c.inv12], [c.inv21, c.inv22]])
        # rows (heave, pitch) of eq. 2.3, columns (w, q, z, theta)
        rhs = np.array(
            [
                [c.z_w * u, c.z_q * u + c.mass * u, 0.0, 0.0],
                [c.m_w * u, c.m_q * u - c.mass * c.x_g * u, 0.0, -c.z_gb_weight],
            ]
        )
        A = np.zeros((4, 4))
        A[:2] = inv @ rhs
        A[2] = [1.0, 0.0, 0.0, -u]  # z_dot = w - U theta
        A[3] = [0.0, 1.0, 0.0, 0.0]
        B_v = np.zeros((4, 2))
        B_v[:2] = inv @ _fin_input_map(c.d_cg)
        C = np.array([0.0, 0.0, 1.0, 0.0])
    elif isinstance(plant, YawPlant):
        c = yaw_coefficients(plant)
        u = c.speed
        inv = np.array([[c.inv11, c.inv12], [c.inv21, c.inv22]])
        rhs = np.array(
            [
                [c.y_v * u, c.y_r * u - c.mass * u, 0.0],
                [c.n_v * u, c.n_r * u - c.mass * c.x_g * u, 0.0],
            ]
        )
        A = np.zeros((3, 3))
        A[:2] = inv @ rhs
        A[2] = [0.0, 1.0, 0.0]
        B_v = np.zeros((3, 2))
        B_v[:2] = inv @ _fin_input_map(c.d_cg)
        C = np.array([0.0, 0.0, 1.0])
    else:
        raise TypeError(f"expected DivePlant or YawPlant, got {type(plant).__name__}")
    B = B_v @ np.array([plant.fins.f_b[0], plant.fins.m_b[0]])
    return LinearModel(A=A, B_v=B_v, B=B, C=C)


def harmonic_generator(omega: float) -> np.ndarray:
    """S with d/dt phi(t) = S phi(t) for the basis of eq. 2.6 (the exosystem of eq. 4.3, all M harmonics)."""
    size = 2 * NUM_HARMONICS + 1
    S = np.zeros((size, size))
    for n in range(1, NUM_HARMONICS + 1):
        s, co = 2 * n - 1, 2 * n
        S[s, co] = n * omega  # d/dt sin(n w t) = n w cos(n w t)
        S[co, s] = -n * omega  # d/dt cos(n w t) = -n w sin(n w t)
    return S


class HoldTransition(NamedTuple):
    """x(t0 + T) = A_d x(t0) + (G_a + beta G_b) phi(t0) for x_dot = A x + (F_a + beta F_b) phi(t)."""

    A_d: np.ndarray  # (..., n, n)
    G_a: np.ndarray  # (..., n, 2M+1)
    G_b: np.ndarray  # (..., n, 2M+1)


def exosystem_hold(A: np.ndarray, forcing_a: np.ndarray, forcing_b: np.ndarray, S: np.ndarray, period: float) -> HoldTransition:
    """Van Loan's block exponential for a linear plant driven by the exosystem phi_dot = S phi, beta held.

    forcing_a, forcing_b (shape (..., n, k)) may carry leading batch axes (one plant per vehicle).
    """
    forcing_a, forcing_b = np.asarray(forcing_a, dtype=float), np.asarray(forcing_b, dtype=float)
    batch = np.broadcast_shapes(forcing_a.shape[:-2], forcing_b.shape[:-2])
    n, k = A.shape[0], S.shape[0]
    block = np.zeros(batch + (n + 2 * k, n + 2 * k))
    block[..., :n, :n] = A
    block[..., :n, n : n + k] = forcing_a
    block[..., :n, n + k :] = forcing_b
    block[..., n : n + k, n : n + k] = S
    block[..., n + k :, n + k :] = S
    transition = _cached_expm(block, float(period))
    return HoldTransition(A_d=transition[..., :n, :n].copy(), G_a=transition[..., :n, n : n + k].copy(), G_b=transition[..., :n, n + k :].copy())


HOLD_CACHE_SIZE = 16  # exponentials kept (least recently used out): an env or controller asks for the same plant again and again
_HOLD_CACHE: OrderedDict[tuple, np.ndarray] = OrderedDict()


def _cached_expm(block: np.ndarray, period: float) -> np.ndarray:
    """scipy.linalg.expm(block * period), remembered by the exact bytes of block and period (the same plant, fins and
    frequency give the same block): a 23 x 23 exponential took 20 ms on a loaded machine, a look-up a few microseconds.
    The caller copies what it hands out, so the stored array is never written."""
    key = (period, block.shape, block.tobytes())
    transition = _HOLD_CACHE.get(key)
    if transition is None:
        import scipy.linalg  # here, not at import: only model="linear" needs it, and it costs a fifth of a second

        transition = scipy.linalg.expm(block * period)
        _HOLD_CACHE[key] = transition
        while len(_HOLD_CACHE) > HOLD_CACHE_SIZE:
            _HOLD_CACHE.popitem(last=False)
    else:
        _HOLD_CACHE.move_to_end(key)
    return transition


def sampled_model(plant: DivePlant | YawPlant, period: float | None = None, start_time: float = 0.0) -> SampledModel:
    """Exact zero-order-hold model of the linearised plant with the Fourier fin forcing (eq. 6.4).

    With phi_dot = S phi the forcing is the output of a linear exosystem, so one block
    matrix exponential (Van Loan) gives x(t0 + T) = A_d x(t0) + B_d beta + D_d exactly.
    Default period: one fin period, as in sec. 6.2 (T = T_0), where phi(t0 + T) = phi(t0).
    """
    lin = linear_model(plant)
    T = 1.0 / plant.fin_frequency if period is None else float(period)
    if T <= 0:
        raise ValueError(f"period must be > 0, got {T}")
    S = harmonic_generator(plant.fin_omega)
    fins = plant.fins.as_matrix()  # (9, 4): f_a, f_b, m_a, m_b
    forcing_a = lin.B_v @ fins[:, [0, 2]].T  # (n, 9): x_dot contribution of phi . (f_a, m_a)
    forcing_b = lin.B_v @ fins[:, [1, 3]].T  # (n, 9): per unit beta
    A_d, G_a, G_b = exosystem_hold(lin.A, forcing_a, forcing_b, S, T)
    phi0 = fourier_basis(plant.fin_omega, start_time)
    D_d = G_a @ phi0
    B_d = G_b @ phi0
    return SampledModel(A_d=A_d, B_d=B_d, D_d=D_d, C=lin.C, period=T)
