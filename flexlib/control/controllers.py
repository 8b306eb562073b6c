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
    python-control ``dlqr``), Bryson weights (joint error 0.01 rad, modal 5 mm, rates 0.1 rad/s and 0.05 m/s, torque
    the joint limit), on the filtered estimate of a scheduled steady-state Kalman filter
    (:func:`flexlib.control.linear.estimator_schedule`: the model linearised about its static equilibria every 0.25
    s along the reference, the point nearest in time in force) from the encoders q and the gyros' in-plane rates ω
    at the IMUs (:func:`flexlib.control.linear.imu_rate_matrix`), not the encoder-difference rates:
    torque-disturbance 1 % of the limit, noise 1e-5 rad on the encoders and 0.3 rad/s on the gyros (detuned against
    the truth's unmodelled modes, :data:`flexlib.control.linear.KALMAN_SIGMAS`). The elastic reference is the static
    deflection along the reference. (With one Kalman predictor linearised at the target, as before 22 Dec 2026, the
    loop left the bounded region on the 2 m/s circle: the same gain on the true state stayed bounded, so the
    predictor was at fault.)
``composite``
    Singular-perturbation composite control (Siciliano & Book 1988): slow part the rigid computed torque ``ct``,
    fast part a discrete LQR on the flexible (boundary-layer) subsystem of the linearised model, acting on the modal
    state estimated by the scheduled Kalman filter's gains (its deviation from the slow manifold along the
    reference: the static deflection plus, to first order, that of the reference's inertial and centrifugal loads,
    :func:`_slow_manifold_reference`), the filter predicting with the design model's own RK4 step over the sample
    instead of the point's affine model (Beyond the thesis). Until 22 Dec 2026 the fast part regulated the
    deviation from the *static* deflection and the filter predicted with the point's static-equilibrium model: the
    2 kg circle (2 m/s) left the bounded region. Measured on it (Python replica of the law, same sensors): with the
    true state instead of the estimate bounded (tracking RMS 0.275 m); with a two-modes-per-link truth unbounded as
    with three (no spillover); without torque limits diverged at 4.63 s; fast part off (the rigid computed torque)
    bounded, 0.086 m; 1 Hz slow part bounded, 0.25 Hz unbounded; the loop linearised along the *moving*
    reference with state feedback stable (frozen radius at most 0.9995, Lyapunov rate -1.6 /s) but with the
    point-model filter in the loop above 1 on 55 % of the path (at most 1.0029); the filter on the noise-free
    nominal motion off by 0.033 m in the modal coordinates (634 N m of fast torque on joint 1), and the static
    deflection 0.069 m from that of the prescribed motion (44 of joint 3's 55 N m of fast torque; 14 N m against
    the slow manifold). The model predictor alone gives the
    true-state result (0.275 m), with the slow-manifold reference 0.086 m. The slow bandwidth is the first of 1, 0.5, 0.25 Hz whose linearised composite loop is stable
    (:func:`composite_stability`: with 1 Hz the loaded designs are unstable). The slow part has priority at the
    torque limit: the fast part gets only the torque the slow part leaves (plain clipping of the sum left the arm
    2.6 m off after the 0 kg tip impulse from ``horizontal``, saturated on 2508 of 3000 samples, measured with the
    ideal inclination the filters read until 22 Dec 2026). Uses the flexible
    model (Beyond the thesis).

The measurement is a mapping with ``"q"``, ``"qd"`` (joint encoders and their difference over the sample),
``"imu_rate"`` (each link's in-plane gyro rate at its IMU, rad/s) and the raw IMU channels for the compensated
cascade (:mod:`flexlib.studies.benchmark.sensors`: the virtual lab's sensors, nothing ideal).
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
from flexlib.control.linear import (SCHEDULE_S, bryson_weights, estimator_schedule, inclination_matrix, linearise,
                                   measurement_matrix, measurement_rows, schedule_times, slow_manifold_deflection, zoh)
from flexlib.control.loop import CompiledController
from flexlib.models.modes import ModeTable

__all__ = ["Design", "CONTROLLERS", "inclination_matrix", "shaper_impulses", "InclinationCompensator",
           "composite_stability", "composite_stability_along"]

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
        M, c, g = self.rigid_many(np.reshape(q_r, (1, -1)), np.reshape(qd_r, (1, -1)))
        return M[0], c[0], g[0]

    def rigid_many(self, q_r, qd_r):
        """Rigid ``M_rr, c_r, g_r`` (Paper E, Eqs. (E.1)-(E.3)) at every row of q_r, qd_r (K, n): :meth:`rigid` in
        one compiled call (the same arithmetic, so the same bits).

        Parameters
        ----------
        q_r, qd_r : ndarray (K, n)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        tuple of ndarray
            M_rr (K, n, n) with the armature, c_r (K, n), g_r (K, n).
        """
        m, n = self.model, self.n
        q_r, qd_r = np.atleast_2d(q_r), np.atleast_2d(qd_r)
        Q, QD = np.zeros((q_r.shape[0], m.N)), np.zeros((q_r.shape[0], m.N))
        Q[:, :n], QD[:, :n] = q_r, qd_r
        M, c, g = np.empty((Q.shape[0], m.N, m.N)), np.empty_like(Q), np.empty_like(Q)
        m.kernels.mcg_many(Q, QD, m.params, M, c, g)
        return M[:, :n, :n] + self.armature_matrix, c[:, :n].copy(), g[:, :n].copy()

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
        G = self.rigid_many(q_path[idx], np.zeros((idx.size, self.n)))[2]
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
          c(np.array([p["u"] for p in pts])), c(jk), np.empty(C.shape[0]), np.empty(C.shape[1]),
          measurement_rows(design.n))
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
                                      c(design.limits, dtype=float)), x0, n, inputs={"q": 0, "qd": n, "imu_rate": 2 * n})


class Composite(_Base):
    """Singular-perturbation composite controller: rigid computed torque + fast modal LQR (module docstring).

    Parameters
    ----------
    design : Design
        Controller knowledge.
    """

    def __init__(self, design: Design):
        super().__init__(design)
        n = design.n
        self.stability, g = _composite_design(design)
        self.kp, self.kd, self.Kf, self.f = g["kp"], g["kd"], g["Kf"], g["f"]
        f = self.f
        Pe, x0, tj, pts = _estimator_params(design)
        # the fast part acts on the elastic deviation from the slow manifold along the reference
        self.xf_ref = xf_ref = _slow_manifold_reference(design, tj, pts)[:, f]
        c = np.ascontiguousarray
        self._set_step(_ck.model_steps(design.model.kernels)[1],
                       (_ct_params(design, self.kp, self.kd), Pe, c(self.Kf), c(f, dtype=np.int64), c(xf_ref),
                        c(design.limits, dtype=float), _model_predictor(design)), x0, n,
                       inputs={"q": 0, "qd": n, "imu_rate": 2 * n})


def _model_predictor(design: Design) -> tuple:
    """Parameters of the composite filter's prediction: one RK4 step of the design model over the sample."""
    from flexlib.models.simulate import fixed_step_tableau

    m = design.model
    A, bw, _ = fixed_step_tableau("rk4")
    theta = np.ascontiguousarray(m.theta, dtype=float)
    N = m.N
    return (np.ascontiguousarray(A, dtype=float), np.ascontiguousarray(bw, dtype=float), theta,
            m.kernels.workspace(theta), np.array([float(design.Ts)]), np.empty((bw.size, 2 * N)), np.empty(2 * N),
            np.zeros((bw.size, N)))


def _slow_manifold_reference(design: Design, tj, pts, every: int = 5) -> np.ndarray:
    """The reference state ``[q_ref, q̄_f, q̇_ref, q̄̇_f]`` on the slow manifold of the design model.

    ``q̄_f = q_f*(q_ref) - K_ff⁻¹ (M_fr(q) q̈_ref + c_f(q, q̇_ref))``: the static deflection plus, to first order, the
    deflection of the reference's inertial and centrifugal loads (the MPC's elastic reference,
    :meth:`flexlib.control.mpc.MPC._reference`, without its joint compensation); rates by differences. Evaluated
    every ``every`` samples with the compiled ``mcg`` kernel and interpolated.
    """
    m, ref = design.model, design.ref
    n, N = design.n, m.N
    X = _quasi_static_reference(design, tj, pts)
    X[:, n:N] = slow_manifold_deflection(m, X[:, :n], X[:, n:N], ref.qd, ref.qdd, every)
    X[:, N + n:] = np.gradient(X[:, n:N], design.Ts, axis=0)
    return X


#: slow-part bandwidths the composite tries, first to last: the first whose linearised loop is stable is kept
COMPOSITE_SLOW_HZ = (1.0, 0.5, 0.25)
#: Bryson scales of the composite's fast LQR: modal coordinate (m) and modal rate (m/s)
COMPOSITE_FAST_SCALES = (0.005, 0.05)


def _composite_feedback(design: Design, q, kp: float, kd: float) -> np.ndarray:
    """The slow part's linearised state feedback at the joint angles q: ``[M_rr kp - ∂g_r/∂q, 0, M_rr kd, 0]``."""
    n, N = design.n, design.model.N
    M = design.rigid(q, np.zeros(n))[0]
    G = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1e-6
        G[:, j] = (design.rigid(q + e, np.zeros(n))[2] - design.rigid(q - e, np.zeros(n))[2]) / 2e-6
    K = np.zeros((n, 2 * N))
    K[:, :n] = M * kp - G
    K[:, N:N + n] = M * kd
    return K


def _composite_design(design: Design):
    """The design rule of :func:`composite_stability`: ``(summary, gains)`` of the first stable slow bandwidth."""
    tried = []
    for hz in COMPOSITE_SLOW_HZ:
        g = _composite_gains(design, hz)
        tried.append(hz)
        if hz == COMPOSITE_SLOW_HZ[0]:
            rho_first = g["rho_composite"]
        if g["rho_composite"] < 1.0:
            break
    out = {k: v for k, v in g.items() if k not in ("Kf", "f", "kp", "kd")}
    out.update(rho_composite_1hz=rho_first, tried=tuple(tried))
    return out, g


def _composite_gains(design: Design, slow_hz: float) -> dict:
    """Slow and fast gains of the composite law and the linearised loops' spectral radii (:func:`composite_stability`)."""
    import control

    lin = _linear_design(design)
    A, B = lin["A"], lin["B"]
    n, N = design.n, design.model.N
    w = 2 * np.pi * slow_hz
    kp, kd = w**2, 2 * PD_DAMPING * w
    f = np.r_[np.arange(n, N), np.arange(N + n, 2 * N)]
    m = N - n
    sq, sv = COMPOSITE_FAST_SCALES
    Qf = np.diag(np.r_[np.full(m, 1 / sq**2), np.full(m, 1 / sv**2)])
    Af, Bf = A[np.ix_(f, f)], B[f]
    Kf = np.asarray(control.dlqr(Af, Bf, Qf, np.diag(1 / design.limits**2))[0])
    K_slow = _composite_feedback(design, lin["x_eq"][:n], kp, kd)
    K = K_slow.copy()
    K[:, f] += Kf
    rho = lambda X: float(np.max(np.abs(np.linalg.eigvals(X))))
    fast_hz = np.abs(np.log(np.linalg.eigvals(Af).astype(complex))) / (2 * np.pi * design.Ts)
    return {"kp": kp, "kd": kd, "Kf": Kf, "f": f, "slow_hz": float(slow_hz),
            "rho_fast": rho(Af - Bf @ Kf), "rho_slow": rho(A - B @ K_slow), "rho_composite": rho(A - B @ K),
            "separation": float(slow_hz / np.min(fast_hz))}


def composite_stability(design: Design) -> dict:
    """Stability check of the composite design: spectral radii of its loops, linearised at the target.

    The fast part is a discrete LQR on the boundary-layer model: the elastic rows and columns of the design
    model's linearisation about the target's static equilibrium (``flexlib.amm.analysis.linearize``, ZOH at
    ``design.Ts``), the joints frozen (Siciliano & Book 1988), with Bryson weights :data:`COMPOSITE_FAST_SCALES`
    (torque: the joint limit). The slow part is the rigid computed torque with ``K_p = ω²``, ``K_d = 2ζω``, ζ = 0.9.
    Linearised about the equilibrium the composite law is the state feedback ``Δτ = -(M_rr (K_p Δq + K_d Δq̇) -
    ∂g_r/∂q Δq) - K_f [Δq_f, Δq̇_f]`` (``∂g_r/∂q`` by central differences), and the loop ``A - B K`` on the full
    two-modes-per-link model is what the boundary-layer design must not destabilise. The design rule: ω = 2π f with
    f the first of :data:`COMPOSITE_SLOW_HZ` whose composite loop has a spectral radius below 1. Measured (22 Dec
    2026, ``joint_large`` from the four configurations): with f = 1 Hz the loop is stable for 0 kg (radius 0.998)
    and unstable for 2 kg (1.42-1.56) and for 1 kg from ``horizontal`` and ``raised`` (1.03-1.07), although the
    boundary layer alone (0.990) and the slow loop alone (0.994) are stable and the time scales are separated (1 Hz
    against the boundary layer's lowest 15.7 Hz): the unstable eigenvalue is real, near -1.46, in the joint-3 and
    modal rates, a sampled-data effect (the fast torque overshoots within one 1 ms sample through joint 3's small
    inertia) that the continuous singular-perturbation argument does not see; 0.5 Hz restores it (0.998-0.999).
    State feedback only: the Kalman filter is designed separately. Beyond the thesis.

    Parameters
    ----------
    design : Design
        Controller knowledge.

    Returns
    -------
    dict
        ``slow_hz`` (the bandwidth the rule chose), ``rho_fast`` (boundary layer closed by K_f), ``rho_slow`` (full
        model, slow part only), ``rho_composite`` (full model, composite feedback), ``separation`` (slow
        bandwidth / lowest boundary-layer frequency), ``rho_composite_1hz`` (the loop with the 1 Hz slow part),
        ``tried`` (the bandwidths tried).
    """
    return _composite_design(design)[0]


def composite_stability_along(design: Design, spacing: float = SCHEDULE_S) -> dict:
    """The composite's gains, designed at the target, checked along the reference: spectral radius of the
    linearised composite loop at the static equilibria every ``spacing`` seconds (:func:`composite_stability` at
    the target only).

    At each point ``q_j`` the design model is linearised about its static equilibrium (ZOH at ``design.Ts``) and
    closed with the composite law as the controller runs it: the slow part's ``M_rr(q_j)`` and ``∂g_r/∂q`` at
    ``q_j`` with the gains and bandwidth chosen at the target, and the fast gain ``K_f`` of the target's boundary
    layer. A radius above 1 at a point means the law is locally unstable there. Beyond the thesis.

    Parameters
    ----------
    design : Design
        Controller knowledge.
    spacing : float
        Time between the points, s.

    Returns
    -------
    dict
        ``t`` (points, s), ``rho`` (radius per point), ``slow_hz`` (the bandwidth chosen at the target).
    """
    g = _composite_design(design)[1]
    tj, qj = schedule_times(design.ref, spacing)
    rho = []
    for q in qj:
        lz = linearise(design.model, q)
        A, B = zoh(lz["Ac"], lz["Bc"], design.Ts)
        K = _composite_feedback(design, q, g["kp"], g["kd"])
        K[:, g["f"]] += g["Kf"]
        rho.append(float(np.max(np.abs(np.linalg.eigvals(A - B @ K)))))
    return {"t": np.asarray(tj, float), "rho": np.asarray(rho), "slow_hz": g["slow_hz"]}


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
