"""Any saved SB3 model (PPO, SAC, TD3, A2C, RecurrentPPO, ...) as a controller on the raw env: `load_policy`.

A model trained on an RL id (``BAUVDiveRL-v0`` ...) saw :class:`bauv_gym.wrappers.RLWrapper`'s view;
:class:`TrainedPolicy` replays that view (features with the error integral, action scale, action repeat,
frame stack, and observation statistics when the run normalised them) on the raw env underneath, so the
benchmark's evaluator (`bauv_gym.evaluation.run_episode` / `run_episodes`) scores it on the raw env's
reward, seeds and draws like every baseline. A model trained on a residual id (``BAUVDiveResidualRL-v0``
..., bauv_gym.residual) also runs the view's base controller at every control step and adds its
correction to the base's bias angle. A model of a raw id sees the raw observation and commands the bias
angle directly.

The view comes from the run's own record beside the zip (:func:`trained_env`): agents.train's
``train.json``, agents.tune's ``trial.json``, RL Zoo's ``<run>/<env_id>/args.yml``; else from a
`record` the caller gives (``TrainedEnv(env_id)`` for a bare zip). The algorithm is the record's, else
read from the zip (:func:`algorithm_of`).

Two actors (`actor`): ``"numpy"``, the network in float64 (:class:`NumpyActor`), whose actions do not
depend on the batch size, so an episode acts the same alone or in a batch (benchmarks.compare runs every
model so); ``"sb3"``, SB3's own ``model.predict`` (float32; recurrent and squashed-TD3 policies need it;
agents.trial's evaluation.json records were scored so). ``"auto"``: numpy where the network allows it.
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
ACTORS = ("auto", "numpy", "sb3")


@dataclass(frozen=True)
class TrainedEnv:
    """The env a model was trained on, as its run recorded it."""

    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    algo: str | None = None  # None: read from the zip (`algorithm_of`)
    vecnormalize: str | None = None  # VecNormalize statistics saved with the run (observations normalised)
    source: str = "--env-id"
    n_stack: int = 1  # frames the model saw side by side (VecFrameStack; agents.realistic)
    # agents.train's own view (train.json): its RLConfig on the raw id `env_id`; None: the view of `env_id` itself
    view: Any = None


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
    train, trial = os.path.join(folder, "train.json"), os.path.join(folder, "trial.json")
    if os.path.isfile(train):
        recorded = _train_record(train)
    elif os.path.isfile(trial):
        with open(trial) as fh:
            record = json.load(fh)
        recorded = TrainedEnv(record["env_id"], dict(record.get("env_kwargs", {})), record.get("algo"), source=trial,
                              n_stack=int(record.get("n_stack", 1)))
    else:
        recorded = _zoo_record(folder, model_path)
    if env_id is None:
        return recorded
    if recorded is None:
        return TrainedEnv(env_id)
    if recorded.env_id and recorded.env_id != env_id:
        raise ValueError(f"--env-id {env_id!r} differs from {recorded.env_id!r}, which {recorded.source!r} records "
                         "as the env the model was trained on")
    return recorded


def _train_record(path: str) -> TrainedEnv:
    """agents.train's train.json: PPO on the raw id through agents.wrappers.AgentEnv's view (its bias limit and repeat;
    the rest of that view is the learner's reward, which evaluation does not use)."""
    from bauv_gym.wrappers import RLConfig

    try:
        with open(path) as fh:
            args = json.load(fh)["args"]
        view = RLConfig(bias_limit=float(args["bias_limit"]), repeat=int(args["repeat"]), observe_applied=False)
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ValueError(f"{path!r} is not a train.json record of agents.train: {err!r}") from None
    return TrainedEnv(str(args.get("env_id", "")), {}, "ppo", source=path, view=view)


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

    if trained.view is not None:  # agents.train: the raw id in state mode, the view from its record
        return gym.make(trained.env_id, observation="state", **overrides).unwrapped, trained.view
    made = gym.make(trained.env_id, **{**trained.env_kwargs, **overrides})
    raw = made.unwrapped
    try:
        config = made.get_wrapper_attr("config")
    except AttributeError:
        config = None  # a raw id: the model acts on the raw observation
    return raw, config


class NumpyActor:
    """The deterministic action of an SB3 MlpPolicy (Gaussian mean, clipped to the action space; SAC's:
    tanh of the mean, scaled to the action space), evaluated in float64 numpy from the network's weights.

    SB3's `predict` runs the float32 network, whose rounding depends on the batch size (a batch of
    N rows and N batches of one differ by ~1e-7); in float64 one episode gives the same actions
    alone or in a batch, so the single and batched evaluators agree. It matches `predict` to float32
    precision (tests/test_batched_evaluation.py)."""

    ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0), "Identity": lambda x: x}

    def __init__(self, layers: list, low: np.ndarray, high: np.ndarray):
        self.layers, self.low, self.high = layers, low, high

    @classmethod
    def of(cls, model) -> "NumpyActor":
        """ValueError for a network this cannot evaluate (an LSTM, another extractor, gSDE under SAC, squashed TD3)."""
        import torch

        policy = model.policy
        if hasattr(policy, "lstm_actor"):  # its MLP alone would run without the recurrent state
            raise ValueError(f"{model_type(model)}: a recurrent policy has no float64 form here")
        actor = getattr(policy, "actor", None)
        squashed = actor is not None and hasattr(actor, "latent_pi")  # SAC: tanh of the Gaussian mean, scaled to the box
        if squashed:
            if type(actor.features_extractor).__name__ != "FlattenExtractor" or actor.use_sde:
                raise ValueError(f"{model_type(model)}: only MlpPolicy with a flatten extractor and no gSDE is supported")
            modules = [*actor.latent_pi, actor.mu, torch.nn.Tanh()]
        elif type(policy.features_extractor).__name__ != "FlattenExtractor" or policy.squash_output:
            raise ValueError(f"{model_type(model)}: only MlpPolicy with a flatten extractor and no squashing is supported")
        else:
            modules = [*policy.mlp_extractor.policy_net, policy.action_net]
        low, high = model.action_space.low.astype(float), model.action_space.high.astype(float)
        layers = []
        for module in modules:
            name = type(module).__name__
            if isinstance(module, torch.nn.Linear):
                layers.append((module.weight.detach().double().numpy().T.copy(), module.bias.detach().double().numpy().copy()))
            elif name in cls.ACTIVATIONS:
                layers.append(cls.ACTIVATIONS[name])
            else:
                raise ValueError(f"{model_type(model)}: layer {name} of the policy network is not supported")
        if squashed:  # SB3's unscale_action: [-1, 1] onto [low, high]
            layers.append((np.diag((high - low) / 2.0), (high + low) / 2.0))
        return cls(layers, low, high)

    def __call__(self, features: np.ndarray) -> np.ndarray:
        """Actions (..., action_dim) for features (..., n_features)."""
        x = np.asarray(features, dtype=float)
        for layer in self.layers:
            x = x @ layer[0] + layer[1] if isinstance(layer, tuple) else layer(x)
        return np.clip(x, self.low, self.high)


def model_type(model) -> str:
    return f"{type(model).__name__} with {type(model.policy).__name__}"


@dataclass(frozen=True)
class SavedModel:
    """A loaded zip and what its record says about it (shared by every policy of one process on that file)."""

    path: str
    algo: str
    model: Any  # the SB3 model
    numpy_actor: NumpyActor | None  # None: the network has no float64 form (only model.predict runs it)
    config: Any  # the RL view (bauv_gym.wrappers.RLConfig, bauv_gym.residual.ResidualConfig); None: a raw-id model
    plane: str | None  # the plane it was trained on; None: not recorded (a bare raw-id zip)
    n_stack: int
    obs_rms: Any = None  # VecNormalize's observation statistics (mean, var), clip, epsilon; None: not normalised
    clip_obs: float = 10.0
    epsilon: float = 1e-8


_LOADED: dict[tuple, SavedModel] = {}  # one load per process and file


def _saved_model(path: str, record: TrainedEnv | None, algo: str | None) -> SavedModel:
    stat = os.stat(path)
    key = (os.path.abspath(path), stat.st_mtime_ns, stat.st_size, repr(record), algo)  # a record holds dicts
    if key not in _LOADED:
        _LOADED[key] = _load(path, record, algo)
    return _LOADED[key]


def _load(path: str, record: TrainedEnv | None, algo: str | None) -> SavedModel:
    config, plane = None, None
    if record is not None and record.env_id:
        raw, config = make_eval_env(record)
        plane = raw.spec_plane.name
        raw.close()
    elif record is not None:  # an agents.train record without its env id: the view, on whatever plane
        config = record.view
    algo = algo or (record.algo if record is not None else None) or algorithm_of(path)
    model = algorithm_class(algo).load(path, device="cpu")
    try:
        numpy_actor = NumpyActor.of(model)
    except ValueError:
        numpy_actor = None
    stats = {}
    if record is not None and record.vecnormalize:
        import pickle

        with open(record.vecnormalize, "rb") as fh:
            normalize = pickle.load(fh)
        if normalize.norm_obs:
            stats = {"obs_rms": normalize.obs_rms, "clip_obs": normalize.clip_obs, "epsilon": normalize.epsilon}
    return SavedModel(path, algo, model, numpy_actor, config, plane, record.n_stack if record is not None else 1, **stats)


def load_policy(path: str, env, *, record: TrainedEnv | None = None, algo: str | None = None,
                actor: str = "auto") -> "TrainedPolicy":
    """The saved SB3 model at `path` as a controller on the raw env `env` (see the module docstring).

    `record`: the env it was trained on where no record lies beside the zip (``TrainedEnv(env_id)``; a record
    beside it is read otherwise); `algo`: the algorithm (default: the record's, else read from the zip);
    `actor`: ``"auto"``, ``"numpy"`` or ``"sb3"``."""
    if actor not in ACTORS:
        raise ValueError(f"actor={actor!r} is not valid; choose one of {ACTORS}")
    if not os.path.isfile(path):
        raise ValueError(f"model_path={path!r} does not exist")
    saved = _saved_model(path, record if record is not None else trained_env(path), algo)
    if actor == "numpy" and saved.numpy_actor is None:
        raise ValueError(f"{path!r}: {model_type(saved.model)} has no float64 actor; use actor='sb3' (model.predict)")
    return TrainedPolicy(env, saved, "sb3" if actor == "sb3" or saved.numpy_actor is None else "numpy")


class TrainedPolicy(Controller):
    """A saved SB3 model acting on the raw env through the RL view it was trained with (`load_policy`);
    with no view (a raw-id model), the raw observation in, the bias angle (rad) out."""

    name = "sb3"
    planes = ("dive", "yaw")
    observation_mode = "state"
    observes = "the RL view of bauv_gym.wrappers its model was trained on (error, its integral, plant state, reference, fin phase)"
    vectorised = True  # with the float64 actor; model.predict runs one copy per episode (its rounding depends on the batch)

    def __init__(self, env, saved: SavedModel, actor: str):
        if saved.config is None:  # a raw id: whatever observation the env was made with
            self.observation_mode = env.unwrapped.observation_mode
        self.vectorised = actor == "numpy"
        self._env = env  # a residual view's base controller is designed on it (in _design)
        super().__init__(env, saved=saved, actor=actor)

    def _design(self, saved: SavedModel, actor: str) -> None:
        from bauv_gym.wrappers import feature_size, feature_spec

        path = saved.path
        if saved.plane is not None and saved.plane != self.plane:
            raise ValueError(f"model_path={path!r} was trained on the {saved.plane} plane; this env is {self.plane}")
        self.saved, self.actor_kind, self.model_path = saved, actor, path
        self.model, self.algo, self.actor = saved.model, saved.algo, saved.numpy_actor
        self.config, self.n_stack = saved.config, saved.n_stack
        self.spec = feature_spec(self.plane, self.config)
        if self.config is None:
            size = self.designed_for.observation_shape[0]
        else:
            if self.config.applied_scale is not None and self.layout.applied_bias_angle is None:
                raise ValueError(f"{path!r} observes the actuator's applied angle (a realistic RL id); this env has an "
                                 "ideal actuator and does not observe it")
            size = feature_size(self.spec, self.config.applied_scale) + bool(getattr(self.config, "observe_base", False))
        expected = tuple(self.model.observation_space.shape)
        if expected != (size * self.n_stack,):
            raise ValueError(f"{path!r} expects observations of shape {expected}; this env gives "
                             f"{(size * self.n_stack,)} ({size} x {self.n_stack} frames: another env id or RL settings "
                             "than the model was trained with?)")
        self._residual = residual_design(self._env, self.config)  # residual ids: the view's base controller

    def _reset(self) -> None:
        self._count = 0  # raw ids: the control steps so far
        self._lstm_state = None
        self._replay = None if self.config is None else ViewReplay(
            self.config, self.spec, self.control_period, self.n_stack, self._residual, self.batch_shape, self._normalised)

    def _normalised(self, x: np.ndarray) -> np.ndarray:
        """Features as the run's VecNormalize saw them (unchanged when it did not normalise observations)."""
        s = self.saved
        if s.obs_rms is None:
            return x
        x = np.clip((x - s.obs_rms.mean) / np.sqrt(s.obs_rms.var + s.epsilon), -s.clip_obs, s.clip_obs)
        return x.astype(np.float32)

    def _predict(self, x: np.ndarray, first: bool) -> np.ndarray:
        """model.predict of one (stacked) observation, deterministic, carrying a recurrent policy's state."""
        action, self._lstm_state = self.model.predict(x, state=self._lstm_state, episode_start=np.array([first]),
                                                      deterministic=True)
        return np.asarray(action).reshape(-1)[:1]

    def _act(self, obs: np.ndarray):
        """obs (obs_dim,), or (obs_dim, n) in a batch -> bias angle(s) (rad)."""
        x = np.asarray(obs, dtype=np.float32).T  # float32, as the wrapper sees the raw env's observation; (n, obs_dim)
        replay = self._replay
        if self.actor_kind == "numpy":
            actor = self.actor
        elif replay is None:
            actor = lambda z: self._predict(z, self._count == 0)  # noqa: E731
        else:
            actor = lambda z: self._predict(z, replay.count == 0)  # noqa: E731
        if replay is None:
            beta = actor(self._normalised(x))[..., 0]
            self._count += 1
        else:
            beta = replay.step(x, actor)
        return beta if self.batch_shape else float(beta)


class ViewReplay:
    """The schedule of an RL view (`config`: bauv_gym.wrappers.RLConfig or bauv_gym.residual.ResidualConfig)
    replayed on the raw env, for one episode (`shape` ()) or a batch (`shape` (n,)): the error integral
    after every control step, the residual base's angle at every control step, and every `repeat`
    steps the features (`prepare`d, e.g. normalised), stacked over `n_stack` agent steps, given to
    `actor` for the action. `actor`: model.predict or the float64
    NumpyActor."""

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
