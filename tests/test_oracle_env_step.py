"""The single env's reset, step, observation and info by hand (bauv_gym/envs.py; mutation run 7).

Each test builds a few envs and steps at most a handful of times (milliseconds with the JIT off). Every expected value is
worked out beside it from the documented formulas (the env docstrings, docs/model.md), not taken from the code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from test_oracle_vector import numpy_kernels  # noqa: F401  (autouse: the numpy kernels, no compile)

from bauv_gym.envs import BAUVDiveEnv, BAUVYawEnv
from bauv_gym.vector import BAUVDiveVectorEnv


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
@pytest.mark.parametrize("cls, plane, unit", [(BAUVDiveEnv, "dive", "m"), (BAUVYawEnv, "yaw", "rad")])
def test_render_draws_the_history_with_the_plane_and_its_unit(monkeypatch, cls, plane, unit):
    from bauv_gym import render

    calls = []
    monkeypatch.setattr(render, "plot_history", lambda *args: calls.append(args) or "picture")
    env = cls(render_mode="rgb_array")
    env.reset(seed=0, options={"target": 0.1})
    info = env.step(np.array([0.25], dtype=np.float32))[4]
    assert env.render() == "picture"
    # one call: the (t, true y, r, applied angle) rows so far, the plane's name (the y label: depth or yaw) and its unit
    assert calls == [([(1 / 128, info["true_output"], info["reference"], 0.25)], plane, unit)]
    assert cls().render() is None and len(calls) == 1  # no render_mode: nothing drawn
