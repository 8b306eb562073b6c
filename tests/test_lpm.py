"""Tests of flexlib.lpm: the lumped-parameter beam of Eqs. (B.9)-(B.18)."""
import math

import numpy as np
import pytest
import sympy as sp

import flexlib as fl
from flexlib.models.lpm import LumpedBeam, series_stiffness


@pytest.fixture(scope="module")
def beam():
    return fl.lab.paper_b_beam()


def _newton_euler_sympy(n, Ls, m, I, m_tip, J_tip):
    """M(q) and the velocity terms of Eq. (B.18) built literally from the Jacobians of Eq. (B.17)."""
    q = sp.symbols(f"q1:{n + 1}")
    qd = sp.symbols(f"qd1:{n + 1}")
    R = lambda a: sp.Matrix([[sp.cos(a), -sp.sin(a)], [sp.sin(a), sp.cos(a)]])  # noqa: E731
    r_p = sp.Matrix([0, 0])
    Mm = sp.zeros(n, n)
    h = sp.zeros(n, 1)
    qv, qdv = sp.Matrix(q), sp.Matrix(qd)
    bodies = []
    for i in range(n):
        r_s = r_p + R(q[i]) * sp.Matrix([Ls / 2, 0])
        bodies.append((m, r_s, I, i))
        r_p = r_p + R(q[i]) * sp.Matrix([Ls, 0])
    bodies.append((m_tip, r_p, J_tip, n - 1))        # tip body at the free end, rotating with the last segment
    for mass, r, inertia, i in bodies:
        JT = r.jacobian(qv)
        v = JT * qdv
        JR = sp.zeros(1, n)
        JR[0, i] = 1
        Mm += mass * JT.T * JT + inertia * JR.T * JR
        h += JT.T * mass * (v.jacobian(qv) * qdv)     # J_T^T m (dv/dq) q'  (omega x I omega = 0 in the plane)
    return q, qd, Mm, h


def test_mass_matrix_and_velocity_terms_match_jacobian_form(beam):
    lb = LumpedBeam(beam, 3, tip_mass_kg=2.0, tip_inertia=0.03)
    q, qd, Mm, h = _newton_euler_sympy(3, lb.Ls, lb.m_seg, lb.I_seg, 2.0, 0.03)
    rng = np.random.default_rng(1)
    for _ in range(3):
        qv, qdv = rng.normal(0, 0.5, 3), rng.normal(0, 2.0, 3)
        subs = dict(zip(q, qv)) | dict(zip(qd, qdv))
        np.testing.assert_allclose(lb.mass_matrix(qv), np.array(Mm.subs(subs), float), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(lb.velocity_terms(qv, qdv), np.array(h.subs(subs), float).ravel(),
                                   rtol=1e-10, atol=1e-12)
        M = lb.mass_matrix(qv)
        assert np.all(np.linalg.eigvalsh(M) > 0)


def test_series_rule_and_joint_stiffness(beam):
    assert series_stiffness(3.0, 6.0) == pytest.approx(2.0)
    lb = LumpedBeam(beam, 4)
    k = 2 * beam.EI / (beam.length / 4)                         # Eq. (B.9)
    np.testing.assert_allclose(lb.joint_stiffness, [k, k / 2, k / 2, k / 2])   # Eq. (B.10)
    lb = LumpedBeam.from_identified(beam, 4, k_tE=3000.0, c_tE=0.1, beta=2.0)
    assert lb.k == pytest.approx(4 * 3000.0)                    # Eq. (B.13)
    assert lb.c == pytest.approx(2.0 * 4 * 0.1)                 # Eq. (B.23)
    np.testing.assert_allclose(lb.joint_damping, [0.8, 0.4, 0.4, 0.4])        # Eq. (B.11)


def test_two_segment_statics_by_hand(beam):
    # n_s = 2, small angles: joint moments from statics, angles M_i / k_i, tip = L_s (2 th1 + th2)
    Ls, k, g = beam.length / 2, 4 * beam.EI / beam.length, 9.81
    m2 = beam.mass / 2
    th1 = (m2 * g * Ls / 2 + m2 * g * 1.5 * Ls) / k
    th2 = m2 * g * Ls / 2 / (k / 2)
    lb = LumpedBeam(beam, 2)
    assert lb.static_tip_deflection(0.0, linear=True) == pytest.approx(Ls * (2 * th1 + th2), rel=1e-12)
    F = 4.5 * g
    th1e, th2e = F * 2 * Ls / k, F * Ls / (k / 2)
    d_e = lb.static_tip_deflection(4.5, self_weight=False, linear=True)
    assert d_e == pytest.approx(Ls * (2 * th1e + th2e), rel=1e-12)
    # the nonlinear equilibrium differs from the linear one only at second order in the angles
    assert abs(lb.static_tip_deflection(4.5) - lb.static_tip_deflection(4.5, linear=True)) < 1e-4


def test_one_segment_limits(beam):
    F = 4.5 * 9.81
    lb = LumpedBeam(beam, 1)
    # one element, Eq. (B.8): F L^3 / (2 EI); own weight at L/2: m g L^3 / (4 EI)
    assert lb.static_tip_deflection(4.5, self_weight=False, linear=True) == pytest.approx(
        beam.one_element_tip_deflection(F), rel=1e-12)
    assert lb.static_tip_deflection(0.0, linear=True) == pytest.approx(
        beam.mass * 9.81 * beam.length ** 3 / (4 * beam.EI), rel=1e-12)
    # load lumped into the segment's centre of mass (L/2) halves the end-load deflection
    lc = LumpedBeam(beam, 1, tip_load_at="segment_com")
    assert lc.static_tip_deflection(4.5, self_weight=False, linear=True) == pytest.approx(
        F * beam.length ** 3 / (4 * beam.EI), rel=1e-12)
    # one rigid rod on a spring: w^2 = (k - g b sin phi*) / (m L^2/3 + M L^2)
    lt = LumpedBeam(beam, 1, tip_mass_kg=2.0)
    q0 = lt.static_equilibrium()
    b = beam.mass * beam.length / 2 + 2.0 * beam.length
    w2 = (lt.k - 9.81 * b * math.sin(q0[0])) / (beam.mass * beam.length ** 2 / 3 + 2.0 * beam.length ** 2)
    assert lt.natural_frequencies_hz()[0] == pytest.approx(math.sqrt(w2) / (2 * math.pi), rel=1e-12)


@pytest.mark.parametrize("tip_mass", [0.0, 4.5])
def test_statics_converge_to_euler_bernoulli(beam, tip_mass):
    exact_u = beam.uniform_load_tip_deflection()
    exact_e = beam.end_load_tip_deflection(tip_mass * 9.81)
    errs = []
    for n in (5, 10, 20, 40):
        lb = LumpedBeam(beam, n)
        d = lb.static_tip_deflection(tip_mass, linear=True)
        errs.append(d - (exact_u + exact_e))
    errs = np.array(errs)
    assert np.all(errs > 0)                       # trapezoidal compliance overestimates the deflection
    np.testing.assert_allclose(errs[:-1] / errs[1:], 4.0, rtol=0.05)     # second-order convergence
    assert abs(errs[-1]) / (exact_u + exact_e) < 2e-3


def test_frequencies_converge_to_euler_bernoulli(beam):
    f_ref = beam.eigenfrequencies_hz(2, tip_mass_kg=2.5, tip_inertia=0.01)
    prev = None
    for n in (10, 20, 40):
        f = LumpedBeam(beam, n, tip_mass_kg=2.5, tip_inertia=0.01, g=1e-9).natural_frequencies_hz(2)
        err = np.abs(f / f_ref - 1)
        if prev is not None:
            assert np.all(err < prev)
        prev = err
    assert prev[0] < 1e-3 and prev[1] < 1e-2


def test_static_equals_damped_dynamic_steady_state(beam):
    lb = LumpedBeam(beam, 3, segment_damping=300.0, tip_mass_kg=1.0)   # first mode zeta ~ 0.3
    t = np.linspace(0.0, 4.0, 81)
    res = lb.simulate(t)
    q_static = lb.static_equilibrium()
    np.testing.assert_allclose(res.q[-1], q_static, rtol=1e-6, atol=1e-9)
    assert res.tip_deflection[-1] == pytest.approx(lb.static_tip_deflection(1.0), rel=1e-6)
    assert np.max(np.abs(res.qd[-1])) < 1e-6


def test_energy_conserved_without_damping(beam):
    lb = LumpedBeam(beam, 3, tip_mass_kg=1.5, tip_inertia=0.01)
    q0 = np.array([0.05, -0.02, 0.08])
    qd0 = np.array([0.0, 1.0, -2.0])
    res = lb.simulate(np.linspace(0, 0.4, 41), q0, qd0, method="DOP853", rtol=1e-11, atol=1e-13)
    E = np.array([lb.energy(q, qd) for q, qd in zip(res.q, res.qd)])
    assert np.ptp(E) < 1e-8 * max(1.0, abs(E[0]))
    # ... and damping dissipates it
    res_d = lb.with_(segment_damping=5.0).simulate(np.linspace(0, 0.4, 41), q0, qd0)
    E_d = np.array([lb.energy(q, qd) for q, qd in zip(res_d.q, res_d.qd)])
    assert E_d[-1] < E_d[0] and np.all(np.diff(E_d) < 1e-9)


def test_drop_response_oscillates_about_unloaded_equilibrium(beam):
    lb = LumpedBeam(beam, 4, segment_damping=5.0)
    r = lb.drop_response(loaded_tip_kg=7.0, unloaded_tip_kg=2.5, t_end=1.0, t_drop=0.2, dt=2e-3)
    assert r.tip_deflection[0] == pytest.approx(lb.static_tip_deflection(7.0), rel=1e-9)
    after = r.t > 0.2
    d0, d1 = lb.static_tip_deflection(2.5), lb.static_tip_deflection(7.0)
    # undamped first swing would reach 2 d0 - d1; the tip must rise above the new equilibrium
    assert r.tip_deflection[after].min() < d0 < d1
    assert r.tip_deflection[after].min() > 2 * d0 - d1 - 1e-4


def test_damped_modes_report_damping(beam):
    lb = LumpedBeam(beam, 5, segment_damping=2.0, tip_mass_kg=2.5)
    f_d, zeta = lb.damped_modes()
    f_n = lb.natural_frequencies_hz(2)
    assert 0 < zeta[0] < 0.2
    assert f_d[0] == pytest.approx(f_n[0] * math.sqrt(1 - zeta[0] ** 2), rel=2e-3)


def test_bad_input(beam):
    for n in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="n_segments"):
            LumpedBeam(beam, n)
    with pytest.raises(ValueError, match="tip_mass_kg"):
        LumpedBeam(beam, 3).static_tip_deflection(-1.0)
    with pytest.raises(ValueError, match="tip_load_at"):
        LumpedBeam(beam, 3, tip_load_at="middle")
    with pytest.raises(ValueError, match="segment_stiffness"):
        LumpedBeam(beam, 3, segment_stiffness=0.0)
    with pytest.raises(ValueError, match="k_tE"):
        LumpedBeam.from_identified(beam, 3, k_tE=float("nan"))
    with pytest.raises(TypeError, match="beam"):
        LumpedBeam("beam", 3)
    with pytest.raises(ValueError, match="t_eval"):
        LumpedBeam(beam, 3).simulate([0.0, 0.0])


def test_tip_body_at_segment_centre_stiffens_the_model(beam):
    # lumping the tip body into the last segment's centre (the thesis's reading) shortens its lever arm:
    # static deflection drops and the first frequency rises; the 'tip' placement tracks Euler-Bernoulli
    at_tip = LumpedBeam(beam, 10, tip_mass_kg=2.5)
    at_com = LumpedBeam(beam, 10, tip_mass_kg=2.5, tip_load_at="segment_com")
    assert at_com.static_tip_deflection(2.5) < at_tip.static_tip_deflection(2.5)
    f_tip, f_com = at_tip.natural_frequencies_hz(1)[0], at_com.natural_frequencies_hz(1)[0]
    f_eb = beam.eigenfrequencies_hz(1, tip_mass_kg=2.5)[0]
    assert f_com > 1.05 * f_tip
    assert abs(f_tip / f_eb - 1) < 0.005


def test_drop_response_settling_from_straight_reaches_loaded_equilibrium(beam):
    # the thesis's procedure: straight start, heavy pre-drop damping, then the drop
    lb = LumpedBeam(beam, 2, segment_damping=400.0)
    r = lb.drop_response(loaded_tip_kg=4.5, unloaded_tip_kg=0.0, t_end=3.0, t_drop=2.5, dt=5e-3,
                         predrop_damping_factor=1.0, settle_from_straight=True)
    before = r.t < 2.5
    assert r.tip_deflection[0] == pytest.approx(0.0, abs=1e-12)
    assert r.tip_deflection[before][-1] == pytest.approx(lb.static_tip_deflection(4.5), rel=1e-4)
    assert r.tip_deflection[-1] < lb.static_tip_deflection(4.5)


@pytest.mark.parametrize("bad", [0, -1, 11, 2.5, True])
def test_natural_frequencies_reject_a_bad_mode_count(beam, bad):
    lb = LumpedBeam(beam, n_segments=10)
    with pytest.raises(ValueError, match="n_modes"):
        lb.natural_frequencies_hz(bad)
