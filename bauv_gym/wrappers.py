"""The RL view of a BAUV env: normalised action, O(1) features, action repeat, a learner reward.

The raw envs (``BAUVDive-v0``, ``BAUVYaw-v0``) are the thesis's task: a bias angle in rad, an
observation in physical units, one control step of 1 / (16 f) s and a time-integral reward whose
termination penalty (``-100 (t_end - t)``, up to -6000) dwarfs a step's cost (at most -0.78).
Stock RL algorithms learn badly on that; :class:`RLWrapper` gives them:

| concern | raw env | RL view (defaults of ``BAUVDiveRL-v0`` / ``BAUVYawRL-v0``) |
|---|---|---|
| action | beta in [-1.22, 1.22] rad | a in [-1, 1] -> beta = a * bias_limit (0.1 rad dive, 0.15 rad yaw) |
| decisions | every control step (128 Hz at 8 Hz fins) | beta held for `repeat` = 8 steps (16 Hz at 8 Hz fins, 2 a fin period) |
| observation | y, r, e, sin, cos, plant state | :func:`rl_features`: e, its integral, plant state (rates included), r, sin, cos, all O(1), clipped to +-10 |
| reward | -T_c [min((e / e_s)^2, 100) + effort], cliff on termination | :func:`learner_reward`: 1 - 0.1 sqrt(mean cost rate) in [0, 1]; 0 on termination, no cliff |

Why each: SB3's checker asks for actions in [-1, 1], and with the full +-1.22 rad range PPO's
initial exploration noise alone drives the vehicle out of its envelope (a bias limit of 0.1 rad
still lets the servoregulator track, ``agents/README.md``); decisions at 16 Hz make a 60 s episode
960 agent steps and put the default discount (0.99, a 6 s horizon) on the time scale of the depth
response; the rates and the error integral are what a PI(D)-like policy needs, scaled so that no
input dominates the first layer. The learner reward is positive per step (a survival term minus
the square root of the cost rate, i.e. 1 - |e| / (10 e_s) while the effort is small), so ending an
episode early forfeits reward and never pays, without a penalty that is 10^4 times a step's reward
(the "learn to crash" trap of a small penalty, or the gradient cliff of a huge one). The env's own
reward is kept in ``info["env_reward"]`` (summed over the repeat), so evaluations use the
benchmark's figure.

Options off in the v0 ids (keyword arguments of ``gym.make``, :class:`RLConfig`):
``observe_position=False`` drops the output and the reference from the features (eq. 2.3 and 2.9
do not depend on z or psi, so the features are the same at every set point for the same error
history), ``integral_band=b`` integrates the error only while |e| < b (conditional
integration), and ``reward_kind="log"`` (with ``reward_tolerance``) makes the learner reward
logarithmic in the cost rate, so that it still changes between errors of a few centimetres, where
the square root's 1 - 0.2 |e| (dive) changes by only 0.004 a step between a 0.01 m and a 0.03 m
error. docs/rl.md reports what they did for stock SAC. ``BAUVDiveFinPeriodRL-v0`` registers the dive view on
which stock SAC learns (:data:`DIVE_FIN_PERIOD_RL`): ``observe_position=False`` and the log reward (tolerance
0.02 m), centred (offset 0, -100 on termination), with a 16-step repeat.

The transforms are pure array functions (:func:`bias_angle`, :func:`integrate_error`,
:func:`rl_features`, :func:`learner_reward`), shape-polymorphic over leading axes, so the single
env wrapper here and the batched SB3 VecEnv (:mod:`bauv_gym.sb3`) run exactly the same arithmetic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, Iterable, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .envs import COST_CAP, ENV_KEYWORDS, BAUVDiveEnv, BAUVEnv, BAUVYawEnv, unknown_keyword_error
from .registration import DIVE_FIN_PERIOD_RL  # noqa: F401  (its settings, beside the view they configure)

FEATURE_CLIP = 10.0  # every feature is clipped to +-FEATURE_CLIP
DEFAULT_TOLERANCE_FRACTION = 0.02  # reward_kind="log" without reward_tolerance: c_0 is the cost of an error of 2 % of e_s
# reward_tolerance's range, in units of e_s: c_0 = (tolerance / e_s)^2 stays >= 1e-12, so c / c_0 and log1p(cap / c_0) stay
# finite (1e-300 m makes c_0 = 0 and the first step divide by zero); above e_s the reward no longer tells errors apart
TOLERANCE_FRACTIONS = (1e-6, 1.0)

# Layout of the raw env's state-mode observation (bauv_gym.envs): y, y_ref, error, sin, cos, state...[, applied beta]
_REF, _ERR, _SIN, _COS, _STATE0 = 1, 2, 3, 4, 5


@dataclass(frozen=True)
class FeatureSpec:
    """Scales that bring each feature to O(1)."""

    error_scale: float  # output units (m dive, rad yaw)
    integral_time: float  # s: the error integral is divided by error_scale * integral_time
    state_scales: tuple[float, ...]  # per plant state used, its units
    state_indices: tuple[int, ...]  # which plant states (dive w, q, z, theta; yaw v, r, psi)
    reference_scale: float | None  # output units; None: the reference is not a feature
    integral_band: float | None = None  # output units: the error integral grows only while |e| < band; None: always


FEATURE_SPECS = {
    "dive": FeatureSpec(0.5, 5.0, (0.5, 0.5, 10.0, 0.3), (0, 1, 2, 3), 10.0),
    "yaw": FeatureSpec(0.05, 5.0, (0.2, 0.2, 0.5), (0, 1, 2), 0.5),
}

# Without the output (z, psi) and the reference: eq. 2.3 and 2.9 do not depend on depth or heading, so
# these features, and a policy's closed loop on them, are the same at every set point for the same error
# history (RLConfig.observe_position=False)
SHIFT_INVARIANT_FEATURE_SPECS = {
    "dive": FeatureSpec(0.5, 5.0, (0.5, 0.5, 0.3), (0, 1, 3), None),
    "yaw": FeatureSpec(0.05, 5.0, (0.2, 0.2), (0, 1), None),
}


def feature_size(spec: FeatureSpec, applied_scale: float | None = None) -> int:
    """Length of :func:`rl_features`' vector."""
    return 2 + len(spec.state_indices) + (spec.reference_scale is not None) + 2 + (applied_scale is not None)


def bias_angle(action, bias_limit: float) -> np.ndarray:
    """Normalised action a (..., 1) -> bias angle clip(a, -1, 1) * bias_limit (rad), float32 as the env's action space."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return (a * bias_limit).astype(np.float32)


def checked_action(action) -> np.ndarray:
    """The agent's action as a float64 array of shape (1,): one real number (a in [-1, 1]; clipped later), or ValueError
    naming the shape or dtype. Any shape of one element passes, as the raw env's check (envs.checked_actions) lets it."""
    arr = np.asarray(action)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"action must be a real number in [-1, 1], shape (1,); got {action!r} of dtype {arr.dtype}")
    if arr.size != 1:  # not the first of several: a batch or a wrong action space would pass unnoticed
        raise ValueError(f"action must hold one number in [-1, 1], expected shape (1,); got shape {arr.shape}")
    return arr.reshape(1).astype(np.float64)


def integrate_error(error_integral: np.ndarray, obs: np.ndarray, dt: float, spec: FeatureSpec) -> np.ndarray:
    """The error integral after one env step: rectangle rule at the step's end, clipped where its feature saturates;
    with `spec.integral_band`, only the steps with |e| < band add (conditional integration, an anti-windup rule).

    `error_integral` is float32 of shape obs.shape[:-1]; `obs` the raw float32 state-mode observation."""
    limit = FEATURE_CLIP * spec.error_scale * spec.integral_time
    error = obs[..., _ERR]
    if spec.integral_band is not None:
        error = np.where(np.abs(error) < spec.integral_band, error, np.float32(0.0))
    return np.clip(error_integral + error * np.float32(dt), -limit, limit)


def rl_features(obs: np.ndarray, error_integral: np.ndarray, spec: FeatureSpec, applied_scale: float | None = None) -> np.ndarray:
    """Features (float32, clipped to +-10) from a raw state-mode observation (..., n_obs):

    tracking error / e_s, error integral / (e_s T_i), plant state / scales (dive w, q, z, theta;
    yaw v, r, psi; `spec.state_indices` of them), reference / r_s (unless `spec.reference_scale` is
    None), sin and cos of the fin phase, and, with `applied_scale`
    (realistic envs, whose observation ends with the actuator's applied bias angle), applied
    angle / applied_scale."""
    obs = np.asarray(obs)
    columns = [
        obs[..., _ERR] / spec.error_scale,
        np.asarray(error_integral).astype(np.float64) / (spec.error_scale * spec.integral_time),
        *(obs[..., _STATE0 + i].astype(np.float64) / scale for i, scale in zip(spec.state_indices, spec.state_scales)),
        *((obs[..., _REF] / spec.reference_scale,) if spec.reference_scale is not None else ()),
        obs[..., _SIN],
        obs[..., _COS],
    ]
    if applied_scale is not None:
        columns.append(obs[..., -1].astype(np.float64) / applied_scale)
    out = np.stack([np.asarray(c, dtype=np.float64) for c in columns], axis=-1)
    return np.clip(out, -FEATURE_CLIP, FEATURE_CLIP).astype(np.float32)


REWARD_KINDS = ("env", "sqrt", "log")


class RewardParams(NamedTuple):
    """The learner reward: `offset - scale * g(c)` with c the mean cost rate over the agent step
    (-env reward / time, 1/s) and g the identity ("env"), the square root ("sqrt"), or
    sqrt(cap) log(1 + c / c_0) / log(1 + cap / c_0) ("log": the square root's value at the cost cap,
    with a slope at small errors that the square root's |e| / e_s lacks; c_0 = `cost_floor`);
    `terminal_reward` on termination instead."""

    kind: str
    scale: float
    offset: float
    terminal_reward: float
    control_period: float
    cost_floor: float = 1.0  # c_0 of "log": (tolerance / e_s)^2, the cost rate of an error of one tolerance


def learner_reward(env_reward, env_steps, terminated, p: RewardParams):
    """Learner reward from the env reward summed over `env_steps` control steps (arrays or scalars)."""
    cost_rate = np.maximum(-env_reward / (env_steps * p.control_period), 0.0)
    if p.kind == "env":
        shaped = cost_rate
    elif p.kind == "sqrt":
        shaped = np.sqrt(cost_rate)
    else:
        shaped = math.sqrt(COST_CAP) * np.log1p(cost_rate / p.cost_floor) / math.log1p(COST_CAP / p.cost_floor)
    return np.where(terminated, p.terminal_reward, p.offset - p.scale * shaped)


@dataclass(frozen=True)
class RLConfig:
    """Settings of the RL view; `plane_defaults` gives those of the registered ``*RL-v0`` ids."""

    bias_limit: float  # rad: |beta| at a = +-1
    repeat: int = 8  # control steps each action is held for
    reward_kind: str = "sqrt"  # "sqrt", "env" or "log", see RewardParams
    reward_scale: float = 1.0 / math.sqrt(COST_CAP)  # with "sqrt" or "log": the capped cost rate maps to 0
    reward_offset: float = 1.0  # survival term: staying in the envelope is worth up to 1 a step
    terminal_reward: float = 0.0  # the worst step's reward; no extra penalty
    observe_applied: bool | None = None  # append the applied bias angle; None: when the raw env observes it
    observe_position: bool = True  # observe the output (z, psi) and the reference; False: SHIFT_INVARIANT_FEATURE_SPECS
    integral_band: float | None = None  # output units: integrate the error only while |e| < band (FeatureSpec); None: always
    reward_tolerance: float | None = None  # output units, "log" only: the error whose cost rate is c_0, in [1e-6, 1] e_s; None: 2 % of e_s

    def checked(self, env: BAUVEnv) -> "RLConfig":
        for name in ("bias_limit", "repeat", "reward_scale", "reward_offset", "terminal_reward"):  # a number, not a bool or a string
            value = getattr(self, name)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ValueError(f"{name}={value!r} is not valid; it must be a number")
        if self.observe_applied is not None and not isinstance(self.observe_applied, (bool, np.bool_)):
            raise ValueError(f"observe_applied={self.observe_applied!r} is not valid; it must be None, True or False")
        if not 0 < self.bias_limit <= env.max_bias_angle:
            raise ValueError(f"bias_limit={self.bias_limit!r} is not valid; it must lie in (0, {env.max_bias_angle}] rad")
        if not math.isfinite(self.repeat) or int(self.repeat) != self.repeat or self.repeat < 1:
            raise ValueError(f"repeat={self.repeat!r} is not valid; it must be an integer >= 1")
        if self.reward_kind not in REWARD_KINDS:
            raise ValueError(f"reward_kind={self.reward_kind!r} is not valid; choose one of {REWARD_KINDS}")
        for name in ("reward_scale", "reward_offset", "terminal_reward"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name}={getattr(self, name)!r} is not valid; it must be finite")
        if not isinstance(self.observe_position, (bool, np.bool_)):
            raise ValueError(f"observe_position={self.observe_position!r} is not valid; it must be True or False")
        for name in ("integral_band", "reward_tolerance"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating))
                                      or not 0 < value < math.inf):
                raise ValueError(f"{name}={value!r} is not valid; it must be None or a number in (0, inf) "
                                 f"({env.spec_plane.name} output units)")
        low, high = (fraction * env.spec_plane.error_scale for fraction in TOLERANCE_FRACTIONS)
        if self.reward_tolerance is not None and not low <= self.reward_tolerance <= high:
            raise ValueError(f"reward_tolerance={self.reward_tolerance!r} is not valid; it must lie in [{low:g}, {high:g}] "
                             f"({env.spec_plane.name} output units: {TOLERANCE_FRACTIONS[0]:g} to {TOLERANCE_FRACTIONS[1]:g} times "
                             "the error scale; below, the log reward's c_0 underflows, above, it is flat at every error)")
        if self.reward_tolerance is not None and self.reward_kind != "log":
            raise ValueError(f"reward_tolerance={self.reward_tolerance!r} has no effect with reward_kind={self.reward_kind!r}; "
                             "it sets the 'log' reward's c_0 (leave it out, or set reward_kind='log')")
        if self.observe_applied and not env.observes_applied_angle:
            raise ValueError("observe_applied=True needs a raw env that observes the applied angle (a realistic actuator)")
        observe = env.observes_applied_angle if self.observe_applied is None else self.observe_applied
        return replace(self, repeat=int(self.repeat), observe_applied=bool(observe))

    def reward_params(self, env: BAUVEnv) -> RewardParams:
        error_scale = env.spec_plane.error_scale
        tolerance = DEFAULT_TOLERANCE_FRACTION * error_scale if self.reward_tolerance is None else float(self.reward_tolerance)
        return RewardParams(self.reward_kind, float(self.reward_scale), float(self.reward_offset), float(self.terminal_reward),
                            env.control_period, (tolerance / error_scale) ** 2)

    @property
    def applied_scale(self) -> float | None:
        return self.bias_limit if self.observe_applied else None


def feature_spec(plane: str, config: RLConfig | None) -> FeatureSpec:
    """The feature scales and columns of the RL view of `plane` with `config` (None, as for a model of a raw id: the
    registered ids' FEATURE_SPECS)."""
    specs = FEATURE_SPECS if getattr(config, "observe_position", True) else SHIFT_INVARIANT_FEATURE_SPECS
    band = getattr(config, "integral_band", None)
    return specs[plane] if band is None else replace(specs[plane], integral_band=float(band))


def plane_defaults(plane: str) -> RLConfig:
    """The settings of ``BAUVDiveRL-v0`` / ``BAUVYawRL-v0`` (bias limits as the shipped PPO agents)."""
    limits = {"dive": 0.1, "yaw": 0.15}
    if plane not in limits:
        raise ValueError(f"plane={plane!r} is not valid; choose one of {tuple(limits)}")
    return RLConfig(bias_limit=limits[plane])




def observation_space(spec: FeatureSpec, applied_scale: float | None) -> spaces.Box:
    return spaces.Box(-FEATURE_CLIP, FEATURE_CLIP, shape=(feature_size(spec, applied_scale),), dtype=np.float32)


class RLWrapper(gym.Wrapper):
    """RL view of a raw ``observation="state"`` BAUV env (module docstring: what and why).

    - Action: a in [-1, 1] (shape (1,)) -> beta = clip(a, -1, 1) * `bias_limit` rad (:func:`bias_angle`).
    - Action repeat: beta is held for `repeat` control steps, or until the episode ends.
    - Observation: :func:`rl_features` (the error integral over every control step, reset with the env).
    - Reward: :func:`learner_reward` of the env reward summed over the repeat.
    - Info: the raw env's info of the last control step, plus ``env_reward`` (summed env reward)
      and ``env_steps`` (control steps taken).
    """

    def __init__(self, env: gym.Env, config: RLConfig | None = None, **overrides: Any):
        super().__init__(env)
        base = env.unwrapped
        if not isinstance(base, BAUVEnv) or base.observation_mode != "state":
            raise ValueError("RLWrapper needs a BAUV env made with observation='state'")
        config = plane_defaults(base.spec_plane.name) if config is None else config
        self.config = replace(config, **overrides).checked(base)
        self.spec_features = feature_spec(base.spec_plane.name, self.config)
        self.dt = base.control_period
        self.reward_params = self.config.reward_params(base)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = observation_space(self.spec_features, self.config.applied_scale)
        self.error_integral = np.zeros((), dtype=np.float32)

    def _features(self, obs: np.ndarray) -> np.ndarray:
        return rl_features(obs, self.error_integral, self.spec_features, self.config.applied_scale)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.error_integral = np.zeros((), dtype=np.float32)
        return self._features(obs), info

    # Hooks of the action repeat (bauv_gym.residual.ResidualWrapper overrides them): the agent's action
    # -> a command, the command -> each control step's bias angle, and what follows a control step
    # that did not end the episode.
    def _command(self, action) -> np.ndarray:
        return bias_angle(checked_action(action), self.config.bias_limit)

    def _control_angle(self, command: np.ndarray) -> np.ndarray:
        return command

    def _after_control_step(self, obs: np.ndarray) -> None:
        pass

    def step(self, action):
        command = self._command(action)
        env_reward, taken = 0.0, 0
        for _ in range(self.config.repeat):
            obs, reward, terminated, truncated, info = self.env.step(self._control_angle(command))
            env_reward += reward
            taken += 1
            self.error_integral = integrate_error(self.error_integral, obs, self.dt, self.spec_features)
            if terminated or truncated:
                break
            self._after_control_step(obs)
        info = dict(info, env_reward=env_reward, env_steps=taken)
        reward = float(learner_reward(env_reward, taken, terminated, self.reward_params))
        return self._features(obs), reward, terminated, truncated, info


_ENV_CLASSES = {"dive": BAUVDiveEnv, "yaw": BAUVYawEnv}
_CONFIG_FIELDS = tuple(f.name for f in fields(RLConfig))  # the RL settings among an RL id's kwargs


def split_kwargs(plane: str, kwargs: dict[str, Any], extra: Iterable[str] = ()) -> tuple[RLConfig, dict[str, Any]]:
    """(RL settings, raw env kwargs) from the keyword arguments of an ``*RL-v0`` id; TypeError for a keyword that is neither
    (`extra`: the caller's own settings, already taken out of `kwargs`, named among the valid ones)."""
    valid = (*ENV_KEYWORDS, *_CONFIG_FIELDS, *extra)
    unknown = set(kwargs) - set(valid)
    if unknown:
        raise unknown_keyword_error(unknown, valid, f"the RL view of the {plane} env")
    overrides = {k: v for k, v in kwargs.items() if k in _CONFIG_FIELDS}
    env_kwargs = {k: v for k, v in kwargs.items() if k not in _CONFIG_FIELDS}
    if env_kwargs.get("observation", "state") != "state":
        raise ValueError("the RL view is built on observation='state'; leave `observation` out")
    env_kwargs["observation"] = "state"
    return replace(plane_defaults(plane), **overrides), env_kwargs


def make_rl_env(plane: str = "dive", **kwargs: Any) -> RLWrapper:
    """Entry point of ``BAUVDiveRL-v0`` / ``BAUVYawRL-v0``: :class:`RLWrapper` over the raw env.

    Keyword arguments: the RL settings (:class:`RLConfig` fields) and any raw env kwarg
    (``fin_frequency``, ``realism``, ``episode_duration``, ...; see ``BAUVDiveEnv``)."""
    if plane not in _ENV_CLASSES:
        raise ValueError(f"plane={plane!r} is not valid; choose one of {tuple(_ENV_CLASSES)}")
    config, env_kwargs = split_kwargs(plane, kwargs)
    return RLWrapper(_ENV_CLASSES[plane](**env_kwargs), config)
