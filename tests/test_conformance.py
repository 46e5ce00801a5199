"""Conformance with Gymnasium's generic env and vector-env tests and with stable-baselines3's VecEnv tests.

Modelled on Gymnasium's tests/envs/test_envs.py (check_env, the passive checker, determinism rollouts, pickling) and
tests/vector/test_vector_env.py (vector env == SyncVectorEnv, seeding, partial resets, final observations and info
masks), and on stable-baselines3's tests/test_vec_envs.py and tests/test_vec_normalize.py (terminal observations,
custom calls, seeding, VecNormalize, VecFrameStack, VecMonitor), run over every registered id and compared against
SyncVectorEnv / DummyVecEnv. Each deliberate difference is a pytest.skip with its reason (docs/testing.md lists them).
"""

from __future__ import annotations

import copy
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import bauv_gym  # noqa: F401  (registration)

ALL_IDS = tuple(sorted(env_id for env_id in gym.registry if env_id.startswith("BAUV")))
RAW_IDS = tuple(i for i in ALL_IDS if gym.spec(i).vector_entry_point is not None)
VIEW_IDS = tuple(i for i in ALL_IDS if i not in RAW_IDS)  # RL and residual views: the SB3 VecEnv's ids
SHORT = {"episode_duration": 1.0}
N_ENVS = 3
SEED, NUM_STEPS = 0, 50  # Gymnasium's test_env_determinism_rollout

# the checker's advice on the raw envs' (unnormalised, radian) action box, and its note that an RL view is a wrapper
CHECK_ENV_IGNORE = ("Box action spaces", "is different from the unwrapped version")


def _make(env_id, **kwargs):
    return gym.make(env_id, **{**SHORT, **kwargs})


# ----- Gymnasium: tests/envs/test_envs.py -----------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_check_env_with_its_render_check(env_id):
    """gymnasium.utils.env_checker.check_env, render check included (render_mode="rgb_array"), no other warnings."""
    env = _make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped if env_id in RAW_IDS else env)
    unexpected = [str(w.message) for w in caught if not any(text in str(w.message) for text in CHECK_ENV_IGNORE)]
    assert unexpected == []
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    env.close()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_passive_env_checker_raises_no_warning(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = _make(env_id)
        env.reset()
        env.step(env.action_space.sample())
        env.close()
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_env_determinism_rollout(env_id):
    """Two envs seeded alike: equal observations, rewards, flags and infos (exact), observations in the space."""
    short = {"episode_duration": 0.25} if env_id in RAW_IDS else {}  # 32 control steps: an end within the 50
    env_1, env_2 = (_make(env_id, disable_env_checker=True, **short) for _ in range(2))
    assert data_equivalence(env_1.reset(seed=SEED), env_2.reset(seed=SEED), exact=True)
    env_1.action_space.seed(SEED)
    ends = 0
    for step in range(NUM_STEPS):
        action = env_1.action_space.sample()
        out_1, out_2 = env_1.step(action), env_2.step(action)
        assert data_equivalence(out_1, out_2, exact=True), step
        assert env_1.observation_space.contains(out_1[0])
        if out_1[2] or out_1[3]:
            ends += 1
            env_1.reset(seed=SEED)
            env_2.reset(seed=SEED)
    assert ends >= 1  # the rollout crossed an episode end (1 s episodes)


def test_determinism_rollout_check_can_fail():
    """Negative control: data_equivalence(exact=True) tells two seeds' rollouts apart."""
    env_1, env_2 = _make("BAUVYaw-v0"), _make("BAUVYaw-v0")
    assert not data_equivalence(env_1.reset(seed=1), env_2.reset(seed=2), exact=True)


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_pickle_env(env_id):
    """Gymnasium's test_pickle_env, and a copy (pickle and deepcopy) taken mid-episode continues as the original."""
    env = _make(env_id)
    action = env.action_space.sample()
    env_reset, env_step = env.reset(seed=123), env.step(action)
    pickled = pickle.loads(pickle.dumps(env))
    assert data_equivalence(env_reset, pickled.reset(seed=123))
    assert data_equivalence(env_step, pickled.step(action))
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        for _ in range(5):
            a = env.action_space.sample()
            out, clone_out = env.step(a), clone.step(a)
            assert data_equivalence(out, clone_out, exact=True)
            if out[2] or out[3]:
                break
        env.reset(seed=123)
        env.step(action)


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_spaces_and_seeded_reset_options(env_id):
    env = _make(env_id)
    assert isinstance(env.action_space, gym.spaces.Box) and env.action_space.shape == (1,)
    assert env.action_space.dtype == env.observation_space.dtype == np.float32
    obs, info = env.reset(seed=5, options={"target": 0.1})
    assert obs in env.observation_space and info["target"] == 0.1
    assert env.unwrapped.np_random_seed == 5
    env.reset()  # seed=None keeps the generator: its seed stays
    assert env.unwrapped.np_random_seed == 5


# ----- Gymnasium: tests/vector -------------------------------------------------------------------------------------
def _vector_pair(env_id, num_envs=N_ENVS, **kwargs):
    kwargs = {**SHORT, **kwargs}
    native = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="sync", **kwargs)
    return native, sync


@pytest.mark.parametrize("env_id", RAW_IDS)
def test_vector_env_equal(env_id):
    """Gymnasium's test_vector_env_equal (async vs sync there): the native vector env vs SyncVectorEnv, autoresets included."""
    native, sync = _vector_pair(env_id, episode_duration=0.2)
    assert native.num_envs == sync.num_envs
    assert native.observation_space == sync.observation_space
    assert native.single_observation_space == sync.single_observation_space
    assert native.action_space == sync.action_space
    assert native.single_action_space == sync.single_action_space
    assert native.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert data_equivalence(native.reset(seed=0), sync.reset(seed=0))
    native.action_space.seed(0)
    ends = 0
    for _ in range(100):
        actions = native.action_space.sample()
        assert actions in sync.action_space
        out_n, out_s = native.step(actions), sync.step(actions)
        for a, b in zip(out_n[:4], out_s[:4]):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
        assert data_equivalence(out_n[4], out_s[4])  # the info dicts, `_key` masks included
        ends += int(np.sum(out_n[2] | out_n[3]))
    assert ends >= N_ENVS
    native.close()
    sync.close()


def test_vector_env_comparison_can_fail():
    native, sync = _vector_pair("BAUVDive-v0")
    assert not data_equivalence(native.reset(seed=0), sync.reset(seed=1))


@pytest.mark.parametrize("env_id", RAW_IDS)
def test_final_obs_and_autoreset(env_id):
    """NEXT_STEP autoreset (Gymnasium's test_final_obs_info): the step after an episode ends returns the first observation
    of the next episode, reward 0, not terminated or truncated, and its info is the reset info."""
    native, sync = _vector_pair(env_id, num_envs=1, episode_duration=0.05)
    steps = native.unwrapped.template.max_episode_steps
    for venv in (native, sync):
        venv.reset(seed=3)
        for _ in range(steps - 1):
            assert not np.any(venv.step(np.zeros((1, 1), np.float32))[3])
        _, _, _, truncated, _ = venv.step(np.zeros((1, 1), np.float32))
        assert truncated[0]
        obs, reward, terminated, truncated, info = venv.step(np.full((1, 1), 0.5, np.float32))  # the action is ignored
        assert reward[0] == 0.0 and not terminated[0] and not truncated[0]
        assert info["time"][0] == 0.0 and info["bias_angle"][0] == 0.0 and info["_time"][0]
        first_of_seed_4 = gym.make(env_id, **{**SHORT, "episode_duration": 0.05}).reset(seed=3)[0]
        assert obs.shape == (1,) + first_of_seed_4.shape


@pytest.mark.parametrize("env_id", RAW_IDS)
def test_random_seeding_basics(env_id):
    native, sync = _vector_pair(env_id)
    for venv in (native, sync):
        venv.reset(seed=42)
        assert venv.np_random_seed == (42, 43, 44)
        venv.reset(seed=None)  # resetting with seed=None keeps the seeds
        assert venv.np_random_seed == (42, 43, 44)
    unseeded, _ = _vector_pair(env_id)
    assert len(set(unseeded.np_random_seed)) == N_ENVS


@pytest.mark.parametrize("env_id", RAW_IDS)
def test_partial_reset_and_info_masks(env_id):
    """Gymnasium's test_partial_reset with NEXT_STEP autoreset (Gymnasium runs it with autoreset DISABLED): a masked reset
    resets the masked vehicles only, and the infos' `_key` masks mark them, as SyncVectorEnv's."""
    native, sync = _vector_pair(env_id)
    results = []
    for venv in (native, sync):
        reset_obs, _ = venv.reset(seed=[0, 1, 2])
        venv.action_space.seed(123)
        for _ in range(3):
            step_obs, *_ = venv.step(venv.action_space.sample())
        mask = np.array([True, True, False])
        mask_obs, mask_info = venv.reset(seed=[0, 1, 0], options={"reset_mask": mask})
        assert np.all(mask_obs[:2] == reset_obs[:2]) and np.all(mask_obs[2] == step_obs[2])
        assert all(np.array_equal(mask_info[k], mask) for k in mask_info if k.startswith("_"))
        results.append((mask_obs, mask_info))
    assert data_equivalence(results[0][0], results[1][0])
    assert set(results[0][1]) == set(results[1][1])
    for key, value in results[1][1].items():  # the reset vehicles' entries (SyncVectorEnv leaves the others at 0)
        mask = results[1][1][key if key.startswith("_") else f"_{key}"]
        np.testing.assert_allclose(np.asarray(results[0][1][key])[mask], np.asarray(value)[mask], rtol=0, atol=1e-12)


@pytest.mark.parametrize("env_id", RAW_IDS)
def test_partial_reset_failure(env_id):
    """A bad reset mask is refused with a ValueError, as SyncVectorEnv refuses it."""
    native, _ = _vector_pair(env_id)
    native.reset(options={"reset_mask": np.array([True, True, True])})
    for bad in (np.array([True]), np.array([True, True, False, False]), np.array([[True, True, True]]),
                np.array([False, False, False])):
        with pytest.raises(ValueError, match="reset_mask"):
            native.reset(options={"reset_mask": bad})


def test_partial_reset_error_messages():
    pytest.skip("deliberate difference: the native vector env's reset-mask ValueError has its own text "
                "(\"options['reset_mask'] must be a bool array of shape (N,) with a True entry\"), not SyncVectorEnv's")


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_other_autoreset_modes(mode):
    pytest.skip(f"deliberate difference: the native vector env autoresets in NEXT_STEP mode only (Gymnasium's default); "
                f"{mode.name} is SyncVectorEnv(autoreset_mode=...) over single envs")


def test_vector_render():
    native, _ = _vector_pair("BAUVDive-v0")
    assert native.render_mode is None
    with pytest.raises(ValueError, match="does not render"):
        gym.make_vec("BAUVDive-v0", num_envs=2, render_mode="rgb_array")
    pytest.skip("deliberate difference: the native vector env does not render (refused with a ValueError); "
                "SyncVectorEnv over single envs made with render_mode='rgb_array' does")


@pytest.mark.parametrize("env_id", RAW_IDS)
def test_vector_env_pickles_mid_episode(env_id):
    native, _ = _vector_pair(env_id)
    native.reset(seed=1)
    native.action_space.seed(1)
    for _ in range(4):
        native.step(native.action_space.sample())
    clone = pickle.loads(pickle.dumps(native))
    for _ in range(5):
        a = native.action_space.sample()
        assert data_equivalence(native.step(a), clone.step(a), exact=True)


@pytest.mark.parametrize("env_id", VIEW_IDS)
def test_views_have_no_native_vector_env(env_id):
    env = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync", **SHORT)
    assert isinstance(env, SyncVectorEnv)
    pytest.skip("deliberate difference: the RL and residual views register no vector_entry_point; their batched form "
                "is bauv_gym.sb3.BAUVVecEnv (an SB3 VecEnv), gym.make_vec gives SyncVectorEnv")


# ----- stable-baselines3: tests/test_vec_envs.py, tests/test_vec_normalize.py ---------------------------------------
sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecMonitor, VecNormalize  # noqa: E402

from bauv_gym.sb3 import BAUVVecEnv  # noqa: E402

VEC_ENV_WRAPPERS = [None, VecNormalize, VecFrameStack, VecMonitor]


def _sb3_pair(env_id, wrapper=None, n=N_ENVS, **kwargs):
    kwargs = {**SHORT, **kwargs}
    native = BAUVVecEnv(env_id, num_envs=n, **kwargs)
    dummy = DummyVecEnv([lambda: gym.make(env_id, **kwargs) for _ in range(n)])
    if wrapper is VecFrameStack:
        native, dummy = VecFrameStack(native, n_stack=2), VecFrameStack(dummy, n_stack=2)
    elif wrapper is not None:
        native, dummy = wrapper(native), wrapper(dummy)
    return native, dummy


def _actions(venv, steps, seed=0):
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, size=(steps, venv.num_envs, 1)).astype(np.float32)
    actions[:, 0] *= 0.05  # vehicle 0 stays in the envelope: its episodes truncate
    return actions


@pytest.mark.parametrize("wrapper", VEC_ENV_WRAPPERS, ids=lambda w: "none" if w is None else w.__name__)
@pytest.mark.parametrize("env_id", VIEW_IDS)
def test_vecenv_terminal_obs(env_id, wrapper):
    """SB3's test_vecenv_terminal_obs, against DummyVecEnv under the same wrapper: `terminal_observation` only in an
    ended env's info; observations, rewards, dones and the wrapper's outputs (VecMonitor's episode records) equal."""
    native, dummy = _sb3_pair(env_id, wrapper, episode_duration=0.5)
    native.seed(7)
    dummy.seed(7)
    np.testing.assert_allclose(native.reset(), dummy.reset(), rtol=0, atol=1e-5)
    dones_seen = 0
    for actions in _actions(native, 12):
        on, rn, dn, infos_n = native.step(actions)
        od, rd, dd, infos_d = dummy.step(actions)
        np.testing.assert_array_equal(dn, dd)
        np.testing.assert_allclose(on, od, rtol=0, atol=1e-5)
        np.testing.assert_allclose(rn, rd, rtol=0, atol=1e-5)
        for done, info_n, info_d in zip(dn, infos_n, infos_d):
            assert ("terminal_observation" in info_n) == bool(done) == ("terminal_observation" in info_d)
            if done:
                np.testing.assert_allclose(info_n["terminal_observation"], info_d["terminal_observation"], rtol=0, atol=1e-5)
                assert info_n["TimeLimit.truncated"] == info_d["TimeLimit.truncated"]
            if "episode" in info_d:  # VecMonitor
                assert info_n["episode"]["l"] == info_d["episode"]["l"]
                assert info_n["episode"]["r"] == pytest.approx(info_d["episode"]["r"], abs=1e-4)
        dones_seen += int(dn.sum())
    assert dones_seen >= N_ENVS


@pytest.mark.parametrize("env_id", VIEW_IDS)
def test_vecenv_custom_calls(env_id):
    """SB3's test_vecenv_custom_calls where it applies: seed, render, get_attr (indices), set_options, env_is_wrapped."""
    native, dummy = _sb3_pair(env_id)
    native.seed(0)
    dummy.seed(0)
    with pytest.warns(UserWarning, match="no `render_mode`"):  # SB3's warning, as over DummyVecEnv of envs without one
        assert native.render() is None
    assert native.render_mode is None
    assert native.get_attr("dt") == dummy.get_attr("dt")
    assert native.get_attr("max_bias_angle", indices=[0, 2]) == dummy.get_attr("max_bias_angle", indices=[0, 2])
    assert native.env_is_wrapped(gym.Wrapper) == [False] * N_ENVS
    # set_options: only effective at the next reset, then cleared; a list gives each env its own
    native.set_options({"target": 0.1})
    dummy.set_options({"target": 0.1})
    native.reset()
    dummy.reset()
    assert native.get_attr("target") == dummy.get_attr("target") == [0.1] * N_ENVS
    native.reset()
    dummy.reset()
    assert native.get_attr("target") == dummy.get_attr("target") != [0.1] * N_ENVS
    options = [{"target": 0.2}, {}, {"target": -0.1}]
    native.set_options(options)
    dummy.set_options(options)
    np.testing.assert_allclose(native.reset(), dummy.reset(), rtol=0, atol=1e-6)
    target = native.get_attr("target")
    assert target[0] == 0.2 and target[2] == -0.1 and target == dummy.get_attr("target")


def test_vecenv_set_attr_and_env_method():
    native, _ = _sb3_pair("BAUVDiveRL-v0")
    with pytest.raises(AttributeError, match="share one configuration"):
        native.set_attr("dummy", 12)
    with pytest.raises(AttributeError, match="no per-vehicle env"):
        native.env_method("reset")
    pytest.skip("deliberate difference: BAUVVecEnv's vehicles are columns of one vector env, not envs: set_attr and "
                "env_method raise AttributeError (DummyVecEnv sets and calls on each env)")


@pytest.mark.parametrize("env_id", VIEW_IDS)
def test_vec_deterministic(env_id):
    """SB3's test_vec_deterministic: seed(3) then reset twice gives the same observations, through VecNormalize too."""
    native = BAUVVecEnv(env_id, num_envs=N_ENVS, **SHORT)
    native.seed(3)
    obs = native.reset()
    native.seed(3)
    np.testing.assert_array_equal(obs, native.reset())
    norm = VecNormalize(native)
    norm.seed(3)
    obs = native.reset()
    norm.seed(3)
    np.testing.assert_array_equal(obs, native.reset())
    a, b = BAUVVecEnv(env_id, num_envs=N_ENVS, seed=0, **SHORT), BAUVVecEnv(env_id, num_envs=N_ENVS, seed=0, **SHORT)
    np.testing.assert_array_equal(a.reset(), b.reset())
    actions = _actions(a, 1)[0]
    np.testing.assert_array_equal(a.step(actions)[0], b.step(actions)[0])


@pytest.mark.parametrize("env_id", VIEW_IDS)
def test_vec_seeding(env_id):
    """SB3's test_vec_seeding: seed() without an argument still gives each env its own draws."""
    native = BAUVVecEnv(env_id, num_envs=N_ENVS, **SHORT)
    native.seed()
    obs = native.reset()
    _, rewards, _, _ = native.step(np.full((N_ENVS, 1), 0.3, np.float32))
    # at rest the first features differ only in the set point's few bits (x(0) = 0): compare exactly, and the set points
    assert not np.array_equal(obs[0], obs[1]) and not np.array_equal(obs[1], obs[2])
    assert len(set(native.get_attr("target"))) == N_ENVS
    # unseeded draws can land close (a residual base tracks any set point alike): distinct, not far apart, is the claim
    assert rewards[0] != rewards[1] and rewards[1] != rewards[2]


@pytest.mark.parametrize("env_id", ["BAUVDiveRL-v0", "BAUVYawRealisticRL-v0", "BAUVDiveResidualRL-v0"])
def test_vec_normalize(env_id, tmp_path):
    """SB3's test_vec_env (VecNormalize) and test_sync_vec_normalize: clipping, save/load, original values, and the same
    running statistics as over DummyVecEnv."""
    clip_obs, clip_reward = 0.5, 5.0
    native, dummy = (VecNormalize(v, norm_obs=True, norm_reward=True, clip_obs=clip_obs, clip_reward=clip_reward)
                     for v in _sb3_pair(env_id, episode_duration=0.5))
    native.seed(0)
    dummy.seed(0)
    native.reset()
    dummy.reset()
    for actions in _actions(native, 10):
        obs, rew, _, _ = native.step(actions)
        obs_d, rew_d, _, _ = dummy.step(actions)
        assert np.max(np.abs(obs)) <= clip_obs and np.max(np.abs(rew)) <= clip_reward
        np.testing.assert_allclose(obs, obs_d, rtol=0, atol=1e-4)
        np.testing.assert_allclose(rew, rew_d, rtol=0, atol=1e-4)
    np.testing.assert_allclose(native.obs_rms.mean, dummy.obs_rms.mean, rtol=0, atol=1e-5)
    np.testing.assert_allclose(native.ret_rms.var, dummy.ret_rms.var, rtol=1e-5)
    np.testing.assert_allclose(native.unnormalize_reward(rew), native.get_original_reward(), rtol=1e-4, atol=1e-6)
    path = tmp_path / "vec_normalize.pkl"
    native.save(path)
    loaded = VecNormalize.load(path, venv=native.venv)
    np.testing.assert_array_equal(loaded.obs_rms.mean, native.obs_rms.mean)
    np.testing.assert_array_equal(loaded.ret_rms.var, native.ret_rms.var)
    assert loaded.render_mode is None


@pytest.mark.parametrize("env_id", ["BAUVYawRL-v0", "BAUVYawResidualRL-v0"])
def test_framestack_vecenv(env_id):
    """VecFrameStack stacks the feature vector on its last axis, as over DummyVecEnv (SB3's test_framestack_vecenv)."""
    native, dummy = _sb3_pair(env_id, VecFrameStack)
    single = gym.make(env_id).observation_space.shape[0]
    assert native.observation_space == dummy.observation_space
    assert native.observation_space.shape == (2 * single,)
    obs = native.reset()
    assert obs.shape == (N_ENVS, 2 * single) and np.all(obs[:, :single] == 0)  # the first frame stacked on zeros


@pytest.mark.parametrize("env_id", VIEW_IDS)
def test_sb3_vec_env_pickles_mid_episode(env_id):
    native = BAUVVecEnv(env_id, num_envs=N_ENVS, seed=2, **SHORT)
    native.reset()
    actions = _actions(native, 8)
    for a in actions[:3]:
        native.step(a)
    clone = pickle.loads(pickle.dumps(native))
    for a in actions[3:]:
        out, clone_out = native.step(a), clone.step(a)
        for x, y in zip(out[:3], clone_out[:3]):
            np.testing.assert_array_equal(x, y)


def test_vec_env_render_images():
    native, _ = _sb3_pair("BAUVDiveRL-v0")
    assert native.get_images() == [None] * N_ENVS
    pytest.skip("deliberate difference: BAUVVecEnv does not render (get_images gives None per vehicle); DummyVecEnv over "
                "envs made with render_mode='rgb_array' gives their frames")


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_sb3_check_env(env_id):
    """stable_baselines3.common.env_checker.check_env over each id (warnings allowed: the raw ids' radian action box)."""
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sb3_check_env(_make(env_id))
