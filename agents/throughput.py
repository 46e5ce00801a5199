"""PPO training throughput: the native SB3 VecEnv (bauv_gym.sb3) against DummyVecEnv and
SubprocVecEnv of single RL-wrapped envs, same PPO settings, one process, one run.

    python -m agents.throughput --env-id BAUVDiveRL-v0 --native-envs 64 --baseline-envs 4 --iterations 2

Each pipeline trains a fresh PPO for `iterations` rollout/update cycles (n_steps per env, then
n_epochs over the buffer); frames/s = learner steps / wall time of `learn` (rollouts and updates
both), after a warm-up step that builds the compiled kernels in every process. Torch runs on one
thread. Besides the wall time each row has the part of it in SB3's rollout collection and in PPO's
update, and the CPU time (user + system) of the process and of SubprocVecEnv's workers during
`learn` (Linux /proc; NaN elsewhere): on a shared machine the workers wait for cores, which costs
wall time but not CPU time, so "CPU s per frame" is the fairer ratio there. Prints one line per
pipeline and the ratios; `--out` writes JSON (atomically; an existing file needs --force).
benchmarks.speed calls `measure` for its PPO throughput row.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time
from dataclasses import dataclass

import numpy as np

from . import atomic, cli

PIPELINES = ("native", "dummy", "subproc")


@dataclass
class Args:
    env_id: str = "BAUVDiveRL-v0"
    native_envs: int = 64
    baseline_envs: int = 4  # the agents.train pipeline's n_envs
    pipelines: tuple[str, ...] = PIPELINES
    iterations: int = 2  # PPO rollout + update cycles per pipeline
    n_steps: int = 1024  # PPO settings of agents.train
    batch_size: int = 256
    n_epochs: int = 10
    seed: int = 0
    rollout_only: bool = False  # time SB3's collect_rollouts alone (no PPO update)
    out: str = ""
    force: bool = False


def make_venv(pipeline: str, args: Args):
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import bauv_gym  # noqa: F401
    from bauv_gym.sb3 import make_vec_env

    if pipeline not in PIPELINES:
        raise ValueError(f"pipeline={pipeline!r} is not valid; choose one of {PIPELINES}")
    if pipeline == "native":
        return make_vec_env(args.env_id, n_envs=args.native_envs)

    def thunk():
        import bauv_gym  # noqa: F401, F811  (registers the ids in subprocesses)

        return Monitor(gym.make(args.env_id))

    cls = DummyVecEnv if pipeline == "dummy" else SubprocVecEnv
    return cls([thunk] * args.baseline_envs)


def _process_cpu_s(pid: int) -> float:
    """User + system CPU seconds of process `pid` so far (Linux /proc), NaN where that cannot be read."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()  # after the command name: state is field 3, utime 14, stime 15
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return math.nan


def cpu_seconds(venv) -> float:
    """CPU seconds (user + system) so far of this process (all its threads) and of the VecEnv's worker processes."""
    return time.process_time() + sum(_process_cpu_s(p.pid) for p in getattr(venv, "processes", ()))


def _timed(fn, totals: dict[str, float], key: str):
    def call(*args, **kwargs):
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            totals[key] += time.perf_counter() - start

    return call


def measure(pipeline: str, args: Args, venv=None) -> dict:
    """One pipeline's row: learner steps, wall and CPU seconds of `learn` (or of the rollouts alone), frames/s.

    `venv`: an open VecEnv of `make_venv(pipeline, args)` to train on (left open: benchmarks.speed starts SubprocVecEnv's
    workers, which build their kernels, once for several settings); by default a fresh one, closed afterwards."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    owned = venv is None
    venv = make_venv(pipeline, args) if owned else venv
    venv.reset()  # warm-up outside the timing: the compiled kernels are built on first use, in every process
    for _ in range(2):
        venv.step(np.zeros((venv.num_envs, 1), dtype=np.float32))
    model = PPO("MlpPolicy", venv, n_steps=args.n_steps, batch_size=args.batch_size, n_epochs=args.n_epochs,
                seed=args.seed, device="cpu", verbose=0)
    steps = args.iterations * args.n_steps * venv.num_envs
    parts = {"rollout_s": 0.0, "update_s": 0.0}
    model.collect_rollouts = _timed(model.collect_rollouts, parts, "rollout_s")  # learn() calls these two through self
    model.train = _timed(model.train, parts, "update_s")
    cpu_start = cpu_seconds(venv)
    start = time.perf_counter()
    if args.rollout_only:
        from stable_baselines3.common.callbacks import BaseCallback

        class _Continue(BaseCallback):
            def _on_step(self) -> bool:
                return True

        _, callback = model._setup_learn(steps, _Continue())
        for _ in range(args.iterations):
            model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=args.n_steps)
    else:
        model.learn(total_timesteps=steps)
    wall = time.perf_counter() - start
    cpu = cpu_seconds(venv) - cpu_start
    repeat = venv.get_attr("config")[0].repeat
    if owned:
        venv.close()
    frames = int(model.num_timesteps)
    return {"pipeline": pipeline, "n_envs": venv.num_envs, "learner_steps": frames, "wall_s": wall, **parts,
            "cpu_s": cpu, "frames_per_s": frames / wall, "cpu_us_per_frame": 1e6 * cpu / frames,
            "control_steps_per_s": frames * repeat / wall,
            "settings": {"n_steps": args.n_steps, "batch_size": args.batch_size, "n_epochs": args.n_epochs,
                         "iterations": args.iterations, "rollout_only": args.rollout_only}}


def ratios(rows: list[dict]) -> dict[str, float]:
    """native / other frames/s (wall) and other / native CPU time per frame, for each baseline measured."""
    by = {r["pipeline"]: r for r in rows}
    out = {}
    if "native" in by:
        for other in ("dummy", "subproc"):
            if other in by:
                out[f"native_vs_{other}"] = by["native"]["frames_per_s"] / by[other]["frames_per_s"]
                out[f"native_vs_{other}_cpu"] = by[other]["cpu_us_per_frame"] / by["native"]["cpu_us_per_frame"]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", default=Args.env_id)
    for name in ("native_envs", "baseline_envs", "iterations", "n_steps", "n_epochs"):
        parser.add_argument("--" + name.replace("_", "-"), type=cli.number(1, integer=True), default=getattr(Args, name))
    parser.add_argument("--batch-size", type=cli.number(2, integer=True), default=Args.batch_size)
    parser.add_argument("--seed", type=cli.number(0, 2**31 - 1, integer=True), default=Args.seed)
    parser.add_argument("--pipelines", nargs="+", choices=PIPELINES, default=list(Args.pipelines))
    parser.add_argument("--rollout-only", type=cli.boolean, default=False, metavar="{true,false}",
                        help="time rollout collection alone (no PPO update)")
    parser.add_argument("--out", default="", help="JSON file for the results (optional)")
    parser.add_argument("--force", action="store_true", help="replace an existing --out")
    ns = parser.parse_args(argv)
    if ns.out:
        cli.check_out_file(parser, ns.out, ns.force)
    args = Args(**{f.name: (tuple(v) if isinstance(v := getattr(ns, f.name), list) else v) for f in dataclasses.fields(Args)})
    load_start = os.getloadavg()
    rows = []
    for pipeline in args.pipelines:
        row = measure(pipeline, args)
        rows.append(row)
        print(f"{pipeline:8s} n_envs {row['n_envs']:3d}: {row['learner_steps']} learner steps in {row['wall_s']:.1f} s "
              f"(rollouts {row['rollout_s']:.1f} s, updates {row['update_s']:.1f} s) = {row['frames_per_s']:.0f} frames/s "
              f"({row['control_steps_per_s']:.0f} control steps/s); CPU {row['cpu_s']:.1f} s = {row['cpu_us_per_frame']:.0f} us/frame",
              flush=True)
    result = ratios(rows)
    for other in ("dummy", "subproc"):
        if f"native_vs_{other}" in result:
            print(f"native / {other}: {result[f'native_vs_{other}']:.1f}x frames/s, {result[f'native_vs_{other}_cpu']:.1f}x less CPU per frame")
    load = (load_start[0], os.getloadavg()[0])
    print(f"load average {load[0]:.1f} -> {load[1]:.1f}")
    if args.out:
        atomic.write_json(args.out, {"args": dataclasses.asdict(args), "results": rows, "ratios": result, "load_average": load})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
