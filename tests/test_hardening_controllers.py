"""Issue 12, defect 6 (and the servo part of 8): a controller refuses an env it was not designed for,
and refuses design arguments it cannot design with, with a ValueError that says why."""

import math

import gymnasium as gym
import numpy as np
import pytest

from baselines import make_controller
from bauv_gym.evaluation import run_episode

SHORT = {"episode_duration": 0.25}  # the refusals come first; a silent run must still end quickly


def _env(env_id="BAUVDive-v0", **kwargs):
    return gym.make(env_id, **{"observation": "state", **SHORT, **kwargs})


def test_dive_servo_on_the_yaw_env_is_refused_naming_the_design():
    servo = make_controller("servo", _env("BAUVDive-v0"))
    yaw = _env("BAUVYaw-v0")
    with pytest.raises(ValueError, match="plane 'dive'") as err:
        run_episode(yaw, servo, seed=0)
    message = str(err.value)
    assert "fin frequency 8 Hz" in message and "control period 0.0078125 s" in message
    assert "observation 'state'" in message and "plane 'yaw'" in message
    obs, _ = yaw.reset(seed=0)
    with pytest.raises(ValueError, match="observation of shape"):  # act alone: the yaw observation is longer
        servo.act(obs)
    with pytest.raises(ValueError, match="plane 'dive'"):
        servo.reset(yaw)


def test_an_8_hz_design_on_a_6_hz_env_is_refused():
    servo = make_controller("servo", _env(fin_frequency=8.0), k=0)
    with pytest.raises(ValueError, match="fin frequency 8 Hz.*fin frequency 6 Hz"):
        run_episode(_env(fin_frequency=6.0), servo, seed=0)


def test_another_control_period_is_refused():
    servo = make_controller("servo", _env(), k=0)
    with pytest.raises(ValueError, match="control period 0.0078125 s.*control period 0.00390625 s"):
        servo.reset(_env(control_period=1.0 / 256))


def test_wrong_observation_mode_is_refused():
    zero = make_controller("zero", _env(observation="output"))
    with pytest.raises(ValueError, match="observation 'output'.*observation 'state'"):
        run_episode(_env(observation="state"), zero, seed=0)
    with pytest.raises(ValueError, match="needs observation='state'"):  # at construction, as before
        make_controller("servo", _env(observation="output"))


def test_a_controller_built_on_a_vector_env_is_refused():
    vec = gym.make_vec("BAUVDive-v0", num_envs=2, observation="state")
    with pytest.raises(ValueError, match="vector env"):
        make_controller("servo", vec, k=0)
    # built on a single env with the same settings, it checks out against the vector env's vehicles
    servo = make_controller("servo", _env(), k=0)
    servo.check_env(gym.make_vec("BAUVDive-v0", num_envs=2, observation="state"))
    with pytest.raises(ValueError, match="fin frequency 6 Hz"):
        servo.check_env(gym.make_vec("BAUVDive-v0", num_envs=2, observation="state", fin_frequency=6.0))


def test_the_design_env_itself_passes():
    env = _env()
    servo = make_controller("servo", env, k=0)
    traj = run_episode(env, servo, seed=0)
    assert traj.t[-1] == pytest.approx(SHORT["episode_duration"])
    servo.reset(_env())  # a fresh env with the same settings is the same design env
    actions, _ = servo.predict(np.zeros((3, 9)))  # predict takes batches; act() one observation
    assert actions.shape == (3, 1)


@pytest.mark.parametrize("design, name", [({"k": math.nan}, "k=nan"), ({"k": math.inf}, "k=inf"),
                                          ({"q_internal": 1e300}, "q_internal=1e\\+300"),
                                          ({"r": math.nan}, "r=nan")])
def test_servo_design_arguments_it_cannot_design_with_are_refused(design, name):
    with pytest.raises(ValueError, match=name + " is not valid"):
        make_controller("servo", _env(), **design)
