"""Pseudoinverse family and the velocity- and acceleration-level redundancy resolution of Paper E, Eqs. (E.9)-(E.29).

* plain, weighted (E.17) and damped weighted (E.22) pseudoinverses, and the null-space "projectors"
  ``I - J_W^+ J`` with a check of what they are (:func:`projector_defects`);
* the velocity- and acceleration-level solutions (E.9), (E.10), (E.15), (E.16), (E.20), (E.21), and the
  kinetic-energy solution (E.28), (E.29);
* the manipulability and its damping rule (beyond the thesis: the singularity measure for λ).

The closed-loop inverse kinematics of Fig. E.1 that uses them is :mod:`flexlib.control.redundancy`, which
re-exports every name here.
"""
from __future__ import annotations

import numpy as np

__all__ = ["SINGULAR_TOL", "SingularJacobianError", "weighted_pinv", "pinv", "null_projector", "projector_defects",
           "velocity_solution", "acceleration_solution", "gmke_acceleration", "manipulability",
           "manipulability_damping"]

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
