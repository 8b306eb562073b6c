"""Compiled sample steps of the benchmark controllers (numba; the only implementation of their control laws).

Each step has the signature of :class:`flexlib.control.loop.Step`, ``fn(k, m, P, S, tau, log)``: sample index k,
measurement row m = ``[q (n), q̇ (n), θ (n)]`` (encoders, rates, link-end inclinations), parameters P (a tuple),
state S, torques out. The laws are documented in :mod:`flexlib.control.controllers`; the model-based ones evaluate
the design model's rigid M, c, g with its compiled ``mcg_w`` kernel (:func:`model_steps`, one set per model size).
"""
from __future__ import annotations

from functools import lru_cache

import numba

__all__ = ["pd_step", "lqr_step", "model_steps"]


@numba.njit(cache=True)
def pd_step(k, m, P, S, tau, log):
    """Joint PD + gravity feed-forward along a (shaped) reference: ``K_p (q_d - q) + K_d (q̇_d - q̇) + g_ff``."""
    kp, kd, Qd, QDd, G = P
    n = kp.size
    kr = min(k, Qd.shape[0] - 1)
    for i in range(n):
        tau[i] = kp[i] * (Qd[kr, i] - m[i]) + kd[i] * (QDd[kr, i] - m[n + i]) + G[kr, i]


@numba.njit(cache=True)
def _observer_update(m, A, B, C, L, cx, tau_eq, u, xh, ybuf, tmp):
    """Kalman predictor ``x̂ ← A x̂ + B (u - τ_eq) + L (y - C x̂)`` with ``y = m - C x_eq`` (deviation form)."""
    nx, n, ny = A.shape[0], B.shape[1], C.shape[0]
    for r in range(ny):
        s = 0.0
        for j in range(nx):
            s += C[r, j] * xh[j]
        ybuf[r] = (m[r] - cx[r]) - s
    for i in range(nx):
        s = 0.0
        for j in range(nx):
            s += A[i, j] * xh[j]
        s2 = 0.0
        for j in range(n):
            s2 += B[i, j] * (u[j] - tau_eq[j])
        s3 = 0.0
        for r in range(ny):
            s3 += L[i, r] * ybuf[r]
        tmp[i] = s + s2 + s3
    for i in range(nx):
        xh[i] = tmp[i]


@numba.njit(cache=True)
def lqr_step(k, m, P, S, tau, log):
    """``u = u_ff - K (x̂ - x_ref)``, saturated, then the predictor update (state S = x̂)."""
    A, B, C, L, cx, tau_eq, K, Xr, Uff, lim, ybuf, tmp = P
    n, nx = K.shape
    kr = min(k, Xr.shape[0] - 1)
    for i in range(n):
        s = 0.0
        for j in range(nx):
            s += K[i, j] * (S[j] - Xr[kr, j])
        tau[i] = min(max(Uff[kr, i] - s, -lim[i]), lim[i])
    _observer_update(m, A, B, C, L, cx, tau_eq, tau, S, ybuf, tmp)


@lru_cache(maxsize=8)
def model_steps(kern):
    """Rigid computed torque and the composite controller on the design model's compiled kernels ``kern``.

    Parameters
    ----------
    kern : module
        ``model.kernels`` of the design model (its ``mcg_w``).

    Returns
    -------
    tuple
        ``(ct_step, composite_step)``, numba functions with the :class:`flexlib.control.loop.Step` signature.
    """
    mcg_w = kern.mcg_w

    @numba.njit(cache=False)
    def rigid_ct(k, m, Pc, tau):
        p, Ja, gains, Qr, QDr, QDDr, ws, qf, qdf, M, c, g, a = Pc
        n = Ja.size
        kp, kd = gains[0], gains[1]
        kr = min(k, Qr.shape[0] - 1)
        for i in range(n):
            qf[i] = m[i]
            qdf[i] = m[n + i]
        mcg_w(qf, qdf, p, M, c, g, ws)
        for i in range(n):
            a[i] = QDDr[kr, i] + kp * (Qr[kr, i] - m[i]) + kd * (QDr[kr, i] - m[n + i])
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += (M[i, j] + (Ja[i] if i == j else 0.0)) * a[j]
            tau[i] = s + c[i] + g[i]

    @numba.njit(cache=False)
    def ct_step(k, m, P, S, tau, log):
        rigid_ct(k, m, P, tau)

    @numba.njit(cache=False)
    def composite_step(k, m, P, S, tau, log):
        Pc, Pobs, Kf, f, lim = P
        A, B, C, L, cx, tau_eq, ybuf, tmp = Pobs
        rigid_ct(k, m, Pc, tau)
        n, nf = Kf.shape
        for i in range(n):
            s = 0.0
            for j in range(nf):
                s += Kf[i, j] * S[f[j]]
            tau[i] = min(max(tau[i] - s, -lim[i]), lim[i])
        _observer_update(m, A, B, C, L, cx, tau_eq, tau, S, ybuf, tmp)

    return ct_step, composite_step
