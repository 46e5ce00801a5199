"""Ch. 3 adaptive yaw servoregulator: boundedness, set-point tracking, the control law itself."""

import math

import gymnasium as gym
import numpy as np
import pytest

from baselines import make_controller
from baselines.adaptive_yaw import DEFAULT_DESIGN, THESIS_DESIGN
from bauv_gym.evaluation import run_episode

# @pytest.mark.portable on the controller thresholds: `make test-portable` runs them on each BLAS kernel family

TARGET = math.radians(25.0)  # sec. 3.3


@pytest.mark.portable
@pytest.mark.parametrize("fin_scale", [0.75, 1.25])
def test_k_hat_bounded_and_yaw_reaches_set_point(fin_scale):
    env = gym.make("BAUVYaw-v0", fin_frequency=8.0, observation="state", episode_duration=60.0)
    ctrl = make_controller("adaptive-yaw", env)
    k_hats = []
    traj = run_episode(env, _Recorder(ctrl, k_hats), seed=0, options={"target": TARGET, "fin_scale": fin_scale})
    assert not traj.terminated
    k_hats = np.array(k_hats)
    assert np.all(np.isfinite(k_hats)) and np.all(np.diff(k_hats) >= 0.0)  # K_hat_dot = e1^2 / gamma >= 0
    assert k_hats[-1] < 1.2 * DEFAULT_DESIGN["k_hat0"]
    steady = traj.t >= 45.0
    assert np.max(np.abs(traj.output[steady] - TARGET)) < 0.02 * TARGET  # within 2 % (0.5 deg) from 45 s on
    assert np.max(np.abs(traj.beta)) < env.unwrapped.max_bias_angle  # never saturated


class _Recorder:
    """Wraps a controller and records K_hat after every step."""

    def __init__(self, ctrl, out):
        self.ctrl, self.out = ctrl, out

    def reset(self):
        self.ctrl.reset()

    def act(self, obs):
        action = self.ctrl.act(obs)
        self.out.append(self.ctrl.k_hat)
        return action


def _obs(psi, psi_ref, yaw_rate):
    return np.array([psi, psi_ref, psi - psi_ref, 0.0, 1.0, 0.0, yaw_rate, psi, 0.0, 0.0])


@pytest.mark.portable
def test_control_law_matches_eq_3_24_step_by_step():
    env = gym.make("BAUVYaw-v0", observation="state")
    lam, mu, k0, gamma = 0.01, 40.0, 20.0, 2.0
    ctrl = make_controller("adaptive-yaw", env, lam=lam, mu=mu, k_hat0=k0, gamma=gamma, reference_rate=False)
    T = env.unwrapped.control_period
    e1 = 0.3 + lam * (0.1 - 0.2)  # y - y_m with y = r + lam psi, y_m = lam psi_r
    u0 = ctrl.act(_obs(0.1, 0.2, 0.3))[0]
    assert u0 == pytest.approx(-k0 * e1, rel=1e-6)  # integral still zero
    k1 = k0 + T * e1**2 / gamma
    assert ctrl.k_hat == pytest.approx(k1)
    u1 = ctrl.act(_obs(0.1, 0.2, 0.3))[0]
    assert u1 == pytest.approx(-k1 * e1 + mu * T * (-k0 * e1), rel=1e-6)


@pytest.mark.portable
def test_reference_rate_enters_the_error():
    env = gym.make("BAUVYaw-v0", observation="state")
    ctrl = make_controller("adaptive-yaw", env)
    T = env.unwrapped.control_period
    ctrl.act(_obs(0.0, 0.0, 0.0))
    ctrl.act(_obs(0.0, 0.01, 0.0))
    assert ctrl.e1 == pytest.approx(-0.01 / T - 0.01 * 0.01, rel=1e-5)


@pytest.mark.portable
def test_thesis_values_and_bad_arguments():
    assert THESIS_DESIGN["lam"] == 0.01 and THESIS_DESIGN["mu"] == 40.0 and THESIS_DESIGN["k_hat0"] == 20.0
    env = gym.make("BAUVYaw-v0", observation="state")
    for bad, name in (({"gamma": 0.0}, "gamma"), ({"mu": -1.0}, "mu"), ({"lam": "a"}, "lam"), ({"reference_rate": 1}, "reference_rate"),
                      ({"K0": 3.0}, "K0")):
        with pytest.raises(ValueError, match=name):
            make_controller("adaptive-yaw", env, **bad)
    with pytest.raises(ValueError, match="plane"):
        make_controller("adaptive-yaw", gym.make("BAUVDive-v0", observation="state"))


# ----- first steps on fixed observations, by hand from the documented law and the design matrices it exposes, the design -----
# itself redone here independently where it is a closed form (eq. 3.4-3.24)
T = 1 / 128  # default control period at 8 Hz


def _f32(x):
    return float(np.float32(x))


# ----- adaptive yaw (ch. 3) -------------------------------------------------------------------
def test_adaptive_yaw_first_three_steps_follow_eq_3_4_to_3_24():
    """e1 = (r - psi_r_dot) + lam (psi - psi_r); u_f = -K e1; beta = u_f + mu sum(u_f T) (previous
    steps); K += T e1^2 / gamma after each step; psi_r_dot by backward difference (0 at the first step)."""
    lam, mu, k0, gamma = 0.02, 30.0, 5.0, 2.0
    ctrl = make_controller("adaptive-yaw", gym.make("BAUVYaw-v0", observation="state"), lam=lam, mu=mu, k_hat0=k0, gamma=gamma)

    def obs(psi, psi_ref, r):
        return np.array([psi, psi_ref, psi - psi_ref, 0.0, 1.0, 0.3, r, psi, 1.0, 2.0])

    steps = [(0.0, 0.0, 0.0), (0.01, 0.002, 0.05), (0.02, 0.005, 0.04)]  # (psi, psi_r, r)
    # by hand
    e = [0.0 + lam * 0.0, (0.05 - 0.002 / T) + lam * (0.01 - 0.002), (0.04 - 0.003 / T) + lam * (0.02 - 0.005)]
    K = [k0, k0 + T * e[0] ** 2 / gamma]
    K.append(K[1] + T * e[1] ** 2 / gamma)
    uf = [-K[i] * e[i] for i in range(3)]
    beta = [uf[0], uf[1] + mu * T * uf[0], uf[2] + mu * T * (uf[0] + uf[1])]
    got = [ctrl.act(obs(*s))[0] for s in steps]
    np.testing.assert_allclose(got, np.float32(beta), rtol=1e-6)
    assert ctrl.k_hat == pytest.approx(K[2] + T * e[2] ** 2 / gamma, rel=1e-12)
    # a non-trivial first step: e1 = r + lam (psi - psi_r)
    ctrl.reset()
    assert ctrl.act(obs(0.1, 0.4, 0.02))[0] == pytest.approx(_f32(-k0 * (0.02 + lam * (0.1 - 0.4))), rel=1e-6)


def test_adaptive_yaw_reference_rate_off_uses_lambda_psi_r_only():
    ctrl = make_controller("adaptive-yaw", gym.make("BAUVYaw-v0", observation="state"), k_hat0=3.0, reference_rate=False)
    ctrl.act(np.array([0.0, 0.0, 0.0, 0, 1, 0, 0.0, 0.0, 0, 0]))
    got = ctrl.act(np.array([0.01, 0.002, 0.008, 0, 1, 0, 0.05, 0.01, 0, 0]))[0]
    e1 = 0.05 + 0.01 * (0.01 - 0.002)  # default lam 0.01; no psi_r_dot term
    assert got == pytest.approx(_f32(-3.0 * e1), rel=1e-6)  # K_hat unchanged by e1(0) = 0; integral 0
