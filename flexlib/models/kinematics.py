"""Flexible planar kinematics of Paper C, Eqs. (C.1)-(C.19).

Frames follow Section C.2.1: the rigid frame of link i sits at joint i with cumulative transformation
``W_i = W_{i-1} E_{i-1} A_i`` (C.5), ``A_i`` the joint rotation (C.6) and ``E_i = [[1, -w'_ie], [w'_ie, 1]]`` the
linearised rotation by the elastic tip slope of link i (C.7). Points of link i are ``p_i = r_i + W_i [x, w_i(x)]``
(C.3), tips ``r_{i+1} = r_i + W_i [ℓ_i, w_ie]`` (C.4).

Erratum handled here: (C.18) prints ``Ẇ_i = Ŵ_{i-1} A_i + Ŵ_{i-1} Ȧ_i``; the product rule needs the time
derivative of the first factor, ``Ẇ_i = dŴ_{i-1}/dt A_i + Ŵ_{i-1} Ȧ_i`` (checked against finite differences in
``tests/test_kinematics.py``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["S", "rotation", "elastic_rotation", "FlexFrames", "frames", "frame_rates", "link_points",
           "tip_deflections"]

#: The planar skew matrix of Eq. (C.16).
S = np.array([[0.0, -1.0], [1.0, 0.0]])


def rotation(q: float) -> np.ndarray:
    """Joint rotation matrix A_i, Eq. (C.6).

    Parameters
    ----------
    q : float
        Joint angle q_i, rad.

    Examples
    --------
    >>> rotation(np.pi / 2).round(12)
    array([[ 0., -1.],
           [ 1.,  0.]])
    """
    c, s = np.cos(q), np.sin(q)
    return np.array([[c, -s], [s, c]])


def elastic_rotation(dw_e: float) -> np.ndarray:
    """Linearised rotation by the elastic tip slope w'_ie, Eq. (C.7): ``E = I + w'_ie S``.

    Parameters
    ----------
    dw_e : float
        Elastic tip slope w'_ie, rad.
    """
    return np.eye(2) + dw_e * S


@dataclass(frozen=True)
class FlexFrames:
    """Frames of the flexible arm (C.3)-(C.9).

    Attributes
    ----------
    W : ndarray (n, 2, 2)
        Cumulative transformations W_i (C.5).
    W_hat : ndarray (n + 1, 2, 2)
        ``Ŵ_i = W_i E_i`` (frame at the tip of link i; ``Ŵ_0 = I``).
    r : ndarray (n + 1, 2)
        Joint positions r_1 .. r_n and the end point r_{n+1} (C.4), m.
    alpha : ndarray (n,)
        Orientations α_i (C.8), rad.
    alpha_hat : ndarray (n + 1,)
        Orientations α̂_i (C.9) for i = 1 .. n+1, rad.
    """

    W: np.ndarray
    W_hat: np.ndarray
    r: np.ndarray
    alpha: np.ndarray
    alpha_hat: np.ndarray


def _check(name, x, n=None):
    x = np.asarray(x, dtype=float).ravel()
    if n is not None and x.size != n:
        raise ValueError(f"{name} must have {n} entries, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains NaN or inf")
    return x


def frames(q_r, lengths, w_e, dw_e) -> FlexFrames:
    """Evaluate Eqs. (C.3)-(C.9) for joint angles and elastic tip deflections/slopes.

    Parameters
    ----------
    q_r : array_like (n,)
        Joint angles q_ri, rad.
    lengths : array_like (n,)
        Link lengths ℓ_i, m (> 0).
    w_e, dw_e : array_like (n,)
        Tip deflections w_ie (m) and slopes w'_ie (rad) of every link, Eqs. (C.2), (C.7).

    Returns
    -------
    FlexFrames

    Examples
    --------
    >>> f = frames([0, 0], [1.0, 1.0], [0.0, 0.0], [0.0, 0.0])
    >>> f.r[-1]
    array([2., 0.])
    """
    q_r = _check("q_r", q_r)
    n = q_r.size
    lengths = _check("lengths", lengths, n)
    if np.any(lengths <= 0):
        raise ValueError(f"lengths must be positive (m), got {lengths}")
    w_e, dw_e = _check("w_e", w_e, n), _check("dw_e", dw_e, n)
    W = np.empty((n, 2, 2))
    W_hat = np.empty((n + 1, 2, 2))
    r = np.zeros((n + 1, 2))
    W_hat[0] = np.eye(2)
    for i in range(n):
        W[i] = W_hat[i] @ rotation(q_r[i])                       # (C.5)
        W_hat[i + 1] = W[i] @ elastic_rotation(dw_e[i])
        r[i + 1] = r[i] + W[i] @ np.array([lengths[i], w_e[i]])  # (C.4)
    alpha = np.cumsum(q_r) + np.concatenate([[0.0], np.cumsum(dw_e)[:-1]])      # (C.8)
    alpha_hat = np.concatenate([[0.0], np.cumsum(q_r)]) + np.concatenate([[0.0], np.cumsum(dw_e)])  # (C.9)
    return FlexFrames(W, W_hat, r, alpha, alpha_hat)


def frame_rates(q_r, qd_r, dw_e, dw_e_rate) -> np.ndarray:
    """Time derivatives Ẇ_i of the cumulative transformations, Eqs. (C.16)-(C.19) with (C.18) corrected.

    Parameters
    ----------
    q_r, qd_r : array_like (n,)
        Joint angles (rad) and rates (rad/s).
    dw_e, dw_e_rate : array_like (n,)
        Tip slopes w'_ie and their rates ẇ'_ie (1/s).

    Returns
    -------
    ndarray (n, 2, 2)
    """
    q_r, qd_r = _check("q_r", q_r), _check("qd_r", qd_r)
    n = q_r.size
    dw_e, dw_e_rate = _check("dw_e", dw_e, n), _check("dw_e_rate", dw_e_rate, n)
    W_hat, W_hat_dot = np.eye(2), np.zeros((2, 2))
    out = np.empty((n, 2, 2))
    for i in range(n):
        A = rotation(q_r[i])
        A_dot = S @ A * qd_r[i]                                  # (C.16)
        W = W_hat @ A
        W_dot = W_hat_dot @ A + W_hat @ A_dot                    # (C.18), corrected
        out[i] = W_dot
        E = elastic_rotation(dw_e[i])
        E_dot = S * dw_e_rate[i]                                 # (C.17)
        W_hat_dot = W_dot @ E + W @ E_dot                        # (C.19)
        W_hat = W @ E
    return out


def link_points(frames_: FlexFrames, i: int, x, w) -> np.ndarray:
    """Points p_i(x) = r_i + W_i [x, w_i(x)] of link i (0-based), Eq. (C.3); returns (len(x), 2) in m.

    Parameters
    ----------
    frames_ : FlexFrames
        Frames of the arm (:func:`frames`).
    i : int
        Link index, 0-based.
    x : array_like
        Positions along the link, m.
    w : array_like
        Elastic deflection w_i(x) at those positions, m (broadcast to ``x``).
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    w = np.broadcast_to(np.asarray(w, dtype=float), x.shape)
    return frames_.r[i] + (frames_.W[i] @ np.vstack([x, w])).T


def tip_deflections(q_f, phi_e) -> np.ndarray:
    """Tip deflections w_ie = Σ_j φ_ij(ℓ_i) q_fij, Eqs. (C.2), (C.25).

    Parameters
    ----------
    q_f : array_like (..., n, n_f)
        Modal coordinates, m.
    phi_e : array_like (n, n_f)
        Tip values of the mode shapes.

    Returns
    -------
    ndarray (..., n)
    """
    return np.einsum("...ij,ij->...i", np.asarray(q_f, dtype=float), np.asarray(phi_e, dtype=float))


# ---------------------------------------------------------------------------------------------------------------
# Paper E: rigid kinematics of the planar n-link arm, Eqs. (E.1)-(E.3) with the DH parameters of Table E.1
# (all offsets and twists zero, link lengths ℓ_i along the rotated x axes). Absolute angles θ_i = Σ_{k<=i} q_k.
# ---------------------------------------------------------------------------------------------------------------
__all__ += ["rigid_joint_positions", "rigid_forward", "rigid_jacobian", "rigid_jacobian_dot"]


def _rigid_args(q, lengths, name="q"):
    q = np.asarray(q, dtype=float)
    lengths = np.asarray(lengths, dtype=float)
    if q.ndim == 0:
        raise ValueError(f"{name} must have at least one entry (joint angles, rad), got a scalar")
    if lengths.ndim != 1 or lengths.size != q.shape[-1]:
        raise ValueError(f"lengths must be 1-D with one entry per joint ({q.shape[-1]}), got shape {lengths.shape}")
    if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise ValueError(f"lengths must be finite and > 0 (m), got {lengths}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{name} contains NaN or inf")
    return q, lengths


def rigid_joint_positions(q, lengths) -> np.ndarray:
    """Positions of the joints and of the tip of the rigid planar arm (Table E.1, Fig. E.2).

    Parameters
    ----------
    q : array_like (..., n)
        Joint angles q_r, rad.
    lengths : array_like (n,)
        Link lengths ℓ_i, m (> 0).

    Returns
    -------
    ndarray (..., n + 1, 2)
        Joint 1 (the origin), joints 2..n and the end-effector, m.

    Examples
    --------
    >>> rigid_joint_positions([0.0, np.pi / 2], [1.0, 1.0]).round(12)
    array([[0., 0.],
           [1., 0.],
           [1., 1.]])
    """
    q, lengths = _rigid_args(q, lengths)
    th = np.cumsum(q, axis=-1)
    seg = lengths * np.stack([np.cos(th), np.sin(th)], axis=-1).swapaxes(-1, -2)   # (..., 2, n)
    pts = np.cumsum(seg, axis=-1).swapaxes(-1, -2)
    zero = np.zeros(q.shape[:-1] + (1, 2))
    return np.concatenate([zero, pts], axis=-2)


def rigid_forward(q, lengths) -> np.ndarray:
    """End-effector position x = f(q_r) of the rigid planar arm, Eq. (E.1) with Table E.1.

    ``x = Σ_i ℓ_i [cos θ_i, sin θ_i]`` with the absolute angles ``θ_i = q_1 + ... + q_i``.

    Parameters
    ----------
    q : array_like (..., n)
        Joint angles q_r, rad (leading dimensions are vectorised).
    lengths : array_like (n,)
        Link lengths ℓ_i, m (> 0).

    Returns
    -------
    ndarray (..., 2)
        Tip position, m.

    Examples
    --------
    >>> rigid_forward([0.0, 0.0, 0.0], [1.5, 1.5, 1.5])
    array([4.5, 0. ])
    """
    q, lengths = _rigid_args(q, lengths)
    th = np.cumsum(q, axis=-1)
    return np.stack([np.sum(lengths * np.cos(th), axis=-1), np.sum(lengths * np.sin(th), axis=-1)], axis=-1)


def rigid_jacobian(q, lengths) -> np.ndarray:
    """Jacobian J(q_r) = ∂f/∂q_r of the rigid planar arm, Eq. (E.2).

    Column k is ``Σ_{i>=k} ℓ_i [-sin θ_i, cos θ_i]``.

    Parameters
    ----------
    q : array_like (..., n)
        Joint angles q_r, rad.
    lengths : array_like (n,)
        Link lengths ℓ_i, m (> 0).

    Returns
    -------
    ndarray (..., 2, n)
        m/rad.

    Examples
    --------
    >>> rigid_jacobian([0.0, 0.0], [1.0, 1.0])
    array([[-0., -0.],
           [ 2.,  1.]])
    """
    q, lengths = _rigid_args(q, lengths)
    th = np.cumsum(q, axis=-1)
    cols = lengths * np.stack([-np.sin(th), np.cos(th)], axis=-2)          # (..., 2, n): link i's contribution
    return np.flip(np.cumsum(np.flip(cols, axis=-1), axis=-1), axis=-1)     # Σ_{i >= k}


def rigid_jacobian_dot(q, qd, lengths) -> np.ndarray:
    """Time derivative J̇(q_r, q̇_r) of the rigid Jacobian, the term of Eq. (E.3).

    Column k is ``-Σ_{i>=k} ℓ_i θ̇_i [cos θ_i, sin θ_i]`` with ``θ̇_i = q̇_1 + ... + q̇_i``.

    Parameters
    ----------
    q : array_like (..., n)
        Joint angles q_r, rad.
    qd : array_like (..., n)
        Joint rates q̇_r, rad/s (same shape as ``q``).
    lengths : array_like (n,)
        Link lengths ℓ_i, m (> 0).

    Returns
    -------
    ndarray (..., 2, n)
        m/(rad s).

    Examples
    --------
    >>> rigid_jacobian_dot([0.0, 0.0], [1.0, 0.0], [1.0, 1.0])
    array([[-2., -1.],
           [-0., -0.]])
    """
    q, lengths = _rigid_args(q, lengths)
    qd, _ = _rigid_args(qd, lengths, name="qd")
    if qd.shape != q.shape:
        raise ValueError(f"qd must have the shape of q {q.shape}, got {qd.shape}")
    th, thd = np.cumsum(q, axis=-1), np.cumsum(qd, axis=-1)
    cols = -lengths * thd[..., None, :] * np.stack([np.cos(th), np.sin(th)], axis=-2)
    return np.flip(np.cumsum(np.flip(cols, axis=-1), axis=-1), axis=-1)



__all__ += ["planar3_wrist", "planar3_ik"]


def _planar3_args(p, phi, lengths):
    p = np.asarray(p, dtype=float)
    if p.shape[-1:] != (2,) or not np.all(np.isfinite(p)):
        raise ValueError(f"p must be finite tip positions with 2 entries in the last axis, got shape {p.shape}")
    phi = np.asarray(phi, dtype=float)
    if not np.all(np.isfinite(phi)):
        raise ValueError("phi contains NaN or inf")
    L = _check("lengths", lengths, 3)
    if np.any(L <= 0):
        raise ValueError(f"lengths must be positive (m), got {L}")
    return p, phi, L


def planar3_wrist(p, phi, lengths):
    """Wrist of the planar three-link arm for tip p and last-link angle φ, and the elbow cosine it needs.

    ``w = p - ℓ₃[cos φ, sin φ]`` and ``cos q₂ = (|w|² - ℓ₁² - ℓ₂²) / (2ℓ₁ℓ₂)`` (law of cosines of the two-link
    sub-chain, Sec. E.5); the wrist is reachable when ``|cos q₂| <= 1``, i.e. ``|ℓ₁ - ℓ₂| <= |w| <= ℓ₁ + ℓ₂``.

    Parameters
    ----------
    p : array_like (..., 2)
        Tip positions, m.
    phi : float or array_like (...)
        Absolute angle q₁ + q₂ + q₃ of link 3, rad.
    lengths : array_like (3,)
        Link lengths, m (> 0).

    Returns
    -------
    wx, wy : ndarray (...)
        Wrist position, m.
    r2 : ndarray (...)
        Squared wrist distance |w|², m².
    c2 : ndarray (...)
        Elbow cosine cos q₂ before clipping (outside [-1, 1] when the wrist is out of reach).
    """
    p, phi, L = _planar3_args(p, phi, lengths)
    wx = p[..., 0] - L[2] * np.cos(phi)
    wy = p[..., 1] - L[2] * np.sin(phi)
    r2 = wx**2 + wy**2
    return wx, wy, r2, (r2 - L[0] ** 2 - L[1] ** 2) / (2 * L[0] * L[1])


def planar3_ik(p, phi, lengths, elbow: float) -> np.ndarray:
    """Inverse kinematics of the rigid planar three-link arm with the absolute angle φ of the last link held.

    The wrist of :func:`planar3_wrist` is reached by the two-link sub-chain: ``q₂ = elbow · arccos(cos q₂)``
    (the cosine clipped to [-1, 1]), ``q₁ = atan2(w_y, w_x) - atan2(ℓ₂ sin q₂, ℓ₁ + ℓ₂ cos q₂)``,
    ``q₃ = φ - q₁ - q₂``: the inverse of (E.1) on the self-motion manifold of Sec. E.5 (one point of it per φ and
    elbow sign). The one implementation of the planar three-link IK (the self-motion manifold of
    :mod:`flexlib.control.redundancy`, the Cartesian tasks of the benchmark). Points out of reach are not refused
    here (the clip puts them on the workspace boundary); the callers check reachability in their task's terms.

    Parameters
    ----------
    p : array_like (..., 2)
        Tip positions, m.
    phi : float or array_like (...)
        Absolute angle q₁ + q₂ + q₃ of link 3, rad (broadcast against the points).
    lengths : array_like (3,)
        Link lengths ℓ₁, ℓ₂, ℓ₃, m (> 0).
    elbow : {1, -1}
        Sign of q₂ (the two families of the two-link sub-chain).

    Returns
    -------
    ndarray (..., 3)
        Joint angles, rad.

    Examples
    --------
    >>> q = planar3_ik([3.0, 1.5], 0.3, [1.5, 1.5, 1.5], -1)
    >>> rigid_forward(q, [1.5, 1.5, 1.5]).round(12)
    array([3. , 1.5])
    """
    if elbow not in (1, -1):
        raise ValueError(f"elbow must be 1 or -1, got {elbow!r}")
    wx, wy, _, c2 = planar3_wrist(p, phi, lengths)
    L = np.asarray(lengths, dtype=float)
    q2 = elbow * np.arccos(np.clip(c2, -1.0, 1.0))
    q1 = np.arctan2(wy, wx) - np.arctan2(L[1] * np.sin(q2), L[0] + L[1] * np.cos(q2))
    return np.stack([q1, q2, np.asarray(phi, dtype=float) - q1 - q2], axis=-1)
