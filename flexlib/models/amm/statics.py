"""Static deflection of the assumed-modes model under gravity: the flexible rows of Eq. (C.60) at rest.

The implementation behind :meth:`flexlib.amm.AssumedModesModel.static_equilibrium` (Newton's method on
``K_ff q_f + g_f(q_r, q_f) = 0`` with a central-difference Jacobian, the compiled g(q)).
"""
from __future__ import annotations

import numpy as np

from ... import checks

__all__ = ["ConvergenceError", "static_equilibrium"]


class ConvergenceError(RuntimeError):
    """An iterative solve (e.g. :meth:`AssumedModesModel.static_equilibrium`) did not converge."""


def static_equilibrium(model, q_r, *, tol: float = 1e-12, max_iter: int = 50) -> np.ndarray:
    """``K_ff q_f + g_f(q_r, q_f) = 0`` (flexible rows of Eq. (C.60) at rest) by Newton's method; see
    :meth:`flexlib.amm.AssumedModesModel.static_equilibrium` for the parameters and result.

    Parameters
    ----------
    model : AssumedModesModel
        The arm.
    q_r, tol, max_iter
        As :meth:`~flexlib.amm.AssumedModesModel.static_equilibrium`.

    Returns
    -------
    ndarray (n n_f,)
    """
    n, N = model.n_links, model.N
    q_r = model._joint_vector("q_r", q_r)
    tol = checks.positive("tol", tol)
    max_iter = checks.count("max_iter", max_iter)
    m = N - n
    if not np.any(model.gravity_vector != 0):
        return np.zeros(m)
    q = np.zeros(N)
    q[:n] = q_r
    kf = model.k_diag[n:]
    kern, p = model._kernels, model.params        # the compiled g(q) (equal to the generated code's)
    zero, M_, c_, g_ = np.zeros(N), np.empty((N, N)), np.empty(N), np.empty(N)

    def grav_f(qq):
        kern.mcg(np.ascontiguousarray(qq, dtype=float), zero, p, M_, c_, g_)
        return g_[n:].copy()

    def resid(qf):
        q[n:] = qf
        return kf * qf + grav_f(q)

    qf = np.zeros(m)
    r = resid(qf)
    scale = 1.0 + np.max(np.abs(r))
    for _ in range(max_iter):
        if np.max(np.abs(r)) <= tol * scale:
            return qf
        Jac = np.diag(kf)
        for k in range(m):
            e = np.zeros(m)
            e[k] = 1e-6 * max(1e-3, abs(qf[k]))
            Jac[:, k] += (grav_f(np.r_[q_r, qf + e]) - grav_f(np.r_[q_r, qf - e])) / (2 * e[k])
        qf = qf - np.linalg.solve(Jac, r)
        r = resid(qf)
    if np.max(np.abs(r)) <= tol * scale:
        return qf
    raise ConvergenceError(f"static_equilibrium did not converge in max_iter={max_iter} iterations "
                           f"(residual {np.max(np.abs(r)):.3e} N > tol * scale = {tol * scale:.3e} N)")
