"""baselines/mpc.py's `_step` by hand, continued (issue 14: the 8 `_step` mutants run 8 left open, docs/testing.md).

As in tests/test_oracle_mpc_step.py (whose `observations` and `controller` these tests use), `_step` gets observations
built here and each expectation is computed in the test from the design's model matrices and gains: the move on a ramp
reference's orbit (the input that keeps the error on it, by the model's dynamics), which ramp-following episodes need
OSQP for the soft envelope (the orbit's path simulated with the model), which episodes of a rate-limited design held
near the angle limit by a constant load need OSQP for the angle bound (the LQR loop simulated with the design's gains),
and the angle clip after the rate clip where an episode's QP answer would take the angle past +-beta_max.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("osqp")

from baselines._mpc_batch import _Episodes  # noqa: E402
from test_oracle_mpc_step import controller, observations  # noqa: E402

ROUNDING = 1e-11  # float64 rounding of the orbit (a KKT solve) and of moves from states up to 90 m, rad (1e-12 seen)


def record_solves(ep: _Episodes) -> list[list[bool]]:
    """Wrap each episode's real QP solve; per episode, the envelope flag of every solve `_step` asked for."""
    flags: list[list[bool]] = [[] for _ in ep.qps]
    for qp, seen in zip(ep.qps, flags):
        def spy(p0, dx0, x_along, u_along, warm, envelope=False, solve=qp.solve, seen=seen):
            seen.append(envelope)
            return solve(p0, dx0, x_along, u_along, warm, envelope)

        qp.solve = spy
    return flags


def arrived_from_rest(mpc, ep: _Episodes, xs, phases, references_before) -> None:
    """A previous step from which the model, with the angle 0 leaving the delay line, reaches xs exactly: the observer
    then sees no residual, and the reference's observed rate is (reference - references_before) / T."""
    A, D = mpc.model.A, mpc.model.D
    before = (np.asarray(phases) - 1) % 16
    x_before = np.array([np.linalg.solve(A[p], x - D[p]) for x, p in zip(xs, before)])
    ep.previous = (x_before, before, np.asarray(references_before, dtype=float))


def orbit_input(mpc, x_orbit, p, forcing):
    """The input u with x_orbit[p + 1] = A[p] x_orbit[p] + B[p] u + D[p] + forcing (least squares over the n rows; the
    orbit meets its dynamics to rounding, so the residual is ~1e-15)."""
    A, B, D = mpc.model.A, mpc.model.B, mpc.model.D
    rest = x_orbit[(p + 1) % 16] - A[p] @ x_orbit[p] - D[p] - forcing
    u = B[p] @ rest / (B[p] @ B[p])
    assert np.abs(rest - B[p] * u).max() < ROUNDING
    return u


def test_on_a_ramp_reference_the_move_keeps_the_error_on_its_orbit_and_the_envelope_rows_follow_the_ramp():
    """Three episodes on their ramp orbits (e = x - r C' on the design's orbit for the load -ramp C' a step, so the LQR
    loop adds nothing), the reference having moved by +-5 mm a step (0.64 m/s) since the last step: at 10 m going down,
    no QP, and the move is the input that keeps e on the orbit, e' = A e + B beta + D - ramp C' (the ramp's part of it
    is 4.2e-9 rad here: its sign moves the move by 8.5e-9 rad, 850 x the rounding); 15 cm above the soft envelope's
    90 m going down (the orbit's path, simulated here with the model from x under the orbit's inputs, crosses 90 m at
    row 32: OSQP with the envelope rows, though the present depth is inside); at the same depth going up (the path
    stays inside: no QP, the move by the dynamics again)."""
    mpc, obs_dim = controller(design={"reference_model": "ramp"})
    design = mpc.nominal_design
    A, B, D, C = mpc.model.A, mpc.model.B, mpc.model.D, mpc.model.C
    orbit, H, rows = design.orbit, design.qp.horizon, design.qp.rows
    assert mpc.reference_model == "ramp" and not mpc.rate_augmented and mpc.delay_steps == 0
    z_env, ramp = mpc.envelope[2], 0.005
    ramps = np.array([ramp, ramp, -ramp])
    references = np.array([10.0, z_env - 0.15, z_env - 0.15])
    phases = np.array([2, 0, 10])
    x_orbits = [orbit.base_x + r * orbit.ramp_x for r in ramps]  # the error's orbit for forcing D - ramp C'
    xs = np.array([r * C + x[p] for r, x, p in zip(references, x_orbits, phases)])
    ep = _Episodes([design] * 3, mpc.delay_steps)
    arrived_from_rest(mpc, ep, xs, phases, references - ramps)
    flags = record_solves(ep)
    beta = mpc._step(ep, observations(xs, phases, references, obs_dim))
    assert np.abs(ep.d).max() < ROUNDING  # the observer saw the model exactly
    # the absolute path under the orbit's inputs (A C' = C': the reference's ramp is carried by the orbit's pitch)
    broken = []
    for x, x_orbit, p, r in zip(xs, x_orbits, phases, ramps):
        path = [x]
        for k in range(H):
            q = (p + k) % 16
            path.append(A[q] @ path[-1] + B[q] * orbit_input(mpc, x_orbit, q, -r * C) + D[q])
        broken.append(bool(np.any(np.abs(np.array(path)[rows] / mpc.envelope) > 1.0)))
        assert np.all(np.abs(path[0] / mpc.envelope) < 1.0)  # inside now
    assert broken == [False, True, False]
    assert flags == [[], [True], []]  # OSQP once, with the envelope rows, for the episode whose path leaves
    for i in (0, 2):
        expected = orbit_input(mpc, x_orbits[i], phases[i], -ramps[i] * C)
        assert abs(beta[i] - expected) < ROUNDING
        assert 2.0 * abs(ramps[i] * orbit.ramp_u[phases[i]]) > 500 * ROUNDING  # the ramp input's sign is seen
    assert abs(beta[1]) <= mpc.max_bias_angle


def free_loop(design, p0: int, dx0: np.ndarray, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """The periodic LQR loop du_k = -K[p_k] dx_k, dx_{k+1} = A[p_k] dx_k + B[p_k] du_k on the design model, by hand:
    the moves du_0..du_{N-1} and the states dx_1..dx_N."""
    A, B, K = design.design_model.A, design.design_model.B, design.gains
    moves, states, dx = [], [], np.asarray(dx0, dtype=float)
    for k in range(horizon):
        p = (p0 + k) % len(K)
        moves.append(-K[p] @ dx)
        dx = A[p] @ dx + B[p] * moves[-1]
        states.append(dx)
    return np.array(moves), np.array(states)


def test_near_the_angle_limit_the_rate_limited_check_adds_the_loops_angles_to_the_orbits():
    """A 2 rad/s rate limit (input: the change of angle) and a constant load of -1.2 rad of fin force a step (-1.2 B[p],
    designed in as the oracle's known load): the orbit holds the angle at 1.2 rad, 0.022 rad inside beta_max. Three
    episodes at phase 0, their LQR-loop paths simulated here with the design's gains: on the orbit (no QP, the move is
    the orbit's next angle); heaving at w + 0.3 m/s, q - 0.25 rad/s (the loop's changes within the rate step, its angle
    offsets all >= 0, rising 0.024 rad past beta_max: OSQP for the angle bound alone; the orbit's angle minus them, or
    another state's orbit plus them, would stay inside); the last angle 0.04 rad below the orbit's (the loop brings it
    back with a 0.013 rad overshoot, inside: no QP, the move by hand; minus the offsets it would end 0.011 rad past)."""
    mpc, obs_dim = controller(actuator_rate_limit=2.0)
    L, step = mpc.max_bias_angle, 2.0 * mpc.control_period
    design = mpc._design_for(mpc.nominal_plant, -1.2 * mpc.model.B)
    assert design.rate_augmented and design.qp.angle_limit == L and design.qp.input_limit == step
    orbit, H = design.orbit, design.qp.horizon
    angle, u_orbit = orbit.base_x[:, -1], orbit.base_u
    assert np.all(np.abs(angle - 1.2) < 1e-3)  # the load's orbit, by its own KKT solve
    offsets = np.array([[0.0] * 5, [0.3, -0.25, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, -0.04]])
    ep = _Episodes([design] * 3, mpc.delay_steps)
    ep.commands[:, -1] = angle[0] + offsets[:, -1]  # the last angle, a state of the rate-augmented model
    flags = record_solves(ep)
    beta = mpc._step(ep, observations(orbit.base_x[0, :4] + offsets[:, :4], 0, 0.0, obs_dim))
    ahead = np.arange(1, H + 1) % 16
    needs_qp = []
    for dx0 in offsets:
        moves, states = free_loop(design, 0, dx0, H)
        angles = angle[ahead] + states[:, -1]
        envelope = (orbit.base_x[ahead, :4] + states[:, :4])[np.array(design.qp.rows) - 1] / mpc.envelope
        assert np.all(np.abs(u_orbit[np.arange(H) % 16] + moves) <= step) and np.all(np.abs(envelope) <= 1.0)
        needs_qp.append(bool(np.any(np.abs(angles) > L)))
        if dx0[0]:
            assert np.all(states[:, -1] >= 0.0) and angles.max() > L + 0.02  # the rise the check must see
        if dx0[-1]:
            assert angles.max() < L - 0.008 and -states[:, -1].min() > 0.03  # the overshoot inside
    assert needs_qp == [False, True, False]
    assert flags == [[], [False], []]
    assert [len(t) for t in ep.osqp_times] == [0, 1, 0] and [w is None for w in ep.warm] == [True, False, True]
    np.testing.assert_allclose(beta[0], angle[1], rtol=0.0, atol=ROUNDING)  # the orbit's next angle
    first_move = free_loop(design, 0, offsets[2], 1)[0][0]
    np.testing.assert_allclose(beta[2], angle[0] - 0.04 + u_orbit[0] + first_move, rtol=0.0, atol=ROUNDING)
    assert abs(beta[1] - angle[0]) <= step and abs(beta[1]) <= L


@pytest.mark.parametrize("actuator", [{"actuator_rate_limit": 2.0}, {"actuator_time_constant": 0.1}],
                         ids=["rate-limit", "lag"])
def test_a_qp_answer_past_the_angle_limit_is_clipped_to_it_after_the_rate_clip(actuator):
    """A QP answer that, added to the last angle, leaves +-beta_max (OSQP's last iterate when the iteration budget cuts
    a solve short, or one off by its tolerance; here a stand-in for each episode's solve, returning the change wanted
    below, not ok): the command is the last angle plus the change clipped to one rate step R T (a lag without a rate
    limit: no step bound), then clipped to +-beta_max, both directions; a change inside both limits is applied as
    it is. Four episodes 2 m off the target (the LQR loop breaks a limit: every one goes to its QP)."""
    mpc, obs_dim = controller(**actuator)
    L, design = mpc.max_bias_angle, mpc.nominal_design
    assert mpc.rate_augmented
    step = 2.0 * mpc.control_period if "actuator_rate_limit" in actuator else 0.05  # the lag: a margin, no bound
    last = np.array([L - step / 2, -(L - step / 2), L - step / 2, 0.3])
    wanted = np.array([3 * step, -3 * step, -3 * step, step / 2])  # changes of angle
    expected = np.array([L, -L, L - step / 2 - (3 * step if "actuator_time_constant" in actuator else step),
                         0.3 + step / 2])
    ep = _Episodes([design] * 4, mpc.delay_steps)
    ep.commands[:, -1] = last
    calls = []
    for i, qp in enumerate(ep.qps):
        def stand_in(p0, dx0, x_along, u_along, warm, envelope=False, i=i):
            calls.append(i)
            du = np.zeros(len(u_along))
            du[0] = wanted[i] - u_along[0]  # deviation from the orbit's change
            return du, False

        qp.solve = stand_in
    xs = design.orbit.base_x[0, :4] + np.array([0.0, 0.0, 2.0, 0.0])
    beta = mpc._step(ep, observations([xs] * 4, 0, 0.0, obs_dim))
    assert calls == [0, 1, 2, 3]
    np.testing.assert_array_equal(beta[:2], [L, -L])
    np.testing.assert_allclose(beta[2:], expected[2:], rtol=0.0, atol=ROUNDING)
    assert np.all(np.abs(beta) <= L) and list(ep.failures) == [1, 1, 1, 1]
    np.testing.assert_array_equal(ep.commands[:, -1], beta)  # the clipped command is the next step's last angle
