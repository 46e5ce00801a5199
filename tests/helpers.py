"""Plain helpers shared by several test files (fixtures live in conftest.py): values typed from the thesis and
its formulas worked out by hand (S. Ramasamy, MSc thesis, UNLV 2009), not taken from the library's code path."""

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np


# ----- fin Fourier coefficients, M = 4, order (c0, s1, c1, s2, c2, s3, c3, s4, c4), typed from the thesis -----
# Sec. 3.3 (the same four vectors are printed again in sec. 4.6 and sec. 5.3).
SEC_3_3_FINS = {
    "f_a": (0, -40.0893, -43.6632, -0.3885, 0.6215, 6.2154, -10.1777, -0.1554, 0.6992),
    "f_b": (68.9975, 0.4451, -16.4704, 64.1009, -19.5864, -0.8903, -2.2257, 2.2257, 4.8966),
    "m_a": (0, 0.6037, 0.4895, 0, -0.0054, 0, -0.0925, 0, -0.0054),
    "m_b": (-0.4986, -0.3739, -0.0935, -0.2493, 0.1246, 0.0312, -0.0312, 0.0935, 0),
}
# Sec. 6.4 (chapter 6 dive set).
SEC_6_4_FINS = {
    "f_a": (0, -6.8175, -8.2597, -0.1748, 0.1311, -0.3496, -4.0643, 0, 0),
    "f_b": (74.3671, -11.0173, -26.0410, -38.5607, -21.0331, -3.2551, 2.2535, 5.5087, 2.2535),
    "m_a": (0, 0.0803, 0.1193, 0.0023, 0, 0, -0.0138, 0.0023, 0),
    "m_b": (-0.6178, -0.3681, 0.2235, -0.1840, -0.0263, -0.0526, -0.0131, 0.0131, 0.0263),
}


# ----- the plant by hand -----
RHO, G = 1000.0, 9.81  # docs/model.md reading 10 (not printed in the thesis)


def solve2(a11, a12, a21, a22, b1, b2):
    """Cramer's rule for [[a11, a12], [a21, a22]] (x1, x2) = (b1, b2)."""
    det = a11 * a22 - a12 * a21
    return (b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det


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


def _fin_by_hand(thesis, beta, t, omega=2 * math.pi * 8.0):
    """Eq. 2.7 with eq. 2.6 written out: one fin's (f, m) at time t from the typed-in vectors."""
    phi = [1.0]
    for n in range(1, 5):
        phi += [math.sin(n * omega * t), math.cos(n * omega * t)]
    return _series(thesis["f_a"], thesis["f_b"], beta, phi), _series(thesis["m_a"], thesis["m_b"], beta, phi)


# ----- fins, eq. 2.6 / 2.7 -----
S3 = math.sqrt(3.0) / 2.0
# w_f t = pi / 6 (f = 8 Hz, t = 1/96 s): sin/cos of n pi / 6 for n = 1..4
PHI_AT_PI_6 = (1.0, 0.5, S3, S3, 0.5, 1.0, 0.0, S3, -0.5)


def _series(vec_a, vec_b, beta, phi=PHI_AT_PI_6):
    return sum(p * (a + beta * b) for p, a, b in zip(phi, vec_a, vec_b))


# ----- references -----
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


def _scalar_model(steps=2, a=1.0, b=(1.0, 1.0), d=(0.0, 0.0), T=0.5):
    from baselines._periodic_lq import PeriodicModel

    return PeriodicModel(np.full((steps, 1, 1), a), np.array(b, dtype=float).reshape(steps, 1),
                         np.array(d, dtype=float).reshape(steps, 1), np.array([1.0]), T)


# ----- Markdown tables in the docs -----
def table_cells(row: str) -> list[str]:
    """The cells of one Markdown table row."""
    return [cell.strip() for cell in row.strip().strip("|").split("|")]


def table_after(text: str, anchor: str) -> list[list[str]]:
    """The cells of the first table below the (unique) line part `anchor`, header and rule included."""
    assert text.count(anchor) == 1, anchor
    rows = []
    for line in text.split(anchor, 1)[1].splitlines()[1:]:
        if line.startswith("|"):
            rows.append(table_cells(line))
        elif rows:
            break
    return rows


# ----- interrupting a real command -----
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def live_in_group(pgid: int, wait: float) -> list[int]:
    """The processes of group `pgid` that still run (not zombies awaiting their reaper), after up to `wait` s."""
    deadline = time.monotonic() + wait
    while True:
        live = []
        for name in os.listdir("/proc"):
            try:
                with open(f"/proc/{name}/stat") as stat:
                    fields = stat.read().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":  # fields: state, ppid, pgrp, ...
                live.append(int(name))
        if not live or time.monotonic() > deadline:
            break
        time.sleep(0.2)
    if live:
        os.killpg(pgid, signal.SIGKILL)
    return live


def interrupt(argv: list[str], after: float) -> tuple[int, str, float]:
    """Run `python -m argv` in its own process group, send the group SIGINT after `after` s: (status, stderr, s to stop)."""
    env = dict(os.environ, BAUV_GYM_DISABLE_JIT="1")
    proc = subprocess.Popen([sys.executable, "-m", *argv], cwd=ROOT, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(after)
    assert proc.poll() is None, "the command ended before the signal"
    os.killpg(proc.pid, signal.SIGINT)
    start = time.monotonic()
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError(f"{argv[0]} went on for 30 s after SIGINT") from None
    stopped = time.monotonic() - start
    assert live_in_group(proc.pid, wait=5.0) == [], f"a process of {argv[0]} outlived the interrupted run"
    return proc.returncode, err, stopped
