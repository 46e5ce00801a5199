"""The end of a control step, shared by the single env, the vector env and their compiled kernels.

Termination, reward and the last-state guard are pure functions written once, shape-polymorphic:
the state has its components on axis 0, so they take one vehicle (x shape (n,), scalar results)
or N vehicles (x shape (n, N), results shape (N,)), and numba compiles the one-vehicle form
inside the per-vehicle step kernels of bauv_gym.accel.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .sensors import measured_state


def where(condition, a, b):
    """np.where(condition, a, b); compiled one-vehicle code gets a scalar choice (bauv_gym._kernels: numba's np.where makes a
    0-d array), so this is a function of its own rather than np.where itself."""
    return np.where(condition, a, b)


EFFORT_WEIGHT = 0.01  # weight of (beta / max_bias_angle)^2 in the cost
COST_CAP = 100.0  # per-second tracking cost is capped at this value; see Rewards
HUGE_STATE = 1e6  # a terminated state is clipped to +-this, so the last observation stays finite in float32


class RewardParams(NamedTuple):
    """What the reward needs besides the step's values (see Rewards)."""

    error_scale: float
    max_bias_angle: float
    control_period: float
    episode_duration: float


class ObservationSettings(NamedTuple):
    """What write_observation needs besides a vehicle's values (constant for an env)."""

    reference_shape: np.ndarray  # r(t_k) / target, k = 0 ... max_episode_steps
    phase_table: np.ndarray  # (2, max_episode_steps + 1): sin, cos of the fin phase w_f t_k
    low: np.ndarray  # float32 bounds of the observation space
    high: np.ndarray
    n_state: int  # plant-state entries observed (observation="state": n; else 0)
    has_sensor_noise: bool
    noise_std: np.ndarray  # (n,) sensor noise standard deviations
    output_index: int


class ScalarOps:
    """The numpy functions the task functions use, for Python floats: numpy's per-call overhead
    on a scalar costs more than the whole RK4 step (pass `xp=ScalarOps` from Python)."""

    minimum = staticmethod(min)
    maximum = staticmethod(max)
    float32 = np.float32

    @staticmethod
    def where(condition, a, b):
        return a if condition else b


def outside_envelope(x: np.ndarray, envelope: np.ndarray):
    """True where any state leaves the safe envelope or is not finite; x has its components on axis 0."""
    inside = np.abs(x[0]) <= envelope[0]  # NaN compares False, so it counts as outside
    for i in range(1, x.shape[0]):
        inside = inside & (np.abs(x[i]) <= envelope[i])
    return np.logical_not(inside)


def all_finite(x: np.ndarray):
    """True where every component of x is finite (axis 0)."""
    finite = np.isfinite(x[0])
    for i in range(1, x.shape[0]):
        finite = finite & np.isfinite(x[i])
    return finite


def finite_last_state(x):
    """A terminated state made finite and bounded (NaN -> 0, beyond +-HUGE_STATE -> +-HUGE_STATE), so the last observation stays finite.

    Elementwise: an array or one number (compiled per-vehicle code calls it per component).
    """
    return np.minimum(np.maximum(where(np.isnan(x), 0.0, x), -HUGE_STATE), HUGE_STATE)


def square(x):
    """x ** 2 as Python and numpy compute it (libm's pow for a float; bauv_gym.accel gives compiled code the same pow,
    where LLVM would fold it to x * x, which rounds differently in about 1 case in 2000)."""
    return x**2


def step_reward(error, finite, terminated, bias_angle, time, p: RewardParams, xp=np):
    """r = -T_c [min((e / e_s)^2, 100) + 0.01 (beta / beta_max)^2], minus 100 (t_end - t) on termination."""
    ratio = xp.minimum(abs(error / p.error_scale), 1e3)  # |e / e_s| > 10 costs the cap; no float overflow on huge e
    tracking = xp.where(finite, xp.minimum(square(ratio), COST_CAP), COST_CAP)
    cost = tracking + EFFORT_WEIGHT * square(bias_angle / p.max_bias_angle)
    penalty = xp.where(terminated, COST_CAP * xp.maximum(p.episode_duration - time, 0.0), 0.0)
    return -cost * p.control_period - penalty


def end_of_step(x: np.ndarray, envelope: np.ndarray, output_index: int, reference, time, bias_angle, p: RewardParams):
    """(reward, terminated) of the step that ended in x; a terminated x is made finite in place (finite_last_state).

    `reference` is r at the step's end time `time`, `bias_angle` the commanded (clipped) angle.
    """
    terminated = outside_envelope(x, envelope)
    finite = np.logical_not(terminated) | all_finite(x)
    reward = step_reward(x[output_index] - reference, finite, terminated, bias_angle, time, p)
    for i in range(x.shape[0]):
        x[i] = where(terminated, finite_last_state(x[i]), x[i])
    return reward, terminated


def measured(x, bias, noise, vehicle, step_index, i: int, o: ObservationSettings):
    """Component i of a vehicle's state as its sensors report it (sensors.measured_state), x itself without sensor noise.

    `vehicle` indexes the last axis of x (n, N) and bias (n, N) and the first of the noise block (N, steps, n + 1), read at
    row step_index mod steps (an empty block, shape[0] = 0: no per-step noise); an index or an index array.
    """
    if not o.has_sensor_noise:
        return x[i, vehicle]
    draw = noise[vehicle, step_index % noise.shape[1], i] if noise.shape[0] > 0 else 0.0
    return measured_state(x[i, vehicle], bias[i, vehicle], o.noise_std[i], draw)


def observation_entry(value, low, high, xp=np):
    """One observation entry: float32, clipped to [low, high]."""
    return xp.minimum(xp.maximum(xp.float32(value), low), high)


def write_observation(out, vehicle, x, bias, noise, step_index, target, applied, o: ObservationSettings):
    """The observation of `vehicle` at step k into out[vehicle, :]: y, r, y - r, sin and cos of the fin phase, the measured
    state (o.n_state entries), then, where out has room, the applied angle; float32, clipped to [o.low, o.high].

    out (N, d); x, bias, noise as `measured`; step_index, target and applied are the vehicle's (numbers for one vehicle,
    arrays for an index array: the numpy path writes many vehicles in one call).
    """
    reference = target * o.reference_shape[step_index]
    y = measured(x, bias, noise, vehicle, step_index, o.output_index, o)
    out[vehicle, 0] = observation_entry(y, o.low[0], o.high[0])
    out[vehicle, 1] = observation_entry(reference, o.low[1], o.high[1])
    out[vehicle, 2] = observation_entry(y - reference, o.low[2], o.high[2])
    out[vehicle, 3] = observation_entry(o.phase_table[0, step_index], o.low[3], o.high[3])
    out[vehicle, 4] = observation_entry(o.phase_table[1, step_index], o.low[4], o.high[4])
    for i in range(o.n_state):
        out[vehicle, 5 + i] = observation_entry(measured(x, bias, noise, vehicle, step_index, i, o), o.low[5 + i], o.high[5 + i])
    last = 5 + o.n_state
    if out.shape[1] > last:
        out[vehicle, last] = observation_entry(applied, o.low[last], o.high[last])
