"""Every baseline and the shipped PPO agents on the thesis env and on `realism="realistic"`.

    python -m benchmarks.realism_check --episodes 20 --out results/realism_check.json

The same seeds (and hence set points, fin scales and, on the realistic env, the same actuator,
sensor, disturbance and start-state draws) for every policy; 60 s episodes at 8 Hz. Prints one
markdown table per plane: steady RMS error (last 20 s, episodes that ran to the end), failure rate
(left the safe envelope) and "reached 5 %", on each env. The full comparison with confidence
intervals and held-out conditions is `benchmarks.compare`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

import gymnasium as gym
import numpy as np

import bauv_gym  # noqa: F401  (registration)
from bauv_gym.evaluation import episode_metrics, run_episode
from benchmarks import atomic, cli

SEED_BASE = 880_000  # far from the training and validation seeds of agents/train.py
POLICIES = {  # label: (controller name, design kwargs, planes)
    "servo k=0": ("servo", {"k": 0}, ("dive", "yaw")),
    "servo k=2": ("servo", {"k": 2}, ("dive", "yaw")),
    "adaptive-dive": ("adaptive-dive", {}, ("dive",)),
    "adaptive-yaw": ("adaptive-yaw", {}, ("yaw",)),
    "mpc": ("mpc", {}, ("dive", "yaw")),
    "ppo": ("ppo", {}, ("dive", "yaw")),
}
ENV_IDS = {"dive": "BAUVDive-v0", "yaw": "BAUVYaw-v0"}
REALISMS = ("thesis", "realistic")


def _policy(label: str, env, models_dir: str):
    name, design, _ = POLICIES[label]
    if name == "ppo":
        from agents.policy import PPOPolicy

        return PPOPolicy(env, model_path=os.path.join(models_dir, env.unwrapped.spec_plane.name, "model.zip"))
    from baselines import controller_class, make_controller

    return make_controller(name, env, **design)


def run_job(job: tuple[str, str, str, int, str]) -> dict:
    label, plane, realism, episodes, models_dir = job
    from baselines import controller_class

    name = POLICIES[label][0]
    observation = "state" if name == "ppo" else controller_class(name).observation_mode
    env = gym.make(ENV_IDS[plane], observation=observation, realism=realism)
    policy = _policy(label, env, models_dir)
    rows = []
    for episode in range(episodes):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            traj = run_episode(env, policy, seed=SEED_BASE + episode)
        m = episode_metrics(traj, plane, env.unwrapped.control_period, env.unwrapped.episode_duration)
        rows.append({"policy": label, "plane": plane, "realism": realism, "seed": SEED_BASE + episode, **m})
    return {"rows": rows}


def _table(rows: list[dict], plane: str) -> str:
    unit, scale = ("m", 1.0) if plane == "dive" else ("deg", math.degrees(1.0))
    lines = [f"| {plane} policy | steady RMS, thesis env ({unit}) | failed | reached 5 % | steady RMS, realistic ({unit}) | failed | reached 5 % |",
             "|---|---|---|---|---|---|---|"]
    for label in POLICIES:
        cells = []
        for realism in REALISMS:
            sel = [r for r in rows if r["policy"] == label and r["plane"] == plane and r["realism"] == realism]
            if not sel:
                break
            steady = np.array([r["rms_error_steady"] for r in sel]) * scale
            finite = steady[np.isfinite(steady)]
            rms = f"{np.median(finite):.3g} (median of {finite.size})" if finite.size else "-"
            cells += [rms, f"{np.mean([r['failed'] for r in sel]) * 100:.0f} %", f"{np.mean([r['reached_5pct'] for r in sel]) * 100:.0f} %"]
        if cells:
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=cli.number(1, 10_000, integer=True), default=20)
    parser.add_argument("--workers", type=cli.number(1, 64, integer=True), default=2)
    parser.add_argument("--models-dir", default="agents/models")
    parser.add_argument("--policies", default=",".join(POLICIES), help=f"comma-separated subset of {tuple(POLICIES)}")
    parser.add_argument("--out", default="results/realism_check.json")
    parser.add_argument("--force", action="store_true", help="replace an existing --out other than the default")
    args = parser.parse_args(argv)
    labels = [p.strip() for p in args.policies.split(",") if p.strip()]
    unknown = [p for p in labels if p not in POLICIES]
    if unknown or not labels:
        parser.error(f"--policies {args.policies!r}: unknown {unknown}; valid names are {tuple(POLICIES)}")
    cli.check_out_file(parser, args.out, args.force, default="results/realism_check.json")
    jobs = [(label, plane, realism, args.episodes, args.models_dir)
            for label in labels for plane in POLICIES[label][2] for realism in REALISMS]
    started = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = [row for result in pool.map(run_job, jobs) for row in result["rows"]]
    report = "\n\n".join(_table(rows, plane) for plane in ("dive", "yaw"))
    wall = time.perf_counter() - started
    atomic.write_json(args.out, {"command": "python -m benchmarks.realism_check " + " ".join(sys.argv[1:] if argv is None else argv),
                                 "episodes": args.episodes, "seed_base": SEED_BASE, "wall_s": wall, "rows": rows, "report": report})
    print(report)
    print(f"\n{len(rows)} episodes in {wall:.0f} s; rows in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
