"""API tests: Gymnasium / SB3 checkers, determinism, pickling, vectorisation, info, render."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

from conftest import ENV_IDS


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("observation", ["output", "state"])
def test_gymnasium_check_env(env_id, observation):
    env = gym.make(env_id, observation=observation)
    gym_check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    sb3_check_env(gym.make(env_id).unwrapped, warn=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_namespaced_id_resolves(env_id):
    env = gym.make(f"bauv_gym:{env_id}")
    assert env.unwrapped.spec_plane.name in ("dive", "yaw")


def _rollout(env, seed, n=300):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    out = [obs]
    for _ in range(n):
        obs, reward, term, trunc, info = env.step(rng.uniform(-0.05, 0.05, size=1).astype(np.float32))
        out.append(np.append(obs, [reward, info["fin_scale"]]))
        if term or trunc:
            break
    return np.concatenate(out)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seed_determinism(env_id):
    a = _rollout(gym.make(env_id), seed=7)
    b = _rollout(gym.make(env_id), seed=7)
    c = _rollout(gym.make(env_id), seed=8)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickle_roundtrip_continues_identically(env_id):
    env = gym.make(env_id)
    env.reset(seed=3)
    for _ in range(20):
        env.step(np.array([0.02], dtype=np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        o1, r1, *_ = env.step(np.array([0.01], dtype=np.float32))
        o2, r2, *_ = clone.step(np.array([0.01], dtype=np.float32))
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2


@pytest.mark.slow
def test_subproc_vec_env_smoke(monkeypatch):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    monkeypatch.setenv("BAUV_GYM_DISABLE_JIT", "1")  # fresh children: the numpy path, no ~6 s compile each for 10 steps

    # child processes start fresh (forkserver): the "bauv_gym:" prefix imports the package there
    vec = make_vec_env("bauv_gym:BAUVDive-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    try:
        obs = vec.reset()
        assert obs.shape == (2, 5)
        for _ in range(10):
            obs, rewards, dones, infos = vec.step(np.zeros((2, 1), dtype=np.float32))
        assert np.all(np.isfinite(obs)) and np.all(rewards <= 0)
        assert {"tracking_error", "fin_scale"} <= set(infos[0])
    finally:
        vec.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_info_and_state_view(env_id):
    env = gym.make(env_id, observation="state")
    obs, info = env.reset(seed=0, options={"target": 0.3, "fin_scale": 1.1})
    assert info["fin_scale"] == 1.1 and info["target"] == 0.3
    for _ in range(5):
        obs, _, _, _, info = env.step(np.array([0.1], dtype=np.float32))
    for key in ("time", "reference", "tracking_error", "bias_angle", "fin_scale", "fin_force", "fin_moment"):
        assert key in info
    state = env.unwrapped.state
    n = len(env.unwrapped.spec_plane.state_names)
    np.testing.assert_allclose(obs[5:], state, rtol=1e-6, atol=1e-6)
    assert state.shape == (n,)
    state[0] = 99.0  # a copy: the env is not affected
    assert env.unwrapped.state[0] != 99.0
    assert info["time"] == pytest.approx(5 * env.unwrapped.control_period)
    assert info["tracking_error"] == pytest.approx(obs[0] - obs[1], abs=1e-5)
    assert info["bias_angle"] == pytest.approx(0.1, rel=1e-6)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_time_limit_truncates_not_terminates(env_id):
    env = gym.make(env_id, episode_duration=0.5)
    env.reset(seed=0, options={"target": 0.0})
    steps = 0
    while True:
        _, _, term, trunc, _ = env.step(np.zeros(1, dtype=np.float32))
        steps += 1
        if term or trunc:
            break
    assert trunc and not term
    assert steps == env.unwrapped.max_episode_steps == 64


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_leaving_envelope_terminates_with_penalty_and_finite_obs(env_id):
    env = gym.make(env_id, observation="state")
    env.reset(seed=0, options={"target": 0.0, "fin_scale": 1.25})
    total, term = 0.0, False
    for _ in range(env.unwrapped.max_episode_steps):
        obs, reward, term, trunc, _ = env.step(np.array([1.2], dtype=np.float32))
        total += reward
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        if term or trunc:
            break
    assert term, "a held 69 deg bias must drive the vehicle out of the safe envelope"
    # penalty: ending early never beats the capped tracking cost of the remaining time
    assert total <= -100.0 * env.unwrapped.episode_duration * 0.99


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reward_is_time_integral_independent_of_control_rate(env_id):
    returns = []
    for period in (1 / 128, 1 / 32):
        env = gym.make(env_id, control_period=period, episode_duration=2.0)
        env.reset(seed=0, options={"target": 0.2, "fin_scale": 1.0})
        total = 0.0
        for _ in range(env.unwrapped.max_episode_steps):
            _, r, term, trunc, _ = env.step(np.zeros(1, dtype=np.float32))
            total += r
        returns.append(total)
    assert returns[0] == pytest.approx(returns[1], rel=0.05)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_rgb_array(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.zeros(1, dtype=np.float32))
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 0


def test_default_control_period_divides_fin_period():
    for f in (6.0, 8.0):
        env = gym.make("BAUVDive-v0", fin_frequency=f).unwrapped
        ratio = (1 / f) / env.control_period
        assert ratio == pytest.approx(round(ratio)) and round(ratio) >= 1


def test_non_commensurate_control_period_matches_table_path():
    """A control period that does not divide the fin period uses on-the-fly fin loads; that path
    equals the tabulated one (same env, table switched off) and an independent simulation."""
    table = gym.make("BAUVDive-v0").unwrapped
    fly = gym.make("BAUVDive-v0").unwrapped
    fly._steps_per_fin_period = None  # force the on-the-fly path at the default (commensurate) period
    for env in (table, fly):
        env.reset(seed=0, options={"fin_scale": 1.1, "target": 1.0})
    assert table._steps_per_fin_period == 16 and fly._loads.shape[0] == 0
    for k in range(200):
        beta = np.array([0.3 * np.sin(0.05 * k)], dtype=np.float32)
        obs_t, r_t, *_ = table.step(beta)
        obs_f, r_f, *_ = fly.step(beta)
        np.testing.assert_allclose(fly.state, table.state, rtol=0, atol=1e-12)
        assert r_f == pytest.approx(r_t, rel=1e-9, abs=1e-15)

    from helpers import SEC_3_3_FINS, _fin_by_hand, dive_rhs_by_hand
    from bauv_gym.params import DiveHull
    import scipy.integrate

    a = gym.make("BAUVDive-v0", control_period=0.01).unwrapped
    assert a._steps_per_fin_period is None  # 0.01 s does not divide 0.125 s
    a.reset(seed=0, options={"fin_scale": 1.0, "target": 1.0})
    for _ in range(50):
        a.step(np.array([0.03], dtype=np.float32))
    assert a.time == pytest.approx(0.5)
    beta = float(np.float32(0.03))
    sol = scipy.integrate.solve_ivp(
        lambda t, x: dive_rhs_by_hand(DiveHull(), 0.8, 0.15, x, *_fin_by_hand(SEC_3_3_FINS, beta, t)),
        (0.0, 0.5), np.zeros(4), method="DOP853", rtol=1e-11, atol=1e-12, max_step=1 / 256)
    np.testing.assert_allclose(a.state, sol.y[:, -1], rtol=0, atol=1e-7)
