"""The public RL view (bauv_gym.wrappers): spaces, transforms against hand computations, the
registered ids, and the shipped agents' wrapper built on it."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bauv_gym  # noqa: F401
from bauv_gym.envs import COST_CAP
from bauv_gym.wrappers import (FEATURE_SPECS, RLConfig, RLWrapper, bias_angle, feature_size, feature_spec, integrate_error,
                               learner_reward, rl_features)

RL_IDS = ("BAUVDiveRL-v0", "BAUVYawRL-v0", "BAUVDiveRealisticRL-v0", "BAUVYawRealisticRL-v0")


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
@pytest.mark.parametrize("env_id", RL_IDS)
def test_registered_ids_pass_the_checker(env_id):
    env = gym.make(env_id, episode_duration=2.0)
    check_env(env, skip_render_check=True)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    realistic = "Realistic" in env_id
    assert obs.shape[0] == (9 if "Dive" in env_id else 8) + realistic  # + the applied angle


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
def test_dive_rl_v1_is_v0_with_its_settings():
    """BAUVDiveFinPeriodRL-v0 = BAUVDiveRL-v0 with a 16-step repeat, the shift-invariant features and the centred log reward
    (written out here): the same config, spaces and steps."""
    v1 = gym.make("BAUVDiveFinPeriodRL-v0", episode_duration=2.0)
    check_env(v1, skip_render_check=True)
    v0 = gym.make("BAUVDiveRL-v0", episode_duration=2.0, repeat=16, observe_position=False, reward_offset=0.0,
                  terminal_reward=-100.0, reward_kind="log", reward_tolerance=0.02)
    cfg = v1.get_wrapper_attr("config")
    assert cfg == v0.get_wrapper_attr("config") and cfg.bias_limit == 0.1 and cfg.repeat == 16
    assert v1.observation_space.shape == (7,) and v1.get_wrapper_attr("reward_params").cost_floor == pytest.approx((0.02 / 0.5) ** 2)
    (o1, _), (o0, _) = v1.reset(seed=3), v0.reset(seed=3)
    np.testing.assert_array_equal(o1, o0)
    for a in np.linspace(-0.2, 0.2, 16, dtype=np.float32):  # 16 steps of 16 control steps: the 2 s episode, no termination
        s1, s0 = v1.step(np.array([a])), v0.step(np.array([a]))
        np.testing.assert_array_equal(s1[0], s0[0])
        assert s1[1:4] == s0[1:4] and s1[4]["env_steps"] == 16
    assert s1[2:4] == (False, True)


def test_action_scale_and_repeat():
    env = gym.make("BAUVDiveRL-v0")
    env.reset(seed=1)
    cfg = env.get_wrapper_attr("config")
    assert cfg.bias_limit == 0.1 and cfg.repeat == 8
    _, _, _, _, info = env.step(np.array([0.5], dtype=np.float32))
    assert info["bias_angle"] == pytest.approx(0.05, abs=1e-7) and info["env_steps"] == 8
    assert info["time"] == pytest.approx(8 * env.unwrapped.control_period)
    _, _, _, _, info = env.step(np.array([7.0], dtype=np.float32))  # clipped to 1
    assert info["bias_angle"] == pytest.approx(0.1, abs=1e-7)
    np.testing.assert_array_equal(bias_angle(np.array([[-3.0], [0.25]]), 0.2), np.float32([[-0.2], [0.05]]))
    assert gym.make("BAUVYawRL-v0").get_wrapper_attr("config").bias_limit == 0.15


def test_features_by_hand():
    spec = FEATURE_SPECS["dive"]
    # y, r, e, sin, cos, w, q, z, theta
    obs = np.float32([1.2, 1.0, 0.2, 0.6, 0.8, 0.1, -0.2, 1.2, 0.03])
    f = rl_features(obs, np.float32(0.5), spec)
    expected = [0.2 / 0.5, 0.5 / (0.5 * 5.0), 0.1 / 0.5, -0.2 / 0.5, 1.2 / 10.0, 0.03 / 0.3, 1.0 / 10.0, 0.6, 0.8]
    np.testing.assert_allclose(f, expected, rtol=1e-6)
    big = obs.copy()
    big[2] = 100.0
    assert rl_features(big, np.float32(0.0), spec)[0] == 10.0  # clipped
    integral = integrate_error(np.float32(0.0), obs, 0.01, spec)
    assert integral == pytest.approx(0.002, rel=1e-6)
    assert integrate_error(np.float32(24.99), big, 1.0, spec) == 25.0  # saturates with its feature
    # batched = per row
    rows = np.stack([obs, big])
    np.testing.assert_array_equal(rl_features(rows, np.float32([0.5, 0.0]), spec),
                                  np.stack([rl_features(obs, np.float32(0.5), spec), rl_features(big, np.float32(0.0), spec)]))


def test_shift_invariant_features_by_hand():
    """observe_position=False drops z (psi) and the reference; shifting both by the same amount changes nothing."""
    spec = feature_spec("dive", RLConfig(bias_limit=0.1, observe_position=False))
    # y, r, e, sin, cos, w, q, z, theta
    obs = np.float32([1.2, 1.0, 0.2, 0.6, 0.8, 0.1, -0.2, 1.2, 0.03])
    f = rl_features(obs, np.float32(0.5), spec)
    np.testing.assert_allclose(f, [0.2 / 0.5, 0.5 / (0.5 * 5.0), 0.1 / 0.5, -0.2 / 0.5, 0.03 / 0.3, 0.6, 0.8], rtol=1e-6)
    assert feature_size(spec) == f.size == 7 and feature_size(spec, 0.1) == 8
    shifted = obs.copy()
    shifted[[0, 1, 7]] -= 2.5  # y, the reference and z, 2.5 m shallower
    np.testing.assert_array_equal(rl_features(shifted, np.float32(0.5), spec), f)
    assert feature_spec("dive", RLConfig(bias_limit=0.1)) == FEATURE_SPECS["dive"]  # the ids' default
    for plane in ("dive", "yaw"):  # no config (a model of a raw id): the ids' features too
        assert feature_spec(plane, None) == FEATURE_SPECS[plane]
    yaw = feature_spec("yaw", RLConfig(bias_limit=0.1, observe_position=False))
    # y, r, e, sin, cos, v, r, psi
    np.testing.assert_allclose(rl_features(np.float32([0.3, 0.2, -0.1, 0.0, 1.0, 0.04, 0.02, 0.3]), np.float32(0.0), yaw),
                               [-0.1 / 0.05, 0.0, 0.04 / 0.2, 0.02 / 0.2, 0.0, 1.0], rtol=1e-6)
    env = gym.make("BAUVDiveRL-v0", observe_position=False)
    assert env.observation_space.shape == (7,) and env.reset(seed=0)[0].shape == (7,)
    with pytest.raises(ValueError, match="observe_position='no' is not valid"):
        gym.make("BAUVDiveRL-v0", observe_position="no")


def test_banded_error_integral_by_hand():
    """integral_band=b: a control step adds e dt to the integral only while |e| < b (output units)."""
    spec = feature_spec("dive", RLConfig(bias_limit=0.1, integral_band=0.2))
    assert spec.integral_band == 0.2 and feature_spec("dive", RLConfig(bias_limit=0.1)).integral_band is None
    # y, r, e, sin, cos, w, q, z, theta
    inside = np.float32([1.0, 1.15, 0.15, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0])
    outside = inside.copy()
    outside[2] = -0.25
    assert integrate_error(np.float32(0.5), inside, 0.1, spec) == pytest.approx(0.5 + 0.015, rel=1e-6)
    assert integrate_error(np.float32(0.5), outside, 0.1, spec) == np.float32(0.5)
    on_edge = inside.copy()
    on_edge[2] = 0.25  # |e| = band exactly (0.25 is exact in float32): outside
    assert integrate_error(np.float32(0.5), on_edge, 0.1, feature_spec("dive", RLConfig(bias_limit=0.1, integral_band=0.25))) == np.float32(0.5)
    assert integrate_error(np.float32(0.5), outside, 0.1, FEATURE_SPECS["dive"]) == pytest.approx(0.5 - 0.025, rel=1e-6)
    np.testing.assert_allclose(integrate_error(np.float32([0.0, 0.0]), np.stack([inside, outside]), 0.1, spec), [0.015, 0.0], rtol=1e-6)
    env = gym.make("BAUVDiveRL-v0", integral_band=0.2)
    assert env.get_wrapper_attr("spec_features").integral_band == 0.2
    for bad in (0.0, -1.0, float("inf"), True, "0.2"):
        with pytest.raises(ValueError, match=r"integral_band=.* is not valid; it must be None or a number in \(0, inf\)"):
            gym.make("BAUVDiveRL-v0", integral_band=bad)


def test_learner_reward_has_no_cliff():
    env = gym.make("BAUVDiveRL-v0")
    p = env.get_wrapper_attr("reward_params")
    dt = env.unwrapped.control_period
    assert learner_reward(0.0, 8, False, p) == 1.0
    # error 0.25 m (e / e_s = 0.5): cost rate 0.25 (effort 0), reward 1 - 0.1 sqrt(0.25)
    assert learner_reward(-0.25 * 8 * dt, 8, False, p) == pytest.approx(0.95)
    assert learner_reward(-COST_CAP * 8 * dt, 8, False, p) == pytest.approx(0.0)
    assert learner_reward(-6000.0, 3, True, p) == 0.0  # termination: the worst step, no penalty
    # in an episode driven out of the envelope, every learner reward lies in [0, 1]
    env.reset(seed=0)
    rewards = []
    while True:
        _, r, term, trunc, info = env.step(np.array([1.0], dtype=np.float32))
        rewards.append(r)
        if term or trunc:
            break
    assert term and info["env_reward"] < -100 and min(rewards) >= 0.0 and max(rewards) <= 1.0


def test_log_reward_is_steep_at_small_errors():
    """reward_kind="log": 10 log(1 + c / c_0) / log(1 + 100 / c_0), c_0 = (tolerance / e_s)^2, worked by hand."""
    env = gym.make("BAUVDiveRL-v0", reward_kind="log", reward_tolerance=0.01)
    p = env.get_wrapper_attr("reward_params")
    dt = env.unwrapped.control_period
    assert p.cost_floor == pytest.approx((0.01 / 0.5) ** 2)
    def steady(error):  # the env reward of 8 steps at a constant error, effort 0
        return -((error / 0.5) ** 2) * 8 * dt

    assert learner_reward(0.0, 8, False, p) == 1.0
    assert learner_reward(-COST_CAP * 8 * dt, 8, False, p) == pytest.approx(0.0)  # the cap maps to 0, as "sqrt"
    # an error of one tolerance: c = c_0, so g = 10 log 2 / log(1 + 100 / 4e-4) = 0.5577...
    assert learner_reward(steady(0.01), 8, False, p) == pytest.approx(1 - 0.1 * 10 * math.log(2) / math.log(250001))
    assert learner_reward(steady(0.03), 8, False, p) == pytest.approx(1 - 0.1 * 10 * math.log(10) / math.log(250001))
    assert learner_reward(-6000.0, 3, True, p) == 0.0
    # 0.01 m -> 0.03 m costs 0.13 a step here and 0.004 with "sqrt" (0.2 |e|)
    sqrt = gym.make("BAUVDiveRL-v0").get_wrapper_attr("reward_params")
    assert learner_reward(steady(0.01), 8, False, sqrt) - learner_reward(steady(0.03), 8, False, sqrt) == pytest.approx(0.004)
    assert gym.make("BAUVDiveRL-v0", reward_kind="log", reward_tolerance=0.02).get_wrapper_attr("reward_params").cost_floor \
        == pytest.approx((0.02 / 0.5) ** 2)
    # without reward_tolerance: 2 % of e_s (0.01 m dive, 0.001 rad yaw)
    assert gym.make("BAUVDiveRL-v0", reward_kind="log").get_wrapper_attr("reward_params").cost_floor == pytest.approx(4e-4)
    assert gym.make("BAUVYawRL-v0", reward_kind="log").get_wrapper_attr("reward_params").cost_floor == pytest.approx(4e-4)
    for bad in (0.0, -0.01, float("nan"), True):
        with pytest.raises(ValueError, match=r"reward_tolerance=.* is not valid; it must be None or a number in \(0, inf\)"):
            gym.make("BAUVDiveRL-v0", reward_kind="log", reward_tolerance=bad)
    with pytest.raises(ValueError, match=r"reward_tolerance=0.01 has no effect with reward_kind='sqrt'; it sets the 'log'"):
        gym.make("BAUVDiveRL-v0", reward_tolerance=0.01)  # a tolerance the default reward would ignore
    with pytest.raises(ValueError, match=r"reward_kind='tanh' is not valid; choose one of \('env', 'sqrt', 'log'\)"):
        gym.make("BAUVDiveRL-v0", reward_kind="tanh")


def test_error_integral_resets_and_follows_every_control_step():
    raw = gym.make("BAUVDive-v0", observation="state").unwrapped
    env = RLWrapper(raw, RLConfig(bias_limit=0.1, repeat=3))
    env.reset(seed=2)
    spec = FEATURE_SPECS["dive"]
    ref = gym.make("BAUVDive-v0", observation="state")
    ref.reset(seed=2)
    integral = np.float32(0.0)
    for _ in range(4):
        feats, *_ = env.step(np.array([0.3], dtype=np.float32))
        for _ in range(3):
            obs, *_ = ref.step(bias_angle(np.float32([0.3]), 0.1))
            integral = integrate_error(integral, obs, raw.control_period, spec)
        np.testing.assert_array_equal(feats, rl_features(obs, integral, spec))
    feats, _ = env.reset(seed=3)
    assert feats[1] == 0.0


def test_kwargs_and_bad_settings():
    env = gym.make("BAUVYawRL-v0", fin_frequency=6.0, repeat=2, bias_limit=0.2, episode_duration=1.0)
    assert env.unwrapped.control_period == pytest.approx(1 / 96)  # 16 steps a 6 Hz fin period
    assert env.get_wrapper_attr("config").repeat == 2 and env.unwrapped.episode_duration == 1.0
    with pytest.raises(ValueError, match="bias_limit"):
        gym.make("BAUVDiveRL-v0", bias_limit=2.0)
    with pytest.raises(ValueError, match="repeat"):
        gym.make("BAUVDiveRL-v0", repeat=0)
    with pytest.raises(ValueError, match="observation"):
        gym.make("BAUVDiveRL-v0", observation="output")
    with pytest.raises(ValueError, match="observation='state'"):
        RLWrapper(gym.make("BAUVDive-v0"))
    assert math.isclose(RLConfig(bias_limit=0.1).reward_scale, 0.1)


def test_agent_env_is_the_public_wrapper_with_the_shipped_settings():
    """agents.wrappers.AgentEnv: minus the cost rate times the scale, the given penalty on termination."""
    from agents.wrappers import AgentEnv

    env = AgentEnv(gym.make("BAUVDive-v0", observation="state"), repeat=4, bias_limit=0.1, terminal_penalty=-500.0,
                   reward_kind="sqrt")
    assert isinstance(env, RLWrapper) and env.observation_space.shape == (9,)
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.array([0.0], dtype=np.float32))
    dt = env.unwrapped.control_period
    assert r == pytest.approx(-0.1 * math.sqrt(-info["env_reward"] / (4 * dt)))
    while True:
        _, r, term, trunc, _ = env.step(np.array([1.0], dtype=np.float32))
        if term or trunc:
            break
    assert term and r == -500.0


@pytest.mark.parametrize("action", [np.array([0.5, 0.9]), np.zeros((1, 2)), np.zeros(0), np.array(["a"])])
@pytest.mark.parametrize("env_id", ("BAUVDiveRL-v0", "BAUVYawRealisticRL-v0"))
def test_a_mis_shaped_action_is_refused_as_the_raw_env_refuses_it(env_id, action):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(1,\)") as raised:
        env.step(action)
    assert str(action.shape) in str(raised.value)
    for good in (np.array([0.5], dtype=np.float32), np.array([[0.5]]), 0.5):  # one number, as the raw env takes it
        env.step(good)


@pytest.mark.parametrize("env_id, value", [("BAUVDiveRL-v0", 1e-300), ("BAUVDiveRL-v0", 4e-7), ("BAUVDiveRL-v0", 0.51),
                                           ("BAUVYawRL-v0", 0.06)])
def test_reward_tolerance_out_of_its_range_is_refused_at_make(env_id, value):
    scale = 0.5 if "Dive" in env_id else 0.05
    with pytest.raises(ValueError, match=rf"reward_tolerance={value!r} is not valid; it must lie in \[{1e-6 * scale:g}, {scale:g}\]"):
        gym.make(env_id, reward_kind="log", reward_tolerance=value)
    for edge in (1e-6 * scale, scale):  # the ends are taken, and the first steps are finite
        env = gym.make(env_id, reward_kind="log", reward_tolerance=edge)
        env.reset(seed=0)
        for _ in range(3):
            assert math.isfinite(env.step(np.array([0.3], dtype=np.float32))[1])


def test_numpy_scalars_are_numbers_and_bools_like_python_ones():
    # the same checks for np.float32(0.02) as for 0.02 (and np.True_ as True); a numpy bool is still not a number
    a = gym.make("BAUVDiveRL-v0", reward_kind="log", reward_tolerance=np.float32(0.02), integral_band=np.float64(0.2),
                 observe_position=np.bool_(False))
    b = gym.make("BAUVDiveRL-v0", reward_kind="log", reward_tolerance=0.02, integral_band=0.2, observe_position=False)
    assert a.observation_space == b.observation_space
    with pytest.raises(ValueError, match="reward_tolerance=.* is not valid"):
        gym.make("BAUVDiveRL-v0", reward_kind="log", reward_tolerance=np.True_)
