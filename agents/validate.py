"""Agents against the best classical rows on a validation split, realistic and nominal conditions.

    python -m agents.validate --plane dive --agent realistic=runs/real/b_dive/BAUVDiveRealisticRL-v0/ppo/default \\
        --agent ppo-rl=agents/models/dive-rl/seeds --classical "servo k=2 tuned" --episodes 40 --json out.json

Every `--agent NAME=FOLDER` is a multi-seed agent: each `seed<k>/model.zip` under FOLDER (an
agents.tune settings folder, or a shipped model's `seeds/`) runs as agents.load_policy runs it (the float64 actor).
Every `--classical LABEL` is a row of the comparison's policy table (agents.policy_table: its
tuned design for the track, as benchmarks.compare runs it). All of them run the same episodes:
seeds `VALIDATION_SEED + START + i` of agents.splits (fin 6 Hz for even i, 8 Hz for odd, set point, fin scale and every realism draw
from the seed), i < --episodes, START = --start (5000 by default: past the episodes
benchmarks.tune_classical screens and confirms its designs on, so no row was chosen on them),
disjoint from every comparison track and training seed (agents.splits.check_disjoint, run
first). Conditions: `realistic` (`realism="realistic"`) and `nominal` (the thesis env).

Per agent: each seed's score (agents.trial.episode_summary: mean return, reached and failed
fractions, median steady RMS error of the completed episodes) and the IQM over seeds with
rliable's 95 % stratified-bootstrap CI (agents.seeds.over_seeds); per classical row its score on
the same episodes, and a percentile-bootstrap 95 % CI of its mean return over the episodes.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

import numpy as np

from bauv_gym.evaluation import bootstrap_ci

from . import atomic, cli

CONDITIONS = {"realistic": {"realism": "realistic"}, "nominal": {}}
PLANE_IDS = {"dive": "BAUVDive-v0", "yaw": "BAUVYaw-v0"}
START = 5000


def seed_folders(folder: str) -> dict[int, str]:
    """Training seed -> model.zip of every `seed<k>/` under `folder`; ValueError when there is none."""
    from .seeds import seed_zips

    found = seed_zips(folder)
    if not found:
        raise ValueError(f"{folder!r} holds no seed<k>/model.zip")
    return found


def classical_maker(label: str, plane: str, condition: str):
    """(maker(env), observation mode) of the policy table's row `label`, designed as benchmarks.compare designs it on the track."""
    from baselines import make_controller
    from baselines.tuned import tuned_design

    from .policy_table import POLICIES, TUNED_FOR, observation_mode

    specs = {p.label: p for p in POLICIES}
    if label not in specs:
        raise ValueError(f"--classical {label!r} is not a row of benchmarks.compare; rows: {sorted(specs)}")
    spec = specs[label]
    design = dict(spec.design)
    if spec.tuned_row is not None:
        design.update(tuned_design(spec.tuned_row, plane, TUNED_FOR[condition]))
    return (lambda env: make_controller(spec.controller, env, **design)), observation_mode(spec)


def bootstrap_mean(values, reps: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """(mean, low, high): the mean of `values` and its 95 % percentile-bootstrap interval
    (bauv_gym.evaluation.bootstrap_ci with method="percentile", the method docs/rl.md's figures used)."""
    x = np.asarray(values, dtype=float)
    return (float(x.mean()), *bootstrap_ci(x, np.mean, n_resamples=reps, seed=seed, method="percentile"))


def validate(plane: str, agents: dict[str, str], classical: list[str], episodes: int, start: int = START) -> dict[str, Any]:
    from . import splits
    from .loader import load_policy
    from .seeds import over_seeds
    from .trial import episode_summary

    splits.check_disjoint()
    seeds = splits.split_seeds(splits.VALIDATION_SEED, start, episodes)
    env_id = PLANE_IDS[plane]
    out: dict[str, Any] = {"plane": plane, "seeds": [seeds[0], seeds[-1]], "episodes": episodes, "conditions": {}}
    for condition, kwargs in CONDITIONS.items():
        results: dict[str, Any] = {}
        names, makers = [], []
        for name, folder in agents.items():
            for k, path in seed_folders(folder).items():
                names.append((name, k))
                makers.append(lambda env, path=path: load_policy(path, env))
        rows = splits.evaluate_many(makers, env_id, seeds, splits.VALIDATION_SEED, kwargs, "state")
        by_agent: dict[str, dict[int, list]] = {}
        for (name, k), r in zip(names, rows):
            if r is None:  # a model that observes the applied angle, on the nominal env's ideal actuator
                results[name] = {"kind": "agent", "folder": agents[name], "not_run": "agents.load_policy refused this env"}
                continue
            by_agent.setdefault(name, {})[k] = r
        for name, episodes_by_seed in by_agent.items():
            if name not in results:
                results[name] = {"kind": "agent", "folder": agents[name], **over_seeds(episodes_by_seed)}
        for label in classical:
            maker, mode = classical_maker(label, plane, condition)
            rows = splits.evaluate(maker, env_id, seeds, splits.VALIDATION_SEED, kwargs, mode)
            if rows is None:
                raise ValueError(f"--classical {label!r} cannot be built on {env_id} ({condition})")
            results[label] = {"kind": "classical", **episode_summary(rows),
                              "return_mean_ci": bootstrap_mean([r["return"] for r in rows])}
        out["conditions"][condition] = results
    return out


def _fmt(v) -> str:
    return "nan" if v is None or not np.isfinite(v) else f"{v:.4g}"


def markdown(result: dict[str, Any]) -> str:
    unit = "m" if result["plane"] == "dive" else "rad"
    lines = [f"{result['plane']}: {result['episodes']} episodes, seeds {result['seeds'][0]}-{result['seeds'][1]}", "",
             f"| condition | policy | seeds | return [95 % CI] | steady RMS ({unit}), median | failed | reached 5 % |",
             "|---|---|---|---|---|---|---|"]
    for condition, results in result["conditions"].items():
        for name, r in results.items():
            if "not_run" in r:
                lines.append(f"| {condition} | {name} | - | not run: {r['not_run']} (it observes the applied angle) | | | |")
            elif r["kind"] == "agent":
                est = {m: r[m] for m in ("return", "rms_error_steady_median", "failed", "reached_5pct")}
                cell = {m: "nan" if e is None else f"{_fmt(e['iqm'])}" + (f" [{_fmt(e['low'])}, {_fmt(e['high'])}]" if m == "return" else "")
                        for m, e in est.items()}
                lines.append(f"| {condition} | {name} (IQM over seeds) | {len(r['seeds'])} | {cell['return']} | "
                             f"{cell['rms_error_steady_median']} | {cell['failed']} | {cell['reached_5pct']} |")
            else:
                mean, low, high = r["return_mean_ci"]
                lines.append(f"| {condition} | {name} | - | {_fmt(mean)} [{_fmt(low)}, {_fmt(high)}] | "
                             f"{_fmt(r['rms_error_steady_median'])} | {_fmt(r['failed'])} | {_fmt(r['reached_5pct'])} |")
    return "\n".join(lines) + "\n"


def _named(text: str) -> tuple[str, str]:
    name, sep, folder = text.partition("=")
    if not sep or not name or not os.path.isdir(folder):
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=FOLDER with an existing folder")
    return name, folder


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--plane", choices=sorted(PLANE_IDS), required=True)
    parser.add_argument("--agent", nargs="+", type=_named, default=[], metavar="NAME=FOLDER")
    parser.add_argument("--classical", nargs="+", default=[], metavar="LABEL")
    parser.add_argument("--episodes", type=cli.number(1, 5000, integer=True), default=40)
    parser.add_argument("--start", type=cli.number(0, 9000, integer=True), default=START)
    parser.add_argument("--json", help="write the result here (refuses to overwrite without --force)")
    parser.add_argument("--force", action="store_true")
    args = parser.parse_args(argv)
    if args.json and os.path.exists(args.json) and not args.force:
        parser.error(f"--json {args.json!r} exists; pass --force to overwrite it")
    try:
        result = validate(args.plane, dict(args.agent), args.classical, args.episodes, args.start)
    except ValueError as err:
        parser.error(str(err))
    result["command"] = "python -m agents.validate " + " ".join(sys.argv[1:] if argv is None else argv)
    if args.json:
        atomic.write_json(args.json, result)
    print(markdown(result), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
