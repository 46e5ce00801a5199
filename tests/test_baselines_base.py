"""baselines.base: a controller refuses an env it cannot drive (an RL view), a NaN observation, and its batch acts
the same before and after a reset."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import bauv_gym  # noqa: F401
from baselines import make_controller
from baselines.base import Controller
from bauv_gym.evaluation import run_episode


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


# ----- BatchPolicy.reset_where on a vectorised probe controller whose episode state has one, two and three axes: the -----
# masked columns get exactly what a fresh `_reset` gives, the others keep theirs, and the arrays the batch held before are
# left as they were (a restart rebinds, it does not write into them)
class Probe(Controller):
    """Its state after j acts: `count` = j (n,), `grid` = j + row (2, n), `cube` = -j (2, 3, n); `name` is shared."""

    name, planes, observation_mode, observes, vectorised = "probe-reset-where", ("dive",), "state", "nothing", True

    def _design(self):
        self.kept = []  # every state array the batch has held, as held (not copies)

    def _reset(self):
        n = self.batch_shape
        self.count = np.zeros(n)
        self.grid = np.arange(2.0)[:, None] * np.ones((2, *n))
        self.cube = np.zeros((2, 3, *n))

    def _act(self, obs):
        self.kept.append((self.count, self.grid, self.cube))
        self.count = self.count + 1.0
        self.grid = self.grid + 1.0
        self.cube = self.cube - 1.0
        return np.zeros(self.batch_shape)


def _batch(n, acts):
    batch = Probe(gym.make("BAUVDive-v0", observation="state")).batch(n)
    batch.reset()
    for _ in range(acts):
        batch.act(np.zeros((n, 9)))
    return batch, batch._members[0]


def test_the_masked_columns_of_every_state_array_start_anew():
    batch, member = _batch(4, 3)  # after 3 acts: count 3, grid 3 + row, cube -3
    batch.reset_where(np.array([True, False, False, True]))
    np.testing.assert_array_equal(member.count, [0.0, 3.0, 3.0, 0.0])
    np.testing.assert_array_equal(member.grid, [[0.0, 3.0, 3.0, 0.0], [1.0, 4.0, 4.0, 1.0]])
    expected_cube = np.full((2, 3, 4), -3.0)
    expected_cube[..., [0, 3]] = 0.0
    np.testing.assert_array_equal(member.cube, expected_cube)
    batch.act(np.zeros((4, 9)))  # they go on from there
    np.testing.assert_array_equal(member.count, [1.0, 4.0, 4.0, 1.0])


def test_the_arrays_held_before_are_not_written_into():
    batch, member = _batch(3, 2)
    held = (member.count, member.grid, member.cube)
    values = tuple(a.copy() for a in held)
    batch.reset_where(np.array([False, True, False]))
    for before, value, now in zip(held, values, (member.count, member.grid, member.cube)):
        np.testing.assert_array_equal(before, value)  # the old object unchanged
        assert now is not before
    for j, kept in enumerate(member.kept):  # nor the states of earlier steps (count j before act j + 1)
        np.testing.assert_array_equal(kept[0], np.full(3, float(j)))


def test_nothing_masked_keeps_every_value_and_a_bad_mask_names_its_dtype_and_shape():
    batch, member = _batch(3, 2)
    batch.reset_where(np.zeros(3, dtype=bool))
    np.testing.assert_array_equal(member.count, [2.0, 2.0, 2.0])
    for mask, text in ((np.ones(3, dtype=int), "mask of dtype int64 and shape (3,) is not valid; it must be a bool array of shape (3,)"),
                       (np.ones((3, 1), dtype=bool), "mask of dtype bool and shape (3, 1) is not valid; it must be a bool array of shape (3,)"),
                       ([True, False, True, False], "mask of dtype bool and shape (4,) is not valid; it must be a bool array of shape (3,)")):
        with pytest.raises(ValueError) as error:
            batch.reset_where(mask)
        assert str(error.value) == text


def test_a_list_mask_is_taken_as_an_array():
    batch, member = _batch(3, 1)
    batch.reset_where([False, False, True])
    np.testing.assert_array_equal(member.count, [1.0, 1.0, 0.0])


def test_a_state_without_the_batch_axis_is_named_in_full():
    class Shared(Probe):
        def _reset(self):
            super()._reset()
            self.total = np.zeros(2)  # (2,) in a batch of 3: no batch axis

    batch = Shared(gym.make("BAUVDive-v0", observation="state")).batch(3)
    batch.reset()
    batch.act(np.zeros((3, 9)))
    with pytest.raises(ValueError) as error:
        batch.reset_where(np.array([True, False, False]))
    assert str(error.value) == ("controller 'probe-reset-where': its state 'total' has no batch axis of 3; "
                                "episodes of its batch cannot restart one by one")


# ----- a controller refuses an env it was not designed for, with a ValueError that says why -----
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
