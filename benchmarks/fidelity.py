"""Evidence for the open fidelity points of the reproduction: chatter, fin loads, sampled-model zeros.

    python -m benchmarks.fidelity [--sections chatter,loads,zeros] [--quick]
    python -m benchmarks.fidelity --write-docs   # also docs/reproduce.md (between its fidelity markers)

chatter: ch. 3, why K_hat(0) = 20 clips at 128 Hz: the linear sampled loop (K_hat frozen) is stable
         with the mean fin gain and with all fin harmonics; its periodic steady orbit (the fin's
         beta-independent forcing f_a, m_a) swings beta by K_hat times the ripple in r.
loads:   fin force and moment of our runs next to the thesis's figures, split into per fin / net
         of both, the beta-independent ripple part phi.f_a and the bias part beta phi.f_b.
zeros:   ch. 6, zeros of the sampled model (eq. 6.4) outside the unit circle against the sampling
         phase within the fin period, and the phase the controller samples at; the count of unstable
         zeros over the phases for each fin arm d_cg.
Every table in docs/reproduce.md's "Fidelity points" is printed here; the header names the command, the
commit, the date (UTC), the wall time and the load. With --write-docs (every section, full episodes) the
same text replaces the section between docs/reproduce.md's fidelity markers; the prose around it is kept.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time
from typing import NamedTuple

import control
import gymnasium as gym
import numpy as np

import bauv_gym  # noqa: F401  (registers the envs)
from bauv_gym.fins import fourier_basis
from bauv_gym.linearize import linear_model, sampled_model
from bauv_gym.params import FINS_SEC_3_3, FINS_SEC_6_4, DiveHull, DivePlant
from baselines.adaptive_yaw import THESIS_DESIGN as YAW_THESIS
from benchmarks import docs_section
from benchmarks.reproduce import CASES, DOCS_PATH, EPISODE_S, QUICK_EPISODE_S, run_case, run_stamp

ACTION_LIMIT_DEG = 70.0


# ----- ch. 3: the adaptive yaw loop with K_hat frozen ------------------------------------------
class YawOrbit(NamedTuple):
    rate_hz: float
    k_hat: float
    radius_mean_gain: float  # one fin period, fin harmonics dropped (B = B_v (f_b0, m_b0))
    radius_harmonics: float  # one fin period, every harmonic of f_b, m_b (monodromy)
    next_mean_gain: float  # the same, second-largest |eigenvalue| (the radius is the slow lambda mode)
    next_harmonics: float
    r_ripple_deg_s: float  # half peak-to-peak of the sampled r on the periodic steady orbit
    beta_min_deg: float
    beta_max_deg: float


def _yaw_step_matrix(A_d: np.ndarray, B_d: np.ndarray, k_hat: float, period: float, lam: float, mu: float) -> np.ndarray:
    """(v, r, psi, integral) -> next: beta = -K e1 + mu I, I += T (-K e1), e1 = r + lam psi (eq. 3.4, 3.23)."""
    e1_row = np.array([0.0, 1.0, lam])
    top = np.hstack([A_d - k_hat * np.outer(B_d, e1_row), (mu * B_d)[:, None]])
    bottom = np.hstack([-period * k_hat * e1_row, [1.0]])
    return np.vstack([top, bottom])


def yaw_orbit(steps_per_period: int, k_hat: float, lam: float = YAW_THESIS["lam"], mu: float = YAW_THESIS["mu"]) -> YawOrbit:
    plant = gym.make("BAUVYaw-v0", fin_frequency=8.0).unwrapped.nominal_plant
    lin = linear_model(plant)
    period = 1.0 / (plant.fin_frequency * steps_per_period)
    mean = control.c2d(control.ss(lin.A, lin.B[:, None], np.eye(3), 0.0), period)
    one = _yaw_step_matrix(mean.A, np.asarray(mean.B).ravel(), k_hat, period, lam, mu)
    mean_eigs = np.sort(np.abs(np.linalg.eigvals(np.linalg.matrix_power(one, steps_per_period))))[::-1]
    steps = [sampled_model(plant, period, start_time=j * period) for j in range(steps_per_period)]
    monodromy, forced = np.eye(4), np.zeros(4)
    for s in steps:
        M = _yaw_step_matrix(s.A_d, s.B_d, k_hat, period, lam, mu)
        monodromy, forced = M @ monodromy, M @ forced + np.append(s.D_d, 0.0)
    z = np.linalg.solve(np.eye(4) - monodromy, forced)  # the periodic steady orbit at phase 0
    beta, r = [], []
    for s in steps:
        beta.append(-k_hat * (z[1] + lam * z[2]) + mu * z[3])
        r.append(z[1])
        z = _yaw_step_matrix(s.A_d, s.B_d, k_hat, period, lam, mu) @ z + np.append(s.D_d, 0.0)
    beta_deg, r_deg = np.degrees(beta), np.degrees(r)
    full_eigs = np.sort(np.abs(np.linalg.eigvals(monodromy)))[::-1]
    return YawOrbit(plant.fin_frequency * steps_per_period, k_hat, float(mean_eigs[0]), float(full_eigs[0]),
                    float(mean_eigs[1]), float(full_eigs[1]), float(np.ptp(r_deg) / 2),
                    float(beta_deg.min()), float(beta_deg.max()))


def open_loop_r_ripple_deg_s() -> float:
    """Half peak-to-peak of r forced by f_a, m_a alone (beta = 0), linear plant, continuous time."""
    plant = gym.make("BAUVYaw-v0", fin_frequency=8.0).unwrapped.nominal_plant
    lin = linear_model(plant)
    fins = plant.fins.as_matrix()
    t = np.linspace(0.0, 1.0 / plant.fin_frequency, 801)
    r = np.zeros_like(t)
    for n in range(1, 5):
        w = n * plant.fin_omega
        response = np.linalg.solve(1j * w * np.eye(3) - lin.A, lin.B_v)[1]  # r per unit (f, m) at e^{jwt}
        for col, basis in ((2 * n - 1, np.sin), (2 * n, np.cos)):  # phi entries sin(nwt), cos(nwt)
            amplitude = response @ fins[col, [0, 2]]
            phase = 0.0 if basis is np.cos else -math.pi / 2
            r += np.real(amplitude * np.exp(1j * (w * t + phase)))
    return float(np.degrees(np.ptp(r) / 2))


def chatter_section() -> str:
    lines = ["### Ch. 3: K_hat(0) = 20 at 128 Hz (K_hat frozen, linear sampled loop, 8 Hz, fin scale 1)", "",
             "| control rate (Hz) | K_hat | radius / fin period, mean fin gain (next mode) | "
             "radius, all fin harmonics (next mode) | "
             "r ripple on the steady orbit (deg/s, half p-p) | beta on the steady orbit (deg) | beyond +-70 deg |",
             "|---|---|---|---|---|---|---|"]
    for steps in (16, 256):
        for k_hat in (4.0, 20.0):
            o = yaw_orbit(steps, k_hat)
            beyond = "yes" if max(-o.beta_min_deg, o.beta_max_deg) > ACTION_LIMIT_DEG else "no"
            lines.append(f"| {o.rate_hz:g} | {o.k_hat:g} | {o.radius_mean_gain:.5f} ({o.next_mean_gain:.3g}) | "
                         f"{o.radius_harmonics:.5f} ({o.next_harmonics:.3g}) | "
                         f"{o.r_ripple_deg_s:.2f} | {o.beta_min_deg:.1f} ... {o.beta_max_deg:.1f} | {beyond} |")
    lines.append("")
    lines.append(f"Open-loop r ripple from f_a, m_a alone (beta = 0, continuous): {open_loop_r_ripple_deg_s():.2f} deg/s "
                 "half peak-to-peak. The radii are the slow lambda mode, exp(-0.01 x 0.125) = 0.99875; in brackets the "
                 "next largest |eigenvalue| per fin period.")
    return "\n".join(lines) + "\n"


# ----- fin loads against the thesis's figures ----------------------------------------------------
THESIS_LOADS = {  # case: (force N, moment N m, thesis beta_max deg, section)
    "3.I": (45.0, 0.4, 20.0, "3.3 case I"),
    "4.I": (12.0, 0.15, 8.0, "4.6 case I"),
    "5.I": (30.0, 0.25, 20.0, "5.3 case I"),
    "6.I": (50.0, 0.3, 40.0, "6.4 case I"),
    "6.II": (80.0, 0.5, 60.0, "6.4 case II"),
}
LOAD_RUNS = ("3.I/ours", "4.I/2 m", "5.I", "6.I/ours", "6.II/ours")


class LoadSplit(NamedTuple):
    """Peak absolute values over a run (N, N m); per fin unless named net."""

    net_force: float
    fin_force: float
    ripple_force: float  # phi . f_a (beta-independent)
    bias_force: float  # beta phi . f_b
    bias_mean_force: float  # beta f_b[0] (the averaged force the designs see)
    net_moment: float
    fin_moment: float
    ripple_moment: float
    bias_moment: float
    bias_mean_moment: float
    reconstruction_error: float  # max |rebuilt net force - env's|, N


def load_split(traj, base) -> LoadSplit:
    plant = base.nominal_plant
    scale = np.broadcast_to(np.asarray(traj.fin_scale, dtype=float), (9, 4)) if np.ndim(traj.fin_scale) else traj.fin_scale
    fins = plant.fins.as_matrix() * scale
    phi = fourier_basis(plant.fin_omega, traj.t)
    beta = traj.fin_angle
    ripple_f, per_b_f = phi @ fins[:, 0], phi @ fins[:, 1]
    ripple_m, per_b_m = phi @ fins[:, 2], phi @ fins[:, 3]
    force = ripple_f + beta * per_b_f
    moment = ripple_m + beta * per_b_m
    rebuilt = -2.0 * force
    peak = lambda x: float(np.max(np.abs(x[1:])))  # noqa: E731  (index 0: reset, no step applied yet)
    return LoadSplit(peak(traj.fin_force), peak(force), peak(ripple_f), peak(beta * per_b_f), peak(beta * fins[0, 1]),
                     peak(traj.fin_moment), peak(moment), peak(ripple_m), peak(beta * per_b_m), peak(beta * fins[0, 3]),
                     float(np.max(np.abs(rebuilt[1:] - traj.fin_force[1:]))))


def loads_section(episode_s: float = EPISODE_S) -> str:
    lines = ["### Fin force and moment against the thesis's figures (peak absolute value over each run)", "",
             "| run | thesis force (N) | net f_p | per fin f | ripple phi.f_a | bias beta phi.f_b | beta f_b0 | "
             "thesis beta_max x f_b0 | thesis moment (N m) | net m_p | per fin m | ripple phi.m_a | bias beta phi.m_b | "
             "beta m_b0 | thesis beta_max x m_b0 |", "|" + "---|" * 15]
    by_id = {c.case_id: c for c in CASES}
    for run_id in LOAD_RUNS:
        case = by_id[run_id]
        thesis_force, thesis_moment, thesis_beta, _ = THESIS_LOADS[run_id.split("/")[0]]
        result, traj, base = run_case(case, episode_s)
        if traj is None:  # the loads table shows every run, or nothing is printed (nor written to the docs)
            raise SystemExit(f"benchmarks.fidelity: {run_id} could not run ({result.status}); nothing written")
        s = load_split(traj, base)
        assert s.reconstruction_error < 1e-6 * max(1.0, s.net_force), s  # f_p = -2 phi.(f_a + beta f_b)
        fins = base.nominal_plant.fins
        b = math.radians(thesis_beta)
        ended = "" if result.status == "ok" else f" ({result.status.split(' (')[0]})"
        lines.append(f"| {run_id}{ended} | {thesis_force:g} | {s.net_force:.1f} | {s.fin_force:.1f} | {s.ripple_force:.1f} | "
                     f"{s.bias_force:.1f} | {s.bias_mean_force:.1f} | {b * fins.f_b[0]:.1f} | {thesis_moment:g} | "
                     f"{s.net_moment:.2f} | {s.fin_moment:.3f} | {s.ripple_moment:.3f} | {s.bias_moment:.3f} | "
                     f"{s.bias_mean_moment:.3f} | {b * abs(fins.m_b[0]):.3f} |")
    lines.append("")
    lines.append("Thesis figure / thesis beta_max (per rad): " + "; ".join(
        f"{cid} {f / math.radians(b):.0f} N, {m / math.radians(b):.2f} N m" for cid, (f, m, b, _) in THESIS_LOADS.items()))
    t = np.linspace(0.0, 1.0, 4001)
    for name, fins in (("sec3.3", FINS_SEC_3_3), ("sec6.4", FINS_SEC_6_4)):
        table = fourier_basis(2.0 * math.pi, t) @ fins.as_matrix()
        stats = [f"{col}: mean {abs(np.mean(table[:, i])):.3g}, rms {np.sqrt(np.mean(table[:, i] ** 2)):.3g}, "
                 f"peak {np.max(np.abs(table[:, i])):.3g}" for i, col in enumerate(("phi.f_a", "phi.f_b", "phi.m_a", "phi.m_b"))]
        lines.append(f"One fin, {name} set, over a fin period (N, N/rad, N m, N m/rad): " + "; ".join(stats) + ".")
    lines.append("")
    lines.append("Net f_p = -2 f and m_p = 2 (d_cg f + m) are what the env reports (info['fin_force'], "
                 "info['fin_moment']) and what reproduce's figures plot; the rest are one fin's f, m of eq. 2.7, "
                 "rebuilt from the run's bias angle (checked against the env's net force to 1e-6).")
    return "\n".join(lines) + "\n"


# ----- ch. 6: unstable zeros against the sampling phase ------------------------------------------
def zeros_section(phases: int = 16) -> str:
    plant = DivePlant(hull=DiveHull(), fins=FINS_SEC_6_4, d_cg=0.02, fin_frequency=8.0)
    period = 1.0 / plant.fin_frequency
    lines = ["### Ch. 6: zeros of the sampled model (eq. 6.4, T = T_0 = 0.125 s, sec. 6.4 fins, d_cg = 0.02 m) "
             "against the sampling phase t_0 within the fin period", "",
             "| phase j (t_0 = j T_0 / 16) | zeros | outside the unit circle |", "|---|---|---|"]
    counts = []
    for j in range(phases):
        sm = sampled_model(plant, start_time=j * period / phases)
        zeros = np.sort_complex(control.ss(sm.A_d, sm.B_d[:, None], sm.C[None, :], 0.0, period).zeros())
        outside = int(np.sum(np.abs(zeros) > 1.0))
        counts.append(outside)
        text = ", ".join(f"{z.real:.4f}" + (f"{z.imag:+.4f}j" if abs(z.imag) > 1e-9 else "") for z in zeros)
        lines.append(f"| {j} | {text} | {outside} |")
    one = [j for j, c in enumerate(counts) if c == 1]
    lines.append("")
    lines.append(f"One zero outside the unit circle at {len(one)} of {phases} phases (j = {', '.join(map(str, one))}); "
                 "the poles do not depend on the phase (A_d = expm(A T_0)). The ch. 6 controller samples at phase "
                 "j = 0: it updates beta when the env's step count is a multiple of T_0 / T_c, with the env's fin "
                 "time starting at 0 at reset, and designs on sampled_model(nominal_plant) with start_time = 0.")
    lines += ["", zero_counts_over_d_cg(phases)]
    return "\n".join(lines) + "\n"


ZERO_COUNT_D_CG = (-0.1, 0.0, 0.02, 0.03, 0.15, 0.3, 0.4, 0.5, 0.64)  # m; 0.02 and 0.03 sec. 6.4, 0.15 sec. 4.6, l/2 = 0.64


def zero_counts_over_d_cg(phases: int = 16) -> str:
    """How many of `phases` sampling phases give 0, 1, 2, ... zeros outside the unit circle, per fin arm d_cg (sec. 6.4:
    "a single unstable zero if the fins are attached closer to the cg, but two ... if the fin distance ... exceeds a
    critical value")."""
    period = 1.0 / 8.0
    table = {}
    for d_cg in ZERO_COUNT_D_CG:
        plant = DivePlant(hull=DiveHull(), fins=FINS_SEC_6_4, d_cg=d_cg, fin_frequency=8.0)
        counts = []
        for j in range(phases):
            sm = sampled_model(plant, start_time=j * period / phases)
            zeros = control.ss(sm.A_d, sm.B_d[:, None], sm.C[None, :], 0.0, period).zeros()
            counts.append(int(np.sum(np.abs(zeros) > 1.0)))
        table[d_cg] = counts
    most = max(max(c) for c in table.values())
    lines = [f"Zeros outside the unit circle against d_cg (phases j = 0 ... {phases - 1} as above; the count of phases "
             "with each number of unstable zeros, and the number at the controller's phase j = 0):", "",
             "| d_cg (m) | " + " | ".join(f"phases with {n}" for n in range(most + 1)) + " | at j = 0 |",
             "|" + "---|" * (most + 3)]
    for d_cg, counts in table.items():
        lines.append(f"| {d_cg:g} | " + " | ".join(str(counts.count(n)) for n in range(most + 1)) + f" | {counts[0]} |")
    return "\n".join(lines)


SECTIONS = {"chatter": chatter_section, "loads": loads_section, "zeros": zeros_section}
DOCS_BEGIN = "<!-- fidelity:begin (written by python -m benchmarks.fidelity --write-docs) -->"
DOCS_END = "<!-- fidelity:end -->"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sections", default=None, help=f"comma-separated subset of {','.join(SECTIONS)} (default: all)")
    parser.add_argument("--quick", action="store_true", help=f"loads over {QUICK_EPISODE_S:g} s episodes (smoke test)")
    parser.add_argument("--write-docs", action="store_true",
                        help="also write the output into docs/reproduce.md, between its fidelity markers (every "
                             "section, full episodes: not with --quick or --sections)")
    args = parser.parse_args(argv)
    if args.write_docs and (args.quick or args.sections is not None):
        parser.error("--write-docs writes docs/reproduce.md's whole fidelity section from full episodes: not with "
                     + " or ".join(f for f, on in (("--quick", args.quick), (f"--sections {args.sections!r}",
                                                                              args.sections is not None)) if on))
    args.chosen = [s.strip() for s in (args.sections or ",".join(SECTIONS)).split(",") if s.strip()]
    unknown = [s for s in args.chosen if s not in SECTIONS]
    if unknown or not args.chosen:
        parser.error(f"--sections {args.sections!r}: unknown {unknown}; valid: {','.join(SECTIONS)}")
    return args


def main(argv: list[str] | None = None) -> str:
    """Print the chosen sections below their stamp; returns that text (with --write-docs also in the docs)."""
    args = parse_args(argv)
    command = shlex.join(["python", "-m", "benchmarks.fidelity", *(sys.argv[1:] if argv is None else argv)])
    started, load_start = time.time(), os.getloadavg()[0]
    run = {"loads": lambda: loads_section(QUICK_EPISODE_S if args.quick else EPISODE_S)}
    body = "\n".join(run.get(s, SECTIONS[s])() for s in args.chosen)
    stamp = f"`{command}`, {run_stamp()}: sections {', '.join(args.chosen)} in {docs_section.wall_and_load(started, load_start)}."
    text = f"{stamp}\n\n{body}"
    print(text)
    if args.write_docs:
        docs_section.write_section(DOCS_PATH, DOCS_BEGIN, DOCS_END, text)
        print(f"wrote {DOCS_PATH} (between its fidelity markers)", file=sys.stderr)
    return text


if __name__ == "__main__":
    main()
