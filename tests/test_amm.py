"""Assumed-modes dynamics (Paper C, Eqs. (C.41)-(C.68)): symbolic vs numeric, invariants, limits, bad input."""
from dataclasses import replace

import numpy as np
import pytest
import sympy as sp

import flexlib as fl
from flexlib.models.amm import symbolic
from flexlib.models.amm.numeric import numeric_mcg


@pytest.fixture(scope="module")
def arm():
    return fl.lab.three_link_arm(payload_kg=2.0)


@pytest.fixture(scope="module")
def model(arm):
    return fl.amm.AssumedModesModel(arm, n_modes=2, backend="python", structural_damping=False)


def _random_state(rng, n=3, nf=2, scale_f=0.05):
    N = n + n * nf
    q = rng.uniform(-np.pi, np.pi, N)
    q[n:] = rng.normal(scale=scale_f, size=n * nf)
    return q, rng.normal(size=N)


def test_structured_derivation_equals_literal_lagrangian_and_christoffel():
    """M from the Hessian of T (C.41-C.44), c from C.62 as printed: identical to the fast derivation."""
    s = symbolic.derive(2, 1)
    lit = symbolic.derive_literal(2, 1)
    M, c, g = s.matrices()
    c62 = symbolic.christoffel_c(lit.M, lit.q, lit.qd)
    rng = np.random.default_rng(0)
    vals = dict(zip(lit.q + lit.qd, rng.normal(size=2 * len(lit.q))))
    vals.update(zip(lit.params, rng.uniform(0.2, 2.0, len(lit.params))))
    vals = {k: sp.Float(v, 20) for k, v in vals.items()}

    def num(expr):
        return np.array(expr.xreplace(vals).evalf(), dtype=float)

    np.testing.assert_allclose(num(M), num(lit.M), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(num(c), num(lit.c), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(num(c), num(c62), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(num(g), num(lit.g), rtol=1e-12, atol=1e-12)


def test_generated_code_equals_numeric_autodiff(arm, model):
    rng = np.random.default_rng(1)
    for quad in (True, False):
        for _ in range(4):
            q, qd = _random_state(rng)
            M, c, g = model.mcg(q, qd)
            Mn, cn, gn = numeric_mcg(q, qd, model.modes, arm.hub_masses_kg, arm.hub_inertias, arm.payload_kg,
                                     arm.payload_inertia, arm.gravity, quadrature=quad)
            for a, b in ((M, Mn), (c, cn), (g, gn)):
                assert np.max(np.abs(a - b)) <= 1e-10 * np.max(np.abs(b))


def test_mass_matrix_symmetric_positive_definite(model):
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, _ = _random_state(rng)
        M = model.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def _dM(model, q, h=1e-6):
    N = q.size
    out = np.empty((N, N, N))
    for k in range(N):
        e = np.zeros(N)
        e[k] = h
        out[:, :, k] = (model.mass_matrix(q + e) - model.mass_matrix(q - e)) / (2 * h)
    return out


def test_mdot_minus_2c_skew_and_christoffel_vector(model):
    """C from Christoffel symbols: Ṁ - 2C skew-symmetric, C q̇ equals c(q, q̇) of (C.62)."""
    rng = np.random.default_rng(3)
    q, qd = _random_state(rng)
    dM = _dM(model, q)                                   # dM[i, j, k] = ∂M_ij/∂q_k
    Gam = 0.5 * (dM + dM.transpose(0, 2, 1) - dM.transpose(2, 0, 1))   # Γ_ijk
    C = np.einsum("ijk,k->ij", Gam, qd)
    Mdot = np.einsum("ijk,k->ij", dM, qd)
    S = Mdot - 2 * C
    scale = np.abs(Mdot).max()
    assert np.abs(S + S.T).max() < 1e-7 * scale
    c = model.coriolis(q, qd)
    assert np.abs(C @ qd - c).max() < 1e-7 * np.abs(c).max()


def _rigid_mcg(arm, q, qd):
    """Independent rigid 3-link model: uniform rods (J = mℓ²/12 about the centre), hub point masses at the joints,
    hub inertias on the absolute link angles, point payload with its own inertia at the end."""
    n = arm.n_links
    L, m = np.array(arm.length), np.array(arm.link_mass)

    def parts(q):
        th = np.cumsum(q)
        joints = [np.zeros(2)]
        for i in range(n):
            joints.append(joints[-1] + L[i] * np.array([np.cos(th[i]), np.sin(th[i])]))
        return th, joints

    def jac_point(q, i, frac):
        """Jacobian of the point at fraction frac along link i."""
        th = np.cumsum(q)
        J = np.zeros((2, n))
        for k in range(n):
            for j in range(k, i + 1):
                lj = L[j] * (frac if j == i else 1.0)
                J[:, k] += lj * np.array([-np.sin(th[j]), np.cos(th[j])])
        return J

    def Mfun(q):
        M = np.zeros((n, n))
        for i in range(n):
            Jc = jac_point(q, i, 0.5)
            jw = (np.arange(n) <= i).astype(float)
            M += m[i] * Jc.T @ Jc + m[i] * L[i] ** 2 / 12 * np.outer(jw, jw) + arm.hub_inertias[i] * np.outer(jw, jw)
            if i > 0:
                Jh = jac_point(q, i - 1, 1.0)
                M += arm.hub_masses_kg[i] * Jh.T @ Jh
        Jp = jac_point(q, n - 1, 1.0)
        M += arm.payload_kg * Jp.T @ Jp + arm.payload_inertia * np.ones((n, n))
        return M

    def U(q):
        th, joints = parts(q)
        gv = np.array(arm.gravity)
        u = 0.0
        for i in range(n):
            u -= m[i] * gv @ (joints[i] + 0.5 * (joints[i + 1] - joints[i]))
            u -= arm.hub_masses_kg[i] * gv @ joints[i]
        return u - arm.payload_kg * gv @ joints[-1]

    h = 1e-6
    M = Mfun(q)
    g = np.array([(U(q + h * e) - U(q - h * e)) / (2 * h) for e in np.eye(n)])
    dM = np.stack([(Mfun(q + h * e) - Mfun(q - h * e)) / (2 * h) for e in np.eye(n)], axis=2)
    c = np.einsum("ijk,j,k->i", dM, qd, qd) - 0.5 * np.einsum("jki,j,k->i", dM, qd, qd)
    return M, c, g


def test_rigid_limit_equals_independent_rigid_model(arm, model):
    rng = np.random.default_rng(4)
    for _ in range(3):
        qr = rng.uniform(-np.pi, np.pi, 3)
        qdr = rng.normal(size=3)
        q = np.concatenate([qr, np.zeros(6)])
        qd = np.concatenate([qdr, np.zeros(6)])
        M, c, g = model.mcg(q, qd)
        Mr, cr, gr = _rigid_mcg(arm, qr, qdr)
        np.testing.assert_allclose(M[:3, :3], Mr, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(g[:3], gr, rtol=1e-7, atol=1e-7)
        np.testing.assert_allclose(c[:3], cr, rtol=1e-6, atol=1e-6)


def _two_link(arm):
    from dataclasses import replace
    arm2 = replace(arm, length=arm.length[:2], width=arm.width[:2], height=arm.height[:2], wall=arm.wall[:2],
                   rho_A=arm.rho_A[:2], EI=arm.EI[:2], link_mass=arm.link_mass[:2], J_link=arm.J_link[:2],
                   hub_masses_kg=arm.hub_masses_kg[:2], hub_inertias=arm.hub_inertias[:2],
                   damping_ratio=arm.damping_ratio[:2], joint_friction=arm.joint_friction[:2])
    modes = [fl.modes.link_modes(arm2.rho_A[i], arm2.EI[i], arm2.length[i], 1.0, 0.01, 0.0, 1) for i in range(2)]
    return arm2, modes


def test_energy_conserved_without_damping(arm):
    """Accurate integration of the undamped model conserves T + U_g + U_el (2 links x 1 mode, short run)."""
    arm2, modes = _two_link(arm)
    m = fl.amm.AssumedModesModel(arm2, 1, modes=modes, backend="python", structural_damping=False)
    y0 = m.initial_state(q_r=[0.3, -0.2], q_f=[0.01, 0.02])
    res = m.simulate(0.2, y0, dt=1e-2, method="DOP853", rtol=1e-11, atol=1e-13)
    assert res.energy_drift() < 1e-8
    assert np.ptp(res.energies["kinetic"]) > 0.1          # it did move
    damped = fl.amm.AssumedModesModel(arm2, 1, modes=modes, backend="python")
    r2 = damped.simulate(0.2, y0, dt=1e-2, method="DOP853", rtol=1e-10, atol=1e-12)
    E = r2.energies["total"]
    assert E[-1] < E[0] - 1e-6 and np.all(np.diff(E) < 1e-9)


def test_energy_terms_match_definitions(model):
    q = np.zeros(9)
    q[7], q[8] = 0.1, 0.002
    e = model.energy(q, np.zeros(9))
    assert e.kinetic == 0
    np.testing.assert_allclose(e.elastic, 0.5 * (model.k_diag[7] * 0.01 + model.k_diag[8] * 0.002**2))
    # straight arm on the x axis: U_g = -g·(first moment) = 0 when undeformed
    assert abs(model.energy(np.zeros(9), np.zeros(9)).gravitational) < 1e-12


def test_stiffness_and_damping_matrices(arm, model):
    K = model.stiffness
    assert np.all(np.diag(K)[:3] == 0)
    ml = arm.rho_A[0] * arm.length[0]
    np.testing.assert_allclose(K[3, 3], ml * model.modes[0].omega[0] ** 2)
    dm = fl.amm.AssumedModesModel(arm, 2, modes=model.modes, backend="python", damping="modal")
    dt = fl.amm.AssumedModesModel(arm, 2, modes=model.modes, backend="python", damping="thesis")
    np.testing.assert_allclose(dm.damping[3, 3], 2 * 0.005 * ml * model.modes[0].omega[0])
    np.testing.assert_allclose(dt.damping[3, 3], 2 * 0.005 * model.modes[0].omega[0])
    assert np.allclose(model.damping, 0)


def test_bad_input_names_the_parameter(arm, model):
    with pytest.raises(ValueError, match="n_modes"):
        fl.amm.AssumedModesModel(arm, n_modes=0, backend="python")
    with pytest.raises(ValueError, match="n_links"):
        symbolic.derive(0, 1)
    from dataclasses import replace
    with pytest.raises(ValueError, match="length"):
        fl.amm.AssumedModesModel(replace(arm, length=(1.5, -1.5, 1.5)), 2, modes=model.modes, backend="python")
    with pytest.raises(ValueError, match="EI"):
        fl.amm.AssumedModesModel(replace(arm, EI=(1.0, 0.0, 1.0)), 2, modes=model.modes, backend="python")
    q = np.zeros(9)
    q[4] = np.nan
    with pytest.raises(ValueError, match="q contains NaN"):
        model.mass_matrix(q)
    with pytest.raises(ValueError, match="qd"):
        model.coriolis(np.zeros(9), np.full(9, np.nan))
    with pytest.raises(ValueError, match="y0"):
        model.simulate(0.01, np.full(18, np.nan))


def test_cache_key_and_parameters_not_baked_in():
    m1 = symbolic.load_generated(2, 1)
    m2 = symbolic.load_generated(2, 1)
    assert m1.path == m2.path and m1.path.parent.name == "amm"
    assert symbolic.derivation_hash(2, 1) != symbolic.derivation_hash(2, 2)
    # parameters enter as arguments: scaling every mass by 2 doubles M
    rng = np.random.default_rng(5)
    p = rng.uniform(0.5, 1.5, m1.N_PARAMS)
    layout = symbolic.param_layout(2, 1)
    names = [nm for nm, sz in layout for _ in range(sz)]
    p2 = p.copy()
    for k, nm in enumerate(names):
        if nm.startswith(("rho", "v_", "w_", "z_", "mh", "Jh", "mp", "Jp")):
            p2[k] *= 2
    q, qd = rng.normal(size=4), rng.normal(size=4)
    M, c, g = np.empty((4, 4)), np.empty(4), np.empty(4)
    M2, c2, g2 = np.empty((4, 4)), np.empty(4), np.empty(4)
    m1.mcg(q, qd, p, M, c, g)
    m1.mcg(q, qd, p2, M2, c2, g2)
    np.testing.assert_allclose(M2, 2 * M, rtol=1e-13)
    np.testing.assert_allclose(c2, 2 * c, rtol=1e-12, atol=1e-14)


def test_numba_backend_matches_python(arm):
    """One small compiled check (2 links x 1 mode; numba caches the compiled code on disk)."""
    pytest.importorskip("numba")
    arm2, modes = _two_link(arm)
    mp = fl.amm.AssumedModesModel(arm2, 1, modes=modes, backend="python")
    mn = fl.amm.AssumedModesModel(arm2, 1, modes=modes, backend="numba")
    rng = np.random.default_rng(6)
    q, qd = rng.normal(size=4) * 0.3, rng.normal(size=4)
    for a, b in zip(mp.mcg(q, qd), mn.mcg(q, qd)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    y0 = mp.initial_state(q_r=[0.2, 0.1], q_f=[0.01, 0.02])
    np.testing.assert_allclose(mp.rhs(0.0, y0), mn.rhs(0.0, y0), rtol=1e-12, atol=1e-12)   # compiled kernel
    assert mn._fast is not None and mp._fast is None
    r1 = mp.simulate(0.02, y0, dt=1e-3)
    r2 = mn.simulate(0.02, y0, dt=1e-3)
    np.testing.assert_allclose(r1.q, r2.q, rtol=1e-10, atol=1e-12)


# ------------------------------------------------------------------ analysis helpers, FE cross-check
from flexlib.models.amm import analysis, fe_arm  # noqa: E402


def test_spectrum_bins_and_peaks():
    t = np.arange(2000) * 1e-3
    x = np.sin(2 * np.pi * 42.5 * t) + 0.3 * np.sin(2 * np.pi * 10.0 * t)
    s = analysis.amplitude_spectrum(x, 1e-3)
    assert s.freq_hz.size == 1025 and s.resolution_hz == pytest.approx(1000 / 2048)
    assert s.rayleigh_hz == pytest.approx(0.5)
    pk = analysis.spectral_peaks(s, 2)
    assert abs(pk[0] - 10.0) <= s.resolution_hz / 2 + 1e-12 and abs(pk[1] - 42.5) <= s.resolution_hz / 2 + 1e-12
    s2 = analysis.amplitude_spectrum(x, 1e-3, n_fft=2000)
    np.testing.assert_allclose(analysis.spectral_peaks(s2, 2), [10.0, 42.5])
    with pytest.raises(ValueError, match="n_fft"):
        analysis.amplitude_spectrum(x, 1e-3, n_fft=100)
    with pytest.raises(ValueError, match="dt"):
        analysis.amplitude_spectrum(x, 0.0)
    with pytest.raises(ValueError, match="finite"):
        analysis.amplitude_spectrum(np.full(10, np.nan), 1e-3)


def test_bang_bang_profile():
    tau = analysis.bang_bang(50.0, 0.1, joint=2, n=9)
    assert tau(0.05)[2] == 50 and tau(0.15)[2] == -50 and tau(0.25)[2] == 0 and tau(0.05)[0] == 0
    with pytest.raises(ValueError, match="period"):
        analysis.bang_bang(50.0, 0.0)


def test_fe_locked_arm_agrees_with_amm(arm, model):
    f_fe = fe_arm.locked_arm_frequencies(arm, 10, 3)
    f_fe_coarse = fe_arm.locked_arm_frequencies(arm, 2, 3)
    assert np.all(f_fe_coarse >= f_fe * (1 - 1e-9))          # FE converges from above
    f_amm = fe_arm.amm_locked_frequencies(model, n_freq=3)
    assert np.all(f_amm >= f_fe * (1 - 1e-6))                # Rayleigh-Ritz upper bound
    np.testing.assert_allclose(f_amm, f_fe, rtol=1e-3)
    with pytest.raises(ValueError, match="n_elements_per_link"):
        fe_arm.locked_arm_matrices(arm, 0)


def test_linearisation_poles_match_generalised_eigenproblem(arm, model):
    """Undamped, no gravity: the poles of the linear model are ±iω with K x = ω² M x."""
    m0 = fl.amm.AssumedModesModel(arm, 2, modes=model.modes, gravity=(0, 0), backend="python",
                                  structural_damping=False)
    sys_, tau_eq = analysis.linearize(m0, np.zeros(9), inputs=(0,), outputs="joints")
    assert np.allclose(tau_eq, 0)
    w = np.sort(np.abs(sys_.poles()))
    lam = np.sort(np.sqrt(np.abs(__import__("scipy.linalg").linalg.eigh(m0.stiffness, m0.mass_matrix(np.zeros(9)),
                                                                        eigvals_only=True))))
    np.testing.assert_allclose(w[::2], lam, rtol=1e-7, atol=1e-6)
    # braked joints 2, 3: collocated channel minimum phase, non-collocated tip channel has RHP zeros
    import control
    sys_tip, _ = analysis.linearize(model, np.zeros(9), inputs=(0,), outputs="tip_y", locked=(1, 2))
    z = control.zeros(sys_tip)
    assert np.any(z[np.isfinite(z)].real > 1.0)
    with pytest.raises(ValueError, match="locked"):
        analysis.linearize(model, np.zeros(9), inputs=(1,), locked=(1,))


def test_armature_on_the_joint_diagonal(arm, model):
    """``armature=``: M + diag(J_a, 0) everywhere (mcg, energies, the kernels' right-hand side); bad input named."""
    ja = fl.lab.joint_armature(arm)
    ma = fl.amm.AssumedModesModel(arm, n_modes=2, modes=model.modes, backend="python", structural_damping=False,
                                  armature=ja)
    rng = np.random.default_rng(3)
    q, qd = _random_state(rng)
    M0, c0, g0 = model.mcg(q, qd)
    M1, c1, g1 = ma.mcg(q, qd)
    np.testing.assert_array_equal(M1, M0 + np.diag(np.r_[ja, np.zeros(6)]))   # exact: only the joint diagonal adds
    np.testing.assert_array_equal(c1, c0)
    np.testing.assert_array_equal(g1, g0)
    e0, e1 = model.energy(q, qd), ma.energy(q, qd)
    np.testing.assert_allclose(e1.kinetic - e0.kinetic, 0.5 * np.sum(ja * qd[:3] ** 2), rtol=1e-12)
    tau = rng.normal(size=9)
    y = np.r_[q, qd]
    qdd = np.linalg.solve(M1, tau - c1 - g1 - model.k_diag * q - model.d_diag * qd)
    np.testing.assert_allclose(ma.rhs(0.0, y, tau)[9:], qdd, rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(model.armature, np.zeros(3))
    for bad in ([1.0, 2.0], [1.0, -1.0, 0.0], [np.nan, 0.0, 0.0]):
        with pytest.raises(ValueError, match="armature"):
            fl.amm.AssumedModesModel(arm, 2, modes=model.modes, backend="python", armature=bad)


def test_energy_conserved_with_armature(arm):
    """The rotor kinetic energy is part of T: the undamped model with an armature still conserves energy."""
    arm2, modes = _two_link(arm)
    arm2 = replace(arm2, joint_friction=(0.0, 0.0))
    m = fl.amm.AssumedModesModel(arm2, 1, modes=modes, backend="python", structural_damping=False,
                                 armature=[0.5, 0.2])
    y0 = m.initial_state(q_r=[0.3, -0.2], q_f=[0.01, 0.02])
    res = m.simulate(0.2, y0, dt=1e-2, method="DOP853", rtol=1e-11, atol=1e-13)
    assert res.energy_drift() < 1e-8 and np.ptp(res.energies["kinetic"]) > 0.01
