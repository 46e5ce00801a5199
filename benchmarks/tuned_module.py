"""baselines/tuned.py as text (written by benchmarks.tune_classical): a run's winners merged into the rows already there.

A run that tunes some rows (`--rows mpc`) replaces only its own (row, plane, track) keys; every
other key keeps its design, its validation entry and the command that wrote it (`RUNS`, `SOURCE`)
as they were, text and values: the kept entries are re-emitted with `repr`, which round-trips
floats exactly (tests/test_tune_classical.py). A module written before `RUNS` existed names its one
command in its docstring; that command is read from there.
"""

from __future__ import annotations

import ast
import os
import re
import runpy

from agents import atomic

MODULE_PATH = "baselines/tuned.py"
_OLD_HEADER = re.compile(r"\n    (python -m benchmarks\.tune_classical[^\n]*)\n\n\(([^)]*)\)")


def _design_text(design: dict) -> str:  # full precision: the designs exactly as they were scored
    return "{" + ", ".join(f"{k!r}: {v!r}" for k, v in design.items()) + "}"


def _g(value: float, digits: int):
    """`value` to `digits` significant digits, as the number that text reads back as (int when it has no point)."""
    return ast.literal_eval(f"{value:.{digits}g}")


def validation_entry(result: dict) -> dict:
    """The VALIDATION entry of one search's result (`tune_classical.search`)."""
    v, d = result["validation"], result["default_validation"]
    entry = {"return": _g(v["mean_return"], 4), "reached_5pct": _g(v["reached"], 3), "failed": _g(v["failed"], 3),
             "episodes": v["episodes"], "default_return": _g(d["mean_return"], 4), "spent": result["episodes"]}
    if "control_steps" in result:  # counted since the MPC row (the earlier runs counted episodes only)
        entry["control_steps"] = result["control_steps"]
    return entry


def empty() -> dict:
    return {"runs": [], "source": {}, "tuned": {}, "validation": {}, "row_controller": {}}


def read(path: str = MODULE_PATH) -> dict:
    """The existing module's rows: {"runs": [(command, stamp)], "source": {key: run}, "tuned", "validation",
    "row_controller"}; empty when there is no module."""
    if not os.path.exists(path):
        return empty()
    ns = runpy.run_path(path)
    if "RUNS" in ns:
        runs, source = list(ns["RUNS"]), dict(ns["SOURCE"])
    else:  # one run, named in the docstring
        found = _OLD_HEADER.search(ns.get("__doc__") or "")
        runs = [found.groups() if found else ("unknown command", "unknown date")]
        source = {key: 0 for key in ns["TUNED"]}
    return {"runs": runs, "source": source, "tuned": dict(ns["TUNED"]), "validation": dict(ns["VALIDATION"]),
            "row_controller": dict(ns["ROW_CONTROLLER"])}


def merged(results: list[dict], command: str, stamp: str, existing: dict | None = None) -> dict:
    """`existing` (`read`'s) with `results`' keys replaced in place (new keys appended), all written by one new run."""
    old = existing or empty()
    tuned, validation, source = dict(old["tuned"]), dict(old["validation"]), dict(old["source"])
    row_controller = dict(old["row_controller"])
    runs = list(old["runs"]) + [(command, stamp)]
    for r in results:
        key = (r["row"], r["plane"], r["track"])
        tuned[key], validation[key], source[key] = dict(r["design"]), validation_entry(r), len(runs) - 1
        row_controller[r["row"]] = r["controller"]
    used = sorted(set(source.values()))  # runs whose every row was replaced are dropped
    renumber = {old_index: i for i, old_index in enumerate(used)}
    return {"runs": [runs[i] for i in used], "source": {k: renumber[i] for k, i in source.items()}, "tuned": tuned,
            "validation": validation, "row_controller": row_controller}


def _without_commit(stamp: str) -> str:
    """A run's stamp as the docstring lists it: date and time; the commit stays in RUNS, the record."""
    return re.sub(r"git [0-9a-f]{7,40}, ", "", stamp)


def text(module: dict) -> str:
    runs = "\n".join(f"    {command}\n        ({_without_commit(stamp)}): "
                     + ", ".join(dict.fromkeys(k[0] for k, i in module["source"].items() if i == n))
                     for n, (command, stamp) in enumerate(module["runs"]))
    tuned = "\n".join(f"    {key!r}: {_design_text(design)}," for key, design in module["tuned"].items())
    scores = "\n".join(f"    {key!r}: {entry!r}," for key, entry in module["validation"].items())
    source = "\n".join(f"    {key!r}: {i}," for key, i in module["source"].items())
    return f'''"""Classical designs tuned on the validation split, written by benchmarks.tune_classical
(`RUNS`: each command with its date, commit and time, and the rows it wrote; `SOURCE`: each key's run):

{runs}

Keys: (benchmark row, plane, track); values: the design arguments of the row's controller
(`ROW_CONTROLLER`), to pass as `make_controller(ROW_CONTROLLER[row], env, **design)`.
`VALIDATION`: each winner's mean return, reached-5 % and failure fractions on the validation
episodes it was chosen on (agents/splits.py seeds, disjoint from every benchmark track), the
package default's mean return on the same episodes, the episodes the search spent and (runs since
the MPC row) the control steps it simulated. The defaults of every controller stay the
thesis-faithful ones; these are opt-in rows.
"""

ROW_CONTROLLER = {module["row_controller"]!r}

RUNS = {module["runs"]!r}

TUNED = {{
{tuned}
}}

VALIDATION = {{
{scores}
}}

SOURCE = {{
{source}
}}


def tuned_design(row: str, plane: str, track: str) -> dict:
    """The tuned design of a benchmark row on a plane and track; KeyError naming what exists otherwise."""
    key = (row, plane, track)
    if key not in TUNED:
        raise KeyError(f"no tuned design for {{key}}; tuned: {{sorted(TUNED)}}")
    return dict(TUNED[key])
'''


def module_text(results: list[dict], command: str, stamp: str, existing: dict | None = None) -> str:
    """The module with `results` (and `existing`'s other keys, if given)."""
    return text(merged(results, command, stamp, existing))


def write(results: list[dict], command: str, stamp: str, path: str = MODULE_PATH) -> None:
    """Merge `results` into the module at `path` (atomically: the old module stays whole on an error)."""
    atomic.write_text(path, module_text(results, command, stamp, read(path)))
    print(f"wrote {path}")
