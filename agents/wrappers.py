"""Training-side wrapper: features, action scaling and action repeat. The env itself is unchanged."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .features import FEATURE_CLIP, AgentFeatures


class AgentEnv(gym.Wrapper):
    """Agent view of a state-mode BAUV env.

    Action a in [-1, 1] -> bias angle a * bias_limit, held for `repeat` env steps. The reward handed
    to the learner is the env's (a time integral) divided by the agent step length, i.e. minus the
    mean cost rate over the step, times `reward_scale` (`reward_kind="sqrt"`: minus the square root of
    that cost rate, which is |error| / error_scale when the effort term is small, so small steady
    errors still pull on the gradient); termination gives `terminal_penalty`
    (in place of the env's time-integral penalty, which is on a different scale). The env reward is
    kept in `info["env_reward"]`.
    """

    def __init__(self, env: gym.Env, repeat: int = 4, bias_limit: float = 0.35, reward_scale: float = 0.1,
                 terminal_penalty: float = -100.0, reward_kind: str = "env"):
        super().__init__(env)
        base = env.unwrapped
        if base.observation_mode != "state":
            raise ValueError("AgentEnv needs an env made with observation='state'")
        if repeat < 1:
            raise ValueError(f"repeat={repeat!r} is not valid; it must be >= 1")
        if not 0 < bias_limit <= base.max_bias_angle:
            raise ValueError(f"bias_limit={bias_limit!r} is not valid; it must lie in (0, {base.max_bias_angle}]")
        if reward_kind not in ("env", "sqrt"):
            raise ValueError(f"reward_kind={reward_kind!r} is not valid; choose 'env' or 'sqrt'")
        self.reward_kind = reward_kind
        self.repeat = int(repeat)
        self.bias_limit = float(bias_limit)
        self.reward_scale = float(reward_scale)
        self.terminal_penalty = float(terminal_penalty)
        self.features = AgentFeatures(base.spec_plane.name)
        self.dt = base.control_period
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(-FEATURE_CLIP, FEATURE_CLIP, shape=(self.features.size,), dtype=np.float32)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.features.reset()
        return self.features.vector(obs), info

    def step(self, action):
        beta = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0)) * self.bias_limit
        env_reward, taken = 0.0, 0
        for _ in range(self.repeat):
            obs, reward, terminated, truncated, info = self.env.step(np.array([beta], dtype=np.float32))
            env_reward += reward
            taken += 1
            self.features.step(obs, self.dt)
            if terminated or truncated:
                break
        info = dict(info, env_reward=env_reward)
        if terminated:
            learner_reward = self.terminal_penalty
        else:
            cost_rate = max(-env_reward / (taken * self.dt), 0.0)
            learner_reward = -self.reward_scale * (cost_rate if self.reward_kind == "env" else np.sqrt(cost_rate))
        return self.features.vector(obs), float(learner_reward), terminated, truncated, info
