"""Fin bias-angle actuator: transport delay, rate limit, first-order lag, saturation (in that order).

Pure functions of arrays with any batch shape (one vehicle: scalars; N vehicles: shape (N,)), so
the single env and the vector env run the same code. Between control steps the command that
leaves the delay line is held (zero-order hold); within a step the rate limiter and the lag are
solved in closed form at any time s in [0, T_c], so the RK4 stages see the exact applied angle:

  rate limiter   c(s) = c0 + sign(u - c0) R s  for s < s* = |u - c0| / R,   c(s) = u after
  first-order lag  tau a_dot = c - a          (tau = 0: a = c)
    ramp (s < s*):  a(s) = c(s) - rho tau + (a0 - c0 + rho tau) exp(-s / tau),  rho = sign(u - c0) R
    hold (s >= s*): a(s) = u + (a(s*) - u) exp(-(s - s*) / tau)
  saturation     beta = clip(a, -beta_max, beta_max)

Because the lag is fed by a signal whose rate never exceeds R, |a_dot| <= R as well.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class ActuatorParams(NamedTuple):
    """Validated actuator settings (see envs kwargs `actuator_*`)."""

    delay_steps: int  # control steps of transport delay, >= 0
    rate_limit: float  # rad/s, math.inf = none
    time_constant: float  # s, 0 = none
    max_bias_angle: float  # rad

    @property
    def is_ideal(self) -> bool:
        """True when the applied angle equals the command (the thesis's actuator)."""
        return self.delay_steps == 0 and math.isinf(self.rate_limit) and self.time_constant == 0.0

    @property
    def holds_within_step(self) -> bool:
        """True when the applied angle is constant within a control step (no rate limit, no lag)."""
        return math.isinf(self.rate_limit) and self.time_constant == 0.0


class ActuatorState(NamedTuple):
    """What the actuator remembers between control steps (shape (d,) + batch for the delay line)."""

    delay_line: np.ndarray  # commands still in transit, oldest first
    rate_limited: np.ndarray  # c: rate limiter output at the start of the next step
    applied: np.ndarray  # a: lag output (the applied angle) at the start of the next step


def rest_state(params: ActuatorParams, batch_shape: tuple[int, ...] = ()) -> ActuatorState:
    """The actuator at rest: zero angle everywhere (the thesis starts from beta = 0)."""
    return ActuatorState(np.zeros((params.delay_steps,) + batch_shape), np.zeros(batch_shape), np.zeros(batch_shape))


def delayed_command(delay_line: np.ndarray, command) -> tuple[np.ndarray, np.ndarray]:
    """Transport delay of len(delay_line) control steps: (command leaving the line, new line)."""
    if delay_line.shape[0] == 0:
        return np.asarray(command, dtype=float), delay_line
    new_line = np.concatenate([delay_line[1:], np.asarray(command, dtype=float)[None]], axis=0)
    return delay_line[0], new_line


def applied_angles(command, rate_limited, applied, offsets: np.ndarray, params: ActuatorParams) -> np.ndarray:
    """Applied bias angle at times `offsets` (s, from the step start, shape (S,)), shape (S,) + batch.

    `command` is the delayed command u held over the step; `rate_limited` (c0) and `applied` (a0)
    the actuator state at the step start. The lag state is the unsaturated a.
    """
    u = np.asarray(command, dtype=float)
    c0 = np.asarray(rate_limited, dtype=float)
    a0 = np.asarray(applied, dtype=float)
    s = np.asarray(offsets, dtype=float).reshape((-1,) + (1,) * u.ndim)
    R, tau = params.rate_limit, params.time_constant
    if math.isinf(R):
        s_star = np.zeros_like(u)
        rho = np.zeros_like(u)
        c = np.broadcast_to(u, np.broadcast_shapes(s.shape, u.shape))
    else:
        s_star = np.abs(u - c0) / R
        rho = np.sign(u - c0) * R
        c = np.where(s < s_star, c0 + rho * s, u)
    if tau == 0.0:
        a = c
    else:
        a_ramp = c0 + rho * s - rho * tau + (a0 - c0 + rho * tau) * np.exp(-s / tau)
        a_star = c0 + rho * s_star - rho * tau + (a0 - c0 + rho * tau) * np.exp(-s_star / tau)
        a_hold = u + (a_star - u) * np.exp(-np.maximum(s - s_star, 0.0) / tau)
        a = np.where(s < s_star, a_ramp, a_hold)
    return np.clip(a, -params.max_bias_angle, params.max_bias_angle)


def rate_limited_at(command, rate_limited, duration: float, params: ActuatorParams) -> np.ndarray:
    """c(duration): the rate limiter's output after `duration` s of the held command."""
    u = np.asarray(command, dtype=float)
    if math.isinf(params.rate_limit):
        return u.copy()
    c0 = np.asarray(rate_limited, dtype=float)
    return c0 + np.clip(u - c0, -params.rate_limit * duration, params.rate_limit * duration)


def unsaturated_applied_at(command, rate_limited, applied, duration: float, params: ActuatorParams) -> np.ndarray:
    """a(duration) before saturation: the lag state carried into the next step."""
    if params.time_constant == 0.0:
        return rate_limited_at(command, rate_limited, duration, params)
    wide = params._replace(max_bias_angle=math.inf)
    return applied_angles(command, rate_limited, applied, np.array([duration]), wide)[0]


def actuator_step(state: ActuatorState, command, offsets: np.ndarray, params: ActuatorParams) -> tuple[np.ndarray, ActuatorState]:
    """One control step: (applied angle at `offsets`, shape (S,) + batch; the state at the step end).

    offsets[-1] must be the control period (the RK4 stage times run from 0 to T_c).
    """
    u, line = delayed_command(state.delay_line, command)
    if params.holds_within_step:
        held = np.clip(u, -params.max_bias_angle, params.max_bias_angle)
        angles = np.broadcast_to(held, (len(offsets),) + np.shape(held))
        return angles, ActuatorState(line, np.array(u, dtype=float), np.array(u, dtype=float))
    angles = applied_angles(u, state.rate_limited, state.applied, offsets, params)
    period = float(offsets[-1])
    c_end = rate_limited_at(u, state.rate_limited, period, params)
    a_end = unsaturated_applied_at(u, state.rate_limited, state.applied, period, params)
    return angles, ActuatorState(line, c_end, a_end)
