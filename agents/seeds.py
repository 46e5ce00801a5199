"""A multi-seed agent in benchmarks.compare: every training seed's model (each run by agents.load_policy),
and the seeds' scores summarised by their interquartile mean with rliable's CI (agents.aggregate).

A multi-seed agent is the folder an agents.tune recipe installs (`agents/recipes/*-rl.json`,
agents.recipe): the median seed's trial at the top (`model.zip`, `trial.json`, ...), the summary
over seeds, and every seed's model and records under `seeds/seed<k>/`.
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from .aggregate import METRICS, iqm_interval, median_seed
from .trial import episode_summary


def seed_zips(root: str) -> dict[int, str]:
    """Training seed -> `<root>/seed<k>/model.zip`, for every such file (none: {})."""
    found = {}
    for name in sorted(os.listdir(root)) if os.path.isdir(root) else []:
        path = os.path.join(root, name, "model.zip")
        if name.startswith("seed") and name[4:].isdigit() and os.path.isfile(path):
            found[int(name[4:])] = path
    return dict(sorted(found.items()))


def seed_models(folder: str) -> dict[int, str]:
    """Training seed -> its `model.zip` under `<folder>/seeds/seed<k>/`; ValueError when there is none."""
    found = seed_zips(os.path.join(folder, "seeds"))
    if not found:
        raise ValueError(f"{folder!r} holds no seeds/seed<k>/model.zip: not a multi-seed agent "
                         "(python -m agents.recipe agents/recipes/<name>.json --install makes one)")
    return found


def shipped_seed(folder: str) -> int:
    """The training seed of the folder's own model (the median seed agents.recipe ships)."""
    with open(os.path.join(folder, "trial.json")) as fh:
        return int(json.load(fh)["spec"]["seed"])


def over_seeds(episodes_by_seed: dict[int, list[dict[str, Any]]], reps: int = 2000) -> dict[str, Any]:
    """Each seed's score (agents.trial.episode_summary of its episodes: mean return, reached and failed
    fractions, median steady RMS error of the completed episodes), and per metric the IQM over the
    seeds with its 95 % stratified-bootstrap CI (agents.aggregate.iqm_interval: rliable); the
    median seed by return. A metric no seed has a finite score of (every episode failed) is None."""
    seeds = sorted(episodes_by_seed)
    if not seeds or not all(episodes_by_seed[s] for s in seeds):
        raise ValueError(f"need episodes of every seed; got {({s: len(v) for s, v in episodes_by_seed.items()})}")
    scores = {s: episode_summary(episodes_by_seed[s]) for s in seeds}
    out: dict[str, Any] = {"seeds": seeds, "episodes_per_seed": [len(episodes_by_seed[s]) for s in seeds],
                           "per_seed": {m: [scores[s][m] for s in seeds] for m, _ in METRICS},
                           "median_seed": median_seed({s: scores[s]["return"] for s in seeds})}
    for metric, _ in METRICS:
        finite = [v for v in out["per_seed"][metric] if np.isfinite(v)]
        out[metric] = iqm_interval(finite, reps=reps)._asdict() if finite else None
    return out
