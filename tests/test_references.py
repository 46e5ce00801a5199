"""bauv_gym.references: G_c of sec. 3.3 and the sec. 6.4 commands against their closed forms."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

from bauv_gym.references import CommandFilter, Reference, exponential_step, filtered_step, sinusoidal

from helpers import g_c_step_closed_form


def test_closed_form_itself_starts_at_rest_and_ends_at_one():
    # G_c has relative degree 4: y(0) = y'(0) = y''(0) = 0 (self-check of the oracle); y(inf) = 1
    h = 1e-4
    y = g_c_step_closed_form([0.0, h, 2 * h])
    assert abs(y[0]) < 1e-12 and abs(y[1]) < 1e-10 and abs(y[2]) < 1e-9
    assert g_c_step_closed_form(400.0) == pytest.approx(1.0, abs=1e-12)


def test_command_filter_defaults_are_sec_3_3():
    cf = CommandFilter()
    assert (cf.omega_nc, cf.zeta, cf.lambda_c1, cf.lambda_c2) == (4.95, 0.707, 0.14, 3.5)


def test_g_c_step_response_matches_closed_form():
    t = np.concatenate([np.linspace(0, 3, 61), np.linspace(3.5, 60, 114)])
    expected = g_c_step_closed_form(t)
    np.testing.assert_allclose(filtered_step(t, *CommandFilter().step_response_terms()), expected, atol=1e-12)
    np.testing.assert_allclose(Reference("filter")(t, 2.5), 2.5 * expected, atol=1e-11)
    # a few landmarks: the slow pole 0.14 dominates; 95 % at about 21.9 s
    assert 0.0 < g_c_step_closed_form(1.0) < 0.2 and g_c_step_closed_form(60.0) > 0.999


def test_env_reference_is_target_times_g_c_step():
    env = gym.make("BAUVDive-v0").unwrapped
    _, info = env.reset(seed=0, options={"target": -1.5})
    refs = [info["reference"]]
    for _ in range(200):
        refs.append(env.step(np.zeros(1, dtype=np.float32))[4]["reference"])
    t = np.arange(201) * env.control_period
    np.testing.assert_allclose(refs, -1.5 * g_c_step_closed_form(t), atol=1e-12)


def test_sec_6_4_references_are_their_formulas():
    """Case I: z* (1 - exp(-0.09 t)); case II: z* (1 - exp(-0.09 t)) sin(0.5 t) (docs/model.md reading 17)."""
    for t in (0.0, 1.0, 7.3, 33.0, 60.0):
        assert exponential_step(t) == pytest.approx(1 - math.exp(-0.09 * t), abs=1e-15)
        assert sinusoidal(t) == pytest.approx((1 - math.exp(-0.09 * t)) * math.sin(0.5 * t), abs=1e-15)
        assert Reference("exponential")(t, 2.0) == pytest.approx(2.0 * (1 - math.exp(-0.09 * t)), abs=1e-15)
        assert Reference("sinusoidal")(t, 2.0) == pytest.approx(2.0 * (1 - math.exp(-0.09 * t)) * math.sin(0.5 * t), abs=1e-15)
    # "reaches the target depth in about 35 secs": 1 - exp(-0.09 * 33.3) = 0.95
    assert exponential_step(33.3) == pytest.approx(0.95, abs=1e-3)
    env = gym.make("BAUVDive-v0", fin_set="sec6.4", reference="sinusoidal").unwrapped
    with warnings.catch_warnings():  # the env may warn that 2 m of case II outruns U; the formula is what is checked
        warnings.simplefilter("ignore", UserWarning)
        env.reset(seed=0, options={"target": 2.0})
    for _ in range(100):
        info = env.step(np.zeros(1, dtype=np.float32))[4]
    assert info["reference"] == pytest.approx(2.0 * (1 - math.exp(-0.09 * info["time"])) * math.sin(0.5 * info["time"]), abs=1e-12)
