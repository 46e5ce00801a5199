"""Training on the realistic track's randomisation: a nominal share of the vehicles, and a frame stack.

`training_env(env_id, n_envs, seed, env_kwargs, nominal_share, n_stack)` is the VecEnv an
agents.trial trains on:

- `nominal_share` > 0 (a realistic RL id, ``BAUVDiveRealisticRL-v0`` / ``BAUVYawRealisticRL-v0``):
  the first ``round(nominal_share * n_envs)`` vehicles run the nominal id (``BAUVDiveRL-v0`` ...)
  and the rest the realistic one, side by side in one :class:`MixedVecEnv` (vehicle i seeded
  ``seed + i`` as in one BAUVVecEnv). The nominal ids have an ideal actuator and no applied angle
  to observe, so both parts drop it: the realistic part needs ``observe_applied=False`` in
  `env_kwargs` (checked), and the model then sees the same features on both.
- `fin_frequencies` (e.g. (6, 8), the realistic track's): the vehicles split equally over them, the
  nominal share within each.
- `n_stack` > 1: SB3's ``VecFrameStack`` over the last `n_stack` agent-step observations (oldest
  first, zeros before the episode's first), for the noisy, delayed output. `FrameStack` replays it
  at evaluation (agents.load_policy).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

# the nominal RL id of each realistic one
NOMINAL_OF = {"BAUVDiveRealisticRL-v0": "BAUVDiveRL-v0", "BAUVYawRealisticRL-v0": "BAUVYawRL-v0"}


def check_mix(env_id: str, env_kwargs: dict[str, Any], nominal_share: float, n_envs: int, n_stack: int,
              fin_frequencies: tuple[float, ...] = ()) -> None:
    """ValueError naming the first bad setting (agents.trial.check_spec)."""
    if int(n_stack) != n_stack or not 1 <= n_stack <= 64:
        raise ValueError(f"n_stack={n_stack!r} is not valid; it must be an integer in [1, 64] (1: no frame stack)")
    parts(env_id, n_envs, env_kwargs, nominal_share, fin_frequencies)


def parts(env_id: str, n_envs: int, env_kwargs: dict[str, Any], nominal_share: float = 0.0,
          fin_frequencies: tuple[float, ...] = ()) -> list[tuple[str, int, dict[str, Any]]]:
    """(RL id, vehicles, kwargs) of each part of the mix, in vehicle order: per fin frequency (an equal
    share of the vehicles each; none given: the env's own), its nominal vehicles, then its realistic ones.
    ValueError naming the first bad setting."""
    if not 0.0 <= nominal_share < 1.0:
        raise ValueError(f"nominal_share={nominal_share!r} is not valid; it must lie in [0, 1) (0: no nominal vehicles)")
    freqs = [None] if not fin_frequencies else [float(f) for f in fin_frequencies]
    if fin_frequencies and "fin_frequency" in env_kwargs:
        raise ValueError("give the fin frequency in fin_frequencies or in env_kwargs, not both")
    if n_envs % len(freqs):
        raise ValueError(f"n_envs={n_envs} does not split into {len(freqs)} equal fin-frequency groups ({fin_frequencies})")
    if nominal_share > 0.0:
        if env_id not in NOMINAL_OF:
            raise ValueError(f"nominal_share={nominal_share} needs a realistic RL id ({sorted(NOMINAL_OF)}); got env_id={env_id!r}")
        if env_kwargs.get("observe_applied", None) is not False:
            raise ValueError(f"nominal_share={nominal_share} needs env_kwargs observe_applied=False: the nominal id "
                             f"{NOMINAL_OF[env_id]!r} has an ideal actuator, no applied angle to observe")
    per = n_envs // len(freqs)
    n_nominal = round(nominal_share * per)
    if nominal_share > 0.0 and not 1 <= n_nominal < per:
        raise ValueError(f"nominal_share={nominal_share} of {per} vehicles a fin frequency gives {n_nominal} nominal "
                         f"vehicles; it must give between 1 and {per - 1}")
    nominal_kwargs = {k: v for k, v in env_kwargs.items() if k != "observe_applied"}
    out = []
    for f in freqs:
        extra = {} if f is None else {"fin_frequency": f}
        if n_nominal:
            out.append((NOMINAL_OF[env_id], n_nominal, {**nominal_kwargs, **extra}))
        out.append((env_id, per - n_nominal, {**env_kwargs, **extra}))
    return out


def training_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any], nominal_share: float = 0.0,
                 n_stack: int = 1, fin_frequencies: tuple[float, ...] = ()):
    """The VecEnv of the module docstring, with ``VecMonitor`` (under the frame stack)."""
    from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor

    from bauv_gym.sb3 import BAUVVecEnv

    check_mix(env_id, env_kwargs, nominal_share, n_envs, n_stack, fin_frequencies)
    mix = parts(env_id, n_envs, env_kwargs, nominal_share, fin_frequencies)
    if len(mix) > 1:
        venv = MixedVecEnv([BAUVVecEnv(i, num_envs=n, **kw) for i, n, kw in mix])
        venv.seed(seed)
    else:
        venv = BAUVVecEnv(mix[0][0], num_envs=n_envs, seed=seed, **mix[0][2])
    venv = VecMonitor(venv)
    return VecFrameStack(venv, n_stack) if n_stack > 1 else venv


class MixedVecEnv(VecEnv):
    """Concatenation of VecEnvs with one observation and action space: the vehicles of parts[0], then parts[1], ..."""

    def __init__(self, parts: list):
        shapes = {(p.observation_space.shape, p.action_space.shape) for p in parts}
        if len(shapes) != 1:
            raise ValueError(f"MixedVecEnv: the parts' (observation, action) shapes differ: {sorted(shapes)}")
        self.parts = parts
        self._bounds = np.cumsum([0] + [p.num_envs for p in parts])
        super().__init__(int(self._bounds[-1]), parts[0].observation_space, parts[0].action_space)

    def _slices(self):
        return [slice(int(a), int(b)) for a, b in zip(self._bounds[:-1], self._bounds[1:])]

    def seed(self, seed: int | None = None):
        """Vehicle i of the whole gets seed + i, as in one VecEnv."""
        return sum((p.seed(None if seed is None else seed + int(a)) for p, a in zip(self.parts, self._bounds)), [])

    def reset(self):
        return np.concatenate([p.reset() for p in self.parts])

    def step_async(self, actions) -> None:
        for p, s in zip(self.parts, self._slices()):
            p.step_async(np.asarray(actions)[s])

    def step_wait(self):
        results = [p.step_wait() for p in self.parts]
        return (np.concatenate([r[0] for r in results]), np.concatenate([r[1] for r in results]),
                np.concatenate([r[2] for r in results]), sum((list(r[3]) for r in results), []))

    def close(self) -> None:
        for p in self.parts:
            p.close()

    def _each(self, indices, call):
        out = []
        for i in self._get_indices(indices):
            part = int(np.searchsorted(self._bounds, i, side="right")) - 1
            out.extend(call(self.parts[part], [i - int(self._bounds[part])]))
        return out

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return self._each(indices, lambda p, j: p.get_attr(attr_name, j))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        self._each(indices, lambda p, j: p.set_attr(attr_name, value, j) or [])

    def env_method(self, method_name: str, *args: Any, indices=None, **kwargs: Any) -> list[Any]:
        return self._each(indices, lambda p, j: p.env_method(method_name, *args, indices=j, **kwargs))

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return self._each(indices, lambda p, j: p.env_is_wrapped(wrapper_class, j))

    def get_images(self):
        return sum((list(p.get_images()) for p in self.parts), [])


class FrameStack:
    """SB3's VecFrameStack over 1-D observations, for a batch of episodes at evaluation: the last
    `n_stack` observations side by side, oldest first, zeros before the episode's first."""

    def __init__(self, n_stack: int):
        self.n_stack = int(n_stack)
        self.stacked: np.ndarray | None = None

    def reset(self) -> None:
        self.stacked = None

    def push(self, x: np.ndarray) -> np.ndarray:
        """Stacked observation(s) after `x` ((features,) or (n, features))."""
        x = np.asarray(x)
        if self.n_stack == 1:
            return x
        d = x.shape[-1]
        if self.stacked is None:
            self.stacked = np.zeros((*x.shape[:-1], d * self.n_stack), dtype=x.dtype)
        self.stacked = np.roll(self.stacked, -d, axis=-1)
        self.stacked[..., -d:] = x
        return self.stacked.copy()
