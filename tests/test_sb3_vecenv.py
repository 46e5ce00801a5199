"""The SB3 VecEnv over the native vector env equals DummyVecEnv over single RL-wrapped envs."""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import bauv_gym  # noqa: F401,E402


def _pair(env_id, n, seed, **kwargs):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from bauv_gym.sb3 import BAUVVecEnv

    native = BAUVVecEnv(env_id, num_envs=n, **kwargs)
    dummy = DummyVecEnv([lambda: gym.make(env_id, **kwargs) for _ in range(n)])
    native.seed(seed)
    dummy.seed(seed)
    return native, dummy


def _compare(native, dummy, actions, exact=False):
    """Step both with `actions`; equal to 1e-6, or with `exact` bit for bit, the ended envs' info dicts included.
    Returns (dones, truncations, episodes that ended before the repeat's last control step) seen."""
    obs_n, obs_d = native.reset(), dummy.reset()
    close = np.testing.assert_array_equal if exact else (lambda a, b: np.testing.assert_allclose(a, b, rtol=0, atol=1e-6))
    close(obs_n, obs_d)
    assert not any(native.reset_infos)
    dones_seen = truncs_seen = mid_repeat = 0
    for a in actions:
        on, rn, dn, infos_n = native.step(a)
        od, rd, dd, infos_d = dummy.step(a)
        np.testing.assert_array_equal(dn, dd)
        close(rn, rd)
        close(on, od)
        assert rn.dtype == rd.dtype and on.dtype == od.dtype
        assert not any(infos_n[i] for i in np.flatnonzero(~dn))  # only an ended env's info is filled
        for i in np.flatnonzero(dd):
            if exact:
                for key, value in infos_d[i].items():
                    np.testing.assert_array_equal(infos_n[i][key], value, err_msg=key)
            np.testing.assert_allclose(infos_n[i]["terminal_observation"], infos_d[i]["terminal_observation"], rtol=0, atol=1e-6)
            assert infos_n[i]["TimeLimit.truncated"] == infos_d[i]["TimeLimit.truncated"]
            assert infos_n[i]["env_steps"] == infos_d[i]["env_steps"]
            assert infos_n[i]["env_reward"] == pytest.approx(infos_d[i]["env_reward"], abs=1e-6)
            assert set(infos_n[i]) == set(infos_d[i])  # the raw env's info keys of the last step, no vector-env "_" masks
            assert infos_n[i]["time"] == pytest.approx(infos_d[i]["time"], abs=1e-9)
            truncs_seen += infos_d[i]["TimeLimit.truncated"]
            mid_repeat += infos_d[i]["env_steps"] < native.config.repeat
        dones_seen += int(dd.sum())
    return dones_seen, truncs_seen, mid_repeat


@pytest.mark.parametrize("env_id, repeat, duration, steps",
                         [("BAUVDiveRL-v0", 8, 4.0, 200), ("BAUVYawRL-v0", 3, 5.0, 400), ("BAUVDiveRealisticRL-v0", 5, 4.0, 200)])
def test_matches_dummy_vec_env(env_id, repeat, duration, steps):
    """Random actions end episodes by termination, mid-repeat included (repeat 3 and 5 do not divide
    the episode either), and short episodes end by truncation; both autoreset as DummyVecEnv's."""
    n = 4
    native, dummy = _pair(env_id, n, seed=7, repeat=repeat, episode_duration=duration)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(steps, n, 1)).astype(np.float32)
    actions[:, 0] *= 0.05  # vehicle 0 stays in: its episodes truncate
    dones, truncs, mid_repeat = _compare(native, dummy, actions)
    assert dones >= 4 and truncs >= 1 and mid_repeat >= 1, (dones, truncs, mid_repeat)


@pytest.mark.parametrize("env_id, repeat, kwargs", [
    ("BAUVDiveRL-v0", 8, {"bias_limit": 1.0}),
    ("BAUVYawRealisticRL-v0", 5, {"bias_limit": 1.0}),
    ("BAUVDiveResidualRL-v0", 3, {"correction_limit": 1.0, "base_design": {"k": 0, "r": 100.0}}),  # a slow base: pushed out
    ("BAUVYawRL-v0", 4, {"bias_limit": 1.0, "observe_position": False, "integral_band": 0.05}),  # shift-invariant, banded integral
    ("BAUVDiveRL-v0", 8, {"bias_limit": 1.0, "reward_kind": "log", "reward_tolerance": 0.02, "reward_offset": 0.0,
                          "terminal_reward": -100.0}),  # the log learner reward, centred
    ("BAUVDiveFinPeriodRL-v0", 16, {"bias_limit": 1.0}),  # its own repeat, features and reward
])
def test_bit_identical_to_dummy_vec_env(env_id, repeat, kwargs):
    """Observations, rewards, dones and the ended envs' infos (terminal_observation, env_reward, the raw env's info) equal
    DummyVecEnv's bit for bit, whatever ends when (steps where none ends, terminations mid-repeat, truncations): the SB3
    VecEnv adds no arithmetic of its own to the single env's functions, so a speed-up that changes a bit fails here."""
    n = 8
    native, dummy = _pair(env_id, n, seed=21, repeat=repeat, episode_duration=1.5, **kwargs)
    actions = np.random.default_rng(4).uniform(-1, 1, size=(120, n, 1)).astype(np.float32)
    actions[:, :3] *= 0.05  # vehicles 0-2 stay in: their episodes truncate
    actions[:, 5:] = np.sign(actions[:1, 5:])  # vehicles 5-7 push one way: they leave the envelope
    dones, truncs, mid_repeat = _compare(native, dummy, actions, exact=True)
    assert dones - truncs >= 4 and truncs >= 5 and mid_repeat >= 2, (dones, truncs, mid_repeat)


def test_seeded_reset_and_spaces():
    from bauv_gym.sb3 import BAUVVecEnv

    venv = BAUVVecEnv("BAUVYawRL-v0", num_envs=3, seed=5)
    single = gym.make("BAUVYawRL-v0")
    assert venv.observation_space == single.observation_space and venv.action_space == single.action_space
    obs = venv.reset()
    for i in range(3):
        np.testing.assert_allclose(obs[i], single.reset(seed=5 + i)[0], rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="not an RL id"):
        BAUVVecEnv("BAUVDive-v0", num_envs=2)


def test_ppo_learns_on_it():
    """A tiny PPO run on the native VecEnv (with VecMonitor) goes through rollouts, updates and evaluation."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy

    from bauv_gym.sb3 import make_vec_env

    torch.set_num_threads(1)
    venv = make_vec_env("BAUVDiveRL-v0", n_envs=8, seed=0, episode_duration=2.0)
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(512)
    assert model.num_timesteps >= 512
    mean, _ = evaluate_policy(model, venv, n_eval_episodes=2)
    assert np.isfinite(mean)


def test_get_attr_base_is_the_rl_views_own():
    """`base` (the residual ids' servo, None for the plain ids) is the VecEnv's own attribute, not the template env's."""
    from bauv_gym.sb3 import BAUVVecEnv

    plain = BAUVVecEnv("BAUVDiveRL-v0", num_envs=2, seed=0)
    residual = BAUVVecEnv("BAUVDiveResidualRL-v0", num_envs=2, seed=0)
    assert plain.get_attr("base") == [None, None] and not hasattr(plain.vector_env.template, "base")
    assert residual.base is not None and residual.get_attr("base", indices=[1]) == [residual.base]
