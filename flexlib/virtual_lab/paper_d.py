"""Virtual lab for Paper D: flexible truth arm + drives + cascade control + STIM300 IMUs + AT960 tracker.

Truth model (higher fidelity than the estimator's rigid-link assumption)
-----------------------------------------------------------------------
* The lab arm of Paper C (``fl.lab.three_link_arm(payload_kg)``, 2 kg payload assumed: the thesis does not state
  the payload of the Paper D experiments) as an assumed-modes model with **three modes per link**
  (``fl.amm.AssumedModesModel(arm, n_modes=3)``, modes frozen at the start configuration), integrated by the
  compiled RK4 kernel, torques held over each 1 ms PLC period.
* Drives and controller: :class:`flexlib.control.CascadeController` (Fig. D.3) at the PLC rate, current loops
  sub-stepped at 8 kHz inside it. The reflected rotor inertias ``N^2 J_m`` (J_m assumed in
  :func:`flexlib.lab.lab_drives`) act on the *joint coordinates*, ``M + diag(J_a, 0)`` in (C.61): the rotor spins
  at ``N q̇_i`` relative to link i-1, so its kinetic energy is ``J_m N^2 q̇_i^2 / 2`` to within the slow
  ``J_m`` share of the previous link's rotation. The plant is :func:`flexlib.control.loop.closed_loop` (compiled
  RK4, 2 sub-steps per 1 ms period: the highest mode, 531 Hz, needs ω h < 2.8). Lumping the rotors into the hubs
  instead (the earlier model) put 3.2 / 0.70 / 0.06 kg m^2 on the previous link's tip slope and the cascade went
  into a saturated limit cycle.
* IMU truth: specific force and angular rate of the sensor body attached at ``x = ℓ_i + r_x`` of link i with the
  perpendicular offset ``r_y`` (offsets ``r_{i,ia}`` of Sec. D.4), from the *flexible* kinematics (C.3)-(C.9)
  differentiated twice in closed form (complex-number planar kinematics; :func:`sensor_kinematics`), with the
  true q̈ from the model's dynamics. This is independent of the rigid recursion (D.7)-(D.11) the estimator uses.
* IMU errors (STIM300 datasheet, :func:`flexlib.lab.stim300`): white noise from the angular / velocity random walk,
  bias instability as a first-order Gauss-Markov process (correlation 100 s), accelerometer turn-on bias.
* AT960 tracker at 1 kHz on the reflector offset ``r_{3,3L}``; noise (15 um + 6 um/m) / 2 per axis (1 sigma).
* Motor encoders: 20 bit per motor revolution (assumption), velocity by encoder differences.

Datasets
--------
``D_inclination_sim`` (rigid links, Figs. D.8-D.19), ``D_static_compensation`` (closed loop with and without
compensation, Figs. D.20-D.25), ``D_joint3_move`` (Figs. D.26-D.30). See each ``metadata.json``.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from .. import lab
from flexlib.control import trajectory
from flexlib.control.cascade import CascadeController, DeflectionCompensator, design_cascade, encoder_quantise
from flexlib.control.loop import Step, closed_loop
from flexlib.models.amm import AssumedModesModel
from flexlib.workbook.datasets import write_csv, write_json

__all__ = ["sensor_kinematics", "SensorSuite", "ClosedLoopRun", "run_closed_loop",
           "truth_model", "quintic_reference", "overcompensation_grid", "reflector_rigid", "make_inclination_sim", "static_compensation", "generate"]

GENERATOR = "flexlib.virtual_lab.paper_d"
Q0_DEG = (90.0, -90.0, -45.0)
QF_DEG = (80.0, -45.0, -90.0)
J3_Q0_DEG = (90.0, -90.0, -90.0)   # joints 1, 2 held at the D.20 start (assumption; the thesis does not say)
J3_QF_DEG = (90.0, -90.0, 0.0)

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


def truth_model(payload_kg: float = 2.0, q_r0_deg=Q0_DEG, n_modes: int = 3):
    """The truth arm: assumed-modes model with ``n_modes`` modes per link, modes frozen at ``q_r0_deg``.

    Paper C's lab arm (Tables C.1-C.3) with the drives' reflected rotor inertias ``N^2 J_m`` on the joint
    coordinates (``armature=`` :func:`flexlib.lab.joint_armature`, on the diagonal of M in (C.61)), not on the hubs,
    which turn with the previous link's tip slope.

    Parameters
    ----------
    payload_kg : float
        Payload mass (kg, >= 0; 2 kg assumed for Paper D).
    q_r0_deg : sequence of 3 float
        Configuration at which the clamped-mass modes are computed, deg.
    n_modes : int
        Modes per link (>= 3 for the Paper D truth).

    Returns
    -------
    AssumedModesModel
    """
    arm = lab.three_link_arm(payload_kg)
    return AssumedModesModel(arm, n_modes=n_modes, q_r0=np.deg2rad(q_r0_deg), armature=lab.joint_armature(arm))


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
    """

    model: object
    n_samples: int
    Ts: float
    seed: int
    noise: bool = True

    def __post_init__(self):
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
        s = 1.0 if self.noise else 0.0
        self.acc_white = s * imu.accel_vrw_m_s_sqrt_s / np.sqrt(self.Ts) * rng.standard_normal((K, n, 3))
        self.gyr_white = s * imu.gyro_arw_rad_sqrt_s / np.sqrt(self.Ts) * rng.standard_normal((K, n, 3))
        self.acc_bias = s * (imu.accel_bias_repeatability_m_s2 * rng.standard_normal((n, 3))
                             + _gauss_markov(rng, K, (n, 3), imu.accel_bias_instability_m_s2,
                                             imu.bias_correlation_s, self.Ts))
        self.gyr_bias = s * _gauss_markov(rng, K, (n, 3), imu.gyro_bias_instability_rad_s, imu.bias_correlation_s,
                                          self.Ts)
        self.trk_white = s * rng.standard_normal((K, 2))
        self.gear = np.asarray(m.arm.gear_ratio, float)
        self._enc_res = 2 * np.pi / (self.gear * 2.0**drv.encoder_bits)      # as flexlib.control.encoder_quantise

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

    def read(self, k, F, G, PL, q_r):
        """Sensor readings of sample ``k`` in the frames of (D.11), with the STIM300/AT960 errors (Sec. D.4).

        Parameters
        ----------
        k : int
            Sample index (selects the pre-drawn noise).
        F : ndarray (n, 2)
            True specific force [along, across] each link, m/s^2.
        G : ndarray (n,)
            True angular rates, rad/s.
        PL : ndarray (2,)
            True reflector position, m.
        q_r : ndarray (n,)
            True joint angles, rad.

        Returns
        -------
        dict
            ``q`` (encoder), ``imu_accel`` (n, 3), ``imu_gyro`` (n, 3), ``tracker`` (2,).
        """
        n = self.model.n_links
        acc = np.zeros((n, 3))
        acc[:, 1], acc[:, 2] = F[:, 0], F[:, 1]           # accelerometer frame of (D.11): y along, z across
        gyr = np.zeros((n, 3))
        gyr[:, 0] = G                                       # x axis = link z axis (out of the plane)
        acc += self.acc_white[k] + self.acc_bias[k]
        gyr += self.gyr_white[k] + self.gyr_bias[k]
        d = np.hypot(*(PL - np.asarray(self.tracker.position_m)))
        sig = 0.5 * (self.tracker.mpe_const_m + self.tracker.mpe_per_m * d)
        return {"q": np.round(q_r / self._enc_res) * self._enc_res, "imu_accel": acc,           # encoder_quantise
                "imu_gyro": gyr, "tracker": PL + sig * self.trk_white[k]}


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


@dataclass
class ClosedLoopRun:
    """Record of a closed-loop run at the PLC rate (one row per sample). Beyond the thesis.

    Attributes
    ----------
    t : ndarray (K,)
        Sample times, s.
    y : ndarray (K, 2N)
        Truth states.
    qdd : ndarray (K, N)
        Truth accelerations.
    tau : ndarray (K, n)
        Joint torques held from each sample, N m.
    q_enc : ndarray (K, n)
        Encoder readings, rad.
    imu_accel, imu_gyro : ndarray (K, n, 3)
        IMU readings (frames of (D.11)), m/s^2 and rad/s.
    tracker, reflector : ndarray (K, 2)
        Tracker reading and true reflector position, m.
    imu_true_f : ndarray (K, n, 2)
        True specific force [along, across], m/s^2.
    q_cmd, dq_hat : ndarray (K, n)
        Commanded position and deflection estimate of the controller, rad.
    wall_s : float
        Wall-clock seconds of the sampled loop (benchmarks only; never written to data).
    """

    t: np.ndarray
    y: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    q_enc: np.ndarray
    imu_accel: np.ndarray
    imu_gyro: np.ndarray
    tracker: np.ndarray
    reflector: np.ndarray
    imu_true_f: np.ndarray
    q_cmd: np.ndarray
    dq_hat: np.ndarray
    wall_s: float = float("nan")


def run_closed_loop(model, controller, t_end: float, y0, *, Ts: float = 1e-3, substeps: int = 2, sensors=None,
                    tau0=None) -> ClosedLoopRun:
    """Truth arm + sensors + controller at the PLC rate on the benchmark plant (armature on the joints).

    The plant is :func:`flexlib.control.loop.closed_loop`: the assumed-modes model (C.61) with
    ``M + diag(J_a, 0)``, ``J_a = N^2 J_m`` (the model's ``armature``, :func:`flexlib.lab.joint_armature`; rotor inertias assumed in
    :func:`flexlib.lab.lab_drives`), compiled RK4, torque held over each period and clipped nowhere (the cascade
    limits its currents itself). Its ``measure`` step is the sensor suite: encoders, IMUs, tracker from the truth
    kinematics, with the acceleration taken as the mean over the last period, ``(q̇_k - q̇_{k-1}) / Ts`` (exact for
    the integrated state; zero at the first sample, which starts at rest; it lags the instantaneous q̈ by half a
    period, like the sensor's own averaging); the encoder velocity is the difference of two readings. Beyond the
    thesis.

    Parameters
    ----------
    model : AssumedModesModel
        Truth model (numba backend), e.g. :func:`truth_model`.
    controller : callable
        ``controller(t, measurement) -> tau`` (n,), e.g. :class:`flexlib.control.CascadeController`.
    t_end : float
        Duration, s (whole number of periods).
    y0 : array_like (2N,)
        Initial state.
    Ts : float
        PLC period, s.
    substeps : int
        RK4 steps per period.
    sensors : SensorSuite, optional
        Default: noisy sensors with seed 0.
    tau0 : array_like (n,), optional
        Unused (kept for callers of the earlier runner; the first sample starts at rest).

    Returns
    -------
    ClosedLoopRun
    """
    K = int(round(t_end / Ts)) + 1
    n, N = model.n_links, model.N
    if sensors is None:
        sensors = SensorSuite(model, K, Ts, seed=0)
    if sensors.n_samples < K:
        raise ValueError(f"sensors.n_samples ({sensors.n_samples}) must cover the {K} samples of the run")
    sensors.reset()
    compiled = getattr(controller, "compiled_ready", False)
    rec_q = np.full((K, n), np.nan)
    rec_dq = np.zeros((K, n))
    ctrl = controller
    if not compiled:                     # a Python controller: keep what it reports in ``last``
        def ctrl(t, meas):
            tau = np.asarray(controller(t, meas), float)
            last = getattr(controller, "last", {})
            k = int(round(t / Ts))
            rec_q[k] = last.get("q_cmd", np.full(n, np.nan))
            rec_dq[k] = last.get("dq_hat", np.zeros(n))
            return tau
        ctrl.__qualname__ = getattr(controller, "__qualname__", None) or type(controller).__name__
    res = closed_loop(model, ctrl, t_end, y0, Ts=Ts, sensor=sensors, substeps=substeps)
    meas, slog = res.info["meas"], res.info["sensor_log"]
    if compiled:
        clog = res.info["controller_log"]
        rec_q, rec_dq = clog[:, :n], clog[:, n:2 * n]
    y = np.hstack([res.q, res.qd])
    return ClosedLoopRun(t=res.t, y=y, qdd=slog[:, :N], tau=res.info["tau"], q_enc=meas[:, :n],
                         imu_accel=meas[:, 2 * n:5 * n].reshape(K, n, 3), imu_gyro=meas[:, 5 * n:8 * n].reshape(K, n, 3),
                         tracker=meas[:, 8 * n:8 * n + 2], reflector=slog[:, N:N + 2],
                         imu_true_f=slog[:, N + 2:].reshape(K, n, 2), q_cmd=rec_q, dq_hat=rec_dq, wall_s=res.wall_s)


def quintic_reference(q0_deg, qf_deg, t_f: float, t_start: float = 0.0, *, t_end=None, Ts=None):
    """Reference ``r(t) -> (q_d, qd_d, qdd_d)`` of the rest-to-rest quintic, Eq. (D.3), starting at ``t_start``.

    Parameters
    ----------
    q0_deg, qf_deg : sequence of float
        Start and end joint angles, deg.
    t_f : float
        Duration of the move, s.
    t_start : float
        Start time of the move, s (the reference holds q0 before).
    t_end, Ts : float, optional
        If both are given the reference is tabulated on ``k Ts`` (k = 0 .. t_end / Ts) and looked up there
        (times off the grid are evaluated directly): one vectorised evaluation instead of one per PLC sample.

    Returns
    -------
    callable
    """
    q0, qf = np.deg2rad(q0_deg), np.deg2rad(qf_deg)
    table = None
    if t_end is not None and Ts is not None:
        tg = np.arange(int(round(t_end / Ts)) + 1) * Ts
        table = trajectory.quintic(q0, qf, t_f, tg - t_start)

    def ref(t):
        if table is not None:
            k = int(round(t / Ts))
            if 0 <= k < table[0].shape[0] and abs(k * Ts - t) < 1e-9:
                return table[0][k], table[1][k], table[2][k]
        q, qd, qdd = trajectory.quintic(q0, qf, t_f, np.array([t - t_start]))
        return q[0], qd[0], qdd[0]

    return ref


# --------------------------------------------------------------------------------------------- datasets
def make_inclination_sim(seed: int, Ts: float = 1e-3):
    """Rigid-link move of Figs. D.8-D.19: the IMU readings from the truth kinematics with zero deflection.

    Parameters
    ----------
    seed : int
        Noise seed.
    Ts : float
        Sample period, s.

    Returns
    -------
    dict of column name -> array (CSV columns with units in the names)
    """
    model = truth_model(2.0)
    n, nf = model.n_links, model.n_modes
    t = np.arange(int(round(1.0 / Ts)) + 1) * Ts
    q, qd, qdd = trajectory.quintic(np.deg2rad(Q0_DEG), np.deg2rad(QF_DEG), 1.0, t)
    Z = np.zeros((t.size, n * nf))
    sens = SensorSuite(model, t.size, Ts, seed)
    F, G, _, _ = sens.kinematics(np.hstack([q, Z]), np.hstack([qd, Z]), np.hstack([qdd, Z]))
    F0, _, _, _ = SensorSuite(model, 1, Ts, seed, noise=False).kinematics(
        np.hstack([q, Z]), np.hstack([qd, Z]), np.hstack([qdd, Z]))
    cols = {"t_s": t}
    for i in range(n):
        cols[f"q{i + 1}_rad"], cols[f"qd{i + 1}_rad_s"], cols[f"qdd{i + 1}_rad_s2"] = q[:, i], qd[:, i], qdd[:, i]
    # zero-gravity readings of the same motion (the joint-induced part, Figs. D.14-D.16), truth kinematics
    model0 = truth_model(2.0)
    model0.gravity_vector = np.zeros(2)
    Fz, _, _, _ = SensorSuite(model0, 1, Ts, seed, noise=False).kinematics(
        np.hstack([q, Z]), np.hstack([qd, Z]), np.hstack([qdd, Z]))
    for i in range(n):
        acc = np.zeros((t.size, 3))
        acc[:, 1], acc[:, 2] = F[:, i, 0], F[:, i, 1]
        acc += sens.acc_white[:, i] + sens.acc_bias[:, i]
        for a, ax in enumerate("xyz"):
            cols[f"imu{i + 1}_a{ax}_m_s2"] = acc[:, a]
        cols[f"imu{i + 1}_gx_rad_s"] = G[:, i] + sens.gyr_white[:, i, 0] + sens.gyr_bias[:, i, 0]
        cols[f"imu{i + 1}_true_ay_m_s2"], cols[f"imu{i + 1}_true_az_m_s2"] = F0[:, i, 0], F0[:, i, 1]
        cols[f"imu{i + 1}_true0g_ay_m_s2"], cols[f"imu{i + 1}_true0g_az_m_s2"] = Fz[:, i, 0], Fz[:, i, 1]
    return cols


def _closed_loop_case(*, q0_deg, qf_deg, t_f, t_pre, t_post, compensate, seed, Ts=1e-3, payload_kg=2.0,
                      tau=0.5, cutoff_hz=0.1, noise=True):
    """One closed-loop run (pre-hold, move, post-hold); returns the model, the run, the reference."""
    model = truth_model(payload_kg, q_r0_deg=q0_deg)
    arm = lab.three_link_arm(payload_kg)          # the controller's arm: rotors come from the drive data
    q_eq = np.concatenate([np.deg2rad(q0_deg), model.static_equilibrium(np.deg2rad(q0_deg))])
    tau_hold = model.gravity(q_eq)[: model.n_links]
    y0 = np.concatenate([q_eq, np.zeros(model.N)])
    t_end = t_pre + t_f + t_post
    ref = quintic_reference(q0_deg, qf_deg, t_f, t_start=t_pre, t_end=t_end, Ts=Ts)
    comp = None
    if compensate:
        comp = DeflectionCompensator(arm.length, lab.IMU_OFFSETS_M, Ts=Ts, tau=tau, cutoff_hz=cutoff_hz)
        comp.precompute(ref, t_end)
    gains = _gains(arm, Ts)
    ctrl = CascadeController(arm, ref, gains=gains, Ts=Ts, compensation=comp, tau_hold=tau_hold,
                             quantise=False, t_end=t_end)      # the SensorSuite's encoders quantise already
    sens = SensorSuite(model, int(round(t_end / Ts)) + 1, Ts, seed, noise=noise)
    run = run_closed_loop(model, ctrl, t_end, y0, Ts=Ts, sensors=sens, tau0=tau_hold)
    return model, run, ref, sens


_GAINS: dict = {}
CL_T_PRE, CL_T_F, CL_T_POST, CL_DECIM = 0.5, 5.0, 4.5, 10


def _gains(arm, Ts):
    key = (arm, Ts)
    if key not in _GAINS:
        _GAINS[key] = design_cascade(arm, Ts=Ts)
    return _GAINS[key]


def _truth_columns(model, run, sens, ref, decim):
    n = model.n_links
    idx = np.arange(0, run.t.size, decim)
    cols = {"t_s": run.t[idx]}
    R = np.array([ref(t)[0] for t in run.t[idx]])
    wq = run.y[idx, : model.N]
    for i in range(n):
        cols[f"q{i + 1}_ref_rad"] = R[:, i]
        cols[f"q{i + 1}_enc_rad"] = run.q_enc[idx, i]
        cols[f"q{i + 1}_cmd_rad"] = run.q_cmd[idx, i]
        cols[f"dq{i + 1}_hat_rad"] = run.dq_hat[idx, i]
        cols[f"tau{i + 1}_Nm"] = run.tau[idx, i]
    cols["tracker_x_m"], cols["tracker_y_m"] = run.tracker[idx, 0], run.tracker[idx, 1]
    cols["reflector_true_x_m"], cols["reflector_true_y_m"] = run.reflector[idx, 0], run.reflector[idx, 1]
    s_a, s_e, w_e = _truth_slopes(model, sens, wq)
    for i in range(n):
        cols[f"q{i + 1}_true_rad"] = wq[:, i]
        cols[f"slope{i + 1}_imu_true_rad"], cols[f"slope{i + 1}_tip_true_rad"] = s_a[:, i], s_e[:, i]
        cols[f"w{i + 1}_tip_true_m"] = w_e[:, i]
    # reflector from rigid forward kinematics at the reference joint angles (what D.22-D.25 compare against)
    x_ref, y_ref = reflector_rigid(model.arm.length, R)
    cols["reflector_ref_x_m"], cols["reflector_ref_y_m"] = x_ref, y_ref
    return cols, wq, idx


def reflector_rigid(lengths, q):
    """Reflector position of the rigid arm (DH of Table D.1, offset r_{3,3L} of Sec. D.4), shape (K,) twice.

    Parameters
    ----------
    lengths : sequence of float (3,)
        Link lengths, m.
    q : array_like (K, 3)
        Joint angles, rad.

    Returns
    -------
    (x, y) : ndarrays (K,), m
    """
    q = np.atleast_2d(q)
    a = np.cumsum(q, axis=1)
    p = np.sum(np.asarray(lengths)[None, :] * np.exp(1j * a), axis=1)
    off = np.asarray(lab.REFLECTOR_OFFSET_M)
    p = p + np.exp(1j * a[:, -1]) * (off[0] + 1j * off[1])
    return p.real, p.imag


def _truth_slopes(model, sens, q):
    """True slopes w'_i at the IMU points, tip slopes w'_ie and tip deflections w_ie (K, n) each."""
    n, nf = model.n_links, model.n_modes
    qf = q[:, n:].reshape(-1, n, nf)
    return (np.einsum("kij,ij->ki", qf, sens.dphi_a), np.einsum("kij,ij->ki", qf, sens.dphi_e),
            np.einsum("kij,ij->ki", qf, sens.phi_e))


def static_compensation(model, q_d, *, iters: int = 30, tol: float = 1e-12):
    """Static end state of the compensation loop on the truth arm: ``q = q_d - Δq(q)`` at equilibrium (Sec. D.3.3).

    At rest the IMU inclination is the absolute angle of the deflected link at the sensor, so (D.4) returns the
    slope of each link at its IMU, ``w'_i(x_a)``, relative to the previous IMU's slope. The compensation of
    Fig. D.3 settles where the joint angles equal the reference minus that estimate; the fixed point is found by
    iteration (each step a static equilibrium of the flexible arm). Beyond the thesis (the steady state that
    Figs. D.22-D.25 approach).

    Parameters
    ----------
    model : AssumedModesModel
        Truth model.
    q_d : array_like (n,)
        Reference joint angles, rad.
    iters : int
        Maximum fixed-point iterations.
    tol : float
        Convergence on the joint angles, rad.

    Returns
    -------
    dict
        ``q_r`` compensated joint angles, ``dq`` the estimate Δq (rad), ``q_f`` modal coordinates, and the
        uncompensated ``q_f0``.
    """
    n = model.n_links
    q_d = np.asarray(q_d, float)
    sens = SensorSuite(model, 1, 1e-3, 0, noise=False)
    qf0 = model.static_equilibrium(q_d)

    def estimate(qr, qf):
        s = np.einsum("ij,ij->i", qf.reshape(n, -1), sens.dphi_a)
        e = np.einsum("ij,ij->i", qf.reshape(n, -1), sens.dphi_e)
        theta = np.cumsum(qr) + np.concatenate([[0.0], np.cumsum(e)[:-1]]) + s     # inclination at each IMU
        return theta - (qr + np.concatenate([[0.0], theta[:-1]]))                   # (D.4)

    qr, qf = q_d.copy(), qf0
    for _ in range(iters):
        dq = estimate(qr, qf)
        new = q_d - dq
        if np.max(np.abs(new - qr)) < tol:
            qr = new
            break
        qr = new
        qf = model.static_equilibrium(qr)
    return {"q_r": qr, "dq": estimate(qr, qf), "q_f": qf, "q_f0": qf0}


OVERCOMP_PAYLOADS_KG = (0.0, 2.0, 4.0)
OVERCOMP_CONFIGS_DEG = ((90.0, -90.0, -45.0), (80.0, -45.0, -90.0), (60.0, -30.0, 30.0), (120.0, -60.0, -60.0))


def overcompensation_grid(payloads_kg=OVERCOMP_PAYLOADS_KG, configs_deg=OVERCOMP_CONFIGS_DEG) -> list[dict]:
    """Static reflector error without and with compensation over configurations and payloads (Sec. D.3.3).

    For each payload and configuration: the truth arm's static equilibrium at q_d (uncompensated) and the fixed
    point of the compensation loop (:func:`static_compensation`), the true reflector minus the rigid forward
    kinematics at q_d, the compensation Δq (D.4) and the tip-slope to chord-angle ratio w'_ie / (w_ie / ℓ_i)
    that makes the compensation overshoot. Beyond the thesis (the thesis shows one configuration).

    Parameters
    ----------
    payloads_kg : sequence of float
        Payload masses, kg.
    configs_deg : sequence of 3-sequences
        Joint configurations q_d, deg.

    Returns
    -------
    list of dict
        One row per (payload, configuration): ``payload_kg``, ``q_deg``, ``err_uncomp_m`` and ``err_comp_m``
        (x, y), ``dq_rad`` (n,), ``slope_ratio`` (n,).
    """
    rows = []
    for p in payloads_kg:
        for q in configs_deg:
            m = truth_model(float(p), q_r0_deg=q)
            qd = np.deg2rad(q)
            r = static_compensation(m, qd)
            s = SensorSuite(m, 1, 1e-3, 0, noise=False)
            xr, yr = reflector_rigid(m.arm.length, qd[None])
            errs = []
            for qr, qf in ((qd, r["q_f0"]), (r["q_r"], r["q_f"])):
                y = np.concatenate([qr, qf])
                Z = np.zeros(m.N)
                PL = s.kinematics(y[None], Z[None], Z[None])[3][0]
                errs.append([float(PL[0] - xr[0]), float(PL[1] - yr[0])])
            _, se, we = _truth_slopes(m, s, np.concatenate([r["q_r"], r["q_f"]])[None])
            rows.append({"payload_kg": float(p), "q_deg": [float(x) for x in q], "err_uncomp_m": errs[0],
                         "err_comp_m": errs[1], "dq_rad": [float(x) for x in r["dq"]],
                         "slope_ratio": [float(x) for x in se[0] / (we[0] / np.asarray(m.arm.length))]})
    return rows


def generate(data_root: Path, seed: int) -> list[str]:
    """Write the three Paper D datasets under ``data_root`` (seeded, bit-for-bit repeatable).

    Parameters
    ----------
    data_root : Path
        The data folder.
    seed : int
        Base seed.

    Returns
    -------
    list of str
        The dataset names written.
    """
    data_root = Path(data_root)
    written = []
    common = {"generator": GENERATOR, "seed": seed, "licence": "CC BY 4.0 (synthetic, this workbook)",
              "synthetic": True, "imu": lab.stim300().__dict__, "tracker": lab.at960().__dict__,
              "drives": lab.lab_drives().__dict__, "imu_offsets_m": lab.IMU_OFFSETS_M,
              "reflector_offset_m": lab.REFLECTOR_OFFSET_M}
    # ---- D_inclination_sim
    d = data_root / "D_inclination_sim"
    d.mkdir(parents=True, exist_ok=True)
    write_csv(d / "readings.csv", make_inclination_sim(seed))
    write_json(d / "metadata.json", {**common, "description": (
        "Rigid-link move q0=[90,-90,-45] deg -> qf=[80,-45,-90] deg in 1 s (quintic D.3), IMU readings at 1 kHz "
        "from the truth kinematics with zero deflection (complex planar kinematics, not the recursion D.7-D.11): "
        "noisy accelerometer (3 axes, D.11 frame) and gyro x per IMU, plus the noise-free readings with gravity "
        "and with zero gravity."), "tuned_to": "Figs. D.8-D.19 (motion of Sec. D.4); nothing fitted",
        "figures": "D.8-D.19"})
    write_json(d / "truth.json", {"q0_deg": Q0_DEG, "qf_deg": QF_DEG, "t_f_s": 1.0, "rigid": True})
    written.append(d.name)
    # ---- D_static_compensation: the closed-loop 5 s move (Figs. D.20-D.25) and the static end states
    d = data_root / "D_static_compensation"
    d.mkdir(parents=True, exist_ok=True)
    truth = {"payload_kg": 2.0, "n_modes": 3, "q0_deg": Q0_DEG, "qf_deg": QF_DEG, "states": {}}
    Ts, K = 1e-3, 2001
    for tag, qdeg in (("q0", Q0_DEG), ("qf", QF_DEG)):
        model = truth_model(2.0, q_r0_deg=qdeg)
        sens = SensorSuite(model, K, Ts, seed + (1 if tag == "qf" else 0))
        qd_ = np.deg2rad(qdeg)
        res = static_compensation(model, qd_)
        st = {}
        for case, qr, qf in (("uncompensated", qd_, res["q_f0"]), ("compensated", res["q_r"], res["q_f"])):
            q = np.concatenate([qr, qf])
            Z = np.zeros(model.N)
            F, G, P, PL = sens.kinematics(q[None], Z[None], Z[None])
            s_a, s_e, w_e = _truth_slopes(model, sens, q[None])
            st[case] = {"q_r_rad": qr, "reflector_m": PL[0], "slope_imu_rad": s_a[0], "slope_tip_rad": s_e[0],
                        "w_tip_m": w_e[0]}
            if case == "uncompensated":
                imu = {"t_s": np.arange(K) * Ts}
                enc = sens.read(0, F[0], G[0], PL[0], qr)["q"]
                for i in range(model.n_links):
                    imu[f"q{i + 1}_enc_rad"] = np.full(K, enc[i])
                    acc = np.zeros((K, 3))
                    acc[:, 1], acc[:, 2] = F[0, i, 0], F[0, i, 1]
                    acc += sens.acc_white[:, i] + sens.acc_bias[:, i]
                    for a_, ax in enumerate("xyz"):
                        imu[f"imu{i + 1}_a{ax}_m_s2"] = acc[:, a_]
                    imu[f"imu{i + 1}_gx_rad_s"] = G[0, i] + sens.gyr_white[:, i, 0] + sens.gyr_bias[:, i, 0]
                write_csv(d / f"rest_{tag}_imu_1khz.csv", imu, fmt="%.8g")
        xr, yr = reflector_rigid(model.arm.length, qd_[None])
        st["reflector_reference_m"] = (float(xr[0]), float(yr[0]))
        st["dq_estimate_rad"] = res["dq"]
        truth["states"][tag] = st
    cl = {"t_pre_s": CL_T_PRE, "t_f_s": CL_T_F, "t_post_s": CL_T_POST, "Ts_s": 1e-3, "decimation": CL_DECIM,
          "substeps": 2, "tau_s": 0.5, "cutoff_hz": 0.1,
          "armature_kg_m2": [float(j) for j in lab.joint_armature(lab.three_link_arm(2.0))]}
    for j, case in enumerate(("uncompensated", "compensated")):
        model, run, ref, sens = _closed_loop_case(q0_deg=Q0_DEG, qf_deg=QF_DEG, t_f=CL_T_F, t_pre=CL_T_PRE,
                                                  t_post=CL_T_POST, compensate=case == "compensated",
                                                  seed=seed + 10 + j)
        cols, _, _ = _truth_columns(model, run, sens, ref, CL_DECIM)
        write_csv(d / f"closed_loop_{case}_100hz.csv", cols, fmt="%.9g")
        R = np.array([ref(t)[0] for t in run.t])
        xr, yr = reflector_rigid(model.arm.length, R)
        e = np.hypot(run.reflector[:, 0] - xr, run.reflector[:, 1] - yr)
        cl[case] = {"reflector_error_end_m": float(e[-1]), "reflector_error_max_m": float(e.max()),
                    "joint_error_max_rad": np.abs(run.y[:, :3] - R).max(axis=0).tolist(),
                    "tau_max_Nm": np.abs(run.tau).max(axis=0).tolist()}
    truth["closed_loop"] = cl
    truth["overcompensation_grid"] = overcompensation_grid()
    write_json(d / "metadata.json", {**common, "description": (
        "Closed-loop 5 s move q0=[90,-90,-45] -> qf=[80,-45,-90] deg (quintic D.3, after a 0.5 s hold, then a "
        "4.5 s hold) on the flexible truth arm (3 modes/link, 2 kg payload, reflected rotor inertias N^2 J_m on "
        "the joint coordinates as armature; J_m ASSUMED in flexlib.lab.lab_drives) with the cascade of Fig. D.3 "
        "at 1 kHz (flexlib.control.design_cascade), STIM300-class IMUs, AT960-class tracker and 20-bit motor "
        "encoders, without and with static deflection compensation (tau = 0.5 s, low-pass 0.1 Hz): "
        "closed_loop_{uncompensated,compensated}_100hz.csv, simulated at 1 kHz and stored DECIMATED to 100 Hz "
        "(every 10th sample; reference, encoder, commanded and true joint angles, deflection estimate, torques, "
        "tracker reading and true reflector, rigid-FK reflector at the reference, true slopes and tip deflections). "
        "Plus the "
        "static end states of the static deflection compensation on the flexible truth arm (3 modes/link, 2 kg "
        "payload) at q0=[90,-90,-45] and qf=[80,-45,-90] deg: 2 s of noisy IMU and "
        "encoder readings at rest (1 kHz) in the uncompensated equilibrium (rest_*_imu_1khz.csv), and in truth.json "
        "the true reflector, slopes and tip deflections without and with compensation (fixed point q = q_d - dq "
        "of Fig. D.3 with dq from (D.4) on the true inclinations); truth.json 'overcompensation_grid': the same static "
        "end states over payloads 0/2/4 kg and four configurations (overcompensation_grid)."),
        "tuned_to": "Sec. D.4 configurations; truth arm of Paper C (Tables C.1-C.3); nothing fitted to Paper D",
        "figures": "D.20-D.25"})
    write_json(d / "truth.json", truth)
    written.append(d.name)
    # ---- D_joint3_move

    d = data_root / "D_joint3_move"
    d.mkdir(parents=True, exist_ok=True)
    model = truth_model(2.0, q_r0_deg=J3_Q0_DEG)
    Ts = 1e-3
    t = np.arange(int(round(6.0 / Ts)) + 1) * Ts
    qr, qdr, qddr = trajectory.quintic(np.deg2rad(J3_Q0_DEG), np.deg2rad(J3_QF_DEG), 2.0, t - 1.0)
    sim = model.simulate_prescribed(t, qr, qdr, qddr, substeps=4)
    qdd = np.hstack([qddr, sim.info["qdd_f"]])
    sens = SensorSuite(model, t.size, Ts, seed + 2)
    F, G, P, PL = sens.kinematics(sim.q, sim.qd, qdd)
    cols = {"t_s": t}
    s_a, s_e, w_e = _truth_slopes(model, sens, sim.q)
    enc = encoder_quantise(qr, sens.gear, sens.drives.encoder_bits)
    for i in range(model.n_links):
        cols[f"q{i + 1}_ref_rad"], cols[f"qd{i + 1}_ref_rad_s"] = qr[:, i], qdr[:, i]
        cols[f"qdd{i + 1}_ref_rad_s2"] = qddr[:, i]
        cols[f"q{i + 1}_enc_rad"] = enc[:, i]
        acc = np.zeros((t.size, 3))
        acc[:, 1], acc[:, 2] = F[:, i, 0], F[:, i, 1]
        acc += sens.acc_white[:, i] + sens.acc_bias[:, i]
        for a_, ax in enumerate("xyz"):
            cols[f"imu{i + 1}_a{ax}_m_s2"] = acc[:, a_]
        cols[f"imu{i + 1}_gx_rad_s"] = G[:, i] + sens.gyr_white[:, i, 0] + sens.gyr_bias[:, i, 0]
        cols[f"slope{i + 1}_imu_true_rad"] = s_a[:, i]
    write_csv(d / "run_1khz.csv", cols, fmt="%.8g")
    write_json(d / "metadata.json", {**common, "description": (
        "Flexible truth arm (3 modes/link, 2 kg payload) with the joints following the quintic exactly (ideal "
        "servo, prescribed joint motion, Eq. (E.8); the closed-loop cascade is not used, see the Paper D report): "
        "joint 3 from -90 to 0 deg in 2 s after a 1 s hold, joints 1 and 2 held at 90 and -90 deg (assumption), "
        "3 s hold after. Noisy IMU, encoder and reference signals at 1 kHz, true slopes at the IMU points."),
        "tuned_to": "Figs. D.26-D.30 (motion of Sec. D.4); nothing fitted", "figures": "D.26-D.30"})
    write_json(d / "truth.json", {"q0_deg": J3_Q0_DEG, "qf_deg": J3_QF_DEG, "t_f_s": 2.0, "t_pre_s": 1.0,
                                  "t_post_s": 3.0, "payload_kg": 2.0, "n_modes": 3, "prescribed_joints": True})
    written.append(d.name)
    return written
