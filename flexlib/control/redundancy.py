"""Redundancy resolution and closed-loop inverse kinematics of Paper E, Eqs. (E.9)-(E.32), Fig. E.1.

The planar three-link arm positions its tip (m = 2) with n = 3 joints, one redundant degree of freedom. This
module holds the method:

* the rigid inertia ``M_rr`` and Coriolis vector ``c_r`` of the arm (:class:`RigidArm`; equal to the rigid part of
  the assumed-modes model, ``tests/test_redundancy.py``);
* the acceleration-level CLIK of Fig. E.1 with the three cases LMJA (E.30), LMKE (E.31), GMKE (E.32), integrated by
  the thesis's forward Euler at 1e-4 s (compiled loop, :mod:`flexlib.control._redundancy_kernels`) or by scipy's
  DOP853, and the flexible-model-aware null-space term LMEE (:class:`FlexAware`, beyond the thesis);
* the self-motion manifold of a tip position (the one-parameter family of start configurations; the planar IK is
  :func:`flexlib.models.kinematics.planar3_ik`).

The pseudoinverse family and the velocity/acceleration solutions (E.9)-(E.29) are in
:mod:`flexlib.control.pseudoinverse`, the robustness study of the vibration claim in
:mod:`flexlib.studies.redundancy_study` and Figs. E.3-E.5 in :mod:`flexlib.control.redundancy_plots`; every name of
those modules is importable from here as before.

The printed case equations mix metrics in (E.31): the task part uses the inertia-weighted inverse ``J_M^+`` while
the null-space damping uses the Euclidean projector ``I - J^+ J``. That product is still a projector onto the null
space of J (idempotent, ``J P = 0``) and orthogonal in the Euclidean metric, not in the kinetic-energy metric, so the
task is still tracked exactly and only the damping direction changes. ``projector="printed"`` runs the equations
as printed, ``projector="consistent"`` uses the projector of the metric of the inverse (``I - J_M^+ J``); (E.30)
and (E.32) are consistent as printed, so the option changes LMKE (and the flexible-aware method) only.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from flexlib.models import kinematics as _kin

from . import pseudoinverse as _pinv
from ._redundancy_kernels import _clik_euler_k, _clik_rhs_k, _flex_wz_k, _quintic_k, _rigid_mc, _weighted_acc_k
from .pseudoinverse import (SINGULAR_TOL, SingularJacobianError, _matrix, _nonneg, _spd,  # noqa: F401
                            _vec, acceleration_solution, gmke_acceleration, manipulability, manipulability_damping,
                            null_projector, pinv, projector_defects, velocity_solution, weighted_pinv)

__all__ = ["METHODS", "PROJECTORS", "THESIS_BETA", *_pinv.__all__, "RigidArm", "rigid_arm", "CLIKSettings",
           "CLIKResult", "case_acceleration", "clik", "cartesian_quintic", "self_motion_range", "self_motion",
           "check_reachable", "FlexAware", "THESIS_X0", "THESIS_XF", "THESIS_T_MOVE", "THESIS_T_END"]

#: Redundancy resolution cases: (E.30), (E.31), (E.32), and the flexible-aware method (beyond the thesis).
METHODS = ("LMJA", "LMKE", "GMKE", "LMEE")
#: Readings of the null-space projector in the case equations (see the module docstring).
PROJECTORS = ("printed", "consistent")
#: Null-space damping of Sec. E.5.
THESIS_BETA = 5.0
#: Sec. E.5: start and goal of the Cartesian quintic (m), its duration and the simulated time (s).
THESIS_X0 = (3.0, 1.5)
THESIS_XF = (2.0, 2.0)
THESIS_T_MOVE = 0.5
THESIS_T_END = 2.0


# ------------------------------------------------------------------------------------------ rigid dynamics
@dataclass(frozen=True)
class RigidArm:
    """Rigid planar arm as lumped bodies: the rigid part of the assumed-modes model (Sec. E.3, E.5).

    Link i is a uniform rod (mass ``rod_mass[i]``, centre at half length), turning with the absolute angle θ_i and
    carrying the rotary inertia ``rot_inertia[i]`` (rod inertia about its centre plus hub inertia J_hi, plus the
    payload inertia on the last link), and a point mass ``tip_mass[i]`` at its tip (hub i+1, or the payload).

    Attributes
    ----------
    lengths, rod_mass, rot_inertia, tip_mass : tuple of float (n,)
        m, kg, kg m², kg.
    """

    lengths: tuple
    rod_mass: tuple
    rot_inertia: tuple
    tip_mass: tuple

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.lengths)

    def arrays(self):
        """The four parameter tuples as float arrays for the compiled kernels (M_rr, c_r of Sec. E.3)."""
        return tuple(np.asarray(a, dtype=float) for a in (self.lengths, self.rod_mass, self.rot_inertia,
                                                          self.tip_mass))

    def mc(self, q, qd):
        """Inertia matrix M_rr (E.23) and Coriolis/centripetal vector c_r of the rigid arm (Sec. E.3).

        ``M = Σ m Jᵀ J + Σ I jjᵀ`` over the point masses and rods, ``c = Σ m Jᵀ J̇ q̇`` (planar rotations add no
        velocity-product terms).

        Parameters
        ----------
        q : array_like (n,)
            Joint angles, rad.
        qd : array_like (n,)
            Joint rates, rad/s.

        Returns
        -------
        M : ndarray (n, n)
        c : ndarray (n,)
        """
        q, qd = _vec("q", q, self.n), _vec("qd", qd, self.n)
        M = np.empty((self.n, self.n))
        c = np.empty(self.n)
        _rigid_mc(q, qd, *self.arrays(), M, c)
        return M, c


def rigid_arm(arm) -> RigidArm:
    """:class:`RigidArm` of an :class:`~flexlib.lab.ArmParams` (the lab arm of Paper C used in Sec. E.5).

    Parameters
    ----------
    arm : ArmParams
        Lengths, rod masses ρ_i ℓ_i, link inertias, hub masses and inertias, payload.

    Returns
    -------
    RigidArm
    """
    n = arm.n_links
    rot = [arm.link_mass[i] * arm.length[i] ** 2 / 12.0 + arm.hub_inertias[i] for i in range(n)]
    rot[-1] += arm.payload_inertia
    tip = [arm.hub_masses_kg[i + 1] for i in range(n - 1)] + [arm.payload_kg]
    return RigidArm(tuple(float(v) for v in arm.length), tuple(float(v) for v in arm.link_mass),
                    tuple(float(v) for v in rot), tuple(float(v) for v in tip))


# ------------------------------------------------------------------------------------------ CLIK
@dataclass(frozen=True)
class CLIKSettings:
    """Settings of the acceleration-level CLIK of Fig. E.1 (Sec. E.5: β = 5, K_p = K_v = I).

    Attributes
    ----------
    method : {"LMJA", "LMKE", "GMKE", "LMEE"}
        Case (E.30), (E.31), (E.32), or the flexible-aware null-space term (beyond the thesis; needs
        ``flex=`` in :func:`clik`).
    beta : float
        Null-space damping β >= 0 (1/s).
    Kp, Kv : array_like (2, 2)
        Symmetric positive-definite gains (1/s², 1/s).
    projector : {"printed", "consistent"}
        Null-space projector reading (see the module docstring).
    damping : float
        Fixed damping factor λ of (E.22) (0: exact inverse; a singular Jacobian then raises).
    w0, lambda_max : float
        Manipulability rule (:func:`manipulability_damping`) when ``w0 > 0``; overrides ``damping`` below w0.
    """

    method: str = "LMJA"
    beta: float = THESIS_BETA
    Kp: tuple = ((1.0, 0.0), (0.0, 1.0))
    Kv: tuple = ((1.0, 0.0), (0.0, 1.0))
    projector: str = "printed"
    damping: float = 0.0
    w0: float = 0.0
    lambda_max: float = 0.0

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.projector not in PROJECTORS:
            raise ValueError(f"projector must be one of {PROJECTORS}, got {self.projector!r}")
        if not (np.isfinite(self.beta) and self.beta >= 0):
            raise ValueError(f"beta (null-space damping) must be finite and >= 0, got {self.beta!r}")
        for name in ("Kp", "Kv"):
            K = np.asarray(getattr(self, name), dtype=float)
            if K.shape != (2, 2) or not np.all(np.isfinite(K)):
                raise ValueError(f"{name} must be a finite 2x2 matrix, got {getattr(self, name)!r}")
            if not np.allclose(K, K.T) or np.linalg.eigvalsh(K).min() <= 0:
                raise ValueError(f"{name} must be symmetric positive definite, got {K.tolist()}")
        _nonneg("damping", self.damping)
        _nonneg("w0", self.w0)
        _nonneg("lambda_max", self.lambda_max)
        if self.w0 > 0 and self.lambda_max <= 0:
            raise ValueError("lambda_max must be > 0 when the manipulability rule is on (w0 > 0)")

    def gains(self):
        """K_p and K_v of Fig. E.1 as float arrays."""
        return np.asarray(self.Kp, dtype=float), np.asarray(self.Kv, dtype=float)


def case_acceleration(q, qd, x_d, xd_d, xdd_d, *, lengths, settings: CLIKSettings, rigid: RigidArm | None = None,
                      flex: Callable | None = None) -> np.ndarray:
    """Joint accelerations of the CLIK cases, Eqs. (E.30)-(E.32) (plain numpy; the reference of the kernel).

    ``b = ẍ_d + K_p(x_d - x) + K_v(ẋ_d - J q̇) - J̇ q̇``;
    LMJA: ``J⁺b - (I - J⁺J) β q̇``; LMKE: ``J_M⁺b - P β q̇`` with P = I - J⁺J (printed) or I - J_M⁺J;
    GMKE: ``J_M⁺b - (I - J_M⁺J)(M⁻¹c + βq̇)``; LMEE (beyond the thesis): ``J_W⁺b + P_W(z - βq̇)`` with the weight
    W and the task z returned by ``flex(q, qd)``.

    Parameters
    ----------
    q, qd : array_like (n,)
        Joint angles (rad) and rates (rad/s).
    x_d, xd_d, xdd_d : array_like (2,)
        Desired tip position, velocity and acceleration (m, m/s, m/s²).
    lengths : array_like (n,)
        Link lengths, m.
    settings : CLIKSettings
        Case, gains, β, projector reading, damping.
    rigid : RigidArm, optional
        Rigid dynamics for the kinetic-energy cases (required unless LMJA).
    flex : callable, optional
        ``flex(q, qd) -> (W, z)`` for LMEE.

    Returns
    -------
    ndarray (n,)
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    x = _kin.rigid_forward(q, lengths)
    J = _kin.rigid_jacobian(q, lengths)
    Jd = _kin.rigid_jacobian_dot(q, qd, lengths)
    Kp, Kv = settings.gains()
    lam = settings.damping
    if settings.w0 > 0:
        lam = max(lam, float(manipulability_damping(J, settings.w0, settings.lambda_max)))
    b = np.asarray(xdd_d) + Kp @ (np.asarray(x_d) - x) + Kv @ (np.asarray(xd_d) - J @ qd) - Jd @ qd
    n = q.size
    Jp = weighted_pinv(J, None, lam)
    PE = np.eye(n) - Jp @ J
    if settings.method == "LMJA":
        return Jp @ b + PE @ (-settings.beta * qd)
    if settings.method == "LMEE":
        if flex is None:
            raise ValueError("method 'LMEE' needs flex=(q, qd) -> (W, z)")
        W, z = flex(q, qd)
        JW = weighted_pinv(J, W, lam)
        P = PE if settings.projector == "printed" else np.eye(n) - JW @ J
        return JW @ b + P @ (z - settings.beta * qd)
    if rigid is None:
        raise ValueError(f"method {settings.method!r} needs the rigid dynamics (rigid=RigidArm)")
    M, c = rigid.mc(q, qd)
    JM = weighted_pinv(J, M, lam)
    PM = np.eye(n) - JM @ J
    if settings.method == "LMKE":
        P = PE if settings.projector == "printed" else PM
        return JM @ b + P @ (-settings.beta * qd)
    return JM @ b - PM @ (np.linalg.solve(M, c) + settings.beta * qd)


@dataclass(frozen=True)
class CLIKResult:
    """Joint trajectories of the CLIK (Fig. E.4) and the rigid tip motion they produce.

    Attributes
    ----------
    t : ndarray (K,)
        Times, s.
    q, qd, qdd : ndarray (K, n)
        Joint angles, rates, accelerations (rad, rad/s, rad/s²).
    x, x_des : ndarray (K, 2)
        Rigid tip position f(q) and the desired position, m.
    settings : CLIKSettings
    integrator : str
    info : dict
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    x: np.ndarray
    x_des: np.ndarray
    settings: CLIKSettings
    integrator: str
    info: dict = field(default_factory=dict)

    @property
    def tracking_error(self) -> np.ndarray:
        """|x_d - f(q)| over time, m."""
        return np.linalg.norm(self.x_des - self.x, axis=1)


def check_reachable(x_path, lengths) -> None:
    """Raise ``ValueError`` if any point of a tip path is outside the workspace annulus of the arm (Sec. E.5).

    Parameters
    ----------
    x_path : array_like (K, 2)
        Tip positions, m.
    lengths : array_like (n,)
        Link lengths, m.

    Returns
    -------
    None
    """
    L = np.asarray(lengths, dtype=float)
    X = np.atleast_2d(np.asarray(x_path, dtype=float))
    if not np.all(np.isfinite(X)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(X), axis=1))[0])
        raise ValueError(f"desired trajectory contains NaN or inf (sample {bad})")
    r = np.linalg.norm(X, axis=1)
    r_max = L.sum()
    r_min = max(0.0, 2 * L.max() - L.sum())
    bad = np.flatnonzero((r > r_max * (1 + 1e-12)) | (r < r_min * (1 - 1e-12)))
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"target unreachable: desired tip position {X[k].tolist()} m (sample {k}) has radius "
                         f"{r[k]:.4g} m outside the workspace [{r_min:.4g}, {r_max:.4g}] m")


def _desired(desired, t):
    out = desired(t)
    if len(out) != 3:
        raise ValueError("desired(t) must return (x, xd, xdd)")
    arrs = []
    for name, a in zip(("x_des", "xd_des", "xdd_des"), out):
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        if a.shape[0] != np.size(t) or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite with one row per time, got shape {a.shape}")
        arrs.append(a)
    return arrs


def clik(q0, desired, t_end: float, *, lengths, settings: CLIKSettings, rigid: RigidArm | None = None,
         integrator: str = "euler", dt: float = 1e-4, dt_out: float = 1e-3, qd0=None, flex: Callable | None = None,
         rtol: float = 1e-9, atol: float = 1e-11) -> CLIKResult:
    """Acceleration-level CLIK with redundancy resolution, Fig. E.1 and Eqs. (E.30)-(E.32).

    Parameters
    ----------
    q0 : array_like (n,)
        Start configuration, rad.
    desired : callable
        ``desired(t) -> (x, ẋ, ẍ)`` for an array of times, each (K, 2) (e.g. :func:`cartesian_quintic`).
    t_end : float
        Duration, s (> 0).
    lengths : array_like (n,)
        Link lengths, m.
    settings : CLIKSettings
        Case, gains, β, projector, damping.
    rigid : RigidArm, optional
        Rigid dynamics M_rr, c_r (needed for LMKE and GMKE).
    integrator : {"euler", "DOP853"}
        Forward Euler at ``dt`` (the thesis, compiled loop) or scipy's adaptive DOP853 at ``rtol``/``atol``.
    dt : float
        Euler step (thesis: 1e-4 s).
    dt_out : float
        Output interval (a multiple of ``dt`` for Euler), s.
    qd0 : array_like (n,), optional
        Start joint rates (default rest).
    flex : callable, optional
        ``flex(q, qd) -> (W, z)`` for the LMEE method (Python path, any integrator).
    rtol, atol : float
        DOP853 tolerances.

    Returns
    -------
    CLIKResult

    Raises
    ------
    ValueError
        Unreachable target (before integrating), NaN in the desired trajectory or the start state.
    SingularJacobianError
        The Jacobian became singular with no damping.
    """
    from flexlib.checks import positive

    t_end = positive("t_end", t_end)
    dt, dt_out = positive("dt", dt), positive("dt_out", dt_out)
    L = np.asarray(lengths, dtype=float)
    n = L.size
    q0 = _vec("q0", q0, n)
    qd0 = np.zeros(n) if qd0 is None else _vec("qd0", qd0, n)
    if settings.method in ("LMKE", "GMKE") and rigid is None:
        raise ValueError(f"method {settings.method!r} needs rigid=RigidArm (M_rr, c_r)")
    if settings.method == "LMEE" and flex is None:
        raise ValueError("method 'LMEE' needs flex=(q, qd) -> (W, z)")
    if rigid is not None and not np.allclose(rigid.lengths, L):
        raise ValueError("rigid.lengths must equal lengths")
    n_out = int(round(t_end / dt_out))
    t_out = np.arange(n_out + 1) * dt_out
    Xo, XDo, XDDo = _desired(desired, t_out)
    check_reachable(Xo, L)
    Kp, Kv = settings.gains()
    info = {"dt": dt}
    if integrator == "euler" and settings.method != "LMEE":
        every = int(round(dt_out / dt))
        if abs(every * dt - dt_out) > 1e-9 * dt_out:
            raise ValueError(f"dt_out must be a multiple of dt, got {dt_out} and {dt}")
        nsteps = n_out * every
        t_grid = np.arange(nsteps + 1) * dt
        Xd, Xdd, Xddd = _desired(desired, t_grid)
        check_reachable(Xd, L)
        Q, QD, QDD = np.empty((n_out + 1, n)), np.empty((n_out + 1, n)), np.empty((n_out + 1, n))
        ra = rigid.arrays()[1:] if rigid is not None else (np.zeros(n), np.ones(n), np.zeros(n))
        method = METHODS.index(settings.method)
        st = _clik_euler_k(q0, qd0, dt, nsteps, every, Xd, Xdd, Xddd, L, *ra, method,
                           PROJECTORS.index(settings.projector), float(settings.beta), Kp, Kv,
                           float(settings.damping) ** 2, float(settings.w0), float(settings.lambda_max), Q, QD, QDD)
        if st >= 0:
            raise SingularJacobianError(f"the Jacobian is singular at t = {st * dt:.4g} s and damping is 0: "
                                        "give damping > 0 or w0/lambda_max (Eq. (E.22))")
        if st < -1:
            raise FloatingPointError(f"CLIK diverged at t = {(-st - 2) * dt:.4g} s")
        info["nsteps"] = nsteps
    elif integrator in ("euler", "DOP853"):
        if settings.method != "LMEE":
            ra = rigid.arrays()[1:] if rigid is not None else (np.zeros(n), np.ones(n), np.zeros(n))
            kargs = (L, *ra, METHODS.index(settings.method), PROJECTORS.index(settings.projector),
                     float(settings.beta), Kp, Kv, float(settings.damping) ** 2, float(settings.w0),
                     float(settings.lambda_max))

            def rhs_at(t, y, x, xd, xdd):
                out = np.empty(2 * n)
                if _clik_rhs_k(np.ascontiguousarray(y), x, xd, xdd, *kargs, out) != 0:
                    raise SingularJacobianError(f"the Jacobian is singular at t = {t:.4g} s and damping is 0: "
                                                "give damping > 0 or w0/lambda_max (Eq. (E.22))")
                return out
        else:
            kw = (PROJECTORS.index(settings.projector), float(settings.beta), Kp, Kv, float(settings.damping) ** 2,
                  float(settings.w0), float(settings.lambda_max))

            def rhs_at(t, y, x, xd, xdd):
                q, qd = np.ascontiguousarray(y[:n]), np.ascontiguousarray(y[n:])
                W, z = flex(q, qd)
                acc = np.empty(n)
                if _weighted_acc_k(q, qd, x, xd, xdd, L, np.ascontiguousarray(W, dtype=float),
                                   np.ascontiguousarray(z, dtype=float), *kw, acc) != 0:
                    raise SingularJacobianError(f"the Jacobian is singular at t = {t:.4g} s and damping is 0: "
                                                "give damping > 0 or w0/lambda_max (Eq. (E.22))")
                return np.concatenate([y[n:], acc])

        at = getattr(desired, "at", None)        # a one-time evaluation without validation (cartesian_quintic)

        def rhs(t, y):
            if at is not None:
                return rhs_at(t, y, *at(float(t)))
            return rhs_at(t, y, *(a[0] for a in _desired(desired, np.array([t]))))

        y0 = np.concatenate([q0, qd0])
        if integrator == "euler":
            every = int(round(dt_out / dt))
            Y = np.empty((n_out + 1, 2 * n))
            y = y0.copy()
            for s in range(n_out * every + 1):
                if s % every == 0:
                    Y[s // every] = y
                if s < n_out * every:
                    y = y + dt * rhs(s * dt, y)
        else:
            from scipy.integrate import solve_ivp

            sol = solve_ivp(rhs, (0.0, t_out[-1]), y0, method="DOP853", t_eval=t_out, rtol=rtol, atol=atol)
            if not sol.success:
                raise FloatingPointError(f"DOP853 failed: {sol.message}")
            Y = sol.y.T
            info.update(nfev=sol.nfev, rtol=rtol, atol=atol)
        Q, QD = np.ascontiguousarray(Y[:, :n]), np.ascontiguousarray(Y[:, n:])
        # q̈ at the outputs from the desired motion evaluated on the whole output grid at once (equal to the
        # one-time evaluations of the integration to rounding, ~1e-15 relative)
        QDD = np.array([rhs_at(*a)[n:] for a in zip(t_out, Y, Xo, XDo, XDDo)])
    else:
        raise ValueError(f"integrator must be 'euler' or 'DOP853', got {integrator!r}")
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(QD)) and np.all(np.isfinite(QDD))):
        raise FloatingPointError("CLIK produced NaN or inf")
    return CLIKResult(t=t_out, q=Q, qd=QD, qdd=QDD, x=_kin.rigid_forward(Q, L), x_des=Xo, settings=settings,
                      integrator=integrator, info=info)


def cartesian_quintic(x0, xf, t_f: float) -> Callable:
    """Rest-to-rest Cartesian quintic from ``x0`` to ``xf`` in ``t_f`` (Fig. E.3), via :func:`flexlib.trajectory.quintic`.

    Parameters
    ----------
    x0, xf : array_like (2,)
        Start and goal tip positions, m (thesis: [3, 1.5] and [2, 2]).
    t_f : float
        Duration of the move, s (thesis: 0.5); the goal is held afterwards.

    Returns
    -------
    callable
        ``desired(t) -> (x, ẋ, ẍ)``, each (K, 2).
    """
    from . import trajectory

    x0, xf = _vec("x0", x0, 2), _vec("xf", xf, 2)
    coef = trajectory.quintic_coefficients(x0, xf, t_f)
    T = float(t_f)

    def desired(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.ndim != 1 or not np.all(np.isfinite(t)):
            raise ValueError(f"t must be a 1-D array of finite times (s), got {t!r}")
        x, xd, xdd = np.empty((t.size, 2)), np.empty((t.size, 2)), np.empty((t.size, 2))
        _quintic_k(coef, T, t, x, xd, xdd)        # compiled Horner form of trajectory.evaluate (equal to ~1e-15)
        return x, xd, xdd

    def at(t: float):
        """x, ẋ, ẍ (2,) each at one time t (the adaptive integrator's per-stage call; no validation)."""
        out = np.empty((3, 1, 2))
        _quintic_k(coef, T, np.array([t]), out[0], out[1], out[2])
        return out[0, 0], out[1, 0], out[2, 0]

    desired.at = at
    return desired


# ------------------------------------------------------------------------------------------ self-motion
def self_motion_range(x, lengths) -> tuple[float, float]:
    """Range of the absolute angle φ = q₁+q₂+q₃ of the last link for which the 3-link arm reaches ``x`` (Sec. E.5).

    The wrist ``w = x - ℓ₃[cos φ, sin φ]`` must lie in the annulus ``|ℓ₁ - ℓ₂| <= |w| <= ℓ₁ + ℓ₂`` of the first two
    links; for the lab arm and x₀ = [3, 1.5] m this is φ ∈ [-36.87°, 90°]. At both ends q₂ = 0 and the two elbow
    families meet: the self-motion manifold is one closed loop.

    Parameters
    ----------
    x : array_like (2,)
        Tip position, m.
    lengths : array_like (3,)
        Link lengths, m.

    Returns
    -------
    (phi_min, phi_max) : tuple of float
        rad; raises ``ValueError`` if x is unreachable or the admissible set is not one interval.
    """
    x = _vec("x", x, 2)
    L = _vec("lengths", lengths, 3)
    check_reachable(x[None], L)
    r, a = np.hypot(*x), np.arctan2(x[1], x[0])
    # |w|² = r² + ℓ₃² - 2 r ℓ₃ cos(φ - a)  must be <= (ℓ₁+ℓ₂)² and >= (ℓ₁-ℓ₂)²
    lo_c = (r**2 + L[2] ** 2 - (L[0] + L[1]) ** 2) / (2 * r * L[2])
    hi_c = (r**2 + L[2] ** 2 - (L[0] - L[1]) ** 2) / (2 * r * L[2])
    if hi_c < 1:
        raise ValueError("the self-motion set of x is not one interval of phi (inner boundary active); "
                         "parametrise by another angle")
    half = np.arccos(np.clip(lo_c, -1.0, 1.0))
    return float(a - half), float(a + half)


def self_motion(x, lengths, phi, elbow: int = 1) -> np.ndarray:
    """Joint angles on the self-motion manifold of ``x``: last-link angle φ and elbow sign (Sec. E.5).

    The range of φ is checked (:func:`self_motion_range`); the joint angles are
    :func:`flexlib.models.kinematics.planar3_ik`.

    Parameters
    ----------
    x : array_like (2,)
        Tip position, m.
    lengths : array_like (3,)
        Link lengths, m.
    phi : float or array_like (K,)
        Absolute angle of link 3, q₁ + q₂ + q₃, rad, inside :func:`self_motion_range`.
    elbow : {1, -1}
        Sign of q₂ (the two families of the two-link sub-chain).

    Returns
    -------
    ndarray (3,) or (K, 3)
        rad.

    Examples
    --------
    >>> q = self_motion([3.0, 1.5], [1.5, 1.5, 1.5], 0.3, elbow=-1)
    >>> import flexlib as fl
    >>> fl.kinematics.rigid_forward(q, [1.5, 1.5, 1.5]).round(12)
    array([3. , 1.5])
    """
    x = _vec("x", x, 2)
    L = _vec("lengths", lengths, 3)
    phi_arr = np.asarray(phi, dtype=float)        # NaN phi and a bad elbow are refused by planar3_ik
    lo, hi = self_motion_range(x, L)
    if np.any(phi_arr < lo - 1e-12) or np.any(phi_arr > hi + 1e-12):
        raise ValueError(f"phi must be in [{lo:.6g}, {hi:.6g}] rad (self-motion range of x), got {phi!r}")
    return _kin.planar3_ik(x, phi_arr, L, elbow)


class FlexAware:
    """Weight and task of the flexible-model-aware null-space method "LMEE" (beyond the thesis).

    The elastic coordinates of (E.8) are driven by ``f = -(M_fr q̈_r + c_f)``; their quasi-static response
    ``q_f ≈ K_ff⁻¹ f`` stores the elastic energy ``½ fᵀ K_ff⁻¹ f``. Minimising it plus a small kinetic-energy
    regularisation over the task-consistent accelerations is (E.14) with

    ``W = M_rf K_ff⁻¹ M_fr + γ s M_rr``,  ``z = -W⁻¹ M_rf K_ff⁻¹ c_f``,

    ``s = tr(M_rf K_ff⁻¹ M_fr) / tr(M_rr)`` making γ dimensionless. M_rf, c_f come from the assumed-modes model at
    q_f = 0 (the configuration-dependent coupling, modes frozen at the model's q_r0).

    Parameters
    ----------
    model : AssumedModesModel
        Flexible model (Paper C) whose coupling is used.
    gamma : float
        Regularisation γ > 0 (default 0.1).
    """

    def __init__(self, model, gamma: float = 0.1):
        if not (np.isfinite(gamma) and gamma > 0):
            raise ValueError(f"gamma must be finite and > 0, got {gamma!r}")
        self.model, self.gamma = model, float(gamma)
        n, N = model.n_links, model.N
        self._n, self._N = n, N
        self._Kinv = 1.0 / np.asarray(model.k_diag, dtype=float)[n:]
        self._M, self._c, self._g = np.empty((N, N)), np.empty(N), np.empty(N)
        self._q, self._qd = np.zeros(N), np.zeros(N)
        self._mcg = model.kernels.mcg        # compiled (numba backend) or the generated Python code (python backend)

    def __call__(self, q, qd):
        """W and z at joint state (q, q̇) (beyond the thesis; see the class docstring).

        Parameters
        ----------
        q, qd : array_like (n,)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        W : ndarray (n, n)
        z : ndarray (n,)
        """
        n = self._n
        W, z = np.empty((n, n)), np.empty(n)
        self._wz(q, qd, W, z)
        return W, z

    def _wz(self, q, qd, W, z):
        n = self._n
        self._q[:n], self._qd[:n] = q, qd
        self._mcg(self._q, self._qd, self.model.params, self._M, self._c, self._g)
        if not _flex_wz_k(self._M, self._c, n, self._Kinv, self.gamma, W, z):     # compiled, Cholesky
            raise FloatingPointError("the LMEE weight W is not positive definite")

    def batch(self, Q, QD):
        """W and z at many joint states at once (the CLIK's accelerations at its output times).

        Beyond the thesis. The same as :meth:`__call__` per state.

        Parameters
        ----------
        Q, QD : array_like (K, n)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        W : ndarray (K, n, n)
        z : ndarray (K, n)
        """
        n = self._n
        Q, QD = np.asarray(Q, dtype=float), np.asarray(QD, dtype=float)
        W, z = np.empty((len(Q), n, n)), np.empty((len(Q), n))
        for k in range(len(Q)):
            self._wz(Q[k], QD[k], W[k], z[k])
        return W, z


# ------------------------------------------------------------------------------------------ re-exports
#: The study (:mod:`flexlib.studies.redundancy_study`) and the figures (:mod:`flexlib.control.redundancy_plots`):
#: their names stay importable from here, loaded on first use (the study imports this module).
_REEXPORTS = {"flexlib.studies.redundancy_study": ("joint_limits", "flexible_response", "vibration_metrics",
                                                    "weak_vibration_frequency", "study_configs", "robustness_cases",
                                                    "simulate_case", "run_case", "robustness_case",
                                                    "robustness_group", "robustness_study", "robustness_summary",
                                                    "variance_decomposition", "_MODEL_CACHE", "_CLIK_CACHE",
                                                    "_model_for", "_clik_for"),
              "flexlib.control.redundancy_plots": ("plot_cartesian", "plot_joints", "plot_deflections")}
_REEXPORTED = {name: mod for mod, names in _REEXPORTS.items() for name in names}
__all__ += [name for name in _REEXPORTED if not name.startswith("_")]


def __getattr__(name: str):
    """The study's and the figures' names, imported from their modules on first access (beyond the thesis).

    Parameters
    ----------
    name : str
        Attribute name.

    Returns
    -------
    object
    """
    if name in _REEXPORTED:
        return getattr(importlib.import_module(_REEXPORTED[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_REEXPORTED))
