"""The zero-action reference: beta = 0 always (the fins still oscillate and push)."""

from __future__ import annotations

import numpy as np

from . import register_controller
from .base import Controller


@register_controller
class ZeroAction(Controller):
    name = "zero"
    planes = ("dive", "yaw")
    observation_mode = "output"
    observes = "nothing"
    vectorised = True

    def _design(self) -> None:
        pass

    def _reset(self) -> None:
        pass

    def _act(self, obs: np.ndarray):
        return np.zeros(self.batch_shape)
