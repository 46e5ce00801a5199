"""What the PPO agents observe and how they act, shared by the training wrapper and the
evaluation policy so both see exactly the same signals.

From a `observation="state"` env observation the agent gets (all scaled to O(1), clipped to +-10):
tracking error, its time integral (an integrator in the loop, as the thesis's servocompensators
have), the plant state (dive w, q, z, theta; yaw v, r, psi), the reference, and the fin phase.
Actions in [-1, 1] map to a bias angle of +-`bias_limit` rad, held for `repeat` env steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FEATURE_CLIP = 10.0


@dataclass(frozen=True)
class FeatureSpec:
    error_scale: float  # output units
    integral_time: float  # s: integral of error is divided by error_scale * integral_time
    state_scales: tuple[float, ...]  # per plant state used
    state_indices: tuple[int, ...]
    reference_scale: float


FEATURE_SPECS = {
    "dive": FeatureSpec(0.5, 5.0, (0.5, 0.5, 10.0, 0.3), (0, 1, 2, 3), 10.0),
    "yaw": FeatureSpec(0.05, 5.0, (0.2, 0.2, 0.5), (0, 1, 2), 0.5),
}

# Layout of the env's state-mode observation (bauv_gym.envs): y, y_ref, error, sin, cos, state...
_REF, _ERR, _SIN, _COS, _STATE0 = 1, 2, 3, 4, 5


class AgentFeatures:
    """Stateful feature map: call `step(obs, dt)` once per env step, `vector(obs)` for the agent."""

    def __init__(self, plane: str):
        if plane not in FEATURE_SPECS:
            raise ValueError(f"plane={plane!r} is not valid; choose one of {tuple(FEATURE_SPECS)}")
        self.spec = FEATURE_SPECS[plane]
        self.size = 2 + len(self.spec.state_indices) + 1 + 2
        self.error_integral = 0.0

    def reset(self) -> None:
        self.error_integral = 0.0

    def step(self, obs: np.ndarray, dt: float) -> None:
        """Integrate the tracking error over one env step (rectangle rule at the step's end)."""
        limit = FEATURE_CLIP * self.spec.error_scale * self.spec.integral_time
        self.error_integral = float(np.clip(self.error_integral + obs[_ERR] * dt, -limit, limit))

    def vector(self, obs: np.ndarray) -> np.ndarray:
        s = self.spec
        state = np.asarray(obs[_STATE0:], dtype=float)[list(s.state_indices)] / np.asarray(s.state_scales)
        out = np.concatenate(
            [
                [obs[_ERR] / s.error_scale, self.error_integral / (s.error_scale * s.integral_time)],
                state,
                [obs[_REF] / s.reference_scale, obs[_SIN], obs[_COS]],
            ]
        )
        return np.clip(out, -FEATURE_CLIP, FEATURE_CLIP).astype(np.float32)
