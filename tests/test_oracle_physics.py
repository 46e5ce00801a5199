"""Oracles for the plant: eq. 2.3 / 2.9 / 2.10 right-hand sides, the eq. 2.7 Fourier fin sum,
and the references (G_c of sec. 3.3, the sec. 6.4 commands), each against values worked out here
from the thesis formulas (S. Ramasamy, MSc thesis, UNLV 2009), not from the library's code path.
"""

import dataclasses
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
import scipy.integrate

from bauv_gym.dynamics import dive_derivatives, yaw_derivatives
from bauv_gym.fins import fin_load, fin_load_table, fourier_basis, net_fin_load
from bauv_gym.params import (
    FINS_SEC_3_3,
    FINS_SEC_6_4,
    DiveHull,
    DivePlant,
    Environment,
    YawHull,
    YawPlant,
    dive_coefficients,
    yaw_coefficients,
)
from bauv_gym.references import CommandFilter, Reference, exponential_step, filtered_step, sinusoidal

from test_oracle_params import SEC_3_3_FINS, SEC_6_4_FINS

RHO, G = 1000.0, 9.81  # docs/model.md reading 10 (not printed in the thesis)


def solve2(a11, a12, a21, a22, b1, b2):
    """Cramer's rule for [[a11, a12], [a21, a22]] (x1, x2) = (b1, b2)."""
    det = a11 * a22 - a12 * a21
    return (b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det


# ----- dive plane, eq. 2.3 --------------------------------------------------------------------
# A hull with nonzero x_G, z_G, x_B, z_B so that every term of eq. 2.3 is exercised (the thesis
# hull has x_G = 0 and z_G = 5.8e-9 m, which would hide the cg terms).
ODD_DIVE_HULL = dataclasses.replace(DiveHull(), x_g=0.03, z_g=0.02, x_b=-0.01, z_b=0.005)


def dive_rhs_by_hand(hull, U, d_cg, x, f, m, f_dist=0.0, m_dist=0.0, current=0.0):
    """Eq. 2.3 written out: the two dynamic rows moved into M [w_dot, q_dot] = rhs and solved.

    Heave: m(w_dot - U q - z_G q^2 - x_G q_dot) = Z_qdot q_dot + Z_wdot w_dot + Z_q U q + Z_w U w + f_pd
    Pitch: I_y q_dot + m z_G w q - m x_G (w_dot - U q)
             = M_qdot q_dot + M_wdot w_dot + M_q U q + M_w U w - x_GB W cos th - z_GB W sin th + m_pd
    with 0.5 rho l^k factors (l^4 Z'_qdot, l^3 Z'_wdot, l^3 Z'_q, l^2 Z'_w, l^5 M'_qdot, l^4 M'_wdot,
    l^4 M'_q, l^3 M'_w), W = m g, and the net fin load f_pd = -2 f, m_pd = 2 (d_cg f + m) (sec. 2.2).
    Realism layer (docs/model.md): f_dist / m_dist add to f_pd / m_pd, and a vertical current V_c
    replaces w by w_r = w - V_c cos(theta) in the two damping terms Z_w U w and M_w U w only.
    """
    w, q, z, th = x
    l, mass = hull.length, hull.mass
    k = 0.5 * RHO
    Zqd, Zwd = k * l**4 * hull.zp_qdot, k * l**3 * hull.zp_wdot
    Zq, Zw = k * l**3 * hull.zp_q, k * l**2 * hull.zp_w
    Mqd, Mwd = k * l**5 * hull.mp_qdot, k * l**4 * hull.mp_wdot
    Mq, Mw = k * l**4 * hull.mp_q, k * l**3 * hull.mp_w
    W = mass * G
    f_pd, m_pd = -2.0 * f, 2.0 * (d_cg * f + m)
    a11, a12 = mass - Zwd, -mass * hull.x_g - Zqd
    a21, a22 = -mass * hull.x_g - Mwd, hull.inertia_y - Mqd
    w_r = w - current * math.cos(th)
    b1 = mass * U * q + mass * hull.z_g * q**2 + Zq * U * q + Zw * U * w_r + f_pd + f_dist
    b2 = (-mass * hull.z_g * w * q - mass * hull.x_g * U * q + Mq * U * q + Mw * U * w_r
          - (hull.x_g - hull.x_b) * W * math.cos(th) - (hull.z_g - hull.z_b) * W * math.sin(th) + m_pd + m_dist)
    w_dot, q_dot = solve2(a11, a12, a21, a22, b1, b2)
    z_dot = -U * math.sin(th) + w * math.cos(th)
    return np.array([w_dot, q_dot, z_dot, q])


@pytest.mark.parametrize("hull", [DiveHull(), ODD_DIVE_HULL], ids=["thesis hull", "hull with cg offsets"])
@pytest.mark.parametrize("x, f, m", [
    ((0.1, -0.2, 1.0, 0.3), 5.0, 0.1),
    ((-0.3, 0.4, -2.0, -0.6), -30.0, -0.25),
])
def test_dive_rhs_matches_eq_2_3_worked_by_hand(hull, x, f, m):
    plant = DivePlant(hull=hull, d_cg=0.15, env=Environment(rho=RHO, g=G, forward_speed=0.8))
    expected = dive_rhs_by_hand(hull, 0.8, 0.15, x, f, m)
    got = dive_derivatives(np.array(x, dtype=float), f, m, dive_coefficients(plant))
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("hull", [DiveHull(), ODD_DIVE_HULL], ids=["thesis hull", "hull with cg offsets"])
@pytest.mark.parametrize("x, f, m, f_dist, m_dist, current", [
    ((0.1, -0.2, 1.0, 0.3), 5.0, 0.1, 3.0, -0.7, 0.25),
    ((-0.3, 0.4, -2.0, -0.6), -30.0, -0.25, -8.0, 1.5, -0.4),
])
def test_dive_rhs_with_disturbance_and_current_matches_the_hand_worked_case(hull, x, f, m, f_dist, m_dist, current):
    """The realism inputs of eq. 2.3: disturbance force / moment and a vertical current, each nonzero."""
    plant = DivePlant(hull=hull, d_cg=0.15, env=Environment(rho=RHO, g=G, forward_speed=0.8))
    expected = dive_rhs_by_hand(hull, 0.8, 0.15, x, f, m, f_dist, m_dist, current)
    got = dive_derivatives(np.array(x, dtype=float), f, m, dive_coefficients(plant), f_dist, m_dist, current)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-14)
    # and each input moves the result on its own (none of them is dropped or ignored)
    bare = dive_rhs_by_hand(hull, 0.8, 0.15, x, f, m)
    assert np.all(np.abs(got[:2] - bare[:2]) > 1e-6)


def test_dive_vehicle_drifting_with_the_current_feels_no_heave_damping():
    """theta = q = 0, w = V_c = 0.2 m/s: w_r = 0, so the accelerations are those of a vehicle at rest
    (only the restoring moment acts), while z_dot = w = 0.2 m/s (w is the velocity over ground)."""
    c = dive_coefficients(DivePlant())
    drifting = dive_derivatives(np.array([0.2, 0.0, 0.0, 0.0]), 0.0, 0.0, c, 0.0, 0.0, 0.2)
    at_rest = dive_derivatives(np.zeros(4), 0.0, 0.0, c)
    np.testing.assert_allclose(drifting[:2], at_rest[:2], rtol=1e-12, atol=1e-15)
    assert drifting[2] == pytest.approx(0.2, abs=1e-15) and drifting[3] == 0.0
    # with d_cg = 0, a disturbance force F (down) is a fin force -F / 2 (f_pd = -2 f, no lever moment)
    c0 = dive_coefficients(DivePlant(d_cg=0.0))
    np.testing.assert_allclose(dive_derivatives(np.zeros(4), 0.0, 0.0, c0, 4.0, 0.0, 0.0),
                               dive_derivatives(np.zeros(4), -2.0, 0.0, c0), rtol=1e-12, atol=1e-15)
    # and a disturbance moment M the same as a fin moment M / 2
    np.testing.assert_allclose(dive_derivatives(np.zeros(4), 0.0, 0.0, c0, 0.0, 0.6, 0.0),
                               dive_derivatives(np.zeros(4), 0.0, 0.3, c0), rtol=1e-12, atol=1e-15)


def test_dive_rhs_one_case_with_printed_numbers():
    """The thesis hull at w = 0.1, q = theta = 0, one fin pushing f = 10 N, m = 0: numbers typed out."""
    k = 500.0
    l = 1.282
    Zwd, Zqd, Zw = k * l**3 * -0.825e-5, k * l**4 * -0.825e-5, k * l**2 * -0.738e-2
    Mwd, Mqd, Mw = k * l**4 * -0.825e-5, k * l**5 * -0.16e-3, k * l**3 * 0.314e-2
    # rows: (4.1548 - Zwd) w_dot - Zqd q_dot = Zw 0.8 0.1 - 20;  -Mwd w_dot + (0.5732 - Mqd) q_dot = Mw 0.8 0.1 + 2 (0.15 10)
    w_dot, q_dot = solve2(4.1548 - Zwd, -Zqd, -Mwd, 0.5732 - Mqd, Zw * 0.08 - 20.0, Mw * 0.08 + 3.0)
    got = dive_derivatives(np.array([0.1, 0.0, 0.0, 0.0]), 10.0, 0.0, dive_coefficients(DivePlant()))
    np.testing.assert_allclose(got, [w_dot, q_dot, 0.1, 0.0], rtol=1e-12)
    assert w_dot < 0 and q_dot > 0  # f_pd = -2 f pushes up (z down positive) and pitches the nose up


# ----- yaw plane, eq. 2.9 / 2.10 ----------------------------------------------------------------
ODD_YAW_HULL = dataclasses.replace(YawHull(), y_g=0.02)  # exercises the Y_G terms (thesis: Y_G = 0)


def yaw_rhs_by_hand(hull, U, d_cg, x, f, m, f_dist=0.0, m_dist=0.0, current=0.0):
    """Eq. 2.9 / 2.10 written out.

    Sway: m(v_dot + U r + X_G r_dot - Y_G r^2) = Y_rdot r_dot + Y_vdot v_dot + Y_r U r + Y_v U v + f_py
    Yaw:  I_z r_dot + m(X_G v_dot + X_G U r + Y_G v r) = N_rdot r_dot + N_vdot v_dot + N_r U r + N_v U v + m_py
    X_dot = U cos psi - v sin psi, Y_dot = U sin psi + v cos psi; f_py = -2 f, m_py = 2 (d_cg f + m) (sec. 2.4).
    Realism layer: f_dist / m_dist add to f_py / m_py, and a current V_c along earth Y replaces v by
    v_r = v - V_c cos(psi) in Y_v U v and N_v U v only (the kinematics keep v, the velocity over ground).
    """
    v, r, psi, X, Y = x
    mass = hull.mass
    f_py, m_py = -2.0 * f, 2.0 * (d_cg * f + m)
    a11, a12 = mass - hull.y_vdot, mass * hull.x_g - hull.y_rdot
    a21, a22 = mass * hull.x_g - hull.n_vdot, hull.inertia_z - hull.n_rdot
    v_r = v - current * math.cos(psi)
    b1 = -mass * U * r + mass * hull.y_g * r**2 + hull.y_r * U * r + hull.y_v * U * v_r + f_py + f_dist
    b2 = -mass * hull.x_g * U * r - mass * hull.y_g * v * r + hull.n_r * U * r + hull.n_v * U * v_r + m_py + m_dist
    v_dot, r_dot = solve2(a11, a12, a21, a22, b1, b2)
    return np.array([v_dot, r_dot, r, U * math.cos(psi) - v * math.sin(psi), U * math.sin(psi) + v * math.cos(psi)])


@pytest.mark.parametrize("hull", [YawHull(), ODD_YAW_HULL], ids=["thesis hull", "hull with Y_G"])
@pytest.mark.parametrize("x, f, m", [
    ((0.05, 0.1, 0.4, 3.0, -1.0), 12.0, 0.2),
    ((-0.2, -0.3, -2.5, 0.0, 7.0), -40.0, -0.4),
])
def test_yaw_rhs_matches_eq_2_9_2_10_worked_by_hand(hull, x, f, m):
    plant = YawPlant(hull=hull, d_cg=0.02, env=Environment(forward_speed=0.8))
    expected = yaw_rhs_by_hand(hull, 0.8, 0.02, x, f, m)
    got = yaw_derivatives(np.array(x, dtype=float), f, m, yaw_coefficients(plant))
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("hull", [YawHull(), ODD_YAW_HULL], ids=["thesis hull", "hull with Y_G"])
@pytest.mark.parametrize("x, f, m, f_dist, m_dist, current", [
    ((0.05, 0.1, 0.4, 3.0, -1.0), 12.0, 0.2, 2.5, -0.3, 0.3),
    ((-0.2, -0.3, -2.5, 0.0, 7.0), -40.0, -0.4, -6.0, 0.8, -0.5),
])
def test_yaw_rhs_with_disturbance_and_current_matches_the_hand_worked_case(hull, x, f, m, f_dist, m_dist, current):
    """The realism inputs of eq. 2.9: disturbance force / moment and a current along earth Y."""
    plant = YawPlant(hull=hull, d_cg=0.02, env=Environment(forward_speed=0.8))
    expected = yaw_rhs_by_hand(hull, 0.8, 0.02, x, f, m, f_dist, m_dist, current)
    got = yaw_derivatives(np.array(x, dtype=float), f, m, yaw_coefficients(plant), f_dist, m_dist, current)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-14)
    bare = yaw_rhs_by_hand(hull, 0.8, 0.02, x, f, m)
    assert np.all(np.abs(got[:2] - bare[:2]) > 1e-6)
    np.testing.assert_allclose(got[2:], bare[2:], rtol=1e-15)  # psi_dot, X_dot, Y_dot use v over ground


def test_derivatives_defaults_are_the_thesis_world_and_the_docstrings_name_the_equations():
    """dive_derivatives / yaw_derivatives without the realism arguments: no disturbance, no current."""
    cd, cy = dive_coefficients(DivePlant()), yaw_coefficients(YawPlant())
    xd, xy = np.array([0.1, -0.2, 1.0, 0.3]), np.array([0.05, 0.1, 0.4, 3.0, -1.0])
    np.testing.assert_array_equal(dive_derivatives(xd, 5.0, 0.1, cd), dive_derivatives(xd, 5.0, 0.1, cd, 0.0, 0.0, 0.0))
    np.testing.assert_array_equal(yaw_derivatives(xy, 5.0, 0.1, cy), yaw_derivatives(xy, 5.0, 0.1, cy, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(dive_derivatives(xd, 5.0, 0.1, cd), dive_rhs_by_hand(DiveHull(), 0.8, 0.15, xd, 5.0, 0.1),
                               rtol=1e-12, atol=1e-14)
    assert "eq. 2.3" in dive_derivatives.__doc__ and "eq. 2.9, 2.10" in yaw_derivatives.__doc__  # help() text


def test_yaw_rhs_one_case_with_printed_numbers():
    """App. I.2 hull at rest, psi = 0, one fin with f = 10 N, m = 0.1 N m: typed-out 2x2 solve."""
    # (18.826 + 5.6198) v_dot + (18.826 (-0.012) + 0.3781) r_dot = -20
    # (18.826 (-0.012) + 0.8967) v_dot + (1.77 + 0.3781) r_dot = 2 (0.02 10 + 0.1) = 0.6
    v_dot, r_dot = solve2(24.4458, -0.225912 + 0.3781, -0.225912 + 0.8967, 2.1481, -20.0, 0.6)
    got = yaw_derivatives(np.zeros(5), 10.0, 0.1, yaw_coefficients(YawPlant()))
    np.testing.assert_allclose(got, [v_dot, r_dot, 0.0, 0.8, 0.0], rtol=1e-12, atol=1e-15)


def _kinematics_only(c):
    """yaw_derivatives with the dynamic rows frozen: v and r stay constant, psi, X, Y move (eq. 2.10)."""

    def rhs(t, x):
        out = np.array(yaw_derivatives(np.asarray(x, dtype=float), 0.0, 0.0, c), dtype=float)
        out[0] = out[1] = 0.0
        return out

    return rhs


@pytest.mark.parametrize("v", [0.0, 0.15])
def test_constant_yaw_rate_drives_a_circle_of_radius_speed_over_rate(v):
    """psi = r t; X = (U sin rt + v (cos rt - 1)) / r, Y = (U (1 - cos rt) + v sin rt) / r:
    a circle of radius sqrt(U^2 + v^2) / r (U / r for v = 0) about (-v / r, U / r)."""
    U, r = 0.8, 0.2
    c = yaw_coefficients(YawPlant())
    t = np.linspace(0.0, 2 * math.pi / r, 41)
    sol = scipy.integrate.solve_ivp(_kinematics_only(c), (0, t[-1]), [v, r, 0.0, 0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-12)
    psi, X, Y = sol.y[2], sol.y[3], sol.y[4]
    np.testing.assert_allclose(psi, r * t, atol=1e-8)
    np.testing.assert_allclose(X, (U * np.sin(r * t) + v * (np.cos(r * t) - 1)) / r, atol=1e-7)
    np.testing.assert_allclose(Y, (U * (1 - np.cos(r * t)) + v * np.sin(r * t)) / r, atol=1e-7)
    radius = np.hypot(X + v / r, Y - U / r)
    np.testing.assert_allclose(radius, math.hypot(U, v) / r, atol=1e-7)
    # turning to port (r > 0, psi growing) moves the vehicle to +Y: after 2 s, Y = (0.8 (1 - cos 0.4) + v sin 0.4) / 0.2
    two = scipy.integrate.solve_ivp(_kinematics_only(c), (0, 2.0), [v, r, 0.0, 0.0, 0.0], rtol=1e-11, atol=1e-12).y[:, -1]
    assert two[4] == pytest.approx((0.8 * (1 - math.cos(0.4)) + v * math.sin(0.4)) / 0.2, abs=1e-8)


def _fin_by_hand(thesis, beta, t, omega=2 * math.pi * 8.0):
    """Eq. 2.7 with eq. 2.6 written out: one fin's (f, m) at time t from the typed-in vectors."""
    phi = [1.0]
    for n in range(1, 5):
        phi += [math.sin(n * omega * t), math.cos(n * omega * t)]
    return _series(thesis["f_a"], thesis["f_b"], beta, phi), _series(thesis["m_a"], thesis["m_b"], beta, phi)


@pytest.mark.parametrize("env_id, rhs, hull, d_cg, x0", [
    ("BAUVDive-v0", dive_rhs_by_hand, DiveHull(), 0.15, [0.0, 0.0, 0.0, 0.0]),
    ("BAUVYaw-v0", yaw_rhs_by_hand, YawHull(), 0.02, [0.0, 0.0, 0.0, 0.0, 0.0]),
    ("BAUVYaw-v0", yaw_rhs_by_hand, YawHull(), 0.02, [0.1, 0.2, 0.5, 1.0, -2.0]),
])
@pytest.mark.parametrize("beta", [0.0, 0.2])
def test_env_two_seconds_match_an_independent_simulation(env_id, rhs, hull, d_cg, x0, beta):
    """The env's state after 2 s (beta held) against solve_ivp of the hand-written right-hand side
    with the hand-written fin series: nothing of the library's physics is shared."""
    env = gym.make(env_id).unwrapped
    env.reset(seed=0, options={"fin_scale": 1.0, "initial_state": x0})
    for _ in range(256):
        env.step(np.array([beta], dtype=np.float32))
    assert env.time == pytest.approx(2.0)
    beta32 = float(np.float32(beta))

    def f(t, x):
        force, moment = _fin_by_hand(SEC_3_3_FINS, beta32, t)
        return rhs(hull, 0.8, d_cg, x, force, moment)

    sol = scipy.integrate.solve_ivp(f, (0.0, 2.0), x0, method="DOP853", rtol=1e-11, atol=1e-12, max_step=1 / 256)
    np.testing.assert_allclose(env.state, sol.y[:, -1], rtol=0, atol=1e-6)  # the env's documented RK4 accuracy


# ----- fins, eq. 2.6 / 2.7 ------------------------------------------------------------------------
S3 = math.sqrt(3.0) / 2.0
# w_f t = pi / 6 (f = 8 Hz, t = 1/96 s): sin/cos of n pi / 6 for n = 1..4
PHI_AT_PI_6 = (1.0, 0.5, S3, S3, 0.5, 1.0, 0.0, S3, -0.5)


def _series(vec_a, vec_b, beta, phi=PHI_AT_PI_6):
    return sum(p * (a + beta * b) for p, a, b in zip(phi, vec_a, vec_b))


def test_fourier_basis_is_eq_2_6():
    np.testing.assert_allclose(fourier_basis(16 * math.pi, 1 / 96), PHI_AT_PI_6, atol=1e-15)


@pytest.mark.parametrize("fins, thesis", [(FINS_SEC_3_3, SEC_3_3_FINS), (FINS_SEC_6_4, SEC_6_4_FINS)], ids=["sec3.3", "sec6.4"])
@pytest.mark.parametrize("beta", [0.0, 0.3, -0.5])
def test_fin_force_and_moment_are_the_eq_2_7_fourier_sum(fins, thesis, beta):
    row = fin_load_table(fins, 2 * math.pi * 8.0, 1 / 96)
    force, moment = fin_load(row, beta)
    assert force == pytest.approx(_series(thesis["f_a"], thesis["f_b"], beta), rel=1e-12, abs=1e-12)
    assert moment == pytest.approx(_series(thesis["m_a"], thesis["m_b"], beta), rel=1e-12, abs=1e-12)


def test_fin_force_sec_3_3_typed_out_at_t_0_and_pi_6():
    # t = 0: phi = (1, 0, 1, 0, 1, 0, 1, 0, 1); beta = 0.2 rad
    f_a_cos = 0 - 43.6632 + 0.6215 - 10.1777 + 0.6992
    f_b_cos = 68.9975 - 16.4704 - 19.5864 - 2.2257 + 4.8966
    force, _ = fin_load(fin_load_table(FINS_SEC_3_3, 16 * math.pi, 0.0), 0.2)
    assert force == pytest.approx(f_a_cos + 0.2 * f_b_cos, rel=1e-12)
    # t = 1/96 s at 8 Hz, beta = 0: the f_a entries weighted by PHI_AT_PI_6, written out
    by_hand = (-40.0893 * 0.5 - 43.6632 * S3 - 0.3885 * S3 + 0.6215 * 0.5 + 6.2154 * 1.0
               - 10.1777 * 0.0 - 0.1554 * S3 + 0.6992 * -0.5)
    force, _ = fin_load(fin_load_table(FINS_SEC_3_3, 16 * math.pi, 1 / 96), 0.0)
    assert force == pytest.approx(by_hand, rel=1e-12)


def test_net_fin_load_of_both_fins():
    f_p, m_p = net_fin_load(7.0, 0.3, 0.15)  # sec. 2.2: f_pd = -2 f, m_pd = 2 (d_cg f + m)
    assert f_p == -14.0 and m_p == pytest.approx(2 * (0.15 * 7.0 + 0.3), rel=1e-15)


@pytest.mark.parametrize("env_id, d_cg", [("BAUVDive-v0", 0.15), ("BAUVYaw-v0", 0.02)])
def test_env_reports_the_net_fin_load_of_the_printed_coefficients(env_id, d_cg):
    """At reset (t = 0, beta = 0): f = sum of the cosine entries of f_a; info holds f_p, m_p."""
    env = gym.make(env_id)
    _, info = env.reset(seed=0, options={"fin_scale": 1.0})
    f = 0 - 43.6632 + 0.6215 - 10.1777 + 0.6992
    m = 0 + 0.4895 - 0.0054 - 0.0925 - 0.0054
    assert info["fin_force"] == pytest.approx(-2 * f, rel=1e-12)
    assert info["fin_moment"] == pytest.approx(2 * (d_cg * f + m), rel=1e-12)


# ----- references -------------------------------------------------------------------------------
def g_c_step_closed_form(t, omega=4.95, zeta=0.707, l1=0.14, l2=3.5):
    """Step response of G_c(s) = l1 l2 w^2 / ((s + l1)(s + l2)(s^2 + 2 zeta w s + w^2)) (sec. 3.3, unit
    DC gain): 1 + A e^(-l1 t) + B e^(-l2 t) + 2 Re(C e^(p t)), residues of G_c(s) / s at its poles."""
    t = np.asarray(t, dtype=float)
    k = l1 * l2 * omega**2
    quad = lambda s: s * s + 2 * zeta * omega * s + omega**2  # noqa: E731
    A = k / ((-l1) * (l2 - l1) * quad(-l1))
    B = k / ((-l2) * (l1 - l2) * quad(-l2))
    p = complex(-zeta * omega, omega * math.sqrt(1 - zeta**2))
    C = k / (p * (p + l1) * (p + l2) * (p - p.conjugate()))
    return 1 + A * np.exp(-l1 * t) + B * np.exp(-l2 * t) + 2 * np.real(C * np.exp(p * t))


def test_closed_form_itself_starts_at_rest_and_ends_at_one():
    # G_c has relative degree 4: y(0) = y'(0) = y''(0) = 0 (self-check of the oracle); y(inf) = 1
    h = 1e-4
    y = g_c_step_closed_form([0.0, h, 2 * h])
    assert abs(y[0]) < 1e-12 and abs(y[1]) < 1e-10 and abs(y[2]) < 1e-9
    assert g_c_step_closed_form(400.0) == pytest.approx(1.0, abs=1e-12)


def test_command_filter_defaults_are_sec_3_3():
    cf = CommandFilter()
    assert (cf.omega_nc, cf.zeta, cf.lambda_c1, cf.lambda_c2) == (4.95, 0.707, 0.14, 3.5)


def test_g_c_step_response_matches_closed_form():
    t = np.concatenate([np.linspace(0, 3, 61), np.linspace(3.5, 60, 114)])
    expected = g_c_step_closed_form(t)
    np.testing.assert_allclose(filtered_step(t, *CommandFilter().step_response_terms()), expected, atol=1e-12)
    np.testing.assert_allclose(Reference("filter")(t, 2.5), 2.5 * expected, atol=1e-11)
    # a few landmarks: the slow pole 0.14 dominates; 95 % at about 21.9 s
    assert 0.0 < g_c_step_closed_form(1.0) < 0.2 and g_c_step_closed_form(60.0) > 0.999


def test_env_reference_is_target_times_g_c_step():
    env = gym.make("BAUVDive-v0").unwrapped
    _, info = env.reset(seed=0, options={"target": -1.5})
    refs = [info["reference"]]
    for _ in range(200):
        refs.append(env.step(np.zeros(1, dtype=np.float32))[4]["reference"])
    t = np.arange(201) * env.control_period
    np.testing.assert_allclose(refs, -1.5 * g_c_step_closed_form(t), atol=1e-12)


def test_sec_6_4_references_are_their_formulas():
    """Case I: z* (1 - exp(-0.09 t)); case II: z* (1 - exp(-0.09 t)) sin(0.5 t) (docs/model.md reading 17)."""
    for t in (0.0, 1.0, 7.3, 33.0, 60.0):
        assert exponential_step(t) == pytest.approx(1 - math.exp(-0.09 * t), abs=1e-15)
        assert sinusoidal(t) == pytest.approx((1 - math.exp(-0.09 * t)) * math.sin(0.5 * t), abs=1e-15)
        assert Reference("exponential")(t, 2.0) == pytest.approx(2.0 * (1 - math.exp(-0.09 * t)), abs=1e-15)
        assert Reference("sinusoidal")(t, 2.0) == pytest.approx(2.0 * (1 - math.exp(-0.09 * t)) * math.sin(0.5 * t), abs=1e-15)
    # "reaches the target depth in about 35 secs": 1 - exp(-0.09 * 33.3) = 0.95
    assert exponential_step(33.3) == pytest.approx(0.95, abs=1e-3)
    env = gym.make("BAUVDive-v0", fin_set="sec6.4", reference="sinusoidal").unwrapped
    with warnings.catch_warnings():  # the env may warn that 2 m of case II outruns U; the formula is what is checked
        warnings.simplefilter("ignore", UserWarning)
        env.reset(seed=0, options={"target": 2.0})
    for _ in range(100):
        info = env.step(np.zeros(1, dtype=np.float32))[4]
    assert info["reference"] == pytest.approx(2.0 * (1 - math.exp(-0.09 * info["time"])) * math.sin(0.5 * info["time"]), abs=1e-12)


def test_rk4_control_step_from_an_integer_state_is_not_truncated():
    """A state typed as integers ([0, 0, 1, 0]: 1 m deep, at rest) is integrated as floats: one
    control step (2 RK4 sub-steps of 1/512 s, beta = 0.2 held) gives the same floats as from
    [0.0, 0.0, 1.0, 0.0], and w moves off zero by a fraction of a m/s (an int array would hold 0)."""
    from bauv_gym.integrate import held_inputs, rk4_control_step

    plant = DivePlant()
    h = 1.0 / 512
    table = fin_load_table(plant.fins, plant.fin_omega, np.arange(5) * h / 2)
    c = dive_coefficients(plant)
    from_ints = rk4_control_step(dive_derivatives, [0, 0, 1, 0], held_inputs(0.2, 5), table, h, c)
    from_floats = rk4_control_step(dive_derivatives, [0.0, 0.0, 1.0, 0.0], held_inputs(0.2, 5), table, h, c)
    assert from_ints.dtype == np.float64
    np.testing.assert_array_equal(from_ints, from_floats)
    assert 0.0 < abs(from_ints[0]) < 0.1 and from_ints[2] != 1.0
