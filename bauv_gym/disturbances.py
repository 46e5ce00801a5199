"""External disturbances: constant load (thesis ch. 6, D_0), waves (ch. 6 Remark 2), water current.

Pure functions of arrays with any batch shape. The load acts on the heave / sway force and the
pitch / yaw moment, next to the fins' net load f_p, m_p (dynamics.py):

  load      F_d(t) = F_0 + A_F sin(w_w t + phi),  M_d(t) = M_0 + A_M sin(w_w t + phi)
  current   earth-frame speed V_c (dive: vertical, positive down; yaw: along Y), a first-order
            Gauss-Markov process  dV_c = -(V_c - mean) / T dt + std sqrt(2 / T) dW, discretised
            exactly per control step and held within it (T = inf: constant)

The current enters the hydrodynamic terms through the relative velocity (dynamics.py).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from .validation import checked_number

DISTURBANCE_KEYS = ("force", "moment", "wave", "current")
WAVE_KEYS = ("force", "moment", "frequency", "phase")
CURRENT_KEYS = ("speed", "std", "time_constant")


class Range(NamedTuple):
    """A value drawn per episode from U[low, high] (low == high: fixed)."""

    low: float
    high: float

    def draw(self, rng):
        """A float from a numpy Generator, an (N,) array from a realism.Generators (one draw each); a fixed range draws nothing."""
        return self.low if self.low == self.high else rng.uniform(self.low, self.high)


class DisturbanceSpec(NamedTuple):
    """Validated `disturbance` kwarg; every part zero (off) by default."""

    force: Range = Range(0.0, 0.0)  # N, F_0
    moment: Range = Range(0.0, 0.0)  # N m, M_0
    wave_force: Range = Range(0.0, 0.0)  # N, A_F
    wave_moment: Range = Range(0.0, 0.0)  # N m, A_M
    wave_frequency: Range | None = None  # Hz; None = the fin frequency (Remark 2)
    wave_phase: Range = Range(0.0, 0.0)  # rad
    current_speed: Range = Range(0.0, 0.0)  # m/s, the Gauss-Markov mean
    current_std: float = 0.0  # m/s, stationary standard deviation
    current_time_constant: float = math.inf  # s

    @property
    def has_load(self) -> bool:
        return any(r != Range(0.0, 0.0) for r in (self.force, self.moment, self.wave_force, self.wave_moment))

    @property
    def has_current(self) -> bool:
        return self.current_speed != Range(0.0, 0.0) or self.current_std > 0.0

    @property
    def is_off(self) -> bool:
        return not (self.has_load or self.has_current)


class DisturbanceDraw(NamedTuple):
    """One episode's disturbance (floats for one vehicle; for N, drawn by a realism.Generators, (N,) arrays where drawn and
    floats where fixed: `draw_values` gives the (8, N) array)."""

    force: Any
    moment: Any
    wave_force: Any
    wave_moment: Any
    wave_omega: Any  # rad/s
    wave_phase: Any
    current_mean: Any
    current_start: Any


def _range(name: str, value: Any, low_limit: float = -math.inf) -> Range:
    """A number or a (low, high) pair, finite, >= low_limit."""
    if isinstance(value, bool) or value is None:
        raise ValueError(f"{name}={value!r} is not valid; give a finite number or a (low, high) pair")
    if isinstance(value, (int, float, np.integer, np.floating)):
        low = high = float(value)
    else:
        try:
            pair = [float(v) for v in value]
        except (TypeError, ValueError):
            raise ValueError(f"{name}={value!r} is not valid; give a finite number or a (low, high) pair") from None
        if len(pair) != 2:
            raise ValueError(f"{name}={value!r} is not valid; a range has exactly two entries (low, high)")
        low, high = pair
    if not (math.isfinite(low) and math.isfinite(high)) or low > high or low < low_limit:
        bound = f", both >= {low_limit}" if low_limit > -math.inf else ""
        raise ValueError(f"{name}={value!r} is not valid; it must be finite with low <= high{bound}")
    return Range(low, high)


def _number(name: str, value: Any, low: float, high: float = math.inf, allow_high: bool = False) -> float:
    return checked_number(name, value, low, high, allow_inf=allow_high)


def _mapping(name: str, value: Any, keys: tuple[str, ...]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ValueError(f"{name}={value!r} is not valid; it must be a dict with keys from {keys}")
    unknown = sorted(set(value) - set(keys))
    if unknown:
        raise ValueError(f"unknown {name} key(s) {unknown}; valid keys are {keys}")
    return value


def disturbance_spec(value: dict[str, Any] | None) -> DisturbanceSpec:
    """Validate the `disturbance` kwarg (see the env docstring for its keys)."""
    if value is None:
        return DisturbanceSpec()
    value = _mapping("disturbance", value, DISTURBANCE_KEYS)
    parts: dict[str, Any] = {}
    if "force" in value:
        parts["force"] = _range("disturbance['force']", value["force"])
    if "moment" in value:
        parts["moment"] = _range("disturbance['moment']", value["moment"])
    if "wave" in value:
        wave = _mapping("disturbance['wave']", value["wave"], WAVE_KEYS)
        parts["wave_force"] = _range("disturbance['wave']['force']", wave.get("force", 0.0))
        parts["wave_moment"] = _range("disturbance['wave']['moment']", wave.get("moment", 0.0))
        frequency = wave.get("frequency", "fin")
        if not (isinstance(frequency, str) and frequency == "fin"):
            parts["wave_frequency"] = _range("disturbance['wave']['frequency'] (Hz, or 'fin')", frequency, low_limit=0.0)
        parts["wave_phase"] = _range("disturbance['wave']['phase']", wave.get("phase", 0.0))
    if "current" in value:
        current = _mapping("disturbance['current']", value["current"], CURRENT_KEYS)
        parts["current_speed"] = _range("disturbance['current']['speed']", current.get("speed", 0.0))
        parts["current_std"] = _number("disturbance['current']['std']", current.get("std", 0.0), 0.0)
        tc = _number("disturbance['current']['time_constant']", current.get("time_constant", math.inf), 0.0, allow_high=True)
        if tc == 0.0:
            raise ValueError("disturbance['current']['time_constant']=0 is not valid; it must be > 0 s (inf = constant)")
        parts["current_time_constant"] = tc
        if parts["current_std"] > 0.0 and math.isinf(tc):
            raise ValueError("disturbance['current']['std'] > 0 needs a finite 'time_constant' (s) for its Gauss-Markov process")
    return DisturbanceSpec(**parts)


def draw_disturbance(rng, spec: DisturbanceSpec, fin_omega: float) -> DisturbanceDraw:
    """Per-episode draws, in a fixed order; a fixed (low == high) part draws nothing. `rng`: a numpy Generator (floats) or
    a realism.Generators (each vehicle's generator draws the same sequence; (N,) arrays)."""
    frequency = Range(0.0, 0.0) if spec.wave_frequency is None else spec.wave_frequency
    ranges = (frequency, spec.force, spec.moment, spec.wave_force, spec.wave_moment, spec.wave_phase, spec.current_speed)
    drawn = [r for r in ranges if r.low != r.high]  # Range.draw of each in turn, as one call (the same numbers, in order)
    values = rng.uniform([r.low for r in drawn], [r.high for r in drawn]) if drawn else None
    column = iter(range(len(drawn)))
    f, force, moment, wave_force, wave_moment, phase, mean = (r.low if r.low == r.high else values[..., next(column)] for r in ranges)
    omega = fin_omega if spec.wave_frequency is None else 2.0 * math.pi * f
    start = mean + (spec.current_std * rng.standard_normal() if spec.current_std > 0.0 else 0.0)  # stationary start
    return DisturbanceDraw(force, moment, wave_force, wave_moment, omega, phase, mean, start)


def wave_sine(time: float, wave_omega: float, wave_phase: float) -> float:
    """sin(w_w t + phi), the wave's shape at `time` (s)."""
    return math.sin(wave_omega * time + wave_phase)


def disturbance_load(sine: float, force: float, moment: float, wave_force: float, wave_moment: float) -> tuple[float, float]:
    """(F_d, M_d) = (F_0 + A_F sine, M_0 + A_M sine): the constant D_0 part plus the wave (scalars; numba compiles it)."""
    return force + wave_force * sine, moment + wave_moment * sine


LOAD_FIELDS = ("force", "moment", "wave_force", "wave_moment", "wave_omega", "wave_phase")  # disturbance_load, then wave_sine


def draw_values(draw: DisturbanceDraw, n: int) -> np.ndarray:
    """The fields of a draw for n vehicles (floats, or (n,) arrays where drawn) as an (8, n) array, in DisturbanceDraw's order."""
    values = np.empty((len(draw), n))
    for row, value in zip(values, draw):
        row[:] = value
    return values


def load_parameters(draw: DisturbanceDraw | None) -> np.ndarray:
    """The draw's load parameters (one vehicle) as a (6,) array in disturbance_load's order (zeros: no load)."""
    if draw is None:
        return np.zeros(len(LOAD_FIELDS))
    return draw_values(draw, 1)[: len(LOAD_FIELDS), 0]  # LOAD_FIELDS are DisturbanceDraw's first fields


def current_decay(spec: DisturbanceSpec, control_period: float) -> tuple[float, float]:
    """(decay, drive std) of the exact one-step Gauss-Markov update (decay = 1, drive = 0: constant)."""
    if math.isinf(spec.current_time_constant):
        return 1.0, 0.0
    decay = math.exp(-control_period / spec.current_time_constant)
    return decay, spec.current_std * math.sqrt(1.0 - decay * decay)


def current_step(current, mean, decay: float, drive_std: float, noise):
    """V_c(k+1) = mean + e^{-T_c/T} (V_c(k) - mean) + std sqrt(1 - e^{-2 T_c/T}) xi_k."""
    return mean + decay * (current - mean) + drive_std * noise
