"""Physics: linearisation vs finite differences, RK4 vs solve_ivp, fin model properties."""

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from benchmarks.studies.accuracy import CASES, rk4_vs_solve_ivp
from bauv_gym.dynamics import dive_derivatives, yaw_derivatives
from bauv_gym.fins import fin_load, fin_load_table
from bauv_gym.integrate import held_inputs, rk4_control_step
from bauv_gym.linearize import linear_model, sampled_model
from bauv_gym.params import (
    FINS_SEC_3_3,
    FINS_SEC_6_4,
    DivePlant,
    FinCoefficients,
    YawPlant,
    dive_coefficients,
    yaw_coefficients,
)

PLANTS = [
    (DivePlant(), dive_derivatives, dive_coefficients, 4),
    (DivePlant(fins=FINS_SEC_6_4, d_cg=0.02), dive_derivatives, dive_coefficients, 4),
    (YawPlant(), yaw_derivatives, yaw_coefficients, 3),  # (v, r, psi); X, Y do not feed back
]


def _jacobian(fun, x0, eps=1e-6):
    cols = []
    for i in range(len(x0)):
        dx = np.zeros_like(x0)
        dx[i] = eps
        cols.append((fun(x0 + dx) - fun(x0 - dx)) / (2 * eps))
    return np.column_stack(cols)


@pytest.mark.parametrize("plant, derivatives, coefficients, n", PLANTS)
def test_linearisation_matches_finite_differences(plant, derivatives, coefficients, n):
    c = coefficients(plant)
    n_full = 4 if isinstance(plant, DivePlant) else 5
    lin = linear_model(plant)

    def f_x(x):
        full = np.zeros(n_full)
        full[:n] = x
        return derivatives(full, 0.0, 0.0, c)[:n]

    def f_u(u):
        return derivatives(np.zeros(n_full), u[0], u[1], c)[:n]

    np.testing.assert_allclose(_jacobian(f_x, np.zeros(n)), lin.A, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(_jacobian(f_u, np.zeros(2)), lin.B_v, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("plant, derivatives, coefficients, n", PLANTS)
def test_design_input_is_fin_mean_effect(plant, derivatives, coefficients, n):
    """B = B_v (f_b[0], m_b[0]): d x_dot / d beta averaged over a fin period."""
    lin = linear_model(plant)
    t = np.linspace(0, 1 / plant.fin_frequency, 512, endpoint=False)
    table = fin_load_table(plant.fins, plant.fin_omega, t)
    mean_slope = np.array([table[:, 1].mean(), table[:, 3].mean()])
    np.testing.assert_allclose(lin.B, lin.B_v @ mean_slope, rtol=1e-10, atol=1e-12)


def test_fin_force_periodic_and_affine_in_bias():
    plant = DivePlant(fin_frequency=6.0)
    t = np.linspace(0, 0.7, 101)
    table = fin_load_table(plant.fins, plant.fin_omega, t)
    shifted = fin_load_table(plant.fins, plant.fin_omega, t + 1 / plant.fin_frequency)
    np.testing.assert_allclose(table, shifted, atol=1e-10)
    f0, m0 = fin_load(table, 0.0)
    f1, m1 = fin_load(table, 0.1)
    f2, m2 = fin_load(table, 0.3)
    np.testing.assert_allclose(f2 - f0, 3 * (f1 - f0), atol=1e-10)
    np.testing.assert_allclose(m2 - m0, 3 * (m1 - m0), atol=1e-12)
    # phi(0) = [1, 0, 1, 0, 1, ...]: f(0) = f_a0 + sum of cosine coefficients
    np.testing.assert_allclose(f0[0], sum(FINS_SEC_3_3.f_a[0::2]), atol=1e-12)
    assert not np.allclose(f0, f0[0])  # actually time-varying


@pytest.mark.parametrize("plant, derivatives, coefficients, n", PLANTS)
def test_zero_fins_and_zero_state_stay_at_rest(plant, derivatives, coefficients, n):
    zero = FinCoefficients(*([0.0] * 9,) * 4)
    n_full = 4 if isinstance(plant, DivePlant) else 5
    table = fin_load_table(zero, plant.fin_omega, np.arange(9) * 1e-3)
    x = rk4_control_step(derivatives, np.zeros(n_full), held_inputs(0.3, table.shape[0]), table, 2e-3, coefficients(plant))
    np.testing.assert_array_equal(x[:n], np.zeros(n))


@pytest.mark.parametrize("env_id, amplitude", CASES)
def test_rk4_matches_solve_ivp(env_id, amplitude):
    """10 s of open-loop excitation, beta held per control step; max relative error <= 1e-6."""
    relative = rk4_vs_solve_ivp(env_id, amplitude)
    assert relative.max() <= 1e-6, relative


@pytest.mark.parametrize("plant", [DivePlant(fins=FINS_SEC_6_4, d_cg=0.02), YawPlant(fin_frequency=6.0)])
def test_sampled_model_is_exact_for_linear_plant(plant):
    """Eq. 6.4 from the block exponential equals integrating the linear ODE over one fin period."""
    lin = linear_model(plant)
    fins = plant.fins
    T = 1 / plant.fin_frequency
    beta, x0 = 0.07, np.linspace(0.1, -0.2, lin.A.shape[0])

    def rhs(t, x):
        f, m = fin_load(fin_load_table(fins, plant.fin_omega, t), beta)
        return lin.A @ x + lin.B_v @ np.array([f, m])

    sol = scipy.integrate.solve_ivp(rhs, (0, T), x0, rtol=1e-12, atol=1e-14, method="DOP853")
    sm = sampled_model(plant)
    np.testing.assert_allclose(sm.A_d @ x0 + sm.B_d * beta + sm.D_d, sol.y[:, -1], rtol=1e-8, atol=1e-11)
    np.testing.assert_allclose(sm.A_d, scipy.linalg.expm(lin.A * T), rtol=1e-12, atol=1e-14)
