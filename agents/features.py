"""What the PPO agents observe, shared by the training wrapper and the evaluation policy so both
see exactly the same signals. The feature map itself is public: `bauv_gym.wrappers.rl_features`
(tracking error, its time integral, the plant state, the reference and the fin phase, all O(1),
clipped to +-10); this module keeps the stateful form the evaluation policy steps.
"""

from __future__ import annotations

import numpy as np

from bauv_gym.wrappers import FEATURE_CLIP, FEATURE_SPECS, FeatureSpec, feature_size, integrate_error, rl_features

__all__ = ["FEATURE_CLIP", "FEATURE_SPECS", "AgentFeatures", "FeatureSpec"]


class AgentFeatures:
    """Stateful feature map: call `step(obs, dt)` once per env step, `vector(obs)` for the agent."""

    def __init__(self, plane: str):
        if plane not in FEATURE_SPECS:
            raise ValueError(f"plane={plane!r} is not valid; choose one of {tuple(FEATURE_SPECS)}")
        self.spec = FEATURE_SPECS[plane]
        self.size = feature_size(self.spec)
        self.reset()

    def reset(self) -> None:
        self._integral = np.zeros((), dtype=np.float32)

    @property
    def error_integral(self) -> float:
        return float(self._integral)

    def step(self, obs: np.ndarray, dt: float) -> None:
        """Integrate the tracking error over one env step (rectangle rule at the step's end)."""
        self._integral = integrate_error(self._integral, np.asarray(obs), dt, self.spec)

    def vector(self, obs: np.ndarray) -> np.ndarray:
        return rl_features(obs, self._integral, self.spec)
