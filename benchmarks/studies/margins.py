"""Delay and noise margins of the servo regulators (thesis settings and tuned), the MPC (its default design) and the shipped PPO agents.

    python -m benchmarks.studies.margins --out results/margins.json --write-docs     # docs/controllers.md table
    python -m benchmarks.studies.margins --planes dive --episodes 4 --out results/margins-quick.json  # a quick look
    python -m benchmarks.studies.margins --policies mpc --out results/margins_mpc.json  # some rows only (not with --write-docs)

For each policy, two sweeps on the thesis env (every other realism feature off, observation="state"):
the actuator transport delay `actuator_delay_steps` (control steps of 1/128 s at 8 Hz, 1/96 s at
6 Hz) and white noise on the measured output `sensor_noise_std` (depth in m, heading in rad: a
float, so the output entry and its state entry are noisy, bauv_gym/realism.py). The levels are
climbed in order; the margin is the largest level before the first one at which fewer than 95 % of
the episodes reach the set point (`reached_5pct`: within 5 % of the set point, or the floor, for
the last 10 s or more, without leaving the envelope). With 20 episodes a level, 95 % = at most one
miss. A level that fails is not retried, so the margin assumes the failure rate grows with the
level (">" marks a policy that passed every level; "none": it misses the 95 % already without delay
or noise, the column "reached, no delay or noise"). Every level runs the same seeds (the margins
split of agents/splits.py, disjoint from the tracks, the tuning and training), fin 6 / 8 Hz
alternating, set point and fin scale drawn from the seed.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import subprocess
import sys
import time
import warnings

from agents import cli, splits

DELAY_STEPS = (0, 1, 2, 3, 4, 6, 8, 12, 16, 24, 32)
NOISE_LEVELS = {  # std of the measured output
    "dive": (0.0, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5),  # m
    "yaw": tuple(math.radians(d) for d in (0.0, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)),  # rad
}
REACHED = 0.95
DOCS_PATH = "docs/results/margins.md"  # --write-docs: the table, between the markers below
BEGIN, END = "<!-- margins:begin -->", "<!-- margins:end -->"
MODELS = {"dive": "agents/models/dive/model.zip", "yaw": "agents/models/yaw/model.zip"}


def policies(plane: str) -> dict:
    """label -> maker(env): servo k = 0 / 2 and the MPC at the package defaults and tuned per track (baselines/tuned.py), and PPO."""
    from baselines import make_controller

    rows = {}
    try:
        from baselines.tuned import TUNED
    except ImportError:
        TUNED = {}

    def tuned(row: str, controller: str) -> None:
        for track in splits.TRACK_KWARGS:
            design = TUNED.get((row, plane, track))
            if design is not None:
                rows[f"{row} tuned ({track})"] = lambda env, d=design: make_controller(controller, env, **d)

    for k in (0, 2):
        rows[f"servo k={k} (thesis)"] = lambda env, k=k: make_controller("servo", env, k=k)
        tuned(f"servo k={k}", "servo")
    rows["ppo"] = lambda env: _ppo(env, plane)
    rows["mpc"] = lambda env: make_controller("mpc", env)  # default design; it reads the env's delay (baselines/mpc.py)
    tuned("mpc", "mpc")
    return rows


def _ppo(env, plane: str):
    from agents import load_policy  # the shipped (median) seed of benchmarks.compare's `ppo` row, as it runs it

    return load_policy(MODELS[plane], env)


def sweep(plane: str, kwarg: str, levels: tuple, makers: dict, seeds: list[int], episode_duration: float = 60.0) -> dict:
    """{label: {"margin": largest passing level or None, "first_fail": level or None, "reached": {level: fraction}}}."""
    env_id = splits.PLANES[plane]
    out = {label: {"margin": None, "first_fail": None, "reached": {}} for label in makers}
    alive = list(makers)
    for level in levels:
        if not alive:
            break
        kwargs = {kwarg: level, "episode_duration": episode_duration} if level else {"episode_duration": episode_duration}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            results = splits.evaluate_many([makers[label] for label in alive], env_id, seeds, splits.MARGINS_SEED, kwargs)
        for label, rows in zip(list(alive), results):
            reached = splits.score(rows).reached if rows else 0.0
            out[label]["reached"][level] = reached
            if reached >= REACHED:
                out[label]["margin"] = level
            else:
                out[label]["first_fail"] = level
                alive.remove(label)
        print(f"  {plane} {kwarg}={level:g}: " + ", ".join(f"{label} {out[label]['reached'][level]:.2f}"
                                                        for label in makers if level in out[label]["reached"]), flush=True)
    return out


def _level(value, unit: str, scale: float = 1.0) -> str:
    return "none" if value is None else f"{value * scale:g}{unit}"


def table(results: dict) -> str:
    lines = ["| plane | policy | reached, no delay or noise | delay margin (steps) | first failing delay | noise margin | first failing noise |",
             "|---|---|---|---|---|---|---|"]
    for plane, rows in results.items():
        unit, scale = (" m", 1.0) if plane == "dive" else (" deg", 180.0 / math.pi)
        for label in rows["delay"]:
            d, n = rows["delay"][label], rows["noise"][label]
            delay = _level(d["margin"], "") if d["first_fail"] is not None else f"> {d['margin']}"
            noise = _level(n["margin"], unit, scale) if n["first_fail"] is not None else f"> {n['margin'] * scale:g}{unit}"
            ideal = d["reached"].get(0, float("nan"))
            lines.append(f"| {plane} | {label} | {ideal:.0%} | {delay} | {_level(d['first_fail'], '')} | {noise} | "
                         f"{_level(n['first_fail'], unit, scale)} |")
    return "\n".join(lines)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--planes", nargs="+", default=list(splits.PLANES), choices=list(splits.PLANES))
    parser.add_argument("--episodes", type=cli.number(1, 1000, integer=True), default=20, help="episodes per level")
    parser.add_argument("--episode-duration", type=cli.number(11.0, 600.0), default=60.0,
                        help="seconds per episode (the benchmark's 60; shorter only for smoke tests)")
    parser.add_argument("--out", required=True, help="JSON of every level's reached fraction")
    parser.add_argument("--policies", nargs="+", metavar="LABEL",
                        help="only these rows (labels as in the table, e.g. mpc 'servo k=2 (thesis)'); default: all")
    parser.add_argument("--write-docs", action="store_true", help=f"also write the table into {DOCS_PATH}")
    args = parser.parse_args(argv)
    if args.policies is not None:
        known = sorted({label for plane in args.planes for label in policies(plane)})
        unknown = [label for label in args.policies if label not in known]
        if unknown:
            parser.error(f"--policies: unknown {unknown}; known: {known}")
        if args.write_docs:
            parser.error("--write-docs writes the whole table: not with --policies")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    splits.check_disjoint()
    seeds = splits.split_seeds(splits.MARGINS_SEED, 0, args.episodes)
    started, results = time.time(), {}
    for plane in args.planes:
        makers = policies(plane)
        if args.policies is not None:
            makers = {label: maker for label, maker in makers.items() if label in args.policies}
        results[plane] = {"delay": sweep(plane, "actuator_delay_steps", DELAY_STEPS, makers, seeds, args.episode_duration),
                          "noise": sweep(plane, "sensor_noise_std", NOISE_LEVELS[plane], makers, seeds, args.episode_duration)}
    text = table(results)
    print(text)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    command = "python -m benchmarks.studies.margins " + " ".join(sys.argv[1:] if argv is None else argv)
    stamp = f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, git {commit}, {time.time() - started:.0f} s"
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as fh:
        json.dump({"command": command, "stamp": stamp, "episodes_per_level": args.episodes, "seeds": [seeds[0], seeds[-1]],
                   "results": results}, fh, indent=1, default=str)
    print(stamp)
    if args.write_docs:
        from benchmarks.docs_section import write_section

        write_section(DOCS_PATH, BEGIN, END, f"`{command}` ({stamp}, {args.episodes} episodes a level):\n\n{text}")
        print(f"wrote {DOCS_PATH}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
