"""The evidence for docs/controllers.md's ch. 3 "Thesis settings changed" table: the adaptive yaw
servoregulator (sec. 3.3: 8 Hz, psi* = 25 deg, 60 s, fin scales 0.75 / 1 / 1.25) with the
reference output y_m of the thesis (`reference_rate=False`), with gamma = 0.01, and over a range of
K_hat(0) at the env's 128 Hz control rate. Each run is `benchmarks.reproduce.run_case` on a case
that differs from 3.I/ours only in the design.

    python -m benchmarks.studies.yaw_settings
"""

from __future__ import annotations

import dataclasses
import math
import time

from benchmarks.reproduce import CASES, run_case, run_stamp

SCALES = (0.75, 1.0, 1.25)
K_HAT0 = (2.0, 3.0, 4.0, 5.0, 8.0, 10.0)
EPISODE_S = 60.0


def _runs(design: dict) -> list[tuple[float, object, object]]:
    base = next(c for c in CASES if c.case_id == "3.I/ours")
    out = []
    for scale in SCALES:
        case = dataclasses.replace(base, case_id=f"3/{design}/{scale}", design=dict(design), fin_scale=scale)
        result, traj, _ = run_case(case, EPISODE_S)
        out.append((scale, result, traj))
    return out


def _cells(runs, cell) -> str:
    return " / ".join(cell(result, traj) for _, result, traj in runs)


def main() -> str:
    started = time.perf_counter()
    lines = [f"`python -m benchmarks.studies.yaw_settings`, {run_stamp()}", "",
             f"adaptive yaw, 8 Hz, psi* = 25 deg, {EPISODE_S:g} s; each cell: fin scale {' / '.join(map(str, SCALES))}", ""]
    end_psi = lambda r, t: f"{math.degrees(t.output[-1]):.1f}" if t is not None else "-"  # noqa: E731
    k_hat = lambda r, t: f"{r.extra.get('k_hat_end', float('nan')):.3g}"  # noqa: E731
    clipped = lambda r, t: f"{r.clipped_steps}"  # noqa: E731
    status = lambda r, t: "ok" if r.status == "ok" else r.status.replace("terminated at", "ends").split(" (")[0]  # noqa: E731
    lines.append("| design | psi at the end (deg) | K_hat at the end | clipped steps | status |")
    lines.append("|---|---|---|---|---|")
    designs = [{"reference_rate": False}, {"gamma": 0.01}, {"gamma": 1.0}] + [{"k_hat0": k} for k in K_HAT0]
    for design in designs:
        runs = _runs(design)
        label = ", ".join(f"{k}={v}" for k, v in design.items())
        lines.append(f"| {label} | {_cells(runs, end_psi)} | {_cells(runs, k_hat)} | {_cells(runs, clipped)} | {_cells(runs, status)} |")
    lines += ["", f"Wall time {time.perf_counter() - started:.0f} s; the other design arguments are the defaults "
              "(lam 0.01, mu 40, k_hat0 4, gamma 1, reference_rate True)."]
    text = "\n".join(lines)
    print(text)
    return text


if __name__ == "__main__":
    main()
