"""Redundancy resolution and closed-loop inverse kinematics of Paper E, Eqs. (E.9)-(E.32), Fig. E.1.

The planar three-link arm positions its tip (m = 2) with n = 3 joints, one redundant degree of freedom. This
module holds

* the pseudoinverse family: plain, weighted (E.17), damped weighted (E.22), and the null-space "projectors"
  ``I - J_W^+ J`` with a check of what they are (:func:`projector_defects`);
* the velocity- and acceleration-level solutions (E.9), (E.10), (E.15), (E.16), (E.20), (E.21), and the
  kinetic-energy solutions (E.25), (E.28), (E.29);
* the rigid inertia ``M_rr`` and Coriolis vector ``c_r`` of the arm (:class:`RigidArm`; equal to the rigid part of
  the assumed-modes model, ``tests/test_redundancy.py``);
* the acceleration-level CLIK of Fig. E.1 with the three cases LMJA (E.30), LMKE (E.31), GMKE (E.32), integrated by
  the thesis's forward Euler at 1e-4 s (compiled loop) or by scipy's DOP853;
* the self-motion manifold of a tip position (the one-parameter family of start configurations).

The printed case equations mix metrics in (E.31): the task part uses the inertia-weighted inverse ``J_M^+`` while
the null-space damping uses the Euclidean projector ``I - J^+ J``. That product is still a projector onto the null
space of J (idempotent, ``J P = 0``) and orthogonal in the Euclidean metric, not in the kinetic-energy metric, so the
task is still tracked exactly and only the damping direction changes. ``projector="printed"`` runs the equations
as printed, ``projector="consistent"`` uses the projector of the metric of the inverse (``I - J_M^+ J``); (E.30)
and (E.32) are consistent as printed, so the option changes LMKE (and the flexible-aware method) only.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from flexlib.models import kinematics as _kin

__all__ = ["METHODS", "PROJECTORS", "THESIS_BETA", "SingularJacobianError", "weighted_pinv", "pinv",
           "null_projector", "projector_defects", "velocity_solution", "acceleration_solution",
           "gmke_acceleration", "manipulability", "manipulability_damping", "RigidArm", "rigid_arm",
           "CLIKSettings", "CLIKResult", "case_acceleration", "clik", "cartesian_quintic", "self_motion_range",
           "self_motion", "check_reachable"]

#: Redundancy resolution cases: (E.30), (E.31), (E.32), and the flexible-aware method (beyond the thesis).
METHODS = ("LMJA", "LMKE", "GMKE", "LMEE")
#: Readings of the null-space projector in the case equations (see the module docstring).
PROJECTORS = ("printed", "consistent")
#: Null-space damping of Sec. E.5.
THESIS_BETA = 5.0
#: Below this ratio of det(J W^-1 J^T) to the product of its diagonal the undamped inverse is refused.
SINGULAR_TOL = 1e-10


class SingularJacobianError(ValueError):
    """The Jacobian lost rank and no damping was requested (Eq. (E.17) is undefined there)."""


# ------------------------------------------------------------------------------------------ pseudoinverses
def _matrix(name, A, ndim_min=2):
    A = np.asarray(A, dtype=float)
    if A.ndim < ndim_min:
        raise ValueError(f"{name} must be a matrix (at least 2-D), got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError(f"{name} contains NaN or inf")
    return A


def _spd(name, W, n):
    W = _matrix(name, W)
    if W.shape[-2:] != (n, n):
        raise ValueError(f"{name} must be {n}x{n}, got {W.shape}")
    if not np.allclose(W, np.swapaxes(W, -1, -2), rtol=1e-10, atol=1e-12 * np.abs(W).max()):
        raise ValueError(f"{name} must be symmetric positive definite, got a non-symmetric matrix")
    if np.linalg.eigvalsh(W).min() <= 0:
        raise ValueError(f"{name} must be symmetric positive definite, got eigenvalues "
                         f"{np.linalg.eigvalsh(W).min():.3g} <= 0")
    return W


def weighted_pinv(J, W=None, damping=0.0) -> np.ndarray:
    """Weighted (damped) pseudoinverse ``W⁻¹Jᵀ(J W⁻¹ Jᵀ + damping² I)⁻¹``, Eqs. (E.17) and (E.22).

    With ``W = None`` (identity) and ``damping = 0`` this is the Moore-Penrose pseudoinverse J⁺ of a full-row-rank
    J used in (E.9), (E.10); with ``W = M_rr`` it is the inertia-weighted inverse J_M⁺ of (E.26).

    Parameters
    ----------
    J : array_like (..., m, n)
        Jacobian(s), m <= n (leading dimensions are vectorised).
    W : array_like (..., n, n), optional
        Symmetric positive-definite weight (default identity).
    damping : float
        Damping (singularity-robustness) factor λ >= 0 of (E.22).

    Returns
    -------
    ndarray (..., n, m)

    Raises
    ------
    SingularJacobianError
        ``damping == 0`` and ``J W⁻¹ Jᵀ`` is singular (J lost rank).

    Examples
    --------
    >>> J = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    >>> np.allclose(weighted_pinv(J), np.linalg.pinv(J))
    True
    """
    J = _matrix("J", J)
    m, n = J.shape[-2:]
    if m > n:
        raise ValueError(f"J must have no more rows than columns (m <= n), got {m}x{n}")
    lam = float(damping)
    if not np.isfinite(lam) or lam < 0:
        raise ValueError(f"damping must be finite and >= 0, got {damping!r}")
    if W is None:
        WinvJt = np.swapaxes(J, -1, -2)
    else:
        W = _spd("W", W, n)
        WinvJt = np.linalg.solve(W, np.swapaxes(J, -1, -2))
    A = J @ WinvJt
    if lam == 0.0:
        scale = np.prod(np.diagonal(A, axis1=-2, axis2=-1), axis=-1)       # Hadamard bound of det(A)
        det = np.linalg.det(A)
        if np.any(np.abs(det) <= SINGULAR_TOL * np.maximum(scale, 1e-300)):
            raise SingularJacobianError("J W^-1 J^T is singular (the Jacobian lost rank): give damping > 0 "
                                        "(Eq. (E.22)) or move away from the singular configuration")
    else:
        A = A + lam**2 * np.eye(m)
    return np.swapaxes(np.linalg.solve(A, np.swapaxes(WinvJt, -1, -2)), -1, -2)


def pinv(J, damping=0.0) -> np.ndarray:
    """Pseudoinverse J⁺ = Jᵀ(JJᵀ + damping² I)⁻¹ of Eqs. (E.9), (E.10) (damped: (E.22) with W = I).

    Parameters
    ----------
    J : array_like (..., m, n)
        Jacobian(s).
    damping : float
        Damping factor λ >= 0.

    Returns
    -------
    ndarray (..., n, m)
    """
    return weighted_pinv(J, None, damping)


def null_projector(J, W=None, damping=0.0) -> np.ndarray:
    """``I - J_W⁺ J``, the null-space term of Eqs. (E.9), (E.15), (E.20) (and their acceleration forms).

    For ``damping = 0`` this is a projector onto the null space of J, orthogonal in the metric W. For damping > 0
    it is not a projector (see :func:`projector_defects`).

    Parameters
    ----------
    J : array_like (..., m, n)
        Jacobian(s).
    W : array_like (..., n, n), optional
        Weight of the inverse (default identity).
    damping : float
        Damping factor λ >= 0 of (E.22).

    Returns
    -------
    ndarray (..., n, n)
    """
    J = _matrix("J", J)
    return np.eye(J.shape[-1]) - weighted_pinv(J, W, damping) @ J


def projector_defects(P, J, W=None) -> dict:
    """How far ``P`` is from a W-orthogonal projector onto the null space of J (Sec. E.4).

    Parameters
    ----------
    P : array_like (n, n)
        Candidate projector.
    J : array_like (m, n)
        Jacobian.
    W : array_like (n, n), optional
        Metric in which P should be self-adjoint (default identity: Euclidean).

    Returns
    -------
    dict
        ``idempotent`` = ‖P² - P‖, ``nullspace`` = ‖J P‖ / ‖J‖, ``self_adjoint`` = ‖W P - (W P)ᵀ‖ / ‖W‖
        (spectral norms; all zero for a W-orthogonal null-space projector), and ``rank`` of P.
    """
    P, J = _matrix("P", P), _matrix("J", J)
    n = P.shape[-1]
    W = np.eye(n) if W is None else _spd("W", W, n)
    WP = W @ P
    return {"idempotent": float(np.linalg.norm(P @ P - P, 2)),
            "nullspace": float(np.linalg.norm(J @ P, 2) / np.linalg.norm(J, 2)),
            "self_adjoint": float(np.linalg.norm(WP - WP.T, 2) / np.linalg.norm(W, 2)),
            "rank": int(np.linalg.matrix_rank(P, tol=1e-8))}


def _vec(name, x, n):
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (n,):
        raise ValueError(f"{name} must have {n} entries in its last axis, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains NaN or inf")
    return x


def velocity_solution(J, xdot, *, z1=None, W=None, damping=0.0) -> np.ndarray:
    """Joint velocities ``J_W⁺ ẋ + (I - J_W⁺ J) z_1``, Eqs. (E.9), (E.15), (E.20).

    The minimiser of ½(q̇ - z₁)ᵀW(q̇ - z₁) subject to J q̇ = ẋ (E.11), (E.13); with damping the minimiser of
    (E.18) with the damping factor as printed in (E.22) (see the erratum on the factor ½ in the notebook).

    Parameters
    ----------
    J : array_like (m, n)
        Jacobian.
    xdot : array_like (m,)
        Task velocity, m/s.
    z1 : array_like (n,), optional
        Secondary-task joint velocity (default zero: minimum-norm solution).
    W : array_like (n, n), optional
        Weight (default identity).
    damping : float
        Damping factor λ >= 0.

    Returns
    -------
    ndarray (n,)
    """
    J = _matrix("J", J)
    m, n = J.shape[-2:]
    Jp = weighted_pinv(J, W, damping)
    out = Jp @ _vec("xdot", xdot, m)
    if z1 is not None:
        out = out + (np.eye(n) - Jp @ J) @ _vec("z1", z1, n)
    return out


def acceleration_solution(J, Jdot, qd, xddot, *, z2=None, W=None, damping=0.0) -> np.ndarray:
    """Joint accelerations ``J_W⁺(ẍ - J̇ q̇) + (I - J_W⁺ J) z_2``, Eqs. (E.10), (E.16), (E.21).

    Parameters
    ----------
    J, Jdot : array_like (m, n)
        Jacobian and its time derivative.
    qd : array_like (n,)
        Joint velocities, rad/s.
    xddot : array_like (m,)
        Task acceleration, m/s².
    z2 : array_like (n,), optional
        Secondary-task acceleration (default zero: minimum-norm acceleration).
    W : array_like (n, n), optional
        Weight (default identity).
    damping : float
        Damping factor λ >= 0.

    Returns
    -------
    ndarray (n,)
    """
    J, Jdot = _matrix("J", J), _matrix("Jdot", Jdot)
    m, n = J.shape[-2:]
    Jp = weighted_pinv(J, W, damping)
    out = Jp @ (_vec("xddot", xddot, m) - Jdot @ _vec("qd", qd, n))
    if z2 is not None:
        out = out + (np.eye(n) - Jp @ J) @ _vec("z2", z2, n)
    return out


def gmke_acceleration(J, Jdot, qd, xddot, M, c, *, beta=0.0, damping=0.0) -> np.ndarray:
    """Global kinetic-energy minimisation, Eq. (E.28), with null-space damping β, Eq. (E.29).

    ``q̈ = J_M⁺(ẍ - J̇q̇) - (I - J_M⁺J)(M⁻¹c + βq̇)``: (E.16) with W = M_rr and z₂ = -M⁻¹c - βq̇, the minimiser of
    ½ τᵀM⁻¹τ (E.27) with τ = M q̈ + c (gravity left out as in the thesis).

    Parameters
    ----------
    J, Jdot : array_like (m, n)
        Jacobian and its derivative.
    qd : array_like (n,)
        Joint velocities, rad/s.
    xddot : array_like (m,)
        Task acceleration, m/s².
    M : array_like (n, n)
        Rigid inertia matrix M_rr, kg m².
    c : array_like (n,)
        Rigid Coriolis and centripetal vector c_r, N m.
    beta : float
        Null-space damping β >= 0, 1/s.
    damping : float
        Damping factor λ >= 0 of (E.22).

    Returns
    -------
    ndarray (n,)
    """
    beta = _nonneg("beta", beta)
    M = _spd("M", M, np.shape(J)[-1])
    z2 = -np.linalg.solve(M, _vec("c", c, M.shape[-1])) - beta * np.asarray(qd, dtype=float)
    return acceleration_solution(J, Jdot, qd, xddot, z2=z2, W=M, damping=damping)


def _nonneg(name, x):
    x = float(x)
    if not np.isfinite(x) or x < 0:
        raise ValueError(f"{name} must be finite and >= 0, got {x!r}")
    return x


def manipulability(J) -> np.ndarray:
    """Yoshikawa's manipulability ``w = √det(J Jᵀ)`` (beyond the thesis: the singularity measure for λ).

    Parameters
    ----------
    J : array_like (..., m, n)
        Jacobian(s).

    Returns
    -------
    ndarray (...)
        m² for the planar tip Jacobian.
    """
    J = _matrix("J", J)
    return np.sqrt(np.maximum(np.linalg.det(J @ np.swapaxes(J, -1, -2)), 0.0))


def manipulability_damping(J, w0: float, lambda_max: float) -> np.ndarray:
    """Damping factor λ of (E.22) by the manipulability rule (beyond the thesis; Nakamura and Hanafusa 1986).

    ``λ = λ_max (1 - w/w₀)`` for ``w < w₀`` and 0 otherwise, so the exact inverse is used away from singularities
    and the damping grows smoothly to λ_max at a singularity.

    Parameters
    ----------
    J : array_like (..., m, n)
        Jacobian(s).
    w0 : float
        Manipulability below which damping starts (> 0), m².
    lambda_max : float
        Damping at the singularity (> 0), m.

    Returns
    -------
    ndarray (...)
    """
    if not (np.isfinite(w0) and w0 > 0):
        raise ValueError(f"w0 must be finite and > 0, got {w0!r}")
    if not (np.isfinite(lambda_max) and lambda_max > 0):
        raise ValueError(f"lambda_max must be finite and > 0, got {lambda_max!r}")
    w = manipulability(J)
    return np.where(w < w0, lambda_max * (1.0 - w / w0), 0.0)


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


# ------------------------------------------------------------------------------------------ compiled kernels
from ._redundancy_kernels import (_clik_euler_k, _clik_rhs_k, _rigid_mc,  # noqa: E402
                                  _weighted_acc_k)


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
    Xo, _, _ = _desired(desired, t_out)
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

            def rhs(t, y):
                x, xd, xdd = (a[0] for a in _desired(desired, np.array([t])))
                out = np.empty(2 * n)
                if _clik_rhs_k(np.ascontiguousarray(y), x, xd, xdd, *kargs, out) != 0:
                    raise SingularJacobianError(f"the Jacobian is singular at t = {t:.4g} s and damping is 0: "
                                                "give damping > 0 or w0/lambda_max (Eq. (E.22))")
                return out
        else:
            kw = (PROJECTORS.index(settings.projector), float(settings.beta), Kp, Kv, float(settings.damping) ** 2,
                  float(settings.w0), float(settings.lambda_max))

            def rhs(t, y):
                x, xd, xdd = (a[0] for a in _desired(desired, np.array([t])))
                q, qd = np.ascontiguousarray(y[:n]), np.ascontiguousarray(y[n:])
                W, z = flex(q, qd)
                acc = np.empty(n)
                if _weighted_acc_k(q, qd, x, xd, xdd, L, np.ascontiguousarray(W, dtype=float),
                                   np.ascontiguousarray(z, dtype=float), *kw, acc) != 0:
                    raise SingularJacobianError(f"the Jacobian is singular at t = {t:.4g} s and damping is 0: "
                                                "give damping > 0 or w0/lambda_max (Eq. (E.22))")
                return np.concatenate([y[n:], acc])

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
        QDD = np.array([rhs(t, y)[n:] for t, y in zip(t_out, Y)])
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

    def desired(t):
        return trajectory.evaluate(coef, t_f, np.atleast_1d(np.asarray(t, dtype=float)))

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
    if elbow not in (1, -1):
        raise ValueError(f"elbow must be 1 or -1, got {elbow!r}")
    x = _vec("x", x, 2)
    L = _vec("lengths", lengths, 3)
    phi_arr = np.asarray(phi, dtype=float)
    if not np.all(np.isfinite(phi_arr)):
        raise ValueError("phi contains NaN or inf")
    lo, hi = self_motion_range(x, L)
    if np.any(phi_arr < lo - 1e-12) or np.any(phi_arr > hi + 1e-12):
        raise ValueError(f"phi must be in [{lo:.6g}, {hi:.6g}] rad (self-motion range of x), got {phi!r}")
    wx = x[0] - L[2] * np.cos(phi_arr)
    wy = x[1] - L[2] * np.sin(phi_arr)
    c2 = np.clip((wx**2 + wy**2 - L[0] ** 2 - L[1] ** 2) / (2 * L[0] * L[1]), -1.0, 1.0)
    q2 = elbow * np.arccos(c2)
    q1 = np.arctan2(wy, wx) - np.arctan2(L[1] * np.sin(q2), L[0] + L[1] * np.cos(q2))
    q3 = phi_arr - q1 - q2
    return np.stack([q1, q2, q3], axis=-1)


# ------------------------------------------------------------------------------------------ flexible response, study
__all__ += ["FlexAware", "joint_limits", "flexible_response", "vibration_metrics", "weak_vibration_frequency",
            "study_configs", "robustness_cases", "simulate_case", "run_case", "robustness_case", "robustness_study", "THESIS_X0", "THESIS_XF",
            "THESIS_T_MOVE", "THESIS_T_END"]

#: Sec. E.5: start and goal of the Cartesian quintic (m), its duration and the simulated time (s).
THESIS_X0 = (3.0, 1.5)
THESIS_XF = (2.0, 2.0)
THESIS_T_MOVE = 0.5
THESIS_T_END = 2.0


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
        self._mcg = model.kernels.mcg if getattr(model, "backend", "python") == "numba" else None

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
        self._q[:n], self._qd[:n] = q, qd
        if self._mcg is not None:
            self._mcg(self._q, self._qd, self.model.params, self._M, self._c, self._g)
            M, c = self._M, self._c
        else:
            M, c, _ = self.model.mcg(self._q, self._qd)
        Mrr, Mrf, cf = M[:n, :n], M[:n, n:], c[n:]
        B = Mrf * self._Kinv
        Wf = B @ Mrf.T
        W = Wf + self.gamma * np.trace(Wf) / np.trace(Mrr) * Mrr
        return W, -np.linalg.solve(W, B @ cf)


def joint_limits(arm) -> dict:
    """Link-side joint limits of the lab arm from the motor and gearbox data (Tables 4.2, 4.3).

    Parameters
    ----------
    arm : ArmParams
        Gear ratios, motor peak torques and rated speeds, gearbox maximum torques.

    Returns
    -------
    dict
        ``speed`` (rad/s) = rated motor speed / gear ratio; ``torque`` (N m) = min(gear ratio x motor peak torque,
        gearbox maximum torque).
    """
    gear = np.asarray(arm.gear_ratio, dtype=float)
    speed = np.asarray(arm.motor_rated_speed_rpm, dtype=float) * 2 * np.pi / 60 / gear
    torque = np.minimum(gear * np.asarray(arm.motor_peak_torque, dtype=float),
                        np.asarray(arm.gearbox_max_torque, dtype=float))
    return {"speed": speed, "torque": torque}


def flexible_response(model, res: CLIKResult, *, method: str = "rk4", substeps: int = 1):
    """Flexible response (E.8) of the arm to the CLIK joint motion (Fig. E.1, Fig. E.5).

    Parameters
    ----------
    model : AssumedModesModel
        Flexible model; gravity on starts from the static equilibrium of q_f at the start configuration.
    res : CLIKResult
        Joint trajectories on a uniform grid.
    method : {"rk4", "rk8", "DOP853"}
        Integrator of ``model.simulate_prescribed``.
    substeps : int
        Fixed steps per output interval.

    Returns
    -------
    SimResult
    """
    return model.simulate_prescribed(res.t, res.q, res.qd, res.qdd, method=method, substeps=substeps)


def vibration_metrics(model, res: CLIKResult, sim, *, arm, t_move: float = THESIS_T_MOVE) -> dict:
    """Vibration, tracking and actuator metrics of one run (Figs. E.4, E.5; the metrics are beyond the thesis).

    ``e(t) = x_flex(t) - f(q_r(t))`` is the elastic end-effector offset. Residual vibration after the move is
    ``e(t) - e_s`` for ``t >= t_move`` with ``e_s`` the static offset at the final configuration (zero without
    gravity). Tip deflections are relative to their start value (the static sag when gravity is on).

    Parameters
    ----------
    model : AssumedModesModel
        The model that produced ``sim``.
    res : CLIKResult
        The CLIK run (joint motion, desired tip path).
    sim : SimResult
        Flexible response (:func:`flexible_response`).
    arm : ArmParams
        For the joint limits (Tables 4.2, 4.3).
    t_move : float
        End of the commanded move, s.

    Returns
    -------
    dict
        Scalars: ``ee_resid_rms``, ``ee_resid_peak``, ``ee_dev_peak``, ``ee_y_resid_p2p`` (m),
        ``track_rigid_max``, ``track_flex_rms`` (m), per joint i = 1..n ``w{i}_rms``, ``w{i}_peak`` (m),
        ``travel{i}`` (rad), ``qd{i}_peak`` (rad/s), ``qdd{i}_peak`` (rad/s²), ``tau{i}_peak`` (N m),
        ``tau{i}_ratio``, ``qd{i}_ratio`` (peak / limit), ``q{i}_final`` (rad).
    """
    n = model.n_links
    t = res.t
    x_flex = model.tip_positions(sim.q)[:, -1]
    e = x_flex - res.x
    if np.any(model.gravity_vector != 0):
        qf_s = model.static_equilibrium(res.q[-1])
        e_s = model.tip_positions(np.concatenate([res.q[-1], qf_s]))[-1] - res.x[-1]
    else:
        e_s = np.zeros(2)
    after = t >= t_move - 1e-12
    er = np.linalg.norm(e[after] - e_s, axis=1)
    w = model.tip_deflections(sim.q)
    w = w - w[0]
    lim = joint_limits(arm)
    tau = np.abs(sim.info["joint_torque"])
    out = {"ee_resid_rms": float(np.sqrt(np.mean(er**2))), "ee_resid_peak": float(er.max()),
           "ee_dev_peak": float(np.linalg.norm(e - e[0], axis=1).max()),
           "ee_y_resid_p2p": float(np.ptp(x_flex[after, 1])),
           "track_rigid_max": float(res.tracking_error.max()),
           "track_flex_rms": float(np.sqrt(np.mean(np.sum((res.x_des - x_flex) ** 2, axis=1))))}
    for i in range(n):
        k = i + 1
        out[f"w{k}_rms"] = float(np.sqrt(np.mean(w[:, i] ** 2)))
        out[f"w{k}_peak"] = float(np.abs(w[:, i]).max())
        out[f"travel{k}"] = float(np.sum(np.abs(np.diff(res.q[:, i]))))
        out[f"qd{k}_peak"] = float(np.abs(res.qd[:, i]).max())
        out[f"qdd{k}_peak"] = float(np.abs(res.qdd[:, i]).max())
        out[f"tau{k}_peak"] = float(tau[:, i].max())
        out[f"tau{k}_ratio"] = out[f"tau{k}_peak"] / float(lim["torque"][i])
        out[f"qd{k}_ratio"] = out[f"qd{k}_peak"] / float(lim["speed"][i])
        out[f"q{k}_final"] = float(res.q[-1, i])
    return out


def weak_vibration_frequency(arm, q, n_modes: int = 2) -> float:
    """Lowest clamped-mass eigenfrequency of the arm at configuration q (Hz): a weak-vibration criterion.

    Beyond the thesis (Sec. E.5 cites a weak-vibration configuration without numbers): the first frequency of the
    configuration-dependent modes of Paper C (:func:`flexlib.modes.arm_modes`, the exact form of the lookup of
    :class:`flexlib.modes.ModeTable`). A higher value means a stiffer, faster-decaying configuration.

    Parameters
    ----------
    arm : ArmParams
        The arm.
    q : array_like (3,)
        Joint angles, rad.
    n_modes : int
        Modes per link.

    Returns
    -------
    float
    """
    from flexlib.models import modes as _modes

    return float(min(np.min(md.freq_hz) for md in _modes.arm_modes(arm, np.asarray(q, dtype=float), n_modes)))


def study_configs(n_configs: int, x0=THESIS_X0, lengths=(1.5, 1.5, 1.5)) -> list[dict]:
    """Start configurations along the self-motion manifold of x0, both elbow families (Sec. E.5; beyond the thesis).

    ``n_configs // 2`` per family at the mid-points of equal sub-intervals of the φ range of
    :func:`self_motion_range` (the ends, where the families meet at q₂ = 0, are left out).

    Parameters
    ----------
    n_configs : int
        Even number >= 2.
    x0 : array_like (2,)
        Start tip position, m.
    lengths : array_like (3,)
        Link lengths, m.

    Returns
    -------
    list of dict
        ``config`` (label), ``elbow``, ``phi`` (rad), ``q0`` (tuple, rad).
    """
    from flexlib.checks import count

    n_configs = count("n_configs", n_configs, minimum=2)
    if n_configs % 2:
        raise ValueError(f"n_configs must be even (two elbow families), got {n_configs}")
    lo, hi = self_motion_range(x0, lengths)
    k = n_configs // 2
    phis = lo + (np.arange(k) + 0.5) / k * (hi - lo)
    out = []
    for elbow in (1, -1):
        for phi in phis:
            q0 = self_motion(x0, lengths, phi, elbow)
            out.append({"config": f"{'up' if elbow < 0 else 'dn'}{np.degrees(phi):+06.1f}", "elbow": elbow,
                        "phi": float(phi), "q0": tuple(float(v) for v in q0)})
    return out


def robustness_cases(configs, methods=("LMJA", "LMKE", "GMKE"), projectors=PROJECTORS,
                     gravities=(True, False), *, fast: bool = False) -> list[dict]:
    """Cases of the robustness study: configuration x method x projector x gravity (beyond the thesis).

    Parameters
    ----------
    configs : list of dict
        From :func:`study_configs`.
    methods : sequence of str
        Cases of :data:`METHODS`.
    projectors : sequence of str
        Projector readings.
    gravities : sequence of bool
        Gravity on/off.
    fast : bool
        Coarser output grid (2 ms) for quick runs.

    Returns
    -------
    list of dict
        Picklable case dicts for :func:`run_case`.
    """
    return [{**c, "method": m, "projector": p, "gravity": bool(g), "fast": bool(fast)}
            for c in configs for m in methods for p in projectors for g in gravities]


_MODEL_CACHE: dict = {}
_CLIK_CACHE: dict = {}


def _model_for(q0, gravity, n_modes=2, payload_kg=2.0):
    from flexlib.models import amm
    from flexlib import lab

    key = (tuple(np.round(q0, 12)), bool(gravity), n_modes, payload_kg)
    if key not in _MODEL_CACHE:
        if len(_MODEL_CACHE) > 8:
            _MODEL_CACHE.clear()
        arm = lab.three_link_arm(payload_kg)
        _MODEL_CACHE[key] = (arm, amm.AssumedModesModel(arm, n_modes=n_modes, q_r0=np.asarray(q0),
                                                        gravity=None if gravity else (0.0, 0.0)))
    return _MODEL_CACHE[key]


def _clik_for(q0, method, projector, fast, arm, model):
    eff_proj = projector if method in ("LMKE", "LMEE") else "printed"    # LMJA, GMKE: both readings coincide
    key = (tuple(np.round(q0, 12)), method, eff_proj, fast, arm.payload_kg)
    if key not in _CLIK_CACHE:
        if len(_CLIK_CACHE) > 16:
            _CLIK_CACHE.clear()
        L = np.asarray(arm.length)
        des = cartesian_quintic(THESIS_X0, THESIS_XF, THESIS_T_MOVE)
        settings = CLIKSettings(method=method, projector=eff_proj)
        dt_out = 2e-3 if fast else 1e-3
        if method == "LMEE":
            res = clik(np.asarray(q0), des, THESIS_T_END, lengths=L, settings=settings, integrator="DOP853",
                       dt_out=dt_out, flex=FlexAware(model), rtol=1e-8, atol=1e-10)
        else:
            res = clik(np.asarray(q0), des, THESIS_T_END, lengths=L, settings=settings, rigid=rigid_arm(arm),
                       dt_out=dt_out)
        _CLIK_CACHE[key] = res
    return _CLIK_CACHE[key]


def simulate_case(q0, method: str, *, projector: str = "printed", gravity: bool = True, fast: bool = False):
    """CLIK (Fig. E.1, Sec. E.5 task) and the flexible response (E.8) of one start configuration and method.

    Models and CLIK runs are cached per process (the CLIK does not depend on gravity).

    Parameters
    ----------
    q0 : array_like (3,)
        Start configuration on the self-motion manifold of x0, rad.
    method : str
        One of :data:`METHODS`.
    projector : {"printed", "consistent"}
        Projector reading.
    gravity : bool
        Gravity on (static equilibrium start) or off.
    fast : bool
        2 ms output grid with two RK4 substeps instead of 1 ms.

    Returns
    -------
    res : CLIKResult
    sim : SimResult
    model : AssumedModesModel
    metrics : dict
        :func:`vibration_metrics`.
    """
    q0 = np.asarray(q0, dtype=float)
    arm, model = _model_for(q0, gravity)
    res = _clik_for(q0, method, projector, fast, arm, model)
    sim = flexible_response(model, res, substeps=2 if fast else 1)
    return res, sim, model, vibration_metrics(model, res, sim, arm=arm)


def run_case(case: dict) -> dict:
    """One case of the robustness study: CLIK (Fig. E.1) + flexible response (E.8) + metrics (beyond the thesis).

    Parameters
    ----------
    case : dict
        ``config``, ``q0``, ``method``, ``projector``, ``gravity`` (bool), optional ``fast``, ``phi``, ``elbow``.

    Returns
    -------
    dict
        The case labels, :func:`vibration_metrics`, and ``f_low_final_hz`` (the weak-vibration criterion at the
        final configuration).
    """
    res, sim, model, met = simulate_case(case["q0"], case["method"], projector=case["projector"],
                                         gravity=case["gravity"], fast=bool(case.get("fast", False)))
    labels = {k: case[k] for k in ("config", "method", "projector", "gravity")}
    labels.update(elbow=case.get("elbow", 0), phi_deg=float(np.degrees(case.get("phi", np.nan))))
    labels.update({f"q{i + 1}_start": float(v) for i, v in enumerate(case["q0"])})
    return {**labels, **met, "f_low_final_hz": weak_vibration_frequency(model.arm, res.q[-1])}


def robustness_case(**case) -> dict:
    """:func:`run_case` in the keyword form of the shared sweep runner (beyond the thesis).

    Parameters
    ----------
    **case
        The case dict of :func:`robustness_cases` as keywords.

    Returns
    -------
    dict
        The results of :func:`run_case` without the case's own entries.
    """
    out = run_case(case)
    return {k: v for k, v in out.items() if k not in case}


def robustness_study(cases, *, scheduler=None, **kwargs):
    """Run the robustness cases and return one row per case (beyond the thesis; the claim of Sec. E.6 tested).

    Uses the shared Dask runner ``flexlib.sweep.run_sweep`` when it exists, else a plain loop.

    Parameters
    ----------
    cases : list of dict
        From :func:`robustness_cases`.
    scheduler : optional
        Passed to the sweep runner (address or client); ``"serial"`` forces the plain loop.
    **kwargs
        Further options of the sweep runner.

    Returns
    -------
    pandas.DataFrame
    """
    import importlib.util

    import pandas as pd

    cases = list(cases)
    # LMJA and GMKE are metric-consistent as printed: both projector readings are the same run, computed once
    def key(c):
        p = c["projector"] if c["method"] in ("LMKE", "LMEE") else "printed"
        return (c["config"], c["method"], p, bool(c["gravity"]))

    unique = {}
    for c in cases:
        unique.setdefault(key(c), {**c, "projector": key(c)[2]})
    todo = list(unique.values())
    if scheduler != "serial" and importlib.util.find_spec("flexlib.sweep") is not None:
        from flexlib.workbook import sweep

        kwargs.setdefault("progress", False)
        try:
            done = sweep.run_sweep(robustness_case, todo, scheduler=scheduler, name="E_robustness", **kwargs)
        except RuntimeError as exc:          # a local cluster that cannot start (e.g. an overloaded machine)
            if scheduler is not None:
                raise
            print(f"robustness_study: local Dask cluster failed ({exc}); running in-process instead")
            done = sweep.run_sweep(robustness_case, todo, scheduler="synchronous", name="E_robustness", **kwargs)
        if not done["ok"].all():
            raise RuntimeError("robustness cases failed: " + "; ".join(done.loc[~done["ok"], "error"].astype(str)))
        done = done.drop(columns=["ok", "error"])
    else:
        done = pd.DataFrame([run_case(c) for c in todo])
    by_key = {(r["config"], r["method"], r["projector"], bool(r["gravity"])): r for r in done.to_dict("records")}
    rows = [{**by_key[key(c)], "projector": c["projector"]} for c in cases]
    return pd.DataFrame(rows).drop(columns=["q0", "fast"], errors="ignore")


# ------------------------------------------------------------------------------------------ summaries and plots
__all__ += ["robustness_summary", "variance_decomposition", "plot_cartesian", "plot_joints", "plot_deflections"]


def robustness_summary(df, metric: str = "ee_resid_rms", baseline: str = "LMJA"):
    """Per method, gravity and projector: in how many configurations ``metric`` is below the baseline's, and the
    median and spread of the relative change (beyond the thesis: the Sec. E.6 claim as a hypothesis).

    Parameters
    ----------
    df : pandas.DataFrame
        Robustness table (:func:`robustness_study`).
    metric : str
        Column compared (lower is better).
    baseline : str
        Reference method (LMJA, (E.30)).

    Returns
    -------
    pandas.DataFrame
        Columns method, gravity, projector, n_configs, n_better, median_change, q25_change, q75_change,
        min_change, max_change (relative change (m - m_base) / m_base).
    """
    import pandas as pd

    base = df[df.method == baseline].set_index(["config", "gravity", "projector"])[metric]
    rows = []
    for (method, g, p), grp in df[df.method != baseline].groupby(["method", "gravity", "projector"]):
        b = base.loc[[(c, g, p) for c in grp.config]].to_numpy()
        ch = (grp[metric].to_numpy() - b) / b
        rows.append({"method": method, "gravity": g, "projector": p, "n_configs": len(ch),
                     "n_better": int(np.sum(ch < 0)), "median_change": float(np.median(ch)),
                     "q25_change": float(np.quantile(ch, 0.25)), "q75_change": float(np.quantile(ch, 0.75)),
                     "min_change": float(ch.min()), "max_change": float(ch.max())})
    return pd.DataFrame(rows)


def variance_decomposition(df, metric: str = "ee_resid_rms", log: bool = True):
    """Two-way decomposition of ``metric`` into method, configuration and interaction (beyond the thesis).

    For each (gravity, projector) slice, the sums of squares of a balanced two-way layout (rows: configurations,
    columns: methods) of ``log(metric)`` (or the metric itself): the share of the total variation explained by the
    method main effect, the configuration main effect, and the remainder.

    Parameters
    ----------
    df : pandas.DataFrame
        Robustness table.
    metric : str
        Column analysed.
    log : bool
        Analyse the logarithm (relative effects).

    Returns
    -------
    pandas.DataFrame
        gravity, projector, share_method, share_config, share_interaction.
    """
    import pandas as pd

    rows = []
    for (g, p), grp in df.groupby(["gravity", "projector"]):
        tab = grp.pivot_table(index="config", columns="method", values=metric)
        Y = np.log(tab.to_numpy()) if log else tab.to_numpy()
        mu = Y.mean()
        ss_m = Y.shape[0] * np.sum((Y.mean(axis=0) - mu) ** 2)
        ss_c = Y.shape[1] * np.sum((Y.mean(axis=1) - mu) ** 2)
        ss_t = np.sum((Y - mu) ** 2)
        rows.append({"gravity": g, "projector": p, "share_method": ss_m / ss_t, "share_config": ss_c / ss_t,
                     "share_interaction": (ss_t - ss_m - ss_c) / ss_t})
    return pd.DataFrame(rows)


def plot_cartesian(t, x, xd, xdd):
    """Fig. E.3: end-effector position, velocity and acceleration of the Cartesian quintic.

    Parameters
    ----------
    t : ndarray (K,)
        Times, s.
    x, xd, xdd : ndarray (K, 2)
        Position (m), velocity (m/s), acceleration (m/s²).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(6.5, 6.5), sharex=True)
    for ax, y, lab in zip(axes, (x, xd, xdd), ("position (m)", "velocity (m/s)", "acceleration (m/s²)")):
        ax.plot(t, y[:, 0], label="x")
        ax.plot(t, y[:, 1], label="y")
        ax.set_ylabel(lab)
    axes[0].legend()
    axes[-1].set_xlabel("time (s)")
    for ax, tag in zip(axes, "abc"):
        ax.set_title(f"({tag})", loc="left", fontsize=9)
    fig.tight_layout()
    return fig


def plot_joints(results: dict):
    """Fig. E.4: joint positions of the CLIK for each method.

    Parameters
    ----------
    results : dict
        Method name -> CLIKResult.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    n = next(iter(results.values())).q.shape[1]
    fig, axes = plt.subplots(n, 1, figsize=(6.5, 2.2 * n), sharex=True)
    for name, r in results.items():
        for i, ax in enumerate(axes):
            ax.plot(r.t, np.degrees(r.q[:, i]), label=name)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"q_r{i + 1} (deg)")
        ax.set_title(f"({'abc'[i]}) joint {i + 1}", loc="left", fontsize=9)
    axes[0].legend()
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return fig


def plot_deflections(t, deflections: dict, ee_y: dict):
    """Fig. E.5: link-tip deflections and end-effector y position per method.

    Parameters
    ----------
    t : ndarray (K,)
        Times, s.
    deflections : dict
        Method -> (K, n) tip deflections w_ie, m.
    ee_y : dict
        Method -> (K,) flexible end-effector y position, m.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    n = next(iter(deflections.values())).shape[1]
    fig, axes = plt.subplots(n + 1, 1, figsize=(6.5, 2.0 * (n + 1)), sharex=True)
    for name, w in deflections.items():
        for i in range(n):
            axes[i].plot(t, 1e3 * w[:, i], label=name, lw=1)
        axes[n].plot(t, ee_y[name], label=name, lw=1)
    for i in range(n):
        axes[i].set_ylabel(f"w_{i + 1}e (mm)")
        axes[i].set_title(f"({'abcd'[i]}) link {i + 1} deflection", loc="left", fontsize=9)
    axes[n].set_ylabel("y_EE (m)")
    axes[n].set_title(f"({'abcd'[n]}) end-effector y position", loc="left", fontsize=9)
    axes[0].legend(ncol=3, fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return fig
