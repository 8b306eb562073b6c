"""Compiled sample steps of the benchmark controllers (numba; the only implementation of their control laws).

Each step has the signature of :class:`flexlib.control.loop.Step`, ``fn(k, m, P, S, tau, log)``: sample index k,
measurement row m = ``[q (n), q̇ (n), θ (n)]`` (encoders, encoder-difference rates, link-end inclinations; the
Kalman filters read q and θ), parameters P (a tuple),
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
def _filter(k, m, Pe, xh):
    """Measurement update of the scheduled Kalman filter: ``x̂_f = x̂ + M_j (y - C x̂)`` into ``Pe``'s scratch.

    ``Pe = (C, Ms, As, Bs, Xs, Us, jk, ybuf, xf, rows)``: measurement matrix, per-point filter gains, one-sample
    models, equilibria and their torques, the point of every sample, scratch, and the indices in the measurement
    row that C's rows read. Returns the point j in force.
    """
    C, Ms, As, Bs, Xs, Us, jk, ybuf, xf, rows = Pe
    nx, ny = C.shape[1], C.shape[0]
    j = jk[min(k, jk.size - 1)]
    for r in range(ny):
        s = 0.0
        for i in range(nx):
            s += C[r, i] * xh[i]
        ybuf[r] = m[rows[r]] - s
    for i in range(nx):
        s = 0.0
        for r in range(ny):
            s += Ms[j, i, r] * ybuf[r]
        xf[i] = xh[i] + s
    return j


@numba.njit(cache=True)
def _predict(j, Pe, u, xh):
    """Prediction with the point's affine model: ``x̂ ← x_j + A_j (x̂_f - x_j) + B_j (u - u_j)``."""
    C, Ms, As, Bs, Xs, Us, jk, ybuf, xf, rows = Pe
    nx, n = Bs.shape[1], Bs.shape[2]
    for i in range(nx):
        s = Xs[j, i]
        for l in range(nx):
            s += As[j, i, l] * (xf[l] - Xs[j, l])
        for l in range(n):
            s += Bs[j, i, l] * (u[l] - Us[j, l])
        xh[i] = s


@numba.njit(cache=True)
def lqr_step(k, m, P, S, tau, log):
    """``u = u_ff - K (x̂_f - x_ref)`` on the filtered estimate, saturated, then the prediction (state S = x̂)."""
    Pe, K, Xr, Uff, lim = P
    xf = Pe[8]
    j = _filter(k, m, Pe, S)
    n, nx = K.shape
    kr = min(k, Xr.shape[0] - 1)
    for i in range(n):
        s = 0.0
        for l in range(nx):
            s += K[i, l] * (xf[l] - Xr[kr, l])
        tau[i] = min(max(Uff[kr, i] - s, -lim[i]), lim[i])
    _predict(j, Pe, tau, S)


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
        The composite's filter predicts with the design model's own Runge-Kutta step (``kern.rk_step``), not with
        the scheduled point's affine model the LQR uses.
    """
    mcg_w = kern.mcg_w
    rk_step = kern.rk_step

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
        Pc, Pe, Kf, f, xf_ref, lim, Pr = P
        xf = Pe[8]
        jp = _filter(k, m, Pe, S)
        rigid_ct(k, m, Pc, tau)
        n, nf = Kf.shape
        kr = min(k, xf_ref.shape[0] - 1)
        for i in range(n):
            s = 0.0
            for j in range(nf):
                s += Kf[i, j] * (xf[f[j]] - xf_ref[kr, j])
            room = max(lim[i] - abs(tau[i]), 0.0)          # the slow part first: the fast part gets what is left
            tau[i] = min(max(tau[i] + min(max(-s, -room), room), -lim[i]), lim[i])
        # the prediction: one step of the design model itself from the filtered estimate under the held torque
        # (its Coriolis, centrifugal and inertial terms along the moving arm, which the point's affine model lacks)
        A, bw, theta, wk, h, Kst, tmp, taus = Pr
        for i in range(S.size):
            S[i] = xf[i]
        for st in range(taus.shape[0]):
            for i in range(n):
                taus[st, i] = tau[i]
        if not rk_step(S, taus, h[0], A, bw, theta, wk, Kst, tmp):
            for i in range(S.size):              # M(q) not positive definite at the estimate: the point's model
                S[i] = xf[i]
            _predict(jp, Pe, tau, S)

    return ct_step, composite_step
