"""bauv_gym.disturbances: the disturbance spec's keys called directly (no env is built): the exact messages, both ends of
each range, the defaults."""

from __future__ import annotations

import math

import pytest

from bauv_gym.disturbances import disturbance_spec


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
