"""A stable-baselines3 ``VecEnv`` over the native vector env: N vehicles as arrays, one process.

    from stable_baselines3 import PPO
    from bauv_gym.sb3 import BAUVVecEnv

    venv = BAUVVecEnv("BAUVDiveRL-v0", num_envs=64, seed=0)
    model = PPO("MlpPolicy", venv).learn(1_000_000)

It is the RL view of :mod:`bauv_gym.wrappers` (normalised action, features, action repeat,
learner reward), applied batched through the same pure functions as :class:`~bauv_gym.wrappers.RLWrapper`,
so it equals ``DummyVecEnv([lambda: gym.make(env_id) ...])`` given the same seeds and actions
(tests/test_sb3_vecenv.py), at a fraction of the cost.

Semantics, as SB3's own VecEnvs:

- Same-step autoreset: an env whose episode ends returns ``done=True`` with its new episode's first
  observation; the last one is in ``infos[i]["terminal_observation"]``, and
  ``infos[i]["TimeLimit.truncated"]`` tells truncation from termination. (The native vector env
  resets on the *next* step; this class resets ended vehicles at once with its ``reset_mask``.)
- Action repeat: a vehicle whose episode ends within the repeat is not stepped again in that
  agent step, as the single wrapper stops there.
- Infos: a list of dicts. Only an ended env's dict is filled (the raw env's info of its last
  control step, ``env_reward``, ``env_steps``, the two keys above); the others are empty, so the
  per-step cost does not grow with the info. ``last_infos`` holds the raw vector env's info (dict of
  arrays) of the last control step for every vehicle. Wrap in ``VecMonitor`` for episode statistics.
- Cost: the vector env's info dict is built only for a control step that ends an episode, and the
  last; a plain id's action is checked once a repeat; a vehicle whose episode ends within the repeat
  is held (the vector env's `hold`: not drawn again) until the agent step ends, and ended vehicles
  restart, each episode drawn once, in one batched call that observes only them.
- Seeding: ``seed(s)`` then ``reset()`` seeds vehicle i with ``s + i``, as ``DummyVecEnv``.

Residual ids (``BAUVDiveResidualRL-v0`` ..., :mod:`bauv_gym.residual`) work the same way; their base
controller runs as one batch of N, each control step, and ended vehicles restart their columns of it.

Needs stable-baselines3 (``pip install bauv_gym[rl]``); ``import bauv_gym`` does not import this module.
"""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator
from stable_baselines3.common.vec_env import VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from .residual import BaseController, ResidualEntryPoint, base_controller, residual_features, residual_observation_space
from .vector import RESET_MASK, BAUVDiveVectorEnv, BAUVVectorEnv, BAUVYawVectorEnv
from .wrappers import (
    RLConfig,
    bias_angle,
    feature_spec,
    integrate_error,
    learner_reward,
    make_rl_env,
    observation_space,
    rl_features,
    split_kwargs,
)

_VECTOR_CLASSES = {"dive": BAUVDiveVectorEnv, "yaw": BAUVYawVectorEnv}
# get_attr: the episode values of each vehicle (the single env's attribute of the same name), from the vector env
_PER_VEHICLE = {
    "target": lambda venv: [float(v) for v in venv._target],
    "fin_scale": lambda venv: list(venv._fin_scale),
    "state": lambda venv: list(venv.state),
    "time": lambda venv: [float(v) for v in venv.time],
    "true_plant": lambda venv: list(venv.true_plants),
    "true_disturbance": lambda venv: list(venv.true_disturbances),
}
# the single env's other values that its reset or step changes: the never-stepped template's would mislead
_EPISODE_ATTRS = ("np_random", "np_random_seed", "applied_bias_angle", "_x", "_step_index", "_true_plant", "_true_fins",
                  "_loads", "_actuator", "_noise", "_current", "_clipped_actions", "_episode_realism", "_has_reset")


def residual_entry_point(env_id: str) -> ResidualEntryPoint | None:
    """The entry point of a residual RL id (bauv_gym.residual), else None. Loaded as gym.make loads it: the
    registered ids' lives with the base controllers (baselines.residual_envs), which this package does not import."""
    entry = gym.spec(env_id).entry_point
    creator = load_env_creator(entry) if isinstance(entry, str) else entry
    return creator if isinstance(creator, ResidualEntryPoint) else None


def is_residual_id(env_id: str) -> bool:
    """Whether `env_id` is a residual RL id (bauv_gym.residual)."""
    return residual_entry_point(env_id) is not None


def rl_id_kwargs(env_id: str, kwargs: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """(plane, merged kwargs) of a registered ``*RL-v0`` id called with `kwargs`."""
    spec = gym.spec(env_id)
    if spec.entry_point not in ("bauv_gym.wrappers:make_rl_env", make_rl_env) and not is_residual_id(env_id):
        raise ValueError(f"env_id={env_id!r} is not an RL id of bauv_gym (its entry point is {spec.entry_point!r}); "
                         "use BAUVDiveRL-v0, BAUVYawRL-v0 or a realistic variant")
    merged = {**spec.kwargs, **kwargs}
    return merged.pop("plane"), merged


class BAUVVecEnv(VecEnv):
    """SB3 VecEnv of `num_envs` vehicles of an RL id (``BAUVDiveRL-v0``, ...) or a residual RL id
    (``BAUVDiveResidualRL-v0``, ...: the base controller runs as one batch, `base`); `kwargs` as
    ``gym.make(env_id, **kwargs)``.

    `seed`: seeds the first reset (vehicle i gets seed + i); SB3 algorithms given `seed=` reseed it.
    """

    def __init__(self, env_id: str = "BAUVDiveRL-v0", num_envs: int = 64, seed: int | None = None, **kwargs: Any):
        plane, merged = rl_id_kwargs(env_id, kwargs)
        residual = residual_entry_point(env_id)
        config, env_kwargs = (residual.split if residual else split_kwargs)(plane, merged)
        self.vector_env: BAUVVectorEnv = _VECTOR_CLASSES[plane](num_envs=num_envs, **env_kwargs)
        template = self.vector_env.template
        self.env_id = env_id
        self.config: RLConfig = config.checked(template)
        self.spec_features = feature_spec(plane, self.config)
        self.reward_params = self.config.reward_params(template)
        self.dt = template.control_period
        self.render_mode = None
        space = (residual_observation_space(self.spec_features, self.config) if residual
                 else observation_space(self.spec_features, self.config.applied_scale))
        super().__init__(int(num_envs), space, gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32))
        n = self.num_envs
        self.base = BaseController(base_controller(template, self.config), self.config, n) if residual else None  # residual ids: one batch of N
        self._error_integral = np.zeros(n, dtype=np.float32)
        self._raw_obs: np.ndarray | None = None
        self._actions = np.zeros((n, 1), dtype=np.float32)
        self.last_infos: dict[str, Any] = {}
        if seed is not None:
            self.seed(seed)

    # ----- the RL view, batched --------------------------------------------------------
    def _features(self, raw_obs: np.ndarray, error_integral: np.ndarray, base_beta: np.ndarray | None = None) -> np.ndarray:
        """The RL view's features; residual ids append `base_beta` (default: the base's next angle)."""
        features = rl_features(raw_obs, error_integral, self.spec_features, self.config.applied_scale)
        if self.base is None:
            return features
        return residual_features(features, self.base.beta if base_beta is None else base_beta, self.config)

    def _command(self) -> np.ndarray:
        """The agents' actions as the repeat's command: the bias angle, or (residual ids) the correction action."""
        actions = self._actions.reshape(self.num_envs, -1)[:, :1]
        if self.base is None:
            return bias_angle(actions, self.config.bias_limit)
        return np.asarray(actions, dtype=np.float64)

    def reset(self) -> np.ndarray:
        seeds = self._seeds
        seed = None if all(s is None for s in seeds) else list(seeds)
        # each vehicle its own options dict, as DummyVecEnv: one masked reset per distinct dict (a vehicle's seed and draws
        # are its own, so the grouping does not change them)
        groups: dict[str, list[int]] = {}
        for i, opts in enumerate(self._options):
            groups.setdefault(repr(sorted((k, np.asarray(v).tolist()) for k, v in (opts or {}).items())), []).append(i)
        for indices in groups.values():
            options = dict(self._options[indices[0]] or {})
            if len(groups) > 1:
                options[RESET_MASK] = np.isin(np.arange(self.num_envs), indices)
            raw_obs, info = self.vector_env.reset(seed=seed, options=options or None)
        self._reset_seeds()
        self._reset_options()
        self._raw_obs = raw_obs
        self._error_integral[:] = 0.0
        self.last_infos = info
        self.reset_infos = [{} for _ in range(self.num_envs)]
        if self.base is not None:
            self.base.reset(raw_obs)
        return self._features(raw_obs, self._error_integral)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._raw_obs is None:
            raise RuntimeError("call reset() before step()")
        venv, n, repeat = self.vector_env, self.num_envs, self.config.repeat
        base = self.base
        command = self._command()
        end_beta = np.zeros(n, dtype=np.float32)  # residual ids: the base's angle at each ended vehicle's last step
        env_reward = np.zeros(n)
        env_steps = np.full(n, repeat, dtype=np.int64)  # control steps taken: the repeat, or up to the episode's end
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        active, all_active = np.ones(n, dtype=bool), True
        raw_obs = self._raw_obs
        ended_infos: dict[int, dict[str, Any]] = {}
        held = None if base is not None else venv._checked(command)  # plain ids: the repeat's one angle, checked once
        for j in range(repeat):
            # the info as rows: its dict (vector env `_infos`) is built only for a control step that ends an episode, and the
            # last; vehicles whose episode ended earlier in this repeat are held (not drawn again: restarted below, once)
            commands = held if held is not None else venv._checked(base.angle(command))  # residual ids: the base's angle now
            obs, reward, term, trunc, rows = venv._step_commands(commands, None if all_active else ~active)
            info = None
            if all_active:
                env_reward += reward
                self._error_integral = integrate_error(self._error_integral, obs, self.dt, self.spec_features)
                raw_obs = obs
                ended = term | trunc
            else:  # vehicles whose episode ended earlier in this repeat are not part of this step
                env_reward[active] += reward[active]
                self._error_integral[active] = integrate_error(self._error_integral[active], obs[active], self.dt, self.spec_features)
                raw_obs = np.where(active[:, None], obs, raw_obs)
                ended = active & (term | trunc)
            if ended.any():
                info = venv._infos(rows)
                terminated |= ended & term
                truncated |= ended & trunc
                env_steps[ended] = j + 1
                for i in np.flatnonzero(ended):
                    ended_infos[int(i)] = {k: v[i] for k, v in info.items() if not k.startswith("_")}
                if base is not None:
                    end_beta[ended] = base.beta[ended]
                active &= ~ended
                all_active = False
                if not active.any():
                    break
            if base is not None and j < repeat - 1:  # the next control step's base angle (ended vehicles restart below)
                base.advance(obs)
        self.last_infos = venv._infos(rows) if info is None else info
        rewards = learner_reward(env_reward, env_steps, terminated, self.reward_params).astype(np.float32)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(n)]
        if not dones.any():
            if base is not None:
                base.advance(raw_obs)
            features = self._features(raw_obs, self._error_integral)
        else:
            ended = np.flatnonzero(dones)
            first_obs = self._restart(ended)
            if base is None:  # the ended vehicles' last and first features in one call
                both = self._features(np.concatenate([raw_obs, first_obs[ended]]),
                                      np.concatenate([self._error_integral, np.zeros(len(ended), dtype=np.float32)]))
                last, first = both[:n], both[n:]
            else:
                last = self._features(raw_obs, self._error_integral, end_beta)
            for i in ended:
                infos[i] = dict(ended_infos[int(i)], env_reward=float(env_reward[i]), env_steps=int(env_steps[i]),
                                terminal_observation=last[i].copy())
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            raw_obs = np.where(dones[:, None], first_obs, raw_obs)
            self._error_integral[dones] = 0.0
            if base is None:
                features = last
                features[dones] = first
            else:  # every vehicle's next base angle is in its observation
                base.restart(dones, raw_obs)
                features = self._features(raw_obs, self._error_integral)
        self._raw_obs = raw_obs
        return features, rewards, dones, infos

    def _restart(self, ended: np.ndarray) -> np.ndarray:
        """New episodes for vehicles `ended` (indices): (N, d) raw observations whose rows `ended` are their first ones."""
        venv = self.vector_env
        venv._restart(ended, [None] * self.num_envs, {})
        first_obs = np.empty((self.num_envs,) + venv.single_observation_space.shape, dtype=np.float32)
        venv._observe(first_obs, ended)
        return first_obs

    # ----- the rest of the VecEnv API ------------------------------------------------------
    def close(self) -> None:
        self.vector_env.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """An attribute of the RL view (`config`, `dt`, `render_mode`), a vehicle's episode value (`_PER_VEHICLE`), or a
        setting of the vector env's template env (the same for every vehicle), per index. AttributeError for the template's
        other per-episode values: the template is never reset, so its values are no vehicle's."""
        indices = self._get_indices(indices)
        if attr_name in _PER_VEHICLE:
            values = _PER_VEHICLE[attr_name](self.vector_env)
            return [values[i] for i in indices]
        if attr_name in _EPISODE_ATTRS:
            raise AttributeError(f"BAUVVecEnv has no per-vehicle {attr_name!r}; per-vehicle attributes are {sorted(_PER_VEHICLE)} "
                                 "(and `vector_env` holds the vehicles' state)")
        if attr_name in ("config", "dt", "render_mode", "spec_features", "reward_params", "base"):
            value = getattr(self, attr_name)
        else:
            value = getattr(self.vector_env.template, attr_name)
        return [value for _ in indices]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError("BAUVVecEnv: the vehicles share one configuration; make a new BAUVVecEnv instead of set_attr")

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list[Any]:
        raise AttributeError(f"BAUVVecEnv has no per-vehicle env to call {method_name!r} on; see `vector_env`")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]


def make_vec_env(env_id: str = "BAUVDiveRL-v0", n_envs: int = 64, seed: int | None = None, monitor: bool = True, **kwargs: Any) -> VecEnv:
    """:class:`BAUVVecEnv`, wrapped in ``VecMonitor`` (episode return and length in the infos, as
    ``stable_baselines3.common.env_util.make_vec_env`` gives with ``Monitor``) unless `monitor=False`."""
    venv = BAUVVecEnv(env_id, num_envs=n_envs, seed=seed, **kwargs)
    return VecMonitor(venv) if monitor else venv
