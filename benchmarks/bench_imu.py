"""Speed of the Paper D inclination chain: one hour of three IMUs at 2 kHz, (D.7)-(D.11) compensation, (D.5), (D.6).

Target from issue 17: <= 0.3 s for the hour (7.2 million samples per IMU). The log is processed in one-minute chunks
(the filter state is carried across, as a real-time loop would), each chunk the same synthetic minute of arm
motion with sensor noise: the content does not change the work done. The ratio is to a plain Python loop over the
same arithmetic (``math`` module), timed on two seconds of the same data in the same run and scaled per sample.
"""
import math
import os
import time

import numpy as np

import flexlib as fl
from _timing import best_of as _time

FS = 2000.0
L = [1.5, 1.5, 1.5]
OFFSETS = np.array([[-0.185, 0.035, 0.0198], [-0.160, 0.030, 0.0198], [-0.063, 0.025, 0.0198]])


def _minute(rng):
    t = np.arange(int(60 * FS)) / FS
    A, W, P = np.radians([20.0, 35.0, 45.0]), np.array([0.7, 1.1, 1.9]), np.array([0.0, 1.0, 2.0])
    base = np.radians([90.0, -90.0, -45.0])
    q = base + A * np.sin(W * t[:, None] + P)
    qd = A * W * np.cos(W * t[:, None] + P)
    qdd = -A * W ** 2 * np.sin(W * t[:, None] + P)
    acc = fl.imu.accelerometer_readings(q, qd, qdd, L, OFFSETS) + rng.normal(0, 0.02, (t.size, 3, 3))
    gyro = np.cumsum(qd, axis=1) + rng.normal(0, 1e-3, q.shape)
    return acc, gyro, q, qd, qdd


def _python_loop(acc, gyro, q, qd, qdd, dt, alpha):
    K, n = len(q), len(q[0])
    th = [[0.0] * n for _ in range(K)]
    for k in range(K):
        w = dw = 0.0
        ax = ay = 0.0
        for i in range(n):
            c, s = math.cos(q[k][i]), math.sin(q[k][i])
            w += qd[k][i]
            dw += qdd[k][i]
            ax, ay = c * ax + s * ay, -s * ax + c * ay          # R^T a_{i-1}
            ax -= L[i] * w * w                                   # centripetal
            ay += L[i] * dw                                      # tangential
            px, py = OFFSETS[i][0], OFFSETS[i][1]
            sx = ax - dw * py - w * w * px
            sy = ay + dw * px - w * w * py
            a_incl = math.atan2(acc[k][i][1] - sx, acc[k][i][2] - sy)
            prev = th[k - 1][i] if k else a_incl
            th[k][i] = alpha * (prev + gyro[k][i] * dt) + (1 - alpha) * a_incl if k else a_incl
    return th


def main():
    rng = np.random.default_rng(0)
    acc, gyro, q, qd, qdd = _minute(rng)
    dt, tau = 1 / FS, 0.5
    fl.imu.estimate_inclination(acc[:10], gyro[:10], q[:10], qd[:10], qdd[:10], dt, tau, lengths=L,
                                offsets=OFFSETS)                   # compile / load from cache

    def hour():
        theta0 = None
        for _ in range(60):
            _, th = fl.imu.estimate_inclination(acc, gyro, q, qd, qdd, dt, tau, lengths=L, offsets=OFFSETS,
                                                theta0=theta0)
            theta0 = th[-1]
        return th

    t_hour = _time(hour, repeat=3)
    c0 = time.process_time()
    hour()
    cpu_hour = time.process_time() - c0
    n_py = int(2 * FS)
    lists = [x[:n_py].tolist() for x in (acc, gyro, q, qd, qdd)]
    alpha = fl.imu.complementary_alpha(tau, dt)
    t_py = _time(lambda: _python_loop(*lists, dt, alpha), repeat=1)
    # the Python loop does the same arithmetic: check it before comparing its speed
    ref = np.array(_python_loop(*lists, dt, alpha))
    _, th = fl.imu.estimate_inclination(acc[:n_py], gyro[:n_py], q[:n_py], qd[:n_py], qdd[:n_py], dt, tau,
                                        lengths=L, offsets=OFFSETS)
    assert np.abs(ref - th).max() < 1e-9, np.abs(ref - th).max()
    t_py_hour = t_py * (3600 * FS) / n_py
    print(f"one hour of 3 IMUs at 2 kHz ({int(3600 * FS)} samples x 3), compensation (D.7)-(D.11) + (D.5) + (D.6): "
          f"{t_hour:.3f} s wall (target <= 0.3 s; {3600 / t_hour:.0f}x real time), {cpu_hour:.3f} s CPU over all threads "
          f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    print(f"  plain Python loop, same arithmetic: {t_py:.3f} s for 2 s of data -> {t_py_hour:.0f} s per hour "
          f"(ratio {t_py_hour / t_hour:.0f}x)")


if __name__ == "__main__":
    main()
