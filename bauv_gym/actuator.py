"""Fin bias-angle actuator: transport delay, rate limit, first-order lag, saturation (in that order).

Scalar functions of one vehicle (plain floats, so numba compiles them and the vector env loops
over vehicles calling the very same code, see realism.fill_stage_inputs). Between control steps
the command that leaves the delay line is held (zero-order hold); within a step the rate limiter
and the lag are solved in closed form at any time s in [0, T_c], so the RK4 stages see the exact
applied angle:

  rate limiter     c(s) = c0 + sign(u - c0) R s  for s < s* = |u - c0| / R,   c(s) = u after
  first-order lag  tau a_dot = c - a          (tau = 0: a = c)
    ramp (s < s*):  a(s) = c(s) - rho tau + (a0 - c0 + rho tau) exp(-s / tau),  rho = sign(u - c0) R
    hold (s >= s*): a(s) = u + (a(s*) - u) exp(-(s - s*) / tau)
  saturation       beta = min(max(a, -beta_max), beta_max)

Because the lag is fed by a signal whose rate never exceeds R, |a_dot| <= R as well. The delay
line is a ring of d slots: the command of step k is read back at step k + d (slot k mod d).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class ActuatorParams(NamedTuple):
    """Validated actuator settings (see the env kwargs `actuator_*`)."""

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
    """What the actuator remembers between control steps, for a batch of vehicles (last axis)."""

    delay_line: np.ndarray  # (d, N): ring of commands in transit
    rate_limited: np.ndarray  # (N,): c, the rate limiter's output at the start of the next step
    applied: np.ndarray  # (N,): a, the lag's output (unsaturated) at the start of the next step


def rest_state(params: ActuatorParams, num_vehicles: int) -> ActuatorState:
    """The actuator at rest: zero angle everywhere (the thesis starts from beta = 0)."""
    return ActuatorState(np.zeros((params.delay_steps, num_vehicles)), np.zeros(num_vehicles), np.zeros(num_vehicles))


def rate_limited_at(s: float, command: float, start: float, rate_limit: float) -> float:  # c(s)
    """c(s): the rate limiter's output s seconds into a step with `command` held, from `start`."""
    if rate_limit == math.inf:
        return command
    reach = rate_limit * s
    if command - start > reach:
        return start + reach
    if command - start < -reach:
        return start - reach
    return command


def lag_knee(command: float, rate_start: float, lag_start: float, rate_limit: float, time_constant: float, step_end: float) -> tuple[float, float, float]:
    """(s*, rho, a(s*)) of a step: when the rate limiter reaches the command, its ramp rate, the lag then.

    s* = 0 without a rate limit (or when c0 = u already); a(s*) is needed only when s* falls inside
    the step (s* <= step_end), so it is not computed otherwise.
    """
    if rate_limit == math.inf or command == rate_start:
        return 0.0, 0.0, lag_start
    s_star = abs(command - rate_start) / rate_limit
    rho = math.copysign(rate_limit, command - rate_start)
    if s_star > step_end:  # the ramp lasts the whole step (at s = s* = step_end the hold formula needs a(s*))
        return s_star, rho, math.nan
    if time_constant == 0.0:
        return s_star, rho, command
    tau = time_constant
    return s_star, rho, command - rho * tau + (lag_start - rate_start + rho * tau) * math.exp(-s_star / tau)


def lagged_at(s: float, decay: float, command: float, rate_start: float, lag_start: float, time_constant: float,
              s_star: float, rho: float, a_star: float) -> float:
    """a(s) before saturation: the first-order lag of the rate-limited command, in closed form.

    `decay` = exp(-s / tau) (any value when tau = 0); (s_star, rho, a_star) from `lag_knee`.
    """
    if time_constant == 0.0:
        return rate_start + rho * s if s < s_star else command
    tau = time_constant
    if s < s_star:  # ramp
        return rate_start + rho * s - rho * tau + (lag_start - rate_start + rho * tau) * decay
    if s_star == 0.0:  # the whole step holds the command
        return command + (lag_start - command) * decay
    return command + (a_star - command) * math.exp(-(s - s_star) / tau)


def saturated(angle: float, max_bias_angle: float) -> float:
    """Saturation at +-beta_max."""
    return min(max(angle, -max_bias_angle), max_bias_angle)
