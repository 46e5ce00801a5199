"""Oracle: each baseline controller's first steps on fixed observations, computed by hand from its
documented law (module docstrings; thesis eq. 3.4-3.24, 4.18-4.24, 6.22-6.34) and from the design
matrices it exposes, with the design itself redone here independently where it is a closed form
(discrete LQR by the Riccati equation, internal-model discretisation, the eq. 6.34 Diophantine).
"""

import math

import gymnasium as gym
import numpy as np
import numpy.polynomial.polynomial as npoly
import pytest
import scipy.linalg

from baselines import make_controller

T = 1 / 128  # default control period at 8 Hz


def _f32(x):
    return float(np.float32(x))


# ----- zero -----------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_zero_controller_acts_zero(env_id):
    ctrl = make_controller("zero", gym.make(env_id))
    for obs in (np.zeros(5), np.array([3.0, -1.0, 4.0, 0.5, 0.5])):
        a = ctrl.act(obs)
        assert a.shape == (1,) and a.dtype == np.float32 and a[0] == 0.0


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


# ----- adaptive dive (ch. 6) ------------------------------------------------------------------
def diophantine_by_hand(a, b, f_star_desc):
    """C(z) (z - 1) P(z) + D(z) N(z) = F*(z); C monic degree 3, D degree 4 (eq. 6.23-6.27).
    a, b ascending; returns c (c0, c1, c2), d (d0..d4)."""
    P = np.r_[a, 1.0]  # ascending, monic
    QP = npoly.polymul([-1.0, 1.0], P)  # (z - 1) P, degree 5
    F = np.asarray(f_star_desc, dtype=float)[::-1]  # ascending, degree 8
    cols = []
    for i in range(3):
        cols.append(np.pad(npoly.polymul(np.eye(i + 1)[i], QP), (0, 9))[:9])
    for j in range(5):
        cols.append(np.pad(npoly.polymul(np.eye(j + 1)[j], b), (0, 9))[:9])
    M = np.column_stack(cols)  # 9 x 8: rows z^0 .. z^8
    rhs = F - np.pad(npoly.polymul([0, 0, 0, 1.0], QP), (0, 9))[:9]  # the z^3 of C is known
    x, *_ = np.linalg.lstsq(M, rhs, rcond=None)
    assert np.allclose(M @ x, rhs, atol=1e-9 * np.max(np.abs(rhs)))  # exact: the z^8 row is 1 = 1
    return x[:3], x[3:]


def test_adaptive_dive_first_instants_follow_eq_6_31():
    env = gym.make("BAUVDive-v0", fin_set="sec6.4")
    ctrl = make_controller("adaptive-dive", env)
    # theta_p(0): 1.2 x the nominal b_0..b_3 and d*, the a-part as nominal ("fin" scope, the default)
    np.testing.assert_allclose(ctrl.theta0[[0, 1, 2, 3, 8]], 1.2 * ctrl.theta_star[[0, 1, 2, 3, 8]], rtol=1e-15)
    np.testing.assert_array_equal(ctrl.theta0[4:8], ctrl.theta_star[4:8])
    # Lambda(z) = z^4: a = -theta[4:8], b = theta[0:4]
    a, b = -ctrl.theta0[4:8], ctrl.theta0[:4]
    c, d = diophantine_by_hand(a, b, ctrl.f_star)
    np.testing.assert_allclose(ctrl.initial_stabilizer.c, c, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(ctrl.initial_stabilizer.d, d, rtol=1e-7, atol=1e-10)
    # Psi_mu(z) = z^4 (mu = 0): l = (c0, c1 - c0, c2 - c1, 1 - c2), d_a = (d0..d3); w filters shift in
    # the instant's beta and error (eq. 6.32). beta_k = l . w_beta + d_a . w_error + d4 e_k.
    depth = [0.0, 0.01, 0.03]
    ref = [0.02, 0.05, 0.09]
    e = [r - z for r, z in zip(ref, depth)]
    b0 = d[4] * e[0]
    b1 = (1 - c[2]) * b0 + d[3] * e[0] + d[4] * e[1]
    b2 = (c[2] - c[1]) * b0 + (1 - c[2]) * b1 + d[2] * e[0] + d[3] * e[1] + d[4] * e[2]
    expected = [b0, b1, b2]
    for k in range(3):
        obs = np.array([depth[k], ref[k], depth[k] - ref[k], 0.0, 1.0])
        first = ctrl.act(obs)[0]
        assert first == pytest.approx(_f32(expected[k]), rel=1e-6), k
        assert abs(expected[k]) < ctrl.max_bias_angle  # not clipped: the law itself is checked
        for _ in range(15):  # held over the fin period (16 steps at 128 Hz), whatever is observed
            assert ctrl.act(obs + 0.5)[0] == first
