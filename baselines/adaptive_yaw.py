"""Ch. 3: adaptive yaw servoregulator (eq. 3.4-3.24), feedback of yaw and yaw rate only.

Output (eq. 3.4):          y = psi_dot + lambda psi,  reference y_m = psi_r_dot + lambda psi_r
Tracking error:            e1 = y - y_m
Filtered law (eq. 3.13):   u_f = -K_hat e1
Adaptation (eq. 3.19):     K_hat_dot = e1^2 / gamma
                           (the thesis prints K~_dot = -K~_dot = -e1^2/gamma; with K~ = K* - K_hat
                           the consistent law is K~_dot = -K_hat_dot = -e1^2/gamma)
Control (eq. 3.22-3.24):   u = (s + mu)/s u_f = -K_hat e1 - mu * integral(K_hat e1)

The thesis derives y_m = lambda psi* for a constant set point; for the filtered reference psi_r(t)
of sec. 3.3 we take y_m = psi_r_dot + lambda psi_r (the output evaluated along the reference), which
reduces to lambda psi* once psi_r settles (`reference_rate=False` gives y_m = lambda psi_r, see
docs/controllers.md). psi_r_dot is the backward difference of the observed reference.

Digital implementation at the control period T: the integral of the held u_f is exact (a sum),
and K_hat is advanced by forward Euler.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import register_controller
from ._design import check_design_keys, positive_float
from .base import Controller

THESIS_DESIGN = {"lam": 0.01, "mu": 40.0, "k_hat0": 20.0, "gamma": 1.0}  # sec. 3.3 (gamma not printed)
# Package defaults: with K_hat(0) = 20 the loop is stable, but it passes K_hat times the fin ripple
# in r into beta, which swings -102..+114 deg every fin period and is clipped at +-70 deg for most of
# the run (`python -m benchmarks.fidelity --sections chatter`); K_hat(0) = 2 loses stability at fin
# scale 0.75 and 8 clips at 1.25, so 4 sits in the middle of the working window. gamma = 1: e1 never vanishes under the fin harmonics, so
# K_hat drifts up for ever; with gamma = 1 the drift is ~2 % per minute (docs/controllers.md).
DEFAULT_DESIGN = {"lam": 0.01, "mu": 40.0, "k_hat0": 4.0, "gamma": 1.0}
DESIGN_ARGUMENTS = {
    "lam": "lambda of y = psi_dot + lambda psi, > 0",
    "mu": "filter pole mu of s/(s + mu), > 0",
    "k_hat0": "initial adaptive gain K_hat(0), > 0",
    "gamma": "adaptation constant of K_hat_dot = e1^2 / gamma, > 0",
    "reference_rate": "True: y_m = psi_r_dot + lambda psi_r; False: y_m = lambda psi_r",
}


@register_controller
class AdaptiveYaw(Controller):
    """Adaptive yaw servoregulator of ch. 3: one adapted gain, yaw and yaw-rate feedback."""

    name = "adaptive-yaw"
    planes = ("yaw",)
    observation_mode = "state"
    observes = "yaw psi and yaw rate r (from the state observation) and the reference psi_r"
    vectorised = True

    def _design(self, **design: Any) -> None:
        check_design_keys(self.name, design, DESIGN_ARGUMENTS)
        self.lam = positive_float("lam", design.get("lam", DEFAULT_DESIGN["lam"]))
        self.mu = positive_float("mu", design.get("mu", DEFAULT_DESIGN["mu"]))
        self.k_hat0 = positive_float("k_hat0", design.get("k_hat0", DEFAULT_DESIGN["k_hat0"]))
        self.gamma = positive_float("gamma", design.get("gamma", DEFAULT_DESIGN["gamma"]))
        reference_rate = design.get("reference_rate", True)
        if not isinstance(reference_rate, bool):
            raise ValueError(f"reference_rate={reference_rate!r} is not valid; it must be True or False")
        self.reference_rate = reference_rate

    def _reset(self) -> None:
        shape = self.batch_shape
        self.k_hat = np.full(shape, self.k_hat0)
        self.integral = np.zeros(shape)  # integral of u_f = -K_hat e1 (eq. 3.23)
        self.previous_reference: np.ndarray | None = None
        self.e1 = np.zeros(shape)

    def _act(self, obs):
        """obs: (obs_dim,) or signal-first (obs_dim, n); the bias angle, a float or shape (n,)."""
        layout = self.layout
        psi, psi_ref = obs[layout.output], obs[layout.reference]
        yaw_rate = obs[layout.state][self.state_names.index("r")]
        ref_rate = 0.0
        if self.reference_rate and self.previous_reference is not None:
            ref_rate = (psi_ref - self.previous_reference) / self.control_period
        self.previous_reference = psi_ref
        self.e1 = (yaw_rate - ref_rate) + self.lam * (psi - psi_ref)  # eq. 3.4, e1 = y - y_m
        u_f = -self.k_hat * self.e1  # eq. 3.13
        bias_angle = u_f + self.mu * self.integral  # eq. 3.23
        self.integral += u_f * self.control_period
        self.k_hat += self.control_period * self.e1**2 / self.gamma  # eq. 3.19 (sign corrected)
        return bias_angle
