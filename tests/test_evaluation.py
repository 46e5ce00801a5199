"""bauv_gym.evaluation: the episode record carries the settings that scoring needs."""

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401
from baselines import make_controller
from bauv_gym.evaluation import episode_metrics, run_episode, run_episodes


def _same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


@pytest.mark.parametrize("env_id, kwargs", [("BAUVDive-v0", {"episode_duration": 12.0}),
                                            ("BAUVYaw-v0", {"episode_duration": 25.0, "control_period": 1 / 64})])
def test_episode_metrics_reads_the_settings_from_the_record(env_id, kwargs):
    env = gym.make(env_id, observation="state", **kwargs)
    base = env.unwrapped
    traj = run_episode(env, make_controller("servo", env, k=0), seed=3)
    assert (traj.plane, traj.control_period, traj.episode_duration) == (base.spec_plane.name, base.control_period,
                                                                        base.episode_duration)
    by_hand = episode_metrics(traj, base.spec_plane.name, base.control_period, base.episode_duration)  # the old call
    _same(episode_metrics(traj), by_hand)
    _same(episode_metrics(traj, control_period=base.control_period), by_hand)
    # a value given wins (the old call's meaning): another duration scores another steady window
    assert episode_metrics(traj, episode_duration=base.episode_duration + 100)["rms_error_steady"] != by_hand["rms_error_steady"]
    batched = run_episodes(gym.make_vec(env_id, num_envs=2, observation="state", **kwargs),
                           make_controller("servo", env, k=0), [3, 4])
    assert batched[0].plane == traj.plane and batched[0].episode_duration == traj.episode_duration
    _same(episode_metrics(batched[0]), episode_metrics(batched[0], traj.plane, traj.control_period, traj.episode_duration))


def test_a_record_without_the_settings_names_the_missing_one():
    env = gym.make("BAUVDive-v0", observation="state", episode_duration=2.0)
    traj = run_episode(env, make_controller("servo", env, k=0), seed=0)
    traj.control_period = None  # as a Trajectory built by hand
    with pytest.raises(ValueError, match="control_period is not known"):
        episode_metrics(traj)
    assert episode_metrics(traj, control_period=env.unwrapped.control_period)["failed"] == 0.0
