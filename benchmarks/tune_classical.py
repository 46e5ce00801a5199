"""Budgeted tuning of the classical controllers on the validation split, on Ray Tune.

    python -m benchmarks.tune_classical --num-cpus 2 --out results/tune_classical.json --write-module   # baselines/tuned_designs.json
    python -m benchmarks.tune_classical --rows mpc --workers 1 --num-cpus 1 --out results/tune_mpc.json --write-module
    python -m benchmarks.tune_classical --out results/tune_classical.json --render         # baselines/tuned_designs.json from that JSON
    python -m benchmarks.tune_classical --rows "servo k=0" --planes dive --tracks nominal --candidates 4 4 --out results/tune-quick.json
    python -m benchmarks.tune_classical ... --address auto      # an existing Ray cluster; --workers 0: no Ray at all

Rows: "servo k=0" and "servo k=2" (k fixed, the benchmark's two servo rows) over r, q_plant,
q_internal (log-uniform), anti_windup and its gain; "adaptive-yaw" over lam, mu, k_hat0, gamma;
"adaptive-dive" over gamma_scale, k0 (log-uniform) and the F* roots of `default_f_star_roots`
(`slow_root`, `fast_root`: log-uniform in 1 - z; the nominal plant's stable poles stay); "mpc"
over horizon_periods (log-uniform, rounded), effort_scale, observer_gain, rate_weight (only where a
rate limit or lag makes it enter: the realistic preset) and state_weight (off, or log-uniform).
Each (row, plane, track) of a row gets the same budget (`BUDGET`; the MPC, whose realistic episodes
cost ~50x the servo's, `ROW_BUDGET`), spent in three stages with common random numbers (every
candidate sees the same seeds; a stage's candidates run side by side on vector envs):

1. screening: the package default (the benchmark's "thesis settings" row) and `random` log-uniform
   draws over the box below, each on `--screen` validation episodes;
2. local: `local` perturbations (log-normal, sigma `--sigma` decades; anti-windup / state_weight
   switched on or off with probability 0.2) of the best three so far, in two generations, on the same screening episodes;
3. confirmation: the best `--finalists` on `--confirm` fresh validation episodes; the winner is the
   best mean return over screening + confirmation episodes (the default always a finalist, so a
   tuned row is never chosen over it on fewer episodes).

The score is the benchmark's own return (the env reward summed over the episode), on the nominal
track's conditions (`realism="thesis"`) or on `realism="realistic"`. Designs that the controller
refuses (no stabilising LQR gain) cost no episode and score -inf. Validation seeds: agents/splits.py
(`check_disjoint` is asserted before any episode). Episodes and control steps spent are counted
and written. `--write-module` merges the run's (row, plane, track) keys into baselines/tuned_designs.json
(with the command, its date, commit and wall time, and the search settings) and keeps every other key as it
was (benchmarks/tuned_store.py), so one row can be (re)tuned alone.

Engine: one Ray Tune run (benchmarks/tune_ray.py) on a local instance of --num-cpus CPUs (default
--workers) or the cluster at --address, the Ray start shared with the agents' sweeps
(`agents.cli.start_ray`, agents/tune.py). Each stage's candidates are cut into --workers
slices, one Ray Tune trial each; the searches of the first four rows run in the order above on one
random stream (--seed), each MPC search on its own (`stream`: the same alone or after the others), so the candidates, scores and winners are those of `--workers 0` (everything in this process, no
Ray needed) whatever the slicing or the trials' order (tests/test_tune_classical.py).
Full run (the defaults, the first command above, from a fresh clone, --num-cpus 2): 12 searches x
636 = 7632 episodes in 2020 s on the shared 2-core machine at load ~9-10 (2026-12-13, git 462967e);
its 10 servo / adaptive-yaw winners are bit for bit those of the earlier in-process run (1264 s).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import subprocess
import sys
import time
import zlib
from dataclasses import dataclass

import numpy as np

from agents import atomic, cli, splits
from baselines import controller_class, make_controller

from . import tuned_store

# baselines/tuned_designs.json: its path, its text for some results, and the merge of a run's winners into it
STORE_PATH, store_text, write_store = tuned_store.STORE_PATH, tuned_store.store_text, tuned_store.write

ROWS = {  # row: (controller, the design it keeps fixed)
    "servo k=0": ("servo", {"k": 0}),
    "servo k=2": ("servo", {"k": 2}),
    "adaptive-yaw": ("adaptive-yaw", {}),
    "adaptive-dive": ("adaptive-dive", {}),
    "mpc": ("mpc", {}),
}
ROW_PLANES = {"servo k=0": ("dive", "yaw"), "servo k=2": ("dive", "yaw"), "adaptive-yaw": ("yaw",),
              "adaptive-dive": ("dive",), "mpc": ("dive", "yaw")}
# the rows of the first runs draw their candidates from one random stream, in the order above; any
# other row draws each (row, plane, track) search from its own stream (`stream`), so its candidates
# are the same whether it runs alone (`--rows mpc`) or after the others
SHARED_STREAM_ROWS = ("servo k=0", "servo k=2", "adaptive-yaw", "adaptive-dive")
# log-uniform search boxes (low, high)
SPACES = {
    "servo": {"r": (1e-6, 1e2), "q_plant": (1e-3, 1e3), "q_internal": (1e-2, 1e6)},
    "adaptive-yaw": {"lam": (1e-3, 1.0), "mu": (1.0, 200.0), "k_hat0": (0.3, 50.0), "gamma": (0.1, 100.0)},
    "adaptive-dive": {"gamma_scale": (1e-4, 1.9), "k0": (1e-2, 1e2), "slow_root": (0.7, 0.995), "fast_root": (0.05, 0.95)},
    # rate_weight only where the env's actuator has a rate limit or lag (the realistic preset): `Tuner.space`
    "mpc": {"horizon_periods": (1, 6), "effort_scale": (1e-3, 1e2), "observer_gain": (1e-2, 1.0),
            "rate_weight": (0.3, 100.0)},
}
# F* roots: log-uniform in the distance 1 - z from the unit circle (a root's speed), not in z
GAP_NAMES = {"slow_root", "fast_root"}
INTEGER_NAMES = {"horizon_periods"}  # drawn and stepped log-uniform / log-normal, then rounded
ANTI_WINDUP_GAIN = (0.03, 1.0)
# a design value that is off (absent: the package default) or on, log-uniform in its box; the flags it sets
SWITCHED = {"servo": ("anti_windup_gain", ANTI_WINDUP_GAIN, {"anti_windup": True}),
            "mpc": ("state_weight", (1e-3, 10.0), {})}
# the budget of each search: screening episodes, confirmation episodes, (random, local) candidates,
# finalists; the command-line options, where given, override it for every row. The MPC's episodes
# cost 0.2-0.8 / 2.5-6 CPU s (thesis env / realistic preset, horizon 3-6: OSQP on most realistic
# steps) against the servo's 0.05 s, so it gets a smaller budget (docs/controllers.md, "Tuning with a budget")
BUDGET = {"screen": 12, "confirm": 36, "candidates": [20, 20], "finalists": 3}
ROW_BUDGET = {"mpc": {"screen": 4, "confirm": 8, "candidates": [10, 10], "finalists": 2}}


@dataclass
class Args:
    rows: list[str]
    planes: list[str]
    tracks: list[str]
    screen: int | None  # None: the row's budget (`budget`)
    confirm: int | None
    candidates: list[int] | None  # random, local
    finalists: int | None
    sigma: float
    seed: int
    episode_duration: float
    out: str
    write_module: bool
    render: bool
    workers: int  # Ray Tune trials at once (a stage's slices); 0: no Ray, in this process
    address: str | None
    num_cpus: int | None
    object_store_mb: int


def parse_args(argv: list[str] | None = None) -> Args:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rows", nargs="+", default=list(ROWS), choices=list(ROWS))
    parser.add_argument("--planes", nargs="+", default=list(splits.PLANES), choices=list(splits.PLANES))
    parser.add_argument("--tracks", nargs="+", default=list(splits.TRACK_KWARGS), choices=list(splits.TRACK_KWARGS))

    def row_budgets(name: str) -> str:
        return f"; default: {BUDGET[name]}, " + ", ".join(f"{row}: {b[name]}" for row, b in ROW_BUDGET.items())

    parser.add_argument("--screen", type=cli.number(2, 1000, integer=True),
                        help="screening episodes per candidate" + row_budgets("screen"))
    parser.add_argument("--confirm", type=cli.number(0, 1000, integer=True),
                        help="fresh episodes per finalist" + row_budgets("confirm"))
    parser.add_argument("--candidates", nargs=2, type=cli.number(0, 1000, integer=True), metavar=("RANDOM", "LOCAL"),
                        help="random and local candidates, besides the default" + row_budgets("candidates"))
    parser.add_argument("--finalists", type=cli.number(1, 100, integer=True),
                        help="finalists besides the default" + row_budgets("finalists"))
    parser.add_argument("--sigma", type=cli.number(0.0, 5.0, low_open=True), default=0.5, help="local step, decades")
    parser.add_argument("--seed", type=cli.number(0, integer=True), default=0, help="seed of the search (not of the episodes)")
    parser.add_argument("--episode-duration", type=cli.number(1.0, 600.0), default=60.0,
                        help="seconds per episode (the benchmark's 60; shorter only for smoke tests)")
    parser.add_argument("--out", required=True, help="JSON of every candidate, the winners and the episodes spent")
    parser.add_argument("--write-module", action="store_true", help=f"also write the winners into {STORE_PATH}")
    parser.add_argument("--render", action="store_true",
                        help=f"run nothing: write {STORE_PATH} from the results already in --out")
    parser.add_argument("--workers", type=cli.number(0, 1000, integer=True), default=2,
                        help="Ray Tune trials at once, each a slice of a stage's candidates on one CPU (local "
                             "instance: --num-cpus defaults to this); 0: no Ray, everything in this process")
    cli.add_ray_arguments(parser)
    ns = parser.parse_args(argv)
    candidates = None if ns.candidates is None else list(ns.candidates)
    return Args(ns.rows, ns.planes, ns.tracks, ns.screen, ns.confirm, candidates, ns.finalists, ns.sigma,
                ns.seed, ns.episode_duration, ns.out, ns.write_module, ns.render, ns.workers, ns.address, ns.num_cpus,
                ns.object_store_mb)


def _log_uniform(rng: np.random.Generator, low: float, high: float) -> float:
    return float(10.0 ** rng.uniform(math.log10(low), math.log10(high)))


def _draw(rng: np.random.Generator, name: str, low: float, high: float):
    if name in GAP_NAMES:
        return 1.0 - _log_uniform(rng, 1.0 - high, 1.0 - low)
    value = _log_uniform(rng, low, high)
    return int(round(value)) if name in INTEGER_NAMES else value


def _step(rng: np.random.Generator, name: str, value, sigma: float, low: float, high: float):
    if name in GAP_NAMES:
        return 1.0 - float(np.clip((1.0 - value) * 10.0 ** (sigma * rng.standard_normal()), 1.0 - high, 1.0 - low))
    new = float(np.clip(value * 10.0 ** (sigma * rng.standard_normal()), low, high))
    return int(np.clip(round(new), low, high)) if name in INTEGER_NAMES else new


def random_design(rng: np.random.Generator, controller: str, space: dict | None = None) -> dict:
    """A draw from the controller's box (`space`: a part of SPACES[controller]; default all of it)."""
    design = {name: _draw(rng, name, low, high) for name, (low, high) in (space or SPACES[controller]).items()}
    if controller in SWITCHED and rng.random() < 0.5:
        name, box, flags = SWITCHED[controller]
        design.update({**flags, name: _log_uniform(rng, *box)})
    return design


def perturbed(rng: np.random.Generator, controller: str, design: dict, sigma: float, default: dict,
              space: dict | None = None) -> dict:
    """A log-normal step from `design` (its missing numbers: `default`'s), kept inside the search box;
    a switched value (SWITCHED) flips on / off with probability 0.2."""
    new = {name: _step(rng, name, design.get(name, default[name]), sigma, low, high)
           for name, (low, high) in (space or SPACES[controller]).items()}
    if controller in SWITCHED:
        name, box, flags = SWITCHED[controller]
        if (name in design) != (rng.random() < 0.2):
            value = design.get(name, _log_uniform(rng, *box))  # drawn (a random number used) even when kept
            new.update({**flags, name: float(np.clip(value * 10.0 ** (sigma * rng.standard_normal()), *box))})
    return new


def search_settings(args: Args, rows: list[str]) -> dict:
    """What decided a run's candidates and scores besides the code (the store's record of the run)."""
    return {"seed": args.seed, "episode_duration": args.episode_duration, "sigma": args.sigma,
            "budgets": {row: budget(args, row) for row in dict.fromkeys(rows)}}


def budget(args: Args, row: str) -> dict:
    """The row's budget (ROW_BUDGET, else BUDGET) with the options given on the command line."""
    given = {"screen": args.screen, "confirm": args.confirm, "candidates": args.candidates, "finalists": args.finalists}
    return {**BUDGET, **ROW_BUDGET.get(row, {}), **{k: v for k, v in given.items() if v is not None}}


def stream(seed: int, key: tuple) -> np.random.Generator:
    """The random stream of one search of a row outside SHARED_STREAM_ROWS: (seed, the key's CRC-32)."""
    return np.random.default_rng([seed, zlib.crc32(repr(tuple(key)).encode())])


class _Counted:
    """A policy whose batches count the control steps they are asked for (every vehicle of the batch,
    every step of its vector env: an episode that ends early is stepped on until the env's last ends)."""

    def __init__(self, policy, counter: list[int]):
        self.policy, self.counter = policy, counter

    def batch(self, n: int):
        inner, counter = self.policy.batch(n), self.counter

        class Batch:
            def reset(self, env=None):
                inner.reset(env)

            def act(self, observations):
                counter[0] += len(observations)
                return inner.act(observations)

        return Batch()


class Tuner:
    """One (row, plane, track): its env, its controller's package default, and batched evaluations."""

    def __init__(self, row: str, plane: str, track: str, episode_duration: float = 60.0):
        self.row, self.plane, self.track = row, plane, track
        self.controller, self.fixed = ROWS[row]
        self.env_id = splits.PLANES[plane]
        self.env_kwargs = {**splits.TRACK_KWARGS[track], "episode_duration": episode_duration}
        self.observation = controller_class(self.controller).observation_mode

    def _default(self):
        env = splits._single_env(self.env_id, splits.FIN_FREQUENCIES[-1], self.env_kwargs, self.observation)
        return make_controller(self.controller, env, **self.fixed)

    def space(self) -> dict:
        """The searched part of SPACES: the MPC's rate_weight only where it enters (a rate limit or lag)."""
        space = dict(SPACES[self.controller])
        if self.controller == "mpc" and not self._default().rate_augmented:
            del space["rate_weight"]
        return space

    def default_numbers(self) -> dict:
        """The package default's values of the searched names (as the controller resolves them)."""
        built = self._default()
        owner = getattr(built, "settings", built)  # adaptive-dive keeps its design in a dataclass
        return {name: getattr(owner, name) for name in self.space()}

    def rows_of(self, designs: list[dict], seeds: list[int]) -> list[list[dict] | None]:
        """Per-episode metrics of each design on `seeds` (None: refused), all in one batched run; each
        row also holds `control_steps`, its design's simulated steps shared equally over its episodes."""
        counters = [[0] for _ in designs]
        makers = [lambda env, d={**self.fixed, **design}, c=c: _Counted(make_controller(self.controller, env, **d), c)
                  for design, c in zip(designs, counters)]
        results = splits.evaluate_many(makers, self.env_id, seeds, splits.VALIDATION_SEED, self.env_kwargs, self.observation)
        for rows, (steps,) in zip(results, counters):
            for row in rows or []:
                row["control_steps"] = steps / len(rows)
        return results


def rows_of_request(request: dict) -> list[list[dict] | None]:
    """One Ray Tune trial's rows (benchmarks.tune_ray, handed this function: it imports nothing of this module)."""
    tuner = Tuner(*request["key"], episode_duration=request["episode_duration"])
    return tuner.rows_of(request["designs"], request["seeds"])


LOCAL_GENERATIONS = 2  # the local candidates are drawn in this many batches, each around the best so far


def search(tuner: Tuner, args: Args, rng: np.random.Generator):
    """The staged search of one (row, plane, track) as a generator: it yields each stage's request
    `(designs, seeds)`, is sent back each design's per-episode rows (None: refused), and returns the
    result record. Who evaluates (`run_local`, or Ray Tune trials: benchmarks/tune_ray.py) cannot
    change a candidate: they come from `rng` and the scores alone."""
    b = budget(args, tuner.row)
    screen_seeds = splits.split_seeds(splits.VALIDATION_SEED, 0, b["screen"])
    confirm_seeds = splits.split_seeds(splits.VALIDATION_SEED, b["screen"], b["confirm"])
    candidates: list[dict] = []  # {"design", "rows", "screen": Score | None}
    episodes, steps = 0, 0.0

    def spent(results: list) -> int:
        nonlocal steps
        steps += sum(row.get("control_steps", 0.0) for rows in results if rows for row in rows)
        return sum(len(rows) for rows in results if rows)

    def value(c: dict) -> float:
        return c["screen"].mean_return if c["screen"] else -math.inf

    space, default = tuner.space(), tuner.default_numbers()
    # the package default (the benchmark's thesis-settings row) and the random draws
    batches = [[{}] + [random_design(rng, tuner.controller, space) for _ in range(b["candidates"][0])]]
    for g in range(LOCAL_GENERATIONS + 1):
        for designs in batches:
            results = yield designs, screen_seeds
            episodes += spent(results)
            candidates += [{"design": d, "rows": rows, "screen": splits.score(rows) if rows else None}
                           for d, rows in zip(designs, results)]
        if g == LOCAL_GENERATIONS:
            break
        count = b["candidates"][1] // LOCAL_GENERATIONS + (g < b["candidates"][1] % LOCAL_GENERATIONS)
        best = sorted(candidates, key=value, reverse=True)[:3]
        parents = [best[int(rng.integers(len(best)))]["design"] for _ in range(count)]
        batches = [[perturbed(rng, tuner.controller, parent, args.sigma, default, space) for parent in parents]] if parents else []
    ranked = sorted(candidates[1:], key=value, reverse=True)
    finalists = [candidates[0]] + [c for c in ranked[: b["finalists"]] if c["screen"]]
    more = [[] for _ in finalists]
    if b["confirm"]:
        more = yield [c["design"] for c in finalists], confirm_seeds
        episodes += spent(more)
    for c, rows in zip(finalists, more):
        c["validation"] = splits.score(c["rows"] + (rows or [])) if c["rows"] else None
    winner = max((c for c in finalists if c["validation"]), key=lambda c: c["validation"].mean_return)
    return {
        "row": tuner.row, "plane": tuner.plane, "track": tuner.track, "controller": tuner.controller,
        "design": {**tuner.fixed, **winner["design"]},
        "validation": winner["validation"]._asdict(),
        "default_validation": candidates[0]["validation"]._asdict(),
        "episodes": episodes,
        "control_steps": int(round(steps)),
        "budget": b,
        "candidates": [{"design": c["design"], "screen": c["screen"]._asdict() if c["screen"] else None,
                        "validation": c["validation"]._asdict() if c.get("validation") else None} for c in candidates],
        "screen_seeds": [screen_seeds[0], screen_seeds[-1]],
        "confirm_seeds": [confirm_seeds[0], confirm_seeds[-1]] if confirm_seeds else [],
    }


def run_local(steps, evaluate) -> dict:
    """Drive one `search` generator to its result in this process, `evaluate(designs, seeds)` answering."""
    try:
        request = next(steps)
        while True:
            request = steps.send(evaluate(*request))
    except StopIteration as done:
        return done.value


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.render:
        with open(args.out) as fh:
            record = json.load(fh)
        rows = [r["row"] for r in record["results"]]
        settings = search_settings(Args(**record["args"]), rows) if "args" in record else None
        write_store(record["results"], record["command"], record["stamp"], settings=settings)
        return 0
    splits.check_disjoint()
    rng = np.random.default_rng(args.seed)
    command = "python -m benchmarks.tune_classical " + " ".join(sys.argv[1:] if argv is None else argv)
    keys = [(row, plane, track) for row in args.rows for plane in args.planes if plane in ROW_PLANES[row]
            for track in args.tracks]
    # one random stream for the searches of SHARED_STREAM_ROWS, taken in this order, and one for each other
    # search: the candidates depend on --seed and the scores only
    tuners = [Tuner(*key, args.episode_duration) for key in keys]
    rngs = [rng if key[0] in SHARED_STREAM_ROWS else stream(args.seed, key) for key in keys]
    results, started = [], time.time()

    def done(key: tuple, result: dict, wall_s: float) -> None:
        result["wall_s"] = round(wall_s, 1)
        results.append(result)
        v, d = result["validation"], result["default_validation"]
        print(f"{key[0]:13s} {key[1]:4s} {key[2]:9s} return {v['mean_return']:10.3f} (default {d['mean_return']:10.3f}) "
              f"reached {v['reached']:.2f} failed {v['failed']:.2f} on {v['episodes']} ep; spent {result['episodes']} ep, "
              f"{result['control_steps']} control steps, {result['wall_s']} s; {result['design']}", flush=True)

    if args.workers == 0:
        for key, tuner, stream_ in zip(keys, tuners, rngs):
            t0 = time.time()
            done(key, run_local(search(tuner, args, stream_), tuner.rows_of), time.time() - t0)
    else:
        from . import tune_classical as importable  # under `python -m` this module is __main__, which no Ray worker can import
        from . import tune_ray

        tune_ray.run(((key, search(tuner, args, stream_)) for key, tuner, stream_ in zip(keys, tuners, rngs)), args, done,
                     importable.rows_of_request)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    stamp = f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, git {commit}, {time.time() - started:.0f} s"
    atomic.write_json(args.out, {"command": command, "stamp": stamp, "args": vars(args), "results": results,
                                 "episodes": sum(r["episodes"] for r in results),
                                 "control_steps": sum(r["control_steps"] for r in results)}, indent=1)
    print(f"episodes spent: {sum(r['episodes'] for r in results)}, control steps "
          f"{sum(r['control_steps'] for r in results)}; {stamp}")
    if args.write_module:
        write_store(results, command, stamp, settings=search_settings(args, [r["row"] for r in results]))
    return 0


if __name__ == "__main__":
    cli.run_main(main, "benchmarks.tune_classical")
