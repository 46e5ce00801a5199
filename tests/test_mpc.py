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
