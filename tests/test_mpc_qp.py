"""baselines._mpc_qp: the MPC's condensed QP against an exact active-set search on the uncondensed horizon cost, and its
warm starts, spawned copies, envelope rows and angle rows by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines import _mpc_qp
from baselines._mpc_qp import CondensedQP, OSQP_SETTINGS, SLACK_LINEAR
from baselines._periodic_lq import PeriodicModel, periodic_gains, periodic_riccati, rate_augmented

from helpers import _scalar_model

pytest.importorskip("osqp")  # every test here solves with OSQP


# ----- the condensed QP against an exact active-set search on the uncondensed horizon cost -----
def _horizon_cost(model, Q, r, P_end, p0, dx0, du):
    """sum_k dx_k' Q dx_k + r du_k^2 + dx_N' P_end dx_N along dx_{k+1} = A[p] dx_k + B[p] du_k (p = p0 + k mod P)."""
    steps = model.B.shape[0]
    x, cost = np.array(dx0, dtype=float), 0.0
    for k, u in enumerate(du):
        p = (p0 + k) % steps
        cost += x @ Q @ x + r * u * u
        x = model.A[p] @ x + model.B[p] * u
    return cost + x @ P_end @ x


def _states_along(model, p0, dx0, du):
    steps = model.B.shape[0]
    xs, x = [np.array(dx0, dtype=float)], np.array(dx0, dtype=float)
    for k, u in enumerate(du):
        x = model.A[(p0 + k) % steps] @ x + model.B[(p0 + k) % steps] * u
        xs.append(x)
    return np.array(xs)


def _brute_force_qp(model, Q, r, P_end, p0, dx0, rows):
    """The exact minimiser of the horizon cost over du subject to lo <= a . du + c <= hi for each (a, c, lo, hi) in
    `rows`, by trying every set of active bounds (the convex QP's optimum is one of these candidates)."""
    import itertools

    N = len(rows[0][0])
    basis = np.eye(N)
    c0 = _horizon_cost(model, Q, r, P_end, p0, dx0, np.zeros(N))
    # the cost is quadratic in du: read H and f off exact evaluations (J(e_i), J(e_i + e_j), J(0))
    single = [_horizon_cost(model, Q, r, P_end, p0, dx0, e) for e in basis]
    H = np.array([[(_horizon_cost(model, Q, r, P_end, p0, dx0, basis[i] + basis[j]) - single[i] - single[j] + c0) / 2
                   for j in range(N)] for i in range(N)])
    f = np.array([(single[i] - c0 - H[i, i]) / 2 for i in range(N)])  # J = du'H du + 2 f'du + c0
    best, best_cost = None, math.inf
    for active in itertools.product((None, 0, 1), repeat=len(rows)):
        A_eq = [row[0] for row, a in zip(rows, active) if a is not None]
        b_eq = [(row[2] if a == 0 else row[3]) - row[1] for row, a in zip(rows, active) if a is not None]
        k = len(A_eq)
        kkt = np.zeros((N + k, N + k))
        kkt[:N, :N] = 2 * H
        if k:
            kkt[:N, N:], kkt[N:, :N] = np.array(A_eq).T, np.array(A_eq)
        rhs = np.concatenate([-2 * f, b_eq])
        try:
            du = np.linalg.solve(kkt, rhs)[:N]
        except np.linalg.LinAlgError:
            continue
        if all(lo - 1e-12 <= a @ du + c <= hi + 1e-12 for a, c, lo, hi in rows):
            cost = du @ H @ du + 2 * f @ du
            if cost < best_cost - 1e-15:
                best, best_cost = du, cost
    return best


def _linear_rows_of_state(model, p0, dx0, N, k, index):
    """(a, c) with dx_k[index] = a . du + c."""
    c = _states_along(model, p0, dx0, np.zeros(N))[k][index]
    a = np.array([_states_along(model, p0, dx0, e)[k][index] - c for e in np.eye(N)])
    return a, c


def _check_the_angle_limit_binds(qp, model, Q, r, P, dx0, x_orbit, rate, angle):
    """qp.solve from phase 1 equals the brute-force optimum with |dbeta| <= rate and |beta| <= angle on
    the angle rows (the last state, offset by the orbit's angle x_orbit[1, -1]), and the angle limit binds."""
    N, p0, index, offset = len(x_orbit) - 1, 1, x_orbit.shape[1] - 1, x_orbit[1, -1]
    rows = [(e, 0.0, -rate, rate) for e in np.eye(N)]
    for k in range(1, N + 1):
        a, c = _linear_rows_of_state(model, p0, dx0, N, k, index)
        rows.append((a, c + offset, -angle, angle))
    expected = _brute_force_qp(model, Q, r, P[(p0 + N) % len(P)], p0, dx0, rows)
    du, ok = qp.solve(p0, dx0, x_orbit, np.zeros(N), None)
    assert ok
    np.testing.assert_allclose(du, expected, atol=1e-6)
    angles = _states_along(model, p0, dx0, du)[1:, index] + offset
    assert np.max(np.abs(angles)) == pytest.approx(angle, abs=1e-6)  # the angle limit binds


@pytest.mark.parametrize("prestabilised", [True, False])
def test_condensed_qp_moves_are_the_constrained_optimum(prestabilised, monkeypatch):
    """The QP (bounds on the moves; the soft envelope binding, or not) against an exact active-set search on
    the uncondensed horizon cost, for a scalar periodic plant with b alternating 1, 0.5, from both start phases.
    The iteration budget is raised so that OSQP converges: the optimum is what is checked here."""
    pytest.importorskip("osqp")
    from baselines import _mpc_qp
    from baselines._periodic_lq import periodic_gains, periodic_riccati

    monkeypatch.setattr(_mpc_qp, "ITERATION_BUDGET", 5000)
    model = _scalar_model(a=1.05, b=(1.0, 0.5))
    Q, r, N, limit = np.eye(1), 0.5, 3, 0.4
    P = periodic_riccati(model, Q, r)
    K = periodic_gains(model, P, r)
    # (start phase, dx0, orbit moves, orbit state at k = N, envelope, does the envelope bind)
    for p0, dx0, u_orbit, x_end, e_max, binds in ((0, 1.0, [0.1, -0.1, 0.0], 0.2, 0.25, True),
                                                   (1, -0.6, [0.0, 0.05, 0.1], -0.3, 5.0, False)):
        qp = _mpc_qp.CondensedQP(model, P, K, Q, r, N, limit, None, np.array([e_max]), N, 1e-10, prestabilised=prestabilised)
        x_orbit = np.zeros((N + 1, 1))
        x_orbit[N, 0] = x_end
        rows = [(e, u_orbit[k], -limit, limit) for k, e in enumerate(np.eye(N))]  # |u_orbit + du| <= limit
        a, c = _linear_rows_of_state(model, p0, [dx0], N, N, 0)
        rows.append((a / e_max, (c + x_end) / e_max, -1.0, 1.0))  # |x_orbit + dx| <= e_max at k = N
        expected = _brute_force_qp(model, Q, r, P[(p0 + N) % 2], p0, [dx0], rows)
        du, ok = qp.solve(p0, np.array([dx0]), x_orbit, np.array(u_orbit), None)
        assert ok
        np.testing.assert_allclose(du, expected, atol=1e-6)
        assert np.max(np.abs(np.array(u_orbit) + du)) == pytest.approx(limit, abs=1e-6)  # a move bound binds
        assert (abs(a @ du + c + x_end) == pytest.approx(e_max, abs=1e-6)) == binds
        # warm-started from its own answer, the same point gives the same moves; the warm starts' shapes
        again, ok = qp.solve(p0, np.array([dx0]), x_orbit, np.array(u_orbit), (qp.last_v.copy(), qp.last_y.copy()))
        np.testing.assert_allclose(again, expected, atol=1e-6)
        for warm in (qp.shifted_warm_start(), qp.free_warm_start(du)):
            assert warm[0].shape == (N + 1,) and warm[1].shape == (qp.n_rows,)


def test_condensed_qp_warm_starts_by_hand():
    pytest.importorskip("osqp")
    from baselines._mpc_qp import SLACK_LINEAR, CondensedQP
    from baselines._periodic_lq import periodic_gains, periodic_riccati

    model = _scalar_model()
    P = periodic_riccati(model, np.eye(1), 1.0)
    K = periodic_gains(model, P, 1.0)
    for prestabilised in (True, False):
        qp = CondensedQP(model, P, K, np.eye(1), 1.0, 3, 0.5, None, np.array([1.0]), 3, 1e-8, prestabilised=prestabilised)
        x, y = qp.free_warm_start(np.array([0.1, 0.2, 0.3]))
        # prestabilised moves: v = 0 is the free optimum; plain: the free moves; the slack 0; only the slack row's dual set
        np.testing.assert_array_equal(x, [0.0, 0.0, 0.0, 0.0] if prestabilised else [0.1, 0.2, 0.3, 0.0])
        np.testing.assert_array_equal(y, [0.0] * (qp.n_rows - 1) + [-SLACK_LINEAR])
    qp.last_v = np.array([1.0, 2.0, 3.0, 9.0])
    qp.last_y = np.arange(qp.n_rows, dtype=float)
    x, y = qp.shifted_warm_start()
    np.testing.assert_array_equal(x, [2.0, 3.0, 0.0, 9.0])  # moves shift one step on, the new last move 0, the slack kept
    # the 3 move rows shift (the last keeps its own), the envelope and slack rows keep theirs
    np.testing.assert_array_equal(y, [1.0, 2.0, 2.0] + list(range(3, qp.n_rows)))


def test_condensed_qp_with_an_angle_limit_is_the_constrained_optimum():
    """The rate-augmented plant ([x; beta], input dbeta) with |beta_k| <= angle_limit on the angle rows."""
    pytest.importorskip("osqp")
    from baselines._mpc_qp import CondensedQP
    from baselines._periodic_lq import periodic_gains, periodic_riccati, rate_augmented

    model = rate_augmented(_scalar_model(a=1.05, b=(1.0, 0.5)))
    Q, r, N = np.diag([1.0, 0.0]), 0.5, 3
    P = periodic_riccati(model, Q, r)
    K = periodic_gains(model, P, r)
    rate, angle = 0.5, 0.35
    qp = CondensedQP(model, P, K, Q, r, N, rate, angle, np.array([50.0]), N, 1e-10)
    x_orbit = np.zeros((N + 1, 2))
    x_orbit[1:, 1] = 0.05  # the orbit's own angle along the horizon
    _check_the_angle_limit_binds(qp, model, Q, r, P, np.array([1.0, 0.1]), x_orbit, rate, angle)


@pytest.mark.parametrize("prestabilised", [True, False])
def test_condensed_qp_trades_the_moves_off_against_a_binding_envelope(prestabilised, monkeypatch, capfd):
    """Only the soft envelope binds (the move bounds are far away), on a plant with three phases (b = 1, 0.5, 0.8)
    and a 2-step horizon: the optimum then depends on every move's weight and on the cost-to-go at phase p0 + 2."""
    pytest.importorskip("osqp")
    from baselines import _mpc_qp
    from baselines._periodic_lq import periodic_gains, periodic_riccati

    monkeypatch.setattr(_mpc_qp, "ITERATION_BUDGET", 5000)
    model = _scalar_model(steps=3, a=1.05, b=(1.0, 0.5, 0.8), d=(0.0, 0.0, 0.0))
    Q, r, N, limit = np.eye(1), 0.5, 2, 10.0
    P = periodic_riccati(model, Q, r)
    K = periodic_gains(model, P, r)
    for p0, dx0, x_end in ((1, 1.0, 0.2), (2, -0.8, -0.1)):
        x_orbit = np.zeros((N + 1, 1))
        x_orbit[N, 0] = x_end
        rows = [(e, 0.0, -limit, limit) for e in np.eye(N)]
        a, c = _linear_rows_of_state(model, p0, [dx0], N, N, 0)
        free = _brute_force_qp(model, Q, r, P[(p0 + N) % 3], p0, [dx0], rows)
        e_max = 0.5 * abs(a @ free + c + x_end)  # half the unconstrained optimum's excursion: the envelope binds
        rows.append((a / e_max, (c + x_end) / e_max, -1.0, 1.0))
        expected = _brute_force_qp(model, Q, r, P[(p0 + N) % 3], p0, [dx0], rows)
        qp = _mpc_qp.CondensedQP(model, P, K, Q, r, N, limit, None, np.array([e_max]), N, 1e-10, prestabilised=prestabilised)
        qp.set_up(p0, envelope=True)  # both of the phase's solvers, before the step
        assert set(qp.solvers) == {(p0, True), (p0, False)}
        du, ok = qp.solve(p0, np.array([dx0]), x_orbit, np.zeros(N), None)
        assert ok and abs(a @ du + c + x_end) == pytest.approx(e_max, abs=1e-7)
        np.testing.assert_allclose(du, expected, atol=1e-7)
    assert capfd.readouterr().out == ""  # OSQP set up quiet


def test_condensed_qp_cut_short_by_the_iteration_budget_returns_its_last_iterate():
    """The binding-envelope case of the first QP test takes about 270 ADMM iterations; within the default
    budget of 150 the solve stops early, is reported not ok, and its moves are close to the optimum."""
    pytest.importorskip("osqp")
    from baselines._mpc_qp import CondensedQP
    from baselines._periodic_lq import periodic_gains, periodic_riccati

    model = _scalar_model(a=1.05, b=(1.0, 0.5))
    Q, r, N = np.eye(1), 0.5, 3
    P = periodic_riccati(model, Q, r)
    qp = CondensedQP(model, P, periodic_gains(model, P, r), Q, r, N, 0.4, None, np.array([0.25]), N, 1e-10)
    x_orbit = np.zeros((N + 1, 1))
    x_orbit[N, 0] = 0.2
    du, ok = qp.solve(0, np.array([1.0]), x_orbit, np.array([0.1, -0.1, 0.0]), None)
    assert not ok and qp.last_info[0] == "maximum iterations reached" and qp.last_info[1] == 150
    np.testing.assert_allclose(du, [-0.5, -0.3, -0.398875], atol=1e-3)


# ----- warm starts, spawned copies, envelope rows and angle rows by hand -----
FIRST_CHECK = OSQP_SETTINGS["check_termination"]  # 10


def _qp(prestabilised=True, envelope=5.0, eps=1e-6, horizon=3, every=3, model=None):
    model = _scalar_model(a=1.05, b=(1.0, 0.5)) if model is None else model
    Q, r = np.eye(model.A.shape[1]), 0.5
    P = periodic_riccati(model, Q, r)
    return CondensedQP(model, P, periodic_gains(model, P, r), Q, r, horizon, 0.4, None, np.array([envelope]), every, eps,
                       prestabilised=prestabilised)


# the first QP test's case (above): from dx0 = 1 at phase 0 the moves -0.5, -0.3 hit the bound 0.4
X_ORBIT = np.array([[0.0], [0.0], [0.0], [0.2]])
U_ORBIT = np.array([0.1, -0.1, 0.0])


def _two_state_model():
    """x' = A[p] x + B[p] u + D[p], two states (position, velocity), b alternating: the output is the first state."""
    A = np.array([[[1.0, 0.5], [0.0, 0.95]], [[1.0, 0.5], [0.0, 0.9]]])
    B = np.array([[0.1, 1.0], [0.05, 0.5]])
    return PeriodicModel(A, B, np.zeros((2, 2)), np.array([1.0, 0.0]), 0.5)


@pytest.mark.parametrize("prestabilised", [True, False])
def test_a_solve_warm_started_at_its_own_answer_stops_at_the_first_check(prestabilised):
    # the envelope 5 is far: the bounds-only stage settles it
    qp = _qp(prestabilised)
    du, ok = qp.solve(0, np.array([1.0]), X_ORBIT, U_ORBIT, None)
    cold = qp.last_info[1]
    assert ok and qp.last_info[0] == "solved" and cold > FIRST_CHECK
    np.testing.assert_allclose(U_ORBIT[:2] + du[:2], [-0.4, -0.4], atol=1e-6)  # both bound rows active
    # what the bounds-only stage keeps: (v, slack 0) and its move rows' duals, the envelope and slack rows' cold ones
    assert qp.last_v.shape == (4,) and qp.last_v[3] == 0.0
    np.testing.assert_array_equal(qp.last_y[3:], qp.cold_dual()[3:])
    # a spawned copy has fresh solvers (no iterate of their own): only the warm start given can help it
    child = qp.spawn()
    again, ok = child.solve(0, np.array([1.0]), X_ORBIT, U_ORBIT, (qp.last_v.copy(), qp.last_y.copy()))
    assert ok and child.last_info == ("solved", FIRST_CHECK)  # here 60 / 70 cold; warm from y alone: 60
    np.testing.assert_allclose(again, du, atol=1e-6)


@pytest.mark.parametrize("prestabilised", [True, False])
def test_the_full_qp_warm_started_at_its_own_answer_stops_at_the_first_check(prestabilised, monkeypatch):
    # the envelope 0.25 binds; envelope=True goes to the full QP at once (budget raised so the cold solve converges)
    monkeypatch.setattr(_mpc_qp, "ITERATION_BUDGET", 5000)
    qp = _qp(prestabilised, envelope=0.25)
    du, ok = qp.solve(0, np.array([1.0]), X_ORBIT, U_ORBIT, None, envelope=True)
    assert ok and qp.last_info[1] > FIRST_CHECK
    v, y = qp.last_v.copy(), qp.last_y.copy()
    assert v.shape == (4,) and y.shape == (qp.n_rows,)
    assert y[-1] == pytest.approx(-SLACK_LINEAR, rel=1e-3)  # s = 0 at the optimum: its row's dual balances the price
    child = qp.spawn()  # fresh solvers: only the warm start given can help
    again, ok = child.solve(0, np.array([1.0]), X_ORBIT, U_ORBIT, (v, y), envelope=True)
    # here 160 (prestabilised) / 90 (plain) cold; warm from y alone: 90 / 60, from v alone: cold
    assert ok and child.last_info == ("solved", FIRST_CHECK)
    np.testing.assert_allclose(again, du, atol=1e-6)


def test_a_new_and_a_spawned_qp_start_cold():
    qp = _qp()
    cold_v, cold_y = np.zeros(4), qp.cold_dual()
    np.testing.assert_array_equal(cold_y, [0.0] * (qp.n_rows - 1) + [-SLACK_LINEAR])
    for fresh in (qp, qp.spawn()):
        x, y = fresh.shifted_warm_start()  # nothing solved yet: v = 0, s = 0, no constraint active
        np.testing.assert_array_equal(x, cold_v)
        np.testing.assert_array_equal(y, cold_y)
    qp.solve(0, np.array([1.0]), X_ORBIT, U_ORBIT, None)
    assert set(qp.solvers) == {(0, True)}
    child = qp.spawn()  # the matrices shared, no solver and a cold warm start of its own
    assert child.solvers == {} and child._phases is qp._phases
    np.testing.assert_array_equal(child.last_v, cold_v)
    np.testing.assert_array_equal(child.last_y, cold_y)
    assert np.any(qp.last_v != 0.0)  # the parent keeps its own


@pytest.mark.parametrize("horizon, every, rows", [(3, 3, [3]), (5, 2, [2, 4]), (6, 3, [3, 6]), (4, 1, [1, 2, 3, 4])])
def test_envelope_rows_every_few_steps_within_the_horizon(horizon, every, rows):
    qp = _qp(horizon=horizon, every=every)
    assert qp.rows == rows
    # rows: the horizon's moves, then a lower and an upper envelope row per row and state, then the slack's
    assert qp.n_rows == horizon + 2 * len(rows) + 1
    assert qp.phase(0).constraints.shape == (qp.n_rows, horizon + 1)


def test_the_angle_rows_bound_the_last_state_of_a_three_state_model(monkeypatch):
    """The rate-augmented two-state plant ([x1, x2, beta], input dbeta): the angle rows bound beta, the last of three
    states (not x2), against the exact active-set search."""
    monkeypatch.setattr(_mpc_qp, "ITERATION_BUDGET", 5000)
    model = rate_augmented(_two_state_model())
    Q, r, N = np.diag([1.0, 0.1, 0.0]), 0.5, 3
    P = periodic_riccati(model, Q, r)
    K = periodic_gains(model, P, r)
    rate, angle = 0.5, 0.15
    qp = CondensedQP(model, P, K, Q, r, N, rate, angle, np.array([50.0, 50.0]), N, 1e-10)
    x_orbit = np.zeros((N + 1, 3))
    x_orbit[1:, 1] = 0.7  # the orbit's velocity: an angle bound read from it instead would be met with other moves
    x_orbit[1:, 2] = 0.05  # the orbit's own angle
    _check_the_angle_limit_binds(qp, model, Q, r, P, np.array([1.0, -0.5, 0.1]), x_orbit, rate, angle)


@pytest.mark.parametrize("angle", [None, 0.3])
def test_the_shifted_warm_start_of_a_longer_horizon_by_hand(angle):
    # N = 4, envelope rows at 2 and 4 (one state): rows = N moves [+ N angle rows], 2 x 2 envelope rows, the slack's
    qp = _qp(horizon=4, every=2, model=rate_augmented(_scalar_model()) if angle else None)
    if angle:
        qp = CondensedQP(qp.model, qp.riccati, qp.gains, qp.Q, qp.r, 4, 0.4, angle, np.array([5.0]), 2, 1e-6)
    n_move = 8 if angle else 4
    assert qp.n_move_rows == n_move and qp.n_rows == n_move + 4 + 1
    qp.last_v = np.array([1.0, 2.0, 3.0, 4.0, 7.0])
    qp.last_y = np.arange(qp.n_rows, dtype=float) + 10.0
    x, y = qp.shifted_warm_start()
    np.testing.assert_array_equal(x, [2.0, 3.0, 4.0, 0.0, 7.0])  # the moves one step on, a new last move 0, the slack kept
    # each block of N move rows shifts one step on (its last row keeps its own dual); the others keep theirs
    blocks = [[11.0, 12.0, 13.0, 13.0]] + ([[15.0, 16.0, 17.0, 17.0]] if angle else [])
    np.testing.assert_array_equal(y, np.concatenate(blocks + [np.arange(n_move, qp.n_rows) + 10.0]))


@pytest.mark.parametrize("envelope", [5.0, 0.25])
def test_no_warm_start_is_the_cold_point(envelope):
    # warm=None: v = 0, s = 0 and no constraint active (cold_dual), exactly as if given; the same iterations and moves
    a, b = _qp(envelope=envelope), _qp(envelope=envelope)
    du_a, ok_a = a.solve(0, np.array([1.0]), X_ORBIT, U_ORBIT, None, envelope=envelope < 1.0)
    du_b, ok_b = b.solve(0, np.array([1.0]), X_ORBIT, U_ORBIT, (np.zeros(4), b.cold_dual()), envelope=envelope < 1.0)
    assert a.last_info == b.last_info and ok_a == ok_b
    np.testing.assert_array_equal(du_a, du_b)


@pytest.mark.parametrize("p0", [1, 2])
def test_plain_moves_with_no_constraint_active_are_the_periodic_lqr_moves(p0, monkeypatch):
    # three phases (b = 1, 0.5, 0.8), N = 2: with the cost-to-go P[(p0 + N) mod 3] at the horizon's end, the unconstrained
    # optimum of the plain QP is the periodic LQR loop, du_k = -K[p_k] x_k (also the exact search with no bound active)
    monkeypatch.setattr(_mpc_qp, "ITERATION_BUDGET", 5000)
    model = _scalar_model(steps=3, a=1.05, b=(1.0, 0.5, 0.8), d=(0.0, 0.0, 0.0))
    Q, r, N = np.eye(1), 0.5, 2
    P = periodic_riccati(model, Q, r)
    K = periodic_gains(model, P, r)
    qp = CondensedQP(model, P, K, Q, r, N, 10.0, None, np.array([50.0]), N, 1e-10, prestabilised=False)
    du, ok = qp.solve(p0, np.array([1.0]), np.zeros((N + 1, 1)), np.zeros(N), None)
    x, loop = 1.0, []
    for k in range(N):
        p = (p0 + k) % 3
        loop.append(-K[p, 0] * x)
        x = 1.05 * x + model.B[p, 0] * loop[-1]
    assert ok
    np.testing.assert_allclose(du, loop, atol=1e-7)
    rows = [(e, 0.0, -10.0, 10.0) for e in np.eye(N)]
    np.testing.assert_allclose(du, _brute_force_qp(model, Q, r, P[(p0 + N) % 3], p0, [1.0], rows), atol=1e-7)


def test_an_envelope_out_of_reach_above_is_met_with_positive_slack(monkeypatch):
    """test_mpc.py's out-of-reach case mirrored (every sign flipped): the upper envelope rows relax with the slack too.
    From dx0 = 1.5 at phase 1 the most negative moves u = -0.4 reach x_3 = 1.2984375 > 1.2: s = 1.2984375 / 1.2 - 1."""
    monkeypatch.setattr(_mpc_qp, "ITERATION_BUDGET", 20000)
    for prestabilised in (True, False):
        qp = _qp(prestabilised, envelope=1.2, eps=1e-9)
        x_orbit = np.zeros((4, 1))
        x_orbit[3, 0] = 0.3
        u_orbit = np.array([0.0, -0.05, -0.1])
        du, ok = qp.solve(1, np.array([1.5]), x_orbit, u_orbit, None)
        assert qp.last_info[0] != "primal infeasible"
        np.testing.assert_allclose(du, [-0.4, -0.35, -0.3], atol=1e-5)
        assert qp.last_v[-1] == pytest.approx(1.2984375 / 1.2 - 1.0, abs=1e-5)


def test_the_default_moves_are_prestabilised():
    model = _scalar_model(a=1.05, b=(1.0, 0.5))
    P = periodic_riccati(model, np.eye(1), 0.5)
    qp = CondensedQP(model, P, periodic_gains(model, P, 0.5), np.eye(1), 0.5, 3, 0.4, None, np.array([5.0]), 3, 1e-6)
    assert qp.prestabilised
    np.testing.assert_array_equal(qp.free_warm_start(np.array([0.1, 0.2, 0.3]))[0], np.zeros(4))  # v = 0 is the free optimum
