"""Cascade joint control of Fig. D.3 (flexlib.control): design step, limits, tracking, compensation, bad input."""
from __future__ import annotations

import numpy as np
import pytest

import flexlib as fl
from flexlib.control import cascade as control


@pytest.fixture(scope="module")
def arm():
    return fl.lab.three_link_arm(2.0)


@pytest.fixture(scope="module")
def gains(arm):
    return control.design_cascade(arm, Ts=1e-3)


def test_inertia_range_bounds(arm):
    lo, hi = control.joint_inertia_range(arm, rotor_inertia=np.zeros(3))
    assert np.all(lo <= hi)
    # joint 3 sees link 3 and the payload only: its inertia does not depend on the configuration
    m3, l3 = arm.link_mass[2], arm.length[2]
    j3 = m3 * l3**2 / 3 + arm.hub_inertias[2] + arm.payload_inertia + arm.payload_kg * l3**2
    assert lo[2] == pytest.approx(j3, rel=1e-12) and hi[2] == pytest.approx(j3, rel=1e-12)
    # joint 1 stretched: the straight arm is the largest inertia (parallel-axis sum of every body)
    assert hi[0] > 3 * lo[0]


def test_design_places_poles_and_verifies(arm, gains):
    J = np.asarray(gains.inertia_max)
    wv = 2 * np.pi * np.asarray(gains.bandwidths_hz["velocity"])
    np.testing.assert_allclose(gains.ki_velocity, wv**2 * J, rtol=1e-12)
    for loop in ("current", "velocity", "position"):
        assert all(0 < r < 1 for r in gains.poles[loop]), loop


@pytest.mark.parametrize("kw, word", [({"velocity_bandwidth_hz": 150.0}, "velocity loop"),
                                      ({"kp_position": (400.0, 2.0, 2.0)}, "position loop"),
                                      ({"kp_velocity": (1e6, 1e3, 1e2)}, "kp_velocity")])
def test_design_rejects_unstable_gains(arm, kw, word):
    with pytest.raises(control.UnstableLoopError, match=word):
        control.design_cascade(arm, Ts=1e-3, **kw)


def test_unstable_gains_really_diverge(arm):
    """The rejected velocity gain does blow up the sampled loop (the check is not conservative noise)."""
    J, Ts, kp = 38.5, 1e-3, 2.0e5
    v, tau_prev, vs = 1.0, 0.0, []
    for _ in range(50):                       # one-sample delay, rigid 1/(J s) plant
        tau = -kp * v
        v += Ts * tau_prev / J
        tau_prev = tau
        vs.append(abs(v))
    assert vs[-1] > 1e3


@pytest.mark.parametrize("kw, name", [({"Ts": -1.0}, "Ts"), ({"damping": 0.0}, "damping"),
                                      ({"velocity_bandwidth_hz": 600.0}, "Nyquist"),
                                      ({"position_bandwidth_hz": (1.0, -2.0, 1.0)}, "position_bandwidth_hz")])
def test_design_bad_inputs_named(arm, kw, name):
    with pytest.raises(ValueError, match=name):
        control.design_cascade(arm, **kw)


def test_encoder_quantise():
    q = np.array([0.1234567, -1.0, 2.0])
    N = np.array([61, 50, 35])
    qq = control.encoder_quantise(q, N, 12)
    res = 2 * np.pi / (N * 4096)
    assert np.all(np.abs(qq - q) <= res / 2 + 1e-15)
    with pytest.raises(ValueError, match="bits"):
        control.encoder_quantise(q, N, 0)


def _rigid_bodies(arm):
    """(link index, distance along that link, mass, rotary inertia) of every rigid body of the arm."""
    out = []
    for k in range(3):
        out.append((k, arm.length[k] / 2, arm.link_mass[k], arm.J_link[k]))
        if k > 0:
            out.append((k, 0.0, arm.hub_masses_kg[k], arm.hub_inertias[k]))
        else:
            out.append((k, 0.0, 0.0, arm.hub_inertias[k]))
    out.append((2, arm.length[2], arm.payload_kg, arm.payload_inertia))
    return out


def rigid_mcg(arm, q, qd, g0=9.81):
    """Rigid planar 3-link M, c, g by complex-number kinematics of point bodies + rotary inertias (test helper)."""
    a, ad = np.cumsum(q), np.cumsum(qd)
    e = np.exp(1j * a)
    M, c, g = np.zeros((3, 3)), np.zeros(3), np.zeros(3)
    for k, d, m, J in _rigid_bodies(arm):
        lens = [arm.length[j] for j in range(k)] + [d]
        # dp/dq_i: sum over segments j >= i of 1j * len_j e^{j a_j}
        seg = np.array([1j * lens[j] * e[j] for j in range(k + 1)])
        Jp = np.array([seg[i:].sum() if i <= k else 0.0 for i in range(3)])
        acc_v = sum(-ad[j] ** 2 * lens[j] * e[j] for j in range(k + 1))      # velocity-product acceleration
        M += m * np.real(np.outer(np.conj(Jp), Jp))
        c += m * np.real(np.conj(Jp) * acc_v)
        g += m * g0 * np.imag(Jp)
        Jw = np.array([1.0 if i <= k else 0.0 for i in range(3)])
        M += J * np.outer(Jw, Jw)
    return M, c, g


def test_rigid_helper_matches_model_rigid_part(arm):
    model = fl.amm.AssumedModesModel(arm, n_modes=1, backend="python")
    q, qd = np.array([0.3, -1.1, 0.7]), np.array([0.4, -0.2, 0.9])
    for A, B in zip(rigid_mcg(arm, q, qd), model.rigid_mcg(q, qd)):
        np.testing.assert_allclose(A, B, rtol=1e-9, atol=1e-9)


def _rigid_run(arm, gains, t_f=1.0, t_end=1.5, q0=(90.0, -90.0, -45.0), qf=(80.0, -45.0, -90.0)):
    """Cascade on the rigid-link model, explicit RK4 with 2 sub-steps per PLC period."""
    q0r, qfr = np.deg2rad(q0), np.deg2rad(qf)

    def ref(t):
        q, qd, qdd = fl.trajectory.quintic(q0r, qfr, t_f, np.array([t]))
        return q[0], qd[0], qdd[0]

    g0 = rigid_mcg(arm, q0r, np.zeros(3))[2]
    ctrl = control.CascadeController(arm, ref, gains=gains, tau_hold=g0)
    Ts, h = 1e-3, 5e-4

    def f(x, tau):
        M, c, g = rigid_mcg(arm, x[:3], x[3:])
        return np.concatenate([x[3:], np.linalg.solve(M, tau - c - g)])

    x = np.concatenate([q0r, np.zeros(3)])
    errs, taus, q_prev = [], [], x[:3].copy()
    for k in range(int(round(t_end / Ts)) + 1):
        t = k * Ts
        meas = {"q": x[:3], "qd": (x[:3] - q_prev) / Ts if k else np.zeros(3)}
        q_prev = x[:3].copy()
        tau = ctrl(t, meas)
        errs.append(x[:3] - ref(t)[0])
        taus.append(tau)
        for _ in range(2):
            k1 = f(x, tau)
            k2 = f(x + h / 2 * k1, tau)
            k3 = f(x + h / 2 * k2, tau)
            k4 = f(x + h * k3, tau)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(errs), np.array(taus), ctrl


def test_cascade_tracks_quintic_on_rigid_model(arm, gains):
    errs, taus, ctrl = _rigid_run(arm, gains, t_end=0.35 if fl.fast_mode() else 1.5)
    # tracking bound: 3 deg during the 1 s move. The gains are small on purpose (design_cascade limits the
    # velocity gain by the hub + rotor inertia J_hf), so the error is of order degrees, not hundredths;
    # without the integrator preload or with a sign error the arm drops by tens of degrees.
    assert np.max(np.abs(errs)) < np.deg2rad(3.0)
    # torque limits of Tables 4.2/4.3 respected
    lim = np.minimum(np.asarray(arm.motor_peak_torque) * np.asarray(arm.gear_ratio) * ctrl.eta,
                     np.asarray(arm.gearbox_max_torque))
    assert np.all(np.abs(taus) <= lim * (1 + 1e-9))


def test_controller_holds_and_rejects_bad_measurement(arm, gains):
    ref = lambda t: (np.zeros(3), np.zeros(3), np.zeros(3))  # noqa: E731
    ctrl = control.CascadeController(arm, ref, gains=gains, tau_hold=np.array([10.0, 5.0, 1.0]))
    tau = ctrl(0.0, {"q": np.zeros(3), "qd": np.zeros(3)})
    np.testing.assert_allclose(tau, [10.0, 5.0, 1.0], rtol=1e-6)   # at rest on target: holds the preload
    with pytest.raises(ValueError, match="measurement"):
        ctrl(0.001, {"q": np.array([0.0, np.nan, 0.0]), "qd": np.zeros(3)})
    with pytest.raises(ValueError, match="reference"):
        control.CascadeController(arm, "not callable", gains=gains)


def test_compensator_matches_offline_pipeline():
    """Online D.4-D.6 with the low-pass equals the offline chain of flexlib.imu on the same samples."""
    rng = np.random.default_rng(3)
    K, Ts = 400, 1e-3
    q = np.deg2rad([90.0, -90.0, -45.0]) + 0.0 * rng.standard_normal((K, 3))
    slope = np.array([0.0, -0.012, -0.004])
    phi = np.cumsum(q, axis=1) + np.cumsum(slope)
    acc = np.zeros((K, 3, 3))
    acc[..., 1], acc[..., 2] = 9.81 * np.sin(phi), 9.81 * np.cos(phi)
    acc += 0.01 * rng.standard_normal(acc.shape)
    gyro = 1e-4 * rng.standard_normal((K, 3, 3))
    comp = control.DeflectionCompensator([1.5] * 3, fl.lab.IMU_OFFSETS_M, Ts=Ts, tau=0.5, cutoff_hz=0.1,
                                         induced="none")
    zero = (np.zeros(3), np.zeros(3), np.zeros(3))
    out = np.array([comp(k * Ts, {"q": q[k], "imu_accel": acc[k], "imu_gyro": gyro[k]}, zero) for k in range(K)])
    th_a = fl.imu.inclination(acc[..., 1], acc[..., 2])
    th = fl.imu.complementary_filter(th_a, gyro[..., 0], Ts, 0.5)
    dq = fl.imu.lowpass(fl.imu.deflection(th, q), Ts, 0.1)
    np.testing.assert_allclose(out, dq, atol=1e-12)
    with pytest.raises(ValueError, match="cutoff_hz"):
        control.DeflectionCompensator([1.5] * 3, fl.lab.IMU_OFFSETS_M, Ts=Ts, cutoff_hz=600.0)


def test_slope_chord_ratio_predicts_the_flexible_arm_at_rest():
    """Sec. D.2: w'_ie > Δq_i. Cantilever theory on the rigid geometry against the assumed-modes arm's static
    equilibrium (3 modes/link, full kinematics); the loads move by the deflection, an error of first order in the
    tip slope, so the tolerance is ratio x max |w'_ie|."""
    from flexlib.control.compensation import slope_chord_ratio
    from flexlib.virtual_lab.paper_d import truth_model

    model = truth_model(2.0)
    for q_deg in ((90, -90, -45), (80, -45, -90), (60, -30, 30), (30, 20, -40)):
        q = np.radians(q_deg)
        qf = model.static_equilibrium(q).reshape(3, -1)
        slope = np.array([qf[i] @ m.dphi_e[:qf.shape[1]] for i, m in enumerate(model.modes)])
        w = np.array([qf[i] @ m.phi_e[:qf.shape[1]] for i, m in enumerate(model.modes)])
        truth = slope / (w / 1.5)
        pred = slope_chord_ratio(model.arm, q)
        np.testing.assert_allclose(truth, pred, atol=0, rtol=np.abs(slope).max())
    # limits: a link loaded by its own weight alone gives 4/3 (horizontal last link, no payload)
    assert slope_chord_ratio(fl.lab.three_link_arm(0.0), np.zeros(3))[2] == pytest.approx(4 / 3)
    with pytest.raises(ValueError, match="q must be 3"):
        slope_chord_ratio(fl.lab.three_link_arm(0.0), [0.0, 1.0])
