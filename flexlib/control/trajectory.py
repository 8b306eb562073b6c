"""Joint trajectories of Paper D: the quintic polynomial of Eq. (D.3).

:data:`ERRATA` holds dicts with the keyword arguments of ``Scorecard.erratum`` (``where, thesis, correct, evidence``).

The six coefficients follow from the six boundary conditions (position, velocity, acceleration at ``t = 0`` and
``t = t_f``). They are computed here in closed form and checked in ``tests/test_trajectory.py`` against solving the
6x6 boundary-value system with ``numpy.linalg.solve`` and symbolically with sympy. The printed coefficient ``a_4`` of (D.3) omits the
acceleration term ``(3 q̈_0 - 2 q̈_f) t_f^2`` of its numerator (see :data:`ERRATA`); for the rest-to-rest motions
the paper uses (all boundary velocities and accelerations zero) the omission has no effect.

Times outside ``[0, t_f]`` hold the boundary state: before 0 the start position with the start velocity and
acceleration set to zero, after ``t_f`` the final position with zero velocity and acceleration. For rest-to-rest
motion this is the physical continuation (the joint waits); for non-zero boundary rates it is a documented clamp.

Examples
--------
>>> import numpy as np
>>> q, qd, qdd = quintic([0.0, 1.0], [1.0, -1.0], 2.0, np.array([0.0, 1.0, 2.0]))
>>> q.shape
(3, 2)
>>> np.allclose(q[1], [0.5, 0.0]), np.allclose(qd[[0, 2]], 0.0)
(True, True)
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["quintic", "quintic_coefficients", "quintic_coefficients_printed", "evaluate", "ERRATA"]

ERRATA = [dict(
    where="Eq. (D.3), coefficient a_4",
    thesis="a_4 = [30(q_i0 - q_if) + (14 qd_if + 16 qd_i0) t_f] / (2 t_f^4)",
    correct="a_4 = [30(q_i0 - q_if) + (14 qd_if + 16 qd_i0) t_f + (3 qdd_i0 - 2 qdd_if) t_f^2] / (2 t_f^4)",
    evidence=("sympy's solution of the six boundary conditions differs from the printed a_4 by "
              "(3 qdd_0 - 2 qdd_f)/(2 t_f^2), so the printed polynomial misses its end position by "
              "-(3 qdd_0 - 2 qdd_f) t_f^2/2; with q0 = 0, qf = 1, t_f = 1, qdd_0 = 1 its coefficients are "
              "[0, 0, 0.5, 8.5, -15, 5.5] and it ends at q(t_f) = -0.5 instead of 1; a_0..a_3 and a_5 as printed "
              "equal the solution (tests/test_trajectory.py::test_printed_a4_misses_acceleration_term); no effect "
              "on the rest-to-rest moves of Sec. D.4"),
)]


def _vector(name: str, value, n: int | None = None) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a scalar or a 1-D array, got shape {arr.shape}")
    if n is not None:
        if arr.size == 1 and n > 1:
            arr = np.full(n, arr[0])
        elif arr.size != n:
            raise ValueError(f"{name} must have {n} entries (one per joint), got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return arr


def _duration(t_f) -> float:
    try:
        v = float(t_f)
    except (TypeError, ValueError):
        raise ValueError(f"t_f must be a finite number > 0 s, got {t_f!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"t_f must be a finite number > 0 s, got {t_f!r}")
    return v


def quintic_coefficients(q0, qf, t_f, v0=0.0, vf=0.0, a0=0.0, af=0.0) -> np.ndarray:
    """Coefficients ``a_0..a_5`` of the quintic of Eq. (D.3) with general boundary values.

    Parameters
    ----------
    q0, qf : float or array_like, shape (n,)
        Start and final joint positions (rad, or any consistent unit).
    t_f : float
        Duration of the motion (s), > 0; the motion starts at ``t = 0``.
    v0, vf : float or array_like, shape (n,)
        Start and final joint velocities (unit/s); a scalar applies to every joint.
    a0, af : float or array_like, shape (n,)
        Start and final joint accelerations (unit/s^2); a scalar applies to every joint.

    Returns
    -------
    numpy.ndarray, shape (6, n)
        Row ``k`` holds ``a_k`` of ``q(t) = sum_k a_k t^k`` for every joint. ``a_4`` includes the acceleration
        term the printed (D.3) omits (see :data:`ERRATA`).

    Examples
    --------
    >>> quintic_coefficients(0.0, 1.0, 1.0)[:, 0].round(6).tolist()
    [0.0, 0.0, 0.0, 10.0, -15.0, 6.0]
    """
    q0 = _vector("q0", q0)
    n = q0.size
    qf = _vector("qf", qf, n)
    T = _duration(t_f)
    v0, vf, a0, af = (_vector(nm, v, n) for nm, v in (("v0", v0), ("vf", vf), ("a0", a0), ("af", af)))
    d = qf - q0
    c3 = (20 * d - (8 * vf + 12 * v0) * T - (3 * a0 - af) * T ** 2) / (2 * T ** 3)
    c4 = (-30 * d + (14 * vf + 16 * v0) * T + (3 * a0 - 2 * af) * T ** 2) / (2 * T ** 4)
    c5 = (12 * d - (6 * vf + 6 * v0) * T - (a0 - af) * T ** 2) / (2 * T ** 5)
    return np.vstack([q0, v0, a0 / 2, c3, c4, c5])


def quintic_coefficients_printed(q0, qf, t_f, v0=0.0, vf=0.0, a0=0.0, af=0.0) -> np.ndarray:
    """The coefficients of Eq. (D.3) exactly as printed (``a_4`` without its acceleration term), for the erratum.

    Parameters
    ----------
    q0, qf : float or array_like, shape (n,)
        Start and final joint positions.
    t_f : float
        Duration of the motion (s), > 0.
    v0, vf : float or array_like, shape (n,)
        Start and final joint velocities.
    a0, af : float or array_like, shape (n,)
        Start and final joint accelerations.

    Returns
    -------
    numpy.ndarray, shape (6, n)
        The printed coefficients; equal to :func:`quintic_coefficients` whenever ``3 a0 = 2 af``.
    """
    c = quintic_coefficients(q0, qf, t_f, v0, vf, a0, af)
    T, n = _duration(t_f), c.shape[1]
    c[4] -= (3 * _vector("a0", a0, n) - 2 * _vector("af", af, n)) / (2 * T ** 2)
    return c


def evaluate(coefficients, t_f, t):
    """Position, velocity and acceleration of a quintic (Eq. (D.3)) at times ``t``, held outside ``[0, t_f]``.

    Parameters
    ----------
    coefficients : array_like, shape (6, n)
        Polynomial coefficients as returned by :func:`quintic_coefficients`.
    t_f : float
        Duration (s), > 0; times are clipped to ``[0, t_f]``.
    t : array_like, shape (K,)
        Sample times (s), finite.

    Returns
    -------
    q, qd, qdd : numpy.ndarray, shape (K, n)
        Position, velocity and acceleration. Outside ``[0, t_f]`` the position of the nearest end is held and the
        velocity and acceleration are zero.
    """
    c = np.asarray(coefficients, dtype=float)
    if c.ndim != 2 or c.shape[0] != 6:
        raise ValueError(f"coefficients must have shape (6, n), got {c.shape}")
    T = _duration(t_f)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1:
        raise ValueError(f"t must be a 1-D array of times, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        bad = int(np.flatnonzero(~np.isfinite(t))[0])
        raise ValueError(f"t must be finite; sample {bad} is {t[bad]}")
    inside = ((t >= 0) & (t <= T))[:, None]
    s = np.clip(t, 0.0, T)[:, None]
    k = np.arange(6)
    if inside.all():
        powers = s ** k
    else:                                                   # the held ends share one row of powers each
        powers = np.empty((t.size, 6))
        powers[inside[:, 0]] = s[inside[:, 0]] ** k
        powers[t > T] = np.float64(T) ** k
        powers[t < 0] = np.float64(0.0) ** k
    q = powers @ c
    qd = (powers[:, :5] * np.arange(1, 6)) @ c[1:]
    qdd = (powers[:, :4] * np.array([2.0, 6.0, 12.0, 20.0])) @ c[2:]
    return q, np.where(inside, qd, 0.0), np.where(inside, qdd, 0.0)


def quintic(q0, qf, t_f, t, *, v0=0.0, vf=0.0, a0=0.0, af=0.0):
    """Quintic joint trajectory of Eq. (D.3); rest-to-rest unless boundary rates are given.

    Parameters
    ----------
    q0, qf : float or array_like, shape (n,)
        Start and final joint positions; scalars give ``n = 1`` (outputs of shape ``(K, 1)``).
    t_f : float
        Duration (s), > 0.
    t : array_like, shape (K,)
        Sample times (s); outside ``[0, t_f]`` the end state is held (zero velocity and acceleration).
    v0, vf : float or array_like, optional
        Boundary velocities (default 0: rest to rest, as in Sec. D.4).
    a0, af : float or array_like, optional
        Boundary accelerations (default 0).

    Returns
    -------
    q, qd, qdd : numpy.ndarray, shape (K, n)
        Joint positions, velocities and accelerations.

    Examples
    --------
    >>> import numpy as np
    >>> q, qd, qdd = quintic(np.radians([90, -90, -45]), np.radians([80, -45, -90]), 1.0, np.linspace(0, 1, 5))
    >>> np.degrees(q[-1]).round(6).tolist()
    [80.0, -45.0, -90.0]
    """
    c = quintic_coefficients(q0, qf, t_f, v0, vf, a0, af)
    return evaluate(c, t_f, t)
