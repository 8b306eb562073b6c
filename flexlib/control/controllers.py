"""Benchmark controllers behind one interface: ``reset()`` and ``ctrl(t, measurement) -> joint torques`` (n,).

Every factory takes a :class:`Design` (the controller's knowledge: the *design* model with two modes per link and
the nominal payload, the sampled reference, the sample period, the torque limits) and returns a controller. Gains
come from stated rules, the same for every task (never tuned per task):

``pd``
    Joint PD with rigid gravity feed-forward ``g_r(q_d)``; per joint ``K_p = J_max ω²``, ``K_d = 2 ζ J_max ω`` with
    the largest rigid link-side inertia J_max over the workspace (:func:`flexlib.control.joint_inertia_range`),
    ω = 2π · 1 Hz, ζ = 0.9 (rigid design: below the lowest clamped eigenfrequency, about 2 Hz, Table C.3).
``cascade``, ``cascade_comp``
    Paper D's P/PI/PI cascade (Fig. D.3, :class:`flexlib.control.CascadeController`, gains by
    :func:`flexlib.control.design_cascade`), without and with static deflection compensation at the position
    level (Eq. (D.4) from the measured link inclinations, low-passed).
``zv``, ``zvd``
    The PD above tracking a reference shaped by a ZV / ZVD input shaper (Singer & Seering) tuned to the first
    eigenfrequency of link 1 at the target configuration and payload, read from Paper C's lookup table
    (:class:`flexlib.modes.ModeTable`, Section C.3), and the modal damping ratio ζ of the arm.
``ct``
    Rigid computed torque ``M_rr(q)(q̈_d + K_p e + K_d ė) + c_r + g_r`` (Paper E's rigid model (E.1)-(E.3)), with
    ``K_p = ω²``, ``K_d = 2ζω``, ω = 2π · 1 Hz, ζ = 0.9.
``lqr``
    Discrete LQR on the flexible model linearised about the target equilibrium (``flexlib.amm.analysis.linearize``,
    python-control ``dlqr``), Bryson weights (joint error 0.01 rad, modal 5 mm, rates 0.1 rad/s and 0.05 m/s,
    torque the joint limit), on the filtered estimate of a scheduled steady-state Kalman filter
    (:func:`estimator_schedule`: the model linearised about its static equilibria every 0.25 s along the reference,
    the point nearest in time in force) from the encoders (q, q̇) and the link inclinations (an IMU-fused
    inclination per link as in Paper D): torque-disturbance 1 % of the limit, sensor noise 1e-5 rad, 1e-3 rad/s,
    1e-3 rad. The elastic reference is the static deflection along the reference. (With one Kalman predictor
    linearised at the target, as before 22 Dec 2026, the loop left the bounded region on the 2 m/s circle: the same
    gain on the true state stayed bounded, so the predictor was at fault.)
``composite``
    Singular-perturbation composite control (Siciliano & Book 1988): slow part the rigid computed torque ``ct``, fast
    part a discrete LQR on the flexible (boundary-layer) subsystem of the linearised model, acting on the modal
    state estimated by the same scheduled Kalman filter (its deviation from the static deflection along the
    reference). Uses the flexible model (Beyond the thesis).

The measurement is a mapping with ``"q"``, ``"qd"`` (joint encoders and rates) and ``"incl"`` (absolute
inclination of every link's end, rad: the quantity the IMU fusion of Paper D estimates; ideal sensor).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from flexlib.control import _controller_kernels as _ck
from flexlib import lab
from flexlib.control.cascade import (CascadeController, DeflectionCompensator, InclinationCompensator, design_cascade,
                                     joint_inertia_range)
from flexlib.control.loop import CompiledController
from flexlib.models.modes import ModeTable

__all__ = ["Design", "CONTROLLERS", "inclination_matrix", "shaper_impulses", "InclinationCompensator"]

PD_BANDWIDTH_HZ = 1.0
PD_DAMPING = 0.9


@dataclass
class Design:
    """What a controller knows: design model, reference, sample period, limits (Beyond the thesis).

    Attributes
    ----------
    arm : ArmParams
        Design arm (nominal payload; plus the reflected rotor inertia in the hubs).
    model : AssumedModesModel
        Design model (two modes per link, modes at the target configuration).
    ref : Reference
        Sampled reference of the task.
    Ts : float
        Sample period, s.
    limits : ndarray (n,)
        Joint torque limits, N m.
    payload_kg : float
        Payload the design assumes, kg.
    cache : dict
        Work arrays and derived matrices (filled on use).
    """

    arm: object
    model: object
    ref: object
    Ts: float
    limits: np.ndarray
    payload_kg: float
    cache: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of joints.

        Returns
        -------
        int
        """
        return self.arm.n_links

    def rigid(self, q_r, qd_r):
        """Rigid ``M_rr, c_r, g_r`` of the design model at (q_r, q̇_r) (Paper E, Eqs. (E.1)-(E.3)), compiled.

        Parameters
        ----------
        q_r, qd_r : ndarray (n,)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        tuple of ndarray
            M_rr (n, n), c_r (n,), g_r (n,).
        """
        m = self.model
        if "ws" not in self.cache:
            N = m.N
            self.cache["ws"] = (np.zeros(N), np.zeros(N), np.empty((N, N)), np.empty(N), np.empty(N))
        q, qd, M, c, g = self.cache["ws"]
        n = self.n
        q[:n], qd[:n] = q_r, qd_r
        m.kernels.mcg(q, qd, m.params, M, c, g)
        return M[:n, :n] + self.armature_matrix, c[:n].copy(), g[:n].copy()

    @property
    def armature_matrix(self) -> np.ndarray:
        """``diag(J_m N²)``: the reflected rotor inertia the controller knows (its design model's ``armature``).

        Returns
        -------
        ndarray (n, n)
        """
        if "Ja" not in self.cache:
            self.cache["Ja"] = np.diag(self.model.armature)
        return self.cache["Ja"]

    def gravity_along(self, q_path: np.ndarray, every: int = 10) -> np.ndarray:
        """Rigid gravity torques g_r (Eq. (E.3)) along a joint path, computed every ``every`` samples, interpolated.

        Parameters
        ----------
        q_path : ndarray (K, n)
            Joint angles, rad.
        every : int
            Decimation of the evaluation.

        Returns
        -------
        ndarray (K, n)
            N m.
        """
        K = q_path.shape[0]
        idx = np.unique(np.r_[np.arange(0, K, every), K - 1])
        G = np.array([self.rigid(q_path[k], np.zeros(self.n))[2] for k in idx])
        return np.stack([np.interp(np.arange(K), idx, G[:, j]) for j in range(self.n)], axis=1)

    def inertia_max(self) -> np.ndarray:
        """Largest rigid link-side inertia per joint over the workspace (kg m^2), cached (Beyond the thesis).

        Returns
        -------
        ndarray (n,)
        """
        return _inertia_max(self.arm)


@lru_cache(maxsize=16)
def _inertia_max(arm) -> np.ndarray:
    return joint_inertia_range(arm)[1]   # with the reflected rotor inertia of lab_drives


def inclination_matrix(model) -> np.ndarray:
    """Linear map q -> absolute inclination of each link's end, ``θ_i = Σ_{j≤i} (q_j + w'_je)`` ((C.7), (D.4)).

    Parameters
    ----------
    model : AssumedModesModel
        Model (its modes' tip slopes φ'_e).

    Returns
    -------
    ndarray (n, N)
        Beyond the thesis.
    """
    n, nf = model.n_links, model.n_modes
    C = np.zeros((n, model.N))
    for i in range(n):
        for j in range(i + 1):
            C[i, j] = 1.0
            C[i, n + j * nf:n + (j + 1) * nf] = np.asarray(model.modes[j].dphi_e, float)[:nf]
    return C


# ------------------------------------------------------------------------------------------------ PD family
class _Base(CompiledController):
    def __init__(self, design: Design):
        self.d = design
        self.ref = design.ref
        self.Ts = design.Ts


class JointPD(_Base):
    """Joint PD with rigid gravity feed-forward along the (optionally shaped) reference (rigid design).

    Parameters
    ----------
    design : Design
        Controller knowledge.
    shaper : sequence of (time s, amplitude), optional
        Input shaper applied to the reference (ZV/ZVD).
    """

    def __init__(self, design: Design, shaper=None):
        super().__init__(design)
        w = 2 * np.pi * PD_BANDWIDTH_HZ
        J = design.inertia_max()
        self.kp, self.kd = J * w**2, 2 * PD_DAMPING * J * w
        q, qd = design.ref.q, design.ref.qd
        if shaper is not None:
            q, qd = _shape(q, shaper, design.Ts), _shape(qd, shaper, design.Ts)
        self.q_d, self.qd_d = q, qd
        self.g_ff = design.gravity_along(q)
        self._set_step(_ck.pd_step, tuple(np.ascontiguousarray(x, dtype=float) for x in (
            self.kp, self.kd, self.q_d, self.qd_d, self.g_ff)), np.zeros(0), design.n)


def shaper_impulses(freq_hz: float, zeta: float, kind: str):
    """ZV / ZVD impulse sequence for a mode of frequency ``freq_hz`` and damping ratio ``zeta`` (Singer & Seering).

    Parameters
    ----------
    freq_hz : float
        Undamped natural frequency, Hz (> 0).
    zeta : float
        Damping ratio in [0, 1).
    kind : {"zv", "zvd"}
        Shaper.

    Returns
    -------
    list of (float, float)
        (time s, amplitude), amplitudes summing to 1. Beyond the thesis.
    """
    if not (freq_hz > 0 and math.isfinite(freq_hz)):
        raise ValueError(f"freq_hz must be finite and > 0, got {freq_hz!r}")
    if not 0 <= zeta < 1:
        raise ValueError(f"zeta must be in [0, 1), got {zeta!r}")
    wd = 2 * np.pi * freq_hz * math.sqrt(1 - zeta**2)
    Kf = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    half = math.pi / wd
    if kind == "zv":
        return [(0.0, 1 / (1 + Kf)), (half, Kf / (1 + Kf))]
    if kind == "zvd":
        s = (1 + Kf) ** 2
        return [(0.0, 1 / s), (half, 2 * Kf / s), (2 * half, Kf**2 / s)]
    raise ValueError(f"kind must be 'zv' or 'zvd', got {kind!r}")


def _shape(x: np.ndarray, impulses, Ts: float) -> np.ndarray:
    out = np.zeros_like(x)
    for tj, aj in impulses:
        s = int(round(tj / Ts))
        shifted = np.concatenate([np.repeat(x[:1], s, axis=0), x[: x.shape[0] - s]]) if s else x
        out += aj * shifted
    return out


@lru_cache(maxsize=8)
def _mode_table(arm):
    return ModeTable(arm, n_modes=2, step_deg=30.0)


def _shaped_pd(kind: str):
    def make(design: Design):
        q_t = design.ref.q_target
        f = float(np.min(_mode_table(design.arm).freq_hz_at(q_t[1], q_t[2])[:, 0]))
        zeta = float(np.min(np.asarray(design.arm.damping_ratio, float)))
        ctrl = JointPD(design, shaper=shaper_impulses(f, zeta, kind))
        ctrl.shaper_freq_hz = f
        return ctrl
    make.__name__ = f"make_{kind}"
    make.__doc__ = f"{kind.upper()}-shaped joint PD (module docstring)."
    return make


# ------------------------------------------------------------------------------------------------ computed torque
class RigidComputedTorque(_Base):
    """Rigid computed torque + PD (module docstring), on the design model's rigid part.

    Parameters
    ----------
    design : Design
        Controller knowledge.
    """

    def __init__(self, design: Design):
        super().__init__(design)
        w = 2 * np.pi * PD_BANDWIDTH_HZ
        self.kp, self.kd = w**2, 2 * PD_DAMPING * w
        self._set_step(_ck.model_steps(design.model.kernels)[0], _ct_params(design, self.kp, self.kd), np.zeros(0),
                       design.n)


def _ct_params(design: Design, kp: float, kd: float) -> tuple:
    """Parameters and work arrays of the compiled rigid computed torque on the design model."""
    m, ref = design.model, design.ref
    N, n = m.N, design.n
    c = np.ascontiguousarray
    return (c(m.params, dtype=float), c(m.armature, dtype=float), np.array([kp, kd]), c(ref.q, dtype=float),
            c(ref.qd, dtype=float), c(ref.qdd, dtype=float), m.kernels.work_arrays(m.params), np.zeros(N), np.zeros(N),
            np.empty((N, N)), np.empty(N), np.empty(N), np.empty(n))


# ------------------------------------------------------------------------------------------------ Paper D cascade
@lru_cache(maxsize=8)
def _cascade_gains(arm, Ts: float):
    return design_cascade(arm, Ts=Ts)


#: low-pass cut-off of the benchmark's deflection estimate: 0.5 Hz so that it acts within the few-second tasks (the
#: thesis uses 0.1 Hz in Sec. D.4; stated deviation); complementary-filter time constant τ of (D.6), s
COMP_CUTOFF_HZ, COMP_TAU_S = 0.5, 0.5


def _cascade(compensate: bool):
    def make(design: Design):
        g0 = design.rigid(design.ref.q[0], np.zeros(design.n))[2]
        comp = None
        if compensate:        # the streaming (D.4)-(D.11) estimator on the simulated IMUs of the benchmark's row
            comp = DeflectionCompensator(design.arm.length, lab.IMU_OFFSETS_M, Ts=design.Ts, tau=COMP_TAU_S,
                                         cutoff_hz=COMP_CUTOFF_HZ, input_offset=3 * design.n)
            comp.precompute(design.ref, float(design.ref.t[-1]))
        ctrl = CascadeController(design.arm, design.ref, gains=_cascade_gains(design.arm, design.Ts), Ts=design.Ts,
                                 compensation=comp, tau_hold=g0)
        ctrl.needs_imu = compensate
        return ctrl
    make.__name__ = "make_cascade_comp" if compensate else "make_cascade"
    make.__doc__ = "Paper D cascade (Fig. D.3)" + (" with deflection compensation." if compensate else ".")
    return make


# ------------------------------------------------------------------------------------------------ LQR family
def linearise(model, q_r):
    """Continuous linearisation of the design model about its static equilibrium at the joint angles ``q_r``.

    The equilibrium is ``q_eq = (q_r, q_f*(q_r))`` with the static deflection of
    :meth:`~flexlib.models.amm.AssumedModesModel.static_equilibrium`, held by the joint torques
    ``τ_eq = g(q_eq) + K q_eq`` (rows of the joints). About it ``ẋ = A_c (x - x_eq) + B_c (τ - τ_eq)`` with
    ``A_c = [[0, I], [-M⁻¹(∂g/∂q + K), -M⁻¹ D]]`` and ``B_c = [0; M⁻¹ S]`` (the linearisation of
    ``flexlib.models.amm.analysis.linearize``; M holds the model's armature on its joint diagonal, ∂g/∂q by
    central differences, step 1e-6). Beyond the thesis.

    Parameters
    ----------
    model : AssumedModesModel
        Design model.
    q_r : array_like (n,)
        Joint angles, rad.

    Returns
    -------
    dict
        ``Ac`` (2N, 2N), ``Bc`` (2N, n), ``q_eq`` (N,), ``qf_eq`` (N - n,), ``tau_eq`` (n,) N m.
    """
    m = model
    n, N = m.n_links, m.N
    q_r = np.asarray(q_r, dtype=float)
    qf_eq = m.static_equilibrium(q_r)
    q_eq = np.r_[q_r, qf_eq]
    M = m.mass_matrix(q_eq)
    dg = np.empty((N, N))
    for k in range(N):
        e = np.zeros(N)
        e[k] = 1e-6
        dg[:, k] = (m.gravity(q_eq + e) - m.gravity(q_eq - e)) / 2e-6
    Minv = np.linalg.inv(M)
    Ac = np.block([[np.zeros((N, N)), np.eye(N)], [-Minv @ (dg + m.stiffness), -Minv @ m.damping]])
    Bc = np.vstack([np.zeros((N, n)), Minv[:, :n]])
    tau_eq = m.gravity(q_eq) + m.k_diag * q_eq
    return {"Ac": Ac, "Bc": Bc, "q_eq": q_eq, "qf_eq": qf_eq, "tau_eq": tau_eq[:n]}


def measurement_matrix(model) -> np.ndarray:
    """``C`` of the benchmark's joint sensor row ``[q, q̇, θ]``: encoders, rates, link-end inclinations (linear).

    Parameters
    ----------
    model : AssumedModesModel
        Design model.

    Returns
    -------
    ndarray (3n, 2N)
        Beyond the thesis.
    """
    n, N = model.n_links, model.N
    return np.vstack([np.hstack([np.eye(N)[:n], np.zeros((n, N))]),
                      np.hstack([np.zeros((n, N)), np.eye(N)[:n]]),
                      np.hstack([inclination_matrix(model), np.zeros((n, N))])])


#: Kalman design of the benchmark's estimators: torque-disturbance standard deviation as a fraction of the joint
#: limit, and the standard deviations of the encoder (rad), rate (rad/s) and inclination (rad) measurements
KALMAN_TORQUE_FRACTION, KALMAN_SIGMAS = 0.01, (1e-5, 1e-3, 1e-3)
#: process-noise floor of the scheduled filters on every state, relative to the largest torque-noise variance
KALMAN_STATE_FLOOR = 1e-6


def kalman_noise(limits):
    """Process (torque) and measurement noise covariances ``(Q_N, R_N)`` of the benchmark's Kalman designs.

    Parameters
    ----------
    limits : ndarray (n,)
        Joint torque limits, N m.

    Returns
    -------
    tuple of ndarray
        ``Q_N`` (n, n) N² m², ``R_N`` (3n, 3n). Beyond the thesis.
    """
    lim = np.asarray(limits, dtype=float)
    n = lim.size
    QN = np.diag((KALMAN_TORQUE_FRACTION * lim) ** 2)
    RN = np.diag(np.repeat(np.asarray(KALMAN_SIGMAS) ** 2, n))
    return QN, RN


def _linear_design(design: Design):
    """Discrete linearised model about the target and the measurement matrix (cached)."""
    if "lin" in design.cache:
        return design.cache["lin"]
    import control

    m, n, N = design.model, design.n, design.model.N
    lz = linearise(m, design.ref.q_target)
    Ac, Bc, q_eq, qf_eq, tau_eq = lz["Ac"], lz["Bc"], lz["q_eq"], lz["qf_eq"], lz["tau_eq"]
    dsys = control.c2d(control.ss(Ac, Bc, np.eye(2 * N), 0), design.Ts, method="zoh")
    A, B = np.asarray(dsys.A), np.asarray(dsys.B)
    Cincl = inclination_matrix(m)
    C = measurement_matrix(m)
    out = {"A": A, "B": B, "C": C, "x_eq": np.r_[q_eq, np.zeros(N)], "tau_eq": tau_eq,
           "qf_eq": qf_eq, "Cincl": Cincl}
    design.cache["lin"] = out
    return out


#: Bryson scales of the model-based designs (LQR, MPC): joint error (rad), modal coordinate (m), joint rate
#: (rad/s), modal rate (m/s); the torque scale is the joint limit
BRYSON_SCALES = (0.01, 0.005, 0.1, 0.05)


def bryson_weights(n: int, N: int, limits):
    """Bryson state and input weights ``Q = diag(1/x_max²)``, ``R = diag(1/τ_max²)`` of the model-based designs.

    Parameters
    ----------
    n, N : int
        Joints and coordinates of the design model.
    limits : ndarray (n,)
        Joint torque limits, N m.

    Returns
    -------
    tuple of ndarray
        ``Q`` (2N, 2N), ``R`` (n, n). Beyond the thesis.
    """
    sq, sf, sqd, sfd = BRYSON_SCALES
    wq = np.r_[np.full(n, 1 / sq**2), np.full(N - n, 1 / sf**2)]
    wv = np.r_[np.full(n, 1 / sqd**2), np.full(N - n, 1 / sfd**2)]
    return np.diag(np.r_[wq, wv]), np.diag(1 / np.asarray(limits, dtype=float)**2)


#: spacing of the linearisation points of the scheduled estimators (and of the MPC) along the reference, s
SCHEDULE_S = 0.25


def zoh(Ac: np.ndarray, Bc: np.ndarray, h: float):
    """Zero-order-hold discretisation ``(e^{A h}, ∫_0^h e^{A s} ds B)`` by the augmented matrix exponential.

    Parameters
    ----------
    Ac, Bc : ndarray
        Continuous model (nx, nx), (nx, nu).
    h : float
        Hold period, s.

    Returns
    -------
    tuple of ndarray
        ``(A, B)``. Beyond the thesis.
    """
    import scipy.linalg as sla

    nx, nu = Bc.shape
    E = np.zeros((nx + nu, nx + nu))
    E[:nx, :nx], E[:nx, nx:] = Ac * h, Bc * h
    F = sla.expm(E)
    return F[:nx, :nx], F[:nx, nx:]


def dare(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, *, tol: float = 1e-12,
         max_iter: int = 80) -> np.ndarray:
    """Stabilising solution X of the discrete algebraic Riccati equation by the structure-preserving doubling.

    ``X = Aᵀ X A - Aᵀ X B (R + Bᵀ X B)⁻¹ Bᵀ X A + Q``. The doubling iteration (Chu, Fan and Lin 2005)
    ``A ← A (I + G H)⁻¹ A``, ``G ← G + A (I + G H)⁻¹ G Aᵀ``, ``H ← H + Aᵀ H (I + G H)⁻¹ A`` from ``G = B R⁻¹ Bᵀ``,
    ``H = Q`` converges quadratically to ``H = X`` when (A, B) is stabilisable and (A, Q) detectable; unlike the
    QZ-reordering solver of scipy it needs no eigenvalue ordering, which failed on the benchmark's filter pencils
    (slow modes near the unit circle, a rank-deficient Q and a tiny R) with one BLAS thread. Beyond the thesis.

    Parameters
    ----------
    A, B, Q, R : ndarray
        (nx, nx), (nx, nu), (nx, nx) symmetric PSD, (nu, nu) symmetric PD.
    tol : float
        Relative change of H that ends the iteration.
    max_iter : int
        Iterations allowed (each squares the closed-loop contraction).

    Returns
    -------
    ndarray (nx, nx)
        X, symmetric.

    Raises
    ------
    ValueError
        Shapes that do not fit, or no convergence (the residual of the equation is named).
    """
    A, B, Q, R = (np.asarray(x, dtype=float) for x in (A, B, Q, R))
    nx = A.shape[0]
    if A.shape != (nx, nx) or B.shape[0] != nx or Q.shape != (nx, nx) or R.shape != (B.shape[1],) * 2:
        raise ValueError(f"dare: shapes A {A.shape}, B {B.shape}, Q {Q.shape}, R {R.shape} do not fit")
    Ak = A.copy()
    G = B @ np.linalg.solve(R, B.T)
    G = 0.5 * (G + G.T)
    H = 0.5 * (Q + Q.T)
    eye = np.eye(nx)
    with np.errstate(all="ignore"):              # an unstabilisable pair overflows: reported below
        for _ in range(max_iter):
            W = eye + G @ H
            try:
                WA = np.linalg.solve(W, Ak)
                WG = np.linalg.solve(W, G)
            except np.linalg.LinAlgError:        # singular I + G H: no stabilising solution reached
                H = np.full_like(H, np.nan)
                break
            H_new = H + Ak.T @ H @ WA
            G = G + Ak @ WG @ Ak.T
            Ak = Ak @ WA
            H_new, G = 0.5 * (H_new + H_new.T), 0.5 * (G + G.T)
            done = not np.all(np.isfinite(H_new)) or np.max(np.abs(H_new - H)) <= tol * np.max(np.abs(H_new))
            H = H_new
            if done:
                break
        X = H
        finite = bool(np.all(np.isfinite(X)))
        if finite:
            BX = B.T @ X
            res = A.T @ X @ A - A.T @ X @ B @ np.linalg.solve(R + BX @ B, BX @ A) + Q - X
        else:
            res = np.full(1, np.inf)
    if not finite or np.max(np.abs(res)) > 1e-8 * max(1.0, np.max(np.abs(X))):
        raise ValueError(f"dare: the doubling did not converge (residual {np.max(np.abs(res)):.3g} against "
                         f"|X| {np.max(np.abs(X)):.3g}); is (A, B) stabilisable and (A, Q) detectable?")
    return X


def schedule_times(ref, spacing: float = SCHEDULE_S):
    """Times of the linearisation points along a reference (every ``spacing`` s and the end) and their joints.

    Parameters
    ----------
    ref : Reference
        Sampled reference.
    spacing : float
        Spacing, s (> 0).

    Returns
    -------
    tuple
        ``t_j`` (J,) s and ``q_j`` (J, n) rad (the last one the target). Beyond the thesis.
    """
    K, t_end = ref.t.size, float(ref.t[-1])
    Ts = float(ref.t[1] - ref.t[0]) if K > 1 else 1.0
    tj = np.arange(int(math.floor(t_end / spacing + 1e-9)) + 1) * spacing
    if t_end - tj[-1] > 1e-9:
        tj = np.r_[tj, t_end]
    kj = np.minimum(np.round(tj / Ts).astype(int), K - 1)
    qj = np.array(ref.q[kj], dtype=float)
    qj[-1] = ref.q_target
    return tj, qj


def estimator_schedule(design: Design, q_points, disturbance_sigma: float = 0.0) -> list:
    """Scheduled steady-state Kalman filter of the benchmark's model-based controllers (LQR, composite, MPC).

    At each point the design model is linearised about its static equilibrium (:func:`linearise`) and discretised
    at the sample period (:func:`zoh`); the filter gain ``M = P Cᵀ (C P Cᵀ + R_N)⁻¹`` comes from the a-priori
    covariance P of the DARE with the noise of :func:`kalman_noise` and the sensor row ``[q, q̇, θ]``
    (:func:`measurement_matrix`). With ``disturbance_sigma > 0`` the filter's state holds a constant joint-torque
    disturbance d beside x (``x⁺ = A x + B (u + d)``, d a random walk of that standard deviation per sample, as a
    fraction of each limit) and M has 2N + n rows. Beyond the thesis.

    Parameters
    ----------
    design : Design
        Controller knowledge.
    q_points : array_like (J, n)
        Joint angles of the points, rad.
    disturbance_sigma : float
        Disturbance random walk per sample, fraction of the limit (>= 0).

    Returns
    -------
    list of dict
        Per point: ``A1``, ``B1`` (one-sample model), ``M`` (filter gain), ``x`` (2N,) equilibrium state, ``u``
        (n,) its torques N m, ``qf`` its static deflection, ``lz`` the continuous linearisation.
    """
    import scipy.linalg as sla

    m, n = design.model, design.n
    nx = 2 * m.N
    lim = np.asarray(design.limits, dtype=float)
    QN, RN = kalman_noise(lim)
    C = measurement_matrix(m)
    pts = []
    for qj in np.atleast_2d(np.asarray(q_points, dtype=float)):
        lz = linearise(m, qj)
        A1, B1 = zoh(lz["Ac"], lz["Bc"], design.Ts)
        Qx = B1 @ QN @ B1.T
        # + a floor of 1e-6 of its largest variance on every state (model error besides the torque noise, which
        # alone is of rank n)
        Qx = Qx + np.eye(nx) * (KALMAN_STATE_FLOOR * np.max(np.diag(Qx)))
        if disturbance_sigma > 0:
            Aa = np.block([[A1, B1], [np.zeros((n, nx)), np.eye(n)]])
            Ca = np.hstack([C, np.zeros((C.shape[0], n))])
            Qa = sla.block_diag(Qx, np.diag((disturbance_sigma * lim) ** 2))
        else:
            Aa, Ca, Qa = A1, C, Qx
        P = dare(Aa.T, Ca.T, Qa, RN)                                   # a-priori covariance
        M = P @ Ca.T @ np.linalg.inv(Ca @ P @ Ca.T + RN)
        pts.append({"A1": A1, "B1": B1, "M": M, "x": np.r_[lz["q_eq"], np.zeros(m.N)], "u": lz["tau_eq"],
                    "qf": lz["qf_eq"], "lz": lz})
    return pts


def _estimator_params(design: Design, spacing: float = SCHEDULE_S):
    """Parameters of the compiled scheduled filter (LQR, composite), its start state, and the points."""
    tj, qj = schedule_times(design.ref, spacing)
    pts = estimator_schedule(design, qj)
    K = design.ref.t.size
    jk = np.abs(design.ref.t[:, None] - tj[None, :]).argmin(axis=1).astype(np.int64)   # nearest point in time
    c = np.ascontiguousarray
    C = measurement_matrix(design.model)
    Pe = (c(C), c(np.array([p["M"] for p in pts])), c(np.array([p["A1"] for p in pts])),
          c(np.array([p["B1"] for p in pts])), c(np.array([p["x"] for p in pts])),
          c(np.array([p["u"] for p in pts])), c(jk), np.empty(C.shape[0]), np.empty(C.shape[1]))
    x0 = pts[0]["x"].copy()                          # at rest on the start, its static deflection
    x0[:design.n] = design.ref.q[0]
    _ = K
    return Pe, x0, tj, pts


def _quasi_static_reference(design: Design, tj, pts) -> np.ndarray:
    """The reference state ``[q_ref, q_f*, q̇_ref, 0]`` with the static deflection interpolated between points."""
    ref, n, N = design.ref, design.n, design.model.N
    X = np.zeros((ref.t.size, 2 * N))
    X[:, :n], X[:, N:N + n] = ref.q, ref.qd
    qf = np.array([p["qf"] for p in pts])
    for i in range(N - n):
        X[:, n + i] = np.interp(ref.t, tj, qf[:, i])
    return X


class LQRObserver(_Base):
    """Discrete LQR about the target with a Kalman predictor (module docstring).

    Parameters
    ----------
    design : Design
        Controller knowledge.
    """

    def __init__(self, design: Design):
        super().__init__(design)
        import control

        self.lin = lin = _linear_design(design)
        n, N = design.n, design.model.N
        K, _, _ = control.dlqr(lin["A"], lin["B"], *bryson_weights(n, N, design.limits))
        self.K = np.asarray(K)
        ref = design.ref
        self.x_ref = np.zeros((ref.t.size, 2 * N))
        self.x_ref[:, :n] = ref.q - lin["x_eq"][:n]
        self.x_ref[:, N:N + n] = ref.qd
        g = design.gravity_along(ref.q)
        self.u_ff = lin["tau_eq"] + g - g[-1]
        Pe, x0, tj, pts = _estimator_params(design)
        c = np.ascontiguousarray
        self.x_ref_abs = _quasi_static_reference(design, tj, pts)
        self._set_step(_ck.lqr_step, (Pe, c(self.K), c(self.x_ref_abs), c(self.u_ff),
                                      c(design.limits, dtype=float)), x0, n, inputs={"q": 0, "qd": n, "incl": 2 * n})


class Composite(_Base):
    """Singular-perturbation composite controller: rigid computed torque + fast modal LQR (module docstring).

    Parameters
    ----------
    design : Design
        Controller knowledge.
    """

    def __init__(self, design: Design):
        super().__init__(design)
        import control

        self.lin = lin = _linear_design(design)
        n, N = design.n, design.model.N
        w = 2 * np.pi * PD_BANDWIDTH_HZ
        self.kp, self.kd = w**2, 2 * PD_DAMPING * w
        f = np.r_[np.arange(n, N), np.arange(N + n, 2 * N)]
        Af, Bf = lin["A"][np.ix_(f, f)], lin["B"][f]
        m = N - n
        Qf = np.diag(np.r_[np.full(m, 1 / 0.005**2), np.full(m, 1 / 0.05**2)])
        Kf, _, _ = control.dlqr(Af, Bf, Qf, np.diag(1 / design.limits**2))
        self.Kf, self.f = np.asarray(Kf), f
        Pe, x0, tj, pts = _estimator_params(design)
        # the fast part acts on the elastic deviation from the quasi-static deflection along the reference
        xf_ref = _quasi_static_reference(design, tj, pts)[:, f]
        c = np.ascontiguousarray
        self._set_step(_ck.model_steps(design.model.kernels)[1],
                       (_ct_params(design, self.kp, self.kd), Pe, c(self.Kf), c(f, dtype=np.int64), c(xf_ref),
                        c(design.limits, dtype=float)), x0, n, inputs={"q": 0, "qd": n, "incl": 2 * n})


def make_mpc(design: Design):
    """Gain-scheduled linear MPC solved by OSQP every sample (:class:`flexlib.control.mpc.MPC`, default settings).

    Parameters
    ----------
    design : Design
        Controller knowledge.

    Returns
    -------
    flexlib.control.mpc.MPC
        Beyond the thesis.
    """
    from flexlib.control.mpc import MPC

    return MPC(design)


#: name -> factory(design) -> controller with reset() and __call__(t, measurement) -> torque (n,).
CONTROLLERS = {
    "pd": JointPD,
    "cascade": _cascade(False),
    "cascade_comp": _cascade(True),
    "zv": _shaped_pd("zv"),
    "zvd": _shaped_pd("zvd"),
    "ct": RigidComputedTorque,
    "lqr": LQRObserver,
    "composite": Composite,
    "mpc": make_mpc,
}
