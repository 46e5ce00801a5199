"""Ch. 4 / 5: k-th order robust servoregulator (internal model of the k-fold exosystem + LQR).

Internal model (eq. 4.18-4.20):  x_s_dot = G1 x_s + G2 e,
    G1 = diag(0, [0 -w; w 0], ..., [0 -k w; k w 0]),   G2 = (b, 0, b, 0, b, ...)^T.
Stabiliser (eq. 4.22-4.27): LQR on the augmented linearised plant [[A, 0], [G2 H1, G1]], [B; 0],
    u = beta = -K1 x - K2 x_s (eq. 4.24).

Digital implementation at the env's control period T (docs/controllers.md): the internal model is
discretised exactly with the tracking error held over each period, the plant by zero-order hold,
and K comes from discrete LQR (`control.dlqr`) on that augmented ZOH model with the same Q and r.
With the thesis weights the continuous LQR puts a closed-loop pole near -4000 rad/s (|s| T = 32 at
128 Hz), so emulating the continuous gain is not an option (emulated loop: max |z| = 31).

Anti-windup (`anti_windup=True`, off by default: the thesis has none): back-calculation on the
internal-model states. The controller runs its own model of the actuator limits the env declares
(saturation at +-beta_max; the rate limit R when `actuator_rate_limit` is finite),
    beta_hat[k] = sat(clip(beta[k], beta_hat[k-1] - R T, beta_hat[k-1] + R T)),
and feeds the excess back into the internal model:
    x_s[k+1] = Phi_s x_s[k] + Gamma_s e[k] + L (beta_hat[k] - beta[k]),   L = -g K2^T / (K2 K2^T),
so the internal model's share -K2 x_s of the next command moves by g (beta_hat - beta), back toward
what the fin can do (g = `anti_windup_gain` in (0, 1], 1: all the way, the "tracking" limit).
Where the limits never bind, beta_hat = beta and the law is eq. 4.18 exactly.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import control
import numpy as np
import scipy.linalg

from bauv_gym.linearize import linear_model, sampled_model

from . import register_controller
from ._design import check_design_keys, non_negative_int, positive_float
from .base import Controller

# Thesis weights (sec. 4.6: Q = I, r = 1e-4, G2 entries 0.5; sec. 5.3: Q = I, r = 1e-3, same G2).
THESIS_DESIGN = {
    "dive": {"r": 1e-4, "q_plant": 1.0, "q_internal": 1.0, "b": 0.5},
    "yaw": {"r": 1e-3, "q_plant": 1.0, "q_internal": 1.0, "b": 0.5},
}
# Defaults of this package: the thesis weights except a heavier weight on the internal-model
# states, so that the harmonic modes settle within a 60 s run (docs/controllers.md, trap 2).
# Dive: q_internal = 5e3 already makes the loop unstable at fin scale 1.25 through the
# beta x harmonic terms (Floquet radius 1.67 at 8 Hz), so 2e3 keeps a 2.5x margin.
# For k = 0 the thesis weights work as printed (integral mode settles in ~2 s) and are kept.
DEFAULT_DESIGN = {
    "dive": {"r": 1e-4, "q_plant": 1.0, "q_internal": 2e3, "b": 0.5},
    "yaw": {"r": 1e-3, "q_plant": 1.0, "q_internal": 1e5, "b": 0.5},
}
# Above this, the Riccati solution loses its accuracy: at q_internal = 1e14 control.dlqr returns a
# "closed loop" with |z| = 1.006, at 1e300 no solution; the thesis and our designs use <= 1e5.
MAX_WEIGHT = 1e12
DESIGN_ARGUMENTS = {
    "k": "order of the k-fold exosystem, integer >= 0 below the control Nyquist rate",
    "r": f"LQR weight on beta^2, in (0, {MAX_WEIGHT:g})",
    "q_plant": f"LQR weight on each plant state, in (0, {MAX_WEIGHT:g})",
    "q_internal": f"LQR weight on each internal-model state, in (0, {MAX_WEIGHT:g})",
    "b": f"nonzero entries b_i of G2, in (0, {MAX_WEIGHT:g})",
    "anti_windup": "True: back-calculation of the actuator limits' excess into the internal model (module docstring); "
                   "False (default, thesis): none",
    "anti_windup_gain": "g of the back-calculation, in (0, 1]; default 1",
}


class ServoDesign(NamedTuple):
    """Continuous and digital design of the k-th order servoregulator."""

    G1: np.ndarray  # (c, c), eq. 4.19
    G2: np.ndarray  # (c,), eq. 4.20
    A_aug: np.ndarray  # continuous augmented design model, eq. 4.22
    B_aug: np.ndarray
    Phi_aug: np.ndarray  # its digital counterpart (ZOH plant + held-error internal model)
    Gamma_aug: np.ndarray
    Phi_s: np.ndarray  # internal model over one control period: x_s+ = Phi_s x_s + Gamma_s e
    Gamma_s: np.ndarray
    K: np.ndarray  # (n + c,), beta = -K [x; x_s]
    Q: np.ndarray
    r: float
    closed_loop_poles: np.ndarray  # eigenvalues (z-plane) of Phi_aug - Gamma_aug K


def internal_model(k: int, omega: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 4.19 / 4.20: G1 = diag(0, n w J, n = 1..k), G2 = (b, 0, b, ..., 0, b)."""
    size = 2 * k + 1
    G1 = np.zeros((size, size))
    G2 = np.zeros(size)
    G2[0] = b
    for n in range(1, k + 1):
        G1[2 * n - 1, 2 * n] = -n * omega
        G1[2 * n, 2 * n - 1] = n * omega
        G2[2 * n] = b
    return G1, G2


def discrete_lqr(Phi: np.ndarray, Gamma: np.ndarray, Q: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Gain K (beta = -K x) minimising sum x'Qx + r beta^2 on x+ = Phi x + Gamma beta, and the closed-loop poles."""
    K, _, poles = control.dlqr(Phi, np.reshape(Gamma, (-1, 1)), Q, r)
    return np.asarray(K).ravel(), np.asarray(poles)


def design_servo(plant, control_period: float, k: int, r: float, q_plant: float, q_internal: float, b: float) -> ServoDesign:
    """Augmented model (eq. 4.22), its ZOH discretisation at `control_period`, and the discrete LQR gain."""
    lin = linear_model(plant)
    n = lin.A.shape[0]
    G1, G2 = internal_model(k, plant.fin_omega, b)
    c = G1.shape[0]
    A_aug = np.block([[lin.A, np.zeros((n, c))], [np.outer(G2, lin.C), G1]])  # eq. 4.22
    B_aug = np.concatenate([lin.B, np.zeros(c)])
    plant_zoh = control.c2d(control.ss(lin.A, lin.B.reshape(-1, 1), np.eye(n), np.zeros((n, 1))), control_period, "zoh")
    # Internal model with e held over the period: one matrix exponential of [[G1, G2], [0, 0]].
    block = np.zeros((c + 1, c + 1))
    block[:c, :c] = G1
    block[:c, c] = G2
    transition = scipy.linalg.expm(block * control_period)
    Phi_s, Gamma_s = transition[:c, :c], transition[:c, c]
    Phi_aug = np.block([[plant_zoh.A, np.zeros((n, c))], [np.outer(Gamma_s, lin.C), Phi_s]])
    Gamma_aug = np.concatenate([plant_zoh.B.ravel(), np.zeros(c)])
    Q = np.diag([q_plant] * n + [q_internal] * c)  # eq. 4.25
    K, poles = discrete_lqr(Phi_aug, Gamma_aug, Q, r)
    return ServoDesign(G1, G2, A_aug, B_aug, Phi_aug, Gamma_aug, Phi_s, Gamma_s, K, Q, r, poles)


def max_order(omega: float, control_period: float) -> int:
    """Largest k whose top harmonic k w stays below the control Nyquist rate (k w T < pi)."""
    return max(int(math.ceil(math.pi / (omega * control_period))) - 1, 0)


@register_controller
class ServoRegulator(Controller):
    """k-th order robust servoregulator of ch. 4 (dive) and ch. 5 (yaw), full-state feedback."""

    name = "servo"
    planes = ("dive", "yaw")
    observation_mode = "state"
    observes = "full plant state (dive: w, q, z, theta; yaw: v, r, psi) and the tracking error"
    vectorised = True

    def __init__(self, env, **design: Any):
        # the rate limit the env declares (read-only, like max_bias_angle), for the anti-windup's actuator model
        self.actuator_rate_limit = float(getattr(env.unwrapped, "actuator_rate_limit", math.inf))
        super().__init__(env, **design)

    def _design(self, **design: Any) -> None:
        check_design_keys(self.name, design, DESIGN_ARGUMENTS)
        defaults = DEFAULT_DESIGN[self.plane]
        k_max = max_order(self.nominal_plant.fin_omega, self.control_period)
        self.k = non_negative_int("k", design.get("k", 2), k_max)
        self.r = positive_float("r", design.get("r", defaults["r"]), MAX_WEIGHT)
        self.q_plant = positive_float("q_plant", design.get("q_plant", defaults["q_plant"]), MAX_WEIGHT)
        default_q_internal = defaults["q_internal"] if self.k > 0 else THESIS_DESIGN[self.plane]["q_internal"]
        self.q_internal = positive_float("q_internal", design.get("q_internal", default_q_internal), MAX_WEIGHT)
        self.b = positive_float("b", design.get("b", defaults["b"]), MAX_WEIGHT)
        anti_windup = design.get("anti_windup", False)
        if not isinstance(anti_windup, (bool, np.bool_)):
            raise ValueError(f"anti_windup={anti_windup!r} is not valid; it must be True or False")
        self.anti_windup = bool(anti_windup)
        self.anti_windup_gain = positive_float("anti_windup_gain", design.get("anti_windup_gain", 1.0))
        if self.anti_windup_gain > 1.0:
            raise ValueError(f"anti_windup_gain={self.anti_windup_gain!r} is not valid; it must lie in (0, 1]")
        if "anti_windup_gain" in design and not self.anti_windup:
            raise ValueError("anti_windup_gain is the gain of the anti-windup; give it with anti_windup=True")
        weights = f"k={self.k}, r={self.r:g}, q_plant={self.q_plant:g}, q_internal={self.q_internal:g}, b={self.b:g}"
        try:
            self.servo = design_servo(self.nominal_plant, self.control_period, self.k, self.r, self.q_plant, self.q_internal, self.b)
        except (np.linalg.LinAlgError, ValueError, ArithmeticError) as err:
            raise ValueError(f"servo design with {weights} has no LQR solution ({err})") from None
        radius = float(np.max(np.abs(self.servo.closed_loop_poles)))
        if not (np.all(np.isfinite(self.servo.K)) and radius < 1.0):
            raise ValueError(f"servo design with {weights} is not a stabilising LQR gain (closed-loop |z| = {radius:.6g}); "
                             "the weights are too far apart for an accurate Riccati solution")
        self.n_plant = len(linear_model(self.nominal_plant).C)  # yaw: (v, r, psi); X, Y do not feed back

    def _reset(self) -> None:
        self.x_s = np.zeros((len(self.servo.G2), *self.batch_shape))  # thesis: x_s(0) = 0
        self.realisable_angle = np.zeros(self.batch_shape)  # beta_hat of the anti-windup's actuator model, at rest

    def _act(self, obs: np.ndarray):
        """obs: (obs_dim,) or signal-first (obs_dim, n); the bias angle, a float or shape (n,)."""
        x = obs[self.layout.state][: self.n_plant]
        tracking_error = obs[self.layout.tracking_error]
        K = self.servo.K
        K_internal = K[self.n_plant :]
        bias_angle = -K[: self.n_plant] @ x - K_internal @ self.x_s  # eq. 4.24
        self.x_s = self.servo.Phi_s @ self.x_s + np.multiply.outer(self.servo.Gamma_s, tracking_error)  # eq. 4.18, held e
        if self.anti_windup:
            self.x_s = self.x_s + np.multiply.outer(self.back_calculation, self._excess(bias_angle))
        return bias_angle

    @property
    def back_calculation(self) -> np.ndarray:
        """L = -g K2^T / (K2 K2^T) of the anti-windup (module docstring)."""
        K_internal = self.servo.K[self.n_plant :]
        return -self.anti_windup_gain * K_internal / (K_internal @ K_internal)

    def _excess(self, bias_angle):
        """beta_hat - beta: what the anti-windup's actuator model (module docstring) cannot apply, and advance it."""
        step = self.actuator_rate_limit * self.control_period
        previous = self.realisable_angle
        limited = np.clip(bias_angle, previous - step, previous + step) if math.isfinite(step) else bias_angle
        self.realisable_angle = np.clip(limited, -self.max_bias_angle, self.max_bias_angle)
        return self.realisable_angle - bias_angle


def periodic_loop_radius(plant, control_period: float, servo: ServoDesign) -> float:
    """Spectral radius of the one-fin-period monodromy of the digital loop on the linearised
    *time-periodic* plant (all harmonics of f_b, m_b kept: the beta x harmonic terms).

    Each control step uses the exact sampled model from its start phase (`sampled_model`);
    < 1 means the sampled-data loop is exponentially stable including the fin harmonics.
    """
    steps = 1.0 / (plant.fin_frequency * control_period)
    if abs(steps - round(steps)) > 1e-9:
        raise ValueError("the control period must divide the fin period for a one-period monodromy")
    n = servo.Phi_aug.shape[0] - len(servo.G2)
    K1, K2 = servo.K[:n], servo.K[n:]
    C = linear_model(plant).C
    monodromy = np.eye(servo.Phi_aug.shape[0])
    for j in range(int(round(steps))):
        step = sampled_model(plant, control_period, start_time=j * control_period)
        closed = np.block(
            [
                [step.A_d - np.outer(step.B_d, K1), -np.outer(step.B_d, K2)],
                [np.outer(servo.Gamma_s, C), servo.Phi_s],
            ]
        )
        monodromy = closed @ monodromy
    return float(np.max(np.abs(np.linalg.eigvals(monodromy))))
