"""Evaluate a saved PPO model on its env with the benchmark's evaluator.

    python -m agents.evaluate agents/models/dive/model.zip --episodes 10 --fin-frequency 8
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np


def main(argv: list[str] | None = None) -> int:
    import gymnasium as gym

    import bauv_gym  # noqa: F401
    from benchmarks import cli
    from bauv_gym.evaluation import episode_metrics, run_episode

    from .policy import PPOPolicy

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("model_path", help="a model.zip written by agents.train, with its train.json beside it")
    parser.add_argument("--episodes", type=cli.number(1, integer=True), default=10)
    parser.add_argument("--fin-frequency", type=cli.number(0, 20.0, low_open=True), default=8.0, help="Hz")
    parser.add_argument("--seed", type=cli.number(0, 2**31 - 1, integer=True), default=0)
    args = parser.parse_args(argv)
    if not os.path.isfile(args.model_path):
        parser.error(f"model_path {args.model_path!r}: no such file")
    settings = os.path.join(os.path.dirname(args.model_path), "train.json")
    try:
        with open(settings) as fh:
            env_id = json.load(fh)["args"]["env_id"]
    except FileNotFoundError:
        parser.error(f"{settings!r}: no such file (agents.train writes it beside {os.path.basename(args.model_path)})")
    except (OSError, ValueError, KeyError, TypeError) as err:
        parser.error(f"{settings!r} is not a train.json record of agents.train: {err!r}")
    env = gym.make(env_id, observation="state", fin_frequency=args.fin_frequency)
    policy = PPOPolicy(env, model_path=args.model_path)
    base = env.unwrapped
    rows = []
    for i in range(args.episodes):
        traj = run_episode(env, policy, seed=args.seed + i)
        m = episode_metrics(traj, base.spec_plane.name, base.control_period, base.episode_duration)
        rows.append(m)
        print(f"episode {i}: target {traj.target:+.3f}, fin scale {np.mean(traj.fin_scale):.3f}, return {m['return']:.3f}, "
              f"steady RMS error {m['rms_error_steady']:.4g}, reached 5 % {bool(m['reached_5pct'])}, failed {bool(m['failed'])}")
    for key in ("return", "rms_error_steady", "reached_5pct", "failed"):
        vals = np.array([r[key] for r in rows], dtype=float)
        print(f"{key}: mean {np.nanmean(vals):.4g}, std {np.nanstd(vals):.4g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
