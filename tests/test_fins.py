"""bauv_gym.fins: the eq. 2.6 basis and the eq. 2.7 Fourier fin sum against the thesis's printed coefficients."""

import math

import gymnasium as gym
import numpy as np
import pytest

from bauv_gym.fins import fin_load, fin_load_table, fourier_basis, net_fin_load
from bauv_gym.params import FINS_SEC_3_3, FINS_SEC_6_4

from helpers import PHI_AT_PI_6, S3, SEC_3_3_FINS, SEC_6_4_FINS, _series


def test_fourier_basis_is_eq_2_6():
    np.testing.assert_allclose(fourier_basis(16 * math.pi, 1 / 96), PHI_AT_PI_6, atol=1e-15)


@pytest.mark.parametrize("fins, thesis", [(FINS_SEC_3_3, SEC_3_3_FINS), (FINS_SEC_6_4, SEC_6_4_FINS)], ids=["sec3.3", "sec6.4"])
@pytest.mark.parametrize("beta", [0.0, 0.3, -0.5])
def test_fin_force_and_moment_are_the_eq_2_7_fourier_sum(fins, thesis, beta):
    row = fin_load_table(fins, 2 * math.pi * 8.0, 1 / 96)
    force, moment = fin_load(row, beta)
    assert force == pytest.approx(_series(thesis["f_a"], thesis["f_b"], beta), rel=1e-12, abs=1e-12)
    assert moment == pytest.approx(_series(thesis["m_a"], thesis["m_b"], beta), rel=1e-12, abs=1e-12)


def test_fin_force_sec_3_3_typed_out_at_t_0_and_pi_6():
    # t = 0: phi = (1, 0, 1, 0, 1, 0, 1, 0, 1); beta = 0.2 rad
    f_a_cos = 0 - 43.6632 + 0.6215 - 10.1777 + 0.6992
    f_b_cos = 68.9975 - 16.4704 - 19.5864 - 2.2257 + 4.8966
    force, _ = fin_load(fin_load_table(FINS_SEC_3_3, 16 * math.pi, 0.0), 0.2)
    assert force == pytest.approx(f_a_cos + 0.2 * f_b_cos, rel=1e-12)
    # t = 1/96 s at 8 Hz, beta = 0: the f_a entries weighted by PHI_AT_PI_6, written out
    by_hand = (-40.0893 * 0.5 - 43.6632 * S3 - 0.3885 * S3 + 0.6215 * 0.5 + 6.2154 * 1.0
               - 10.1777 * 0.0 - 0.1554 * S3 + 0.6992 * -0.5)
    force, _ = fin_load(fin_load_table(FINS_SEC_3_3, 16 * math.pi, 1 / 96), 0.0)
    assert force == pytest.approx(by_hand, rel=1e-12)


def test_net_fin_load_of_both_fins():
    f_p, m_p = net_fin_load(7.0, 0.3, 0.15)  # sec. 2.2: f_pd = -2 f, m_pd = 2 (d_cg f + m)
    assert f_p == -14.0 and m_p == pytest.approx(2 * (0.15 * 7.0 + 0.3), rel=1e-15)


@pytest.mark.parametrize("env_id, d_cg", [("BAUVDive-v0", 0.15), ("BAUVYaw-v0", 0.02)])
def test_env_reports_the_net_fin_load_of_the_printed_coefficients(env_id, d_cg):
    """At reset (t = 0, beta = 0): f = sum of the cosine entries of f_a; info holds f_p, m_p."""
    env = gym.make(env_id)
    _, info = env.reset(seed=0, options={"fin_scale": 1.0})
    f = 0 - 43.6632 + 0.6215 - 10.1777 + 0.6992
    m = 0 + 0.4895 - 0.0054 - 0.0925 - 0.0054
    assert info["fin_force"] == pytest.approx(-2 * f, rel=1e-12)
    assert info["fin_moment"] == pytest.approx(2 * (d_cg * f + m), rel=1e-12)
