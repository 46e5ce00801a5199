"""MPC baseline and its oracle (baselines/mpc.py): oracle vs dlqr, tracking, constraints, offset-free."""

from __future__ import annotations

import math
import sys

import control
import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401  (registers the envs)
from baselines import controller_class, make_controller
from baselines._periodic_lq import PeriodicModel, periodic_gains, periodic_riccati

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
    """benchmarks.mpc_check's batch runner on two 1 s episodes: metrics, QP statistics and CPU per episode."""
    from benchmarks import mpc_check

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
