"""Reproduce every simulation case of the thesis (ch. 3 I-III, ch. 4 I-VIII, ch. 5 I-VIII, ch. 6 I-II).

    python -m benchmarks.reproduce --out results/reproduce [--cases 4,5.III] [--quick] [--save-trajectories]
    python -m benchmarks.reproduce --out runs/reproduce --write-docs   # also docs/reproduce.md (between its markers)

Each case runs with the thesis's setting (fin frequency, fin scale, set point, reference, design
weights). Where that setting does not work in the faithful model, the case is still run and reported,
and a labelled variant ("ours: ...") is run next to it (docs/controllers.md explains each change).
Writes reproduce.md, reproduce.csv, reproduce.json (atomically), one PNG per run laid out like the
thesis figures, and with --save-trajectories one .npz and one .csv per run. With --write-docs (every
case, full episodes only) the same report, stamped, replaces the section between the markers of
docs/reproduce.md; the prose around it is kept (no docs page shows reproduce's figures, so none is copied).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import shlex
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

import bauv_gym  # noqa: F401  (registers the envs)
from bauv_gym.plotting_style import REFERENCE_STYLE, style_of
from baselines import controller_class, controller_names, make_controller
from baselines.servo import THESIS_DESIGN as SERVO_THESIS
from baselines.servo import design_servo, periodic_loop_radius
from baselines.adaptive_yaw import THESIS_DESIGN as YAW_THESIS
from agents import atomic, cli
from benchmarks import docs_section
from bauv_gym.evaluation import Trajectory, run_episode, settling_time

EPISODE_S = 60.0  # the thesis figures span 60 s (ch. 3-5); ch. 6 uses the same
QUICK_EPISODE_S = 3.0
STEADY_S = 10.0  # "magnitude of the tracking error": peak |e| over the last 10 s (whole fin periods)
NEAR_CONTINUOUS_STEPS = 256  # control steps per fin period for the near-continuous rows: 1536 Hz at 6 Hz, 2048 Hz at 8 Hz
REACH_BAND = 0.02  # time to reach the set point: |y - y*| stays within 2 % of |y*| from then on


@dataclass(frozen=True)
class ThesisFigures:
    """What the thesis text reports for a case (None where it prints no number)."""

    section: str
    error: float | None  # steady-state tracking-error magnitude (m or deg)
    bias_deg: float | None  # maximum bias angle (deg)
    reach_s: float | None  # time to reach the set point (s)
    note: str = ""


@dataclass(frozen=True)
class Case:
    case_id: str  # e.g. "4.III" or "4.III/ours 2 m"
    chapter: int
    title: str
    plane: str  # "dive" | "yaw"
    controller: str
    design: dict
    fin_frequency: float
    fin_scale: float
    target: float  # m or deg (converted to rad for yaw)
    reference: str = "filter"
    fin_set: str = "sec3.3"
    d_cg: float | None = None
    thesis: ThesisFigures | None = None
    variant: str = ""  # "" = thesis setting; otherwise what we changed
    steps_per_fin_period: int | None = None  # control period = fin period / this (None: env default, 16)


def _thesis_cases() -> list[Case]:
    """Every case of the thesis with the figures its text reports (transcribed, section cited)."""
    cases: list[Case] = []
    # ---- ch. 3, sec. 3.3: adaptive yaw, 8 Hz, psi* = 25 deg
    ch3 = {
        "I": (1.0, ThesisFigures("3.3 case I", 0.01, 20.0, 30.0, "converges in 'little over 30 s'; force 45 N, moment 0.4 N m")),
        "II": (0.75, ThesisFigures("3.3 case II", None, 20.0, 30.0, "error 'slightly lesser' than case I (no number)")),
        "III": (1.25, ThesisFigures("3.3 case III", None, 30.0, 30.0, "error not printed; 'slightly deteriorated'")),
    }
    for roman, (scale, fig) in ch3.items():
        title = f"adaptive yaw, 8 Hz, fin scale {scale}"
        cases.append(Case(f"3.{roman}", 3, title, "yaw", "adaptive-yaw", dict(YAW_THESIS), 8.0, scale, 25.0, thesis=fig))
        cases.append(Case(f"3.{roman}/ours", 3, title, "yaw", "adaptive-yaw", {}, 8.0, scale, 25.0, thesis=fig,
                          variant="K_hat(0) = 4 instead of 20"))
        cases.append(Case(f"3.{roman}/2 kHz", 3, title, "yaw", "adaptive-yaw", dict(YAW_THESIS), 8.0, scale, 25.0, thesis=fig,
                          variant="thesis gains, control at 2048 Hz", steps_per_fin_period=256))
    # ---- ch. 4, sec. 4.6: servo, dive, z* = 25 m
    ch4 = {
        "I": (0, 6.0, 1.0, ThesisFigures("4.6 case I", 0.08, 8.0, 30.0, "force 12 N, moment 0.15 N m")),
        "II": (0, 6.0, 0.75, ThesisFigures("4.6 case II", 0.05, 8.0, 30.0, "bias and time 'of the same order' as case I")),
        "III": (2, 6.0, 1.0, ThesisFigures("4.6 case III", 0.01, 30.0, 30.0, "'little over 0.01 m'")),
        "IV": (2, 6.0, 1.25, ThesisFigures("4.6 case IV", 0.02, 30.0, 30.0, "bias and time 'of the same magnitude' as III")),
        "V": (0, 8.0, 1.0, ThesisFigures("4.6 case V", 0.025, 8.0, 30.0, "bias and time 'almost the same' as case I")),
        "VI": (0, 8.0, 1.25, ThesisFigures("4.6 case VI", 0.04, 8.0, 35.0, "")),
        "VII": (2, 8.0, 1.0, ThesisFigures("4.6 case VII", 0.004, 30.0, 30.0, "")),
        "VIII": (2, 8.0, 0.75, ThesisFigures("4.6 case VIII", 0.002, 30.0, 30.0, "bias and time 'similar' to VII")),
    }
    for roman, (k, freq, scale, fig) in ch4.items():
        title = f"servo k={k}, dive, {freq:g} Hz, fin scale {scale}"
        thesis_design = dict(SERVO_THESIS["dive"], k=k)
        cases.append(Case(f"4.{roman}", 4, title, "dive", "servo", thesis_design, freq, scale, 25.0, thesis=fig))
        cases.append(Case(f"4.{roman}/2 m", 4, title, "dive", "servo", thesis_design, freq, scale, 2.0, thesis=fig,
                          variant="set point 2 m (thesis weights)"))
        rate = freq * NEAR_CONTINUOUS_STEPS
        cases.append(Case(f"4.{roman}/2 m {rate:g} Hz", 4, title, "dive", "servo", thesis_design, freq, scale, 2.0, thesis=fig,
                          variant=f"set point 2 m (thesis weights), control at {rate:g} Hz",
                          steps_per_fin_period=NEAR_CONTINUOUS_STEPS))
        if k > 0:  # for k = 0 the thesis weights work at 2 m: the "/2 m" run is our setting too
            cases.append(Case(f"4.{roman}/ours", 4, title, "dive", "servo", {"k": k}, freq, scale, 2.0, thesis=fig,
                              variant="set point 2 m, q_internal = 2e3"))
    # ---- ch. 5, sec. 5.3: servo, yaw, psi* = 25 deg
    ch5 = {
        "I": (0, 6.0, 1.0, ThesisFigures("5.3 case I", 0.025, 20.0, 25.0, "force 30 N, moment 0.25 N m")),
        "II": (0, 6.0, 0.75, ThesisFigures("5.3 case II", 0.05, 20.0, 25.0, "")),
        "III": (2, 6.0, 1.0, ThesisFigures("5.3 case III", 0.001, 25.0, 25.0, "text gives both 'little over 25 s' and '30 secs'")),
        "IV": (2, 6.0, 1.25, ThesisFigures("5.3 case IV", None, None, None, "'similar' to case III; no numbers")),
        "V": (0, 8.0, 1.0, ThesisFigures("5.3 case V", 0.001, None, None, "")),
        "VI": (0, 8.0, 1.25, ThesisFigures("5.3 case VI", 0.01, 20.0, 30.0, "")),
        "VII": (2, 8.0, 1.0, ThesisFigures("5.3 case VII", 0.0005, 30.0, None, "bias '20 deg to 30 deg'")),
        "VIII": (2, 8.0, 0.75, ThesisFigures("5.3 case VIII", None, None, None, "'only frequencies > 24 Hz remain'")),
    }
    for roman, (k, freq, scale, fig) in ch5.items():
        title = f"servo k={k}, yaw, {freq:g} Hz, fin scale {scale}"
        cases.append(Case(f"5.{roman}", 5, title, "yaw", "servo", dict(SERVO_THESIS["yaw"], k=k), freq, scale, 25.0, thesis=fig))
        rate = freq * NEAR_CONTINUOUS_STEPS
        cases.append(Case(f"5.{roman}/{rate:g} Hz", 5, title, "yaw", "servo", dict(SERVO_THESIS["yaw"], k=k), freq, scale, 25.0,
                          thesis=fig, variant=f"thesis weights, control at {rate:g} Hz", steps_per_fin_period=NEAR_CONTINUOUS_STEPS))
        if k > 0:  # k = 0: the thesis weights are our setting too
            cases.append(Case(f"5.{roman}/ours", 5, title, "yaw", "servo", {"k": k}, freq, scale, 25.0, thesis=fig,
                              variant="q_internal = 1e5"))
    # ---- ch. 6, sec. 6.4: adaptive dive, 8 Hz, z* = 2 m, theta_p(0) = 1.2 theta_p*
    ch6 = {
        "I": ("exponential", ThesisFigures("6.4 case I", None, 40.0, 35.0, "pitch up to 1 deg; force 50 N, moment 0.3 N m")),
        "II": ("sinusoidal", ThesisFigures("6.4 case II", None, 60.0, None, "pitch about 2 deg; force 80 N, moment 0.5 N m")),
    }
    from baselines.adaptive_dive import THESIS_SETTING as DIVE_THESIS  # F* and theta_p(0) = 1.2 theta_p* as printed

    for roman, (reference, fig) in ch6.items():
        title = f"adaptive dive, {reference} reference, 8 Hz"
        cases.append(Case(f"6.{roman}", 6, title, "dive", "adaptive-dive", dict(DIVE_THESIS), 8.0, 1.0,
                          2.0, reference=reference, fin_set="sec6.4", d_cg=0.02, thesis=fig))
        cases.append(Case(f"6.{roman}/ours", 6, title, "dive", "adaptive-dive", {}, 8.0, 1.0, 2.0, reference=reference,
                          fin_set="sec6.4", d_cg=0.02, thesis=fig,
                          variant="F* keeps the plant's stable poles; 1.2 x fin-dependent estimates only"))
    return cases


CASES = _thesis_cases()
THESIS_TARGETS = {c.case_id: c.target for c in CASES if not c.variant}  # m or deg, the thesis's set point per case


@dataclass
class Result:
    case_id: str
    title: str
    variant: str
    status: str  # "ok", "terminated at t = ... s", "not available: ..."
    thesis_section: str
    thesis_error: float | None
    ours_error: float | None
    error_ratio: float | None
    thesis_bias_deg: float | None
    ours_bias_deg: float | None
    bias_ratio: float | None
    thesis_reach_s: float | None
    ours_reach_s: float | None
    reach_ratio: float | None
    unit: str
    clipped_steps: int = 0
    ours_oscillation: float | None = None  # max |e - its one-fin-period moving mean| over the last STEADY_S
    oscillation_ratio: float | None = None  # ours_oscillation / thesis_error (the thesis: an oscillation about zero)
    ours_offset: float | None = None  # mean e over the last STEADY_S (whole fin periods): lag and bias
    extra: dict = field(default_factory=dict)


def run_stamp() -> str:
    """'commit abc1234 (+ uncommitted changes), 2024-01-01 12:00 UTC': what produced a printed figure."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""

    commit = git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = git("status", "--porcelain", "--", "bauv_gym", "baselines", "benchmarks")
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    return f"commit {commit}{' (+ uncommitted changes)' if dirty else ''}, {when}"


def _ratio(ours: float | None, thesis: float | None) -> float | None:
    if ours is None or thesis is None or not math.isfinite(ours) or thesis == 0:
        return None
    return ours / thesis


def make_env(case: Case, episode_s: float, observation: str):
    kwargs: dict[str, Any] = dict(fin_frequency=case.fin_frequency, observation=observation, fin_set=case.fin_set,
                                  reference=case.reference, episode_duration=episode_s)
    if case.d_cg is not None:
        kwargs["d_cg"] = case.d_cg
    if case.steps_per_fin_period is not None:
        kwargs["control_period"] = 1.0 / (case.fin_frequency * case.steps_per_fin_period)
    env_id = "BAUVDive-v0" if case.plane == "dive" else "BAUVYaw-v0"
    return gym.make(env_id, **kwargs)


def run_case(case: Case, episode_s: float) -> tuple[Result, Trajectory | None, Any]:
    unit = "m" if case.plane == "dive" else "deg"
    fig = case.thesis
    blank = dict(case_id=case.case_id, title=case.title, variant=case.variant, thesis_section=fig.section,
                 thesis_error=fig.error, thesis_bias_deg=fig.bias_deg, thesis_reach_s=fig.reach_s, unit=unit)
    if case.controller not in controller_names():
        status = f"not available: controller {case.controller!r} is not registered (valid: {controller_names()})"
        return Result(status=status, ours_error=None, error_ratio=None, ours_bias_deg=None, bias_ratio=None,
                      ours_reach_s=None, reach_ratio=None, **blank), None, None
    env = make_env(case, episode_s, controller_class(case.controller).observation_mode)
    controller = make_controller(case.controller, env, **case.design)
    target = case.target if case.plane == "dive" else math.radians(case.target)
    traj = run_episode(env, controller, seed=0, options={"target": target, "fin_scale": case.fin_scale})
    base = env.unwrapped
    to_unit = (lambda v: v) if case.plane == "dive" else math.degrees
    steady = traj.t >= traj.t[-1] - STEADY_S
    complete = not traj.terminated
    ours_error = to_unit(float(np.max(np.abs(traj.error[steady])))) if complete else None
    ours_bias = math.degrees(float(np.max(np.abs(traj.beta))))
    ours_reach = None
    if case.reference != "sinusoidal" and complete:
        ours_reach = settling_time(traj, REACH_BAND * abs(traj.target))
    status = "ok" if complete else f"terminated at {traj.t[-1]:.2f} s ({_worst_state(traj, base)})"
    clipped = int(np.sum(np.abs(traj.beta) >= base.max_bias_angle - 1e-12))
    # another set point than the thesis's (ch. 4: 2 m for 25 m): e_ss, beta_max and t_reach get no ratio; the lag-free
    # oscillation does (it does not depend on the set point: benchmarks.studies.fidelity_readings)
    same = case.target == _thesis_target(case)
    result = Result(status=status, ours_error=ours_error, error_ratio=_ratio(ours_error, fig.error) if same else None,
                    ours_bias_deg=ours_bias, bias_ratio=_ratio(ours_bias, fig.bias_deg) if same else None,
                    ours_reach_s=ours_reach, reach_ratio=_ratio(ours_reach, fig.reach_s) if same else None,
                    clipped_steps=clipped, **blank)
    steps = 1.0 / (case.fin_frequency * base.control_period)
    whole_periods = abs(steps - round(steps)) < 1e-9  # the control period divides the fin period
    if complete and whole_periods:
        split = steady_oscillation(traj, int(round(steps)), case.fin_frequency)
        result.ours_oscillation, result.ours_offset = to_unit(split.amplitude), to_unit(split.offset)
        result.oscillation_ratio = _ratio(result.ours_oscillation, fig.error)
    if hasattr(controller, "servo") and whole_periods:
        result.extra["floquet_radius"] = periodic_loop_radius(base.true_plant, base.control_period, controller.servo)
    if complete and whole_periods:
        result.extra.update(harmonic_amplitudes(traj, case.fin_frequency, base.control_period, to_unit))
    if hasattr(controller, "k_hat"):
        result.extra["k_hat_end"] = float(controller.k_hat)
    return result, traj, base


def _thesis_target(case: Case) -> float:
    """The set point of the thesis's own setting of `case` (its variants may run another)."""
    return THESIS_TARGETS.get(case.case_id.split("/")[0], case.target)


class SteadySplit(NamedTuple):
    amplitude: float  # of the periodic oscillation about the slowly moving mean (rad or m)
    offset: float  # mean error over the window: the lag behind a still-moving reference plus any bias


def steady_oscillation(traj: Trajectory, per_period: int, fin_frequency: float) -> SteadySplit:
    """Split the last STEADY_S seconds (whole fin periods) of the error into mean and oscillation.

    The oscillation is e minus its centred one-fin-period moving mean, so a slow lag (the G_c tail) is
    not counted in it; its amplitude is the largest |.| in the window.
    """
    periods = max(int(min(STEADY_S, traj.t[-1] / 2.0) * fin_frequency), 1)  # --quick: half the episode
    e = np.asarray(traj.error[-(periods * per_period + per_period):])  # one period more for the moving mean
    mean = np.convolve(e, np.full(per_period, 1.0 / per_period), mode="valid")  # mean[i] = mean of e[i : i + P]
    centred = e[per_period // 2 : per_period // 2 + len(mean)]
    window = slice(len(mean) - periods * per_period, len(mean))
    return SteadySplit(float(np.max(np.abs(centred[window] - mean[window]))), float(np.mean(e[-periods * per_period:])))


def harmonic_amplitudes(traj: Trajectory, fin_frequency: float, control_period: float, to_unit) -> dict[str, float]:
    """Amplitudes of the error at 0, f, 2f, 3f over the last STEADY_S seconds (whole fin periods)."""
    per_period = int(round(1.0 / (fin_frequency * control_period)))
    periods = max(int(min(STEADY_S, traj.t[-1] / 2.0) * fin_frequency), 1)  # --quick: half the episode
    e = np.asarray(traj.error[-periods * per_period :])
    spectrum = np.abs(np.fft.rfft(e)) / len(e)
    return {f"e_{n}f": to_unit(float(spectrum[n * periods] * (1 if n == 0 else 2))) for n in range(4)}


def _worst_state(traj: Trajectory, base) -> str:
    names = base.spec_plane.state_names
    ratio = np.abs(traj.state[-1]) / np.asarray(base.spec_plane.envelope)
    i = int(np.argmax(ratio))
    value = traj.state[-1, i]
    return f"{names[i]} = {math.degrees(value):.0f} deg" if names[i] in ("theta", "psi") else f"{names[i]} = {value:.3g}"


# ----- outputs ------------------------------------------------------------------------------------
def _fmt(value: float | None, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and math.isnan(value):
        return "never"
    return f"{value:.{digits}g}"


def markdown_table(results: list[Result]) -> str:
    head = ("| case | setting | status | e thesis | oscillation ours (lag-free) | ratio | e_ss ours (max abs e, with lag) | ratio "
            "| mean offset ours "
            "| beta_max thesis (deg) | ours | ratio | t_reach thesis (s) | ours | ratio | clipped steps |\n|" + "---|" * 16 + "\n")
    rows = []
    for r in results:
        setting = r.variant or "thesis"
        rows.append(f"| {r.case_id} | {setting} | {r.status if len(r.status) < 60 else r.status[:57] + '...'} "
                    f"| {_fmt(r.thesis_error)} {r.unit} | {_fmt(r.ours_oscillation)} | {_fmt(r.oscillation_ratio)} "
                    f"| {_fmt(r.ours_error)} | {_fmt(r.error_ratio)} | {_fmt(r.ours_offset, 2)} "
                    f"| {_fmt(r.thesis_bias_deg)} | {_fmt(r.ours_bias_deg)} | {_fmt(r.bias_ratio)} "
                    f"| {_fmt(r.thesis_reach_s)} | {_fmt(r.ours_reach_s)} | {_fmt(r.reach_ratio)} | {r.clipped_steps} |")
    return head + "\n".join(rows) + "\n"


def trap_evidence() -> str:
    """Numbers behind docs/controllers.md: the thesis LQR weights in the faithful model."""
    import control
    import scipy.linalg

    from bauv_gym.fins import fourier_basis
    from bauv_gym.linearize import linear_model
    from baselines.servo import internal_model

    lines = ["## Design checks: the three design traps (nominal plant unless a fin scale is named)", ""]
    env = gym.make("BAUVDive-v0", fin_frequency=8.0)
    plant = env.unwrapped.nominal_plant
    lin = linear_model(plant)
    G1, G2 = internal_model(0, plant.fin_omega, 0.5)
    A_aug = np.block([[lin.A, np.zeros((4, 1))], [np.outer(G2, lin.C), G1]])
    B_aug = np.concatenate([lin.B, [0.0]])
    K, _, poles = control.lqr(A_aug, B_aug.reshape(-1, 1), np.eye(5), 1e-4)
    K = np.asarray(K).ravel()
    fins = plant.fins.as_matrix()
    steps, period = 4000, 1.0 / plant.fin_frequency
    monodromy = np.eye(5)
    for i in range(steps):  # continuous loop, beta x harmonic terms kept: product of short exponentials
        phi = fourier_basis(plant.fin_omega, (i + 0.5) * period / steps)
        B_t = np.concatenate([lin.B_v @ np.array([phi @ fins[:, 1], phi @ fins[:, 3]]), [0.0]])
        monodromy = scipy.linalg.expm((A_aug - np.outer(B_t, K)) * period / steps) @ monodromy
    mean_only = scipy.linalg.expm((A_aug - np.outer(B_aug, K)) * period)
    from bauv_gym.references import Reference

    t = np.linspace(0.0, 60.0, 60001)
    rate = np.max(np.abs(np.gradient(Reference("filter")(t, 25.0), t)))
    lines.append(f"* Trap 3: the G_c reference to 25 m climbs at up to {rate:.2f} m/s, {rate / 0.8:.1f} times the forward "
                 f"speed U = 0.8 m/s; with z_G = 5.8e-9 m the hull has no pitch stiffness (open-loop eigenvalues "
                 f"{np.array2string(np.sort(np.linalg.eigvals(lin.A).real), precision=3)} 1/s), so following it needs |theta| far beyond "
                 f"small angles and every 25 m run leaves the 80 deg pitch envelope within 5 s; 2 m needs {rate * 2 / 25:.2f} m/s.")
    lines.append(f"* Trap 1: continuous LQR, dive k=0, Q=I, r=1e-4, 8 Hz: fastest pole {poles.real.min():.0f} rad/s; "
                 f"one-fin-period monodromy radius {np.abs(np.linalg.eigvals(mean_only)).max():.3f} with the mean fin gain only, "
                 f"{np.abs(np.linalg.eigvals(monodromy)).max():.3f} with all harmonics of f_b, m_b (> 1: unstable).")
    lines.append("* Trap 1 in simulation (same continuous gain applied every 1/16384 s, 3 s, 2 m step, 8 Hz): "
                 + "; ".join(_continuous_gain_run(K, label, scale) for label, scale in _TRAP1_FINS) + ".")
    for plane, freq in (("dive", 6.0), ("dive", 8.0), ("yaw", 6.0), ("yaw", 8.0)):
        env = gym.make("BAUVDive-v0" if plane == "dive" else "BAUVYaw-v0", fin_frequency=freq)
        base = env.unwrapped
        for label, weights in (("thesis", SERVO_THESIS[plane]), ("ours", None)):
            from baselines.servo import DEFAULT_DESIGN

            w = SERVO_THESIS[plane] if weights is not None else DEFAULT_DESIGN[plane]
            design = design_servo(base.nominal_plant, base.control_period, 2, w["r"], w["q_plant"], w["q_internal"], w["b"])
            slowest = np.abs(design.closed_loop_poles).max()
            tau = -base.control_period / math.log(slowest)
            radii = [periodic_loop_radius(base.nominal_plant.with_fins(base.nominal_plant.fins.scaled(c)), base.control_period, design)
                     for c in (0.75, 1.0, 1.25)]
            floquet_tau = -1.0 / (freq * math.log(max(radii)))
            lines.append(f"* Trap 2, {plane} {freq:g} Hz k=2 {label} (r={w['r']:g}, q_internal={w['q_internal']:g}): digital LTI "
                         f"design slowest |z| = {slowest:.6f} (time constant {tau:.0f} s); Floquet radius per fin period at fin "
                         f"scale 0.75/1/1.25 = {radii[0]:.5f}/{radii[1]:.5f}/{radii[2]:.5f} (slowest time constant "
                         f"{floquet_tau:.0f} s with the beta x harmonic terms)")
    return "\n".join(lines) + "\n"


_MEAN_ONLY = np.full((9, 4), 1e-9)  # per-coefficient fin scale: keep the mean (c0) terms only
_MEAN_ONLY[0, :] = 1.0
_TRAP1_FINS = (("fin harmonics zeroed", _MEAN_ONLY), ("literal fins", 1.0))


def _continuous_gain_run(K: np.ndarray, label: str, fin_scale) -> str:
    """Apply the continuous k = 0 LQR gain nearly continuously; count the steps beta hits its limit."""
    import warnings

    env = gym.make("BAUVDive-v0", fin_frequency=8.0, observation="state", control_period=1.0 / (8.0 * 2048), episode_duration=3.0)
    base = env.unwrapped
    with warnings.catch_warnings():  # gymnasium's checker: info["fin_scale"] is one array object every step
        warnings.filterwarnings("ignore", message=".*share an object.*")
        return _continuous_gain_episode(env, base, K, label, fin_scale)


def _continuous_gain_episode(env, base, K: np.ndarray, label: str, fin_scale) -> str:
    obs, _ = env.reset(options={"target": 2.0, "fin_scale": fin_scale})
    integral, steps, info, terminated = 0.0, 0, {}, False
    while True:
        beta = -K[:4] @ base.state - K[4] * integral
        integral += base.control_period * 0.5 * obs[2]  # x_s_dot = G2 e, G2 = 0.5
        obs, _, terminated, truncated, info = env.step([beta])
        steps += 1
        if terminated or truncated:
            break
    end = "left the envelope" if terminated else "ran 3 s"
    return f"{label}: {info['clipped_actions']} of {steps} steps clipped at +-70 deg, {end}"


def save_figure(path: str, case: Case, traj: Trajectory, base) -> None:
    """One case's trajectory, the thesis's figure panels (a)-(g): every axis labelled with its unit, the output against
    its reference in the shared reference style, signed angles on y ranges symmetric about 0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dive = case.plane == "dive"
    scale = 1.0 if dive else 180.0 / math.pi
    unit = "m" if dive else "deg"
    output = "depth z" if dive else "yaw psi"
    second = (np.degrees(traj.state[:, 3]), "pitch angle theta", "deg") if dive else (traj.state[:, 0], "lateral velocity v", "m/s")
    zoom = traj.t >= traj.t[-1] - 1.0
    # (series, title, y label, signed angle): the output's panel draws the reference second, in the reference style
    panels = [
        ((traj.output * scale, traj.reference * scale), f"(a) {output} and reference", f"{output} ({unit})", False),
        ((second[0],), f"(b) {second[1]}", f"{second[1].split()[-1]} ({second[2]})", second[2] == "deg"),
        ((traj.fin_force,), "(c) fin force", "force (N)", False),
        ((traj.fin_moment,), "(d) moment", "moment (N m)", False),
        ((np.degrees(traj.beta),), "(e) bias angle", "beta (deg)", True),
        ((traj.error * scale,), "(f) tracking error e", f"e ({unit})", not dive),
    ]
    line = style_of(0).line()
    fig, axes = plt.subplots(4, 2, figsize=(10, 11), layout="constrained")
    for ax, (series, title, ylabel, signed_angle) in zip(axes.flat, panels):
        for i, s in enumerate(series):
            ax.plot(traj.t, s, **({**line, "linewidth": 0.6} if i == 0 else REFERENCE_STYLE), label="reference" if i else output)
        if signed_angle:
            top = max(abs(v) for v in ax.get_ylim())
            ax.set_ylim(-top, top)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("t (s)", fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
    ax = axes.flat[6]
    ax.plot(traj.t[zoom], traj.error[zoom] * scale, lw=0.8, **line)
    ax.set_title("(g) tracking error, last 1 s", fontsize=9)
    ax.set_xlabel("t (s)", fontsize=8)
    ax.set_ylabel(f"e ({unit})", fontsize=8)
    axes.flat[7].axis("off")
    fig.legend(*axes.flat[0].get_legend_handles_labels(), loc="outside right upper", fontsize=8)
    fig.suptitle(f"{case.case_id} {case.variant or 'thesis setting'}: {case.title}", fontsize=10)
    atomic.save_figure(fig, path, dpi=80)
    plt.close(fig)


def save_trajectory_csv(path: str, traj: Trajectory, state_names: tuple[str, ...]) -> None:
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["t", "output", "reference", "error", "beta", *state_names, "fin_force", "fin_moment"])
    for i in range(len(traj.t)):
        writer.writerow([f"{traj.t[i]:.6f}", traj.output[i], traj.reference[i], traj.error[i], traj.beta[i], *traj.state[i],
                         traj.fin_force[i], traj.fin_moment[i]])
    atomic.write_text(path, buffer.getvalue())


def _slug(case_id: str) -> str:
    return case_id.replace("/", "_").replace(" ", "").replace(".", "_")


def select(cases: list[Case], spec: str | None) -> list[Case]:
    """--cases '4,5.III,3.I/ours': a chapter, a case (all its variants) or one exact case id."""
    if not spec:
        return list(cases)
    wanted = [s.strip() for s in spec.split(",") if s.strip()]
    chosen = [c for c in cases if any(c.case_id == w or c.case_id.split("/")[0] == w or str(c.chapter) == w for w in wanted)]
    if not chosen:
        raise SystemExit(f"--cases {spec!r} matches no case; ids look like 4, 4.III, 4.III/ours (see --list)")
    return chosen


DEFAULT_OUT = "results/reproduce"
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS_PATH = os.path.join(ROOT, "docs", "reproduce.md")
DOCS_BEGIN = "<!-- reproduce:begin (written by python -m benchmarks.reproduce --write-docs) -->"
DOCS_END = "<!-- reproduce:end -->"
TITLE = "# Reproduction of the thesis cases"


@dataclass
class Args:
    out: str = DEFAULT_OUT
    cases: str | None = None
    quick: bool = False
    save_trajectories: bool = False
    no_figures: bool = False
    list: bool = False
    force: bool = False
    write_docs: bool = False


def parse_args(argv: list[str] | None = None) -> Args:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=Args.out,
                        help=f"output folder (default {DEFAULT_OUT}); the run is written to a new folder beside it and "
                             "swapped in whole when complete. A non-empty folder other than the default (which "
                             "`make reproduce` re-writes) is replaced only with --force")
    parser.add_argument("--force", action="store_true", help="replace a non-empty --out folder")
    parser.add_argument("--cases", default=None, help="comma-separated chapters / case ids, e.g. '4,5.III,3.I/ours'")
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_EPISODE_S:g} s episodes (smoke test)")
    parser.add_argument("--save-trajectories", action="store_true", help="write each run's trajectory (.npz and .csv)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--list", action="store_true", help="list the case ids and exit")
    parser.add_argument("--write-docs", action="store_true",
                        help="also write the report into docs/reproduce.md, between its markers (every case, full "
                             "episodes: not with --quick or --cases)")
    args = Args(**vars(parser.parse_args(argv)))
    if args.list:
        return args
    if args.write_docs and (args.quick or args.cases):
        parser.error("--write-docs writes docs/reproduce.md's whole table from full episodes: not with "
                     + " or ".join(f for f, on in (("--quick", args.quick), (f"--cases {args.cases!r}", args.cases)) if on))
    try:
        select(CASES, args.cases)
    except SystemExit as err:
        parser.error(str(err))
    cli.check_out_folder(parser, args.out, args.force, default=DEFAULT_OUT)
    return args


def main(argv: list[str] | None = None) -> list[Result]:
    """Run the selected cases; returns their results (a run where none could run writes nothing)."""
    args = parse_args(argv)
    if args.list:
        for c in CASES:
            print(f"{c.case_id:18s} {c.variant or 'thesis setting':34s} {c.title}")
        return []
    cases = select(CASES, args.cases)
    episode_s = QUICK_EPISODE_S if args.quick else EPISODE_S
    started, load_start = time.time(), os.getloadavg()[0]
    command = shlex.join(["python", "-m", "benchmarks.reproduce", *(sys.argv[1:] if argv is None else argv)])
    results: list[Result] = []
    with atomic.atomic_folder(args.out) as work:  # one run's files, swapped in together
        for case in cases:
            t0 = time.time()
            result, traj, base = run_case(case, episode_s)
            results.append(result)
            if traj is not None:
                if not args.no_figures:
                    save_figure(os.path.join(work, f"{_slug(case.case_id)}.png"), case, traj, base)
                if args.save_trajectories:
                    traj.save(os.path.join(work, f"{_slug(case.case_id)}.npz"))
                    save_trajectory_csv(os.path.join(work, f"{_slug(case.case_id)}.csv"), traj, base.spec_plane.state_names)
            print(f"{case.case_id:16s} {result.status[:70]:70s} ({time.time() - t0:.1f} s)", file=sys.stderr)
        if not any_ran(results):
            print(f"benchmarks.reproduce: no case could run; nothing written to {args.out}", file=sys.stderr)
            raise atomic.Discard
        body = write_reports(work, results, cases, episode_s, args.quick, f"`{command}`", started, load_start)
    if args.write_docs:
        missing = [r.case_id for r in results if r.status.startswith("not available")]
        if missing:  # the docs table shows every case's figures, or stays as it was
            raise SystemExit(f"benchmarks.reproduce --write-docs: {len(missing)} cases could not run ({', '.join(missing)}); "
                             f"{DOCS_PATH} left as it was ({args.out} has this run)")
        docs_section.write_section(DOCS_PATH, DOCS_BEGIN, DOCS_END, body)
        print(f"wrote {DOCS_PATH} (between its reproduce markers)", file=sys.stderr)
    return results


def any_ran(results: list[Result]) -> bool:
    return any(not r.status.startswith("not available") for r in results)


def write_reports(out: str, results: list[Result], cases: list[Case], episode_s: float, quick: bool, command: str,
                  started: float, load_start: float) -> str:
    """Write reproduce.md, .json and .csv into `out`; returns the report below its title (docs/reproduce.md's section)."""
    table = markdown_table(results)
    evidence = "" if quick else "\n" + trap_evidence()
    floquet = "".join(f"* {r.case_id}: {', '.join(f'{k} = {v:.5g}' for k, v in r.extra.items())}\n" for r in results if r.extra)
    stamp = (f"{command}, {run_stamp()}: {len(results)} runs{' and the design checks' if evidence else ''} in "
             f"{docs_section.wall_and_load(started, load_start)}")
    header = (f"{stamp}.\n\n"
              f"Episode {episode_s:g} s; oscillation = max |e - its one-fin-period moving mean| over the last "
              f"{STEADY_S:g} s (m for dive, deg for yaw): the lag-free periodic steady oscillation the thesis "
              f"describes ('average tracking error is zero'), the headline against the thesis's 'magnitude of the "
              f"tracking error'; e_ss = max |e| over the same window, which includes the lag behind a reference still "
              f"moving at the end, beside it; mean offset = mean e over the window (signed); a run at another set "
              f"point than the thesis's (ch. 4: 2 m for 25 m) has a ratio for the oscillation only, which does not "
              f"depend on the set point; t_reach = time after which |y - y*| stays within {REACH_BAND:.0%} of |y*| "
              "('never': not within the band at the end); ratio = ours / thesis. Thesis numbers transcribed from the "
              "section named in reproduce.json; '-' where the thesis prints none.\n\n")
    body = header + table + evidence + ("\n## Per-run extras\n\n" + floquet if floquet else "")
    markdown = f"{TITLE}\n\n{body}"
    atomic.write_text(os.path.join(out, "reproduce.md"), markdown)
    rows = [asdict(r) for r in results]
    atomic.write_text(os.path.join(out, "reproduce.json"), json.dumps(
        {"episode_s": episode_s, "cases": rows,
         "thesis": {c.case_id: asdict(c.thesis) for c in cases if c.thesis is not None}}, indent=2, default=float))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=[k for k in rows[0] if k != "extra"] + ["extra"])
    writer.writeheader()
    for row in rows:
        writer.writerow({**row, "extra": json.dumps(row["extra"])})
    atomic.write_text(os.path.join(out, "reproduce.csv"), buffer.getvalue())
    print(table)
    if evidence:
        print(evidence)
    return body


def cli_main(argv: list[str] | None = None) -> int:
    """Exit status: 0, or 1 when no selected case could run."""
    results = main(argv)
    return 1 if results and not any_ran(results) else 0


if __name__ == "__main__":
    cli.run_main(cli_main, "benchmarks.reproduce")
