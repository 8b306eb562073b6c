"""IMU-based inclination and deflection estimation of Paper D (Eqs. (D.4)-(D.11)), plus a Kalman filter.

Conventions (planar arm of Table D.1, base frame with ``Y_0`` pointing up):

* Link frame ``i`` is the DH frame at the end of link ``i`` (``x_i`` along the link, ``z_i`` the joint axis), so
  ``r_{i-1,i} = [l_i, 0, 0]`` in frame ``i`` and the IMU offset ``r_{i,ia}`` of Sec. D.4 points from the link's end
  back to the sensor (``x < 0``).
* The accelerometer frame is that of (D.11): ``^{ia}R_i`` maps link axes ``(x, y, z)`` to sensor axes
  ``(y, z, x)``. The sensor's x-axis is the joint axis, its y-axis points along the link, its z-axis is normal to
  the link in the plane of motion.
* Accelerometers measure specific force ``a - g``. With gravity ``g = [0, -9.81, 0]`` in the base frame the
  recursion starts from ``^0a_0 = [0, 9.81, 0]`` (D.7-D.11); a sensor at rest on a link at absolute angle
  ``phi = q_1 + ... + q_i`` then reads ``(0, g sin(phi), g cos(phi))``, so (D.5) ``theta = atan2(a_y, a_z)`` returns
  ``phi`` and the gyro's x-axis measures ``d(phi)/dt``. This is also the roll convention of the ``ahrs`` package
  (``roll = atan2(a_y, a_z)``, rate ``omega_x``), which the tests use as an independent reference.

Errata of Paper D found here are listed in :data:`ERRATA` (dicts with the keyword arguments of
``Scorecard.erratum``: ``where, thesis, correct, evidence``); the trajectory erratum is in
``flexlib.trajectory.ERRATA``.

Examples
--------
>>> import numpy as np
>>> round(inclination(9.81 * np.sin(0.3), 9.81 * np.cos(0.3)), 12)
0.3
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy import signal

from flexlib.checks import positive

__all__ = ["ERRATA", "ImuNoise", "STIM300", "check_log", "inclination", "complementary_alpha",
           "complementary_filter", "accelerometer_readings", "joint_induced_acceleration", "compensate",
           "joint_inclination", "deflection", "lowpass", "kalman_tilt", "kalman_noise_from_spec",
           "estimate_inclination", "BROAD_COLUMNS", "BROAD_TRIALS", "BROAD_WINDOW_S", "BroadTrial",
           "write_broad_dataset", "broad_trials", "reference_up", "tilt_complementary", "angle_between",
           "kalman_noise_from_rest", "broad_tilt_study", "broad_planar_estimates", "plot_tilt_vs_tau",
           "plot_kalman_vs_complementary"]

ERRATA = [
    dict(where="Eq. (D.5), cases a_z > 0 and a_z <= 0",
         thesis="2 arctan(a_y / sqrt(a_z^2 + a_y^2 + a_z)) and 2 arctan(sqrt(a_z^2 + a_y^2 - a_z) / a_y): "
                "a_z inside the square root",
         correct="2 arctan(a_y / (sqrt(a_z^2 + a_y^2) + a_z)) and 2 arctan((sqrt(a_z^2 + a_y^2) - a_z) / a_y), "
                 "i.e. atan2(a_y, a_z) mapped to (-pi, pi]",
         evidence="the half-angle identity needs the radius sqrt(a_y^2 + a_z^2) outside the root; at a_y = a_z = 1 "
                  "the printed form gives 60 deg instead of atan2 = 45 deg, and for |a| = 9.81 m/s^2 its error "
                  "over the circle reaches 23.7 deg (at -43.5 deg; tests/test_imu.py::test_printed_d5_is_not_atan2); "
                  "the printed radicand adds m^2/s^4 to m/s^2, so it is not even dimensionally consistent; "
                  "as transcribed in the thesis text, the radical's extent may be a typesetting slip"),
    dict(where="Eq. (D.9), first cross product",
         thesis="^i a_i = ^{i-1}R_i^T ^{i-1}a_{i-1} + ^i omega_i x ^i r_{i-1,i} + ^i omega_i x (^i omega_i x "
                "^i r_{i-1,i})",
         correct="the tangential term uses the angular ACCELERATION: ^i omegadot_i x ^i r_{i-1,i} (as in (D.10)); "
                 "the initial condition printed '^0 omega_0 = ^0 omega_0 = 0' likewise means ^0 omega_0 = "
                 "^0 omegadot_0 = 0",
         evidence="against the second time derivative of the forward kinematics of each sensor (central "
                   "differences) plus gravity, the corrected recursion agrees to < 1e-5 m/s^2 while the printed "
                   "one errs by up to 5.0 m/s^2 on the 1-s move of Sec. D.4 (tests/test_imu.py::"
                   "test_printed_d9_fails_finite_differences); compensating with it leaves maximum inclination "
                   "errors of 9.7/17.4/26.4 deg on links 1/2/3, worse than no compensation (7.7/10.9/19.9 deg), "
                   "while the corrected recursion leaves 1e-14 rad; the printed term is not even dimensionally an "
                   "acceleration (rad/s x m); the thesis text keeps the dot in (D.8) and (D.10), so the missing dot "
                   "is in the source as we have it, whether typeset or transcribed"),
]

_AXES = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])   # ^{ia}R_i of (D.11)


# ----------------------------------------------------------------------------------------------------------------
# sensor figures
# ----------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ImuNoise:
    """Noise figures of an IMU from its data sheet (Beyond the thesis: the thesis names the STIM300, Sec. D.4).

    Parameters
    ----------
    gyro_arw_deg_sqrt_h : float
        Gyro angular random walk (deg/sqrt(h)).
    gyro_bias_instability_deg_h : float
        Gyro bias instability (Allan-deviation floor, deg/h).
    accel_vrw_m_s_sqrt_h : float
        Accelerometer velocity random walk (m/s/sqrt(h)).
    accel_bias_instability_mg : float
        Accelerometer bias instability (mg).
    source : str
        Where the figures come from.
    """

    gyro_arw_deg_sqrt_h: float
    gyro_bias_instability_deg_h: float
    accel_vrw_m_s_sqrt_h: float
    accel_bias_instability_mg: float
    source: str = ""

    @property
    def gyro_white_rad_sqrt_s(self) -> float:
        """Gyro white-noise density (rad/s/sqrt(Hz) = rad/sqrt(s)) from the angular random walk."""
        return math.radians(self.gyro_arw_deg_sqrt_h) / 60.0

    @property
    def gyro_bias_rad_s(self) -> float:
        """Gyro bias instability in rad/s."""
        return math.radians(self.gyro_bias_instability_deg_h) / 3600.0

    @property
    def accel_white_m_s2_sqrt_hz(self) -> float:
        """Accelerometer white-noise density (m/s^2/sqrt(Hz)) from the velocity random walk."""
        return self.accel_vrw_m_s_sqrt_h / 60.0

    @property
    def accel_bias_m_s2(self) -> float:
        """Accelerometer bias instability in m/s^2."""
        return self.accel_bias_instability_mg * 1e-3 * 9.80665


#: Published STIM300 figures (Safran/Sensonor data sheet TS1524 as quoted by NavToolkit's ``stim300_model`` and by
#: the STIM300 column of the sensor table in Gao et al., NAVIGATION (ION)): gyro ARW 0.15 deg/sqrt(h), bias
#: instability 0.5 deg/h; accelerometer (10 g range) VRW 0.06 m/s/sqrt(h), bias instability 0.05 mg. The data
#: sheet itself is not part of the thesis (Chapter 4 only names the sensor).
STIM300 = ImuNoise(0.15, 0.5, 0.06, 0.05,
                   source="STIM300 data sheet TS1524 figures as quoted by NavToolkit stim300_model (r9 data sheet): "
                          "ARW 0.15 deg/sqrt(h), gyro bias instability 0.5 deg/h, VRW 0.06 m/s/sqrt(h), "
                          "accelerometer bias instability 0.05 mg (10 g)")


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
    from flexlib.checks import nonnegative, finite
    qa = nonnegative("q_angle", q_angle)
    qb = nonnegative("q_bias", q_bias)
    r = positive("r_angle", r_angle)
    b0 = finite("bias0", bias0)
    sb = 0.01 if bias_std0 is None else nonnegative("bias_std0", bias_std0)
    th = np.empty_like(z)
    b = np.empty_like(z)
    return _kalman_kernel(z, w, dt, qa, qb, r, float(z[0]), b0, r, sb * sb, bool(wrap), th, b)


# ----------------------------------------------------------------------------------------------------------------
# the whole chain of Sec. D.3.3 in one call
# ----------------------------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _inclination_kernel(acc, gyro, q, qd, qdd, lengths, offsets, dt, alpha, theta0, start_at_acc, compensate,
                        th_a, th):
    """(D.7)-(D.11) compensation, (D.5) and (D.6) in one serial pass over the samples, for the planar arm.

    For the planar arm of Table D.1 (all joint axes parallel) the recursion reduces to a rotation about z and
    scalar rates; ``cos q = (1 - t^2) / (1 + t^2)``, ``sin q = 2 t / (1 + t^2)`` with ``t = tan(q / 2)`` (one
    libm call instead of two; exact to rounding, finite at q = pi). Per sample the tangents, the recursion, the
    arctangents and the filter run as separate short loops over the links, so that the independent libm calls
    of one sample can overlap. Returns ``(finite, first_zero)``: ``finite`` is False if any input is NaN/inf
    (``x * 0`` is NaN only then), ``first_zero`` the first sample with ``a_y = a_z = 0`` after compensation (-1
    if none); the caller names the bad sample.
    """
    K, n = q.shape
    bad = 0.0
    first_zero = -1
    x = theta0.copy()
    t = np.zeros(n)
    y = np.empty(n)
    z = np.empty(n)
    for k in range(K):
        if compensate:
            for i in range(n):
                t[i] = math.tan(0.5 * q[k, i])
        w = 0.0
        dw = 0.0
        ax = 0.0
        ay = 0.0
        for i in range(n):
            bad += (acc[k, i, 0] + acc[k, i, 1] + acc[k, i, 2] + gyro[k, i] + q[k, i] + qd[k, i] + qdd[k, i]) * 0.0
            y[i] = acc[k, i, 1]
            z[i] = acc[k, i, 2]
            if compensate:
                w += qd[k, i]
                dw += qdd[k, i]
                u = 1.0 / (1.0 + t[i] * t[i])
                c = (1.0 - t[i] * t[i]) * u
                s = 2.0 * t[i] * u
                ax, ay = c * ax + s * ay, -s * ax + c * ay                     # R^T a_{i-1}
                ax -= lengths[i] * w * w                                       # centripetal, (D.9)
                ay += lengths[i] * dw                                          # tangential, (D.9) corrected
                px = offsets[i, 0]
                py = offsets[i, 1]
                y[i] -= ax - dw * py - w * w * px            # (D.10); sensor y = link x (D.11)
                z[i] -= ay + dw * px - w * w * py            # sensor z = link y
        for i in range(n):
            if y[i] == 0.0 and z[i] == 0.0 and first_zero < 0:
                first_zero = k
            a = math.atan2(y[i], z[i])                                         # (D.5)
            th_a[k, i] = math.pi if a <= -math.pi else a                       # keep (-pi, pi]
        for i in range(n):
            if k > 0:
                x[i] = alpha * (x[i] + gyro[k, i] * dt) + (1.0 - alpha) * th_a[k, i]     # (D.6)
            elif start_at_acc:
                x[i] = th_a[k, i]
            th[k, i] = x[i]
    return bad == 0.0, first_zero


def estimate_inclination(acc, gyro_rate, q, qd, qdd, dt, tau, *, lengths, offsets, compensate_motion=True,
                         theta0=None):
    """Inclination of every IMU: compensation (D.7)-(D.11), accelerometer angle (D.5), complementary filter (D.6).

    Compiled and fused: one serial pass over the samples (no temporaries of the size of the log) gives the same
    results as :func:`compensate`, :func:`inclination` and :func:`complementary_filter` applied in turn, for the
    planar arm of Table D.1 (all joint axes parallel).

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


# ----------------------------------------------------------------------------------------------------------------
# real recordings: the BROAD benchmark (beyond the thesis)
# ----------------------------------------------------------------------------------------------------------------
BROAD_COLUMNS = ["time_s", "gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s", "acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2",
                 "quat_w", "quat_x", "quat_y", "quat_z", "movement"]
#: Trials stored in ``data/D_broad_imu`` and the start (s, trial time) of each window: 10 s of rest before the
#: movement phase BROAD marks, then 30 s of motion; windows free of optical dropouts (NaN quaternions).
BROAD_TRIALS = {"02_undisturbed_slow_rotation_B": 30.1, "07_undisturbed_fast_rotation_B": 16.5,
                "16_undisturbed_fast_translation_B": 25.3}
BROAD_WINDOW_S = 40.0
_BROAD_FMT = ["%.4f"] * 7 + ["%.5f"] * 4 + ["%d"]    # below the sensor LSBs (1e-3 rad/s, 1e-3 m/s^2)


@dataclass(frozen=True)
class BroadTrial:
    """One trimmed BROAD trial (Beyond the thesis: real IMU data with an optical reference).

    Parameters
    ----------
    trial : str
        BROAD trial id (e.g. ``"02_undisturbed_slow_rotation_B"``).
    t : numpy.ndarray, shape (K,)
        Time since the start of the original trial (s).
    gyr : numpy.ndarray, shape (K, 3)
        Gyroscope (rad/s), IMU frame.
    acc : numpy.ndarray, shape (K, 3)
        Accelerometer specific force (m/s^2), IMU frame.
    quat : numpy.ndarray, shape (K, 4)
        Optical reference orientation of the IMU w.r.t. ENU, unit quaternion (w, x, y, z).
    movement : numpy.ndarray of bool, shape (K,)
        BROAD's movement-phase mask (errors are evaluated where True).
    fs : float
        Sampling rate (Hz).
    """

    trial: str
    t: np.ndarray
    gyr: np.ndarray
    acc: np.ndarray
    quat: np.ndarray
    movement: np.ndarray
    fs: float

    @property
    def dt(self) -> float:
        """Sample period (s)."""
        return 1.0 / self.fs


def write_broad_dataset(mat_dir, out_dir, trials=None, duration_s: float = BROAD_WINDOW_S) -> list[str]:
    """Trim BROAD ``data_mat/*.mat`` trials into CSV files (Beyond the thesis; how ``data/D_broad_imu`` was made).

    Parameters
    ----------
    mat_dir : path-like
        Folder with the BROAD ``.mat`` files (repository ``dlaidig/broad``, folder ``data_mat``).
    out_dir : path-like
        Dataset folder to write (CSV per trial; ``metadata.json`` is written by the caller).
    trials : dict, optional
        ``{trial id: window start (s)}``; default :data:`BROAD_TRIALS`.
    duration_s : float, optional
        Window length (s), > 0.

    Returns
    -------
    list of str
        Names of the files written.
    """
    import scipy.io as sio
    from pathlib import Path

    from flexlib.workbook.datasets import write_csv

    trials = BROAD_TRIALS if trials is None else trials
    dur = positive("duration_s", duration_s)
    names = []
    for trial, start in trials.items():
        path = Path(mat_dir) / f"{trial}.mat"
        if not path.exists():
            raise ValueError(f"{path}: BROAD trial file missing")
        d = sio.loadmat(path, squeeze_me=True)
        fs = float(d["sampling_rate"])
        k0, n = int(round(start * fs)), int(round(dur * fs))
        sl = slice(k0, k0 + n)
        if k0 + n > len(d["imu_gyr"]):
            raise ValueError(f"{path}: window {start} s + {dur} s exceeds the trial")
        t = (k0 + np.arange(n)) / fs
        cols = dict(zip(BROAD_COLUMNS, [t, *d["imu_gyr"][sl].T, *d["imu_acc"][sl].T, *d["opt_quat"][sl].T,
                                        d["movement"][sl].astype(float)]))
        check_log(t, np.column_stack(list(cols.values())[1:]), BROAD_COLUMNS[1:], name=str(path))
        write_csv(Path(out_dir) / f"{trial}.csv", cols, fmt=_BROAD_FMT)
        names.append(f"{trial}.csv")
    return names


def broad_trials(dataset="D_broad_imu") -> dict:
    """The trimmed BROAD trials of a dataset, checked by :func:`check_log` (Beyond the thesis).

    Parameters
    ----------
    dataset : str or flexlib.datasets.Dataset, optional
        Dataset name (loaded with ``fl.datasets.load``, checksums verified) or an open dataset.

    Returns
    -------
    dict of str to BroadTrial
        One entry per trial listed in the dataset's ``metadata.json`` (``trials``), in that order.
    """
    from flexlib.workbook import datasets

    ds = datasets.load(dataset) if isinstance(dataset, str) else dataset
    fs = float(ds.meta["sampling_rate_hz"])
    out = {}
    for trial in ds.meta["trials"]:
        name = f"{trial}.csv"
        cols = ds.csv(name, required=BROAD_COLUMNS)
        t, d = check_log(cols["time_s"], np.column_stack([cols[c] for c in BROAD_COLUMNS[1:]]), BROAD_COLUMNS[1:],
                         name=str(ds.path / name))
        if np.abs(np.diff(t) * fs - 1.0).max() > 1e-2:
            raise ValueError(f"{ds.path / name}: time stamps are not uniform at {fs} Hz")
        q = d[:, 6:10] / np.linalg.norm(d[:, 6:10], axis=1, keepdims=True)
        out[trial] = BroadTrial(trial, t, d[:, 0:3], d[:, 3:6], q, d[:, 10] > 0.5, fs)
    return out


def reference_up(quat) -> np.ndarray:
    """The vertical (ENU ``z``) in IMU coordinates from an orientation quaternion (Beyond the thesis).

    Parameters
    ----------
    quat : array_like, shape (K, 4)
        IMU-to-ENU unit quaternions (w, x, y, z), as BROAD's ``opt_quat``.

    Returns
    -------
    numpy.ndarray, shape (K, 3)
        Unit vector ``R^T e_z``: the direction an ideal accelerometer at rest points (the third row of ``R``).
    """
    w, x, y, z = _series("quat", quat, ndim=2).T
    return np.column_stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])


@numba.njit(cache=True)
def _tilt_cf_kernel(acc, gyr, dt, alpha, out):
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
            if na > 0:
                a0, a1, a2 = a0 / na, a1 / na, a2 / na
            else:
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


def tilt_complementary(acc, gyr, dt, tau) -> np.ndarray:
    """Three-axis generalisation of the complementary filter (D.6) for the gravity direction (Beyond the thesis).

    The vertical seen from the IMU is predicted with the gyro (``u <- u + u x omega T_s``) and blended with the
    normalised accelerometer vector with the same ``alpha = tau / (tau + T_s)`` as (D.6), then normalised. For a
    rotation about the sensor x-axis alone, its angle ``atan2(u_y, u_z)`` follows (D.6) to first order in
    ``omega T_s``; in three-dimensional motion it avoids (D.6)'s planar assumption.

    Parameters
    ----------
    acc : array_like, shape (K, 3)
        Accelerometer specific force (m/s^2).
    gyr : array_like, shape (K, 3)
        Gyroscope rate (rad/s).
    dt : float
        Sample period (s), > 0.
    tau : float
        Time constant (s), >= 0.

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
    alpha = complementary_alpha(tau, dt)
    return _tilt_cf_kernel(a, g, _dt(dt), alpha, np.empty_like(a))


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


def kalman_noise_from_rest(trial: "BroadTrial", *, rest_s: float = 8.0, bias_time_s: float = 100.0):
    """Kalman noise parameters of one trial from its own data, without the reference (Beyond the thesis).

    For an IMU without a data sheet at hand (BROAD's myon aktos-t): ``q_angle = sigma_w^2 T_s`` from the gyro-x
    scatter in the first ``rest_s`` seconds (the rest phase), ``q_bias = (|mean gyro x at rest|)^2 / T_B`` and
    ``r_angle`` = the scatter of the accelerometer inclination at rest plus the mean square of
    ``(|a| - g_rest) / g_rest`` over the whole trial, an angle proxy of the external acceleration computed from the
    accelerometer alone.

    Parameters
    ----------
    trial : BroadTrial
        The recording.
    rest_s : float, optional
        Length of the initial rest phase used (s), > 0.
    bias_time_s : float, optional
        ``T_B`` (s) of the bias random walk, > 0.

    Returns
    -------
    dict
        ``q_angle``, ``q_bias``, ``r_angle`` for :func:`kalman_tilt`.
    """
    n = int(positive("rest_s", rest_s) * trial.fs)
    if n < 10 or trial.movement[:n].any():
        raise ValueError(f"rest_s = {rest_s} s: the first {n} samples of {trial.trial} must be at rest")
    gx = trial.gyr[:n, 0]
    th = inclination(trial.acc[:n, 1], trial.acc[:n, 2])
    g_rest = np.linalg.norm(trial.acc[:n], axis=1).mean()
    ext = (np.linalg.norm(trial.acc, axis=1) - g_rest) / g_rest
    return dict(q_angle=float(gx.var() * trial.dt),
                q_bias=float(max(abs(gx.mean()), 1e-6) ** 2 / positive("bias_time_s", bias_time_s)),
                r_angle=float(th.var() + np.mean(ext ** 2)))


def _stats(err_rad, mask):
    e = np.degrees(np.abs(err_rad[mask]))
    return dict(rms_deg=float(np.sqrt(np.mean(e ** 2))), p95_deg=float(np.percentile(e, 95)), max_deg=float(e.max()))


def broad_tilt_study(dataset="D_broad_imu", taus=(0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0)):
    """Tilt-error statistics of (D.5), (D.6) for each tau and the Kalman filter on BROAD trials (Beyond the thesis).

    Two tilt definitions, both against the optical reference over BROAD's movement phase:

    * ``planar``: the inclination about the IMU x-axis, ``atan2(u_y, u_z)`` of the reference vertical ``u``
      (:func:`reference_up`), estimated exactly as Paper D does on the arm: (D.5) from ``(a_y, a_z)``, (D.6) and
      :func:`kalman_tilt` with the gyro x rate (noise from :func:`kalman_noise_from_rest`). Valid when the motion is
      a rotation about x; the column ``x_rotation_share`` (RMS of gyro x over RMS of |gyro|) says how planar a
      trial is.
    * ``full``: the angle between estimated and reference vertical (BROAD's inclination error, heading-free), from
      the normalised accelerometer alone and from :func:`tilt_complementary` for each tau.

    Parameters
    ----------
    dataset : str or flexlib.datasets.Dataset, optional
        The BROAD dataset (default ``"D_broad_imu"``).
    taus : sequence of float, optional
        Complementary-filter time constants (s), each >= 0.

    Returns
    -------
    pandas.DataFrame
        Columns ``trial, tilt, method, tau_s, rms_deg, p95_deg, max_deg, x_rotation_share`` (``tau_s`` NaN for
        the methods without one); one row per trial, tilt definition and method.
    """
    import pandas as pd

    taus = [float(t) for t in taus]
    for t in taus:
        complementary_alpha(t, 1.0)
    rows = []
    for trial, tr in broad_trials(dataset).items():
        m = tr.movement
        w = np.linalg.norm(tr.gyr[m], axis=1)
        share = float(np.sqrt(np.mean(tr.gyr[m, 0] ** 2) / np.mean(w ** 2)))
        up = reference_up(tr.quat)
        ref = inclination(up[:, 1], up[:, 2])
        th_a = inclination(tr.acc[:, 1], tr.acc[:, 2])

        def add(tilt, method, tau, err):
            rows.append(dict(trial=trial, tilt=tilt, method=method, tau_s=tau, **_stats(err, m),
                             x_rotation_share=share))

        add("planar", "D.5 accelerometer", np.nan, _wrap(th_a - ref))
        for tau in taus:
            add("planar", "D.6 complementary", tau,
                _wrap(complementary_filter(th_a, tr.gyr[:, 0], tr.dt, tau, wrap=True) - ref))
        th_k, _ = kalman_tilt(th_a, tr.gyr[:, 0], tr.dt, wrap=True, **kalman_noise_from_rest(tr))
        add("planar", "Kalman (angle + bias)", np.nan, _wrap(th_k - ref))
        add("full", "accelerometer", np.nan, angle_between(tr.acc, up))
        for tau in taus:
            add("full", "3-axis complementary", tau, angle_between(tilt_complementary(tr.acc, tr.gyr, tr.dt, tau), up))
    return pd.DataFrame(rows)


def broad_planar_estimates(trial: "BroadTrial", tau: float) -> dict:
    """Planar inclination of one BROAD trial by (D.5), (D.6) and the Kalman filter, with the reference.

    Beyond the thesis (the estimators of Sec. D.3.3 on real data; noise of :func:`kalman_noise_from_rest`).

    Parameters
    ----------
    trial : BroadTrial
        The recording.
    tau : float
        Complementary-filter time constant (s), >= 0.

    Returns
    -------
    dict
        ``t`` (s), ``reference``, ``accelerometer``, ``complementary``, ``kalman`` (rad, in (-pi, pi]),
        ``bias`` (Kalman gyro-bias estimate, rad/s) and ``movement`` (bool mask).
    """
    up = reference_up(trial.quat)
    th_a = inclination(trial.acc[:, 1], trial.acc[:, 2])
    th_k, b = kalman_tilt(th_a, trial.gyr[:, 0], trial.dt, wrap=True, **kalman_noise_from_rest(trial))
    return dict(t=trial.t, reference=inclination(up[:, 1], up[:, 2]), accelerometer=th_a,
                complementary=complementary_filter(th_a, trial.gyr[:, 0], trial.dt, tau, wrap=True),
                kalman=th_k, bias=b, movement=trial.movement)


def plot_tilt_vs_tau(df):
    """Figure: RMS tilt error vs tau on each BROAD trial, planar (D.5/D.6/Kalman) and full tilt (Beyond the thesis).

    Parameters
    ----------
    df : pandas.DataFrame
        Output of :func:`broad_tilt_study`.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels; lines are (D.6) / the 3-axis filter over tau, dashed the accelerometer alone, dotted Kalman.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, tilt, filt, acc_name in ((axes[0], "planar", "D.6 complementary", "D.5 accelerometer"),
                                     (axes[1], "full", "3-axis complementary", "accelerometer")):
        for j, (trial, g) in enumerate(df[df.tilt == tilt].groupby("trial", sort=False)):
            color = f"C{j}"
            f = g[g.method == filt].sort_values("tau_s")
            ax.plot(f.tau_s, f.rms_deg, "o-", color=color, label=trial.split("_", 1)[1].replace("_", " "))
            ax.axhline(g[g.method == acc_name].rms_deg.item(), color=color, ls="--", lw=1)
            k = g[g.method == "Kalman (angle + bias)"]
            if len(k):
                ax.axhline(k.rms_deg.item(), color=color, ls=":", lw=1.5)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("time constant tau (s)")
        ax.set_title(f"{tilt} tilt: {filt}" + (" (dotted: Kalman)" if tilt == "planar" else ""))
    axes[0].set_ylabel("RMS tilt error over the movement phase (deg)")
    axes[0].legend(title="BROAD trial (dashed: accelerometer only)", fontsize=8)
    return fig


def plot_kalman_vs_complementary(trial: "BroadTrial", tau: float):
    """Figure: planar inclination of one BROAD trial, (D.5), (D.6) and Kalman against the optical reference.

    Beyond the thesis.

    Parameters
    ----------
    trial : BroadTrial
        The recording.
    tau : float
        Complementary-filter time constant (s), >= 0.

    Returns
    -------
    matplotlib.figure.Figure
        Top: angles (deg); bottom: absolute errors (deg), log scale.
    """
    import matplotlib.pyplot as plt

    e = broad_planar_estimates(trial, tau)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    a1.plot(e["t"], np.degrees(e["reference"]), "k", lw=2, label="optical reference")
    for key, label, c in (("accelerometer", "D.5 accelerometer", "C7"),
                          ("complementary", f"D.6, tau = {tau:g} s", "C0"),
                          ("kalman", "Kalman (angle + bias)", "C3")):
        a1.plot(e["t"], np.degrees(e[key]), color=c, lw=1, label=label)
        a2.plot(e["t"], np.degrees(np.abs(_wrap(e[key] - e["reference"]))), color=c, lw=0.8, label=label)
    a1.set_ylabel("inclination about IMU x (deg)")
    a1.legend(fontsize=8, ncol=2)
    a1.set_title(f"BROAD {trial.trial}; Kalman gyro-bias estimate at the end {np.degrees(e['bias'][-1]):.2f} deg/s")
    a2.set_yscale("log")
    a2.set_ylim(1e-3, 200)
    a2.set_xlabel("trial time (s)")
    a2.set_ylabel("|error| (deg)")
    return fig
