"""Residual RL: the agent adds a bounded correction to a classical controller's bias angle.

Every control step the base controller (servo k = 0 for the registered ids) computes its
bias angle beta_base from the raw observation, exactly as it would alone on the raw env, and the
bias angle applied is

    beta = clip(beta_base + a * correction_limit, -max_bias_angle, max_bias_angle),

a in [-1, 1] the agent's action, held for `repeat` control steps like the RL view's
(:mod:`bauv_gym.wrappers`), while beta_base follows the observation at every step. With a = 0 the
episode is the base controller's own (tests/test_residual.py). The observation is the RL view's
features plus beta_base / `base_scale` (`observe_base`), the bias angle the base will command at
the next control step: the agent sees the base's internal-model state through it. The learner
reward, the action repeat and the info keys are the RL view's.

The base controller comes from the settings' `base_factory(env, base_design)`, designed on the
single raw env: this package knows no controller, so whoever registers or makes a residual env names
one. The registered residual ids take theirs from baselines.residual_envs (servo k = 0, with the
base designs it lists): gymnasium imports that entry point's module on make, `import bauv_gym`
does not. The base runs its anti-windup (where its design has one) on its own command, not on
the corrected one.

The base is run batched (:meth:`baselines.base.Controller.batch`) by both the single-env wrapper
(a batch of one) and :class:`bauv_gym.sb3.BAUVVecEnv` (a batch of N, the ended vehicles restarted by
:meth:`baselines.base.BatchPolicy.reset_where`), through the same :class:`BaseController`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np
from gymnasium import spaces

from .envs import BAUVEnv
from .validation import checked_number
from .wrappers import FEATURE_CLIP, RLConfig, RLWrapper, _ENV_CLASSES, checked_action, feature_size, plane_defaults, split_kwargs

# rad: |correction| at a = +-1. About half the RL ids' full bias range (0.1 / 0.15 rad, which suffice
# for PPO to track alone), about a sixth of the tuned base's own swing within a fin period on the
# realistic track (19-20 deg), and small enough that PPO's initial exploration (a ~ N(0, 1), clipped)
# leaves the base's episodes in the envelope (docs/rl.md, residual RL).
CORRECTION_LIMITS = {"dive": 0.05, "yaw": 0.05}
BASE_SCALE = 0.3  # rad: the base's bias angle is observed as beta_base / BASE_SCALE (clipped to +-10)


@dataclass(frozen=True)
class ResidualConfig(RLConfig):
    """The RL view's settings (`bias_limit` only scales the applied-angle feature here) plus the residual's."""

    correction_limit: float = 0.05  # rad, see CORRECTION_LIMITS
    base_design: Any = None  # what `base_factory` designs (the registered ids: baselines.residual_envs.BASE_DESIGNS)
    base_factory: Callable[[BAUVEnv, Any], Any] | None = None  # (raw env, base_design) -> the base controller
    observe_base: bool = True  # append beta_base / base_scale to the features
    base_scale: float = BASE_SCALE

    def checked(self, env: BAUVEnv) -> "ResidualConfig":
        out = super().checked(env)
        correction_limit = _positive_angle("correction_limit", self.correction_limit, env.max_bias_angle)
        base_scale = _positive_angle("base_scale", self.base_scale)
        if not isinstance(self.observe_base, (bool, np.bool_)):
            raise ValueError(f"observe_base={self.observe_base!r} is not valid; it must be True or False")
        if not callable(self.base_factory):  # base_design's own checks are the factory's
            raise ValueError(f"base_factory={self.base_factory!r} is not valid; the residual view needs a callable "
                             "(raw env, base_design) -> base controller (the registered ids: baselines.residual_envs)")
        return replace(out, correction_limit=correction_limit, observe_base=bool(self.observe_base), base_scale=base_scale)


def _positive_angle(name: str, value: Any, high: float = math.inf) -> float:
    """`value` as a float in (0, `high`] rad (`high` = inf: finite), by :func:`~bauv_gym.validation.checked_number`
    (bools, NumPy's too, refused); the ValueError names the value and the open-below range."""
    text = f"{name}={value!r} is not valid; it must lie in (0, {'inf)' if high == math.inf else f'{high}]'} rad"
    try:
        number = checked_number(name, value, 0.0, high)
    except ValueError:
        raise ValueError(text) from None
    if number == 0:
        raise ValueError(text)
    return number


def residual_angle(base_beta, action, correction_limit: float, max_bias_angle: float) -> np.ndarray:
    """clip(beta_base + clip(a, -1, 1) * correction_limit, +-max_bias_angle), float32 of shape base_beta's + (1,).

    `base_beta` (...,) rad; `action` (..., 1) or (...,)."""
    base_beta = np.asarray(base_beta, dtype=np.float64)
    a = np.clip(np.asarray(action, dtype=np.float64).reshape(base_beta.shape), -1.0, 1.0)
    return np.clip(base_beta + a * correction_limit, -max_bias_angle, max_bias_angle).astype(np.float32)[..., None]


def residual_features(features: np.ndarray, base_beta, config: ResidualConfig) -> np.ndarray:
    """The RL view's features (..., m), with beta_base / base_scale (clipped) appended when `observe_base`."""
    if not config.observe_base:
        return features
    column = np.clip(np.asarray(base_beta, dtype=np.float64) / config.base_scale, -FEATURE_CLIP, FEATURE_CLIP)
    return np.concatenate([features, column.astype(np.float32)[..., None]], axis=-1)


def residual_observation_space(spec, config: ResidualConfig) -> spaces.Box:
    size = feature_size(spec, config.applied_scale) + config.observe_base
    return spaces.Box(-FEATURE_CLIP, FEATURE_CLIP, shape=(size,), dtype=np.float32)


def base_controller(env: BAUVEnv, config: ResidualConfig):
    """The base controller of `config.base_design`, designed by `config.base_factory` on the single raw env `env`."""
    return config.base_factory(env, config.base_design)


class BaseController:
    """The base `controller` (:func:`base_controller`) run on `n` episodes; `beta` (n,) its next bias angle."""

    def __init__(self, controller, config: ResidualConfig, n: int):
        self.config = config
        self.max_bias_angle = float(controller.max_bias_angle)
        self.policy = controller.batch(n)
        self.beta = np.zeros(n, dtype=np.float32)

    def reset(self, raw_obs: np.ndarray | None = None) -> None:
        """Every episode starts (at observation `raw_obs` (n, obs_dim): then the first angle is computed)."""
        self.policy.reset()
        if raw_obs is not None:
            self.advance(raw_obs)

    def restart(self, mask: np.ndarray, raw_obs: np.ndarray) -> None:
        """The episodes `mask` start anew; then every episode's next angle from `raw_obs` (n, obs_dim)."""
        self.policy.reset_where(mask)
        self.advance(raw_obs)

    def advance(self, raw_obs: np.ndarray) -> None:
        """The base's bias angle for the control step after observation `raw_obs` (its internal model moves on)."""
        self.beta = self.policy.act(raw_obs)

    def angle(self, action) -> np.ndarray:
        """(n, 1) float32 bias angles: `beta` plus the agent's correction `action` (n, 1)."""
        return residual_angle(self.beta, action, self.config.correction_limit, self.max_bias_angle)


class ResidualWrapper(RLWrapper):
    """Residual RL view of a raw ``observation="state"`` BAUV env (module docstring).

    Action a in [-1, 1]: the correction a * `correction_limit` rad added to the base's bias angle at
    every control step of the repeat. Observation: :func:`residual_features`. Reward and info: as
    :class:`~bauv_gym.wrappers.RLWrapper`'s."""

    def __init__(self, env, config: ResidualConfig):
        if not isinstance(config, ResidualConfig):
            raise ValueError(f"config={config!r} is not a ResidualConfig")
        super().__init__(env, config)
        self.base = BaseController(base_controller(env.unwrapped, self.config), self.config, 1)
        self.observation_space = residual_observation_space(self.spec_features, self.config)

    def _features(self, obs: np.ndarray) -> np.ndarray:
        return residual_features(super()._features(obs), self.base.beta[0], self.config)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.error_integral = np.zeros((), dtype=np.float32)
        self.base.reset(np.asarray(obs)[None])
        return self._features(obs), info

    def _command(self, action) -> np.ndarray:
        return checked_action(action)

    def _control_angle(self, command: np.ndarray) -> np.ndarray:
        return self.base.angle(command[None])[0]

    def _after_control_step(self, obs: np.ndarray) -> None:
        self.base.advance(np.asarray(obs)[None])


def residual_defaults(plane: str, base_design: Any = None, base_factory: Callable | None = None) -> ResidualConfig:
    """The settings of the residual ids: the RL view's defaults, CORRECTION_LIMITS, the base's design and factory."""
    return ResidualConfig(**vars(plane_defaults(plane)), correction_limit=CORRECTION_LIMITS[plane], base_design=base_design,
                          base_factory=base_factory)


def split_residual_kwargs(plane: str, kwargs: dict[str, Any]) -> tuple[ResidualConfig, dict[str, Any]]:
    """(residual settings, raw env kwargs) from the keyword arguments of a residual id."""
    fields = set(ResidualConfig.__dataclass_fields__)
    _, env_kwargs = split_kwargs(plane, {k: v for k, v in kwargs.items() if k not in fields}, extra=fields)
    return replace(residual_defaults(plane), **{k: v for k, v in kwargs.items() if k in fields}), env_kwargs


@dataclass(frozen=True)
class ResidualEntryPoint:
    """Entry point of residual ids: ``entry(plane, **kwargs)`` is :class:`ResidualWrapper` over the raw env.

    Keyword arguments: :class:`ResidualConfig` fields and any raw env kwarg (as ``make_rl_env``);
    `base_factory` and `base_design` here fill the settings that the kwargs leave out.
    :class:`bauv_gym.sb3.BAUVVecEnv` reads the same settings through :meth:`split`."""

    base_factory: Callable[[BAUVEnv, Any], Any] | None = None
    base_design: Any = None

    def split(self, plane: str, kwargs: dict[str, Any]) -> tuple[ResidualConfig, dict[str, Any]]:
        """(residual settings, raw env kwargs) of the kwargs of an id with this entry point."""
        return split_residual_kwargs(plane, {"base_factory": self.base_factory, "base_design": self.base_design, **kwargs})

    def __call__(self, plane: str = "dive", **kwargs: Any) -> ResidualWrapper:
        if plane not in _ENV_CLASSES:
            raise ValueError(f"plane={plane!r} is not valid; choose one of {tuple(_ENV_CLASSES)}")
        config, env_kwargs = self.split(plane, kwargs)
        return ResidualWrapper(_ENV_CLASSES[plane](**env_kwargs), config)


# a residual env of one's own base: make_residual_env("dive", base_factory=..., base_design=...)
make_residual_env = ResidualEntryPoint()
