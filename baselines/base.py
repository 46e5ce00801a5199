"""The controller protocol shared by thesis baselines and RL agents."""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np


class Controller(ABC):
    """A policy designed from an env's *nominal* parameters and control period only.

    Subclasses implement `_design(**design)`, `_reset()` and `_act(obs) -> float`. They read
    `self.nominal_plant`, `self.control_period`, `self.env_info` (never the randomised truth).
    """

    name: ClassVar[str]
    planes: ClassVar[tuple[str, ...]]  # "dive" and/or "yaw"
    observation_mode: ClassVar[str]  # what the policy needs: "output" or "state"
    observes: ClassVar[str]  # one line for reports: which signals it uses

    def __init__(self, env, **design: Any):
        base = env.unwrapped
        plane = base.spec_plane.name
        if plane not in self.planes:
            raise ValueError(f"controller {self.name!r} works on the {self.planes} plane(s), not on {plane!r}")
        if base.observation_mode != self.observation_mode:
            raise ValueError(
                f"controller {self.name!r} needs observation={self.observation_mode!r}; "
                f"the env was made with observation={base.observation_mode!r}"
            )
        self.plane = plane
        self.nominal_plant = base.nominal_plant
        self.control_period = float(base.control_period)
        self.max_bias_angle = float(base.max_bias_angle)
        self.state_names = base.spec_plane.state_names
        self.design = dict(design)
        self._design(**design)
        self._copies: list[Controller] = []
        self.reset()

    @abstractmethod
    def _design(self, **design: Any) -> None: ...

    @abstractmethod
    def _reset(self) -> None: ...

    @abstractmethod
    def _act(self, obs: np.ndarray) -> float: ...

    def reset(self) -> None:
        """Call at every episode start."""
        self._reset()

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Bias angle (rad) for one observation, shape (1,), float32."""
        return np.array([self._act(np.asarray(obs, dtype=float))], dtype=np.float32)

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
