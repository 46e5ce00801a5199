"""Reference trajectories (pure functions of time), sec. 3.3 and sec. 6.4."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REFERENCE_KINDS = ("filter", "exponential", "sinusoidal")

# CommandFilter()'s step-response terms as scipy.signal.residue gives them (float.hex of the real and imaginary parts;
# tests/test_accel.py checks they still do): an env with the thesis's filter then needs no scipy.signal, whose import
# costs most of a second. The stored trajectories (tests/data) were made with exactly these numbers.
_DEFAULT_RESIDUES = (("-0x1.158b4f4563f89p+0", "0x0.0p+0"), ("0x1.553af38613842p-4", "0x0.0p+0"),
                     ("0x1.bd00681601984p-12", "0x1.4e16c6dc4fa75p-6"), ("0x1.bd00681601984p-12", "-0x1.4e16c6dc4fa75p-6"))
_DEFAULT_POLES = (("-0x1.1eb851eb851eep-3", "0x0.0p+0"), ("-0x1.c000000000000p+1", "0x0.0p+0"),
                  ("-0x1.bff487fcb9233p+1", "-0x1.c0172b32c5d58p+1"), ("-0x1.bff487fcb9233p+1", "0x1.c0172b32c5d58p+1"))


def _complex_array(parts: tuple[tuple[str, str], ...]) -> np.ndarray:
    return np.array([complex(float.fromhex(re), float.fromhex(im)) for re, im in parts])


@dataclass(frozen=True)
class CommandFilter:
    """G_c(s) of sec. 3.3 / 4.6 / 5.3 with unit DC gain.

    G_c(s) = lambda_1 w_nc^2 / ((s + l_c1)(s + l_c2)(s^2 + 2 zeta w_nc s + w_nc^2)),
    lambda_1 = l_c1 l_c2 (the thesis leaves lambda_1 unprinted; this value gives G_c(0) = 1).
    """

    omega_nc: float = 4.95  # rad/s
    zeta: float = 0.707
    lambda_c1: float = 0.14  # 1/s
    lambda_c2: float = 3.5  # 1/s

    def step_response_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """Residues r_i and poles p_i with step response 1 + sum r_i exp(p_i t) (the thesis's filter: stored, see above)."""
        if self == CommandFilter():
            return _complex_array(_DEFAULT_RESIDUES), _complex_array(_DEFAULT_POLES)
        return self.residue_terms()

    def residue_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """step_response_terms computed: scipy.signal.residue of G_c(s) / s, without its pole at s = 0."""
        import scipy.signal  # here, not at import: it costs most of a second

        num = [self.lambda_c1 * self.lambda_c2 * self.omega_nc**2]
        den = np.polymul(
            np.polymul([1.0, self.lambda_c1], [1.0, self.lambda_c2]),
            [1.0, 2.0 * self.zeta * self.omega_nc, self.omega_nc**2],
        )
        # step response = G_c(s) / s: residue at s = 0 is the DC gain (1)
        residues, poles, _ = scipy.signal.residue(num, np.polymul(den, [1.0, 0.0]))
        keep = np.abs(poles) > 1e-12
        return residues[keep], poles[keep]


def filtered_step(t, residues: np.ndarray, poles: np.ndarray):
    """Unit step through G_c at time(s) t, from the partial-fraction terms."""
    t = np.asarray(t, dtype=float)
    return 1.0 + np.real(np.sum(residues * np.exp(np.multiply.outer(t, poles)), axis=-1))


def exponential_step(t, rate: float = 0.09):
    """Sec. 6.4 case I: 1 - exp(-0.09 t) (the thesis prints exp(+0.09 v T) and a pi/180; docs/model.md)."""
    return 1.0 - np.exp(-rate * np.asarray(t, dtype=float))


def sinusoidal(t, rate: float = 0.09, omega: float = 0.5):
    """Sec. 6.4 case II: (1 - exp(-0.09 t)) sin(0.5 t)."""
    t = np.asarray(t, dtype=float)
    return (1.0 - np.exp(-rate * t)) * np.sin(omega * t)


class Reference:
    """r(t) = target * shape(t) for one of REFERENCE_KINDS."""

    def __init__(self, kind: str = "filter", command_filter: CommandFilter = CommandFilter()):
        if kind not in REFERENCE_KINDS:
            raise ValueError(f"reference={kind!r} is not valid; choose one of {REFERENCE_KINDS}")
        self.kind = kind
        self._terms = command_filter.step_response_terms()

    def __call__(self, t, target):
        if self.kind == "filter":
            shape = filtered_step(t, *self._terms)
        elif self.kind == "exponential":
            shape = exponential_step(t)
        else:
            shape = sinusoidal(t)
        return target * shape
