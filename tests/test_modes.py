"""Clamped-mass modes (Paper C, Eqs. (C.20)-(C.53)): analytic limits, an independent FE check, invariants."""
import math

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import quad
from scipy.optimize import brentq

import flexlib as fl
from flexlib.models.modes import characteristic, characteristic_thesis_c39, link_modes


def _scan_roots(f, n, hi, step=1e-3, lo=1e-5):
    """Reference roots by a dense sign-change scan, independent of flexlib's root finder."""
    x = np.concatenate([np.geomspace(lo, 0.1, 2000), np.arange(0.1, hi, step)])
    y = f(x)
    idx = np.flatnonzero(np.sign(y[:-1]) != np.sign(y[1:]))
    return np.array([brentq(f, x[k], x[k + 1], xtol=1e-14) for k in idx[:n]])


def _fe_frequencies(rho, EI, L, m_D, J_D, M_D, n, n_el=30):
    """Hermite-cubic FE cantilever with the 2x2 tip mass matrix [[m, M], [M, J]] on (w, w') at the tip."""
    h = L / n_el
    ke = EI / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h**2, -6 * h, 2 * h**2],
                               [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h**2, -6 * h, 4 * h**2]])
    me = rho * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h**2, 13 * h, -3 * h**2],
                                   [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h**2, -22 * h, 4 * h**2]])
    nd = 2 * (n_el + 1)
    K = np.zeros((nd, nd))
    M = np.zeros((nd, nd))
    for e in range(n_el):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += ke
        M[s, s] += me
    M[-2:, -2:] += np.array([[m_D, M_D], [M_D, J_D]])
    K, M = K[2:, 2:], M[2:, 2:]
    # flexibility form K^-1 M: its largest eigenvalues 1/omega^2 are the lowest modes, accurate to round-off
    inv_w2 = scipy.linalg.eigh(M, K, eigvals_only=True, subset_by_index=[nd - 2 - n, nd - 3])[::-1]
    return 1.0 / np.sqrt(inv_w2) / (2 * math.pi)


# ----------------------------------------------------------------------------------------- analytic limits
def test_clamped_free_limit():
    ref = _scan_roots(lambda x: 1 + np.cos(x) * np.cosh(x), 5, 15.0)
    np.testing.assert_allclose(ref[:2], [1.8751, 4.6941], atol=5e-5)
    md = link_modes(1.3, 2.0e3, 1.7, 0.0, 0.0, 0.0, 5)
    np.testing.assert_allclose(md.beta * 1.7, ref, rtol=1e-10)
    np.testing.assert_allclose(md.omega, (ref / 1.7) ** 2 * math.sqrt(2.0e3 / 1.3), rtol=1e-10)


@pytest.mark.parametrize("mu", [0.05, 1.0, 7.0, 1e3, 1e6])
def test_tip_mass_frequency_equation(mu):
    """Roots against 1 + cos cosh + mu lam (cos sinh - sin cosh) = 0 (tip point mass, no inertia)."""
    f = lambda x: (1 + np.cos(x) * np.cosh(x) + mu * x * (np.cos(x) * np.sinh(x) - np.sin(x) * np.cosh(x))) \
        / np.cosh(x) / (1 + mu * x)  # noqa: E731
    ref = _scan_roots(f, 4, 12.0)
    rho, L = 2.0, 1.5
    md = link_modes(rho, 5e3, L, mu * rho * L, 0.0, 0.0, 4)
    np.testing.assert_allclose(md.beta * L, ref, rtol=1e-9)


@pytest.mark.parametrize("m_D,J_D,M_D", [(2.0, 0.3, 0.5), (21.7, 34.8, 16.3), (0.0, 5.0, 0.0),
                                         (500.0, 800.0, -600.0), (1e4, 2e3, 4e3)])
def test_against_finite_elements(m_D, J_D, M_D):
    """Rotary inertia and first-moment coupling: compare with an independent FE model (30 elements).

    With 30 cubic elements the FE discretisation error is ~1e-9 for modes 1-2 and ~3e-6 for mode 4.
    """
    rho, EI, L = 1.9872, 1.8045e4, 1.5
    md = link_modes(rho, EI, L, m_D, J_D, M_D, 4)
    f_fe = _fe_frequencies(rho, EI, L, m_D, J_D, M_D, 4)
    np.testing.assert_allclose(md.freq_hz[:3], f_fe[:3], rtol=1e-6)
    np.testing.assert_allclose(md.freq_hz[3], f_fe[3], rtol=1e-5)  # FE discretisation error ~3e-6
    assert np.all(md.freq_hz <= f_fe * (1 + 1e-8))  # conforming FE is an upper bound (up to round-off)


def test_never_misses_roots_for_large_tip_loads():
    rho, EI, L = 1.0, 1.0, 1.0
    m_D, J_D, M_D = 300.0, 80.0, 120.0
    md = link_modes(rho, EI, L, m_D, J_D, M_D, 5)
    np.testing.assert_allclose(md.freq_hz, _fe_frequencies(rho, EI, L, m_D, J_D, M_D, 5, n_el=60), rtol=2e-6)


@pytest.mark.parametrize("scale", [1e5, 1e8])
def test_never_misses_roots_for_huge_tip_loads(scale):
    """Huge tip loads push the first two roots towards zero; none may be missed or duplicated.

    Limits: the two lowest modes become the tip body on the static cantilever tip stiffness
    (inverse of the flexibility [[L^3/3, L^2/2], [L^2/2, L]]/EI); the next ones tend to the clamped-clamped
    beam, 1 - cos cosh = 0 (beta L = 4.7300, 7.8532, 10.9956). (FE is useless here: round-off.)
    """
    rho, EI, L = 1.0, 1.0, 1.0
    m_D, J_D, M_D = 3.0 * scale, 0.8 * scale, 1.2 * scale
    md = link_modes(rho, EI, L, m_D, J_D, M_D, 5)
    assert np.all(np.diff(md.beta) > 1e-9)
    K = np.linalg.inv(np.array([[L**3 / 3, L**2 / 2], [L**2 / 2, L]]) / EI)
    f_rigid = np.sqrt(scipy.linalg.eigh(K, np.array([[m_D, M_D], [M_D, J_D]]), eigvals_only=True)) / (2 * math.pi)
    cc = _scan_roots(lambda x: (1 - np.cos(x) * np.cosh(x)) / np.cosh(x), 3, 12.0, lo=1.0)
    f_cc = (cc / L) ** 2 * math.sqrt(EI / rho) / (2 * math.pi)
    tol = 30.0 / scale  # the limits are approached as 1/scale
    np.testing.assert_allclose(md.freq_hz[:2], f_rigid, rtol=tol)
    np.testing.assert_allclose(md.freq_hz[2:], f_cc, rtol=tol)


def test_printed_c39_equals_det_f():
    """Eq. (C.39) as printed is det F(beta) = 0 of Eq. (C.38) up to the factor -2 (sympy derivation)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        rho, L = rng.uniform(0.5, 3), rng.uniform(0.5, 2)
        m, J = rng.uniform(0, 20), rng.uniform(0, 20)
        M = rng.uniform(-1, 1) * math.sqrt(m * J)
        beta = rng.uniform(0.1, 8) / L
        g = characteristic(beta * L, m / (rho * L), M / (rho * L**2), J / (rho * L**3))
        np.testing.assert_allclose(characteristic_thesis_c39(beta, rho, L, m, J, M), rho**2 * g,
                                   rtol=1e-9, atol=1e-9 * rho**2 * math.cosh(beta * L))


# ---------------------------------------------------------------------------------------------- invariants
@pytest.fixture(scope="module")
def loaded():
    return link_modes(1.1988, 7.0361e3, 1.5, 7.39, 5.34, 3.84, 4)


def test_boundary_conditions(loaded):
    md = loaded
    x0, xL = np.array([0.0]), np.array([md.length])
    np.testing.assert_allclose(md.phi(x0), 0, atol=1e-12)           # (C.31)
    np.testing.assert_allclose(md.dphi(x0), 0, atol=1e-10)          # (C.32)
    b4 = md.beta**4 / md.rho
    p, d1, d2, d3 = (f(xL)[:, 0] for f in (md.phi, md.dphi, md.ddphi, md.dddphi))
    scale = md.beta**3 * np.max(np.abs(md.phi(np.linspace(0, md.length, 50))), axis=1)
    np.testing.assert_allclose((d2 - b4 * (md.J_D * d1 + md.M_D * p)) / scale, 0, atol=1e-9)   # (C.35)
    np.testing.assert_allclose((d3 + b4 * (md.m_D * p + md.M_D * d1)) / scale, 0, atol=1e-9)  # (C.36)
    np.testing.assert_allclose(md.c3, -md.c1, atol=1e-12)          # (C.37)
    np.testing.assert_allclose(md.c4, -md.c2, atol=1e-12)
    x = np.linspace(0, md.length, 7)
    c28 = (md.c1[:, None] * np.sin(md.beta[:, None] * x) + md.c2[:, None] * np.cos(md.beta[:, None] * x)
           + md.c3[:, None] * np.sinh(md.beta[:, None] * x) + md.c4[:, None] * np.cosh(md.beta[:, None] * x))
    np.testing.assert_allclose(md.phi(x), c28, atol=1e-9)          # (C.28)


def test_orthonormality_c40(loaded):
    np.testing.assert_allclose(loaded.orthonormality(), np.eye(4), atol=1e-10)


def test_stiffness_identity_c53(loaded):
    """k_jk = int EI phi_j'' phi_k'' (quadrature) equals m_l omega_j^2 delta_jk with the C.40 normalisation."""
    md = loaded
    np.testing.assert_allclose(md.k / (md.link_mass * md.omega[:, None] * md.omega[None, :]), np.eye(4),
                               atol=1e-9)
    # z (C.52) alone is NOT diagonal when the tip carries mass: the tip terms of (C.40) are needed
    assert abs(md.z[0, 1]) > 1e-3 * md.link_mass


def test_modal_integrals_against_quad(loaded):
    md = loaded
    for j in range(md.n_modes):
        f = lambda x: float(md.phi(np.array([x]))[j, 0])  # noqa: E731
        v = md.rho * quad(f, 0, md.length, epsabs=1e-12)[0]
        w = md.rho * quad(lambda x: f(x) * x, 0, md.length, epsabs=1e-12)[0]
        np.testing.assert_allclose(md.v[j], v, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(md.w[j], w, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(md.phi_e, md.phi(np.array([md.length]))[:, 0])
    np.testing.assert_allclose(md.dphi_e, md.dphi(np.array([md.length]))[:, 0])


def test_sign_convention_and_shapes(loaded):
    assert np.all(loaded.phi_e > 0)
    assert loaded.phi(np.linspace(0, 1.5, 11)).shape == (4, 11)
    assert loaded.beta.shape == loaded.freq_hz.shape == (4,)
    np.testing.assert_allclose(loaded.freq_hz, loaded.omega / (2 * math.pi))
    with pytest.raises(ValueError, match="x must"):
        loaded.phi([2.0])


def test_tip_mass_lowers_frequencies():
    base = link_modes(1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 3).freq_hz
    for m in [0.1, 1.0, 10.0]:
        f = link_modes(1.0, 1.0, 1.0, m, 0.1 * m, 0.2 * m, 3).freq_hz
        assert np.all(f < base)


# ---------------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs,name", [
    (dict(n_modes=0), "n_modes"), (dict(n_modes=2.5), "n_modes"), (dict(rho=-1.0), "rho"), (dict(EI=0.0), "EI"),
    (dict(length=0.0), "length"), (dict(m_D=-1.0), "m_D"), (dict(J_D=float("nan")), "J_D"),
    (dict(M_D=float("inf")), "M_D"), (dict(m_D=1.0, J_D=1.0, M_D=2.0), "positive semi-definite"),
    (dict(rho="x"), "rho"),
])
def test_bad_input(kwargs, name):
    args = dict(rho=1.0, EI=1.0, length=1.0, m_D=0.0, J_D=0.0, M_D=0.0, n_modes=2)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        link_modes(**args)


# ------------------------------------------------------------------------------------------- lookup table
@pytest.fixture(scope="module")
def table():
    return fl.modes.ModeTable(fl.lab.three_link_arm(2.0), n_modes=2, step_deg=30.0)


def test_table_at_grid_points_and_wrapping(table):
    arm = table.arm
    q2, q3 = math.radians(60), math.radians(-120)
    direct = fl.modes.arm_modes(arm, [0.0, q2, q3], 2)
    got = table.at(q2, q3)
    for i in range(3):
        np.testing.assert_allclose(got[i].freq_hz, direct[i].freq_hz, rtol=1e-12)
        np.testing.assert_allclose(got[i].phi_e, direct[i].phi_e, rtol=1e-12)
        np.testing.assert_allclose(got[i].z, direct[i].z, rtol=1e-12, atol=1e-14)
    again = table.at(q2 + 2 * math.pi, q3 - 4 * math.pi)
    np.testing.assert_allclose(again[0].freq_hz, got[0].freq_hz, rtol=1e-12)
    np.testing.assert_allclose(table.at(math.pi, 0.0)[0].freq_hz, table.at(-math.pi, 0.0)[0].freq_hz, rtol=1e-12)


def test_table_interpolation_between_points(table):
    q2, q3 = math.radians(45), math.radians(15)
    direct = fl.modes.arm_modes(table.arm, [0.0, q2, q3], 2)
    got = table.at(q2, q3)
    for i in range(3):
        np.testing.assert_allclose(got[i].freq_hz, direct[i].freq_hz, rtol=0.03)  # 30 deg grid: coarse


def test_table_bad_input(table):
    with pytest.raises(ValueError, match="q2"):
        table.at(float("nan"), 0.0)
    with pytest.raises(ValueError, match="step_deg"):
        fl.modes.ModeTable(table.arm, 2, step_deg=7.0)
    with pytest.raises(ValueError, match="n_modes"):
        fl.modes.ModeTable(table.arm, 0)


def test_many_modes_are_stable():
    """Ten modes (beta L up to ~29.8): the stable basis keeps C.40/C.53 exact where sinh/cosh would cancel."""
    md = link_modes(1.0, 1.0, 1.0, 0.5, 0.05, 0.1, 10)
    np.testing.assert_allclose(md.orthonormality(), np.eye(10), atol=1e-9)
    np.testing.assert_allclose(md.k / (md.link_mass * np.outer(md.omega, md.omega)), np.eye(10), atol=1e-8)
    cf = link_modes(1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 10)
    np.testing.assert_allclose(cf.beta[4:], (np.arange(5, 11) - 0.5) * math.pi, rtol=1e-6)


def test_random_tip_loads_against_fe():
    """A sweep of random physical tip loads (incl. rank-1 ones: a point mass at an offset): no root missed."""
    rng = np.random.default_rng(11)
    rho, EI, L = 1.0, 1.0, 1.0
    for _ in range(12):
        m = 10 ** rng.uniform(-2, 2)
        r = rng.uniform(-1.5, 1.5)                       # offset of a point mass along the link axis
        J0 = 0.0 if rng.random() < 0.3 else m * 10 ** rng.uniform(-3, 0)
        m_D, M_D, J_D = m, m * r, J0 + m * r**2
        md = link_modes(rho, EI, L, m_D, J_D, M_D, 4)
        f_fe = _fe_frequencies(rho, EI, L, m_D, J_D, M_D, 4, n_el=40)
        np.testing.assert_allclose(md.freq_hz, f_fe, rtol=5e-6, err_msg=f"m={m}, r={r}, J0={J0}")


def test_printed_f12_misprint_changes_roots():
    """The duplicated M_D term of the printed F12 (C.38) is harmless for M_D = 0 but moves the roots otherwise."""
    md0 = link_modes(1.0, 1.0, 1.0, 3.0, 1.0, 0.0, 2)
    np.testing.assert_allclose(fl.modes.det_f_printed_f12(md0.beta, 3.0, 0.0, 1.0), 0.0, atol=1e-9)
    md = link_modes(1.0, 1.0, 1.0, 3.0, 2.0, 2.0, 2)
    assert np.all(np.abs(fl.modes.det_f_printed_f12(md.beta, 3.0, 2.0, 2.0)) > 1e-2)


def test_arm_polylines():
    arm = fl.lab.three_link_arm(2.0)
    q = [0.3, -0.5, 1.1]
    rigid, shapes = fl.modes.arm_polylines(arm, q)
    a = np.cumsum(q)
    tip = sum(1.5 * np.array([math.cos(t), math.sin(t)]) for t in a)
    np.testing.assert_allclose(rigid[-1], tip, atol=1e-12)
    mds = fl.modes.arm_modes(arm, q, 2)
    _, shapes = fl.modes.arm_polylines(arm, q, mds, mode=1, amplitude=0.2)
    for i, sh in enumerate(shapes):
        np.testing.assert_allclose(sh[0], rigid[i], atol=1e-12)     # clamped: starts at the joint
        off = (sh - rigid[i]) @ np.array([-math.sin(a[i]), math.cos(a[i])])
        assert abs(np.abs(off).max() - 0.2) < 1e-12
    with pytest.raises(ValueError, match="modes"):
        fl.modes.arm_polylines(arm, q, None, amplitude=0.1)
    with pytest.raises(ValueError, match="q_r"):
        fl.modes.arm_polylines(arm, [0.0, 0.0])


def test_against_workbook_fem_with_rotary_inertia():
    """Cross-check with the workbook's own FE beam and its tip-body frequency equation (M_D = 0 there)."""
    rho, EI, L, m_D, J_D = 0.7425, 2.4114e3, 1.5, 2.0, 0.05
    md = link_modes(rho, EI, L, m_D, J_D, 0.0, 3)
    fe = fl.fem.Cantilever(L, EI, rho, 30, tip_mass=m_D, tip_inertia=J_D).eigenfrequencies_hz(3)
    np.testing.assert_allclose(md.freq_hz, fe, rtol=1e-6)
    bl = fl.fem.tip_mass_beta_l(3, m_D / (rho * L), J_D / (rho * L**3))
    np.testing.assert_allclose(md.beta * L, bl, rtol=1e-10)


def test_wittrick_williams_count_certifies_roots():
    """The eigenvalue count below a trial beta L agrees with an FE model and exposes a skipped root."""
    rng = np.random.default_rng(5)
    for _ in range(6):
        m = 10 ** rng.uniform(-1, 2)
        r = rng.uniform(-1, 1)
        m_D, M_D, J_D = m, m * r, m * r**2 + 10 ** rng.uniform(-2, 1)
        f_fe = _fe_frequencies(1.0, 1.0, 1.0, m_D, J_D, M_D, 6, n_el=40)
        lam_fe = np.sqrt(2 * math.pi * f_fe)                  # beta L with EI = rho = L = 1
        for lam in rng.uniform(0.05, 15.0, 8):
            if np.min(np.abs(lam_fe - lam)) < 1e-3:
                continue
            assert fl.modes.count_roots_below(lam, m_D, M_D, J_D) == int(np.sum(lam_fe < lam))
    md = link_modes(1.0, 1.0, 1.0, 2.0, 0.5, 0.3, 3)
    lam = md.beta
    assert fl.modes._certified(list(lam), 2.0, 0.3, 0.5)
    assert not fl.modes._certified([lam[0], lam[2]], 2.0, 0.3, 0.5)   # a skipped root is detected


def test_fast_lookup_equals_scipy_bilinear(table):
    """The compiled lookup is the same bilinear interpolation as scipy's RegularGridInterpolator (1e-12)."""
    from scipy.interpolate import RegularGridInterpolator

    g = np.deg2rad(table.grid_deg)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-7.0, 7.0, (25, 2))
    many = table.at(pts[:, 0], pts[:, 1])
    for j, (q2, q3) in enumerate(pts):
        got = table.at(q2, q3)
        p = [float(fl.modes.wrap_angle(q2)), float(fl.modes.wrap_angle(q3))]
        for f in ("beta", "omega", "freq_hz", "phi_e", "dphi_e", "v", "w", "z"):
            ref = RegularGridInterpolator((g, g), np.moveaxis(table.data[f], 0, 2))(p)[0]
            for i in range(3):
                np.testing.assert_allclose(getattr(got[i], f), ref[i], rtol=1e-12, atol=1e-15)
                np.testing.assert_allclose(getattr(many[i], f)[j], ref[i], rtol=1e-12, atol=1e-15)
        ref = RegularGridInterpolator((g, g), np.moveaxis(table.boundary, 0, 2))(p)[0]
        for i in range(3):
            np.testing.assert_allclose([got[i].m_D, got[i].J_D, got[i].M_D], ref[i], rtol=1e-12)
        np.testing.assert_allclose(table.freq_hz_at(q2, q3), [s.freq_hz for s in got], rtol=1e-14)
    assert isinstance(got[0], fl.modes.ModeSample) and got[0].z.shape == (2, 2)


def test_fast_lookup_accuracy_against_direct_computation(table):
    """Off-grid accuracy of the 30 deg table vs the direct clamped-mass solution (the 10 deg grid's 0.3 % is
    measured in benchmarks/bench_benchmark.py, whose table build is too slow for a unit test)."""
    rng = np.random.default_rng(2)
    worst = 0.0
    for q2, q3 in rng.uniform(-math.pi, math.pi, (4, 2)):
        direct = fl.modes.arm_modes(table.arm, [0.0, q2, q3], 2)
        got = table.freq_hz_at(q2, q3)
        worst = max(worst, float(np.max(np.abs(got - np.array([d.freq_hz for d in direct])) /
                                        np.array([d.freq_hz for d in direct]))))
    assert worst < 0.03


def test_fast_lookup_bad_input(table):
    for bad in (float("nan"), float("inf"), "a"):
        with pytest.raises(ValueError, match="q2"):
            table.at(bad, 0.0)
        with pytest.raises(ValueError, match="q3"):
            table.values_at(0.0, bad)
    with pytest.raises(ValueError, match="q3"):
        table.at(np.zeros(3), np.array([0.0, np.nan, 0.0]))


def test_fast_lookup_error_names_the_angle_and_its_range(table):
    for q2, q3, name in ((float("nan"), 0.0, "q2"), (0.0, -math.inf, "q3"), (np.float64(np.inf), 0.0, "q2"),
                         (np.float32(0.0), np.float32(np.nan), "q3"), (0, None, "q3")):
        with pytest.raises(ValueError, match=rf"{name} must be a finite joint angle .*wrapped to \[-pi, pi\)"):
            table.at(q2, q3)


def test_every_lookup_path_gives_the_same_bits(table):
    """Python floats (fast path), numpy and integer scalars, 0-d arrays, values_at and the vectorised lookup are
    one compiled blend: their numbers agree exactly, and the boundary masses are Python floats."""
    rng = np.random.default_rng(3)
    pts = np.r_[rng.uniform(-7.0, 7.0, (20, 2)), [[math.pi, -math.pi], [0.0, 0.0]]]
    many = table.at(pts[:, 0], pts[:, 1])
    fields = fl.modes.ModeSample._fields
    for j, (q2, q3) in enumerate(pts):
        ref = table.at(float(q2), float(q3))
        flat = table.values_at(float(q2), float(q3))
        for other in (table.at(q2, q3), table.at(np.array(q2), np.array(q3)), table.at(float(q2), np.float64(q3))):
            for s, r in zip(other, ref, strict=True):
                for f in fields:
                    assert np.array_equal(getattr(s, f), getattr(r, f)), f
        for i, (s, r) in enumerate(zip(many, ref)):
            for f in fields:
                assert np.array_equal(getattr(s, f)[j], getattr(r, f)), f
            assert all(type(getattr(r, f)) is float for f in ("m_D", "J_D", "M_D"))
            for (link, f, a, b, shape) in table.layout:
                if link == i:
                    got = [r.m_D, r.J_D, r.M_D] if f == "boundary" else getattr(r, f)
                    assert np.array_equal(np.ravel(got), flat[a:b]), f
    ints = table.at(1, -2)
    assert np.array_equal(ints[2].z, table.at(1.0, -2.0)[2].z) and ints[0].z.shape == (2, 2)
