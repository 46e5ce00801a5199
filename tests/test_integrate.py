"""bauv_gym.integrate: the RK4 control step."""

import numpy as np

from bauv_gym.dynamics import dive_derivatives
from bauv_gym.fins import fin_load_table
from bauv_gym.params import DivePlant, dive_coefficients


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
