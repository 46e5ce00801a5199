"""Fixed-step RK4 over one control step, with the inputs given at every RK4 stage time."""

from __future__ import annotations

import numpy as np

from .fins import fin_load

# Columns of a stage-input table: what acts on the vehicle besides the fins' own Fourier load.
BIAS_ANGLE, DISTURBANCE_FORCE, DISTURBANCE_MOMENT, CURRENT = range(4)
N_STAGE_INPUTS = 4
N_WORK = 1  # rows of stepping.linear_step's work buffer: the state at the step's start


def held_inputs(bias_angle, n_stages: int) -> np.ndarray:
    """Stage inputs of the thesis's ideal world: beta held over the step, no disturbance, shape (S, 4) + batch."""
    beta = np.asarray(bias_angle, dtype=float)
    inputs = np.zeros((n_stages, N_STAGE_INPUTS) + beta.shape)
    inputs[:, BIAS_ANGLE] = beta
    return inputs


def rk4_advance(rates, x: np.ndarray, stage_inputs: np.ndarray, stage_loads: np.ndarray, h: float, coefficients) -> None:
    """Advance `x` in place by len(stage_loads) // 2 RK4 sub-steps of length h (rk4_substep).

    `rates(x, f, m, coefficients, disturbance force, disturbance moment, current)` returns x_dot as a
    tuple of components (dynamics.dive_rates / yaw_rates). stage_loads[j] is the fin load table
    (see fins.fin_load_table) and stage_inputs[j] the applied bias angle, disturbance force,
    disturbance moment and current (columns BIAS_ANGLE ... CURRENT) at t0 + j h / 2, so sub-step i
    uses rows 2i, 2i+1, 2i+2 for its start, midpoint and end stages. Between sub-steps the state is
    a tuple (one vehicle: numbers, which compiled code keeps in registers; N vehicles: rows); x
    (n,) or (n, N) is read at the start and written at the end.
    """
    n_sub = (stage_loads.shape[0] - 1) // 2
    state = rk4_substep(rates, x, 0, stage_inputs, stage_loads, h, coefficients)  # from x; then tuples (one type in the loop)
    for i in range(1, n_sub):
        state = rk4_substep(rates, state, i, stage_inputs, stage_loads, h, coefficients)
    store(x, state)


def rk4_substep(rates, x, i: int, u: np.ndarray, stage_loads: np.ndarray, h: float, coefficients) -> tuple:
    """Sub-step i of rk4_advance from state x (indexable by component): the new state as a tuple."""
    j0, j1, j2 = 2 * i, 2 * i + 1, 2 * i + 2  # (2-D indexing, not row views: a compiled view costs a reference count)
    f0, m0 = fin_load(stage_loads[j0], u[j0, BIAS_ANGLE])
    f1, m1 = fin_load(stage_loads[j1], u[j1, BIAS_ANGLE])
    f2, m2 = fin_load(stage_loads[j2], u[j2, BIAS_ANGLE])
    k1 = slope(rates, x, f0, m0, coefficients, u[j0, DISTURBANCE_FORCE], u[j0, DISTURBANCE_MOMENT], u[j0, CURRENT])
    k2 = slope(rates, add_scaled(x, 0.5 * h, k1), f1, m1, coefficients, u[j1, DISTURBANCE_FORCE], u[j1, DISTURBANCE_MOMENT], u[j1, CURRENT])
    k3 = slope(rates, add_scaled(x, 0.5 * h, k2), f1, m1, coefficients, u[j1, DISTURBANCE_FORCE], u[j1, DISTURBANCE_MOMENT], u[j1, CURRENT])
    k4 = slope(rates, add_scaled(x, h, k3), f2, m2, coefficients, u[j2, DISTURBANCE_FORCE], u[j2, DISTURBANCE_MOMENT], u[j2, CURRENT])
    return rk4_update(x, h, k1, k2, k3, k4)


def slope(rates, x, fin_force, fin_moment, coefficients, disturbance_force, disturbance_moment, current) -> tuple:
    """rates(x, ...): called through this function so that numba inlines the plane's rates (accel's overload; a
    function passed as an argument is otherwise compiled as a separate call)."""
    return rates(x, fin_force, fin_moment, coefficients, disturbance_force, disturbance_moment, current)


def stage_state(x, scale, k):
    """One component of an RK4 stage state: x + scale * k."""
    return x + scale * k


def rk4_combination(x, h, k1, k2, k3, k4):
    """One component of the RK4 step: x + h / 6 (k1 + 2 k2 + 2 k3 + k4)."""
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def add_scaled(x, scale: float, y: tuple) -> tuple:
    """stage_state for each of the len(y) components of x and y, as a tuple (compiled: accel's unrolled overload)."""
    return tuple(stage_state(x[i], scale, y[i]) for i in range(len(y)))


def rk4_update(x, h: float, k1: tuple, k2: tuple, k3: tuple, k4: tuple) -> tuple:
    """rk4_combination for each component, as a tuple (compiled: accel's unrolled overload)."""
    return tuple(rk4_combination(x[i], h, k1[i], k2[i], k3[i], k4[i]) for i in range(len(k1)))


def store(x: np.ndarray, values: tuple) -> None:
    """x[i] = values[i] for every component (x (n,) or (n, N))."""
    for i in range(len(values)):
        x[i] = values[i]


def rk4_control_step(derivatives, x: np.ndarray, stage_inputs: np.ndarray, stage_loads: np.ndarray, h: float, coefficients):
    """rk4_advance on a copy of `x`, for a `derivatives(x, f, m, c, ...) -> x_dot` that returns a new array."""

    def rates(state, *args):
        return tuple(derivatives(np.array(state, dtype=float), *args))

    x = np.array(x, dtype=float)
    rk4_advance(rates, x, stage_inputs, stage_loads, h, coefficients)
    return x
