"""Tilt of one IMU: the accelerometer inclination (D.5), the complementary filter (D.6), its three-axis form and a
Kalman filter (angle + gyro bias); plus the checks of IMU logs used by every IMU function.

Sensor axes are those of (D.11) (see :mod:`flexlib.estimation.imu`): a sensor at rest at absolute angle ``phi``
reads ``(0, g sin(phi), g cos(phi))``, (D.5) ``theta = atan2(a_y, a_z)`` returns ``phi`` and the gyro's x-axis
measures ``d(phi)/dt`` (the roll convention of the ``ahrs`` package, which the tests use as a reference). The
errata of (D.5) are in :data:`flexlib.estimation.imu.ERRATA`.

Examples
--------
>>> import numpy as np
>>> round(inclination(9.81 * np.sin(0.3), 9.81 * np.cos(0.3)), 12)
0.3
"""
from __future__ import annotations

import math

import numba
import numpy as np
from scipy import signal

from flexlib.checks import finite, nonnegative, positive
from flexlib.lab import ImuNoise

__all__ = ["check_log", "inclination", "complementary_alpha", "complementary_filter", "tilt_complementary",
           "angle_between", "kalman_noise_from_spec", "kalman_tilt"]


# ----------------------------------------------------------------------------------------------------------------
# validation
# ----------------------------------------------------------------------------------------------------------------
def _series(name: str, x, ndim: int | None = None) -> np.ndarray:
    """Float array, finite, with the first bad sample named."""
    arr = np.asarray(x, dtype=float)
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array, got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = np.argwhere(bad)[0]
        where = f"sample {idx[0]}" + (f", column {idx[1]}" if arr.ndim > 1 else "")
        raise ValueError(f"{name} must be finite: {int(bad.sum())} NaN/inf value(s), first at {where}")
    return arr


def check_log(t, data, columns=None, *, name: str = "IMU log"):
    """Validate an IMU log: finite samples, strictly increasing time stamps, the expected columns.

    Beyond the thesis (input checking used by every function here that takes a log).

    Parameters
    ----------
    t : array_like, shape (K,)
        Time stamps (s); must be finite and strictly increasing (no duplicates).
    data : array_like, shape (K, m)
        Samples, one row per time stamp.
    columns : sequence of str, optional
        Names of the ``m`` expected columns (e.g. ``["gyr_x_rad_s", ...]``); a different column count raises and
        NaN samples are reported by column name. Without it, any ``m`` is accepted.
    name : str, optional
        What the log is (a file name, a trial id): it starts every error message.

    Returns
    -------
    t, data : numpy.ndarray
        The validated arrays as float (``data`` 2-D).

    Raises
    ------
    ValueError
        Naming the sample index (and column) of a NaN/inf value, the index of a non-increasing or duplicated time
        stamp, or the column count.
    """
    t = np.asarray(t, dtype=float)
    d = np.asarray(data, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"{name}: t must be a 1-D array of at least 2 time stamps, got shape {t.shape}")
    if d.ndim == 1:
        d = d[:, None]
    if d.ndim != 2 or d.shape[0] != t.size:
        raise ValueError(f"{name}: data must have shape (len(t)={t.size}, m), got {d.shape}")
    cols = list(columns) if columns is not None else [f"column {j}" for j in range(d.shape[1])]
    if d.shape[1] != len(cols):
        raise ValueError(f"{name}: data has {d.shape[1]} columns, expected {len(cols)} ({', '.join(cols)})")
    bad_t = ~np.isfinite(t)
    if bad_t.any():
        raise ValueError(f"{name}: time stamp at sample {int(np.flatnonzero(bad_t)[0])} is not finite")
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0]) + 1
        kind = "duplicated" if dt[k - 1] == 0 else "non-monotonic (earlier than its predecessor)"
        raise ValueError(f"{name}: time stamp at sample {k} ({t[k]!r} s) is {kind}; t must strictly increase")
    bad = ~np.isfinite(d)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise ValueError(f"{name}: {int(bad.sum())} NaN/inf sample(s), first at sample {int(row)}, "
                         f"column {cols[col]!r}")
    return t, d


def _dt(dt) -> float:
    return positive("dt", dt)


# ----------------------------------------------------------------------------------------------------------------
# inclination (D.5) and complementary filter (D.6)
# ----------------------------------------------------------------------------------------------------------------
def inclination(a_y, a_z, *, undefined: str = "raise"):
    """Inclination from the accelerometer, Eq. (D.5) (corrected, see :data:`ERRATA`), in ``(-pi, pi]``.

    The half-angle cases of (D.5) are evaluated as printed in structure, with the radius
    ``sqrt(a_y^2 + a_z^2)`` outside the root: ``2 arctan(a_y / (r + a_z))`` for ``a_z > 0``,
    ``2 arctan((r - a_z) / a_y)`` for ``a_z <= 0, a_y != 0`` and ``pi`` for ``a_z < 0, a_y = 0``. This equals
    ``atan2(a_y, a_z)`` except that ``-pi`` (from ``a_y = -0.0``) is returned as ``+pi``.

    Parameters
    ----------
    a_y, a_z : float or array_like
        Specific force along the accelerometer's y-axis (along the link) and z-axis (normal to the link in the
        plane of motion), m/s^2; broadcast against each other.
    undefined : {"raise", "nan"}, optional
        What to do where ``a_y = a_z = 0`` (the undefined case of (D.5)): raise ``ValueError`` naming the first
        such sample (default) or return NaN there.

    Returns
    -------
    float or numpy.ndarray
        Inclination (rad) in ``(-pi, pi]``; a float for scalar inputs.

    Examples
    --------
    >>> round(float(inclination(0.0, -9.81)), 6), round(float(inclination(-9.81, 0.0)), 6)
    (3.141593, -1.570796)
    """
    if undefined not in ("raise", "nan"):
        raise ValueError(f"undefined must be 'raise' or 'nan', got {undefined!r}")
    ay, az = np.broadcast_arrays(np.asarray(a_y, dtype=float), np.asarray(a_z, dtype=float))
    for nm, v in (("a_y", ay), ("a_z", az)):
        bad = np.isnan(v)
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ValueError(f"{nm} must not be NaN; first NaN at sample {idx[0] if len(idx) == 1 else idx}")
    zero = (ay == 0) & (az == 0)
    if zero.any() and undefined == "raise":
        idx = tuple(int(i) for i in np.argwhere(zero)[0]) if zero.ndim else ()
        where = f"sample {idx[0] if len(idx) == 1 else idx}" if idx else "the sample"
        raise ValueError(f"inclination undefined (Eq. (D.5)): a_y = a_z = 0 at {where} "
                         f"({int(zero.sum())} such sample(s)); pass undefined='nan' to get NaN there")
    r = np.hypot(ay, az)
    with np.errstate(divide="ignore", invalid="ignore"):
        pos = 2.0 * np.arctan(ay / (r + az))
        neg = 2.0 * np.arctan((r - az) / ay)
    out = np.where(az > 0, pos, np.where(ay != 0, neg, np.pi))
    out = np.where(zero, np.nan, out)
    out = np.where(out <= -np.pi, np.pi, out)                  # keep (-pi, pi]
    return float(out) if out.ndim == 0 else out


def complementary_alpha(tau, dt) -> float:
    """Filter coefficient ``alpha = tau / (tau + T_s)`` of Eq. (D.6).

    Parameters
    ----------
    tau : float
        Time constant (s), >= 0 (``tau = 0`` gives the accelerometer alone).
    dt : float
        Sample period ``T_s`` (s), > 0.

    Returns
    -------
    float
        ``alpha`` in ``[0, 1)``.
    """
    dt = _dt(dt)
    try:
        tau = float(tau)
    except (TypeError, ValueError):
        raise ValueError(f"tau must be a finite number >= 0 s, got {tau!r}") from None
    if not math.isfinite(tau) or tau < 0:
        raise ValueError(f"tau must be a finite number >= 0 s, got {tau!r}")
    return tau / (tau + dt)


def _wrap(x):
    return np.pi - np.mod(np.pi - x, 2 * np.pi)                 # to (-pi, pi]


@numba.njit(cache=True)
def _cf_wrapped(theta_acc, omega, dt, alpha, theta0, out):
    th = theta0
    two_pi = 2.0 * np.pi
    for k in range(theta_acc.shape[0]):
        if k > 0:
            pred = th + omega[k] * dt
            e = theta_acc[k] - pred
            e = np.pi - ((np.pi - e) % two_pi)
            th = pred + (1.0 - alpha) * e
            th = np.pi - ((np.pi - th) % two_pi)
        out[k] = th
    return out


def complementary_filter(theta_acc, gyro_rate, dt, tau, *, theta0=None, wrap: bool = False):
    """Complementary filter of Eq. (D.6): ``theta[k] = alpha (theta[k-1] + omega[k] T_s) + (1 - alpha) theta_a[k]``.

    With ``alpha = tau / (tau + T_s)`` and ``theta[0] = theta_a[0]`` (or ``theta0``). The recursion is a first-order
    IIR filter and runs through ``scipy.signal.lfilter`` along axis 0, so several IMUs (columns) are filtered at once.

    Parameters
    ----------
    theta_acc : array_like, shape (K,) or (K, n)
        Accelerometer inclination (rad), e.g. from :func:`inclination`.
    gyro_rate : array_like, same shape as ``theta_acc``
        Angular rate about the inclination axis (rad/s); the gyro x-axis in the frame of (D.11).
    dt : float
        Sample period ``T_s`` (s), > 0.
    tau : float
        Filter time constant (s), >= 0.
    theta0 : float or array_like, optional
        Initial state ``theta[0]`` (to continue a previous chunk); default ``theta_acc[0]``.
    wrap : bool, optional
        If True, blend on the wrapped difference ``theta_a - prediction`` and keep the output in ``(-pi, pi]``, so
        an inclination passing through +-pi is filtered correctly (same result as the plain recursion away from the
        cut). Default False: the plain recursion of (D.6), as printed.

    Returns
    -------
    numpy.ndarray
        Filtered inclination (rad), same shape as ``theta_acc``.

    Examples
    --------
    >>> import numpy as np
    >>> complementary_filter(np.zeros(3), np.ones(3), 0.1, 0.9).round(4).tolist()
    [0.0, 0.09, 0.171]
    """
    th_a = _series("theta_acc", theta_acc)
    om = _series("gyro_rate", gyro_rate)
    if th_a.ndim not in (1, 2) or th_a.shape[0] < 1:
        raise ValueError(f"theta_acc must have shape (K,) or (K, n), got {th_a.shape}")
    if om.shape != th_a.shape:
        raise ValueError(f"gyro_rate must have the shape of theta_acc {th_a.shape}, got {om.shape}")
    dt = _dt(dt)
    a = complementary_alpha(tau, dt)
    x0 = th_a[0] if theta0 is None else np.broadcast_to(_series("theta0", theta0), th_a.shape[1:]).astype(float)
    if wrap:
        cols = th_a.reshape(th_a.shape[0], -1)
        oms = om.reshape(om.shape[0], -1)
        x0s = np.broadcast_to(x0, cols.shape[1:]).reshape(-1)
        out = np.empty_like(cols)
        for j in range(cols.shape[1]):
            _cf_wrapped(np.ascontiguousarray(cols[:, j]), np.ascontiguousarray(oms[:, j]), dt, a, float(x0s[j]),
                        out[:, j])
        return out.reshape(th_a.shape)
    out = np.empty_like(th_a)
    out[0] = x0
    if th_a.shape[0] > 1:
        u = a * dt * om[1:] + (1.0 - a) * th_a[1:]
        zi = (a * np.asarray(x0, dtype=float))[None, ...]
        out[1:], _ = signal.lfilter([1.0], [1.0, -a], u, axis=0, zi=zi)
    return out


# ----------------------------------------------------------------------------------------------------------------
# three-axis complementary filter and the full tilt error (beyond the thesis)
# ----------------------------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _tilt_cf_kernel(acc, gyr, dt, alpha, g_ref, gate, out):
    u0, u1, u2 = acc[0, 0], acc[0, 1], acc[0, 2]
    n = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    u0, u1, u2 = u0 / n, u1 / n, u2 / n
    for k in range(acc.shape[0]):
        if k > 0:
            w0, w1, w2 = gyr[k, 0] * dt, gyr[k, 1] * dt, gyr[k, 2] * dt
            # a world-fixed direction seen from the body: du = u x omega dt
            p0 = u0 + (u1 * w2 - u2 * w1)
            p1 = u1 + (u2 * w0 - u0 * w2)
            p2 = u2 + (u0 * w1 - u1 * w0)
            a0, a1, a2 = acc[k, 0], acc[k, 1], acc[k, 2]
            na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            if na > 0 and abs(na / g_ref - 1.0) <= gate:
                a0, a1, a2 = a0 / na, a1 / na, a2 / na
            else:                                   # no reading, or gated out: the gyro prediction alone
                a0, a1, a2 = p0, p1, p2
            u0 = alpha * p0 + (1.0 - alpha) * a0
            u1 = alpha * p1 + (1.0 - alpha) * a1
            u2 = alpha * p2 + (1.0 - alpha) * a2
            n = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
            u0, u1, u2 = u0 / n, u1 / n, u2 / n
        out[k, 0] = u0
        out[k, 1] = u1
        out[k, 2] = u2
    return out


def tilt_complementary(acc, gyr, dt, tau, *, gate: float | None = None, g_ref: float | None = None) -> np.ndarray:
    """Three-axis generalisation of the complementary filter (D.6) for the gravity direction (Beyond the thesis).

    The vertical seen from the IMU is predicted with the gyro (``u <- u + u x omega T_s``) and blended with the
    normalised accelerometer vector with the same ``alpha = tau / (tau + T_s)`` as (D.6), then normalised. For a
    rotation about the sensor x-axis alone, its angle ``atan2(u_y, u_z)`` follows (D.6) to first order in
    ``omega T_s``; in three-dimensional motion it avoids (D.6)'s planar assumption.

    The blend is linear: each sample pulls the estimate towards the accelerometer direction by ``1 - alpha`` of the
    angle between them, however large that angle is. Under external acceleration of a few g the accelerometer
    direction is far from the vertical and the pull is large; an **acceleration-magnitude gate** skips the
    accelerometer (gyro prediction only) on samples whose magnitude differs from ``g_ref`` by more than
    ``gate * g_ref``: such a sample cannot be gravity alone.

    Parameters
    ----------
    acc : array_like, shape (K, 3)
        Accelerometer specific force (m/s^2).
    gyr : array_like, shape (K, 3)
        Gyroscope rate (rad/s).
    dt : float
        Sample period (s), > 0.
    tau : float
        Time constant (s), >= 0; ``math.inf`` integrates the gyro alone (``alpha = 1``).
    gate : float, optional
        Relative magnitude tolerance of the gate (e.g. 0.1 accepts 0.9-1.1 g), >= 0; default None: no gate.
    g_ref : float, optional
        Magnitude of gravity as the sensor reads it at rest (m/s^2), > 0; default the magnitude of sample 0.

    Returns
    -------
    numpy.ndarray, shape (K, 3)
        Estimated unit vertical in IMU coordinates.
    """
    a = np.ascontiguousarray(_series("acc", acc, ndim=2))
    g = np.ascontiguousarray(_series("gyr", gyr, ndim=2))
    if a.shape[1] != 3 or g.shape != a.shape:
        raise ValueError(f"acc and gyr must both have shape (K, 3), got {a.shape} and {g.shape}")
    if not np.linalg.norm(a[0]) > 0:
        raise ValueError("acc sample 0 is zero: the initial vertical is undefined")
    alpha = 1.0 if (isinstance(tau, (int, float)) and tau == math.inf) else complementary_alpha(tau, dt)
    gate_v = math.inf if gate is None else nonnegative("gate", gate)
    g0 = float(np.linalg.norm(a[0])) if g_ref is None else positive("g_ref", g_ref)
    return _tilt_cf_kernel(a, g, _dt(dt), alpha, g0, gate_v, np.empty_like(a))


def angle_between(u, v) -> np.ndarray:
    """Angle (rad) between rows of two arrays of 3-vectors (the full tilt error; Beyond the thesis).

    Parameters
    ----------
    u, v : array_like, shape (K, 3)
        Vectors (need not be unit).

    Returns
    -------
    numpy.ndarray, shape (K,)
        ``atan2(|u x v|, u . v)`` in ``[0, pi]``.
    """
    u = _series("u", u, ndim=2)
    v = _series("v", v, ndim=2)
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.einsum("ij,ij->i", u, v))


# ----------------------------------------------------------------------------------------------------------------
# Kalman filter (angle + gyro bias), beyond the thesis
# ----------------------------------------------------------------------------------------------------------------
def kalman_noise_from_spec(spec: ImuNoise, dt, *, bias_time_s=100.0, gravity=9.81, accel_extra_rad=0.0):
    """Kalman-filter noise parameters from data-sheet figures (Beyond the thesis).

    ``q_angle = ARW^2`` (rad^2/s, the gyro white-noise density squared); ``q_bias = B^2 / T_B`` (rad^2/s^3), a
    random walk that drifts by the bias instability ``B`` in ``T_B`` seconds (the order of the averaging time at
    the Allan-deviation floor); ``r_angle = (VRW / sqrt(dt) / g)^2 + accel_extra_rad^2`` (rad^2): the per-sample
    accelerometer white noise seen as an angle, plus an optional allowance for external accelerations, which the
    data sheet cannot know and which dominate on a moving arm.

    Parameters
    ----------
    spec : ImuNoise
        Data-sheet figures, e.g. :data:`STIM300`.
    dt : float
        Sample period (s), > 0.
    bias_time_s : float, optional
        ``T_B`` (s), > 0.
    gravity : float, optional
        Gravity (m/s^2), > 0.
    accel_extra_rad : float, optional
        Standard deviation (rad) added for unmodelled external acceleration, >= 0.

    Returns
    -------
    dict
        ``q_angle``, ``q_bias``, ``r_angle`` (keyword arguments of :func:`kalman_tilt`).
    """
    dt = _dt(dt)
    T = positive("bias_time_s", bias_time_s)
    g = positive("gravity", gravity)
    if not (math.isfinite(accel_extra_rad) and accel_extra_rad >= 0):
        raise ValueError(f"accel_extra_rad must be finite and >= 0 rad, got {accel_extra_rad!r}")
    sigma_acc = spec.accel_white_m_s2_sqrt_hz / math.sqrt(dt)
    return dict(q_angle=spec.gyro_white_rad_sqrt_s ** 2, q_bias=spec.gyro_bias_rad_s ** 2 / T,
                r_angle=(sigma_acc / g) ** 2 + accel_extra_rad ** 2)


@numba.njit(cache=True)
def _kalman_kernel(z, w, dt, qa, qb, r, th0, b0, p00, p11, wrap, th_out, b_out):
    th = th0
    b = b0
    P00 = p00
    P01 = 0.0
    P11 = p11
    two_pi = 2.0 * np.pi
    for k in range(z.shape[0]):
        if k > 0:
            # predict: theta += (omega - b) dt, b constant; Q = diag(qa dt, qb dt)
            th = th + (w[k] - b) * dt
            P00 = P00 - dt * (2.0 * P01) + dt * dt * P11 + qa * dt
            P01 = P01 - dt * P11
            P11 = P11 + qb * dt
        # update with z = theta_acc
        e = z[k] - th
        if wrap:
            e = np.pi - ((np.pi - e) % two_pi)
        S = P00 + r
        K0 = P00 / S
        K1 = P01 / S
        th = th + K0 * e
        b = b + K1 * e
        P11 = P11 - K1 * P01
        P01 = (1.0 - K0) * P01
        P00 = (1.0 - K0) * P00
        if wrap:
            th = np.pi - ((np.pi - th) % two_pi)
        th_out[k] = th
        b_out[k] = b
    return th_out, b_out


def kalman_tilt(theta_acc, gyro_rate, dt, *, q_angle, q_bias, r_angle, bias0=0.0, bias_std0=None,
                wrap: bool = False):
    """Kalman filter for one inclination with a gyro-bias state (Beyond the thesis; Paper D uses (D.6)).

    State ``x = [theta, b]``, model ``theta[k] = theta[k-1] + (omega[k] - b[k-1]) T_s``, ``b`` a random walk;
    measurement ``theta_a[k] = theta[k] + v``. Started at ``theta[0] = theta_a[0]`` (variance ``r_angle``) and
    ``b = bias0`` (standard deviation ``bias_std0``). Noise parameters can come from a data sheet through
    :func:`kalman_noise_from_spec`.

    Parameters
    ----------
    theta_acc : array_like, shape (K,)
        Accelerometer inclination (rad).
    gyro_rate : array_like, shape (K,)
        Gyro rate about the inclination axis (rad/s).
    dt : float
        Sample period (s), > 0.
    q_angle : float
        Angle process-noise density (rad^2/s), >= 0: the gyro white noise (ARW^2).
    q_bias : float
        Bias random-walk density (rad^2/s^3), >= 0.
    r_angle : float
        Variance of the accelerometer inclination (rad^2), > 0.
    bias0 : float, optional
        Initial bias estimate (rad/s).
    bias_std0 : float, optional
        Initial bias standard deviation (rad/s); default 0.01 rad/s (~0.6 deg/s, a MEMS turn-on bias).
    wrap : bool, optional
        Wrap the innovation and the output to ``(-pi, pi]``.

    Returns
    -------
    theta, bias : numpy.ndarray, shape (K,)
        Filtered inclination (rad) and gyro-bias estimate (rad/s).
    """
    z = np.ascontiguousarray(_series("theta_acc", theta_acc, ndim=1))
    w = np.ascontiguousarray(_series("gyro_rate", gyro_rate, ndim=1))
    if w.shape != z.shape:
        raise ValueError(f"gyro_rate must have the shape of theta_acc {z.shape}, got {w.shape}")
    dt = _dt(dt)
    qa = nonnegative("q_angle", q_angle)
    qb = nonnegative("q_bias", q_bias)
    r = positive("r_angle", r_angle)
    b0 = finite("bias0", bias0)
    sb = 0.01 if bias_std0 is None else nonnegative("bias_std0", bias_std0)
    th = np.empty_like(z)
    b = np.empty_like(z)
    return _kalman_kernel(z, w, dt, qa, qb, r, float(z[0]), b0, r, sb * sb, bool(wrap), th, b)
