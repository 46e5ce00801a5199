"""The realism kwargs' validation (realism.realism_config and its helpers) and the disturbance spec's wave keys, called
directly (no env is built, so each test takes milliseconds): the exact messages, both ends of each range, and what the
"realistic" preset fills in (mutation run 6; docs/testing.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bauv_gym.actuator import ActuatorParams
from bauv_gym.disturbances import DisturbanceSpec, disturbance_spec
from bauv_gym.realism import REALISTIC, realism_config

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


# ----- the disturbance spec's wave keys -----
@pytest.mark.parametrize("key, name", [("force", "disturbance['wave']['force']"), ("moment", "disturbance['wave']['moment']"),
                                       ("phase", "disturbance['wave']['phase']"),
                                       ("frequency", "disturbance['wave']['frequency'] (Hz, or 'fin')")])
def test_disturbance_wave_messages_name_the_key(key, name):
    # a reversed pair of each wave entry is refused, the message naming the entry (the frequency's says Hz or 'fin')


    with pytest.raises(ValueError) as err:
        disturbance_spec({"wave": {key: (1, 0)}})
    bound = ", both >= 0.0" if key == "frequency" else ""
    assert str(err.value) == f"{name}=(1, 0) is not valid; it must be finite with low <= high{bound}"


def test_disturbance_wave_entries_left_out_are_zero_and_given_ones_are_kept():
    # the wave's force / moment / phase default to 0 (a fixed range 0..0), its frequency to the fin frequency ('fin' = None)
    from bauv_gym.disturbances import Range

    spec = disturbance_spec({"wave": {"moment": (0.1, 0.2)}})
    assert spec.wave_force == Range(0.0, 0.0) and spec.wave_moment == Range(0.1, 0.2) and spec.wave_phase == Range(0.0, 0.0)
    spec = disturbance_spec({"wave": {"force": 3.0, "phase": (-1.0, 1.0)}})
    assert spec.wave_force == Range(3.0, 3.0) and spec.wave_moment == Range(0.0, 0.0) and spec.wave_phase == Range(-1.0, 1.0)
    assert spec.wave_frequency == disturbance_spec(None).wave_frequency  # 'fin'


def test_disturbance_wave_frequency_string_other_than_fin_is_refused():
    # only the string 'fin' names the fin frequency; another string is no number, so _range's "give a finite number" message


    with pytest.raises(ValueError) as err:
        disturbance_spec({"wave": {"force": 1.0, "frequency": "fast"}})
    assert str(err.value) == ("disturbance['wave']['frequency'] (Hz, or 'fin')='fast' is not valid; "
                              "give a finite number or a (low, high) pair")


# ----- the disturbance spec's current keys -----
@pytest.mark.parametrize("current, text", [
    (3, "disturbance['current']=3 is not valid; it must be a dict with keys from ('speed', 'std', 'time_constant')"),
    ({"x": 1}, "unknown disturbance['current'] key(s) ['x']; valid keys are ('speed', 'std', 'time_constant')"),
    ({"speed": (1, 0)}, "disturbance['current']['speed']=(1, 0) is not valid; it must be finite with low <= high"),
    ({"time_constant": -1}, "disturbance['current']['time_constant']=-1 is not valid; it must be a number >= 0.0"),
    ({"time_constant": 0}, "disturbance['current']['time_constant']=0 is not valid; it must be > 0 s (inf = constant)"),
    ({"std": 0.1}, "disturbance['current']['std'] > 0 needs a finite 'time_constant' (s) for its Gauss-Markov process"),
])  # fmt: skip
def test_disturbance_current_messages(current, text):
    with pytest.raises(ValueError) as err:
        disturbance_spec({"current": current})
    assert str(err.value) == text


def test_disturbance_current_defaults_and_time_constant_range():
    # speed 0 and a constant current (tau = inf) by default; any tau > 0 is taken, 1 s and below included
    from bauv_gym.disturbances import Range

    spec = disturbance_spec({"current": {"std": 0.1, "time_constant": 0.5}})
    assert spec.current_speed == Range(0.0, 0.0) and spec.current_std == 0.1 and spec.current_time_constant == 0.5
    assert disturbance_spec({"current": {"speed": 0.2, "time_constant": 1.0}}).current_time_constant == 1.0
    spec = disturbance_spec({"current": {"speed": (-0.1, 0.2)}})
    assert spec.current_speed == Range(-0.1, 0.2) and spec.current_std == 0.0 and spec.current_time_constant == math.inf
