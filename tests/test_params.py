"""bauv_gym.params: every thesis constant against a transcription typed here from the thesis.

Source: S. Ramasamy, MSc thesis, UNLV 2009. The numbers below (and the fin vectors in tests/helpers.py) were typed from the
thesis text (App. I.1, App. I.2, sec. 3.3, 4.6, 5.3, 6.4), not copied from params.py, so one mistyped digit in either place
fails. Comparisons are exact (==): a printed decimal is the same float whichever way it is typed.
"""

import dataclasses

import pytest

from bauv_gym import params

from helpers import SEC_3_3_FINS, SEC_6_4_FINS


# ----- App. I.1 (repeated in sec. 4.6 and 6.4): dive-plane vehicle, ref. [6] ---------------------
APP_I_1_VEHICLE = {
    "length": 1.282,  # l = 1.282 m
    "mass": 4.1548,  # m = 4.1548 kg
    "inertia_y": 0.5732,  # I_y = 0.5732 kg m^2
    "x_g": 0.0,  # x_G = 0
    "z_g": 0.578802e-8,  # Z_G = 0.578802 x 10^-8 m
    "x_b": 0.0,  # sec. 2.1: (x_B, z_B) = 0
    "z_b": 0.0,
}
# App. I.1 prints the eight primed coefficients with duplicated names; in printed order they are
# read as Z'_qdot, Z'_wdot, Z'_q, Z'_w, M'_qdot, M'_wdot, M'_q, M'_w (docs/model.md reading 1).
APP_I_1_PRIMED_IN_PRINTED_ORDER = (-0.825e-5, -0.825e-5, -0.238e-2, -0.738e-2, -0.16e-3, -0.825e-5, -0.117e-2, 0.314e-2)
PRIMED_FIELDS = ("zp_qdot", "zp_wdot", "zp_q", "zp_w", "mp_qdot", "mp_wdot", "mp_q", "mp_w")

# ----- App. I.2 (repeated in sec. 3.3 and 5.3): yaw-plane vehicle, ref. [35] ---------------------
APP_I_2 = {
    "length": 1.391,  # l = 1.391 m
    "mass": 18.826,  # mass (m) = 18.826 kg
    "inertia_z": 1.77,  # I_z = 1.77 kg m^2
    "x_g": -0.012,  # X_G = -0.012
    "y_g": 0.0,  # Y_G = 0
    "y_rdot": -0.3781,  # Y_rdot
    "y_vdot": -5.6198,  # Y_vdot
    "y_r": 1.1694,  # Y_r
    "y_v": -12.0868,  # Y_v
    "n_rdot": -0.3781,  # N_rdot
    "n_vdot": -0.8967,  # N_vdot
    "n_r": -1.0186,  # N_r
    "n_v": -4.9587,  # N_v
}

# ----- Fin Fourier coefficients, M = 4: SEC_3_3_FINS and SEC_6_4_FINS, typed from the thesis into tests/helpers.py ---------

# ----- fin moment arm d_cg per chapter (m) --------------------------------------------------------
THESIS_D_CG = {
    3: 0.02,  # sec. 3.3: "d_cgy = 0.02 m"
    4: 0.15,  # sec. 4.6: "attached at a distance of d_cgd = 0.15 m"
    5: 0.02,  # sec. 5.3 prints none; the parameters are those of ch. 3 (ref. [15]): sec. 3.3's 0.02 m
    6: 0.02,  # sec. 6.4: "critical and is chosen to be 0.02 m" (its earlier 0.03 m is superseded)
}


@pytest.mark.parametrize("name", sorted(APP_I_1_VEHICLE))
def test_dive_vehicle_constants_match_appendix_i_1(name):
    assert getattr(params.DiveHull(), name) == APP_I_1_VEHICLE[name]


@pytest.mark.parametrize("name, value", list(zip(PRIMED_FIELDS, APP_I_1_PRIMED_IN_PRINTED_ORDER)))
def test_dive_primed_coefficients_match_appendix_i_1(name, value):
    assert getattr(params.DiveHull(), name) == value


def test_dive_hull_has_no_untested_field():
    fields = {f.name for f in dataclasses.fields(params.DiveHull)}
    assert fields == set(APP_I_1_VEHICLE) | set(PRIMED_FIELDS)


@pytest.mark.parametrize("name", sorted(APP_I_2))
def test_yaw_hull_constants_match_appendix_i_2(name):
    assert getattr(params.YawHull(), name) == APP_I_2[name]


def test_yaw_hull_has_no_untested_field():
    assert {f.name for f in dataclasses.fields(params.YawHull)} == set(APP_I_2)


@pytest.mark.parametrize(
    "fin_set, thesis",
    [("sec3.3", SEC_3_3_FINS), ("sec6.4", SEC_6_4_FINS)],
)
@pytest.mark.parametrize("vector", ["f_a", "f_b", "m_a", "m_b"])
def test_fin_coefficients_match_the_printed_vectors(fin_set, thesis, vector):
    fins = params.FIN_SETS[fin_set]
    got = getattr(fins, vector)
    assert len(got) == 9  # M = 4: 2M + 1 entries, sec. 3.3 / eq. 2.6
    for i, (ours, printed) in enumerate(zip(got, thesis[vector])):
        assert ours == printed, f"{fin_set} {vector}[{i}] = {ours}, thesis prints {printed}"


def test_fin_sets_are_the_two_printed_ones_and_the_module_constants():
    assert set(params.FIN_SETS) == {"sec3.3", "sec6.4"}
    assert params.FIN_SETS["sec3.3"] is params.FINS_SEC_3_3 and params.FIN_SETS["sec6.4"] is params.FINS_SEC_6_4
    # as_matrix keeps the (f_a, f_b, m_a, m_b) column order
    mat = params.FINS_SEC_6_4.as_matrix()
    assert mat[1, 0] == -6.8175 and mat[0, 1] == 74.3671 and mat[2, 2] == 0.1193 and mat[8, 3] == 0.0263


@pytest.mark.parametrize("chapter", sorted(THESIS_D_CG))
def test_d_cg_per_chapter(chapter):
    assert params.D_CG_BY_CHAPTER[chapter] == THESIS_D_CG[chapter]


def test_plant_defaults_forward_speed_fin_frequency_and_arms():
    # App. I / sec. 4.6 / 5.3: U = 0.8 m/s; sec. 3.3, 4.6 and 6.4: fins at 8 Hz; M = 4 (sec. 2.2).
    assert params.Environment().forward_speed == 0.8
    assert params.NUM_HARMONICS == 4 and params.NUM_FOURIER == 9
    dive, yaw = params.DivePlant(), params.YawPlant()
    assert dive.fin_frequency == 8.0 and yaw.fin_frequency == 8.0
    assert dive.d_cg == 0.15  # sec. 4.6 (the ch. 4 dive plant is the default)
    assert yaw.d_cg == 0.02  # sec. 3.3
    assert dive.fins is params.FINS_SEC_3_3 and yaw.fins is params.FINS_SEC_3_3
    assert dive.fin_omega == pytest.approx(16.0 * 3.141592653589793, rel=1e-15)  # w_f = 2 pi f


def test_dimensional_dive_coefficients_are_the_eq_2_3_factors():
    """Eq. 2.3: 0.5 rho l^k times each primed coefficient (rho = 1000, docs/model.md reading 10)."""
    c = params.dive_coefficients(params.DivePlant())
    l, half = 1.282, 0.5 * 1000.0
    expected = {
        "z_qdot": half * l**4 * -0.825e-5,
        "z_wdot": half * l**3 * -0.825e-5,
        "z_q": half * l**3 * -0.238e-2,
        "z_w": half * l**2 * -0.738e-2,
        "m_qdot": half * l**5 * -0.16e-3,
        "m_wdot": half * l**4 * -0.825e-5,
        "m_q": half * l**4 * -0.117e-2,
        "m_w": half * l**3 * 0.314e-2,
        "z_gb_weight": 0.578802e-8 * 4.1548 * 9.81,
        "x_gb_weight": 0.0,
        "speed": 0.8,
        "d_cg": 0.15,
    }
    for name, value in expected.items():
        assert getattr(c, name) == pytest.approx(value, rel=1e-12, abs=1e-300), name
