"""bauv_gym.envs: copies of a live env, and the keyword checks of the env constructors and make functions."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401  (registers the envs)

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
