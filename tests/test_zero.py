"""baselines.zero: the zero controller acts zero."""

import gymnasium as gym
import numpy as np
import pytest

from baselines import make_controller


# ----- zero -----------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_zero_controller_acts_zero(env_id):
    ctrl = make_controller("zero", gym.make(env_id))
    for obs in (np.zeros(5), np.array([3.0, -1.0, 4.0, 0.5, 0.5])):
        a = ctrl.act(obs)
        assert a.shape == (1,) and a.dtype == np.float32 and a[0] == 0.0
