"""Fixed-step RK4 over one control step, with the inputs given at every RK4 stage time."""

from __future__ import annotations

import numpy as np

from .fins import fin_load

# Columns of a stage-input table: what acts on the vehicle besides the fins' own Fourier load.
BIAS_ANGLE, DISTURBANCE_FORCE, DISTURBANCE_MOMENT, CURRENT = range(4)
N_STAGE_INPUTS = 4


def held_inputs(bias_angle, n_stages: int) -> np.ndarray:
    """Stage inputs of the thesis's ideal world: beta held over the step, no disturbance, shape (S, 4) + batch."""
    beta = np.asarray(bias_angle, dtype=float)
    inputs = np.zeros((n_stages, N_STAGE_INPUTS) + beta.shape)
    inputs[:, BIAS_ANGLE] = beta
    return inputs


def rk4_control_step(derivatives, x: np.ndarray, stage_inputs: np.ndarray, stage_loads: np.ndarray, h: float, coefficients):
    """Advance `x` by len(stage_loads) // 2 RK4 sub-steps of length h.

    stage_loads[j] is the fin load table (see fins.fin_load_table) and stage_inputs[j] the applied
    bias angle, disturbance force, disturbance moment and current (columns BIAS_ANGLE ... CURRENT)
    at t0 + j h / 2, so sub-step i uses rows 2i, 2i+1, 2i+2 for its start, midpoint and end stages.
    """
    n_sub = (stage_loads.shape[0] - 1) // 2
    for i in range(n_sub):
        u0, u1, u2 = stage_inputs[2 * i], stage_inputs[2 * i + 1], stage_inputs[2 * i + 2]
        f0, m0 = fin_load(stage_loads[2 * i], u0[0])
        f1, m1 = fin_load(stage_loads[2 * i + 1], u1[0])
        f2, m2 = fin_load(stage_loads[2 * i + 2], u2[0])
        k1 = derivatives(x, f0, m0, coefficients, u0[1], u0[2], u0[3])
        k2 = derivatives(x + 0.5 * h * k1, f1, m1, coefficients, u1[1], u1[2], u1[3])
        k3 = derivatives(x + 0.5 * h * k2, f1, m1, coefficients, u1[1], u1[2], u1[3])
        k4 = derivatives(x + h * k3, f2, m2, coefficients, u2[1], u2[2], u2[3])
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
