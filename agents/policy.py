"""A saved PPO model as a controller: same `reset / act / predict` as the thesis baselines.

It applies exactly the agent view it was trained with (agents/features.py: features, action
scale, action repeat) on a raw `observation="state"` env, so the evaluator runs it on the same
env, seeds and draws as every baseline.
"""

from __future__ import annotations

import json
import os

import numpy as np

from baselines.base import BatchPolicy, Controller, checked_batch_size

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
        self.actor = NumpyActor.of(self.model)
        self.repeat = int(args["repeat"])
        self.bias_limit = float(args["bias_limit"])
        self.model_path = model_path

    def _reset(self) -> None:
        # copies made by Controller.predict share the model, but need their own features
        self.features = AgentFeatures(self.plane)
        self._count = 0
        self._beta = 0.0

    def _act(self, obs: np.ndarray) -> float:
        return float(self._step(obs))

    def _step(self, obs: np.ndarray) -> np.ndarray:
        """Observations (obs_dim,) or (n, obs_dim) -> bias angle(s) () or (n,): the features, one
        forward pass every `repeat` steps."""
        if self._count > 0:
            self.features.step(obs.astype(np.float32), self.control_period)  # float32, as the training wrapper sees it
        if self._count % self.repeat == 0:
            first = self.actor(self.features.vector(obs))[..., 0]
            self._beta = np.clip(first, -1.0, 1.0) * self.bias_limit
        self._count += 1
        return self._beta

    def batch(self, n: int) -> "PPOBatch":
        return PPOBatch(self, n)


class NumpyActor:
    """The deterministic action of an SB3 MlpPolicy (Gaussian mean, clipped to the action space; SAC's:
    tanh of the mean, scaled to the action space),
    evaluated in float64 numpy from the network's weights.

    SB3's `predict` runs the float32 network, whose rounding depends on the batch size (a batch of
    N rows and N batches of one differ by ~1e-7); in float64 one episode gives the same actions
    alone or in a batch, so the single and batched evaluators agree. It matches `predict` to float32
    precision (tests/test_batched_evaluation.py)."""

    ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0), "Identity": lambda x: x}

    def __init__(self, layers: list, low: np.ndarray, high: np.ndarray):
        self.layers, self.low, self.high = layers, low, high

    @classmethod
    def of(cls, model) -> "NumpyActor":
        import torch

        policy = model.policy
        actor = getattr(policy, "actor", None)
        squashed = actor is not None and hasattr(actor, "latent_pi")  # SAC: tanh of the Gaussian mean, scaled to the box
        if squashed:
            if type(actor.features_extractor).__name__ != "FlattenExtractor" or actor.use_sde:
                raise ValueError(f"{model_type(model)}: only MlpPolicy with a flatten extractor and no gSDE is supported")
            modules = [*actor.latent_pi, actor.mu, torch.nn.Tanh()]
        elif type(policy.features_extractor).__name__ != "FlattenExtractor" or policy.squash_output:
            raise ValueError(f"{model_type(model)}: only MlpPolicy with a flatten extractor and no squashing is supported")
        else:
            modules = [*policy.mlp_extractor.policy_net, policy.action_net]
        low, high = model.action_space.low.astype(float), model.action_space.high.astype(float)
        layers = []
        for module in modules:
            name = type(module).__name__
            if isinstance(module, torch.nn.Linear):
                layers.append((module.weight.detach().double().numpy().T.copy(), module.bias.detach().double().numpy().copy()))
            elif name in cls.ACTIVATIONS:
                layers.append(cls.ACTIVATIONS[name])
            else:
                raise ValueError(f"{model_type(model)}: layer {name} of the policy network is not supported")
        if squashed:  # SB3's unscale_action: [-1, 1] onto [low, high]
            layers.append((np.diag((high - low) / 2.0), (high + low) / 2.0))
        return cls(layers, low, high)

    def __call__(self, features: np.ndarray) -> np.ndarray:
        """Actions (..., action_dim) for features (..., n_features)."""
        x = np.asarray(features, dtype=float)
        for layer in self.layers:
            x = x @ layer[0] + layer[1] if isinstance(layer, tuple) else layer(x)
        return np.clip(x, self.low, self.high)


def model_type(model) -> str:
    return f"{type(model).__name__} with {type(model.policy).__name__}"


class PPOBatch(BatchPolicy):
    """n episodes of one PPO agent: the features as arrays and one forward pass for the batch."""

    def __init__(self, controller: PPOPolicy, n: int):
        super().__init__(controller, 1)  # one member, stepped on the whole batch
        self.n = checked_batch_size(n)

    def reset(self, env=None) -> None:
        if env is not None:
            self.controller.check_env(env)
        member = self._members[0]
        member._reset()
        member.features._integral = np.zeros(self.n, dtype=np.float32)

    def act(self, observations) -> np.ndarray:
        return self._members[0]._step(self.checked_observations(observations)).astype(np.float32)
