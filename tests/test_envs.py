"""bauv_gym.envs: copies of a live env, the keyword checks of the env constructors and make functions, and the single
env's derived settings, reset, step, observation and info worked out by hand."""

from __future__ import annotations

import copy
import pickle
import math

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401  (registers the envs)
from bauv_gym.envs import BAUVDiveEnv, BAUVYawEnv, MAX_EPISODE_STEPS
from bauv_gym.integrate import BIAS_ANGLE

ALL_IDS = tuple(sorted(env_id for env_id in gym.registry if env_id.startswith("BAUV")))
RAW_IDS = ("BAUVDive-v0", "BAUVYaw-v0", "BAUVDiveRealistic-v0", "BAUVYawRealistic-v0")


def _actions(space, n, seed):
    space.seed(seed)
    return [space.sample() for _ in range(n)]


def _run(env, actions):
    out = []
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        out.append((np.asarray(obs).copy(), float(reward), bool(terminated), bool(truncated)))
        if terminated or truncated:
            env.reset()
    return out


def _same(a, b) -> bool:
    return all(np.array_equal(x[0], y[0]) and x[1:] == y[1:] for x, y in zip(a, b, strict=True))


def test_registry_lists_thirteen_ids():
    assert len(ALL_IDS) == 13


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_a_copy_mid_episode_continues_as_the_original_and_follows_its_own_actions(env_id, how):
    # a copy must own its state: a view (e.g. the stage-input table as a batch of one) must stay a view of the copy's array
    env = gym.make(env_id, disable_env_checker=True)
    env.reset(seed=3)
    _run(env, _actions(env.action_space, 20, 0))
    twin = copy.deepcopy(env) if how == "deepcopy" else pickle.loads(pickle.dumps(env))
    probe = copy.deepcopy(twin)  # for the negative control: the copy's response to other actions
    actions = _actions(env.action_space, 100, 1)
    original, copied = _run(env, actions), _run(twin, actions)
    assert _same(original, copied), f"{env_id}: the {how} copy diverges from the original under the same actions"
    other = [np.clip(-a, env.action_space.low, env.action_space.high) for a in actions]
    assert not _same(copied, _run(probe, other)), f"{env_id}: the {how} copy ignores its actions"


def _vector_run(venv, actions):
    out = []
    for a in actions:
        obs, reward, terminated, truncated, _ = venv.step(a)
        out.append((obs.copy(), reward.copy(), terminated.copy(), truncated.copy()))
    return out


def _vector_same(a, b) -> bool:
    return all(all(np.array_equal(u, v) for u, v in zip(x, y)) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
@pytest.mark.parametrize("env_id", RAW_IDS)
def test_a_copy_of_the_vector_env_continues_as_the_original(env_id, how):
    venv = gym.make_vec(env_id, num_envs=3)
    venv.reset(seed=5)
    _vector_run(venv, _actions(venv.action_space, 20, 0))
    twin = copy.deepcopy(venv) if how == "deepcopy" else pickle.loads(pickle.dumps(venv))
    probe = copy.deepcopy(twin)
    actions = _actions(venv.action_space, 100, 1)
    original, copied = _vector_run(venv, actions), _vector_run(twin, actions)
    assert _vector_same(original, copied)
    assert not _vector_same(copied, _vector_run(probe, [-a for a in actions]))


# ----- keyword checks: a misspelled keyword, a value of the wrong type, a value out of its range -----
RL_AND_RESIDUAL = ("BAUVDiveRL-v0", "BAUVYawRealisticRL-v0", "BAUVDiveResidualRL-v0", "BAUVYawRealisticResidualRL-v0")


@pytest.mark.parametrize("env_id", ("BAUVDive-v0", "BAUVYawRealistic-v0") + RL_AND_RESIDUAL)
def test_a_misspelled_keyword_names_itself_the_closest_valid_one_and_the_list(env_id):
    with pytest.raises(TypeError) as raised:
        gym.make(env_id, fin_frequncy=7)
    text = str(raised.value)
    assert "'fin_frequncy'" in text and "did you mean 'fin_frequency'" in text and "'episode_duration'" in text
    if env_id.endswith("RL-v0"):  # the view's own settings are valid keywords too
        assert "'repeat'" in text
    if "Residual" in env_id:
        assert "'correction_limit'" in text


def test_a_misspelled_keyword_of_the_env_class_and_of_the_vector_env():
    from bauv_gym.envs import BAUVDiveEnv

    with pytest.raises(TypeError, match="did you mean 'substeps'"):
        BAUVDiveEnv(substep=3)
    with pytest.raises(TypeError, match="did you mean 'fin_uncertainty'"):
        gym.make_vec("BAUVDive-v0", num_envs=2, fin_uncertanty=0.1)


@pytest.mark.parametrize("env_id", ("BAUVDive-v0",) + RL_AND_RESIDUAL)
@pytest.mark.parametrize("name, value", [("fin_frequency", "TRUE"), ("fin_frequency", True), ("fin_uncertainty", "0.1"),
                                         ("episode_duration", [60.0]), ("d_cg", "x"), ("max_bias_angle", None)])
def test_a_value_of_the_wrong_type_names_the_keyword_and_the_value(env_id, name, value):
    with pytest.raises(ValueError, match=f"{name}={value!r}".replace("[", r"\[").replace("]", r"\]")):
        gym.make(env_id, **{name: value})


@pytest.mark.parametrize("value", [0, 1001, 10**6])
def test_substeps_out_of_range_is_refused_before_anything_is_built(value):
    from bauv_gym.envs import MAX_SUBSTEPS, BAUVDiveEnv

    assert MAX_SUBSTEPS == 1000
    with pytest.raises(ValueError, match=f"substeps={value!r} is not valid; it must be an integer (>= 1|in \\[1, 1000\\])"):
        BAUVDiveEnv(substeps=value)
    assert BAUVDiveEnv(substeps=MAX_SUBSTEPS).substeps == MAX_SUBSTEPS


# ----- fin_ripple_scale: a reading of the thesis's fin model ---------------------------------------------------------


def _fin_loads(env_id: str, steps: int = 64, **kwargs) -> np.ndarray:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=7, options={"fin_scale": 1.0})
    rows = []
    for _ in range(steps):
        _, _, _, _, info = env.step(np.array([0.1], dtype=np.float32))
        rows.append((info["fin_force"], info["fin_moment"]))
    return np.array(rows)


@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_fin_ripple_scale_one_is_the_default_bit_for_bit(env_id):
    np.testing.assert_array_equal(_fin_loads(env_id, fin_ripple_scale=1.0), _fin_loads(env_id))


@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_fin_ripple_scale_scales_the_oscillation_about_the_period_mean(env_id):
    # 16 steps a fin period at 8 Hz: over whole periods the harmonics average out, the mean is a_0 + beta b_0 alone
    full, half, none = (_fin_loads(env_id, fin_ripple_scale=s) for s in (1.0, 0.5, 0.0))
    periods = full.reshape(-1, 16, 2)
    assert np.all(np.ptp(full, axis=0) > 0)  # the premise: the printed load ripples
    np.testing.assert_allclose(np.ptp(none[16:], axis=0), 0.0, atol=1e-9 * np.abs(none).max())  # no ripple: constant at beta held
    ripple_full, ripple_half = full - periods.mean(axis=1).repeat(16, axis=0), half - half.reshape(-1, 16, 2).mean(axis=1).repeat(16, axis=0)
    np.testing.assert_allclose(ripple_half[16:], 0.5 * ripple_full[16:], rtol=0.05, atol=0.02 * np.abs(ripple_full).max())


def test_fin_ripple_scale_reaches_the_nominal_plant_and_the_vector_env():
    env = gym.make("BAUVDive-v0", fin_ripple_scale=0.25)
    fins = env.unwrapped.nominal_plant.fins.as_matrix()
    printed = gym.make("BAUVDive-v0").unwrapped.nominal_plant.fins.as_matrix()
    np.testing.assert_array_equal(fins[0], printed[0])
    np.testing.assert_allclose(fins[1:], 0.25 * printed[1:], rtol=1e-15)
    single = gym.make("BAUVDive-v0", fin_ripple_scale=0.25, observation="state")
    vector = gym.make_vec("BAUVDive-v0", num_envs=2, fin_ripple_scale=0.25, observation="state")
    obs_v, _ = vector.reset(seed=[3, 4])
    obs_s, _ = single.reset(seed=3)
    np.testing.assert_array_equal(obs_v[0], obs_s)
    for _ in range(20):
        obs_v, *_ = vector.step(np.full((2, 1), 0.1, dtype=np.float32))
        obs_s, *_ = single.step(np.array([0.1], dtype=np.float32))
    np.testing.assert_array_equal(obs_v[0], obs_s)


@pytest.mark.parametrize("value", [-0.1, 4.5, float("nan"), "half"])
def test_fin_ripple_scale_out_of_range_is_refused(value):
    with pytest.raises(ValueError, match=r"fin_ripple_scale=.* is not valid; it must be a number in \[0.0, 4.0\]"):
        gym.make("BAUVDive-v0", fin_ripple_scale=value)


# ----- the single env's argument checks and derived settings, by hand (a few envs, a handful of steps, the numpy kernels) -----
# The messages are the documented ValueErrors: each names the value and the valid range.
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
@pytest.mark.usefixtures("numpy_kernels")
def test_positive_settings(name, value, shown):
    assert message(**{name: value}) == f"{name}={shown} is not valid; it must be a finite number > 0"


@pytest.mark.usefixtures("numpy_kernels")
def test_upper_limits_and_their_ends():
    assert message(fin_frequency=100.5) == "fin_frequency=100.5 is not valid; it must lie in (0, 100.0] Hz"
    assert BAUVDiveEnv(fin_frequency=100.0).fin_frequency == 100.0
    assert message(max_bias_angle=2.0) == "max_bias_angle=2.0 is not valid; it must lie in (0, pi/2] rad"
    assert BAUVDiveEnv(max_bias_angle=math.pi / 2).max_bias_angle == math.pi / 2
    # 2e6 steps of 1/128 s is 15625 s: 1 s more is refused
    assert MAX_EPISODE_STEPS == 2_000_000
    assert message(episode_duration=15626.0) == ("episode_duration / control_period = 2e+06 steps is not valid; "
                                                 "an episode holds at most 2000000 control steps")


@pytest.mark.usefixtures("numpy_kernels")
def test_episode_step_limit_is_inclusive(monkeypatch):
    # the limit itself is taken (a 2e6-step env takes seconds to build, so the limit is lowered to 100 steps here)
    from bauv_gym import envs

    monkeypatch.setattr(envs, "MAX_EPISODE_STEPS", 100)
    assert BAUVDiveEnv(episode_duration=100 / 128).max_episode_steps == 100
    assert message(episode_duration=101 / 128) == ("episode_duration / control_period = 101 steps is not valid; "
                                                   "an episode holds at most 100 control steps")


@pytest.mark.parametrize("value", [0, -1, 1.5, True, math.inf, math.nan, "2", [2]])
@pytest.mark.usefixtures("numpy_kernels")
def test_substeps_must_be_an_integer_at_least_one(value):
    assert message(substeps=value) == f"substeps={value!r} is not valid; it must be an integer >= 1"


@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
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
@pytest.mark.usefixtures("numpy_kernels")
def test_choices_name_the_valid_ones(name, value, valid):
    assert message(**{name: value}) == f"{name}={value!r} is not valid; choose one of {valid}"


@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
def test_linear_model_refuses_the_in_step_realism_features():
    text = ("model='linear' steps the plant exactly with beta held and no disturbance: it takes actuator_delay_steps, "
            "sensor noise and initial_state_range, but not actuator_rate_limit, actuator_time_constant or disturbance")
    for kwargs in ({"actuator_time_constant": 0.1}, {"actuator_rate_limit": 2.0}, {"disturbance": {"force": 1.0}}):
        assert message(model="linear", **kwargs) == text
    env = BAUVDiveEnv(model="linear", actuator_delay_steps=2, sensor_noise_std=0.1, initial_state_range={"z": 0.5})
    assert env.model == "linear"


@pytest.mark.usefixtures("numpy_kernels")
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
@pytest.mark.usefixtures("numpy_kernels")
def test_steps_per_fin_period_and_episode_steps(kwargs, period_steps, steps):
    env = BAUVDiveEnv(**kwargs)
    assert env._steps_per_fin_period == period_steps and env.max_episode_steps == steps


@pytest.mark.usefixtures("numpy_kernels")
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
@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
def test_step_before_reset():
    with pytest.raises(RuntimeError) as err:
        BAUVYawEnv().step(np.zeros(1))
    assert str(err.value) == "call reset() before step()"


# ----- what the single env keeps and warns -----
@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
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
@pytest.mark.usefixtures("numpy_kernels")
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
@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
def test_an_unpickled_env_keeps_its_kernel_choice():
    import pickle

    env = BAUVDiveEnv()
    env._use_kernels(jit=False)  # the numpy functions, as tests/test_realism.py's jit=False cases use
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    assert clone._kernel_jit is False
    np.testing.assert_array_equal(clone.step(np.zeros(1, dtype=np.float32))[0], env.step(np.zeros(1, dtype=np.float32))[0])


@pytest.mark.usefixtures("numpy_kernels")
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
@pytest.mark.usefixtures("numpy_kernels")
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


# ----- the single env's reset, step, observation and info by hand (a few envs, a handful of steps, the numpy kernels) -----
# Every expected value is worked out beside it from the documented formulas (the env docstrings, docs/model.md), not taken
# from the code.
def _warnings_of(reset):
    import warnings

    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        reset()
    return [str(w.message) for w in record]


# ----- reset messages print plain numbers (numpy 2 reprs a numpy scalar as np.float64(1.5)) -----
@pytest.mark.parametrize("target", [150.0, np.float64(150.0), np.float32(150.0), np.int64(150)])
@pytest.mark.usefixtures("numpy_kernels")
def test_a_target_outside_the_envelope_is_named_as_a_plain_number(target):
    assert reset_message({"target": target}) == "target: z=150.0 leaves the safe envelope |z| <= 100.0"


@pytest.mark.parametrize("target", [np.float64(math.nan), np.float32(math.inf)])
@pytest.mark.usefixtures("numpy_kernels")
def test_a_non_finite_numpy_target_is_named_as_a_plain_number(target):
    shown = "nan" if math.isnan(target) else "inf"
    assert reset_message({"target": target}) == f"target={shown} is not valid; it must be a finite number"


@pytest.mark.usefixtures("numpy_kernels")
def test_initial_state_messages_print_plain_numbers():
    # yaw: |psi| <= 2 pi = 6.283185307179586 (the limit printed as the float it is)
    assert reset_message({"initial_state": [0, 0, 7.0, 0, 0]}, BAUVYawEnv) == (
        "initial_state: psi=7.0 leaves the safe envelope |psi| <= 6.283185307179586")
    assert reset_message({"initial_state": np.array([0, 0, 0, 1.5], dtype=np.float32)}) == (
        "initial_state: theta=1.5 leaves the safe envelope |theta| <= 1.3962634015954636")  # 80 deg in rad


@pytest.mark.usefixtures("numpy_kernels")
def test_numpy_scalar_targets_are_taken_as_their_value():
    for target in (np.float64(2.5), np.float32(2.5), np.int64(-3)):
        _, info = BAUVDiveEnv().reset(seed=0, options={"target": target})
        assert info["target"] == float(target) and type(info["target"]) is float


# ----- the action check -----
@pytest.mark.usefixtures("numpy_kernels")
def test_a_non_finite_action_names_the_env_action_limit():
    env = BAUVDiveEnv(max_bias_angle=1.0)
    env.reset(seed=0)
    for action in (np.array([math.nan]), np.array([[-math.inf]], dtype=np.float32)):
        with pytest.raises(ValueError) as err:
            env.step(action)
        assert str(err.value) == f"actions are not finite; the bias angle must lie in [-1.0, 1.0] rad; got {action!r}"


# ----- the linear model's step repeats every fin period -----
@pytest.mark.parametrize("cls", [BAUVDiveEnv, BAUVYawEnv])
@pytest.mark.usefixtures("numpy_kernels")
def test_the_linear_step_map_repeats_every_fin_period_exactly(cls):
    # 16 control steps a fin period: from the same state, with the same fins and action, step 16 and step 0 give the same
    # next state bit for bit (the step map depends only on the fin phase k mod 16, both from the phase-0 table)
    late, early = cls(model="linear"), cls(model="linear")
    late.reset(seed=3)
    for k in range(16):
        late.step(np.array([0.2 * (-1) ** k], dtype=np.float32))
    assert late.time == 16 / 128
    early.reset(seed=3, options={"initial_state": late.state})  # the same seed: the same fin scale
    assert early.fin_scale == late.fin_scale and np.array_equal(early.state, late.state)
    for beta in (0.3, -0.1, 0.05):
        late.step(np.array([beta])), early.step(np.array([beta]))
        assert np.array_equal(late.state, early.state)


# ----- reset and info: plain floats, and the info a snapshot -----
@pytest.mark.usefixtures("numpy_kernels")
def test_a_scalar_fin_scale_is_a_plain_float():
    env = BAUVDiveEnv()
    for options in (None, {"fin_scale": 1.1}, {"fin_scale": np.float32(0.9)}):
        _, info = env.reset(seed=1, options=options)
        assert type(env.fin_scale) is float and type(info["fin_scale"]) is float  # not np.float64: prints 1.1
        assert type(env.step(np.zeros(1))[4]["fin_scale"]) is float
    assert env.fin_scale == float(np.float32(0.9))


@pytest.mark.usefixtures("numpy_kernels")
def test_the_info_fin_scale_array_is_a_copy():
    env = BAUVDiveEnv(randomization="per-coefficient")
    _, info = env.reset(seed=2)
    kept = env.fin_scale.copy()
    info["fin_scale"][:] = 7.0  # a caller writing into its info does not change the episode's fins
    step_info = env.step(np.zeros(1))[4]
    np.testing.assert_array_equal(env.fin_scale, kept)
    np.testing.assert_array_equal(step_info["fin_scale"], kept)
    step_info["fin_scale"][0, 0] = -1.0
    np.testing.assert_array_equal(env.step(np.zeros(1))[4]["fin_scale"], kept)


# ----- the per-coefficient draw and the reference-rate warning -----
@pytest.mark.parametrize("u", [0.25, 0.1])
@pytest.mark.usefixtures("numpy_kernels")
def test_per_coefficient_fin_scales_spread_over_the_whole_range(u):
    # 36 independent U[1 - u, 1 + u] factors: all inside, some in each outer quarter of the range (chance of none in one
    # quarter per seed: 0.75^36 ~ 3e-5; the seeds are fixed)
    env = BAUVDiveEnv(randomization="per-coefficient", fin_uncertainty=u)
    for seed in (0, 1, 2):
        scale = env.reset(seed=seed)[1]["fin_scale"]
        assert scale.shape == (9, 4) and np.all((scale >= 1.0 - u) & (scale <= 1.0 + u))
        assert scale.min() < 1.0 - u / 2 and scale.max() > 1.0 + u / 2


@pytest.mark.usefixtures("numpy_kernels")
def test_a_reference_asking_exactly_for_the_forward_speed_does_not_warn():
    # the filter reference's steepest rate is 0.12490015827599166 m/s per metre of target (the 1/128 s step table):
    # this target asks for 0.8 m/s = U exactly (trackable), the next float up for more
    exact = 6.405115982577391
    assert _warnings_of(lambda: BAUVDiveEnv().reset(seed=0, options={"target": exact})) == []
    assert len(_warnings_of(lambda: BAUVDiveEnv().reset(seed=0, options={"target": np.nextafter(exact, 7.0)}))) == 1


# ----- the observation layout, the initial-state draw, a wave at the fin frequency, the kernel choice -----
@pytest.mark.usefixtures("numpy_kernels")
def test_observation_layout_by_hand():
    from bauv_gym.envs import ObservationLayout, observation_layout

    # y, r, y - r, sin, cos; then the n plant states; then the applied angle
    assert observation_layout(4, "output", False) == ObservationLayout(0, 1, 2, slice(3, 5), None, None)
    assert observation_layout(4, "state", False) == ObservationLayout(0, 1, 2, slice(3, 5), slice(5, 9), None)
    assert observation_layout(5, "state", True) == ObservationLayout(0, 1, 2, slice(3, 5), slice(5, 10), 10)
    env = BAUVDiveEnv(observation="state", actuator_delay_steps=1)
    obs, info = env.reset(seed=0, options={"target": 1.5, "initial_state": [0.1, 0.2, 0.3, 0.4]})
    obs, _, _, _, info = env.step(np.array([0.5]))
    lay = env.observation_layout
    assert lay == ObservationLayout(0, 1, 2, slice(3, 5), slice(5, 9), 9)
    assert obs[lay.output] == np.float32(info["true_output"]) and obs[lay.reference] == np.float32(info["reference"])
    assert obs[lay.tracking_error] == np.float32(info["tracking_error"])
    np.testing.assert_array_equal(obs[lay.state], np.float32(env.state))
    assert obs[lay.applied_bias_angle] == 0.0 and info["applied_bias_angle"] == 0.0  # the one-step delay applies 0 first
    assert env.step(np.array([0.1]))[0][lay.applied_bias_angle] == np.float32(0.5)


@pytest.mark.usefixtures("numpy_kernels")
def test_initial_states_are_drawn_over_their_range():
    # z ~ U[-2, -1] m, theta ~ U[0.1, 0.3] rad: inside, and both halves of each range reached over 12 seeds
    env = BAUVDiveEnv(initial_state_range={"z": (-2.0, -1.0), "theta": (0.1, 0.3)})
    starts = []
    for seed in range(12):
        env.reset(seed=seed)
        starts.append(env.state)
    starts = np.array(starts)
    z, theta = starts[:, 2], starts[:, 3]
    assert np.all(starts[:, :2] == 0.0)
    assert np.all((z >= -2.0) & (z <= -1.0)) and z.min() < -1.5 < z.max()
    assert np.all((theta >= 0.1) & (theta <= 0.3)) and theta.min() < 0.2 < theta.max()


@pytest.mark.parametrize("cls, f", [(BAUVDiveEnv, 8.0), (BAUVYawEnv, 2.5)])
@pytest.mark.usefixtures("numpy_kernels")
def test_a_wave_at_the_fin_frequency_has_the_fin_omega(cls, f):
    env = cls(fin_frequency=f, disturbance={"wave": {"force": 1.0, "frequency": "fin"}})
    env.reset(seed=0)
    assert env.true_disturbance.wave_omega == 2.0 * math.pi * f


@pytest.mark.usefixtures("numpy_kernels")
def test_jit_false_gives_the_plain_numpy_kernels():
    from bauv_gym import accel, realism

    for cls, model in ((BAUVDiveEnv, "nonlinear"), (BAUVYawEnv, "linear")):
        env = cls(model=model)
        env._use_kernels(jit=False)
        plane = env.spec_plane
        assert env._step_kernel is accel.single_step_kernel(plane.derivatives, plane.coefficient_type, model, False)
        assert env._net_fin_load_of_row is accel._net_fin_load_of_row
        assert env._fill_stage_inputs is realism.fill_stage_inputs


# ----- the constructor hands the realism layer the observation mode and the sensor kwargs -----
@pytest.mark.usefixtures("numpy_kernels")
def test_the_realistic_preset_observes_every_state_in_state_mode():
    # docs/model.md's realistic sensors: w 0.01 m/s, q 0.5 deg/s, z 0.01 m, theta 0.2 deg; output mode: z alone
    state = BAUVDiveEnv(realism="realistic", observation="state").realism.noise_std
    np.testing.assert_allclose(state, [0.01, math.radians(0.5), 0.01, math.radians(0.2)], rtol=1e-12)
    np.testing.assert_array_equal(BAUVDiveEnv(realism="realistic").realism.noise_std, [0.0, 0.0, 0.01, 0.0])


@pytest.mark.usefixtures("numpy_kernels")
def test_sensor_noise_kwargs_reach_the_sensors():
    np.testing.assert_array_equal(BAUVDiveEnv(sensor_noise_std=0.1).realism.noise_std, [0.0, 0.0, 0.1, 0.0])
    np.testing.assert_array_equal(BAUVYawEnv(observation="state", sensor_noise_std={"r": 0.2, "Y": 0.3}).realism.noise_std,
                                  [0.0, 0.2, 0.0, 0.0, 0.3])
    env = BAUVDiveEnv(sensor_noise_std=0.1)
    obs, info = env.reset(seed=0)
    assert obs[0] != np.float32(info["true_output"])  # the observed depth is the noisy one


@pytest.mark.usefixtures("numpy_kernels")
def test_the_realistic_preset_is_the_plane_s_and_its_delay_follows_the_control_period():
    # docs/model.md: output noise depth 0.01 m, heading 0.5 deg; a 0.03125 s transport delay: 4 steps of 1/128 s, 2 of 1/64 s
    np.testing.assert_allclose(BAUVYawEnv(realism="realistic").realism.noise_std, [0, 0, math.radians(0.5), 0, 0], rtol=1e-12)
    assert BAUVDiveEnv(realism="realistic").actuator_delay_steps == 4
    assert BAUVDiveEnv(realism="realistic", control_period=1 / 64).actuator_delay_steps == 2


@pytest.mark.usefixtures("numpy_kernels")
def test_the_nominal_plant_has_the_chosen_fins_and_moment_arm():
    from bauv_gym.params import FIN_SETS

    env = BAUVDiveEnv(fin_set="sec6.4", d_cg=0.123, fin_frequency=5.0)
    plant = env.nominal_plant
    assert plant.fins == FIN_SETS["sec6.4"] and plant.d_cg == 0.123 and plant.fin_frequency == 5.0
    assert BAUVYawEnv(d_cg=-0.05).nominal_plant.d_cg == -0.05


@pytest.mark.parametrize("model", ["nonlinear", "linear"])
@pytest.mark.usefixtures("numpy_kernels")
def test_a_control_period_of_one_fin_period_repeats_its_step_map_exactly(model):
    # control period = fin period (1/8 s at 8 Hz): one control step a fin period, so every step sees the same fin loads
    # (one table row) and, linear, the same hold: from the same state and action, step 3 and step 0 agree bit for bit
    late, early = BAUVDiveEnv(control_period=0.125, model=model), BAUVDiveEnv(control_period=0.125, model=model)
    late.reset(seed=5)
    for beta in (0.2, -0.1, 0.15):
        late.step(np.array([beta]))
    early.reset(seed=5, options={"initial_state": late.state})
    late.step(np.array([0.05])), early.step(np.array([0.05]))
    assert np.array_equal(late.state, early.state)


@pytest.mark.usefixtures("numpy_kernels")
def test_the_action_space_is_symmetric_about_zero():
    env = BAUVYawEnv(max_bias_angle=0.5)
    assert env.action_space.low[0] == np.float32(-0.5) and env.action_space.high[0] == np.float32(0.5)
    assert env.action_space.contains(np.array([-0.4], dtype=np.float32))


@pytest.mark.usefixtures("numpy_kernels")
def test_a_constant_disturbance_force_reaches_the_step():
    # dive: F_0 = 2 N, M_0 = -0.3 N m, reported at the end of every step (docs: Info)
    env = BAUVDiveEnv(disturbance={"force": 2.0, "moment": -0.3})
    _, info = env.reset(seed=0)
    assert (info["disturbance_force"], info["disturbance_moment"]) == (2.0, -0.3)
    info = env.step(np.zeros(1))[4]
    assert (info["disturbance_force"], info["disturbance_moment"]) == (2.0, -0.3)
    # and it moves the vehicle: heave from rest in one step with the fins' load alone differs
    calm = BAUVDiveEnv()
    calm.reset(seed=0)
    calm.step(np.zeros(1))
    assert not np.array_equal(env.state, calm.state)


@pytest.mark.usefixtures("numpy_kernels")
def test_the_stage_angles_of_a_lagged_actuator_by_hand():
    # tau = 0.05 s, 2 sub-steps of h = T/2 (T = 1/128 s): the stage times 0, h/2, h, 3h/2, T; from rest a held command u
    # gives u (1 - exp(-s / tau)) at each (actuator.lagged_at, no rate limit)
    env = BAUVDiveEnv(actuator_time_constant=0.05, substeps=2)
    env.reset(seed=0)
    T, u = 1 / 128, 0.4
    inputs = env._stage_inputs(u, 0)
    s = np.array([0.0, 0.25, 0.5, 0.75, 1.0]) * T
    np.testing.assert_allclose(inputs[:, BIAS_ANGLE], u * (1.0 - np.exp(-s / 0.05)), rtol=0, atol=1e-15)


@pytest.mark.parametrize("cls", [BAUVDiveEnv, BAUVYawEnv])
@pytest.mark.usefixtures("numpy_kernels")
def test_before_its_first_reset_the_env_reports_the_nominal_vehicle_at_rest(cls):
    env = cls()
    np.testing.assert_array_equal(env.state, np.zeros(len(cls.spec_plane.state_names)))
    assert env.time == 0.0 and env.target == 0.0 and env.fin_scale == 1.0
    assert env.true_plant is env.nominal_plant and env.true_disturbance is None and env.applied_bias_angle == 0.0


# ----- overflow, refused input and bad arguments leave the env as it was and never misreport -----
def test_huge_linear_step_terminates_cleanly_with_the_vector_envs_reward():
    kwargs = {"model": "linear", "control_period": 500.0, "episode_duration": 1e4}
    single = gym.make("BAUVYaw-v0", **kwargs)
    single.reset(seed=0)
    with np.errstate(all="raise"):  # no floating-point error escapes the step either
        obs, reward, terminated, truncated, info = single.step(np.array([0.5], dtype=np.float32))
    assert terminated and not truncated and np.all(np.isfinite(obs)) and math.isfinite(reward)
    vector = gym.make_vec("BAUVYaw-v0", num_envs=1, **kwargs)
    vector.reset(seed=0)
    _, vector_reward, vector_terminated, _, _ = vector.step(np.array([[0.5]], dtype=np.float32))
    assert vector_terminated[0] and reward == pytest.approx(float(vector_reward[0]), rel=1e-12)
    assert single.unwrapped.time == 500.0  # one step, once


def test_huge_initial_state_is_refused_not_an_overflow():
    env = gym.make("BAUVYaw-v0", observation="state")
    with pytest.raises(ValueError, match="envelope"):
        env.reset(seed=0, options={"initial_state": [0, 0, 1e160, 0, 0]})


def test_a_refused_action_changes_nothing():
    env = BAUVYawEnv(observation="state", realism="realistic")
    env.reset(seed=0)
    env.step(np.array([0.1], dtype=np.float32))
    before = (env.state, env.time, env._clipped_actions, env._actuator.delay_line.copy(), env._current)
    for bad in (np.array([np.nan]), np.array([1.0, 2.0]), "0.1", np.array([1j]), np.array([True])):
        with pytest.raises(ValueError):
            env.step(bad)
    after = (env.state, env.time, env._clipped_actions, env._actuator.delay_line, env._current)
    np.testing.assert_array_equal(before[0], after[0])
    assert before[1:3] == after[1:3] and before[4] == after[4]
    np.testing.assert_array_equal(before[3], after[3])


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"target_range": 1.0}, "target_range"),
        ({"target_range": (1.0, 2.0, 3.0)}, "target_range"),
        ({"target_range": (500.0, 600.0)}, "envelope"),
        ({"substeps": float("nan")}, "substeps"),
        ({"substeps": True}, "substeps"),
        ({"max_bias_angle": 4.0}, "max_bias_angle"),
        ({"fin_frequency": 1e6}, "fin_frequency"),
        ({"episode_duration": 1e9}, "episode_duration"),
        ({"observation": ["state"]}, "observation"),
    ],
)
def test_bad_constructor_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("BAUVDive-v0", **kwargs)


def test_targets_outside_the_envelope_never_misreport():
    env = gym.make("BAUVDive-v0")
    for target in (150.0, 1e6, -101.0):
        with pytest.raises(ValueError, match=r"\|z\| <= 100"):
            env.reset(seed=0, options={"target": target})
    obs, info = env.reset(seed=0, options={"target": 99.0})
    assert obs[0] - obs[1] == pytest.approx(obs[2]) and info["target"] == 99.0


def test_bad_reset_options_and_stepping_before_reset():
    env = gym.make("BAUVDive-v0")
    with pytest.raises(ValueError, match="options"):
        env.reset(seed=0, options="target")
    with pytest.raises(RuntimeError, match="reset"):
        gym.make("BAUVDive-v0").unwrapped.step(np.array([0.0], dtype=np.float32))
    with pytest.raises(ValueError, match="target"):
        env.reset(seed=0, options={"target": "deep"})
    with pytest.raises(ValueError, match="initial_state"):
        env.reset(seed=0, options={"initial_state": "rest"})
