"""The single env's reset, step, observation and info by hand (bauv_gym/envs.py; mutation run 7).

Each test builds a few envs and steps at most a handful of times (milliseconds with the JIT off). Every expected value is
worked out beside it from the documented formulas (the env docstrings, docs/model.md), not taken from the code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest


from bauv_gym.envs import BAUVDiveEnv, BAUVYawEnv
from bauv_gym.integrate import BIAS_ANGLE
from bauv_gym.vector import BAUVDiveVectorEnv

pytestmark = pytest.mark.usefixtures("numpy_kernels")


def reset_message(options, cls=BAUVDiveEnv) -> str:
    with pytest.raises(ValueError) as err:
        cls().reset(seed=0, options=options)
    return str(err.value)


# ----- reset messages print plain numbers (numpy 2 reprs a numpy scalar as np.float64(1.5)) -----
@pytest.mark.parametrize("target", [150.0, np.float64(150.0), np.float32(150.0), np.int64(150)])
def test_a_target_outside_the_envelope_is_named_as_a_plain_number(target):
    assert reset_message({"target": target}) == "target: z=150.0 leaves the safe envelope |z| <= 100.0"


@pytest.mark.parametrize("target", [np.float64(math.nan), np.float32(math.inf)])
def test_a_non_finite_numpy_target_is_named_as_a_plain_number(target):
    shown = "nan" if math.isnan(target) else "inf"
    assert reset_message({"target": target}) == f"target={shown} is not valid; it must be a finite number"


def test_initial_state_messages_print_plain_numbers():
    # yaw: |psi| <= 2 pi = 6.283185307179586 (the limit printed as the float it is)
    assert reset_message({"initial_state": [0, 0, 7.0, 0, 0]}, BAUVYawEnv) == (
        "initial_state: psi=7.0 leaves the safe envelope |psi| <= 6.283185307179586")
    assert reset_message({"initial_state": np.array([0, 0, 0, 1.5], dtype=np.float32)}) == (
        "initial_state: theta=1.5 leaves the safe envelope |theta| <= 1.3962634015954636")  # 80 deg in rad


def test_the_vector_env_names_a_plain_number_too():
    env = BAUVDiveVectorEnv(num_envs=2)
    with pytest.raises(ValueError) as err:
        env.reset(seed=0, options={"target": np.float64(-101.0)})
    assert str(err.value) == "target: z=-101.0 leaves the safe envelope |z| <= 100.0"


def test_numpy_scalar_targets_are_taken_as_their_value():
    for target in (np.float64(2.5), np.float32(2.5), np.int64(-3)):
        _, info = BAUVDiveEnv().reset(seed=0, options={"target": target})
        assert info["target"] == float(target) and type(info["target"]) is float


# ----- render: what it hands the drawing function (render.py itself only draws and is not mutated) -----
@pytest.mark.parametrize("cls, plane", [(BAUVDiveEnv, "dive"), (BAUVYawEnv, "yaw")])
def test_render_draws_the_state_reference_applied_angle_and_history_of_the_plane(monkeypatch, cls, plane):
    from bauv_gym import render

    calls = []
    monkeypatch.setattr(render, "draw_frame", lambda *args: calls.append(args) or "picture")
    env = cls(render_mode="rgb_array", actuator_delay_steps=1)
    env.reset(seed=0, options={"target": 0.1})
    infos = [env.step(np.array([a], dtype=np.float32))[4] for a in (0.25, 0.5)]
    assert env.render() == "picture"
    # one call: the plane's name, the true state, r(t), the applied angle (one step late), t, the (t, true y, r, applied
    # angle) rows so far and the forward speed
    (args,) = calls
    assert args[0] == plane and np.array_equal(args[1], env.state) and args[2] == infos[1]["reference"]
    assert args[3] == 0.25 == infos[1]["applied_bias_angle"] and args[4] == 2 / 128 == infos[1]["time"]
    assert args[5] == [(i["time"], i["true_output"], i["reference"], i["applied_bias_angle"]) for i in infos]
    assert args[6] == env._coefficients.speed == 0.8
    assert cls().render() is None and len(calls) == 1  # no render_mode: nothing drawn


# ----- the action check -----
def test_a_non_finite_action_names_the_env_action_limit():
    env = BAUVDiveEnv(max_bias_angle=1.0)
    env.reset(seed=0)
    for action in (np.array([math.nan]), np.array([[-math.inf]], dtype=np.float32)):
        with pytest.raises(ValueError) as err:
            env.step(action)
        assert str(err.value) == f"actions are not finite; the bias angle must lie in [-1.0, 1.0] rad; got {action!r}"


# ----- the linear model's step repeats every fin period -----
@pytest.mark.parametrize("cls", [BAUVDiveEnv, BAUVYawEnv])
def test_the_linear_step_map_repeats_every_fin_period_exactly(cls):
    # 16 control steps a fin period: from the same state, with the same fins and action, step 16 and step 0 give the same
    # next state bit for bit (the step map depends only on the fin phase k mod 16, both from the phase-0 table)
    late, early = cls(model="linear"), cls(model="linear")
    late.reset(seed=3)
    for k in range(16):
        late.step(np.array([0.2 * (-1) ** k], dtype=np.float32))
    assert late.time == 16 / 128
    early.reset(seed=3, options={"initial_state": late.state})  # the same seed: the same fin scale
    assert early.fin_scale == late.fin_scale and np.array_equal(early.state, late.state)
    for beta in (0.3, -0.1, 0.05):
        late.step(np.array([beta])), early.step(np.array([beta]))
        assert np.array_equal(late.state, early.state)


# ----- reset and info: plain floats, and the info a snapshot -----
def test_a_scalar_fin_scale_is_a_plain_float():
    env = BAUVDiveEnv()
    for options in (None, {"fin_scale": 1.1}, {"fin_scale": np.float32(0.9)}):
        _, info = env.reset(seed=1, options=options)
        assert type(env.fin_scale) is float and type(info["fin_scale"]) is float  # not np.float64: prints 1.1
        assert type(env.step(np.zeros(1))[4]["fin_scale"]) is float
    assert env.fin_scale == float(np.float32(0.9))


def test_the_info_fin_scale_array_is_a_copy():
    env = BAUVDiveEnv(randomization="per-coefficient")
    _, info = env.reset(seed=2)
    kept = env.fin_scale.copy()
    info["fin_scale"][:] = 7.0  # a caller writing into its info does not change the episode's fins
    step_info = env.step(np.zeros(1))[4]
    np.testing.assert_array_equal(env.fin_scale, kept)
    np.testing.assert_array_equal(step_info["fin_scale"], kept)
    step_info["fin_scale"][0, 0] = -1.0
    np.testing.assert_array_equal(env.step(np.zeros(1))[4]["fin_scale"], kept)


# ----- the per-coefficient draw and the reference-rate warning -----
@pytest.mark.parametrize("u", [0.25, 0.1])
def test_per_coefficient_fin_scales_spread_over_the_whole_range(u):
    # 36 independent U[1 - u, 1 + u] factors: all inside, some in each outer quarter of the range (chance of none in one
    # quarter per seed: 0.75^36 ~ 3e-5; the seeds are fixed)
    env = BAUVDiveEnv(randomization="per-coefficient", fin_uncertainty=u)
    for seed in (0, 1, 2):
        scale = env.reset(seed=seed)[1]["fin_scale"]
        assert scale.shape == (9, 4) and np.all((scale >= 1.0 - u) & (scale <= 1.0 + u))
        assert scale.min() < 1.0 - u / 2 and scale.max() > 1.0 + u / 2


def _warnings_of(reset):
    import warnings

    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        reset()
    return [str(w.message) for w in record]


def test_the_vector_env_warns_for_its_largest_target():
    # seed 1: targets (0.236, -4.77, -8.29) m; seed 3: (-8.29, 8.86, 6.10) m: the warning names the largest |target|
    for seed, named in ((1, "-8.28702"), (3, "8.86112")):
        env = BAUVDiveVectorEnv(num_envs=3, target_range=(-10.0, 10.0))
        messages = _warnings_of(lambda env=env, seed=seed: env.reset(seed=seed))
        assert len(messages) == 1 and messages[0].startswith(f"the filter reference to {named} m asks for a depth rate")


def test_a_reference_asking_exactly_for_the_forward_speed_does_not_warn():
    # the filter reference's steepest rate is 0.12490015827599166 m/s per metre of target (the 1/128 s step table):
    # this target asks for 0.8 m/s = U exactly (trackable), the next float up for more
    exact = 6.405115982577391
    assert _warnings_of(lambda: BAUVDiveEnv().reset(seed=0, options={"target": exact})) == []
    assert len(_warnings_of(lambda: BAUVDiveEnv().reset(seed=0, options={"target": np.nextafter(exact, 7.0)}))) == 1


# ----- the observation layout, the initial-state draw, a wave at the fin frequency, the kernel choice -----
def test_observation_layout_by_hand():
    from bauv_gym.envs import ObservationLayout, observation_layout

    # y, r, y - r, sin, cos; then the n plant states; then the applied angle
    assert observation_layout(4, "output", False) == ObservationLayout(0, 1, 2, slice(3, 5), None, None)
    assert observation_layout(4, "state", False) == ObservationLayout(0, 1, 2, slice(3, 5), slice(5, 9), None)
    assert observation_layout(5, "state", True) == ObservationLayout(0, 1, 2, slice(3, 5), slice(5, 10), 10)
    env = BAUVDiveEnv(observation="state", actuator_delay_steps=1)
    obs, info = env.reset(seed=0, options={"target": 1.5, "initial_state": [0.1, 0.2, 0.3, 0.4]})
    obs, _, _, _, info = env.step(np.array([0.5]))
    lay = env.observation_layout
    assert lay == ObservationLayout(0, 1, 2, slice(3, 5), slice(5, 9), 9)
    assert obs[lay.output] == np.float32(info["true_output"]) and obs[lay.reference] == np.float32(info["reference"])
    assert obs[lay.tracking_error] == np.float32(info["tracking_error"])
    np.testing.assert_array_equal(obs[lay.state], np.float32(env.state))
    assert obs[lay.applied_bias_angle] == 0.0 and info["applied_bias_angle"] == 0.0  # the one-step delay applies 0 first
    assert env.step(np.array([0.1]))[0][lay.applied_bias_angle] == np.float32(0.5)


def test_initial_states_are_drawn_over_their_range():
    # z ~ U[-2, -1] m, theta ~ U[0.1, 0.3] rad: inside, and both halves of each range reached over 12 seeds
    env = BAUVDiveEnv(initial_state_range={"z": (-2.0, -1.0), "theta": (0.1, 0.3)})
    starts = []
    for seed in range(12):
        env.reset(seed=seed)
        starts.append(env.state)
    starts = np.array(starts)
    z, theta = starts[:, 2], starts[:, 3]
    assert np.all(starts[:, :2] == 0.0)
    assert np.all((z >= -2.0) & (z <= -1.0)) and z.min() < -1.5 < z.max()
    assert np.all((theta >= 0.1) & (theta <= 0.3)) and theta.min() < 0.2 < theta.max()


@pytest.mark.parametrize("cls, f", [(BAUVDiveEnv, 8.0), (BAUVYawEnv, 2.5)])
def test_a_wave_at_the_fin_frequency_has_the_fin_omega(cls, f):
    env = cls(fin_frequency=f, disturbance={"wave": {"force": 1.0, "frequency": "fin"}})
    env.reset(seed=0)
    assert env.true_disturbance.wave_omega == 2.0 * math.pi * f


def test_jit_false_gives_the_plain_numpy_kernels():
    from bauv_gym import accel, realism

    for cls, model in ((BAUVDiveEnv, "nonlinear"), (BAUVYawEnv, "linear")):
        env = cls(model=model)
        env._use_kernels(jit=False)
        plane = env.spec_plane
        assert env._step_kernel is accel.single_step_kernel(plane.derivatives, plane.coefficient_type, model, False)
        assert env._net_fin_load_of_row is accel._net_fin_load_of_row
        assert env._fill_stage_inputs is realism.fill_stage_inputs


# ----- the constructor hands the realism layer the observation mode and the sensor kwargs -----
def test_the_realistic_preset_observes_every_state_in_state_mode():
    # docs/model.md's realistic sensors: w 0.01 m/s, q 0.5 deg/s, z 0.01 m, theta 0.2 deg; output mode: z alone
    state = BAUVDiveEnv(realism="realistic", observation="state").realism.noise_std
    np.testing.assert_allclose(state, [0.01, math.radians(0.5), 0.01, math.radians(0.2)], rtol=1e-12)
    np.testing.assert_array_equal(BAUVDiveEnv(realism="realistic").realism.noise_std, [0.0, 0.0, 0.01, 0.0])


def test_sensor_noise_kwargs_reach_the_sensors():
    np.testing.assert_array_equal(BAUVDiveEnv(sensor_noise_std=0.1).realism.noise_std, [0.0, 0.0, 0.1, 0.0])
    np.testing.assert_array_equal(BAUVYawEnv(observation="state", sensor_noise_std={"r": 0.2, "Y": 0.3}).realism.noise_std,
                                  [0.0, 0.2, 0.0, 0.0, 0.3])
    env = BAUVDiveEnv(sensor_noise_std=0.1)
    obs, info = env.reset(seed=0)
    assert obs[0] != np.float32(info["true_output"])  # the observed depth is the noisy one


def test_the_realistic_preset_is_the_plane_s_and_its_delay_follows_the_control_period():
    # docs/model.md: output noise depth 0.01 m, heading 0.5 deg; a 0.03125 s transport delay: 4 steps of 1/128 s, 2 of 1/64 s
    np.testing.assert_allclose(BAUVYawEnv(realism="realistic").realism.noise_std, [0, 0, math.radians(0.5), 0, 0], rtol=1e-12)
    assert BAUVDiveEnv(realism="realistic").actuator_delay_steps == 4
    assert BAUVDiveEnv(realism="realistic", control_period=1 / 64).actuator_delay_steps == 2


def test_the_nominal_plant_has_the_chosen_fins_and_moment_arm():
    from bauv_gym.params import FIN_SETS

    env = BAUVDiveEnv(fin_set="sec6.4", d_cg=0.123, fin_frequency=5.0)
    plant = env.nominal_plant
    assert plant.fins == FIN_SETS["sec6.4"] and plant.d_cg == 0.123 and plant.fin_frequency == 5.0
    assert BAUVYawEnv(d_cg=-0.05).nominal_plant.d_cg == -0.05


@pytest.mark.parametrize("model", ["nonlinear", "linear"])
def test_a_control_period_of_one_fin_period_repeats_its_step_map_exactly(model):
    # control period = fin period (1/8 s at 8 Hz): one control step a fin period, so every step sees the same fin loads
    # (one table row) and, linear, the same hold: from the same state and action, step 3 and step 0 agree bit for bit
    late, early = BAUVDiveEnv(control_period=0.125, model=model), BAUVDiveEnv(control_period=0.125, model=model)
    late.reset(seed=5)
    for beta in (0.2, -0.1, 0.15):
        late.step(np.array([beta]))
    early.reset(seed=5, options={"initial_state": late.state})
    late.step(np.array([0.05])), early.step(np.array([0.05]))
    assert np.array_equal(late.state, early.state)


def test_the_action_space_is_symmetric_about_zero():
    env = BAUVYawEnv(max_bias_angle=0.5)
    assert env.action_space.low[0] == np.float32(-0.5) and env.action_space.high[0] == np.float32(0.5)
    assert env.action_space.contains(np.array([-0.4], dtype=np.float32))


def test_a_constant_disturbance_force_reaches_the_step():
    # dive: F_0 = 2 N, M_0 = -0.3 N m, reported at the end of every step (docs: Info)
    env = BAUVDiveEnv(disturbance={"force": 2.0, "moment": -0.3})
    _, info = env.reset(seed=0)
    assert (info["disturbance_force"], info["disturbance_moment"]) == (2.0, -0.3)
    info = env.step(np.zeros(1))[4]
    assert (info["disturbance_force"], info["disturbance_moment"]) == (2.0, -0.3)
    # and it moves the vehicle: heave from rest in one step with the fins' load alone differs
    calm = BAUVDiveEnv()
    calm.reset(seed=0)
    calm.step(np.zeros(1))
    assert not np.array_equal(env.state, calm.state)


def test_the_stage_angles_of_a_lagged_actuator_by_hand():
    # tau = 0.05 s, 2 sub-steps of h = T/2 (T = 1/128 s): the stage times 0, h/2, h, 3h/2, T; from rest a held command u
    # gives u (1 - exp(-s / tau)) at each (actuator.lagged_at, no rate limit)
    env = BAUVDiveEnv(actuator_time_constant=0.05, substeps=2)
    env.reset(seed=0)
    T, u = 1 / 128, 0.4
    inputs = env._stage_inputs(u, 0)
    s = np.array([0.0, 0.25, 0.5, 0.75, 1.0]) * T
    np.testing.assert_allclose(inputs[:, BIAS_ANGLE], u * (1.0 - np.exp(-s / 0.05)), rtol=0, atol=1e-15)


@pytest.mark.parametrize("cls", [BAUVDiveEnv, BAUVYawEnv])
def test_before_its_first_reset_the_env_reports_the_nominal_vehicle_at_rest(cls):
    env = cls()
    np.testing.assert_array_equal(env.state, np.zeros(len(cls.spec_plane.state_names)))
    assert env.time == 0.0 and env.target == 0.0 and env.fin_scale == 1.0
    assert env.true_plant is env.nominal_plant and env.true_disturbance is None and env.applied_bias_angle == 0.0
