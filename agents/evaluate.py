"""Evaluate a saved SB3 model on the env it was trained on, with the benchmark's evaluator.

    python -m agents.evaluate agents/models/dive/model.zip --episodes 20 --seed 500 --fin-uncertainty 0   # its trial's validation
    python -m agents.evaluate runs/dive/model.zip --episodes 10 --fin-frequency 8   # an agents.train run (its train.json)
    python -m agents.evaluate logs/sac/BAUVDiveRL-v0_1/BAUVDiveRL-v0.zip          # an RL Zoo run
    python -m agents.evaluate model.zip --env-id BAUVYawRL-v0 --algo sac          # any SB3 zip

The env id: a model of agents.train from its train.json, of RL Zoo from `<run>/<env_id>/args.yml`
(with the run's env kwargs and observation statistics), of agents.tune from its trial.json, else
--env-id (which must agree with a record if there is one). The algorithm is read from the zip
(--algo to say it). Episodes run on the raw env under that id (agents.load_policy replays the RL
view the model was trained with), seeds --seed, --seed + 1, ...; every metric is the raw env's,
as in benchmarks.compare.
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np


def main(argv: list[str] | None = None) -> int:
    import gymnasium as gym

    import bauv_gym  # noqa: F401
    from . import cli
    from bauv_gym.evaluation import episode_metrics, run_episode

    from . import loader
    from .loader import ALGORITHMS, make_eval_env, trained_env

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("model_path", help="an SB3 model zip (agents.train, RL Zoo, agents.tune, or any with --env-id)")
    parser.add_argument("--env-id", default=None, help="the id the model was trained on (default: the run's record)")
    parser.add_argument("--algo", choices=ALGORITHMS, default=None, help="default: read from the zip")
    parser.add_argument("--episodes", type=cli.number(1, integer=True), default=10)
    parser.add_argument("--fin-frequency", type=cli.number(0, 20.0, low_open=True), default=None,
                        help="Hz (default: the run's env kwargs, else the env's 8 Hz)")
    parser.add_argument("--fin-uncertainty", type=cli.number(0, 1, high_open=True), default=None,
                        help="fin scale c ~ U[1 - u, 1 + u] (default: the env's, or the run's env kwargs)")
    parser.add_argument("--seed", type=cli.number(0, 2**31 - 1, integer=True), default=0)
    parser.add_argument("--json", default="", help="also write the per-episode metrics and their means here "
                                                  "(an existing file only with --force)")
    parser.add_argument("--force", action="store_true", help="replace an existing --json file")
    args = parser.parse_args(argv)
    if args.json:  # before any episode: a typo or a kept result never costs a run
        cli.check_out_file(parser, args.json, args.force, flag="--json")
    if not os.path.isfile(args.model_path):
        parser.error(f"model_path {args.model_path!r}: no such file")
    given = {"fin_frequency": args.fin_frequency, "fin_uncertainty": args.fin_uncertainty}
    overrides = {k: v for k, v in given.items() if v is not None}  # the rest: as the model's run recorded them
    settings = os.path.join(os.path.dirname(args.model_path), "train.json")
    if os.path.isfile(settings):  # agents.train's model: its own agent view, run by the float64 actor
        try:
            with open(settings) as fh:
                env_id = json.load(fh)["args"]["env_id"]
        except (OSError, ValueError, KeyError, TypeError) as err:
            parser.error(f"{settings!r} is not a train.json record of agents.train: {err!r}")
        if args.env_id is not None and args.env_id != env_id:
            parser.error(f"--env-id {args.env_id!r} differs from {env_id!r}, which {settings!r} records")
        env = gym.make(env_id, observation="state", **overrides)
        policy = loader.load_policy(args.model_path, env, actor="numpy")
    else:
        try:
            trained = trained_env(args.model_path, args.env_id)
        except (OSError, ValueError, KeyError, TypeError) as err:
            parser.error(str(err))
        if trained is None:
            parser.error(f"{settings!r}: no such file, nor another run record beside the model (agents.tune's "
                         "trial.json, RL Zoo's <env_id>/args.yml); pass --env-id with the id it was trained on")
        if trained.env_id not in gym.registry:
            parser.error(f"--env-id {trained.env_id!r} is not registered; BAUV ids: "
                         f"{sorted(k for k in gym.registry if k.startswith('BAUV'))}")
        try:
            env, _ = make_eval_env(trained, **overrides)
            # model.predict: the numbers agents.trial's evaluation.json records
            policy = loader.load_policy(args.model_path, env, record=trained, algo=args.algo, actor="sb3")
        except ValueError as err:
            parser.error(str(err))
    base = env.unwrapped
    rows = []
    for i in range(args.episodes):
        traj = run_episode(env, policy, seed=args.seed + i)
        m = episode_metrics(traj, base.spec_plane.name, base.control_period, base.episode_duration)
        rows.append(m)
        print(f"episode {i}: target {traj.target:+.3f}, fin scale {np.mean(traj.fin_scale):.3f}, return {m['return']:.3f}, "
              f"steady RMS error {m['rms_error_steady']:.4g}, reached 5 % {bool(m['reached_5pct'])}, failed {bool(m['failed'])}")
    means = {}
    for key in ("return", "rms_error_steady", "reached_5pct", "failed"):
        vals = np.array([r[key] for r in rows], dtype=float)
        means[key] = float(np.nanmean(vals)) if np.isfinite(vals).any() else float("nan")
        print(f"{key}: mean {means[key]:.4g}, std {np.nanstd(vals):.4g}")
    if args.json:
        from . import atomic

        atomic.write_json(args.json, {"model": args.model_path, "seeds": [args.seed + i for i in range(args.episodes)],
                                      "fin_frequency": float(base.fin_frequency), "episodes": rows, "mean": means})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
