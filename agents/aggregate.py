"""Scores over training seeds: interquartile mean with a stratified-bootstrap CI (rliable), and the median seed.

    python -m agents.aggregate runs/tune/dive        # re-reads the trial folders agents.tune wrote

One score per seed (a trial's mean over its evaluation episodes); the IQM is the mean of the middle
50 % of the seeds' scores (scipy's trim_mean(0.25), rliable's `aggregate_iqm`), its CI the
percentile interval of the IQM over stratified bootstrap resamples of the seeds (rliable's
`get_interval_estimates`, one task). rliable comes with the `scale` extra, which these intervals
need (`pip install ".[scale]"`; the locked install has it).
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import warnings
from typing import Any, NamedTuple

import numpy as np
from scipy import stats

# (metric, higher is better) for each summary metric of agents.trial.evaluate_model
METRICS = (("return", True), ("reached_5pct", True), ("failed", False), ("rms_error_steady_median", False))


class Estimate(NamedTuple):
    iqm: float
    low: float
    high: float
    n_seeds: int
    method: str


def iqm(values) -> float:
    return float(stats.trim_mean(np.asarray(values, dtype=float), 0.25))


def iqm_interval(values, reps: int = 2000, confidence: float = 0.95, seed: int = 0) -> Estimate:
    """IQM of per-seed scores and its stratified-bootstrap percentile CI (rliable's)."""
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or x.size == 0 or not np.isfinite(x).all():
        raise ValueError(f"need one finite score per seed; got {x!r}")
    try:
        from rliable import library, metrics
    except ImportError as err:
        raise ImportError("the IQM interval over seeds needs rliable, from the scale extra: pip install \".[scale]\"") from err
    # rliable 1.2 draws its resampling indices from numpy's global generator (StratifiedBootstrap.update_indices),
    # not from `random_state`: seed that one for a reproducible interval, and put it back after
    saved = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():  # arch's FutureWarning about the random_state that rliable passes
            warnings.simplefilter("ignore", FutureWarning)
            point, interval = library.get_interval_estimates(
                {"scores": x[:, None]}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=reps,
                confidence_interval_size=confidence, random_state=np.random.RandomState(seed))
    finally:
        np.random.set_state(saved)
    return Estimate(float(point["scores"][0]), float(interval["scores"][0, 0]), float(interval["scores"][1, 0]),
                    int(x.size), "rliable stratified bootstrap")


def median_seed(scores: dict[int, float]) -> int:
    """The seed whose score is the median (the lower middle one for an even count; ties: the smaller seed)."""
    ranked = sorted(scores, key=lambda s: (scores[s], s))
    return ranked[(len(ranked) - 1) // 2]


def aggregate(trials: list[dict[str, Any]], reps: int = 2000) -> list[dict[str, Any]]:
    """One row per (env id, algorithm, settings) over its seeds: IQM and CI of each metric, the median
    seed by return and its trial folder (the model to ship), and every seed's score."""
    groups: dict[tuple, list[dict]] = {}
    for t in trials:
        key = (t["env_id"], t["algo"], json.dumps(t["spec"]["hyperparams"], sort_keys=True))
        groups.setdefault(key, []).append(t)
    rows = []
    for (env_id, algo, settings), members in sorted(groups.items()):
        members = sorted(members, key=lambda t: t["spec"]["seed"])
        row: dict[str, Any] = {"env_id": env_id, "algo": algo, "hyperparams": json.loads(settings),
                               "seeds": [t["spec"]["seed"] for t in members]}
        for metric, _ in METRICS:
            values = [t["evaluation"]["summary"][metric] for t in members]
            row[f"{metric}_per_seed"] = values
            finite = [v for v in values if np.isfinite(v)]
            row[metric] = iqm_interval(finite, reps=reps)._asdict() if finite else None
        returns = {t["spec"]["seed"]: t["evaluation"]["summary"]["return"] for t in members}
        chosen = median_seed(returns)
        row["median_seed"] = chosen
        row["median_seed_folder"] = next(t["folder"] for t in members if t["spec"]["seed"] == chosen)
        row["wall_time_s_per_seed"] = [t["wall_time_s"] for t in members]
        rows.append(row)
    return rows


def load_trials(root: str) -> list[dict[str, Any]]:
    """Every finished trial folder under `root` (a trial.json with its evaluation.json), `folder` relative to root."""
    from .trial import load_trial

    trials = []
    for path in sorted(glob.glob(os.path.join(root, "**", "trial.json"), recursive=True)):
        folder = os.path.dirname(path)
        if os.path.isfile(os.path.join(folder, "evaluation.json")):
            trials.append({**load_trial(folder), "folder": os.path.relpath(folder, root)})
    return trials


def markdown(rows: list[dict[str, Any]]) -> str:
    def cell(est, fmt):
        return "n/a" if est is None else f"{est['iqm']:{fmt}} [{est['low']:{fmt}}, {est['high']:{fmt}}]"

    lines = ["| env id | algo | settings | seeds | return IQM [95 % CI] | reached 5 % | failed | steady RMS (median of episodes) | median seed |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        settings = ", ".join(f"{k}={v}" for k, v in r["hyperparams"].items()) or "SB3 defaults"
        lines.append(f"| {r['env_id']} | {r['algo']} | {settings} | {len(r['seeds'])} | {cell(r['return'], '.4g')} | "
                     f"{cell(r['reached_5pct'], '.2f')} | {cell(r['failed'], '.2f')} | {cell(r['rms_error_steady_median'], '.3g')} | "
                     f"{r['median_seed']} (`{r['median_seed_folder']}`) |")
    methods = {r[m]["method"] for r in rows for m, _ in METRICS if r[m] is not None}
    lines.append("")
    lines.append(f"IQM over training seeds; CI: {', '.join(sorted(methods))}, 95 %. Each seed's score: the mean over its evaluation episodes.")
    return "\n".join(lines) + "\n"


def write_summary(root: str, reps: int = 2000) -> list[dict[str, Any]]:
    from . import atomic

    rows = aggregate(load_trials(root), reps=reps)
    atomic.write_json(os.path.join(root, "summary.json"), {"rows": rows})
    atomic.write_text(os.path.join(root, "summary.md"), markdown(rows))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("root", help="an agents.tune --out folder")
    args = parser.parse_args(argv)
    if not os.path.isdir(args.root):
        parser.error(f"root {args.root!r}: no such folder")
    rows = write_summary(args.root)
    if not rows:
        parser.error(f"{args.root!r} holds no finished trial (trial.json with evaluation.json)")
    print(markdown(rows), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
