"""Ch. 4 / 5 servoregulator: internal-model property, design stability, LQR oracle, bad input."""

import math

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg

from baselines import make_controller
from baselines.servo import THESIS_DESIGN, design_servo, discrete_lqr, internal_model, periodic_loop_radius
from bauv_gym.evaluation import run_episode
from benchmarks.reproduce import CASES

# @pytest.mark.portable on the controller thresholds: `make test-portable` runs them on each BLAS kernel family

FIN_FREQUENCY = 8.0
STEADY_PERIODS = 80  # last 10 s at 8 Hz


def _steady_spectrum(k: int) -> np.ndarray:
    """Error amplitudes at 0, f, 2f over the last STEADY_PERIODS whole fin periods of a 100 s, 2 m dive."""
    env = gym.make("BAUVDive-v0", fin_frequency=FIN_FREQUENCY, observation="state", episode_duration=100.0)
    traj = run_episode(env, make_controller("servo", env, k=k), seed=0, options={"target": 2.0, "fin_scale": 1.0})
    assert not traj.terminated
    per_period = int(round(1.0 / (FIN_FREQUENCY * env.unwrapped.control_period)))
    e = traj.error[-STEADY_PERIODS * per_period :]
    spectrum = np.abs(np.fft.rfft(e)) / len(e)
    return np.array([spectrum[0], 2 * spectrum[STEADY_PERIODS], 2 * spectrum[2 * STEADY_PERIODS]])


@pytest.mark.portable
def test_internal_model_suppresses_bias_fundamental_and_second_harmonic():
    k0, k2 = _steady_spectrum(0), _steady_spectrum(2)
    gain_db = 20 * np.log10(k2 / k0)
    # f and 2f: the internal model of the 2-fold exosystem removes them, k = 0 does not.
    assert gain_db[1] <= -20.0 and gain_db[2] <= -20.0, gain_db
    # 0 Hz: both regulators hold the integrator, so both means vanish (k = 0's "about zero");
    # a ratio of two vanishing means would be noise, so each is checked against k = 0's
    # fundamental instead: at least 40 dB below it.
    assert k0[0] <= 0.01 * k0[1], (k0, k2)
    assert k2[0] <= 0.01 * k0[1], (k0, k2)


def _servo_cases():
    return [c for c in CASES if c.controller == "servo"]


@pytest.mark.portable
@pytest.mark.parametrize("case", _servo_cases(), ids=lambda c: c.case_id)
def test_augmented_design_model_closed_loop_is_stable(case):
    env_id = "BAUVDive-v0" if case.plane == "dive" else "BAUVYaw-v0"
    env = gym.make(env_id, fin_frequency=case.fin_frequency, observation="state")
    servo = make_controller("servo", env, **case.design).servo
    # digital design (what runs): Schur
    assert np.max(np.abs(servo.closed_loop_poles)) < 1.0
    # the same weights on the continuous augmented model (eq. 4.22-4.27): Hurwitz
    import control

    _, _, poles = control.lqr(servo.A_aug, servo.B_aug.reshape(-1, 1), servo.Q, servo.r)
    assert np.max(np.real(poles)) < 0.0


@pytest.mark.portable
@pytest.mark.parametrize("plane", ["dive", "yaw"])
def test_default_design_is_stable_on_the_periodic_plant_for_all_thesis_fin_scales(plane):
    env = gym.make("BAUVDive-v0" if plane == "dive" else "BAUVYaw-v0", fin_frequency=6.0, observation="state")
    base = env.unwrapped
    servo = make_controller("servo", env, k=2).servo
    for scale in (0.75, 1.0, 1.25):
        plant = base.nominal_plant.with_fins(base.nominal_plant.fins.scaled(scale))
        assert periodic_loop_radius(plant, base.control_period, servo) < 1.0


@pytest.mark.portable
def test_scalar_discrete_lqr_matches_closed_form():
    a, b, q, r = 1.2, 0.5, 2.0, 0.3
    # scalar DARE: b^2 P^2 + (r (1 - a^2) - q b^2) P - q r = 0, positive root; K = a b P / (r + b^2 P)
    c1 = r * (1 - a**2) - q * b**2
    P = (-c1 + math.sqrt(c1**2 + 4 * b**2 * q * r)) / (2 * b**2)
    K_expected = a * b * P / (r + b**2 * P)
    K, poles = discrete_lqr(np.array([[a]]), np.array([b]), np.array([[q]]), r)
    assert K[0] == pytest.approx(K_expected, rel=1e-9)
    assert poles[0] == pytest.approx(a - b * K_expected, rel=1e-9)


@pytest.mark.portable
def test_internal_model_matrices_and_exact_discretisation():
    omega, b, T = 2 * math.pi * 8.0, 0.5, 1.0 / 128
    G1, G2 = internal_model(2, omega, b)
    assert np.allclose(np.linalg.eigvals(G1).imag[np.argsort(np.linalg.eigvals(G1).imag)], [-2 * omega, -omega, 0, omega, 2 * omega])
    assert list(G2) == [b, 0, b, 0, b]
    env = gym.make("BAUVDive-v0", fin_frequency=8.0, observation="state")
    servo = design_servo(env.unwrapped.nominal_plant, T, 1, 1e-4, 1.0, 1.0, b)
    # integrator: x_s+ = x_s + b T e; harmonic block: rotation by w T, input b (sin wT, 1 - cos wT) / w
    assert servo.Phi_s[0, 0] == pytest.approx(1.0) and servo.Gamma_s[0] == pytest.approx(b * T)
    rot = np.array([[math.cos(omega * T), -math.sin(omega * T)], [math.sin(omega * T), math.cos(omega * T)]])
    assert np.allclose(servo.Phi_s[1:, 1:], rot)
    assert np.allclose(servo.Gamma_s[1:], [-b * (1 - math.cos(omega * T)) / omega, b * math.sin(omega * T) / omega])


@pytest.mark.portable
def test_thesis_weights_are_the_printed_ones():
    assert THESIS_DESIGN["dive"]["r"] == 1e-4 and THESIS_DESIGN["yaw"]["r"] == 1e-3
    assert all(THESIS_DESIGN[p]["q_plant"] == THESIS_DESIGN[p]["q_internal"] == 1.0 for p in ("dive", "yaw"))


@pytest.mark.portable
@pytest.mark.parametrize(
    "bad, name",
    [({"k": -1}, "k"), ({"k": 1.5}, "k"), ({"k": True}, "k"), ({"k": 8}, "k"), ({"r": 0.0}, "r"), ({"r": "x"}, "r"),
     ({"q_internal": -1.0}, "q_internal"), ({"b": float("nan")}, "b"), ({"weight": 1.0}, "weight")],
)
def test_bad_design_argument_raises_value_error_naming_it(bad, name):
    env = gym.make("BAUVDive-v0", observation="state")
    with pytest.raises(ValueError, match=name):
        make_controller("servo", env, **bad)


@pytest.mark.portable
def test_unknown_controller_and_wrong_env_raise_value_error():
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("servo-typo", gym.make("BAUVDive-v0", observation="state"))
    with pytest.raises(ValueError, match="observation"):
        make_controller("servo", gym.make("BAUVDive-v0"))  # full-state feedback needs observation="state"


# ----- first steps on fixed observations, by hand from the documented law and the design matrices it exposes, the design -----
# itself redone here independently where it is a closed form (discrete LQR by the Riccati equation, the internal-model
# discretisation of eq. 4.18-4.24)
T = 1 / 128  # default control period at 8 Hz


def _f32(x):
    return float(np.float32(x))


# ----- servo (ch. 4 / 5) ----------------------------------------------------------------------
def dlqr_by_riccati(Phi, Gamma, Q, r):
    """K = (r + G' P G)^-1 G' P Phi with P the stabilising solution of the discrete Riccati equation."""
    G = Gamma.reshape(-1, 1)
    P = scipy.linalg.solve_discrete_are(Phi, G, Q, np.array([[r]]))
    return (np.linalg.solve(r + G.T @ P @ G, G.T @ P @ Phi)).ravel()


def internal_model_step_closed_form(k, omega, b, h):
    """x_s+ = Phi_s x_s + Gamma_s e over one period h with e held (eq. 4.18-4.20):
    integrator: 1, b h; harmonic n: rotation by n w h, b ((cos n w h - 1) / (n w), sin(n w h) / (n w))."""
    size = 2 * k + 1
    Phi = np.zeros((size, size))
    Gam = np.zeros(size)
    Phi[0, 0], Gam[0] = 1.0, b * h
    for n in range(1, k + 1):
        a = n * omega * h
        i = 2 * n - 1
        Phi[i : i + 2, i : i + 2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
        Gam[i], Gam[i + 1] = b * (math.cos(a) - 1) / (n * omega), b * math.sin(a) / (n * omega)
    return Phi, Gam


@pytest.mark.parametrize("env_id, n_plant, k", [("BAUVDive-v0", 4, 0), ("BAUVDive-v0", 4, 2), ("BAUVYaw-v0", 3, 1), ("BAUVYaw-v0", 3, 2)])
def test_servo_first_steps_are_minus_k_x(env_id, n_plant, k):
    env = gym.make(env_id, observation="state")
    design = {"k": k, "r": 1e-3, "q_plant": 1.0, "q_internal": 10.0, "b": 0.5}
    ctrl = make_controller("servo", env, **design)
    s = ctrl.servo
    c = 2 * k + 1
    omega = 2 * math.pi * 8.0
    # design matrices: the internal model discretised in closed form, Q and r as given
    Phi_s, Gamma_s = internal_model_step_closed_form(k, omega, 0.5, T)
    np.testing.assert_allclose(s.Phi_s, Phi_s, atol=1e-12)
    np.testing.assert_allclose(s.Gamma_s, Gamma_s, atol=1e-12)
    np.testing.assert_array_equal(s.Q, np.diag([1.0] * n_plant + [10.0] * c))
    assert s.r == 1e-3
    K = dlqr_by_riccati(s.Phi_aug, s.Gamma_aug, s.Q, s.r)
    np.testing.assert_allclose(s.K, K, rtol=1e-6, atol=1e-9 * np.max(np.abs(K)))
    K1, K2 = K[:n_plant], K[n_plant:]
    # observation: y, r, e, sin, cos, then the plant state (yaw also X, Y, which must not feed back)
    x0 = np.array([0.05, -0.02, 0.3, 0.01, 7.0][: n_plant + (2 if n_plant == 3 else 0)])
    e0, e1 = 0.2, -0.1
    obs0 = np.r_[0.3, 0.1, e0, 0.0, 1.0, x0]
    x1 = x0 * 0.5
    obs1 = np.r_[0.25, 0.35, e1, 0.1, 0.99, x1]
    beta0 = -K1 @ x0[:n_plant]  # x_s(0) = 0, eq. 4.24
    beta1 = -K1 @ x1[:n_plant] - K2 @ (Gamma_s * e0)  # x_s(1) = Gamma_s e0, eq. 4.18 held
    a0, a1 = ctrl.act(obs0), ctrl.act(obs1)
    assert a0[0] == pytest.approx(_f32(beta0), rel=1e-6) and a1[0] == pytest.approx(_f32(beta1), rel=1e-6)
    ctrl.reset()  # x_s back to 0
    assert ctrl.act(obs0)[0] == a0[0]


def test_servo_defaults_are_the_documented_weights():
    dive = make_controller("servo", gym.make("BAUVDive-v0", observation="state"))
    yaw = make_controller("servo", gym.make("BAUVYaw-v0", observation="state"))
    assert (dive.k, dive.r, dive.q_plant, dive.q_internal, dive.b) == (2, 1e-4, 1.0, 2e3, 0.5)
    assert (yaw.k, yaw.r, yaw.q_plant, yaw.q_internal, yaw.b) == (2, 1e-3, 1.0, 1e5, 0.5)


# ----- design arguments it cannot design with are refused with a ValueError that says why -----
SHORT = {"episode_duration": 0.25}  # the refusals come first; a silent run must still end quickly


def _env(env_id="BAUVDive-v0", **kwargs):
    return gym.make(env_id, **{"observation": "state", **SHORT, **kwargs})


@pytest.mark.parametrize("design, name", [({"k": math.nan}, "k=nan"), ({"k": math.inf}, "k=inf"),
                                          ({"q_internal": 1e300}, "q_internal=1e\\+300"),
                                          ({"r": math.nan}, "r=nan")])
def test_servo_design_arguments_it_cannot_design_with_are_refused(design, name):
    with pytest.raises(ValueError, match=name + " is not valid"):
        make_controller("servo", _env(), **design)
