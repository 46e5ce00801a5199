"""bauv_gym.evaluation: the episode record carries the settings that scoring needs."""

import warnings
import math

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401
from baselines import make_controller
from bauv_gym.evaluation import episode_metrics, run_episode, run_episodes, bootstrap_ci, Trajectory, settling_time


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


# ----- bootstrap_ci(method="percentile") where BCa is undefined: no BCa warning, the resampled medians' percentiles -----
DEGENERATE = np.array([0.0, 0.0, 0.0, 0.0, 1.0])  # the median of most resamples is 0: BCa's bias correction is infinite


def test_a_percentile_interval_where_bca_is_undefined_is_quiet_and_by_hand():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = bootstrap_ci(DEGENERATE, np.median, n_resamples=400, seed=5, method="percentile")
    assert [str(w.message) for w in caught] == []
    medians = np.median(DEGENERATE[np.random.default_rng(5).integers(0, 5, (400, 5))], axis=1)
    assert tuple(got) == (float(np.percentile(medians, 2.5)), float(np.percentile(medians, 97.5)))


# ----- every metric on hand-built trajectories with answers known by hand -----
# steady state = the last 20 s; settling time = the time after the *last* sample outside the band (2 % or 5 % of
# |target|, not below the floor 0.02 m / 0.25 deg); overshoot = max signed excess over the target in % of |target|;
# effort = sum of beta^2 T_c over the steps; "reached" = settled (5 %) at least 10 s before the end; steady metrics
# and settling time are NaN for an episode that ended early.
T = 0.5  # s, control period of the hand-built trajectories
DURATION = 60.0


def make_traj(output, error, beta, target, terminated=False, t=None, episode_return=-1.25):
    output = np.asarray(output, dtype=float)
    n = output.size
    t = np.arange(n) * T if t is None else np.asarray(t, dtype=float)
    error = np.asarray(error, dtype=float)
    return Trajectory(
        t=t, output=output, reference=output - error, error=error, beta=np.asarray(beta, dtype=float),
        state=np.zeros((n, 4)), fin_force=np.zeros(n), fin_moment=np.zeros(n),
        episode_return=episode_return, terminated=terminated, target=float(target), fin_scale=1.0,
    )


def base_case(target=2.0):
    """121 samples, t = 0, 0.5, ..., 60 s.

    output: 0 for t < 5, the target from 5 s on, except 1.25 x target at t = 20 s and 1.03 x target
            at t = 35 s (outside the 2 % band, inside the 5 % band);
    error:  0.3 for t < 40 (80 samples), +-0.1 alternating from t = 40 s (41 samples);
    beta:   0 at t = 0, -0.3 at t = 0.5, 0.2 for t = 1 .. 10 s (19 samples), 0 after.
    """
    t = np.arange(121) * T
    y = np.where(t < 5.0, 0.0, 1.0) * target
    y[t == 20.0] = 1.25 * target
    y[t == 35.0] = 1.03 * target
    err = np.where(t < 40.0, 0.3, 0.1 * (-1.0) ** np.arange(121))
    beta = np.zeros(121)
    beta[1] = -0.3
    beta[(t >= 1.0) & (t <= 10.0)] = 0.2
    return make_traj(y, err, beta, target)


def metrics(traj, plane="dive"):
    return episode_metrics(traj, plane, T, DURATION)


def test_every_metric_of_a_complete_episode():
    m = metrics(base_case())
    assert m["return"] == -1.25
    assert m["rms_error"] == pytest.approx(math.sqrt((80 * 0.09 + 41 * 0.01) / 121), rel=1e-12)
    assert m["rms_error_steady"] == pytest.approx(0.1, rel=1e-12)  # only the last 20 s
    assert m["max_abs_error_steady"] == pytest.approx(0.1, rel=1e-12)
    assert m["settling_time_2pct"] == 35.5  # last exit of the 0.04 m band at 35 s (not the first, at 0 s)
    assert m["overshoot_pct"] == pytest.approx(25.0, rel=1e-12)
    assert m["max_abs_beta"] == pytest.approx(0.3)
    assert m["integral_beta_sq"] == pytest.approx((0.09 + 19 * 0.04) * T, rel=1e-12)
    assert m["failed"] == 0.0
    assert m["reached_5pct"] == 1.0  # 5 % band (0.1 m): last exit at 20 s, settled at 20.5 <= 50
    expected_keys = {"return", "rms_error", "rms_error_steady", "max_abs_error_steady", "settling_time_2pct",
                     "overshoot_pct", "max_abs_beta", "integral_beta_sq", "failed", "reached_5pct"}
    assert set(m) == expected_keys  # a new metric needs an oracle here


def test_settling_time_is_after_the_last_exit_from_the_band():
    traj = base_case()
    assert settling_time(traj, 0.04) == 35.5  # 2 %
    assert settling_time(traj, 0.1) == 20.5  # 5 %: 1.03 x target at 35 s stays inside
    assert settling_time(traj, 0.6) == 5.0  # only the start (0 m, 2 m away) is outside
    assert settling_time(traj, 2.5) == 0.0  # never outside
    ends_outside = make_traj(np.r_[np.full(100, 2.0), np.full(21, 2.5)], np.zeros(121), np.zeros(121), 2.0)
    assert math.isnan(settling_time(ends_outside, 0.04))
    assert math.isnan(metrics(ends_outside)["settling_time_2pct"]) and metrics(ends_outside)["reached_5pct"] == 0.0


def test_steady_window_is_the_last_20_seconds():
    """Error 1.0 before t = 40 s, 0.2 from then on: the steady RMS is 0.2 whatever came earlier."""
    t = np.arange(121) * T
    err = np.where(t < 40.0, 1.0, 0.2)
    err[t == 50.0] = -0.5  # the largest steady error, inside the window
    traj = make_traj(np.full(121, 2.0), err, np.zeros(121), 2.0)
    m = metrics(traj)
    assert m["rms_error_steady"] == pytest.approx(math.sqrt((40 * 0.04 + 0.25) / 41), rel=1e-12)
    assert m["max_abs_error_steady"] == pytest.approx(0.5, rel=1e-12)
    assert m["rms_error"] == pytest.approx(math.sqrt((80 * 1.0 + 40 * 0.04 + 0.25) / 121), rel=1e-12)


def test_negative_target_mirrors_overshoot_and_settling():
    pos, neg = metrics(base_case(2.0)), metrics(base_case(-2.0))
    assert neg["overshoot_pct"] == pytest.approx(25.0) and neg["settling_time_2pct"] == 35.5
    assert neg["reached_5pct"] == 1.0 and pos["rms_error"] == neg["rms_error"]


def test_undershoot_only_gives_zero_overshoot():
    y = np.minimum(np.arange(121) * T / 10.0, 1.0) * 2.0  # ramps up to the target, never above
    assert metrics(make_traj(y, np.zeros(121), np.zeros(121), 2.0))["overshoot_pct"] == 0.0


def test_floor_sets_the_band_for_small_set_points():
    # dive: 2 % of 0.5 m is 0.01 m, below the 0.02 m floor; an offset of 0.015 m is inside the floor band
    inside = make_traj(np.full(121, 0.515), np.zeros(121), np.zeros(121), 0.5)
    m = metrics(inside)
    assert m["settling_time_2pct"] == 0.0 and m["reached_5pct"] == 1.0
    assert m["overshoot_pct"] == pytest.approx(0.015 / 0.5 * 100)
    outside = make_traj(np.full(121, 0.522), np.zeros(121), np.zeros(121), 0.5)  # 0.022 m: > 0.02 m floor, < 5 % (0.025 m)
    assert math.isnan(metrics(outside)["settling_time_2pct"]) and metrics(outside)["reached_5pct"] == 1.0
    # target 0: overshoot is relative to the floor
    zero = make_traj(np.full(121, 0.01), np.zeros(121), np.zeros(121), 0.0)
    assert metrics(zero)["overshoot_pct"] == pytest.approx(0.01 / 0.02 * 100)
    # yaw floor 0.25 deg
    yaw = make_traj(np.full(121, 0.1 + math.radians(0.2)), np.zeros(121), np.zeros(121), 0.1)
    assert metrics(yaw, "yaw")["settling_time_2pct"] == 0.0
    yaw_out = make_traj(np.full(121, 0.1 + math.radians(0.3)), np.zeros(121), np.zeros(121), 0.1)
    assert math.isnan(metrics(yaw_out, "yaw")["settling_time_2pct"])


def test_reached_needs_10_s_inside_the_5_pct_band():
    t = np.arange(121) * T
    late = np.full(121, 2.0)
    late[t == 50.5] = 2.2  # last exit at 50.5 s: settled at 51 s > 50 s
    assert metrics(make_traj(late, np.zeros(121), np.zeros(121), 2.0))["reached_5pct"] == 0.0
    just = np.full(121, 2.0)
    just[t == 49.5] = 2.2  # settled at 50 s: exactly 10 s before the end
    assert metrics(make_traj(just, np.zeros(121), np.zeros(121), 2.0))["reached_5pct"] == 1.0


def test_failed_episode():
    """Terminated at 30 s: failed, no steady metrics, no settling time, not reached; the rest still counts."""
    n = 61
    traj = make_traj(np.full(n, 2.0), np.full(n, 0.2), np.r_[0.0, np.full(n - 1, 0.1)], 2.0, terminated=True)
    m = metrics(traj)
    assert m["failed"] == 1.0 and m["reached_5pct"] == 0.0
    for key in ("rms_error_steady", "max_abs_error_steady", "settling_time_2pct"):
        assert math.isnan(m[key]), key
    assert m["rms_error"] == pytest.approx(0.2) and m["integral_beta_sq"] == pytest.approx(60 * 0.01 * T)


def test_truncated_short_episode_is_not_complete():
    """An episode that stops before t_end without terminating (shorter horizon) is not scored as steady."""
    n = 61
    traj = make_traj(np.full(n, 2.0), np.full(n, 0.2), np.zeros(n), 2.0)
    m = metrics(traj)
    assert m["failed"] == 0.0 and math.isnan(m["rms_error_steady"]) and m["reached_5pct"] == 0.0
