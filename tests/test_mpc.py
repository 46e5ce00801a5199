"""MPC baseline and its oracle (baselines/mpc.py): oracle vs dlqr, tracking, constraints, offset-free."""

from __future__ import annotations

import math
import sys
import copy
from types import SimpleNamespace

import control
import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401  (registers the envs)
from baselines import controller_class, make_controller
from baselines._periodic_lq import PeriodicModel, periodic_gains, periodic_riccati
from baselines._mpc_batch import _Episodes
from baselines.mpc import actuator_limits
from bauv_gym.envs import EFFORT_WEIGHT

DURATION = 20.0  # s: short episodes keep the file fast


@pytest.fixture(scope="module")
def osqp():
    return pytest.importorskip("osqp")


def run(env, controller, options, seed=0):
    """Roll out one episode; (errors, commands, return, terminated)."""
    obs, info = env.reset(seed=seed, options=options)
    controller.reset()
    errors, commands, total = [], [], 0.0
    while True:
        action = controller.act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        errors.append(info["tracking_error"])
        commands.append(float(action[0]))
        total += reward
        if terminated or truncated:
            return np.array(errors), np.array(commands), total, terminated


def last_periods(values, steps=16, periods=16):
    """The last whole fin periods of a per-step signal (so fin ripple averages out)."""
    return values[-steps * periods :]


@pytest.mark.parametrize("env_id, target, tolerance", [("BAUVDive-v0", 1.0, 0.01), ("BAUVYaw-v0", math.radians(20), math.radians(0.05))])
def test_reaches_the_set_point_nominal(osqp, env_id, target, tolerance, record_property):
    env = gym.make(env_id, observation="state", episode_duration=DURATION)
    mpc = make_controller("mpc", env)
    errors, commands, total, terminated = run(env, mpc, {"target": target, "fin_scale": 1.0})
    steady = last_periods(errors)
    assert not terminated
    assert np.sqrt(np.mean(steady**2)) < tolerance  # what is left is the fin ripple
    assert abs(np.mean(steady)) < 0.1 * tolerance
    assert np.max(np.abs(commands)) <= env.unwrapped.max_bias_angle
    assert mpc.solver_failures == 0
    stats = mpc.solve_time_stats()  # recorded, not asserted: the speed figures live in the docs
    assert stats["steps"] == len(errors)
    record_property("solve_time_ms", {k: round(v * 1e3, 3) for k, v in stats.items() if k != "steps"})


def test_unconstrained_move_is_the_dlqr_optimum(osqp):
    """No fin forcing (B constant, D = 0), no constraint active: the periodic Riccati design and
    the QP's first move are the infinite-horizon LQR of the same cost (python-control dlqr)."""
    from baselines.mpc import CondensedQP

    env = gym.make("BAUVDive-v0", observation="state")
    mpc = make_controller("mpc", env)
    A, b, C = mpc.model.A[0], mpc.model.B.mean(axis=0), mpc.model.C
    steps, n = mpc.model.B.shape
    model = PeriodicModel(mpc.model.A, np.tile(b, (steps, 1)), np.zeros((steps, n)), C, mpc.control_period)
    Q = mpc.q * np.outer(C, C)
    riccati = periodic_riccati(model, Q, mpc.r)
    gains = periodic_gains(model, riccati, mpc.r)
    K, S, _ = control.dlqr(A, b.reshape(-1, 1), Q, mpc.r)
    np.testing.assert_allclose(riccati, np.broadcast_to(S, riccati.shape), rtol=1e-6, atol=1e-9 * np.abs(S).max())
    np.testing.assert_allclose(gains, np.broadcast_to(np.ravel(K), gains.shape), rtol=1e-6)
    dx0 = np.array([1e-3, -2e-3, 5e-3, 1e-3])  # a move well inside the bias limit
    for prestabilised in (True, False):
        qp = CondensedQP(model, riccati, gains, Q, mpc.r, 2 * steps, mpc.max_bias_angle, None, mpc.envelope, 4, 1e-9, prestabilised)
        du, ok = qp.solve(0, dx0, np.zeros((2 * steps + 1, n)), np.zeros(2 * steps), None)
        assert ok
        assert du[0] == pytest.approx(-np.ravel(K) @ dx0, abs=1e-6)


def test_bias_limit_holds_at_every_step(osqp):
    limit = math.radians(8.0)
    env = gym.make("BAUVDive-v0", observation="state", episode_duration=5.0, max_bias_angle=limit)
    mpc = make_controller("mpc", env)
    errors, commands, _, terminated = run(env, mpc, {"target": 3.0, "fin_scale": 1.0})
    assert not terminated
    assert np.max(np.abs(commands)) <= limit + 1e-6
    assert np.max(np.abs(commands)) > 0.99 * limit  # the limit was reached, so it was the QP that kept it
    assert mpc.solver_failures == 0


def test_rate_constraint_respected(osqp):
    rate = 2.0  # rad/s: 0.9 deg per 7.8 ms step (the realistic preset: 5.2)
    try:
        env = gym.make("BAUVDive-v0", observation="state", episode_duration=5.0, actuator_rate_limit=rate)
    except TypeError:  # an env without the actuator layer: give the controller the attribute it reads
        env = gym.make("BAUVDive-v0", observation="state", episode_duration=5.0)
        env.unwrapped.actuator_rate_limit = rate
    mpc = make_controller("mpc", env)
    assert mpc.rate_limit == rate
    _, commands, _, terminated = run(env, mpc, {"target": 1.0, "fin_scale": 1.0})
    steps = np.abs(np.diff(np.concatenate([[0.0], commands])))
    assert not terminated
    assert np.max(steps) <= rate * env.unwrapped.control_period * (1 + 1e-6)
    assert np.max(steps) > 0.9 * rate * env.unwrapped.control_period  # active, not trivially met
    assert mpc.solver_failures == 0


def test_oracle_vs_mpc_at_fin_scale_1_25(osqp):
    env = gym.make("BAUVDive-v0", observation="state", episode_duration=15.0)
    mpc, oracle = make_controller("mpc", env), make_controller("mpc-oracle", env)
    assert "ORACLE" in controller_class("mpc-oracle").observes
    options = {"target": 1.0, "fin_scale": 1.25}
    results = {}
    for name, controller in (("mpc", mpc), ("oracle", oracle)):
        errors, _, total, terminated = run(env, controller, options)
        assert not terminated
        results[name] = (np.sqrt(np.mean(last_periods(errors) ** 2)), total)
    # the oracle designs on the episode's true fins: a scalar scale multiplies B and D
    np.testing.assert_allclose(oracle.model.B, 1.25 * mpc.model.B, rtol=1e-9)
    np.testing.assert_allclose(oracle.model.D, 1.25 * mpc.model.D, rtol=1e-9)
    # both settle; the perfect model is no worse than the estimated disturbance (to 5 %)
    assert results["mpc"][0] < 0.01 and results["oracle"][0] < 0.01
    assert results["oracle"][1] >= 1.05 * results["mpc"][1]


@pytest.mark.parametrize("disturbance", ["periodic", "constant"])
def test_offset_free_under_a_constant_force(osqp, disturbance):
    """A constant heave force and pitch moment the model does not have (on the env's exact linear
    model): the disturbance estimate removes the steady error. Hand loop on the periodic model."""
    env = gym.make("BAUVDive-v0", observation="state")
    mpc = make_controller("mpc", env, disturbance=disturbance)
    model = mpc.model
    unknown = np.array([2e-4, 1e-4, 0.0, 0.0])  # per step: ~0.03 m/s^2 heave, ~0.01 rad/s^2 pitch
    omega, T = env.unwrapped.nominal_plant.fin_omega, mpc.control_period
    x, target = np.zeros(4), 0.5
    mpc.reset()
    outputs = []
    for k in range(16 * 128):  # 16 s
        phase = k % mpc.steps
        y = x @ model.C
        obs = np.concatenate([[y, target, y - target, math.sin(omega * k * T), math.cos(omega * k * T)], x])
        beta = mpc.act(obs)[0]
        x = model.A[phase] @ x + model.B[phase] * beta + model.D[phase] + unknown
        outputs.append(x @ model.C)
    steady = last_periods(np.array(outputs) - target)
    assert abs(np.mean(steady)) < 1e-6  # the fin ripple (~9 mm here) averages out over whole periods
    assert np.sqrt(np.mean(steady**2)) < 0.01


def test_offset_free_under_a_fin_scale_error_linear_env(osqp):
    """Exact linear env, fins 25 % stronger than the design: no steady mean error (constant reference)."""
    env = gym.make("BAUVDive-v0", observation="state", model="linear", episode_duration=DURATION)
    mpc = make_controller("mpc", env)
    errors, _, _, terminated = run(env, mpc, {"target": 0.0, "fin_scale": 1.25, "initial_state": [0.0, 0.0, 0.5, 0.0]})
    steady = last_periods(errors)
    assert not terminated
    assert abs(np.mean(steady)) < 1e-5


def test_without_osqp_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "osqp", None)  # import osqp now raises ImportError
    env = gym.make("BAUVDive-v0", observation="state")
    with pytest.raises(ImportError, match=r"bauv_gym\[mpc\]"):
        make_controller("mpc", env)


def test_actuator_lag_is_modelled(osqp):
    """A 0.1 s fin lag (ten times the realistic preset's 0.01 s): the design carries it as a state and the dive holds."""
    try:
        env = gym.make("BAUVDive-v0", observation="state", episode_duration=8.0, actuator_time_constant=0.1)
    except TypeError:
        pytest.skip("this env has no actuator layer")
    mpc = make_controller("mpc", env)
    assert mpc.lag is not None and mpc.design_model.B.shape[1] == 6  # (w, q, z, theta, lag, command)
    errors, _, _, terminated = run(env, mpc, {"target": 1.0, "fin_scale": 1.0})
    assert not terminated
    assert np.sqrt(np.mean(last_periods(errors) ** 2)) < 0.05
    assert mpc.solver_failures == 0


# ----- batched evaluation (issue 11 / benchmark v2): one source for one episode or N --------------
BATCH_CASES = [
    ("BAUVDive-v0", "mpc", {}, 2.0),  # nominal: the climb saturates (OSQP), fin scale 1.2 does not
    ("BAUVYaw-v0", "mpc", {"realism": "realistic"}, 1.0),  # noise and the rate limit: OSQP on most steps
    ("BAUVDive-v0", "mpc-oracle", {"realism": "realistic"}, 1.0),  # per-vehicle true plant and load
]


@pytest.mark.parametrize("env_id, name, kwargs, duration", BATCH_CASES)
def test_batched_equals_single(osqp, env_id, name, kwargs, duration):
    from bauv_gym.evaluation import episode_metrics, run_episode, run_episodes

    seeds = [3, 4, 5]
    options = [{"fin_scale": 0.8}, None, {"fin_scale": 1.2}] if not kwargs else [None] * 3
    env = gym.make(env_id, observation="state", episode_duration=duration, **kwargs)
    vector_env = gym.make_vec(env_id, num_envs=3, observation="state", episode_duration=duration, **kwargs)
    controller = make_controller(name, env)
    batch = controller.batch(3)
    batched = run_episodes(vector_env, batch, seeds, options)
    plane, T = env.unwrapped.spec_plane.name, env.unwrapped.control_period
    fractions = []
    for i, (seed, opts) in enumerate(zip(seeds, options)):
        single = run_episode(env, controller, seed, opts)
        np.testing.assert_array_equal(batched[i].beta, single.beta)  # the same actions, bit for bit
        a, b = episode_metrics(batched[i], plane, T, duration), episode_metrics(single, plane, T, duration)
        for key in a:
            assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-12, nan_ok=True), key
        stats, single_stats = batch.solve_time_stats()[i], controller.solve_time_stats()
        assert stats["steps"] == single_stats["steps"] == len(single.beta) - 1
        assert stats["osqp_calls"] == single_stats["osqp_calls"] and stats["failures"] == single_stats["failures"]
        fractions.append(stats["osqp_fraction"])
    assert max(fractions) > 0.0 and min(fractions) < 1.0  # both paths ran: OSQP, and the unconstrained optimum


def test_skipping_the_qp_returns_its_optimum(osqp):
    """Where no constraint binds, the free response (the periodic LQR loop) is what OSQP finds, for
    plain moves with a rate limit (angle rows) and for prestabilised ones, from every start phase."""
    rng = np.random.default_rng(0)
    for kwargs in ({}, {"actuator_rate_limit": 10.0}):
        env = gym.make("BAUVDive-v0", observation="state", **kwargs)
        mpc = make_controller("mpc", env, eps=1e-10)
        design = mpc.nominal_design
        qp = design.qp.spawn()
        n_d = design.design_model.B.shape[1]
        for p0 in (0, 5, 11):
            dx0 = 1e-3 * rng.standard_normal(n_d)
            free = design.free[p0] @ dx0
            x_orbit = np.zeros((qp.horizon + 1, n_d))
            assert np.all(np.abs(free[: qp.horizon]) < qp.input_limit)  # inside every bound
            du, ok = qp.solve(p0, dx0, x_orbit, np.zeros(qp.horizon), None)
            assert ok
            np.testing.assert_allclose(du, free[: qp.horizon], atol=1e-7 * np.abs(free[: qp.horizon]).max() + 1e-12)


def test_oracle_designs_each_vehicle_on_its_true_plant_and_load(osqp):
    env = gym.make("BAUVDive-v0", observation="state", episode_duration=1.0, realism="realistic")
    vector_env = gym.make_vec("BAUVDive-v0", num_envs=3, observation="state", episode_duration=1.0, realism="realistic")
    oracle = make_controller("mpc-oracle", env)
    batch = oracle.batch(3)
    with pytest.raises(ValueError, match="vector env"):
        batch.reset()  # the truth is per vehicle: no reset without the env
    vector_env.reset(seed=[10, 11, 12])
    batch.reset(vector_env)
    nominal = oracle.nominal_design.model
    from baselines._periodic_lq import known_load_forcing, periodic_model

    for i, design in enumerate(batch._episodes.designs):
        plant, draw = vector_env.unwrapped.true_plants[i], vector_env.unwrapped.true_disturbances[i]
        truth = periodic_model(plant, oracle.control_period)
        scale = vector_env.unwrapped._fin_scale[i]
        np.testing.assert_allclose(design.model.B, scale * nominal.B, rtol=1e-9)  # the vehicle's own fins
        load = known_load_forcing(plant, oracle.control_period, draw)
        assert np.abs(load).max() > 1e-4  # the preset's load is not zero ...
        np.testing.assert_allclose(design.model.D, truth.D + load, rtol=1e-12, atol=1e-15)  # ... and the oracle has it
    assert len({d.model.B.tobytes() for d in batch._episodes.designs}) == 3


def test_known_load_is_the_exact_hold_of_a_constant_force():
    """A constant heave force F_0 alone: D_load[p] = int_0^T e^{A s} ds M^-1 (F_0, 0), the same every phase."""
    import scipy.linalg

    from bauv_gym.disturbances import DisturbanceDraw
    from bauv_gym.linearize import linear_model
    from bauv_gym.params import dive_coefficients
    from baselines._periodic_lq import known_load_forcing

    env = gym.make("BAUVDive-v0", observation="state")
    plant, T = env.unwrapped.nominal_plant, env.unwrapped.control_period
    draw = DisturbanceDraw(force=5.0, moment=0.0, wave_force=0.0, wave_moment=0.0, wave_omega=plant.fin_omega,
                           wave_phase=0.0, current_mean=0.0, current_start=0.0)
    c = dive_coefficients(plant)
    b = np.zeros(4)
    b[:2] = np.array([[c.inv11, c.inv12], [c.inv21, c.inv22]]) @ [5.0, 0.0]
    block = np.zeros((5, 5))
    block[:4, :4], block[:4, 4] = linear_model(plant).A, b
    expected = scipy.linalg.expm(block * T)[:4, 4]
    load = known_load_forcing(plant, T, draw)
    np.testing.assert_allclose(load, np.broadcast_to(expected, load.shape), rtol=1e-9, atol=1e-15)


def test_mpc_check_script_tiny_run(osqp):
    """benchmarks.studies.mpc_check's batch runner on two 1 s episodes: metrics, QP statistics and CPU per episode."""
    from benchmarks.studies import mpc_check

    result = mpc_check.run_group("BAUVYaw-v0", {}, "mpc-oracle", {}, [0, 1], [{"fin_scale": 1.2}, None], 1.0)
    assert result["episodes"] == 2 and len(result["metrics"]) == 2 and len(result["stats"]) == 2
    assert all(s["steps"] == 128 for s in result["stats"])
    assert 0.0 < result["controller_cpu"] <= result["total_cpu"]
    share, median, p99 = mpc_check._solve_summary(result["stats"])
    assert 0.0 <= share <= 1.0 and 0.0 < median <= p99
    for bad in (["--per-group", "0"], ["--cost", "--design", "[2]"], ["--cost", "--design", "{rate_weight: 2}"]):
        with pytest.raises(SystemExit) as exit_info:
            mpc_check.main(bad)
        assert exit_info.value.code == 2, bad  # a bad value stops before any episode


def test_bounds_only_stage_gives_the_full_qp_optimum(osqp, monkeypatch):
    """The QP's first stage drops the envelope rows and the slack: where its answer meets the envelope
    it is the full QP's optimum, and where it does not the second stage (the full QP) runs; either
    way the moves are those of the full QP solved directly. Rate-limited plain moves and prestabilised
    ones; the env's envelope (a bound binds, the envelope does not) and a 2 % one (the envelope binds)."""
    import baselines._mpc_qp as mpc_module

    monkeypatch.setattr(mpc_module, "ITERATION_BUDGET", 20000)  # to tolerance 1e-8, not the real-time budget
    for kwargs in ({"actuator_rate_limit": 10.0}, {}):
        env = gym.make("BAUVDive-v0", observation="state", **kwargs)
        for fraction, state, second_stage in ((0.9, [0.0, 0.3, 0.0, 0.1], False), (0.02, [0.5, 0.0, 0.0, 0.8], True)):
            design = make_controller("mpc", env, eps=1e-8, envelope_fraction=fraction).nominal_design
            qp = design.qp
            n_d, H = design.design_model.B.shape[1], qp.horizon
            dx0 = np.zeros(n_d)
            dx0[:4] = np.array(state) * qp.envelope / fraction * 0.02  # the same state in both cases
            x_orbit, u_orbit = np.zeros((H + 1, n_d)), np.zeros(H)
            two, full = qp.spawn(), qp.spawn()
            du_two, ok_two = two.solve(0, dx0, x_orbit, u_orbit, None)
            du_full, ok_full = full.solve(0, dx0, x_orbit, u_orbit, None, envelope=True)
            assert ok_two and ok_full
            np.testing.assert_allclose(du_two, du_full, atol=1e-5 * np.abs(du_full).max())
            assert ((0, False) in two.solvers) == second_stage, (kwargs, fraction)  # the full QP's solver


def test_each_step_stays_within_the_iteration_budget(osqp):
    """Realistic dive (noise, rate limit: OSQP on most steps): no step's solve runs past the budget."""
    from baselines.mpc import ITERATION_BUDGET, MIN_ITERATIONS

    env = gym.make("BAUVDive-v0", observation="state", episode_duration=3.0, realism="realistic")
    mpc = make_controller("mpc", env)
    obs, _ = env.reset(seed=920003)
    mpc.reset()
    iterations, calls = [], 0
    for _ in range(int(3.0 / env.unwrapped.control_period)):
        beta = mpc.act(obs)
        assert abs(beta) <= env.unwrapped.max_bias_angle
        if len(mpc._episodes.osqp_times[0]) > calls:  # OSQP ran this step
            calls = len(mpc._episodes.osqp_times[0])
            iterations.append(mpc._episodes.qps[0].last_info[1])
        obs, _, terminated, truncated, _ = env.step(beta)
        if terminated or truncated:
            break
    assert calls > 50
    assert max(iterations) <= ITERATION_BUDGET + MIN_ITERATIONS


def test_rate_weight_auto_follows_the_declared_sensor_noise(osqp):
    """rate_weight='auto' (default): 2 on a noise-free env with a rate limit, NOISY_RATE_WEIGHT where the
    env declares sensor noise (the realistic preset); a number wins; other strings are refused."""
    from baselines.mpc import NOISY_RATE_WEIGHT, QUIET_RATE_WEIGHT

    quiet = gym.make("BAUVDive-v0", observation="state", actuator_rate_limit=10.0)
    noisy = gym.make("BAUVDive-v0", observation="state", realism="realistic")
    assert make_controller("mpc", quiet).rate_weight == QUIET_RATE_WEIGHT == 2.0
    assert make_controller("mpc", noisy).rate_weight == NOISY_RATE_WEIGHT != QUIET_RATE_WEIGHT
    assert make_controller("mpc", noisy, rate_weight=3.0).rate_weight == 3.0
    for bad in ("high", -1.0):
        with pytest.raises(ValueError, match="rate_weight"):
            make_controller("mpc", noisy, rate_weight=bad)


def _scalar_qp(monkeypatch, budget, horizon, input_limit, angle_limit, envelope, eps, prestabilised=True):
    """A hand-checkable CondensedQP: x' = 1.05 x + b[p] u, b = (1, 0.5); with `angle_limit`, the
    rate-augmented pair (x, angle), angle' = angle + u and x' = 1.05 x + b[p] angle."""
    from baselines import _mpc_qp

    monkeypatch.setattr(_mpc_qp, "ITERATION_BUDGET", budget)
    if angle_limit is None:
        A, B = np.full((2, 1, 1), 1.05), np.array([[1.0], [0.5]])
    else:
        A = np.array([[[1.05, 1.0], [0.0, 1.0]], [[1.05, 0.5], [0.0, 1.0]]])
        B = np.array([[0.0, 1.0], [0.0, 1.0]])
    model = PeriodicModel(A, B, np.zeros_like(B), np.eye(A.shape[1])[0], 0.5)
    Q = np.eye(A.shape[1])
    riccati = periodic_riccati(model, Q, 0.5)
    return _mpc_qp.CondensedQP(model, riccati, periodic_gains(model, riccati, 0.5), Q, 0.5, horizon, input_limit,
                               angle_limit, np.array(envelope), horizon, eps, prestabilised)


@pytest.mark.parametrize("prestabilised", [True, False])
def test_envelope_out_of_reach_is_met_with_positive_slack(osqp, monkeypatch, prestabilised):
    """Regression: the slack entered the envelope rows with the wrong sign (s >= 0 tightened them), so an
    envelope out of reach made the QP primal infeasible and `solve` returned OSQP's certificate (~2e9).
    By hand: from dx0 = -1.5 at phase 1 (b = 0.5, 1, 0.5) the largest moves u = (0.4, 0.4, 0.4)
    (du = 0.4 - u_orbit = (0.4, 0.35, 0.3)) reach x_3 = -0.3 + 1.05^3 (-1.5) + 1.05^2 0.2 + 1.05 0.35 + 0.15
    = -1.2984375, beyond the envelope 1.2: every move at its bound (the 1e4 slack price dominates)
    and s = 1.2984375 / 1.2 - 1 = 0.08203125."""
    qp = _scalar_qp(monkeypatch, 20000, 3, 0.4, None, [1.2], 1e-9, prestabilised)
    x_orbit = np.zeros((4, 1))
    x_orbit[3, 0] = -0.3
    u_orbit = np.array([0.0, 0.05, 0.1])
    du, ok = qp.solve(1, np.array([-1.5]), x_orbit, u_orbit, None)
    assert qp.last_info[0] != "primal infeasible"
    np.testing.assert_allclose(du, [0.4, 0.35, 0.3], atol=1e-5)
    assert np.all(np.abs(u_orbit + du) <= 0.4 + 1e-5)
    assert qp.last_v[-1] == pytest.approx(1.2984375 / 1.2 - 1.0, abs=1e-5)


def test_no_usable_solution_falls_back_to_the_lqr_move(osqp, monkeypatch):
    """A genuinely infeasible hard set (the angle 0.3 cannot come within its limit 0.1 at rate 0.05 per
    step): OSQP's infeasibility certificate is not applied; the move is v = 0's, the periodic LQR move
    -K dx0, and the solve is reported as failed (counted in `solver_failures`)."""
    qp = _scalar_qp(monkeypatch, 5000, 4, 0.05, 0.1, [10.0], 1e-6)
    dx0 = np.array([0.0, 0.3])
    du, ok = qp.solve(0, dx0, np.zeros((5, 2)), np.zeros(4), None)
    assert "infeasible" in qp.last_info[0] and not ok
    np.testing.assert_allclose(du, qp.phase(0).Mx @ dx0)
    assert du[0] == pytest.approx(-qp.gains[0] @ dx0)


# ----- per-step bookkeeping on the env it was designed for: on the linear env with the nominal fins the periodic model is -----
# the plant itself, so its disturbance observer sees only the float32 rounding of the observed state; and the fin phase it
# reads from obs[3:5] is the step index mod 16
@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
@pytest.mark.usefixtures("osqp")
def test_on_its_own_model_the_mpc_observer_sees_no_disturbance_and_reads_the_fin_phase(env_id):
    env = gym.make(env_id, model="linear", observation="state", fin_uncertainty=0.0)
    controller = make_controller("mpc", env)
    obs, _ = env.reset(seed=0, options={"target": 0.5 if env_id == "BAUVDive-v0" else 0.2})
    controller.reset()
    phases, moved = [], 0.0
    for _ in range(20):
        beta = controller.act(obs)
        moved = max(moved, abs(beta))
        obs = env.step(np.array([beta]))[0]
        phases.append(int(controller._episodes.previous[1][0]))
    assert phases == [k % 16 for k in range(20)]
    # the commands are not small (a wrong sign on B beta in the prediction would show as a residual of about B beta) ...
    assert moved > 0.05
    # ... and the estimate stays at the rounding of float32 observations (about 1e-8 here)
    assert np.abs(controller._episodes.d).max() < 1e-6


# ----- `_step` by hand: the delay, the observer, which episodes go to OSQP, the rate limit, a ramp reference -----
def observations(xs, phases, references, obs_dim):
    """Observations (N, obs_dim) with the state x, the fin phase p of 16 (obs[3:5] = sin, cos) and the reference (obs[1])."""
    xs = np.atleast_2d(np.asarray(xs, dtype=float))
    obs = np.zeros((len(xs), obs_dim))
    angle = 2.0 * math.pi * np.asarray(phases, dtype=float) / 16.0
    obs[:, 1], obs[:, 3], obs[:, 4] = references, np.sin(angle), np.cos(angle)
    obs[:, 5 : 5 + xs.shape[1]] = xs
    return obs


def controller(**env_kwargs):
    design = env_kwargs.pop("design", {})
    env = gym.make("BAUVDive-v0", observation="state", **env_kwargs)
    mpc = make_controller("mpc", env, **design)
    env.reset(seed=0)
    mpc.reset()
    return mpc, env.observation_space.shape[0]


@pytest.mark.usefixtures("osqp")
def test_with_a_delay_the_move_is_the_delay_free_move_at_the_state_propagated_through_the_queued_angles():
    """Delay 2 and a 0.1 s lag: the move equals the delay-free controller's at the state, phase and lag output reached
    after the two commands in flight, propagated here with the model matrices, the disturbance estimate and the lag's
    exact sampled formulas."""
    tau, d = 0.1, 2
    delayed, obs_dim = controller(actuator_delay_steps=d, actuator_time_constant=tau)
    plain, _ = controller(actuator_time_constant=tau)
    T = delayed.control_period
    phi = math.exp(-T / tau)  # lag output after a step of a held command: u + (a - u) phi
    gamma = tau / T * (1.0 - phi)  # its mean over the step: u + (a - u) gamma
    assert delayed.lag == pytest.approx((phi, gamma), rel=1e-12)
    A, B, D = delayed.model.A, delayed.model.B, delayed.model.D
    x0, p, reference, applied = np.array([0.02, -0.01, 0.3, 0.015]), 5, 0.25, -0.04
    queue = np.array([0.07, -0.05, 0.09])  # [0]: leaves the delay line now, [1], [2]: still in flight, [2] the last
    estimate = np.outer(np.arange(16) - 7.5, [1e-4, -2e-4, 3e-4, 1e-4])  # a disturbance estimate d[p], per phase
    x, a = x0.copy(), applied
    for j in (1, 2):
        q = (p + j - 1) % 16
        seen = queue[j] + (a - queue[j]) * gamma
        x = A[q] @ x + B[q] * seen + D[q] + estimate[q]
        a = queue[j] + (a - queue[j]) * phi
    ep = delayed._episodes
    ep.commands[0], ep.applied[0], ep.d[0] = queue, applied, estimate
    beta_delayed = delayed._step(ep, observations(x0, p, reference, obs_dim))
    ref = plain._episodes  # the same estimate (the orbit's response to it left at 0 in both)
    ref.commands[0, -1], ref.applied[0], ref.d[0] = queue[-1], a, estimate
    beta_plain = plain._step(ref, observations(x, (p + d) % 16, reference, obs_dim))
    assert abs(beta_plain[0]) > 1e-3  # not a trivial move
    np.testing.assert_allclose(beta_delayed, beta_plain, rtol=1e-9, atol=1e-12)
    # the delay line shifts by one: the next command to leave is queue[1], the last the new move
    np.testing.assert_array_equal(ep.commands[0], [queue[1], queue[2], beta_delayed[0]])


@pytest.mark.parametrize("mode", ["constant", "periodic"])
@pytest.mark.usefixtures("osqp")
def test_the_observer_estimates_a_known_constant_load_on_its_own_model(mode):
    """x' = A[p] x + B[p] beta + D[p] + w with a constant w: each update moves the estimate by L (w - d), so after k
    updates "constant" holds (1 - (1 - L)^k) w in every phase, "periodic" L w in each phase seen once and 0 elsewhere;
    and the orbit it keeps is a periodic orbit of the model with the estimate added to D, whose input is the move on it."""
    mpc, obs_dim = controller(design={"disturbance": mode})
    A, B, D, L = mpc.model.A, mpc.model.B, mpc.model.D, mpc.observer_gain
    assert mpc.disturbance == mode and not mpc.rate_augmented and mpc.lag is None
    w = np.array([0.003, -0.002, 0.001, 0.0005])
    ep, x, k = mpc._episodes, np.zeros(4), 4
    for step in range(k + 1):
        beta = mpc._step(ep, observations(x, step, 0.0, obs_dim))[0]
        x = A[step] @ x + B[step] * beta + D[step] + w
    if mode == "constant":
        expected = np.tile((1.0 - (1.0 - L) ** k) * w, (16, 1))
    else:
        expected = np.zeros((16, 4))
        expected[:k] = L * w
    np.testing.assert_allclose(ep.d[0], expected, rtol=1e-9, atol=1e-15)
    x_orbit, u_orbit = ep.base_x[0] + ep.orbit_x[0], ep.base_u[0] + ep.orbit_u[0]
    for q in range(16):
        np.testing.assert_allclose(x_orbit[(q + 1) % 16], A[q] @ x_orbit[q] + B[q] * u_orbit[q] + D[q] + ep.d[0, q],
                                   rtol=1e-9, atol=1e-12)
    assert np.abs(ep.orbit_x).max() > 1e-3  # the load moved the orbit
    # on that orbit (no observer update: previous cleared) the LQR loop adds nothing: the move is the orbit's input
    ep.previous = None
    beta = mpc._step(ep, observations(x_orbit[k + 1], k + 1, 0.0, obs_dim))
    np.testing.assert_allclose(beta, u_orbit[k + 1], rtol=1e-9, atol=1e-12)


@pytest.mark.usefixtures("osqp")
def test_only_the_episodes_whose_free_moves_break_a_limit_go_to_osqp():
    """Six episodes in one batch step: on the orbit at the reference (the LQR loop's moves are the orbit's, inside
    every limit: no QP, the move is the orbit's input by hand); 2 m off the reference either way (the free moves
    exceed the 1.2 rad fin limit: OSQP, bounds only); at a reference past the soft envelope (no move is needed for the inputs, the
    envelope rows are broken: OSQP). Then one step on the orbit for all three: none needs a QP and the warm starts go;
the solve-time records name the step and hold plausible durations."""
    mpc, obs_dim = controller()
    design = mpc.nominal_design
    ep = _Episodes([design] * 6, mpc.delay_steps)
    base_x, base_u = design.orbit.base_x, design.orbit.base_u
    z_env = mpc.envelope[2]
    small, over = [0.0, 0.0, 0.05, 0.0], [0.0, 0.0, 0.1, 0.0]
    xs = [base_x[0], base_x[0] + [0.0, 0.0, 2.0, 0.0], base_x[0] + [0.0, 0.0, 1.05 * z_env, 0.0],
          base_x[0] - [0.0, 0.0, 2.0, 0.0], base_x[0] + small, base_x[0] + over]
    beta = mpc._step(ep, observations(xs, 0, [0.0, 0.0, 1.05 * z_env, 0.0, 0.0, 0.0], obs_dim))
    assert [len(t) for t in ep.osqp_times] == [0, 1, 1, 1, 0, 1]
    assert [t[0][0] for t in ep.osqp_times[1:4] + ep.osqp_times[5:]] == [0, 0, 0, 0]  # the step number
    assert [w is None for w in ep.warm] == [True, False, False, False, True, False]
    np.testing.assert_allclose(beta[0], base_u[0], rtol=1e-9, atol=1e-12)
    # 5 cm off: the LQR loop's first move -K[0] dx (0.70 rad) and its later ones inside the limits: no QP; 10 cm: its
    # first move is 1.39 rad, past the limit, so OSQP runs though the envelope rows hold
    np.testing.assert_allclose(beta[4], base_u[0] - mpc.gains[0] @ small, rtol=1e-9, atol=1e-12)
    assert abs(mpc.gains[0] @ over) > mpc.max_bias_angle > abs(mpc.gains[0] @ small)
    # 2 m off the target either way: OSQP's moves (1.2238 and -1.2652 rad) clipped to the fin limit
    np.testing.assert_array_equal(beta[[1, 3]], [mpc.max_bias_angle, -mpc.max_bias_angle])
    assert np.all(np.isfinite(beta)) and np.all(np.abs(beta) <= mpc.max_bias_angle)
    assert ep.failures[1] == 0 and ep.failures[5] == 0  # the bounds-only QPs converge here
    assert np.all(ep.failures >= 0) and ep.failures.sum() <= 3
    ep.previous = None  # no observer update (episodes 1 and 2 jump back to the orbit): this step checks the warm starts
    beta = mpc._step(ep, observations([base_x[1]] * 6, 1, 0.0, obs_dim))
    np.testing.assert_allclose(beta, base_u[1], rtol=1e-9, atol=1e-12)
    assert [len(t) for t in ep.osqp_times] == [0, 1, 1, 1, 0, 1]
    assert ep.warm == [None] * 6
    # CPU times of a few ms (the bounds leave room for a loaded machine; the process has used > 1 s of CPU by now)
    assert all(0.0 <= wall < 10.0 and 0.0 <= cpu < 0.5 for wall, cpu in ep.shared_times)
    for i in range(6):
        stats = ep.solve_time_stats(i)
        assert stats["steps"] == 2 and stats["osqp_calls"] == (i not in (0, 4))
        assert 0.0 <= stats["median"] < 10.0 and 0.0 <= stats["cpu_median"] < 0.5
        assert all(0.0 <= wall < 10.0 and 0.0 <= cpu < 0.5 for _, wall, cpu in ep.osqp_times[i])


@pytest.mark.usefixtures("osqp")
def test_a_rate_limited_move_is_the_last_angle_plus_at_most_one_rate_step():
    """With a 2 rad/s rate limit the input is the change of angle (|dbeta| <= R T): on the orbit (its angle state as
    the last command) the move is the orbit's next angle, by the orbit's own dynamics; 2 m off the target either way
    OSQP's change (about 0.0163 rad) is clipped to exactly one rate step, R T = 2 / 128 rad, from the last angle."""
    mpc, obs_dim = controller(actuator_rate_limit=2.0)
    design = mpc.nominal_design
    assert mpc.rate_augmented and mpc.lag is None
    base_x, step = design.orbit.base_x, 2.0 * mpc.control_period
    ep = _Episodes([design] * 4, mpc.delay_steps)
    ep.commands[:, -1] = [base_x[0, -1], 0.0, 0.0, base_x[0, -1]]
    xs = [base_x[0, :4], base_x[0, :4] + [0.0, 0.0, 2.0, 0.0], base_x[0, :4] - [0.0, 0.0, 2.0, 0.0],
          base_x[0, :4] + [0.0, 0.0, 0.1, 0.0]]
    beta = mpc._step(ep, observations(xs, 0, 0.0, obs_dim))
    # 10 cm off (on the orbit's angle): the LQR loop's first change, 0.029 rad, is past one rate step, its angles
    # inside the limit: OSQP runs for the rate alone
    dx = np.array([0.0, 0.0, 0.1, 0.0, 0.0])
    assert abs(mpc.gains[0] @ dx) > step
    assert [len(t) for t in ep.osqp_times] == [0, 1, 1, 1]
    assert abs(beta[3] - base_x[0, -1]) <= step
    np.testing.assert_allclose(beta[0], base_x[1, -1], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(np.abs(beta[1:3]), [step, step])
    assert beta[1] == -beta[2]


@pytest.mark.parametrize("delay", [0, 2])
@pytest.mark.usefixtures("osqp")
def test_a_ramp_reference_is_a_constant_load_on_the_error(delay):
    """Relative to a reference moving at v (the output does not feed back: A C' = C'), e = x - r C' follows
    e' = A e + B beta + D - v T C': so the "ramp" MPC's move at (x, r), one step after the reference moved by v T, is the
    move of a "hold" MPC designed with the known load -v T C' at e and reference 0 (the same commands queued)."""
    v = 0.1
    ramp, obs_dim = controller(actuator_delay_steps=delay, design={"reference_model": "ramp"})
    hold, _ = controller(actuator_delay_steps=delay, design={"reference_model": "hold"})
    A, B, D, C, T = ramp.model.A, ramp.model.B, ramp.model.D, ramp.model.C, ramp.control_period
    assert np.array_equal(A[3] @ C, C)
    x0, r0, p = np.array([0.01, -0.02, 0.31, 0.01]), 0.3, 3
    ep = ramp._episodes
    beta0 = ramp._step(ep, observations(x0, p, r0, obs_dim))[0]
    applied = beta0 if delay == 0 else 0.0  # the command that left the delay line over the step
    x1, r1 = A[p] @ x0 + B[p] * applied + D[p], r0 + v * T
    queue = ep.commands.copy()
    beta_ramp = ramp._step(ep, observations(x1, p + 1, r1, obs_dim))
    assert np.abs(ep.d).max() < 1e-12  # the observer saw the model exactly
    design = hold._design_for(hold.nominal_plant, np.tile(-v * T * C, (16, 1)))
    reference = _Episodes([design], delay)
    reference.commands[:] = queue
    beta_hold = hold._step(reference, observations(x1 - r1 * C, p + 1, 0.0, obs_dim))
    assert abs(beta_hold[0]) > 1e-3 and [len(t) for t in ep.osqp_times + reference.osqp_times] == [0, 0]  # no QP
    np.testing.assert_allclose(beta_ramp, beta_hold, rtol=1e-8, atol=1e-11)


@pytest.mark.usefixtures("osqp")
def test_osqp_is_handed_the_warm_start_the_envelope_flag_and_its_failures_are_counted():
    """Two steps of two episodes that need OSQP each time (20 cm off the target: the fin limit alone; a reference past
    the soft envelope):
    what `_step` hands each episode's QP, recorded: the first solve starts from the LQR loop's moves
    (`free_warm_start` of -K-loop moves computed here from the design's free response), the second from the first's
    shifted solution; the set-up and the solve get the envelope flag of the episode (False, True); and the failure count
    is the number of solves that returned not ok."""
    mpc, obs_dim = controller()
    design = mpc.nominal_design
    A, B, D = mpc.model.A, mpc.model.B, mpc.model.D
    base_x, z_env, H = design.orbit.base_x, mpc.envelope[2], design.qp.horizon
    ep = _Episodes([design] * 2, mpc.delay_steps)
    records = [{"warm": [], "ok": [], "flags": [], "shifted": []} for _ in range(2)]
    for qp, rec in zip(ep.qps, records):
        solve, set_up, shifted = qp.solve, qp.set_up, qp.shifted_warm_start

        def spy_solve(p0, dx0, x_along, u_along, warm, envelope, solve=solve, rec=rec):
            rec["warm"].append(warm)
            rec["flags"].append(("solve", envelope))
            du, ok = solve(p0, dx0, x_along, u_along, warm, envelope)
            rec["ok"].append(ok)
            return du, ok

        def spy_set_up(p0, envelope, set_up=set_up, rec=rec):
            rec["flags"].append(("set_up", envelope))
            return set_up(p0, envelope)

        def spy_shifted(shifted=shifted, rec=rec):
            rec["shifted"].append(shifted())
            return rec["shifted"][-1]

        qp.solve, qp.set_up, qp.shifted_warm_start = spy_solve, spy_set_up, spy_shifted
    xs = np.array([base_x[0] + [0.0, 0.0, 0.2, 0.0], base_x[0] + [0.0, 0.0, 1.05 * z_env, 0.0]])
    references = np.array([0.0, 1.05 * z_env])
    dx0 = xs - references[:, None] * mpc.model.C - base_x[0]
    beta = mpc._step(ep, observations(xs, 0, references, obs_dim))
    xs = np.array([A[0] @ x + B[0] * b + D[0] for x, b in zip(xs, beta)])
    mpc._step(ep, observations(xs, 1, references, obs_dim))
    for i, rec in enumerate(records):
        assert len(rec["warm"]) == 2  # OSQP on both steps
        first = design.qp.spawn().free_warm_start((design.free[0] @ dx0[i])[:H])
        for got, want in zip(rec["warm"][0], first):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
        assert rec["warm"][1] is rec["shifted"][0]
        assert rec["flags"] == [("set_up", bool(i)), ("solve", bool(i))] * 2
        assert ep.failures[i] == sum(not ok for ok in rec["ok"])


@pytest.mark.usefixtures("osqp")
def test_at_the_margins_of_the_limits_the_checks_add_the_free_moves_to_the_orbit():
    """Two episodes whose LQR-loop moves keep every limit only because the checks add them to the orbit's values (a
    sign error would break one): above the target by 99.9 % of the largest offset whose moves u_k + f_k stay inside the
    fin limit (computed here from the design's free response; u_k - f_k would not); and 5 cm above (nearer the surface
    than) a reference 0.03 % inside the soft envelope, whose predicted return to the reference stays inside it (the orbit
    minus that return would leave it). Neither needs OSQP; the moves are the LQR loop's first ones."""
    mpc, obs_dim = controller()
    design = mpc.nominal_design
    H, M, z_env = design.qp.horizon, mpc.max_bias_angle, mpc.envelope[2]
    base_x, base_u = design.orbit.base_x, design.orbit.base_u
    e = np.array([0.0, 0.0, 1.0, 0.0])
    f = (design.free[0] @ e)[:H]  # the free moves per m of z offset
    u = base_u[np.arange(H) % 16]
    # the offsets dz < 0 with |u + f dz| <= M for every k
    largest = max((-M - u[k]) / f[k] if f[k] > 0 else (M - u[k]) / f[k] for k in range(H))
    dz = 0.999 * largest
    assert dz < 0 and np.all(np.abs(u + f * dz) <= M) and np.any(np.abs(u - f * dz) > M)
    reference = (1.0 - 3e-4) * z_env - base_x[0, 2]
    xs = [base_x[0] + dz * e, base_x[0] + (reference - 0.05) * e]
    ep = _Episodes([design] * 2, mpc.delay_steps)
    beta = mpc._step(ep, observations(xs, 0, [0.0, reference], obs_dim))
    assert [len(t) for t in ep.osqp_times] == [0, 0]
    np.testing.assert_allclose(beta, [u[0] + f[0] * dz, u[0] - 0.05 * f[0]], rtol=1e-9, atol=1e-12)


# ----- `_step` by hand, continued: the error's orbit on a ramp, the rate-limited check near the angle limit, the clip order -----
ROUNDING = 1e-11  # float64 rounding of the orbit (a KKT solve) and of moves from states up to 90 m, rad (1e-12 seen)


def record_solves(ep: _Episodes) -> list[list[bool]]:
    """Wrap each episode's real QP solve; per episode, the envelope flag of every solve `_step` asked for."""
    flags: list[list[bool]] = [[] for _ in ep.qps]
    for qp, seen in zip(ep.qps, flags):
        def spy(p0, dx0, x_along, u_along, warm, envelope=False, solve=qp.solve, seen=seen):
            seen.append(envelope)
            return solve(p0, dx0, x_along, u_along, warm, envelope)

        qp.solve = spy
    return flags


def arrived_from_rest(mpc, ep: _Episodes, xs, phases, references_before) -> None:
    """A previous step from which the model, with the angle 0 leaving the delay line, reaches xs exactly: the observer
    then sees no residual, and the reference's observed rate is (reference - references_before) / T."""
    A, D = mpc.model.A, mpc.model.D
    before = (np.asarray(phases) - 1) % 16
    x_before = np.array([np.linalg.solve(A[p], x - D[p]) for x, p in zip(xs, before)])
    ep.previous = (x_before, before, np.asarray(references_before, dtype=float))


def orbit_input(mpc, x_orbit, p, forcing):
    """The input u with x_orbit[p + 1] = A[p] x_orbit[p] + B[p] u + D[p] + forcing (least squares over the n rows; the
    orbit meets its dynamics to rounding, so the residual is ~1e-15)."""
    A, B, D = mpc.model.A, mpc.model.B, mpc.model.D
    rest = x_orbit[(p + 1) % 16] - A[p] @ x_orbit[p] - D[p] - forcing
    u = B[p] @ rest / (B[p] @ B[p])
    assert np.abs(rest - B[p] * u).max() < ROUNDING
    return u


def free_loop(design, p0: int, dx0: np.ndarray, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """The periodic LQR loop du_k = -K[p_k] dx_k, dx_{k+1} = A[p_k] dx_k + B[p_k] du_k on the design model, by hand:
    the moves du_0..du_{N-1} and the states dx_1..dx_N."""
    A, B, K = design.design_model.A, design.design_model.B, design.gains
    moves, states, dx = [], [], np.asarray(dx0, dtype=float)
    for k in range(horizon):
        p = (p0 + k) % len(K)
        moves.append(-K[p] @ dx)
        dx = A[p] @ dx + B[p] * moves[-1]
        states.append(dx)
    return np.array(moves), np.array(states)


@pytest.mark.usefixtures("osqp")
def test_on_a_ramp_reference_the_move_keeps_the_error_on_its_orbit_and_the_envelope_rows_follow_the_ramp():
    """Three episodes on their ramp orbits (e = x - r C' on the design's orbit for the load -ramp C' a step, so the LQR
    loop adds nothing), the reference having moved by +-5 mm a step (0.64 m/s) since the last step: at 10 m going down,
    no QP, and the move is the input that keeps e on the orbit, e' = A e + B beta + D - ramp C' (the ramp's part of it
    is 4.2e-9 rad here: its sign moves the move by 8.5e-9 rad, 850 x the rounding); 15 cm above the soft envelope's
    90 m going down (the orbit's path, simulated here with the model from x under the orbit's inputs, crosses 90 m at
    row 32: OSQP with the envelope rows, though the present depth is inside); at the same depth going up (the path
    stays inside: no QP, the move by the dynamics again)."""
    mpc, obs_dim = controller(design={"reference_model": "ramp"})
    design = mpc.nominal_design
    A, B, D, C = mpc.model.A, mpc.model.B, mpc.model.D, mpc.model.C
    orbit, H, rows = design.orbit, design.qp.horizon, design.qp.rows
    assert mpc.reference_model == "ramp" and not mpc.rate_augmented and mpc.delay_steps == 0
    z_env, ramp = mpc.envelope[2], 0.005
    ramps = np.array([ramp, ramp, -ramp])
    references = np.array([10.0, z_env - 0.15, z_env - 0.15])
    phases = np.array([2, 0, 10])
    x_orbits = [orbit.base_x + r * orbit.ramp_x for r in ramps]  # the error's orbit for forcing D - ramp C'
    xs = np.array([r * C + x[p] for r, x, p in zip(references, x_orbits, phases)])
    ep = _Episodes([design] * 3, mpc.delay_steps)
    arrived_from_rest(mpc, ep, xs, phases, references - ramps)
    flags = record_solves(ep)
    beta = mpc._step(ep, observations(xs, phases, references, obs_dim))
    assert np.abs(ep.d).max() < ROUNDING  # the observer saw the model exactly
    # the absolute path under the orbit's inputs (A C' = C': the reference's ramp is carried by the orbit's pitch)
    broken = []
    for x, x_orbit, p, r in zip(xs, x_orbits, phases, ramps):
        path = [x]
        for k in range(H):
            q = (p + k) % 16
            path.append(A[q] @ path[-1] + B[q] * orbit_input(mpc, x_orbit, q, -r * C) + D[q])
        broken.append(bool(np.any(np.abs(np.array(path)[rows] / mpc.envelope) > 1.0)))
        assert np.all(np.abs(path[0] / mpc.envelope) < 1.0)  # inside now
    assert broken == [False, True, False]
    assert flags == [[], [True], []]  # OSQP once, with the envelope rows, for the episode whose path leaves
    for i in (0, 2):
        expected = orbit_input(mpc, x_orbits[i], phases[i], -ramps[i] * C)
        assert abs(beta[i] - expected) < ROUNDING
        assert 2.0 * abs(ramps[i] * orbit.ramp_u[phases[i]]) > 500 * ROUNDING  # the ramp input's sign is seen
    assert abs(beta[1]) <= mpc.max_bias_angle


@pytest.mark.usefixtures("osqp")
def test_near_the_angle_limit_the_rate_limited_check_adds_the_loops_angles_to_the_orbits():
    """A 2 rad/s rate limit (input: the change of angle) and a constant load of -1.2 rad of fin force a step (-1.2 B[p],
    designed in as the oracle's known load): the orbit holds the angle at 1.2 rad, 0.022 rad inside beta_max. Three
    episodes at phase 0, their LQR-loop paths simulated here with the design's gains: on the orbit (no QP, the move is
    the orbit's next angle); heaving at w + 0.3 m/s, q - 0.25 rad/s (the loop's changes within the rate step, its angle
    offsets all >= 0, rising 0.024 rad past beta_max: OSQP for the angle bound alone; the orbit's angle minus them, or
    another state's orbit plus them, would stay inside); the last angle 0.04 rad below the orbit's (the loop brings it
    back with a 0.013 rad overshoot, inside: no QP, the move by hand; minus the offsets it would end 0.011 rad past)."""
    mpc, obs_dim = controller(actuator_rate_limit=2.0)
    L, step = mpc.max_bias_angle, 2.0 * mpc.control_period
    design = mpc._design_for(mpc.nominal_plant, -1.2 * mpc.model.B)
    assert design.rate_augmented and design.qp.angle_limit == L and design.qp.input_limit == step
    orbit, H = design.orbit, design.qp.horizon
    angle, u_orbit = orbit.base_x[:, -1], orbit.base_u
    assert np.all(np.abs(angle - 1.2) < 1e-3)  # the load's orbit, by its own KKT solve
    offsets = np.array([[0.0] * 5, [0.3, -0.25, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, -0.04]])
    ep = _Episodes([design] * 3, mpc.delay_steps)
    ep.commands[:, -1] = angle[0] + offsets[:, -1]  # the last angle, a state of the rate-augmented model
    flags = record_solves(ep)
    beta = mpc._step(ep, observations(orbit.base_x[0, :4] + offsets[:, :4], 0, 0.0, obs_dim))
    ahead = np.arange(1, H + 1) % 16
    needs_qp = []
    for dx0 in offsets:
        moves, states = free_loop(design, 0, dx0, H)
        angles = angle[ahead] + states[:, -1]
        envelope = (orbit.base_x[ahead, :4] + states[:, :4])[np.array(design.qp.rows) - 1] / mpc.envelope
        assert np.all(np.abs(u_orbit[np.arange(H) % 16] + moves) <= step) and np.all(np.abs(envelope) <= 1.0)
        needs_qp.append(bool(np.any(np.abs(angles) > L)))
        if dx0[0]:
            assert np.all(states[:, -1] >= 0.0) and angles.max() > L + 0.02  # the rise the check must see
        if dx0[-1]:
            assert angles.max() < L - 0.008 and -states[:, -1].min() > 0.03  # the overshoot inside
    assert needs_qp == [False, True, False]
    assert flags == [[], [False], []]
    assert [len(t) for t in ep.osqp_times] == [0, 1, 0] and [w is None for w in ep.warm] == [True, False, True]
    np.testing.assert_allclose(beta[0], angle[1], rtol=0.0, atol=ROUNDING)  # the orbit's next angle
    first_move = free_loop(design, 0, offsets[2], 1)[0][0]
    np.testing.assert_allclose(beta[2], angle[0] - 0.04 + u_orbit[0] + first_move, rtol=0.0, atol=ROUNDING)
    assert abs(beta[1] - angle[0]) <= step and abs(beta[1]) <= L


@pytest.mark.parametrize("actuator", [{"actuator_rate_limit": 2.0}, {"actuator_time_constant": 0.1}],
                         ids=["rate-limit", "lag"])
@pytest.mark.usefixtures("osqp")
def test_a_qp_answer_past_the_angle_limit_is_clipped_to_it_after_the_rate_clip(actuator):
    """A QP answer that, added to the last angle, leaves +-beta_max (OSQP's last iterate when the iteration budget cuts
    a solve short, or one off by its tolerance; here a stand-in for each episode's solve, returning the change wanted
    below, not ok): the command is the last angle plus the change clipped to one rate step R T (a lag without a rate
    limit: no step bound), then clipped to +-beta_max, both directions; a change inside both limits is applied as
    it is. Four episodes 2 m off the target (the LQR loop breaks a limit: every one goes to its QP)."""
    mpc, obs_dim = controller(**actuator)
    L, design = mpc.max_bias_angle, mpc.nominal_design
    assert mpc.rate_augmented
    step = 2.0 * mpc.control_period if "actuator_rate_limit" in actuator else 0.05  # the lag: a margin, no bound
    last = np.array([L - step / 2, -(L - step / 2), L - step / 2, 0.3])
    wanted = np.array([3 * step, -3 * step, -3 * step, step / 2])  # changes of angle
    expected = np.array([L, -L, L - step / 2 - (3 * step if "actuator_time_constant" in actuator else step),
                         0.3 + step / 2])
    ep = _Episodes([design] * 4, mpc.delay_steps)
    ep.commands[:, -1] = last
    calls = []
    for i, qp in enumerate(ep.qps):
        def stand_in(p0, dx0, x_along, u_along, warm, envelope=False, i=i):
            calls.append(i)
            du = np.zeros(len(u_along))
            du[0] = wanted[i] - u_along[0]  # deviation from the orbit's change
            return du, False

        qp.solve = stand_in
    xs = design.orbit.base_x[0, :4] + np.array([0.0, 0.0, 2.0, 0.0])
    beta = mpc._step(ep, observations([xs] * 4, 0, 0.0, obs_dim))
    assert calls == [0, 1, 2, 3]
    np.testing.assert_array_equal(beta[:2], [L, -L])
    np.testing.assert_allclose(beta[2:], expected[2:], rtol=0.0, atol=ROUNDING)
    assert np.all(np.abs(beta) <= L) and list(ep.failures) == [1, 1, 1, 1]
    np.testing.assert_array_equal(ep.commands[:, -1], beta)  # the clipped command is the next step's last angle


# ----- outside `_step` by hand: the design arguments' checks and messages, what the design hands its QP (the cost -----
# matrices, weights and limits written out here from the env's reward and actuator), the design cache, `actuator_limits` on
# stand-in env objects, the oracle's per-episode design and the per-episode copies. The expectations are computed here:
# q = 1 / e_s^2 and r = w_e / beta_max^2 from the env's reward, the rate weight w (dbeta / (R T))^2 of the docs, the lag's
# phi = exp(-T / tau), and the matrices padded by hand.
DIVE_OUTPUT = np.array([0.0, 0.0, 1.0, 0.0])  # dive state (w, q, z, theta): the output is z


def dive(**kwargs):
    return gym.make("BAUVDive-v0", observation="state", **kwargs)


def weights(env):
    """(q, r) of the env's stage cost q (y - r)^2 + r beta^2: (e / e_s)^2 and w_e (beta / beta_max)^2."""
    base = env.unwrapped
    return 1.0 / base.spec_plane.error_scale**2, EFFORT_WEIGHT / base.max_bias_angle**2


def refusal(env, **design):
    with pytest.raises(ValueError) as err:
        make_controller("mpc", env, **design)
    return str(err.value)


def riccati_residual(model, P, Q, r):
    """max |P[p] - (Q + A' P+ A - A' P+ b b' P+ A / (r + b' P+ b))|, P+ = P[p + 1 mod steps]."""
    worst = 0.0
    steps = model.B.shape[0]
    for p in range(steps):
        A, b, nxt = model.A[p], model.B[p], P[(p + 1) % steps]
        g = A.T @ nxt @ b
        worst = max(worst, np.abs(P[p] - (Q + A.T @ nxt @ A - np.outer(g, g) / (r + b @ nxt @ b))).max())
    return worst


@pytest.mark.usefixtures("osqp")
def test_each_design_argument_is_refused_with_its_name_and_range():
    env = dive()
    message = refusal(env, horizon=3)
    assert message.startswith("unknown design argument(s) ['horizon'] for controller 'mpc'; valid: horizon_periods (")
    assert "state_weight (" in message
    expected = {
        ("horizon_periods", 0): "horizon_periods=0 is not valid; it must be an integer in [1, 64]",
        ("horizon_periods", 65): "horizon_periods=65 is not valid; it must be an integer in [0, 64]",
        ("effort_scale", 0): "effort_scale=0 is not valid; it must be a finite number in (0, inf)",
        ("disturbance", "random"): "disturbance='random' is not valid; choose 'periodic' or 'constant'",
        ("observer_gain", 1.5): "observer_gain=1.5 is not valid; it must be a finite number in (0, 1.000000000001)",
        ("envelope_fraction", 1.5): "envelope_fraction=1.5 is not valid; it must be a finite number in (0, 1.000000000001)",
        ("envelope_every", 10**6 + 1): "envelope_every=1000001 is not valid; it must be an integer in [0, 1000000]",
        ("eps", 0): "eps=0 is not valid; it must be a finite number in (0, inf)",
        ("reference_model", "step"): "reference_model='step' is not valid; choose 'ramp' or 'hold'",
        ("moves", "fast"): "moves='fast' is not valid; choose 'prestabilised', 'plain' or 'auto'",
        ("rate_weight", "high"): "rate_weight='high' is not valid; give 'auto' or a finite number > 0",
        ("rate_weight", 0): "rate_weight=0 is not valid; it must be a finite number in (0, inf)",
        ("state_weight", -1): "state_weight=-1 is not valid; it must be a finite number >= 0",
        ("state_weight", math.inf): "state_weight=inf is not valid; it must be a finite number >= 0",
    }
    for (name, value), text in expected.items():
        assert refusal(env, **{name: value}) == text, (name, value)


@pytest.mark.usefixtures("osqp")
def test_the_design_takes_each_argument_at_its_bounds_and_hands_the_qp_the_env_cost():
    """One period, gain and fraction 1, rows every step (envelope_every=0 -> 1), a doubled effort term, a state weight:
    Q = q C C' + diag(w / envelope_i^2) on the states other than the output, r = 2 w_e / beta_max^2."""
    env = dive()
    base = env.unwrapped
    mpc = make_controller("mpc", env, horizon_periods=1, effort_scale=2.0, disturbance="constant", observer_gain=1.0,
                          envelope_fraction=1.0, envelope_every=0, eps=1e-4, reference_model="hold", state_weight=0.5)
    q, r = weights(env)
    assert (mpc.horizon_periods, mpc.horizon, mpc.steps, mpc.n) == (1, 16, 16, 4) and isinstance(mpc.horizon, int)
    assert (mpc.disturbance, mpc.reference_model, mpc.observer_gain, mpc.eps) == ("constant", "hold", 1.0, 1e-4)
    assert mpc.q == pytest.approx(q, rel=1e-12) and mpc.r == pytest.approx(2.0 * r, rel=1e-12)
    envelope = np.asarray(base.spec_plane.envelope[:4], dtype=float)
    np.testing.assert_array_equal(mpc.envelope, envelope)
    qp = mpc.qp
    assert (qp.horizon, qp.rows, qp.eps, qp.r) == (16, list(range(1, 17)), 1e-4, mpc.r)
    assert qp.input_limit == base.max_bias_angle and qp.angle_limit is None and qp.prestabilised
    Q = q * np.outer(DIVE_OUTPUT, DIVE_OUTPUT) + np.diag(0.5 * (1.0 - DIVE_OUTPUT) / envelope**2)
    np.testing.assert_allclose(qp.Q, Q, rtol=1e-12, atol=0.0)
    # the same plant, a 0.5 envelope: the state weight's scale follows it
    half = make_controller("mpc", env, horizon_periods=1, envelope_fraction=0.5, state_weight=0.5, moves="plain")
    np.testing.assert_array_equal(half.envelope, 0.5 * envelope)
    np.testing.assert_allclose(half.qp.Q, q * np.outer(DIVE_OUTPUT, DIVE_OUTPUT) + np.diag(2.0 * (1.0 - DIVE_OUTPUT) / envelope**2),
                               rtol=1e-12)
    assert half.moves == "plain" and not half.qp.prestabilised and (half.observer_gain, half.disturbance) == (0.3, "periodic")
    assert half.horizon_periods == 1 and half.qp.rows == [4, 8, 12, 16]


@pytest.mark.parametrize("moves", ["auto", "prestabilised"])
@pytest.mark.usefixtures("osqp")
def test_a_rate_limit_makes_the_angle_a_state_with_the_effort_on_it_and_the_rate_weight_on_the_input(moves):
    """Rate limit R: the design model (x, beta) with input dbeta; Q padded with r on the angle; the input weight
    w w_e / (R T)^2 (w = 3 given); bounds |dbeta| <= R T and |beta| <= beta_max; moves 'auto' -> plain."""
    rate = 2.0
    env = dive(actuator_rate_limit=rate)
    mpc = make_controller("mpc", env, horizon_periods=1, rate_weight=3.0, moves=moves)
    q, r = weights(env)
    T = env.unwrapped.control_period
    assert mpc.rate_limit == rate and mpc.rate_augmented and mpc.lag is None
    assert mpc.moves == ("plain" if moves == "auto" else "prestabilised") and mpc.qp.prestabilised == (moves != "auto")
    model, design, qp = mpc.model, mpc.design_model, mpc.qp
    assert design.A.shape == (16, 5, 5) and design.B.shape == (16, 5)
    Q = np.zeros((5, 5))
    Q[:4, :4] = q * np.outer(DIVE_OUTPUT, DIVE_OUTPUT)
    Q[4, 4] = r
    r_input = 3.0 * EFFORT_WEIGHT / (rate * T) ** 2
    np.testing.assert_allclose(qp.Q, Q, rtol=1e-12, atol=0.0)
    assert qp.r == pytest.approx(r_input, rel=1e-12)
    assert qp.input_limit == pytest.approx(rate * T, rel=1e-12) and qp.angle_limit == env.unwrapped.max_bias_angle
    np.testing.assert_array_equal(design.A[:, :4, 4], model.B)  # the angle held over the step drives the plant
    assert riccati_residual(design, mpc.riccati, Q, r_input) < 1e-8 * np.abs(mpc.riccati).max()


@pytest.mark.usefixtures("osqp")
def test_a_lag_is_a_state_with_the_effort_on_it_and_the_rate_weight_at_the_rate_it_can_follow():
    """Lag tau, no rate limit: states (x, lag output a, last command); Q has r on a and nothing on the command; the
    input (the command's change) weighs w w_e / (beta_max / tau T)^2 with w = 2 (no sensor noise), and is unbounded;
    moves 'auto' -> prestabilised (no rate limit)."""
    tau = 0.1
    env = dive(actuator_time_constant=tau)
    mpc = make_controller("mpc", env, horizon_periods=1)
    q, r = weights(env)
    T, beta_max = env.unwrapped.control_period, env.unwrapped.max_bias_angle
    phi = math.exp(-T / tau)
    assert mpc.lag == pytest.approx((phi, tau / T * (1.0 - phi)), rel=1e-12) and mpc.rate_augmented
    Q = np.zeros((6, 6))
    Q[:4, :4] = q * np.outer(DIVE_OUTPUT, DIVE_OUTPUT)
    Q[4, 4] = r
    r_input = 2.0 * EFFORT_WEIGHT / (beta_max / tau * T) ** 2
    qp = mpc.qp
    np.testing.assert_allclose(qp.Q, Q, rtol=1e-12, atol=0.0)
    assert qp.r == pytest.approx(r_input, rel=1e-12)
    assert qp.input_limit == math.inf and qp.angle_limit == beta_max
    assert mpc.moves == "prestabilised" and qp.prestabilised  # 'auto' is plain only with a rate limit
    assert riccati_residual(mpc.design_model, mpc.riccati, Q, r_input) < 1e-8 * np.abs(mpc.riccati).max()


@pytest.mark.usefixtures("osqp")
def test_designs_are_cached_per_plant_and_load_oldest_out(monkeypatch):
    import baselines.mpc as mpc_module

    env = dive()
    mpc = make_controller("mpc", env, horizon_periods=1)
    monkeypatch.setattr(mpc_module, "DESIGN_CACHE", 2)
    plant, nominal = mpc.nominal_plant, mpc.nominal_design
    load_a, load_b = np.full((16, 4), 1e-5), np.full((16, 4), -2e-5)
    a = mpc._design_for(plant, load_a)
    np.testing.assert_allclose(a.model.D, nominal.model.D + load_a, rtol=1e-12, atol=1e-18)
    assert mpc._design_for(plant, load_a.copy()) is a  # the same bytes: the cached design
    assert mpc._design_for(plant) is nominal  # ... and the nominal one becomes the newest
    b = mpc._design_for(plant, load_b)
    np.testing.assert_allclose(b.model.D, nominal.model.D + load_b, rtol=1e-12, atol=1e-18)
    assert list(mpc._designs.values()) == [nominal, b]  # a, the oldest used, left
    assert mpc._design_for(plant) is nominal and mpc._design_for(plant, load_a) is not a


@pytest.mark.usefixtures("osqp")
def test_actuator_limits_reads_the_env_then_its_realism_settings():
    settings = SimpleNamespace(rate_limit=3, delay_steps=2.0, time_constant=0.05)
    read = actuator_limits(SimpleNamespace(realism=SimpleNamespace(actuator=settings)))
    assert read == (3.0, 2, 0.05) and [type(v) for v in read] == [float, int, float]
    public = SimpleNamespace(actuator_rate_limit=5.0, actuator_delay_steps=1, actuator_time_constant=0.02,
                             realism=SimpleNamespace(actuator=settings))
    assert actuator_limits(public) == (5.0, 1, 0.02)
    unset = SimpleNamespace(actuator_rate_limit=None, actuator_delay_steps=None, actuator_time_constant=None)
    for base in (SimpleNamespace(), SimpleNamespace(realism=None), SimpleNamespace(realism=SimpleNamespace()),
                 SimpleNamespace(realism=SimpleNamespace(actuator=SimpleNamespace())), unset):
        read = actuator_limits(base)
        assert read == (math.inf, 0, 0.0) and [type(v) for v in read] == [float, int, float], base


@pytest.mark.usefixtures("osqp")
def test_seen_is_the_held_command_or_the_lags_mean_and_end():
    seen = make_controller("mpc", dive(), horizon_periods=1)._seen
    assert seen(None, 0.3, 0.1) == (0.1, 0.1)
    mean, end = seen((0.25, 0.6), 0.3, 0.1)  # (phi, gamma): mean gamma a + (1 - gamma) c, end phi a + (1 - phi) c
    assert mean == pytest.approx(0.6 * 0.3 + 0.4 * 0.1, rel=1e-15) and end == pytest.approx(0.25 * 0.3 + 0.75 * 0.1, rel=1e-15)


@pytest.mark.usefixtures("osqp")
def test_the_oracle_designs_its_episode_on_the_true_plant_and_load_and_copies_start_fresh():
    from baselines._periodic_lq import known_load_forcing, periodic_model

    env = dive(realism="realistic", episode_duration=1.0)
    oracle = make_controller("mpc-oracle", env, horizon_periods=1)
    mpc = make_controller("mpc", env, horizon_periods=1)
    assert oracle.horizon_periods == 1  # the oracle passes its design arguments on
    obs, _ = env.reset(seed=7)
    oracle.reset()
    mpc.reset()
    base, T = env.unwrapped, oracle.control_period
    truth = periodic_model(base.true_plant, T)
    load = known_load_forcing(base.true_plant, T, base.true_disturbance)
    assert np.abs(load).max() > 1e-5 and np.abs(truth.B - mpc.model.B).max() > 1e-3 * np.abs(mpc.model.B).max()
    np.testing.assert_allclose(oracle.model.B, truth.B, rtol=1e-12)
    np.testing.assert_allclose(oracle.model.D, truth.D + load, rtol=1e-12, atol=1e-18)
    design = oracle._episodes.designs[0]
    assert oracle.qp is design.qp and oracle.model is design.model and oracle.design_model is design.design_model
    assert (oracle.steps, oracle.n, oracle.horizon) == (16, 4, 16)
    delay = base.actuator_delay_steps
    assert delay > 0 and oracle.delay_steps == delay and oracle._episodes.commands.shape == (1, delay + 1)
    assert mpc._episodes.designs == [mpc.nominal_design]  # the baseline keeps its nominal design
    oracle.act(obs)
    twin = copy.copy(oracle)
    assert type(twin) is type(oracle) and twin._episodes is not oracle._episodes and twin.horizon_periods == 1
    assert twin._episodes.designs == [design] and twin._episodes.previous is None
    assert twin._episodes.commands.shape == (1, delay + 1) and not twin._episodes.commands.any()
    oracle.act(obs)
    assert oracle.solve_time_stats()["steps"] == 2


@pytest.mark.usefixtures("osqp")
def test_the_generic_batch_resets_each_oracle_copy_on_its_vehicles_true_plant_and_load():
    """`_reset_member` (reached through baselines.base.BatchPolicy, not MPCBatch): copy i of the oracle is designed on
    vehicle i's true plant with its drawn load, and its episode state has the env's delay line."""
    from baselines._periodic_lq import known_load_forcing, periodic_model
    from baselines.base import BatchPolicy

    kwargs = dict(observation="state", episode_duration=1.0, realism="realistic")
    oracle = make_controller("mpc-oracle", gym.make("BAUVDive-v0", **kwargs), horizon_periods=1)
    vector_env = gym.make_vec("BAUVDive-v0", num_envs=2, **kwargs)
    vector_env.reset(seed=[21, 22])
    batch = BatchPolicy(oracle, 2)
    batch.reset(vector_env)
    base, T = vector_env.unwrapped, oracle.control_period
    for i, member in enumerate(batch._members):
        plant = base.true_plants[i]
        truth, load = periodic_model(plant, T), known_load_forcing(plant, T, base.true_disturbances[i])
        assert np.abs(load).max() > 1e-5
        np.testing.assert_allclose(member.model.B, truth.B, rtol=1e-12)
        np.testing.assert_allclose(member.model.D, truth.D + load, rtol=1e-12, atol=1e-18)
        assert member._episodes.designs[0].model is member.model and member.qp is member._episodes.designs[0].qp
        assert member._episodes.commands.shape == (1, oracle.delay_steps + 1) and oracle.delay_steps > 0
    assert batch._members[0].model.B.tobytes() != batch._members[1].model.B.tobytes()


@pytest.mark.usefixtures("osqp")
def test_an_oracle_with_no_drawn_disturbance_at_the_nominal_fins_reuses_the_nominal_design():
    """No disturbance drawn (thesis env) and fin scale 1: the episode's design is the nominal one from the cache, not a
    second design with a zero load."""
    env = dive(episode_duration=1.0)
    oracle = make_controller("mpc-oracle", env, horizon_periods=1)
    env.reset(seed=0, options={"fin_scale": 1.0})
    assert env.unwrapped.true_disturbance is None
    oracle.reset()
    assert oracle._episodes.designs[0] is oracle.nominal_design and len(oracle._designs) == 1
