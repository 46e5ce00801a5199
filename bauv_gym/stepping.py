"""One control step end to end: stage inputs, plant update, termination, reward, end fin load, and for the
vector env the observation and info rows (task.write_observation, step_info).

Composition only: every equation lives in dynamics / fins / integrate / realism / task. The same
functions serve the single env (one vehicle), the compiled vector kernel (a `prange` loop over
vehicles calling the one-vehicle functions on scalars and small buffers, see bauv_gym.accel) and
the numpy vector path (`batch_step`: the very functions on (n, N) arrays). Layouts, vehicle axis
last where it is read as rows: x (n, N), stage inputs (S, 4[, N]); the per-vehicle tables are read whole, so the
vehicle comes before them: fin load tables (P, N, S, 4) and linear tables (P, N, n), read at phase `column`.
"""

from __future__ import annotations

import numpy as np

from .disturbances import current_step
from .fins import fin_load, net_fin_load
from .integrate import BIAS_ANGLE, DISTURBANCE_FORCE, DISTURBANCE_MOMENT, N_STAGE_INPUTS, N_WORK, rk4_advance
from .realism import StageSettings, fill_stage_inputs, vehicle_stage_inputs
from .task import ObservationSettings, RewardParams, end_of_step, where, write_observation

prange = range  # bauv_gym._kernels sets numba.prange (range in Python and in serial compiled code)
CHUNK = 256  # vehicles per work buffer in vector_step (its allocation is paid once a chunk)


def net_fin_load_at(table_row, bias_angle, d_cg):
    """fins.fin_load then fins.net_fin_load: (f_p, m_p) of both fins for a row (or rows) of a fin load table."""
    force, moment = fin_load(table_row, bias_angle)
    return net_fin_load(force, moment, d_cg)


def end_fin_load(inputs: np.ndarray, loads: np.ndarray, d_cg: float):
    """Net fin force and moment at the step's end (the info's fin_force, fin_moment)."""
    return net_fin_load_at(loads[loads.shape[0] - 1], inputs[inputs.shape[0] - 1, BIAS_ANGLE], d_cg)


def nonlinear_step(rates, x, inputs, loads, h, coefficients, envelope, output_index, reference, time, bias_angle, p: RewardParams, d_cg):
    """RK4 over the step (x in place), then task.end_of_step: (reward, terminated, f_p, m_p)."""
    rk4_advance(rates, x, inputs, loads, h, coefficients)
    reward, terminated = end_of_step(x, envelope, output_index, reference, time, bias_angle, p)
    f_p, m_p = end_fin_load(inputs, loads, d_cg)
    return reward, terminated, f_p, m_p


def hold_update(x, start, A_d, B_d, D_d, beta) -> None:
    """Eq. 6.4, the exact hold update x' = A_d x + B_d beta + D_d, x in place (start: a buffer of x's length)."""
    n = x.shape[0]
    for r in range(n):
        start[r] = x[r]
    for r in range(n):
        total = A_d[r, 0] * start[0]
        for c in range(1, n):
            total = total + A_d[r, c] * start[c]
        x[r] = total + B_d[r] * beta + D_d[r]


def linear_step(x, work, A_d, B_d, D_d, inputs, loads, envelope, output_index, reference, time, bias_angle, p: RewardParams, d_cg):
    """hold_update with beta held (stage 0's), then task.end_of_step."""
    hold_update(x, work[0], A_d, B_d, D_d, inputs[0, BIAS_ANGLE])
    reward, terminated = end_of_step(x, envelope, output_index, reference, time, bias_angle, p)
    f_p, m_p = end_fin_load(inputs, loads, d_cg)
    return reward, terminated, f_p, m_p


# rows of the vector step's info block (stepping writes them; vector.py names them), and of its flags block
INFO_ROWS = ("time", "reference", "tracking_error", "bias_angle", "applied_bias_angle", "true_output", "fin_force", "fin_moment",
             "disturbance_force", "disturbance_moment", "current")
TIME, REFERENCE, TRACKING_ERROR, BIAS, APPLIED, TRUE_OUTPUT, FIN_FORCE, FIN_MOMENT, LOAD_FORCE, LOAD_MOMENT, ACTING_CURRENT = range(11)
TERMINATED, TRUNCATED = range(2)


def clipped_command(action, resetting, max_bias_angle):
    """(bias angle, clipped): the action limited to +-beta_max; 0 for a vehicle that autoresets (its action is ignored)."""
    beta = where(resetting, 0.0, action)
    clipped = np.abs(beta) > max_bias_angle
    return where(clipped, np.copysign(max_bias_angle, beta), beta), clipped


def step_info(info, vehicle, x, step_index, target, bias_angle, applied, f_p, m_p, load_force, load_moment, current, control_period,
              reference_shape, output_index):
    """The info rows (INFO_ROWS) of `vehicle` (an index, or an index array with array values) at step_index into info[:, vehicle]."""
    reference = target * reference_shape[step_index]
    y = x[output_index, vehicle]
    info[TIME, vehicle] = step_index * control_period
    info[REFERENCE, vehicle] = reference
    info[TRACKING_ERROR, vehicle] = y - reference
    info[BIAS, vehicle] = bias_angle
    info[APPLIED, vehicle] = applied
    info[TRUE_OUTPUT, vehicle] = y
    info[FIN_FORCE, vehicle] = f_p
    info[FIN_MOMENT, vehicle] = m_p
    info[LOAD_FORCE, vehicle] = load_force
    info[LOAD_MOMENT, vehicle] = load_moment
    info[ACTING_CURRENT, vehicle] = current


def vector_step(rates, x, actions, resetting, step_index, loads, column, end_inputs, delay_line, rate_limited, applied, load, current,
                s: StageSettings, h, coefficients, linear, A_d, B_table, D_table, envelope, target, p: RewardParams, d_cg,
                o: ObservationSettings, sensor_bias, noise, current_mean, current_decay, clipped_actions, max_steps,
                reward, flags, obs, info, scratch_inputs, scratch_state, scratch_work):
    """One control step of N vehicles, one vehicle at a time (compiled with prange by bauv_gym.accel), to the outputs.

    actions (N,) are clipped (clipped_command; counted in clipped_actions); x (n, N) is advanced in place, step_index
    incremented, current advanced (Gauss-Markov, with noise[:, k, -1]); end_inputs (4, N) gets each vehicle's last
    stage inputs. Written: reward (N,), flags (2, N) (terminated, truncated at max_steps), obs (N, d) (task.write_observation
    at the new step, noise row k + 1 of the block; noise (N, steps, n + 1), empty: none), info (11, N) (step_info). B_table, D_table (P, N, n) are read at
    `column` (model="linear"), as loads (P, N, S, 4). A vehicle that autoresets is stepped with beta = 0; the caller resets it.
    """
    n, n_vehicles, n_stages = x.shape[0], x.shape[1], loads.shape[2]
    last_step = o.reference_shape.shape[0] - 1
    n_block, has_noise = noise.shape[1], noise.shape[0] > 0
    for chunk in prange((n_vehicles + CHUNK - 1) // CHUNK):
        inputs, state, work = scratch_inputs[chunk], scratch_state[chunk], scratch_work[chunk]
        for i in range(chunk * CHUNK, min(n_vehicles, (chunk + 1) * CHUNK)):
            command, clipped = clipped_command(actions[i], resetting[i], s.max_bias_angle)
            clipped_actions[i] += clipped
            k = step_index[i]
            if s.ideal:
                for j in range(n_stages):
                    inputs[j, BIAS_ANGLE] = command
            else:
                vehicle_stage_inputs(inputs, i, command, k, delay_line, rate_limited, applied, load, current[i], s)
            for r in range(n):
                state[r] = x[r, i]
            kn = min(k + 1, last_step)  # (min: an autoresetting vehicle may be one step past the tables; it is reset)
            reference = target[i] * o.reference_shape[kn]
            if linear:
                out = linear_step(state, work, A_d, B_table[column, i], D_table[column, i], inputs, loads[column, i],
                                  envelope, o.output_index, reference, (k + 1) * s.control_period, command, p, d_cg)
            else:
                out = nonlinear_step(rates, state, inputs, loads[column, i], h, coefficients, envelope, o.output_index,
                                     reference, (k + 1) * s.control_period, command, p, d_cg)
            for r in range(n):
                x[r, i] = state[r]
            reward[i], terminated, f_p, m_p = out
            for c in range(N_STAGE_INPUTS):
                end_inputs[c, i] = inputs[n_stages - 1, c]
            acting = current[i]
            if s.has_current and has_noise:
                current[i] = current_step(acting, current_mean[i], current_decay[0], current_decay[1], noise[i, k % n_block, n])
            step_index[i] = k + 1
            flags[TERMINATED, i] = terminated
            flags[TRUNCATED, i] = not terminated and k + 1 >= max_steps
            step_info(info, i, x, kn, target[i], command, end_inputs[BIAS_ANGLE, i], f_p, m_p, end_inputs[DISTURBANCE_FORCE, i],
                      end_inputs[DISTURBANCE_MOMENT, i], acting, s.control_period, o.reference_shape, o.output_index)
            write_observation(obs, i, x, sensor_bias, noise, kn, target[i], end_inputs[BIAS_ANGLE, i], o)


def batch_step(rates, x, actions, resetting, step_index, loads, column, end_inputs, delay_line, rate_limited, applied, load, current,
               s: StageSettings, h, coefficients, linear, A_d, B_table, D_table, envelope, target, p: RewardParams, d_cg,
               o: ObservationSettings, sensor_bias, noise, current_mean, current_decay, clipped_actions, max_steps,
               reward, flags, obs, info, scratch_inputs, scratch_state, scratch_work):
    """vector_step on (n, N) arrays: the same functions, each called once for all vehicles (the numpy path)."""
    n_stages, vehicles = loads.shape[2], np.arange(x.shape[1])
    command, clipped = clipped_command(actions, resetting, s.max_bias_angle)
    clipped_actions += clipped
    k = step_index.copy()
    inputs = np.zeros((n_stages, N_STAGE_INPUTS, x.shape[1]))
    if s.ideal:
        inputs[:, BIAS_ANGLE] = command
    else:
        fill_stage_inputs(inputs, command, k, delay_line, rate_limited, applied, s.offsets, s.lag_decay, s.control_period,
                          s.rate_limit, s.time_constant, s.max_bias_angle, load, current, s.has_load, s.has_current)
    kn = np.minimum(k + 1, o.reference_shape.shape[0] - 1)
    reference = target * o.reference_shape[kn]
    work = np.empty((N_WORK,) + x.shape)
    with np.errstate(over="ignore", invalid="ignore"):  # as compiled code: a vehicle past its envelope may overflow; it ends here
        if linear:
            out = linear_step(x, work, A_d, B_table[column].T, D_table[column].T, inputs, loads[column].transpose(1, 0, 2), envelope[:, None],
                              o.output_index, reference, (k + 1) * s.control_period, command, p, d_cg)
        else:
            out = nonlinear_step(rates, x, inputs, loads[column].transpose(1, 0, 2), h, coefficients, envelope[:, None], o.output_index,
                                 reference, (k + 1) * s.control_period, command, p, d_cg)
        reward[:], terminated, f_p, m_p = out
        end_inputs[:] = inputs[n_stages - 1]
        acting = current.copy()
        if s.has_current and noise.shape[0] > 0:
            current[:] = current_step(acting, current_mean, current_decay[0], current_decay[1], noise[vehicles, k % noise.shape[1], x.shape[0]])
        step_index += 1
        flags[TERMINATED] = terminated
        flags[TRUNCATED] = ~terminated & (k + 1 >= max_steps)
        step_info(info, vehicles, x, kn, target, command, end_inputs[BIAS_ANGLE], f_p, m_p, end_inputs[DISTURBANCE_FORCE],
                  end_inputs[DISTURBANCE_MOMENT], acting, s.control_period, o.reference_shape, o.output_index)
        write_observation(obs, vehicles, x, sensor_bias, noise, kn, target, end_inputs[BIAS_ANGLE], o)


def vector_hold_update(x, A_d, B_table, D_table, column, beta, scratch_state, scratch_work) -> None:
    """hold_update alone for N vehicles (x (n, N) in place, beta (N,)), the loop of vector_step without the rest of the step:
    what benchmarks.speed measures as the ceiling of model="linear" (no stage inputs, reward, observation or info)."""
    n, n_vehicles = x.shape[0], x.shape[1]
    for chunk in prange((n_vehicles + CHUNK - 1) // CHUNK):
        state, work = scratch_state[chunk], scratch_work[chunk]
        for i in range(chunk * CHUNK, min(n_vehicles, (chunk + 1) * CHUNK)):
            for r in range(n):
                state[r] = x[r, i]
            hold_update(state, work[0], A_d, B_table[column, i], D_table[column, i], beta[i])
            for r in range(n):
                x[r, i] = state[r]
