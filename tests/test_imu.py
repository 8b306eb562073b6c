"""IMU estimation of Paper D: (D.4)-(D.11) against independent references (atan2, ahrs, finite differences)."""
import numpy as np
import pytest

import flexlib as fl
from flexlib.estimation import imu

L3 = np.array([1.5, 1.5, 1.5])
OFFSETS = np.array([[-0.185, 0.035, 0.0198], [-0.160, 0.030, 0.0198], [-0.063, 0.025, 0.0198]])   # Sec. D.4
G = 9.81


# --- (D.5) -------------------------------------------------------------------------------------------------------
def test_inclination_matches_atan2_in_all_quadrants():
    rng = np.random.default_rng(1)
    ang = rng.uniform(-np.pi, np.pi, 4000)
    r = rng.uniform(0.1, 30.0, ang.size)
    ay, az = r * np.sin(ang), r * np.cos(ang)
    got = imu.inclination(ay, az)
    np.testing.assert_allclose(got, np.arctan2(ay, az), atol=1e-12)
    for lo, hi in [(0, np.pi / 2), (np.pi / 2, np.pi), (-np.pi, -np.pi / 2), (-np.pi / 2, 0)]:
        assert np.sum((got > lo) & (got < hi)) > 500             # every quadrant exercised


@pytest.mark.parametrize("ay, az, expect", [
    # -pi + 1e-300 rounds to -pi, returned as +pi (the same direction, kept in (-pi, pi])
    (0.0, 1.0, 0.0), (1.0, 0.0, np.pi / 2), (-1.0, 0.0, -np.pi / 2), (0.0, -1.0, np.pi),
    (-0.0, -1.0, np.pi), (1e-300, -1.0, np.pi), (-1e-300, -1.0, np.pi), (-0.0, 1.0, 0.0),
    (5.0, 5.0, np.pi / 4), (-5.0, -5.0, -3 * np.pi / 4),
])
def test_inclination_boundaries_in_half_open_range(ay, az, expect):
    got = imu.inclination(ay, az)
    assert -np.pi < got <= np.pi
    assert got == pytest.approx(expect, abs=1e-15)


def test_inclination_undefined_case():
    with pytest.raises(ValueError, match="sample 2"):
        imu.inclination([1.0, 0.0, 0.0], [0.0, -1.0, 0.0])
    out = imu.inclination([1.0, 0.0], [0.0, 0.0], undefined="nan")
    assert out[0] == pytest.approx(np.pi / 2) and np.isnan(out[1])
    with pytest.raises(ValueError, match="a_z"):
        imu.inclination([1.0, 0.0], [0.0, np.nan])
    with pytest.raises(ValueError, match="undefined"):
        imu.inclination(1.0, 1.0, undefined="zero")


def test_printed_d5_is_not_atan2():
    """(D.5) as transcribed (a_z inside the square root) is not the half-angle identity."""
    def printed(ay, az):
        return np.where(az > 0, 2 * np.arctan(ay / np.sqrt(az ** 2 + ay ** 2 + az)),
                        2 * np.arctan(np.sqrt(az ** 2 + ay ** 2 - az) / ay))
    assert np.degrees(printed(1.0, 1.0)) == pytest.approx(60.0)
    ang = np.radians(np.linspace(-179.9, 179.9, 359801))          # 0.001 deg steps
    ang = ang[np.abs(ang) > 1e-3]
    with np.errstate(divide="ignore"):
        err = np.degrees(np.abs(printed(G * np.sin(ang), G * np.cos(ang)) - ang))
    # the stated magnitude and where it sits: 23.7 deg at +-43.6 and +-136.4 deg
    assert err.max() == pytest.approx(23.687, abs=5e-4)
    quadrant = np.floor(np.degrees(ang) / 90.0)
    peaks = [np.degrees(ang[quadrant == k][err[quadrant == k].argmax()]) for k in (-2, -1, 0, 1)]
    np.testing.assert_allclose(peaks, [-136.44, -43.56, 43.56, 136.44], atol=0.05)
    assert all(err[quadrant == k].max() == pytest.approx(23.687, abs=5e-4) for k in (-2, -1, 0, 1))
    ev = imu.ERRATA[0]["evidence"]
    assert "D.5" in imu.ERRATA[0]["where"] and "60 deg" in ev and "23.7 deg" in ev and "+-43.6" in ev
    assert "transcription error cannot be excluded" in ev


# --- (D.6) -------------------------------------------------------------------------------------------------------
def _loop_cf(th_a, w, dt, tau):
    a = tau / (tau + dt)
    out = np.empty_like(th_a)
    out[0] = th_a[0]
    for k in range(1, len(th_a)):
        out[k] = a * (out[k - 1] + w[k] * dt) + (1 - a) * th_a[k]
    return out


def test_complementary_filter_recursion_and_ahrs():
    from ahrs.filters import Complementary

    rng = np.random.default_rng(2)
    dt, K = 0.005, 3000
    t = np.arange(K) * dt
    phi = 0.8 * np.sin(1.3 * t) + 0.3
    w = np.gradient(phi, dt) + 0.02 + rng.normal(0, 0.01, K)
    acc = np.column_stack([np.zeros(K), G * np.sin(phi), G * np.cos(phi)]) + rng.normal(0, 0.3, (K, 3))
    th_a = imu.inclination(acc[:, 1], acc[:, 2])
    for tau in (0.0, 0.05, 1.0):
        ours = imu.complementary_filter(th_a, w, dt, tau)
        np.testing.assert_allclose(ours, _loop_cf(th_a, w, dt, tau), atol=1e-12)
        # ahrs: gain = alpha, roll = atan2(a_y, a_z), rate = gyro x; pitch irrelevant here
        gyr = np.column_stack([w, np.zeros(K), np.zeros(K)])
        ref = Complementary(gyr=gyr, acc=acc, Dt=dt, frequency=1 / dt, gain=imu.complementary_alpha(tau, dt))
        np.testing.assert_allclose(ours, ref.W[:, 0], atol=1e-10)
    # two IMUs at once, and the wrapped variant equals the plain one away from +-pi
    both = imu.complementary_filter(np.column_stack([th_a, -th_a]), np.column_stack([w, -w]), dt, 0.5)
    np.testing.assert_allclose(both[:, 1], -both[:, 0], atol=1e-12)
    np.testing.assert_allclose(imu.complementary_filter(th_a, w, dt, 0.5, wrap=True), both[:, 0], atol=1e-12)


def test_wrapped_filter_crosses_pi():
    dt, K = 0.01, 2000
    phi = np.pi - 0.5 + 1.0 * np.arange(K) * dt / (K * dt)          # passes through pi
    th_a = imu.inclination(np.sin(phi), np.cos(phi))                 # jumps from +pi to -pi
    w = np.full(K, 1.0 / (K * dt))
    out = imu.complementary_filter(th_a, w, dt, 0.5, wrap=True)
    err = np.angle(np.exp(1j * (out - phi)))
    assert np.abs(err).max() < 1e-9
    plain = imu.complementary_filter(th_a, w, dt, 0.5)
    assert np.abs(np.angle(np.exp(1j * (plain - phi)))).max() > 1.0   # the plain (D.6) smears the jump


def test_complementary_filter_bad_input():
    with pytest.raises(ValueError, match="dt"):
        imu.complementary_filter([0.0, 0.1], [0.0, 0.0], 0.0, 1.0)
    with pytest.raises(ValueError, match="tau"):
        imu.complementary_filter([0.0, 0.1], [0.0, 0.0], 0.01, -1.0)
    with pytest.raises(ValueError, match="sample 1"):
        imu.complementary_filter([0.0, np.nan], [0.0, 0.0], 0.01, 1.0)
    with pytest.raises(ValueError, match="gyro_rate"):
        imu.complementary_filter([0.0, 0.1], [0.0], 0.01, 1.0)


# --- (D.7)-(D.11) ------------------------------------------------------------------------------------------------
def _sensor_position(q, lengths, offsets):
    """Independent forward kinematics: base-frame position of every sensor, shape (K, n, 3)."""
    phi = np.cumsum(q, axis=1)
    ends = np.cumsum(lengths[:, None] * np.stack([np.cos(phi), np.sin(phi)], -1), axis=1)  # (K, n, 2)
    c, s = np.cos(phi), np.sin(phi)
    px = ends[..., 0] + c * offsets[:, 0] - s * offsets[:, 1]
    py = ends[..., 1] + s * offsets[:, 0] + c * offsets[:, 1]
    return np.stack([px, py, np.broadcast_to(offsets[:, 2], px.shape)], -1)


def _fd_readings(qfun, t, h, lengths, offsets, g):
    p = [_sensor_position(qfun(t + k * h), lengths, offsets) for k in (-1, 0, 1)]
    acc = (p[2] - 2 * p[1] + p[0]) / h ** 2                            # base frame
    f = acc - np.array([0.0, -g, 0.0])                                  # specific force a - g
    phi = np.cumsum(qfun(t), axis=1)
    c, s = np.cos(phi), np.sin(phi)
    fx = c * f[..., 0] + s * f[..., 1]                                  # into link frame i
    fy = -s * f[..., 0] + c * f[..., 1]
    return np.stack([f[..., 2], fx, fy], -1)                            # sensor axes of (D.11)


def _move(t):
    q0, qf = np.radians([90, -90, -45]), np.radians([80, -45, -90])
    return [x for x in fl.trajectory.quintic(q0, qf, 1.0, t)]


def test_readings_match_second_derivative_of_forward_kinematics():
    rng = np.random.default_rng(3)
    t = np.linspace(0.02, 0.98, 97)
    q, qd, qdd = _move(t)
    for g in (G, 0.0):
        got = imu.accelerometer_readings(q, qd, qdd, L3, OFFSETS, gravity=g)
        assert got.shape == (97, 3, 3)
        fd = _fd_readings(lambda s: _move(s)[0], t, 1e-4, L3, OFFSETS, g)
        np.testing.assert_allclose(got, fd, atol=2e-5)
    # a second, faster, random sinusoidal motion with random offsets
    A, W, P = rng.normal(size=(3, 3))
    off = rng.normal(scale=0.2, size=(3, 3))

    def qs(s):
        return A * np.sin(2 * W * s[:, None] + P)
    t = np.linspace(0, 2, 51)
    qd = 2 * W * A * np.cos(2 * W * t[:, None] + P)
    qdd = -(2 * W) ** 2 * qs(t)
    np.testing.assert_allclose(imu.accelerometer_readings(qs(t), qd, qdd, [1.0, 0.7, 0.4], off),
                               _fd_readings(qs, t, 1e-4, np.array([1.0, 0.7, 0.4]), off, G), atol=1e-4)


def test_printed_d9_fails_finite_differences():
    t = np.linspace(0.02, 0.98, 49)
    q, qd, qdd = _move(t)
    fd = _fd_readings(lambda s: _move(s)[0], t, 1e-4, L3, OFFSETS, G)
    printed = imu.accelerometer_readings(q, qd, qdd, L3, OFFSETS, printed=True)
    assert np.abs(printed - fd).max() > 1.0
    assert "D.9" in imu.ERRATA[1]["where"]
    # the magnitudes the erratum states, on the 1-s move of Sec. D.4 at 1 kHz (noise-free readings)
    t = np.linspace(0, 1, 1001)
    q, qd, qdd = _move(t)
    meas = imu.accelerometer_readings(q, qd, qdd, L3, OFFSETS)
    assert np.abs(imu.accelerometer_readings(q, qd, qdd, L3, OFFSETS, printed=True) - meas).max() == \
        pytest.approx(5.0, abs=0.05)
    ref = imu.joint_inclination(q)

    def max_err_deg(a):
        return np.degrees(np.abs(imu.inclination(a[..., 1], a[..., 2]) - ref).max(axis=0))
    np.testing.assert_allclose(max_err_deg(meas), [7.7, 10.9, 19.9], atol=0.05)           # no compensation
    np.testing.assert_allclose(max_err_deg(imu.compensate(meas, q, qd, qdd, L3, OFFSETS, printed=True)),
                               [9.7, 17.4, 26.4], atol=0.05)                              # printed (D.9)
    assert np.radians(max_err_deg(imu.compensate(meas, q, qd, qdd, L3, OFFSETS)).max()) < 1e-14
    ev = imu.ERRATA[1]["evidence"]
    for stated in ("5.0 m/s^2", "9.7/17.4/26.4 deg", "7.7/10.9/19.9 deg", "< 1e-14 rad",
                   "transcription error cannot be excluded"):
        assert stated in ev, stated


def test_at_rest_the_reading_is_gravity_and_d5_gives_the_link_angle():
    q = np.radians([[90, -90, -45], [10, 20, 30]])
    f = imu.accelerometer_readings(q, np.zeros_like(q), np.zeros_like(q), L3, OFFSETS)
    phi = np.cumsum(q, axis=1)
    np.testing.assert_allclose(f[..., 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(f, axis=-1), G)
    np.testing.assert_allclose(imu.inclination(f[..., 1], f[..., 2]), phi, atol=1e-12)


def test_compensation_recovers_the_joint_inclination():
    t = np.linspace(0, 1, 1001)
    q, qd, qdd = _move(t)
    meas = imu.accelerometer_readings(q, qd, qdd, L3, OFFSETS)
    raw = imu.inclination(meas[..., 1], meas[..., 2])
    comp = imu.compensate(meas, q, qd, qdd, L3, OFFSETS)
    ref = imu.joint_inclination(q)
    np.testing.assert_allclose(imu.inclination(comp[..., 1], comp[..., 2]), ref, atol=1e-12)
    assert np.abs(raw - ref).max() > np.radians(5)                     # uncompensated is visibly wrong (Fig. D.17)
    th_a, th = imu.estimate_inclination(meas, np.cumsum(qd, axis=1), q, qd, qdd, t[1], 0.1, lengths=L3,
                                        offsets=OFFSETS)
    np.testing.assert_allclose(th_a, ref, atol=1e-12)
    assert np.abs(th - ref).max() < 2e-4             # exact gyro: only the O(T_s) rectangle rule of (D.6) remains


def test_readings_bad_input():
    q = np.zeros((4, 3))
    with pytest.raises(ValueError, match="offsets"):
        imu.accelerometer_readings(q, q, q, L3, OFFSETS[:2])
    with pytest.raises(ValueError, match="lengths"):
        imu.accelerometer_readings(q, q, q, [1.5, 1.5], OFFSETS)
    with pytest.raises(ValueError, match="qd"):
        imu.accelerometer_readings(q, q[:3], q, L3, OFFSETS)
    bad = q.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="sample 2"):
        imu.accelerometer_readings(bad, q, q, L3, OFFSETS)


# --- (D.4) and the low-pass --------------------------------------------------------------------------------------
def test_deflection_d4_returns_each_links_own_bending():
    rng = np.random.default_rng(4)
    q = rng.normal(size=(50, 3))
    w = rng.normal(scale=0.02, size=(50, 3))
    theta = np.cumsum(q + w, axis=1)                # each link's slope adds to all outer links' inclination
    np.testing.assert_allclose(imu.deflection(theta, q), w, atol=1e-12)
    np.testing.assert_allclose(imu.deflection(imu.joint_inclination(q), q), 0.0, atol=1e-12)


def test_lowpass_gain_and_nyquist_check():
    dt, fc = 0.001, 0.1
    t = np.arange(200_000) * dt
    y = imu.lowpass(np.sin(2 * np.pi * fc * t), dt, fc)
    assert np.abs(y[100_000:]).max() == pytest.approx(1 / np.sqrt(2), rel=2e-3)   # -3 dB at the cut-off
    np.testing.assert_allclose(imu.lowpass(np.full((10, 2), 3.0), dt, fc), 3.0)   # starts at rest
    with pytest.raises(ValueError, match=r"cutoff_hz.*Nyquist.*500 Hz"):
        imu.lowpass(np.zeros(10), dt, 500.0)
    with pytest.raises(ValueError, match="cutoff_hz"):
        imu.lowpass(np.zeros(10), dt, 0.0)


# --- log validation ----------------------------------------------------------------------------------------------
COLS = ["gyr_x_rad_s", "acc_y_m_s2", "acc_z_m_s2"]


def test_check_log_accepts_a_clean_log():
    t, d = imu.check_log(np.arange(5) * 0.01, np.ones((5, 3)), COLS)
    assert d.shape == (5, 3)


@pytest.mark.parametrize("t, data, match", [
    (np.arange(5) * 0.01, np.where(np.arange(15).reshape(5, 3) == 7, np.nan, 1.0), "sample 2, column 'acc_y_m_s2'"),
    (np.array([0.0, 0.01, 0.005, 0.03, 0.04]), np.ones((5, 3)), "sample 2.*non-monotonic"),
    (np.array([0.0, 0.01, 0.01, 0.03, 0.04]), np.ones((5, 3)), "sample 2.*duplicated"),
    (np.arange(5) * 0.01, np.ones((5, 4)), "4 columns, expected 3"),
    (np.arange(5) * 0.01, np.ones((4, 3)), "shape"),
    (np.array([0.0, np.nan, 0.02, 0.03, 0.04]), np.ones((5, 3)), "sample 1 is not finite"),
])
def test_check_log_names_the_problem(t, data, match):
    with pytest.raises(ValueError, match=match):
        imu.check_log(t, data, COLS, name="trial.csv")


# --- Kalman filter (beyond the thesis) ---------------------------------------------------------------------------
def test_kalman_recovers_a_gyro_bias_and_beats_the_complementary_filter():
    rng = np.random.default_rng(5)
    dt, K = 0.01, 12_000
    t = np.arange(K) * dt
    phi = 0.6 * np.sin(0.4 * t) + 0.2 * np.sin(1.7 * t)
    bias = np.radians(1.0)                                   # 1 deg/s turn-on bias
    sig_w, sig_a = 0.005, 0.05
    w = np.gradient(phi, dt) + bias + rng.normal(0, sig_w, K)
    th_a = phi + rng.normal(0, sig_a, K)
    th, b = imu.kalman_tilt(th_a, w, dt, q_angle=sig_w ** 2 * dt, q_bias=1e-10, r_angle=sig_a ** 2)
    assert b[-2000:].mean() == pytest.approx(bias, rel=0.05)
    err_kf = np.sqrt(np.mean((th - phi)[2000:] ** 2))
    best_cf = min(np.sqrt(np.mean((imu.complementary_filter(th_a, w, dt, tau) - phi)[2000:] ** 2))
                  for tau in (0.1, 0.3, 1.0, 3.0, 10.0))
    assert err_kf < 0.7 * best_cf


def test_kalman_noise_from_stim300_spec():
    p = imu.kalman_noise_from_spec(imu.STIM300, 1 / 2000)
    assert p["q_angle"] == pytest.approx(np.radians(0.15 / 60) ** 2)
    assert p["q_bias"] == pytest.approx((np.radians(0.5) / 3600) ** 2 / 100)
    assert p["r_angle"] == pytest.approx((0.06 / 60 * np.sqrt(2000) / 9.81) ** 2)
    with pytest.raises(ValueError, match="r_angle"):
        imu.kalman_tilt([0.0, 0.0], [0.0, 0.0], 0.01, q_angle=0.0, q_bias=0.0, r_angle=0.0)


# --- BROAD real data (beyond the thesis) -------------------------------------------------------------------------
def test_broad_dataset_loads_with_provenance():
    ds = fl.datasets.load("D_broad_imu")
    assert ds.meta["licence"].startswith("CC BY 4.0") and "10.3390/data6070072" in ds.meta["citation"]
    trials = imu.broad_trials(ds)
    assert list(trials) == list(imu.BROAD_TRIALS)
    for tr in trials.values():
        assert tr.acc.shape == (round(imu.BROAD_WINDOW_S * tr.fs), 3)
        assert not tr.movement[: int(8 * tr.fs)].any() and tr.movement.any()
        # at rest the accelerometer agrees with the optical vertical (alignment done by BROAD) to ~1 deg
        rest = ~tr.movement
        assert np.degrees(imu.angle_between(tr.acc[rest], imu.reference_up(tr.quat[rest]))).mean() < 1.0


def test_three_axis_filter_reduces_to_d6_for_rotation_about_x():
    dt, K = 0.004, 2500
    t = np.arange(K) * dt
    phi = 1.2 * np.sin(0.8 * t)
    rng = np.random.default_rng(6)
    acc = np.column_stack([np.zeros(K), G * np.sin(phi), G * np.cos(phi)]) + rng.normal(0, 0.5, (K, 3)) * [0, 1, 1]
    gyr = np.column_stack([np.gradient(phi, dt), np.zeros(K), np.zeros(K)])
    th_a = imu.inclination(acc[:, 1], acc[:, 2])
    u = imu.tilt_complementary(acc, gyr, dt, 0.5)
    d6 = imu.complementary_filter(th_a, gyr[:, 0], dt, 0.5)
    assert np.abs(imu.inclination(u[:, 1], u[:, 2]) - d6).max() < 2e-3
    u0 = imu.tilt_complementary(acc, gyr, dt, 0.0)                  # tau = 0: the accelerometer direction
    np.testing.assert_allclose(u0, acc / np.linalg.norm(acc, axis=1, keepdims=True), atol=1e-12)


def test_broad_study_fusion_beats_the_accelerometer_on_the_planar_trial():
    df = imu.broad_tilt_study(taus=(0.1, 0.5, 2.0))
    assert set(df.columns) >= {"trial", "tilt", "method", "tau_s", "rms_deg", "p95_deg", "max_deg"}
    slow = df[(df.trial == "02_undisturbed_slow_rotation_B") & (df.tilt == "planar")]
    acc_only = slow[slow.method == "D.5 accelerometer"].rms_deg.item()
    best = slow[slow.method == "D.6 complementary"].rms_deg.min()
    assert best < 0.5 * acc_only
    assert slow.x_rotation_share.iloc[0] > 0.9
    with pytest.raises(ValueError, match="tau"):
        imu.broad_tilt_study(taus=(-1.0,))


def test_fused_pipeline_equals_the_composition():
    rng = np.random.default_rng(7)
    t = np.linspace(0, 1, 9001)                                   # > 2 blocks of the kernel
    q, qd, qdd = _move(t)
    acc = imu.accelerometer_readings(q, qd, qdd, L3, OFFSETS) + rng.normal(0, 0.2, (t.size, 3, 3))
    w = np.cumsum(qd, axis=1) + rng.normal(0, 0.01, q.shape)
    for comp in (False, True):
        th_a, th = imu.estimate_inclination(acc, w, q, qd, qdd, t[1], 0.2, lengths=L3, offsets=OFFSETS,
                                            compensate_motion=comp)
        a = imu.compensate(acc, q, qd, qdd, L3, OFFSETS) if comp else acc
        ref_a = imu.inclination(a[..., 1], a[..., 2])
        np.testing.assert_allclose(th_a, ref_a, atol=1e-12)
        np.testing.assert_allclose(th, imu.complementary_filter(ref_a, w, t[1], 0.2), atol=1e-10)
    # chunked processing with theta0 continues exactly
    _, th1 = imu.estimate_inclination(acc[:4000], w[:4000], q[:4000], qd[:4000], qdd[:4000], t[1], 0.2,
                                      lengths=L3, offsets=OFFSETS)
    _, th2 = imu.estimate_inclination(acc[3999:], w[3999:], q[3999:], qd[3999:], qdd[3999:], t[1], 0.2,
                                      lengths=L3, offsets=OFFSETS, theta0=th1[-1])
    np.testing.assert_allclose(np.vstack([th1, th2[1:]]), th, atol=1e-10)


def test_fused_pipeline_at_the_cut_and_far_from_zero():
    """Its own sine, cosine and arctangent agree with numpy's at the +-pi cut, on the axes and at large angles."""
    y = np.array([-0.0, 0.0, -1e-300, 1.0, -1.0, 0.0, 3.0, -2.0, 1e-8, 5.0])
    z = np.array([-9.81, -9.81, -9.81, 0.0, 0.0, 9.81, -3.0, -1e-9, 9.81, 1e8])
    acc = np.stack([np.zeros_like(y), y, z], -1)[:, None, :]
    q = np.array([0.0, np.pi, -np.pi, 0.5 * np.pi, 3e5, -4e5, 1e6, -3e7, 2.5, -2.5])[:, None]   # both reductions
    qd, qdd = 0.3 * np.cos(q), -0.2 * np.sin(q)
    for comp in (False, True):
        th_a, _ = imu.estimate_inclination(acc, np.zeros_like(q), q, qd, qdd, 0.01, 0.1, lengths=[1.5],
                                           offsets=[[-0.185, 0.035, 0.0198]], compensate_motion=comp)
        a = imu.compensate(acc, q, qd, qdd, [1.5], [[-0.185, 0.035, 0.0198]]) if comp else acc
        np.testing.assert_allclose(th_a[:, 0], imu.inclination(a[:, 0, 1], a[:, 0, 2]), rtol=0, atol=1e-12)
        assert np.all(th_a > -np.pi) and np.all(th_a <= np.pi)
    assert np.all(imu.estimate_inclination(acc[:3], np.zeros((3, 1)), q[:3], 0 * q[:3], 0 * q[:3], 0.01, 0.1,
                                           lengths=[1.5], offsets=[[0.0, 0.0, 0.0]])[0] == np.pi)


def test_fused_pipeline_names_bad_samples():
    t = np.linspace(0, 1, 101)
    q, qd, qdd = _move(t)
    acc = imu.accelerometer_readings(q, qd, qdd, L3, OFFSETS)
    bad = acc.copy()
    bad[7, 1, 2] = np.nan
    with pytest.raises(ValueError, match="acc.*sample 7"):
        imu.estimate_inclination(bad, qd, q, qd, qdd, 0.01, 0.1, lengths=L3, offsets=OFFSETS)
    w = qd.copy()
    w[3, 0] = np.inf
    with pytest.raises(ValueError, match="gyro_rate.*sample 3"):
        imu.estimate_inclination(acc, w, q, qd, qdd, 0.01, 0.1, lengths=L3, offsets=OFFSETS)
    with pytest.raises(ValueError, match="undefined.*sample 0"):
        imu.estimate_inclination(imu.joint_induced_acceleration(q, qd, qdd, L3, OFFSETS), qd, q, qd, qdd, 0.01,
                                 0.1, lengths=L3, offsets=OFFSETS)


def test_write_broad_dataset_trims_a_mat_file(tmp_path):
    import scipy.io as sio

    from flexlib.ingest.broad import write_broad_dataset          # the writer of data/D_broad_imu

    fs, n = 285.7142857142857, 3000
    rng = np.random.default_rng(8)
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    mat = dict(imu_gyr=rng.normal(size=(n, 3)), imu_acc=rng.normal(size=(n, 3)), opt_quat=quat,
               movement=(np.arange(n) > 1500).astype(np.uint8), sampling_rate=fs)
    sio.savemat(tmp_path / "99_test.mat", mat)
    names = write_broad_dataset(tmp_path, tmp_path / "out", trials={"99_test": 2.0}, duration_s=5.0)
    cols = fl.datasets.read_csv(tmp_path / "out" / names[0], required=imu.BROAD_COLUMNS)
    k0 = round(2.0 * fs)
    assert cols["time_s"].size == round(5.0 * fs)
    np.testing.assert_allclose(cols["time_s"][0], k0 / fs, atol=1e-4)
    np.testing.assert_allclose(cols["gyr_y_rad_s"], mat["imu_gyr"][k0:k0 + cols["time_s"].size, 1], atol=5e-5)
    mat["opt_quat"][k0 + 3] = np.nan                                  # an optical dropout inside the window
    sio.savemat(tmp_path / "99_test.mat", mat)
    with pytest.raises(ValueError, match="sample 3, column 'quat_w'"):
        write_broad_dataset(tmp_path, tmp_path / "out", trials={"99_test": 2.0}, duration_s=5.0)


# --- six-axis filters (Madgwick, Mahony) against the pinned ahrs, and the acceleration-magnitude gate -------------
def _tumbling_imu(K=1500, dt=0.005, seed=4):
    """A sensor rotating about all three axes (rate in the body frame) with noisy gyro and accelerometer."""
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(seed)
    t = np.arange(K) * dt
    w = np.column_stack([0.8 * np.sin(1.1 * t), 0.6 * np.cos(0.7 * t + 0.3), 0.4 * np.sin(0.5 * t + 1.0)])
    R = [Rotation.from_euler("xyz", [0.2, -0.1, 0.0])]
    for k in range(1, K):
        R.append(R[-1] * Rotation.from_rotvec(w[k] * dt))
    up = np.array([r.inv().apply([0.0, 0.0, 1.0]) for r in R])          # earth vertical in the body frame
    acc = G * up + rng.normal(0, 0.2, (K, 3))
    gyr = w + rng.normal(0, 0.005, (K, 3))
    return t, dt, acc, gyr, up


def test_madgwick_and_mahony_equal_ahrs():
    from ahrs.filters import Madgwick, Mahony
    from flexlib.estimation import attitude

    _, dt, acc, gyr, up = _tumbling_imu()
    q0 = attitude.quaternion_from_accelerometer(acc[0])
    np.testing.assert_allclose(attitude.vertical_from_quaternion(q0[None])[0], acc[0] / np.linalg.norm(acc[0]),
                               atol=1e-12)
    for gain in (0.01, 0.1):
        ours = attitude.madgwick_imu(acc, gyr, dt, gain=gain)
        ref = Madgwick(gyr=gyr, acc=acc, frequency=1 / dt, gain=gain, q0=q0).Q
        np.testing.assert_allclose(ours, ref, atol=1e-12)
    for k_p, k_i in ((0.5, 0.05), (1.0, 0.3)):
        ours = attitude.mahony_imu(acc, gyr, dt, k_p=k_p, k_i=k_i)
        ref = Mahony(gyr=gyr, acc=acc, frequency=1 / dt, k_P=k_p, k_I=k_i, q0=q0).Q
        np.testing.assert_allclose(ours, ref, atol=1e-12)
    # ahrs refuses k_I = 0; 1e-12 stands for it (the bias integral stays below 1e-11 rad/s here)
    np.testing.assert_allclose(attitude.mahony_imu(acc, gyr, dt, k_p=0.5),
                               Mahony(gyr=gyr, acc=acc, frequency=1 / dt, k_P=0.5, k_I=1e-12, q0=q0).Q, atol=1e-9)
    # and they track the tumbling vertical (a few degrees with this noise)
    err = np.degrees(imu.angle_between(attitude.vertical_from_quaternion(attitude.madgwick_imu(acc, gyr, dt,
                                                                                                 gain=0.05)), up))
    assert np.sqrt(np.mean(err[200:] ** 2)) < 3.0
    with pytest.raises(ValueError, match="gain"):
        attitude.madgwick_imu(acc, gyr, dt, gain=-1.0)
    with pytest.raises(ValueError, match="acc and gyr"):
        attitude.mahony_imu(acc, gyr[:10], dt)


def test_acceleration_magnitude_gate_fixes_the_linear_blend_under_multi_g_shaking():
    """A tilted sensor at rest shaken along its y-axis at up to 3 g half of the time: the linear blend of the
    3-axis complementary filter is pulled towards the shaken accelerometer; the gate skips the samples whose
    magnitude is not gravity's (it cannot see a shake that keeps |a| near g, so it does not remove all of it)."""
    rng = np.random.default_rng(5)
    dt, K = 0.005, 4000
    t = np.arange(K) * dt
    up = np.array([0.0, np.sin(0.3), np.cos(0.3)])
    shake = 3 * G * np.sin(2 * np.pi * 4 * t) * (np.sin(2 * np.pi * 0.25 * t) > 0)      # 4 Hz bursts, 3 g
    acc = G * up + np.column_stack([np.zeros(K), shake, np.zeros(K)]) + rng.normal(0, 0.05, (K, 3))
    gyr = rng.normal(0, 0.002, (K, 3))
    ref = np.tile(up, (K, 1))
    rms = lambda e: float(np.sqrt(np.mean(e ** 2)))
    for tau in (0.2, 1.0):
        plain = np.degrees(imu.angle_between(imu.tilt_complementary(acc, gyr, dt, tau), ref))
        gated = np.degrees(imu.angle_between(imu.tilt_complementary(acc, gyr, dt, tau, gate=0.05, g_ref=G), ref))
        assert rms(gated) < 0.4 * rms(plain) and plain.max() > 2.5 * gated.max()   # measured 0.36, 0.30; 2.96, 3.65
    # a gate wider than any reading is the filter without one; tau = inf is the gyro alone
    np.testing.assert_array_equal(imu.tilt_complementary(acc, gyr, dt, 0.5, gate=1e9),
                                  imu.tilt_complementary(acc, gyr, dt, 0.5))
    gyro_only = imu.tilt_complementary(acc, gyr, dt, np.inf)
    np.testing.assert_allclose(gyro_only[0], acc[0] / np.linalg.norm(acc[0]))
    assert rms(np.degrees(imu.angle_between(gyro_only, ref))) < 2.0
    with pytest.raises(ValueError, match="gate"):
        imu.tilt_complementary(acc, gyr, dt, 0.5, gate=-0.1)


def test_broad_parameter_choice_takes_one_value_across_trials_and_the_per_trial_best():
    import pandas as pd
    rows = []
    for trial, curve in (("a", {1.0: 1.0, 2.0: 2.0, 3.0: 9.0}), ("b", {1.0: 9.0, 2.0: 3.0, 3.0: 1.0})):
        for v, r in curve.items():
            rows.append(dict(trial=trial, tilt="full", method="f", param="tau_s", value=v, rms_deg=r))
        rows.append(dict(trial=trial, tilt="full", method="acc", param="", value=np.nan, rms_deg=5.0))
    ch = imu.broad_parameter_choice(pd.DataFrame(rows)).set_index(["method", "trial"])
    assert ch.loc[("f", "a"), "common_value"] == 2.0 == ch.loc[("f", "b"), "common_value"]   # mean 2.5 at 2.0
    assert ch.loc[("f", "a"), "rms_common_deg"] == 2.0 and ch.loc[("f", "b"), "rms_best_deg"] == 1.0
    assert ch.loc[("f", "b"), "best_value"] == 3.0 and ch.loc[("f", "b"), "best_at_grid_edge"]
    assert ch.loc[("f", "a"), "best_value"] == 1.0 and ch.loc[("f", "a"), "best_at_grid_edge"]     # the low end
    assert ch.loc[("acc", "a"), "rms_common_deg"] == 5.0 == ch.loc[("acc", "a"), "rms_best_deg"]
