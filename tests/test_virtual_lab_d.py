"""Paper D virtual lab: truth sensor kinematics (flexible, closed form) and the recorded datasets."""
from __future__ import annotations

import numpy as np
import pytest

import flexlib as fl
from flexlib.virtual_lab import paper_d as pd


@pytest.fixture(scope="module")
def suite():
    model = pd.truth_model(2.0)
    return pd.SensorSuite(model, 4, 1e-3, seed=0, noise=False)


def _traj(N, seed=1):
    rng = np.random.default_rng(seed)
    scale = np.r_[np.ones(3), 0.01 * np.ones(N - 3)]
    a, b, c = (rng.normal(size=N) * scale for _ in range(3))
    w = 3.0 + rng.random(N) * 20

    def f(t, d=0):
        return [a + b * t + c * t**2 + 0.01 * np.sin(w * t), b + 2 * c * t + 0.01 * w * np.cos(w * t),
                2 * c - 0.01 * w**2 * np.sin(w * t)][d]
    return f


def test_truth_kinematics_against_finite_differences(suite):
    """Specific force, rate and frame from the closed form equal finite differences of the flexible positions."""
    N = suite.model.N
    f = _traj(N)
    t0, h = 0.3, 1e-4
    F, G, P, _ = suite.kinematics(f(t0)[None], f(t0, 1)[None], f(t0, 2)[None])
    Pp = suite.kinematics(f(t0 + h)[None], f(t0 + h, 1)[None], f(t0 + h, 2)[None])[2]
    Pm = suite.kinematics(f(t0 - h)[None], f(t0 - h, 1)[None], f(t0 - h, 2)[None])[2]
    acc = (Pp - 2 * P + Pm) / h**2 - np.array([0.0, -fl.lab.GRAVITY])
    np.testing.assert_allclose(np.linalg.norm(acc, axis=-1), np.linalg.norm(F, axis=-1), rtol=2e-5)
    # direction: the specific force in the sensor frame rotated by the sensor angle gives the base-frame vector
    qf = f(t0)[3:].reshape(3, -1)
    # the linearised E = 1 + j w' of (C.7) turns by arctan(w'), not w'
    at = lambda x: np.arctan(x)  # noqa: E731
    ang = np.cumsum(f(t0)[:3]) + np.concatenate([[0.0], np.cumsum(at(np.einsum("ij,ij->i", qf, suite.dphi_e)))[:-1]])
    ang = ang + at(np.einsum("ij,ij->i", qf, suite.dphi_a))
    world = (F[0, :, 0] + 1j * F[0, :, 1]) * np.exp(1j * ang)
    np.testing.assert_allclose(world, acc[0, :, 0] + 1j * acc[0, :, 1], rtol=1e-6, atol=1e-5)
    # gyro: time derivative of the sensor angle
    def angle(t):
        q = f(t)
        qf_ = q[3:].reshape(3, -1)
        return (np.cumsum(q[:3]) + np.concatenate([[0.0], np.cumsum(at(np.einsum("ij,ij->i", qf_, suite.dphi_e)))[:-1]])
                + at(np.einsum("ij,ij->i", qf_, suite.dphi_a)))
    np.testing.assert_allclose(G[0], (angle(t0 + h) - angle(t0 - h)) / (2 * h), rtol=1e-3, atol=1e-4)


def test_rigid_limit_equals_the_recursion_of_the_estimator(suite):
    """With zero deflection the truth readings equal (D.7)-(D.11) (flexlib.imu): two independent derivations."""
    N = suite.model.N
    t = np.linspace(0.0, 1.0, 21)
    q, qd, qdd = fl.trajectory.quintic(np.deg2rad(pd.Q0_DEG), np.deg2rad(pd.QF_DEG), 1.0, t)
    Z = np.zeros((t.size, N - 3))
    F, G, _, _ = suite.kinematics(np.hstack([q, Z]), np.hstack([qd, Z]), np.hstack([qdd, Z]))
    rec = fl.imu.accelerometer_readings(q, qd, qdd, [1.5] * 3, fl.lab.IMU_OFFSETS_M)
    np.testing.assert_allclose(F[..., 0], rec[..., 1], atol=1e-9)
    np.testing.assert_allclose(F[..., 1], rec[..., 2], atol=1e-9)
    np.testing.assert_allclose(G, np.cumsum(qd, axis=1), atol=1e-12)


def test_sensor_kinematics_bad_input(suite):
    m = suite.model
    with pytest.raises(ValueError, match="columns"):
        pd.sensor_kinematics(np.zeros((2, 5)), np.zeros((2, 5)), np.zeros((2, 5)), lengths=[1.5] * 3, n_modes=3,
                             phi_a=suite.phi_a, dphi_a=suite.dphi_a, phi_e=suite.phi_e, dphi_e=suite.dphi_e,
                             x_a=suite.x_a, y_a=suite.y_a)
    bad = np.zeros((1, m.N))
    bad[0, 4] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        pd.sensor_kinematics(bad, bad * 0, bad * 0, lengths=[1.5] * 3, n_modes=3, phi_a=suite.phi_a,
                             dphi_a=suite.dphi_a, phi_e=suite.phi_e, dphi_e=suite.dphi_e, x_a=suite.x_a,
                             y_a=suite.y_a)


def test_noise_levels_follow_the_datasheet():
    model = pd.truth_model(2.0)
    s = pd.SensorSuite(model, 20000, 1e-3, seed=5)
    spec = fl.lab.stim300()
    np.testing.assert_allclose(s.acc_white.std(), spec.accel_vrw_m_s_sqrt_s / np.sqrt(1e-3), rtol=0.02)
    np.testing.assert_allclose(s.gyr_white.std(), spec.gyro_arw_rad_sqrt_s / np.sqrt(1e-3), rtol=0.02)
    s2 = pd.SensorSuite(model, 50, 1e-3, seed=5)
    np.testing.assert_array_equal(s.acc_white[:50], s2.acc_white)     # seeded


def test_inclination_dataset_schema_and_provenance():
    ds = fl.datasets.load("D_inclination_sim")
    meta = ds.meta
    for key in ("generator", "seed", "description", "tuned_to"):
        assert key in meta, key
    cols = ds.csv("readings.csv", required=("t_s", "q1_rad", "imu3_ay_m_s2", "imu3_true0g_az_m_s2"))
    assert all(np.all(np.isfinite(v)) for v in cols.values())
    assert np.all(np.diff(cols["t_s"]) > 0)
    # the noise-free truth at rest reads gravity: |f| = g at the start (rigid, at rest)
    f0 = np.hypot(cols["imu1_true_ay_m_s2"][0], cols["imu1_true_az_m_s2"][0])
    assert f0 == pytest.approx(fl.lab.GRAVITY, rel=1e-9)
    assert ds.truth["rigid"] is True


def test_closed_loop_with_armature_is_stable_and_tracks():
    """The cascade of design_cascade on the flexible truth arm with the rotor armature on the joints (0.3 s)."""
    qf = np.asarray(pd.Q0_DEG) + [1.0, -1.0, 1.0]
    model, run, ref, _ = pd._closed_loop_case(q0_deg=pd.Q0_DEG, qf_deg=qf, t_f=0.3, t_pre=0.05, t_post=0.25,
                                              compensate=False, seed=1, noise=False)
    R = np.array([ref(t)[0] for t in run.t])
    assert np.all(np.isfinite(run.y))
    err = np.abs(run.y[:, :3] - R)
    assert np.max(err) < np.deg2rad(0.5)                                 # a small fast move, no limit cycle
    assert np.all(np.abs(run.y[-50:, model.N:model.N + 3]) < np.deg2rad(2.0))  # joints come to rest
    lim = np.asarray(fl.lab.three_link_arm(2.0).motor_peak_torque) * np.asarray(fl.lab.three_link_arm(2.0).gear_ratio)
    assert np.all(np.abs(run.tau).max(axis=0) <= lim + 1e-9)             # current limits respected
    arm = fl.lab.three_link_arm(2.0)                                     # the truth carries the drives' armature
    np.testing.assert_array_equal(model.armature, fl.lab.joint_armature(arm))
    np.testing.assert_allclose(model.armature, np.asarray(fl.lab.lab_drives().rotor_inertia) * np.square(arm.gear_ratio))
    ds = fl.datasets.load("D_static_compensation")                       # and the dataset says which it used
    np.testing.assert_allclose(ds.truth["closed_loop"]["armature_kg_m2"], model.armature, rtol=1e-12)


def test_static_compensation_dataset_holds_the_closed_loop():
    ds = fl.datasets.load("D_static_compensation")
    assert "ASSUMED" in ds.meta["description"] and "DECIMATED" in ds.meta["description"]
    for case in ("uncompensated", "compensated"):
        cols = ds.csv(f"closed_loop_{case}_100hz.csv", required=("t_s", "tracker_x_m", "reflector_ref_y_m",
                                                                  "q3_true_rad", "slope3_tip_true_rad"))
        assert np.allclose(np.diff(cols["t_s"]), 0.01)
        assert cols["t_s"][-1] == pytest.approx(10.0)
    cl = ds.truth["closed_loop"]
    assert cl["compensated"]["reflector_error_end_m"] < cl["uncompensated"]["reflector_error_end_m"]


def test_deflection_explorer_pipeline_and_bad_input():
    j3 = fl.datasets.load("D_joint3_move").csv("run_1khz.csv")
    t, raw, lp = fl.deflection.estimate_link(j3, tau=0.5, cutoff_hz=0.1)
    assert t.shape == raw.shape == lp.shape and np.all(np.isfinite(lp))
    assert np.std(lp) < np.std(raw)                                      # the low-pass smooths
    with pytest.raises(ValueError, match="cutoff_hz"):
        fl.deflection.estimate_link(j3, cutoff_hz=600.0)
    with pytest.raises(ValueError, match="link"):
        fl.deflection.estimate_link(j3, link=4)
