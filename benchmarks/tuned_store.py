"""baselines/tuned_designs.json (written by benchmarks.tune_classical): a run's winners merged into the designs already there.

A run that tunes some rows (`--rows mpc`) replaces only its own (row, plane, track) keys; every
other key keeps its design, its validation entry and the run that wrote it as they were: JSON
round-trips floats exactly, and each design is one line of the file, so a kept design's line
stays the same text (tests/test_tune_classical.py). The file is written atomically.
"""

from __future__ import annotations

import ast
import json
import os
from typing import Any

from agents import atomic
from baselines.tuned import DESIGNS_PATH as STORE_PATH  # the file baselines reads, wherever the command runs from
ABOUT = ("Classical designs tuned on the validation split by benchmarks.tune_classical (written by benchmarks.tuned_store; "
         "read by baselines.tuned). runs: each command with its date, commit and wall time, and the search settings "
         "where the run recorded them; designs: per (row, plane, track) the design arguments of the row's controller "
         "(row_controller), the run that chose it, and its validation entry.")


def _g(value: float, digits: int):
    """`value` to `digits` significant digits, as the number that text reads back as (int when it has no point)."""
    return ast.literal_eval(f"{value:.{digits}g}")


def validation_entry(result: dict) -> dict:
    """The validation entry of one search's result (`tune_classical.search`)."""
    v, d = result["validation"], result["default_validation"]
    entry = {"return": _g(v["mean_return"], 4), "reached_5pct": _g(v["reached"], 3), "failed": _g(v["failed"], 3),
             "episodes": v["episodes"], "default_return": _g(d["mean_return"], 4), "spent": result["episodes"]}
    if "control_steps" in result:  # counted since the MPC row (the earlier runs counted episodes only)
        entry["control_steps"] = result["control_steps"]
    return entry


def empty() -> dict:
    return {"runs": [], "source": {}, "tuned": {}, "validation": {}, "row_controller": {}}


def from_data(data: dict) -> dict:
    """The store's JSON as {"runs": [{"command", "stamp", "settings"?}], "source": {key: run}, "tuned", "validation",
    "row_controller"}, keys (row, plane, track) in the file's order."""
    out = empty()
    out["runs"] = [dict(run) for run in data["runs"]]
    out["row_controller"] = dict(data["row_controller"])
    for entry in data["designs"]:
        key = (entry["row"], entry["plane"], entry["track"])
        out["tuned"][key], out["validation"][key], out["source"][key] = entry["design"], entry["validation"], entry["run"]
    return out


def read(path: str = STORE_PATH) -> dict:
    """The existing store (`from_data`'s form); empty when there is none."""
    if not os.path.exists(path):
        return empty()
    with open(path) as fh:
        return from_data(json.load(fh))


def merged(results: list[dict], command: str, stamp: str, existing: dict | None = None,
           settings: dict[str, Any] | None = None) -> dict:
    """`existing` (`read`'s) with `results`' keys replaced in place (new keys appended), all written by one new run."""
    old = existing or empty()
    tuned, validation, source = dict(old["tuned"]), dict(old["validation"]), dict(old["source"])
    row_controller = dict(old["row_controller"])
    run = {"command": command, "stamp": stamp, **({"settings": settings} if settings is not None else {})}
    runs = [dict(r) for r in old["runs"]] + [run]
    for r in results:
        key = (r["row"], r["plane"], r["track"])
        tuned[key], validation[key], source[key] = dict(r["design"]), validation_entry(r), len(runs) - 1
        row_controller[r["row"]] = r["controller"]
    used = sorted(set(source.values()))  # runs whose every row was replaced are dropped
    renumber = {old_index: i for i, old_index in enumerate(used)}
    return {"runs": [runs[i] for i in used], "source": {k: renumber[i] for k, i in source.items()}, "tuned": tuned,
            "validation": validation, "row_controller": row_controller}


def text(store: dict) -> str:
    """The store as JSON text: one line per run and per design (diffs show which designs a run changed)."""
    def line(value) -> str:
        return json.dumps(value, allow_nan=False)

    runs = ",\n".join(f"  {line(run)}" for run in store["runs"])
    designs = ",\n".join(
        f"  {line({'row': k[0], 'plane': k[1], 'track': k[2], 'run': store['source'][k], 'design': design, 'validation': store['validation'][k]})}"
        for k, design in store["tuned"].items())
    return (f'{{\n "about": {line(ABOUT)},\n "row_controller": {line(store["row_controller"])},\n'
            f' "runs": [\n{runs}\n ],\n "designs": [\n{designs}\n ]\n}}\n')


def store_text(results: list[dict], command: str, stamp: str, existing: dict | None = None,
               settings: dict[str, Any] | None = None) -> str:
    """The store with `results` (and `existing`'s other keys, if given)."""
    return text(merged(results, command, stamp, existing, settings))


def write(results: list[dict], command: str, stamp: str, path: str = STORE_PATH,
          settings: dict[str, Any] | None = None) -> None:
    """Merge `results` into the store at `path` (atomically: the old file stays whole on an error)."""
    atomic.write_text(path, store_text(results, command, stamp, read(path), settings))
    print(f"wrote {path}")
