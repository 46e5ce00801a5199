"""Tests written to kill mutants that survived `make mutation` (docs/testing.md lists them).

Every expectation is derived by hand in the comment next to it, not read back from the code.
"""

import math

import numpy as np
import pytest

from bauv_gym.evaluation import (NAN_INTERVAL, Trajectory, bootstrap_ci, cvar_worst, effort_metrics, episode_metrics,
                                 is_complete, run_episode, settling_time, summarize, wilson_interval)
from helpers import _scalar_model

T = 0.5  # s, control period


def traj(output, target=0.0, t=None, beta=None, applied=None, terminated=False, error=None):
    output = np.asarray(output, dtype=float)
    n = output.size
    t = np.arange(n) * T if t is None else np.asarray(t, dtype=float)
    beta = np.zeros(n) if beta is None else np.asarray(beta, dtype=float)
    error = output - target if error is None else np.asarray(error, dtype=float)
    return Trajectory(t=t, output=output, reference=np.full(n, target), error=error, beta=beta,
                      state=np.zeros((n, 2)), fin_force=np.zeros(n), fin_moment=np.zeros(n), episode_return=0.0,
                      terminated=terminated, target=float(target), fin_scale=1.0,
                      applied_beta=None if applied is None else np.asarray(applied, dtype=float))


# ----- settling time, completeness, episode metrics -----
def test_settling_band_edge_counts_as_inside():
    # |0.25 - 0| = 0.25 is not *outside* a 0.25 band: only t = 0 is outside, so it settles at t[1] = 0.5 s
    assert settling_time(traj([0.5, 0.25, 0.25]), band=0.25) == 0.5


def test_settling_nan_when_the_last_sample_is_outside():
    # the last sample is out of the band (second-to-last inside): it never settles
    assert math.isnan(settling_time(traj([0.0, 0.0, 1.0]), band=0.5))


def test_an_episode_that_stops_half_a_second_early_is_incomplete():
    # t ends at 59.5 s of a 60 s episode, not terminated: truncated early, so not complete
    assert not is_complete(traj(np.zeros(120)), 60.0)
    assert is_complete(traj(np.zeros(121)), 60.0)


def test_steady_metrics_are_nan_for_a_terminated_episode_with_steady_samples():
    # terminated at t = 55 s of 60: the steady window (t >= 40 s) has 31 samples, yet the episode failed
    m = episode_metrics(traj(np.full(111, 0.1), target=0.0, terminated=True), "dive", T, 60.0)
    assert math.isnan(m["rms_error_steady"]) and math.isnan(m["max_abs_error_steady"])
    assert math.isnan(m["settling_time_2pct"]) and m["failed"] == 1.0


def test_overshoot_of_a_negative_zero_target_counts_upward_excursions():
    # target -0.0 is a zero set point: sign = +1, overshoot = 0.01 m / floor 0.02 m = 50 %
    m = episode_metrics(traj([0.0, 0.01, 0.0], target=-0.0), "dive", T, 1.0)
    assert m["overshoot_pct"] == pytest.approx(50.0)


# ----- effort -----
def steady_pattern_angle():
    """T = 0.5 s, 22 s episode (45 samples); steady window t > 2 s: samples i = 5..44 (40 samples).

    angle[0] = 1.0 (the reset sample, not a step taken), angle[1..4] = 0.5 (before the steady window),
    then 10 fin periods of 4 samples (f = 0.5 Hz), each a peak then three zeros: peak 0.4 in even
    periods, 0.1 in odd ones.
    """
    steady = []
    for j in range(10):
        steady += [0.4 if j % 2 == 0 else 0.1, 0.0, 0.0, 0.0]
    return np.array([1.0, 0.5, 0.5, 0.5, 0.5] + steady)


def test_effort_metrics_by_hand():
    angle = steady_pattern_angle()
    m = effort_metrics(traj(np.zeros(45), beta=angle), T, fin_frequency=0.5, episode_duration=22.0)
    # swing per period 0.4, 0.1, ... -> mean 0.25. A window starting 1 s late (t > 3 s) would hold
    # 9 periods' worth, peaks of periods 1..9: (5 x 0.1 + 4 x 0.4) / 9 = 0.233
    assert m["beta_p2p_steady"] == pytest.approx(0.25)
    # steps taken = angle[1:], 44 values: 4 x 0.5^2 + 5 x 0.4^2 + 5 x 0.1^2 = 1.85
    assert m["rms_beta"] == pytest.approx(math.sqrt(1.85 / 44))
    # 44 differences: -0.5 (1.0 -> 0.5), three 0, -0.1 (0.5 -> the first peak 0.4); each period falls
    # by its peak (sum of squares 0.85) and rises to the next one for periods 1..9 (4 x 0.16 + 5 x 0.01 = 0.69).
    # Sum 0.25 + 0.01 + 0.85 + 0.69 = 1.80; rate = diff / T
    assert m["rms_beta_rate"] == pytest.approx(math.sqrt(1.80 / 44) / T)


def test_effort_of_two_samples_counts_only_the_step():
    # angle[0] is the reset sample: one step taken, at 0.3
    m = effort_metrics(traj([0.0, 0.0], beta=[1.0, 0.3], terminated=True), T, 0.5, 22.0)
    assert m["rms_beta"] == pytest.approx(0.3) and m["beta_p5"] == pytest.approx(0.3)


def test_swing_is_nan_with_fewer_than_one_sample_per_fin_period():
    # f = 10 Hz at T = 0.5 s: round(0.2) = 0 samples per period, no whole period to measure
    m = effort_metrics(traj(np.zeros(45), beta=steady_pattern_angle()), T, fin_frequency=10.0, episode_duration=22.0)
    assert math.isnan(m["beta_p2p_steady"])


def test_effort_uses_the_applied_angle_when_there_is_one():
    # commanded 0.3 throughout, applied 0.1 at every step: RMS of the applied angle over steps = 0.1
    m = effort_metrics(traj(np.zeros(3), beta=[0.3, 0.3, 0.3], applied=[0.0, 0.1, 0.1], terminated=True), T, 0.5, 22.0)
    assert m["rms_beta"] == pytest.approx(0.1)
    assert m["rms_beta_rate"] == pytest.approx(math.sqrt((0.2**2 + 0.0) / 2))  # diffs 0.1, 0 over T = 0.5 s
    assert math.isnan(m["beta_p2p_steady"])  # ended early


def test_effort_percentiles():
    # steps taken 0, 1, ..., 20 (angle[0] = 9 is the reset sample): linear percentiles p5 = 1, p95 = 19
    m = effort_metrics(traj(np.zeros(22), beta=[9.0] + list(range(21)), terminated=True), T, 0.5, 22.0)
    assert m["beta_p5"] == pytest.approx(1.0) and m["beta_p95"] == pytest.approx(19.0)


def test_effort_of_a_single_sample():
    # nothing was stepped: the only angle is its own RMS, and there is no rate
    m = effort_metrics(traj([0.0], beta=[0.4], terminated=True), T, 0.5, 22.0)
    assert m["rms_beta"] == pytest.approx(0.4) and m["rms_beta_rate"] == 0.0


def test_swing_with_one_sample_per_fin_period_is_zero():
    # f = 2 Hz at T = 0.5 s: one sample per period, so each period's max - min is 0
    m = effort_metrics(traj(np.zeros(45), beta=steady_pattern_angle()), T, fin_frequency=2.0, episode_duration=22.0)
    assert m["beta_p2p_steady"] == 0.0


# ----- statistics over episodes -----
def test_wilson_interval_textbook_values():
    # 3 of 10 at 95 %: z = 1.95996, centre = (0.3 + z^2/20) / (1 + z^2/10) = 0.35550,
    # half = z sqrt(0.021 + z^2/400) / (1 + z^2/10) = 0.24772 -> (0.1078, 0.6032)
    # 1 of 10: centre 0.211016, half 0.193136 -> (0.0179, 0.4042); 0 of 1: (0, 2 x 1.92073 / 4.84146)
    assert wilson_interval(1, 10) == pytest.approx((0.01788, 0.40415), abs=1e-4)
    assert wilson_interval(0, 1) == pytest.approx((0.0, 0.79345), abs=1e-4)
    low, high = wilson_interval(3, 10)
    assert low == pytest.approx(0.10779, abs=1e-4) and high == pytest.approx(0.60322, abs=1e-4)
    # 0 of 10: low is exactly 0, high = 2 z^2/20 / (1 + z^2/10) = 0.27753; 10 of 10 mirrors it
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.72247, 1.0), abs=1e-4)
    # 90 %: z = 1.64485, z^2 = 2.70554 -> centre 0.435277 / 1.270554 = 0.34259,
    # half = z sqrt(0.021 + 0.0067639) / 1.270554 = 0.21571 -> (0.1269, 0.5583)
    assert wilson_interval(3, 10, confidence=0.90) == pytest.approx((0.12688, 0.55830), abs=1e-4)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_cvar_worst_by_hand():
    values = [3.0, 1.0, np.nan, 10.0, 2.0, 8.0, 9.0, 4.0, np.inf, 5.0, 6.0, 7.0]  # finite: 1 .. 10
    assert cvar_worst(values) == 10.0  # 10 % of 10 -> the single worst
    assert cvar_worst(values, 0.25) == 9.0  # ceil(2.5) = 3 worst: 8, 9, 10
    assert cvar_worst(values, 0.2) == 9.5  # exactly 2: 9, 10
    assert cvar_worst(values, 0.25, higher_is_worse=False) == 2.0  # 1, 2, 3
    assert cvar_worst(values, 0.001) == 10.0  # at least one value
    assert math.isnan(cvar_worst([np.nan, np.inf]))
    assert cvar_worst([np.nan, 5.0]) == 5.0  # one finite value is its own worst


def test_bootstrap_ci_edge_cases():
    assert all(math.isnan(v) for v in bootstrap_ci([1.0]))
    assert bootstrap_ci([2.5, 2.5, 2.5]) == (2.5, 2.5)
    low, high = bootstrap_ci([0.0, 1.0])  # two values: resampled means lie in [0, 1]
    assert 0.0 <= low <= high <= 1.0 and math.isfinite(low)
    # median of [0, 0, 0, 0, 1]: BCa is undefined (no resample median above 0 is below the estimate 0),
    # so the percentile interval: resample median = 1 needs >= 3 ones of 5, P = 0.058 > 2.5 % -> (0, 1)
    assert bootstrap_ci([0.0, 0.0, 0.0, 0.0, 1.0], np.median) == (0.0, 1.0)


def test_bootstrap_ci_is_scipys_bca_with_the_documented_defaults():
    from scipy import stats

    x = np.array([0.3, 1.9, 0.7, 2.4, 1.1, 0.2, 3.3, 0.9, 1.4, 0.6])
    for statistic, vectorized in ((np.mean, True), (np.median, True), (np.max, False)):
        res = stats.bootstrap((x,), statistic, vectorized=vectorized, confidence_level=0.95, n_resamples=2000,
                              method="BCa", rng=np.random.default_rng(0))
        expected = (res.confidence_interval.low, res.confidence_interval.high)
        assert bootstrap_ci(x, statistic) == pytest.approx(expected, rel=1e-12)
    # the mean's 95 % interval of this sample (mean 1.28, s/sqrt(n) = 0.32) is roughly mean +- 2 x 0.32
    low, high = bootstrap_ci(x)
    assert 0.6 < low < 1.28 < high < 2.0
    narrower = bootstrap_ci(x, confidence=0.5)
    assert low < narrower.low < narrower.high < high


def test_summarize_keeps_finite_values_and_passes_seed_and_resamples():
    s = summarize([3.0, np.nan, 1.0, np.inf, 2.0, 5.0, 0.5, 4.5], seed=7, n_resamples=500)
    # finite: 3, 1, 2, 5, 0.5, 4.5 -> mean 16 / 6, median (2 + 3) / 2
    assert s.n == 6 and s.mean == pytest.approx(16 / 6) and s.median == 2.5
    finite = np.array([3.0, 1.0, 2.0, 5.0, 0.5, 4.5])
    assert s.mean_ci == bootstrap_ci(finite, np.mean, seed=7, n_resamples=500)
    assert s.median_ci == bootstrap_ci(finite, np.median, seed=7, n_resamples=500)
    assert s.mean_ci != bootstrap_ci(finite, np.mean, seed=0, n_resamples=500)  # the seed matters here
    # the median interval of a 30-value sample depends on the seed and the number of resamples
    x = np.arange(30.0) ** 1.5
    s = summarize(x, seed=7, n_resamples=500)
    assert s.median_ci == bootstrap_ci(x, np.median, seed=7, n_resamples=500)
    assert s.median_ci != bootstrap_ci(x, np.median, seed=0, n_resamples=500)
    assert s.median_ci != bootstrap_ci(x, np.median, seed=7, n_resamples=2000)
    # defaults: seed 0, 2000 resamples (the signature)
    assert summarize(x).mean_ci == bootstrap_ci(x, np.mean, seed=0, n_resamples=2000)
    assert summarize(x).mean_ci != bootstrap_ci(x, np.mean, seed=1, n_resamples=2000)
    assert summarize(x).median_ci == bootstrap_ci(x, np.median, seed=0, n_resamples=2000)
    assert summarize(x).mean_ci != bootstrap_ci(x, np.mean, seed=0, n_resamples=2001)
    one = summarize([4.0])
    assert (one.n, one.mean, one.median) == (1, 4.0, 4.0) and math.isnan(one.mean_ci.low)
    empty = summarize([np.nan])
    assert empty.n == 0 and math.isnan(empty.mean) and math.isnan(empty.median)
    assert empty.mean_ci is NAN_INTERVAL and empty.median_ci is NAN_INTERVAL


def test_trajectory_save_round_trip(tmp_path):
    tr = traj([1.0, 2.0], target=2.0, beta=[0.0, 0.1])
    tr.fin_scale = np.array([1.1, 0.9])
    tr.save(str(tmp_path / "t.npz"))
    with np.load(tmp_path / "t.npz") as z:
        # every array field but the missing applied angle; fin_scale as floats
        assert "applied_beta" not in z.files
        assert set(z.files) == {"t", "output", "reference", "error", "beta", "state", "fin_force", "fin_moment",
                                "episode_return", "terminated", "target", "fin_scale"}
        np.testing.assert_array_equal(z["output"], [1.0, 2.0])
        np.testing.assert_array_equal(z["beta"], [0.0, 0.1])
        np.testing.assert_array_equal(z["fin_scale"], [1.1, 0.9])
        assert z["fin_scale"].dtype == float and float(z["target"]) == 2.0


# ----- the episode runner on a scripted env -----
class ScriptedEnv:
    """Three steps; step k returns reward k, error k, time k/2; truncates (or terminates) at `end`."""

    class spec_plane:
        output_index = 1

    def __init__(self, end=3, terminate=False, reset_applied=0.05):
        self.end, self.terminate, self.reset_applied = end, terminate, reset_applied
        self.unwrapped, self.target, self.seen = self, 4.0, []

    def reset(self, seed=None, options=None):
        self.k, self.state = 0, np.array([10.0, 20.0])
        self.seen.append((seed, options))
        info = {"time": 0.0, "reference": 0.5, "tracking_error": -0.5, "fin_force": 0.1, "fin_moment": 0.2}
        if self.reset_applied is not None:
            info["applied_bias_angle"] = self.reset_applied
        return 0.0, info

    def step(self, action):
        self.k += 1
        k = self.k
        self.state = np.array([10.0 + k, 20.0 + k])
        info = {"time": k * 0.5, "reference": 1.0, "tracking_error": float(k), "bias_angle": float(action),
                "fin_force": 0.1 * k, "fin_moment": 0.2 * k, "fin_scale": 1.1}
        if k >= 2:  # from step 2 on, the actuator model reports half the command
            info["applied_bias_angle"] = float(action) / 2
        done = k == self.end
        return float(k), float(k), done and self.terminate, done and not self.terminate, info


class CountingPolicy:
    def __init__(self):
        self.resets, self.checked = 0, None

    def check_env(self, env):
        self.checked = env

    def reset(self):
        self.resets += 1

    def act(self, obs):
        return 0.1 * (obs + 1)  # obs k -> 0.1 (k + 1)


def test_run_episode_records_every_step():
    env, policy = ScriptedEnv(), CountingPolicy()
    tr = run_episode(env, policy, seed=5, options={"target": 4.0})
    assert env.seen == [(5, {"target": 4.0})] and policy.resets == 1 and policy.checked is env
    np.testing.assert_allclose(tr.t, [0.0, 0.5, 1.0, 1.5])
    np.testing.assert_allclose(tr.output, [20.0, 21.0, 22.0, 23.0])  # state[output_index]
    np.testing.assert_allclose(tr.reference, [0.5, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(tr.error, [-0.5, 1.0, 2.0, 3.0])
    # actions from obs 0, 1, 2: 0.1, 0.2, 0.3; beta 0 at reset
    np.testing.assert_allclose(tr.beta, [0.0, 0.1, 0.2, 0.3])
    # applied: as reported at reset, the command when not reported (step 1), half of it from step 2
    np.testing.assert_allclose(tr.applied_beta, [0.05, 0.1, 0.1, 0.15])
    np.testing.assert_allclose(tr.state, [[10, 20], [11, 21], [12, 22], [13, 23]])
    np.testing.assert_allclose(tr.fin_force, [0.1, 0.1, 0.2, 0.3])
    np.testing.assert_allclose(tr.fin_moment, [0.2, 0.2, 0.4, 0.6])
    assert tr.episode_return == 6.0 and tr.terminated is False and tr.target == 4.0 and tr.fin_scale == 1.1


def test_run_episode_stops_at_termination():
    tr = run_episode(ScriptedEnv(end=2, terminate=True, reset_applied=None), CountingPolicy(), seed=None)
    assert tr.t.size == 3 and tr.terminated is True and tr.episode_return == 3.0  # rewards 1 + 2
    assert tr.applied_beta[0] == 0.0  # not reported at reset: the fin rests at 0


# ----- references -----
def test_default_reference_is_the_command_filter_and_takes_a_scalar_time():
    from bauv_gym.references import Reference

    ref = Reference()
    assert ref.kind == "filter"
    # G_c is strictly proper (relative degree 4): its step response starts at exactly 0 and ends at 1
    assert float(ref(0.0, 2.0)) == pytest.approx(0.0, abs=1e-9)
    assert float(ref(200.0, 2.0)) == pytest.approx(2.0, rel=1e-9)  # slowest pole 0.14/s: e^-28 is gone
    with pytest.raises(ValueError, match="reference='step' is not valid"):
        Reference("step")


# ----- envs: pure task functions -----
def test_outside_envelope_edge_is_inside_and_batches_are_per_vehicle():
    from bauv_gym.envs import outside_envelope

    envelope = np.array([1.0, 2.0])
    assert not outside_envelope(np.array([1.0, -2.0]), envelope)  # |x| = the envelope is still inside
    assert outside_envelope(np.array([0.0, np.nan]), envelope)  # NaN counts as outside
    # components on axis 0, three vehicles: only the second leaves (2.5 > 2)
    x = np.array([[0.5, 0.5, -1.0], [0.0, 2.5, 2.0]])
    np.testing.assert_array_equal(outside_envelope(x, envelope[:, None]), [False, True, False])


def test_finite_last_state_by_hand():
    from bauv_gym.envs import HUGE_STATE, finite_last_state

    x = np.array([np.nan, np.inf, -np.inf, 3e6, -3e6, -1.5])
    # NaN -> 0, +-inf and beyond +-1e6 -> +-1e6, the rest untouched
    np.testing.assert_array_equal(finite_last_state(x), [0.0, HUGE_STATE, -HUGE_STATE, HUGE_STATE, -HUGE_STATE, -1.5])
    assert HUGE_STATE == 1e6


def test_checked_actions_by_hand():
    from bauv_gym.envs import checked_actions

    single = checked_actions(0.25, None, 1.2)
    assert single.shape == (1, 1) and single.dtype == float and single[0, 0] == 0.25
    assert checked_actions(np.array([[3]]), None, 1.2).dtype == float  # an int is a real number
    batch = checked_actions([0.1, -0.2, 0.3], 3, 1.2)
    np.testing.assert_array_equal(batch, [[0.1], [-0.2], [0.3]])
    np.testing.assert_array_equal(checked_actions(np.array([[0.1], [0.2]]), 2, 1.2), [[0.1], [0.2]])
    with pytest.raises(ValueError, match="must be real numbers"):
        checked_actions("0.1", None, 1.2)
    with pytest.raises(ValueError, match="must hold one bias angle"):
        checked_actions([0.1, 0.2], None, 1.2)
    with pytest.raises(ValueError, match=r"per env, shape \(3, 1\)"):
        checked_actions([0.1, 0.2], 3, 1.2)
    with pytest.raises(ValueError, match=r"per env, shape \(2, 1\)"):
        checked_actions(np.zeros((2, 2)), 2, 1.2)
    with pytest.raises(ValueError, match=r"not finite; the bias angle must lie in \[-1.2, 1.2\]"):
        checked_actions([0.1, np.inf], 2, 1.2)


# ----- servo regulator: design record, order limit, argument checks -----
def dive_servo(**design):
    import gymnasium as gym

    from baselines import make_controller

    return make_controller("servo", gym.make("BAUVDive-v0", observation="state"), **design)


def test_servo_design_records_the_internal_model():
    ctrl = dive_servo(k=1)
    w = ctrl.nominal_plant.fin_omega
    # eq. 4.19 / 4.20 with k = 1: G1 = diag(0, [0 -w; w 0]), G2 = (b, 0, b), b = 0.5
    np.testing.assert_array_equal(ctrl.servo.G1, [[0.0, 0.0, 0.0], [0.0, 0.0, -w], [0.0, w, 0.0]])
    np.testing.assert_array_equal(ctrl.servo.G2, [0.5, 0.0, 0.5])


def test_max_order_keeps_the_top_harmonic_below_nyquist():
    from baselines.servo import max_order

    # k w T < pi: w T = 2 pi / 16 -> k < 8 -> 7; w T = 1 -> k < 3.14 -> 3; w T = pi -> none -> 0
    assert max_order(2 * math.pi, 1 / 16) == 7
    assert max_order(1.0, 1.0) == 3
    assert max_order(math.pi, 1.0) == 0
    assert max_order(4.0, 1.0) == 0  # pi / 4 < 1: clipped at 0, not negative


def test_servo_default_internal_weight_depends_on_the_order():
    # k = 0: the thesis weight 1.0; k >= 1: this package's dive default 2e3 (baselines/servo.py DEFAULT_DESIGN)
    assert dive_servo(k=0).q_internal == 1.0
    assert dive_servo(k=1).q_internal == 2e3
    assert dive_servo(k=2).q_internal == 2e3


def test_servo_passes_each_weight_to_the_design():
    ctrl = dive_servo(k=1, r=2e-4, q_plant=3.0, q_internal=50.0, b=0.25)
    assert ctrl.servo.r == 2e-4
    # Q = diag(q_plant x 4 dive states, q_internal x 3 internal states), eq. 4.25
    np.testing.assert_array_equal(np.diag(ctrl.servo.Q), [3.0] * 4 + [50.0] * 3)
    np.testing.assert_array_equal(ctrl.servo.G2, [0.25, 0.0, 0.25])


@pytest.mark.parametrize("name", ["r", "q_plant", "q_internal", "b"])
@pytest.mark.parametrize("value", [-1.0, 1e13])  # below 0, above MAX_WEIGHT = 1e12
def test_servo_weight_errors_name_the_argument_and_its_range(name, value):
    with pytest.raises(ValueError, match=rf"^{name}={value!r} is not valid; it must be a finite number in \(0, 1000000000000.0\)$"):
        dive_servo(**{name: value})


def test_servo_order_and_unknown_key_errors_name_themselves():
    with pytest.raises(ValueError, match=r"^k=-1 is not valid; it must be an integer in \[0, "):
        dive_servo(k=-1)
    with pytest.raises(ValueError, match=r"unknown design argument\(s\) \['weight'\] for controller 'servo'"):
        dive_servo(weight=1.0)


def test_servo_refuses_weights_without_an_accurate_riccati_solution():
    # r / q = 1e22: no LQR solution; r / q_plant = 1 with q_internal = b = 1e11 (k = 3): a "solution" whose
    # closed loop is not stable (|z| slightly above 1). Both errors name every weight. (python-control's
    # numerics decide where these limits fall; both weight sets lie inside the accepted (0, 1e12).)
    with pytest.raises(ValueError, match=r"^servo design with k=2, r=1e\+11, q_plant=1e-11, q_internal=1e-11, b=1e-11 "
                                         r"has no LQR solution \("):
        dive_servo(k=2, r=1e11, q_plant=1e-11, q_internal=1e-11, b=1e-11)
    with pytest.raises(ValueError, match=r"^servo design with k=3, r=1e-11, q_plant=1e-11, q_internal=1e\+11, b=1e\+11 is not "
                                         r"a stabilising LQR gain \(closed-loop \|z\| = 1\.\d+\); "
                                         r"the weights are too far apart for an accurate Riccati solution$"):
        dive_servo(k=3, r=1e-11, q_plant=1e-11, q_internal=1e11, b=1e11)


def test_periodic_loop_radius_refuses_a_period_that_does_not_divide_the_fin_period():
    from baselines.servo import periodic_loop_radius

    ctrl = dive_servo(k=1)
    plant = ctrl.nominal_plant
    with pytest.raises(ValueError, match="^the control period must divide the fin period for a one-period monodromy$"):
        periodic_loop_radius(plant, 1.0 / (plant.fin_frequency * 10.5), ctrl.servo)  # 10.5 steps a period


# ----- actuator closed forms (rate limiter + first-order lag), hand-solved -----
def test_lag_knee_without_a_ramp():
    from bauv_gym.actuator import lag_knee

    # no rate limit, or the limiter already at the command: no ramp (s* = 0, ramp rate 0), lag unchanged
    assert lag_knee(1.0, 0.0, 0.3, math.inf, 0.5, 0.1) == (0.0, 0.0, 0.3)
    assert lag_knee(1.0, 1.0, 0.3, 2.0, 0.5, 0.1) == (0.0, 0.0, 0.3)


def test_lag_knee_inside_the_step():
    from bauv_gym.actuator import lag_knee

    # c ramps 0 -> 1 at 10 /s: s* = 0.1 s, rho = +10. tau = 0: a follows c, a(s*) = 1.
    assert lag_knee(1.0, 0.0, 0.0, 10.0, 0.0, 0.5) == pytest.approx((0.1, 10.0, 1.0))
    # tau = 1 s, a(0) = 0: a' = (10 s - a) / tau -> a(s) = 10 (s - tau (1 - e^{-s/tau})); a(0.1) = 0.0483742
    s_star, rho, a_star = lag_knee(1.0, 0.0, 0.0, 10.0, 1.0, 0.5)
    assert (s_star, rho) == pytest.approx((0.1, 10.0)) and a_star == pytest.approx(10 * (0.1 - (1 - math.exp(-0.1))))
    # ramp down 0.5 -> -0.5 at 4 /s: s* = 0.25 s, rho = -4
    assert lag_knee(-0.5, 0.5, 0.5, 4.0, 0.0, 0.5) == pytest.approx((0.25, -4.0, -0.5))


def test_lagged_at_after_the_knee():
    from bauv_gym.actuator import lagged_at

    # after the knee s* = 1 s the lag relaxes to u = 2 from a* = 1 with tau = 0.5 s:
    # a(1.5) = 2 + (1 - 2) e^{-(1.5 - 1) / 0.5} = 2 - e^{-1}
    tau, s = 0.5, 1.5
    got = lagged_at(s, math.exp(-s / tau), 2.0, 0.0, 0.0, tau, 1.0, 4.0, 1.0)
    assert got == pytest.approx(2.0 - math.exp(-1.0))


# ----- disturbances -----
def test_current_step_is_the_documented_gauss_markov_update():
    from bauv_gym.disturbances import current_step

    # V+ = mean + decay (V - mean) + std xi = 0.5 + 0.9 x 0.5 + 0.1 x 2 = 1.15
    assert current_step(1.0, 0.5, 0.9, 0.1, 2.0) == pytest.approx(1.15)
    assert current_step(0.0, 0.5, 0.9, 0.1, -1.0) == pytest.approx(0.5 - 0.45 - 0.1)


def test_range_draw_fixed_draws_nothing_and_a_range_draws_uniform():
    from bauv_gym.disturbances import Range

    rng = np.random.default_rng(3)
    assert Range(2.0, 2.0).draw(rng) == 2.0
    assert rng.random() == np.random.default_rng(3).random()  # the fixed part left the stream alone
    rng = np.random.default_rng(3)
    got = Range(1.0, 3.0).draw(rng)
    assert got == np.random.default_rng(3).uniform(1.0, 3.0) and 1.0 < got < 3.0


def test_an_infinite_current_std_is_refused():
    from bauv_gym.disturbances import disturbance_spec

    with pytest.raises(ValueError, match=r"disturbance\['current'\]\['std'\]=inf is not valid"):
        disturbance_spec({"current": {"std": math.inf, "time_constant": 5.0}})


def test_wave_at_a_given_frequency_and_the_current_start():
    from bauv_gym.disturbances import disturbance_spec, draw_disturbance

    # a fixed 0.25 Hz wave: w_w = 2 pi 0.25 = pi / 2 rad/s, not the fin's 7 rad/s
    spec = disturbance_spec({"wave": {"force": 0.1, "frequency": 0.25}})
    assert draw_disturbance(np.random.default_rng(0), spec, fin_omega=7.0).wave_omega == pytest.approx(math.pi / 2)
    # a drawn frequency is the first draw: 2 pi U(0.2, 0.3)
    spec = disturbance_spec({"wave": {"force": 0.1, "frequency": (0.2, 0.3)}})
    expected = 2 * math.pi * np.random.default_rng(1).uniform(0.2, 0.3)
    assert draw_disturbance(np.random.default_rng(1), spec, fin_omega=7.0).wave_omega == pytest.approx(expected)
    # current 0.3 m/s, std 0.1: the stationary start is mean + std xi, xi the only draw (all else fixed)
    spec = disturbance_spec({"current": {"speed": 0.3, "std": 0.1, "time_constant": 10.0}})
    xi = np.random.default_rng(2).standard_normal()
    assert draw_disturbance(np.random.default_rng(2), spec, fin_omega=7.0).current_start == pytest.approx(0.3 + 0.1 * xi)
    # no current noise: the start is the mean and nothing is drawn
    rng = np.random.default_rng(2)
    draw = draw_disturbance(rng, disturbance_spec({"current": {"speed": 0.3}}), fin_omega=7.0)
    assert draw.current_start == 0.3 and rng.random() == np.random.default_rng(2).random()


def test_disturbance_load_and_current_decay_by_hand():
    from bauv_gym.disturbances import current_decay, disturbance_load, disturbance_spec

    # (F_0 + A_F s, M_0 + A_M s) at s = 0.5: (1 + 0.2, 2 + 0.3)
    assert disturbance_load(0.5, 1.0, 2.0, 0.4, 0.6) == pytest.approx((1.2, 2.3))
    assert current_decay(disturbance_spec({"current": {"speed": 0.3}}), 0.5) == (1.0, 0.0)  # constant current
    # T = 10 s, T_c = 0.5 s: decay e^-0.05, drive 0.1 sqrt(1 - e^-0.1)
    decay, drive = current_decay(disturbance_spec({"current": {"std": 0.1, "time_constant": 10.0}}), 0.5)
    assert decay == pytest.approx(math.exp(-0.05)) and drive == pytest.approx(0.1 * math.sqrt(1 - math.exp(-0.1)))


# ----- evaluation.run_episodes: the batched driver on the native vector env -----
SHORT_STATE = {"observation": "state", "episode_duration": 0.1}  # ceil(0.1 / (1/128)) = 13 steps, 14 rows
BATCH_SEEDS = [1, 2, 3, 1]
# vehicles 0 and 3 share seed and options (one reset group); 2 starts at w = 4.99 m/s, next to the 5 m/s envelope
BATCH_OPTIONS = [None, {"target": -0.5, "fin_scale": 1.2}, {"initial_state": [4.99, 0.0, 0.0, 0.0], "target": 0.0}, None]


class ScriptedGain:
    """A policy without `batch`: act maps observations (obs_dim,) -> (1,) or (n, obs_dim) -> (n,)."""

    def reset(self, env=None):
        pass

    def act(self, obs):
        return np.atleast_1d(0.05 + 0.1 * np.tanh(np.asarray(obs)[..., 0])).astype(np.float32)


def _single_and_batched(policy_single, policy_batch):
    import gymnasium as gym

    from bauv_gym.evaluation import run_episodes

    env = gym.make("BAUVDive-v0", **SHORT_STATE)
    singles = [run_episode(env, policy_single, seed=s, options=o) for s, o in zip(BATCH_SEEDS, BATCH_OPTIONS)]
    vector_env = gym.make_vec("BAUVDive-v0", num_envs=len(BATCH_SEEDS), **SHORT_STATE)
    return singles, run_episodes(vector_env, policy_batch, BATCH_SEEDS, BATCH_OPTIONS)


def _assert_same_trajectory(a, b):
    for name in ("t", "output", "reference", "error", "beta", "state", "fin_force", "fin_moment", "applied_beta"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=1e-12, err_msg=name)
    assert b.episode_return == pytest.approx(a.episode_return, rel=1e-12)
    assert (b.terminated, b.target, b.fin_scale) == (a.terminated, a.target, a.fin_scale)


@pytest.mark.slow
def test_run_episodes_records_each_vehicle_up_to_its_own_end():
    singles, batched = _single_and_batched(ScriptedGain(), ScriptedGain())
    # 13 steps + the reset row; vehicle 2 leaves the envelope on its first step (2 rows) and its
    # autoreset episode after that is not recorded
    assert [traj.t.size for traj in batched] == [14, 14, 2, 14]
    assert [traj.terminated for traj in batched] == [False, False, True, False]
    for a, b in zip(singles, batched):
        _assert_same_trajectory(a, b)
        assert b.t[0] == 0.0 and b.beta[0] == 0.0  # row 0 is the reset: no action yet
        assert b.t[1] == pytest.approx(1 / 128)
    # the scripted action at step 1: 0.05 + 0.1 tanh(obs[0]); vehicle 1 is given its options
    assert batched[1].target == -0.5 and batched[1].fin_scale == 1.2
    assert batched[0].target != -0.5 and batched[0].fin_scale != 1.2
    # vehicle 2: terminated with 0.1 - 1/128 s left: -100 (0.1 - 0.0078125) = -9.21875 plus a small step cost
    assert -9.3 < batched[2].episode_return < -9.21875
    # the same seed and options give the same episode (vehicles 0 and 3)
    _assert_same_trajectory(batched[0], batched[3])


def test_run_episodes_uses_a_controllers_batch_and_matches_run_episode():
    import gymnasium as gym

    from baselines import make_controller

    ctrl = make_controller("servo", gym.make("BAUVDive-v0", **SHORT_STATE), k=0)
    singles, batched = _single_and_batched(ctrl, ctrl)
    for a, b in zip(singles, batched):
        _assert_same_trajectory(a, b)
    assert np.abs(batched[1].beta[1:]).max() > 0.1  # the servo acts (a zero policy would hide swapped actions)


def test_run_episodes_wants_one_seed_and_one_options_per_vehicle():
    import gymnasium as gym

    from bauv_gym.evaluation import run_episodes

    vector_env = gym.make_vec("BAUVDive-v0", num_envs=2, **SHORT_STATE)
    with pytest.raises(ValueError, match=r"^3 seeds and 2 options for a vector env of num_envs=2; give one each$"):
        run_episodes(vector_env, ScriptedGain(), [1, 2, 3], [None, None])
    with pytest.raises(ValueError, match=r"^2 seeds and 1 options for a vector env of num_envs=2; give one each$"):
        run_episodes(vector_env, ScriptedGain(), [1, 2], [None])
    # options=None: every vehicle takes the default reset
    first, second = run_episodes(vector_env, ScriptedGain(), [5, 5])
    _assert_same_trajectory(first, second)
    # the same option keys with other values are other resets: each vehicle gets its own target
    first, second = run_episodes(vector_env, ScriptedGain(), [5, 5], [{"target": -0.5}, {"target": 0.25}])
    assert (first.target, second.target) == (-0.5, 0.25)
    assert first.reference[-1] < 0 < second.reference[-1]


def test_run_episodes_checks_the_controller_against_the_vector_env():
    import gymnasium as gym

    from baselines import make_controller
    from bauv_gym.evaluation import run_episodes

    ctrl = make_controller("servo", gym.make("BAUVDive-v0", **SHORT_STATE), k=0)  # designed at 8 Hz
    vector_env = gym.make_vec("BAUVDive-v0", num_envs=2, fin_frequency=6.0, **SHORT_STATE)
    with pytest.raises(ValueError, match="fin frequency 8 Hz.*fin frequency 6 Hz"):
        run_episodes(vector_env, ctrl, [1, 2])


# ----- baselines.base: Controller.batch (BatchPolicy), predict, DesignEnv -----
def _dive(mode="state", **kwargs):
    import gymnasium as gym

    return gym.make("BAUVDive-v0", **{**SHORT_STATE, "observation": mode, **kwargs})


def _observations(n, dim, steps=4):
    return np.random.default_rng(11).uniform(-0.5, 0.5, size=(steps, n, dim))


@pytest.mark.parametrize("name, mode, k", [("servo", "state", {"k": 1}), ("adaptive-dive", "output", {})])
def test_batch_policy_gives_each_episode_what_act_gives_it_alone(name, mode, k):
    """servo is vectorised (one member, a batch axis), adaptive-dive keeps one copy per episode:
    either way row i of every step equals a lone controller fed row i's observations."""
    import copy

    from baselines import make_controller

    ctrl = make_controller(name, _dive(mode), **k)
    dim = ctrl.designed_for.observation_shape[0]
    obs = _observations(3, dim)
    batch = ctrl.batch(3)
    assert batch.n == 3 and batch.observes == ctrl.observes
    batch.reset()
    lone = [copy.deepcopy(ctrl) for _ in range(3)]
    for c in lone:
        c.reset()
    for step in obs:
        got = batch.act(step)
        assert got.shape == (3,) and got.dtype == np.float32
        np.testing.assert_array_equal(got, [c.act(row)[0] for c, row in zip(lone, step)])
    # reset starts every episode again: the first step's actions come back
    batch.reset(_dive(mode))
    again = make_controller(name, _dive(mode), **k)
    np.testing.assert_array_equal(batch.act(obs[0]), [again.batch(1).act(row[None])[0] for row in obs[0]])


def test_batch_policy_refuses_another_env_and_bad_shapes_and_sizes():
    import gymnasium as gym

    from baselines import make_controller
    from baselines.base import checked_batch_size

    ctrl = make_controller("servo", _dive(), k=0)
    batch = ctrl.batch(2)
    with pytest.raises(ValueError, match="plane 'dive'.*plane 'yaw'"):
        batch.reset(gym.make_vec("BAUVYaw-v0", num_envs=2, observation="state"))
    with pytest.raises(ValueError, match=r"^controller 'servo' batch of 2: observations must have shape \(2, 9\); got \(9,\)$"):
        batch.act(np.zeros(9))
    assert checked_batch_size(1) == 1 and checked_batch_size(4.0) == 4 and type(checked_batch_size(4.0)) is int
    for bad in (0, -1, 2.5):
        with pytest.raises(ValueError, match=rf"^n={bad!r} is not valid; a batch has an integer number of episodes >= 1$"):
            checked_batch_size(bad)


def test_predict_keeps_one_controller_per_env_and_resets_on_episode_start():
    from baselines import make_controller

    # the servo's integrator makes its action depend on the history (adaptive-dive saturates here on either history)
    ctrl = make_controller("servo", _dive(), k=1)
    dim = ctrl.designed_for.observation_shape[0]
    obs = _observations(2, dim, steps=3)
    fresh = make_controller("servo", _dive(), k=1)
    lone = [fresh.batch(1) for _ in range(2)]
    for b in lone:
        b.reset()
    for step in obs:
        actions, state = ctrl.predict(step)
        assert state is None and actions.shape == (2, 1) and actions.dtype == np.float32
        np.testing.assert_array_equal(actions[:, 0], [b.act(row[None])[0] for b, row in zip(lone, step)])
    # episode_start[1]: env 1 starts again (its first action comes back), env 0 goes on
    actions, _ = ctrl.predict(obs[0], episode_start=np.array([False, True]))
    restarted = fresh.batch(1)
    restarted.reset()
    assert actions[1, 0] == restarted.act(obs[0][1][None])[0]
    assert actions[0, 0] == lone[0].act(obs[0][0][None])[0]
    assert actions[1, 0] != lone[1].act(obs[0][1][None])[0]  # without the restart env 1 would act otherwise
    # one observation (not a batch): one action of shape (1,), from copy 0
    single, _ = ctrl.predict(obs[1][0])
    assert single.shape == (1,)


def test_design_env_matches_within_a_relative_1e_9():
    from baselines.base import DesignEnv

    d = DesignEnv("dive", 8.0, 1 / 128, "state", (9,))
    assert d.matches(d._replace(fin_frequency=8.0 * (1 + 5e-10)))
    assert not d.matches(d._replace(fin_frequency=8.0 * (1 + 5e-9)))
    assert not d.matches(d._replace(control_period=1 / 128 * (1 + 5e-9)))
    assert not d.matches(d._replace(plane="yaw"))
    assert not d.matches(d._replace(observation_mode="output"))
    assert not d.matches(d._replace(observation_shape=(10,)))
    assert d.describe() == "plane 'dive', fin frequency 8 Hz, control period 0.0078125 s, observation 'state'"
    assert DesignEnv.of(_dive()) == d


# ----- baselines.adaptive_yaw: the law over three steps, the reference rate, argument errors -----
def _yaw_obs(psi, psi_ref, yaw_rate):
    # the yaw env's state observation (observation_layout): psi, psi_r, e, fin phase (2), state (v, r, psi, X, Y)
    return np.array([psi, psi_ref, psi - psi_ref, 0.0, 1.0, 0.0, yaw_rate, psi, 0.0, 0.0])


def _adaptive_yaw(**design):
    import gymnasium as gym

    from baselines import make_controller

    return make_controller("adaptive-yaw", gym.make("BAUVYaw-v0", observation="state"), **design)


def test_adaptive_yaw_integral_accumulates_over_steps():
    lam, mu, k0, gamma = 0.01, 40.0, 20.0, 2.0
    ctrl = _adaptive_yaw(lam=lam, mu=mu, k_hat0=k0, gamma=gamma, reference_rate=False)
    T = ctrl.control_period
    e1 = 0.3 + lam * (0.1 - 0.2)  # the same observation every step: e1 = r + lam (psi - psi_r)
    k = [k0, k0 + T * e1**2 / gamma, k0 + 2 * T * e1**2 / gamma]  # K_hat += T e1^2 / gamma each step
    # u_k = -K_k e1 + mu * T * (u_f,0 + ... + u_f,k-1), u_f,j = -K_j e1
    expected = [-k[0] * e1, -k[1] * e1 + mu * T * (-k[0] * e1), -k[2] * e1 + mu * T * (-k[0] * e1 - k[1] * e1)]
    got = [ctrl.act(_yaw_obs(0.1, 0.2, 0.3))[0] for _ in range(3)]
    assert got == pytest.approx(expected, rel=1e-6)


def test_adaptive_yaw_reference_rate_is_the_backward_difference():
    ctrl = _adaptive_yaw()
    T = ctrl.control_period
    ctrl.act(_yaw_obs(0.0, 0.02, 0.0))
    ctrl.act(_yaw_obs(0.0, 0.03, 0.0))
    # e1 = (r - (0.03 - 0.02) / T) + lam (psi - psi_r), lam = 0.01
    assert float(ctrl.e1) == pytest.approx(-0.01 / T + 0.01 * (0.0 - 0.03), rel=1e-9)


@pytest.mark.parametrize("name", ["lam", "mu", "k_hat0", "gamma"])
def test_adaptive_yaw_argument_errors_name_the_argument(name):
    with pytest.raises(ValueError, match=rf"^{name}=-1.0 is not valid; it must be a finite number in \(0, inf\)$"):
        _adaptive_yaw(**{name: -1.0})
    with pytest.raises(ValueError, match=r"^unknown design argument\(s\) \['K0'\] for controller 'adaptive-yaw'; valid: lam "):
        _adaptive_yaw(K0=1.0)


def _recording_controller():
    from baselines.base import Controller

    class Recording(Controller):
        """Not vectorised: one member per episode, each telling how it was reset."""

        name, planes, observation_mode, observes = "recording", ("dive",), "output", "its output"

        def _design(self):
            pass

        def _reset(self):
            self.last_reset = "plain"  # an attribute of the member itself (the members are shallow copies)

        def _reset_member(self, env, index):
            self.last_reset = ("member", env, index)

        def _act(self, obs):
            return float(obs[0])

    return Recording(_dive("output"))


def test_batch_reset_on_a_vector_env_resets_each_member_with_its_index():
    import gymnasium as gym

    batch = _recording_controller().batch(3)
    vector_env = gym.make_vec("BAUVDive-v0", num_envs=3, **{**SHORT_STATE, "observation": "output"})
    batch.reset(vector_env)
    # the oracle's hook: member i gets (env, i); without an env every member gets a plain reset
    assert [m.last_reset for m in batch._members] == [("member", vector_env, i) for i in range(3)]
    batch.reset()
    assert [m.last_reset for m in batch._members] == ["plain"] * 3
    np.testing.assert_array_equal(batch.act(np.array([[0.5, 0, 0, 0, 0], [-0.25, 0, 0, 0, 0], [2.0, 0, 0, 0, 0]])),
                                  np.array([0.5, -0.25, 2.0], dtype=np.float32))


def test_float32_observations_act_as_float64_ones():
    """SB3 and the envs hand float32 observations: the controller computes in float64 either way."""
    from baselines import make_controller

    ctrl = make_controller("servo", _dive(), k=1)
    obs32 = _observations(3, 9, steps=3).astype(np.float32)
    one = [ctrl.act(o) for o in obs32[:, 0]]
    ctrl.reset()
    np.testing.assert_array_equal([ctrl.act(o.astype(np.float64)) for o in obs32[:, 0]], one)
    batch = ctrl.batch(3)
    batch.reset()
    got32 = [batch.act(o) for o in obs32]
    batch.reset()
    np.testing.assert_array_equal([batch.act(o.astype(np.float64)) for o in obs32], got32)


def test_act_on_the_wrong_shape_says_what_to_use():
    from baselines import make_controller

    ctrl = make_controller("servo", _dive(), k=0)
    with pytest.raises(ValueError, match=r"^controller 'servo' was designed for plane 'dive', .*, observation shape \(9,\); got an "
                                         r"observation of shape \(2, 9\) \(another plane, observation mode or a batch: use "
                                         r"predict\(\) for batches\)$"):
        ctrl.act(np.zeros((2, 9)))


# ----- realism: the reset draws and a one-step delay -----
def test_reset_draws_come_in_order_and_nothing_is_drawn_for_a_feature_that_is_off():
    from bauv_gym.realism import draw_episode_realism, realism_config

    envelope = np.array([5.0, 5.0, 10.0, 1.4])
    settings = {"sensor_bias_std": {"w": 0.2, "z": 0.1}, "sensor_noise_std": {"q": 0.05}}
    cfg = realism_config("dive", ("w", "q", "z", "theta"), 2, envelope, "state", 1 / 128, 1.22, "thesis", settings)
    drawn = draw_episode_realism(np.random.default_rng(3), cfg, 2 * math.pi * 8)
    assert drawn.disturbance is None  # disturbance off: nothing drawn for it, so the bias is the stream's first draw
    rng = np.random.default_rng(3)
    # one normal per state, times its std (0 where none); then the noise block, 256 steps x (4 states + the current's)
    np.testing.assert_array_equal(drawn.sensor_bias, np.array([0.2, 0.0, 0.1, 0.0]) * rng.standard_normal(4))
    np.testing.assert_array_equal(drawn.noise, rng.standard_normal((256, 5)))


def test_a_one_step_delay_applies_each_command_one_step_late():
    from bauv_gym.envs import BAUVDiveEnv

    env = BAUVDiveEnv(observation="state", actuator_delay_steps=1)
    env.reset(seed=0)
    applied = [env.step(np.array([a], dtype=np.float32))[4]["applied_bias_angle"] for a in (0.25, -0.5, 0.125)]
    # the command leaves the one-slot delay line a step later: 0 (the line starts empty), 0.25, -0.5
    assert applied == [0.0, 0.25, -0.5]


REALISM_ARGS = ("dive", ("w", "q", "z", "theta"), 2, np.array([5.0, 5.0, 10.0, 1.4]), "state", 1 / 128, 1.22, "thesis")


def test_initial_state_range_bounds_by_hand():
    from bauv_gym.realism import realism_config

    # a sequence, one entry per state: a bound b gives (-b, b), a pair is taken as it is (low = high allowed),
    # and a bound equal to the envelope (theta: 1.4 rad) is still inside
    cfg = realism_config(*REALISM_ARGS, {"initial_state_range": [0.1, (0.2, 0.2), 0.5, 1.4]})
    np.testing.assert_array_equal(cfg.initial_low, [-0.1, 0.2, -0.5, -1.4])
    np.testing.assert_array_equal(cfg.initial_high, [0.1, 0.2, 0.5, 1.4])
    with pytest.raises(ValueError, match=r"^initial_state_range\['theta'\]=\(-1.5, 1.5\) leaves the safe envelope \|theta\| <= 1.4$"):
        realism_config(*REALISM_ARGS, {"initial_state_range": {"theta": 1.5}})


@pytest.mark.parametrize("settings, message", [
    ({"initial_state_range": {"z": -0.1}}, "initial_state_range['z']=-0.1 is not valid; it must be a finite number >= 0.0 (a symmetric bound)"),
    ({"initial_state_range": {"z": math.inf}}, "initial_state_range['z']=inf is not valid; it must be a finite number >= 0.0 (a symmetric bound)"),
    ({"initial_state_range": {"z": ("a", "b")}}, "initial_state_range['z']=('a', 'b') is not valid; give a bound >= 0 or a finite (low, high) pair"),
    ({"sensor_noise_std": {"z": -1.0}}, "sensor_noise_std['z']=-1.0 is not valid; it must be a finite number >= 0.0 (unit of the entry)"),
    ({"initial_state_range": 0.5}, "initial_state_range=0.5 is not valid; give {state name: bound or (low, high)} or 4 entries"),
])
def test_realism_entry_errors_name_the_entry_and_its_range(settings, message):
    from bauv_gym.realism import realism_config

    with pytest.raises(ValueError) as err:
        realism_config(*REALISM_ARGS, settings)
    assert str(err.value) == message


def test_design_env_of_a_sync_vector_env_is_its_first_env():
    import gymnasium as gym

    from baselines.base import DesignEnv

    sync = gym.vector.SyncVectorEnv([lambda: _dive(), lambda: _dive(fin_frequency=6.0)])
    assert DesignEnv.of(sync) == DesignEnv.of(_dive())  # envs[0], 8 Hz, not envs[1]'s 6 Hz


def test_controller_keeps_its_design_and_refuses_a_vector_env_by_name():
    import gymnasium as gym

    from baselines import make_controller

    assert make_controller("servo", _dive(), k=1, r=2e-4).design == {"k": 1, "r": 2e-4}
    vector_env = gym.make_vec("BAUVDive-v0", num_envs=2, observation="state")
    with pytest.raises(ValueError) as err:
        make_controller("servo", vector_env, k=0)
    assert str(err.value) == ("controller 'servo' is designed on a single env (gym.make), not on a vector env "
                              f"({type(vector_env.unwrapped).__name__}, num_envs=2); build it on gym.make(...) with the same "
                              "settings and pass the batch of observations to predict()")


# ----- params (run 4) -----
def test_a_fin_vector_of_the_wrong_length_is_refused_by_name():
    from bauv_gym.params import FinCoefficients

    nine = (0.0,) * 9
    with pytest.raises(ValueError) as err:
        FinCoefficients(f_a=nine, f_b=nine, m_a=(0.0,) * 8, m_b=nine)
    assert str(err.value) == "m_a has 8 entries; expected 9 (M = 4)"  # 2 M + 1 = 9 for M = 4


def test_scaled_fins_are_multiplied_entry_by_entry():
    from bauv_gym.params import FINS_SEC_3_3

    # scalar 0.5: f_b c0 = 68.9975 / 2 = 34.49875, m_b c0 = -0.4986 / 2 = -0.2493
    half = FINS_SEC_3_3.scaled(0.5)
    assert half.f_b[0] == pytest.approx(34.49875) and half.m_b[0] == pytest.approx(-0.2493)
    # (9, 4) array: column f_a times 2 (f_a s1 -40.0893 -> -80.1786), the rest times 0.25 (f_b c0 -> 17.249375)
    factors = np.full((9, 4), 0.25)
    factors[:, 0] = 2.0
    mixed = FINS_SEC_3_3.scaled(factors)
    assert mixed.f_a[1] == pytest.approx(-80.1786) and mixed.f_b[0] == pytest.approx(17.249375)


def test_with_fins_swaps_only_the_fin_set():
    from bauv_gym.params import FINS_SEC_3_3, FINS_SEC_6_4, DivePlant

    plant = DivePlant(fin_frequency=6.0).with_fins(FINS_SEC_6_4)
    assert plant.fins == FINS_SEC_6_4 and plant.fins != FINS_SEC_3_3 and plant.fin_frequency == 6.0


def test_dive_coefficients_carry_the_hull_inertia():
    from bauv_gym.params import DivePlant, dive_coefficients

    assert dive_coefficients(DivePlant()).inertia_y == 0.5732  # I_y, App. I.1, copied unchanged


# ----- baselines/_design.py (run 4) -----
def test_unknown_design_keys_list_every_valid_key_with_its_meaning():
    from baselines._design import check_design_keys

    with pytest.raises(ValueError) as err:
        check_design_keys("servo", {"q": 1, "kk": 2, "k": 0}, {"k": "internal-model order", "r": "effort weight"})
    # unknown keys sorted, the valid ones joined by ", " as "key (meaning)"
    assert str(err.value) == ("unknown design argument(s) ['kk', 'q'] for controller 'servo'; "
                              "valid: k (internal-model order), r (effort weight)")


def test_positive_float_is_an_open_interval():
    from baselines._design import positive_float

    assert positive_float("r", "0.5", upper=1.0) == 0.5
    for bad in (0.0, 1.0):  # both ends are outside (0, 1)
        with pytest.raises(ValueError, match=rf"^r={bad!r} is not valid; it must be a finite number in \(0, 1.0\)$"):
            positive_float("r", bad, upper=1.0)
    with pytest.raises(ValueError, match=r"^r='x' is not valid; it must be a number in \(0, inf\)$"):
        positive_float("r", "x")


def test_non_negative_int_is_a_closed_integer_range():
    from baselines._design import non_negative_int

    assert non_negative_int("k", 3, 3) == 3 and non_negative_int("k", 2.0, 3) == 2 and non_negative_int("k", 0, 3) == 0
    for bad in (True, 1.5, 4, -1):  # a bool, a non-integral float, above and below [0, 3]
        with pytest.raises(ValueError, match=rf"^k={bad!r} is not valid; it must be an integer in \[0, 3\]$"):
            non_negative_int("k", bad, 3)


# ----- bauv_gym/wrappers.py (run 4) -----
def _raw_dive(**kwargs):
    from bauv_gym.envs import BAUVDiveEnv

    return BAUVDiveEnv(observation="state", **kwargs)


def test_bias_angle_rounds_once_from_the_float64_product():
    from bauv_gym.wrappers import bias_angle

    # a float32 action is widened to float64, multiplied, then rounded to float32 once: for these three
    # actions that differs in the last bit from a product taken in float32 (float32(0.1) is not 0.1)
    a = np.float32([-0.918053, 0.4589931, 0.87014484])
    expected = np.float32([float(v) * 0.1 for v in a])
    np.testing.assert_array_equal(bias_angle(a, 0.1), expected)
    assert not np.array_equal(expected, a * np.float32(0.1))  # the check can tell the two apart


def test_features_and_the_integral_are_clipped_at_both_signs():
    from bauv_gym.wrappers import FEATURE_SPECS, integrate_error, rl_features

    spec = FEATURE_SPECS["dive"]  # e_s 0.5 m, T_i 5 s: the integral saturates at 10 * 0.5 * 5 = 25
    obs = np.float32([0.0, 0.0, -100.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0])  # error -100 m
    assert integrate_error(np.float32(-24.99), obs, 1.0, spec) == -25.0
    assert rl_features(obs, np.float32(0.0), spec)[0] == -10.0  # -100 / 0.5 = -200, clipped to -10


def test_applied_angle_feature_is_the_last_entry_over_the_scale():
    from bauv_gym.wrappers import FEATURE_SPECS, rl_features

    # y, r, e, sin, cos, w, q, z, theta, applied beta = 0.05 rad; scale 0.1 rad -> 0.5 (theta 0.03 and r 1.0 are
    # the neighbours a wrong index would read; 0.05 * 0.1 = 0.005 the product a wrong operator would give)
    obs = np.float32([1.2, 1.0, 0.2, 0.6, 0.8, 0.1, -0.2, 1.2, 0.03, 0.05])
    f = rl_features(obs, np.float32(0.0), FEATURE_SPECS["dive"], applied_scale=0.1)
    assert f.shape == (10,) and f[-1] == pytest.approx(0.5, rel=1e-6)


def test_env_kind_learner_reward_is_linear_in_the_cost_rate():
    from bauv_gym.wrappers import RLConfig, RLWrapper, RewardParams, learner_reward

    p = RewardParams("env", 0.01, 1.0, 0.0, 0.01)
    # env reward -0.5 over 5 steps of 0.01 s: cost rate 0.5 / 0.05 = 10 /s -> 1 - 0.01 * 10 = 0.9 (sqrt would give 0.968)
    assert learner_reward(-0.5, 5, False, p) == pytest.approx(0.9)
    env = RLWrapper(_raw_dive(), RLConfig(bias_limit=0.1, repeat=2, reward_kind="env", reward_scale=0.01))
    assert env.reward_params.kind == "env"
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.array([0.5], dtype=np.float32))
    dt = env.unwrapped.control_period
    assert reward == pytest.approx(1.0 - 0.01 * (-info["env_reward"] / (2 * dt)))


def test_env_reward_is_summed_over_the_repeat_and_the_last_repeat_is_cut_short():
    from bauv_gym.wrappers import RLConfig, RLWrapper

    # 0.125 s at 1/128 s a step = 16 control steps; repeat 3 -> agent steps of 3, 3, 3, 3, 3, 1
    env = RLWrapper(_raw_dive(episode_duration=0.125), RLConfig(bias_limit=0.1, repeat=3))
    ref = _raw_dive(episode_duration=0.125)
    env.reset(seed=4)
    ref.reset(seed=4)
    taken, truncated = [], False
    while not truncated:
        _, _, _, truncated, info = env.step(np.array([0.5], dtype=np.float32))
        rewards = [ref.step(np.float32([0.05]))[1] for _ in range(info["env_steps"])]
        assert info["env_reward"] == pytest.approx(sum(rewards), rel=1e-12)
        taken.append(info["env_steps"])
    assert taken == [3, 3, 3, 3, 3, 1]


def test_rl_config_checks_each_bound_and_message():
    from bauv_gym.wrappers import RLConfig

    env = _raw_dive(max_bias_angle=1.0)
    assert RLConfig(bias_limit=1.0, repeat=1).checked(env).bias_limit == 1.0  # (0, 1] includes 1, repeat >= 1 includes 1
    checked = RLConfig(bias_limit=0.1, repeat=2.0).checked(env)
    assert checked.repeat == 2 and type(checked.repeat) is int
    assert RLConfig(bias_limit=0.1, reward_kind="env").checked(env).reward_kind == "env"
    for config, message in [
        (RLConfig(bias_limit=0.0), "bias_limit=0.0 is not valid; it must lie in (0, 1.0] rad"),
        (RLConfig(bias_limit=0.1, reward_kind="tanh"), "reward_kind='tanh' is not valid; choose one of ('env', 'sqrt', 'log')"),
        (RLConfig(bias_limit=0.1, reward_tolerance=0.0),
         "reward_tolerance=0.0 is not valid; it must be None or a number in (0, inf) (dive output units)"),
        (RLConfig(bias_limit=0.1, reward_kind="env", reward_tolerance=0.02),
         "reward_tolerance=0.02 has no effect with reward_kind='env'; it sets the 'log' reward's c_0 "
         "(leave it out, or set reward_kind='log')"),
        (RLConfig(bias_limit=0.1, reward_offset=math.inf), "reward_offset=inf is not valid; it must be finite"),
        (RLConfig(bias_limit=0.1, observe_applied=True),
         "observe_applied=True needs a raw env that observes the applied angle (a realistic actuator)"),
    ]:
        with pytest.raises(ValueError) as err:
            config.checked(env)
        assert str(err.value) == message


def test_observe_applied_follows_the_env_unless_set():
    from bauv_gym.wrappers import RLConfig

    realistic = _raw_dive(realism="realistic")
    assert realistic.observes_applied_angle
    assert RLConfig(bias_limit=0.1).checked(realistic).observe_applied is True  # None: as the env
    assert RLConfig(bias_limit=0.1, observe_applied=True).checked(realistic).observe_applied is True
    assert RLConfig(bias_limit=0.1, observe_applied=False).checked(realistic).observe_applied is False


def test_rl_wrapper_defaults_overrides_spaces_and_messages():
    from bauv_gym.envs import BAUVDiveEnv
    from bauv_gym.wrappers import RLWrapper, make_rl_env, plane_defaults, split_kwargs

    env = RLWrapper(_raw_dive())  # no config: the plane's defaults (dive: 0.1 rad, repeat 8)
    assert env.config == plane_defaults("dive").checked(env.unwrapped) and env.config.bias_limit == 0.1
    assert RLWrapper(_raw_dive(), repeat=2).config.repeat == 2
    assert env.action_space.shape == (1,) and env.action_space.dtype == np.float32
    assert isinstance(make_rl_env().unwrapped, BAUVDiveEnv)  # the default plane is dive
    for call, message in [
        (lambda: plane_defaults("roll"), "plane='roll' is not valid; choose one of ('dive', 'yaw')"),
        (lambda: make_rl_env("roll"), "plane='roll' is not valid; choose one of ('dive', 'yaw')"),
        (lambda: RLWrapper(BAUVDiveEnv()), "RLWrapper needs a BAUV env made with observation='state'"),
        (lambda: split_kwargs("dive", {"observation": "output"}),
         "the RL view is built on observation='state'; leave `observation` out"),
    ]:
        with pytest.raises(ValueError) as err:
            call()
        assert str(err.value) == message


# ----- bauv_gym/sb3.py (run 4) -----
@pytest.mark.parametrize("env_id", ["BAUVDiveRL-v0", "BAUVDiveRealisticRL-v0"])
def test_sb3_vec_env_equals_dummy_vec_env_on_short_episodes(env_id):
    """A fast form of tests/test_sb3_vecenv.py's parity test. At bias_limit 1.2 rad a dive vehicle held
    at +-1 leaves its envelope within about 24 control steps (terminations, not at a multiple of the
    repeat); a 0.5 s episode is 64 steps, not a multiple of repeat 5 (truncation mid-repeat)."""
    pytest.importorskip("stable_baselines3")
    from test_sb3_vecenv import _compare, _pair

    n = 3
    native, dummy = _pair(env_id, n, seed=11, repeat=5, episode_duration=0.5, bias_limit=1.2)
    rng = np.random.default_rng(1)
    actions = rng.choice([-1.0, 1.0], size=(40, n, 1)).astype(np.float32)
    actions[:, 0] = 0.01  # vehicle 0 stays in: its episodes truncate
    dones, truncs, mid_repeat = _compare(native, dummy, actions)
    assert dones >= 4 and truncs >= 2 and mid_repeat >= 2, (dones, truncs, mid_repeat)


@pytest.mark.parametrize("n, actions, repeat, duration", [
    # every vehicle truncates at step 64 of 0.5 s, mid-repeat (64 = 12 x 5 + 4): the repeat stops for all
    (2, [0.01, 0.01], 5, 0.5),
    # 0.25 s = 32 steps, repeat 10: vehicle 0 truncates 2 steps into an agent step (steps 3, 7, ...) in
    # which a vehicle held at +1 (terminating about every 12 steps) ends later (agent step 7: at 4 steps)
    (3, [0.01, 1.0, 1.0], 10, 0.25),
])
def test_sb3_vec_env_repeat_ends_as_dummy_vec_env(n, actions, repeat, duration):
    pytest.importorskip("stable_baselines3")
    from test_sb3_vecenv import _compare, _pair

    native, dummy = _pair("BAUVDiveRL-v0", n, seed=11, repeat=repeat, episode_duration=duration, bias_limit=1.2)
    steps = np.tile(np.float32(actions)[None, :, None], (20, 1, 1))
    dones, truncs, mid_repeat = _compare(native, dummy, steps)
    assert truncs >= 2 and mid_repeat >= 2, (dones, truncs, mid_repeat)
    assert set(native.last_infos) >= {"time", "bias_angle"} and native.last_infos["time"].shape == (n,)


def test_sb3_vec_env_rl_ids_and_their_kwargs():
    pytest.importorskip("stable_baselines3")
    from bauv_gym.sb3 import BAUVVecEnv, rl_id_kwargs

    # the id's own kwargs, then the caller's on top; the plane is taken out
    assert rl_id_kwargs("BAUVDiveRealisticRL-v0", {"repeat": 2}) == ("dive", {"realism": "realistic", "repeat": 2})
    assert rl_id_kwargs("BAUVDiveRealisticRL-v0", {"realism": "thesis"}) == ("dive", {"realism": "thesis"})
    with pytest.raises(ValueError) as err:
        BAUVVecEnv("BAUVDive-v0", num_envs=2)
    assert str(err.value) == ("env_id='BAUVDive-v0' is not an RL id of bauv_gym (its entry point is "
                              "'bauv_gym.envs:BAUVDiveEnv'); use BAUVDiveRL-v0, BAUVYawRL-v0 or a realistic variant")


def test_sb3_vec_env_settings_spaces_and_attributes():
    pytest.importorskip("stable_baselines3")
    from bauv_gym.sb3 import BAUVVecEnv
    from bauv_gym.wrappers import FEATURE_SPECS, RLConfig

    default = BAUVVecEnv()
    assert default.env_id == "BAUVDiveRL-v0" and default.num_envs == 64 and default.last_infos == {}
    venv = BAUVVecEnv("BAUVDiveRealisticRL-v0", num_envs=3, repeat=4, episode_duration=1.0)
    # the realistic env observes its applied angle: 9 dive features + 1; 8 Hz fins -> 1/128 s a control step
    assert venv.num_envs == 3 and venv.observation_space.shape == (10,) and venv.action_space.shape == (1,)
    assert venv.config == RLConfig(bias_limit=0.1, repeat=4, observe_applied=True) and venv.dt == 1 / 128
    assert venv.render_mode is None and venv.spec_features == FEATURE_SPECS["dive"] and venv.env_id == "BAUVDiveRealisticRL-v0"
    assert venv.reward_params.kind == "sqrt" and venv.reward_params.control_period == 1 / 128
    assert venv.get_attr("config") == [venv.config] * 3 and venv.get_attr("dt", [0, 2]) == [1 / 128] * 2
    assert venv.get_attr("render_mode", 1) == [None] and venv.get_attr("spec_features", [0]) == [FEATURE_SPECS["dive"]]
    assert venv.get_attr("reward_params", [2]) == [venv.reward_params]
    assert venv.get_attr("episode_duration") == [1.0] * 3  # anything else: the template env's
    assert venv.env_is_wrapped(gym_wrapper()) == [False] * 3 and venv.get_images() == [None] * 3
    assert venv.env_is_wrapped(gym_wrapper(), indices=[1]) == [False]
    with pytest.raises(AttributeError) as err:
        venv.set_attr("repeat", 2)
    assert str(err.value) == "BAUVVecEnv: the vehicles share one configuration; make a new BAUVVecEnv instead of set_attr"
    with pytest.raises(AttributeError) as err:
        venv.env_method("reset")
    assert str(err.value) == "BAUVVecEnv has no per-vehicle env to call 'reset' on; see `vector_env`"
    with pytest.raises(RuntimeError, match=r"^call reset\(\) before step\(\)$"):
        venv.step(np.zeros((3, 1), dtype=np.float32))


def gym_wrapper():
    import gymnasium as gym

    return gym.Wrapper


def test_sb3_vec_env_reset_seeds_once_applies_options_once_and_clears_the_integral():
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    from bauv_gym.sb3 import BAUVVecEnv

    venv = BAUVVecEnv("BAUVDiveRL-v0", num_envs=2, seed=5)
    singles = [gym.make("BAUVDiveRL-v0") for _ in range(2)]
    first = venv.reset()
    for i, single in enumerate(singles):  # vehicle i: seed 5 + i, then unseeded resets continue its generator
        np.testing.assert_allclose(first[i], single.reset(seed=5 + i)[0], rtol=0, atol=1e-6)
    assert venv.reset_infos == [{}, {}] and set(venv.last_infos) >= {"target"}
    for _ in range(3):
        venv.step(np.full((2, 1), 0.5, dtype=np.float32))
    assert np.all(venv._error_integral != 0.0)
    second = venv.reset()
    assert np.all(second[:, 1] == 0.0)  # the error integral feature starts again at 0
    for i, single in enumerate(singles):
        np.testing.assert_allclose(second[i], single.reset()[0], rtol=0, atol=1e-6)
    venv.set_options({"target": 2.0})
    venv.reset()  # a 2 m set point for every vehicle, only at the next reset
    np.testing.assert_array_equal(venv.last_infos["target"], [2.0, 2.0])
    venv.reset()
    assert not np.any(venv.last_infos["target"] == 2.0)  # drawn again
    one = BAUVVecEnv("BAUVDiveRL-v0", num_envs=1)
    one.set_options({"target": 3.0})
    one.reset()
    assert one.last_infos["target"][0] == 3.0


def test_make_vec_env_monitors_unless_told_not_to():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import VecMonitor

    from bauv_gym.sb3 import BAUVVecEnv, make_vec_env

    monitored = make_vec_env("BAUVYawRL-v0", n_envs=2, seed=3, repeat=2)
    assert isinstance(monitored, VecMonitor) and isinstance(monitored.venv, BAUVVecEnv)
    assert monitored.num_envs == 2 and monitored.venv.env_id == "BAUVYawRL-v0" and monitored.venv.config.repeat == 2
    assert monitored.venv._seeds == [3, 4]
    plain = make_vec_env(monitor=False)
    assert type(plain) is BAUVVecEnv and plain.env_id == "BAUVDiveRL-v0" and plain.num_envs == 64


def test_float32_observations_reach_adaptive_yaw_as_float64():
    """Adaptive-yaw subtracts observation entries (psi - psi_r, the reference rate) before anything
    float64 meets them, and accumulates K_hat and the integral: fed float32 it would compute in float32.
    `act` and `BatchPolicy.act` convert first, so a float32 observation gives the bits of its float64 copy."""
    ctrl = _adaptive_yaw()
    rng = np.random.default_rng(0)
    obs32 = (0.3 * rng.standard_normal((5, 2, 10))).astype(np.float32)  # 5 steps, 2 episodes, the yaw state layout
    lone32 = [ctrl.act(o)[0] for o in obs32[:, 0]]
    ctrl.reset()
    np.testing.assert_array_equal([ctrl.act(o.astype(np.float64))[0] for o in obs32[:, 0]], lone32)
    batch = ctrl.batch(2)
    batch.reset()
    got32 = [batch.act(o) for o in obs32]
    batch.reset()
    np.testing.assert_array_equal([batch.act(o.astype(np.float64)) for o in obs32], got32)
    np.testing.assert_array_equal(np.array(got32)[:, 0], lone32)
    # the check can tell: the same law computed on the float32 entries gives other bits on some step
    ctrl.reset()
    in_float32 = [np.float32(ctrl._act(o)) for o in obs32[:, 0]]
    assert in_float32 != lone32


@pytest.mark.slow
def test_sb3_vec_env_features_are_the_single_wrappers_bit_for_bit():
    """The error integral is accumulated in float32 in both (RLWrapper starts it as a float32 zero), so
    30 random agent steps give the same feature bits; a float64 integral would drift in the last bits."""
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    from bauv_gym.sb3 import BAUVVecEnv

    venv = BAUVVecEnv("BAUVYawRL-v0", num_envs=2, seed=3)
    singles = [gym.make("BAUVYawRL-v0") for _ in range(2)]
    venv.reset()
    for i, single in enumerate(singles):
        single.reset(seed=3 + i)
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = rng.uniform(-1, 1, (2, 1)).astype(np.float32)
        obs = venv.step(a)[0]
        np.testing.assert_array_equal(obs, np.stack([s.step(a[i])[0] for i, s in enumerate(singles)]))


# ----- baselines/adaptive_dive.py (run 4) -----
def _adaptive_dive(**design):
    import gymnasium as gym

    from baselines import make_controller

    return make_controller("adaptive-dive", gym.make("BAUVDive-v0", fin_set="sec6.4"), **design)


def test_companion_and_identifier_filters_by_hand():
    from baselines.adaptive_dive import NormalisedGradientIdentifier, companion

    # z^4 + 4 z^3 + 3 z^2 + 2 z + 1: ones above the diagonal, minus the ascending coefficients in the last row
    np.testing.assert_array_equal(companion([1, 2, 3, 4]), [[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-1, -2, -3, -4]])
    # Lambda(z) = z^4 + 0.5: w[k+1] = shift(w[k]) with last entry -0.5 w_0[k] + input[k]
    ident = NormalisedGradientIdentifier(np.zeros(9), 0.1 * np.eye(9), 1.0, np.array([0.5, 0.0, 0.0, 0.0]))
    for k in range(1, 9):  # beta_k = k, depth_k = 10 k
        ident.advance(float(k), 10.0 * k)
    # the feedback enters at step 5 (w_0 = input 1): w_u = [4.5, 5, 5.5, 6] after 8 steps (steps 5..8 each take
    # 0.5 x the input of 4 steps before), w_y = 10 x that, the unit step [0.5, 0.5, 0.5, 0.5]
    phi = np.array([4.5, 5, 5.5, 6, 45, 50, 55, 60, 0.5])
    np.testing.assert_array_equal(ident.regressor(), phi)
    step = ident.update(2.0)  # theta = 0: eps = -2, m^2 = 1 + phi.phi = 1 + 11261.75
    m2 = 1.0 + 11261.75
    assert step.estimation_error == -2.0 and step.normalised_error == pytest.approx(-2.0 / math.sqrt(m2))
    np.testing.assert_array_equal(step.regressor, phi)
    np.testing.assert_allclose(ident.theta, 0.1 * phi * 2.0 / m2, rtol=1e-15)  # theta - Gamma phi eps / m^2
    ident.reset()
    assert not ident.theta.any() and not ident.regressor().any()
    # unit inputs for 11 steps: the entries shifted in are 1 (steps 1-4), 1 - 0.5 x 1 (5-8), 1 - 0.5 x 0.5 (9-12),
    # so each filter holds [0.5, 0.75, 0.75, 0.75]; the regressor's last entry is the unit step's w_0 = 0.5
    for _ in range(11):
        ident.advance(1.0, 10.0)
    np.testing.assert_array_equal(ident.regressor(), [0.5, 0.75, 0.75, 0.75, 5.0, 7.5, 7.5, 7.5, 0.5])
    np.testing.assert_array_equal(ident.w_one, [0.5, 0.75, 0.75, 0.75])


def _arx_with_poles(poles):
    from baselines.adaptive_dive import ArxModel

    a = np.real(np.poly(poles))[1:][::-1]  # ascending a_0..a_3 of P(z) = prod (z - p)
    return ArxModel(a=a, b=np.array([0.1, 0.2, 0.3, 0.4]), d_star=0.0)


def test_default_f_star_keeps_the_stable_poles_sorted_by_modulus_then_the_slow_and_fast_roots():
    from baselines.adaptive_dive import default_f_star_roots

    # stable poles 0.2 and -0.6 kept (|0.2| < |-0.6|), 2 and 3 dropped; 8 - 2 - 3 = 3 slow roots, 3 fast
    roots = default_f_star_roots(_arx_with_poles([0.2, -0.6, 2.0, 3.0]))
    assert roots == pytest.approx((0.2, -0.6, 0.96, 0.96, 0.96, 0.5, 0.5, 0.5))
    assert all(type(r) is float for r in roots)
    # a stable complex pair 0.5 +- 0.5j is kept as complex numbers, the negative imaginary part first
    roots = default_f_star_roots(_arx_with_poles([0.5 + 0.5j, 0.5 - 0.5j, 2.0, 3.0]), slow_root=0.9, fast_root=0.4)
    assert roots == pytest.approx((0.5 - 0.5j, 0.5 + 0.5j, 0.9, 0.9, 0.9, 0.4, 0.4, 0.4))
    assert type(roots[0]) is complex and type(roots[2]) is float


def test_pole_placement_guards_and_its_condition_number():
    from baselines.adaptive_dive import THESIS_F_STAR_ROOTS, diophantine_by_convolution, solve_pole_placement

    f_star = np.real(np.poly(THESIS_F_STAR_ROOTS))
    arx = _arx_with_poles([0.2, -0.6, 2.0, 3.0])
    stab = solve_pole_placement(arx, f_star)
    # the Sylvester matrix and eq. 7.2's convolution matrix are the same matrix up to row / column order
    assert 1.0 < stab.condition < 1e10
    assert stab.condition == pytest.approx(diophantine_by_convolution(arx, f_star).condition, rel=1e-9)
    # N(z) with the root z = 1 of Q_m(z) = z - 1: not coprime, S singular -> refused as ill-conditioned
    singular = arx._replace(b=np.real(np.poly([1.0, 0.5, 0.3]))[::-1])
    with pytest.raises(np.linalg.LinAlgError, match=r"^Sylvester matrix condition .* > 1e\+10$"):
        solve_pole_placement(singular, f_star)
    with pytest.raises(np.linalg.LinAlgError, match="^non-finite stabilizer$"):
        solve_pole_placement(arx, np.append(f_star[:-1], np.inf))


def test_adaptive_dive_design_ranges_and_messages():
    from baselines.adaptive_dive import THESIS_F_STAR_ROOTS, AdaptiveDiveDesign

    assert AdaptiveDiveDesign(slow_root=0.9).slow_root == 0.9  # no f_star_roots: slow / fast roots are free
    assert AdaptiveDiveDesign(f_star_roots=THESIS_F_STAR_ROOTS).f_star_roots == THESIS_F_STAR_ROOTS
    assert AdaptiveDiveDesign(initial_estimate_factor=0.5).initial_estimate_factor == 0.5
    for design, message in [
        ({"gamma_scale": 2.0}, "gamma_scale=2.0 is not valid; it must lie in (0.0, 2.0)"),
        ({"gamma_scale": True}, "gamma_scale=True is not valid; it must lie in (0.0, 2.0)"),
        ({"slow_root": -1.0}, "slow_root=-1.0 is not valid; it must lie in (-1.0, 1.0)"),
        ({"slow_root": 1.0}, "slow_root=1.0 is not valid; it must lie in (-1.0, 1.0)"),
        ({"fast_root": -1.0}, "fast_root=-1.0 is not valid; it must lie in (-1.0, 1.0)"),
        ({"fast_root": 1.0}, "fast_root=1.0 is not valid; it must lie in (-1.0, 1.0)"),
        ({"f_star_roots": THESIS_F_STAR_ROOTS, "slow_root": 0.9},
         "slow_root=0.9 / fast_root=0.5 are not valid with f_star_roots; they place default_f_star_roots' roots, "
         "so give one or the other"),
        ({"f_star_roots": (0.5,) * 7}, "f_star_roots=(0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5) is not valid; it must be 8 "
         "roots of F*(z) inside the unit circle (|z| < 1; complex roots in conjugate pairs)"),
        # an unpaired root 0.01j: F*'s coefficients get imaginary parts up to 0.01 x 35 / 8 = 0.044 > 1e-9
        ({"f_star_roots": (0.01j,) + (0.5,) * 7}, "f_star_roots=(0.01j, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5) is not valid; "
         "complex roots must come in conjugate pairs"),
        ({"adapt": 1}, "adapt=1 is not valid; it must be True or False"),
    ]:
        with pytest.raises(ValueError) as err:
            AdaptiveDiveDesign(**design)
        assert str(err.value) == message, design


def test_adaptive_dive_controller_takes_its_design_arguments():
    import gymnasium as gym

    from baselines import make_controller
    from baselines.adaptive_dive import THESIS_F_STAR_ROOTS

    thesis = _adaptive_dive(f_star_roots=list(THESIS_F_STAR_ROOTS), initial_estimate_scope="theta")
    assert thesis.settings.f_star_roots == THESIS_F_STAR_ROOTS and all(type(r) is float for r in thesis.settings.f_star_roots)
    assert thesis.f_star_roots == THESIS_F_STAR_ROOTS
    np.testing.assert_allclose(thesis.f_star, np.poly(THESIS_F_STAR_ROOTS), rtol=1e-12)
    np.testing.assert_allclose(thesis.theta0, 1.2 * thesis.theta_star, rtol=1e-15)  # "theta": all of theta_p*, a-part too
    pair = (0.5 + 0.1j, 0.5 - 0.1j) + (0.5,) * 6
    assert _adaptive_dive(f_star_roots=np.array(pair)).f_star_roots == pair
    assert _adaptive_dive(fast_root=0.4).f_star_roots[-3:] == (0.4, 0.4, 0.4)
    with pytest.raises(ValueError) as err:
        _adaptive_dive(f_star_roots="roots")
    assert str(err.value) == "f_star_roots='roots' is not valid; it must be 8 numbers, the roots of F*(z)"
    # control period = the fin period 1/8 s: one env step a fin period
    assert make_controller("adaptive-dive", gym.make("BAUVDive-v0", control_period=0.125)).hold_steps == 1
    with pytest.raises(ValueError) as err:
        make_controller("adaptive-dive", gym.make("BAUVDive-v0", control_period=0.01))
    assert str(err.value) == ("control_period=0.01 s does not divide the fin period 0.125 s; the ch. 6 controller holds "
                              "beta over whole fin periods (eq. 6.3), so use fin_period / n, n = 1, 2, ...")
    # b and d* of theta_p(0) scaled by 1e-12: N(z) ~ 0, the Sylvester matrix is ill-conditioned
    with pytest.raises(ValueError, match=r"^no pole-placement solution at the initial estimate theta_p\(0\): Sylvester matrix condition"):
        _adaptive_dive(initial_estimate_factor=1e-12)


def test_adaptive_dive_trace_clip_input_unit_and_guard_count():
    ctrl = _adaptive_dive(input_unit=0.5)
    ctrl.reset()
    betas = [ctrl.update(0.0, r) for r in (0.01, 0.02, 0.03)]
    for k, (entry, r) in enumerate(zip(ctrl.trace, (0.01, 0.02, 0.03))):
        assert entry.time == k * 0.125 and entry.depth == 0.0 and entry.reference == r and entry.bias_angle == betas[k]
        assert entry.kept_previous is False and math.isnan(entry.normalised_error)  # no adaptation before instant 4
        np.testing.assert_array_equal(entry.theta, ctrl.theta0)
    assert ctrl.identifier.w_u[-1] == betas[-1] / 0.5  # the identifier sees beta in regressor units
    for reference in (1e3, -1e3):  # a 1 km error: beta saturates at +-max_bias_angle either way
        ctrl.reset()
        assert abs(ctrl.update(0.0, reference)) == ctrl.max_bias_angle
    assert {np.sign(_adaptive_dive().update(0.0, r)) for r in (1e3, -1e3)} == {-1.0, 1.0}
    # every redesign fails (an infinite F*): each adapting instant keeps the last stabilizer and counts
    ctrl.reset()
    ctrl.f_star = np.full(9, np.inf)
    for _ in range(7):
        ctrl.update(0.0, 0.01)
    assert ctrl.guard_hits == 3 and [e.kept_previous for e in ctrl.trace] == [False] * 4 + [True] * 3
    assert ctrl.stabilizer is ctrl.initial_stabilizer


@pytest.mark.parametrize("fin_scale, target, duration, design", [
    (0.75, 0.5, 12.0, {"input_unit": 1e-3, "gamma_scale": 0.1}),  # the identifier acts: b drifts
    (1.0, 2.0, 40.0, {}),  # settles (docs/controllers.md: at 33.2 s of 60)
    (1.0, 2.0, 60.0, {"f_star_roots": (0.0,) * 4 + (0.1, -0.1, 0.3, -0.2), "initial_estimate_scope": "theta"}),  # ends at 0.25 s
])
def test_adaptive_dive_run_episode_summarises_its_trajectory(fin_scale, target, duration, design):
    """`run_episode`'s record, each field recomputed from the same episode run through the evaluator
    (the definitions in EpisodeResult's comments: the steps taken, a 5 % band, the last 10 s)."""
    import gymnasium as gym

    from baselines import make_controller
    from baselines.adaptive_dive import run_episode
    from bauv_gym import evaluation

    r = run_episode("exponential", fin_scale, target=target, label="x", duration=duration, **design)
    env = gym.make("BAUVDive-v0", fin_set="sec6.4", reference="exponential", episode_duration=duration)
    ctrl = make_controller("adaptive-dive", env, **design)
    traj = evaluation.run_episode(env, ctrl, seed=None, options={"target": target, "fin_scale": fin_scale})
    t, z, beta, error = traj.t[1:], traj.output[1:], traj.beta[1:], traj.error[1:]
    assert (r.reference, r.fin_scale, r.label) == ("exponential", fin_scale, "x")
    if traj.terminated:
        assert r.terminated_at == t[-1] < 1.0 and r.settle_time is None and math.isnan(r.steady_error)
    else:
        assert r.terminated_at is None and t[-1] == pytest.approx(duration)
        outside = np.flatnonzero(np.abs(z - target) > 0.05 * target)
        assert r.settle_time == (None if outside[-1] == t.size - 1 else t[outside[-1] + 1])
        assert r.steady_error == pytest.approx(np.mean(np.abs(error[t >= duration - 10.0])), rel=1e-12)
    assert (r.settle_time is not None) == (duration == 40.0)
    assert r.max_bias_angle_deg == pytest.approx(math.degrees(np.max(np.abs(beta))), rel=1e-12)
    assert r.max_pitch_deg == pytest.approx(math.degrees(np.max(np.abs(traj.state[1:, 3]))), rel=1e-12)
    assert r.max_tracking_error == pytest.approx(np.max(np.abs(error)), rel=1e-12)
    assert r.guard_hits == ctrl.guard_hits
    theta0, theta = ctrl.theta0[:4], ctrl.identifier.theta[:4]
    assert r.parameter_drift == pytest.approx(np.max(np.abs(theta - theta0) / np.abs(theta0)), rel=1e-12)


def test_adaptive_dive_run_episode_defaults_are_the_sec_6_4_case():
    import inspect

    from baselines.adaptive_dive import run_episode

    defaults = {k: p.default for k, p in inspect.signature(run_episode).parameters.items() if k != "design"}
    assert defaults == {"reference": "exponential", "fin_scale": 1.0, "target": 2.0, "label": "ours", "duration": 60.0}


# ----- baselines/_periodic_lq.py (run 4) -----
GOLDEN = (1.0 + math.sqrt(5.0)) / 2.0  # p^2 - p - 1 = 0: the DARE of a = b = q = r = 1


def test_steps_per_fin_period_and_the_two_weights():
    from baselines._periodic_lq import effort_weight, output_weight, steps_per_fin_period

    assert steps_per_fin_period(8.0, 1 / 128) == 16 and steps_per_fin_period(8.0, 0.125) == 1
    with pytest.raises(ValueError) as err:
        steps_per_fin_period(8.0, 0.01)
    assert str(err.value) == "the MPC needs a control period that divides the fin period; got 12.5 steps per fin period"
    with pytest.raises(ValueError, match="got 0.5 steps"):
        steps_per_fin_period(8.0, 0.25)  # longer than a fin period
    assert output_weight(0.25) == 16.0 and effort_weight(0.1, 2.0) == 0.025  # 1 / e_s^2, w_e / beta_max^2


def test_scalar_riccati_gains_and_floquet_radius_by_hand():
    from baselines._periodic_lq import floquet_radius, periodic_gains, periodic_riccati, riccati_step

    Q = np.eye(1)
    # one step: P = q + a^2 p - (a p b)^2 / (r + b^2 p) at a = 2, b = 1, p = 3, q = 1, r = 1: 1 + 12 - 36 / 4 = 4
    assert riccati_step(np.array([[3.0]]), np.array([[2.0]]), np.array([1.0]), Q, 1.0)[0, 0] == pytest.approx(4.0)
    model = _scalar_model()
    P = periodic_riccati(model, Q, 1.0)  # a = b = 1 at both phases: the time-invariant DARE, p = golden ratio
    np.testing.assert_allclose(P[:, 0, 0], [GOLDEN, GOLDEN], rtol=1e-12)
    K = periodic_gains(model, P, 1.0)  # k = b p a / (r + b^2 p) = phi / (1 + phi) = 1 / phi
    np.testing.assert_allclose(K[:, 0], [1 / GOLDEN, 1 / GOLDEN], rtol=1e-12)
    assert floquet_radius(model, K) == pytest.approx((1 - 1 / GOLDEN) ** 2, rel=1e-12)  # |a - b k|^P


def test_periodic_riccati_is_the_limit_of_backward_steps_on_a_time_varying_model():
    from baselines._periodic_lq import periodic_gains, periodic_riccati, riccati_step

    # b alternates 1, 0.5: iterate P[p] = step(P[p + 1], A, b[p]) backward over many periods from 0
    model = _scalar_model(b=(1.0, 0.5), a=1.1)
    Q = np.eye(1)
    P_next = np.zeros((1, 1))
    iterated = [None, None]
    for _ in range(200):
        for p in (1, 0):
            P_next = riccati_step(P_next, model.A[p], model.B[p], Q, 2.0)
            iterated[p] = P_next[0, 0]
    P = periodic_riccati(model, Q, 2.0)
    np.testing.assert_allclose(P[:, 0, 0], iterated, rtol=1e-10)
    # the gain at phase p uses the cost-to-go of phase p + 1 (mod 2)
    K = periodic_gains(model, P, 2.0)
    for p in (0, 1):
        p_next, b = P[(p + 1) % 2, 0, 0], model.B[p, 0]
        assert K[p, 0] == pytest.approx(b * p_next * 1.1 / (2.0 + b * b * p_next), rel=1e-12)


def test_rate_and_lag_augmented_models_by_hand():
    from baselines._periodic_lq import lag_augmented, rate_augmented

    model = _scalar_model(a=0.9, b=(2.0, 3.0), d=(0.1, 0.2))
    rate = rate_augmented(model)
    # [x; beta]' = [[a, b_p], [0, 1]] [x; beta] + [b_p; 1] dbeta + [d_p; 0]
    np.testing.assert_array_equal(rate.A[1], [[0.9, 3.0], [0.0, 1.0]])
    np.testing.assert_array_equal(rate.B, [[2.0, 1.0], [3.0, 1.0]])
    np.testing.assert_array_equal(rate.D, [[0.1, 0.0], [0.2, 0.0]])
    np.testing.assert_array_equal(rate.C, [1.0, 0.0])
    assert rate.control_period == 0.5
    lag, phi, gamma = lag_augmented(model, time_constant=0.25)
    # T / tau = 2: phi = e^-2, gamma = tau / T (1 - phi) = (1 - e^-2) / 2
    assert phi == pytest.approx(math.exp(-2.0)) and gamma == pytest.approx((1 - math.exp(-2.0)) / 2)
    np.testing.assert_allclose(lag.A[0], [[0.9, gamma * 2.0], [0.0, phi]], rtol=1e-15)
    np.testing.assert_allclose(lag.B, [[(1 - gamma) * 2.0, 1 - phi], [(1 - gamma) * 3.0, 1 - phi]], rtol=1e-15)
    np.testing.assert_array_equal(lag.D, [[0.1, 0.0], [0.2, 0.0]])
    np.testing.assert_array_equal(lag.C, [1.0, 0.0])
    assert lag.control_period == 0.5


def test_optimal_orbit_of_an_integrator_by_hand():
    from baselines._periodic_lq import optimal_orbit_map, orbit_response

    # x' = x + u + w, cost q (x - r)^2 + r_u u^2 over a period of 2: with no forcing the orbit holds x = r, u = 0
    model = _scalar_model()
    orbit = optimal_orbit_map(model, np.eye(1), 1.0, 0.1)
    np.testing.assert_allclose(orbit.x_r[:, 0], [1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(orbit.u_r, [0.0, 0.0], atol=1e-12)
    x, u = orbit.orbit(2.0, np.array([[0.3], [0.0]]))
    # w_0 = 0.3: periodicity needs u_0 + u_1 = -0.3; with delta = x_1 - x_0 = u_0 + 0.3 (u_1 = -delta) the best
    # x_0 = r - delta / 2 costs q delta^2 / 2, so minimise delta^2 / 2 + 0.1 ((delta - 0.3)^2 + delta^2):
    # 1.4 delta = 0.06, delta = 3/70 -> u = (-9/35, -3/70), x = (r - 3/140, r + 3/140)
    np.testing.assert_allclose(u, [-9 / 35, -3 / 70], atol=1e-12)
    np.testing.assert_allclose(x[:, 0], [2.0 - 3 / 140, 2.0 + 3 / 140], atol=1e-12)
    response = orbit_response(orbit, np.array([[0.3], [0.0]]), model.C, 1)
    np.testing.assert_allclose(response.base_u, [-9 / 35, -3 / 70], atol=1e-12)
    np.testing.assert_allclose(response.base_x[:, 0], [-3 / 140, 3 / 140], atol=1e-12)  # the orbit of D alone, r = 0
    # the ramp's forcing -C at both phases: u_0 + u_1 = 2 and the cost is least at delta = 0: u = (1, 1), x = 0 (r = 0)
    np.testing.assert_allclose(response.ramp_u, [1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(response.ramp_x[:, 0], [0.0, 0.0], atol=1e-12)
    # a unit d[0] (as w_0 = 0.3 above, scaled): delta = 1/7, u = (-6/7, -1/7), x = (-1/14, 1/14); a unit d[1] mirrors it
    np.testing.assert_allclose(response.step_u[0, :, 0], [-6 / 7, -1 / 7], atol=1e-12)
    np.testing.assert_allclose(response.step_x[0, :, 0, 0], [-1 / 14, 1 / 14], atol=1e-12)
    np.testing.assert_allclose(response.step_u[1, :, 0], [-1 / 7, -6 / 7], atol=1e-12)
    # every d[p] at once by one: the sum of the two, x unchanged, u = -1 at each phase
    assert response.const_x.shape == (2, 1, 1) and response.const_u.shape == (2, 1)
    np.testing.assert_allclose(response.const_x, 0.0, atol=1e-12)
    np.testing.assert_allclose(response.const_u[:, 0], [-1.0, -1.0], atol=1e-12)
    # the set point's gradient term scales with q as Q does: the orbit's output is the set point for any q
    heavy = optimal_orbit_map(model, 2.0 * np.eye(1), 2.0, 0.1)
    np.testing.assert_allclose(heavy.x_r[:, 0], [1.0, 1.0], atol=1e-12)


def test_free_response_of_a_scalar_periodic_loop_by_hand():
    from baselines._periodic_lq import free_response

    model = _scalar_model()  # a = b = 1
    k0, k1 = 0.25, 0.5
    c0, c1 = 1 - k0, 1 - k1  # closed loop a - b k at phases 0, 1
    gains = np.array([[k0], [k1]])
    F = free_response(model, gains, 3, [1, 3], np.array([2.0]), angle_rows=False)
    # from phase 0: moves -k0, -k1 c0, -k0 c1 c0; envelope rows (state / 2) after steps 1 and 3: c0 / 2, c0 c1 c0 / 2
    np.testing.assert_allclose(F[0, :, 0], [-k0, -k1 * c0, -k0 * c1 * c0, c0 / 2, c0 * c1 * c0 / 2], rtol=1e-15)
    # from phase 1: the gains taken in the other order
    np.testing.assert_allclose(F[1, :, 0], [-k1, -k0 * c1, -k1 * c0 * c1, c1 / 2, c1 * c0 * c1 / 2], rtol=1e-15)
    with_angles = free_response(model, gains, 3, [], np.array([2.0]), angle_rows=True)
    # angle rows: the last model state after each step (here the only state): c0, c0 c1, c0 c1 c0; no envelope rows
    np.testing.assert_allclose(with_angles[0, :, 0], [-k0, -k1 * c0, -k0 * c1 * c0, c0, c0 * c1, c0 * c1 * c0], rtol=1e-15)


def test_known_load_without_a_draw_is_zero_per_phase_and_state():
    from baselines._periodic_lq import known_load_forcing
    from bauv_gym.params import DivePlant, YawPlant

    np.testing.assert_array_equal(known_load_forcing(DivePlant(), 1 / 128, None), np.zeros((16, 4)))
    np.testing.assert_array_equal(known_load_forcing(YawPlant(), 1 / 64, None), np.zeros((8, 3)))  # v, r, psi


def test_arx_from_theta_reads_the_three_parts():
    from baselines.adaptive_dive import arx_from_theta

    theta = np.arange(1.0, 10.0)  # b = 1..4, lambda - a = 5..8, d* = 9
    arx = arx_from_theta(theta, np.full(4, 10.0))
    np.testing.assert_array_equal(arx.b, [1, 2, 3, 4])
    np.testing.assert_array_equal(arx.a, [5, 4, 3, 2])  # a = lambda - theta[4:8]
    assert arx.d_star == 9.0 and type(arx.d_star) is float


# ----- baselines/_mpc_batch.py (run 4) -----
def test_mpc_batch_solve_time_stats_by_hand():
    pytest.importorskip("osqp")
    import gymnasium as gym

    from baselines import make_controller

    batch = make_controller("mpc", gym.make("BAUVDive-v0", observation="state")).batch(2)
    assert batch.solve_time_stats() == []  # nothing run yet
    batch.reset()
    ep = batch._episodes
    empty = ep.solve_time_stats(0)
    assert empty["steps"] == 0 and empty["osqp_calls"] == 0 and empty["failures"] == 0
    assert all(math.isnan(empty[k]) for k in ("median", "p99", "cpu_median", "cpu_p99", "osqp_fraction", "osqp_cpu_median"))
    # 3 steps of the batch's closed-form part (wall, CPU), shared equally by its 2 episodes; episode 0 ran OSQP at step 1
    ep.shared_times = [(0.2, 0.1), (0.4, 0.3), (0.6, 0.5)]
    ep.osqp_times = [[(1, 0.05, 0.04), (2, 0.01, 0.02)], []]
    ep.failures[0] = 1
    s0, s1 = batch.solve_time_stats()
    assert set(s0) == set(empty) == set(s1)
    # episode 0: wall (0.1, 0.2 + 0.05, 0.3 + 0.01), CPU (0.05, 0.15 + 0.04, 0.25 + 0.02); p99 by linear interpolation
    # at 1.98 of 2; its two OSQP calls' CPU (0.04, 0.02): median 0.03, p99 at 0.99 of 1
    assert s0["median"] == pytest.approx(0.25) and s0["p99"] == pytest.approx(0.25 + 0.98 * 0.06)
    assert s0["cpu_median"] == pytest.approx(0.19) and s0["cpu_p99"] == pytest.approx(0.19 + 0.98 * 0.08)
    assert (s0["steps"], s0["osqp_calls"], s0["failures"]) == (3, 2, 1) and s0["osqp_fraction"] == pytest.approx(2 / 3)
    assert s0["osqp_cpu_median"] == pytest.approx(0.03) and s0["osqp_cpu_p99"] == pytest.approx(0.02 + 0.99 * 0.02)
    # episode 1: only its share, no OSQP call
    assert s1["median"] == pytest.approx(0.2) and s1["cpu_p99"] == pytest.approx(0.15 + 0.98 * 0.1)
    assert (s1["osqp_calls"], s1["osqp_fraction"], s1["failures"]) == (0, 0.0, 0) and math.isnan(s1["osqp_cpu_p99"])


def test_mpc_batch_reset_refusals_and_shared_design():
    pytest.importorskip("osqp")
    import gymnasium as gym

    from baselines import make_controller

    batch = make_controller("mpc", gym.make("BAUVDive-v0", observation="state")).batch(3)
    batch.reset()
    ep = batch._episodes
    design = batch.controller.nominal_design
    assert batch.observes == batch.controller.observes
    assert ep.n == 3 and ep.shared and ep.A.shape[0] == 3 and ep.d.shape == (3, 16, 4)
    np.testing.assert_array_equal(ep.const_x, np.broadcast_to(design.orbit.const_x, (3, *design.orbit.const_x.shape)))
    np.testing.assert_array_equal(ep.const_u, np.broadcast_to(design.orbit.const_u, (3, *design.orbit.const_u.shape)))
    assert ep.commands.shape == (3, batch.controller.delay_steps + 1) and not ep.commands.any()
    assert ep.previous is None and ep.warm == [None] * 3 and ep.osqp_times == [[], [], []]
    assert len(ep.qps) == 3 and len({id(q) for q in ep.qps}) == 3 and ep.qps[0]._phases is design.qp._phases
    oracle = make_controller("mpc-oracle", gym.make("BAUVDive-v0", observation="state")).batch(2)
    with pytest.raises(ValueError) as err:
        oracle.reset()
    assert str(err.value) == ("controller 'mpc-oracle' designs each episode on its vehicle's true plant: "
                              "call reset(vector_env) with the vector env the batch runs on")
    with pytest.raises(ValueError) as err:
        oracle.reset(gym.make_vec("BAUVDive-v0", num_envs=3, observation="state"))
    assert str(err.value) == "a batch of 2 episodes cannot run on a vector env of num_envs=3"
    oracle = make_controller("mpc-oracle", gym.make("BAUVDive-v0", observation="state", realism="realistic")).batch(2)
    vector_env = gym.make_vec("BAUVDive-v0", num_envs=2, observation="state", realism="realistic")
    vector_env.reset(seed=[10, 11])
    oracle.reset(vector_env)  # two vehicles, two true plants: the stacked arrays are each episode's own
    ep = oracle._episodes
    assert not ep.shared
    for i in range(2):
        np.testing.assert_array_equal(ep.B[i], ep.designs[i].model.B)
    assert not np.array_equal(ep.B[0], ep.B[1])


def test_mpc_batch_act_gives_each_episode_the_single_controllers_first_move():
    pytest.importorskip("osqp")
    import gymnasium as gym

    from baselines import make_controller

    env = gym.make("BAUVDive-v0", observation="state")
    controller = make_controller("mpc", env)
    obs = np.stack([env.reset(seed=s, options={"target": t})[0] for s, t in ((1, 1.0), (2, -3.0))])
    obs[1, 5:9] += [0.05, -0.02, 0.3, 0.01]  # episode 1 off its rest state (w, q, z, theta)
    batch = controller.batch(2)  # not reset: act resets it first
    got = batch.act(obs)
    assert got.dtype == np.float32 and got.shape == (2,)
    for i in range(2):
        controller.reset()
        np.testing.assert_array_equal(got[i], controller.act(obs[i])[0])
    assert got[0] != got[1]


def _rk4_load(A, forcing_of_t, t0, T, steps=400):
    """x' = A x + f(t) from x(t0) = 0 over one control step, classical RK4 (an independent integration)."""
    x, h = np.zeros(A.shape[0]), T / steps
    for k in range(steps):
        t = t0 + k * h
        k1 = A @ x + forcing_of_t(t)
        k2 = A @ (x + h / 2 * k1) + forcing_of_t(t + h / 2)
        k3 = A @ (x + h / 2 * k2) + forcing_of_t(t + h / 2)
        k4 = A @ (x + h * k3) + forcing_of_t(t + h)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


@pytest.mark.parametrize("plane", ["dive", "yaw"])
def test_known_load_of_a_wave_and_a_current_against_an_rk4_integration(plane):
    """D_load[p] = what a wave at the fin frequency, a constant load and a mean current add over one control
    step from phase p, integrated here with RK4 on the linear model: rows 0, 1 get M^-1 (F(t), M(t)) with
    F(t) = F_0 + F_w sin(w t + phi), and the current -V_c times A's first column (its first two rows)."""
    from baselines._periodic_lq import known_load_forcing
    from bauv_gym.disturbances import DisturbanceDraw
    from bauv_gym.linearize import linear_model
    from bauv_gym.params import DivePlant, YawPlant, dive_coefficients, yaw_coefficients

    plant = DivePlant() if plane == "dive" else YawPlant()
    c = dive_coefficients(plant) if plane == "dive" else yaw_coefficients(plant)
    inverse = np.array([[c.inv11, c.inv12], [c.inv21, c.inv22]])
    A, T, w = linear_model(plant).A, 1 / 128, plant.fin_omega
    draw = DisturbanceDraw(force=2.0, moment=-0.3, wave_force=4.0, wave_moment=0.5, wave_omega=w, wave_phase=0.7,
                           current_mean=0.2, current_start=0.0)

    def forcing(t, wave=True):
        f = np.zeros(A.shape[0])
        sine = math.sin(w * t + 0.7) if wave else 0.0
        f[:2] = inverse @ [2.0 + 4.0 * sine, -0.3 + 0.5 * sine] - 0.2 * A[:2, 0]
        return f

    load = known_load_forcing(plant, T, draw)
    assert load.shape == (16, A.shape[0])
    for p in (0, 5, 11):
        np.testing.assert_allclose(load[p], _rk4_load(A, forcing, p * T, T), rtol=1e-9, atol=1e-15)
    # a wave 0.5 rad/s off the fin frequency is not periodic in the fin period: left out, the rest kept
    off = known_load_forcing(plant, T, draw._replace(wave_omega=w + 0.5))
    np.testing.assert_allclose(off[3], _rk4_load(A, lambda t: forcing(t, wave=False), 3 * T, T), rtol=1e-9, atol=1e-15)


# ----- run 5: stepping.vector_step in plain Python (the compiled kernel's source; with the JIT off nothing else runs it) -----
_RUN5_FEATURES = {  # every realism feature on, drawn per episode (as tests/test_vector.py's ALL_FEATURES)
    "actuator_delay_steps": 3, "actuator_rate_limit": 4.0, "actuator_time_constant": 0.05, "sensor_bias_std": 0.01,
    "disturbance": {"force": (-2.0, 2.0), "moment": (-0.2, 0.2),
                    "wave": {"force": (0.0, 5.0), "moment": (0.0, 0.5), "frequency": (0.5, 9.0), "phase": (-3.0, 3.0)},
                    "current": {"speed": (-0.05, 0.05), "std": 0.02, "time_constant": 3.0}},
}


@pytest.mark.parametrize("env_id, kwargs", [
    ("BAUVDive-v0", {**_RUN5_FEATURES, "observation": "state", "episode_duration": 0.3}),
    ("BAUVYaw-v0", {**_RUN5_FEATURES, "control_period": 0.011, "reference": "sinusoidal", "episode_duration": 0.25}),
    ("BAUVDive-v0", {"model": "linear", "actuator_delay_steps": 2, "sensor_noise_std": 0.02, "episode_duration": 0.25}),
])
def test_python_vector_step_equals_batch_step(env_id, kwargs):
    """stepping.vector_step (the loop numba compiles), run as plain Python, == stepping.batch_step (the numpy path) to
    rounding (1e-9 relative; the flags exactly): obs, reward, flags, every info row and the state, through autoresets (|beta| up to 1.3 rad > beta_max, so the clip
    and the clipped counter act) over 40 steps of 3 vehicles (episodes of 23 to 31 steps end inside)."""
    from bauv_gym import stepping

    envs = _python_and_numpy_vector_envs(env_id, 3, kwargs)
    rng = np.random.default_rng(11)
    first = [env.reset(seed=3)[0] for env in envs]
    np.testing.assert_array_equal(first[0], first[1])
    ends = clipped = 0
    for step in range(40):
        actions = rng.uniform(-1.3, 1.3, size=(3, 1))
        (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) = (env.step(actions) for env in envs)
        np.testing.assert_array_equal(te1, te2, err_msg=f"step {step}")
        np.testing.assert_array_equal(tr1, tr2, err_msg=f"step {step}")
        for a, b in ((o1, o2), (r1, r2), (envs[0].state, envs[1].state)):  # scalar Python and numpy arrays may round apart
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12, err_msg=f"step {step}")
        for key in stepping.INFO_ROWS:
            np.testing.assert_allclose(i1[key], i2[key], rtol=1e-9, atol=1e-12, err_msg=f"step {step} {key}")
        np.testing.assert_array_equal(envs[0]._clipped_actions, envs[1]._clipped_actions)
        ends += int(np.sum(te1 | tr1))
        clipped += int(envs[0]._clipped_actions.sum())
    assert ends >= 3 and clipped > 0


# ----- run 5: linearize -----
def test_dive_linear_model_with_an_offset_centre_of_gravity_matches_finite_differences():
    """eq. 2.3 with x_G = 0.05 m (the thesis dive vehicle has x_G = 0, so the m x_G U term of the pitch row vanishes there):
    the analytic Jacobian == central differences of dive_derivatives at the origin."""
    from bauv_gym.dynamics import dive_derivatives
    from bauv_gym.linearize import linear_model
    from bauv_gym.params import DiveHull, DivePlant, dive_coefficients

    plant = DivePlant(hull=DiveHull(x_g=0.05))
    c = dive_coefficients(plant)
    A = linear_model(plant).A
    eps = 1e-6
    for i in range(4):
        dx = np.zeros(4)
        dx[i] = eps
        column = (dive_derivatives(dx, 0.0, 0.0, c) - dive_derivatives(-dx, 0.0, 0.0, c)) / (2 * eps)
        np.testing.assert_allclose(A[:, i], column, rtol=1e-6, atol=1e-9)
    # the pitch row's q entry carries -m x_G U: it moves when x_G does (inv is nearly diagonal, so by about m x_G U / I_y)
    assert abs(A[1, 1] - linear_model(DivePlant()).A[1, 1]) > 1e-3


def test_output_rows_pick_depth_and_yaw_alone():
    # dive state (w, q, z, theta): y = z; yaw state (v, r, psi): y = psi
    from bauv_gym.linearize import linear_model
    from bauv_gym.params import DivePlant, YawPlant

    assert linear_model(DivePlant()).C.tolist() == [0.0, 0.0, 1.0, 0.0]
    assert linear_model(YawPlant()).C.tolist() == [0.0, 0.0, 1.0]


def test_linear_model_refuses_other_plants_naming_the_type():
    from bauv_gym.linearize import linear_model

    with pytest.raises(TypeError, match=r"^expected DivePlant or YawPlant, got dict$"):
        linear_model({})


def test_exosystem_hold_broadcasts_a_batched_forcing_against_a_shared_one():
    """forcing_a with a vehicle axis (2, n, k) and forcing_b without (n, k), and the other way round: each vehicle's
    transition == the unbatched call with its own forcing (a scalar plant a = -1 driven by 3 Fourier terms)."""
    from bauv_gym.linearize import exosystem_hold, harmonic_generator

    A = np.array([[-1.0]])
    S = harmonic_generator(2.0)[:3, :3]  # (1, sin 2t, cos 2t)
    fa = np.array([[[1.0, 0.5, 0.0]], [[0.0, 0.0, 2.0]]])  # (2, 1, 3)
    fb = np.array([[0.0, 1.0, -1.0]])  # (1, 3)
    for batched_first in (True, False):
        a, b = (fa, fb) if batched_first else (fb, fa)
        out = exosystem_hold(A, a, b, S, 0.3)
        assert out.A_d.shape == (2, 1, 1) and out.G_a.shape == (2, 1, 3) and out.G_b.shape == (2, 1, 3)
        for v in range(2):
            one = exosystem_hold(A, a[v] if batched_first else a, b if batched_first else b[v], S, 0.3)
            np.testing.assert_allclose(out.G_a[v], one.G_a, rtol=1e-13, atol=1e-15)
            np.testing.assert_allclose(out.G_b[v], one.G_b, rtol=1e-13, atol=1e-15)
            np.testing.assert_allclose(out.A_d[v], [[np.exp(-0.3)]], rtol=1e-13)


def test_hold_cache_drops_the_least_recently_used_not_the_newest(monkeypatch):
    """HOLD_CACHE_SIZE + 1 different periods: the first one asked for is dropped, the newest is kept (asked again: no new
    exponential)."""
    import scipy.linalg

    from bauv_gym import linearize
    from bauv_gym.params import DivePlant

    calls = []
    expm = scipy.linalg.expm
    monkeypatch.setattr(scipy.linalg, "expm", lambda m: calls.append(1) or expm(m))
    monkeypatch.setattr(linearize, "_HOLD_CACHE", type(linearize._HOLD_CACHE)())
    plant = DivePlant()
    periods = [0.01 * (k + 1) for k in range(linearize.HOLD_CACHE_SIZE + 1)]
    for T in periods:
        linearize.sampled_model(plant, T)
    assert len(calls) == len(periods)
    linearize.sampled_model(plant, periods[-1])  # the newest: a look-up
    assert len(calls) == len(periods)
    linearize.sampled_model(plant, periods[1])  # the second oldest: still there
    assert len(calls) == len(periods)
    linearize.sampled_model(plant, periods[0])  # the oldest: dropped, computed again
    assert len(calls) == len(periods) + 1


def test_sampled_model_defaults_start_at_phase_zero_and_one_fin_period():
    """At 2.5 Hz one second is 2.5 fin periods (phi(1 s) != phi(0)): the default start time is 0; the default period is
    1 / f = 0.4 s and the returned period is the one used."""
    from bauv_gym.linearize import sampled_model
    from bauv_gym.params import DivePlant

    plant = DivePlant(fin_frequency=2.5)
    default, at_zero, at_one = sampled_model(plant), sampled_model(plant, 0.4, 0.0), sampled_model(plant, 0.4, 1.0)
    np.testing.assert_array_equal(default.B_d, at_zero.B_d)
    np.testing.assert_array_equal(default.D_d, at_zero.D_d)
    assert not np.allclose(at_one.D_d, at_zero.D_d)
    assert default.period == 0.4 and sampled_model(plant, 0.01).period == 0.01


def test_sampled_model_refuses_a_zero_or_negative_period():
    from bauv_gym.linearize import sampled_model
    from bauv_gym.params import DivePlant

    for period, shown in ((0.0, "0.0"), (-0.1, "-0.1")):
        with pytest.raises(ValueError, match=rf"^period must be > 0, got {shown}$"):
            sampled_model(DivePlant(), period)


# ----- run 5: stepping -----
def test_end_fin_load_reads_the_last_stage():
    """5 stages whose angles differ (a rate-limited fin moves within a step): the end load is the last row's at the last
    stage's angle. Row 4 = (f_a, f_b, m_a, m_b) = (1, 2, 3, 4), beta = 0.5: f = 1 + 0.5 * 2 = 2, m = 3 + 0.5 * 4 = 5;
    both fins with d_cg = 0.1: f_p = -2 * 2 = -4, m_p = 2 (0.1 * 2 + 5) = 10.4."""
    from bauv_gym.stepping import end_fin_load

    inputs = np.zeros((5, 4))
    inputs[:, 0] = [0.1, 0.2, 0.3, 0.4, 0.5]  # BIAS_ANGLE column
    loads = np.zeros((5, 4))
    loads[3] = [9.0, 9.0, 9.0, 9.0]
    loads[4] = [1.0, 2.0, 3.0, 4.0]
    f_p, m_p = end_fin_load(inputs, loads, 0.1)
    assert f_p == -4.0 and m_p == pytest.approx(10.4, rel=1e-15)


def test_linear_step_holds_the_first_stages_angle():
    """Eq. 6.4 x' = A_d x + B_d beta + D_d with beta = stage 0's angle (0.3 of 0.3, 0.7, 0.9):
    A_d = [[1, 0.5], [0, 1]], x = (1, 2), B_d = (0, 1), D_d = (0.1, 0): x' = (1 + 1 + 0.1, 2 + 0.3) = (2.1, 2.3)."""
    from bauv_gym.stepping import linear_step
    from bauv_gym.task import RewardParams

    x, work = np.array([1.0, 2.0]), np.zeros((1, 2))
    inputs = np.zeros((3, 4))
    inputs[:, 0] = [0.3, 0.7, 0.9]
    linear_step(x, work, np.array([[1.0, 0.5], [0.0, 1.0]]), np.array([0.0, 1.0]), np.array([0.1, 0.0]), inputs, np.zeros((3, 4)),
                np.array([100.0, 100.0]), 0, 0.0, 0.1, 0.3, RewardParams(1.0, 1.0, 0.1, 10.0), 0.1)
    np.testing.assert_allclose(x, [2.1, 2.3], rtol=1e-15)


def test_clipped_command_limits_zeroes_resetting_vehicles_and_counts_only_beyond_the_limit():
    # beta_max = 1: 2 -> +1 (clipped), -2 -> -1 (clipped), exactly +-1 kept and not counted, a resetting vehicle gets 0
    from bauv_gym.stepping import clipped_command

    beta, clipped = clipped_command(np.array([2.0, -2.0, 1.0, -1.0, 0.5, 3.0]),
                                    np.array([False, False, False, False, False, True]), 1.0)
    assert beta.tolist() == [1.0, -1.0, 1.0, -1.0, 0.5, 0.0]
    assert clipped.tolist() == [True, True, False, False, False, False]


@pytest.mark.parametrize("n", [1, 255, 257])
def test_vector_hold_update_steps_every_vehicle_once(n):
    """CHUNK = 256 vehicles a buffer: 1, 255 (one chunk) and 257 (a second chunk of one) vehicles each get
    x' = A_d x + B beta + D once, B and D read at the given phase column (2 of 3). A_d = [[1, 1], [0, 1]],
    x_i = (i, 1), B = (0, 1), beta_i = 1, D_i = (i, 0): x_i' = (i + 1 + i, 2)."""
    from bauv_gym.stepping import CHUNK, vector_hold_update

    assert CHUNK == 256
    chunks = (n + CHUNK - 1) // CHUNK
    x = np.stack([np.arange(n, dtype=float), np.ones(n)])
    B, D = np.zeros((3, n, 2)), np.full((3, n, 2), 99.0)
    B[2, :, 1] = 1.0
    D[2, :, 0], D[2, :, 1] = np.arange(n), 0.0
    vector_hold_update(x, np.array([[1.0, 1.0], [0.0, 1.0]]), B, D, 2, np.ones(n), np.zeros((chunks, 2)), np.zeros((chunks, 1, 2)))
    np.testing.assert_array_equal(x[0], 2.0 * np.arange(n) + 1.0)
    np.testing.assert_array_equal(x[1], np.full(n, 2.0))


def _python_and_numpy_vector_envs(env_id, n, kwargs):
    import gymnasium as gym

    import bauv_gym  # noqa: F401
    from bauv_gym import accel, dynamics, stepping

    rates, derivatives = {"BAUVDive-v0": (dynamics.dive_rates, dynamics.dive_derivatives),
                          "BAUVYaw-v0": (dynamics.yaw_rates, dynamics.yaw_derivatives)}[env_id]

    def python_kernel(*args):
        with np.errstate(over="ignore", invalid="ignore"):
            return stepping.vector_step(rates, *args)

    envs = []
    for kernel in (python_kernel, accel.vector_step_kernel(derivatives, jit=False)):
        vector = gym.make_vec(env_id, num_envs=n, **kwargs).unwrapped
        vector._step_kernel = kernel
        envs.append(vector)
    return envs


@pytest.mark.parametrize("env_id, n, kwargs, steps", [
    ("BAUVDive-v0", 2, {"episode_duration": 0.25}, 30),  # the ideal actuator: every stage at the command
    ("BAUVDive-v0", 1, {"disturbance": {"current": {"speed": 0.05, "std": 0.02, "time_constant": 3.0}}}, 20),  # one vehicle, current
    ("BAUVDive-v0", 2, {"disturbance": {"current": {"speed": 0.05}}}, 5),  # a constant current: no noise block (empty)
    ("BAUVDive-v0", 255, {"model": "linear"}, 2), ("BAUVDive-v0", 257, {"model": "linear"}, 2),  # one chunk, two chunks
    ("BAUVYaw-v0", 3, {"model": "linear", "control_period": 20.0, "episode_duration": 100.0}, 6),  # each step terminates
    ("BAUVYaw-v0", 2, {"control_period": 0.5, "episode_duration": 100.0, "max_bias_angle": 1.2, "d_cg": 0.3}, 4),  # as this, RK4
])
def test_python_vector_step_equals_batch_step_edges(env_id, n, kwargs, steps):
    """As test_python_vector_step_equals_batch_step, on the ideal actuator, one vehicle with a Gauss-Markov current (its
    current advances every step), 255 and 257 vehicles (CHUNK = 256) and 20 s linear steps, each of which leaves the
    envelope (terminated, with the penalty 100 (T_ep - t) of its end time t; the next step autoresets), and 0.5 s RK4 yaw steps
    at beta = 1.2 rad with d_cg = 0.3 m, which spin the vehicle out of its envelope in one step."""
    envs = _python_and_numpy_vector_envs(env_id, n, kwargs)
    rng = np.random.default_rng(2)
    for env in envs:
        env.reset(seed=4)
    terminations, currents = 0, set()
    for step in range(steps):
        actions = np.full((n, 1), 1.2) if "d_cg" in kwargs else rng.uniform(-1.0, 1.0, size=(n, 1))
        (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) = (env.step(actions) for env in envs)
        np.testing.assert_array_equal(te1, te2, err_msg=f"step {step}")
        np.testing.assert_array_equal(tr1, tr2, err_msg=f"step {step}")
        for a, b in ((o1, o2), (r1, r2), (envs[0].state, envs[1].state), (i1["current"], i2["current"]), (i1["time"], i2["time"])):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12, err_msg=f"step {step}")
        terminations += int(te1.sum())
        currents.add(float(i1["current"][0]))
    if "control_period" in kwargs:
        assert terminations == n * steps // 2  # one step to terminate, one to autoreset
    if "std" in kwargs.get("disturbance", {}).get("current", {}):
        assert len(currents) == steps  # a new current every step
    elif "disturbance" in kwargs:
        assert currents == {0.05}  # constant


# ----- run 5: disturbances' validation -----
@pytest.mark.parametrize("value", [True, None, "ab", 3j])
def test_disturbance_range_refuses_bools_none_and_non_numbers_with_the_full_text(value):
    # a bool is an int to isinstance, yet no range; None / "ab" / 3j are neither a number nor a pair of numbers
    from bauv_gym.disturbances import _range

    with pytest.raises(ValueError) as err:
        _range("r", value)
    assert str(err.value) == f"r={value!r} is not valid; give a finite number or a (low, high) pair"


def test_disturbance_range_ends_and_bound_text():
    """Finite, low <= high, and low >= low_limit where one is given (0 itself allowed); the message names the bound only
    when there is one."""
    import math

    from bauv_gym.disturbances import Range, _range

    assert _range("f", (0.0, 2.0), low_limit=0.0) == Range(0.0, 2.0)
    assert _range("f", 0.0, low_limit=0.0) == Range(0.0, 0.0)
    for value in ((-math.inf, 0.0), (0.0, math.inf), (math.nan, 1.0), (2.0, 1.0)):
        with pytest.raises(ValueError) as err:
            _range("r", value)
        assert str(err.value) == f"r={value!r} is not valid; it must be finite with low <= high"
    with pytest.raises(ValueError) as err:
        _range("f", (-1.0, 2.0), low_limit=0.0)
    assert str(err.value) == "f=(-1.0, 2.0) is not valid; it must be finite with low <= high, both >= 0.0"


@pytest.mark.parametrize("key, spec", [("disturbance['force']", {"force": (1, 0)}), ("disturbance['moment']", {"moment": (1, 0)}),
                                       ("disturbance['wave']['force']", {"wave": {"force": (1, 0)}})])
def test_disturbance_spec_messages_name_the_key(key, spec):
    from bauv_gym.disturbances import disturbance_spec

    with pytest.raises(ValueError) as err:
        disturbance_spec(spec)
    assert str(err.value) == f"{key}=(1, 0) is not valid; it must be finite with low <= high"
