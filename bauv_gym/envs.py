"""Gymnasium environments: thin adapters over the pure physics functions."""

from __future__ import annotations

import difflib
import inspect
import math
import warnings
from dataclasses import dataclass
from typing import Any, ClassVar, Iterable, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .accel import net_fin_load_kernel, single_step_kernel, stage_inputs_kernel
from .dynamics import DIVE_STATE_NAMES, YAW_STATE_NAMES, dive_derivatives, yaw_derivatives
from .actuator import rest_state
from .disturbances import LOAD_FIELDS, DisturbanceDraw, current_decay, current_step, disturbance_load, draw_values, load_parameters, wave_sine
from .fins import fin_load_table, fourier_basis
from .integrate import BIAS_ANGLE, DISTURBANCE_FORCE, DISTURBANCE_MOMENT, N_WORK, held_inputs
from .linearize import HoldTransition, exosystem_hold, harmonic_generator, linear_model
from .ordered import matmul
from .params import (
    D_CG_BY_CHAPTER,
    DiveCoefficients,
    FIN_SETS,
    NUM_FOURIER,
    DivePlant,
    Environment,
    YawCoefficients,
    YawPlant,
    dive_coefficients,
    yaw_coefficients,
)
from .realism import EpisodeRealism, Generators, draw_episode_realism, realism_config
from .references import REFERENCE_KINDS, Reference
from .sensors import NOISE_BLOCK_STEPS, measured_state, noise_block
from .task import COST_CAP, EFFORT_WEIGHT, HUGE_STATE, RewardParams, ScalarOps, finite_last_state, outside_envelope, step_reward  # noqa: F401  (re-exported)
from .validation import checked_number

OBSERVATION_MODES = ("output", "state")
RANDOMIZATION_MODES = ("scalar", "per-coefficient")
RESET_OPTIONS = ("target", "fin_scale", "initial_state")
MODELS = ("nonlinear", "linear")

DEFAULT_STEPS_PER_FIN_PERIOD = 16  # control period = fin period / 16 (128 Hz at 8 Hz)
MAX_FIN_FREQUENCY = 100.0  # Hz: far above any pectoral fin; bounds the per-episode tables
MAX_FIN_RIPPLE_SCALE = 4.0  # the readings of the thesis lie in [0, 1] (docs/model.md); 4x leaves room to probe, beyond no reading
# RK4 sub-steps per control step, when given: the default (4 dive, 8 yaw) is within 1e-6 of solve_ivp, so 1000 is far
# past any accuracy need, and each sub-step costs time (10**6 of them make one control step take seconds)
MAX_SUBSTEPS = 1000
MAX_EPISODE_STEPS = 2_000_000  # control steps per episode (the per-episode tables hold one row each)


@dataclass(frozen=True)
class PlaneSpec:
    """What differs between the dive and the yaw plane."""

    name: str
    plant_type: type
    derivatives: Any
    coefficients: Any
    coefficient_type: type
    state_names: tuple[str, ...]
    output_index: int
    output_unit: str
    envelope: tuple[float, ...]  # |state_i| limit of the safe envelope
    target_range: tuple[float, float]
    error_scale: float  # tracking error giving unit cost per second
    default_fin_set: str
    default_d_cg: dict[str, float]
    default_substeps: int  # RK4 sub-steps per default control step: 10 s open loop within 1e-6 of solve_ivp


# The two planes side by side, one PlaneSpec field a row: (dive, yaw).
_PLANE_TABLE: dict[str, tuple[Any, Any]] = {
    "name": ("dive", "yaw"),
    "plant_type": (DivePlant, YawPlant),
    "derivatives": (dive_derivatives, yaw_derivatives),
    "coefficients": (dive_coefficients, yaw_coefficients),
    "coefficient_type": (DiveCoefficients, YawCoefficients),
    "state_names": (DIVE_STATE_NAMES, YAW_STATE_NAMES),
    "output_index": (2, 2),  # z (eq 2.3), psi (eq 2.9)
    "output_unit": ("m", "rad"),
    "envelope": ((5.0, 5.0, 100.0, math.radians(80.0)), (5.0, 5.0, 2.0 * math.pi, 1000.0, 1000.0)),
    "target_range": ((-3.0, 3.0), (-math.radians(45.0), math.radians(45.0))),
    "error_scale": (0.5, 0.05),
    "default_fin_set": ("sec3.3", "sec3.3"),
    "default_d_cg": (
        {"sec3.3": D_CG_BY_CHAPTER[4], "sec6.4": D_CG_BY_CHAPTER[6]},
        {"sec3.3": D_CG_BY_CHAPTER[3], "sec6.4": D_CG_BY_CHAPTER[3]},
    ),
    "default_substeps": (4, 8),
}
DIVE, YAW = (PlaneSpec(**{field: pair[column] for field, pair in _PLANE_TABLE.items()}) for column in (0, 1))


def unknown_keyword_error(unknown: Iterable[str], valid: Iterable[str], where: str) -> TypeError:
    """The TypeError for keyword arguments not among `valid`: the first unknown one, the closest valid one and the list."""
    name, valid = sorted(unknown)[0], sorted(valid)
    close = difflib.get_close_matches(name, valid, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ";"
    return TypeError(f"{where} got an unexpected keyword argument {name!r}{hint} valid keywords are {valid}")


def _real(name: str, value: Any, valid: str) -> float:
    """`value` as a float, or ValueError naming the keyword, the value and `valid`; strings and bools are refused, not
    converted (float("8") would take a quoted number, and True would be 1.0)."""
    if not isinstance(value, (str, bytes, bool, np.bool_)):
        try:
            return float(value)
        except (TypeError, ValueError):
            pass
    raise ValueError(f"{name}={value!r} is not valid; it must be {valid}")


def _positive(name: str, value: float) -> float:
    value = _real(name, value, "a finite number > 0")
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name}={value!r} is not valid; it must be a finite number > 0")
    return value


def _choice(name: str, value: str, valid: tuple[str, ...]) -> str:
    if not isinstance(value, (str, type(None))) or value not in valid:
        raise ValueError(f"{name}={value!r} is not valid; choose one of {valid}")
    return value


def _target_range(value: Any, default: tuple[float, float], limit: float, output: str) -> tuple[float, float]:
    """(low, high) of the set-point draw: finite, low <= high, inside the safe envelope |output| <= limit."""
    if value is None:
        return default
    text = f"target_range={value!r} is not valid; it must be (low, high) with -{limit} <= low <= high <= {limit} (the safe envelope of {output})"
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(text) from None
    if not (math.isfinite(low) and math.isfinite(high) and -limit <= low <= high <= limit):
        raise ValueError(text)
    return low, high


def checked_actions(actions: Any, num_envs: int | None, max_bias_angle: float) -> np.ndarray:
    """Actions as a float (n, 1) array: one real, finite bias angle (rad) per vehicle; `num_envs=None`: the single env."""
    arr = np.asarray(actions)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"actions must be real numbers (the bias angle, rad); got {actions!r} of dtype {arr.dtype}")
    if num_envs is None:
        if arr.size != 1:
            raise ValueError(f"action must hold one bias angle (rad); got shape {arr.shape}")
        arr = arr.reshape(1, 1)
    else:
        if arr.shape not in ((num_envs,), (num_envs, 1)):
            raise ValueError(f"actions must hold one bias angle (rad) per env, shape ({num_envs}, 1); got shape {arr.shape}")
        arr = arr.reshape(num_envs, 1)
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"actions are not finite; the bias angle must lie in [-{max_bias_angle}, {max_bias_angle}] rad; got {actions!r}")
    return arr


# ----- pure task functions, shared by the single env and the vector env (scalars or arrays; see also bauv_gym.task) -----
def draw_episode(rng, target_range, fin_uncertainty: float, randomization: str):
    """Reset draws in a fixed order, so that fixing one option does not shift the other draws.

    Returns (target, fin_scale): a float and a float or a (9, 4) array; from a realism.Generators of N, (N,) and (N,) or (N, 9, 4).
    """
    target = rng.uniform(*target_range)
    u = fin_uncertainty
    if randomization == "scalar":
        return target, rng.uniform(1.0 - u, 1.0 + u)
    return target, rng.uniform(1.0 - u, 1.0 + u, size=(NUM_FOURIER, 4))


def fin_phase_table(omega: float, control_period: float, n_steps: int, first: int = 0) -> np.ndarray:
    """(sin, cos) of the fin phase w_f t at the step times t = k T_c, first <= k < n_steps, shape (2, n_steps - first)."""
    phase = omega * (np.arange(first, n_steps) * control_period)
    return np.stack([np.sin(phase), np.cos(phase)])


class ObservationLayout(NamedTuple):
    """Where each signal sits in an observation (the order of `observation_entries`)."""

    output: int  # y, measured
    reference: int  # r
    tracking_error: int  # y - r (measured y)
    fin_phase: slice  # sin, cos of w_f t
    state: slice | None  # the plant state (observation="state"), order spec_plane.state_names
    applied_bias_angle: int | None  # observation="state" with a non-ideal actuator


def observation_layout(n_state: int, observation_mode: str, observes_applied_angle: bool) -> ObservationLayout:
    """The layout of an env's observations (also `env.unwrapped.observation_layout`)."""
    state = slice(5, 5 + n_state) if observation_mode == "state" else None
    applied = 5 + n_state if observes_applied_angle else None
    return ObservationLayout(0, 1, 2, slice(3, 5), state, applied)


def observation_entries(y, reference, sin_phase, cos_phase, x=None) -> list:
    """Observation entries (float64) before the float32 cast and clip: y, r, y - r, fin phase[, x]."""
    entries = [y, reference, y - reference, sin_phase, cos_phase]
    if x is not None:
        entries.extend(x)
    return entries


def linear_state_model(plant: DivePlant | YawPlant) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B_v, e) of x_dot = A x + B_v (f, m) + e on the env's state, linearised at x = 0.

    The (w, q, z, theta) / (v, r, psi) rows are `linearize.linear_model`; for yaw, X and Y
    follow eq. 2.10 linearised at psi = v = 0: X_dot = U, Y_dot = v + U psi.
    """
    lin = linear_model(plant)
    if isinstance(plant, DivePlant):
        return lin.A, lin.B_v, np.zeros(lin.A.shape[0])
    u = plant.env.forward_speed
    A = np.zeros((5, 5))
    A[:3, :3] = lin.A
    A[4, 0], A[4, 2] = 1.0, u
    B_v = np.zeros((5, 2))
    B_v[:3] = lin.B_v
    return A, B_v, np.array([0.0, 0.0, 0.0, u, 0.0])


def linear_hold(plant: DivePlant | YawPlant, fins_matrix: np.ndarray, control_period: float) -> HoldTransition:
    """Exact control step of the linear model with beta held (Van Loan, `linearize.exosystem_hold`).

    x(t0 + T_c) = A_d x(t0) + (G_a + beta G_b) phi(t0). fins_matrix (..., 9, 4) (columns f_a, f_b,
    m_a, m_b of the true fins) may carry batch axes, one fin set per vehicle.
    """
    A, B_v, affine = linear_state_model(plant)
    S = harmonic_generator(plant.fin_omega)
    forcing_a = matmul(B_v, np.swapaxes(fins_matrix[..., [0, 2]], -1, -2))  # (..., n, 9)
    forcing_b = matmul(B_v, np.swapaxes(fins_matrix[..., [1, 3]], -1, -2))
    forcing_a = forcing_a + np.outer(affine, np.eye(S.shape[0])[0])  # a constant rides on phi_0 = 1
    return exosystem_hold(A, forcing_a, forcing_b, S, control_period)


def linear_hold_map(plant: DivePlant | YawPlant, control_period: float) -> HoldTransition:
    """linear_hold as a linear function of the fin coefficients, for hold_of_fins (one batched exponential per env).

    G_a and G_b are linear in the fins (G_a plus the affine constant's term), so the hold of one unit
    coefficient per harmonic j and per (force, moment) c, set in both its _a and _b column, gives the
    map: HoldTransition(A_d (n, n), G_a (n, 9) of zero fins, G_b (9, 2, n, 9) per unit (j, c)).
    """
    units = np.zeros((NUM_FOURIER, 2, NUM_FOURIER, 4))
    for j in range(NUM_FOURIER):
        units[j, 0, j, [0, 1]] = 1.0  # f_a = f_b = 1 at harmonic j
        units[j, 1, j, [2, 3]] = 1.0  # m_a = m_b = 1
    hold = linear_hold(plant, np.concatenate([units.reshape(-1, NUM_FOURIER, 4), np.zeros((1, NUM_FOURIER, 4))]), control_period)
    return HoldTransition(hold.A_d[-1], hold.G_a[-1], hold.G_b[:-1].reshape((NUM_FOURIER, 2) + hold.G_b.shape[-2:]))


def hold_of_fins(hold_map: HoldTransition, fins_matrix: np.ndarray) -> HoldTransition:
    """linear_hold(plant, fins_matrix, T_c) from linear_hold_map(plant, T_c): weighted sums, no matrix exponential.

    Equal to the direct exponential up to rounding (tests/test_vector.py); fins_matrix (..., 9, 4) may carry batch axes.
    """
    per_unit = hold_map.G_b.reshape((-1,) + hold_map.G_b.shape[2:])  # (9 * 2, n, 9): one map per unit (j, c)
    batch = fins_matrix.shape[:-2]

    def weighted(columns):  # sum over (j, c) of fins[..., j, c] G_b[j, c], in index order
        weights = fins_matrix[..., columns].reshape(batch + (-1,))
        return matmul(weights, per_unit.reshape(per_unit.shape[0], -1)).reshape(batch + per_unit.shape[1:])

    G_a = hold_map.G_a + weighted([0, 2])
    G_b = weighted([1, 3])
    return HoldTransition(hold_map.A_d, G_a, G_b)


def hold_phase_tables(hold: HoldTransition, omega: float, start_times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(B_d, D_d), shape (..., P, n): x' = A_d x + B_d[k] beta + D_d[k] for a step starting at start_times[k]."""
    phi = fourier_basis(omega, start_times)  # (P, 9)
    return matmul(phi, np.swapaxes(hold.G_b, -1, -2)), matmul(phi, np.swapaxes(hold.G_a, -1, -2))


class Episode(NamedTuple):
    """What one reset draws for one vehicle (Episodes.vehicle)."""

    target: float
    fin_scale: float | np.ndarray
    true_plant: DivePlant | YawPlant
    loads: np.ndarray  # (P, 2 substeps + 1, 4) fin load tables, P control steps per fin period
    linear_tables: tuple[HoldTransition, tuple[np.ndarray, np.ndarray] | None] | None  # model="linear"
    initial_state: np.ndarray
    realism: EpisodeRealism


class Episodes(NamedTuple):
    """What a reset draws for N vehicles (BAUVEnv._draw_episodes): Episode's fields with a leading vehicle axis (the
    realism draws as realism.draw_episode_realism gives them from a Generators), the true fins as their (N, 9, 4) matrix."""

    target: np.ndarray  # (N,)
    fin_scale: np.ndarray  # (N,) or (N, 9, 4)
    fins_matrix: np.ndarray  # (N, 9, 4), columns f_a, f_b, m_a, m_b
    loads: np.ndarray  # (N, P, 2 substeps + 1, 4)
    linear_tables: tuple[HoldTransition, tuple[np.ndarray, np.ndarray] | None] | None  # G_a, G_b (N, n, 9); B_d, D_d (N, P, n)
    initial_state: np.ndarray  # (N, n)
    realism: EpisodeRealism

    def fin_scale_of(self, i: int) -> float | np.ndarray:
        return float(self.fin_scale[i]) if self.fin_scale.ndim == 1 else self.fin_scale[i]

    def vehicle(self, i: int, nominal_plant: DivePlant | YawPlant) -> Episode:
        """Vehicle i's Episode (floats and arrays as a single env's reset keeps them)."""
        fin_scale, linear = self.fin_scale_of(i), None
        if self.linear_tables is not None:
            hold, phase_tables = self.linear_tables
            linear = (HoldTransition(hold.A_d, hold.G_a[i], hold.G_b[i]), None if phase_tables is None else tuple(t[i] for t in phase_tables))
        r = self.realism
        disturbance = None if r.disturbance is None else DisturbanceDraw(*draw_values(r.disturbance, len(self.target))[:, i].tolist())
        realism = EpisodeRealism(disturbance, np.broadcast_to(r.sensor_bias, self.initial_state.shape)[i].copy(), None if r.noise is None else r.noise[i])
        true_plant = nominal_plant.with_fins(nominal_plant.fins.scaled(fin_scale))
        return Episode(float(self.target[i]), fin_scale, true_plant, self.loads[i], linear, self.initial_state[i].copy(), realism)


def check_in_envelope(name: str, values: np.ndarray, state_names: tuple[str, ...], envelope: np.ndarray) -> None:
    """ValueError naming the first component of `values` outside the safe envelope |x_i| <= envelope_i."""
    for value, state, limit in zip(np.atleast_1d(values), state_names, np.atleast_1d(envelope)):
        if not abs(value) <= limit:
            raise ValueError(f"{name}: {state}={float(value)!r} leaves the safe envelope |{state}| <= {float(limit)!r}")  # 1.5, not np.float64(1.5)


class BAUVEnv(gym.Env):
    """Common adapter; see BAUVDiveEnv and BAUVYawEnv for the documentation."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 30}
    spec_plane: ClassVar[PlaneSpec]

    def __init__(
        self,
        fin_frequency: float = 8.0,
        control_period: float | None = None,
        substeps: int | None = None,
        fin_uncertainty: float = 0.25,
        randomization: str = "scalar",
        observation: str = "output",
        fin_set: str | None = None,
        d_cg: float | None = None,
        reference: str = "filter",
        target_range: tuple[float, float] | None = None,
        episode_duration: float = 60.0,
        max_bias_angle: float = math.radians(70.0),
        render_mode: str | None = None,
        model: str = "nonlinear",
        realism: str = "thesis",
        actuator_delay_steps: int | None = None,
        actuator_rate_limit: float | None = None,
        actuator_time_constant: float | None = None,
        sensor_noise_std: float | dict[str, float] | None = None,
        sensor_bias_std: float | dict[str, float] | None = None,
        disturbance: dict[str, Any] | None = None,
        initial_state_range: dict[str, Any] | None = None,
        fin_ripple_scale: float = 1.0,
        **unknown: Any,
    ):
        if unknown:  # Python's own TypeError names neither the keyword meant nor the valid ones
            raise unknown_keyword_error(unknown, ENV_KEYWORDS, f"{type(self).__name__}()")
        plane = self.spec_plane
        self.fin_frequency = _positive("fin_frequency", fin_frequency)
        if self.fin_frequency > MAX_FIN_FREQUENCY:
            raise ValueError(f"fin_frequency={fin_frequency!r} is not valid; it must lie in (0, {MAX_FIN_FREQUENCY}] Hz")
        fin_period = 1.0 / self.fin_frequency
        default_period = fin_period / DEFAULT_STEPS_PER_FIN_PERIOD
        self.control_period = default_period if control_period is None else _positive("control_period", control_period)
        given_substeps = substeps is not None
        if substeps is None:  # keep the default sub-step length for any control period
            max_h = default_period / plane.default_substeps
            substeps = max(1, math.ceil(self.control_period / max_h - 1e-9))
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer, float)) or not math.isfinite(substeps):
            raise ValueError(f"substeps={substeps!r} is not valid; it must be an integer >= 1")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps={substeps!r} is not valid; it must be an integer >= 1")
        if given_substeps and substeps > MAX_SUBSTEPS:  # (a derived count follows control_period: a long one needs it)
            raise ValueError(f"substeps={substeps!r} is not valid; it must be an integer in [1, {MAX_SUBSTEPS}] (each control "
                             "step runs every sub-step: more makes a step take milliseconds to seconds)")
        self.substeps = int(substeps)
        self.fin_uncertainty = _real("fin_uncertainty", fin_uncertainty, "a number in [0, 1)")
        if not 0.0 <= self.fin_uncertainty < 1.0:
            raise ValueError(f"fin_uncertainty={fin_uncertainty!r} is not valid; it must lie in [0, 1)")
        self.randomization = _choice("randomization", randomization, RANDOMIZATION_MODES)
        self.observation_mode = _choice("observation", observation, OBSERVATION_MODES)
        fin_set = plane.default_fin_set if fin_set is None else fin_set
        self.fin_set = _choice("fin_set", fin_set, tuple(FIN_SETS))
        self.d_cg = plane.default_d_cg[self.fin_set] if d_cg is None else _real("d_cg", d_cg, "a finite number (m)")
        if not math.isfinite(self.d_cg):
            raise ValueError(f"d_cg={d_cg!r} is not valid; it must be a finite number (m)")
        self.reference = Reference(_choice("reference", reference, REFERENCE_KINDS))
        self._envelope = np.array(plane.envelope)
        y_lim = plane.envelope[plane.output_index]
        self.target_range = _target_range(target_range, plane.target_range, y_lim, plane.state_names[plane.output_index])
        self.episode_duration = _positive("episode_duration", episode_duration)
        self.max_bias_angle = _positive("max_bias_angle", max_bias_angle)
        if self.max_bias_angle > math.pi / 2:
            raise ValueError(f"max_bias_angle={max_bias_angle!r} is not valid; it must lie in (0, pi/2] rad")
        self.render_mode = _choice("render_mode", render_mode, (None, "rgb_array"))  # type: ignore[arg-type]
        self.model = _choice("model", model, MODELS)
        if self.episode_duration / self.control_period > MAX_EPISODE_STEPS:
            raise ValueError(
                f"episode_duration / control_period = {self.episode_duration / self.control_period:.3g} steps is not valid; "
                f"an episode holds at most {MAX_EPISODE_STEPS} control steps"
            )
        self.realism = realism_config(
            plane.name,
            plane.state_names,
            plane.output_index,
            self._envelope,
            self.observation_mode,
            self.control_period,
            self.max_bias_angle,
            realism,
            {
                "actuator_delay_steps": actuator_delay_steps,
                "actuator_rate_limit": actuator_rate_limit,
                "actuator_time_constant": actuator_time_constant,
                "sensor_noise_std": sensor_noise_std,
                "sensor_bias_std": sensor_bias_std,
                "disturbance": disturbance,
                "initial_state_range": initial_state_range,
            },
        )
        if self.model == "linear" and not (self.realism.actuator.holds_within_step and self.realism.disturbance.is_off):
            raise ValueError(
                "model='linear' steps the plant exactly with beta held and no disturbance: it takes actuator_delay_steps, "
                "sensor noise and initial_state_range, but not actuator_rate_limit, actuator_time_constant or disturbance"
            )

        # A reading of the thesis's fin model, not an uncertainty: the nominal plant (what controllers design on) carries it too
        self.fin_ripple_scale = checked_number("fin_ripple_scale", fin_ripple_scale, 0.0, MAX_FIN_RIPPLE_SCALE)
        fins = FIN_SETS[self.fin_set]
        if self.fin_ripple_scale != 1.0:  # 1.0 leaves the printed coefficients untouched, bit for bit
            fins = fins.with_ripple(self.fin_ripple_scale)
        # Nominal (design) plant: what controllers may read. The true plant is drawn at reset.
        self.nominal_plant = plane.plant_type(fins=fins, d_cg=self.d_cg, fin_frequency=self.fin_frequency, env=Environment())
        self._coefficients = plane.coefficients(self.nominal_plant)
        self._h = self.control_period / self.substeps
        ratio = fin_period / self.control_period
        # Control steps per fin period when the control period divides it (fin tables repeat).
        self._steps_per_fin_period = round(ratio) if abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1 else None
        self.max_episode_steps = int(math.ceil(self.episode_duration / self.control_period - 1e-9))
        self._reward_params = RewardParams(plane.error_scale, self.max_bias_angle, self.control_period, self.episode_duration)
        # r(t) / target at every step time of an episode (the reference is target * shape(t)).
        self._reference_shape = np.asarray(self.reference(np.arange(self.max_episode_steps + 1) * self.control_period, 1.0))
        self._phase_table = fin_phase_table(self.nominal_plant.fin_omega, self.control_period, self.max_episode_steps + 1)
        self._coefficient_array = np.array(self._coefficients, dtype=float)
        self._stage_offsets = np.arange(2 * self.substeps + 1) * (self._h / 2.0)
        self._stage_offsets[-1] = self.control_period  # the step's end, exactly
        tau = self.realism.actuator.time_constant
        self._lag_decay = np.exp(-self._stage_offsets / tau) if tau > 0.0 else np.ones_like(self._stage_offsets)  # actuator.lagged_at
        self._current_decay = current_decay(self.realism.disturbance, self.control_period)
        # what the step needs to know of the realism layer, decided once (the properties cost more than a step)
        self._ideal_inputs = self.realism.actuator.is_ideal and self.realism.disturbance.is_off
        self._has_load = self.realism.disturbance.has_load
        self._has_current = self.realism.disturbance.has_current
        self._has_sensor_noise = self.realism.has_sensor_noise
        # the step kernel's constant arguments (accel.single_step_kernel)
        self._step_settings = np.array([self._h, self.d_cg, *self._reward_params[:2], self.control_period, self.episode_duration])
        self._work = np.empty((N_WORK, len(plane.state_names)))
        self._use_kernels()
        # max |dr/dt| / |target| over an episode, for the feasibility warning (dive: |z_dot| <= U)
        shape_rate = np.abs(np.diff(self._reference_shape)) / self.control_period
        self._max_reference_rate = float(shape_rate.max()) if shape_rate.size else 0.0
        self._rate_warned = False

        n_state = len(plane.state_names)
        self.action_space = spaces.Box(-self.max_bias_angle, self.max_bias_angle, shape=(1,), dtype=np.float32)
        out_low = np.array([-y_lim, -y_lim, -2 * y_lim, -1.0, -1.0])
        self.observes_applied_angle = self.observation_mode == "state" and not self.realism.actuator.is_ideal
        if self.observation_mode == "state":
            out_low = np.concatenate([out_low, -self._envelope])
        if self.observes_applied_angle:
            out_low = np.append(out_low, -self.max_bias_angle)
        self.observation_space = spaces.Box(out_low.astype(np.float32), -out_low.astype(np.float32), dtype=np.float32)
        self.observation_layout = observation_layout(n_state, self.observation_mode, self.observes_applied_angle)

        self._true_plant = self.nominal_plant
        self.fin_scale: float | np.ndarray = 1.0
        self.target = 0.0
        self._x = np.zeros(n_state)
        self._step_index = 0
        self._clipped_actions = 0
        self._history: list[tuple[float, float, float, float]] = []
        self._loads = np.zeros((0, 2 * self.substeps + 1, 4))
        self._true_fins = self.nominal_plant.fins
        self._linear_tables: tuple[HoldTransition, tuple[np.ndarray, np.ndarray] | None] | None = None
        self._hold_map: HoldTransition | None = None  # model="linear": linear_hold_map, computed at the first reset
        self._inputs = held_inputs(0.0, 2 * self.substeps + 1)  # reused: the kernel keeps nothing
        self._inputs_batch = self._inputs.reshape(self._inputs.shape + (1,))  # the same memory, as a batch of one vehicle
        self._actuator = rest_state(self.realism.actuator, 1)
        self._load_parameters = np.zeros((len(LOAD_FIELDS), 1))
        self._command = np.zeros(1)  # the fill kernel's per-vehicle arguments, as a batch of one
        self._step_of_vehicle = np.zeros(1, dtype=np.int64)
        self._current_of_vehicle = np.zeros(1)
        a = self.realism.actuator  # the fill kernel's remaining arguments, the same every step (arrays filled in place)
        self._fill_settings = (self._stage_offsets, self._lag_decay, self.control_period, a.rate_limit, a.time_constant,
                               a.max_bias_angle, self._load_parameters, self._current_of_vehicle, self._has_load, self._has_current)
        self._episode_realism = EpisodeRealism(None, np.zeros(n_state), None)
        self._noise = None
        self._current = 0.0
        self._has_reset = False

    _KERNEL_FIELDS = ("_step_kernel", "_net_fin_load_of_row", "_fill_stage_inputs")

    def _use_kernels(self, jit: bool | None = None) -> None:
        """The compiled step kernels (accel; jit=None: numba when available) or, jit=False, the same functions in numpy."""
        plane = self.spec_plane
        self._kernel_jit = jit
        self._step_kernel = single_step_kernel(plane.derivatives, plane.coefficient_type, self.model, jit)
        self._net_fin_load_of_row = net_fin_load_kernel(jit)
        self._fill_stage_inputs = stage_inputs_kernel(jit)

    def __getstate__(self) -> dict[str, Any]:  # compiled kernels do not pickle; __setstate__ fetches them again
        return {key: value for key, value in self.__dict__.items() if key not in self._KERNEL_FIELDS + ("_inputs_batch",)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        # a copied view is an array of its own: rebuild it on the copy's `_inputs`, which the step reads
        self._inputs_batch = self._inputs.reshape(self._inputs.shape + (1,))
        self._use_kernels(self._kernel_jit)

    # ----- public read-only views ------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """Copy of the plant state, order `spec_plane.state_names`."""
        return self._x.copy()

    @property
    def time(self) -> float:
        return self._step_index * self.control_period

    @property
    def true_plant(self):
        """The randomised plant of this episode (for analysis; controllers must not read it)."""
        return self._true_plant

    @property
    def applied_bias_angle(self) -> float:
        """The bias angle the actuator applies at the current time (rad)."""
        return float(self._inputs[-1, BIAS_ANGLE])

    @property
    def actuator_delay_steps(self) -> int:
        """Transport delay of the bias angle (control steps); the realism layer's actuator, read-only."""
        return self.realism.actuator.delay_steps

    @property
    def actuator_rate_limit(self) -> float:
        """Rate limit of the applied bias angle (rad/s, inf = none)."""
        return self.realism.actuator.rate_limit

    @property
    def actuator_time_constant(self) -> float:
        """First-order lag of the fin actuator (s, 0 = none)."""
        return self.realism.actuator.time_constant

    @property
    def true_disturbance(self):
        """This episode's disturbance draw (disturbances.DisturbanceDraw) or None; for oracles and analysis only."""
        return self._episode_realism.disturbance

    # ----- Gymnasium API -----------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        episode = self._draw_episodes(Generators([self.np_random]), options).vehicle(0, self.nominal_plant)
        self.target, self.fin_scale, self._true_plant = episode.target, episode.fin_scale, episode.true_plant
        self._true_fins, self._loads, self._linear_tables = episode.true_plant.fins, episode.loads, episode.linear_tables
        self._x = episode.initial_state
        self._step_index = 0
        self._clipped_actions = 0
        self._history = []
        self._actuator = rest_state(self.realism.actuator, 1)
        self._episode_realism = episode.realism
        self._load_parameters[:, 0] = load_parameters(episode.realism.disturbance)
        out = self.spec_plane.output_index  # the output's sensor, as floats for _measured_output
        self._output_bias, self._output_noise_std = float(episode.realism.sensor_bias[out]), float(self.realism.noise_std[out])
        self._noise = episode.realism.noise
        disturbance = episode.realism.disturbance
        self._current = 0.0 if disturbance is None else disturbance.current_start
        self._has_reset = True
        self._inputs.fill(0.0)
        ref = self._ref_at(0)
        y = float(self._x[self.spec_plane.output_index])
        load = self._disturbance_at(0.0)
        info = self._info(0.0, 0.0, *self._net_fin_load(self._stage_loads(0)[0], 0.0), ref=ref, y=y, load=load, current=self._current)
        return self._observation(ref), info

    def step(self, action):
        if not self._has_reset:
            raise RuntimeError("call reset() before step()")
        command, clipped = self._checked_action(action)
        k = self._step_index
        loads = self._stage_loads(k)
        inputs = self._stage_inputs(command, k)
        k_next = k + 1
        t = k_next * self.control_period
        ref = self._ref_at(k_next)
        out = self.spec_plane.output_index
        # plant update, termination, reward (stepping.nonlinear_step / linear_step); a terminated x is made finite
        x = self._x.copy()
        reward, terminated, fin_force, fin_moment = self._advance(x, inputs, loads, k, ref, t, command)
        reward, terminated = float(reward), bool(terminated)
        truncated = (not terminated) and k_next >= self.max_episode_steps
        current = self._next_current(k)
        # commit (the actuator's state advanced with the stage inputs; nothing after the action check raises)
        if self._ideal_inputs:
            applied, end_load = command, (0.0, 0.0)
        else:
            end = inputs[-1].tolist()
            applied, end_load = end[BIAS_ANGLE], (end[DISTURBANCE_FORCE], end[DISTURBANCE_MOMENT])
        acting_current = self._current
        self._x, self._step_index, self._current = x, k_next, current
        self._clipped_actions += clipped
        if self._noise is not None and k_next % NOISE_BLOCK_STEPS == 0:
            self._noise = noise_block(self.np_random, self._noise.shape[1])
        y = float(x[out])
        if self.render_mode == "rgb_array":  # only what render() draws; nothing kept otherwise
            self._history.append((t, y, ref, applied))
        info = self._info(command, applied, fin_force, fin_moment, ref=ref, y=y, load=end_load, current=acting_current)
        return self._observation(ref), reward, terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from .render import draw_frame

        plane, reference = self.spec_plane.name, self._ref_at(self._step_index)
        return draw_frame(plane, self._x, reference, self.applied_bias_angle, self.time, self._history, self._coefficients.speed)

    # ----- helpers -------------------------------------------------------------
    def _draw_episodes(self, rngs: Generators, options: dict[str, Any] | None) -> "Episodes":
        """Everything a reset decides, for each generator of `rngs` (each draws what this env's reset draws from it, in the
        same order: the single env's reset is the case of one, the vector env's resets the vehicles it resets), with the reset
        options applied to all; the env itself is not changed (except the flag of the one-time reference-rate warning and,
        model="linear", the cached linear_hold_map)."""
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"options={options!r} is not valid; it must be a dict with keys from {RESET_OPTIONS}")
        options = {} if options is None else dict(options)
        unknown = set(options) - set(RESET_OPTIONS)
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; valid keys are {RESET_OPTIONS}")
        plane, n = self.spec_plane, len(rngs)
        drawn_target, drawn_scale = draw_episode(rngs, self.target_range, self.fin_uncertainty, self.randomization)
        target = np.full(n, checked_number("target", options["target"])) if "target" in options else drawn_target
        check_in_envelope("target", target[:1], (plane.state_names[plane.output_index],), self._envelope[plane.output_index : plane.output_index + 1])
        self._warn_if_reference_too_fast(float(target[np.argmax(np.abs(target))]))  # (drawn targets lie in the checked target_range)
        if "fin_scale" in options:
            scale = self._validated_scale(options["fin_scale"])
            drawn_scale = np.full(n, scale) if isinstance(scale, float) else np.broadcast_to(scale, (n,) + scale.shape).copy()
        factors = drawn_scale.reshape(n, 1, 1) if drawn_scale.ndim == 1 else drawn_scale
        fins_matrix = self.nominal_plant.fins.as_matrix() * factors  # FinCoefficients.scaled, per vehicle
        loads = self._fin_tables(fins_matrix)
        linear_tables = None
        if self.model == "linear":
            if self._hold_map is None:  # once per env: each reset then sums, no exponential (a reset took ~9 ms under load)
                self._hold_map = linear_hold_map(self.nominal_plant, self.control_period)
            hold = hold_of_fins(self._hold_map, fins_matrix)
            phase_tables = None
            if self._steps_per_fin_period is not None:
                starts = np.arange(self._steps_per_fin_period) * self.control_period
                phase_tables = hold_phase_tables(hold, self.nominal_plant.fin_omega, starts)
            linear_tables = (hold, phase_tables)
        n_state = len(plane.state_names)
        x0 = np.zeros((n, n_state))  # thesis: x(0) = 0
        if self.realism.initial_low is not None:  # drawn even when the option fixes it, so other draws do not shift
            x0 = rngs.uniform(self.realism.initial_low, self.realism.initial_high)
        if "initial_state" in options:
            try:
                given = np.array(options["initial_state"], dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"initial_state must be {n_state} finite numbers {plane.state_names}; got {options['initial_state']!r}") from None
            if given.shape != (n_state,) or not np.all(np.isfinite(given)):
                raise ValueError(f"initial_state must be {n_state} finite numbers {plane.state_names}; got {given!r}")
            check_in_envelope("initial_state", given, plane.state_names, self._envelope)
            x0 = np.broadcast_to(given, (n, n_state)).copy()
        realism = draw_episode_realism(rngs, self.realism, self.nominal_plant.fin_omega)
        return Episodes(target, drawn_scale, fins_matrix, loads, linear_tables, x0, realism)

    def _warn_if_reference_too_fast(self, target: float) -> None:
        """One warning per env when the reference asks for a depth rate above the forward speed U (|z_dot| <= U)."""
        if self.spec_plane.name != "dive" or self._rate_warned:
            return
        required = abs(target) * self._max_reference_rate
        available = self.nominal_plant.env.forward_speed
        if required > available:
            self._rate_warned = True
            warnings.warn(
                f"the {self.reference.kind} reference to {target:g} m asks for a depth rate of {required:.3g} m/s, "
                f"above the forward speed U = {available:g} m/s that bounds |z_dot|; it cannot be tracked",
                stacklevel=3,
            )

    def _validated_scale(self, scale) -> float | np.ndarray:
        try:
            arr = np.asarray(scale, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"fin_scale must be a positive number or a ({NUM_FOURIER}, 4) array of them; got {scale!r}") from None
        if arr.shape not in ((), (NUM_FOURIER, 4)) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise ValueError(f"fin_scale must be a positive number or a ({NUM_FOURIER}, 4) array of them; got {scale!r}")
        return float(arr) if arr.shape == () else arr

    def _checked_action(self, action) -> tuple[float, bool]:
        """(bias angle within the action limit, whether it was clipped)."""
        arr = np.asarray(action)
        if arr.dtype.kind not in "fiu" or arr.size != 1:
            checked_actions(action, None, self.max_bias_angle)  # raises the error that names the problem
        beta = float(arr.item())
        if not math.isfinite(beta):
            checked_actions(action, None, self.max_bias_angle)
        if abs(beta) > self.max_bias_angle:
            return math.copysign(self.max_bias_angle, beta), True
        return beta, False

    def _fin_tables(self, fins_matrix: np.ndarray) -> np.ndarray:
        """Fin load tables at the RK4 stage times, one row block per control step of a fin period, (N, P, S, 4) for the
        (N, 9, 4) fin matrices (fins.fin_load_table of each vehicle's fins: phi(t) . (f_a, f_b, m_a, m_b))."""
        n_rows = self._steps_per_fin_period or 0
        offsets = np.arange(2 * self.substeps + 1) * (self._h / 2.0)
        starts = np.arange(n_rows) * self.control_period
        return matmul(fourier_basis(self.nominal_plant.fin_omega, starts[:, None] + offsets[None, :]), fins_matrix[:, None])

    def _stage_loads(self, step_index: int) -> np.ndarray:
        if self._steps_per_fin_period is not None:
            return self._loads[step_index % self._steps_per_fin_period]
        t0 = step_index * self.control_period
        times = t0 + np.arange(2 * self.substeps + 1) * (self._h / 2.0)
        return fin_load_table(self._true_fins, self.nominal_plant.fin_omega, times)

    def _net_fin_load(self, loads_row: np.ndarray, bias_angle: float) -> tuple[float, float]:
        """Net fin force (N) and moment (N m) of both fins for one row of a load table."""
        f_p, m_p = self._net_fin_load_of_row(loads_row, bias_angle, self.d_cg)  # fins.fin_load, fins.net_fin_load
        return float(f_p), float(m_p)

    def _disturbance_at(self, time: float) -> tuple[float, float]:
        if self._episode_realism.disturbance is None:
            return 0.0, 0.0
        force, moment, wave_force, wave_moment, omega, phase = self._load_parameters[:, 0].tolist()
        return disturbance_load(wave_sine(time, omega, phase), force, moment, wave_force, wave_moment)

    def _stage_inputs(self, command: float, step_index: int) -> np.ndarray:
        """The step's stage-input table (integrate.BIAS_ANGLE ...): realism.fill_stage_inputs for one vehicle."""
        if self._ideal_inputs:
            self._inputs[:, BIAS_ANGLE] = command
            return self._inputs
        self._command[0], self._step_of_vehicle[0], self._current_of_vehicle[0] = command, step_index, self._current
        self._fill_stage_inputs(self._inputs_batch, self._command, self._step_of_vehicle, *self._actuator, *self._fill_settings)
        return self._inputs

    def _next_current(self, step_index: int) -> float:
        """The current held over the next step (Gauss-Markov update with this step's draw)."""
        if not self._has_current or self._noise is None:
            return self._current
        draw = self._episode_realism.disturbance
        decay, drive = self._current_decay
        noise = self._noise[step_index % NOISE_BLOCK_STEPS, -1]
        return float(current_step(self._current, draw.current_mean, decay, drive, noise))

    def _advance(self, x: np.ndarray, inputs: np.ndarray, loads: np.ndarray, step_index: int, ref: float, time: float, command: float):
        """One control step of the plant, x in place: RK4 sub-steps (nonlinear) or the exact hold update (linear, beta
        held), then termination and reward. Returns (reward, terminated, f_p, m_p), f_p, m_p the net fin load at the end."""
        out = self.spec_plane.output_index
        if self.model == "nonlinear":
            return self._step_kernel(x, inputs, loads, self._coefficient_array, self._envelope, self._step_settings, out, ref, time,
                                     command)
        hold, phase_tables = self._linear_tables
        if phase_tables is None:  # the control period does not divide the fin period: phi(t0) for this step
            B_d, D_d = (table[0] for table in hold_phase_tables(hold, self.nominal_plant.fin_omega, np.array([step_index * self.control_period])))
        else:
            phase = step_index % self._steps_per_fin_period
            B_d, D_d = phase_tables[0][phase], phase_tables[1][phase]
        return self._step_kernel(x, self._work, hold.A_d, B_d, D_d, inputs, loads, self._envelope, self._step_settings, out, ref,
                                 time, command)

    def _ref(self, t: float) -> float:
        return float(self.reference(t, self.target))

    def _ref_at(self, step_index: int) -> float:
        """Reference at step `step_index` (from the per-episode table while it lasts)."""
        if step_index < self._reference_shape.shape[0]:
            return self.target * float(self._reference_shape[step_index])
        return self._ref(step_index * self.control_period)

    def _measured(self) -> np.ndarray:
        """The state as the sensors report it (the plant state itself when they are exact)."""
        if not self._has_sensor_noise:
            return self._x
        row = self._noise[self._step_index % NOISE_BLOCK_STEPS, :-1] if self._noise is not None else 0.0
        return measured_state(self._x, self._episode_realism.sensor_bias, self.realism.noise_std, row)

    def _measured_output(self) -> float:
        """The measured output alone (sensors.measured_state on one component, in floats: cheaper than the vector)."""
        out = self.spec_plane.output_index
        if not self._has_sensor_noise:
            return float(self._x[out])
        noise = float(self._noise[self._step_index % NOISE_BLOCK_STEPS, out]) if self._noise is not None else 0.0
        return measured_state(float(self._x[out]), self._output_bias, self._output_noise_std, noise)

    def _observation(self, ref: float) -> np.ndarray:
        k = self._step_index
        if k < self._phase_table.shape[1]:
            sin_phase, cos_phase = self._phase_table[:, k].tolist()
        else:
            sin_phase, cos_phase = fin_phase_table(self.nominal_plant.fin_omega, self.control_period, k + 1, first=k)[:, 0].tolist()
        if self.observation_mode == "state":
            x = self._measured().tolist()
            y = x[self.spec_plane.output_index]
        else:
            x, y = None, self._measured_output()
        entries = observation_entries(y, ref, sin_phase, cos_phase, x)
        if self.observes_applied_angle:
            entries.append(self.applied_bias_angle)
        out = np.array(entries, dtype=np.float32)
        space = self.observation_space
        return np.minimum(np.maximum(out, space.low, out=out), space.high, out=out)  # = np.clip, less overhead

    def _info(self, bias_angle: float, applied: float, fin_force: float, fin_moment: float, ref: float, y: float, load, current) -> dict[str, Any]:
        return {
            "time": self.time,
            "reference": ref,
            "tracking_error": y - ref,
            "bias_angle": bias_angle,
            "applied_bias_angle": applied,
            "true_output": y,
            "fin_scale": self.fin_scale if isinstance(self.fin_scale, float) else self.fin_scale.copy(),
            "fin_force": fin_force,
            "fin_moment": fin_moment,
            "disturbance_force": load[0],
            "disturbance_moment": load[1],
            "current": float(current),
            "clipped_actions": self._clipped_actions,
            "target": self.target,
        }


_COMMON_ARGUMENTS = """
    ## Arguments

    | kwarg | default | meaning |
    |---|---|---|
    | `fin_frequency` | 8.0 | fin oscillation frequency f (Hz); w_f = 2 pi f |
    | `control_period` | 1 / (16 f) | seconds per step; the default divides the fin period (ch. 6 runs on it) |
    | `substeps` | see text | RK4 sub-steps per control step; given, at most 1000 (time: each costs four derivative evaluations); default: sub-step <= fin period / 64 (dive) or / 128 (yaw) |
    | `fin_uncertainty` | 0.25 | u: fin coefficients scaled by c ~ U[1 - u, 1 + u] at each reset, u in [0, 1) |
    | `randomization` | "scalar" | "scalar": one c for f_a, f_b, m_a, m_b (thesis); "per-coefficient": 36 independent draws |
    | `observation` | "output" | "output" or "state" (adds the plant state) |
    | `fin_set` | "sec3.3" | Fourier coefficients: "sec3.3" (ch. 3-5) or "sec6.4" (ch. 6 dive set) |
    | `d_cg` | per chapter | fin moment arm (m) |
    | `fin_ripple_scale` | 1.0 | the fin load's harmonics (n >= 1 of eq. 2.7) times this, in [0, 4]: 1 as printed, 0 the period-mean load only (docs/model.md, fin ripple) |
    | `reference` | "filter" | "filter": step through G_c(s) of sec. 3.3; "exponential"/"sinusoidal": sec. 6.4 cases I/II |
    | `target_range` | see above | set point drawn per episode from U[low, high] |
    | `episode_duration` | 60.0 | seconds before truncation |
    | `max_bias_angle` | 70 deg | action limit (rad); the thesis's largest reported bias angle is 60 deg (sec. 6.4) |
    | `model` | "nonlinear" | "nonlinear": eq. 2.3 / 2.9 by RK4; "linear": the plant linearised at x = 0 (sec. 2.1, 2.3; for yaw X, Y by eq. 2.10 at psi = 0), stepped exactly (Van Loan exponential, beta held; no sub-steps) |
    | `realism` | "thesis" | "thesis": the ideal world below (every realism feature off); "realistic": the preset of docs/model.md (any kwarg below overrides it) |
    | `actuator_delay_steps` | 0 | transport delay of the bias angle (control steps, int >= 0) |
    | `actuator_rate_limit` | inf | rate limit of the applied angle (rad/s, > 0; inf = none) |
    | `actuator_time_constant` | 0 | first-order fin lag (s, >= 0; 0 = none), solved exactly inside the RK4 sub-steps |
    | `sensor_noise_std` | 0 | white noise on the observed output (m or rad), or `{state name: std}` for `observation="state"` entries |
    | `sensor_bias_std` | 0 | per-episode constant offset (as `sensor_noise_std`) |
    | `disturbance` | None | `{"force": F_0, "moment": M_0, "wave": {"force", "moment", "frequency" (Hz or "fin"), "phase"}, "current": {"speed", "std", "time_constant"}}`; each amplitude a number or a (low, high) range drawn per episode |
    | `initial_state_range` | None | `{state name: bound or (low, high)}` drawn per episode (the thesis starts at rest) |

    `reset(options=...)` accepts `target` (set point, inside the safe envelope), `fin_scale` (a
    number, or a (9, 4) array of per-coefficient factors for columns f_a, f_b, m_a, m_b) and
    `initial_state` (inside the safe envelope).

    ## Rewards

    One reward for every controller and agent, a time integral so it does not depend on the
    control rate: `r = -T_c [min((e / e_s)^2, 100) + 0.01 (beta / beta_max)^2]`, with e the
    tracking error (output minus reference), e_s the error scale, T_c the control period.
    Leaving the safe envelope ends the episode with an extra `-100 (t_end - t)`, the largest
    tracking cost the remaining time could have cost, so ending early never pays.

    ## Episode End

    Truncation at `episode_duration` (60 s). Termination when any state leaves the safe envelope
    (or is not finite); the last observation is then clipped to the observation bounds.

    ## Info

    `time`, `reference`, `tracking_error` (true, noise-free), `bias_angle` (commanded, after
    clipping, rad), `applied_bias_angle` (what the actuator applies at the end of the step),
    `true_output` (noise-free depth or yaw), `fin_scale`, `fin_force` and `fin_moment` (net of both
    fins at the end of the step, N and N m), `disturbance_force` and `disturbance_moment` (at the end
    of the step), `current` (m/s, during the step), `clipped_actions` (out-of-range actions this
    episode), `target`. Without realism features the applied angle is the commanded one and the
    disturbances are zero.
"""


# the env's keyword arguments (unknown_keyword_error; the RL views add their own settings to these)
ENV_KEYWORDS = tuple(name for name, p in inspect.signature(BAUVEnv.__init__).parameters.items()
                     if name != "self" and p.kind is not inspect.Parameter.VAR_KEYWORD)


class BAUVDiveEnv(BAUVEnv):
    __doc__ = """Depth control of a BAUV with two pectoral fins (thesis ch. 2, eq. 2.3-2.7).

    ## Description

    The nonlinear dive-plane model (eq. 2.3) at constant forward speed U = 0.8 m/s, driven by
    two fins oscillating at f Hz whose force and moment are Fourier series in time, affine in the
    pitch bias angle beta (eq. 2.7). The task: track a depth reference. Depth is positive down.

    ## Action Space

    `Box(-beta_max, beta_max, (1,), float32)`: the fin pitch bias angle beta (rad), beta_max = 70 deg.
    Out-of-range actions are clipped (counted in `info`); NaN or inf raises `ValueError`.

    ## Observation Space

    | index | observation | unit | bounds |
    |---|---|---|---|
    | 0 | depth z | m | +-100 |
    | 1 | reference z_r | m | +-100 |
    | 2 | tracking error z - z_r | m | +-200 |
    | 3, 4 | sin(w_f t), cos(w_f t): fin phase | - | +-1 |
    | 5-8 | (`observation="state"`) w (m/s), q (rad/s), z (m), theta (rad) | | +-5, +-5, +-100, +-80 deg |
    | 9 | (`observation="state"` with a non-ideal actuator) applied bias angle | rad | +-beta_max |

    With sensor noise, entries 0 and 5-8 are the measured values and entry 2 is measured minus reference.

    ## Starting State

    x(0) = 0 (thesis; `initial_state_range` draws a start). Set point drawn from U[-3, 3] m; fin scale drawn as in Arguments.
    Error scale e_s = 0.5 m. Safe envelope |w| <= 5 m/s, |q| <= 5 rad/s, |z| <= 100 m, |theta| <= 80 deg.
    """ + _COMMON_ARGUMENTS + """
    ## Version History

    * v0: initial version. Later, with every default number unchanged: the realism kwargs
      (`realism`, `actuator_*`, `sensor_*`, `disturbance`, `initial_state_range`), the info keys
      they report, and a `ValueError` for targets and initial states outside the safe envelope.
    """
    spec_plane = DIVE


class BAUVYawEnv(BAUVEnv):
    __doc__ = """Heading control of a BAUV with two pectoral fins (thesis ch. 2, eq. 2.9-2.11).

    ## Description

    The yaw-plane model (eq. 2.9) with the position kinematics (eq. 2.10) at U = 0.8 m/s; two fins
    oscillating in sway and yaw give a Fourier-series lateral force and moment, affine in the yaw
    bias angle beta (eq. 2.11). The task: track a heading reference.

    ## Action Space

    `Box(-beta_max, beta_max, (1,), float32)`: the fin yaw bias angle beta (rad), beta_max = 70 deg.

    ## Observation Space

    | index | observation | unit | bounds |
    |---|---|---|---|
    | 0 | yaw psi | rad | +-2 pi |
    | 1 | reference psi_r | rad | +-2 pi |
    | 2 | tracking error psi - psi_r | rad | +-4 pi |
    | 3, 4 | sin(w_f t), cos(w_f t): fin phase | - | +-1 |
    | 5-9 | (`observation="state"`) v (m/s), r (rad/s), psi (rad), X (m), Y (m) | | +-5, +-5, +-2 pi, +-1000, +-1000 |
    | 10 | (`observation="state"` with a non-ideal actuator) applied bias angle | rad | +-beta_max |

    With sensor noise, entries 0 and 5-9 are the measured values and entry 2 is measured minus reference.

    ## Starting State

    x(0) = 0 (thesis; `initial_state_range` draws a start). Set point drawn from U[-45, 45] deg; fin scale drawn as in Arguments.
    Error scale e_s = 0.05 rad. Safe envelope |v| <= 5 m/s, |r| <= 5 rad/s, |psi| <= 2 pi, |X|, |Y| <= 1000 m.
    """ + _COMMON_ARGUMENTS + """
    ## Version History

    * v0: initial version. Later, with every default number unchanged: the realism kwargs
      (`realism`, `actuator_*`, `sensor_*`, `disturbance`, `initial_state_range`), the info keys
      they report, and a `ValueError` for targets and initial states outside the safe envelope.
    """
    spec_plane = YAW
