"""PPO training throughput: the native SB3 VecEnv (bauv_gym.sb3) against DummyVecEnv and
SubprocVecEnv of single RL-wrapped envs, same PPO settings, one process, one run.

    python -m agents.throughput --env-id BAUVDiveRL-v0 --native-envs 64 --baseline-envs 4 --iterations 2

Each pipeline trains a fresh PPO for `iterations` rollout/update cycles (n_steps per env, then
n_epochs over the buffer); frames/s = learner steps / wall time of `learn` (rollouts and updates
both), after a warm-up step that builds the compiled kernels in every process. Torch runs on one thread. Prints one line per pipeline and the ratios; `--out` writes JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from dataclasses import dataclass

import numpy as np

from benchmarks import cli


@dataclass
class Args:
    env_id: str = "BAUVDiveRL-v0"
    native_envs: int = 64
    baseline_envs: int = 4  # the agents.train pipeline's n_envs
    pipelines: tuple[str, ...] = ("native", "dummy", "subproc")
    iterations: int = 2  # PPO rollout + update cycles per pipeline
    n_steps: int = 1024  # PPO settings of agents.train
    batch_size: int = 256
    n_epochs: int = 10
    seed: int = 0
    rollout_only: bool = False  # time SB3's collect_rollouts alone (no PPO update)
    out: str = ""


def make_venv(pipeline: str, args: Args):
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import bauv_gym  # noqa: F401
    from bauv_gym.sb3 import make_vec_env

    if pipeline == "native":
        return make_vec_env(args.env_id, n_envs=args.native_envs)

    def thunk():
        import bauv_gym  # noqa: F401  (registers the ids in subprocesses)

        return Monitor(gym.make(args.env_id))

    cls = DummyVecEnv if pipeline == "dummy" else SubprocVecEnv
    return cls([thunk] * args.baseline_envs)


def measure(pipeline: str, args: Args) -> dict:
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    venv = make_venv(pipeline, args)
    venv.reset()  # warm-up outside the timing: the compiled kernels are built on first use, in every process
    for _ in range(2):
        venv.step(np.zeros((venv.num_envs, 1), dtype=np.float32))
    model = PPO("MlpPolicy", venv, n_steps=args.n_steps, batch_size=args.batch_size, n_epochs=args.n_epochs,
                seed=args.seed, device="cpu", verbose=0)
    steps = args.iterations * args.n_steps * venv.num_envs
    if args.rollout_only:
        from stable_baselines3.common.callbacks import BaseCallback

        class _Continue(BaseCallback):
            def _on_step(self) -> bool:
                return True

        _, callback = model._setup_learn(steps, _Continue())
        start = time.perf_counter()
        for _ in range(args.iterations):
            model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=args.n_steps)
        wall = time.perf_counter() - start
    else:
        start = time.perf_counter()
        model.learn(total_timesteps=steps)
        wall = time.perf_counter() - start
    repeat = venv.get_attr("config")[0].repeat
    venv.close()
    return {"pipeline": pipeline, "n_envs": venv.num_envs, "learner_steps": int(model.num_timesteps), "wall_s": wall,
            "frames_per_s": model.num_timesteps / wall, "control_steps_per_s": model.num_timesteps * repeat / wall}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", default=Args.env_id)
    for name in ("native_envs", "baseline_envs", "iterations", "n_steps", "n_epochs"):
        parser.add_argument("--" + name.replace("_", "-"), type=cli.number(1, integer=True), default=getattr(Args, name))
    parser.add_argument("--batch-size", type=cli.number(2, integer=True), default=Args.batch_size)
    parser.add_argument("--seed", type=cli.number(0, 2**31 - 1, integer=True), default=Args.seed)
    parser.add_argument("--pipelines", nargs="+", choices=("native", "dummy", "subproc"), default=list(Args.pipelines))
    parser.add_argument("--rollout-only", type=cli.boolean, default=False, metavar="{true,false}",
                        help="time rollout collection alone (no PPO update)")
    parser.add_argument("--out", default="", help="JSON file for the results (optional)")
    ns = parser.parse_args(argv)
    args = Args(**{f.name: (tuple(v) if isinstance(v := getattr(ns, f.name), list) else v) for f in dataclasses.fields(Args)})
    rows = []
    for pipeline in args.pipelines:
        row = measure(pipeline, args)
        rows.append(row)
        print(f"{pipeline:8s} n_envs {row['n_envs']:3d}: {row['learner_steps']} learner steps in {row['wall_s']:.1f} s = "
              f"{row['frames_per_s']:.0f} frames/s ({row['control_steps_per_s']:.0f} control steps/s)", flush=True)
    by = {r["pipeline"]: r["frames_per_s"] for r in rows}
    if "native" in by:
        for other in ("dummy", "subproc"):
            if other in by:
                print(f"native / {other}: {by['native'] / by[other]:.1f}x")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"args": dataclasses.asdict(args), "results": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
