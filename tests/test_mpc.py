"""The gain-scheduled MPC (flexlib.control.mpc): its QP against the LQR and a second solver, a closed loop, bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla

import flexlib as fl
from flexlib.control import mpc
from flexlib.control.linear import bryson_weights, dare, linearise, zoh

B = fl.benchmark


@pytest.fixture(scope="module")
def design():
    # the design a benchmark case gives its controller (the PD ignores it; only its Design is used here)
    return B.simulate_case("pd", "joint_small", 2.0, "D_start")["controller"].d


@pytest.fixture(scope="module")
def controller(design):
    return mpc.MPC(design, mpc.MPCSettings(horizon=8))


def test_unconstrained_first_move_is_the_lqr(design, controller):
    """With P the DARE cost-to-go, the receding-horizon first move equals the infinite-horizon LQR's for any H.

    Both come from the same (A, B, Q, R); they differ by the round-off of two Riccati solutions and one dense solve
    (condition number of H below 1e8), so 1e-6 relative.
    """
    p = controller.points[-1]
    n, nx = controller.n, controller.nx
    lz = linearise(design.model, controller.points[-1]["x"][:n])
    A1, B1 = zoh(lz["Ac"], lz["Bc"], design.Ts)
    Q, R = bryson_weights(n, design.model.N, design.limits)
    Pr = sla.solve_discrete_are(A1, B1, Q, R)
    K = np.linalg.solve(R + B1.T @ Pr @ B1, B1.T @ Pr @ A1)
    K_mpc = np.linalg.solve(p["H"], p["WPhi"])[:n] * controller.lim[:, None]
    assert np.linalg.cond(p["H"]) < 1e8
    assert np.allclose(K_mpc, K, rtol=1e-6, atol=1e-6 * np.abs(K).max())
    # and the closed loop of the sampled linear model is stable with it (spectral radius < 1)
    assert np.abs(np.linalg.eigvals(A1 - B1 @ K_mpc)).max() < 1.0
    assert nx == 2 * design.model.N


def test_osqp_matches_a_second_solver_on_an_active_box(controller):
    """OSQP's answer on a QP with active torque limits agrees with scipy's bounded least squares.

    The same problem min ½ zᵀHz + gᵀz, |z| <= 1 is solved as min ‖Lᵀz + L⁻¹g‖² (H = L Lᵀ) by ``lsq_linear``; OSQP
    stops at eps = 1e-6 here, so the scaled torques agree to 1e-3 (its ADMM residuals bound the error by
    about eps · cond(H)^½).
    """
    import osqp
    import scipy.sparse as sp
    from scipy.optimize import lsq_linear

    p = controller.points[0]
    H = p["H"]
    rng = np.random.default_rng(3)
    g = rng.normal(size=H.shape[0]) * 3 * np.abs(np.diag(H)).max()       # pushes several inputs to their limit
    s = osqp.OSQP()
    s.setup(P=sp.csc_matrix(np.triu(H)), q=g, A=sp.identity(H.shape[0], format="csc"), l=-np.ones(H.shape[0]),
            u=np.ones(H.shape[0]), eps_abs=1e-6, eps_rel=1e-6, max_iter=20000, polishing=True, verbose=False)
    z_osqp = s.solve(raise_error=False).x
    L = np.linalg.cholesky(H)
    z_ls = lsq_linear(L.T, -np.linalg.solve(L, g), bounds=(-1, 1), tol=1e-12).x
    assert np.sum(np.isclose(np.abs(z_ls), 1.0)) >= 3                      # the box is active
    assert np.max(np.abs(z_osqp - z_ls)) < 1e-3


def test_compensated_joints_put_the_deflected_tip_on_the_rigid_tip(design):
    """Three Newton steps on (tip, last inclination): the residual falls far below the deflection it removes."""
    m = design.model
    q_r = design.ref.q_target
    qc = mpc.compensated_joints(m, q_r)
    rigid_tip = m.tip_positions(np.r_[q_r, np.zeros(m.N - 3)])[-1]
    sag = np.linalg.norm(m.tip_positions(np.r_[q_r, m.static_equilibrium(q_r)])[-1] - rigid_tip)
    err = np.linalg.norm(m.tip_positions(np.r_[qc, m.static_equilibrium(qc)])[-1] - rigid_tip)
    assert sag > 0.02 and err < 1e-3 * sag


def test_mpc_on_the_benchmark_reports_solve_times():
    """A nominal case: bounded, within the limits, tip on target; solve-time summary present for the MPC only."""
    r = B.run_case("mpc", "joint_small", 2.0, "D_start")
    assert r["stable"] and r["peak_torque_ratio"] <= 1.0 + 1e-12
    # the nominal truth differs from the design model by the third mode of each link only, so the model-based
    # compensation removes the static deflection (tens of mm for the PD) almost entirely
    assert r["final_error_m"] < 2e-3
    assert 0 < r["solve_median_ms"] <= r["solve_p99_ms"] <= r["solve_max_ms"] and math.isfinite(r["solve_max_ms"])
    r_pd = B.run_case("pd", "joint_small", 2.0, "D_start")
    assert all(math.isnan(r_pd[k]) for k in ("solve_median_ms", "solve_p99_ms", "solve_max_ms"))


def test_bad_settings_and_measurements(design, controller):
    with pytest.raises(ValueError, match="horizon"):
        mpc.MPCSettings(horizon=0)
    with pytest.raises(ValueError, match="schedule_s"):
        mpc.MPCSettings(schedule_s=-1.0)
    with pytest.raises(ValueError, match="settings"):
        mpc.MPC(design, settings={"horizon": 5})
    with pytest.raises(ValueError, match="imu_rate"):
        controller(0.0, {"q": np.zeros(3), "qd": np.zeros(3)})


def test_disturbance_estimate_shrinks_a_payload_offset():
    """With the truth's payload 1 kg off the design's, the disturbance model at least halves the final tip error.

    Measured (22 Dec 2026, the filter on encoders and gyros): 446 mm without, 29 mm with; the joints end on their
    compensated targets (to 0.1 mrad), and the 29 mm left is the compensation computed for the wrong payload (the
    truth's static deflection at the compensated joints). With the ideal inclination the filter read before, the
    disturbance model left 53 mm (197 mm without): encoders and inclinations could not both be explained.
    """
    off = B.simulate_case(lambda d: mpc.MPC(d, mpc.MPCSettings(disturbance_sigma=0.0)), "joint_large", 2.0,
                          "D_start", truth="soft")
    on = B.simulate_case("mpc", "joint_large", 2.0, "D_start", truth="soft")
    err = {k: np.linalg.norm(v["tip"][-1] - v["ref"].tip_target) for k, v in (("off", off), ("on", on))}
    assert on["stable"] and err["off"] > 0.1 and err["on"] < 0.5 * err["off"]
    with pytest.raises(ValueError, match="disturbance_sigma"):
        mpc.MPCSettings(disturbance_sigma=-1.0)


def test_doubling_riccati_matches_scipy_and_checks_its_residual(design):
    """The doubling DARE agrees with scipy's QZ solver where that one works (both to round-off, 1e-9 relative)."""
    lz = linearise(design.model, design.ref.q_target)
    A1, B1 = zoh(lz["Ac"], lz["Bc"], design.Ts)
    Q, R = bryson_weights(3, design.model.N, design.limits)
    X = dare(A1, B1, Q, R)
    X_ref = sla.solve_discrete_are(A1, B1, Q, R)
    assert np.max(np.abs(X - X_ref)) < 1e-9 * np.max(np.abs(X_ref))
    with pytest.raises(ValueError, match="shapes"):
        dare(A1, B1, Q, R[:2, :2])
    with pytest.raises(ValueError, match="did not converge"):          # an unstabilisable pair
        dare(np.diag([1.5, 0.5]), np.array([[0.0], [1.0]]), np.eye(2), np.eye(1))


@pytest.mark.parametrize("controller", ["lqr", "mpc", "composite"])
def test_model_based_controllers_stay_bounded_on_the_loaded_circle(controller):
    """The 2 m/s circle with 2 kg: with one Kalman predictor linearised at the target LQR and composite left the
    bounded region; with the filter scheduled along the reference the LQR stays bounded (issue 18, item 4), and so
    does the MPC. The composite (on the gyros since 22 Dec 2026) stays bounded since its fast part regulates about
    the slow manifold and its filter predicts with the design model itself (issue 18, item 3)."""
    r = B.run_case(controller, "circle", 2.0, "D_start")
    assert r["stable"]
