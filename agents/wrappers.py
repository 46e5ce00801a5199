"""Training-side wrapper of the shipped PPO agents: the public `bauv_gym.wrappers.RLWrapper` with
the settings `agents.train` takes. The env itself is unchanged."""

from __future__ import annotations

import gymnasium as gym

from bauv_gym.wrappers import RLConfig, RLWrapper


class AgentEnv(RLWrapper):
    """Agent view of a state-mode BAUV env, as the shipped models were trained.

    Action a in [-1, 1] -> bias angle a * bias_limit, held for `repeat` env steps. The reward handed
    to the learner is the env's (a time integral) divided by the agent step length, i.e. minus the
    mean cost rate over the step, times `reward_scale` (`reward_kind="sqrt"`: minus the square root of
    that cost rate, which is |error| / error_scale when the effort term is small, so small steady
    errors still pull on the gradient); termination gives `terminal_penalty`
    (in place of the env's time-integral penalty, which is on a different scale). The env reward is
    kept in `info["env_reward"]`. (The public RL ids use a survival offset instead of the penalty;
    see bauv_gym.wrappers.)
    """

    def __init__(self, env: gym.Env, repeat: int = 4, bias_limit: float = 0.35, reward_scale: float = 0.1,
                 terminal_penalty: float = -100.0, reward_kind: str = "env"):
        if getattr(env.unwrapped, "observation_mode", None) != "state":
            raise ValueError("AgentEnv needs an env made with observation='state'")
        config = RLConfig(bias_limit=bias_limit, repeat=repeat, reward_kind=reward_kind, reward_scale=reward_scale,
                          reward_offset=0.0, terminal_reward=terminal_penalty, observe_applied=False)
        super().__init__(env, config)
        self.repeat = self.config.repeat
        self.bias_limit = self.config.bias_limit
        self.reward_scale = self.config.reward_scale
        self.terminal_penalty = self.config.terminal_reward
        self.reward_kind = self.config.reward_kind
