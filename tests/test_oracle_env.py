"""The single env's argument checks and derived settings (bauv_gym/envs.py), by hand (mutation run 6).

Each test builds a few envs and steps at most a handful of times (milliseconds with the JIT off). The messages are the
documented ValueErrors: each names the value and the valid range.
"""

from __future__ import annotations

import math

import numpy as np
import pytest


from bauv_gym.envs import MAX_EPISODE_STEPS, BAUVDiveEnv, BAUVYawEnv

pytestmark = pytest.mark.usefixtures("numpy_kernels")


def message(cls=BAUVDiveEnv, **kwargs) -> str:
    with pytest.raises(ValueError) as err:
        cls(**kwargs)
    return str(err.value)


def reset_message(options, cls=BAUVDiveEnv) -> str:
    with pytest.raises(ValueError) as err:
        cls().reset(seed=0, options=options)
    return str(err.value)


# ----- constructor checks -----
@pytest.mark.parametrize("name, value, shown", [
    ("fin_frequency", 0, "0.0"), ("fin_frequency", math.inf, "inf"), ("fin_frequency", -8.0, "-8.0"),
    ("control_period", -1, "-1.0"), ("control_period", math.nan, "nan"), ("episode_duration", 0, "0.0"),
    ("max_bias_angle", 0.0, "0.0"), ("max_bias_angle", -0.1, "-0.1"),
])  # fmt: skip
def test_positive_settings(name, value, shown):
    assert message(**{name: value}) == f"{name}={shown} is not valid; it must be a finite number > 0"


def test_upper_limits_and_their_ends():
    assert message(fin_frequency=100.5) == "fin_frequency=100.5 is not valid; it must lie in (0, 100.0] Hz"
    assert BAUVDiveEnv(fin_frequency=100.0).fin_frequency == 100.0
    assert message(max_bias_angle=2.0) == "max_bias_angle=2.0 is not valid; it must lie in (0, pi/2] rad"
    assert BAUVDiveEnv(max_bias_angle=math.pi / 2).max_bias_angle == math.pi / 2
    # 2e6 steps of 1/128 s is 15625 s: 1 s more is refused
    assert MAX_EPISODE_STEPS == 2_000_000
    assert message(episode_duration=15626.0) == ("episode_duration / control_period = 2e+06 steps is not valid; "
                                                 "an episode holds at most 2000000 control steps")


def test_episode_step_limit_is_inclusive(monkeypatch):
    # the limit itself is taken (a 2e6-step env takes seconds to build, so the limit is lowered to 100 steps here)
    from bauv_gym import envs

    monkeypatch.setattr(envs, "MAX_EPISODE_STEPS", 100)
    assert BAUVDiveEnv(episode_duration=100 / 128).max_episode_steps == 100
    assert message(episode_duration=101 / 128) == ("episode_duration / control_period = 101 steps is not valid; "
                                                   "an episode holds at most 100 control steps")


@pytest.mark.parametrize("value", [0, -1, 1.5, True, math.inf, math.nan, "2", [2]])
def test_substeps_must_be_an_integer_at_least_one(value):
    assert message(substeps=value) == f"substeps={value!r} is not valid; it must be an integer >= 1"


def test_substeps_given_as_an_integer_float_and_the_defaults():
    assert BAUVDiveEnv(substeps=2.0).substeps == 2 and type(BAUVDiveEnv(substeps=2.0).substeps) is int
    assert BAUVDiveEnv(substeps=1).substeps == 1
    # default: sub-steps of at most (fin period / 16) / 4 (dive) or / 8 (yaw): 1/512 s or 1/1024 s at 8 Hz
    assert BAUVDiveEnv().substeps == 4 and BAUVYawEnv().substeps == 8
    assert BAUVDiveEnv(control_period=0.011).substeps == 6  # ceil(0.011 * 512) = ceil(5.63)
    assert BAUVYawEnv(control_period=0.011).substeps == 12  # ceil(11.26)
    assert BAUVDiveEnv(control_period=1 / 64).substeps == 8  # exactly 8 sub-steps of 1/512 s, not 9
    assert BAUVDiveEnv(control_period=1e-4, episode_duration=0.01).substeps == 1  # at least one
    assert BAUVDiveEnv(fin_frequency=2.0, control_period=0.05).substeps == 7  # 1/128 s at 2 Hz: ceil(6.4)


def test_fin_uncertainty_is_in_zero_one():
    for value in (1.0, -0.1, math.nan):
        assert message(fin_uncertainty=value) == f"fin_uncertainty={value!r} is not valid; it must lie in [0, 1)"
    assert BAUVDiveEnv(fin_uncertainty=0.0).fin_uncertainty == 0.0


@pytest.mark.parametrize("name, value, valid", [
    ("randomization", "x", "('scalar', 'per-coefficient')"), ("observation", None, "('output', 'state')"),
    ("observation", 1, "('output', 'state')"), ("fin_set", "a", "('sec3.3', 'sec6.4')"),
    ("reference", "step", "('filter', 'exponential', 'sinusoidal')"), ("render_mode", "human", "(None, 'rgb_array')"),
    ("model", "lin", "('nonlinear', 'linear')"),
])  # fmt: skip
def test_choices_name_the_valid_ones(name, value, valid):
    assert message(**{name: value}) == f"{name}={value!r} is not valid; choose one of {valid}"


def test_d_cg_and_target_range():
    assert message(d_cg=math.nan) == "d_cg=nan is not valid; it must be a finite number (m)"
    assert message(d_cg=math.inf) == "d_cg=inf is not valid; it must be a finite number (m)"
    assert BAUVDiveEnv(d_cg=0).d_cg == 0.0
    for value in ((1, 0), "ab", (0, math.nan), (-100.5, 0), (0, 1, 2), 5):
        assert message(target_range=value) == (
            f"target_range={value!r} is not valid; it must be (low, high) with -100.0 <= low <= high <= 100.0 (the safe envelope of z)")
    assert message(BAUVYawEnv, target_range=(0, 7)) == (
        "target_range=(0, 7) is not valid; it must be (low, high) with -6.283185307179586 <= low <= high <= 6.283185307179586 "
        "(the safe envelope of psi)")
    assert BAUVDiveEnv(target_range=(-100, 100)).target_range == (-100.0, 100.0)  # the envelope's ends
    assert BAUVDiveEnv(target_range=(2, 2)).target_range == (2.0, 2.0)
    assert BAUVDiveEnv().target_range == (-3.0, 3.0) and BAUVYawEnv().target_range == (-math.radians(45.0), math.radians(45.0))


def test_linear_model_refuses_the_in_step_realism_features():
    text = ("model='linear' steps the plant exactly with beta held and no disturbance: it takes actuator_delay_steps, "
            "sensor noise and initial_state_range, but not actuator_rate_limit, actuator_time_constant or disturbance")
    for kwargs in ({"actuator_time_constant": 0.1}, {"actuator_rate_limit": 2.0}, {"disturbance": {"force": 1.0}}):
        assert message(model="linear", **kwargs) == text
    env = BAUVDiveEnv(model="linear", actuator_delay_steps=2, sensor_noise_std=0.1, initial_state_range={"z": 0.5})
    assert env.model == "linear"


def test_defaults_by_plane():
    # d_cg: the chapter's moment arm for the fin set (dive: ch. 4 for sec3.3, ch. 6 for sec6.4; yaw: ch. 3)
    from bauv_gym.params import D_CG_BY_CHAPTER

    assert BAUVDiveEnv().d_cg == D_CG_BY_CHAPTER[4] and BAUVDiveEnv(fin_set="sec6.4").d_cg == D_CG_BY_CHAPTER[6]
    assert BAUVYawEnv().d_cg == D_CG_BY_CHAPTER[3] and BAUVYawEnv(fin_set="sec6.4").d_cg == D_CG_BY_CHAPTER[3]
    assert BAUVDiveEnv().fin_set == "sec3.3" and BAUVDiveEnv().control_period == 1 / 128


@pytest.mark.parametrize("kwargs, period_steps, steps", [
    ({}, 16, 7680),  # 60 s at 128 Hz
    ({"control_period": 1 / 64, "episode_duration": 1.0}, 8, 64),
    ({"control_period": 0.011, "episode_duration": 1.0}, None, 91),  # ceil(90.9): 0.011 does not divide 1/8 s
    ({"fin_frequency": 2.0, "control_period": 0.05, "episode_duration": 1.0}, 10, 20),
    ({"control_period": 0.25, "episode_duration": 1.0}, None, 4),  # longer than a fin period: no table
    ({"episode_duration": 3 / 128}, 16, 3),  # exactly 3 steps (the 1e-9 tolerance), not 4
])  # fmt: skip
def test_steps_per_fin_period_and_episode_steps(kwargs, period_steps, steps):
    env = BAUVDiveEnv(**kwargs)
    assert env._steps_per_fin_period == period_steps and env.max_episode_steps == steps


def test_spaces_and_layout():
    # output mode: y, r, y - r within the envelope of y (2x for the error), the fin phase in [-1, 1]
    env = BAUVDiveEnv()
    np.testing.assert_array_equal(env.observation_space.high, np.float32([100, 100, 200, 1, 1]))
    np.testing.assert_array_equal(env.observation_space.low, -env.observation_space.high)
    assert env.action_space.shape == (1,) and env.action_space.high[0] == np.float32(math.radians(70.0))
    assert env.observation_space.dtype == np.float32 and env.action_space.dtype == np.float32
    # state mode with a lag: the state's envelope, then the applied angle within the action limit
    env = BAUVYawEnv(observation="state", actuator_time_constant=0.05, max_bias_angle=1.0)
    high = np.float32([2 * math.pi, 2 * math.pi, 4 * math.pi, 1, 1, 5, 5, 2 * math.pi, 1000, 1000, 1.0])
    np.testing.assert_array_equal(env.observation_space.high, high)
    assert env.observes_applied_angle and env.observation_layout.applied_bias_angle == 10
    assert env.observation_layout.state == slice(5, 10) and env.observation_layout.fin_phase == slice(3, 5)
    assert not BAUVYawEnv(observation="state").observes_applied_angle
    assert not BAUVYawEnv(actuator_time_constant=0.05).observes_applied_angle  # output mode observes no angle


# ----- reset options -----
def test_reset_option_messages():
    keys = "('target', 'fin_scale', 'initial_state')"
    assert reset_message([1]) == f"options=[1] is not valid; it must be a dict with keys from {keys}"
    assert reset_message({"tgt": 1, "a": 2}) == f"unknown reset option(s) ['a', 'tgt']; valid keys are {keys}"
    assert reset_message({"target": math.nan}) == "target=nan is not valid; it must be a finite number"
    assert reset_message({"target": 100.5}) == "target: z=100.5 leaves the safe envelope |z| <= 100.0"
    for scale in (0, -1.0, math.inf, np.ones(3), np.zeros((9, 4)), "a", np.ones((4, 9))):
        assert reset_message({"fin_scale": scale}) == f"fin_scale must be a positive number or a (9, 4) array of them; got {scale!r}"
    names = "('w', 'q', 'z', 'theta')"
    assert reset_message({"initial_state": "abcd"}) == f"initial_state must be 4 finite numbers {names}; got 'abcd'"
    assert reset_message({"initial_state": [0, 0, 0]}) == f"initial_state must be 4 finite numbers {names}; got array([0., 0., 0.])"
    assert reset_message({"initial_state": [0, 0, math.inf, 0]}) == (
        f"initial_state must be 4 finite numbers {names}; got array([ 0.,  0., inf,  0.])")
    assert reset_message({"initial_state": [0, 6.0, 0, 0]}) == "initial_state: q=6.0 leaves the safe envelope |q| <= 5.0"


def test_reset_options_are_taken():
    env = BAUVDiveEnv(observation="state")
    obs, info = env.reset(seed=0, options={"target": 100.0, "fin_scale": 2, "initial_state": [0.1, -0.2, 99.0, 0.3]})
    assert info["target"] == 100.0 and info["fin_scale"] == 2.0 and isinstance(info["fin_scale"], float)
    np.testing.assert_array_equal(env.state, [0.1, -0.2, 99.0, 0.3])
    np.testing.assert_array_equal(obs[5:9], np.float32([0.1, -0.2, 99.0, 0.3]))
    scale = np.full((9, 4), 0.5)
    _, info = env.reset(options={"fin_scale": scale})
    np.testing.assert_array_equal(info["fin_scale"], scale)
    np.testing.assert_array_equal(env.true_plant.fins.as_matrix(), env.nominal_plant.fins.as_matrix() * 0.5)
    # the option replaces a draw but does not shift the draws after it: the same target as without the option
    a, b = BAUVDiveEnv(), BAUVDiveEnv()
    assert a.reset(seed=4)[1]["target"] == b.reset(seed=4, options={"fin_scale": 1.1})[1]["target"]


def test_actions_are_clipped_and_counted():
    env = BAUVDiveEnv(max_bias_angle=1.0)
    env.reset(seed=0)
    infos = [env.step(np.array([a], dtype=np.float32))[4] for a in (1.0, -3.0, 2.0, 0.5)]
    assert [i["bias_angle"] for i in infos] == [1.0, -1.0, 1.0, 0.5]  # the limit itself is not clipped
    assert [i["clipped_actions"] for i in infos] == [0, 1, 2, 2]
    assert env.reset(seed=0)[1]["clipped_actions"] == 0
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([math.nan]))
    with pytest.raises(ValueError, match="one bias angle"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="real numbers"):
        env.step(np.array(["a"]))


def test_step_before_reset():
    with pytest.raises(RuntimeError) as err:
        BAUVYawEnv().step(np.zeros(1))
    assert str(err.value) == "call reset() before step()"


# ----- what the single env keeps and warns -----
def test_render_history_only_in_rgb_mode():
    env = BAUVDiveEnv()
    env.reset(seed=0)
    env.step(np.zeros(1, dtype=np.float32))
    assert env.render() is None and env._history == []
    env = BAUVDiveEnv(render_mode="rgb_array", actuator_delay_steps=1)
    env.reset(seed=0, options={"target": 1.0})
    infos = [env.step(np.array([a], dtype=np.float32))[4] for a in (0.5, 0.25)]
    # (t, true y, reference, applied angle) per step; the one-step delay applies 0, then 0.5
    assert env._history == [(i["time"], i["true_output"], i["reference"], i["applied_bias_angle"]) for i in infos]
    assert [h[3] for h in env._history] == [0.0, 0.5] and env._history[1][0] == 2 / 128
    env.reset(seed=0)
    assert env._history == []


def test_a_dive_reference_faster_than_the_forward_speed_warns_once():
    import warnings

    # the filter reference's steepest depth rate is ~0.125 m/s per metre of target: 7 m asks for ~0.88 m/s > U = 0.8 m/s
    env = BAUVDiveEnv()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(seed=0, options={"target": 6.0})  # ~0.75 m/s: no warning
        BAUVYawEnv().reset(seed=0, options={"target": 1.5})  # yaw: never (no depth rate bound)
    with pytest.warns(UserWarning) as record:
        env.reset(seed=0, options={"target": -7.0})
        env.reset(seed=0, options={"target": 50.0})
    assert len(record) == 1
    text = str(record[0].message)
    assert text.startswith("the filter reference to -7 m asks for a depth rate of 0.8") and text.endswith(
        " m/s, above the forward speed U = 0.8 m/s that bounds |z_dot|; it cannot be tracked")


@pytest.mark.parametrize("cls", [BAUVDiveEnv, BAUVYawEnv])
def test_stepping_past_the_episode_end_continues_the_reference_and_fin_phase(cls):
    # the per-episode tables of r(t) and the fin phase end at max_episode_steps; stepping on past truncation (the raw env
    # allows it) computes them directly: the same numbers as a longer episode's tables
    short, long = cls(episode_duration=2 / 128, observation="state"), cls(observation="state")
    options = {"target": 0.5, "fin_scale": 1.0}
    np.testing.assert_array_equal(short.reset(seed=1, options=options)[0], long.reset(seed=1, options=options)[0])
    truncated = []
    for a in (0.3, -0.2, 0.1, 0.4):
        out_s, out_l = short.step(np.array([a], dtype=np.float32)), long.step(np.array([a], dtype=np.float32))
        np.testing.assert_allclose(out_s[0], out_l[0], rtol=1e-6, atol=1e-7)
        assert out_s[1] == pytest.approx(out_l[1], rel=1e-12) and out_s[4]["reference"] == pytest.approx(out_l[4]["reference"], rel=1e-12)
        truncated.append(out_s[3])
    assert truncated == [False, True, True, True]


@pytest.mark.parametrize("cls", [BAUVDiveEnv, BAUVYawEnv])
@pytest.mark.parametrize("sensors", [{"sensor_noise_std": 0.05, "sensor_bias_std": 0.02}, {"sensor_bias_std": 0.02}])
def test_state_and_output_modes_measure_the_output_alike(cls, sensors):
    # the same draws (bias, then the noise block) in both modes: the state observation's output entry (its measured state,
    # component 2) equals the output observation's measured output, with noise and a bias or a bias alone (no noise block)
    state, output = cls(observation="state", **sensors), cls(**sensors)
    for env in (state, output):
        env.reset(seed=6, options={"target": 0.2})
    for a in (0.3, -0.1, 0.2):
        obs_s, obs_o = state.step(np.array([a], dtype=np.float32))[0], output.step(np.array([a], dtype=np.float32))[0]
        assert obs_s[0] == obs_o[0] and obs_s[5 + 2] == obs_o[0]  # y, and the state's output entry
        assert obs_s[0] != np.float32(state.state[2])  # measured, not the true output
        others = [i for i in range(state.state.size) if i != 2]  # a float std names the output: the rest is exact
        np.testing.assert_array_equal(obs_s[5:][others], np.float32(state.state[others]))


def test_an_unpickled_env_keeps_its_kernel_choice():
    import pickle

    env = BAUVDiveEnv()
    env._use_kernels(jit=False)  # the numpy functions, as tests/test_realism.py's jit=False cases use
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    assert clone._kernel_jit is False
    np.testing.assert_array_equal(clone.step(np.zeros(1, dtype=np.float32))[0], env.step(np.zeros(1, dtype=np.float32))[0])


def test_linear_state_model_by_hand():
    # dive: linearize.linear_model's (A, B_v) and no affine term; yaw adds X, Y (eq. 2.10 at psi = v = 0):
    # X_dot = U (the affine term), Y_dot = v + U psi; neither is driven by the fins
    from bauv_gym.envs import linear_state_model
    from bauv_gym.linearize import linear_model

    dive = BAUVDiveEnv().nominal_plant
    A, B_v, e = linear_state_model(dive)
    lin = linear_model(dive)
    np.testing.assert_array_equal(A, lin.A)
    np.testing.assert_array_equal(B_v, lin.B_v)
    np.testing.assert_array_equal(e, np.zeros(4))
    yaw = BAUVYawEnv().nominal_plant
    A, B_v, e = linear_state_model(yaw)
    lin, u = linear_model(yaw), yaw.env.forward_speed
    np.testing.assert_array_equal(A[:3, :3], lin.A)
    np.testing.assert_array_equal(A[:3, 3:], np.zeros((3, 2)))
    np.testing.assert_array_equal(A[3:], [[0.0] * 5, [1.0, 0.0, u, 0.0, 0.0]])
    np.testing.assert_array_equal(B_v[:3], lin.B_v)
    np.testing.assert_array_equal(B_v[3:], np.zeros((2, 2)))
    np.testing.assert_array_equal(e, [0.0, 0.0, 0.0, u, 0.0])


@pytest.mark.parametrize("cls", [BAUVDiveEnv, BAUVYawEnv])
def test_gauss_markov_current_as_the_vector_env(cls):
    # the current's draw is the noise block's last column (after one per state), in the single env as in the vector env
    import gymnasium as gym

    kwargs = {"disturbance": {"current": {"speed": (-0.1, 0.1), "std": 0.05, "time_constant": 0.5}}, "sensor_noise_std": 0.01}
    single, vector = cls(**kwargs), gym.make_vec(cls.__name__.replace("Env", "-v0"), num_envs=1, **kwargs)
    single.reset(seed=9)
    vector.reset(seed=9)
    for _ in range(4):
        a = np.array([0.1], dtype=np.float32)
        info_s, info_v = single.step(a)[4], vector.step(a[None])[4]
        assert info_s["current"] == pytest.approx(info_v["current"][0], rel=1e-12, abs=1e-15)
    assert len({single.step(a)[4]["current"] for _ in range(3)}) == 3  # a new current every step
