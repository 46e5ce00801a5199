"""model="linear": the exact hold step equals RK4 on the linearised equations at a tiny step."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401  (registration)
from bauv_gym.envs import BAUVDiveEnv, BAUVYawEnv, linear_state_model
from bauv_gym.fins import fin_load_table
from bauv_gym.integrate import held_inputs, rk4_control_step
from bauv_gym.linearize import sampled_model


def _linear_derivatives(x, fin_force, fin_moment, model, disturbance_force=0.0, disturbance_moment=0.0, current=0.0):
    """x_dot = A x + B_v (f, m) + e: the linearised plant of the env's state."""
    A, B_v, affine = model
    return A @ x + B_v @ np.array([fin_force, fin_moment]) + affine


def _rk4_reference(env, x0, bias_angle, step_index, substeps=400):
    """RK4 on the linear model over one control step with `substeps` sub-steps, fins from their Fourier series."""
    h = env.control_period / substeps
    times = step_index * env.control_period + np.arange(2 * substeps + 1) * (h / 2.0)
    loads = fin_load_table(env.true_plant.fins, env.nominal_plant.fin_omega, times)
    inputs = held_inputs(bias_angle, loads.shape[0])
    return rk4_control_step(_linear_derivatives, x0, inputs, loads, h, linear_state_model(env.nominal_plant))


@pytest.mark.parametrize("env_cls", [BAUVDiveEnv, BAUVYawEnv])
@pytest.mark.parametrize("control_period", [None, 0.011])
def test_exact_step_matches_fine_rk4(env_cls, control_period):
    env = env_cls(model="linear", control_period=control_period, randomization="per-coefficient")
    x0 = np.array([0.05, -0.1, 0.4, 0.2, 0.0][: len(env.spec_plane.state_names)])
    env.reset(seed=4, options={"initial_state": x0})
    rng = np.random.default_rng(0)
    x = x0.copy()
    for k in range(6):  # several steps, so several fin phases
        beta = float(rng.uniform(-0.8, 0.8))
        env.step(np.array([beta], dtype=np.float32))
        x = _rk4_reference(env, x, float(np.float32(beta)), k)
        np.testing.assert_allclose(env.state, x, rtol=1e-10, atol=1e-12)


def test_dive_step_equals_sampled_model():
    """The env's tables and linearize.sampled_model are one Van Loan computation."""
    env = BAUVDiveEnv(model="linear")
    x0 = np.array([0.01, 0.02, -0.3, 0.05])
    env.reset(seed=9, options={"initial_state": x0})
    beta = 0.25
    x = x0
    for k in range(20):
        model = sampled_model(env.true_plant, period=env.control_period, start_time=k * env.control_period)
        x = model.A_d @ x + model.B_d * beta + model.D_d
        env.step(np.array([beta], dtype=np.float32))
    np.testing.assert_allclose(env.state, x, rtol=0, atol=1e-12)


def test_linear_close_to_nonlinear_near_the_origin():
    """Sanity: for a small set point the linearisation and eq. 2.3 stay close over 2 s."""
    kwargs = dict(fin_uncertainty=0.0, episode_duration=2.0)
    lin, nonlin = gym.make("BAUVDive-v0", model="linear", **kwargs), gym.make("BAUVDive-v0", **kwargs)
    lin.reset(seed=0, options={"target": 0.1})
    nonlin.reset(seed=0, options={"target": 0.1})
    action = np.array([0.02], dtype=np.float32)
    for _ in range(256):
        lin.step(action)
        nonlin.step(action)
    z_lin, z_non = lin.unwrapped.state[2], nonlin.unwrapped.state[2]
    assert abs(z_lin - z_non) < 0.05 * max(abs(z_non), 1e-3)


def test_yaw_position_follows_linearised_kinematics():
    env = BAUVYawEnv(model="linear", fin_uncertainty=0.0)
    env.reset(seed=0, options={"target": 0.0})
    for _ in range(128):
        env.step(np.array([0.0], dtype=np.float32))
    assert env.state[3] == pytest.approx(0.8 * 1.0, rel=1e-12)  # X_dot = U exactly in the linear model


def test_invalid_model_raises():
    with pytest.raises(ValueError, match="model"):
        BAUVDiveEnv(model="quadratic")


def test_the_hold_exponential_is_cached_by_its_exact_inputs(monkeypatch):
    """linearize.exosystem_hold computes each block exponential once (the same plant, fins and period again: a look-up),
    hands out copies (writing into one does not change the next), tells different periods apart and keeps at most
    HOLD_CACHE_SIZE."""
    import scipy.linalg

    from bauv_gym import linearize
    from bauv_gym.params import DivePlant

    calls = []
    expm = scipy.linalg.expm
    monkeypatch.setattr(scipy.linalg, "expm", lambda m: calls.append(m.shape) or expm(m))
    monkeypatch.setattr(linearize, "_HOLD_CACHE", type(linearize._HOLD_CACHE)())
    plant = DivePlant()
    first = linearize.sampled_model(plant, 0.01)
    first.A_d[0, 0] = 123.0  # the caller's copy
    again = linearize.sampled_model(plant, 0.01)
    assert len(calls) == 1 and again.A_d[0, 0] != 123.0
    fresh = linearize.sampled_model(plant.with_fins(plant.fins.scaled(0.9)), 0.01)
    other = linearize.sampled_model(plant, 0.02)
    assert len(calls) == 3
    np.testing.assert_array_equal(again.B_d, linearize.sampled_model(plant, 0.01).B_d)
    assert not np.allclose(fresh.B_d, again.B_d) and not np.allclose(other.A_d, again.A_d)
    for k in range(linearize.HOLD_CACHE_SIZE + 3):
        linearize.sampled_model(plant, 0.001 * (k + 1))
    assert len(linearize._HOLD_CACHE) == linearize.HOLD_CACHE_SIZE
