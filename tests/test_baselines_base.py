"""baselines.base: a controller refuses an env it cannot drive (an RL view), a NaN observation, and its batch acts
the same before and after a reset."""

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401
from baselines import make_controller


@pytest.mark.parametrize("view, raw_ids", [("BAUVDiveRL-v0", "BAUVDive-v0, BAUVDiveRealistic-v0"),
                                           ("BAUVYawResidualRL-v0", "BAUVYaw-v0, BAUVYawRealistic-v0")])
def test_a_controller_refuses_an_rl_view_naming_the_raw_ids(view, raw_ids):
    plane = "dive" if "Dive" in view else "yaw"
    with pytest.raises(ValueError, match=f"raw env.*{raw_ids}") as raised:
        make_controller("servo", gym.make(view), k=0)
    assert "normalised" in str(raised.value)
    servo = make_controller("servo", gym.make(f"BAUV{plane.title()}-v0", observation="state"), k=0)
    with pytest.raises(ValueError, match=f"raw env.*{raw_ids}"):
        servo.check_env(gym.make(view))
    with pytest.raises(ValueError, match=f"raw env.*{raw_ids}"):
        servo.check_env(gym.make_vec(view, num_envs=2, vectorization_mode="sync"))
    servo.check_env(gym.make(f"BAUV{plane.title()}-v0", observation="state"))  # the raw env itself passes


@pytest.mark.parametrize("name, mode", [("servo", "state"), ("zero", "output"), ("adaptive-dive", "output")])
def test_a_nan_observation_is_refused(name, mode):
    env = gym.make("BAUVDive-v0", observation=mode)
    controller = make_controller(name, env)
    obs, _ = env.reset(seed=0)
    controller.act(obs)
    bad = obs.copy()
    bad[2] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        controller.act(bad)
    batch = controller.batch(2)
    batch.reset()
    with pytest.raises(ValueError, match="not finite"):
        batch.act(np.stack([obs, bad]))


@pytest.mark.parametrize("name, env_id, design", [("servo", "BAUVDive-v0", {"k": 2}), ("adaptive-yaw", "BAUVYaw-v0", {}),
                                                  ("servo", "BAUVDive-v0", {"k": 0})])
def test_a_batch_used_before_reset_acts_as_a_reset_one(name, env_id, design):
    # a vectorised batch's state gets its batch axis at once, not only at reset (it failed to broadcast before)
    env = gym.make(env_id, observation="state")
    controller = make_controller(name, env, **design)
    obs = np.stack([env.reset(seed=s)[0] for s in (1, 2, 3)])
    obs[:, 2] = [0.1, -0.2, 0.3]
    fresh, reset = controller.batch(3), controller.batch(3)
    reset.reset()
    for _ in range(3):
        np.testing.assert_array_equal(fresh.act(obs), reset.act(obs))
