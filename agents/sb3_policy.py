"""Any saved SB3 model (PPO, SAC, TD3, A2C, RecurrentPPO, ...) as a controller on the raw env.

A model trained on an RL id (``BAUVDiveRL-v0`` ...) saw :class:`bauv_gym.wrappers.RLWrapper`'s view;
:class:`SB3Policy` applies that same view (features with the error integral, action scale, action
repeat, and observation statistics when the run normalised them) on the raw env underneath, so the
benchmark's evaluator (`bauv_gym.evaluation.run_episode`) scores it on the raw env's reward, seeds
and draws like every baseline. A model trained on a residual id (``BAUVDiveResidualRL-v0`` ...,
bauv_gym.residual) also runs the view's base controller at every control step and adds its
correction to the base's bias angle. A model trained on a raw id sees the raw observation and commands
the bias angle directly.

Where the env id comes from (:func:`trained_env`): ``--env-id``, else the run's own record beside
the zip (RL Zoo's ``<run>/<env_id>/args.yml``, or ``agents.tune``'s ``trial.json``).
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from baselines.base import Controller

ALGORITHMS = ("ppo", "a2c", "sac", "td3", "ddpg", "tqc", "trpo", "ars", "crossq", "ppo_lstm")


@dataclass(frozen=True)
class TrainedEnv:
    """The env a model was trained on, as its run recorded it."""

    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    algo: str | None = None  # None: read from the zip (`algorithm_of`)
    vecnormalize: str | None = None  # VecNormalize statistics saved with the run (observations normalised)
    source: str = "--env-id"
    n_stack: int = 1  # frames the model saw side by side (VecFrameStack; agents.realistic)


def algorithm_class(algo: str):
    """The SB3 (or sb3-contrib) class of an RL Zoo algorithm name."""
    import stable_baselines3 as sb3

    core = {"ppo": sb3.PPO, "a2c": sb3.A2C, "sac": sb3.SAC, "td3": sb3.TD3, "ddpg": sb3.DDPG}
    if algo in core:
        return core[algo]
    contrib = {"tqc": "TQC", "trpo": "TRPO", "ars": "ARS", "crossq": "CrossQ", "ppo_lstm": "RecurrentPPO"}
    if algo not in contrib:
        raise ValueError(f"algo={algo!r} is not valid; choose one of {ALGORITHMS}")
    import sb3_contrib

    return getattr(sb3_contrib, contrib[algo])


def policy_name(algo: str) -> str:
    """SB3's name of the MLP policy of `algo` (RecurrentPPO's has an LSTM)."""
    return "MlpLstmPolicy" if algo == "ppo_lstm" else "MlpPolicy"


def algorithm_of(model_path: str) -> str:
    """The algorithm of a saved SB3 zip, from the policy class and settings it recorded."""
    try:
        with zipfile.ZipFile(model_path) as archive:
            data = json.loads(archive.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as err:
        raise ValueError(f"{model_path!r} is not a stable-baselines3 model zip: {err!r}") from None
    module = str(data.get("policy_class", {}).get("__module__", ""))
    for name in ("sac", "td3", "tqc", "crossq", "ars"):  # DDPG saves TD3's policy: "td3" (it loads as TD3)
        if f".{name}." in module:
            return name
    if "recurrent" in module:
        return "ppo_lstm"
    if "clip_range" in data:
        return "ppo"
    if "target_kl" in data and "cg_max_steps" in data:
        return "trpo"
    if "n_steps" in data:
        return "a2c"
    raise ValueError(f"{model_path!r}: cannot tell its algorithm (policy module {module!r}); pass --algo")


def trained_env(model_path: str, env_id: str | None = None) -> TrainedEnv | None:
    """The recorded env of a model (see the module docstring), or `env_id` if given; None if neither."""
    folder = os.path.dirname(os.path.abspath(model_path))
    trial = os.path.join(folder, "trial.json")
    if os.path.isfile(trial):
        with open(trial) as fh:
            record = json.load(fh)
        recorded = TrainedEnv(record["env_id"], dict(record.get("env_kwargs", {})), record.get("algo"), source=trial,
                              n_stack=int(record.get("n_stack", 1)))
    else:
        recorded = _zoo_record(folder, model_path)
    if env_id is None:
        return recorded
    if recorded is not None and recorded.env_id != env_id:
        raise ValueError(f"--env-id {env_id!r} differs from {recorded.env_id!r}, which {recorded.source!r} records "
                         "as the env the model was trained on")
    return recorded if recorded is not None else TrainedEnv(env_id)


def _zoo_record(folder: str, model_path: str) -> TrainedEnv | None:
    """RL Zoo's run folder: `<run>/<env_id>.zip` (or best_model.zip) with `<run>/<env_id>/args.yml`."""
    candidates = [d for d in sorted(os.listdir(folder)) if os.path.isfile(os.path.join(folder, d, "args.yml"))]
    stem = os.path.splitext(os.path.basename(model_path))[0]
    if stem in candidates:
        candidates = [stem]
    if len(candidates) != 1:
        return None
    import yaml

    params = os.path.join(folder, candidates[0])
    with open(os.path.join(params, "args.yml")) as fh:
        args = dict(yaml.load(fh, Loader=yaml.UnsafeLoader))  # RL Zoo writes OrderedDicts; its own reader does the same
    config = {}
    if os.path.isfile(os.path.join(params, "config.yml")):
        with open(os.path.join(params, "config.yml")) as fh:
            config = dict(yaml.load(fh, Loader=yaml.UnsafeLoader))
    stats = os.path.join(params, "vecnormalize.pkl")
    normalized = bool(config.get("normalize")) and os.path.isfile(stats)
    return TrainedEnv(args["env"], dict(args.get("env_kwargs") or {}), args.get("algo"),
                      stats if normalized else None, source=os.path.join(params, "args.yml"))


def make_eval_env(trained: TrainedEnv, **overrides: Any):
    """(raw env, RL view settings or None): the raw env under the id the model was trained on, with
    the run's env kwargs and `overrides` (e.g. ``fin_frequency``, ``fin_uncertainty``)."""
    import gymnasium as gym

    import bauv_gym  # noqa: F401

    made = gym.make(trained.env_id, **{**trained.env_kwargs, **overrides})
    raw = made.unwrapped
    try:
        config = made.get_wrapper_attr("config")
    except AttributeError:
        config = None  # a raw id: the model acts on the raw observation
    return raw, config


class SB3Policy(Controller):
    """A saved SB3 model acting on the raw env through the RL view it was trained with (`config`);
    `config=None`: the raw observation in, the bias angle (rad) out."""

    name = "sb3"
    planes = ("dive", "yaw")
    observation_mode = "state"
    observes = "the RL view of bauv_gym.wrappers (error, its integral, plant state, reference, fin phase)"

    def __init__(self, env, model_path: str, config=None, algo: str | None = None, vecnormalize: str | None = None,
                 n_stack: int = 1):
        if config is None:  # a raw id: whatever observation the env was made with
            self.observation_mode = env.unwrapped.observation_mode
        self._residual = residual_design(env, config)
        super().__init__(env, model_path=model_path, config=config, algo=algo, vecnormalize=vecnormalize, n_stack=n_stack)

    def _design(self, model_path: str, config, algo: str | None, vecnormalize: str | None, n_stack: int = 1) -> None:
        from bauv_gym.wrappers import feature_spec

        if not os.path.isfile(model_path):
            raise ValueError(f"model_path={model_path!r} does not exist")
        self.algo = algo or algorithm_of(model_path)
        self.model = algorithm_class(self.algo).load(model_path, device="cpu")
        self.config = config
        self.spec = feature_spec(self.plane, config)
        self.obs_rms = None
        self.n_stack = int(n_stack)
        self._replay = self._new_replay()  # _reset makes each episode's; this one sizes the features
        if vecnormalize:
            import pickle

            with open(vecnormalize, "rb") as fh:
                stats = pickle.load(fh)
            if stats.norm_obs:
                self.obs_rms, self.clip_obs, self.epsilon = stats.obs_rms, stats.clip_obs, stats.epsilon
        expected = self.model.observation_space.shape
        size = self._frame(np.zeros(self.designed_for.observation_shape, dtype=np.float32)).shape
        size = (size[0] * self.n_stack,)
        if tuple(expected) != tuple(size):
            raise ValueError(f"{model_path!r} expects observations of shape {tuple(expected)}; this env gives {tuple(size)} "
                             "(another env id or RL settings than the model was trained with?)")

    def _new_replay(self) -> "ViewReplay | None":
        if self.config is None:
            return None
        return ViewReplay(self.config, self.spec, self.control_period, self.n_stack, self._residual, (), self._normalised)

    def _reset(self) -> None:
        self._count = 0  # raw ids: the control steps so far
        self._lstm_state = None
        self._replay = self._new_replay()  # a fresh one: batch copies (copy.copy) must not share it

    def _normalised(self, x: np.ndarray) -> np.ndarray:
        """Features as the run's VecNormalize saw them (unchanged when it did not normalise observations)."""
        if self.obs_rms is None:
            return x
        x = np.clip((x - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon), -self.clip_obs, self.clip_obs)
        return x.astype(np.float32)

    def _frame(self, obs: np.ndarray) -> np.ndarray:
        """One frame of what the model sees for raw observation `obs` (at design time: sizes the input)."""
        x = np.asarray(obs, dtype=np.float32)
        return self._normalised(x if self._replay is None else self._replay.features(x))

    def _predict(self, x: np.ndarray, first: bool) -> np.ndarray:
        """model.predict of one (stacked) observation, deterministic, carrying a recurrent policy's state."""
        action, self._lstm_state = self.model.predict(x, state=self._lstm_state, episode_start=np.array([first]),
                                                      deterministic=True)
        return np.asarray(action).reshape(-1)[:1]

    def _act(self, obs: np.ndarray) -> float:
        if self._replay is None:
            action = self._predict(self._normalised(np.asarray(obs, dtype=np.float32)), self._count == 0)
            self._count += 1
            return float(action[0])
        replay = self._replay
        # float32, as the wrapper sees the raw env's observation
        return float(replay.step(np.asarray(obs, dtype=np.float32), lambda x: self._predict(x, replay.count == 0)))


class ViewReplay:
    """The schedule of an RL view (`config`: bauv_gym.wrappers.RLConfig or bauv_gym.residual.ResidualConfig)
    replayed on the raw env, for one episode (`shape` ()) or a batch (`shape` (n,)): the error integral
    after every control step, the residual base's angle at every control step, and every `repeat`
    steps the features (`prepare`d, e.g. normalised), stacked over `n_stack` agent steps, given to
    `actor` for the action. Used by SB3Policy (model.predict) and agents.seeds.RLViewPolicy (a
    float64 actor)."""

    def __init__(self, config, spec, control_period: float, n_stack: int, base_design, shape: tuple = (), prepare=None):
        from .realistic import FrameStack

        self.config, self.spec, self.control_period, self.shape = config, spec, control_period, tuple(shape)
        self.prepare = prepare
        self.count = 0  # control steps so far
        self.integral = np.zeros(self.shape, dtype=np.float32)
        self.frames = FrameStack(n_stack)  # SB3's VecFrameStack over the agent steps (agents.realistic)
        self.base = residual_base(base_design, config, self.shape[0] if self.shape else 1)
        self.action = None  # (*shape, 1): the agent's last action
        self.beta = np.zeros(self.shape, dtype=np.float32)  # its bias angle (rad)

    def features(self, x: np.ndarray) -> np.ndarray:
        """The view's features (*shape, m) of raw float32 observations `x` (*shape, obs_dim) (without `prepare`)."""
        from bauv_gym.residual import residual_features
        from bauv_gym.wrappers import rl_features

        features = rl_features(x, self.integral, self.spec, self.config.applied_scale)
        if self.base is not None:
            features = residual_features(features, self.base.beta.reshape(self.shape), self.config)
        return features

    def step(self, x: np.ndarray, actor):
        """The bias angle(s) (rad, `shape`) for raw float32 observations `x` (*shape, obs_dim); `actor` maps
        the stacked features (*shape, m * n_stack) to actions (*shape, 1) (clipped to [-1, 1] here)."""
        from bauv_gym.wrappers import bias_angle, integrate_error

        if self.count > 0:  # RLWrapper integrates the error after every control step
            self.integral = integrate_error(self.integral, x, self.control_period, self.spec)
        if self.base is not None:  # the residual view's base: its angle for this control step
            self.base.advance(x.reshape(-1, x.shape[-1]))
        if self.count % self.config.repeat == 0:
            features = self.features(x)
            self.action = actor(self.frames.push(features if self.prepare is None else self.prepare(features)))
            self.beta = bias_angle(self.action[..., 0], self.config.bias_limit)
        self.count += 1
        if self.base is None:
            return self.beta
        return self.base.angle(self.action.reshape(-1, 1))[:, 0].reshape(self.shape)


def residual_design(env, config):
    """The base controller of a residual view's `config` designed on `env` (bauv_gym.residual), else None."""
    from bauv_gym.residual import ResidualConfig, base_controller

    return base_controller(env.unwrapped, config) if isinstance(config, ResidualConfig) else None


def residual_base(design, config, n: int):
    """A fresh bauv_gym.residual.BaseController of `design` on `n` episodes (None without a residual view)."""
    from bauv_gym.residual import BaseController

    if design is None:
        return None
    base = BaseController(design, config, n)
    base.reset()
    return base
