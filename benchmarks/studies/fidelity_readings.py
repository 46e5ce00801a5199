"""Which reading of the thesis's fin load fits its figures: the ripple it simulated x the load its figures plot.

    python -m benchmarks.studies.fidelity_readings [--quick] [--write-docs]

Simulated (the env's fin_ripple_scale s: the harmonics n >= 1 of eq. 2.7 times s, in the nominal plant too):
s = 1 (as printed), s = s* (fitted) and s = 0 (the period-mean load a_0 + beta b_0 only).
Plotted: one fin's total load f_d = phi.(f_a + beta f_b) (eq. 2.7; sec. 6.4 names f_d, m_d), the net load
of both fins f_p = -2 f_d, m_p = 2 (d_cg f_d + m_d) (sec. 2.2), one fin's bias part beta phi.f_b, and one
fin's period-mean load beta f_b0 (the averaged load the ch. 3 design uses, sec. 3.2).

Rows: every force, moment and tracking-error figure the thesis text states a number for (ch. 3-6; the
values are benchmarks.reproduce's and benchmarks.fidelity's transcriptions). Our run for each is the thesis
design at 256 control steps per fin period for ch. 3-5 (the thesis simulates in continuous time) and the
"/ours" ch. 6 design (the printed F* leaves the envelope within 0.25 s). Error = the lag-free oscillation
(max |e - its one-fin-period moving mean| over the last 10 s; the thesis: "average tracking error is zero");
force and moment = peak |.| over the run. Ch. 4 runs at 2 m against the thesis's 25 m, so its rows show
values but no ratio and stay out of the summaries and the fit. s* minimises the median |log(ours / thesis)|
over the error rows in the summaries (bounded 1-D search on [0, 1.5]).
With --write-docs (full episodes only) the table goes to docs/results/fidelity_readings.md.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time
from typing import NamedTuple

import gymnasium as gym
import numpy as np
from scipy.optimize import minimize_scalar

import bauv_gym  # noqa: F401  (registers the envs)
from agents import atomic
from baselines import controller_class, make_controller
from bauv_gym.evaluation import run_episode
from bauv_gym.linearize import linear_model
from benchmarks import docs_section
from benchmarks.fidelity import THESIS_LOADS, LoadSplit, load_split
from benchmarks.reproduce import CASES, EPISODE_S, QUICK_EPISODE_S, NEAR_CONTINUOUS_STEPS, Case, run_stamp, steady_oscillation


ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DOCS_PATH = os.path.join(ROOT, "docs", "results", "fidelity_readings.md")
SCALE_BOUNDS = (0.0, 1.5)
PLOTS = {  # plotted quantity: (LoadSplit force field, moment field, column label)
    "total": ("fin_force", "fin_moment", "f_d per fin"),
    "net": ("net_force", "net_moment", "net f_p"),
    "bias": ("bias_force", "bias_moment", "bias beta phi.f_b"),
    "mean": ("bias_mean_force", "bias_mean_moment", "mean beta f_b0"),
}


class Figure(NamedTuple):
    """One number the thesis text states for a figure."""

    label: str  # e.g. "3.I error"
    quantity: str  # "error" | "force" | "moment"
    thesis: float  # deg or m (error), N, N m
    unit: str
    run_id: str  # our run (a benchmarks.reproduce case id)
    section: str
    comparable: bool  # False: a different set point (ch. 4: 2 m against 25 m): no ratio, not summarised


def _our_run(case: Case) -> str:
    """The run standing for a thesis case: near-continuous thesis design (ch. 3-5), the ch. 6 '/ours' design."""
    if case.chapter == 6:
        return f"{case.case_id}/ours"
    (near,) = [c.case_id for c in CASES if c.case_id.startswith(case.case_id + "/")
               and c.steps_per_fin_period == NEAR_CONTINUOUS_STEPS]
    return near


def thesis_figures() -> list[Figure]:
    figures = []
    by_id = {c.case_id: c for c in CASES}
    for case in CASES:
        if case.variant or case.thesis is None:
            continue
        comparable = case.chapter != 4
        if case.thesis.error is not None:
            unit = "m" if case.plane == "dive" else "deg"
            figures.append(Figure(f"{case.case_id} error", "error", case.thesis.error, unit, _our_run(case),
                                  case.thesis.section, comparable))
        if case.case_id in THESIS_LOADS:
            force, moment, _, section = THESIS_LOADS[case.case_id]
            run = _our_run(by_id[case.case_id])
            figures.append(Figure(f"{case.case_id} force", "force", force, "N", run, section, comparable))
            figures.append(Figure(f"{case.case_id} moment", "moment", moment, "N m", run, section, comparable))
    return figures


class Run(NamedTuple):
    status: str  # "ok" or "terminated at ... s"
    error: float | None  # lag-free oscillation (deg or m), None when terminated
    loads: LoadSplit


_CACHE: dict[tuple[str, float, float], Run] = {}


def run(run_id: str, ripple_scale: float, episode_s: float) -> Run:
    """One of benchmarks.reproduce's runs with the env's fin_ripple_scale set (seed 0, as reproduce)."""
    key = (run_id, round(float(ripple_scale), 12), episode_s)
    if key in _CACHE:
        return _CACHE[key]
    case = {c.case_id: c for c in CASES}[run_id]
    kwargs = dict(fin_frequency=case.fin_frequency, observation=controller_class(case.controller).observation_mode,
                  fin_set=case.fin_set, reference=case.reference, episode_duration=episode_s,
                  fin_ripple_scale=float(ripple_scale))
    if case.d_cg is not None:
        kwargs["d_cg"] = case.d_cg
    if case.steps_per_fin_period is not None:
        kwargs["control_period"] = 1.0 / (case.fin_frequency * case.steps_per_fin_period)
    env = gym.make("BAUVDive-v0" if case.plane == "dive" else "BAUVYaw-v0", **kwargs)
    controller = make_controller(case.controller, env, **case.design)
    target = case.target if case.plane == "dive" else math.radians(case.target)
    traj = run_episode(env, controller, seed=0, options={"target": target, "fin_scale": case.fin_scale})
    base = env.unwrapped
    loads = load_split(traj, base)
    assert loads.reconstruction_error < 1e-6 * max(1.0, loads.net_force), loads  # f_p = -2 phi.(f_a + beta f_b)
    error = None
    if not traj.terminated:
        per_period = int(round(1.0 / (case.fin_frequency * base.control_period)))
        error = steady_oscillation(traj, per_period, case.fin_frequency).amplitude
        error = error if case.plane == "dive" else math.degrees(error)
    status = "ok" if not traj.terminated else f"terminated at {traj.t[-1]:.1f} s"
    _CACHE[key] = result = Run(status, error, loads)
    return result


def value(figure: Figure, ripple_scale: float, plot: str, episode_s: float) -> float | None:
    """Our number for `figure` under one reading (None: the run ended early, no steady error)."""
    r = run(figure.run_id, ripple_scale, episode_s)
    if figure.quantity == "error":
        return r.error
    force_field, moment_field, _ = PLOTS[plot]
    return float(getattr(r.loads, force_field if figure.quantity == "force" else moment_field))


def _log_ratio(ours: float | None, thesis: float) -> float:
    return math.inf if ours is None or ours <= 0.0 else abs(math.log(ours / thesis))


def error_objective(figures: list[Figure], ripple_scale: float, episode_s: float, plot: str = "total",
                    quantities: tuple[str, ...] = ("error",)) -> float:
    """Median |log(ours / thesis)| over the summarised figures of `quantities` (default: the error figures)."""
    chosen = [f for f in figures if f.quantity in quantities and f.comparable]
    return float(np.median([_log_ratio(value(f, ripple_scale, plot, episode_s), f.thesis) for f in chosen]))


def fit_scale(figures: list[Figure], episode_s: float, grid_step: float = 0.1,
              xatol: float = 0.01) -> tuple[float, float, dict[float, float]]:
    """s*, its objective and the objective on a grid: the median |log(ours / thesis)| over the summarised error figures.

    The objective is not unimodal (the ripple enters the error through phi.f_a and through beta x the harmonics of
    f_b), so a grid over SCALE_BOUNDS picks the bracket and a bounded 1-D search refines it."""
    def objective(scale: float) -> float:
        return error_objective(figures, scale, episode_s)

    lo, hi = SCALE_BOUNDS
    profile = {float(g): objective(float(g)) for g in np.round(np.arange(lo, hi + 1e-9, grid_step), 6)}
    start = min(profile, key=profile.get)
    best = minimize_scalar(objective, bounds=(max(lo, start - grid_step), min(hi, start + grid_step)), method="bounded",
                           options={"xatol": xatol})
    if best.fun <= profile[start]:
        return float(best.x), float(best.fun), profile
    return start, profile[start], profile


def _all_rows_best(figures: list[Figure], profile: dict[float, float], plot: str, episode_s: float) -> str:
    """The grid point (of fit_scale's grid: no new error runs) with the smallest median |log r| over every summarised row."""
    every = {g: error_objective(figures, g, episode_s, plot, ("error", "force", "moment")) for g in profile}
    best = min(every, key=every.get)
    return f"{PLOTS[plot][2]} s = {best:g} ({every[best]:.2f}; s = 1: {every.get(1.0, math.nan):.2f})"


def set_point_check(episode_s: float, run_id: str = "4.I/2 m 1536 Hz", targets: tuple[float, ...] = (1.0, 2.0, 4.0)) -> str:
    """Ch. 4 at other set points: the lag-free oscillation against the lagged e_ss (max |e| over the last 10 s)."""
    import dataclasses

    from benchmarks.reproduce import run_case

    case = {c.case_id: c for c in CASES}[run_id]
    cells = []
    for target in targets:
        result, _, _ = run_case(dataclasses.replace(case, target=target), episode_s)
        cells.append(f"{target:g} m: oscillation {_fmt(result.ours_oscillation)} m, e_ss {_fmt(result.ours_error)} m")
    return f"Ch. 4 set point ({run_id}, s = 1): " + "; ".join(cells) + "."


def open_loop_yaw_ripple_deg(ripple_scale: float, fin_frequency: float = 8.0) -> float:
    """Half peak-to-peak of psi forced by f_a, m_a alone (beta = 0), linear yaw plant (sec. 2.3), continuous time."""
    plant = gym.make("BAUVYaw-v0", fin_frequency=fin_frequency, fin_ripple_scale=ripple_scale).unwrapped.nominal_plant
    lin = linear_model(plant)
    fins = plant.fins.as_matrix()
    t = np.linspace(0.0, 1.0 / plant.fin_frequency, 801)
    psi = np.zeros_like(t)
    for n in range(1, 5):
        response = np.linalg.solve(1j * n * plant.fin_omega * np.eye(3) - lin.A, lin.B_v)[2]  # psi per unit (f, m)
        for col, phase in ((2 * n - 1, -math.pi / 2), (2 * n, 0.0)):  # phi entries sin(nwt), cos(nwt) (eq. 2.6)
            psi += np.real(response @ fins[col, [0, 2]] * np.exp(1j * (n * plant.fin_omega * t + phase)))
    return float(np.degrees(np.ptp(psi) / 2))


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def readings_table(figures: list[Figure], scales: dict[str, float], episode_s: float) -> tuple[str, dict]:
    """The markdown table (rows: figures, then worst and median ratio); returns it and the summaries."""
    columns = [(name, s, plot) for name, s in scales.items() for plot in PLOTS]
    head = "| figure (thesis section) | thesis | " + " | ".join(
        f"s = {name}: {PLOTS[plot][2]}" for name, _, plot in columns) + " |"
    lines = [head, "|" + "---|" * (2 + len(columns))]
    ratios: dict[tuple[str, str, str], list[float]] = {}  # (scale name, plot, "error" | "load") -> ratios
    for f in figures:
        cells = []
        for name, s, plot in columns:
            ours = value(f, s, plot, episode_s)
            status = run(f.run_id, s, episode_s).status
            kind = ratios.setdefault((name, plot, "error" if f.quantity == "error" else "load"), [])
            if ours is None:
                cells.append(status)
                if f.comparable:
                    kind.append(math.inf)
                continue
            text = _fmt(ours)
            if f.comparable:
                r = ours / f.thesis
                kind.append(r)
                text += f" ({r:.2g})"
            if status != "ok":
                text += f" [{status}]"
            cells.append(text)
        note = "" if f.comparable else "; 2 m vs 25 m, no ratio"
        lines.append(f"| {f.label} ({f.section}; {f.run_id}{note}) | {f.thesis:g} {f.unit} | " + " | ".join(cells) + " |")
    summary = {}
    for which, kinds in (("all", ("error", "load")), ("load", ("load",))):
        for name, _, plot in columns:
            rs = [r for k in kinds for r in ratios.get((name, plot, k), [])]
            worst = max((max(r, 1.0 / r) if 0 < r < math.inf else math.inf for r in rs), default=math.nan)
            summary[which, name, plot] = (worst, float(np.median(rs)) if rs else math.nan)
    for which, title in (("all", "rows with a ratio"), ("load", "force and moment rows")):
        lines.append(f"| **worst max(r, 1/r)**, {title} | | "
                     + " | ".join(_fmt(summary[which, n, p][0]) for n, _, p in columns) + " |")
        lines.append(f"| **median r**, {title} | | " + " | ".join(_fmt(summary[which, n, p][1]) for n, _, p in columns) + " |")
    return "\n".join(lines) + "\n", summary


def report(episode_s: float, quick: bool) -> tuple[str, float, dict]:
    figures = thesis_figures()
    s_star, objective, profile = fit_scale(figures, episode_s, **({"grid_step": 0.5, "xatol": 0.1} if quick else {}))
    scales = {"1": 1.0, f"s* {s_star:.2f}": s_star, "0": 0.0}
    table, summary = readings_table(figures, scales, episode_s)
    overall = {k[1:]: v for k, v in summary.items() if k[0] == "all"}
    best = min(overall, key=lambda k: (overall[k][0], abs(math.log(overall[k][1])) if overall[k][1] > 0 else math.inf))
    n_err = sum(f.quantity == "error" and f.comparable for f in figures)
    ripple = {s: open_loop_yaw_ripple_deg(s) for s in (1.0, s_star, 0.0)}
    notes = [
        f"Episode {episode_s:g} s, seed 0. Cells: ours (ratio r = ours / thesis); summaries over the rows with a ratio "
        "(a run that ends early counts as infinitely far). Error rows do not depend on the plotted load.",
        f"s* = {s_star:.3f} minimises the median |log r| over the {n_err} summarised error rows ({objective:.2f} at s*, "
        f"a typical factor {math.exp(objective):.2g}): a grid on [{SCALE_BOUNDS[0]:g}, {SCALE_BOUNDS[1]:g}], then a bounded "
        "1-D search (scipy minimize_scalar) around its best point. Objective on the grid: "
        + ", ".join(f"{g:g}: {v:.2f}" for g, v in profile.items()) + ".",
        f"Best reading (smallest worst ratio over the rows with a ratio, then median r nearest 1): s = {best[0]}, plotted "
        f"{PLOTS[best[1]][2]} (worst {overall[best][0]:.3g}, median r {overall[best][1]:.3g}).",
        "Over all summarised rows (errors, forces, moments), median |log r| on the same grid, best grid point per plotted "
        "load: " + "; ".join(_all_rows_best(figures, profile, plot, episode_s) for plot in PLOTS) + ".",
        set_point_check(episode_s) + " The oscillation does not depend on the set point, the lagged e_ss does; "
        "the peak loads of a run do through its transient, so the ch. 4 rows carry no ratio.",
        "Open-loop yaw ripple from f_a, m_a alone (beta = 0, linear, 8 Hz, half peak-to-peak): "
        + ", ".join(f"s = {s:.2f}: {v:.4f} deg" for s, v in ripple.items()) + " (linear in s).",
    ]
    return table + "\n" + "\n".join(f"- {n}" for n in notes) + "\n", s_star, summary


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_EPISODE_S:g} s episodes and a coarse fit (smoke test)")
    parser.add_argument("--write-docs", action="store_true", help=f"also write {os.path.relpath(DOCS_PATH, ROOT)} "
                        "(full episodes: not with --quick)")
    args = parser.parse_args(argv)
    if args.write_docs and args.quick:
        parser.error("--write-docs writes the table from full episodes: not with --quick")
    return args


def main(argv: list[str] | None = None) -> str:
    args = parse_args(argv)
    command = shlex.join(["python", "-m", "benchmarks.studies.fidelity_readings", *(sys.argv[1:] if argv is None else argv)])
    started, load_start = time.time(), os.getloadavg()[0]
    body, _, _ = report(QUICK_EPISODE_S if args.quick else EPISODE_S, args.quick)
    stamp = f"`{command}`, {run_stamp()}, {docs_section.wall_and_load(started, load_start)}."
    print(f"{stamp}\n\n{body}")
    if args.write_docs:
        atomic.write_text(DOCS_PATH, "# Fin-load readings against the thesis's figures (generated)\n\n"
                          f"{stamp}\n\nWhat it means: [model.md](../model.md), fin ripple.\n\n{body}")
        print(f"wrote {DOCS_PATH}", file=sys.stderr)
    return body


if __name__ == "__main__":
    main()
