"""Tests of flexlib.beam: Eqs. (B.1)-(B.8), (B.19) and the clamped-free eigenfrequencies."""
import math

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

import flexlib as fl
from flexlib.models.beam import Beam, HollowRect, clamped_free_lambdas


@pytest.fixture(scope="module")
def beam():
    return fl.lab.paper_b_beam()


def test_paper_b_beam_numbers(beam):
    # Eq. (B.19) by hand: (0.04^4 - 0.036^4) / 12
    assert beam.section.second_moment == pytest.approx((0.04 ** 4 - 0.036 ** 4) / 12, rel=1e-12)
    assert beam.section.second_moment == pytest.approx(7.337e-8, rel=2e-4)
    assert beam.EI == pytest.approx(5063, rel=2e-4)
    assert beam.mass == pytest.approx(1.904, abs=5e-4)
    # Sec. B.3: analytic end-load deflection under 4.5 kg is 0.0363 m
    assert round(beam.end_load_tip_deflection(4.5 * 9.81), 4) == 0.0363


def test_solid_limit_of_hollow_section():
    # a very thin wall -> I ~ perimeter formula; thick wall close to half width -> close to the solid square
    s = HollowRect(0.04, 0.06, 0.0199999)
    assert s.second_moment == pytest.approx(0.04 * 0.06 ** 3 / 12, rel=1e-3)
    t = 1e-6
    thin = HollowRect(0.04, 0.06, t)
    # thin-walled: I = t H^2 (H/6 + W/2)
    assert thin.second_moment == pytest.approx(t * 0.06 ** 2 * (0.06 / 6 + 0.04 / 2), rel=1e-3)


def _cantilever_tip(load):
    """Tip deflection and slope of EI w'''' = -q with w(0)=w'(0)=0, M(L)=V(L)=0 (+ end force), via sympy."""
    x, L, EI, q, F = sp.symbols("x L EI q F", positive=True)
    # bending moment about a section at x (sagging negative): uniform load q and end force F, both downward
    M = -(q * (L - x) ** 2 / 2 if load == "q" else F * (L - x))
    w1 = sp.integrate(M / EI, (x, 0, x))          # slope, w'(0) = 0
    w = sp.integrate(w1, (x, 0, x))               # deflection, w(0) = 0
    return sp.simplify(-w.subs(x, L)), sp.simplify(-w1.subs(x, L)), (L, EI, q, F)


def test_b1_to_b4_against_integrated_curvature(beam):
    d_q, s_q, (L, EI, q, F) = _cantilever_tip("q")
    d_F, s_F, _ = _cantilever_tip("F")
    assert sp.simplify(d_q - q * L ** 4 / (8 * EI)) == 0          # Eq. (B.1)
    assert sp.simplify(s_q - q * L ** 3 / (6 * EI)) == 0          # Eq. (B.2)
    assert sp.simplify(d_F - F * L ** 3 / (3 * EI)) == 0          # Eq. (B.3)
    assert sp.simplify(s_F - F * L ** 2 / (2 * EI)) == 0          # Eq. (B.4)
    subs = {L: beam.length, EI: beam.EI, q: beam.uniform_load(), F: 30.0}
    assert beam.uniform_load_tip_deflection() == pytest.approx(float(d_q.subs(subs)), rel=1e-12)
    assert beam.uniform_load_tip_slope() == pytest.approx(float(s_q.subs(subs)), rel=1e-12)
    assert beam.end_load_tip_deflection(30.0) == pytest.approx(float(d_F.subs(subs)), rel=1e-12)
    assert beam.end_load_tip_slope(30.0) == pytest.approx(float(s_F.subs(subs)), rel=1e-12)


def test_b5_superposition_and_b6_to_b8(beam):
    F = 4.5 * 9.81
    assert beam.tip_deflection(4.5) == pytest.approx(beam.uniform_load_tip_deflection()
                                                     + beam.end_load_tip_deflection(F))
    assert beam.tip_slope(4.5) == pytest.approx(beam.uniform_load_tip_slope() + beam.end_load_tip_slope(F))
    assert beam.tip_deflection(4.5, self_weight=False) == pytest.approx(beam.end_load_tip_deflection(F))
    # (B.6): k_A = F L / slope ; (B.7) equals (B.4); (B.8) is 3/2 of (B.3)
    assert beam.equivalent_stiffness == pytest.approx(F * beam.length / beam.end_load_tip_slope(F))
    assert beam.one_element_tip_deflection(F) == pytest.approx(1.5 * beam.end_load_tip_deflection(F))


def test_bad_input_names_parameter():
    for args, name in [((0, 0.04, 0.002), "width"), ((0.04, -1, 0.002), "height"),
                       ((0.04, 0.04, 0.0), "wall"), ((0.04, 0.04, 0.02), "wall"),
                       ((0.04, 0.04, 0.03), "wall"), ((float("nan"), 0.04, 0.002), "width")]:
        with pytest.raises(ValueError, match=name):
            HollowRect(*args)
    s = HollowRect(0.04, 0.04, 0.002)
    for kw, name in [(dict(length=0), "length"), (dict(density=-2700), "density"),
                     (dict(youngs_modulus=float("nan")), "youngs_modulus")]:
        args = dict(length=2.32, section=s, density=2700.0, youngs_modulus=69e9)
        args.update(kw)
        with pytest.raises(ValueError, match=name):
            Beam(**args)
    b = Beam(2.32, s, 2700.0, 69e9)
    with pytest.raises(ValueError, match="tip_mass_kg"):
        b.tip_deflection(-1.0)
    with pytest.raises(ValueError, match="force"):
        b.end_load_tip_deflection(float("nan"))


def test_clamped_free_roots():
    lam = clamped_free_lambdas(4)
    np.testing.assert_allclose(lam, [1.875104, 4.694091, 7.854757, 10.995541], atol=2e-6)
    np.testing.assert_allclose(np.cos(lam) * np.cosh(lam), -1.0, atol=1e-8)
    # tip mass equal to the beam mass: beta L = 1.24792 (Blevins, Formulas for natural frequency, Table 8-8)
    assert clamped_free_lambdas(1, 1.0)[0] == pytest.approx(1.24792, abs=2e-5)


def test_tip_body_lowers_frequency_and_matches_rayleigh(beam):
    f0 = beam.eigenfrequencies_hz(1)[0]
    f_m = beam.eigenfrequencies_hz(1, tip_mass_kg=2.5)[0]
    f_mj = beam.eigenfrequencies_hz(1, tip_mass_kg=2.5, tip_inertia=0.01)[0]
    assert f_mj < f_m < f0
    # heavy tip mass: Rayleigh with the static end-load shape, k = 3EI/L^3, m_eff = M + 33/140 m
    M = 20.0
    k = 3 * beam.EI / beam.length ** 3
    f_r = math.sqrt(k / (M + 33 / 140 * beam.mass)) / (2 * math.pi)
    assert beam.eigenfrequencies_hz(1, tip_mass_kg=M)[0] == pytest.approx(f_r, rel=1e-3)


def test_eigenfrequencies_match_independent_fe(beam):
    """The continuous eigenfrequencies against an independent cubic-Hermite FE model.

    Error estimate: the FE (Rayleigh-Ritz) frequency is an upper bound that converges as O(h^4) (eigenvalue error
    O(h^(2(p-1))) for cubic elements), so halving h divides the error by ~16. Rounding in the generalised
    eigen-solve perturbs lambda_1 relatively by at most ~eps * lambda_max / lambda_1 (half that in f). The ordering
    FE >= exact is only a test where the discretisation error exceeds that bound: on 4 and 8 elements it does by
    >= 20x; on 40 elements mode 1's discretisation error (~1e-11) is below rounding (bound ~6e-7), so there the
    test is agreement within the extrapolated discretisation error plus the rounding bound.
    """
    fem = pytest.importorskip("flexlib.fem")
    eps = np.finfo(float).eps
    for M, J in [(0.0, 0.0), (2.5, 0.0), (4.5, 0.02)]:
        exact = beam.eigenfrequencies_hz(3, M, J)   # roots to xtol 1e-13 on beta L: relative ~1e-13
        err, bound = {}, {}
        for ne in (4, 8, 40):
            fe = fem.Cantilever(beam.length, beam.EI, beam.mass_per_length, ne, tip_mass=M, tip_inertia=J)
            K, Mm = fe.matrices()
            lam = scipy.linalg.eigh(K, Mm, eigvals_only=True)
            err[ne] = fe.eigenfrequencies_hz(3) / exact - 1.0
            bound[ne] = 0.5 * eps * lam[-1] / lam[0] + 1e-12
        for ne in (4, 8):                            # Rayleigh-Ritz upper bound, resolved beyond rounding
            assert np.all(err[ne] > 10 * bound[ne]), (M, J, ne, err[ne], bound[ne])
        ratio = err[4] / err[8]                      # O(h^4): asymptotic ratio 16
        assert np.all((ratio > 12) & (ratio < 17)), (M, J, ratio)
        # 40 elements: discretisation error extrapolated from 8 elements (x (8/40)^4, with 50 % margin) + rounding
        np.testing.assert_array_less(np.abs(err[40]), 1.5 * err[8] * (8 / 40) ** 4 + bound[40])
