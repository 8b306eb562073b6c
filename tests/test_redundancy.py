"""Redundancy resolution of Paper E, Eqs. (E.9)-(E.32): pseudoinverses, projectors, optimality, rigid dynamics,
CLIK (compiled Euler vs the numpy reference and DOP853), the self-motion manifold, bad input."""
import numpy as np
import pytest
from scipy.optimize import minimize

import flexlib as fl
from flexlib.models import kinematics as kin
from flexlib.control import redundancy as R

L3 = np.array([1.5, 1.5, 1.5])
X0, XF = np.array([3.0, 1.5]), np.array([2.0, 2.0])


@pytest.fixture(scope="module")
def arm():
    return fl.lab.three_link_arm()


@pytest.fixture(scope="module")
def rigid(arm):
    return R.rigid_arm(arm)


def _random_case(rng):
    q, qd = rng.uniform(-2.5, 2.5, 3), rng.normal(size=3)
    A = rng.normal(size=(3, 3))
    return q, qd, A @ A.T + 0.5 * np.eye(3)


def test_weighted_pinv_formula_and_moore_penrose():
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, _, W = _random_case(rng)
        J = kin.rigid_jacobian(q, L3)
        np.testing.assert_allclose(R.pinv(J), np.linalg.pinv(J), atol=1e-12)
        Jw = R.weighted_pinv(J, W)
        np.testing.assert_allclose(Jw, np.linalg.solve(W, J.T) @ np.linalg.inv(J @ np.linalg.solve(W, J.T)),
                                   atol=1e-12)
        np.testing.assert_allclose(J @ Jw, np.eye(2), atol=1e-12)          # right inverse
        Jd = R.weighted_pinv(J, W, damping=0.3)
        A = J @ np.linalg.solve(W, J.T) + 0.09 * np.eye(2)
        np.testing.assert_allclose(Jd, np.linalg.solve(W, J.T) @ np.linalg.inv(A), atol=1e-12)
    Js = kin.rigid_jacobian(np.zeros((4, 3)) + [0.1, 0.2, 0.3], L3)        # vectorised
    assert R.weighted_pinv(Js).shape == (4, 3, 2)


def test_projectors_are_what_they_claim(rigid):
    """I-J⁺J: Euclidean-orthogonal; I-J_M⁺J: M-orthogonal; the printed (E.31) mix is a Euclidean projector;
    the damped version (E.21) is not a projector at all."""
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, qd, _ = _random_case(rng)
        J = kin.rigid_jacobian(q, L3)
        M, _ = rigid.mc(q, qd)
        PE, PM = R.null_projector(J), R.null_projector(J, M)
        dE, dM = R.projector_defects(PE, J), R.projector_defects(PM, J, M)
        for d in (dE, dM):
            assert d["idempotent"] < 1e-12 and d["nullspace"] < 1e-12 and d["self_adjoint"] < 1e-12
            assert d["rank"] == 1
        # PM is not Euclidean-symmetric, PE is not M-self-adjoint (the metrics differ for this arm)
        assert R.projector_defects(PM, J)["self_adjoint"] > 1e-3
        assert R.projector_defects(PE, J, M)["self_adjoint"] > 1e-3
        # both project onto the same 1-D null space: PM PE = PE, PE PM = PM
        np.testing.assert_allclose(PM @ PE, PE, atol=1e-12)
        np.testing.assert_allclose(PE @ PM, PM, atol=1e-12)
        Pd = R.null_projector(J, M, damping=0.5)
        dd = R.projector_defects(Pd, J, M)
        assert dd["idempotent"] > 1e-3 and dd["nullspace"] > 1e-3


def test_solutions_solve_their_optimisation_problems(rigid):
    """(E.15)/(E.16) minimise (E.13)/(E.14); (E.28) minimises ½τᵀM⁻¹τ (E.27); (E.25) minimises ½q̈ᵀMq̈."""
    rng = np.random.default_rng(2)
    q, qd, W = _random_case(rng)
    J, Jd = kin.rigid_jacobian(q, L3), kin.rigid_jacobian_dot(q, qd, L3)
    xdot, xdd, z = rng.normal(size=2), rng.normal(size=2), rng.normal(size=3)
    cons_v = {"type": "eq", "fun": lambda v: J @ v - xdot}
    ref = minimize(lambda v: 0.5 * (v - z) @ W @ (v - z), np.zeros(3), constraints=[cons_v], tol=1e-14).x
    np.testing.assert_allclose(R.velocity_solution(J, xdot, z1=z, W=W), ref, atol=1e-6)
    M, c = rigid.mc(q, qd)
    cons_a = {"type": "eq", "fun": lambda a: J @ a + Jd @ qd - xdd}
    tau = lambda a: M @ a + c                                               # noqa: E731
    ref = minimize(lambda a: 0.5 * tau(a) @ np.linalg.solve(M, tau(a)), np.zeros(3), constraints=[cons_a],
                   tol=1e-14).x
    np.testing.assert_allclose(R.gmke_acceleration(J, Jd, qd, xdd, M, c), ref, atol=1e-5)
    ref = minimize(lambda a: 0.5 * a @ M @ a, np.zeros(3), constraints=[cons_a], tol=1e-14).x
    np.testing.assert_allclose(R.acceleration_solution(J, Jd, qd, xdd, W=M), ref, atol=1e-6)
    # damped (E.20): minimiser of ½λ'²(q̇-z)ᵀW(q̇-z) + ½|Jq̇-ẋ|², i.e. (E.18) with λ'² = 2·(printed λ²/2 ... )
    lam = 0.4
    ref = minimize(lambda v: 0.5 * lam**2 * (v - z) @ W @ (v - z) + 0.5 * np.sum((J @ v - xdot) ** 2),
                   np.zeros(3), tol=1e-14).x
    np.testing.assert_allclose(R.velocity_solution(J, xdot, z1=z, W=W, damping=lam), ref, atol=1e-6)
    # (E.18) as printed (½ only on the first term) has the minimiser with λ²/2 in (E.22): the factor-2 erratum
    ref_printed = minimize(lambda v: 0.5 * lam**2 * (v - z) @ W @ (v - z) + np.sum((J @ v - xdot) ** 2),
                           np.zeros(3), tol=1e-14).x
    np.testing.assert_allclose(R.velocity_solution(J, xdot, z1=z, W=W, damping=lam / np.sqrt(2)), ref_printed,
                               atol=1e-6)
    assert np.abs(R.velocity_solution(J, xdot, z1=z, W=W, damping=lam) - ref_printed).max() > 1e-3


def test_rigid_arm_equals_amm_rigid_part(arm, rigid):
    m = fl.amm.AssumedModesModel(arm, n_modes=2, backend="python")
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, qd = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3)
        M, c = rigid.mc(q, qd)
        Ma, ca, _ = m.rigid_mcg(q, qd)
        np.testing.assert_allclose(M, Ma, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(c, ca, rtol=1e-12, atol=1e-11)


def test_rigid_arm_equals_independent_lagrange_model(arm, rigid):
    """Against tests/test_amm.py's independent rigid 3-link model (Christoffel symbols by finite differences)."""
    from test_amm import _rigid_mcg

    rng = np.random.default_rng(4)
    for _ in range(3):
        q, qd = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3)
        M, c = rigid.mc(q, qd)
        Mr, cr, _ = _rigid_mcg(arm, q, qd)
        np.testing.assert_allclose(M, Mr, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(c, cr, rtol=1e-6, atol=1e-6)


def test_self_motion_manifold():
    lo, hi = R.self_motion_range(X0, L3)
    np.testing.assert_allclose(np.degrees([lo, hi]), [-36.869897645844, 90.0], atol=1e-9)
    phi = np.linspace(lo, hi, 9)[1:-1]
    for elbow in (1, -1):
        Q = R.self_motion(X0, L3, phi, elbow)
        np.testing.assert_allclose(kin.rigid_forward(Q, L3), np.broadcast_to(X0, (phi.size, 2)), atol=1e-12)
        np.testing.assert_allclose(Q.sum(axis=1), phi, atol=1e-12)
        assert np.all(np.sign(Q[:, 1]) == elbow)
    # the families meet at the ends (q2 = 0)
    np.testing.assert_allclose(R.self_motion(X0, L3, hi, 1), R.self_motion(X0, L3, hi, -1), atol=1e-6)
    with pytest.raises(ValueError, match="phi must be in"):
        R.self_motion(X0, L3, 2.0)


@pytest.mark.parametrize("method", ["LMJA", "LMKE", "GMKE"])
@pytest.mark.parametrize("projector", ["printed", "consistent"])
def test_compiled_clik_equals_numpy_reference_and_tracks(method, projector, rigid):
    q0 = R.self_motion(X0, L3, 0.3, -1)
    des = R.cartesian_quintic(X0, XF, 0.5)
    s = R.CLIKSettings(method=method, projector=projector)
    r = R.clik(q0, des, 0.2, lengths=L3, settings=s, rigid=rigid, dt_out=1e-3)
    ref = R.clik(q0, des, 0.02, lengths=L3, settings=s, rigid=rigid, integrator="euler", dt=1e-4,
                 dt_out=1e-3, flex=None)   # Python loop over the same kernel
    np.testing.assert_allclose(r.q[:21], ref.q, atol=1e-12)
    for k in (0, 57, 143):
        x, xd, xdd = (a[0] for a in des(np.array([r.t[k]])))
        acc = R.case_acceleration(r.q[k], r.qd[k], x, xd, xdd, lengths=L3, settings=s, rigid=rigid)
        np.testing.assert_allclose(r.qdd[k], acc, rtol=1e-10, atol=1e-10)
    # task-space: the accurate integrator tracks to ~1e-9; Euler at 1e-4 s to a fraction of a mm
    acc_run = R.clik(q0, des, 0.2, lengths=L3, settings=s, rigid=rigid, integrator="DOP853")
    assert acc_run.tracking_error.max() < 1e-8
    assert 1e-7 < r.tracking_error.max() < 1e-3


def test_null_space_task_leaves_the_tip_alone(rigid):
    """J q̈ + J̇ q̇ = b for every case: the null-space terms do not move the end-effector (E.30)-(E.32)."""
    rng = np.random.default_rng(5)
    q, qd, _ = _random_case(rng)
    xd_, xdd_ = kin.rigid_jacobian(q, L3) @ qd, rng.normal(size=2)
    x_ = kin.rigid_forward(q, L3)
    for m in ("LMJA", "LMKE", "GMKE"):
        for p in R.PROJECTORS:
            acc = R.case_acceleration(q, qd, x_, xd_, xdd_, lengths=L3, settings=R.CLIKSettings(m, projector=p),
                                      rigid=rigid)
            xdd = kin.rigid_jacobian(q, L3) @ acc + kin.rigid_jacobian_dot(q, qd, L3) @ qd
            np.testing.assert_allclose(xdd, xdd_, atol=1e-10)


def test_bad_input(rigid):
    q0 = R.self_motion(X0, L3, 0.3, -1)
    with pytest.raises(ValueError, match="unreachable"):
        R.clik(q0, R.cartesian_quintic(X0, [4.0, 2.5], 0.5), 1.0, lengths=L3, settings=R.CLIKSettings(),
               rigid=rigid)
    with pytest.raises(ValueError, match="Kp must be symmetric positive definite"):
        R.CLIKSettings(Kp=((1.0, 0.0), (0.0, -1.0)))
    with pytest.raises(ValueError, match="Kv must be symmetric positive definite"):
        R.CLIKSettings(Kv=((1.0, 0.5), (0.0, 1.0)))
    with pytest.raises(ValueError, match="beta"):
        R.CLIKSettings(beta=-1.0)
    with pytest.raises(ValueError, match="method"):
        R.CLIKSettings(method="XYZ")

    def nan_traj(t):
        x, xd, xdd = R.cartesian_quintic(X0, XF, 0.5)(t)
        x[len(x) // 2] = np.nan
        return x, xd, xdd

    with pytest.raises(ValueError, match="x_des must be finite"):
        R.clik(q0, nan_traj, 1.0, lengths=L3, settings=R.CLIKSettings(), rigid=rigid)
    with pytest.raises(ValueError, match="q0 contains NaN"):
        R.clik([np.nan, 0, 0], R.cartesian_quintic(X0, XF, 0.5), 1.0, lengths=L3, settings=R.CLIKSettings())
    with pytest.raises(ValueError, match="needs rigid"):
        R.clik(q0, R.cartesian_quintic(X0, XF, 0.5), 1.0, lengths=L3, settings=R.CLIKSettings("GMKE"))


def test_singular_jacobian_raises_without_damping_and_damping_fixes_it():
    J = kin.rigid_jacobian([0.2, 0.0, 0.0], L3)                  # stretched arm: rank 1
    with pytest.raises(R.SingularJacobianError, match="damping"):
        R.weighted_pinv(J)
    Jd = R.weighted_pinv(J, damping=0.1)
    assert np.all(np.isfinite(Jd))
    # a CLIK started at the stretched arm
    des = R.cartesian_quintic([4.5, 0.0], [4.0, 0.5], 0.5)
    with pytest.raises(R.SingularJacobianError, match="singular at t = 0"):
        R.clik([0.0, 0.0, 0.0], des, 0.1, lengths=L3, settings=R.CLIKSettings())
    r = R.clik([0.0, 0.0, 0.0], des, 0.1, lengths=L3, settings=R.CLIKSettings(w0=0.5, lambda_max=0.2))
    assert np.all(np.isfinite(r.q))
    lam = R.manipulability_damping(J, 0.5, 0.2)
    assert lam == pytest.approx(0.2)


def test_study_pipeline_one_config_and_summaries():
    """run_case end to end (CLIK + E.8 + metrics) on one start, and the summary / variance bookkeeping."""
    import pandas as pd

    cfg = R.study_configs(2)
    assert [c["elbow"] for c in cfg] == [1, -1]
    row = R.run_case({**cfg[1], "method": "GMKE", "projector": "printed", "gravity": False, "fast": True})
    assert row["ee_resid_rms"] > 0 and np.isfinite(row["ee_resid_rms"])
    assert row["track_rigid_max"] < 1e-3 and row["f_low_final_hz"] > 1.0
    assert row["tau3_ratio"] == pytest.approx(row["tau3_peak"] / R.joint_limits(fl.lab.three_link_arm())["torque"][2])
    # bookkeeping on a synthetic balanced table: method effect only -> share_method = 1
    df = pd.DataFrame([{"config": c, "method": m, "gravity": True, "projector": "printed",
                        "ee_resid_rms": {"LMJA": 1.0, "GMKE": 0.5}[m] * 1.0}
                       for c in ("a", "b", "c") for m in ("LMJA", "GMKE")])
    vd = R.variance_decomposition(df)
    assert vd.share_method[0] == pytest.approx(1.0) and vd.share_config[0] == pytest.approx(0.0)
    sm = R.robustness_summary(df)
    assert sm.n_better[0] == 3 and sm.median_change[0] == pytest.approx(-0.5)


def test_joint_limits_tables_4_2_4_3(arm):
    lim = R.joint_limits(arm)
    np.testing.assert_allclose(lim["torque"], [min(61 * 37.1, 1400), min(50 * 35.0, 380), min(35 * 6.10, 55)])
    np.testing.assert_allclose(lim["speed"], np.array([1400, 2000, 3000]) * 2 * np.pi / 60 / [61, 50, 35])


def test_flexaware_batch_equals_the_one_state_call(arm):
    model = fl.amm.AssumedModesModel(arm, n_modes=2, q_r0=R.self_motion(X0, L3, 0.3, -1))
    fa = R.FlexAware(model)
    rng = np.random.default_rng(5)
    Q, QD = rng.uniform(-2, 2, size=(20, 3)), rng.normal(size=(20, 3))
    W, z = fa.batch(Q, QD)
    for k in range(20):
        Wk, zk = fa(Q[k], QD[k])
        np.testing.assert_allclose(W[k], Wk, rtol=1e-13, atol=0)
        np.testing.assert_allclose(z[k], zk, rtol=1e-12, atol=1e-14 * np.abs(zk).max())


def test_robustness_group_refuses_other_configurations():
    cases = R.robustness_cases(R.study_configs(2), methods=("LMJA",))
    with pytest.raises(ValueError, match="config"):
        R.robustness_group(config=cases[0]["config"], cases=cases)


# --- validity of the frozen-mode, small-deflection model (Paper E notebook, Sec. 4) -----------------------------
def test_switched_modes_equal_the_frozen_run_when_the_configuration_does_not_change():
    """A basis switch at an unchanged configuration is the identity: the reference reproduces the frozen model."""
    from flexlib.models import amm
    from flexlib.studies import redundancy_study as RS

    arm = fl.lab.three_link_arm(2.0)
    q0 = np.radians([-15.0, 101.0, -71.0])
    t = np.arange(0.0, 0.3 + 1e-12, 1e-3)
    zeros = np.zeros((t.size, 3))
    res = R.CLIKResult(t=t, q=np.tile(q0, (t.size, 1)), qd=zeros, qdd=zeros,
                       x=np.tile(fl.kinematics.rigid_forward(q0, arm.length), (t.size, 1)), x_des=None,
                       settings=R.CLIKSettings(), integrator="none")
    ref = RS.switched_modes_response(arm, res, gravity=True, switch_every_s=0.05, t_move=0.2)
    assert len(ref["switch_times"]) == 5 and ref["projection_error"] < 1e-9
    model = amm.AssumedModesModel(arm, n_modes=2, q_r0=q0)
    sim = model.simulate_prescribed(t, res.q, res.qd, res.qdd)
    np.testing.assert_allclose(ref["w"], model.tip_deflections(sim.q), atol=1e-12)
    np.testing.assert_allclose(ref["x_flex"], model.tip_positions(sim.q)[:, -1], atol=1e-12)
    met = RS.residual_vibration(t, ref["x_flex"], res.x, ref["w"], ref["e_static"], t_move=0.2)
    assert met["ee_resid_rms"] < 1e-9 and met["w1_peak"] < 1e-9      # at rest in equilibrium: nothing vibrates
    with pytest.raises(ValueError, match="switch_every_s"):
        RS.switched_modes_response(arm, res, switch_every_s=0.0)


def test_bending_state_matches_the_root_moment_of_a_horizontal_link():
    """Static sag of the horizontal arm: link 3's root curvature is M/EI with M = g (m_p l + rho A l^2 / 2)."""
    from flexlib.models import amm
    from flexlib.studies import redundancy_study as RS

    arm = fl.lab.three_link_arm(2.0)
    model = amm.AssumedModesModel(arm, n_modes=3, q_r0=np.zeros(3))
    q = np.concatenate([np.zeros(3), model.static_equilibrium(np.zeros(3))])[None, :]

    class Run:
        pass
    run = Run()
    run.q = q
    b = RS.bending_state(model, run)
    moment = 9.81 * (arm.payload_kg * 1.5 + arm.rho_A[2] * 1.5 ** 2 / 2)
    strain = moment / arm.EI[2] * arm.height[2] / 2
    assert b["strain_peak"][2] == pytest.approx(strain, rel=0.01)     # 3 clamped modes: curvature to < 1 %
    assert b["stress_peak_pa"][2] == pytest.approx(strain * arm.youngs_modulus, rel=0.01)
    # foreshortening 1/2 int w'^2 dx is second order: (w/l)^2 l times a shape factor of order one
    w_tip = model.tip_deflections(q)[0, 2]
    assert 0.3 * w_tip ** 2 / 1.5 < b["foreshortening_peak_m"][2] < 1.0 * w_tip ** 2 / 1.5
