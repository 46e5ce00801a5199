"""Ch. 6 adaptive sampled-data depth controller (baselines/adaptive_dive.py)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import numpy.polynomial.polynomial as npoly

import bauv_gym  # noqa: F401  (registers the envs)
from baselines import make_controller
from baselines.adaptive_dive import (
    ORDER,
    THESIS_F_STAR_ROOTS,
    ArxModel,
    NormalisedGradientIdentifier,
    appendix_sylvester,
    arx_from_sampled,
    closed_loop_polynomial,
    default_f_star_roots,
    diophantine_by_convolution,
    run_episode,
    solve_pole_placement,
)
from bauv_gym.linearize import sampled_model

# @pytest.mark.portable on the controller thresholds: `make test-portable` runs them on each BLAS kernel family


def _env(**kwargs):
    return gym.make("BAUVDive-v0", fin_set="sec6.4", reference="exponential", **kwargs)


@pytest.fixture(scope="module")
def nominal_arx() -> ArxModel:
    return arx_from_sampled(sampled_model(_env().unwrapped.nominal_plant))


# A known plant shaped like ours (double pole at 1, a zero outside the unit circle), well conditioned.
KNOWN = ArxModel(
    a=np.poly([1.0, 1.0, 0.5, -0.3])[1:][::-1].copy(),
    b=(0.1 * np.poly([1.5, -0.4, 0.2]))[::-1].copy(),
    d_star=0.0,
)


# ----- pole placement (eq. 6.27, App. II.B) -----------------------------------------------
@pytest.mark.portable
@pytest.mark.parametrize("plant", ["known", "nominal"])
def test_appendix_sylvester_matrix_equals_direct_coefficient_construction(plant, nominal_arx):
    arx = KNOWN if plant == "known" else nominal_arx
    f_star = np.poly(THESIS_F_STAR_ROOTS)
    S, rhs = appendix_sylvester(arx.a, arx.b, f_star[::-1][:8])
    # Direct construction: column j of M holds the z^0..z^7 coefficients of unknown j's polynomial.
    qp = np.convolve(np.concatenate([arx.a, [1.0]]), [-1.0, 1.0])  # (z - 1) P, ascending
    columns = {
        "c0": np.convolve([1.0], qp), "c1": np.convolve([0.0, 1.0], qp), "c2": np.convolve([0.0, 0.0, 1.0], qp),
        **{f"d{i}": np.convolve(np.eye(5)[i], arx.b) for i in range(5)},
    }
    order = ["c0", "d0", "c1", "d1", "c2", "d2", "d3", "d4"]  # the row order of eq. 7.2
    M = np.stack([np.pad(columns[k], (0, 12))[:8] for k in order])
    np.testing.assert_array_equal(S, M)
    known = np.convolve([0.0, 0.0, 0.0, 1.0], qp)[:8]
    np.testing.assert_allclose(rhs, f_star[::-1][:8] - known, rtol=1e-14, atol=1e-15)


@pytest.mark.portable
@pytest.mark.parametrize("roots", [THESIS_F_STAR_ROOTS, (0.9,) * 8, (0.7, 0.8, 0.9, 0.95, 0.5, 0.5, 0.2, 0.0)])
def test_diophantine_solution_reproduces_f_star_exactly(roots):
    f_star = np.poly(roots)
    stab = solve_pole_placement(KNOWN, f_star)
    np.testing.assert_allclose(closed_loop_polynomial(KNOWN, stab), f_star, rtol=0, atol=1e-12)
    other = diophantine_by_convolution(KNOWN, f_star)
    np.testing.assert_allclose(stab.c, other.c, atol=1e-10)
    np.testing.assert_allclose(stab.d, other.d, atol=1e-10)


@pytest.mark.portable
def test_diophantine_on_nominal_sampled_plant_and_why_the_thesis_f_star_fails(nominal_arx):
    ours = np.poly(default_f_star_roots(nominal_arx))
    stab = solve_pole_placement(nominal_arx, ours)
    np.testing.assert_allclose(closed_loop_polynomial(nominal_arx, stab), ours, rtol=0, atol=1e-8)
    # The thesis's fast F* asks for gains of order 1e5 rad/m on this plant: beta saturates at once.
    thesis = solve_pole_placement(nominal_arx, np.poly(THESIS_F_STAR_ROOTS))
    assert np.max(np.abs(thesis.d)) > 1e4 > 1e2 > np.max(np.abs(stab.d))


@pytest.mark.portable
def test_sylvester_guard_keeps_the_previous_stabilizer():
    ctrl = make_controller("adaptive-dive", _env())
    with pytest.raises(np.linalg.LinAlgError):  # N = 0: N and Q_m P share every root
        solve_pole_placement(ArxModel(KNOWN.a, np.zeros(4), 0.0), np.poly(THESIS_F_STAR_ROOTS))
    for _ in range(ORDER):
        ctrl.update(0.0, 0.0)
    before = ctrl.stabilizer
    ctrl.identifier.theta[:ORDER] = 0.0
    ctrl.identifier.gamma = np.zeros((9, 9))  # hold the singular estimate
    ctrl.update(0.0, 0.0)
    assert ctrl.trace[-1].kept_previous and ctrl.guard_hits == 1
    assert ctrl.stabilizer is before


# ----- identifier (eq. 6.14-6.20) ---------------------------------------------------------
@pytest.mark.portable
def test_identifier_converges_to_true_parameters_under_persistent_excitation():
    # Stable known ARX (N = z^3) with a constant disturbance, white-noise input: theta -> theta*.
    a = np.poly([0.9, -0.8, 0.7j, -0.7j]).real[1:][::-1]
    b = np.array([0.0, 0.0, 0.0, 1.0])
    d_star = 0.2
    lam = np.zeros(4)
    theta_star = np.concatenate([b, lam - a, [d_star]])
    ident = NormalisedGradientIdentifier(np.zeros(9), np.eye(9), 1.0, lam)
    rng = np.random.default_rng(0)
    u_hist, y_hist = np.zeros(4), np.zeros(4)  # oldest first
    errors = []
    for k in range(3000):
        y = b @ u_hist - a @ y_hist + (d_star if k >= 4 else 0.0)
        if k >= 4:
            errors.append(abs(ident.update(y).normalised_error))
        u = rng.normal()
        ident.advance(u, y)
        u_hist, y_hist = np.append(u_hist[1:], u), np.append(y_hist[1:], y)
    assert np.max(np.abs(ident.theta - theta_star)) < 1e-4
    assert max(errors[-200:]) < 1e-5 < 1e-1 < max(errors[:50])


@pytest.mark.portable
def test_closed_loop_normalised_error_vanishes_and_signals_stay_bounded():
    env = _env()
    ctrl = make_controller("adaptive-dive", env)
    obs, _ = env.reset(options={"target": 2.0, "fin_scale": 0.75})  # theta_p(0) 60 % too high on b
    ctrl.reset()
    states = []
    for _ in range(int(60.0 / env.unwrapped.control_period)):
        obs, _, terminated, truncated, _ = env.step(ctrl.act(obs))
        states.append(env.unwrapped.state)
        assert not terminated
    eps = np.array([t.normalised_error for t in ctrl.trace[ORDER:]])
    theta = np.array([t.theta for t in ctrl.trace])
    per_second = int(round(1.0 / ctrl.sample_period))
    assert np.all(np.isfinite(eps))
    assert np.max(np.abs(eps[-10 * per_second :])) < 0.05 * np.max(np.abs(eps[: 5 * per_second]))
    assert np.max(np.abs(eps[-10 * per_second :])) < 1e-4
    assert np.max(np.linalg.norm(theta - ctrl.theta0, axis=1)) < 0.1 * np.linalg.norm(ctrl.theta0)
    states = np.array(states)
    assert np.max(np.abs(states[:, 2])) < 3.0 and np.max(np.abs(states[:, 3])) < math.radians(30)
    assert max(abs(t.bias_angle) for t in ctrl.trace) < math.radians(5)


@pytest.mark.portable
def test_adapting_identifier_on_exact_sampled_plant_keeps_loop_bounded():
    # beta regressor in mrad, so that the b entries do adapt (see docs/controllers.md, Chapter 6).
    env = _env()
    ctrl = make_controller("adaptive-dive", env, input_unit=1e-3)
    model = sampled_model(env.unwrapped.nominal_plant)
    x = np.zeros(4)
    for k in range(480):
        r = 2.0 * (1.0 - math.exp(-0.09 * k * model.period))
        beta = ctrl.update(float(model.C @ x), r)
        x = model.A_d @ x + 0.75 * (model.B_d * beta + model.D_d)
    eps = np.array([t.normalised_error for t in ctrl.trace[ORDER:]])
    assert np.max(np.abs(eps[-80:])) < 1e-3 * np.max(np.abs(eps[:40]))
    assert np.max(np.abs(ctrl.identifier.theta - ctrl.theta0)) > 1e-7  # it did adapt
    assert abs(model.C @ x - 2.0) < 0.05


# ----- the closed loop on the nonlinear env ---------------------------------------------
@pytest.mark.portable
@pytest.mark.parametrize("fin_scale", [0.75, 1.0, 1.25])
def test_depth_reaches_the_set_point(fin_scale):
    result = run_episode("exponential", fin_scale, target=2.0)
    assert result.terminated_at is None
    assert result.settle_time is not None and result.settle_time < 45.0
    assert result.steady_error < 0.01
    assert result.max_bias_angle_deg < 5.0


@pytest.mark.portable
def test_beta_is_held_over_each_fin_period():
    env = _env()
    ctrl = make_controller("adaptive-dive", env)
    obs, _ = env.reset(options={"target": 2.0, "fin_scale": 1.0})
    ctrl.reset()
    actions = []
    for _ in range(4 * ctrl.hold_steps):
        action = ctrl.act(obs)
        actions.append(float(action[0]))
        obs, *_ = env.step(action)
    assert ctrl.hold_steps == 16
    blocks = np.array(actions).reshape(4, ctrl.hold_steps)
    assert np.all(blocks == blocks[:, :1]) and len(ctrl.trace) == 4


# ----- bad input --------------------------------------------------------------------------
@pytest.mark.portable
@pytest.mark.parametrize(
    "design, word",
    [
        ({"gamma_scale": 0.0}, "gamma_scale"),
        ({"gamma_scale": 2.0}, "gamma_scale"),
        ({"gamma_scale": float("nan")}, "gamma_scale"),
        ({"k0": 0.0}, "k0"),
        ({"initial_estimate_factor": -1.0}, "initial_estimate_factor"),
        ({"initial_estimate_scope": "all"}, "initial_estimate_scope"),
        ({"f_star_roots": (0.5,) * 7}, "f_star_roots"),
        ({"f_star_roots": (1.0,) * 8}, "f_star_roots"),
        ({"f_star_roots": (0.5j,) + (0.5,) * 7}, "f_star_roots"),
        ({"f_star_roots": "roots"}, "f_star_roots"),
        ({"input_unit": 0.0}, "input_unit"),
        ({"gain": 1.0}, "gain"),
    ],
)
def test_bad_design_arguments_raise_value_error(design, word):
    with pytest.raises(ValueError, match=word):
        make_controller("adaptive-dive", _env(), **design)


@pytest.mark.portable
def test_control_period_must_divide_the_fin_period():
    with pytest.raises(ValueError, match="control_period"):
        make_controller("adaptive-dive", _env(control_period=0.01))
    assert make_controller("adaptive-dive", _env(control_period=0.125 / 4)).hold_steps == 4


# ----- first steps on fixed observations, by hand from the documented law and the design matrices it exposes, the design -----
# itself redone here independently where it is a closed form (the eq. 6.34 Diophantine,
# eq. 6.22-6.34)
def _f32(x):
    return float(np.float32(x))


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
