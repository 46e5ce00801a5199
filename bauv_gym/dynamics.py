"""Nonlinear equations of motion: pure functions of (state, fin load, coefficients).

States carry their components on axis 0, so one function serves one vehicle
(shape (n,), or a tuple of n numbers) or N vehicles (shape (n, N), or a tuple of n
rows). `dive_rates` / `yaw_rates` return the derivatives as a tuple of components,
so that compiled code keeps them in registers (numba inlines them per vehicle, no
buffer, bauv_gym.accel); `*_derivatives` return a new array:
  dive (eq. 2.3):       x = (w, q, z, theta)       [m/s, rad/s, m, rad]
  yaw  (eq. 2.9, 2.10): x = (v, r, psi, X, Y)      [m/s, rad/s, rad, m, m]
"""

from __future__ import annotations

import numpy as np

from .fins import net_fin_load
from .params import DiveCoefficients, YawCoefficients

DIVE_STATE_NAMES = ("w", "q", "z", "theta")
YAW_STATE_NAMES = ("v", "r", "psi", "X", "Y")


def dive_rates(x, fin_force, fin_moment, c: DiveCoefficients, disturbance_force, disturbance_moment, current) -> tuple:
    """Eq. 2.3 solved for (w_dot, q_dot, z_dot, theta_dot), returned as a tuple; u = U constant.

    Heave: m(w_dot - U q - z_G q^2 - x_G q_dot) = Z_qdot q_dot + Z_wdot w_dot + Z_q U q + Z_w U w + f_p
    Pitch: I_y q_dot + m z_G w q - m x_G (w_dot - U q)
             = M_qdot q_dot + M_wdot w_dot + M_q U q + M_w U w - x_GB W cos th - z_GB W sin th + m_p
    (the thesis prints "z_G q_dot^2"; the Gertler-Hagen term is z_G q^2, docs/model.md).

    Realism layer (all zero in the thesis): a disturbance force and moment add to f_p and m_p, and a
    vertical water current V_c (earth frame, m/s, positive down) enters the damping terms through
    the relative heave velocity w_r = w - V_c cos(theta) (Fossen's relative-velocity formulation;
    w stays the velocity over ground, so the kinematics are unchanged; docs/model.md).
    """
    w, q, theta = x[0], x[1], x[3]
    u = c.speed
    f_p, m_p = net_fin_load(fin_force, fin_moment, c.d_cg)
    sin_t, cos_t = np.sin(theta), np.cos(theta)
    w_r = w - current * cos_t
    heave = c.mass * u * q + c.mass * c.z_g * q * q + c.z_q * u * q + c.z_w * u * w_r + f_p + disturbance_force
    pitch = (
        -c.mass * c.z_g * w * q
        - c.mass * c.x_g * u * q
        + c.m_q * u * q
        + c.m_w * u * w_r
        - c.x_gb_weight * cos_t
        - c.z_gb_weight * sin_t
        + m_p
        + disturbance_moment
    )
    # eq. 2.3 solved for the accelerations; then the depth kinematics and theta_dot = q
    return c.inv11 * heave + c.inv12 * pitch, c.inv21 * heave + c.inv22 * pitch, -u * sin_t + w * cos_t, q


def yaw_rates(x, fin_force, fin_moment, c: YawCoefficients, disturbance_force, disturbance_moment, current) -> tuple:
    """Eq. 2.9 solved for (v_dot, r_dot), psi_dot = r, and the kinematics eq. 2.10, returned as a tuple.

    Sway: m(v_dot + U r + X_G r_dot - Y_G r^2) = Y_rdot r_dot + Y_vdot v_dot + Y_r U r + Y_v U v + f_p
    Yaw:  I_z r_dot + m(X_G v_dot + X_G U r + Y_G v r) = N_rdot r_dot + N_vdot v_dot + N_r U r + N_v U v + m_p

    Realism layer (all zero in the thesis): a disturbance force and moment add to f_p and m_p, and a
    current V_c along the earth Y axis enters the damping terms through the relative sway velocity
    v_r = v - V_c cos(psi) (as in dive_derivatives).
    """
    v, r, psi = x[0], x[1], x[2]
    u = c.speed
    f_p, m_p = net_fin_load(fin_force, fin_moment, c.d_cg)
    sin_p, cos_p = np.sin(psi), np.cos(psi)
    v_r = v - current * cos_p
    sway = -c.mass * u * r + c.mass * c.y_g * r * r + c.y_r * u * r + c.y_v * u * v_r + f_p + disturbance_force
    yaw = -c.mass * c.x_g * u * r - c.mass * c.y_g * v * r + c.n_r * u * r + c.n_v * u * v_r + m_p + disturbance_moment
    # eq. 2.9 solved for the accelerations, psi_dot = r, then X_dot and Y_dot of eq. 2.10
    return c.inv11 * sway + c.inv12 * yaw, c.inv21 * sway + c.inv22 * yaw, r, u * cos_p - v * sin_p, u * sin_p + v * cos_p


def _returning_new_array(rates, doc: str):
    """`derivatives(x, f, m, c, disturbance_force=0, disturbance_moment=0, current=0) -> x_dot` over `rates`."""

    def derivatives(x: np.ndarray, fin_force, fin_moment, c, disturbance_force=0.0, disturbance_moment=0.0, current=0.0) -> np.ndarray:
        out = np.empty_like(x)
        for i, rate in enumerate(rates(x, fin_force, fin_moment, c, disturbance_force, disturbance_moment, current)):
            out[i] = rate
        return out

    derivatives.__doc__ = doc
    return derivatives


dive_derivatives = _returning_new_array(dive_rates, "x_dot of eq. 2.3 as a new array (see dive_rates).")
yaw_derivatives = _returning_new_array(yaw_rates, "x_dot of eq. 2.9, 2.10 as a new array (see yaw_rates).")
