"""Classical designs tuned on the validation split: baselines/tuned_designs.json, written by benchmarks.tune_classical
(through benchmarks.tuned_store), read here.

Keys: (benchmark row, plane, track); values (`TUNED`): the design arguments of the row's controller
(`ROW_CONTROLLER`), to pass as `make_controller(ROW_CONTROLLER[row], env, **design)`.
`VALIDATION`: each winner's mean return, reached-5 % and failure fractions on the validation
episodes it was chosen on (agents/splits.py seeds, disjoint from every benchmark track), the
package default's mean return on the same episodes, the episodes the search spent and (runs since
the MPC row) the control steps it simulated. `RUNS`: each run's (command, its date, commit and wall time);
`SOURCE`: each key's run; `RUN_SETTINGS`: each run's search settings (seed, episode length, step, budgets per row).
The defaults of every controller stay the thesis-faithful ones; these are opt-in rows.
"""

from __future__ import annotations

import json
import os
from typing import Any

Key = tuple[str, str, str]
DESIGNS_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "tuned_designs.json")


def _load(path: str = DESIGNS_PATH) -> tuple[dict, list, list, dict, dict, dict]:
    with open(path) as fh:
        data = json.load(fh)
    tuned: dict[Key, dict[str, Any]] = {}
    validation: dict[Key, dict[str, Any]] = {}
    source: dict[Key, int] = {}
    for entry in data["designs"]:
        key = (entry["row"], entry["plane"], entry["track"])
        tuned[key], validation[key], source[key] = entry["design"], entry["validation"], entry["run"]
    runs = [(run["command"], run["stamp"]) for run in data["runs"]]
    settings = [run.get("settings") for run in data["runs"]]
    return dict(data["row_controller"]), runs, settings, tuned, validation, source


ROW_CONTROLLER, RUNS, RUN_SETTINGS, TUNED, VALIDATION, SOURCE = _load()


def tuned_design(row: str, plane: str, track: str) -> dict:
    """The tuned design of a benchmark row on a plane and track; KeyError naming what exists otherwise."""
    key = (row, plane, track)
    if key not in TUNED:
        raise KeyError(f"no tuned design for {key}; tuned: {sorted(TUNED)}")
    return dict(TUNED[key])
