"""The one streaming estimator of Paper D, Eqs. (D.4)-(D.11) (flexlib.estimation.stream): the batch analysis is
the stream run sample by sample, and the controller's compensator is the same stream."""
import numpy as np

import flexlib as fl
from flexlib.control.compensation import DeflectionCompensator
from flexlib.estimation import stream

L = [1.5, 1.5, 1.5]
OFF = np.asarray(fl.lab.IMU_OFFSETS_M, float)
DT = 1e-3


def _log(K=3000, seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(K) * DT
    A, W = np.radians([20.0, 30.0, 40.0]), np.array([0.7, 1.3, 2.1])
    base = np.radians([90.0, -90.0, -45.0])
    q = base + A * np.sin(W * t[:, None])
    qd = A * W * np.cos(W * t[:, None])
    qdd = -A * W**2 * np.sin(W * t[:, None])
    acc = fl.imu.accelerometer_readings(q, qd, qdd, L, OFF) + rng.normal(0, 0.02, (K, 3, 3))
    gyro = np.cumsum(qd, axis=1) + rng.normal(0, 1e-3, q.shape)
    return acc, gyro, q, qd, qdd


def _stream(acc, gyro, q, qd, qdd, tau):
    K, n = q.shape
    induced = fl.imu.joint_induced_acceleration(q, qd, qdd, L, OFF)
    alpha = stream.complementary_alpha_of(tau, DT)
    theta, out = np.zeros(n), np.empty((K, n))
    g3 = np.zeros((K, n, 3))
    g3[:, :, 0] = gyro
    for k in range(K):
        stream.tilt_step(acc[k].ravel(), g3[k].ravel(), induced[k], alpha, DT, theta, k > 0)
        out[k] = theta
    return out


def test_batch_inclination_is_the_stream_in_a_loop():
    """fl.imu.estimate_inclination (fused block kernel, polynomial sin/cos/atan2 within 2 ulp of libm) against
    the stream (libm atan2) sample by sample. Error estimate: the accelerometer angle differs by <= a few ulp of
    pi (~1e-15 rad) per sample; the complementary filter is a contraction (alpha < 1), so the filtered angle's
    difference stays within the largest per-sample one; 1e-12 rad leaves three decades of margin."""
    data = _log()
    for tau in (0.0, 0.5, 2.0):
        _, th = fl.imu.estimate_inclination(*data, DT, tau, lengths=L, offsets=OFF)
        np.testing.assert_allclose(_stream(*data, tau), th, rtol=0, atol=1e-12)
        assert stream.complementary_alpha_of(tau, DT) == fl.imu.complementary_alpha(tau, DT)


def test_compensator_is_the_stream_with_deflection_and_lowpass():
    """DeflectionCompensator (the cascade's face) = tilt_step + deflection_step on the same samples, to the bit."""
    acc, gyro, q, qd, qdd = _log(K=800)
    comp = DeflectionCompensator(L, OFF, Ts=DT, tau=0.5, cutoff_hz=0.1, induced="none")
    beta = stream.lowpass_beta(0.1, DT)
    theta, lp, dq = np.zeros(3), np.zeros(3), np.empty(3)
    for k in range(q.shape[0]):
        g3 = np.zeros((3, 3))
        g3[:, 0] = gyro[k]
        got = comp(k * DT, {"q": q[k], "imu_accel": acc[k], "imu_gyro": g3}, None)
        stream.tilt_step(acc[k].ravel(), g3.ravel(), np.zeros((3, 3)), comp.alpha, DT, theta, k > 0)
        stream.deflection_step(theta, q[k], beta, True, lp, k > 0, 1.0, dq)
        np.testing.assert_array_equal(got, dq)
