"""rgb_array rendering (bauv_gym/render.py): the frame, no warnings, the picture follows the state and the fins."""

import time
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bauv_gym  # noqa: F401  (registers the ids)
from bauv_gym import render
from bauv_gym.render import HEIGHT, PIXELS_PER_METRE, WIDTH, draw_frame
from bauv_gym.envs import BAUVDiveEnv, BAUVYawEnv

IDS = ["BAUVDive-v0", "BAUVYaw-v0"]
DIVE_CENTRE = (WIDTH * 0.55, HEIGHT / 2)  # where the dive view puts the vehicle at z = 0
YAW_CENTRE = (WIDTH / 2, HEIGHT / 2 + 10)


def dive(z=0.0, theta=0.0, reference=0.0, beta=0.0, history=()):
    return draw_frame("dive", np.array([0.0, 0.0, z, theta]), reference, beta, 1.0, history)


def yaw(psi=0.0, reference=0.0, beta=0.0):
    return draw_frame("yaw", np.array([0.0, 0.0, psi, 0.0, 0.0]), reference, beta, 1.0)


def colour_at(frame, x, y):
    return tuple(frame[int(y), int(x)])


def changed(a, b):
    return np.any(a != b, axis=2)


@pytest.mark.parametrize("env_id", IDS)
def test_a_frame_is_a_fixed_size_rgb_array_and_the_first_one_does_not_warn(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(seed=0)
        first = env.render()
        for _ in range(5):
            env.step(np.full(1, 0.3, dtype=np.float32))
        later = env.render()
    for frame in (first, later):
        assert frame.shape == (HEIGHT, WIDTH, 3) and frame.dtype == np.uint8
    assert not np.array_equal(first, later)  # at least the time text moved on


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_passes_with_its_render_check(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)
    # the one warning left is the checker's advice on the (unnormalised, radian) action box
    assert [w for w in caught if "Box action spaces" not in str(w.message)] == []


def test_the_same_state_gives_the_same_frame():
    assert np.array_equal(dive(0.4, 0.1, 1.0, 0.2), dive(0.4, 0.1, 1.0, 0.2))
    assert np.array_equal(yaw(0.4, 0.5, -0.2), yaw(0.4, 0.5, -0.2))


def test_the_dive_fins_alone_follow_the_bias_angle():
    # only the fin region changes (the text's fin line aside); the fins sit 12 px ahead of the centre
    diff = changed(dive(beta=0.0), dive(beta=0.5))
    diff[:70, :120] = False  # the text block
    rows, cols = np.nonzero(diff)
    cx, cy = DIVE_CENTRE
    assert rows.size > 50
    assert np.all(np.abs(cols - (cx + 12)) < 40) and np.all(np.abs(rows - cy) < 30)


def test_the_yaw_fins_turn_on_both_sides():
    diff = changed(yaw(beta=0.0), yaw(beta=0.4))
    diff[:70, :120] = False
    rows, cols = np.nonzero(diff)
    cx, cy = YAW_CENTRE
    assert np.all(np.abs(cols - cx) < 50) and np.all(np.abs(rows - cy) < 45)
    assert np.sum(cols < cx - 17) > 20 and np.sum(cols > cx + 17) > 20  # each fin, outside the 17 px half-width hull


def test_the_body_follows_pitch_and_depth():
    cx, cy = DIVE_CENTRE
    nose = render._NOSE  # the nose dot sits 50 px ahead of the centre along the body
    assert colour_at(dive(), cx + 50, cy) == nose
    up = np.radians(30.0)  # nose up: the nose rises on screen
    assert colour_at(dive(theta=up), cx + 50 * np.cos(up), cy - 50 * np.sin(up)) == nose
    assert colour_at(dive(theta=up), cx + 50, cy) != nose
    assert colour_at(dive(z=1.0), cx + 50, cy + PIXELS_PER_METRE) == nose  # depth down


def test_the_heading_turns_the_body_clockwise_from_north():
    cx, cy = YAW_CENTRE
    assert colour_at(yaw(0.0), cx, cy - 50) == render._NOSE
    assert colour_at(yaw(np.pi / 2), cx + 50, cy) == render._NOSE  # east: to the right


def test_the_set_points_are_drawn():
    cx, cy = DIVE_CENTRE
    row = int(cy + 2.0 * PIXELS_PER_METRE)  # the dashed line at the reference depth
    assert np.sum(np.all(dive(reference=2.0)[row] == render._REFERENCE, axis=1)) > WIDTH / 2
    assert not np.any(np.all(dive(reference=0.0)[row] == render._REFERENCE, axis=1))
    x, y = YAW_CENTRE  # the arrow's tip on the ring, east for a set point of 90 deg
    assert colour_at(yaw(reference=np.pi / 2), x + 115, y) == render._REFERENCE
    assert colour_at(yaw(reference=0.0), x + 115, y) != render._REFERENCE


def test_the_trail_is_where_the_vehicle_was():
    # 2 s ago at z = -1 m: 2 s * 0.8 m/s behind the vehicle, one metre up
    cx, cy = DIVE_CENTRE
    frame = dive(history=[(-1.0, -1.0, 0.0, 0.0)])
    assert colour_at(frame, cx - 2.0 * 0.8 * PIXELS_PER_METRE, cy - PIXELS_PER_METRE) == render._TRAIL


def test_a_frame_takes_well_under_20_ms():
    env = gym.make("BAUVDive-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(500):
        env.step(np.zeros(1, dtype=np.float32))
    times = []
    for _ in range(30):
        start = time.perf_counter()
        env.render()
        times.append(time.perf_counter() - start)
    assert np.median(times) < 0.020


# ----- render: what it hands the drawing function (render.py itself only draws and is not mutated) -----
@pytest.mark.parametrize("cls, plane", [(BAUVDiveEnv, "dive"), (BAUVYawEnv, "yaw")])
@pytest.mark.usefixtures("numpy_kernels")
def test_render_draws_the_state_reference_applied_angle_and_history_of_the_plane(monkeypatch, cls, plane):
    from bauv_gym import render

    calls = []
    monkeypatch.setattr(render, "draw_frame", lambda *args: calls.append(args) or "picture")
    env = cls(render_mode="rgb_array", actuator_delay_steps=1)
    env.reset(seed=0, options={"target": 0.1})
    infos = [env.step(np.array([a], dtype=np.float32))[4] for a in (0.25, 0.5)]
    assert env.render() == "picture"
    # one call: the plane's name, the true state, r(t), the applied angle (one step late), t, the (t, true y, r, applied
    # angle) rows so far and the forward speed
    (args,) = calls
    assert args[0] == plane and np.array_equal(args[1], env.state) and args[2] == infos[1]["reference"]
    assert args[3] == 0.25 == infos[1]["applied_bias_angle"] and args[4] == 2 / 128 == infos[1]["time"]
    assert args[5] == [(i["time"], i["true_output"], i["reference"], i["applied_bias_angle"]) for i in infos]
    assert args[6] == env._coefficients.speed == 0.8
    assert cls().render() is None and len(calls) == 1  # no render_mode: nothing drawn
