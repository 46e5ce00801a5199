"""Parity: N single envs (as SyncVectorEnv steps them) == the native vector env, to 1e-12."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import bauv_gym  # noqa: F401  (registration)
from bauv_gym import accel
from bauv_gym.vector import BAUVDiveVectorEnv, BAUVYawVectorEnv
from bauv_gym.sensors import NOISE_BLOCK_STEPS

INFO_KEYS = (
    "time", "reference", "tracking_error", "bias_angle", "fin_scale", "fin_force", "fin_moment", "clipped_actions", "target",
    "applied_bias_angle", "true_output", "disturbance_force", "disturbance_moment", "current",
)  # fmt: skip


def _sync(env_id: str, num_envs: int, **kwargs):
    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="sync", **kwargs)


def _assert_same(a, b, what: str) -> None:
    np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=0, atol=1e-12, err_msg=what)


def _run_both(env_id: str, num_envs: int, steps: int, seed: int, action_scale: float = 1.4, **kwargs):
    sync = _sync(env_id, num_envs, **kwargs)
    native = gym.make_vec(env_id, num_envs=num_envs, **kwargs)
    assert isinstance(native.unwrapped, (BAUVDiveVectorEnv, BAUVYawVectorEnv))
    rng = np.random.default_rng(seed)
    obs_s, info_s = sync.reset(seed=seed)
    obs_n, info_n = native.reset(seed=seed)
    _assert_same(obs_s, obs_n, "reset obs")
    for key in INFO_KEYS:
        _assert_same(info_s[key], info_n[key], f"reset info {key}")
    ends = 0
    for step in range(steps):
        if step == steps // 2:  # desynchronise the vehicles' clocks: reset one of them mid-episode
            mask = np.zeros(num_envs, dtype=bool)
            mask[num_envs // 2] = True
            obs_s, info_s = sync.reset(options={"reset_mask": mask})
            obs_n, info_n = native.reset(options={"reset_mask": mask})
            _assert_same(obs_s, obs_n, "masked reset obs")
            for key in INFO_KEYS:
                _assert_same(info_s[key][mask], info_n[key][mask], f"masked reset info {key}")
        actions = rng.uniform(-action_scale, action_scale, size=(num_envs, 1)).astype(np.float32)
        out_s, out_n = sync.step(actions), native.step(actions)
        for name, a, b in zip(("obs", "reward", "terminated", "truncated"), out_s[:4], out_n[:4]):
            _assert_same(a, b, f"step {step} {name}")
        for key in INFO_KEYS:
            _assert_same(out_s[4][key], out_n[4][key], f"step {step} info {key}")
            np.testing.assert_array_equal(out_s[4][f"_{key}"], out_n[4][f"_{key}"])
        ends += int(np.sum(out_n[2] | out_n[3]))
    sync.close()
    native.close()
    return ends


@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_parity_with_autoreset(env_id):
    # Short episodes so that truncation and NEXT_STEP autoreset happen inside the test.
    ends = _run_both(env_id, num_envs=5, steps=120, seed=11, episode_duration=0.3)
    assert ends >= 5


@pytest.mark.parametrize(
    "kwargs",
    [
        {"observation": "state", "randomization": "per-coefficient", "episode_duration": 0.25},
        {"control_period": 0.011, "reference": "sinusoidal", "episode_duration": 0.2},  # period does not divide the fin period
        {"model": "linear", "observation": "state", "episode_duration": 0.25},
        {"model": "linear", "control_period": 0.011, "episode_duration": 0.2},
    ],
)
@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_parity_options(env_id, kwargs):
    _run_both(env_id, num_envs=3, steps=50, seed=3, **kwargs)


ALL_FEATURES = {  # every realism feature on, with ranges drawn per episode
    "actuator_delay_steps": 3,
    "actuator_rate_limit": 4.0,
    "actuator_time_constant": 0.05,
    "disturbance": {
        "force": (-2.0, 2.0),
        "moment": (-0.2, 0.2),
        "wave": {"force": (0.0, 5.0), "moment": (0.0, 0.5), "frequency": (0.5, 9.0), "phase": (-3.0, 3.0)},
        "current": {"speed": (-0.05, 0.05), "std": 0.02, "time_constant": 3.0},
    },
    "sensor_bias_std": 0.01,
}


@pytest.mark.parametrize(
    "kwargs",
    [
        # episodes of 2.5 s = 320 steps: past one noise block (256 steps) and through autoresets
        {"realism": "realistic", "observation": "state", "randomization": "per-coefficient", "episode_duration": 2.5},
        {"realism": "realistic", "episode_duration": 2.5},
        {**ALL_FEATURES, "control_period": 0.011, "reference": "sinusoidal", "episode_duration": 1.0},
        {"model": "linear", "actuator_delay_steps": 2, "sensor_noise_std": 0.02, "initial_state_range": [0.01] * 4, "episode_duration": 1.0},
    ],
)
@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_parity_realism(env_id, kwargs):
    if "initial_state_range" in kwargs and "Yaw" in env_id:
        kwargs = {**kwargs, "initial_state_range": [0.01] * 5}
    ends = _run_both(env_id, num_envs=3, steps=700, seed=5, action_scale=0.5, **kwargs)
    assert ends >= 3


def test_parity_through_termination():
    # Yaw bias at the limit spins the vehicle past |psi| = 2 pi: the envelope ends episodes.
    ends = _run_both("BAUVYaw-v0", num_envs=3, steps=200, seed=5, action_scale=3.0, max_bias_angle=1.2, d_cg=0.3)
    native = gym.make_vec("BAUVYaw-v0", num_envs=2, max_bias_angle=1.2, d_cg=0.3)
    native.reset(seed=0)
    terminated_any = False
    for _ in range(400):
        _, reward, terminated, _, _ = native.step(np.full((2, 1), 1.2, dtype=np.float32))
        terminated_any |= bool(terminated.any())
    assert ends >= 1 and terminated_any


def test_metadata_spaces_and_default_entry_point():
    env = gym.make_vec("BAUVDive-v0", num_envs=4)
    assert isinstance(env.unwrapped, BAUVDiveVectorEnv)
    assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert env.observation_space.shape == (4, 5) and env.action_space.shape == (4, 1)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert reward.shape == (4,) and terminated.dtype == np.bool_ and info["_time"].all()


def test_each_env_draws_its_own_episode():
    env = gym.make_vec("BAUVDive-v0", num_envs=6)
    _, info = env.reset(seed=0)
    assert len(set(np.round(info["target"], 12))) == 6 and len(set(np.round(info["fin_scale"], 12))) == 6


def test_reset_mask_resets_only_masked_envs():
    env = gym.make_vec("BAUVDive-v0", num_envs=3).unwrapped
    env.reset(seed=1)
    for _ in range(10):
        env.step(np.full((3, 1), 0.3))
    before = env.state
    env.reset(options={"reset_mask": np.array([False, True, False])})
    after = env.state
    np.testing.assert_array_equal(after[[0, 2]], before[[0, 2]])
    np.testing.assert_array_equal(after[1], 0.0)
    assert list(env.time) == [10 * env.template.control_period, 0.0, 10 * env.template.control_period]


def test_invalid_actions_raise():
    env = gym.make_vec("BAUVDive-v0", num_envs=2)
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(np.array([[np.nan], [0.0]]))
    with pytest.raises(ValueError):
        gym.make_vec("BAUVDive-v0", num_envs=0)


@pytest.mark.skipif(not accel.JIT_ENABLED, reason="numba not installed or disabled: only the numpy path exists")
@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {**ALL_FEATURES, "observation": "state", "randomization": "per-coefficient", "episode_duration": 0.5},
        {**ALL_FEATURES, "control_period": 0.011, "reference": "sinusoidal", "episode_duration": 0.4},
        {"model": "linear", "actuator_delay_steps": 2, "sensor_noise_std": 0.02, "episode_duration": 0.4},
        {"model": "linear", "control_period": 0.011, "episode_duration": 0.3},
    ],
)
@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_compiled_step_equals_numpy_step(env_id, kwargs):
    """The fused prange kernel (stepping.vector_step) == stepping.batch_step on arrays, and the single env's compiled step ==
    its numpy path, all realism features on, through autoresets and a termination-prone action range."""
    envs = {}
    for jit in (True, False):
        vector = gym.make_vec(env_id, num_envs=4, **kwargs).unwrapped
        single = gym.make(env_id, **kwargs).unwrapped
        if not jit:
            vector._step_kernel = accel.vector_step_kernel(vector.template.spec_plane.derivatives, jit=False)
            single._use_kernels(jit=False)
        envs[jit] = (vector, single)
    rng = np.random.default_rng(4)
    outs = {jit: [envs[jit][0].reset(seed=7)[0], envs[jit][1].reset(seed=7)[0]] for jit in envs}
    for step in range(160):
        actions = rng.uniform(-1.3, 1.3, size=(4, 1))
        for jit, (vector, single) in envs.items():
            obs, reward, terminated, truncated, info = vector.step(actions)
            outs[jit] = [obs, reward, terminated, truncated, info["fin_force"], info["applied_bias_angle"], info["disturbance_force"], vector.state]
            s_obs, s_reward, s_term, s_trunc, s_info = single.step(actions[0])
            outs[jit] += [s_obs, s_reward, s_term, s_trunc, s_info["fin_force"], s_info["applied_bias_angle"], single.state]
            if s_term or s_trunc:
                single.reset()
        for a, b in zip(outs[True], outs[False]):
            _assert_same(a, b, f"step {step}")


def test_works_without_numba():
    """The package imports and steps with numba absent (import blocked) and with the jit disabled."""
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "import numpy as np, gymnasium as gym, bauv_gym\n"
        "from bauv_gym import accel\n"
        "assert accel.numba is None and not accel.JIT_ENABLED\n"
        "e = gym.make('BAUVDive-v0'); e.reset(seed=0); r = [e.step(np.array([0.2], np.float32))[1] for _ in range(20)]\n"
        "v = gym.make_vec('BAUVYaw-v0', num_envs=3); v.reset(seed=0); v.step(np.zeros((3, 1)))\n"
        "print(repr(sum(r)))\n"
    )
    env = dict(os.environ)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env, check=True).stdout
    disabled = subprocess.run(
        [sys.executable, "-c", code.replace("sys.modules['numba'] = None", "pass").replace("accel.numba is None and ", "")],
        capture_output=True, text=True, timeout=120, env=dict(env, BAUV_GYM_DISABLE_JIT="1"), check=True,
    ).stdout
    e = gym.make("BAUVDive-v0")
    e.reset(seed=0)
    expected = sum(e.step(np.array([0.2], np.float32))[1] for _ in range(20))
    assert abs(float(out) - expected) < 1e-12 and abs(float(disabled) - expected) < 1e-12


@pytest.mark.parametrize("randomization", ["scalar", "per-coefficient"])
@pytest.mark.parametrize("fin_scale", [0.8, "array"])
def test_parity_fin_scale_option(randomization, fin_scale):
    """A fixed fin scale, scalar or per-coefficient, in either randomisation mode (as the single env)."""
    scale = np.linspace(0.8, 1.2, 36).reshape(9, 4) if fin_scale == "array" else fin_scale
    kwargs = {"randomization": randomization, "episode_duration": 0.2}
    sync, native = _sync("BAUVDive-v0", 3, **kwargs), gym.make_vec("BAUVDive-v0", num_envs=3, **kwargs)
    out_s = sync.reset(seed=2, options={"fin_scale": scale})
    out_n = native.reset(seed=2, options={"fin_scale": scale})
    _assert_same(out_s[0], out_n[0], "reset obs")
    _assert_same(out_s[1]["fin_scale"], out_n[1]["fin_scale"], "reset fin_scale")
    for _ in range(10):
        actions = np.full((3, 1), 0.05, dtype=np.float32)
        step_s, step_n = sync.step(actions), native.step(actions)
        _assert_same(step_s[0], step_n[0], "obs")
        _assert_same(step_s[4]["fin_scale"], step_n[4]["fin_scale"], "info fin_scale")
    sync.close()
    native.close()


@pytest.mark.slow
@pytest.mark.skipif(not accel.JIT_ENABLED, reason="numba not installed or disabled: only the numpy path exists")
def test_threads_give_the_same_numbers():
    """The prange kernel on every thread == the same kernel on one thread (numba.set_num_threads, as NUMBA_NUM_THREADS=1), bit for bit."""
    import numba

    n = accel.PARALLEL_MIN_VEHICLES  # large enough for the parallel kernel
    actions = np.random.default_rng(0).uniform(-0.5, 0.5, size=(20, n, 1))
    runs = []
    before = numba.get_num_threads()
    try:
        for threads in (numba.config.NUMBA_NUM_THREADS, 1):
            numba.set_num_threads(threads)
            env = gym.make_vec("BAUVDive-v0", num_envs=n, realism="realistic")
            obs, _ = env.reset(seed=1)
            rows = [obs]
            for a in actions:
                obs, reward, terminated, truncated, _ = env.step(a)
                rows += [obs, reward]
            runs.append(rows)
    finally:
        numba.set_num_threads(before)
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)


def test_vector_env_pickles_and_continues_identically():
    env = gym.make_vec("BAUVYaw-v0", num_envs=3, realism="realistic").unwrapped
    env.reset(seed=3)
    for _ in range(5):
        env.step(np.full((3, 1), 0.02))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(5):
        a, b = env.step(np.full((3, 1), 0.01)), clone.step(np.full((3, 1), 0.01))
        for x, y in zip(a[:4], b[:4]):
            np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_hold_of_fins_equals_the_direct_exponential(env_id):
    """model="linear" resets sum envs.linear_hold_map's unit holds (no exponential); equal to envs.linear_hold per fin set."""
    from bauv_gym.envs import hold_of_fins, linear_hold, linear_hold_map

    env = gym.make(env_id, model="linear").unwrapped
    plant, period = env.nominal_plant, env.control_period
    fins = plant.fins.as_matrix() * np.random.default_rng(5).uniform(0.7, 1.3, size=(3, 9, 4))  # per-coefficient, a batch of 3
    direct, summed = linear_hold(plant, fins, period), hold_of_fins(linear_hold_map(plant, period), fins)
    for a, b in zip(direct, summed):
        np.testing.assert_allclose(np.broadcast_to(b, a.shape), a, rtol=1e-11, atol=1e-13 * np.abs(a).max())


# ----- batched reset draws (realism.Generators) and the linear plant update alone -----
@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        ("BAUVDive-v0", {"realism": "realistic", "observation": "state"}),
        ("BAUVYaw-v0", {"realism": "realistic", "randomization": "per-coefficient"}),
        ("BAUVDive-v0", {**ALL_FEATURES, "initial_state_range": [0.01] * 4, "control_period": 0.011}),
        ("BAUVYaw-v0", {"disturbance": {"force": 1.0, "current": {"speed": 0.1}}, "sensor_bias_std": 0.01}),  # nothing drawn for it
        ("BAUVDive-v0", {"model": "linear", "actuator_delay_steps": 2, "sensor_noise_std": 0.02, "initial_state_range": [0.01] * 4}),
        ("BAUVYaw-v0", {"model": "linear", "control_period": 0.011, "randomization": "per-coefficient"}),
        ("BAUVDive-v0", {}),
    ],
)
def test_a_batched_reset_draws_what_each_single_reset_draws(env_id, kwargs):
    """BAUVEnv._draw_episodes on a Generators of k generators == k single draws (one generator each), bit for bit, and
    every generator is left in the same state."""
    from bauv_gym.realism import Generators

    env = gym.make(env_id, **kwargs).unwrapped
    seeds = [3, 17, 99]
    batch = env._draw_episodes(Generators([np.random.default_rng(s) for s in seeds]), {})
    for i, seed in enumerate(seeds):
        rng = np.random.default_rng(seed)
        single = env._draw_episodes(Generators([rng]), {}).vehicle(0, env.nominal_plant)
        mine = batch.vehicle(i, env.nominal_plant)
        assert mine.target == single.target and mine.true_plant == single.true_plant
        np.testing.assert_array_equal(mine.fin_scale, single.fin_scale)
        np.testing.assert_array_equal(mine.loads, single.loads)
        np.testing.assert_array_equal(mine.initial_state, single.initial_state)
        assert mine.realism.disturbance == single.realism.disturbance
        np.testing.assert_array_equal(mine.realism.sensor_bias, single.realism.sensor_bias)
        if single.realism.noise is None:
            assert mine.realism.noise is None
        else:
            np.testing.assert_array_equal(mine.realism.noise, single.realism.noise)
        if single.linear_tables is not None:
            for a, b in zip(mine.linear_tables[0], single.linear_tables[0]):
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-15 * np.abs(b).max())
    states = [np.random.default_rng(s) for s in seeds]
    env._draw_episodes(Generators(states), {})
    for seed, g in zip(seeds, states):
        alone = np.random.default_rng(seed)
        env._draw_episodes(Generators([alone]), {})
        assert g.random() == alone.random()  # the batch consumed each stream exactly as one reset does


def test_generators_draw_as_numpy_generators_do():
    """Generators.uniform is Generator.uniform bit for bit (scalars, arrays of bounds, sizes); standard_normal stacks."""
    from bauv_gym.realism import Generators

    low, high = np.array([-1.0, 0.0, -0.02, 3.0]), np.array([1.0, 10.0, 0.02, 3.5])
    for seed in range(50):
        batch = Generators([np.random.default_rng(seed), np.random.default_rng(seed + 1000)])
        alone = [np.random.default_rng(seed), np.random.default_rng(seed + 1000)]
        for args in ((-np.pi, np.pi, None), (low, high, None), (0.7, 1.3, (9, 4)), (low, high, (2, 4))):
            np.testing.assert_array_equal(batch.uniform(*args), np.array([g.uniform(*args) for g in alone]))
        np.testing.assert_array_equal(batch.standard_normal((256, 5)), np.array([g.standard_normal((256, 5)) for g in alone]))
    assert len(batch) == 2


@pytest.mark.parametrize("bad", [[], [0], [np.random.default_rng(0), None], "rng"])
def test_generators_refuse_what_is_not_a_list_of_generators(bad):
    from bauv_gym.realism import Generators

    with pytest.raises(ValueError, match="Generators needs one or more numpy Generators"):
        Generators(bad)


def test_draw_values_broadcast_the_fixed_parts():
    from bauv_gym.disturbances import LOAD_FIELDS, DisturbanceDraw, draw_values, load_parameters

    assert DisturbanceDraw._fields[: len(LOAD_FIELDS)] == LOAD_FIELDS  # load_parameters reads the first fields
    draw = DisturbanceDraw(1.0, np.array([2.0, 3.0]), 0.0, 0.0, 5.0, np.array([0.1, 0.2]), 0.0, 0.0)
    np.testing.assert_array_equal(draw_values(draw, 2)[:, 1], [1.0, 3.0, 0.0, 0.0, 5.0, 0.2, 0.0, 0.0])
    np.testing.assert_array_equal(load_parameters(DisturbanceDraw(*range(8))), np.arange(6.0))


@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
@pytest.mark.parametrize("jit", [True, False])
def test_vector_hold_update_is_the_exact_hold_of_every_vehicle(env_id, jit):
    """stepping.vector_hold_update (compiled and not) == A_d x + B_d beta + D_d per vehicle, at the given phase column."""
    if jit and not accel.JIT_ENABLED:
        pytest.skip("numba not installed or disabled")
    env = gym.make_vec(env_id, num_envs=5, model="linear", randomization="per-coefficient").unwrapped
    env.reset(seed=1)
    x0 = np.random.default_rng(2).normal(size=env._x.shape) * 0.1
    beta, column = np.linspace(-0.3, 0.3, 5), 3
    x = x0.copy()
    accel.hold_update_kernel(jit)(x, env._A_d, env._B_table, env._D_table, column, beta, *env._scratch[1:])
    expected = env._A_d @ x0 + env._B_table[column].T * beta + env._D_table[column].T
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-12)
    assert np.abs(env._D_table[column]).max() > 0 and len({env._B_table[column, i].tobytes() for i in range(5)}) == 5


@pytest.mark.parametrize("seed", [42, [7, None, 9]])
def test_np_random_seed_after_a_seeded_reset_is_sync_vector_envs(seed):
    native, sync = gym.make_vec("BAUVDive-v0", num_envs=3), _sync("BAUVDive-v0", 3)
    native.reset(seed=seed)
    sync.reset(seed=seed)
    if seed == 42:
        assert native.np_random_seed == sync.np_random_seed == (42, 43, 44)
    else:  # an unseeded vehicle draws its seed (as the single env): only the seeded ones are known
        got, expected = native.np_random_seed, sync.np_random_seed
        assert isinstance(got, tuple) and len(got) == 3 and (got[0], got[2]) == (expected[0], expected[2]) == (7, 9)
        assert isinstance(got[1], int) and got[1] >= 0
    native.reset()  # unseeded: each vehicle keeps its generator, and so its seed
    sync.reset()
    assert native.np_random_seed[0] == sync.np_random_seed[0] == (42 if seed == 42 else 7)


@pytest.mark.parametrize("num_envs", [2**40, 2**20 + 1])
def test_num_envs_past_the_memory_bound_is_refused_before_any_allocation(num_envs):
    from bauv_gym.vector import MAX_NUM_ENVS

    assert MAX_NUM_ENVS == 2**20
    with pytest.raises(ValueError, match=rf"num_envs={num_envs} is not valid; it must be an integer in \[1, 1048576\] \(memory"):
        gym.make_vec("BAUVDive-v0", num_envs=num_envs)


# ----- the bookkeeping against N single envs on few-step runs (the numpy kernels, no compile), the argument checks' -----
# exact messages, the seed forms and the reset masks, which the long parity runs above do not see
DT = 1.0 / 128.0  # s: the default control period (8 Hz fins, 16 steps a fin period)


# ----- argument checks: the exact messages -----
@pytest.mark.parametrize("num_envs", [0, 1.5, -2])
@pytest.mark.usefixtures("numpy_kernels")
def test_num_envs_must_be_an_integer_at_least_one(num_envs):
    with pytest.raises(ValueError) as err:
        gym.make_vec("BAUVDive-v0", num_envs=num_envs, vectorization_mode="vector_entry_point")
    assert str(err.value) == f"num_envs={num_envs!r} is not valid; it must be an integer >= 1"


@pytest.mark.usefixtures("numpy_kernels")
def test_one_vehicle_and_a_float_integer_count():
    # num_envs=1 is the smallest; 2.0 is an integer count and gives 2 vehicles
    from bauv_gym.vector import BAUVDiveVectorEnv

    assert BAUVDiveVectorEnv().num_envs == 1 and BAUVDiveVectorEnv(num_envs=1).observation_space.shape == (1, 5)
    env = BAUVDiveVectorEnv(num_envs=2.0)
    assert env.num_envs == 2 and env.observation_space.shape == (2, 5) and env.action_space.shape == (2, 1)
    assert env.render_mode is None and env.single_observation_space == env.template.observation_space


@pytest.mark.usefixtures("numpy_kernels")
def test_render_mode_is_refused_and_none_is_taken():
    from bauv_gym.vector import BAUVYawVectorEnv

    with pytest.raises(ValueError) as err:
        BAUVYawVectorEnv(num_envs=2, render_mode="rgb_array")
    assert str(err.value) == "the vector env does not render; make single envs with render_mode='rgb_array'"
    assert BAUVYawVectorEnv(num_envs=2, render_mode=None).template.render_mode is None


@pytest.mark.usefixtures("numpy_kernels")
def test_step_before_reset_is_refused():
    env = gym.make_vec("BAUVDive-v0", num_envs=2).unwrapped
    with pytest.raises(RuntimeError) as err:
        env.step(np.zeros((2, 1)))
    assert str(err.value) == "call reset() before step()"


@pytest.mark.parametrize("seed", [-1, True, 1.0, "3", [0, -1], [0, True], [0, 1.0]])
@pytest.mark.usefixtures("numpy_kernels")
def test_bad_seeds_are_refused(seed):
    env = gym.make_vec("BAUVDive-v0", num_envs=2).unwrapped
    with pytest.raises(ValueError) as err:
        env.reset(seed=seed)
    assert str(err.value) == f"seed={seed!r} is not valid; give None, an integer >= 0 or a list of 2 of them (or None)"


@pytest.mark.parametrize("seed", [[0], [0, 1, 2]])
@pytest.mark.usefixtures("numpy_kernels")
def test_a_seed_list_of_the_wrong_length_is_refused(seed):
    env = gym.make_vec("BAUVDive-v0", num_envs=2).unwrapped
    with pytest.raises(ValueError) as err:
        env.reset(seed=seed)
    assert str(err.value) == f"seed list has {len(seed)} entries; expected num_envs=2"


@pytest.mark.usefixtures("numpy_kernels")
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
@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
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
@pytest.mark.usefixtures("numpy_kernels")
def test_parity_over_a_few_steps(env_id, kwargs):
    assert _run_both(env_id, num_envs=3, steps=9, seed=4, action_scale=0.8, **kwargs) >= 3


@pytest.mark.usefixtures("numpy_kernels")
def test_parity_past_the_end_of_a_noise_block():
    # sensor noise: each vehicle draws a new block of NOISE_BLOCK_STEPS normal draws when its block is used up, and observes
    # from it at once; the vehicle reset half way through (step 130) is on another block clock
    steps = NOISE_BLOCK_STEPS + 4
    _run_both("BAUVDive-v0", num_envs=2, steps=steps, seed=8, action_scale=0.3, sensor_noise_std=0.05, episode_duration=10.0)


@pytest.mark.parametrize("randomization", ["scalar", "per-coefficient"])
@pytest.mark.parametrize("fin_scale", [0.8, "array"])
@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
def test_a_non_finite_action_names_the_action_limit():
    env = gym.make_vec("BAUVDive-v0", num_envs=2, max_bias_angle=1.0).unwrapped
    env.reset(seed=0)
    actions = np.array([[0.0], [np.inf]])
    with pytest.raises(ValueError) as err:
        env.step(actions)
    assert str(err.value) == f"actions are not finite; the bias angle must lie in [-1.0, 1.0] rad; got {actions!r}"


@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
@pytest.mark.usefixtures("numpy_kernels")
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


@pytest.mark.usefixtures("numpy_kernels")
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


# ----- the vector env's messages and warnings name plain numbers, as the single env's -----
def _warnings_of(reset):
    import warnings

    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        reset()
    return [str(w.message) for w in record]


@pytest.mark.usefixtures("numpy_kernels")
def test_the_vector_env_names_a_plain_number_too():
    env = BAUVDiveVectorEnv(num_envs=2)
    with pytest.raises(ValueError) as err:
        env.reset(seed=0, options={"target": np.float64(-101.0)})
    assert str(err.value) == "target: z=-101.0 leaves the safe envelope |z| <= 100.0"


@pytest.mark.usefixtures("numpy_kernels")
def test_the_vector_env_warns_for_its_largest_target():
    # seed 1: targets (0.236, -4.77, -8.29) m; seed 3: (-8.29, 8.86, 6.10) m: the warning names the largest |target|
    for seed, named in ((1, "-8.28702"), (3, "8.86112")):
        env = BAUVDiveVectorEnv(num_envs=3, target_range=(-10.0, 10.0))
        messages = _warnings_of(lambda env=env, seed=seed: env.reset(seed=seed))
        assert len(messages) == 1 and messages[0].startswith(f"the filter reference to {named} m asks for a depth rate")


# ----- bad actions, seeds and options are refused -----
@pytest.mark.parametrize("action", [0.1, np.zeros((4, 2)), np.zeros(3), np.array(["a"] * 8), np.zeros(8, dtype=complex), np.zeros(8, dtype=bool)])
def test_vector_actions_must_be_one_real_angle_per_env(action):
    env = gym.make_vec("BAUVDive-v0", num_envs=8)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        env.step(action)


@pytest.mark.parametrize("seed", [1.5, "3", [0, 1], -1, True, [0, "1", 2]])
def test_vector_seeds_must_be_integers(seed):
    env = gym.make_vec("BAUVDive-v0", num_envs=3)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=seed)


def test_vector_options_must_be_a_dict():
    env = gym.make_vec("BAUVDive-v0", num_envs=3)
    with pytest.raises(ValueError, match="options"):
        env.reset(seed=0, options="target")
