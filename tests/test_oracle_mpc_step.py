"""baselines/mpc.py's `_step` by hand (mutation run 7, the mpc.py `_step` follow-up).

Each test feeds `_step` observations built here (float64, so no float32 rounding) and checks what it must do against an
expectation computed in the test from the design's model matrices: the delay prediction (the state propagated through the
queued angles), the disturbance observer on a known constant load (both modes), the orbit it keeps (a periodic orbit of
its model with the estimated load), which episodes of a batch need OSQP (the checks before OSQP) and its bookkeeping.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("osqp")

import bauv_gym  # noqa: E402, F401  (registration)
from baselines import make_controller  # noqa: E402
from baselines._mpc_batch import _Episodes  # noqa: E402


def observations(xs, phases, references, obs_dim):
    """Observations (N, obs_dim) with the state x, the fin phase p of 16 (obs[3:5] = sin, cos) and the reference (obs[1])."""
    xs = np.atleast_2d(np.asarray(xs, dtype=float))
    obs = np.zeros((len(xs), obs_dim))
    angle = 2.0 * math.pi * np.asarray(phases, dtype=float) / 16.0
    obs[:, 1], obs[:, 3], obs[:, 4] = references, np.sin(angle), np.cos(angle)
    obs[:, 5 : 5 + xs.shape[1]] = xs
    return obs


def controller(**env_kwargs):
    design = env_kwargs.pop("design", {})
    env = gym.make("BAUVDive-v0", observation="state", **env_kwargs)
    mpc = make_controller("mpc", env, **design)
    env.reset(seed=0)
    mpc.reset()
    return mpc, env.observation_space.shape[0]


def test_with_a_delay_the_move_is_the_delay_free_move_at_the_state_propagated_through_the_queued_angles():
    """Delay 2 and a 0.1 s lag: the move equals the delay-free controller's at the state, phase and lag output reached
    after the two commands in flight, propagated here with the model matrices, the disturbance estimate and the lag's
    exact sampled formulas."""
    tau, d = 0.1, 2
    delayed, obs_dim = controller(actuator_delay_steps=d, actuator_time_constant=tau)
    plain, _ = controller(actuator_time_constant=tau)
    T = delayed.control_period
    phi = math.exp(-T / tau)  # lag output after a step of a held command: u + (a - u) phi
    gamma = tau / T * (1.0 - phi)  # its mean over the step: u + (a - u) gamma
    assert delayed.lag == pytest.approx((phi, gamma), rel=1e-12)
    A, B, D = delayed.model.A, delayed.model.B, delayed.model.D
    x0, p, reference, applied = np.array([0.02, -0.01, 0.3, 0.015]), 5, 0.25, -0.04
    queue = np.array([0.07, -0.05, 0.09])  # [0]: leaves the delay line now, [1], [2]: still in flight, [2] the last
    estimate = np.outer(np.arange(16) - 7.5, [1e-4, -2e-4, 3e-4, 1e-4])  # a disturbance estimate d[p], per phase
    x, a = x0.copy(), applied
    for j in (1, 2):
        q = (p + j - 1) % 16
        seen = queue[j] + (a - queue[j]) * gamma
        x = A[q] @ x + B[q] * seen + D[q] + estimate[q]
        a = queue[j] + (a - queue[j]) * phi
    ep = delayed._episodes
    ep.commands[0], ep.applied[0], ep.d[0] = queue, applied, estimate
    beta_delayed = delayed._step(ep, observations(x0, p, reference, obs_dim))
    ref = plain._episodes  # the same estimate (the orbit's response to it left at 0 in both)
    ref.commands[0, -1], ref.applied[0], ref.d[0] = queue[-1], a, estimate
    beta_plain = plain._step(ref, observations(x, (p + d) % 16, reference, obs_dim))
    assert abs(beta_plain[0]) > 1e-3  # not a trivial move
    np.testing.assert_allclose(beta_delayed, beta_plain, rtol=1e-9, atol=1e-12)
    # the delay line shifts by one: the next command to leave is queue[1], the last the new move
    np.testing.assert_array_equal(ep.commands[0], [queue[1], queue[2], beta_delayed[0]])


@pytest.mark.parametrize("mode", ["constant", "periodic"])
def test_the_observer_estimates_a_known_constant_load_on_its_own_model(mode):
    """x' = A[p] x + B[p] beta + D[p] + w with a constant w: each update moves the estimate by L (w - d), so after k
    updates "constant" holds (1 - (1 - L)^k) w in every phase, "periodic" L w in each phase seen once and 0 elsewhere;
    and the orbit it keeps is a periodic orbit of the model with the estimate added to D, whose input is the move on it."""
    mpc, obs_dim = controller(design={"disturbance": mode})
    A, B, D, L = mpc.model.A, mpc.model.B, mpc.model.D, mpc.observer_gain
    assert mpc.disturbance == mode and not mpc.rate_augmented and mpc.lag is None
    w = np.array([0.003, -0.002, 0.001, 0.0005])
    ep, x, k = mpc._episodes, np.zeros(4), 4
    for step in range(k + 1):
        beta = mpc._step(ep, observations(x, step, 0.0, obs_dim))[0]
        x = A[step] @ x + B[step] * beta + D[step] + w
    if mode == "constant":
        expected = np.tile((1.0 - (1.0 - L) ** k) * w, (16, 1))
    else:
        expected = np.zeros((16, 4))
        expected[:k] = L * w
    np.testing.assert_allclose(ep.d[0], expected, rtol=1e-9, atol=1e-15)
    x_orbit, u_orbit = ep.base_x[0] + ep.orbit_x[0], ep.base_u[0] + ep.orbit_u[0]
    for q in range(16):
        np.testing.assert_allclose(x_orbit[(q + 1) % 16], A[q] @ x_orbit[q] + B[q] * u_orbit[q] + D[q] + ep.d[0, q],
                                   rtol=1e-9, atol=1e-12)
    assert np.abs(ep.orbit_x).max() > 1e-3  # the load moved the orbit
    # on that orbit (no observer update: previous cleared) the LQR loop adds nothing: the move is the orbit's input
    ep.previous = None
    beta = mpc._step(ep, observations(x_orbit[k + 1], k + 1, 0.0, obs_dim))
    np.testing.assert_allclose(beta, u_orbit[k + 1], rtol=1e-9, atol=1e-12)


def test_only_the_episodes_whose_free_moves_break_a_limit_go_to_osqp():
    """Six episodes in one batch step: on the orbit at the reference (the LQR loop's moves are the orbit's, inside
    every limit: no QP, the move is the orbit's input by hand); 2 m off the reference either way (the free moves
    exceed the 1.2 rad fin limit: OSQP, bounds only); at a reference past the soft envelope (no move is needed for the inputs, the
    envelope rows are broken: OSQP). Then one step on the orbit for all three: none needs a QP and the warm starts go;
the solve-time records name the step and hold plausible durations."""
    mpc, obs_dim = controller()
    design = mpc.nominal_design
    ep = _Episodes([design] * 6, mpc.delay_steps)
    base_x, base_u = design.orbit.base_x, design.orbit.base_u
    z_env = mpc.envelope[2]
    small, over = [0.0, 0.0, 0.05, 0.0], [0.0, 0.0, 0.1, 0.0]
    xs = [base_x[0], base_x[0] + [0.0, 0.0, 2.0, 0.0], base_x[0] + [0.0, 0.0, 1.05 * z_env, 0.0],
          base_x[0] - [0.0, 0.0, 2.0, 0.0], base_x[0] + small, base_x[0] + over]
    beta = mpc._step(ep, observations(xs, 0, [0.0, 0.0, 1.05 * z_env, 0.0, 0.0, 0.0], obs_dim))
    assert [len(t) for t in ep.osqp_times] == [0, 1, 1, 1, 0, 1]
    assert [t[0][0] for t in ep.osqp_times[1:4] + ep.osqp_times[5:]] == [0, 0, 0, 0]  # the step number
    assert [w is None for w in ep.warm] == [True, False, False, False, True, False]
    np.testing.assert_allclose(beta[0], base_u[0], rtol=1e-9, atol=1e-12)
    # 5 cm off: the LQR loop's first move -K[0] dx (0.70 rad) and its later ones inside the limits: no QP; 10 cm: its
    # first move is 1.39 rad, past the limit, so OSQP runs though the envelope rows hold
    np.testing.assert_allclose(beta[4], base_u[0] - mpc.gains[0] @ small, rtol=1e-9, atol=1e-12)
    assert abs(mpc.gains[0] @ over) > mpc.max_bias_angle > abs(mpc.gains[0] @ small)
    # 2 m off the target either way: OSQP's moves (1.2238 and -1.2652 rad) clipped to the fin limit
    np.testing.assert_array_equal(beta[[1, 3]], [mpc.max_bias_angle, -mpc.max_bias_angle])
    assert np.all(np.isfinite(beta)) and np.all(np.abs(beta) <= mpc.max_bias_angle)
    assert ep.failures[1] == 0 and ep.failures[5] == 0  # the bounds-only QPs converge here
    assert np.all(ep.failures >= 0) and ep.failures.sum() <= 3
    ep.previous = None  # no observer update (episodes 1 and 2 jump back to the orbit): this step checks the warm starts
    beta = mpc._step(ep, observations([base_x[1]] * 6, 1, 0.0, obs_dim))
    np.testing.assert_allclose(beta, base_u[1], rtol=1e-9, atol=1e-12)
    assert [len(t) for t in ep.osqp_times] == [0, 1, 1, 1, 0, 1]
    assert ep.warm == [None] * 6
    # CPU times of a few ms (the bounds leave room for a loaded machine; the process has used > 1 s of CPU by now)
    assert all(0.0 <= wall < 10.0 and 0.0 <= cpu < 0.5 for wall, cpu in ep.shared_times)
    for i in range(6):
        stats = ep.solve_time_stats(i)
        assert stats["steps"] == 2 and stats["osqp_calls"] == (i not in (0, 4))
        assert 0.0 <= stats["median"] < 10.0 and 0.0 <= stats["cpu_median"] < 0.5
        assert all(0.0 <= wall < 10.0 and 0.0 <= cpu < 0.5 for _, wall, cpu in ep.osqp_times[i])


def test_a_rate_limited_move_is_the_last_angle_plus_at_most_one_rate_step():
    """With a 2 rad/s rate limit the input is the change of angle (|dbeta| <= R T): on the orbit (its angle state as
    the last command) the move is the orbit's next angle, by the orbit's own dynamics; 2 m off the target either way
    OSQP's change (about 0.0163 rad) is clipped to exactly one rate step, R T = 2 / 128 rad, from the last angle."""
    mpc, obs_dim = controller(actuator_rate_limit=2.0)
    design = mpc.nominal_design
    assert mpc.rate_augmented and mpc.lag is None
    base_x, step = design.orbit.base_x, 2.0 * mpc.control_period
    ep = _Episodes([design] * 4, mpc.delay_steps)
    ep.commands[:, -1] = [base_x[0, -1], 0.0, 0.0, base_x[0, -1]]
    xs = [base_x[0, :4], base_x[0, :4] + [0.0, 0.0, 2.0, 0.0], base_x[0, :4] - [0.0, 0.0, 2.0, 0.0],
          base_x[0, :4] + [0.0, 0.0, 0.1, 0.0]]
    beta = mpc._step(ep, observations(xs, 0, 0.0, obs_dim))
    # 10 cm off (on the orbit's angle): the LQR loop's first change, 0.029 rad, is past one rate step, its angles
    # inside the limit: OSQP runs for the rate alone
    dx = np.array([0.0, 0.0, 0.1, 0.0, 0.0])
    assert abs(mpc.gains[0] @ dx) > step
    assert [len(t) for t in ep.osqp_times] == [0, 1, 1, 1]
    assert abs(beta[3] - base_x[0, -1]) <= step
    np.testing.assert_allclose(beta[0], base_x[1, -1], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(np.abs(beta[1:3]), [step, step])
    assert beta[1] == -beta[2]


@pytest.mark.parametrize("delay", [0, 2])
def test_a_ramp_reference_is_a_constant_load_on_the_error(delay):
    """Relative to a reference moving at v (the output does not feed back: A C' = C'), e = x - r C' follows
    e' = A e + B beta + D - v T C': so the "ramp" MPC's move at (x, r), one step after the reference moved by v T, is the
    move of a "hold" MPC designed with the known load -v T C' at e and reference 0 (the same commands queued)."""
    v = 0.1
    ramp, obs_dim = controller(actuator_delay_steps=delay, design={"reference_model": "ramp"})
    hold, _ = controller(actuator_delay_steps=delay, design={"reference_model": "hold"})
    A, B, D, C, T = ramp.model.A, ramp.model.B, ramp.model.D, ramp.model.C, ramp.control_period
    assert np.array_equal(A[3] @ C, C)
    x0, r0, p = np.array([0.01, -0.02, 0.31, 0.01]), 0.3, 3
    ep = ramp._episodes
    beta0 = ramp._step(ep, observations(x0, p, r0, obs_dim))[0]
    applied = beta0 if delay == 0 else 0.0  # the command that left the delay line over the step
    x1, r1 = A[p] @ x0 + B[p] * applied + D[p], r0 + v * T
    queue = ep.commands.copy()
    beta_ramp = ramp._step(ep, observations(x1, p + 1, r1, obs_dim))
    assert np.abs(ep.d).max() < 1e-12  # the observer saw the model exactly
    design = hold._design_for(hold.nominal_plant, np.tile(-v * T * C, (16, 1)))
    reference = _Episodes([design], delay)
    reference.commands[:] = queue
    beta_hold = hold._step(reference, observations(x1 - r1 * C, p + 1, 0.0, obs_dim))
    assert abs(beta_hold[0]) > 1e-3 and [len(t) for t in ep.osqp_times + reference.osqp_times] == [0, 0]  # no QP
    np.testing.assert_allclose(beta_ramp, beta_hold, rtol=1e-8, atol=1e-11)


def test_osqp_is_handed_the_warm_start_the_envelope_flag_and_its_failures_are_counted():
    """Two steps of two episodes that need OSQP each time (20 cm off the target: the fin limit alone; a reference past
    the soft envelope):
    what `_step` hands each episode's QP, recorded: the first solve starts from the LQR loop's moves
    (`free_warm_start` of -K-loop moves computed here from the design's free response), the second from the first's
    shifted solution; the set-up and the solve get the envelope flag of the episode (False, True); and the failure count
    is the number of solves that returned not ok."""
    mpc, obs_dim = controller()
    design = mpc.nominal_design
    A, B, D = mpc.model.A, mpc.model.B, mpc.model.D
    base_x, z_env, H = design.orbit.base_x, mpc.envelope[2], design.qp.horizon
    ep = _Episodes([design] * 2, mpc.delay_steps)
    records = [{"warm": [], "ok": [], "flags": [], "shifted": []} for _ in range(2)]
    for qp, rec in zip(ep.qps, records):
        solve, set_up, shifted = qp.solve, qp.set_up, qp.shifted_warm_start

        def spy_solve(p0, dx0, x_along, u_along, warm, envelope, solve=solve, rec=rec):
            rec["warm"].append(warm)
            rec["flags"].append(("solve", envelope))
            du, ok = solve(p0, dx0, x_along, u_along, warm, envelope)
            rec["ok"].append(ok)
            return du, ok

        def spy_set_up(p0, envelope, set_up=set_up, rec=rec):
            rec["flags"].append(("set_up", envelope))
            return set_up(p0, envelope)

        def spy_shifted(shifted=shifted, rec=rec):
            rec["shifted"].append(shifted())
            return rec["shifted"][-1]

        qp.solve, qp.set_up, qp.shifted_warm_start = spy_solve, spy_set_up, spy_shifted
    xs = np.array([base_x[0] + [0.0, 0.0, 0.2, 0.0], base_x[0] + [0.0, 0.0, 1.05 * z_env, 0.0]])
    references = np.array([0.0, 1.05 * z_env])
    dx0 = xs - references[:, None] * mpc.model.C - base_x[0]
    beta = mpc._step(ep, observations(xs, 0, references, obs_dim))
    xs = np.array([A[0] @ x + B[0] * b + D[0] for x, b in zip(xs, beta)])
    mpc._step(ep, observations(xs, 1, references, obs_dim))
    for i, rec in enumerate(records):
        assert len(rec["warm"]) == 2  # OSQP on both steps
        first = design.qp.spawn().free_warm_start((design.free[0] @ dx0[i])[:H])
        for got, want in zip(rec["warm"][0], first):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
        assert rec["warm"][1] is rec["shifted"][0]
        assert rec["flags"] == [("set_up", bool(i)), ("solve", bool(i))] * 2
        assert ep.failures[i] == sum(not ok for ok in rec["ok"])


def test_at_the_margins_of_the_limits_the_checks_add_the_free_moves_to_the_orbit():
    """Two episodes whose LQR-loop moves keep every limit only because the checks add them to the orbit's values (a
    sign error would break one): above the target by 99.9 % of the largest offset whose moves u_k + f_k stay inside the
    fin limit (computed here from the design's free response; u_k - f_k would not); and 5 cm above (nearer the surface
    than) a reference 0.03 % inside the soft envelope, whose predicted return to the reference stays inside it (the orbit
    minus that return would leave it). Neither needs OSQP; the moves are the LQR loop's first ones."""
    mpc, obs_dim = controller()
    design = mpc.nominal_design
    H, M, z_env = design.qp.horizon, mpc.max_bias_angle, mpc.envelope[2]
    base_x, base_u = design.orbit.base_x, design.orbit.base_u
    e = np.array([0.0, 0.0, 1.0, 0.0])
    f = (design.free[0] @ e)[:H]  # the free moves per m of z offset
    u = base_u[np.arange(H) % 16]
    # the offsets dz < 0 with |u + f dz| <= M for every k
    largest = max((-M - u[k]) / f[k] if f[k] > 0 else (M - u[k]) / f[k] for k in range(H))
    dz = 0.999 * largest
    assert dz < 0 and np.all(np.abs(u + f * dz) <= M) and np.any(np.abs(u - f * dz) > M)
    reference = (1.0 - 3e-4) * z_env - base_x[0, 2]
    xs = [base_x[0] + dz * e, base_x[0] + (reference - 0.05) * e]
    ep = _Episodes([design] * 2, mpc.delay_steps)
    beta = mpc._step(ep, observations(xs, 0, [0.0, reference], obs_dim))
    assert [len(t) for t in ep.osqp_times] == [0, 0]
    np.testing.assert_allclose(beta, [u[0] + f[0] * dz, u[0] - 0.05 * f[0]], rtol=1e-9, atol=1e-12)
