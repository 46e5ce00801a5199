"""Fixed-step RK4 over one control step, with the inputs given at every RK4 stage time."""

from __future__ import annotations

import numpy as np

from .fins import fin_load

# Columns of a stage-input table: what acts on the vehicle besides the fins' own Fourier load.
BIAS_ANGLE, DISTURBANCE_FORCE, DISTURBANCE_MOMENT, CURRENT = range(4)
N_STAGE_INPUTS = 4
N_WORK = 5  # rows of rk4_advance's work buffer: k1, k2, k3, k4 and the stage state


def held_inputs(bias_angle, n_stages: int) -> np.ndarray:
    """Stage inputs of the thesis's ideal world: beta held over the step, no disturbance, shape (S, 4) + batch."""
    beta = np.asarray(bias_angle, dtype=float)
    inputs = np.zeros((n_stages, N_STAGE_INPUTS) + beta.shape)
    inputs[:, BIAS_ANGLE] = beta
    return inputs


def rk4_advance(rates, x: np.ndarray, work: np.ndarray, stage_inputs: np.ndarray, stage_loads: np.ndarray, h: float, coefficients) -> None:
    """Advance `x` in place by len(stage_loads) // 2 RK4 sub-steps of length h.

    `rates(out, x, f, m, coefficients, disturbance force, disturbance moment, current)` writes x_dot
    into out (dynamics.dive_rates / yaw_rates); `work` has shape (N_WORK,) + x.shape. stage_loads[j]
    is the fin load table (see fins.fin_load_table) and stage_inputs[j] the applied bias angle,
    disturbance force, disturbance moment and current (columns BIAS_ANGLE ... CURRENT) at
    t0 + j h / 2, so sub-step i uses rows 2i, 2i+1, 2i+2 for its start, midpoint and end stages.
    Compiled, add_scaled and rk4_update are their loops over the n components (scalar code, no
    temporary arrays); in numpy they are one array operation each, for one vehicle or N.
    """
    k1, k2, k3, k4, stage = work[0], work[1], work[2], work[3], work[4]
    n_sub = (stage_loads.shape[0] - 1) // 2
    u = stage_inputs
    for i in range(n_sub):
        j0, j1, j2 = 2 * i, 2 * i + 1, 2 * i + 2  # (2-D indexing, not row views: a compiled view costs a reference count)
        f0, m0 = fin_load(stage_loads[j0], u[j0, BIAS_ANGLE])
        f1, m1 = fin_load(stage_loads[j1], u[j1, BIAS_ANGLE])
        f2, m2 = fin_load(stage_loads[j2], u[j2, BIAS_ANGLE])
        rates(k1, x, f0, m0, coefficients, u[j0, DISTURBANCE_FORCE], u[j0, DISTURBANCE_MOMENT], u[j0, CURRENT])
        add_scaled(stage, x, 0.5 * h, k1)
        rates(k2, stage, f1, m1, coefficients, u[j1, DISTURBANCE_FORCE], u[j1, DISTURBANCE_MOMENT], u[j1, CURRENT])
        add_scaled(stage, x, 0.5 * h, k2)
        rates(k3, stage, f1, m1, coefficients, u[j1, DISTURBANCE_FORCE], u[j1, DISTURBANCE_MOMENT], u[j1, CURRENT])
        add_scaled(stage, x, h, k3)
        rates(k4, stage, f2, m2, coefficients, u[j2, DISTURBANCE_FORCE], u[j2, DISTURBANCE_MOMENT], u[j2, CURRENT])
        rk4_update(x, h, k1, k2, k3, k4)


def add_scaled(out: np.ndarray, x: np.ndarray, scale: float, y: np.ndarray) -> None:
    """out = x + scale * y (the RK4 stage state)."""
    out[...] = x + scale * y


def rk4_update(x: np.ndarray, h: float, k1: np.ndarray, k2: np.ndarray, k3: np.ndarray, k4: np.ndarray) -> None:
    """x += h / 6 (k1 + 2 k2 + 2 k3 + k4), in place (the RK4 step)."""
    x[...] = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def add_scaled_by_component(out: np.ndarray, x: np.ndarray, scale: float, y: np.ndarray) -> None:
    """add_scaled as a loop over the components: what numba compiles (the array form would allocate a temporary)."""
    for i in range(x.shape[0]):
        out[i] = x[i] + scale * y[i]


def rk4_update_by_component(x: np.ndarray, h: float, k1: np.ndarray, k2: np.ndarray, k3: np.ndarray, k4: np.ndarray) -> None:
    """rk4_update as a loop over the components (the same operations in the same order, so the same bits)."""
    for i in range(x.shape[0]):
        x[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


def rk4_control_step(derivatives, x: np.ndarray, stage_inputs: np.ndarray, stage_loads: np.ndarray, h: float, coefficients):
    """rk4_advance on a copy of `x`, for a `derivatives(x, f, m, c, ...) -> x_dot` that returns a new array."""

    def rates(out, state, *args):
        out[...] = derivatives(state, *args)

    x = np.array(x, dtype=float)
    rk4_advance(rates, x, np.empty((N_WORK,) + x.shape), stage_inputs, stage_loads, h, coefficients)
    return x
