"""Six-axis attitude filters the IMU community uses, for comparison with (D.5)/(D.6) on real data (Beyond the thesis).

Madgwick's gradient-descent filter and Mahony's explicit complementary filter (gyro + accelerometer, no
magnetometer), written as compiled loops that follow the pinned ``ahrs`` package (``ahrs.filters.Madgwick``,
``ahrs.filters.Mahony``, IMU update) step for step, so that a parameter grid over a 40-s BROAD trial takes
milliseconds instead of seconds; ``tests/test_imu.py`` checks them against ``ahrs`` itself to rounding.

Quaternions are ``(w, x, y, z)``, sensor-to-earth (ahrs's convention and BROAD's ``opt_quat``); the vertical seen
from the sensor is the third row of the rotation matrix, :func:`vertical_from_quaternion`.

* **Madgwick** (IMU form): ``q̇ = ½ q ⊗ (0, ω) − β ∇f/|∇f|``, ``f(q) = R(q)ᵀe_z − a/|a|`` -- the accelerometer
  pulls with a *fixed rate* ``β`` (rad/s), however wrong its direction is.
* **Mahony**: ``ω_c = ω − b + k_P e``, ``ḃ = −k_I e``, ``e = (a/|a|) × (R(q)ᵀe_z)`` -- a correction proportional to
  the sine of the angle between measured and estimated vertical.

The three-axis complementary filter (:func:`flexlib.estimation.tilt.tilt_complementary`) instead blends the
normalised accelerometer vector linearly with weight ``1 − α`` each sample: its pull grows with the angle error
itself (up to 180°), which is what a multi-g external acceleration exploits.

Examples
--------
>>> import numpy as np
>>> acc = np.tile([0.0, 9.81 * np.sin(0.3), 9.81 * np.cos(0.3)], (50, 1))
>>> Q = madgwick_imu(acc, np.zeros((50, 3)) + 1e-9, 0.01, gain=0.1)
>>> round(float(np.arctan2(*vertical_from_quaternion(Q)[-1, 1:])), 6)
0.3
"""
from __future__ import annotations

import math

import numba
import numpy as np

from flexlib.checks import nonnegative, positive

from .tilt import _series

__all__ = ["quaternion_from_accelerometer", "vertical_from_quaternion", "madgwick_imu", "mahony_imu"]


def quaternion_from_accelerometer(acc) -> np.ndarray:
    """Unit quaternion (w, x, y, z) with zero yaw whose vertical is the accelerometer direction (Beyond the thesis).

    Roll ``atan2(a_y, a_z)`` and pitch ``atan2(-a_x, sqrt(a_y^2 + a_z^2))``, the accelerometer-only attitude the
    ``ahrs`` filters start from.

    Parameters
    ----------
    acc : array_like, shape (3,)
        One accelerometer sample (m/s^2), not zero.

    Returns
    -------
    numpy.ndarray, shape (4,)
        The quaternion.
    """
    a = _series("acc", acc, ndim=1)
    if a.shape != (3,) or not np.linalg.norm(a) > 0:
        raise ValueError(f"acc must be one non-zero 3-vector, got {acc!r}")
    roll = math.atan2(a[1], a[2])
    pitch = math.atan2(-a[0], math.hypot(a[1], a[2]))
    cr, sr, cp, sp = math.cos(roll / 2), math.sin(roll / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    return np.array([cr * cp, sr * cp, cr * sp, -sr * sp])


def vertical_from_quaternion(Q) -> np.ndarray:
    """The earth's vertical in sensor coordinates, ``R(q)ᵀ e_z`` (third row of ``R``), for sensor-to-earth ``q``.

    Beyond the thesis.

    Parameters
    ----------
    Q : array_like, shape (K, 4)
        Unit quaternions (w, x, y, z).

    Returns
    -------
    numpy.ndarray, shape (K, 3)
        Unit vectors: where an ideal accelerometer at rest points.
    """
    w, x, y, z = _series("Q", Q, ndim=2).T
    return np.column_stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])


def _inputs(acc, gyr, dt, q0):
    a = np.ascontiguousarray(_series("acc", acc, ndim=2))
    g = np.ascontiguousarray(_series("gyr", gyr, ndim=2))
    if a.shape[1] != 3 or g.shape != a.shape:
        raise ValueError(f"acc and gyr must both have shape (K, 3), got {a.shape} and {g.shape}")
    q = quaternion_from_accelerometer(a[0]) if q0 is None else _series("q0", q0, ndim=1)
    if q.shape != (4,) or not np.linalg.norm(q) > 0:
        raise ValueError(f"q0 must be a non-zero quaternion (w, x, y, z), got {q0!r}")
    return a, g, positive("dt", dt), q / np.linalg.norm(q)


@numba.njit(cache=True)
def _qmul_pure(q, w0, w1, w2):
    """q ⊗ (0, w)."""
    return np.array([-q[1] * w0 - q[2] * w1 - q[3] * w2,
                     q[0] * w0 + q[2] * w2 - q[3] * w1,
                     q[0] * w1 - q[1] * w2 + q[3] * w0,
                     q[0] * w2 + q[1] * w1 - q[2] * w0])


@numba.njit(cache=True)
def _madgwick_kernel(acc, gyr, dt, gain, q0, out):
    q = q0.copy()
    out[0] = q
    for k in range(1, acc.shape[0]):
        w0, w1, w2 = gyr[k, 0], gyr[k, 1], gyr[k, 2]
        if w0 * w0 + w1 * w1 + w2 * w2 == 0.0:             # ahrs returns the prior unchanged
            out[k] = q
            continue
        qd = 0.5 * _qmul_pure(q, w0, w1, w2)
        a0, a1, a2 = acc[k, 0], acc[k, 1], acc[k, 2]
        na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        if na > 0.0:
            a0, a1, a2 = a0 / na, a1 / na, a2 / na
            qw, qx, qy, qz = q[0], q[1], q[2], q[3]
            f0 = 2.0 * (qx * qz - qw * qy) - a0
            f1 = 2.0 * (qw * qx + qy * qz) - a1
            f2 = 2.0 * (0.5 - qx * qx - qy * qy) - a2
            if f0 * f0 + f1 * f1 + f2 * f2 > 0.0:
                g0 = -2.0 * qy * f0 + 2.0 * qx * f1
                g1 = 2.0 * qz * f0 + 2.0 * qw * f1 - 4.0 * qx * f2
                g2 = -2.0 * qw * f0 + 2.0 * qz * f1 - 4.0 * qy * f2
                g3 = 2.0 * qx * f0 + 2.0 * qy * f1
                ng = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2 + g3 * g3)
                qd[0] -= gain * g0 / ng
                qd[1] -= gain * g1 / ng
                qd[2] -= gain * g2 / ng
                qd[3] -= gain * g3 / ng
        q = q + qd * dt
        q = q / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        out[k] = q
    return out


@numba.njit(cache=True)
def _mahony_kernel(acc, gyr, dt, k_p, k_i, q0, out):
    q = q0.copy()
    b0, b1, b2 = 0.0, 0.0, 0.0
    out[0] = q
    for k in range(1, acc.shape[0]):
        w0, w1, w2 = gyr[k, 0], gyr[k, 1], gyr[k, 2]
        if w0 * w0 + w1 * w1 + w2 * w2 == 0.0:
            out[k] = q
            continue
        a0, a1, a2 = acc[k, 0], acc[k, 1], acc[k, 2]
        na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        if na > 0.0:
            a0, a1, a2 = a0 / na, a1 / na, a2 / na
            qw, qx, qy, qz = q[0], q[1], q[2], q[3]
            v0 = 2.0 * (qx * qz - qw * qy)                   # R(q)^T e_z
            v1 = 2.0 * (qy * qz + qw * qx)
            v2 = 1.0 - 2.0 * (qx * qx + qy * qy)
            e0, e1, e2 = a1 * v2 - a2 * v1, a2 * v0 - a0 * v2, a0 * v1 - a1 * v0
            b0 -= k_i * e0 * dt
            b1 -= k_i * e1 * dt
            b2 -= k_i * e2 * dt
            w0, w1, w2 = w0 - b0 + k_p * e0, w1 - b1 + k_p * e1, w2 - b2 + k_p * e2
        q = q + 0.5 * _qmul_pure(q, w0, w1, w2) * dt
        q = q / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        out[k] = q
    return out


def madgwick_imu(acc, gyr, dt, *, gain: float = 0.033, q0=None) -> np.ndarray:
    """Madgwick's gradient-descent attitude filter, IMU form, as ``ahrs.filters.Madgwick`` (Beyond the thesis).

    Parameters
    ----------
    acc : array_like, shape (K, 3)
        Accelerometer specific force (m/s^2).
    gyr : array_like, shape (K, 3)
        Gyroscope rate (rad/s).
    dt : float
        Sample period (s), > 0.
    gain : float, optional
        ``β`` (rad/s), >= 0; ahrs's default for the IMU form is 0.033.
    q0 : array_like, shape (4,), optional
        Initial quaternion; default :func:`quaternion_from_accelerometer` of the first sample.

    Returns
    -------
    numpy.ndarray, shape (K, 4)
        Sensor-to-earth unit quaternions (w, x, y, z).
    """
    a, g, h, q = _inputs(acc, gyr, dt, q0)
    return _madgwick_kernel(a, g, h, nonnegative("gain", gain), q, np.empty((a.shape[0], 4)))


def mahony_imu(acc, gyr, dt, *, k_p: float = 1.0, k_i: float = 0.0, q0=None) -> np.ndarray:
    """Mahony's explicit complementary filter, IMU form, as ``ahrs.filters.Mahony`` (Beyond the thesis).

    Parameters
    ----------
    acc : array_like, shape (K, 3)
        Accelerometer specific force (m/s^2).
    gyr : array_like, shape (K, 3)
        Gyroscope rate (rad/s).
    dt : float
        Sample period (s), > 0.
    k_p : float, optional
        Proportional gain (1/s), >= 0.
    k_i : float, optional
        Integral (gyro-bias) gain (1/s^2), >= 0 (ahrs's default is 0.3; 0 here: no bias state).
    q0 : array_like, shape (4,), optional
        Initial quaternion; default :func:`quaternion_from_accelerometer` of the first sample.

    Returns
    -------
    numpy.ndarray, shape (K, 4)
        Sensor-to-earth unit quaternions (w, x, y, z).
    """
    a, g, h, q = _inputs(acc, gyr, dt, q0)
    return _mahony_kernel(a, g, h, nonnegative("k_p", k_p), nonnegative("k_i", k_i), q,
                          np.empty((a.shape[0], 4)))
