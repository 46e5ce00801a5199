"""bauv_gym/residual.py's pure pieces by hand (mutation run 7): the residual angle, the base feature, the settings' checks."""

from __future__ import annotations

import numpy as np
import pytest


from bauv_gym.envs import BAUVDiveEnv
from baselines.residual_envs import base_design_arguments, make_residual_env, residual_defaults
from bauv_gym.residual import ResidualWrapper, residual_angle, residual_features, residual_observation_space
from dataclasses import replace

from bauv_gym.wrappers import FEATURE_CLIP, plane_defaults

pytestmark = pytest.mark.usefixtures("numpy_kernels")

DIVE = residual_defaults("dive")


def test_the_residual_angle_by_hand():
    # clip(a, -1, 1) * 0.05 added to the base, then clipped to +-1.22 rad: (0.1 + 0.05, -0.2 - 0.05, 1.2 + 0.025 -> 1.22)
    out = residual_angle(np.array([0.1, -0.2, 1.2]), np.array([[2.0], [-3.0], [0.5]]), 0.05, 1.22)
    assert out.dtype == np.float32 and out.shape == (3, 1)
    np.testing.assert_array_equal(out[:, 0], np.float32([0.15, -0.25, 1.22]))


def test_the_base_feature_by_hand():
    # beta_base / 0.3, clipped to +-FEATURE_CLIP, appended as a float32 column
    assert FEATURE_CLIP == 10.0
    config = replace(DIVE, base_scale=0.3)
    out = residual_features(np.zeros((2, 3), dtype=np.float32), np.array([0.6, -9.0]), config)
    assert out.dtype == np.float32 and out.shape == (2, 4)
    np.testing.assert_array_equal(out[:, 3], np.float32([0.6 / 0.3, -10.0]))
    np.testing.assert_array_equal(residual_features(np.ones((2, 3)), np.array([4.0, 0.0]), config)[:, 3], np.float32([10.0, 0.0]))


def test_the_residual_observation_space_is_symmetric():
    env = make_residual_env("dive")
    space = residual_observation_space(env.spec_features, env.config)
    assert space == env.observation_space and space.dtype == np.float32
    assert np.all(space.low == -FEATURE_CLIP) and np.all(space.high == FEATURE_CLIP)


def test_base_designs_and_defaults():
    assert base_design_arguments({"r": 2.0}, "dive") == {"k": 0, "r": 2.0}  # servo k = 0 unless the dict names k
    assert base_design_arguments({"k": 2}, "yaw") == {"k": 2}
    assert residual_defaults("dive", "tuned-nominal").base_design == "tuned-nominal"
    assert residual_defaults("yaw").base_design == "thesis" and residual_defaults("yaw").correction_limit == 0.05


def test_the_settings_messages():
    env = BAUVDiveEnv()
    with pytest.raises(ValueError) as err:
        ResidualWrapper(BAUVDiveEnv(observation="state"), replace(DIVE, base_design="tuned"))
    assert str(err.value) == ("base_design='tuned' is not valid; choose one of ('thesis', 'tuned-nominal', 'tuned-realistic') "
                              "or a dict of servo design arguments")
    with pytest.raises(ValueError) as err:  # bauv_gym knows no controller: a residual view without a base is refused
        replace(DIVE, base_factory=None).checked(env)
    assert str(err.value).startswith("base_factory=None is not valid; the residual view needs a callable")
    checked = replace(DIVE, observe_base=np.True_).checked(env)
    assert checked.observe_base is True  # a NumPy bool taken as the bool it is
    with pytest.raises(ValueError) as err:
        ResidualWrapper(env, plane_defaults("dive"))
    assert str(err.value) == f"config={plane_defaults('dive')!r} is not a ResidualConfig"
    with pytest.raises(ValueError) as err:
        make_residual_env("roll")
    assert str(err.value) == "plane='roll' is not valid; choose one of ('dive', 'yaw')"
