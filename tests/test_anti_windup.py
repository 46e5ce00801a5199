"""Servo anti-windup (back-calculation, baselines/servo.py): opt-in, inert where the limits never
bind, and it stops the internal model winding up where they do; one episode alone == in a batch."""

import math

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401
from baselines import make_controller
from bauv_gym.evaluation import episode_metrics, run_episode, run_episodes

pytestmark = pytest.mark.portable  # controller thresholds: `make test-portable` runs them on each BLAS kernel family


def _run(env, **design):
    traj = run_episode(env, make_controller("servo", env, **design), seed=1, options={"target": 2.0, "fin_scale": 1.0})
    base = env.unwrapped
    return traj, episode_metrics(traj, "dive", base.control_period, base.episode_duration)


def test_default_has_no_anti_windup():
    env = gym.make("BAUVDive-v0", observation="state")
    assert make_controller("servo", env).anti_windup is False


def test_changes_nothing_where_the_limit_never_binds():
    env = gym.make("BAUVDive-v0", observation="state", episode_duration=20.0)
    plain, _ = _run(env, k=0)
    assert np.max(np.abs(plain.beta)) < env.unwrapped.max_bias_angle  # the premise: never saturated
    with_aw, _ = _run(env, k=0, anti_windup=True)
    np.testing.assert_array_equal(with_aw.beta, plain.beta)
    np.testing.assert_array_equal(with_aw.output, plain.output)


def _commands(env, seconds: float, **design) -> np.ndarray:
    """The servo's unclipped commands over the first `seconds` of the 2 m step (the env applies the clipped angle)."""
    controller = make_controller("servo", env, k=2, **design)
    obs, _ = env.reset(seed=1, options={"target": 2.0, "fin_scale": 1.0})
    controller.reset()
    commands = []
    for _ in range(int(seconds / env.unwrapped.control_period)):
        command = controller.act(obs)
        commands.append(float(np.ravel(command)[0]))
        obs, _, terminated, _, _ = env.step(np.asarray(command, dtype=np.float32).reshape(1))
        assert not terminated
    return np.abs(commands)


def test_without_anti_windup_the_command_winds_far_past_the_limit():
    # k = 2, 2 m step, fin limited to 20 deg: while the fin saturates the internal model winds up (22x the limit
    # within 0.5 s here); the mechanism, not the chaotic overshoot that follows, is what this checks
    env = gym.make("BAUVDive-v0", observation="state", max_bias_angle=math.radians(20.0))
    limit = env.unwrapped.max_bias_angle
    assert np.max(_commands(env, 1.0)) > 10.0 * limit


def test_back_calculation_moves_the_internal_model_share_by_g_times_the_excess():
    # L = -g K2^T / (K2 K2^T): the next command's internal-model share -K2 x_s moves by exactly g (beta_hat - beta)
    env = gym.make("BAUVDive-v0", observation="state", max_bias_angle=math.radians(20.0))
    for gain in (1.0, 0.3):
        controller = make_controller("servo", env, k=2, anti_windup=True, anti_windup_gain=gain)
        share = -controller.servo.K[controller.n_plant:] @ controller.back_calculation
        assert share == pytest.approx(gain, rel=1e-12)


def test_with_anti_windup_the_step_settles_without_windup():
    # the same step back-calculated: the command peaks at 4.9x the limit in the first 6 steps, before anything can
    # wind up, and never again (22x within 0.5 s without, above); the depth settles with a small overshoot (6.5 %
    # at fin scales 0.99 ... 1.001; the bounds leave room for any machine)
    env = gym.make("BAUVDive-v0", observation="state", max_bias_angle=math.radians(20.0))
    assert np.max(_commands(env, 1.0, anti_windup=True)) < 6.0 * env.unwrapped.max_bias_angle
    with_aw, aw_m = _run(env, k=2, anti_windup=True)
    assert not with_aw.terminated and aw_m["overshoot_pct"] < 10.0


def test_keeps_the_high_gain_servo_alive_from_a_start_offset():
    # the held-out "start depth 0.5 m" case of issue 15: k = 2 saturates at 70 deg from the first step
    env = gym.make("BAUVDive-v0", observation="state")
    options = {"initial_state": (0.0, 0.0, 0.5, 0.0), "fin_scale": 1.0, "target": 2.0}
    plain = run_episode(env, make_controller("servo", env, k=2), seed=1, options=options)
    with_aw = run_episode(env, make_controller("servo", env, k=2, anti_windup=True), seed=1, options=options)
    assert plain.terminated and plain.t[-1] < 0.5
    assert not with_aw.terminated
    assert episode_metrics(with_aw, "dive", env.unwrapped.control_period, env.unwrapped.episode_duration)["reached_5pct"] == 1.0


@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_one_episode_alone_equals_it_in_a_batch(env_id):
    # realistic preset: the rate limit and the saturation both bind, so the anti-windup acts
    kwargs = dict(observation="state", realism="realistic", episode_duration=2.0)
    env = gym.make(env_id, **kwargs)
    controller = make_controller("servo", env, k=0, anti_windup=True, anti_windup_gain=0.3)
    seeds = [11, 12, 13]
    batch = run_episodes(gym.make_vec(env_id, num_envs=len(seeds), **kwargs), controller, seeds)
    acted = False
    for seed, together in zip(seeds, batch):
        alone = run_episode(env, controller, seed=seed)
        np.testing.assert_array_equal(together.beta, alone.beta)
        np.testing.assert_array_equal(together.output, alone.output)
        acted |= bool(np.any(np.abs(np.diff(alone.beta)) > env.unwrapped.actuator_rate_limit * env.unwrapped.control_period))
    assert acted  # the premise: the rate limit bound somewhere


@pytest.mark.parametrize("design, message", [
    ({"anti_windup": "yes"}, "anti_windup='yes' is not valid"),
    ({"anti_windup": True, "anti_windup_gain": 1.5}, "anti_windup_gain=1.5 is not valid"),
    ({"anti_windup": True, "anti_windup_gain": 0.0}, "anti_windup_gain=0.0 is not valid"),
    ({"anti_windup_gain": 0.5}, "give it with anti_windup=True"),
])
def test_refuses_bad_anti_windup_arguments(design, message):
    env = gym.make("BAUVDive-v0", observation="state")
    with pytest.raises(ValueError, match=message):
        make_controller("servo", env, **design)
