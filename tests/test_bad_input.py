import gymnasium as gym
import numpy as np
import pytest

from conftest import ENV_IDS


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises(env_id, bad):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.array([bad], dtype=np.float32))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_out_of_range_action_is_clipped_and_counted(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    limit = env.unwrapped.max_bias_angle
    _, _, _, _, info = env.step(np.array([5.0], dtype=np.float32))
    assert info["bias_angle"] == pytest.approx(limit) and info["clipped_actions"] == 1
    _, _, _, _, info = env.step(np.array([-5.0], dtype=np.float32))
    assert info["bias_angle"] == pytest.approx(-limit) and info["clipped_actions"] == 2
    _, _, _, _, info = env.step(np.array([0.0], dtype=np.float32))
    assert info["clipped_actions"] == 2


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fin_frequency": 0.0}, "fin_frequency"),
        ({"fin_frequency": -8.0}, "fin_frequency"),
        ({"control_period": 0.0}, "control_period"),
        ({"control_period": -0.01}, "control_period"),
        ({"observation": "pixels"}, "observation.*'output', 'state'"),
        ({"fin_set": "sec9.9"}, "fin_set.*sec3.3"),
        ({"fin_uncertainty": 1.0}, r"fin_uncertainty.*\[0, 1\)"),
        ({"fin_uncertainty": -0.1}, r"fin_uncertainty.*\[0, 1\)"),
        ({"randomization": "gaussian"}, "randomization.*scalar"),
        ({"reference": "ramp"}, "reference.*filter"),
        ({"substeps": 0}, "substeps"),
        ({"episode_duration": 0}, "episode_duration"),
        ({"target_range": (1.0, -1.0)}, "target_range"),
    ],
)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_invalid_constructor_arguments(env_id, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_unknown_reset_option(env_id):
    env = gym.make(env_id)
    with pytest.raises(ValueError, match="unknown reset option.*valid keys are"):
        env.reset(seed=0, options={"targt": 1.0})


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("bad_scale", [0.0, -1.0, np.nan, np.ones(3)])
def test_bad_fin_scale_option(env_id, bad_scale):
    env = gym.make(env_id)
    with pytest.raises(ValueError, match="fin_scale"):
        env.reset(seed=0, options={"fin_scale": bad_scale})


def test_bad_initial_state_option():
    env = gym.make("BAUVDive-v0")
    with pytest.raises(ValueError, match="initial_state"):
        env.reset(seed=0, options={"initial_state": [0.0, 0.0]})
