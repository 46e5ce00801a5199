"""One control step end to end: stage inputs, plant update, termination, reward, end fin load.

Composition only: every equation lives in dynamics / fins / integrate / realism / task. The same
functions serve the single env (one vehicle), the compiled vector kernel (a `prange` loop over
vehicles calling the one-vehicle functions on scalars and small buffers, see bauv_gym.accel) and
the numpy vector path (`batch_step`: the very functions on (n, N) arrays). Layouts, vehicle axis
last where it is read as rows: x (n, N), stage inputs (S, 4[, N]); the per-vehicle tables are read whole, so the
vehicle comes before them: fin load tables (P, N, S, 4) and linear tables (P, N, n), read at phase `column`.
"""

from __future__ import annotations

import numpy as np

from .fins import fin_load, net_fin_load
from .integrate import BIAS_ANGLE, N_STAGE_INPUTS, N_WORK, rk4_advance
from .realism import StageSettings, fill_stage_inputs, vehicle_stage_inputs
from .task import RewardParams, end_of_step

prange = range  # accel swaps in numba.prange for the compiled vector kernel
CHUNK = 256  # vehicles per work buffer in vector_step (its allocation is paid once a chunk)


def end_fin_load(inputs: np.ndarray, loads: np.ndarray, d_cg: float):
    """Net fin force and moment at the step's end (the info's fin_force, fin_moment)."""
    force, moment = fin_load(loads[loads.shape[0] - 1], inputs[inputs.shape[0] - 1, BIAS_ANGLE])
    return net_fin_load(force, moment, d_cg)


def nonlinear_step(rates, x, inputs, loads, h, coefficients, envelope, output_index, reference, time, bias_angle, p: RewardParams, d_cg):
    """RK4 over the step (x in place), then task.end_of_step: (reward, terminated, f_p, m_p)."""
    rk4_advance(rates, x, inputs, loads, h, coefficients)
    reward, terminated = end_of_step(x, envelope, output_index, reference, time, bias_angle, p)
    f_p, m_p = end_fin_load(inputs, loads, d_cg)
    return reward, terminated, f_p, m_p


def linear_step(x, work, A_d, B_d, D_d, inputs, loads, envelope, output_index, reference, time, bias_angle, p: RewardParams, d_cg):
    """The exact hold update x' = A_d x + B_d beta + D_d (beta held: stage 0's), then task.end_of_step."""
    start, beta = work[0], inputs[0, BIAS_ANGLE]
    n = x.shape[0]
    for r in range(n):
        start[r] = x[r]
    for r in range(n):
        total = A_d[r, 0] * start[0]
        for c in range(1, n):
            total = total + A_d[r, c] * start[c]
        x[r] = total + B_d[r] * beta + D_d[r]
    reward, terminated = end_of_step(x, envelope, output_index, reference, time, bias_angle, p)
    f_p, m_p = end_fin_load(inputs, loads, d_cg)
    return reward, terminated, f_p, m_p


def vector_step(rates, x, command, step_index, loads, column, end_inputs, delay_line, rate_limited, applied, load, current,
                s: StageSettings, h, coefficients, linear, A_d, B_table, D_table, envelope, output_index, target, reference_shape,
                p: RewardParams, d_cg, reward, terminated, fin_force, fin_moment):
    """One control step of N vehicles, one vehicle at a time (compiled with prange by bauv_gym.accel).

    x (n, N) is advanced in place; end_inputs (4, N) gets each vehicle's last stage inputs; reward,
    terminated, fin_force, fin_moment (N,) are written. B_table, D_table (P, N, n) are read at
    `column` (model="linear"), as loads (P, N, S, 4).
    """
    n, n_vehicles, n_stages = x.shape[0], x.shape[1], loads.shape[2]
    last_step = reference_shape.shape[0] - 1
    for chunk in prange((n_vehicles + CHUNK - 1) // CHUNK):
        inputs = np.zeros((n_stages, N_STAGE_INPUTS))
        state = np.empty(n)
        work = np.empty((N_WORK, n))
        for i in range(chunk * CHUNK, min(n_vehicles, (chunk + 1) * CHUNK)):
            if s.ideal:
                for j in range(n_stages):
                    inputs[j, BIAS_ANGLE] = command[i]
            else:
                vehicle_stage_inputs(inputs, i, command[i], step_index[i], delay_line, rate_limited, applied, load, current[i], s)
            for r in range(n):
                state[r] = x[r, i]
            k = step_index[i] + 1
            reference = target[i] * reference_shape[min(k, last_step)]
            if linear:
                out = linear_step(state, work, A_d, B_table[column, i], D_table[column, i], inputs, loads[column, i],
                                  envelope, output_index, reference, k * s.control_period, command[i], p, d_cg)
            else:
                out = nonlinear_step(rates, state, inputs, loads[column, i], h, coefficients, envelope, output_index,
                                     reference, k * s.control_period, command[i], p, d_cg)
            for r in range(n):
                x[r, i] = state[r]
            reward[i], terminated[i], fin_force[i], fin_moment[i] = out
            for c in range(N_STAGE_INPUTS):
                end_inputs[c, i] = inputs[n_stages - 1, c]


def batch_step(rates, x, command, step_index, loads, column, end_inputs, delay_line, rate_limited, applied, load, current,
               s: StageSettings, h, coefficients, linear, A_d, B_table, D_table, envelope, output_index, target, reference_shape,
               p: RewardParams, d_cg, reward, terminated, fin_force, fin_moment):
    """vector_step on (n, N) arrays: the same functions, each called once for all vehicles (the numpy path)."""
    n_stages = loads.shape[2]
    inputs = np.zeros((n_stages, N_STAGE_INPUTS, x.shape[1]))
    if s.ideal:
        inputs[:, BIAS_ANGLE] = command
    else:
        fill_stage_inputs(inputs, command, step_index, delay_line, rate_limited, applied, s.offsets, s.lag_decay, s.control_period,
                          s.rate_limit, s.time_constant, s.max_bias_angle, load, current, s.has_load, s.has_current)
    k = step_index + 1
    reference = target * reference_shape[np.minimum(k, reference_shape.shape[0] - 1)]
    work = np.empty((N_WORK,) + x.shape)
    with np.errstate(over="ignore", invalid="ignore"):  # as compiled code: a vehicle past its envelope may overflow; it ends here
        if linear:
            out = linear_step(x, work, A_d, B_table[column].T, D_table[column].T, inputs, loads[column].transpose(1, 0, 2), envelope[:, None], output_index,
                              reference, k * s.control_period, command, p, d_cg)
        else:
            out = nonlinear_step(rates, x, inputs, loads[column].transpose(1, 0, 2), h, coefficients, envelope[:, None], output_index, reference,
                                 k * s.control_period, command, p, d_cg)
    reward[:], terminated[:], fin_force[:], fin_moment[:] = out
    end_inputs[:] = inputs[n_stages - 1]
