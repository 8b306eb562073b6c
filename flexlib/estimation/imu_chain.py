"""The inclination chain of Sec. D.3.3: accelerometer readings of a rigid planar arm (D.7)-(D.11), their
compensation, the deflection (D.4) with its low-pass, and the whole chain (D.7)-(D.11), (D.5), (D.6) in one call.

Frames and sensor axes are those of :mod:`flexlib.estimation.imu`; the erratum of (D.9) is in
:data:`flexlib.estimation.imu.ERRATA`.

Examples
--------
>>> import numpy as np
>>> th = joint_inclination(np.radians([[90.0, -90.0, -45.0]]))
>>> np.degrees(th).round(6).tolist()
[[90.0, 0.0, -45.0]]
"""
from __future__ import annotations

import math

import numba
import numpy as np
from scipy import signal

from flexlib.checks import positive

from .tilt import _dt, _series, _wrap, complementary_alpha

__all__ = ["accelerometer_readings", "joint_induced_acceleration", "compensate", "joint_inclination", "deflection",
           "lowpass", "estimate_inclination"]


# ----------------------------------------------------------------------------------------------------------------
# accelerometer readings of a rigid planar arm (D.7)-(D.11)
# ----------------------------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _readings_kernel(q, qd, qdd, lengths, offsets, g, printed, out):
    K, n = q.shape
    for k in range(K):
        # frame 0: omega = omegadot = 0, a = [0, g, 0] (specific-force trick of (D.7)-(D.11))
        w0 = 0.0
        w1 = 0.0
        w2 = 0.0
        dw0 = 0.0
        dw1 = 0.0
        dw2 = 0.0
        a0 = 0.0
        a1 = g
        a2 = 0.0
        for i in range(n):
            c = math.cos(q[k, i])
            s = math.sin(q[k, i])
            # (D.8) bracket uses omega_{i-1} before it is updated: omega_{i-1} x (qd z) = qd [w1, -w0, 0]
            b0 = dw0 + qd[k, i] * w1
            b1 = dw1 - qd[k, i] * w0
            b2 = dw2 + qdd[k, i]
            # (D.7): R^T (omega_{i-1} + qd z), R = Rz(q)
            v0 = w0
            v1 = w1
            v2 = w2 + qd[k, i]
            w0 = c * v0 + s * v1
            w1 = -s * v0 + c * v1
            w2 = v2
            dw0 = c * b0 + s * b1
            dw1 = -s * b0 + c * b1
            dw2 = b2
            # (D.9): R^T a_{i-1} + alpha x r + omega x (omega x r), r = [l, 0, 0]
            r0 = lengths[i]
            t0 = c * a0 + s * a1
            t1 = -s * a0 + c * a1
            t2 = a2
            if printed:
                e0 = w0
                e1 = w1
                e2 = w2
            else:
                e0 = dw0
                e1 = dw1
                e2 = dw2
            # e x r with r = (r0, 0, 0) = (0, e2 r0, -e1 r0)
            # omega x (omega x r) = omega (omega . r) - r |omega|^2
            wr = w0 * r0
            ww = w0 * w0 + w1 * w1 + w2 * w2
            a0 = t0 + 0.0 + (w0 * wr - r0 * ww)
            a1 = t1 + e2 * r0 + (w1 * wr)
            a2 = t2 - e1 * r0 + (w2 * wr)
            # (D.10): sensor offset p = r_{i,ia}
            p0 = offsets[i, 0]
            p1 = offsets[i, 1]
            p2 = offsets[i, 2]
            x0 = dw1 * p2 - dw2 * p1
            x1 = dw2 * p0 - dw0 * p2
            x2 = dw0 * p1 - dw1 * p0
            wp = w0 * p0 + w1 * p1 + w2 * p2
            s0 = a0 + x0 + (w0 * wp - p0 * ww)
            s1 = a1 + x1 + (w1 * wp - p1 * ww)
            s2 = a2 + x2 + (w2 * wp - p2 * ww)
            # (D.11): sensor axes (x, y, z) = link axes (z, x, y)
            out[k, i, 0] = s2
            out[k, i, 1] = s0
            out[k, i, 2] = s1
    return out


def _joint_arrays(q, qd, qdd):
    q = _series("q", q)
    if q.ndim == 1:
        q = q[:, None]
    if q.ndim != 2:
        raise ValueError(f"q must have shape (K, n_links), got {q.shape}")
    out = [q]
    for nm, v in (("qd", qd), ("qdd", qdd)):
        v = _series(nm, v)
        if v.ndim == 1:
            v = v[:, None]
        if v.shape != q.shape:
            raise ValueError(f"{nm} must have the shape of q {q.shape}, got {v.shape}")
        out.append(v)
    return [np.ascontiguousarray(v) for v in out]


def _geometry(lengths, offsets, n):
    L = _series("lengths", lengths, ndim=1)
    if L.size != n:
        raise ValueError(f"lengths must have n_links = {n} entries, got {L.size}")
    if np.any(L <= 0):
        raise ValueError(f"lengths must be > 0 m, got {L.tolist()}")
    P = _series("offsets", offsets)
    if P.shape != (n, 3):
        raise ValueError(f"offsets must have shape (n_links, 3) = ({n}, 3), got {P.shape}")
    return np.ascontiguousarray(L), np.ascontiguousarray(P)


def accelerometer_readings(q, qd, qdd, lengths, offsets, gravity=9.81, *, printed: bool = False):
    """Accelerometer readings of a rigid planar arm by the forward recursion of Eqs. (D.7)-(D.11).

    Parameters
    ----------
    q, qd, qdd : array_like, shape (K, n_links)
        Joint positions (rad), velocities (rad/s) and accelerations (rad/s^2) of K samples of rigid motion
        (DH parameters of Table D.1: rotation about z, translation ``l_i`` along x).
    lengths : array_like, shape (n_links,)
        Link lengths ``l_i`` (m), > 0.
    offsets : array_like, shape (n_links, 3)
        Sensor offsets ``^i r_{i,ia}`` from the end of link i to the accelerometer, in link frame i (m), Sec. D.4.
    gravity : float, optional
        Gravity magnitude (m/s^2); ``^0a_0 = [0, gravity, 0]``. ``0`` gives the joint-induced part alone, which
        Sec. D.3.3 subtracts from the measurement.
    printed : bool, optional
        If True, use (D.9) exactly as printed (angular velocity instead of angular acceleration in the tangential
        term, see :data:`ERRATA`), to show what compensating with it would do. Default False (corrected).

    Returns
    -------
    numpy.ndarray, shape (K, n_links, 3)
        Specific force (m/s^2) in each accelerometer's frame of (D.11).

    Examples
    --------
    >>> import numpy as np
    >>> f = accelerometer_readings([[0.5]], [[0.0]], [[0.0]], [1.5], [[-0.185, 0.035, 0.0198]])
    >>> np.allclose(f[0, 0], [0.0, 9.81 * np.sin(0.5), 9.81 * np.cos(0.5)])
    True
    """
    q, qd, qdd = _joint_arrays(q, qd, qdd)
    L, P = _geometry(lengths, offsets, q.shape[1])
    g = float(np.asarray(gravity, dtype=float))
    if not math.isfinite(g):
        raise ValueError(f"gravity must be finite, got {gravity!r}")
    out = np.empty((q.shape[0], q.shape[1], 3))
    return _readings_kernel(q, qd, qdd, L, P, g, bool(printed), out)


def joint_induced_acceleration(q, qd, qdd, lengths, offsets, *, printed: bool = False):
    """Joint-induced (tangential + centripetal) acceleration at the accelerometers: (D.7)-(D.11) with zero gravity.

    Parameters
    ----------
    q, qd, qdd : array_like, shape (K, n_links)
        Joint positions, velocities and accelerations (rad, rad/s, rad/s^2).
    lengths : array_like, shape (n_links,)
        Link lengths (m).
    offsets : array_like, shape (n_links, 3)
        Sensor offsets ``^i r_{i,ia}`` (m), Sec. D.4.
    printed : bool, optional
        Use the printed (D.9) (see :func:`accelerometer_readings`).

    Returns
    -------
    numpy.ndarray, shape (K, n_links, 3)
        Acceleration (m/s^2) in each accelerometer frame (Figs. D.14-D.16, D.28).
    """
    return accelerometer_readings(q, qd, qdd, lengths, offsets, gravity=0.0, printed=printed)


def compensate(acc_measured, q, qd, qdd, lengths, offsets, *, printed: bool = False):
    """Subtract the joint-induced acceleration from measured accelerometer readings (Sec. D.3.3).

    Parameters
    ----------
    acc_measured : array_like, shape (K, n_links, 3)
        Measured specific force in each accelerometer frame of (D.11) (m/s^2).
    q, qd, qdd : array_like, shape (K, n_links)
        Joint positions, velocities and accelerations (from the encoders or the reference trajectory).
    lengths : array_like, shape (n_links,)
        Link lengths (m).
    offsets : array_like, shape (n_links, 3)
        Sensor offsets ``^i r_{i,ia}`` (m), Sec. D.4.
    printed : bool, optional
        Use the printed (D.9) for the joint-induced part.

    Returns
    -------
    numpy.ndarray, shape (K, n_links, 3)
        Compensated readings; on a rigid arm they equal the gravity part ``(0, g sin(phi), g cos(phi))``.
    """
    acc = _series("acc_measured", acc_measured)
    induced = joint_induced_acceleration(q, qd, qdd, lengths, offsets, printed=printed)
    if acc.shape != induced.shape:
        raise ValueError(f"acc_measured must have shape (K, n_links, 3) = {induced.shape}, got {acc.shape}")
    return acc - induced


# ----------------------------------------------------------------------------------------------------------------
# deflection (D.4) and low-pass
# ----------------------------------------------------------------------------------------------------------------
def joint_inclination(q):
    """Inclination of each rigid link from the joint angles, ``phi_i = q_1 + ... + q_i`` (reference of Fig. D.19).

    Parameters
    ----------
    q : array_like, shape (K, n_links) or (n_links,)
        Joint angles (rad).

    Returns
    -------
    numpy.ndarray
        Cumulative sums along the last axis (rad), same shape as ``q``.
    """
    return np.cumsum(_series("q", q), axis=-1)


def deflection(theta, q):
    """Angular deflection of each link at its IMU, Eq. (D.4): ``dq_i = theta_i - (q_i + theta_{i-1})``, ``theta_0 = 0``.

    Each link's deflection is measured relative to the previous link's MEASURED inclination (not to the sum of
    joint angles), so link ``i`` is credited only with its own bending: with ``theta_i = sum_j (q_j + w_j)`` it
    returns ``w_i`` exactly. The inclination is taken where IMU i sits (``r_{i,ia}`` before the tip), so ``w_i``
    is the slope there; Paper D equates it with ``w'_ie`` and with the compensation angle (``w'_ie ~ dq_i``).

    Parameters
    ----------
    theta : array_like, shape (K, n_links) or (n_links,)
        Inclination of each IMU (rad), e.g. complementary-filtered (D.6).
    q : array_like, same shape as ``theta``
        Joint angles (rad).

    Returns
    -------
    numpy.ndarray
        Deflection angles ``dq_i`` (rad), same shape, wrapped to ``(-pi, pi]``.
    """
    th = _series("theta", theta)
    qq = _series("q", q)
    if th.shape != qq.shape:
        raise ValueError(f"theta and q must have the same shape, got {th.shape} and {qq.shape}")
    prev = np.concatenate([np.zeros_like(th[..., :1]), th[..., :-1]], axis=-1)
    return _wrap(th - (qq + prev))


def lowpass(x, dt, cutoff_hz, *, x0=None):
    """First-order low-pass filter (the 0.1 Hz smoothing of the deflection signal in Sec. D.4).

    The continuous filter ``1 / (1 + s / (2 pi f_c))`` discretised by matching its pole:
    ``y[k] = y[k-1] + (1 - exp(-2 pi f_c T_s)) (x[k] - y[k-1])``, started at ``y[0] = x[0]`` (at rest), along axis 0.

    Parameters
    ----------
    x : array_like, shape (K,) or (K, ...)
        Signal sampled every ``dt``.
    dt : float
        Sample period (s), > 0.
    cutoff_hz : float
        Cut-off frequency (Hz), > 0 and below the Nyquist frequency ``1 / (2 dt)``.
    x0 : float or array_like, optional
        Initial output (to continue a previous chunk); default ``x[0]``.

    Returns
    -------
    numpy.ndarray
        Filtered signal, same shape as ``x``.

    Examples
    --------
    >>> import numpy as np
    >>> y = lowpass(np.r_[0.0, np.ones(1000)], 0.01, 1.0)
    >>> round(float(y[17]), 2)                        # one time constant 1/(2 pi) s ~ 16 samples: 1 - 1/e
    0.66
    """
    xs = _series("x", x)
    dt = _dt(dt)
    fc = positive("cutoff_hz", cutoff_hz)
    nyq = 0.5 / dt
    if fc >= nyq:
        raise ValueError(f"cutoff_hz must be below the Nyquist frequency 1/(2 dt) = {nyq:g} Hz, got {fc:g} Hz")
    if xs.ndim == 0 or xs.shape[0] == 0:
        raise ValueError(f"x must have at least one sample, got shape {xs.shape}")
    b = 1.0 - math.exp(-2.0 * math.pi * fc * dt)
    y0 = xs[0] if x0 is None else np.broadcast_to(_series("x0", x0), xs.shape[1:])
    zi = ((1.0 - b) * np.asarray(y0, dtype=float))[None, ...]
    y, _ = signal.lfilter([b], [1.0, -(1.0 - b)], xs, axis=0, zi=zi)
    return y


# ----------------------------------------------------------------------------------------------------------------
# the whole chain of Sec. D.3.3 in one call
# ----------------------------------------------------------------------------------------------------------------
# Polynomial sine, cosine and arctangent for the fused chain: libm's are scalar calls and took two thirds of its
# time; these are branch-free, so the compiler evaluates four samples at once (AVX2). Coefficients: least-squares
# fits on 400 Chebyshev nodes in 60-digit arithmetic (mpmath) of (sin r - r) / r^3 and (cos r - 1) / r^2 on
# |r| <= pi/4 and of atan(t) / t on 0 <= t <= 1, in powers of r^2 (t^2). Measured against numpy on 2e6 random
# arguments (|q| < 1e5 rad, |y|, |z| over 1e-30..1e30): within 2.2e-16 (sin, cos) and 2 ulp (atan2).
_PIO2_1, _PIO2_2, _PIO2_3 = 1.5707963267341256, 6.077100506303966e-11, 2.0222662487959506e-21   # pi/2, 3 parts
_REDUCE_MAX = 2.0 ** 19      # |q| (rad) up to which that reduction is exact; beyond it libm is used


@numba.njit(inline="always")
def _sin_cos(q):
    n = math.floor(q * 0.6366197723675814 + 0.5)                      # nearest multiple of pi/2
    r = ((q - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3             # |r| <= pi/4
    v = r * r
    ps = (((((1.5918135932869774e-10 * v - 2.5051131947374594e-08) * v + 2.7557316103105014e-06) * v
            - 0.0001984126983675979) * v + 0.00833333333333095) * v - 0.16666666666666666)
    pc = ((((((-1.1368002341468553e-11 * v + 2.0875886806287426e-09) * v - 2.7557315566815476e-07) * v
             + 2.4801587293694974e-05) * v - 0.0013888888888880777) * v + 0.04166666666666664) * v - 0.5)
    sr = r + r * v * ps
    cr = 1.0 + v * pc
    j = n - 4.0 * math.floor(0.25 * n)                                 # quadrant 0..3
    odd = j == 1.0 or j == 3.0
    s = cr if odd else sr
    c = sr if odd else cr
    return (-s if j >= 2.0 else s), (-c if (j == 1.0 or j == 2.0) else c)


@numba.njit(inline="always")
def _atan2(y, z):
    ay = abs(y)
    az = abs(z)
    t = min(ay, az) / max(ay, az)
    u = t * t
    # atan(t) = t + t^3 P(t^2), P by Horner's rule written out (a loop over a tuple would not be vectorised)
    p = ((((((-3.6641424019705945e-06 * u + 4.771201609275344e-05) * u - 0.0002963049701102753) * u
            + 0.0011722975877261023) * u - 0.003335667328371342) * u + 0.007323862432323828) * u
         - 0.013043846339340715)
    p = ((((p * u + 0.019642671124276877) * u - 0.02599278341322483) * u + 0.03137134198282533) * u
         - 0.03574510184877278)
    p = ((((p * u + 0.03955582672728002) * u - 0.04335310439203438) * u + 0.047590481732853226) * u
         - 0.0526263723494172)
    p = ((((p * u + 0.058822784996201596) * u - 0.06666658507416512) * u + 0.07692307027203318) * u
         - 0.09090909052217105)
    p = (((p * u + 0.11111111109596034) * u - 0.14285714285677725) * u + 0.1999999999999953) * u - 0.3333333333333333
    r = t + t * u * p
    r = (0.5 * math.pi - r) if ay > az else r
    r = (math.pi - r) if z < 0.0 else r
    return math.copysign(r, y)


_BLOCK = 512                 # samples per block: the block's sines, cosines and angles stay in the L1 cache


@numba.njit(cache=True, error_model="numpy", fastmath={"contract"})
def _inclination_kernel(acc, gyro, q, qd, qdd, lengths, offsets, dt, alpha, theta0, start_at_acc, compensate,
                        th_a, th):
    """(D.7)-(D.11) compensation, (D.5) and (D.6) in one pass over the samples, block by block, for the planar arm.

    For the planar arm of Table D.1 (all joint axes parallel) the recursion reduces to a rotation about z and
    scalar rates. Per block: the sines and cosines of q (vectorised), the recursion, the arctangents (vectorised),
    then the filter recursion. Multiply-adds may be fused (``contract``). Returns ``(finite, first_zero)``:
    ``finite`` is False if any input is NaN/inf (``x * 0`` is NaN only then), ``first_zero`` the first sample
    with ``a_y = a_z = 0`` after compensation (-1 if none); the caller names the bad sample.
    """
    K, n = q.shape
    qf = q.reshape(-1)
    thf = th_a.reshape(-1)
    sb = np.zeros(_BLOCK * n)
    cb = np.ones(_BLOCK * n)
    yb = np.empty(_BLOCK * n)
    zb = np.empty(_BLOCK * n)
    x = theta0.copy()
    bad = 0.0
    first_zero = -1
    for k0 in range(0, K, _BLOCK):
        m = min(_BLOCK, K - k0)
        j0 = k0 * n
        if compensate:
            nbig = 0
            for j in range(m * n):
                sb[j], cb[j] = _sin_cos(qf[j0 + j])
                nbig += abs(qf[j0 + j]) > _REDUCE_MAX
            if nbig > 0:
                for j in range(m * n):
                    if abs(qf[j0 + j]) > _REDUCE_MAX:
                        sb[j] = math.sin(qf[j0 + j])
                        cb[j] = math.cos(qf[j0 + j])
        for kk in range(m):
            k = k0 + kk
            w = 0.0
            dw = 0.0
            ax = 0.0
            ay = 0.0
            for i in range(n):
                bad += (acc[k, i, 0] + acc[k, i, 1] + acc[k, i, 2] + gyro[k, i] + q[k, i] + qd[k, i] + qdd[k, i]) * 0.0
                y = acc[k, i, 1]
                z = acc[k, i, 2]
                if compensate:
                    w += qd[k, i]
                    dw += qdd[k, i]
                    c = cb[kk * n + i]
                    s = sb[kk * n + i]
                    ax, ay = c * ax + s * ay, -s * ax + c * ay                 # R^T a_{i-1}
                    ax -= lengths[i] * w * w                                   # centripetal, (D.9)
                    ay += lengths[i] * dw                                      # tangential, (D.9) corrected
                    px = offsets[i, 0]
                    py = offsets[i, 1]
                    y -= ax - dw * py - w * w * px           # (D.10); sensor y = link x (D.11)
                    z -= ay + dw * px - w * w * py           # sensor z = link y
                yb[kk * n + i] = y
                zb[kk * n + i] = z
        nzero = 0
        for j in range(m * n):
            thf[j0 + j] = _atan2(yb[j], zb[j])                                # (D.5)
            nzero += (yb[j] == 0.0) & (zb[j] == 0.0)
        if nzero > 0 and first_zero < 0:
            for j in range(m * n):
                if yb[j] == 0.0 and zb[j] == 0.0:
                    first_zero = k0 + j // n
                    break
        for k in range(k0, k0 + m):
            for i in range(n):
                a = th_a[k, i]
                if a <= -math.pi:
                    a = math.pi                                                # keep (-pi, pi]
                    th_a[k, i] = a
                if k > 0:
                    x[i] = alpha * (x[i] + gyro[k, i] * dt) + (1.0 - alpha) * a    # (D.6)
                elif start_at_acc:
                    x[i] = a
                th[k, i] = x[i]
    return bad == 0.0, first_zero


def estimate_inclination(acc, gyro_rate, q, qd, qdd, dt, tau, *, lengths, offsets, compensate_motion=True,
                         theta0=None):
    """Inclination of every IMU: compensation (D.7)-(D.11), accelerometer angle (D.5), complementary filter (D.6).

    Compiled and fused: one pass over the samples, block by block (no temporaries of the size of the log), gives
    the results of :func:`compensate`, :func:`inclination` and :func:`complementary_filter` applied in turn, for
    the planar arm of Table D.1 (all joint axes parallel), to within a few units in the last place (its sine,
    cosine and arctangent are polynomials, and multiply-adds may be fused: ~1e-15 rad).

    Parameters
    ----------
    acc : array_like, shape (K, n_links, 3)
        Measured specific force in each accelerometer frame (m/s^2).
    gyro_rate : array_like, shape (K, n_links)
        Gyro rate about each sensor's x-axis (the joint axis), rad/s.
    q, qd, qdd : array_like, shape (K, n_links)
        Joint positions, velocities and accelerations used for the compensation.
    dt : float
        Sample period (s), > 0.
    tau : float
        Complementary-filter time constant (s), >= 0.
    lengths : array_like, shape (n_links,)
        Link lengths (m).
    offsets : array_like, shape (n_links, 3)
        Sensor offsets ``^i r_{i,ia}`` (m), Sec. D.4.
    compensate_motion : bool, optional
        Subtract the joint-induced acceleration before (D.5) (default True, as in Sec. D.3.3).
    theta0 : array_like, shape (n_links,), optional
        Initial filter state (to continue a previous chunk); default the first accelerometer inclination.

    Returns
    -------
    theta_acc, theta : numpy.ndarray, shape (K, n_links)
        Accelerometer inclination (D.5) and complementary-filtered inclination (D.6), rad.
    """
    arrays = {nm: np.ascontiguousarray(v, dtype=float)
              for nm, v in (("q", q), ("qd", qd), ("qdd", qdd), ("acc", acc), ("gyro_rate", gyro_rate))}
    q, qd, qdd, a, w = arrays.values()
    if q.ndim != 2 or qd.shape != q.shape or qdd.shape != q.shape:
        raise ValueError(f"q, qd, qdd must have one shape (K, n_links), got {q.shape}, {qd.shape}, {qdd.shape}")
    K, n = q.shape
    L, P = _geometry(lengths, offsets, n)
    if a.shape != (K, n, 3):
        raise ValueError(f"acc must have shape (K, n_links, 3) = {(K, n, 3)}, got {a.shape}")
    if w.shape != (K, n):
        raise ValueError(f"gyro_rate must have shape (K, n_links) = {(K, n)}, got {w.shape}")
    dt = _dt(dt)
    alpha = complementary_alpha(tau, dt)
    if theta0 is None:
        x0 = np.zeros(n)
    else:
        x0 = np.ascontiguousarray(np.broadcast_to(_series("theta0", theta0), (n,)), dtype=float)
    th_a, th = np.empty((K, n)), np.empty((K, n))
    finite, first_zero = _inclination_kernel(a, w, q, qd, qdd, L, P, dt, alpha, x0, theta0 is None,
                                             bool(compensate_motion), th_a, th)
    if not finite:
        for nm, v in arrays.items():
            _series(nm, v)
    if first_zero >= 0:
        raise ValueError(f"inclination undefined (Eq. (D.5)): a_y = a_z = 0 after compensation at sample "
                         f"{first_zero}")
    return th_a, th
