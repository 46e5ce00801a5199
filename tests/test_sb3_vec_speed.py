"""The per-step savings of the SB3 VecEnv (issue 10): a held vehicle is not drawn again, an ended episode is drawn once,
the compiled kernels have their rates inside compiled code. The numbers themselves: tests/test_sb3_vecenv.py
(bit for bit against DummyVecEnv) and tests/test_vector.py (compiled = numpy path)."""

import warnings

import numpy as np
import pytest

import bauv_gym  # noqa: F401
from bauv_gym import accel
from bauv_gym.vector import BAUVDiveVectorEnv


def _generator_states(venv):
    return [rng.bit_generator.state["state"]["state"] for rng in venv._rngs]


def test_a_held_vehicle_is_stepped_but_not_drawn_again():
    venv = BAUVDiveVectorEnv(num_envs=3, episode_duration=1.0)
    venv.reset(seed=3)
    venv._autoreset[:] = [True, True, False]  # vehicles 0 and 1 ended on the last step; the caller restarts 1 itself
    hold = np.array([False, True, False])
    before, target = _generator_states(venv), venv.target
    steps = venv._step_index.copy()
    venv._step_commands(venv._checked(np.array([[5.0], [5.0], [0.1]])), hold)  # 5 rad: clipped, were it used
    after = _generator_states(venv)
    assert after[0] != before[0] and after[1:] == before[1:]  # vehicle 0 autoreset (a draw); 1 held; 2 stepped
    assert venv.target[1] == target[1] and venv._step_index[1] == steps[1] + 1 and venv._step_index[0] == 0
    np.testing.assert_array_equal(venv._clipped_actions, 0)  # the actions of 0 and 1 are ignored, not clipped and counted
    assert not venv._autoreset[0]


def test_a_held_vehicle_draws_no_noise_block_at_a_block_boundary():
    from bauv_gym.sensors import NOISE_BLOCK_STEPS

    venv = BAUVDiveVectorEnv(num_envs=3, sensor_noise_std=0.005)
    venv.reset(seed=4)
    zero = venv._checked(np.zeros((3, 1)))
    for _ in range(NOISE_BLOCK_STEPS - 2):
        venv._step_commands(zero)
    venv._autoreset[:] = [False, True, False]  # vehicle 1 ended on the last step; the caller restarts it after the repeat
    hold = np.array([False, True, False])
    before = _generator_states(venv)
    for _ in range(2):  # the others reach the block's end (a new block drawn); vehicle 1 is held, not stepped on
        venv._step_commands(zero, hold)
    after = _generator_states(venv)
    assert venv._step_index[0] == NOISE_BLOCK_STEPS and after[0] != before[0] and after[2] != before[2]
    assert after[1] == before[1]


def test_step_rows_is_checked_commands_stepped():
    one, two = BAUVDiveVectorEnv(num_envs=2), BAUVDiveVectorEnv(num_envs=2)
    one.reset(seed=1)
    two.reset(seed=1)
    actions = np.array([[0.2], [-5.0]])  # the second is clipped (counted)
    for a, b in zip(one._step_rows(actions), two._step_commands(two._checked(actions))):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(one._clipped_actions, [0, 1])
    with pytest.raises(ValueError, match="not finite"):
        two._checked(np.array([[np.nan], [0.0]]))
    with pytest.raises(RuntimeError, match="reset"):
        BAUVDiveVectorEnv(num_envs=2)._step_commands(np.zeros(2))


def test_an_episode_that_ends_within_the_repeat_is_drawn_once(monkeypatch):
    pytest.importorskip("stable_baselines3")
    from bauv_gym.sb3 import BAUVVecEnv

    venv = BAUVVecEnv("BAUVDiveRL-v0", num_envs=4, seed=2, repeat=8, bias_limit=1.0)
    venv.reset()
    draws = []
    reset_envs = venv.vector_env._reset_envs
    monkeypatch.setattr(venv.vector_env, "_reset_envs", lambda indices, *a: (draws.extend(int(i) for i in indices), reset_envs(indices, *a)))
    mid_repeat = 0
    for _ in range(40):
        _, _, dones, infos = venv.step(np.ones((4, 1), dtype=np.float32))  # full fin: out of the envelope within seconds
        ended = [i for i in range(4) if dones[i]]
        mid_repeat += sum(infos[i]["env_steps"] < 8 for i in ended)
        assert sorted(draws) == ended  # one draw per ended episode, made when the agent step ends
        draws.clear()
    assert mid_repeat >= 2, mid_repeat


@pytest.mark.skipif(not accel.JIT_ENABLED, reason="numba not installed or disabled")
def test_the_vector_kernel_binds_its_rates_and_steps_quietly():
    """The plane's rates are part of the compiled entry point (no function handed over from Python each step), and its
    first call, which compiles or loads it from the cache, lets no numba warning out."""
    from bauv_gym import _kernels

    venv = BAUVDiveVectorEnv(num_envs=3, episode_duration=1.0)
    venv.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        venv.step(np.zeros((3, 1)))
    assert list(_kernels.dive_vector_step.signatures) and all(
        "Function" not in str(arg) and "Dispatcher" not in str(arg) for sig in _kernels.dive_vector_step.signatures for arg in sig)


def test_a_plain_ids_action_is_checked_once_a_repeat_and_stepping_needs_a_reset(monkeypatch):
    pytest.importorskip("stable_baselines3")
    from bauv_gym.sb3 import BAUVVecEnv

    venv = BAUVVecEnv("BAUVDiveRL-v0", num_envs=2, seed=5, repeat=4)
    with pytest.raises(RuntimeError, match=r"^call reset\(\) before step\(\)$"):
        venv.step(np.zeros((2, 1), dtype=np.float32))
    venv.reset()
    checked = []
    real = venv.vector_env._checked
    monkeypatch.setattr(venv.vector_env, "_checked", lambda actions: (checked.append(np.array(actions)), real(actions))[1])
    actions = np.array([[0.5], [-0.25]], dtype=np.float32)
    venv.step(actions)
    assert len(checked) == 1  # one check for the 4 control steps of the agent step
    np.testing.assert_array_equal(checked[0], np.float32([[0.05], [-0.025]]))  # a * bias_limit (0.1 rad), in float32


def test_episodes_that_end_at_different_control_steps_of_one_agent_step_keep_their_flags():
    """Within one agent step of 4 control steps: vehicle 0 reaches its time limit on the first, vehicle 1 on the third,
    vehicle 2 leaves its envelope on its last step (terminated, so not truncated: the env never sets both), vehicle 3 goes
    on. Each ended vehicle keeps the flag of its own end (a truncation is not overwritten by a later end), SB3's
    TimeLimit.truncated is True for the time limits only, and the terminated one gets the terminal learner reward."""
    pytest.importorskip("stable_baselines3")
    from bauv_gym.sb3 import BAUVVecEnv

    venv = BAUVVecEnv("BAUVDiveRL-v0", num_envs=4, seed=6, repeat=4, episode_duration=1.0)
    venv.reset()
    raw, last = venv.vector_env, venv.vector_env.template.max_episode_steps
    raw._step_index[:] = [last - 1, last - 3, last - 1, 5]
    raw._x[:, 2] = 3.0 * raw.template._envelope
    _, rewards, dones, infos = venv.step(np.zeros((4, 1), dtype=np.float32))
    assert dones.tolist() == [True, True, True, False]
    assert [infos[i]["TimeLimit.truncated"] for i in range(3)] == [True, True, False]
    assert [infos[i]["env_steps"] for i in range(3)] == [1, 3, 1]
    assert rewards[2] == venv.reward_params.terminal_reward and min(rewards[[0, 1, 3]]) > 0.9
