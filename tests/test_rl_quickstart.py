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


def _blocks() -> list[str]:
    """The python blocks of docs/rl.md, in page order (the tests run what the page shows)."""
    with open(DOCS) as fh:
        return re.findall(r"```python\n(.*?)```", fh.read(), re.S)


def _quickstart() -> str:
    block = _blocks()[0]
    assert STOCK_LINE in block and VENV_LINE in block  # the page's first block is the quickstart
    return block


class _ZeroBias:
    """The do-nothing policy (a = 0: beta = 0) the learned one must beat."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 1), dtype=np.float32), None


@pytest.mark.slow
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


SAC_LINE = 'model = SAC("MlpPolicy", make_vec_env("BAUVDiveFinPeriodRL-v0", n_envs=1, seed=0)).learn(200_000)  # stock SAC'


@pytest.mark.slow
def test_sac_block_runs_on_the_fin_period_id_as_shown():
    """The page's SAC block (the id change) runs as shown, with 300 steps instead of 200k and 2 s episodes: a stock
    SAC model of BAUVDiveFinPeriodRL-v0's 7 features that SB3's evaluate_policy scores. It checks the block, not learning
    (docs/rl.md gives the 200k-step figures and their command)."""
    import torch
    from stable_baselines3.common.evaluation import evaluate_policy

    from bauv_gym.sb3 import make_vec_env

    block = next(b for b in _blocks() if SAC_LINE in b)
    code = "from bauv_gym.sb3 import make_vec_env\n" + block.replace(
        SAC_LINE, 'model = SAC("MlpPolicy", make_vec_env("BAUVDiveFinPeriodRL-v0", n_envs=1, seed=0, episode_duration=2.0), seed=0, '
                  'device="cpu").learn(300)')
    torch.set_num_threads(1)
    namespace: dict = {}
    exec(compile(code, DOCS, "exec"), namespace)
    model = namespace["model"]
    assert model.num_timesteps == 300 and model.observation_space.shape == (7,)
    mean, _ = evaluate_policy(model, make_vec_env("BAUVDiveFinPeriodRL-v0", n_envs=1, seed=5, episode_duration=2.0), n_eval_episodes=1)
    # 16 agent steps of 16 control steps: each in [-1, 0] (the centred log reward), or -100 on termination
    assert np.isfinite(mean) and -115.0 <= mean <= 0.0
