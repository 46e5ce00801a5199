"""Every baseline and the shipped PPO agents on the thesis env and on `realism="realistic"`.

    python -m benchmarks.studies.realism_check --episodes 20 --out results/realism_check.json
    python -m benchmarks.studies.realism_check --ablation --episodes 5 --out results/realism_ablation.json
    python -m benchmarks.studies.realism_check --write-docs            # also docs/model.md, between its markers

The same seeds (and hence set points, fin scales and, on the realistic env, the same actuator,
sensor, disturbance and start-state draws) for every policy; 60 s episodes at 8 Hz. Prints one
markdown table per plane: steady RMS error (last 20 s, episodes that ran to the end), failure rate
(left the safe envelope) and "reached 5 %", on each env. The full comparison with confidence
intervals and held-out conditions is `benchmarks.compare`.

--ablation switches on one part of the preset at a time (the delay, the rate limit, the lag, the
sensor noise, the sensor bias, the constant load, the wave, the current, the start offsets) and
prints each policy's failure rate per part: which feature breaks which controller.

--write-docs (every policy) writes the report, below the command and its run's commit, date, wall
time and load, between docs/model.md's realism_check (or realism_check-ablation) markers.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

import gymnasium as gym
import numpy as np

import bauv_gym  # noqa: F401  (registration)
from bauv_gym.evaluation import episode_metrics, run_episode
from agents import atomic, cli
from benchmarks import docs_section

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
DOCS_PATH = "docs/results/realism.md"  # --write-docs: each report, between its markers
MARKERS = {False: ("<!-- realism_check:begin (written by python -m benchmarks.studies.realism_check --write-docs) -->",
                   "<!-- realism_check:end -->"),
           True: ("<!-- realism_check-ablation:begin (written by python -m benchmarks.studies.realism_check --ablation --write-docs) -->",
                  "<!-- realism_check-ablation:end -->")}  # --ablation: the key


def ablation_parts(plane: str) -> dict[str, dict]:
    """Each part of the realistic preset alone, as env kwargs (bauv_gym.realism)."""
    from bauv_gym import realism

    preset = realism.REALISTIC[plane]
    disturbance = preset["disturbance"]
    output = {"dive": "z", "yaw": "psi"}[plane]
    return {
        "delay": {"actuator_delay_steps": round(realism.ACTUATOR_DELAY / (1 / 128))},
        "rate limit": {"actuator_rate_limit": realism.ACTUATOR_RATE_LIMIT},
        "lag": {"actuator_time_constant": realism.ACTUATOR_TIME_CONSTANT},
        "noise": {"sensor_noise_std": preset["sensor_noise_std"][output]},
        "bias": {"sensor_bias_std": preset["sensor_bias_std"][output]},
        "D_0": {"disturbance": {"force": disturbance["force"], "moment": disturbance["moment"]}},
        "wave": {"disturbance": {"wave": disturbance["wave"]}},
        "current": {"disturbance": {"current": disturbance["current"]}},
        "start": {"initial_state_range": preset["initial_state_range"]},
    }


def _policy(label: str, env, models_dir: str):
    name, design, _ = POLICIES[label]
    if name == "ppo":
        from agents import load_policy  # the shipped (median) seed of benchmarks.compare's `ppo` row

        return load_policy(os.path.join(models_dir, env.unwrapped.spec_plane.name, "model.zip"), env)
    from baselines import make_controller

    return make_controller(name, env, **design)


def run_job(job: tuple[str, str, str, int, str]) -> dict:
    label, plane, realism, episodes, models_dir = job
    from baselines import controller_class

    name = POLICIES[label][0]
    observation = "state" if name == "ppo" else controller_class(name).observation_mode
    if realism in REALISMS:
        env = gym.make(ENV_IDS[plane], observation=observation, realism=realism)
    else:  # one part of the preset (--ablation)
        env = gym.make(ENV_IDS[plane], observation=observation, **ablation_parts(plane)[realism])
    policy = _policy(label, env, models_dir)
    rows = []
    for episode in range(episodes):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            traj = run_episode(env, policy, seed=SEED_BASE + episode)
        m = episode_metrics(traj, plane, env.unwrapped.control_period, env.unwrapped.episode_duration)
        rows.append({"policy": label, "plane": plane, "realism": realism, "seed": SEED_BASE + episode, **m})
    return {"rows": rows}


def _grid(rows: list[dict], plane: str, columns, cell) -> list[str]:
    """One markdown row per policy that ran: `cell(episodes)` for each column (an env setting)."""
    lines = []
    for label in POLICIES:
        selected = [[r for r in rows if r["policy"] == label and r["plane"] == plane and r["realism"] == c] for c in columns]
        if all(selected):
            lines.append(f"| {label} | " + " | ".join(cell(sel) for sel in selected) + " |")
    return lines


def _table(rows: list[dict], plane: str) -> str:
    unit, scale = ("m", 1.0) if plane == "dive" else ("deg", math.degrees(1.0))

    def cell(sel: list[dict]) -> str:
        steady = np.array([r["rms_error_steady"] for r in sel]) * scale
        finite = steady[np.isfinite(steady)]
        rms = f"{np.median(finite):.3g} (median of {finite.size})" if finite.size else "-"
        return f"{rms} | {np.mean([r['failed'] for r in sel]) * 100:.0f} % | {np.mean([r['reached_5pct'] for r in sel]) * 100:.0f} %"

    header = [f"| {plane} policy | steady RMS, thesis env ({unit}) | failed | reached 5 % | steady RMS, realistic ({unit}) | failed | reached 5 % |",
              "|---|---|---|---|---|---|---|"]
    return "\n".join(header + _grid(rows, plane, REALISMS, cell))


def _ablation_table(rows: list[dict], plane: str) -> str:
    parts = list(ablation_parts(plane))
    body = _grid(rows, plane, parts, lambda sel: f"{sum(r['failed'] for r in sel):.0f}/{len(sel)}")
    header = [f"| {plane}: failed episodes | " + " | ".join(parts) + " |", "|---|" + "---|" * len(parts)]
    return "\n".join(header + body)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=cli.number(1, 10_000, integer=True), default=20)
    parser.add_argument("--workers", type=cli.number(1, 64, integer=True), default=2)
    parser.add_argument("--models-dir", default="agents/models")
    parser.add_argument("--policies", default=",".join(POLICIES), help=f"comma-separated subset of {tuple(POLICIES)}")
    parser.add_argument("--out", default="results/realism_check.json")
    parser.add_argument("--force", action="store_true", help="replace an existing --out other than the default")
    parser.add_argument("--ablation", action="store_true", help="one part of the preset at a time: failure rate per part")
    parser.add_argument("--write-docs", action="store_true",
                        help=f"also write the report into {DOCS_PATH} between its markers (every policy: not with a --policies subset)")
    args = parser.parse_args(argv)
    labels = [p.strip() for p in args.policies.split(",") if p.strip()]
    unknown = [p for p in labels if p not in POLICIES]
    if unknown or not labels:
        parser.error(f"--policies {args.policies!r}: unknown {unknown}; valid names are {tuple(POLICIES)}")
    if args.write_docs and sorted(set(labels)) != sorted(POLICIES):
        parser.error(f"--write-docs replaces {DOCS_PATH}'s whole table: every policy must run, not --policies {args.policies!r}")
    cli.check_out_file(parser, args.out, args.force, default="results/realism_check.json")
    jobs = [(label, plane, realism, args.episodes, args.models_dir)
            for label in labels for plane in POLICIES[label][2]
            for realism in (ablation_parts(plane) if args.ablation else REALISMS)]
    command = shlex.join(["python", "-m", "benchmarks.studies.realism_check", *(sys.argv[1:] if argv is None else argv)])
    started, clock, load_start = time.perf_counter(), time.time(), os.getloadavg()[0]
    if args.workers == 1:  # in this process
        rows = [row for job in jobs for row in run_job(job)["rows"]]
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            rows = [row for result in pool.map(run_job, jobs) for row in result["rows"]]
    table = _ablation_table if args.ablation else _table
    report = "\n\n".join(table(rows, plane) for plane in ("dive", "yaw"))
    wall = time.perf_counter() - started
    atomic.write_json(args.out, {"command": command, "episodes": args.episodes, "seed_base": SEED_BASE, "wall_s": wall,
                                 "rows": rows, "report": report})
    print(report)
    print(f"\n{len(rows)} episodes in {wall:.0f} s; rows in {args.out}")
    if args.write_docs:
        from benchmarks.reproduce import run_stamp

        stamp = f"`{command}`, {run_stamp()}: {len(rows)} episodes in {docs_section.wall_and_load(clock, load_start)}."
        docs_section.write_section(DOCS_PATH, *MARKERS[args.ablation], f"{stamp}\n\n{report}")
        print(f"wrote {DOCS_PATH} (between its {'realism_check-ablation' if args.ablation else 'realism_check'} markers)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
