"""bauv_gym.sb3: per-vehicle reset options and attributes, as DummyVecEnv gives them."""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import bauv_gym  # noqa: F401,E402

ENV_ID = "BAUVDiveRL-v0"


def _pair(n, seed):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from bauv_gym.sb3 import BAUVVecEnv

    native = BAUVVecEnv(ENV_ID, num_envs=n)
    dummy = DummyVecEnv([lambda: gym.make(ENV_ID) for _ in range(n)])
    native.seed(seed)
    dummy.seed(seed)
    return native, dummy


def test_set_options_gives_each_vehicle_its_own_dict():
    native, dummy = _pair(3, 7)
    options = [{"target": 1.0}, {"target": -2.0}, {"target": 3.0, "fin_scale": 0.9}]
    native.set_options(options)
    dummy.set_options(options)
    obs_n, obs_d = native.reset(), dummy.reset()
    np.testing.assert_array_equal(obs_n, obs_d)
    assert native.get_attr("target") == dummy.get_attr("target") == [1.0, -2.0, 3.0]
    # one dict for all, and options used once: the next reset draws again
    native.set_options({"target": 2.0})
    dummy.set_options({"target": 2.0})
    np.testing.assert_array_equal(native.reset(), dummy.reset())
    assert native.get_attr("target") == [2.0] * 3
    np.testing.assert_array_equal(native.reset(), dummy.reset())


@pytest.mark.parametrize("name", ["target", "fin_scale"])
def test_get_attr_of_an_episode_value_is_each_vehicles_draw(name):
    native, dummy = _pair(3, 11)
    native.reset()
    dummy.reset()
    got, expected = native.get_attr(name), dummy.get_attr(name)
    assert len(set(map(float, expected))) == 3  # three different draws (the negative control of the template's one value)
    assert [float(v) for v in got] == [float(v) for v in expected]
    assert native.get_attr(name, indices=[2]) == [got[2]]


def test_get_attr_of_an_episode_value_without_a_per_vehicle_value_raises():
    native, _ = _pair(2, 0)
    native.reset()
    with pytest.raises(AttributeError, match="np_random"):
        native.get_attr("np_random")
    assert native.get_attr("control_period") == [native.vector_env.template.control_period] * 2  # configuration: shared
