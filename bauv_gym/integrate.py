"""Fixed-step RK4 over one control step, with the bias angle held."""

from __future__ import annotations

import numpy as np

from .fins import fin_load


def rk4_control_step(derivatives, x: np.ndarray, bias_angle, stage_loads: np.ndarray, h: float, coefficients):
    """Advance `x` by len(stage_loads) // 2 RK4 sub-steps of length h.

    stage_loads[j] is the fin load table (see fins.fin_load_table) at t0 + j h / 2,
    so sub-step i uses rows 2i, 2i+1, 2i+2 for its start, midpoint and end stages.
    """
    n_sub = (stage_loads.shape[0] - 1) // 2
    for i in range(n_sub):
        f0, m0 = fin_load(stage_loads[2 * i], bias_angle)
        f1, m1 = fin_load(stage_loads[2 * i + 1], bias_angle)
        f2, m2 = fin_load(stage_loads[2 * i + 2], bias_angle)
        k1 = derivatives(x, f0, m0, coefficients)
        k2 = derivatives(x + 0.5 * h * k1, f1, m1, coefficients)
        k3 = derivatives(x + 0.5 * h * k2, f1, m1, coefficients)
        k4 = derivatives(x + h * k3, f2, m2, coefficients)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
