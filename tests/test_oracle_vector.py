"""The native vector env's bookkeeping (bauv_gym/vector.py) against N single envs, on short runs (mutation run 6).

tests/test_vector.py checks the same parity on long runs; these are the few-step forms (each a fraction of a second with the
JIT off), plus the argument checks' exact messages, the seed forms and the reset masks, which parity does not see.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from test_vector import ALL_FEATURES, _assert_same, _run_both, _sync

import bauv_gym  # noqa: F401  (registration)
from bauv_gym.sensors import NOISE_BLOCK_STEPS

DT = 1.0 / 128.0  # s: the default control period (8 Hz fins, 16 steps a fin period)


@pytest.fixture(autouse=True)
def numpy_kernels(monkeypatch):
    """The numpy path for every env here, with numba installed too: these tests check the bookkeeping, and
    tests/test_vector.py checks the compiled kernels against the numpy ones (so no compile is repeated here)."""
    from bauv_gym import accel, envs, vector

    monkeypatch.setattr(vector, "vector_step_kernel", lambda derivatives: accel.vector_step_kernel(derivatives, jit=False))
    use_kernels = envs.BAUVEnv._use_kernels
    monkeypatch.setattr(envs.BAUVEnv, "_use_kernels", lambda self, jit=None: use_kernels(self, False if jit is None else jit))


# ----- argument checks: the exact messages -----
@pytest.mark.parametrize("num_envs", [0, 1.5, -2])
def test_num_envs_must_be_an_integer_at_least_one(num_envs):
    with pytest.raises(ValueError) as err:
        gym.make_vec("BAUVDive-v0", num_envs=num_envs, vectorization_mode="vector_entry_point")
    assert str(err.value) == f"num_envs={num_envs!r} is not valid; it must be an integer >= 1"


def test_one_vehicle_and_a_float_integer_count():
    # num_envs=1 is the smallest; 2.0 is an integer count and gives 2 vehicles
    from bauv_gym.vector import BAUVDiveVectorEnv

    assert BAUVDiveVectorEnv().num_envs == 1 and BAUVDiveVectorEnv(num_envs=1).observation_space.shape == (1, 5)
    env = BAUVDiveVectorEnv(num_envs=2.0)
    assert env.num_envs == 2 and env.observation_space.shape == (2, 5) and env.action_space.shape == (2, 1)
    assert env.render_mode is None and env.single_observation_space == env.template.observation_space


def test_render_mode_is_refused_and_none_is_taken():
    from bauv_gym.vector import BAUVYawVectorEnv

    with pytest.raises(ValueError) as err:
        BAUVYawVectorEnv(num_envs=2, render_mode="rgb_array")
    assert str(err.value) == "the vector env does not render; make single envs with render_mode='rgb_array'"
    assert BAUVYawVectorEnv(num_envs=2, render_mode=None).template.render_mode is None


def test_step_before_reset_is_refused():
    env = gym.make_vec("BAUVDive-v0", num_envs=2).unwrapped
    with pytest.raises(RuntimeError) as err:
        env.step(np.zeros((2, 1)))
    assert str(err.value) == "call reset() before step()"


@pytest.mark.parametrize("seed", [-1, True, 1.0, "3", [0, -1], [0, True], [0, 1.0]])
def test_bad_seeds_are_refused(seed):
    env = gym.make_vec("BAUVDive-v0", num_envs=2).unwrapped
    with pytest.raises(ValueError) as err:
        env.reset(seed=seed)
    assert str(err.value) == f"seed={seed!r} is not valid; give None, an integer >= 0 or a list of 2 of them (or None)"


@pytest.mark.parametrize("seed", [[0], [0, 1, 2]])
def test_a_seed_list_of_the_wrong_length_is_refused(seed):
    env = gym.make_vec("BAUVDive-v0", num_envs=2).unwrapped
    with pytest.raises(ValueError) as err:
        env.reset(seed=seed)
    assert str(err.value) == f"seed list has {len(seed)} entries; expected num_envs=2"


def test_bad_options_and_reset_masks_are_refused():
    env = gym.make_vec("BAUVDive-v0", num_envs=3).unwrapped
    with pytest.raises(ValueError) as err:
        env.reset(seed=0, options=[("target", 1.0)])
    assert str(err.value) == "options=[('target', 1.0)] is not valid; it must be a dict"
    for mask in (np.array([True, False]), np.array([1, 0, 0]), np.zeros(3, dtype=bool), [[True, True, True]]):
        with pytest.raises(ValueError) as err:
            env.reset(seed=0, options={"reset_mask": mask})
        assert str(err.value) == "options['reset_mask'] must be a bool array of shape (3,) with a True entry"


# ----- seeds: as SyncVectorEnv seeds N single envs -----
def test_seed_forms_match_single_envs_seeded_alike():
    # an int seed s gives vehicle i the seed s + i; a list gives each its own (None: a fresh or the running generator);
    # numpy integers count as integers
    from bauv_gym.envs import BAUVDiveEnv

    def single_target(seed):
        return BAUVDiveEnv().reset(seed=seed)[1]["target"]

    env = gym.make_vec("BAUVDive-v0", num_envs=3).unwrapped
    _, info = env.reset(seed=7)
    np.testing.assert_array_equal(info["target"], [single_target(7), single_target(8), single_target(9)])
    _, info = env.reset(seed=np.int64(7))
    np.testing.assert_array_equal(info["target"], [single_target(7), single_target(8), single_target(9)])
    _, info = env.reset(seed=[np.int32(4), 0, 9])
    np.testing.assert_array_equal(info["target"], [single_target(4), single_target(0), single_target(9)])
    # None in a list keeps that vehicle's running generator: the second draw of a single env seeded 0
    single = BAUVDiveEnv()
    single.reset(seed=0)
    second = single.reset()[1]["target"]
    _, info = env.reset(seed=[5, None, 6])
    np.testing.assert_array_equal(info["target"], [single_target(5), second, single_target(6)])
    _, info = env.reset()  # no seed: every vehicle's next draw
    assert len(set(info["target"].tolist())) == 3 and info["target"][2] != single_target(6)


def test_reset_masks_mark_only_the_vehicles_reset():
    env = gym.make_vec("BAUVYaw-v0", num_envs=3).unwrapped
    _, info = env.reset(seed=1)
    assert all(info[f"_{key}"].tolist() == [True] * 3 for key in ("time", "target", "fin_scale", "clipped_actions"))
    env.step(np.full((3, 1), 0.1))
    mask = np.array([False, True, True])
    _, info = env.reset(options={"reset_mask": mask})
    for key in ("time", "reference", "bias_angle", "fin_scale", "clipped_actions", "target", "current"):
        assert info[f"_{key}"].tolist() == mask.tolist()
    assert env.time.tolist() == [DT, 0.0, 0.0]
    _, _, _, _, info = env.step(np.full((3, 1), 0.1))
    assert info["_time"].tolist() == [True] * 3 and info["time"].tolist() == [2 * DT, DT, DT]


# ----- parity with single envs over a few steps -----
@pytest.mark.parametrize("env_id, kwargs", [
    ("BAUVDive-v0", {"episode_duration": 4 * DT}),  # truncation after 4 steps: two autoresets and a masked reset in 9 steps
    ("BAUVYaw-v0", {"observation": "state", "randomization": "per-coefficient", "episode_duration": 5 * DT}),
    ("BAUVDive-v0", {"model": "linear", "control_period": 0.011, "episode_duration": 0.05}),  # not a divisor of the fin period
    ("BAUVYaw-v0", {"model": "linear", "observation": "state", "actuator_delay_steps": 2, "episode_duration": 4 * DT}),
    ("BAUVDive-v0", {**ALL_FEATURES, "control_period": 0.011, "reference": "sinusoidal", "episode_duration": 0.05}),
    ("BAUVYaw-v0", {"realism": "realistic", "observation": "state", "episode_duration": 4 * DT}),
    ("BAUVDive-v0", {"disturbance": {"current": {"speed": 0.05}}, "episode_duration": 4 * DT}),  # a current, no noise block
    # no fin table, and 1 s is no whole number of fin periods at 2.5 Hz (at 8 Hz phi(1 s) = phi(0)): the reset info's fin load
    ("BAUVDive-v0", {"fin_frequency": 2.5, "control_period": 0.011, "episode_duration": 0.05}),
])  # fmt: skip
def test_parity_over_a_few_steps(env_id, kwargs):
    assert _run_both(env_id, num_envs=3, steps=9, seed=4, action_scale=0.8, **kwargs) >= 3


def test_parity_past_the_end_of_a_noise_block():
    # sensor noise: each vehicle draws a new block of NOISE_BLOCK_STEPS normal draws when its block is used up, and observes
    # from it at once; the vehicle reset half way through (step 130) is on another block clock
    steps = NOISE_BLOCK_STEPS + 4
    _run_both("BAUVDive-v0", num_envs=2, steps=steps, seed=8, action_scale=0.3, sensor_noise_std=0.05, episode_duration=10.0)


@pytest.mark.parametrize("randomization", ["scalar", "per-coefficient"])
@pytest.mark.parametrize("fin_scale", [0.8, "array"])
def test_fin_scale_option_as_single_envs(randomization, fin_scale):
    # a fixed fin scale given at reset: every vehicle reset gets it; the info is (N,) when all scales are scalars, else
    # (N, 9, 4) (a scalar one as a constant array)
    scale = np.linspace(0.8, 1.2, 36).reshape(9, 4) if fin_scale == "array" else fin_scale
    kwargs = {"randomization": randomization, "episode_duration": 0.2}
    mask = np.array([True, False, False])  # vehicle 0 reset again with the same option
    runs = []
    for env in (_sync("BAUVDive-v0", 3, **kwargs), gym.make_vec("BAUVDive-v0", num_envs=3, **kwargs)):
        outputs = [env.reset(seed=2, options={"fin_scale": scale}), env.reset(options={"reset_mask": mask, "fin_scale": scale})]
        outputs += [env.step(np.full((3, 1), 0.05, dtype=np.float32)) for _ in range(3)]
        runs.append(outputs)
    for k, (single, vector) in enumerate(zip(*runs)):
        rows = mask if k == 1 else slice(None)  # a masked reset's info: only the vehicles reset (SyncVectorEnv leaves 0 elsewhere)
        _assert_same(single[0], vector[0], f"output {k}: obs")
        _assert_same(single[-1]["fin_scale"][rows], vector[-1]["fin_scale"][rows], f"output {k}: info fin_scale")
        assert vector[-1]["fin_scale"].shape == ((3,) if fin_scale == 0.8 else (3, 9, 4))
    for plant in env.unwrapped.true_plants:
        np.testing.assert_allclose(plant.fins.as_matrix(), env.unwrapped.template.nominal_plant.fins.scaled(scale).as_matrix())


def test_fin_scale_info_mixes_a_drawn_scalar_with_given_arrays():
    # vehicles 1, 2 keep a given (9, 4) scale; vehicle 0 is drawn again (a scalar): the info is then (N, 9, 4), vehicle 0's
    # entry its scalar everywhere; once every vehicle has a scalar again it is (N,)
    scale = np.linspace(0.8, 1.2, 36).reshape(9, 4)
    env = gym.make_vec("BAUVDive-v0", num_envs=3).unwrapped
    env.reset(seed=2, options={"fin_scale": scale})
    _, info = env.reset(options={"reset_mask": np.array([True, False, False])})
    drawn = env._fin_scale[0]
    assert isinstance(drawn, float) and 0.75 <= drawn <= 1.25 and info["fin_scale"].shape == (3, 9, 4)
    np.testing.assert_array_equal(info["fin_scale"][0], np.full((9, 4), drawn))
    np.testing.assert_array_equal(info["fin_scale"][1:], [scale, scale])
    _, info = env.reset(seed=2)
    assert info["fin_scale"].shape == (3,) and info["fin_scale"][0] != drawn


def test_true_disturbances_are_each_vehicles_draw():
    from bauv_gym.envs import BAUVYawEnv

    kwargs = {"disturbance": ALL_FEATURES["disturbance"]}
    env = gym.make_vec("BAUVYaw-v0", num_envs=2, **kwargs).unwrapped
    env.reset(seed=[3, 11])
    for draw, seed in zip(env.true_disturbances, (3, 11)):
        single = BAUVYawEnv(**kwargs)
        single.reset(seed=seed)
        assert draw == single.true_disturbance
    plain = gym.make_vec("BAUVYaw-v0", num_envs=2).unwrapped
    plain.reset(seed=0)
    assert plain.true_disturbances == (None, None)


def test_step_observations_are_float32_in_the_space():
    env = gym.make_vec("BAUVYaw-v0", num_envs=2, observation="state").unwrapped
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.full((2, 1), 0.2))
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    for key in ("time", "fin_scale", "target", "current"):  # SyncVectorEnv's masks: bool arrays
        assert info[f"_{key}"].dtype == np.bool_ and info[f"_{key}"].tolist() == [True, True]
    assert info["clipped_actions"].dtype == np.int64  # a count, as SyncVectorEnv stacks the single envs' ints
    _, info = env.reset(seed=1)
    assert info["_time"].dtype == np.bool_ and info["_target"].dtype == np.bool_ and info["clipped_actions"].dtype == np.int64
    assert reward.dtype == np.float64 and terminated.dtype == np.bool_ and truncated.dtype == np.bool_


def test_a_non_finite_action_names_the_action_limit():
    env = gym.make_vec("BAUVDive-v0", num_envs=2, max_bias_angle=1.0).unwrapped
    env.reset(seed=0)
    actions = np.array([[0.0], [np.inf]])
    with pytest.raises(ValueError) as err:
        env.step(actions)
    assert str(err.value) == f"actions are not finite; the bias angle must lie in [-1.0, 1.0] rad; got {actions!r}"


@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_a_step_that_overflows_inside_ends_the_episode_without_floating_point_warnings(env_id):
    # one RK4 sub-step of 1e100 s from rest: the stages overflow (inf, then inf - inf = nan) inside the step; as compiled
    # code, the numpy path (stepping.batch_step) does so silently, and the vehicle ends with the termination penalty
    # -100 (t_end - t) = 0 (the step ends at t_end) plus the step's capped cost -T_c (100 + 0.01 (beta / beta_max)^2)
    import warnings

    env = gym.make_vec(env_id, num_envs=2, control_period=1e100, substeps=1, episode_duration=1e100).unwrapped
    env.reset(seed=0)
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        obs, reward, terminated, truncated, _ = env.step(np.full((2, 1), 1.0))
    assert terminated.tolist() == [True, True] and not truncated.any() and np.all(np.isfinite(obs))
    beta_max = np.radians(70.0)
    np.testing.assert_allclose(reward, -1e100 * (100.0 + 0.01 * (1.0 / beta_max) ** 2), rtol=1e-12)


def test_no_noise_block_is_drawn_without_noise():
    # without sensor noise or a Gauss-Markov current nothing is drawn per step: after a block's worth of steps the next
    # reset draws what a single env's second reset draws
    from bauv_gym.envs import BAUVDiveEnv

    single, env = BAUVDiveEnv(), gym.make_vec("BAUVDive-v0", num_envs=1).unwrapped
    single.reset(seed=3)
    env.reset(seed=3)
    for _ in range(NOISE_BLOCK_STEPS + 1):
        single.step(np.zeros(1, dtype=np.float32))
        env.step(np.zeros((1, 1)))
    assert env.reset()[1]["target"][0] == single.reset()[1]["target"]
