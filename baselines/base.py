"""The controller protocol shared by thesis baselines and RL agents."""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar, NamedTuple

import numpy as np


# the registered ids a controller drives (the RL and residual ids are views of these: another action and observation)
RAW_IDS = {"dive": ("BAUVDive-v0", "BAUVDiveRealistic-v0"), "yaw": ("BAUVYaw-v0", "BAUVYawRealistic-v0")}


def checked_finite(controller_name: str, obs: np.ndarray) -> np.ndarray:
    """`obs` unchanged, or ValueError: a NaN or inf observation would give a NaN bias angle."""
    if not np.all(np.isfinite(obs)):
        raise ValueError(f"controller {controller_name!r}: the observation is not finite (NaN or inf at index "
                         f"{np.argwhere(~np.isfinite(obs)).tolist()}); got {obs!r}")
    return obs


class DesignEnv(NamedTuple):
    """The env settings a controller was designed for; another env needs another design."""

    plane: str
    fin_frequency: float  # Hz
    control_period: float  # s
    observation_mode: str
    observation_shape: tuple[int, ...]

    @classmethod
    def of(cls, env) -> "DesignEnv":
        base = env.unwrapped
        if _is_vector(base):  # the native vector env's template, or a Sync/AsyncVectorEnv's first env
            base = base.template if hasattr(base, "template") else base.envs[0].unwrapped
        return cls(base.spec_plane.name, float(base.fin_frequency), float(base.control_period),
                   base.observation_mode, tuple(base.observation_space.shape))

    def describe(self) -> str:
        return (f"plane {self.plane!r}, fin frequency {self.fin_frequency:g} Hz, control period "
                f"{self.control_period:.6g} s, observation {self.observation_mode!r}")

    def matches(self, other: "DesignEnv") -> bool:
        return (self.plane, self.observation_mode, self.observation_shape) == (
            other.plane, other.observation_mode, other.observation_shape) and all(
            math.isclose(a, b, rel_tol=1e-9, abs_tol=0.0) for a, b in
            ((self.fin_frequency, other.fin_frequency), (self.control_period, other.control_period)))


def _is_vector(base) -> bool:
    import gymnasium as gym

    return isinstance(base, gym.vector.VectorEnv)


class Controller(ABC):
    """A policy designed from an env's *nominal* parameters and control period only.

    Subclasses implement `_design(**design)`, `_reset()` and `_act(obs) -> float`. They read
    `self.nominal_plant`, `self.control_period`, `self.env_info` (never the randomised truth).
    """

    name: ClassVar[str]
    planes: ClassVar[tuple[str, ...]]  # "dive" and/or "yaw"
    observation_mode: ClassVar[str]  # what the policy needs: "output" or "state"
    observes: ClassVar[str]  # one line for reports: which signals it uses
    # True: `_reset` and `_act` also run a batch (see `batch`): with `self.batch_shape == (n,)` the
    # state arrays get a trailing batch axis and `_act` takes the observations signal-first, (obs_dim, n)
    vectorised: ClassVar[bool] = False

    def __init__(self, env, **design: Any):
        base = env.unwrapped
        if _is_vector(base):
            raise ValueError(
                f"controller {self.name!r} is designed on a single env (gym.make), not on a vector env "
                f"({type(base).__name__}, num_envs={base.num_envs}); build it on gym.make(...) with the same "
                "settings and pass the batch of observations to predict()"
            )
        self._refuse_views(env)
        plane = base.spec_plane.name
        if plane not in self.planes:
            raise ValueError(f"controller {self.name!r} works on the {self.planes} plane(s), not on {plane!r}")
        if base.observation_mode != self.observation_mode:
            raise ValueError(
                f"controller {self.name!r} needs observation={self.observation_mode!r}; "
                f"the env was made with observation={base.observation_mode!r}"
            )
        self.plane = plane
        self.designed_for = DesignEnv.of(env)
        self.nominal_plant = base.nominal_plant
        self.control_period = float(base.control_period)
        self.max_bias_angle = float(base.max_bias_angle)
        self.state_names = base.spec_plane.state_names
        self.layout = base.observation_layout  # where each signal sits in the observation
        self.design = dict(design)
        self.batch_shape: tuple[int, ...] = ()  # () for one episode; (n,) in a vectorised batch
        self._design(**design)
        self._copies: list[Controller] = []
        self.reset()

    @abstractmethod
    def _design(self, **design: Any) -> None: ...

    @abstractmethod
    def _reset(self) -> None: ...

    @abstractmethod
    def _act(self, obs: np.ndarray) -> float: ...

    def _refuse_views(self, env) -> None:
        """ValueError for an env whose action or observation is not the raw env's (an RL or residual view): the policy
        would read features as physical signals and its bias angle (rad) as a normalised action."""
        base = env.unwrapped
        if _is_vector(base):  # a Sync/AsyncVectorEnv's first env (the native vector env has no view)
            if hasattr(base, "template") or not hasattr(base, "envs"):
                return
            env, base = base.envs[0], base.envs[0].unwrapped
        if env.action_space == base.action_space and env.observation_space == base.observation_space:
            return
        raw_ids = RAW_IDS.get(getattr(base.spec_plane, "name", ""), tuple(i for ids in RAW_IDS.values() for i in ids))
        raise ValueError(
            f"controller {self.name!r} drives a raw env ({', '.join(raw_ids)}; observation={self.observation_mode!r}), "
            f"whose action is the bias angle in rad and whose observation is physical; this env is a view of one "
            f"({type(env).__name__}: normalised action {env.action_space}, observation {env.observation_space}). Build "
            "it on the raw env"
        )

    def check_env(self, env) -> None:
        """ValueError unless `env` (single, or a vector env's vehicles) has the settings of the design (and is raw, no view)."""
        self._refuse_views(env)
        found = DesignEnv.of(env)
        if not self.designed_for.matches(found):
            raise ValueError(
                f"controller {self.name!r} was designed for {self.designed_for.describe()}; this env has "
                f"{found.describe()}. Build the controller on this env (make_controller(name, env))"
            )

    def reset(self, env=None) -> None:
        """Call at every episode start; with `env`, first check that it is the env of the design."""
        if env is not None:
            self.check_env(env)
        self._reset()

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Bias angle (rad) for one observation, shape (1,), float32."""
        obs = np.asarray(obs, dtype=float)
        if obs.shape != self.designed_for.observation_shape:
            raise ValueError(
                f"controller {self.name!r} was designed for {self.designed_for.describe()}, observation shape "
                f"{self.designed_for.observation_shape}; got an observation of shape {obs.shape} (another plane, "
                "observation mode or a batch: use predict() for batches)"
            )
        return np.array([self._act(checked_finite(self.name, obs))], dtype=np.float32)

    def batch(self, n: int) -> "BatchPolicy":
        """This design run on `n` episodes at once: `act((n, obs_dim) observations) -> (n,)` bias angles.

        Vectorised controllers step every episode as one array expression, others keep one copy per
        episode; either way each episode sees exactly what `act` would give it alone."""
        return BatchPolicy(self, n)

    def _reset_member(self, env, index: int) -> None:
        """Reset for episode `index` of a batch on the vector env `env` (oracles read its truth here)."""
        self._reset()

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style: a batch of observations (n_envs, obs_dim) -> (actions (n_envs, 1), None).

        One internal copy per env of the batch; `episode_start[i]` resets copy i.
        """
        obs = np.asarray(observation, dtype=float)
        batched = obs.ndim == 2
        obs = obs if batched else obs[None, :]
        n = obs.shape[0]
        while len(self._copies) < n:
            fresh = copy.copy(self)
            fresh._copies = []
            fresh._reset()
            self._copies.append(fresh)
        starts = np.zeros(n, dtype=bool) if episode_start is None else np.asarray(episode_start, dtype=bool).reshape(n)
        actions = np.empty((n, 1), dtype=np.float32)
        for i in range(n):
            if starts[i]:
                self._copies[i]._reset()
            actions[i] = self._copies[i].act(obs[i])
        return (actions if batched else actions[0]), None


def checked_batch_size(n) -> int:
    """The number of episodes of a batch, or ValueError naming the bad value and the valid range."""
    if int(n) != n or n < 1:
        raise ValueError(f"n={n!r} is not valid; a batch has an integer number of episodes >= 1")
    return int(n)


class BatchPolicy:
    """`n` independent episodes of one controller design (`Controller.batch`)."""

    def __init__(self, controller: Controller, n: int):
        self.controller, self.n = controller, checked_batch_size(n)
        self.observes = controller.observes
        if controller.vectorised:
            self._members = [copy.copy(controller)]
            self._members[0].batch_shape = (self.n,)
            # the copy's state is the single episode's (no batch axis): a reset now lets `act` run before `reset()`, as
            # the unvectorised copies (each reset at construction) do
            self._members[0]._reset()
        else:
            self._members = [copy.copy(controller) for _ in range(self.n)]
        for member in self._members:
            member._copies = []

    def reset(self, env=None) -> None:
        """Every episode starts; with a vector env `env`, first check it is the env of the design."""
        if env is not None:
            self.controller.check_env(env)
        if self.controller.vectorised:
            self._members[0]._reset()
            return
        for i, member in enumerate(self._members):
            member._reset_member(env, i) if env is not None else member._reset()

    def reset_where(self, mask) -> None:
        """The episodes `mask` (n,) start anew (as `reset()` without an env), the others keep their state.

        One copy per episode: the masked copies are reset. Vectorised: the masked columns get the state a
        fresh `_reset()` gives (the attributes `_reset` rebinds, each with a trailing batch axis);
        ValueError if one has no such axis (its episodes cannot restart apart)."""
        mask = np.asarray(mask)
        if mask.dtype != bool or mask.shape != (self.n,):
            raise ValueError(f"mask of dtype {mask.dtype} and shape {mask.shape} is not valid; it must be a bool array "
                             f"of shape ({self.n},)")
        if not self.controller.vectorised:
            for i in np.flatnonzero(mask):
                self._members[i]._reset()
            return
        member = self._members[0]
        fresh = copy.copy(member)
        fresh._reset()
        for name, value in vars(fresh).items():
            old = vars(member)[name]
            if value is old:
                continue  # not part of the episode state
            if not (isinstance(value, np.ndarray) and value.shape[-1:] == (self.n,) and np.shape(old) == value.shape):
                raise ValueError(f"controller {self.controller.name!r}: its state {name!r} has no batch axis of {self.n}; "
                                 "episodes of its batch cannot restart one by one")
            merged = np.array(old, copy=True)
            merged[..., mask] = value[..., mask]
            setattr(member, name, merged)

    def checked_observations(self, observations) -> np.ndarray:
        """float64 (n, obs_dim), or ValueError naming the shape the batch needs."""
        obs = np.asarray(observations, dtype=float)
        expected = (self.n, *self.controller.designed_for.observation_shape)
        if obs.shape != expected:
            raise ValueError(f"controller {self.controller.name!r} batch of {self.n}: observations must have shape "
                             f"{expected}; got {obs.shape}")
        return checked_finite(self.controller.name, obs)

    def act(self, observations) -> np.ndarray:
        """Bias angles (rad), shape (n,), float32 as `act` gives them, for observations of shape (n, obs_dim)."""
        obs = self.checked_observations(observations)
        if self.controller.vectorised:
            return np.broadcast_to(np.asarray(self._members[0]._act(obs.T), dtype=np.float32), (self.n,)).copy()
        return np.array([member._act(row) for member, row in zip(self._members, obs)], dtype=np.float32)
