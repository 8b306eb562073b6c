"""Transfer-matrix method (flexlib.tmm): analytic limits, agreement with modes.py and fem.py, bad input."""
import math

import numpy as np
import pytest

import flexlib as fl
from flexlib.models import tmm
from flexlib.models.amm import fe_arm


def test_clamped_free_lambdas():
    f = tmm.clamped_mass_frequencies_hz(1.0, 1.0, 1.0, 5)
    lam = np.sqrt(2 * math.pi * f)
    np.testing.assert_allclose(lam[:2], [1.87510, 4.69409], atol=5e-6)
    np.testing.assert_allclose(lam, fl.modes.CLAMPED_FREE_BETA_L, rtol=1e-9)


@pytest.mark.parametrize("m_D, J_D, M_D", [(0.7, 0.05, 0.1), (3.0, 0.0, 0.0), (0.0, 0.2, 0.0), (50.0, 2.0, 5.0)])
def test_agrees_with_clamped_mass_modes(m_D, J_D, M_D):
    md = fl.modes.link_modes(1.3, 7.0, 1.5, m_D, J_D, M_D, 4)
    np.testing.assert_allclose(tmm.clamped_mass_frequencies_hz(7.0, 1.3, 1.5, 4, m_D, J_D, M_D), md.freq_hz,
                               rtol=1e-9)


def test_tip_mass_limits():
    EI, rho, L = 5.0, 2.0, 1.2
    # huge tip mass: one-DOF oscillator sqrt(3EI/L^3 / m) (beam mass negligible)
    m = 1e5
    f1 = tmm.clamped_mass_frequencies_hz(EI, rho, L, 1, m_D=m)[0]
    np.testing.assert_allclose(f1, math.sqrt(3 * EI / L**3 / m) / (2 * math.pi), rtol=1e-4)
    # tip mass lowers every frequency (Rayleigh), and the second tends to the clamped-pinned limit 3.9266
    f0 = tmm.clamped_mass_frequencies_hz(EI, rho, L, 3)
    f = tmm.clamped_mass_frequencies_hz(EI, rho, L, 3, m_D=10.0)
    assert np.all(f < f0)
    lam2 = math.sqrt(2 * math.pi * tmm.clamped_mass_frequencies_hz(EI, rho, L, 2, m_D=m)[1] * L**2
                     / math.sqrt(EI / rho))
    assert abs(lam2 - 3.9266) < 1e-3


def test_locked_arm_agrees_with_fem():
    arm = fl.lab.three_link_arm(2.0)
    f_t = tmm.locked_arm_frequencies_hz(arm, 5)
    f_fe = fe_arm.locked_arm_frequencies(arm, 12, 5)
    np.testing.assert_allclose(f_t[:3], f_fe[:3], rtol=1e-6)      # FE discretisation error < 1e-6 here
    np.testing.assert_allclose(f_t[3:], f_fe[3:], rtol=2e-5)
    assert np.all(f_fe[1:] >= f_t[1:])          # consistent-mass FE bounds from above (f1 agrees to 1e-8)


def test_joint_spring_agrees_with_fem_root_spring():
    ch = tmm.Chain((tmm.JointSpring(500.0), tmm.Segment(1.0, 100.0, 2.0), tmm.PointBody(1.0, 0.01)))
    fe = fl.fem.Cantilever(1.0, 100.0, 2.0, 40, tip_mass=1.0, tip_inertia=0.01, root_spring=500.0)
    np.testing.assert_allclose(ch.frequencies_hz(3), fe.eigenfrequencies_hz(3), rtol=1e-6)


def test_elastic_joints_lower_the_arm_frequencies():
    arm = fl.lab.three_link_arm(2.0)
    stiff = tmm.locked_arm_chain(arm, joint_stiffness=[1e12, 1e12]).frequencies_hz(3)
    soft = tmm.locked_arm_chain(arm, joint_stiffness=[2e4, 2e3]).frequencies_hz(3)
    np.testing.assert_allclose(stiff, tmm.locked_arm_frequencies_hz(arm, 3), rtol=1e-6)
    assert np.all(soft < stiff)


def test_wittrick_williams_count_matches_roots():
    arm = fl.lab.three_link_arm(0.0)
    ch = tmm.locked_arm_chain(arm)
    w = ch.frequencies(4)
    assert [ch.count_below(x) for x in (0.5 * w[0], 1.01 * w[0], 1.01 * w[2], 1.01 * w[3])] == [0, 1, 3, 4]


def test_static_deflection_matches_closed_form_and_fem():
    EI, rho, L, m = 900.0, 1.1, 1.5, 2.0
    g = fl.lab.GRAVITY
    closed = rho * g * L**4 / (8 * EI) + m * g * L**3 / (3 * EI)        # Eqs. (B.1) + (B.3)
    assert tmm.link_chain(EI, rho, L, m).static_tip_deflection() == pytest.approx(closed, rel=1e-12)
    arm = fl.lab.three_link_arm(2.0)
    ne = 4
    K, _ = fe_arm.locked_arm_matrices(arm, ne)
    f = np.zeros(K.shape[0] + 2)                      # full DOF vector, clamp node first
    for i in range(3):
        for e in range(ne):
            a = 2 * (i * ne + e)
            f[a:a + 4] += fl.fem.element_uniform_load(arm.length[i] / ne, -arm.rho_A[i] * g)
        if i > 0:
            f[2 * i * ne] -= arm.hub_masses_kg[i] * g
    f[-2] -= arm.payload_kg * g
    w = np.linalg.solve(K, f[2:])                     # Hermite elements are nodally exact for these loads
    assert tmm.locked_arm_chain(arm).static_tip_deflection() == pytest.approx(-w[-2], rel=1e-10)


def test_bad_input():
    with pytest.raises(ValueError, match="EI"):
        tmm.clamped_mass_frequencies_hz(0.0, 1.0, 1.0, 2)
    with pytest.raises(ValueError, match="length"):
        tmm.clamped_mass_frequencies_hz(1.0, 1.0, -1.0, 2)
    with pytest.raises(ValueError, match="mass_per_length"):
        tmm.clamped_mass_frequencies_hz(1.0, float("nan"), 1.0, 2)
    with pytest.raises(ValueError, match="n_freq"):
        tmm.clamped_mass_frequencies_hz(1.0, 1.0, 1.0, tmm.MAX_FREQ + 1)
    with pytest.raises(ValueError, match="first_moment"):
        tmm.clamped_mass_frequencies_hz(1.0, 1.0, 1.0, 2, m_D=1.0, J_D=0.0, M_D=1.0)
    with pytest.raises(ValueError, match="stiffness"):
        tmm.JointSpring(0.0)


def test_uncertifiable_search_raises(monkeypatch):
    ch = tmm.link_chain(1.0, 1.0, 1.0)
    monkeypatch.setattr(tmm.Chain, "count_below", lambda self, om: 0 if om < 30 else 99)
    with pytest.raises(tmm.TMMCertificationError, match="Wittrick-Williams"):
        ch.frequencies(2)
