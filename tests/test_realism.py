"""The realism layer: actuator, sensors, disturbances, start states, presets (issue 8).

Closed forms are written out here independently of bauv_gym/actuator.py and dynamics.py.
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg

import bauv_gym  # noqa: F401  (registration)
from bauv_gym import accel, actuator
from bauv_gym.dynamics import dive_derivatives, yaw_derivatives
from bauv_gym.envs import BAUVDiveEnv, BAUVYawEnv
from bauv_gym.linearize import _fin_input_map, linear_model
from bauv_gym.params import dive_coefficients, yaw_coefficients
from bauv_gym.actuator import ActuatorParams
from bauv_gym.disturbances import DisturbanceSpec, disturbance_spec
from bauv_gym.realism import REALISTIC, realism_config

ENV_IDS = ("BAUVDive-v0", "BAUVYaw-v0")
NEW_INFO_KEYS = ("bias_angle", "applied_bias_angle", "true_output", "disturbance_force", "disturbance_moment", "current")


# ----- actuator -------------------------------------------------------------------------------
def _step_response(t, t_delay, u, rate, tau):
    """Closed form: a step to u at t = 0, delayed by t_delay, rate limited at `rate`, then a first-order lag tau."""
    s = t - t_delay
    if s <= 0.0:
        return 0.0
    s_ramp = u / rate  # the rate limiter reaches u at s_ramp
    if s < s_ramp:  # lag of a ramp R s from rest: R (s - tau + tau e^{-s/tau})
        return rate * (s - tau + tau * math.exp(-s / tau))
    a_ramp_end = rate * (s_ramp - tau + tau * math.exp(-s_ramp / tau))
    return u + (a_ramp_end - u) * math.exp(-(s - s_ramp) / tau)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_step_command_gives_delayed_rate_limited_lag(env_id):
    delay, rate, tau, u = 3, 0.5, 0.05, 0.125  # u exact in float32
    env = gym.make(env_id, actuator_delay_steps=delay, actuator_rate_limit=rate, actuator_time_constant=tau)
    env.reset(seed=0)
    period = env.unwrapped.control_period
    worst = 0.0
    for k in range(1, 80):
        _, _, terminated, _, info = env.step(np.array([u], dtype=np.float32))
        assert not terminated
        expected = _step_response(k * period, delay * period, u, rate, tau)
        worst = max(worst, abs(info["applied_bias_angle"] - expected))
        assert info["bias_angle"] == pytest.approx(u, abs=1e-7)  # the command, as given (float32)
    assert worst < 1e-9
    assert info["applied_bias_angle"] > 0.12  # it got there


def _fill(kernel, state, command, step, offsets, rate, tau, delay_line=None):
    """One call of realism.fill_stage_inputs for len(command) vehicles with the actuator only; the stage angles."""
    n = len(command)
    out = np.zeros((len(offsets), 4, n))
    decay = np.exp(-offsets / tau) if tau > 0 else np.ones_like(offsets)
    kernel(out, np.asarray(command, dtype=float), np.full(n, step, dtype=np.int64), *state, offsets, decay, offsets[-1], rate, tau,
           math.radians(70), np.zeros((6, n)), np.zeros(n), False, False)
    return out[:, 0]


@pytest.mark.parametrize("jit", [True, False])
def test_stage_angles_match_the_closed_form_inside_a_step(jit):
    """At every RK4 stage time, not just at step ends; the compiled and the numpy kernel alike."""
    kernel = accel.stage_inputs_kernel(jit=jit)
    params = actuator.ActuatorParams(0, 2.0, 0.05, math.radians(70))
    state = actuator.rest_state(params, 1)
    offsets = np.linspace(0.0, 0.0078125, 9)
    angles = _fill(kernel, state, [0.5], 0, offsets, 2.0, 0.05)[:, 0]
    np.testing.assert_allclose(angles, [_step_response(s, 0.0, 0.5, 2.0, 0.05) for s in offsets], rtol=0, atol=1e-12)
    angles2 = _fill(kernel, state, [0.5], 1, offsets, 2.0, 0.05)[:, 0]  # continues from the end state
    expected2 = [_step_response(0.0078125 + s, 0.0, 0.5, 2.0, 0.05) for s in offsets]
    np.testing.assert_allclose(angles2, expected2, rtol=0, atol=1e-12)


@pytest.mark.parametrize("tau", [0.0, 0.02, 0.3])
def test_rate_limit_is_never_exceeded(tau):
    rate = 3.0
    kernel = accel.stage_inputs_kernel()
    params = actuator.ActuatorParams(2, rate, tau, math.radians(70))
    rng = np.random.default_rng(5)
    state = actuator.rest_state(params, 6)
    offsets = np.linspace(0.0, 0.01, 41)
    previous = np.zeros(6)
    for step in range(300):
        command = rng.uniform(-1.2, 1.2, size=6) * (rng.random(6) < 0.3)
        angles = _fill(kernel, state, command, step, offsets, rate, tau)
        path = np.vstack([previous[None], angles])
        gaps = np.diff(np.concatenate([[0.0], offsets]))[:, None]
        assert np.all(np.abs(np.diff(path, axis=0)) <= rate * gaps + 1e-12)
        previous = angles[-1]


def test_delay_alone_shifts_the_command():
    env = gym.make("BAUVDive-v0", actuator_delay_steps=4, model="linear")
    env.reset(seed=0)
    commands = np.linspace(0.1, 0.5, 12)
    applied = [env.step(np.array([c], dtype=np.float32))[4]["applied_bias_angle"] for c in commands]
    np.testing.assert_allclose(applied[:4], 0.0)
    np.testing.assert_allclose(applied[4:], commands[:-4].astype(np.float32), rtol=0, atol=0)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_state_observation_reports_the_applied_angle(env_id):
    env = gym.make(env_id, observation="state", actuator_time_constant=0.1)
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape == (5 + len(env.unwrapped.spec_plane.state_names) + 1,)
    for _ in range(10):
        obs, _, _, _, info = env.step(np.array([0.6], dtype=np.float32))
    assert obs[-1] == pytest.approx(info["applied_bias_angle"], rel=1e-6)
    assert 0.0 < info["applied_bias_angle"] < 0.6
    assert gym.make(env_id, observation="state").observation_space.shape == (5 + len(env.unwrapped.spec_plane.state_names),)


# ----- sensors --------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("env_id,std", [("BAUVDive-v0", 0.01), ("BAUVYaw-v0", math.radians(0.5))])
def test_noise_sample_std_within_two_percent(env_id, std):
    n, steps = 100, 1000
    env = gym.make_vec(env_id, num_envs=n, model="linear", sensor_noise_std=std, episode_duration=20.0)
    obs, info = env.reset(seed=3)
    errors = [obs[:, 0] - info["true_output"]]
    for _ in range(steps - 1):  # (a vehicle that leaves the envelope autoresets; its reset obs is measured too)
        obs, _, terminated, truncated, info = env.step(np.zeros((n, 1)))
        errors.append(obs[:, 0] - info["true_output"])
    errors = np.array(errors)
    assert errors.size == 10**5
    assert abs(errors.std() / std - 1.0) < 0.02
    assert abs(errors.mean()) < 5 * std / math.sqrt(errors.size) + 1e-6  # float32 rounding of obs
    lag_one = np.corrcoef(errors[1:].ravel(), errors[:-1].ravel())[0, 1]
    assert abs(lag_one) < 0.02  # white
    # the observed error is the measured output minus the reference; the reward uses the true one
    np.testing.assert_allclose(obs[:, 2], obs[:, 0] - obs[:, 1], atol=1e-6)


def test_sensor_bias_is_constant_within_an_episode_and_drawn_per_episode():
    std = 0.02
    env = gym.make("BAUVDive-v0", sensor_bias_std=std, model="linear")
    offsets = []
    for episode in range(400):
        obs, info = env.reset(seed=episode)
        first = obs[0] - info["true_output"]
        for _ in range(3):
            obs, _, _, _, info = env.step(np.array([0.0], dtype=np.float32))
            assert obs[0] - info["true_output"] == pytest.approx(first, abs=1e-6)
        offsets.append(first)
    assert 0.85 * std < np.std(offsets) < 1.15 * std  # 400 draws: the sample std is within ~3.5 % (1 sigma)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_noise_leaves_the_plant_alone(env_id):
    actions = np.linspace(-0.2, 0.2, 300).astype(np.float32)[:, None]

    def run(**kwargs):
        env = gym.make(env_id, observation="state", **kwargs)
        env.reset(seed=9)
        rewards, states = [], []
        for a in actions:
            _, r, _, _, info = env.step(a)
            rewards.append(r)
            states.append(env.unwrapped.state)
        return np.array(rewards), np.array(states)

    clean = run()
    noisy = run(sensor_noise_std={"z" if "Dive" in env_id else "psi": 0.05, "r" if "Yaw" in env_id else "q": 0.1}, sensor_bias_std=0.01)
    np.testing.assert_array_equal(clean[1], noisy[1])
    np.testing.assert_array_equal(clean[0], noisy[0])  # the reward uses the true error


@pytest.mark.parametrize("env_id", ("BAUVDiveRealistic-v0", "BAUVYawRealistic-v0"))
def test_seed_reproduces_a_realistic_episode_bit_for_bit(env_id):
    def run():
        env = gym.make(env_id, observation="state")
        obs, _ = env.reset(seed=42)
        out = [obs]
        for k in range(600):  # past a noise block (256 steps)
            obs, r, terminated, truncated, info = env.step(np.array([0.1 * math.sin(0.1 * k)], dtype=np.float32))
            out.append(np.concatenate([obs, [r, info["current"], info["disturbance_force"]]]))
        return np.concatenate(out)

    np.testing.assert_array_equal(run(), run())


# ----- disturbances -----------------------------------------------------------------------------
def _linear_response(env, load: np.ndarray, duration: float) -> np.ndarray:
    """x(duration) of the linear model x_dot = A x + load from rest: integral of e^{A s} ds load (Van Loan)."""
    lin = linear_model(env.nominal_plant)
    n = lin.A.shape[0]
    block = np.zeros((n + 1, n + 1))
    block[:n, :n], block[:n, n] = lin.A, load
    return scipy.linalg.expm(block * duration)[:n, n]


def _net_load_rows(env, force: float, moment: float) -> np.ndarray:
    """d x_dot of a net load (F, M) on heave/sway and pitch/yaw, through the linear model's own fin channel."""
    lin = linear_model(env.nominal_plant)
    per_fin = np.linalg.solve(_fin_input_map(env.d_cg), [force, moment])  # the (f, m) whose net load is (F, M)
    return lin.B_v @ per_fin


def _run_without_fins(env, seconds: float) -> np.ndarray:
    env.reset(seed=0, options={"fin_scale": 1e-12})  # fins negligible: the disturbance alone
    for _ in range(round(seconds / env.control_period)):
        _, _, terminated, _, _ = env.step(np.array([0.0], dtype=np.float32))
        assert not terminated
    return env.state


# The open-loop plants have no useful steady state (dive pitch is all but neutral, eigenvalue -4e-7;
# yaw has an unstable mode, +0.76), so the drift is checked as the response from rest over 3 s, small
# enough to stay linear, against the linear model's prediction (within 1 % of the largest change).
@pytest.mark.parametrize("force,moment", [(0.2, 0.0), (0.0, 0.01), (-0.3, 0.02)])
@pytest.mark.parametrize("cls", [BAUVDiveEnv, BAUVYawEnv])
def test_constant_disturbance_drift_matches_linear_model(cls, force, moment):
    env = cls(fin_uncertainty=0.0, disturbance={"force": force, "moment": moment})
    x = _run_without_fins(env, 3.0)
    predicted = _linear_response(env, _net_load_rows(env, force, moment), 3.0)
    rows = [0, 1, 2, 3] if cls is BAUVDiveEnv else [0, 1, 2]  # yaw: X, Y are not in the linear (v, r, psi) model
    scale = np.abs(predicted[rows]).max()
    assert scale > 1e-3  # the disturbance did something
    np.testing.assert_allclose(x[rows], predicted[rows], rtol=0, atol=0.01 * scale)


@pytest.mark.parametrize("cls", [BAUVDiveEnv, BAUVYawEnv])
def test_current_drift_matches_linear_model(cls):
    """A current V_c acts like -V_c times the damping column of A (the w / v column holds only damping terms)."""
    speed = 0.02
    env = cls(fin_uncertainty=0.0, disturbance={"current": {"speed": speed}})
    x = _run_without_fins(env, 3.0)
    lin = linear_model(env.nominal_plant)
    load = np.zeros(lin.A.shape[0])
    load[:2] = -lin.A[:2, 0] * speed
    predicted = _linear_response(env, load, 3.0)
    rows = [0, 1, 2, 3] if cls is BAUVDiveEnv else [0, 1, 2]
    scale = np.abs(predicted[rows]).max()
    assert scale > 1e-3
    np.testing.assert_allclose(x[rows], predicted[rows], rtol=0, atol=0.01 * scale)


def test_wave_at_the_fin_frequency_by_default():
    env = BAUVDiveEnv(disturbance={"wave": {"force": 2.0, "phase": 0.5}})
    env.reset(seed=0)
    omega = 2 * math.pi * env.fin_frequency
    for k in range(1, 40):
        info = env.step(np.array([0.0], dtype=np.float32))[4]
        t = k * env.control_period
        assert info["disturbance_force"] == pytest.approx(2.0 * math.sin(omega * t + 0.5), abs=1e-12)
        assert info["disturbance_moment"] == 0.0


@pytest.mark.parametrize("plane", ["dive", "yaw"])
def test_current_enters_as_relative_velocity(plane):
    """Hand-derived: only the damping terms see the current, through w - V_c cos(theta) (v - V_c cos(psi))."""
    env = BAUVDiveEnv() if plane == "dive" else BAUVYawEnv()
    c = dive_coefficients(env.nominal_plant) if plane == "dive" else yaw_coefficients(env.nominal_plant)
    derivatives = dive_derivatives if plane == "dive" else yaw_derivatives
    x = np.array([0.1, -0.05, 1.0, 0.3]) if plane == "dive" else np.array([0.1, -0.05, 0.3, 2.0, 1.0])
    current, f, m = 0.07, 1.5, 0.2
    delta = derivatives(x, f, m, c, 0.0, 0.0, current) - derivatives(x, f, m, c)
    angle = x[3] if plane == "dive" else x[2]
    relative = current * math.cos(angle)
    if plane == "dive":  # -Z_w U V_c cos(theta), -M_w U V_c cos(theta) through the inverse mass matrix
        load = np.array([-c.z_w * c.speed * relative, -c.m_w * c.speed * relative])
    else:
        load = np.array([-c.y_v * c.speed * relative, -c.n_v * c.speed * relative])
    inverse = np.array([[c.inv11, c.inv12], [c.inv21, c.inv22]])
    np.testing.assert_allclose(delta[:2], inverse @ load, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(delta[2:], 0.0)  # kinematics use the velocity over ground


def test_gauss_markov_current_statistics():
    std, tc = 0.05, 2.0
    env = gym.make_vec("BAUVYaw-v0", num_envs=50, model="nonlinear", fin_uncertainty=0.0, episode_duration=60.0,
                       disturbance={"current": {"speed": 0.1, "std": std, "time_constant": tc}})
    env.reset(seed=0, options={"fin_scale": 1e-9})
    samples = []
    for k in range(3000):
        info = env.step(np.zeros((50, 1)))[4]
        if k % 64 == 0:
            samples.append(info["current"].copy())
    samples = np.array(samples)
    assert samples.mean() == pytest.approx(0.1, abs=3 * std / math.sqrt(50 * 10))
    assert samples.std() == pytest.approx(std, rel=0.1)
    # lag-one autocorrelation over 64 steps = exp(-64 T_c / T)
    rho = np.corrcoef(samples[1:].ravel() - 0.1, samples[:-1].ravel() - 0.1)[0, 1]
    assert rho == pytest.approx(math.exp(-64 * env.unwrapped.template.control_period / tc), abs=0.06)


# ----- start states, feasibility ------------------------------------------------------------------
def test_initial_state_range_draws_and_the_option_overrides():
    env = gym.make("BAUVDive-v0", initial_state_range={"z": (0.2, 0.5), "theta": 0.05})
    starts = np.array([env.reset(seed=s)[1] and env.unwrapped.state for s in range(200)])
    assert np.all((starts[:, 2] >= 0.2) & (starts[:, 2] <= 0.5)) and np.all(np.abs(starts[:, 3]) <= 0.05)
    assert np.all(starts[:, :2] == 0.0) and starts[:, 2].std() > 0.05
    _, info = env.reset(seed=7)
    target = info["target"]
    _, info = env.reset(seed=7, options={"initial_state": [0.0, 0.0, 1.0, 0.0]})
    assert env.unwrapped.state[2] == 1.0 and info["target"] == target  # no other draw shifted


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_targets_and_starts_outside_the_envelope_are_refused(env_id):
    env = gym.make(env_id, observation="state")
    with pytest.raises(ValueError, match="envelope"):
        env.reset(seed=0, options={"target": 150.0})
    with pytest.raises(ValueError, match="envelope"):
        env.reset(seed=0, options={"target": 1e6})
    n = len(env.unwrapped.spec_plane.state_names)
    with pytest.raises(ValueError, match="envelope"):
        env.reset(seed=0, options={"initial_state": [0.0, 0.0, 1e160] + [0.0] * (n - 3)})
    with pytest.raises(ValueError, match="envelope"):
        gym.make(env_id, target_range=(500.0, 600.0))
    with pytest.raises(ValueError, match="envelope"):
        gym.make(env_id, initial_state_range={"r" if "Yaw" in env_id else "q": 50.0})


def test_reference_faster_than_the_vehicle_warns_once():
    env = gym.make("BAUVDive-v0", reference="sinusoidal")
    with pytest.warns(UserWarning, match=r"depth rate of 0\.99\d m/s, above the forward speed U = 0.8"):
        env.reset(seed=0, options={"target": 2.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(seed=0, options={"target": 2.0})  # once per env
        gym.make("BAUVDive-v0", reference="sinusoidal").reset(seed=0, options={"target": 1.0})  # 0.5 m/s: feasible


# ----- presets, info, bad input -------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_info_reports_the_realism_quantities(env_id):
    env = gym.make(env_id, realism="realistic")
    _, info = env.reset(seed=0)
    assert set(NEW_INFO_KEYS) <= set(info)
    info = env.step(np.array([0.3], dtype=np.float32))[4]
    assert set(NEW_INFO_KEYS) <= set(info)
    assert info["bias_angle"] == pytest.approx(0.3) and info["applied_bias_angle"] == 0.0  # still in the delay line
    assert info["true_output"] == pytest.approx(env.unwrapped.state[2])


def test_realistic_ids_are_the_preset():
    for plane in ("Dive", "Yaw"):
        a, b = gym.make(f"BAUV{plane}Realistic-v0").unwrapped, gym.make(f"BAUV{plane}-v0", realism="realistic").unwrapped
        assert a.realism.actuator == b.realism.actuator and a.realism.disturbance == b.realism.disturbance
        assert not a.realism.is_thesis and gym.make(f"BAUV{plane}-v0").unwrapped.realism.is_thesis


BAD_KWARGS = [
    ({"actuator_delay_steps": -1}, "actuator_delay_steps"),
    ({"actuator_delay_steps": 1.5}, "actuator_delay_steps"),
    ({"actuator_delay_steps": float("nan")}, "actuator_delay_steps"),
    ({"actuator_delay_steps": "2"}, "actuator_delay_steps"),
    ({"actuator_rate_limit": -1.0}, "actuator_rate_limit"),
    ({"actuator_rate_limit": float("nan")}, "actuator_rate_limit"),
    ({"actuator_rate_limit": 0.0}, "actuator_rate_limit"),
    ({"actuator_rate_limit": "fast"}, "actuator_rate_limit"),
    ({"actuator_time_constant": -0.1}, "actuator_time_constant"),
    ({"actuator_time_constant": float("inf")}, "actuator_time_constant"),
    ({"sensor_noise_std": -0.01}, "sensor_noise_std"),
    ({"sensor_noise_std": float("nan")}, "sensor_noise_std"),
    ({"sensor_noise_std": {"depth": 0.01}}, "unknown sensor_noise_std"),
    ({"sensor_noise_std": {"q": 0.01}}, "not observed"),
    ({"sensor_bias_std": [0.1]}, "sensor_bias_std"),
    ({"disturbance": {"forse": 1.0}}, "unknown disturbance"),
    ({"disturbance": {"force": float("nan")}}, "disturbance\\['force'\\]"),
    ({"disturbance": {"force": (2.0, 1.0)}}, "low <= high"),
    ({"disturbance": {"force": (1.0, 2.0, 3.0)}}, "two entries"),
    ({"disturbance": {"wave": {"amplitude": 1.0}}}, "unknown disturbance\\['wave'\\]"),
    ({"disturbance": {"wave": {"force": 1.0, "frequency": -2.0}}}, "frequency"),
    ({"disturbance": {"current": {"speed": 0.1, "std": 0.1}}}, "time_constant"),
    ({"disturbance": {"current": {"std": -0.1, "time_constant": 5.0}}}, "std"),
    ({"disturbance": 3.0}, "disturbance=3.0"),
    ({"initial_state_range": {"zz": 0.1}}, "unknown initial_state_range"),
    ({"initial_state_range": {"z": -0.1}}, "initial_state_range"),
    ({"initial_state_range": {"z": (0.5, 0.1)}}, "initial_state_range"),
    ({"initial_state_range": [0.1, 0.1]}, "entries"),
    ({"realism": "real"}, "realism"),
    ({"model": "linear", "actuator_rate_limit": 1.0}, "model='linear'"),
    ({"model": "linear", "disturbance": {"force": 1.0}}, "model='linear'"),
]


@pytest.mark.parametrize("kwargs,match", BAD_KWARGS)
def test_bad_realism_kwargs_name_the_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("BAUVDive-v0", **kwargs)


@pytest.mark.slow
def test_numpy_path_equals_the_compiled_path_with_every_feature_on():
    """BAUV_GYM_DISABLE_JIT=1 (plain Python / numpy kernels) gives the compiled path's numbers."""
    import json
    import os
    import subprocess
    import sys

    code = (
        "import json, numpy as np, gymnasium as gym, bauv_gym\n"
        "from bauv_gym import accel\n"
        "out = []\n"
        "for env_id in ('BAUVDive-v0', 'BAUVYaw-v0'):\n"
        "    env = gym.make(env_id, realism='realistic', observation='state', episode_duration=1.0)\n"
        "    obs, _ = env.reset(seed=4)\n"
        "    for k in range(300):\n"
        "        obs, r, te, tr, info = env.step(np.array([0.2 * np.sin(0.2 * k)], np.float32))\n"
        "        out.append([float(v) for v in obs] + [r, info['applied_bias_angle'], info['disturbance_force'], info['current']])\n"
        "        if te or tr:\n"
        "            obs, _ = env.reset()\n"
        "print(json.dumps({'jit': accel.JIT_ENABLED, 'rows': out}))\n"
    )
    runs = {}
    for flag in ("0", "1"):
        result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                                env={**os.environ, "BAUV_GYM_DISABLE_JIT": flag}, check=True)
        runs[flag] = json.loads(result.stdout.strip().splitlines()[-1])
    assert runs["1"]["jit"] is False
    flat = {flag: np.concatenate([np.array(row) for row in run["rows"]]) for flag, run in runs.items()}
    np.testing.assert_allclose(flat["0"], flat["1"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observation_layout_names_every_entry(env_id):
    env = gym.make(env_id, observation="state", actuator_time_constant=0.05)
    layout = env.unwrapped.observation_layout
    obs, _ = env.reset(seed=0, options={"target": 0.5})
    for _ in range(20):
        obs, _, _, _, info = env.step(np.array([0.2], dtype=np.float32))
    assert obs[layout.output] == pytest.approx(info["true_output"], abs=1e-6)
    assert obs[layout.reference] == pytest.approx(info["reference"], abs=1e-6)
    assert obs[layout.tracking_error] == pytest.approx(info["tracking_error"], abs=1e-6)
    np.testing.assert_allclose(obs[layout.state], env.unwrapped.state.astype(np.float32))
    assert obs[layout.applied_bias_angle] == pytest.approx(info["applied_bias_angle"], abs=1e-7)
    assert layout.applied_bias_angle == obs.shape[0] - 1 and layout.fin_phase == slice(3, 5)
    plain = gym.make(env_id).unwrapped.observation_layout
    assert plain.state is None and plain.applied_bias_angle is None


# ----- the realism kwargs' validation (realism_config and its helpers) called directly (no env is built): the exact -----
# messages, both ends of each range, and what the "realistic" preset fills in
DIVE = ("dive", ("w", "q", "z", "theta"), 2, np.array([5.0, 5.0, 10.0, 1.4]))  # plane, states, output index (z), envelope
YAW = ("yaw", ("v", "r", "psi", "X", "Y"), 2, np.array([5.0, 5.0, 6.3, 1e6, 1e6]))


def config(settings, preset="thesis", mode="state", control_period=1 / 128, plane=DIVE):
    return realism_config(*plane, mode, control_period, 1.22, preset, settings)


def message(settings, **kwargs) -> str:
    with pytest.raises(ValueError) as err:
        config(settings, **kwargs)
    return str(err.value)


# ----- the thesis preset: everything off unless asked for -----
def test_thesis_preset_is_the_ideal_world():
    cfg = config({})
    assert cfg.preset == "thesis" and cfg.actuator == ActuatorParams(0, math.inf, 0.0, 1.22)
    np.testing.assert_array_equal(cfg.noise_std, np.zeros(4))
    np.testing.assert_array_equal(cfg.bias_std, np.zeros(4))
    assert cfg.disturbance == DisturbanceSpec() and cfg.initial_low is None and cfg.initial_high is None and cfg.is_thesis


def test_given_settings_land_in_their_fields():
    # delay 3 steps, rate 2 rad/s, tau 0.05 s, in ActuatorParams' order; a float std is the output's (z, index 2)
    cfg = config({"actuator_delay_steps": 3, "actuator_rate_limit": 2.0, "actuator_time_constant": 0.05, "sensor_noise_std": 0.1,
                  "sensor_bias_std": {"w": 0.2, "theta": 0.3}, "disturbance": {"force": (1.0, 2.0)},
                  "initial_state_range": {"z": 0.5}})
    assert cfg.actuator == ActuatorParams(3, 2.0, 0.05, 1.22)
    np.testing.assert_array_equal(cfg.noise_std, [0.0, 0.0, 0.1, 0.0])
    np.testing.assert_array_equal(cfg.bias_std, [0.2, 0.0, 0.0, 0.3])
    assert cfg.disturbance == disturbance_spec({"force": (1.0, 2.0)})
    np.testing.assert_array_equal(cfg.initial_low, [0.0, 0.0, -0.5, 0.0])
    np.testing.assert_array_equal(cfg.initial_high, [0.0, 0.0, 0.5, 0.0])


@pytest.mark.parametrize("preset", ["real", "Thesis", None])
def test_an_unknown_preset_is_refused(preset):
    assert message({}, preset=preset) == f"realism={preset!r} is not valid; choose one of ('thesis', 'realistic')"


# ----- the realistic preset -----
@pytest.mark.parametrize("control_period, delay", [(1 / 128, 4), (0.011, 3), (0.0625, 0), (0.1, 0)])
def test_realistic_delay_is_30_ms_in_control_steps(control_period, delay):
    # round(0.03125 s / T): 4 at 128 Hz, round(2.84) = 3 at 0.011 s, round(0.5) = 0 (banker's rounding), round(0.31) = 0
    cfg = config({}, preset="realistic", control_period=control_period)
    assert cfg.actuator == ActuatorParams(delay, 10.0, 0.01, 1.22)


def test_realistic_preset_fills_what_is_left_out_and_keeps_what_is_given():
    preset = REALISTIC["dive"]
    cfg = config({}, preset="realistic")  # state mode: every preset std
    np.testing.assert_array_equal(cfg.noise_std, [preset["sensor_noise_std"][k] for k in ("w", "q", "z", "theta")])
    np.testing.assert_array_equal(cfg.bias_std, [0.0, 0.0, 0.005, 0.0])
    assert cfg.disturbance == disturbance_spec(preset["disturbance"])
    np.testing.assert_array_equal(cfg.initial_high, [0.02, 0.02, 0.2, math.radians(2.0)])
    np.testing.assert_array_equal(cfg.initial_low, -cfg.initial_high)
    # a given value, even 0, replaces the preset's; only None (or leaving it out) takes the preset's
    cfg = config({"actuator_delay_steps": 0, "actuator_rate_limit": math.inf, "actuator_time_constant": 0.0, "sensor_noise_std": 0.0,
                  "sensor_bias_std": None, "initial_state_range": None}, preset="realistic")
    assert cfg.actuator == ActuatorParams(0, math.inf, 0.0, 1.22)
    np.testing.assert_array_equal(cfg.noise_std, np.zeros(4))
    np.testing.assert_array_equal(cfg.bias_std, [0.0, 0.0, 0.005, 0.0])
    assert cfg.initial_high is not None


def test_realistic_output_mode_keeps_only_the_measured_outputs_stds():
    # output mode observes only z (dive) / psi (yaw): the preset's other stds are dropped, not refused
    cfg = config({}, preset="realistic", mode="output")
    np.testing.assert_array_equal(cfg.noise_std, [0.0, 0.0, 0.01, 0.0])
    np.testing.assert_array_equal(cfg.bias_std, [0.0, 0.0, 0.005, 0.0])
    cfg = config({}, preset="realistic", mode="output", plane=YAW)
    np.testing.assert_array_equal(cfg.noise_std, [0.0, 0.0, math.radians(0.5), 0.0, 0.0])
    np.testing.assert_array_equal(cfg.bias_std, [0.0, 0.0, math.radians(0.25), 0.0, 0.0])
    assert cfg.actuator == ActuatorParams(4, 10.0, 0.01, 1.22)


# ----- actuator_delay_steps (_int_steps) -----
@pytest.mark.parametrize("value, steps", [(0, 0), (np.int64(2), 2), (3.0, 3), (10_000, 10_000)])
def test_delay_steps_accepted(value, steps):
    delay = config({"actuator_delay_steps": value}).actuator.delay_steps
    assert delay == steps and type(delay) is int


@pytest.mark.parametrize("value", [True, False, -1, 1.5, math.nan, "2", [1], np.float64(-0.5)])
def test_delay_steps_refused_as_no_integer(value):
    assert message({"actuator_delay_steps": value}) == (
        f"actuator_delay_steps={value!r} is not valid; it must be an integer >= 0 (control steps)")


def test_an_infinite_delay_is_a_value_error():
    # regression (found in mutation run 6): int(inf) raised OverflowError instead of the ValueError naming the value
    assert message({"actuator_delay_steps": math.inf}) == (
        "actuator_delay_steps=inf is not valid; it must be an integer >= 0 (control steps)")


@pytest.mark.parametrize("value", [10_001, 1e6])
def test_delay_steps_refused_above_ten_thousand(value):
    assert message({"actuator_delay_steps": value}) == (
        f"actuator_delay_steps={value!r} is not valid; it must lie in [0, 10000] control steps")


# ----- rate limit and time constant (_nonnegative) -----
def test_rate_limit_and_time_constant_ranges():
    assert config({"actuator_rate_limit": math.inf}).actuator.rate_limit == math.inf  # inf = no limit
    assert config({"actuator_rate_limit": 1e-9}).actuator.rate_limit == 1e-9
    assert config({"actuator_time_constant": 0.0}).actuator.time_constant == 0.0
    assert message({"actuator_rate_limit": 0.0}) == "actuator_rate_limit=0 is not valid; it must be > 0 rad/s (inf = none)"
    assert message({"actuator_rate_limit": -1.0}) == "actuator_rate_limit=-1.0 is not valid; it must be a number >= 0.0 (rad/s, inf = none)"
    assert message({"actuator_time_constant": math.inf}) == (
        "actuator_time_constant=inf is not valid; it must be a finite number >= 0.0 (s, 0 = none)")
    assert message({"actuator_time_constant": -1}) == "actuator_time_constant=-1 is not valid; it must be a finite number >= 0.0 (s, 0 = none)"


# ----- per-state stds (_per_state) -----
def test_per_state_std_messages():
    assert message({"sensor_noise_std": -0.1}) == (
        "sensor_noise_std=-0.1 is not valid; it must be a finite number >= 0.0 (unit of the output: m or rad)")
    assert message({"sensor_bias_std": math.inf}) == (
        "sensor_bias_std=inf is not valid; it must be a finite number >= 0.0 (unit of the output: m or rad)")
    assert message({"sensor_bias_std": {"zz": 1, "a": 2}}) == (
        "unknown sensor_bias_std key(s) ['a', 'zz']; valid keys are the state names ('w', 'q', 'z', 'theta')")
    assert message({"sensor_noise_std": {"q": 0.1}}, mode="output") == (
        "sensor_noise_std['q'] is not valid: 'q' is not observed here (observed: ('z',)); use observation='state'")
    assert message({"sensor_bias_std": {"z": 0.1, "w": -1.0}}) == (
        "sensor_bias_std['w']=-1.0 is not valid; it must be a finite number >= 0.0 (unit of the entry)")


def test_per_state_stds_in_output_mode_and_yaw():
    cfg = config({"sensor_noise_std": {"z": 0.3}, "sensor_bias_std": 0.2}, mode="output")
    np.testing.assert_array_equal(cfg.noise_std, [0.0, 0.0, 0.3, 0.0])
    np.testing.assert_array_equal(cfg.bias_std, [0.0, 0.0, 0.2, 0.0])
    cfg = config({"sensor_noise_std": {"Y": 0.5, "v": 0.1}}, plane=YAW)
    np.testing.assert_array_equal(cfg.noise_std, [0.1, 0.0, 0.0, 0.0, 0.5])
