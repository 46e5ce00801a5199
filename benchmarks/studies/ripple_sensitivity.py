"""Does the verdict depend on the fin ripple? The main benchmark's rankings at several `fin_ripple_scale` values.

    python -m benchmarks.studies.ripple_sensitivity --runs results/ripple/s1 results/ripple/s0.1 results/ripple/s0
    python -m benchmarks.studies.ripple_sensitivity --run --scales 1 0.1 0 --out results/ripple [--write-docs]

Each run is a folder that `python -m benchmarks.compare --fin-ripple-scale S --out FOLDER` wrote (`--run` writes them,
one full main job a scale). For every track and plane it prints the best ranked rows by mean return and by median
steady RMS error at each scale, and whether the winner changes. 1 is the thesis's printed ripple (the default), 0 the
period-mean load only; docs/model.md's fin-ripple section gives the readings and the fitted scale.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from agents import atomic

DOCS_PATH = "docs/results/ripple_sensitivity.md"
RANKINGS = (("return", "mean", "return, mean"), ("rms_error_steady", "median", "steady RMS, median"))
TOP = 3  # rows shown per cell


def load_run(folder: str) -> tuple[float, dict]:
    with open(os.path.join(folder, "compare.json")) as fh:
        data = json.load(fh)
    return float(data["settings"].get("fin_ripple_scale", 1.0)), data


def best_rows(data: dict, track: str, env_id: str, metric: str, statistic: str, policies: set[str] | None = None) -> list[dict]:
    """The ranked entries (best first) of one ranking of a compare run, only those of `policies` if given."""
    for ranking in data["rankings"]:
        if (ranking["track"], ranking["env_id"], ranking["metric"], ranking["statistic"]) == (track, env_id, metric, statistic):
            return [e for e in ranking["entries"] if policies is None or e["policy"] in policies]
    return []


def shared_policies(runs: list[tuple[float, dict]]) -> set[str]:
    """The policies every run ranked somewhere: a winner is compared only among rows that all runs ran."""
    sets = [{e["policy"] for r in data["rankings"] for e in r["entries"]} for _, data in runs]
    return set.intersection(*sets)


def _cell(entries: list[dict]) -> str:
    shown = [f"{e['policy']} {e['value']:.3g}" + (f" ({100 * e['failure_rate']:.0f} % failed)" if e.get("failure_rate") else "")
             for e in entries[:TOP]]
    return "; ".join(shown) if shown else "-"


def table(runs: list[tuple[float, dict]]) -> str:
    scales = [scale for scale, _ in runs]
    header = "| track | plane | ranking | " + " | ".join(f"ripple {s:g}: best {TOP}" for s in scales) + " | winner changes |"
    lines = [header, "|" + "---|" * (len(scales) + 4)]
    first = runs[0][1]
    policies = shared_policies(runs)
    cells = sorted({(r["track"], r["env_id"]) for r in first["rankings"]}, key=lambda c: (("nominal", "held-out", "realistic").index(c[0]), c[1]))
    for track, env_id in cells:
        for metric, statistic, label in RANKINGS:
            per_scale = [best_rows(data, track, env_id, metric, statistic, policies) for _, data in runs]
            winners = {entries[0]["policy"] for entries in per_scale if entries}
            plane = "dive" if "Dive" in env_id else "yaw"
            lines.append(f"| {track} | {plane} | {label} | " + " | ".join(_cell(e) for e in per_scale)
                         + f" | {'yes' if len(winners) > 1 else 'no'} |")
    return "\n".join(lines)


def provenance(runs: list[tuple[float, dict]], command: str) -> str:
    stamps = "; ".join(f"ripple {s:g}: {d['settings'].get('date', '?')}, commit {d['settings'].get('git_commit', '?')}" for s, d in runs)
    return f"`{command}` over `benchmarks.compare` runs ({stamps})."


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", nargs="+", help="folders of benchmarks.compare runs, the reference (scale 1) first")
    parser.add_argument("--run", action="store_true", help="run benchmarks.compare at each of --scales into --out/s<scale>")
    parser.add_argument("--scales", type=float, nargs="+", default=[1.0, 0.1, 0.0])
    parser.add_argument("--out", default="results/ripple")
    parser.add_argument("--write-docs", action="store_true", help=f"also write {DOCS_PATH}")
    args = parser.parse_args(argv)
    if not args.run and not args.runs:
        parser.error("give --runs FOLDER ... or --run")
    folders = args.runs or [os.path.join(args.out, f"s{s:g}") for s in args.scales]
    if args.run:
        for scale, folder in zip(args.scales, folders):
            subprocess.run([sys.executable, "-m", "benchmarks.compare", "--fin-ripple-scale", f"{scale:g}", "--out", folder, "--force"],
                           check=True)
    runs = [load_run(folder) for folder in folders]
    command = "python -m benchmarks.studies.ripple_sensitivity " + " ".join(argv if argv is not None else sys.argv[1:])
    left_out = sorted({e["policy"] for _, d in runs for r in d["rankings"] for e in r["entries"]} - shared_policies(runs))
    note = f"\n\nRows that not every run ran, left out of every column: {', '.join(left_out)}." if left_out else ""
    text = f"{provenance(runs, command.strip())}{note}\n\n{table(runs)}\n"
    print(text)
    if args.write_docs:
        atomic.write_text(DOCS_PATH, "# Ripple sensitivity: the main benchmark's rankings at each fin ripple scale\n\n" + text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
