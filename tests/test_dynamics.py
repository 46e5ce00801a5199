"""bauv_gym.dynamics: the eq. 2.3 / 2.9 / 2.10 right-hand sides against values worked out here from the thesis formulas
(S. Ramasamy, MSc thesis, UNLV 2009), not from the library's code path."""

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
import scipy.integrate

from bauv_gym.dynamics import dive_derivatives, yaw_derivatives
from bauv_gym.params import DiveHull, DivePlant, Environment, YawHull, YawPlant, dive_coefficients, yaw_coefficients

from helpers import G, RHO, SEC_3_3_FINS, _fin_by_hand, dive_rhs_by_hand, solve2


# ----- dive plane, eq. 2.3 --------------------------------------------------------------------
# A hull with nonzero x_G, z_G, x_B, z_B so that every term of eq. 2.3 is exercised (the thesis
# hull has x_G = 0 and z_G = 5.8e-9 m, which would hide the cg terms).
ODD_DIVE_HULL = dataclasses.replace(DiveHull(), x_g=0.03, z_g=0.02, x_b=-0.01, z_b=0.005)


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


def _kinematics_only(c):
    """yaw_derivatives with the dynamic rows frozen: v and r stay constant, psi, X, Y move (eq. 2.10)."""

    def rhs(t, x):
        out = np.array(yaw_derivatives(np.asarray(x, dtype=float), 0.0, 0.0, c), dtype=float)
        out[0] = out[1] = 0.0
        return out

    return rhs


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
