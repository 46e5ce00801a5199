"""A saved PPO model as a controller: same `reset / act / predict` as the thesis baselines.

It applies exactly the agent view it was trained with (agents/features.py: features, action
scale, action repeat) on a raw `observation="state"` env, so the evaluator runs it on the same
env, seeds and draws as every baseline.
"""

from __future__ import annotations

import json
import os

import numpy as np

from baselines.base import Controller

from .features import AgentFeatures


class PPOPolicy(Controller):
    name = "ppo"
    planes = ("dive", "yaw")
    observation_mode = "state"
    observes = "tracking error and its integral, plant state (dive w,q,z,theta / yaw v,r,psi), reference, fin phase"

    def _design(self, model_path: str) -> None:
        from stable_baselines3 import PPO

        if not os.path.exists(model_path):
            raise ValueError(f"model_path={model_path!r} does not exist")
        settings_path = os.path.join(os.path.dirname(model_path), "train.json")
        with open(settings_path) as fh:
            args = json.load(fh)["args"]
        self.model = PPO.load(model_path, device="cpu")
        self.repeat = int(args["repeat"])
        self.bias_limit = float(args["bias_limit"])
        self.model_path = model_path

    def _reset(self) -> None:
        # copies made by Controller.predict share the model, but need their own features
        self.features = AgentFeatures(self.plane)
        self._count = 0
        self._beta = 0.0

    def _act(self, obs: np.ndarray) -> float:
        if self._count > 0:
            self.features.step(obs, self.control_period)
        if self._count % self.repeat == 0:
            action, _ = self.model.predict(self.features.vector(obs), deterministic=True)
            self._beta = float(np.clip(np.asarray(action).reshape(-1)[0], -1.0, 1.0)) * self.bias_limit
        self._count += 1
        return self._beta
