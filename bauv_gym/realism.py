"""The realism layer's settings: validation of the env kwargs and the `realism` presets.

Everything here is configuration; the equations live in actuator.py, sensors.py and
disturbances.py. Every feature is off in the "thesis" preset (the default), so the default env
is the thesis's ideal world: instant actuator, exact measurements, no disturbance, start at rest.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from .actuator import ActuatorParams, lag_knee, lagged_at, rate_limited_at, saturated
from .disturbances import DisturbanceDraw, DisturbanceSpec, disturbance_load, disturbance_spec, draw_disturbance, wave_sine
from .integrate import BIAS_ANGLE, CURRENT, DISTURBANCE_FORCE, DISTURBANCE_MOMENT
from .sensors import noise_block
from .validation import checked_number

REALISM_PRESETS = ("thesis", "realistic")
REALISM_KWARGS = (
    "actuator_delay_steps",
    "actuator_rate_limit",
    "actuator_time_constant",
    "sensor_noise_std",
    "sensor_bias_std",
    "disturbance",
    "initial_state_range",
)

# The "realistic" preset. Sources and reasoning: docs/model.md, "Realism layer".
ACTUATOR_DELAY = 0.03125  # s: 4 control steps at the default 128 Hz (servo command + sensor latency)
# The bias angle is set by the same pitch (yaw) actuator that oscillates the fin at f = 8 Hz (eq. 2.2),
# so that actuator has a bandwidth above f and rate to spare only beyond the oscillation's own rate:
ACTUATOR_RATE_LIMIT = 10.0  # rad/s: bias-rate headroom of a fast servo (~30 rad/s) after a +-20 deg, 8 Hz oscillation (~18 rad/s)
ACTUATOR_TIME_CONSTANT = 0.01  # s: a first-order lag passing 8 Hz with <= 10 % amplitude loss needs tau < 1 / (2 pi 8 * 2.1)
REALISTIC = {
    "dive": {
        "sensor_noise_std": {"z": 0.01, "w": 0.01, "q": math.radians(0.5), "theta": math.radians(0.2)},
        "sensor_bias_std": {"z": 0.005},
        "disturbance": {
            "force": (-5.0, 5.0),
            "moment": (-0.5, 0.5),
            "wave": {"force": (0.0, 10.0), "moment": (0.0, 1.0), "frequency": "fin", "phase": (-math.pi, math.pi)},
            "current": {"speed": (-0.02, 0.02), "std": 0.01, "time_constant": 20.0},
        },
        "initial_state_range": {"w": 0.02, "q": 0.02, "z": 0.2, "theta": math.radians(2.0)},
    },
    "yaw": {
        "sensor_noise_std": {"psi": math.radians(0.5), "v": 0.01, "r": math.radians(0.5), "X": 0.5, "Y": 0.5},
        "sensor_bias_std": {"psi": math.radians(0.25)},
        "disturbance": {
            "force": (-5.0, 5.0),
            "moment": (-0.05, 0.05),
            "wave": {"force": (0.0, 10.0), "moment": (0.0, 0.1), "frequency": "fin", "phase": (-math.pi, math.pi)},
            "current": {"speed": (-0.2, 0.2), "std": 0.05, "time_constant": 20.0},
        },
        "initial_state_range": {"v": 0.02, "r": 0.02, "psi": math.radians(2.0)},
    },
}
OBSERVED_IN_OUTPUT_MODE = "output"  # the only state entry an "output" observation measures


class RealismConfig(NamedTuple):
    """The validated realism settings of one env."""

    preset: str
    actuator: ActuatorParams
    noise_std: np.ndarray  # (n_state,), 0 where exact
    bias_std: np.ndarray  # (n_state,)
    disturbance: DisturbanceSpec
    initial_low: np.ndarray | None  # (n_state,), None = start at rest
    initial_high: np.ndarray | None

    @property
    def has_sensor_noise(self) -> bool:
        return bool(np.any(self.noise_std > 0.0) or np.any(self.bias_std > 0.0))

    @property
    def needs_noise_block(self) -> bool:
        """Per-step normal draws: sensor noise or the Gauss-Markov current."""
        return bool(np.any(self.noise_std > 0.0)) or self.disturbance.current_std > 0.0

    @property
    def is_thesis(self) -> bool:
        return self.actuator.is_ideal and not self.has_sensor_noise and self.disturbance.is_off and self.initial_low is None


def _int_steps(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float, np.floating)) or value != value:
        raise ValueError(f"actuator_delay_steps={value!r} is not valid; it must be an integer >= 0 (control steps)")
    if value < 0 or not math.isfinite(value) or int(value) != value:  # inf: no integer (int(inf) would overflow)
        raise ValueError(f"actuator_delay_steps={value!r} is not valid; it must be an integer >= 0 (control steps)")
    if value > 10_000:
        raise ValueError(f"actuator_delay_steps={value!r} is not valid; it must lie in [0, 10000] control steps")
    return int(value)


def _nonnegative(name: str, value: Any, allow_inf: bool, unit: str) -> float:
    return checked_number(name, value, 0.0, math.inf, allow_inf=allow_inf, unit=unit)


def _per_state(name: str, value: Any, state_names: tuple[str, ...], output_index: int, observed: tuple[str, ...]) -> np.ndarray:
    """A float (the measured output) or {state name: std}, as a (n_state,) array of stds >= 0."""
    std = np.zeros(len(state_names))
    if value is None:
        return std
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(state_names))
        if unknown:
            raise ValueError(f"unknown {name} key(s) {unknown}; valid keys are the state names {state_names}")
        for key, entry in value.items():
            if key not in observed:
                raise ValueError(f"{name}[{key!r}] is not valid: {key!r} is not observed here (observed: {observed}); use observation='state'")
            std[state_names.index(key)] = _nonnegative(f"{name}[{key!r}]", entry, False, "unit of the entry")
        return std
    std[output_index] = _nonnegative(name, value, False, "unit of the output: m or rad")
    return std


def _initial_bounds(value: Any, state_names: tuple[str, ...], envelope: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """`initial_state_range`: {name: bound or (low, high)} or a sequence of them, one per state."""
    if value is None:
        return None
    n = len(state_names)
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(state_names))
        if unknown:
            raise ValueError(f"unknown initial_state_range key(s) {unknown}; valid keys are the state names {state_names}")
        entries = [value.get(name, 0.0) for name in state_names]
    else:
        try:
            entries = list(value)
        except TypeError:
            raise ValueError(f"initial_state_range={value!r} is not valid; give {{state name: bound or (low, high)}} or {n} entries") from None
        if len(entries) != n:
            raise ValueError(f"initial_state_range has {len(entries)} entries; expected {n} {state_names}")
    low, high = np.zeros(n), np.zeros(n)
    for i, (name, entry) in enumerate(zip(state_names, entries)):
        label = f"initial_state_range[{name!r}]"
        if isinstance(entry, (int, float, np.integer, np.floating)) and not isinstance(entry, bool):
            bound = _nonnegative(label, entry, False, "a symmetric bound")
            low[i], high[i] = -bound, bound
        else:
            try:
                lo, hi = (float(v) for v in entry)
            except (TypeError, ValueError):
                raise ValueError(f"{label}={entry!r} is not valid; give a bound >= 0 or a finite (low, high) pair") from None
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"{label}={entry!r} is not valid; give a bound >= 0 or a finite (low, high) pair")
            low[i], high[i] = lo, hi
        if max(abs(low[i]), abs(high[i])) > envelope[i]:
            raise ValueError(f"{label}=({low[i]}, {high[i]}) leaves the safe envelope |{name}| <= {envelope[i]}")
    return low, high


def realism_config(
    plane: str,
    state_names: tuple[str, ...],
    output_index: int,
    envelope: np.ndarray,
    observation_mode: str,
    control_period: float,
    max_bias_angle: float,
    preset: str,
    settings: dict[str, Any],
) -> RealismConfig:
    """Validate the realism kwargs; a kwarg left at None takes the preset's value."""
    if preset not in REALISM_PRESETS:
        raise ValueError(f"realism={preset!r} is not valid; choose one of {REALISM_PRESETS}")
    observed = state_names if observation_mode == "state" else (state_names[output_index],)
    chosen = dict(settings)
    if preset == "realistic":
        defaults: dict[str, Any] = {
            "actuator_delay_steps": max(0, round(ACTUATOR_DELAY / control_period)),
            "actuator_rate_limit": ACTUATOR_RATE_LIMIT,
            "actuator_time_constant": ACTUATOR_TIME_CONSTANT,
        }
        for key, value in REALISTIC[plane].items():
            if key in ("sensor_noise_std", "sensor_bias_std"):  # only what this observation mode measures
                value = {name: std for name, std in value.items() if name in observed}
            defaults[key] = value
        for key in REALISM_KWARGS:
            if chosen.get(key) is None:
                chosen[key] = defaults.get(key)
    delay = _int_steps(0 if chosen.get("actuator_delay_steps") is None else chosen["actuator_delay_steps"])
    rate = _nonnegative("actuator_rate_limit", math.inf if chosen.get("actuator_rate_limit") is None else chosen["actuator_rate_limit"], True, "rad/s")
    if rate == 0.0:
        raise ValueError("actuator_rate_limit=0 is not valid; it must be > 0 rad/s (inf = none)")
    tau = _nonnegative("actuator_time_constant", 0.0 if chosen.get("actuator_time_constant") is None else chosen["actuator_time_constant"], False, "s, 0 = none")
    actuator = ActuatorParams(delay, rate, tau, max_bias_angle)
    noise = _per_state("sensor_noise_std", chosen.get("sensor_noise_std"), state_names, output_index, observed)
    bias = _per_state("sensor_bias_std", chosen.get("sensor_bias_std"), state_names, output_index, observed)
    disturbance = disturbance_spec(chosen.get("disturbance"))
    bounds = _initial_bounds(chosen.get("initial_state_range"), state_names, envelope)
    low, high = (None, None) if bounds is None else bounds
    return RealismConfig(preset, actuator, noise, bias, disturbance, low, high)


class Generators:
    """N numpy Generators that draw as one: each method calls every generator once, in order, with the same arguments, and
    stacks the results on a leading vehicle axis. The reset draws (envs.draw_episode, draw_episode_realism, ...) take one
    generator or this: each vehicle's generator then draws exactly what a single env's reset would draw from it, in the same
    order, while the arithmetic on the draws runs once on arrays (the vector env's batched autoresets)."""

    def __init__(self, generators) -> None:
        self.generators = tuple(generators)
        if not self.generators or not all(isinstance(g, np.random.Generator) for g in self.generators):
            raise ValueError(f"Generators needs one or more numpy Generators; got {generators!r}")

    def __len__(self) -> int:
        return len(self.generators)

    def uniform(self, low=0.0, high=1.0, size=None) -> np.ndarray:
        """Generator.uniform of each: low + (high - low) u, u = Generator.random, the very arithmetic numpy's uniform does
        (bit for bit, tests/test_vector.py), at a third of its per-call cost."""
        shape = np.broadcast_shapes(np.shape(low), np.shape(high)) if size is None else size
        return low + (np.asarray(high) - low) * np.array([g.random(shape) for g in self.generators])

    def standard_normal(self, size=None) -> np.ndarray:
        return np.array([g.standard_normal(size) for g in self.generators])


class EpisodeRealism(NamedTuple):
    """What the realism layer draws at a reset (for one vehicle; from a Generators of N, arrays with a leading vehicle axis)."""

    disturbance: DisturbanceDraw | None  # None: no disturbance
    sensor_bias: np.ndarray  # (n_state,) (or (N, n_state); zeros (n_state,) when no bias is drawn)
    noise: np.ndarray | None  # (NOISE_BLOCK_STEPS, n_state + 1) standard normals (or (N, ...)); last column drives the current


def draw_episode_realism(rng, config: RealismConfig, fin_omega: float) -> EpisodeRealism:
    """The layer's reset draws, in a fixed order, after the thesis's draws; nothing is drawn for a feature that is off.
    `rng`: a numpy Generator or a Generators (one per vehicle)."""
    disturbance = None if config.disturbance.is_off else draw_disturbance(rng, config.disturbance, fin_omega)
    n = len(config.bias_std)
    bias = config.bias_std * rng.standard_normal(n) if np.any(config.bias_std > 0.0) else np.zeros(n)
    noise = noise_block(rng, n + 1) if config.needs_noise_block else None
    return EpisodeRealism(disturbance, bias, noise)


class StageSettings(NamedTuple):
    """The realism layer's per-step constants, as the stage-input functions take them."""

    offsets: np.ndarray  # (S,) stage times within the step, offsets[-1] = T_c
    lag_decay: np.ndarray  # (S,) exp(-offsets / tau)
    control_period: float
    rate_limit: float
    time_constant: float
    max_bias_angle: float
    ideal: bool  # beta held, no disturbance: the stage inputs are the command (stepping skips the fill)
    has_load: bool
    has_current: bool


def vehicle_stage_inputs(out: np.ndarray, vehicle: int, command: float, step_index: int, delay_line: np.ndarray, rate_limited: np.ndarray,
                         applied: np.ndarray, load: np.ndarray, current: float, s: StageSettings) -> None:
    """Fill the stage-input table `out` (S, 4) of one control step of one vehicle (integrate.BIAS_ANGLE ...).

    The command leaves the delay line (ring slot k mod d), the applied angle at every RK4 stage time
    is the closed form of actuator.lagged_at (lag_decay[j] = exp(-offsets[j] / tau)), saturated; the
    disturbance load is disturbances.disturbance_load at the stage times, with load[:, vehicle] its
    parameters (LOAD_FIELDS) and the wave's sine rotated stage by stage (offsets must be uniform, as
    RK4 half steps are); the current is held. The actuator state of `vehicle` (column of delay_line
    (d, N), entry of rate_limited and applied (N,)) is advanced in place to the step's end,
    offsets[-1] = T_c. Scalar code: numba compiles it into the per-vehicle step kernels.
    """
    offsets, time_constant = s.offsets, s.time_constant
    n_slots, last = delay_line.shape[0], offsets.shape[0] - 1
    end = offsets[last]
    u = command
    if n_slots > 0:
        slot = step_index % n_slots
        delayed = delay_line[slot, vehicle]
        delay_line[slot, vehicle] = u
        u = delayed
    rate_start, lag_start = rate_limited[vehicle], applied[vehicle]
    knee, ramp_rate, knee_angle = lag_knee(u, rate_start, lag_start, s.rate_limit, time_constant, end)
    rate_limited[vehicle] = rate_limited_at(end, u, rate_start, s.rate_limit)
    sine = cosine = sin_half = cos_half = 0.0
    if s.has_load:  # the wave's sine at the step start and its rotation over half a sub-step
        start = step_index * s.control_period
        omega, phase = load[4, vehicle], load[5, vehicle]
        sine, cosine = wave_sine(start, omega, phase), wave_sine(start, omega, phase + 0.5 * math.pi)
        half = offsets[1] - offsets[0]
        sin_half, cos_half = math.sin(omega * half), math.cos(omega * half)
    for j in range(last + 1):
        angle = lagged_at(offsets[j], s.lag_decay[j], u, rate_start, lag_start, time_constant, knee, ramp_rate, knee_angle)
        if j == last:
            applied[vehicle] = angle  # the lag state carried into the next step, before saturation
        out[j, BIAS_ANGLE] = saturated(angle, s.max_bias_angle)
        force = moment = 0.0
        if s.has_load:
            force, moment = disturbance_load(sine, load[0, vehicle], load[1, vehicle], load[2, vehicle], load[3, vehicle])
            # wave_sine at the next stage, t + h/2, by angle addition (the stage times are uniform)
            sine, cosine = sine * cos_half + cosine * sin_half, cosine * cos_half - sine * sin_half
        out[j, DISTURBANCE_FORCE] = force
        out[j, DISTURBANCE_MOMENT] = moment
        out[j, CURRENT] = current if s.has_current else 0.0


def fill_stage_inputs(
    out: np.ndarray,
    command: np.ndarray,
    step_index: np.ndarray,
    delay_line: np.ndarray,
    rate_limited: np.ndarray,
    applied: np.ndarray,
    offsets: np.ndarray,
    lag_decay: np.ndarray,
    control_period: float,
    rate_limit: float,
    time_constant: float,
    max_bias_angle: float,
    load: np.ndarray,
    current: np.ndarray,
    has_load: bool,
    has_current: bool,
) -> None:
    """vehicle_stage_inputs for each of N vehicles: `out` (S, 4, N), command, step_index and current (N,)."""
    s = StageSettings(offsets, lag_decay, control_period, rate_limit, time_constant, max_bias_angle, False, has_load, has_current)
    for i in range(command.shape[0]):
        vehicle_stage_inputs(out[:, :, i], i, command[i], step_index[i], delay_line, rate_limited, applied, load, current[i], s)
