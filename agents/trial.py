"""One training trial: an (algorithm, seed, settings) on an RL id, with its model, curve and evaluation.

`run_trial(spec, folder)` is what each Ray Tune trial of `agents.tune` runs, and it runs without
Ray too. It trains stock SB3 (`spec.hyperparams` override the algorithm's defaults) on the native
vector env (`bauv_gym.sb3.make_vec_env`, vehicle i seeded `seed + i`; with `nominal_share` and
`n_stack`, agents.realistic's mix of nominal and realistic vehicles and frame stack), then scores the model with
the benchmark's evaluator on the raw env under the id (`agents.load_policy`, model.predict), on the
validation seeds `eval_seed, eval_seed + 1, ...` (500-519 by default: disjoint from every
benchmark track, agents/tracks.py). It writes into `folder`:

- `model.zip` (the SB3 model) and `trial.json` (the spec, wall time, steps, git-free: no absolute
  paths), which `agents.evaluate model.zip` reads for the env id; with `normalize_reward`,
  `vecnormalize.pkl` (the reward statistics; observations are not normalised);
- `curve.json` / `curve.png`: mean learner return of the training episodes ended in each window;
- `evaluation.json`: per-episode metrics (`bauv_gym.evaluation.episode_metrics`) and their summary.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import atomic


@dataclass(frozen=True)
class TrialSpec:
    env_id: str = "BAUVDiveRL-v0"
    algo: str = "ppo"  # agents.loader.ALGORITHMS
    seed: int = 0
    total_timesteps: int = 200_000
    n_envs: int = 4
    hyperparams: dict[str, Any] = field(default_factory=dict)  # keyword arguments of the SB3 algorithm
    env_kwargs: dict[str, Any] = field(default_factory=dict)  # of the RL id (RL settings and raw env kwargs)
    eval_episodes: int = 20
    eval_seed: int = 500  # validation seeds eval_seed + i (agents/tracks.py AGENT_VALIDATION_SEEDS)
    eval_fin_uncertainty: float | None = 0.0  # 0: nominal episodes (fin scale 1); None: the env's randomisation
    curve_points: int = 20
    n_stack: int = 1  # > 1: SB3's VecFrameStack over the last n_stack observations (agents.realistic)
    nominal_share: float = 0.0  # > 0 on a realistic id: that share of the vehicles on its nominal id (agents.realistic)
    # a model zip to continue (fine-tune) instead of a fresh one, relative to the repository; "{seed}" is this trial's seed
    init_model: str | None = None
    fin_frequencies: tuple[float, ...] = ()  # training vehicles split equally over these (agents.realistic); (): the env's
    # SB3's VecNormalize on rewards only (gamma: the model's), as agents.train; the statistics are saved beside the
    # model (vecnormalize.pkl). Observations are not normalised, so evaluation (agents.load_policy) needs no statistics.
    # A continued trial (init_model) starts fresh statistics, as agents.train --init-model does: a stage may change the reward.
    normalize_reward: bool = False


def check_spec(spec: TrialSpec) -> None:
    """ValueError naming the first bad field; before any work (agents.tune checks every trial up front)."""
    import inspect

    import gymnasium as gym

    import bauv_gym  # noqa: F401

    from .loader import algorithm_class

    if spec.env_id not in gym.registry or not spec.env_id.startswith("BAUV"):
        raise ValueError(f"env_id={spec.env_id!r} is not a BAUV id; choose one of {sorted(k for k in gym.registry if k.startswith('BAUV'))}")
    cls = algorithm_class(spec.algo)
    accepted = set(inspect.signature(cls.__init__).parameters) - {"self", "policy", "env", "seed", "device", "verbose"}
    unknown = sorted(set(spec.hyperparams) - accepted)
    if unknown:
        raise ValueError(f"{spec.algo}: unknown hyperparameter(s) {unknown}; {cls.__name__} takes {sorted(accepted)}")
    for name in ("total_timesteps", "n_envs", "eval_episodes", "curve_points"):
        if int(getattr(spec, name)) != getattr(spec, name) or getattr(spec, name) < 1:
            raise ValueError(f"{name}={getattr(spec, name)!r} is not valid; it must be an integer >= 1")
    if int(spec.seed) != spec.seed or spec.seed < 0 or int(spec.eval_seed) != spec.eval_seed or spec.eval_seed < 0:
        raise ValueError(f"seed={spec.seed!r}, eval_seed={spec.eval_seed!r}: both must be integers >= 0")
    if not isinstance(spec.normalize_reward, bool):
        raise ValueError(f"normalize_reward={spec.normalize_reward!r} is not valid; it must be True or False")
    from .realistic import check_mix

    check_mix(spec.env_id, spec.env_kwargs, spec.nominal_share, spec.n_envs, spec.n_stack, tuple(spec.fin_frequencies))
    if spec.init_model is not None and not os.path.isfile(init_model_path(spec)):
        raise ValueError(f"init_model={spec.init_model!r} gives {init_model_path(spec)!r} for seed {spec.seed}, which does not exist")
    gym.make(spec.env_id, **spec.env_kwargs).close()  # the env's own checks of its kwargs


def init_model_path(spec: TrialSpec) -> str:
    """The model zip a trial continues: `spec.init_model` for its seed, relative to the repository root
    (a Ray Tune trial runs in its own working directory)."""
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return os.path.join(repo, str(spec.init_model).replace("{seed}", str(spec.seed)))


def _curve_callback(every: int):
    from stable_baselines3.common.callbacks import BaseCallback

    class Curve(BaseCallback):
        """Every `every` learner steps: the mean learner return of the training episodes ended since."""

        def _on_training_start(self) -> None:
            self.points: list[dict[str, float]] = []
            self._returns: list[float] = []
            self._next = every

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    self._returns.append(float(info["episode"]["r"]))
            if self.num_timesteps >= self._next:
                self._flush()
                self._next += every
            return True

        def _flush(self) -> None:
            self.points.append({"timesteps": int(self.num_timesteps), "episodes": len(self._returns),
                                "mean_return": float(np.mean(self._returns)) if self._returns else math.nan})
            self._returns = []

        def _on_training_end(self) -> None:
            if self._returns or not self.points or self.points[-1]["timesteps"] < self.num_timesteps:
                self._flush()

    return Curve()


def evaluate_model(model_path: str, spec: TrialSpec) -> dict[str, Any]:
    """Per-episode metrics of the saved model on the raw env under `spec.env_id`, and their summary."""
    from bauv_gym.evaluation import episode_metrics, run_episode

    from .loader import TrainedEnv, load_policy, make_eval_env

    overrides = {} if spec.eval_fin_uncertainty is None else {"fin_uncertainty": spec.eval_fin_uncertainty}
    trained = TrainedEnv(spec.env_id, dict(spec.env_kwargs), spec.algo, n_stack=spec.n_stack)
    env, _ = make_eval_env(trained, **overrides)
    policy = load_policy(model_path, env, record=trained, actor="sb3")
    seeds = [spec.eval_seed + i for i in range(spec.eval_episodes)]
    rows = []
    for seed in seeds:
        traj = run_episode(env, policy, seed=seed)
        rows.append({"seed": seed, "target": traj.target,
                     **episode_metrics(traj, env.spec_plane.name, env.control_period, env.episode_duration)})
    env.close()
    return {"seeds": seeds, "fin_uncertainty": spec.eval_fin_uncertainty, "summary": episode_summary(rows), "episodes": rows}


def episode_summary(rows: list[dict[str, Any]]) -> dict[str, float]:
    """One seed's score of each agents.aggregate metric from its episodes' metrics (also benchmarks.compare's seeds rows)."""
    steady = np.array([r["rms_error_steady"] for r in rows], dtype=float)
    return {
        "return": float(np.mean([r["return"] for r in rows])),  # the raw env's return, as benchmarks.compare
        "reached_5pct": float(np.mean([r["reached_5pct"] for r in rows])),
        "failed": float(np.mean([r["failed"] for r in rows])),
        # over the completed episodes; nan when every episode failed
        "rms_error_steady_median": float(np.nanmedian(steady)) if np.isfinite(steady).any() else math.nan,
    }


def run_trial(spec: TrialSpec, folder: str) -> dict[str, Any]:
    """Train, save, evaluate (module docstring); returns the evaluation summary with `wall_time_s`."""
    import torch

    from .realistic import training_env
    from .loader import algorithm_class, policy_name

    check_spec(spec)
    os.makedirs(folder, exist_ok=True)
    torch.set_num_threads(1)
    venv = training_env(spec.env_id, spec.n_envs, spec.seed, spec.env_kwargs, spec.nominal_share, spec.n_stack,
                        tuple(spec.fin_frequencies))
    if spec.init_model is None:
        model = algorithm_class(spec.algo)(policy_name(spec.algo), venv, seed=spec.seed, device="cpu", verbose=0, **spec.hyperparams)
    else:  # its weights and settings, spec.hyperparams on top; SB3 resets the step count and reseeds
        model = algorithm_class(spec.algo).load(init_model_path(spec), env=venv, device="cpu", seed=spec.seed, **spec.hyperparams)
    if spec.normalize_reward:
        from stable_baselines3.common.vec_env import VecNormalize

        model.set_env(VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=model.gamma))
    curve = _curve_callback(max(spec.total_timesteps // spec.curve_points, 1))
    start = time.perf_counter()
    model.learn(total_timesteps=spec.total_timesteps, callback=curve)
    wall = time.perf_counter() - start
    venv.close()
    model_path = os.path.join(folder, "model.zip")
    with atomic.atomic_path(model_path) as tmp:
        model.save(tmp)
    if spec.normalize_reward:
        with atomic.atomic_path(os.path.join(folder, "vecnormalize.pkl")) as tmp:
            model.get_vec_normalize_env().save(tmp)
    record = {"env_id": spec.env_id, "algo": spec.algo, "env_kwargs": dict(spec.env_kwargs), "n_stack": spec.n_stack,
              "spec": dataclasses.asdict(spec),
              "timesteps": int(model.num_timesteps), "wall_time_s": wall}
    atomic.write_json(os.path.join(folder, "trial.json"), record)
    atomic.write_json(os.path.join(folder, "curve.json"), {"points": curve.points})
    _plot_curve(curve.points, os.path.join(folder, "curve.png"), f"{spec.algo} seed {spec.seed} on {spec.env_id}")
    evaluation = evaluate_model(model_path, spec)
    atomic.write_json(os.path.join(folder, "evaluation.json"), evaluation)
    return {**evaluation["summary"], "wall_time_s": wall, "timesteps": int(model.num_timesteps)}


def _plot_curve(points: list[dict], png: str, title: str) -> None:
    from .curves import save_return_curve

    save_return_curve([p["timesteps"] for p in points], [p["mean_return"] for p in points], png, title,
                      "training episode return (learner reward)")


def load_trial(folder: str) -> dict[str, Any]:
    """trial.json and evaluation.json of a finished trial folder."""
    with open(os.path.join(folder, "trial.json")) as fh:
        record = json.load(fh)
    with open(os.path.join(folder, "evaluation.json")) as fh:
        record["evaluation"] = json.load(fh)
    return record
