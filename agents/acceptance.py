"""Issue 10 acceptance: a stock SB3 algorithm (default hyperparameters; PPO unless --algo) on an RL id, then the fraction of
nominal episodes (fin scale 1) that reach the set point and stay within 5 % (floor 0.02 m /
0.25 deg) from at most 10 s before the end of the episode.

    python -m agents.acceptance --env-id BAUVDiveRL-v0 --total-timesteps 300000 --n-envs 4 --episodes 20
    python -m agents.acceptance --algo sac --env-id BAUVDiveRL-v0 --total-timesteps 200000 --n-envs 1 --episodes 20

The model is `algorithm_class(algo)("MlpPolicy", venv, seed=seed)`: nothing but SB3's defaults
(for SAC, one gradient step per `venv.step`, so --n-envs 1 is SB3's stock setting).

Training runs on the native SB3 VecEnv (bauv_gym.sb3.make_vec_env); evaluation on single
`gym.make(env_id, fin_uncertainty=0)` envs with seeds from --eval-seed, deterministic actions,
every control step recorded.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import gymnasium as gym
import numpy as np

from benchmarks import atomic, cli

SETTLE_FLOOR = {"dive": 0.02, "yaw": math.radians(0.25)}


class _ErrorLog(gym.Wrapper):
    """Records (time, output - set point) of every control step of the raw env (as bauv_gym.evaluation's settling time)."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.log = [(info["time"], info["true_output"] - info["target"])]
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.log.append((info["time"], info["true_output"] - info["target"]))
        return obs, reward, terminated, truncated, info


def evaluate(model, env_id: str, episodes: int, seed: int, **env_kwargs) -> list[dict]:
    from bauv_gym.wrappers import RLWrapper

    rows = []
    for i in range(episodes):
        made = gym.make(env_id, **env_kwargs)  # RLWrapper over the raw env: log between the two
        raw = made.unwrapped
        log = _ErrorLog(raw)
        env = RLWrapper(log, made.get_wrapper_attr("config"))
        obs, _ = env.reset(seed=seed + i)
        total, terminated = 0.0, False
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            total += info["env_reward"]
            if terminated or truncated:
                break
        t, e = np.array(log.log).T
        band = max(0.05 * abs(raw.target), SETTLE_FLOOR[raw.spec_plane.name])
        outside = np.flatnonzero(np.abs(e) > band)
        settle = 0.0 if outside.size == 0 else (t[outside[-1] + 1] if outside[-1] + 1 < t.size else math.inf)
        complete = not terminated
        rows.append({"seed": seed + i, "target": raw.target, "env_return": total, "terminated": bool(terminated),
                     "settling_time_5pct": float(settle),
                     "reached_5pct": bool(complete and settle <= raw.episode_duration - 10.0),
                     "rms_offset_last_20s": float(np.sqrt(np.mean(e[t >= raw.episode_duration - 20.0] ** 2))) if complete else math.nan})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", choices=("ppo", "a2c", "sac", "td3", "ddpg"), default="ppo",
                        help="stable-baselines3 algorithm, with its default hyperparameters")
    parser.add_argument("--env-id", default="BAUVDiveRL-v0")
    parser.add_argument("--total-timesteps", type=cli.number(1, integer=True), default=300_000)
    parser.add_argument("--n-envs", type=cli.number(1, integer=True), default=4)
    parser.add_argument("--episodes", type=cli.number(1, integer=True), default=20)
    parser.add_argument("--seed", type=cli.number(0, 2**31 - 1, integer=True), default=0)
    parser.add_argument("--eval-seed", type=cli.number(0, 2**31 - 1, integer=True), default=500)
    parser.add_argument("--load", default="", help="evaluate this saved model instead of training one")
    parser.add_argument("--out", default="", help="folder for model.zip and acceptance.json (optional)")
    parser.add_argument("--force", action="store_true", help="replace what a non-empty --out holds")
    args = parser.parse_args(argv)

    if args.out:
        cli.check_out_folder(parser, args.out, args.force, in_place=True)
    import torch

    import bauv_gym  # noqa: F401
    from bauv_gym.sb3 import make_vec_env

    from .sb3_policy import algorithm_class

    torch.set_num_threads(1)
    algorithm = algorithm_class(args.algo)
    if args.load:
        model, wall = algorithm.load(args.load, device="cpu"), math.nan
    else:
        venv = make_vec_env(args.env_id, n_envs=args.n_envs, seed=args.seed)
        model = algorithm("MlpPolicy", venv, seed=args.seed, device="cpu", verbose=0)  # stock hyperparameters
        start = time.perf_counter()
        model.learn(total_timesteps=args.total_timesteps)
        wall = time.perf_counter() - start
    rows = evaluate(model, args.env_id, args.episodes, args.eval_seed, fin_uncertainty=0.0)
    reached = np.mean([r["reached_5pct"] for r in rows])
    failed = np.mean([r["terminated"] for r in rows])
    rms = np.nanmedian([r["rms_offset_last_20s"] for r in rows]) if failed < 1 else math.nan
    print(f"{args.env_id}: {args.algo.upper()} defaults, {model.num_timesteps} steps in {wall:.0f} s; nominal episodes: "
          f"reached 5 % {reached:.0%}, failed {failed:.0%}, median RMS of output - set point over the last 20 s {rms:.4g}")
    if args.out:
        import os

        if not args.load:
            with atomic.atomic_path(os.path.join(args.out, "model.zip")) as tmp:
                model.save(tmp)
        atomic.write_json(os.path.join(args.out, "acceptance.json"),
                          {"args": vars(args), "wall_s": wall, "timesteps": int(model.num_timesteps),
                           "reached_5pct": float(reached), "failed": float(failed), "episodes": rows}, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
