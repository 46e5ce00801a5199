"""A multi-seed agent in benchmarks.compare: every training seed's model as a batched controller,
and the seeds' scores summarised by their interquartile mean with rliable's CI (agents.aggregate).

A multi-seed agent is the folder an agents.tune recipe installs (`agents/recipes/*-rl.json`,
agents.recipe): the median seed's trial at the top (`model.zip`, `trial.json`, ...), the summary
over seeds, and every seed's model and records under `seeds/seed<k>/`.
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from baselines.base import Controller

from .aggregate import METRICS, iqm_interval, median_seed
from .sb3_policy import ViewReplay, residual_design
from .policy import NumpyActor
from .trial import episode_summary

_LOADED: dict[str, tuple] = {}  # model path -> (actor, RL view settings, trained plane); one load per process


def seed_zips(root: str) -> dict[int, str]:
    """Training seed -> `<root>/seed<k>/model.zip`, for every such file (none: {})."""
    found = {}
    for name in sorted(os.listdir(root)) if os.path.isdir(root) else []:
        path = os.path.join(root, name, "model.zip")
        if name.startswith("seed") and name[4:].isdigit() and os.path.isfile(path):
            found[int(name[4:])] = path
    return dict(sorted(found.items()))


def seed_models(folder: str) -> dict[int, str]:
    """Training seed -> its `model.zip` under `<folder>/seeds/seed<k>/`; ValueError when there is none."""
    found = seed_zips(os.path.join(folder, "seeds"))
    if not found:
        raise ValueError(f"{folder!r} holds no seeds/seed<k>/model.zip: not a multi-seed agent "
                         "(python -m agents.recipe agents/recipes/<name>.json --install makes one)")
    return found


def shipped_seed(folder: str) -> int:
    """The training seed of the folder's own model (the median seed agents.recipe ships)."""
    with open(os.path.join(folder, "trial.json")) as fh:
        return int(json.load(fh)["spec"]["seed"])


class RLViewPolicy(Controller):
    """A PPO / A2C MlpPolicy model trained on an RL id (an agents.tune trial, whose `trial.json` names
    the id), run on the raw env through the RL view it was trained with, as agents.sb3_policy.SB3Policy
    does (the error integral after every control step, the features, one action every `repeat`
    steps, the bias angle), but vectorised over a batch of episodes and with the float64 actor of
    agents.policy (NumpyActor): an episode gets the same actions alone or in a batch
    (tests/test_compare_seeds.py checks it against SB3Policy)."""

    name = "ppo-rl"
    planes = ("dive", "yaw")
    observation_mode = "state"
    observes = "the RL view of bauv_gym.wrappers (error, its integral, plant state, reference, fin phase)"
    vectorised = True

    def __init__(self, env, model_path: str):
        self._env = env  # a residual view's base controller is designed on it (in _design)
        super().__init__(env, model_path=model_path)

    def _design(self, model_path: str) -> None:
        from bauv_gym.wrappers import feature_size, feature_spec

        if model_path not in _LOADED:
            _LOADED[model_path] = _load(model_path)
        self.actor, self.config, trained_plane, self.n_stack = _LOADED[model_path]
        if trained_plane != self.plane:
            raise ValueError(f"model_path={model_path!r} was trained on the {trained_plane} plane; this env is {self.plane}")
        self.spec = feature_spec(self.plane, self.config)
        if self.config.applied_scale is not None and self.layout.applied_bias_angle is None:
            raise ValueError(f"{model_path!r} observes the actuator's applied angle (a realistic RL id); this env has an "
                             "ideal actuator and does not observe it")
        expected = self.actor.layers[0][0].shape[0]
        size = feature_size(self.spec, self.config.applied_scale) + bool(getattr(self.config, "observe_base", False))
        if size * self.n_stack != expected:
            raise ValueError(f"{model_path!r} expects {expected} features; its RL view gives {size} x {self.n_stack} frames")
        self.model_path = model_path
        self._residual = residual_design(self._env, self.config)  # residual ids: the view's base controller

    def _reset(self) -> None:
        self._replay = ViewReplay(self.config, self.spec, self.control_period, self.n_stack, self._residual, self.batch_shape)

    def _act(self, obs: np.ndarray):
        """obs (obs_dim,), or (obs_dim, n) in a batch -> bias angle(s) (rad)."""
        # float32, as the wrapper sees the raw env's observation; (n, obs_dim)
        beta = self._replay.step(np.asarray(obs, dtype=np.float32).T, self.actor)
        return beta if self.batch_shape else float(beta)


def _load(model_path: str) -> tuple:
    from .sb3_policy import algorithm_class, algorithm_of, make_eval_env, trained_env

    if not os.path.isfile(model_path):
        raise ValueError(f"model_path={model_path!r} does not exist")
    trained = trained_env(model_path)
    if trained is None:
        raise ValueError(f"{model_path!r}: no trial.json beside it names the RL id it was trained on")
    raw, config = make_eval_env(trained)
    if config is None:
        raise ValueError(f"{model_path!r} was trained on {trained.env_id!r}, a raw id; RLViewPolicy runs RL-id models")
    model = algorithm_class(trained.algo or algorithm_of(model_path)).load(model_path, device="cpu")
    plane = raw.spec_plane.name
    raw.close()
    return NumpyActor.of(model), config, plane, trained.n_stack


def over_seeds(episodes_by_seed: dict[int, list[dict[str, Any]]], reps: int = 2000) -> dict[str, Any]:
    """Each seed's score (agents.trial.episode_summary of its episodes: mean return, reached and failed
    fractions, median steady RMS error of the completed episodes), and per metric the IQM over the
    seeds with its 95 % stratified-bootstrap CI (agents.aggregate.iqm_interval: rliable); the
    median seed by return. A metric no seed has a finite score of (every episode failed) is None."""
    seeds = sorted(episodes_by_seed)
    if not seeds or not all(episodes_by_seed[s] for s in seeds):
        raise ValueError(f"need episodes of every seed; got {({s: len(v) for s, v in episodes_by_seed.items()})}")
    scores = {s: episode_summary(episodes_by_seed[s]) for s in seeds}
    out: dict[str, Any] = {"seeds": seeds, "episodes_per_seed": [len(episodes_by_seed[s]) for s in seeds],
                           "per_seed": {m: [scores[s][m] for s in seeds] for m, _ in METRICS},
                           "median_seed": median_seed({s: scores[s]["return"] for s in seeds})}
    for metric, _ in METRICS:
        finite = [v for v in out["per_seed"][metric] if np.isfinite(v)]
        out[metric] = iqm_interval(finite, reps=reps)._asdict() if finite else None
    return out
