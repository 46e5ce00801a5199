"""Poles and zeros of the exact sampled dive model (eq. 6.4) next to the thesis's (sec. 6.4).

    python -m benchmarks.studies.sampled_model
"""

from __future__ import annotations

import dataclasses
import itertools

import control
import numpy as np

from bauv_gym.linearize import linear_model, sampled_model
from bauv_gym.params import FINS_SEC_6_4, DiveHull, DivePlant, Environment

THESIS_POLES = (1.0, 0.3675, 0.9854, 1.0)  # sec. 6.4
THESIS_ZEROS = (24.3685, -0.2261, 0.5540)  # sec. 6.4 ("24.3685, -0.2261, 0.5540")


def poles_and_zeros(plant: DivePlant) -> tuple[np.ndarray, np.ndarray]:
    sm = sampled_model(plant)
    sys = control.ss(sm.A_d, sm.B_d[:, None], sm.C[None, :], 0.0, sm.period)
    return np.sort_complex(sys.poles()), np.sort_complex(sys.zeros())


def _fmt(values) -> str:
    return ", ".join(f"{complex(v).real:.4f}" + (f"{complex(v).imag:+.4f}j" if abs(complex(v).imag) > 1e-9 else "") for v in values)


def coefficient_permutation_search(plant: DivePlant) -> tuple[float, str]:
    """Best match of the two non-unit poles over all assignments of the four printed Z' values to
    the Z' slots and the four M' values to the M' slots, rho in {1000, 1025}, f in {6, 8} Hz."""
    hull = plant.hull
    z_values = [hull.zp_qdot, hull.zp_wdot, hull.zp_q, hull.zp_w]
    m_values = [hull.mp_qdot, hull.mp_wdot, hull.mp_q, hull.mp_w]
    target = np.array(sorted(THESIS_POLES[1:3]))
    best = (np.inf, "")
    for rho, freq in itertools.product((1000.0, 1025.0), (6.0, 8.0)):
        for pz in itertools.permutations(z_values):
            for pm in itertools.permutations(m_values):
                trial_hull = dataclasses.replace(
                    hull, zp_qdot=pz[0], zp_wdot=pz[1], zp_q=pz[2], zp_w=pz[3],
                    mp_qdot=pm[0], mp_wdot=pm[1], mp_q=pm[2], mp_w=pm[3],
                )
                trial = dataclasses.replace(plant, hull=trial_hull, fin_frequency=freq, env=Environment(rho=rho))
                eig = np.sort(np.linalg.eigvals(sampled_model(trial).A_d).real)
                eig = np.sort(eig[np.abs(eig - 1.0) > 1e-4])
                if eig.size == 2:
                    err = float(np.abs(eig - target).max())
                    if err < best[0]:
                        best = (err, f"rho={rho:g}, f={freq:g} Hz, poles {_fmt(eig)}")
    return best


def main() -> None:
    plant = DivePlant(hull=DiveHull(), fins=FINS_SEC_6_4, d_cg=0.02, fin_frequency=8.0)
    poles, zeros = poles_and_zeros(plant)
    eig = np.linalg.eigvals(linear_model(plant).A)
    print("Sampled dive model, eq. 6.4: T = 1/f = 0.125 s, fins sec. 6.4, d_cg = 0.02 m, literal App. I.1 hull")
    print("| | ours | thesis (sec. 6.4) |\n|---|---|---|")
    print(f"| poles | {_fmt(poles)} | {_fmt(THESIS_POLES)} |")
    print(f"| zeros | {_fmt(zeros)} | {_fmt(THESIS_ZEROS)} |")
    print(f"| continuous eigenvalues of A (1/s) | {_fmt(np.sort(eig.real))} | "
          f"{_fmt(np.log(np.array(THESIS_POLES[1:3])) * 8.0)} (implied by the thesis poles) |")
    err, where = coefficient_permutation_search(plant)
    print(f"\nBest of 2304 coefficient-assignment / rho / frequency variants: max pole error {err:.4f} ({where})")


if __name__ == "__main__":
    main()
