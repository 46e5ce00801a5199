"""Ch. 6: modular indirect adaptive sampled-data depth controller (eq. 6.3-6.34, App. II.B).

Structure, once per fin period T = T_0 (eq. 6.3, beta held in between):

1. identifier (eq. 6.9-6.20): normalised-gradient estimate of the sampled plant's ARX
   parameters theta_p = [b_0..b_3, lambda_0 - a_0 .. lambda_3 - a_3, d*] from depth and beta;
2. certainty-equivalence pole placement (eq. 6.34): C(z) Q_m(z) P_hat(z) + D(z) N_hat(z) = F*(z)
   solved as the Sylvester system of App. II.B (eq. 7.1 / 7.2);
3. control law (eq. 6.31-6.33): beta_k = l^T w_beta + d_a^T w_e + d_4 (z_r - z_d).

Only depth (obs[0]) and its reference (obs[1]) are used. The design starts from the nominal
sampled model (`bauv_gym.linearize.sampled_model` of `nominal_plant`), never the episode's truth.
See docs/controllers.md, "Chapter 6", for the thesis settings changed here and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from bauv_gym.linearize import SampledModel, sampled_model

from . import register_controller
from .base import Controller

ORDER = 4  # n: sampled dive plant (w, q, z, theta), eq. 6.5
Q_M = np.array([1.0, -1.0])  # Q_m(z) = z - 1, eq. 6.21 (descending powers)

# The thesis's closed-loop polynomial, sec. 6.4: F*(z) = z^4 (z^2 - 0.1^2)(z - 0.3)(z + 0.2).
THESIS_F_STAR_ROOTS = (0.0, 0.0, 0.0, 0.0, 0.1, -0.1, 0.3, -0.2)
# Ours (docs/controllers.md, "Chapter 6"): keep the nominal plant's stable sampled poles
# (0.7458, 0.9610 in sec. 6.4; the "pole matching" the thesis mentions), three roots at 0.5 and
# the rest (three here) at 0.96 (s = -0.33 rad/s, below the non-minimum-phase zero z = 1.13,
# s = +0.97 rad/s).
SLOW_F_STAR_ROOT = 0.96
FAST_F_STAR_ROOTS = (0.5, 0.5, 0.5)

MAX_SYLVESTER_CONDITION = 1e10  # above this the certainty-equivalence solve is not trusted


# ----- the sampled plant as polynomials (eq. 6.5-6.8) -------------------------------------
class ArxModel(NamedTuple):
    """z^4 y = N(z) u - (P(z) - z^4) y + d*, eq. 6.8; coefficients in ascending powers."""

    a: np.ndarray  # (a_0, a_1, a_2, a_3): P(z) = z^4 + a_3 z^3 + ... + a_0
    b: np.ndarray  # (b_0, b_1, b_2, b_3): N(z) = b_3 z^3 + ... + b_0
    d_star: float  # constant of eq. 6.8 (the held fin ripple D_d seen at the output)


def _output_numerator(A: np.ndarray, input_vector: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Ascending coefficients of C adj(zI - A) v (degree n - 1), via the Leverrier-Faddeev recursion."""
    n = A.shape[0]
    char = np.poly(A)  # descending: 1, a_{n-1}, ..., a_0
    # adj(zI - A) = sum_k z^(n-1-k) M_k, M_0 = I, M_k = A M_{k-1} + a_{n-k} I
    M = np.eye(n)
    desc = [C @ M @ input_vector]
    for k in range(1, n):
        M = A @ M + char[k] * np.eye(n)
        desc.append(C @ M @ input_vector)
    return np.array(desc[::-1])


def arx_from_sampled(model: SampledModel) -> ArxModel:
    """Transfer function (eq. 6.6) and disturbance constant d* (eq. 6.8) of the sampled model eq. 6.4.

    P(z) y = N(z) u + N_d(z) 1 with N_d = C adj(zI - A_d) D_d; on the unit step N_d(z) 1 = N_d(1) = d*.
    """
    char = np.poly(model.A_d)
    a = np.real(char[1:][::-1]).copy()
    b = _output_numerator(model.A_d, model.B_d, model.C)
    d_star = float(np.sum(_output_numerator(model.A_d, model.D_d, model.C)))
    return ArxModel(a=a, b=b, d_star=d_star)


def theta_from_arx(arx: ArxModel, lam: np.ndarray) -> np.ndarray:
    """theta_p* = [b_0..b_3, lambda_0 - a_0 .. lambda_3 - a_3, d*], eq. 6.12 (lam ascending)."""
    return np.concatenate([arx.b, np.asarray(lam) - arx.a, [arx.d_star]])


def arx_from_theta(theta: np.ndarray, lam: np.ndarray) -> ArxModel:
    return ArxModel(a=np.asarray(lam) - theta[4:8], b=theta[:4].copy(), d_star=float(theta[8]))


# ----- pole placement (eq. 6.23-6.27, App. II.B.1) ----------------------------------------
def appendix_sylvester(a: np.ndarray, b: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """S and the right-hand side of eq. 7.2: [c0 d0 c1 d1 c2 d2 d3 d4] S = rhs.

    a, b ascending (a_0..a_3, b_0..b_3); f = (f_0, ..., f_7) of the monic F* (eq. 6.25).
    Rows of S as printed: the c_i rows hold Q_m P = (z - 1) P shifted by i, the d_i rows N
    shifted by i; rhs is f minus the known z^3 (z - 1) P term. Checked against
    `diophantine_by_convolution` in tests/test_adaptive_dive.py (it agrees: no typo found).
    """
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    qp = [-a0, a0 - a1, a1 - a2, a2 - a3, a3 - 1.0, 1.0]  # (z - 1) P(z), ascending
    S = np.zeros((8, 8))
    S[0, 0:6] = qp  # c0
    S[1, 0:4] = b  # d0
    S[2, 1:7] = qp  # c1
    S[3, 1:5] = b  # d1
    S[4, 2:8] = qp  # c2
    S[5, 2:6] = b  # d2
    S[6, 3:7] = b  # d3
    S[7, 4:8] = b  # d4
    f0, f1, f2, f3, f4, f5, f6, f7 = f
    rhs = np.array([f0, f1, f2, f3 + a0, f4 - a0 + a1, f5 - a1 + a2, f6 - a2 + a3, f7 + 1.0 - a3])
    return S, rhs


class Stabilizer(NamedTuple):
    """C(z) = z^3 + c_2 z^2 + c_1 z + c_0, D(z) = d_4 z^4 + ... + d_0 (eq. 6.23), ascending."""

    c: np.ndarray  # (c_0, c_1, c_2)
    d: np.ndarray  # (d_0, ..., d_4)
    condition: float  # 2-norm condition number of S


def solve_pole_placement(arx: ArxModel, f_star: np.ndarray) -> Stabilizer:
    """Solve eq. 6.27 / 6.34 through App. II.B eq. 7.2 (x S = rhs  <=>  S^T x^T = rhs^T)."""
    f = np.asarray(f_star, dtype=float)
    S, rhs = appendix_sylvester(arx.a, arx.b, f[::-1][:8])
    condition = float(np.linalg.cond(S))
    if not math.isfinite(condition) or condition > MAX_SYLVESTER_CONDITION:
        raise np.linalg.LinAlgError(f"Sylvester matrix condition {condition:.3g} > {MAX_SYLVESTER_CONDITION:.0e}")
    x = np.linalg.solve(S.T, rhs)
    c = x[[0, 2, 4]]
    d = x[[1, 3, 5, 6, 7]]
    if not np.all(np.isfinite(x)):
        raise np.linalg.LinAlgError("non-finite stabilizer")
    return Stabilizer(c=c, d=d, condition=condition)


def closed_loop_polynomial(arx_plant: ArxModel, stab: Stabilizer) -> np.ndarray:
    """Psi(z) = C Q_m P + D N (eq. 6.26), descending coefficients (direct polynomial products)."""
    P = np.concatenate([[1.0], arx_plant.a[::-1]])
    N = arx_plant.b[::-1]
    C = np.concatenate([[1.0], stab.c[::-1]])
    D = stab.d[::-1]
    return np.polyadd(np.polymul(np.polymul(C, Q_M), P), np.polymul(D, N))


def diophantine_by_convolution(arx: ArxModel, f_star: np.ndarray) -> Stabilizer:
    """Independent check of eq. 7.2: build C Q_m P + D N = F* coefficient-wise from np.convolve columns."""
    P = np.concatenate([arx.a, [1.0]])  # ascending
    qp = np.convolve(P, Q_M[::-1])  # ascending (z - 1) P
    M = np.zeros((8, 8))  # columns: c0, c1, c2, d0, ..., d4; rows: z^0..z^7
    for i in range(3):
        col = np.convolve(np.eye(4)[i], qp)  # z^i (z - 1) P
        M[:, i] = col[:8]
    for i in range(5):
        col = np.convolve(np.eye(5)[i], arx.b)
        M[:, 3 + i] = col[:8]
    known = np.convolve(np.eye(4)[3], qp)[:8]  # z^3 (z - 1) P
    rhs = np.asarray(f_star, dtype=float)[::-1][:8] - known
    x = np.linalg.solve(M, rhs)
    return Stabilizer(c=x[:3], d=x[3:], condition=float(np.linalg.cond(M)))


def default_f_star_roots(nominal: ArxModel, slow_root: float = SLOW_F_STAR_ROOT,
                         fast_root: float = FAST_F_STAR_ROOTS[0]) -> tuple[float | complex, ...]:
    """Our F*: the nominal plant's stable sampled poles (|z| < 0.99) kept, len(FAST_F_STAR_ROOTS) roots
    at `fast_root`, the rest at `slow_root` (the defaults: SLOW_F_STAR_ROOT, FAST_F_STAR_ROOTS)."""
    poles = np.roots(np.concatenate([[1.0], nominal.a[::-1]]))
    kept = [float(p.real) if abs(p.imag) < 1e-9 else complex(p) for p in poles if abs(p) < 0.99]
    kept.sort(key=lambda p: (abs(p), np.imag(p)))
    n_slow = 2 * ORDER - len(kept) - len(FAST_F_STAR_ROOTS)  # >= 1: at most 4 plant poles are kept
    return tuple(kept) + (slow_root,) * n_slow + (fast_root,) * len(FAST_F_STAR_ROOTS)


# ----- identifier (eq. 6.14-6.20) ---------------------------------------------------------
def companion(coeffs_ascending: np.ndarray) -> np.ndarray:
    """A_lambda / A_mu of eq. 6.20 / 6.33 for a monic degree-4 polynomial (ascending lower coefficients)."""
    A = np.zeros((ORDER, ORDER))
    A[:-1, 1:] = np.eye(ORDER - 1)
    A[-1] = -np.asarray(coeffs_ascending, dtype=float)
    return A


class IdentifierStep(NamedTuple):
    regressor: np.ndarray
    estimation_error: float  # eps = theta^T phi - y, eq. 6.14
    normalised_error: float  # eps / m, m = sqrt(k0 + phi^T phi)


class NormalisedGradientIdentifier:
    """theta[k+1] = theta[k] - Gamma phi eps / (k0 + phi^T phi), eq. 6.17; phi from eq. 6.20."""

    def __init__(self, theta0: np.ndarray, gamma: np.ndarray, k0: float, lam: np.ndarray):
        self.theta0 = np.asarray(theta0, dtype=float).copy()
        self.gamma = np.asarray(gamma, dtype=float)
        self.k0 = float(k0)
        self.lam = np.asarray(lam, dtype=float)
        self.A_lambda = companion(self.lam)
        self.reset()

    def reset(self) -> None:
        self.theta = self.theta0.copy()
        self.w_u = np.zeros(ORDER)  # w_1 of eq. 6.20: [1, z, z^2, z^3] Lambda^-1 beta
        self.w_y = np.zeros(ORDER)  # w_2: the same for depth
        self.w_one = np.zeros(ORDER)  # the unit step through Lambda^-1 (phi_9, exact rather than lambda_f)

    def regressor(self) -> np.ndarray:
        return np.concatenate([self.w_u, self.w_y, [self.w_one[0]]])

    def update(self, depth: float) -> IdentifierStep:
        """Eq. 6.14 / 6.17 at a sampling instant, before the filters take this instant's input."""
        phi = self.regressor()
        eps = float(self.theta @ phi - depth)
        m2 = self.k0 + float(phi @ phi)
        self.theta = self.theta - (self.gamma @ phi) * eps / m2
        return IdentifierStep(regressor=phi, estimation_error=eps, normalised_error=eps / math.sqrt(m2))

    def advance(self, bias_angle: float, depth: float) -> None:
        """Eq. 6.20: w[k+1] = A_lambda w[k] + b_lambda input[k]."""
        self.w_u = self.A_lambda @ self.w_u
        self.w_u[-1] += bias_angle
        self.w_y = self.A_lambda @ self.w_y
        self.w_y[-1] += depth
        self.w_one = self.A_lambda @ self.w_one
        self.w_one[-1] += 1.0


# ----- the controller ---------------------------------------------------------------------
INITIAL_ESTIMATE_SCOPES = ("theta", "fin")


@dataclass(frozen=True)
class AdaptiveDiveDesign:
    """Design arguments of `make_controller("adaptive-dive", env, **design)`, validated."""

    gamma_scale: float = 0.01  # Gamma = gamma_scale I, sec. 6.4; (0, 2) for eq. 6.19
    k0: float = 1.0  # normalisation constant of eq. 6.17, sec. 6.4; > 0
    initial_estimate_factor: float = 1.2  # theta_p(0) = factor theta_p* (sec. 6.4: 1.2); > 0
    initial_estimate_scope: str = "fin"  # "theta": all of theta_p* (thesis); "fin": only b, d*
    f_star_roots: tuple[float, ...] | None = None  # 8 roots, |z| < 1; None: default_f_star_roots
    slow_root: float = SLOW_F_STAR_ROOT  # default_f_star_roots' slow roots, (-1, 1); only without f_star_roots
    fast_root: float = FAST_F_STAR_ROOTS[0]  # its three fast roots, (-1, 1); only without f_star_roots
    input_unit: float = 1.0  # rad per regressor unit of beta (the thesis: 1, beta in rad); > 0
    adapt: bool = True  # False: fixed certainty-equivalence design on theta_p(0)

    def __post_init__(self) -> None:
        def number(name: str, low: float, high: float, low_open: bool = True, high_open: bool = True) -> None:
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            ok = ok and (value > low if low_open else value >= low) and (value < high if high_open else value <= high)
            if not ok:
                lo, hi = ("(" if low_open else "["), (")" if high_open else "]")
                raise ValueError(f"{name}={value!r} is not valid; it must lie in {lo}{low}, {high}{hi}")

        number("gamma_scale", 0.0, 2.0)
        number("k0", 0.0, math.inf)
        number("initial_estimate_factor", 0.0, math.inf)
        number("input_unit", 0.0, math.inf)
        number("slow_root", -1.0, 1.0)
        number("fast_root", -1.0, 1.0)
        if self.initial_estimate_scope not in INITIAL_ESTIMATE_SCOPES:
            raise ValueError(
                f"initial_estimate_scope={self.initial_estimate_scope!r} is not valid; choose one of {INITIAL_ESTIMATE_SCOPES}"
            )
        if self.f_star_roots is not None and (self.slow_root, self.fast_root) != (SLOW_F_STAR_ROOT, FAST_F_STAR_ROOTS[0]):
            raise ValueError(f"slow_root={self.slow_root!r} / fast_root={self.fast_root!r} are not valid with f_star_roots; "
                             "they place default_f_star_roots' roots, so give one or the other")
        if self.f_star_roots is not None:
            roots = np.asarray(self.f_star_roots)
            if roots.shape != (2 * ORDER,) or not np.all(np.isfinite(roots)) or np.any(np.abs(roots) >= 1.0):
                raise ValueError(
                    f"f_star_roots={self.f_star_roots!r} is not valid; it must be {2 * ORDER} roots of F*(z) "
                    "inside the unit circle (|z| < 1; complex roots in conjugate pairs)"
                )
            poly = np.poly(roots)
            if np.max(np.abs(np.imag(poly))) > 1e-9:
                raise ValueError(f"f_star_roots={self.f_star_roots!r} is not valid; complex roots must come in conjugate pairs")
        if not isinstance(self.adapt, bool):
            raise ValueError(f"adapt={self.adapt!r} is not valid; it must be True or False")


class ControllerTrace(NamedTuple):
    """One fin period's record, kept in `AdaptiveDiveController.trace` for tests and analysis."""

    time: float
    depth: float
    reference: float
    bias_angle: float
    normalised_error: float  # eps / m of eq. 6.16
    theta: np.ndarray
    kept_previous: bool  # True when the Sylvester guard kept the last stabilizer


@register_controller
class AdaptiveDiveController(Controller):
    """Ch. 6 modular indirect adaptive sampled-data depth controller (see module docstring)."""

    name = "adaptive-dive"
    planes = ("dive",)
    observation_mode = "output"
    observes = "depth only (obs[0]) and its reference (obs[1])"

    def _design(self, **design) -> None:
        known = {f for f in AdaptiveDiveDesign.__dataclass_fields__}
        unknown = set(design) - known
        if unknown:
            raise ValueError(f"unknown design argument(s) {sorted(unknown)} for 'adaptive-dive'; valid: {sorted(known)}")
        if design.get("f_star_roots") is not None:
            try:
                design["f_star_roots"] = tuple(complex(r) if np.iscomplexobj(r) else float(r) for r in design["f_star_roots"])
            except (TypeError, ValueError) as exc:
                raise ValueError(
                    f"f_star_roots={design['f_star_roots']!r} is not valid; it must be {2 * ORDER} numbers, the roots of F*(z)"
                ) from exc
        self.settings = AdaptiveDiveDesign(**design)
        fin_period = 1.0 / self.nominal_plant.fin_frequency
        ratio = fin_period / self.control_period
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ValueError(
                f"control_period={self.control_period!r} s does not divide the fin period {fin_period!r} s; "
                "the ch. 6 controller holds beta over whole fin periods (eq. 6.3), so use fin_period / n, n = 1, 2, ..."
            )
        self.hold_steps = int(round(ratio))  # env steps per fin period (16 by default)
        self.sample_period = fin_period  # T = T_0, sec. 6.4
        self.nominal_model = sampled_model(self.nominal_plant)  # eq. 6.4, nominal parameters only
        self.nominal_arx = arx_from_sampled(self.nominal_model)
        self.lam = np.zeros(ORDER)  # Lambda(z) = z^4, sec. 6.4
        self.mu = np.zeros(ORDER)  # Psi_mu(z) = z^4, sec. 6.4
        s = self.settings
        # theta_p* in regressor units: beta enters the identifier as beta / input_unit
        self.theta_star = theta_from_arx(self.nominal_arx, self.lam)
        self.theta_star[:ORDER] *= s.input_unit
        theta0 = self.theta_star.copy()
        if s.initial_estimate_scope == "theta":
            theta0 *= s.initial_estimate_factor
        else:
            theta0[[0, 1, 2, 3, 8]] *= s.initial_estimate_factor
        self.theta0 = theta0
        roots = s.f_star_roots if s.f_star_roots is not None else default_f_star_roots(self.nominal_arx, s.slow_root, s.fast_root)
        self.f_star_roots = tuple(roots)
        self.f_star = np.real(np.poly(roots))
        self.A_mu = companion(self.mu)
        # The design at theta_p(0) must exist: refuse rather than run without a stabilizer.
        try:
            self.initial_stabilizer = solve_pole_placement(self._arx(theta0), self.f_star)
        except np.linalg.LinAlgError as exc:
            raise ValueError(f"no pole-placement solution at the initial estimate theta_p(0): {exc}") from exc

    def _reset(self) -> None:
        s = self.settings
        self.identifier = NormalisedGradientIdentifier(self.theta0, s.gamma_scale * np.eye(2 * ORDER + 1), s.k0, self.lam)
        self.stabilizer = self.initial_stabilizer
        self.w_beta = np.zeros(ORDER)  # eq. 6.32
        self.w_error = np.zeros(ORDER)
        self.step_count = 0
        self.bias_angle = 0.0
        self.guard_hits = 0
        self.trace: list[ControllerTrace] = []

    def _arx(self, theta: np.ndarray) -> ArxModel:
        """The plant estimate in rad (undo the regressor's input unit)."""
        arx = arx_from_theta(theta, self.lam)
        return arx._replace(b=arx.b / self.settings.input_unit)

    def _control_gains(self) -> tuple[np.ndarray, np.ndarray, float]:
        """l, d_a, d_4 of eq. 6.30 (App. II.B.2)."""
        c0, c1, c2 = self.stabilizer.c
        d = self.stabilizer.d
        mu0, mu1, mu2, mu3 = self.mu
        l = np.array([mu0 + c0, mu1 - c0 + c1, mu2 - c1 + c2, mu3 - c2 + 1.0])
        d_a = d[:4] - d[4] * self.mu
        return l, d_a, float(d[4])

    def _act(self, obs: np.ndarray) -> float:
        if self.step_count % self.hold_steps == 0:
            self.update(float(obs[self.layout.output]), float(obs[self.layout.reference]))
        self.step_count += 1
        return self.bias_angle

    def update(self, depth: float, reference: float) -> float:
        """One sampling instant k (what `act` does once per fin period): identify, redesign, beta_k.

        Eq. 6.17, 6.34, 6.31 in that order; returns beta_k (rad), held until the next instant.
        """
        kept = False
        # eq. 6.8 holds from the 4th sample on (eq. 6.7, last line): earlier samples carry the
        # start-up partial sums of D_0, which are not a parameter error, so they do not adapt.
        if self.settings.adapt and len(self.trace) >= ORDER:
            step = self.identifier.update(depth)
            try:
                self.stabilizer = solve_pole_placement(self._arx(self.identifier.theta), self.f_star)
            except np.linalg.LinAlgError:
                kept = True  # near-singular estimate (N, Q_m P nearly not coprime): keep the last design
                self.guard_hits += 1
            normalised_error = step.normalised_error
        else:
            normalised_error = float("nan")
        error = reference - depth
        l, d_a, d4 = self._control_gains()
        beta = float(l @ self.w_beta + d_a @ self.w_error + d4 * error)  # eq. 6.31
        beta = float(np.clip(beta, -self.max_bias_angle, self.max_bias_angle))  # what the env applies
        # eq. 6.32 and 6.20: advance the filters with this instant's signals
        self.w_beta = self.A_mu @ self.w_beta
        self.w_beta[-1] += beta
        self.w_error = self.A_mu @ self.w_error
        self.w_error[-1] += error
        self.identifier.advance(beta / self.settings.input_unit, depth)
        self.bias_angle = beta
        self.trace.append(
            ControllerTrace(
                time=len(self.trace) * self.sample_period,
                depth=depth,
                reference=reference,
                bias_angle=beta,
                normalised_error=normalised_error,
                theta=self.identifier.theta.copy(),
                kept_previous=kept,
            )
        )
        return beta


# ----- measured results (docs/controllers.md, "Chapter 6") ---------------------------------
class EpisodeResult(NamedTuple):
    reference: str
    fin_scale: float
    label: str
    terminated_at: float | None  # s, None if the 60 s episode ran to the time limit
    settle_time: float | None  # s, from then on |z - z*| <= 5 % of z*; None if never
    max_bias_angle_deg: float
    max_pitch_deg: float
    max_tracking_error: float  # m, max |z - z_r|
    steady_error: float  # m, mean |z - z_r| over the last 10 s (NaN if terminated)
    guard_hits: int  # sampling instants where the Sylvester guard kept the last design
    parameter_drift: float  # max_i |theta_i(end) - theta_i(0)| / |theta_i(0)| over b_0..b_3


def run_episode(reference: str = "exponential", fin_scale: float = 1.0, target: float = 2.0, label: str = "ours",
                duration: float = 60.0, **design) -> EpisodeResult:
    """One sec. 6.4 episode on BAUVDive-v0 (fin_set "sec6.4", 8 Hz) with the controller's trace summarised."""
    import gymnasium as gym

    import bauv_gym  # noqa: F401  (registers the envs)
    from bauv_gym import evaluation

    from . import make_controller

    env = gym.make("BAUVDive-v0", fin_set="sec6.4", reference=reference, episode_duration=duration)
    ctrl = make_controller("adaptive-dive", env, **design)
    traj = evaluation.run_episode(env, ctrl, seed=None, options={"target": target, "fin_scale": fin_scale})
    times, depth, beta, pitch = traj.t[1:], traj.output[1:], traj.beta[1:], traj.state[1:, 3]  # the steps taken
    error = traj.error[1:]
    terminated = traj.terminated
    outside = np.nonzero(np.abs(depth - target) > 0.05 * abs(target))[0]
    settle = None
    if not terminated:
        settle = 0.0 if outside.size == 0 else (float(times[outside[-1] + 1]) if outside[-1] + 1 < times.size else None)
    tail = times >= times[-1] - 10.0
    drift = np.abs(ctrl.identifier.theta[:ORDER] - ctrl.theta0[:ORDER]) / np.abs(ctrl.theta0[:ORDER])
    return EpisodeResult(
        reference=reference,
        fin_scale=fin_scale,
        label=label,
        terminated_at=float(times[-1]) if terminated else None,
        settle_time=settle,
        max_bias_angle_deg=float(np.degrees(np.max(np.abs(beta)))),
        max_pitch_deg=float(np.degrees(np.max(np.abs(pitch)))),
        max_tracking_error=float(np.max(np.abs(error))),
        steady_error=float("nan") if terminated else float(np.mean(np.abs(error[tail]))),
        guard_hits=ctrl.guard_hits,
        parameter_drift=float(np.max(drift)),
    )


THESIS_SETTING = {"f_star_roots": THESIS_F_STAR_ROOTS, "initial_estimate_scope": "theta"}

REPORT_CASES: tuple[tuple[str, str, float, dict], ...] = (
    # (label, reference, target m, design)
    ("ours", "exponential", 2.0, {}),
    ("thesis F*, thesis theta_p(0) = 1.2 theta_p*", "exponential", 2.0, THESIS_SETTING),
    ("thesis F*, our theta_p(0)", "exponential", 2.0, {"f_star_roots": THESIS_F_STAR_ROOTS}),
    ("thesis F*, theta_p(0) = theta_p*", "exponential", 2.0, {"f_star_roots": THESIS_F_STAR_ROOTS, "initial_estimate_factor": 1.0}),
    ("our F*, thesis theta_p(0) = 1.2 theta_p*", "exponential", 2.0, {"initial_estimate_scope": "theta"}),
    ("ours, beta regressor in mrad (identifier acts)", "exponential", 2.0, {"input_unit": 1e-3}),
    ("ours, mrad and Gamma = 0.1 I", "exponential", 2.0, {"input_unit": 1e-3, "gamma_scale": 0.1}),
    ("ours", "sinusoidal", 2.0, {}),
    ("ours, case II at 0.25 m amplitude", "sinusoidal", 0.25, {}),
)


def report(cases: tuple[tuple[str, str, float, dict], ...] = REPORT_CASES) -> str:
    """Markdown table of sec. 6.4 cases I (exponential) and II (sinusoidal) at fin scales 0.75 / 1 / 1.25."""
    rows = [
        "| design | reference | z* m | fin scale | settles (5 %) at s | ends early at s | max beta deg | max pitch deg "
        "| max abs error m | steady error m | guard hits | b drift |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    fmt = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
    for label, reference, target, design in cases:
        for scale in (0.75, 1.0, 1.25):
            r = run_episode(reference, scale, target=target, label=label, **design)
            settle = r.settle_time if reference == "exponential" else None
            rows.append(
                f"| {label} | {reference} | {target} | {scale} | {fmt(settle, '.1f')} | {fmt(r.terminated_at, '.2f')} "
                f"| {r.max_bias_angle_deg:.2f} | {r.max_pitch_deg:.1f} | {r.max_tracking_error:.3f} "
                f"| {r.steady_error:.4f} | {r.guard_hits} | {r.parameter_drift:.1e} |"
            )
    return "\n".join(rows)


if __name__ == "__main__":  # python -m baselines.adaptive_dive
    print(report())
