"""Periodic linear-quadratic pieces of the MPC baseline (docs/controllers.md, "MPC").

The env's linear model stepped once per control period is linear *time-periodic*: with beta held
over a step that starts at fin phase p (P control steps per fin period),

    x' = A x + B[p] beta + D[p] (+ d[p], a disturbance estimate),

where B[p] carries the harmonics of f_b, m_b (the beta x harmonic terms) and D[p] the fin ripple
of f_a, m_a (`bauv_gym.envs.linear_hold`, `hold_phase_tables`: exact Van Loan steps). Everything
here is numpy / scipy on that model; the QP lives in `mpc.py`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.linalg

from bauv_gym.envs import hold_phase_tables, linear_hold
from bauv_gym.fins import fourier_basis
from bauv_gym.linearize import exosystem_hold, harmonic_generator, linear_model
from bauv_gym.params import NUM_HARMONICS, DivePlant, dive_coefficients, yaw_coefficients


class PeriodicModel(NamedTuple):
    """x' = A x + B[p] beta + D[p] on the fed-back states (dive: w, q, z, theta; yaw: v, r, psi)."""

    A: np.ndarray  # (P, n, n), per start phase (constant for the plant; not for the rate-augmented model)
    B: np.ndarray  # (P, n)
    D: np.ndarray  # (P, n)
    C: np.ndarray  # (n,), output row
    control_period: float


def steps_per_fin_period(fin_frequency: float, control_period: float) -> int:
    """P, the control steps per fin period; ValueError unless the control period divides the fin period."""
    steps = 1.0 / (fin_frequency * control_period)
    if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
        raise ValueError(f"the MPC needs a control period that divides the fin period; got {steps:.6g} steps per fin period")
    return int(round(steps))


def periodic_model(plant, control_period: float) -> PeriodicModel:
    """The exact sampled linear model of `plant` (its own fins), one (B, D) row per fin phase.

    Yaw: X and Y do not feed back into (v, r, psi), so the top-left block of the env's 5-state
    hold is exact for the three fed-back states.
    """
    P = steps_per_fin_period(plant.fin_frequency, control_period)
    hold = linear_hold(plant, plant.fins.as_matrix(), control_period)
    B, D = hold_phase_tables(hold, plant.fin_omega, np.arange(P) * control_period)
    C = linear_model(plant).C
    n = len(C)
    A = np.broadcast_to(hold.A_d[:n, :n], (P, n, n)).copy()
    return PeriodicModel(A, B[:, :n].copy(), D[:, :n].copy(), C, float(control_period))


def known_load_forcing(plant, control_period: float, draw) -> np.ndarray:
    """D_load (P, n): what an episode's drawn disturbance adds to D[p] on the linear model (for the oracle).

    `draw` is a `bauv_gym.disturbances.DisturbanceDraw` (None: zeros). The constant load F_0, M_0 and
    a wave at the fin frequency, A sin(w t + phi) = A cos(phi) sin(w t) + A sin(phi) cos(w t), ride on
    the fins' own Fourier basis, so the same Van Loan hold gives them exactly; they enter heave / sway
    and pitch / yaw like the fin load (dynamics.py). The current's mean V_c enters the damping through
    w_r = w - V_c (v_r = v - V_c) linearised at theta = 0 (psi = 0): -V_c times the first column of A.
    A wave at another frequency is not periodic in the fin period; it is left to the disturbance estimate.
    """
    P = steps_per_fin_period(plant.fin_frequency, control_period)
    lin = linear_model(plant)
    n = len(lin.C)
    if draw is None:
        return np.zeros((P, n))
    c = dive_coefficients(plant) if isinstance(plant, DivePlant) else yaw_coefficients(plant)
    inverse = np.array([[c.inv11, c.inv12], [c.inv21, c.inv22]])  # (force, moment) -> (row 0, row 1) rates
    omega = plant.fin_omega
    on_fin_frequency = math.isclose(float(draw.wave_omega), omega, rel_tol=1e-9, abs_tol=0.0)
    wave_sin, wave_cos = (math.cos(draw.wave_phase), math.sin(draw.wave_phase)) if on_fin_frequency else (0.0, 0.0)
    load = np.array([[draw.force, draw.wave_force * wave_sin, draw.wave_force * wave_cos],
                     [draw.moment, draw.wave_moment * wave_sin, draw.wave_moment * wave_cos]])
    forcing = np.zeros((n, 2 * NUM_HARMONICS + 1))
    forcing[:2, :3] = inverse @ load
    forcing[:2, 0] -= float(draw.current_mean) * lin.A[:2, 0]
    hold = exosystem_hold(lin.A, forcing, np.zeros_like(forcing), harmonic_generator(omega), control_period)
    return fourier_basis(omega, np.arange(P) * control_period) @ hold.G_a.T


def rate_augmented(model: PeriodicModel) -> PeriodicModel:
    """The model with the last bias angle as a state and its change as the input (for rate limits):
    [x; beta]' = [[A, B[p]], [0, 1]] [x; beta] + [B[p]; 1] dbeta + [D[p]; 0]."""
    steps, n = model.B.shape
    A = np.zeros((steps, n + 1, n + 1))
    A[:, :n, :n] = model.A
    A[:, :n, n] = model.B
    A[:, n, n] = 1.0
    B = np.concatenate([model.B, np.ones((steps, 1))], axis=1)
    D = np.concatenate([model.D, np.zeros((steps, 1))], axis=1)
    return PeriodicModel(A, B, D, np.append(model.C, 0.0), model.control_period)


def lag_augmented(model: PeriodicModel, time_constant: float) -> tuple[PeriodicModel, float, float]:
    """The model with the actuator's first-order lag (tau a_dot = c - a) as a state, the command c
    as the input; the plant sees the lag's mean over the step, gamma a + (1 - gamma) c:
    [x; a]' = [[A, gamma B[p]], [0, phi]] [x; a] + [(1 - gamma) B[p]; 1 - phi] c + [D[p]; 0].
    Returns (model, phi, gamma); phi = exp(-T / tau), gamma = tau / T (1 - phi)."""
    steps, n = model.B.shape
    phi = math.exp(-model.control_period / time_constant)
    gamma = time_constant / model.control_period * (1.0 - phi)
    A = np.zeros((steps, n + 1, n + 1))
    A[:, :n, :n] = model.A
    A[:, :n, n] = gamma * model.B
    A[:, n, n] = phi
    B = np.concatenate([(1.0 - gamma) * model.B, np.full((steps, 1), 1.0 - phi)], axis=1)
    D = np.concatenate([model.D, np.zeros((steps, 1))], axis=1)
    return PeriodicModel(A, B, D, np.append(model.C, 0.0), model.control_period), phi, gamma


def riccati_step(P_next: np.ndarray, A: np.ndarray, b: np.ndarray, Q: np.ndarray, r: float) -> np.ndarray:
    """One backward Riccati step for a scalar input: P = Q + A'PA - A'Pb (r + b'Pb)^-1 b'PA."""
    Pb = P_next @ b
    PA = P_next @ A
    out = Q + A.T @ PA - np.outer(A.T @ Pb, Pb @ A) / (r + b @ Pb)
    return 0.5 * (out + out.T)


def periodic_riccati(model: PeriodicModel, Q: np.ndarray, r: float) -> np.ndarray:
    """Cost-to-go matrices P[p] (shape (P, n, n)) of sum x'Qx + r beta^2 on the periodic model.

    Lifted over one fin period from phase 0 (x_P = Phi x_0 + Gamma U, U the P moves), the problem
    is an LTI one with cross terms: one DARE gives P[0]; P backward Riccati steps give the rest.
    """
    A, B = model.A, model.B
    steps, n = B.shape
    Phi = np.eye(n)
    Gamma = np.zeros((n, steps))
    Q_lift = np.zeros((n, n))
    S_lift = np.zeros((n, steps))
    R_lift = r * np.eye(steps)
    for k in range(steps):  # stage k costs x_k' Q x_k, x_k = Phi x_0 + Gamma U
        Q_lift += Phi.T @ Q @ Phi
        S_lift += Phi.T @ Q @ Gamma
        R_lift += Gamma.T @ Q @ Gamma
        Gamma = A[k] @ Gamma
        Gamma[:, k] += B[k]
        Phi = A[k] @ Phi
    P0 = scipy.linalg.solve_discrete_are(Phi, Gamma, Q_lift, R_lift, s=S_lift)
    out = np.empty((steps, n, n))
    out[0] = 0.5 * (P0 + P0.T)
    P_next = out[0]
    for p in range(steps - 1, 0, -1):
        out[p] = P_next = riccati_step(P_next, A[p], B[p], Q, r)
    return out


def periodic_gains(model: PeriodicModel, riccati: np.ndarray, r: float) -> np.ndarray:
    """K[p] (shape (P, n)) of the unconstrained optimum beta = -K[p] x at phase p."""
    steps = model.B.shape[0]
    K = np.empty_like(model.B)
    for p in range(steps):
        P_next, b = riccati[(p + 1) % steps], model.B[p]
        K[p] = (b @ P_next @ model.A[p]) / (r + b @ P_next @ b)
    return K


class OrbitMap(NamedTuple):
    """The cost-optimal periodic orbit is linear in the set point r and the forcing w = D + d:
    x_s = x_r r + x_w . w, beta_s = u_r r + u_w . w (phase-indexed, w of shape (P, n))."""

    x_r: np.ndarray  # (P, n)
    u_r: np.ndarray  # (P,)
    x_w: np.ndarray  # (P, n, P * n)
    u_w: np.ndarray  # (P, P * n)

    def orbit(self, reference: float, forcing: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = forcing.reshape(-1)
        return self.x_r * reference + self.x_w @ w, self.u_r * reference + self.u_w @ w


def optimal_orbit_map(model: PeriodicModel, Q: np.ndarray, q_output: float, r: float) -> OrbitMap:
    """Periodic (x_p, u_p) minimising sum_p x_p' Q x_p - 2 q r_set C x_p + r u_p^2 (Q = q C'C: the
    env's q (C x_p - r_set)^2) subject to x_{p+1 mod P} = A[p] x_p + B[p] u_p + w_p: one KKT solve
    per unit right-hand side.

    This is the steady state the env's own cost prefers (ripple cancelled as far as the effort
    weight makes it worth); because z (dive) / psi (yaw) do not feed back, shifting the output is
    free, so the optimum's mean output equals the set point exactly.
    """
    A, B, C = model.A, model.B, model.C
    steps, n = B.shape
    nx, nz = steps * n, steps * (n + 1)
    H = np.zeros((nz, nz))
    E = np.zeros((nx, nz))  # E z = w
    for p in range(steps):
        rows = slice(p * n, (p + 1) * n)
        H[rows, rows] = 2.0 * Q
        H[nx + p, nx + p] = 2.0 * r
        nxt = ((p + 1) % steps) * n
        E[rows, nxt : nxt + n] += np.eye(n)
        E[rows, p * n : (p + 1) * n] -= A[p]
        E[rows, nx + p] = -B[p]
    kkt = np.block([[H, E.T], [E, np.zeros((nx, nx))]])
    rhs = np.zeros((nz + nx, 1 + nx))
    rhs[:nx, 0] = np.tile(2.0 * q_output * C, steps)  # gradient term of the set point
    rhs[nz:, 1:] = np.eye(nx)
    sol = np.linalg.solve(kkt, rhs)[:nz]
    x_part, u_part = sol[:nx], sol[nx:]
    return OrbitMap(
        x_r=x_part[:, 0].reshape(steps, n),
        u_r=u_part[:, 0].copy(),
        x_w=x_part[:, 1:].reshape(steps, n, nx),
        u_w=u_part[:, 1:].copy(),
    )


class OrbitResponse(NamedTuple):
    """The orbit map split the way the controller's inputs change (`OrbitMap.orbit` = the sum).

    forcing w = D (fixed) + d (the estimate, plant rows only) - C r_dot T_c (the ramp, per phase);
    the orbit is linear in w, so it is orbit(D) + sum of unit responses to d[p] + r_dot T_c ramp."""

    base_x: np.ndarray  # (P, n_d), base_u (P,): orbit of the known forcing D
    base_u: np.ndarray
    ramp_x: np.ndarray  # (P, n_d), ramp_u (P,): per unit r_dot T_c
    ramp_u: np.ndarray
    step_x: np.ndarray  # (P_in, P, n_d, n): the orbit's change per unit d[p_in] (plant rows)
    step_u: np.ndarray  # (P_in, P, n)
    const_x: np.ndarray  # (P, n_d, n), const_u (P, n): per unit change of every d[p] at once
    const_u: np.ndarray


def orbit_response(orbit_map: OrbitMap, D: np.ndarray, C: np.ndarray, n_plant: int) -> OrbitResponse:
    """Split `orbit_map` into the responses to D (P, n_d), the ramp along C (n_d,) and d (P, n_plant)."""
    steps, n = D.shape
    base_x, base_u = orbit_map.orbit(0.0, D)
    ramp_x, ramp_u = orbit_map.orbit(0.0, -np.tile(C, (steps, 1)))
    x_w = orbit_map.x_w.reshape(steps, n, steps, n)[..., :n_plant]  # (P_out, n_d, P_in, n)
    u_w = orbit_map.u_w.reshape(steps, steps, n)[..., :n_plant]  # (P_out, P_in, n)
    return OrbitResponse(base_x, base_u, ramp_x, ramp_u, np.ascontiguousarray(x_w.transpose(2, 0, 1, 3)),
                         np.ascontiguousarray(u_w.transpose(1, 0, 2)), x_w.sum(axis=2), u_w.sum(axis=1))


def free_response(model: PeriodicModel, gains: np.ndarray, horizon: int, envelope_rows: list[int],
                  envelope: np.ndarray, angle_rows: bool) -> np.ndarray:
    """F (P, m, n_d): with no constraint binding, the QP's solution from start phase p0 is the periodic
    LQR loop du_k = -K[p_k] dx_k (the Riccati terminal cost makes it the infinite-horizon optimum),
    and F[p0] @ dx_0 stacks what the constraints read along it: the moves du_0..du_{N-1}; with
    `angle_rows` the last model state at k = 1..N; the plant states / envelope at `envelope_rows`."""
    steps, n = model.B.shape
    n_plant = len(envelope)
    phases = np.arange(steps)
    closed = model.A - model.B[:, :, None] * gains[:, None, :]  # (P, n, n): A[p] - B[p] K[p]
    Phi = np.broadcast_to(np.eye(n), (steps, n, n)).copy()  # dx_k = Phi[p0] dx_0, all start phases at once
    moves, angles, rows = [], [], []
    for k in range(horizon):
        p = (phases + k) % steps
        moves.append(-np.einsum("pj,pjl->pl", gains[p], Phi))
        Phi = np.einsum("pij,pjl->pil", closed[p], Phi)
        if angle_rows:
            angles.append(Phi[:, -1])
        if k + 1 in envelope_rows:
            rows.append(Phi[:, :n_plant] / envelope[None, :, None])
    parts = [np.stack(moves, axis=1)]
    if angle_rows:
        parts.append(np.stack(angles, axis=1))
    if rows:
        parts.append(np.concatenate(rows, axis=1))
    return np.concatenate(parts, axis=1)


def floquet_radius(model: PeriodicModel, gains: np.ndarray) -> float:
    """Spectral radius of the one-period monodromy of x' = (A - B[p] K[p]) x (< 1: stable loop)."""
    M = np.eye(model.B.shape[1])
    for p in range(model.B.shape[0]):
        M = (model.A[p] - np.outer(model.B[p], gains[p])) @ M
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def output_weight(error_scale: float) -> float:
    """q of the env's tracking term (e / e_s)^2 (per step; the common T_c factor drops out)."""
    return 1.0 / error_scale**2


def effort_weight(effort_weight_of_env: float, max_bias_angle: float) -> float:
    """r of the env's effort term w_e (beta / beta_max)^2."""
    return effort_weight_of_env / max_bias_angle**2


__all__ = [
    "PeriodicModel",
    "OrbitMap",
    "periodic_model",
    "rate_augmented",
    "lag_augmented",
    "periodic_riccati",
    "periodic_gains",
    "optimal_orbit_map",
    "OrbitResponse",
    "orbit_response",
    "free_response",
    "known_load_forcing",
    "floquet_radius",
    "steps_per_fin_period",
    "output_weight",
    "effort_weight",
]
