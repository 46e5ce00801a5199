"""RL acceptance check: a stock SB3 algorithm (default hyperparameters; PPO unless --algo) on an RL id, then the fraction of
nominal episodes (fin scale 1) that reach the set point and stay within 5 % (floor 0.02 m /
0.25 deg) from at most 10 s before the end of the episode.

    python -m agents.acceptance --env-id BAUVDiveRL-v0 --total-timesteps 300000 --n-envs 4 --episodes 20
    python -m agents.acceptance --algo sac --env-id BAUVDiveRL-v0 --total-timesteps 200000 --n-envs 1 --episodes 20
    python -m agents.acceptance --algo sac --env-id BAUVDiveFinPeriodRL-v0 --total-timesteps 200000 --n-envs 1 --episodes 20

--env-kwargs are keyword arguments of the id (``gym.make(env_id, **kwargs)``, e.g. the RL view's
``repeat``), used for training and for the evaluation's replay alike.

The model is `algorithm_class(algo)("MlpPolicy", venv, seed=seed)`: nothing but SB3's defaults
(for SAC, one gradient step per `venv.step`, so --n-envs 1 is SB3's stock setting).

Training runs on the native SB3 VecEnv (bauv_gym.sb3.make_vec_env); evaluation on the raw env of
`gym.make(env_id, fin_uncertainty=0)` with seeds from --eval-seed, deterministic actions, through
the benchmark's evaluator (`bauv_gym.evaluation.run_episode` / `episode_metrics`: "reached 5 %",
"failed", steady RMS over the last 20 s), the RL view replayed by `agents.load_policy`.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import tempfile
import time

import numpy as np

from . import atomic, cli

from .tune import _assignment


def evaluate(model_path: str, algo: str, env_id: str, episodes: int, seed: int, trained_kwargs: dict | None = None,
             **env_kwargs) -> tuple[list[dict], int]:
    """(the benchmark's metrics (bauv_gym.evaluation) of `episodes` episodes of the saved model on the
    raw env under `env_id` with the kwargs it was trained with (`trained_kwargs`) and `env_kwargs`,
    seeds seed, seed + 1, ...; the model's training steps); the RL view replayed by agents.load_policy."""
    from bauv_gym.evaluation import episode_metrics, run_episode

    from .loader import TrainedEnv, load_policy, make_eval_env

    trained = TrainedEnv(env_id, dict(trained_kwargs or {}), algo)
    env, _ = make_eval_env(trained, **env_kwargs)
    policy = load_policy(model_path, env, record=trained, actor="sb3")  # model.predict, as its acceptance numbers were scored
    rows = []
    for i in range(episodes):
        traj = run_episode(env, policy, seed=seed + i)
        metrics = episode_metrics(traj, env.spec_plane.name, env.control_period, env.episode_duration)
        rows.append({"seed": seed + i, "target": traj.target, **metrics})
    return rows, int(policy.model.num_timesteps)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", choices=("ppo", "a2c", "sac", "td3", "ddpg"), default="ppo",
                        help="stable-baselines3 algorithm, with its default hyperparameters")
    parser.add_argument("--env-id", default="BAUVDiveRL-v0")
    parser.add_argument("--total-timesteps", type=cli.number(1, integer=True), default=300_000)
    parser.add_argument("--env-kwargs", nargs="+", type=_assignment, default=[], metavar="NAME=VALUE",
                        help="keyword arguments of the id for training and evaluation (e.g. repeat=16)")
    parser.add_argument("--n-envs", type=cli.number(1, integer=True), default=4)
    parser.add_argument("--episodes", type=cli.number(1, integer=True), default=20)
    parser.add_argument("--seed", type=cli.number(0, 2**31 - 1, integer=True), default=0)
    parser.add_argument("--eval-seed", type=cli.number(0, 2**31 - 1, integer=True), default=500)
    parser.add_argument("--load", default="", help="evaluate this saved model instead of training one")
    parser.add_argument("--out", default="", help="folder for model.zip and acceptance.json (optional)")
    parser.add_argument("--force", action="store_true", help="replace what a non-empty --out holds")
    args = parser.parse_args(argv)
    env_kwargs = dict(args.env_kwargs)

    if args.out:
        cli.check_out_folder(parser, args.out, args.force, in_place=True)
    import torch

    import bauv_gym  # noqa: F401
    from bauv_gym.sb3 import make_vec_env

    from .loader import algorithm_class

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as scratch:
        model_path, wall = args.load or os.path.join(scratch, "model.zip"), math.nan
        if not args.load:
            venv = make_vec_env(args.env_id, n_envs=args.n_envs, seed=args.seed, **env_kwargs)
            model = algorithm_class(args.algo)("MlpPolicy", venv, seed=args.seed, device="cpu", verbose=0)  # stock hyperparameters
            start = time.perf_counter()
            model.learn(total_timesteps=args.total_timesteps)
            wall = time.perf_counter() - start
            model.save(model_path)
        rows, timesteps = evaluate(model_path, args.algo, args.env_id, args.episodes, args.eval_seed, env_kwargs,
                                   fin_uncertainty=0.0)
        if args.out and not args.load:
            with atomic.atomic_path(os.path.join(args.out, "model.zip")) as tmp:
                shutil.copyfile(model_path, tmp)
    reached = np.mean([r["reached_5pct"] for r in rows])
    failed = np.mean([r["failed"] for r in rows])
    rms = np.nanmedian([r["rms_error_steady"] for r in rows]) if failed < 1 else math.nan
    print(f"{args.env_id}: {args.algo.upper()} defaults, {timesteps} steps in {wall:.0f} s; nominal episodes: "
          f"reached 5 % {reached:.0%}, failed {failed:.0%}, median steady RMS tracking error (last 20 s) {rms:.4g}")
    if args.out:
        atomic.write_json(os.path.join(args.out, "acceptance.json"),
                          {"args": vars(args), "wall_s": wall, "timesteps": timesteps,
                           "reached_5pct": float(reached), "failed": float(failed), "episodes": rows}, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
