"""docs/rl.md's quickstart as the page shows it, with a tiny budget (yaw id, 10 s episodes, one rollout, a
seed): stock PPO learns on an RL id."""

import os
import re

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

DOCS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "docs", "rl.md")
STOCK_LINE = 'model = PPO("MlpPolicy", venv).learn(300_000)'
VENV_LINE = 'venv = make_vec_env("BAUVDiveRL-v0", n_envs=4, seed=0)'


def _quickstart() -> str:
    with open(DOCS) as fh:
        block = re.search(r"```python\n(.*?)```", fh.read(), re.S).group(1)
    assert STOCK_LINE in block and VENV_LINE in block  # the test runs what the page shows
    return block


class _ZeroBias:
    """The do-nothing policy (a = 0: beta = 0) the learned one must beat."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 1), dtype=np.float32), None


def test_quickstart_ppo_with_stock_settings_learns():
    """One stock PPO rollout (4 envs x 2048 steps = 8192 steps) on BAUVYawRL-v0, 10 s episodes:
    the deterministic policy's learner return on 8 nominal episodes beats the zero-bias policy's
    by more than 10 (of at most 160). Measured with seeds 0, 1, 2 when written: +51, +23, +37
    over the zero-bias return of about 31."""
    import torch
    from stable_baselines3.common.evaluation import evaluate_policy

    from bauv_gym.sb3 import make_vec_env

    code = _quickstart().replace(STOCK_LINE, 'model = PPO("MlpPolicy", venv, seed=0, device="cpu").learn(8192)')
    code = code.replace(VENV_LINE, 'venv = make_vec_env("BAUVYawRL-v0", n_envs=4, seed=0, episode_duration=10.0)')
    torch.set_num_threads(1)
    namespace: dict = {}
    exec(compile(code, DOCS, "exec"), namespace)
    model = namespace["model"]
    assert model.num_timesteps == 8192

    def score(policy) -> float:
        episodes = make_vec_env("BAUVYawRL-v0", n_envs=8, seed=1000, episode_duration=10.0, fin_uncertainty=0.0)
        mean, _ = evaluate_policy(policy, episodes, n_eval_episodes=8, deterministic=True)
        return float(mean)

    zero, learned = score(_ZeroBias()), score(model)
    assert 0.0 < zero < 160.0 and learned > zero + 10.0, (zero, learned)
