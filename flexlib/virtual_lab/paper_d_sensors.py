"""Paper D's virtual sensors: truth kinematics at the IMU and reflector points, STIM300 IMUs, AT960 tracker, encoders.

The truth is the flexible arm's kinematics (C.3)-(C.9) differentiated in closed form (:func:`sensor_kinematics`),
independent of the rigid recursion (D.7)-(D.11) the estimator uses; errors from the datasheets of
:func:`flexlib.lab.stim300` and :func:`flexlib.lab.at960` (module docstring of :mod:`flexlib.virtual_lab.paper_d`).
:class:`SensorSuite` is also a compiled sensor step of the one closed loop (:mod:`flexlib.control.loop`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .. import lab
from flexlib.control.loop import Step

__all__ = ["sensor_kinematics", "SensorSuite"]


@numba.njit(cache=True)
def _kin(Q, QD, QDD, n, nf, L, phi_a, dphi_a, phi_e, dphi_e, xa, ya, gx, gy, F, G, P):
    for k in range(Q.shape[0]):
        U, Ud, Udd = 1.0 + 0.0j, 0.0j, 0.0j
        r, rd, rdd = 0.0j, 0.0j, 0.0j
        for i in range(n):
            qi, qdi, qddi = Q[k, i], QD[k, i], QDD[k, i]
            e = np.cos(qi) + 1j * np.sin(qi)
            ed = 1j * qdi * e
            edd = (1j * qddi - qdi * qdi) * e
            W = U * e
            Wd = Ud * e + U * ed
            Wdd = Udd * e + 2.0 * Ud * ed + U * edd
            wa = 0.0
            wad = 0.0
            wadd = 0.0
            sa = 0.0
            sad = 0.0
            sadd = 0.0
            we = 0.0
            wed = 0.0
            wedd = 0.0
            se = 0.0
            sed = 0.0
            sedd = 0.0
            for j in range(nf):
                c = n + i * nf + j
                wa += phi_a[i, j] * Q[k, c]
                wad += phi_a[i, j] * QD[k, c]
                wadd += phi_a[i, j] * QDD[k, c]
                sa += dphi_a[i, j] * Q[k, c]
                sad += dphi_a[i, j] * QD[k, c]
                sadd += dphi_a[i, j] * QDD[k, c]
                we += phi_e[i, j] * Q[k, c]
                wed += phi_e[i, j] * QD[k, c]
                wedd += phi_e[i, j] * QDD[k, c]
                se += dphi_e[i, j] * Q[k, c]
                sed += dphi_e[i, j] * QD[k, c]
                sedd += dphi_e[i, j] * QDD[k, c]
            # body point: x_a along the link, y_a along the deflected cross-section (linearised, C.3)
            xi = (xa[i] - ya[i] * sa) + 1j * (wa + ya[i])
            xid = -ya[i] * sad + 1j * wad
            xidd = -ya[i] * sadd + 1j * wadd
            P[k, i, 0] = (r + W * xi).real
            P[k, i, 1] = (r + W * xi).imag
            pdd = rdd + Wdd * xi + 2.0 * Wd * xid + W * xidd
            O = W * (1.0 + 1j * sa)
            Od = Wd * (1.0 + 1j * sa) + W * (1j * sad)
            G[k, i] = (Od / O).imag
            u = O / abs(O)
            f = (u.real - 1j * u.imag) * (pdd - (gx + 1j * gy))
            F[k, i, 0] = f.real
            F[k, i, 1] = f.imag
            tip = L[i] + 1j * we
            r, rd, rdd = (r + W * tip, rd + Wd * tip + W * (1j * wed),
                          rdd + Wdd * tip + 2.0 * Wd * (1j * wed) + W * (1j * wedd))
            E = 1.0 + 1j * se
            Ed = 1j * sed
            Edd = 1j * sedd
            U, Ud, Udd = W * E, Wd * E + W * Ed, Wdd * E + 2.0 * Wd * Ed + W * Edd


def sensor_kinematics(q, qd, qdd, *, lengths, n_modes, phi_a, dphi_a, phi_e, dphi_e, x_a, y_a,
                      gravity=(0.0, -lab.GRAVITY)):
    """Specific force, angular rate and position of one body point per link of the flexible arm (truth sensors).

    The point sits at ``x_a`` along link i (from joint i) with the perpendicular offset ``y_a``; its frame turns
    with the local slope ``w'_i(x_a)``. Position from Eqs. (C.3)-(C.9) (the assumed-modes kinematics), velocity and
    acceleration by the product rule in complex form; the specific force ``R^T (p̈ - g)`` is expressed along /
    across the deflected link. Beyond the thesis (the truth that the rigid recursion (D.7)-(D.11) approximates).

    Parameters
    ----------
    q, qd, qdd : array_like (K, N)
        Generalised coordinates [q_r, q_f] of the assumed-modes model, their rates and accelerations.
    lengths : sequence (n,)
        Link lengths, m.
    n_modes : int
        Modes per link n_f.
    phi_a, dphi_a : array_like (n, n_f)
        Mode shapes φ_ij(x_a) and slopes φ'_ij(x_a) at the sensor points.
    phi_e, dphi_e : array_like (n, n_f)
        Tip values φ_ij(ℓ_i), φ'_ij(ℓ_i).
    x_a, y_a : sequence (n,)
        Sensor position along the link (m from joint i) and perpendicular offset (m).
    gravity : sequence of 2 float
        Gravity vector in the base frame, m/s^2 (thesis: [0, -9.81]).

    Returns
    -------
    (F, G, P) : ndarrays (K, n, 2), (K, n), (K, n, 2)
        Specific force [along link, across link] (m/s^2), angular rate (rad/s), position (m, base frame).
    """
    Q = np.ascontiguousarray(np.atleast_2d(q), float)
    QD = np.ascontiguousarray(np.atleast_2d(qd), float)
    QDD = np.ascontiguousarray(np.atleast_2d(qdd), float)
    if Q.shape != QD.shape or Q.shape != QDD.shape:
        raise ValueError(f"q, qd, qdd must have the same shape (K, N), got {Q.shape}, {QD.shape}, {QDD.shape}")
    n = len(lengths)
    if Q.shape[1] != n * (1 + n_modes):
        raise ValueError(f"q must have N = n (1 + n_modes) = {n * (1 + n_modes)} columns, got {Q.shape[1]}")
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(QD)) and np.all(np.isfinite(QDD))):
        raise ValueError("q, qd or qdd contains NaN or inf")
    K = Q.shape[0]
    F, G, P = np.empty((K, n, 2)), np.empty((K, n)), np.empty((K, n, 2))
    arr = lambda a: np.ascontiguousarray(a, float).reshape(n, n_modes) if n_modes else np.zeros((n, 0))  # noqa
    _kin(Q, QD, QDD, n, n_modes, np.asarray(lengths, float), arr(phi_a), arr(dphi_a), arr(phi_e),
                  arr(dphi_e), np.asarray(x_a, float), np.asarray(y_a, float), float(gravity[0]),
                  float(gravity[1]), F, G, P)
    return F, G, P


@dataclass
class SensorSuite:
    """Sensor models at the PLC rate: encoders, three IMUs, the laser tracker (all seeded).

    Parameters
    ----------
    model : AssumedModesModel
        Truth model (mode shapes at the sensor points are evaluated from its modes).
    n_samples : int
        Number of PLC samples to pre-draw noise for.
    Ts : float
        Sample period, s.
    seed : int
        Random seed.
    noise : bool
        Add the STIM300 / AT960 errors (False: ideal sensors).
    noise_scale : float
        Factor on the IMU errors (white noise and biases; default 1). Beyond the thesis.
    """

    model: object
    n_samples: int
    Ts: float
    seed: int
    noise: bool = True
    noise_scale: float = 1.0

    def __post_init__(self):
        if not (np.isfinite(self.noise_scale) and self.noise_scale >= 0):
            raise ValueError(f"noise_scale must be a finite factor >= 0, got {self.noise_scale!r}")
        m = self.model
        n, nf = m.n_links, m.n_modes
        L = np.asarray(m.arm.length, float)
        off = np.asarray(lab.IMU_OFFSETS_M)
        refl = np.asarray(lab.REFLECTOR_OFFSET_M)
        self.x_a, self.y_a = L + off[:, 0], off[:, 1]
        self.phi_a = np.array([md.phi(self.x_a[i])[:nf, 0] for i, md in enumerate(m.modes)])
        self.dphi_a = np.array([md.dphi(self.x_a[i])[:nf, 0] for i, md in enumerate(m.modes)])
        self.phi_e = np.array([md.phi_e[:nf] for md in m.modes])
        self.dphi_e = np.array([md.dphi_e[:nf] for md in m.modes])
        # reflector: a body point on the last link (same kinematics, other offset)
        self.x_L, self.y_L = L[-1] + refl[0], refl[1]
        md = m.modes[-1]
        self.phi_L, self.dphi_L = md.phi(self.x_L)[:nf, 0], md.dphi(self.x_L)[:nf, 0]
        self.L = L
        imu, trk, drv = lab.stim300(), lab.at960(), lab.lab_drives()
        self.imu, self.tracker, self.drives = imu, trk, drv
        rng = np.random.default_rng(self.seed)
        K = self.n_samples
        s = float(self.noise_scale) if self.noise else 0.0
        self.acc_white = s * imu.accel_vrw_m_s_sqrt_s / np.sqrt(self.Ts) * rng.standard_normal((K, n, 3))
        self.gyr_white = s * imu.gyro_arw_rad_sqrt_s / np.sqrt(self.Ts) * rng.standard_normal((K, n, 3))
        self.acc_bias = s * (imu.accel_bias_repeatability_m_s2 * rng.standard_normal((n, 3))
                             + _gauss_markov(rng, K, (n, 3), imu.accel_bias_instability_m_s2,
                                             imu.bias_correlation_s, self.Ts))
        self.gyr_bias = s * _gauss_markov(rng, K, (n, 3), imu.gyro_bias_instability_rad_s, imu.bias_correlation_s,
                                          self.Ts)
        self.trk_white = (1.0 if self.noise else 0.0) * rng.standard_normal((K, 2))
        self.gear = np.asarray(m.arm.gear_ratio, float)
        self._enc_res = lab.encoder_resolution(self.gear, drv.encoder_bits)

    @property
    def step(self) -> Step:
        """The compiled sensor step of :mod:`flexlib.control.loop` (built on first use, state reset by :meth:`reset`).

        Measurement row ``[q_enc (n), q̇_enc (n), imu_accel (3n), imu_gyro (3n), tracker (2)]``; log row
        ``[q̈ (N), reflector (2), true specific force (2n)]``.

        Returns
        -------
        Step
        """
        if getattr(self, "_step", None) is None:
            m = self.model
            n, N = m.n_links, m.N
            pa, da = self.phi_e.copy(), self.dphi_e.copy()
            pa[-1], da[-1] = self.phi_L, self.dphi_L
            xa, ya = self.L.copy(), np.zeros(n)
            xa[-1], ya[-1] = self.x_L, self.y_L
            g = m.gravity_vector
            c = np.ascontiguousarray
            trk = np.array([*self.tracker.position_m, self.tracker.mpe_const_m, self.tracker.mpe_per_m])
            scal = np.array([self.Ts, float(g[0]), float(g[1])])
            params = (c(self.L, dtype=float), c(self.phi_a), c(self.dphi_a), c(self.phi_e), c(self.dphi_e),
                      c(self.x_a, dtype=float), c(self.y_a, dtype=float), c(pa), c(da), xa, ya,
                      c(self.acc_white), c(self.acc_bias), c(self.gyr_white), c(self.gyr_bias), c(self.trk_white),
                      c(self._enc_res), trk, scal,
                      np.empty((1, n, 2)), np.empty((1, n)), np.empty((1, n, 2)), np.empty((1, n, 2)),
                      np.empty((1, n)), np.empty((1, n, 2)), np.empty((1, N)))
            self._step = Step(_suite_sense, params, np.zeros(N + n + 1), 8 * n + 2, N + 2 + 2 * n)
        return self._step

    @property
    def layout(self) -> tuple:
        """Names and lengths of the measurement row's parts (checked by the loop against the controller). Beyond the thesis.

        Returns
        -------
        tuple of (str, int)
        """
        n = self.model.n_links
        return (("q", n), ("qd", n), ("imu_accel", 3 * n), ("imu_gyro", 3 * n), ("tracker", 2))

    def reset(self) -> None:
        """Forget the previous sample (rates by differences restart at zero). Beyond the thesis.

        Returns
        -------
        None
        """
        self.step.state[:] = 0.0

    def unpack(self, row: np.ndarray) -> dict:
        """``q``, ``qd`` (encoders), ``imu_accel``, ``imu_gyro`` (n, 3), ``tracker`` (2,) from a measurement row. Beyond the thesis.

        Parameters
        ----------
        row : ndarray (8n + 2,)
            Measurement row of :attr:`step`.

        Returns
        -------
        dict
        """
        n = self.model.n_links
        return {"q": row[:n].copy(), "qd": row[n:2 * n].copy(), "imu_accel": row[2 * n:5 * n].reshape(n, 3).copy(),
                "imu_gyro": row[5 * n:8 * n].reshape(n, 3).copy(), "tracker": row[8 * n:8 * n + 2].copy()}

    def kinematics_one(self, q, qd, qdd):
        """:meth:`kinematics` for one state without input checks (the compiled sensor's kinematics). Beyond the thesis.

        Parameters
        ----------
        q, qd, qdd : ndarray (N,)
            Generalised coordinates, rates and accelerations.

        Returns
        -------
        (F, G, P, PL) : specific force (n, 2), rate (n,), IMU positions (n, 2), reflector position (2,)
        """
        P = self.step.params
        F, G, Pos, F2, G2, P2 = P[19:25]
        _suite_kin(np.ascontiguousarray(q, dtype=float).reshape(1, -1), np.ascontiguousarray(qd, dtype=float).reshape(1, -1),
                   np.ascontiguousarray(qdd, dtype=float).reshape(1, -1), P)
        return F[0].copy(), G[0].copy(), Pos[0].copy(), P2[0, -1].copy()

    def kinematics(self, Q, QD, QDD):
        """Truth IMU specific force, rate, positions and the reflector position (offsets of Sec. D.4).

        Parameters
        ----------
        Q, QD, QDD : array_like (K, N)
            Generalised coordinates, rates and accelerations of the assumed-modes model.

        Returns
        -------
        (F, G, P, PL) : (K, n, 2), (K, n), (K, n, 2), (K, 2)
            Specific force [along, across] (m/s^2), rate (rad/s), IMU positions (m), reflector position (m).
        """
        m = self.model
        F, G, P = sensor_kinematics(Q, QD, QDD, lengths=self.L, n_modes=m.n_modes, phi_a=self.phi_a,
                                    dphi_a=self.dphi_a, phi_e=self.phi_e, dphi_e=self.dphi_e, x_a=self.x_a,
                                    y_a=self.y_a, gravity=tuple(m.gravity_vector))
        n = m.n_links
        pa = np.tile(self.phi_e, (1, 1)).copy()
        pa[-1], da = self.phi_L, self.dphi_e.copy()
        da[-1] = self.dphi_L
        xa, ya = self.L.copy(), np.zeros(n)
        xa[-1], ya[-1] = self.x_L, self.y_L
        _, _, PL = sensor_kinematics(Q, QD, QDD, lengths=self.L, n_modes=m.n_modes, phi_a=pa, dphi_a=da,
                                     phi_e=self.phi_e, dphi_e=self.dphi_e, x_a=xa, y_a=ya,
                                     gravity=tuple(m.gravity_vector))
        return F, G, P, PL[:, -1]


@numba.njit(cache=True)
def _suite_kin(Q, QD, QDD, P):
    """Truth kinematics at the IMU points and at the reflector for one state (scratch arrays in P)."""
    L, phi_a, dphi_a, phi_e, dphi_e, x_a, y_a, pa, da, xa, ya = P[:11]
    scal = P[18]
    F, G, Pos, F2, G2, P2 = P[19:25]
    n, nf = L.size, phi_a.shape[1]
    _kin(Q, QD, QDD, n, nf, L, phi_a, dphi_a, phi_e, dphi_e, x_a, y_a, scal[1], scal[2], F, G, Pos)
    _kin(Q, QD, QDD, n, nf, L, pa, da, phi_e, dphi_e, xa, ya, scal[1], scal[2], F2, G2, P2)


@numba.njit(cache=True)
def _suite_sense(k, y, P, S, out, log):
    """One PLC sample of the sensor suite: encoders, IMUs (STIM300 errors), tracker (AT960 noise), from the truth.

    The acceleration is the mean over the last period ``(q̇_k - q̇_{k-1}) / Ts`` (zero at the first sample); the
    encoder velocity is the difference of two readings. State S = [q̇_{k-1} (N), q_enc,k-1 (n), started].
    """
    acc_w, acc_b, gyr_w, gyr_b, trk_w, res, trk = P[11:18]
    scal = P[18]
    F, G, Pos, F2, G2, P2, qdd = P[19:26]
    Ts = scal[0]
    N = y.size // 2
    n = res.size
    started = S[N + n] > 0.0
    for i in range(N):
        qdd[0, i] = (y[N + i] - S[i]) / Ts if started else 0.0
        S[i] = y[N + i]
    _suite_kin(y[:N].reshape(1, N), y[N:].reshape(1, N), qdd, P)
    for i in range(n):
        for a in range(3):
            f = 0.0 if a == 0 else F[0, i, a - 1]
            out[2 * n + 3 * i + a] = f + (acc_w[k, i, a] + acc_b[k, i, a])
            g = G[0, i] if a == 0 else 0.0
            out[5 * n + 3 * i + a] = g + (gyr_w[k, i, a] + gyr_b[k, i, a])
        qe = np.round(y[i] / res[i]) * res[i]                           # encoder_quantise
        out[i] = qe
        out[n + i] = (qe - S[N + i]) / Ts if started else 0.0
        S[N + i] = qe
        log[N + 2 + 2 * i] = F[0, i, 0]
        log[N + 2 + 2 * i + 1] = F[0, i, 1]
    px, py = P2[0, n - 1, 0], P2[0, n - 1, 1]
    d = np.hypot(px - trk[0], py - trk[1])
    sig = 0.5 * (trk[2] + trk[3] * d)
    out[8 * n] = px + sig * trk_w[k, 0]
    out[8 * n + 1] = py + sig * trk_w[k, 1]
    for i in range(N):
        log[i] = qdd[0, i]
    log[N] = px
    log[N + 1] = py
    S[N + n] = 1.0


@numba.njit(cache=True)
def _gm_recursion(a, w, x0, out):
    x = x0.copy()
    for k in range(w.shape[0]):
        x = a * x + w[k]
        out[k] = x


def _gauss_markov(rng, K, shape, sigma, tau_c, Ts):
    """First-order Gauss-Markov sequence with stationary std ``sigma`` and correlation time ``tau_c``."""
    a = np.exp(-Ts / tau_c)
    w = rng.standard_normal((K,) + shape) * sigma * np.sqrt(1 - a * a)
    out = np.empty((K,) + shape)
    _gm_recursion(a, w, sigma * rng.standard_normal(shape), out)
    return out
