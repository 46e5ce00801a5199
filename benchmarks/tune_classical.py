"""Budgeted tuning of the classical controllers on the validation split (issue 15).

    python -m benchmarks.tune_classical --out results/tune_classical.json --write-module   # baselines/tuned.py
    python -m benchmarks.tune_classical --out results/tune_classical.json --render         # tuned.py from that JSON
    python -m benchmarks.tune_classical --rows "servo k=0" --planes dive --tracks nominal --candidates 4 4 --out /tmp/t.json

Rows: "servo k=0" and "servo k=2" (k fixed, the benchmark's two servo rows) over r, q_plant,
q_internal (log-uniform), anti_windup and its gain; "adaptive-yaw" over lam, mu, k_hat0, gamma.
Each (row, plane, track) gets the same budget, spent in three stages with common random numbers
(every candidate sees the same seeds; a stage's candidates run side by side on one vector env):

1. screening: the package default (the benchmark's "thesis settings" row) and `random` log-uniform
   draws over the box below, each on `--screen` validation episodes;
2. local: `local` perturbations (log-normal, sigma `--sigma` decades; anti-windup flipped with
   probability 0.2) of the best three so far, in two generations, on the same screening episodes;
3. confirmation: the best `--finalists` on `--confirm` fresh validation episodes; the winner is the
   best mean return over screening + confirmation episodes (the default always a finalist, so a
   tuned row is never chosen over it on fewer episodes).

The score is the benchmark's own return (the env reward summed over the episode), on the nominal
track's conditions (`realism="thesis"`) or on `realism="realistic"`. Designs that the controller
refuses (no stabilising LQR gain) cost no episode and score -inf. Validation seeds: benchmarks/splits.py
(`check_disjoint` is asserted before any episode). Episodes spent are counted and written.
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
from dataclasses import dataclass

import numpy as np

from baselines import make_controller

from . import cli, splits

ROWS = {  # row: (controller, the design it keeps fixed)
    "servo k=0": ("servo", {"k": 0}),
    "servo k=2": ("servo", {"k": 2}),
    "adaptive-yaw": ("adaptive-yaw", {}),
}
ROW_PLANES = {"servo k=0": ("dive", "yaw"), "servo k=2": ("dive", "yaw"), "adaptive-yaw": ("yaw",)}
# log-uniform search boxes (low, high)
SPACES = {
    "servo": {"r": (1e-6, 1e2), "q_plant": (1e-3, 1e3), "q_internal": (1e-2, 1e6)},
    "adaptive-yaw": {"lam": (1e-3, 1.0), "mu": (1.0, 200.0), "k_hat0": (0.3, 50.0), "gamma": (0.1, 100.0)},
}
ANTI_WINDUP_GAIN = (0.03, 1.0)
MODULE_PATH = "baselines/tuned.py"


@dataclass
class Args:
    rows: list[str]
    planes: list[str]
    tracks: list[str]
    screen: int
    confirm: int
    candidates: list[int]  # random, local
    finalists: int
    sigma: float
    seed: int
    episode_duration: float
    out: str
    write_module: bool
    render: bool


def parse_args(argv: list[str] | None = None) -> Args:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rows", nargs="+", default=list(ROWS), choices=list(ROWS))
    parser.add_argument("--planes", nargs="+", default=list(splits.PLANES), choices=list(splits.PLANES))
    parser.add_argument("--tracks", nargs="+", default=list(splits.TRACK_KWARGS), choices=list(splits.TRACK_KWARGS))
    parser.add_argument("--screen", type=cli.number(2, 1000, integer=True), default=12, help="screening episodes per candidate")
    parser.add_argument("--confirm", type=cli.number(0, 1000, integer=True), default=36, help="fresh episodes per finalist")
    parser.add_argument("--candidates", nargs=2, type=cli.number(0, 1000, integer=True), default=[20, 20],
                        metavar=("RANDOM", "LOCAL"), help="random and local candidates (besides the default)")
    parser.add_argument("--finalists", type=cli.number(1, 100, integer=True), default=3)
    parser.add_argument("--sigma", type=cli.number(0.0, 5.0, low_open=True), default=0.5, help="local step, decades")
    parser.add_argument("--seed", type=cli.number(0, integer=True), default=0, help="seed of the search (not of the episodes)")
    parser.add_argument("--episode-duration", type=cli.number(1.0, 600.0), default=60.0,
                        help="seconds per episode (the benchmark's 60; shorter only for smoke tests)")
    parser.add_argument("--out", required=True, help="JSON of every candidate, the winners and the episodes spent")
    parser.add_argument("--write-module", action="store_true", help=f"also write the winners into {MODULE_PATH}")
    parser.add_argument("--render", action="store_true",
                        help=f"run nothing: write {MODULE_PATH} from the results already in --out")
    ns = parser.parse_args(argv)
    return Args(ns.rows, ns.planes, ns.tracks, ns.screen, ns.confirm, list(ns.candidates), ns.finalists, ns.sigma,
                ns.seed, ns.episode_duration, ns.out, ns.write_module, ns.render)


def _log_uniform(rng: np.random.Generator, low: float, high: float) -> float:
    return float(10.0 ** rng.uniform(math.log10(low), math.log10(high)))


def random_design(rng: np.random.Generator, controller: str) -> dict:
    design = {name: _log_uniform(rng, *box) for name, box in SPACES[controller].items()}
    if controller == "servo" and rng.random() < 0.5:
        design.update(anti_windup=True, anti_windup_gain=_log_uniform(rng, *ANTI_WINDUP_GAIN))
    return design


def perturbed(rng: np.random.Generator, controller: str, design: dict, sigma: float, default: dict) -> dict:
    """A log-normal step from `design` (its missing numbers: `default`'s), kept inside the search box."""
    new = {}
    for name, (low, high) in SPACES[controller].items():
        value = design.get(name, default[name])
        new[name] = float(np.clip(value * 10.0 ** (sigma * rng.standard_normal()), low, high))
    if controller == "servo":
        anti_windup = design.get("anti_windup", False) != (rng.random() < 0.2)
        if anti_windup:
            gain = design.get("anti_windup_gain", _log_uniform(rng, *ANTI_WINDUP_GAIN))
            new.update(anti_windup=True, anti_windup_gain=float(np.clip(gain * 10.0 ** (sigma * rng.standard_normal()), *ANTI_WINDUP_GAIN)))
    return new


class Tuner:
    """One (row, plane, track): every candidate's rows of metrics on shared seeds, and episodes spent."""

    def __init__(self, row: str, plane: str, track: str, episode_duration: float = 60.0):
        self.row, self.plane, self.track = row, plane, track
        self.controller, self.fixed = ROWS[row]
        self.env_id = splits.PLANES[plane]
        self.env_kwargs = {**splits.TRACK_KWARGS[track], "episode_duration": episode_duration}
        self.episodes = 0

    def default_numbers(self) -> dict:
        """The package default's values of the searched names (as the controller resolves them)."""
        env = splits._single_env(self.env_id, splits.FIN_FREQUENCIES[-1], self.env_kwargs)
        built = make_controller(self.controller, env, **self.fixed)
        return {name: getattr(built, name) for name in SPACES[self.controller]}

    def rows_of(self, designs: list[dict], seeds: list[int]) -> list[list[dict] | None]:
        """Per-episode metrics of each design on `seeds` (None: refused), all in one batched run."""
        makers = [lambda env, d={**self.fixed, **design}: make_controller(self.controller, env, **d) for design in designs]
        results = splits.evaluate_many(makers, self.env_id, seeds, splits.VALIDATION_SEED, self.env_kwargs)
        self.episodes += sum(len(rows) for rows in results if rows)
        return results


LOCAL_GENERATIONS = 2  # the local candidates are drawn in this many batches, each around the best so far


def tune(tuner: Tuner, args: Args, rng: np.random.Generator) -> dict:
    screen_seeds = splits.split_seeds(splits.VALIDATION_SEED, 0, args.screen)
    confirm_seeds = splits.split_seeds(splits.VALIDATION_SEED, args.screen, args.confirm)
    candidates: list[dict] = []  # {"design", "rows", "screen": Score | None}

    def add(designs: list[dict]) -> None:
        for design, rows in zip(designs, tuner.rows_of(designs, screen_seeds)):
            candidates.append({"design": design, "rows": rows, "screen": splits.score(rows) if rows else None})

    def value(c: dict) -> float:
        return c["screen"].mean_return if c["screen"] else -math.inf

    default = tuner.default_numbers()
    # the package default (the benchmark's thesis-settings row) and the random draws
    add([{}] + [random_design(rng, tuner.controller) for _ in range(args.candidates[0])])
    for g in range(LOCAL_GENERATIONS):
        count = args.candidates[1] // LOCAL_GENERATIONS + (g < args.candidates[1] % LOCAL_GENERATIONS)
        best = sorted(candidates, key=value, reverse=True)[:3]
        parents = [best[int(rng.integers(len(best)))]["design"] for _ in range(count)]
        if parents:
            add([perturbed(rng, tuner.controller, parent, args.sigma, default) for parent in parents])
    ranked = sorted(candidates[1:], key=value, reverse=True)
    finalists = [candidates[0]] + [c for c in ranked[: args.finalists] if c["screen"]]
    more = tuner.rows_of([c["design"] for c in finalists], confirm_seeds) if args.confirm else [[] for _ in finalists]
    for c, rows in zip(finalists, more):
        c["validation"] = splits.score(c["rows"] + (rows or [])) if c["rows"] else None
    winner = max((c for c in finalists if c["validation"]), key=lambda c: c["validation"].mean_return)
    return {
        "row": tuner.row, "plane": tuner.plane, "track": tuner.track, "controller": tuner.controller,
        "design": {**tuner.fixed, **winner["design"]},
        "validation": winner["validation"]._asdict(),
        "default_validation": candidates[0]["validation"]._asdict(),
        "episodes": tuner.episodes,
        "candidates": [{"design": c["design"], "screen": c["screen"]._asdict() if c["screen"] else None,
                        "validation": c["validation"]._asdict() if c.get("validation") else None} for c in candidates],
        "screen_seeds": [screen_seeds[0], screen_seeds[-1]],
        "confirm_seeds": [confirm_seeds[0], confirm_seeds[-1]] if confirm_seeds else [],
    }


def module_text(results: list[dict], command: str, stamp: str) -> str:
    def fmt(design: dict) -> str:  # full precision: the designs exactly as they were scored
        return "{" + ", ".join(f"{k!r}: {v!r}" for k, v in design.items()) + "}"

    tuned = "\n".join(f"    ({r['row']!r}, {r['plane']!r}, {r['track']!r}): {fmt(r['design'])}," for r in results)
    scores = "\n".join(
        f"    ({r['row']!r}, {r['plane']!r}, {r['track']!r}): {{'return': {r['validation']['mean_return']:.4g}, "
        f"'reached_5pct': {r['validation']['reached']:.3g}, 'failed': {r['validation']['failed']:.3g}, "
        f"'episodes': {r['validation']['episodes']}, 'default_return': {r['default_validation']['mean_return']:.4g}, "
        f"'spent': {r['episodes']}}}," for r in results)
    return f'''"""Classical designs tuned on the validation split (issue 15), written by benchmarks.tune_classical:

    {command}

({stamp}). Keys: (benchmark row, plane, track); values: the design arguments of the row's
controller (`ROW_CONTROLLER`), to pass as `make_controller(ROW_CONTROLLER[row], env, **design)`.
`VALIDATION`: each winner's mean return, reached-5 % and failure fractions on the validation
episodes it was chosen on (benchmarks/splits.py seeds, disjoint from every benchmark track), the
package default's mean return on the same episodes, and the episodes the search spent.
The defaults of every controller stay the thesis-faithful ones; these are opt-in rows.
"""

ROW_CONTROLLER = {{"servo k=0": "servo", "servo k=2": "servo", "adaptive-yaw": "adaptive-yaw"}}

TUNED = {{
{tuned}
}}

VALIDATION = {{
{scores}
}}


def tuned_design(row: str, plane: str, track: str) -> dict:
    """The tuned design of a benchmark row on a plane and track; KeyError naming what exists otherwise."""
    key = (row, plane, track)
    if key not in TUNED:
        raise KeyError(f"no tuned design for {{key}}; tuned: {{sorted(TUNED)}}")
    return dict(TUNED[key])
'''


def write_module(results: list[dict], command: str, stamp: str) -> None:
    with open(MODULE_PATH, "w") as fh:
        fh.write(module_text(results, command, stamp))
    print(f"wrote {MODULE_PATH}")


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.render:
        with open(args.out) as fh:
            record = json.load(fh)
        write_module(record["results"], record["command"], record["stamp"])
        return 0
    splits.check_disjoint()
    rng = np.random.default_rng(args.seed)
    command = "python -m benchmarks.tune_classical " + " ".join(sys.argv[1:] if argv is None else argv)
    results, started = [], time.time()
    for row in args.rows:
        for plane in args.planes:
            if plane not in ROW_PLANES[row]:
                continue
            for track in args.tracks:
                t0 = time.time()
                result = tune(Tuner(row, plane, track, args.episode_duration), args, rng)
                result["wall_s"] = round(time.time() - t0, 1)
                results.append(result)
                v, d = result["validation"], result["default_validation"]
                print(f"{row:13s} {plane:4s} {track:9s} return {v['mean_return']:10.3f} (default {d['mean_return']:10.3f}) "
                      f"reached {v['reached']:.2f} failed {v['failed']:.2f} on {v['episodes']} ep; spent {result['episodes']} ep, "
                      f"{result['wall_s']} s; {result['design']}", flush=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    stamp = f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, git {commit}, {time.time() - started:.0f} s"
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as fh:
        json.dump({"command": command, "stamp": stamp, "args": vars(args), "results": results,
                   "episodes": sum(r["episodes"] for r in results)}, fh, indent=1)
    print(f"episodes spent: {sum(r['episodes'] for r in results)}; {stamp}")
    if args.write_module:
        write_module(results, command, stamp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
