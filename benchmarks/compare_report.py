"""benchmarks.compare's statistics, tables, figures and docs (the numbers come from bauv_gym.evaluation)."""

from __future__ import annotations

import io
import math
import os

import numpy as np

from bauv_gym import realism
from bauv_gym.evaluation import bootstrap_ci, cvar_worst, summarize, wilson_interval
from bauv_gym.plotting_style import REFERENCE_STYLE, policy_styles

from agents import atomic, tracks
from agents.tracks import ENV_IDS, TRACKS

from . import docs_section

DOCS_PATH = "docs/results/compare.md"  # --write-docs: the full tables, the whole file
SUMMARY_PATH = "docs/results/summary.md"  # --write-docs: the summary section, between its markers
FIGURES_DIR = "docs/figures"  # --write-docs copies the run's figures here
SUMMARY_BEGIN = "<!-- compare:begin (written by python -m benchmarks.compare --write-docs) -->"
SUMMARY_END = "<!-- compare:end -->"

# name, label, kind: "error" (m / deg), "angle" (deg), "rate" (deg/s), "plain"
METRICS = (
    ("return", "return", "plain"),
    ("rms_error", "RMS error", "error"),
    ("rms_error_steady", "RMS error, steady", "error"),
    ("max_abs_error_steady", "max abs error, steady", "error"),
    ("settling_time_2pct", "settling 2 % (s)", "plain"),
    ("overshoot_pct", "overshoot %", "plain"),
    ("max_abs_beta", "max abs beta (deg)", "angle"),
    ("integral_beta_sq", "int beta^2 dt (rad^2 s)", "plain"),
    ("reached_5pct", "reached 5 %", "plain"),
    ("rms_beta", "RMS beta (deg)", "angle"),
    ("rms_beta_rate", "RMS beta rate (deg/s)", "rate"),
    ("beta_p2p_steady", "beta swing per fin period, steady (deg)", "angle"),
    ("beta_p5", "beta p5 (deg)", "angle"),
    ("beta_p95", "beta p95 (deg)", "angle"),
)
TRACK_TEXT = {
    "nominal": "the conditions PPO trained on: fin 6 and 8 Hz, fin scale 0.75 / 1.0 / 1.25 at the fixed set point "
               "(2 m, 25 deg) and random draws of set point and fin scale (U[0.75, 1.25]), start at rest, ideal "
               "actuator and sensors (the pre-v2 cases plus more draws)",
    "held-out": "conditions no agent trains on (agents/tracks.py), each with the other factors drawn from the seed "
                "at 8 Hz: fin 5 / 7 / 10 Hz; fin scale 0.6 and 1.4; per-coefficient fin scales at 0.75 or 1.25; "
                "start offsets (dive +-0.5 m depth or +-5 deg pitch; yaw +-5 deg heading or +-0.1 rad/s yaw rate); "
                "set points at the edges of the target range (+-3 m, +-45 deg) and small ones (+-0.1 m, +-1 deg); "
                "fin set sec6.4. Seeds disjoint from every training and validation seed",
    "realistic": (f"`realism=\"realistic\"` ({realism.ACTUATOR_DELAY * 1e3:.0f} ms actuator delay, "
                  f"{realism.ACTUATOR_RATE_LIMIT:g} rad/s bias-rate limit, {realism.ACTUATOR_TIME_CONSTANT:g} s fin lag, "
                  "sensor noise and bias, constant + fin-frequency wave disturbances, drifting current, random start "
                  "state; docs/model.md), every draw from the seed, fin 6 and 8 Hz"),
}


def _scale(env_id: str, kind: str) -> float:
    if kind == "error":
        return 1.0 if env_id == "BAUVDive-v0" else math.degrees(1.0)
    return math.degrees(1.0) if kind in ("angle", "rate") else 1.0


def _unit(env_id: str) -> str:
    return "m" if env_id == "BAUVDive-v0" else "deg"


def _shown(r: dict) -> bool:
    """An episode of the per-episode tables: it ran, and (a multi-seed agent) it is the shipped seed's."""
    return "unavailable" not in r and r.get("shipped", True)


def aggregate(rows: list[dict], order: list[str], n_resamples: int = 2000) -> tuple[list[dict], list[dict]]:
    """Per (track, env, policy): every metric's Summary (raw units: m, rad, rad/s), failures with a Wilson
    interval, the CVaR of the worst 10 % steady RMS errors with its bootstrap CI; and the rankings.
    A multi-seed agent's row is its shipped seed's episodes (its IQM over seeds: `seed_aggregate`)."""
    aggs = []
    keys = sorted({(r["track"], r["env_id"], r["policy"]) for r in rows if _shown(r)},
                  key=lambda k: (TRACKS.index(k[0]), ENV_IDS.index(k[1]), order.index(k[2])))
    for i, (track, env_id, label) in enumerate(keys):
        sel = [r for r in rows if (r["track"], r["env_id"], r["policy"]) == (track, env_id, label) and _shown(r)]
        failures = int(sum(r["failed"] for r in sel))
        steady = np.array([r["rms_error_steady"] for r in sel], dtype=float)
        steady = steady[np.isfinite(steady)]
        agg = {"track": track, "env_id": env_id, "policy": label, "episodes": len(sel), "observes": sel[0]["observes"],
               "ranked": bool(sel[0].get("ranked", True)),
               "failures": failures, "failure_rate": failures / len(sel), "failure_ci": list(wilson_interval(failures, len(sel))),
               "cvar10_rms_error_steady": cvar_worst(steady, 0.1),
               "cvar10_rms_error_steady_ci": list(bootstrap_ci(steady, lambda x: cvar_worst(x, 0.1), n_resamples=n_resamples, seed=i)),
               "metrics": {}}
        for name, _, _ in METRICS:
            s = summarize([r[name] for r in sel], seed=i, n_resamples=n_resamples)
            agg["metrics"][name] = {"n": s.n, "mean": s.mean, "mean_ci": list(s.mean_ci), "median": s.median,
                                    "median_ci": list(s.median_ci)}
        aggs.append(agg)
    return aggs, rankings(aggs)


def seed_aggregate(rows: list[dict], order: list[str], n_resamples: int = 2000) -> list[dict]:
    """Per (track, env, multi-seed policy): each training seed's score over the track's episodes and the
    IQM over seeds with rliable's 95 % stratified-bootstrap CI (agents.seeds.over_seeds, the
    aggregation of agents.aggregate), the median seed by return and the shipped seed."""
    seeded = [r for r in rows if "train_seed" in r and "unavailable" not in r]
    if not seeded:
        return []
    from agents.seeds import over_seeds

    out = []
    for track, env_id, label in sorted({(r["track"], r["env_id"], r["policy"]) for r in seeded},
                                       key=lambda k: (TRACKS.index(k[0]), ENV_IDS.index(k[1]), order.index(k[2]))):
        by_seed: dict[int, list[dict]] = {}
        for r in seeded:
            if (r["track"], r["env_id"], r["policy"]) == (track, env_id, label):
                by_seed.setdefault(r["train_seed"], []).append(r)
        shipped = sorted({r["train_seed"] for rs in by_seed.values() for r in rs if r["shipped"]})
        out.append({"track": track, "env_id": env_id, "policy": label, "shipped_seed": shipped[0] if shipped else None,
                    **over_seeds(by_seed, reps=n_resamples)})
    return out


SEED_METRICS = (("return", "return", 1.0, ".4g"), ("rms_error_steady_median", "steady RMS ({u}), median of episodes", None, ".3g"),
                ("failed", "failed", 1.0, ".2f"), ("reached_5pct", "reached 5 %", 1.0, ".2f"))  # name, header, scale (None: error)


def _iqm(est: dict | None, scale: float, fmt: str) -> str:
    if est is None:
        return "-"
    return f"{est['iqm'] * scale:{fmt}} [{est['low'] * scale:{fmt}}, {est['high'] * scale:{fmt}}]"


def seed_table(seed_aggs: list[dict], track: str, with_track: bool = False) -> str:
    """The multi-seed agents on `track` (every track when `with_track`): IQM [95 % CI] over training seeds."""
    sel = [a for a in seed_aggs if with_track or a["track"] == track]
    if not sel:
        return ""
    lead = "| track | plane | policy" if with_track else "| policy | plane"
    buf = io.StringIO()
    buf.write(f"{lead} | seeds | episodes per seed | "
              + " | ".join(f"{h.format(u='m / deg')} IQM [95 % CI]" for _, h, _, _ in SEED_METRICS)
              + " | shipped seed | per-seed return |\n|" + "---|" * (len(SEED_METRICS) + 6 + with_track) + "\n")
    for a in sel:
        scale_e = _scale(a["env_id"], "error")
        cells = [_iqm(a[m], scale_e if k is None else k, fmt) + (f" {_unit(a['env_id'])}" if k is None else "")
                 for m, _, k, fmt in SEED_METRICS]
        head = (f"| {a['track']} | {tracks.PLANE[a['env_id']]} | {a['policy']}" if with_track
                else f"| {a['policy']} | {tracks.PLANE[a['env_id']]}")
        buf.write(f"{head} | {len(a['seeds'])} | {min(a['episodes_per_seed'])} | " + " | ".join(cells)
                  + f" | {a['shipped_seed']} | " + ", ".join(_f(v, 4) for v in a["per_seed"]["return"]) + " |\n")
    return buf.getvalue()


def _seed_method(seed_aggs: list[dict]) -> str:
    methods = sorted({a[m]["method"] for a in seed_aggs for m, _, _, _ in SEED_METRICS if a[m] is not None})
    return ", ".join(methods) or "-"


def _overlap(a: list[float], b: list[float]) -> bool:
    if not all(map(math.isfinite, (*a, *b))):
        return True
    return a[0] <= b[1] and b[0] <= a[1]


RANKINGS = (("return", "mean", True), ("rms_error_steady", "median", False))  # metric, statistic, higher is better


def rankings(aggs: list[dict]) -> list[dict]:
    """Per track and env: policies ordered by mean return and by median steady RMS error (episodes that
    completed); each neighbour pair marked by whether their 95 % CIs overlap. Rows marked unranked (oracles; thesis settings
    that have a tuned row) are left out."""
    out = []
    for track in TRACKS:
        for env_id in ENV_IDS:
            sel = [a for a in aggs if a["track"] == track and a["env_id"] == env_id and a["ranked"]]
            for metric, stat, higher in RANKINGS:
                ranked = [a for a in sel if a["metrics"][metric]["n"] > 0]
                ranked.sort(key=lambda a: a["metrics"][metric][stat], reverse=higher)
                if not ranked:
                    continue
                entries = [{"policy": a["policy"], "value": a["metrics"][metric][stat], "ci": a["metrics"][metric][f"{stat}_ci"],
                            "n": a["metrics"][metric]["n"], "failure_rate": a["failure_rate"]} for a in ranked]
                for prev, cur in zip(entries, entries[1:]):
                    cur["overlaps_previous"] = _overlap(prev["ci"], cur["ci"])
                out.append({"track": track, "env_id": env_id, "metric": metric, "statistic": stat, "entries": entries})
    return out


def _f(x: float, digits: int = 3) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def _ci(summary: dict, stat: str, scale: float = 1.0) -> str:
    v, (lo, hi) = summary[stat], summary[f"{stat}_ci"]
    return f"{_f(v * scale)} [{_f(lo * scale)}, {_f(hi * scale)}]"


def _failures(a: dict) -> str:
    lo, hi = a["failure_ci"]
    return f"{a['failure_rate'] * 100:.0f} % [{lo * 100:.0f}, {hi * 100:.0f}]"


def ranking_line(r: dict) -> str:
    scale = _scale(r["env_id"], "error") if r["metric"] == "rms_error_steady" else 1.0
    parts = []
    for k, e in enumerate(r["entries"]):
        if k:
            parts.append(" ~ " if e["overlaps_previous"] else " > ")
        fails = f", fails {e['failure_rate'] * 100:.0f} %" if e["failure_rate"] > 0 else ""
        parts.append(f"{e['policy']} ({_f(e['value'] * scale)}{fails})")
    what = "mean return" if r["metric"] == "return" else f"median steady RMS error ({_unit(r['env_id'])}, completed episodes)"
    return f"by {what}: " + "".join(parts)


def track_tables(aggs: list[dict], ranks: list[dict], track: str, details: bool = True) -> str:
    buf = io.StringIO()
    for env_id in ENV_IDS:
        sel = [a for a in aggs if a["track"] == track and a["env_id"] == env_id]
        if not sel:
            continue
        u, e, d = _unit(env_id), _scale(env_id, "error"), math.degrees(1.0)
        buf.write(f"### {track}: {env_id}\n\n")
        buf.write(f"| policy | episodes | failures [95 % CI] | return mean [CI] | return median [CI] | steady RMS ({u}) median [CI] "
                  f"| steady RMS ({u}) mean [CI] | steady RMS CVaR worst 10 % ({u}) | reached 5 % | RMS beta (deg) "
                  "| RMS beta rate (deg/s) | beta swing / fin period (deg) | beta p5..p95 (deg) |\n")
        buf.write("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for a in sel:
            m = a["metrics"]
            buf.write(f"| {a['policy']} | {a['episodes']} | {_failures(a)} | {_ci(m['return'], 'mean')} | {_ci(m['return'], 'median')} "
                      f"| {_ci(m['rms_error_steady'], 'median', e)} | {_ci(m['rms_error_steady'], 'mean', e)} "
                      f"| {_f(a['cvar10_rms_error_steady'] * e)} | {m['reached_5pct']['mean'] * 100:.0f} % "
                      f"| {_f(m['rms_beta']['mean'] * d)} | {_f(m['rms_beta_rate']['mean'] * d)} "
                      f"| {_f(m['beta_p2p_steady']['median'] * d)} | {_f(m['beta_p5']['mean'] * d)}..{_f(m['beta_p95']['mean'] * d)} |\n")
        buf.write("\nRanking (`>`: 95 % CIs apart, `~`: they overlap; thesis (or default) settings that have a tuned row, and upper "
                  "bounds, are shown for reference and not ranked):\n\n")
        for r in ranks:
            if r["track"] == track and r["env_id"] == env_id:
                buf.write(f"- {ranking_line(r)}\n")
        buf.write("\n")
        if details:
            buf.write("<details><summary>every metric: mean [95 % CI], median [95 % CI] (n = finite values)</summary>\n\n")
            buf.write("| policy | metric | n | mean [CI] | median [CI] |\n|---|---|---|---|---|\n")
            for a in sel:
                for name, label, kind in METRICS:
                    s, k = a["metrics"][name], _scale(env_id, kind)
                    label = label + (f" ({u})" if kind == "error" else "")
                    buf.write(f"| {a['policy']} | {label} | {s['n']} | {_ci(s, 'mean', k)} | {_ci(s, 'median', k)} |\n")
            buf.write("\n</details>\n\n")
    return buf.getvalue()


def stamp(settings: dict) -> str:
    return (f"Commit `{settings['git_commit']}`, {settings['date']}, `{settings['command']}`: {settings['episodes']} "
            f"episodes in {settings['wall_time_s']:.0f} s with {settings['workers']} worker(s)")


SEED_TEXT = ("IQM over training seeds (the mean of the middle 50 % of the seeds' scores) with its 95 % stratified-bootstrap CI "
             "({method}, {resamples} resamples; agents.aggregate). Each seed's score is over this track's episodes of the plane: "
             "mean return, median steady RMS error of the completed episodes, failed and reached fractions. Every seed runs "
             "the same cases as the other rows; the per-episode table above shows the shipped seed's episodes (the median "
             "seed by return on the validation episodes, agents.recipe)")


def markdown(aggs: list[dict], ranks: list[dict], rows: list[dict], settings: dict, seed_aggs: list[dict] = ()) -> str:
    buf = io.StringIO()
    buf.write("# Same-reward comparison on three tracks (`python -m benchmarks.compare`)\n\n")
    buf.write(stamp(settings) + ".\n\n")
    buf.write("Steady state: the last 20 s; steady metrics over the episodes that completed (n in the details). "
              "CIs: 95 % bootstrap (BCa, scipy.stats.bootstrap, "
              f"{settings['bootstrap_resamples']} resamples); failures: Wilson 95 % interval. Effort is the fin's applied "
              "angle (after the actuator model on the realistic track). Errors in m (dive) and deg (yaw).\n\n")
    if settings.get("subsets"):
        buf.write("Rows that ran a subset of a track's cases, for their cost, and are therefore not ranked on it: "
                  + "; ".join(settings["subsets"]) + ".\n\n")
    for track in TRACKS:
        if not any(a["track"] == track for a in aggs):
            continue
        buf.write(f"## Track: {track}\n\n{TRACK_TEXT[track]}.\n\n")
        if track == "held-out":
            names = [c[0] for c in tracks.held_out_conditions(ENV_IDS[0])]
            buf.write(f"Conditions ({settings['held_out_per_condition']} episodes each, per plane): " + "; ".join(names) + ".\n\n")
        buf.write(track_tables(aggs, ranks, track))
        table = seed_table(seed_aggs, track)
        if table:
            buf.write(f"### {track}: multi-seed agents over their training seeds\n\n"
                      + SEED_TEXT.format(method=_seed_method(seed_aggs), resamples=settings["bootstrap_resamples"])
                      + ".\n\n" + table + "\n")
    buf.write(solve_time_table(rows, settings.get("load_average")))
    buf.write("## What each policy observes\n\n")
    for label, observes in dict((a["policy"], a["observes"]) for a in aggs).items():
        buf.write(f"- {label}: {observes}\n")
    missing = sorted({(r["policy"], r["env_id"], r["unavailable"]) for r in rows if "unavailable" in r})
    if missing:
        buf.write("\nNot run (unavailable):\n\n")
        for label, env_id, why in missing:
            buf.write(f"- {label} on {env_id}: {why}\n")
    return buf.getvalue()


def solve_time_table(rows: list[dict], load_average: dict | None = None) -> str:
    """Per-step solve time of the policies that report one (the MPCs), per track and plane: the median
    of the episodes' medians and the largest episode p99, wall clock and CPU (ms), with the run's load; '' if none did."""
    timed = [r for r in rows if "solve_median_ms" in r]
    if not timed:
        return ""
    buf = io.StringIO()
    buf.write("## Per-step solve time (ms; control period 7.8 ms at 8 Hz, 10.4 ms at 6 Hz)\n\n"
              "Median of the episodes' medians, and the largest episode 99th percentile; wall clock (includes "
              "preemption by other load on the machine) and this thread's CPU time. OSQP runs only at the steps "
              "where the unconstrained optimum breaks a constraint (share of steps shown). In this batched run the "
              "closed-form part of a step is computed once for the whole batch and shared equally among its episodes; "
              "one vehicle alone pays all of it: 0.02-0.03 ms median on the thesis env (`python -m benchmarks.studies.mpc_check` "
              "times the single-env controller; docs/controllers.md)."
              + (f" Load average (1 min) at the run's start and end: {load_average['start']:.1f} and {load_average['end']:.1f} "
                 f"on {load_average['cores']} cores; the wall clock grows with it, the CPU time far less." if load_average else "")
              + "\n\n"
              "| track | plane | policy | episodes | wall median | wall p99 (max) | CPU median | CPU p99 (max) | OSQP share of steps |\n"
              "|---|---|---|---|---|---|---|---|---|\n")
    keys = sorted({(r["track"], r["env_id"], r["policy"]) for r in timed}, key=lambda k: (TRACKS.index(k[0]), ENV_IDS.index(k[1]), k[2]))
    for track, env_id, label in keys:
        sel = [r for r in timed if (r["track"], r["env_id"], r["policy"]) == (track, env_id, label)]
        col = {k: np.array([r[k] for r in sel], dtype=float) for k in ("solve_median_ms", "solve_p99_ms", "solve_cpu_median_ms",
                                                                       "solve_cpu_p99_ms", "osqp_fraction")}
        buf.write(f"| {track} | {tracks.PLANE[env_id]} | {label} | {len(sel)} | {_f(np.nanmedian(col['solve_median_ms']))} "
                  f"| {_f(np.nanmax(col['solve_p99_ms']))} | {_f(np.nanmedian(col['solve_cpu_median_ms']))} "
                  f"| {_f(np.nanmax(col['solve_cpu_p99_ms']))} | {_f(np.nanmean(col['osqp_fraction']) * 100, 2)} % |\n")
    return buf.getvalue() + "\n"


def verdict(aggs: list[dict], track: str, env_id: str) -> str:
    """One plain sentence: the most precise policy among those that never failed, and who fails least."""
    sel = [a for a in aggs if a["track"] == track and a["env_id"] == env_id and a["policy"] != "zero" and a["ranked"]]
    if not sel:
        return ""
    e, u = _scale(env_id, "error"), _unit(env_id)
    safe = [a for a in sel if a["failures"] == 0 and a["metrics"]["rms_error_steady"]["n"] > 0]
    least = min(sel, key=lambda a: (a["failure_rate"], -a["metrics"]["return"]["mean"]))
    best_return = max(sel, key=lambda a: a["metrics"]["return"]["mean"])
    text = f"best mean return: {best_return['policy']}"
    if safe:
        best = min(safe, key=lambda a: a["metrics"]["rms_error_steady"]["median"])
        text += (f"; most precise without a failure: {best['policy']} (median steady RMS "
                 f"{_f(best['metrics']['rms_error_steady']['median'] * e)} {u})")
    elif all(a["failure_rate"] == 1.0 for a in sel):
        text += "; every policy fails every episode"
    else:
        text += f"; every policy fails somewhere; fewest failures: {least['policy']} ({_failures(least)})"
    return text


def _link(target: str) -> str:
    """`target` (a path from the repository root) as a link from SUMMARY_PATH's folder."""
    return os.path.relpath(target, os.path.dirname(SUMMARY_PATH)).replace(os.sep, "/")


def summary_section(aggs: list[dict], ranks: list[dict], settings: dict, seed_aggs: list[dict] = ()) -> str:
    buf = io.StringIO()
    buf.write(f"{stamp(settings)} (`make benchmark`). Every policy runs the same cases, seeds and draws within a "
              "track (the subsets named below aside); per (policy, plane, track) the episodes shown. Median steady RMS error (last 20 s, completed "
              "episodes) and failure rate, each with its 95 % CI (bootstrap; Wilson), RMS bias-angle rate and the "
              "bias-angle swing within a fin period. Full tables, every metric and the rankings: "
              f"[{os.path.basename(DOCS_PATH)}]({_link(DOCS_PATH)}).\n\n")
    buf.write("| track | plane | policy | episodes | steady RMS, median [95 % CI] | failures [95 % CI] | return, mean "
              "| RMS beta rate (deg/s) | beta swing / fin period (deg) |\n|---|---|---|---|---|---|---|---|---|\n")
    d = math.degrees(1.0)
    for a in aggs:
        m, e = a["metrics"], _scale(a["env_id"], "error")
        buf.write(f"| {a['track']} | {tracks.PLANE[a['env_id']]} | {a['policy']} | {a['episodes']} "
                  f"| {_ci(m['rms_error_steady'], 'median', e)} {_unit(a['env_id'])} | {_failures(a)} | {_f(m['return']['mean'])} "
                  f"| {_f(m['rms_beta_rate']['mean'] * d)} | {_f(m['beta_p2p_steady']['median'] * d)} |\n")
    if settings.get("subsets"):
        buf.write("\nOn a subset of a track (not ranked there): " + "; ".join(settings["subsets"]) + ".\n")
    if seed_aggs:
        buf.write("\nMulti-seed agents (the table above: their shipped, median, seed): IQM over training seeds with its "
                  f"95 % stratified-bootstrap CI ({_seed_method(seed_aggs)}), each seed scored on the track's episodes:\n\n")
        buf.write(seed_table(seed_aggs, "", with_track=True))
    buf.write("\nIn one line per track and plane (computed from the table; among the ranked rows: the tuned ones stand for "
              "their controller, thesis (or default) settings and upper bounds are for reference):\n\n")
    for track in TRACKS:
        for env_id in ENV_IDS:
            v = verdict(aggs, track, env_id)
            if v:
                buf.write(f"- {track}, {tracks.PLANE[env_id]}: {v}.\n")
    figures = _link(FIGURES_DIR)
    buf.write(f"\n![precision against effort]({figures}/precision_effort.png)\n")
    buf.write(f"![steady RMS per track]({figures}/rms_steady.png)\n")
    buf.write(f"![trajectories, nominal]({figures}/trajectories.png)\n")
    return buf.getvalue()


def write_summary_section(path: str, section: str) -> None:
    """Replace the text between the summary page's compare markers (added at its end if missing)."""
    docs_section.write_section(path, SUMMARY_BEGIN, SUMMARY_END, section)


# ----- figures -----
def _per_fin_period(t: np.ndarray, beta: np.ndarray, per: int):
    n = (beta.size - 1) // per
    blocks = beta[1 : 1 + n * per].reshape(n, per)
    centre = t[1 : 1 + n * per].reshape(n, per).mean(axis=1)
    return centre, blocks.mean(axis=1), blocks.min(axis=1), blocks.max(axis=1)


def _symmetric_angle_limits(axes) -> None:
    """Signed angles: one y range for all `axes`, symmetric about 0, so that the same angle is the same height in
    every panel (dive and yaw side by side) and a deflection reads alike either way."""
    top = max((max(abs(v) for v in ax.get_ylim()) for ax in axes), default=1.0)
    for ax in axes:
        ax.set_ylim(-top, top)


def _legend_outside(fig, axes) -> None:
    """One legend for the figure, right of the panels (outside the data), each label once."""
    handles: dict[str, object] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="outside right upper", fontsize=7)


def plots_for(rows: list[dict], out: str, order: list[str]) -> None:
    """precision_effort.png, rms_steady.png and trajectories*.png under `out`; each policy of `order` (the full list, so
    that its style is the same in every run) has its own colour and line style or marker (bauv_gym.plotting_style)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    aggs, _ = aggregate(rows, order, n_resamples=200)  # figures: fewer resamples (the tables hold the reported CIs)
    present = [t for t in TRACKS if any(r["track"] == t for r in rows)]
    styles = policy_styles([*order, *(r["policy"] for r in rows)])  # a policy not in `order` still gets its own

    fig, axes = plt.subplots(2, len(present), figsize=(7.5 * len(present), 8), squeeze=False, layout="constrained")
    for col, track in enumerate(present):
        for row, env_id in enumerate(ENV_IDS):
            ax, e, d = axes[row, col], _scale(env_id, "error"), math.degrees(1.0)
            for a in (a for a in aggs if a["track"] == track and a["env_id"] == env_id):
                s, x = a["metrics"]["rms_error_steady"], a["metrics"]["rms_beta_rate"]
                if s["n"] == 0 or not x["mean"] > 0:
                    continue
                y, ylo, yhi = (v * e for v in (s["median"], *s["median_ci"]))
                xm, xlo, xhi = (v * d for v in (x["mean"], *x["mean_ci"]))
                yerr = [[max(y - ylo, 0)], [max(yhi - y, 0)]] if math.isfinite(ylo) else None
                xerr = [[max(xm - xlo, 0)], [max(xhi - xm, 0)]] if math.isfinite(xlo) else None
                style = styles[a["policy"]]
                ax.errorbar([xm], [y], xerr=xerr, yerr=yerr, fmt=style.marker, color=style.color, capsize=3,
                            label=f"{a['policy']} (fails {a['failure_rate'] * 100:.0f} %)")
            if ax.lines:  # log axes need positive data
                ax.set_xscale("log")
                ax.set_yscale("log")
            ax.set_xlabel("RMS bias-angle rate (deg/s), mean")
            ax.set_ylabel(f"steady RMS error ({_unit(env_id)}), median")
            ax.set_title(f"{track}: {env_id}")
            ax.grid(True, which="both", alpha=0.3)
            if ax.lines:  # the failure rates differ per panel: one legend each, right of its panel
                ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    atomic.save_figure(fig, os.path.join(out, "precision_effort.png"), dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(2, len(present), figsize=(5.5 * len(present), 8), squeeze=False, layout="constrained")
    for col, track in enumerate(present):
        for row, env_id in enumerate(ENV_IDS):
            ax, e = axes[row, col], _scale(env_id, "error")
            data, names, drawn = [], [], []
            for label in order:
                sel = [r for r in rows if (r["track"], r["env_id"], r["policy"]) == (track, env_id, label) and _shown(r)]
                if not sel:
                    continue
                vals = [r["rms_error_steady"] * e for r in sel if np.isfinite(r["rms_error_steady"])]
                data.append(vals or [np.nan])
                names.append(f"{label}\nfails {100 * np.mean([r['failed'] for r in sel]):.0f} %")
                drawn.append(styles[label])
            if data:
                boxes = ax.boxplot(data, showfliers=True)
                for i, style in enumerate(drawn):  # each box in its policy's colour and line style
                    for part in (boxes["boxes"][i], *boxes["whiskers"][2 * i : 2 * i + 2], boxes["medians"][i]):
                        part.set(**style.line())
                ax.set_xticks(range(1, len(names) + 1), names, rotation=35, ha="right", fontsize=7)
            if any(v > 0 for vals in data for v in vals):  # log axes need positive data
                ax.set_yscale("log")
            ax.set_ylabel(f"steady RMS error ({_unit(env_id)})")
            ax.set_title(f"{track}: {env_id}: steady RMS error per episode", fontsize=9)
            ax.grid(True, alpha=0.3)
    atomic.save_figure(fig, os.path.join(out, "rms_steady.png"), dpi=90)
    plt.close(fig)

    for track in present:
        kept = [r for r in rows if r["track"] == track and "trajectory" in r]
        if not kept:
            continue
        fig, axes = plt.subplots(3, 2, figsize=(14, 9), squeeze=False, layout="constrained")
        for col, env_id in enumerate(ENV_IDS):
            e = _scale(env_id, "error")
            ref_drawn = False
            for r in (r for r in kept if r["env_id"] == env_id):
                tr = r["trajectory"]
                t, beta = np.asarray(tr["t"]), np.degrees(tr["beta"])
                line = styles[r["policy"]].line()
                if not ref_drawn:
                    axes[0, col].plot(t, np.asarray(tr["reference"]) * e, **REFERENCE_STYLE, label="reference")
                    ref_drawn = True
                    axes[0, col].set_title(f"{track}: {env_id}, {tr['fin_frequency']:g} Hz, {tr['case']}, seed {r['seed']}", fontsize=9)
                axes[0, col].plot(t, np.asarray(tr["output"]) * e, lw=1, label=r["policy"], **line)
                per = max(1, int(round(1.0 / (tr["fin_frequency"] * tr["control_period"]))))
                centre, mean, low, high = _per_fin_period(t, beta, per)
                axes[1, col].plot(centre, mean, lw=1, label=r["policy"], **line)
                axes[1, col].fill_between(centre, low, high, color=line["color"], alpha=0.2)
                zoom = t >= t[-1] - 2.0 / tr["fin_frequency"] - 1e-9
                axes[2, col].step(t[zoom], beta[zoom], where="pre", lw=1, label=r["policy"], **line)
            axes[0, col].set_ylabel("depth (m)" if env_id == "BAUVDive-v0" else "yaw (deg)")
            axes[1, col].set_ylabel("bias angle (deg)")
            axes[1, col].set_title("bias angle: fin-period mean, min..max band", fontsize=9)
            axes[2, col].set_ylabel("bias angle (deg)")
            axes[2, col].set_title("bias angle: last two fin periods", fontsize=9)
            for row in range(3):
                axes[row, col].set_xlabel("time (s)")
        for row in (1, 2):  # the bias angle: one symmetric scale for both planes
            _symmetric_angle_limits(axes[row])
        _legend_outside(fig, axes[0])
        name = "trajectories.png" if track == "nominal" else f"trajectories_{track}.png"
        atomic.save_figure(fig, os.path.join(out, name), dpi=90)
        plt.close(fig)
