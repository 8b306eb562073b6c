"""Compiled (numba) kernels of the Paper E CLIK, Eqs. (E.1)-(E.3), (E.17), (E.22), (E.30)-(E.32).

Kept in their own file so that edits of :mod:`flexlib.redundancy` do not invalidate numba's on-disk cache.
All loops are written out for the 2 x n tip Jacobian (no BLAS calls, no allocations in the inner products).
"""
from __future__ import annotations

import numpy as np


def _njit(f=None, *, inline="never"):
    if f is None:
        return lambda g: _njit(g, inline=inline)
    try:
        import numba
    except ImportError:        # pragma: no cover - numba is pinned
        return f
    return numba.njit(cache=True, fastmath=False, inline=inline)(f)


@_njit
def _kin_all(q, qd, L, x, J, Jd):
    """Tip position, J and J̇ (E.1)-(E.3) of the rigid planar arm (written into x, J, Jd)."""
    n = q.size
    _kin_w(q, qd, L, x, J, Jd, np.empty(n), np.empty(n), np.empty(n))


@_njit(inline="always")
def _kin_w(q, qd, L, x, J, Jd, cs, sn, ths):
    """:func:`_kin_all` with the work arrays cos θ_i, sin θ_i, θ̇_i (n,) given (and left filled)."""
    n = q.size
    th = 0.0
    thd = 0.0
    x[0] = 0.0
    x[1] = 0.0
    for i in range(n):
        th += q[i]
        thd += qd[i]
        cs[i] = np.cos(th)
        sn[i] = np.sin(th)
        ths[i] = thd
        x[0] += L[i] * cs[i]
        x[1] += L[i] * sn[i]
    a0 = 0.0
    a1 = 0.0
    b0 = 0.0
    b1 = 0.0
    for k in range(n - 1, -1, -1):
        a0 += -L[k] * sn[k]
        a1 += L[k] * cs[k]
        b0 += -L[k] * ths[k] * cs[k]
        b1 += -L[k] * ths[k] * sn[k]
        J[0, k] = a0
        J[1, k] = a1
        Jd[0, k] = b0
        Jd[1, k] = b1


@_njit
def _rigid_mc(q, qd, L, m_rod, rot, m_tip, M, c):
    """M_rr and c_r of the lumped rigid arm (see RigidArm.mc)."""
    n = q.size
    cs = np.empty(n)
    sn = np.empty(n)
    thd = np.empty(n)
    th = 0.0
    w = 0.0
    for i in range(n):
        th += q[i]
        w += qd[i]
        cs[i] = np.cos(th)
        sn[i] = np.sin(th)
        thd[i] = w
    _rigid_mc_w(cs, sn, thd, L, m_rod, rot, m_tip, M, c, np.empty((2, n)), np.empty(2), np.empty(2),
                np.empty((2, n)))


@_njit(inline="always")
def _rigid_mc_w(cs, sn, thd, L, m_rod, rot, m_tip, M, c, Jp, ap, base_a, Jb):
    """M_rr and c_r from cos θ_i, sin θ_i, θ̇_i (n,) with the work arrays Jp, Jb (2, n), ap, base_a (2,)."""
    n = cs.size
    for a in range(n):
        c[a] = 0.0
        for b in range(n):
            M[a, b] = 0.0
    for r in range(2):
        ap[r] = 0.0           # J̇ q̇ of the point
        base_a[r] = 0.0       # Jb, base_a: J and J̇q̇ of the base of link i (joint i), accumulated
        for k in range(n):
            Jp[r, k] = 0.0
            Jb[r, k] = 0.0
    for i in range(n):
        for frac_id in range(2):
            frac = 0.5 if frac_id == 0 else 1.0
            mass = m_rod[i] if frac_id == 0 else m_tip[i]
            if mass == 0.0:
                continue
            for r in range(2):
                for k in range(n):
                    Jp[r, k] = Jb[r, k]
            for k in range(i + 1):
                Jp[0, k] += -frac * L[i] * sn[i]
                Jp[1, k] += frac * L[i] * cs[i]
            ap[0] = base_a[0] - frac * L[i] * thd[i] * thd[i] * cs[i]
            ap[1] = base_a[1] - frac * L[i] * thd[i] * thd[i] * sn[i]
            for a in range(n):
                c[a] += mass * (Jp[0, a] * ap[0] + Jp[1, a] * ap[1])
                for b in range(a, i + 1):      # Jp[:, b > i] = 0; the lower triangle is mirrored below
                    M[a, b] += mass * (Jp[0, a] * Jp[0, b] + Jp[1, a] * Jp[1, b])
        for a in range(i + 1):
            for b in range(a, i + 1):
                M[a, b] += rot[i]
        # advance the base of the next link
        for k in range(i + 1):
            Jb[0, k] += -L[i] * sn[i]
            Jb[1, k] += L[i] * cs[i]
        base_a[0] += -L[i] * thd[i] * thd[i] * cs[i]
        base_a[1] += -L[i] * thd[i] * thd[i] * sn[i]
    for a in range(n):                         # symmetric: the products commute exactly, so this is bit-equal
        for b in range(a):
            M[a, b] = M[b, a]


@_njit(inline="always")
def _inv_spd(A, out, tmp):
    """out = A⁻¹ for a small SPD matrix: cofactors for 3 x 3 (its upper triangle read), else Gauss-Jordan without
    pivoting (tmp: n x n work)."""
    n = A.shape[0]
    if n == 3:
        a, b, c, d, e, f = A[0, 0], A[0, 1], A[0, 2], A[1, 1], A[1, 2], A[2, 2]
        c00 = d * f - e * e
        c01 = c * e - b * f
        c02 = b * e - c * d
        r = 1.0 / (a * c00 + b * c01 + c * c02)
        out[0, 0] = c00 * r
        out[0, 1] = out[1, 0] = c01 * r
        out[0, 2] = out[2, 0] = c02 * r
        out[1, 1] = (a * f - c * c) * r
        out[1, 2] = out[2, 1] = (b * c - a * e) * r
        out[2, 2] = (a * d - b * b) * r
        return
    for i in range(n):
        for j in range(n):
            tmp[i, j] = A[i, j]
            out[i, j] = 1.0 if i == j else 0.0
    for k in range(n):
        p = tmp[k, k]
        for j in range(n):
            tmp[k, j] /= p
            out[k, j] /= p
        for i in range(n):
            if i != k:
                f = tmp[i, k]
                if f != 0.0:
                    for j in range(n):
                        tmp[i, j] -= f * tmp[k, j]
                        out[i, j] -= f * out[k, j]


@_njit(inline="always")
def _wpinv_k(J, Winv, identity, lam2, out, WJt):
    """out = W⁻¹Jᵀ(J W⁻¹ Jᵀ + lam2 I)⁻¹ for a 2 x n J (identity: W = I); returns the undamped det(J W⁻¹ Jᵀ).

    Returns 0 (and leaves ``out`` unset) when lam2 = 0 and J W⁻¹ Jᵀ is singular to 1e-10 relative."""
    n = J.shape[1]
    for a in range(n):
        for r in range(2):
            if identity:
                WJt[a, r] = J[r, a]
            else:
                acc = 0.0
                for k in range(n):
                    acc += Winv[a, k] * J[r, k]
                WJt[a, r] = acc
    a00 = 0.0
    a01 = 0.0
    a11 = 0.0
    for k in range(n):
        a00 += J[0, k] * WJt[k, 0]
        a01 += J[0, k] * WJt[k, 1]
        a11 += J[1, k] * WJt[k, 1]
    det0 = a00 * a11 - a01 * a01
    if lam2 == 0.0 and abs(det0) <= 1e-10 * a00 * a11:
        return 0.0          # singular: the caller refuses the undamped inverse
    a00 += lam2
    a11 += lam2
    det = a00 * a11 - a01 * a01
    i00, i01, i11 = a11 / det, -a01 / det, a00 / det
    for a in range(n):
        out[a, 0] = WJt[a, 0] * i00 + WJt[a, 1] * i01
        out[a, 1] = WJt[a, 0] * i01 + WJt[a, 1] * i11
    return det0


@_njit(inline="always")
def _proj_apply(Jp, J, v, out):
    """out = (I - Jp J) v."""
    n = v.size
    j0 = 0.0
    j1 = 0.0
    for k in range(n):
        j0 += J[0, k] * v[k]
        j1 += J[1, k] * v[k]
    for a in range(n):
        out[a] = v[a] - Jp[a, 0] * j0 - Jp[a, 1] * j1


@_njit
def _clik_work(n):
    """Work arrays of :func:`_clik_acc_w` for n joints (allocated once per run)."""
    return (np.empty(2), np.empty((2, n)), np.empty((2, n)), np.empty(n), np.empty(n), np.empty(n), np.empty(2),
            np.empty((n, 2)), np.empty((n, 2)), np.empty((1, 1)), np.empty(n), np.empty(n), np.empty((n, n)),
            np.empty(n), np.empty((n, n)), np.empty((n, n)), np.empty((n, 2)), np.empty((2, n)), np.empty(2),
            np.empty(2), np.empty((2, n)))


@_njit
def _clik_acc_k(q, qd, xdes, xddes, xdddes, L, m_rod, rot, m_tip, method, proj, beta, Kp, Kv, lam2_fixed, w0,
                lam_max, qdd):
    """Case accelerations (E.30)-(E.32) for methods 0 LMJA, 1 LMKE, 2 GMKE; returns a status (0 ok, 1 singular)."""
    return _clik_acc_w(q, qd, xdes, xddes, xdddes, L, m_rod, rot, m_tip, method, proj, beta, Kp, Kv, lam2_fixed,
                       w0, lam_max, qdd, _clik_work(q.size))


@_njit
def _clik_acc_w(q, qd, xdes, xddes, xdddes, L, m_rod, rot, m_tip, method, proj, beta, Kp, Kv, lam2_fixed, w0,
                lam_max, qdd, wk):
    """:func:`_clik_acc_k` with the work arrays ``wk`` of :func:`_clik_work` (no allocation per call)."""
    n = q.size
    (x, J, Jd, cs, sn, ths, b, WJt, Jp, dummy, v, pv, M, c, Minv, tmp, JM, Jpt, ap, base_a, Jb) = wk
    _kin_w(q, qd, L, x, J, Jd, cs, sn, ths)
    lam2 = lam2_fixed
    s0 = 0.0
    s1 = 0.0
    for k in range(n):
        s0 += J[0, k] * J[0, k]
        s1 += J[1, k] * J[1, k]
    if w0 > 0.0:
        c01 = 0.0
        for k in range(n):
            c01 += J[0, k] * J[1, k]
        w = np.sqrt(max(s0 * s1 - c01 * c01, 0.0))
        if w < w0:
            lam2 = max(lam2, (lam_max * (1.0 - w / w0)) ** 2)
    for r in range(2):
        jdq = 0.0
        for k in range(n):
            jdq += Jd[r, k] * qd[k]
        b[r] = xdddes[r] - jdq
    xd0 = 0.0
    xd1 = 0.0
    for k in range(n):
        xd0 += J[0, k] * qd[k]
        xd1 += J[1, k] * qd[k]
    ep0, ep1 = xdes[0] - x[0], xdes[1] - x[1]
    ev0, ev1 = xddes[0] - xd0, xddes[1] - xd1
    b[0] += Kp[0, 0] * ep0 + Kp[0, 1] * ep1 + Kv[0, 0] * ev0 + Kv[0, 1] * ev1
    b[1] += Kp[1, 0] * ep0 + Kp[1, 1] * ep1 + Kv[1, 0] * ev0 + Kv[1, 1] * ev1
    det0 = _wpinv_k(J, dummy, True, lam2, Jp, WJt)
    if lam2 == 0.0 and det0 == 0.0:
        return 1
    for a in range(n):
        v[a] = -beta * qd[a]
    if method == 0 or (method == 1 and proj == 0):
        _proj_apply(Jp, J, v, pv)          # Euclidean projector I - J⁺J
    if method == 0:
        for a in range(n):
            qdd[a] = Jp[a, 0] * b[0] + Jp[a, 1] * b[1] + pv[a]
        return 0
    _rigid_mc_w(cs, sn, ths, L, m_rod, rot, m_tip, M, c, Jpt, ap, base_a, Jb)    # θ_i, θ̇_i as in _kin_w
    _inv_spd(M, Minv, tmp)
    _wpinv_k(J, Minv, False, lam2, JM, WJt)
    if method == 2:
        for a in range(n):
            acc = 0.0
            for k in range(n):
                acc += Minv[a, k] * c[k]
            v[a] -= acc                      # z = -(M⁻¹c + βq̇)
    if method == 2 or proj == 1:
        _proj_apply(JM, J, v, pv)          # inertia-metric projector I - J_M⁺J
    for a in range(n):
        qdd[a] = JM[a, 0] * b[0] + JM[a, 1] * b[1] + pv[a]
    return 0


@_njit
def _clik_euler_k(q0, qd0, h, nsteps, every, Xd, Xdd, Xddd, L, m_rod, rot, m_tip, method, proj, beta, Kp, Kv,
                  lam2, w0, lam_max, Q, QD, QDD):
    """Forward Euler (Sec. E.5) of the CLIK of Fig. E.1; stores every ``every``-th step. Returns the failing step."""
    n = q0.size
    q = q0.copy()
    qd = qd0.copy()
    qdd = np.empty(n)
    wk = _clik_work(n)
    k_out = 0
    for s in range(nsteps + 1):
        st = _clik_acc_w(q, qd, Xd[s], Xdd[s], Xddd[s], L, m_rod, rot, m_tip, method, proj, beta, Kp, Kv, lam2, w0,
                         lam_max, qdd, wk)
        if st != 0:
            return s
        if s % every == 0:
            for i in range(n):
                Q[k_out, i] = q[i]
                QD[k_out, i] = qd[i]
                QDD[k_out, i] = qdd[i]
            k_out += 1
        if s == nsteps:
            break
        ok = True
        for i in range(n):
            q[i] += h * qd[i]
            qd[i] += h * qdd[i]
            if not (np.isfinite(q[i]) and np.isfinite(qd[i])):
                ok = False
        if not ok:
            return -s - 2
    return -1


@_njit
def _clik_rhs_k(y, xdes, xddes, xdddes, L, m_rod, rot, m_tip, method, proj, beta, Kp, Kv, lam2, w0, lam_max, out):
    """First-order CLIK right-hand side [q̇, q̈] for the adaptive integrator; returns the status."""
    n = y.size // 2
    qdd = np.empty(n)
    st = _clik_acc_k(y[:n], y[n:], xdes, xddes, xdddes, L, m_rod, rot, m_tip, method, proj, beta, Kp, Kv, lam2, w0,
                     lam_max, qdd)
    for i in range(n):
        out[i] = y[n + i]
        out[n + i] = qdd[i]
    return st


@_njit
def _weighted_acc_k(q, qd, xdes, xddes, xdddes, L, W, z, proj, beta, Kp, Kv, lam2_fixed, w0, lam_max, qdd):
    """``q̈ = J_W⁺ b + P (z - βq̇)`` with P = I - J⁺J (proj 0) or I - J_W⁺J (proj 1): the LMEE case."""
    n = q.size
    x = np.empty(2)
    J = np.empty((2, n))
    Jd = np.empty((2, n))
    _kin_all(q, qd, L, x, J, Jd)
    lam2 = lam2_fixed
    if w0 > 0.0:
        s0 = 0.0
        s1 = 0.0
        c01 = 0.0
        for k in range(n):
            s0 += J[0, k] * J[0, k]
            s1 += J[1, k] * J[1, k]
            c01 += J[0, k] * J[1, k]
        w = np.sqrt(max(s0 * s1 - c01 * c01, 0.0))
        if w < w0:
            lam2 = max(lam2, (lam_max * (1.0 - w / w0)) ** 2)
    b = np.empty(2)
    xd0 = 0.0
    xd1 = 0.0
    for k in range(n):
        xd0 += J[0, k] * qd[k]
        xd1 += J[1, k] * qd[k]
    for r in range(2):
        jdq = 0.0
        for k in range(n):
            jdq += Jd[r, k] * qd[k]
        b[r] = xdddes[r] - jdq
    ep0, ep1 = xdes[0] - x[0], xdes[1] - x[1]
    ev0, ev1 = xddes[0] - xd0, xddes[1] - xd1
    b[0] += Kp[0, 0] * ep0 + Kp[0, 1] * ep1 + Kv[0, 0] * ev0 + Kv[0, 1] * ev1
    b[1] += Kp[1, 0] * ep0 + Kp[1, 1] * ep1 + Kv[1, 0] * ev0 + Kv[1, 1] * ev1
    WJt = np.empty((n, 2))
    Winv = np.empty((n, n))
    tmp = np.empty((n, n))
    _inv_spd(W, Winv, tmp)
    JW = np.empty((n, 2))
    if _wpinv_k(J, Winv, False, lam2, JW, WJt) == 0.0 and lam2 == 0.0:
        return 1
    v = np.empty(n)
    pv = np.empty(n)
    for a in range(n):
        v[a] = z[a] - beta * qd[a]
    if proj == 0:
        Jp = np.empty((n, 2))
        dummy = np.empty((1, 1))
        _wpinv_k(J, dummy, True, lam2, Jp, WJt)
        _proj_apply(Jp, J, v, pv)
    else:
        _proj_apply(JW, J, v, pv)
    for a in range(n):
        qdd[a] = JW[a, 0] * b[0] + JW[a, 1] * b[1] + pv[a]
    return 0




@_njit
def _flex_wz_k(M, c, n, Kinv, gamma, W, z):
    """The LMEE weight and task from M(q), c(q, q̇) of the flexible model (``FlexAware``): writes W (n, n), z (n).

    ``W = M_rf K_ff⁻¹ M_fr + γ s M_rr`` with ``s = tr(M_rf K_ff⁻¹ M_fr) / tr(M_rr)``, ``z = -W⁻¹ M_rf K_ff⁻¹ c_f``
    (W SPD: solved by Cholesky). Returns False if W is not positive definite.
    """
    N = M.shape[0]
    tr_f = 0.0
    tr_r = 0.0
    for a in range(n):
        for b in range(a, n):
            s = 0.0
            for k in range(n, N):
                s += M[a, k] * Kinv[k - n] * M[b, k]
            W[a, b] = s
        tr_f += W[a, a]
        tr_r += M[a, a]
    sc = gamma * tr_f / tr_r
    for a in range(n):
        for b in range(a, n):
            W[a, b] += sc * M[a, b]
            W[b, a] = W[a, b]
    # rhs r = M_rf K⁻¹ c_f, then W z = -r by Cholesky W = R Rᵀ (lower R in a work copy)
    R = np.empty((n, n))
    r = np.empty(n)
    for a in range(n):
        s = 0.0
        for k in range(n, N):
            s += M[a, k] * Kinv[k - n] * c[k]
        r[a] = s
    for j in range(n):
        d = W[j, j]
        for k in range(j):
            d -= R[j, k] * R[j, k]
        if not d > 0.0:
            return False
        R[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            s = W[i, j]
            for k in range(j):
                s -= R[i, k] * R[j, k]
            R[i, j] = s / R[j, j]
    for i in range(n):                     # R u = -r
        s = -r[i]
        for k in range(i):
            s -= R[i, k] * z[k]
        z[i] = s / R[i, i]
    for i in range(n - 1, -1, -1):         # Rᵀ z = u
        s = z[i]
        for k in range(i + 1, n):
            s -= R[k, i] * z[k]
        z[i] = s / R[i, i]
    return True


@_njit
def _quintic_k(coef, T, t, x, xd, xdd):
    """A quintic ``Σ a_k s^k`` (coef (6, d)) and its two derivatives at the times t, held outside [0, T] (Horner)."""
    d = coef.shape[1]
    for i in range(t.size):
        s = min(max(t[i], 0.0), T)
        inside = 0.0 <= t[i] <= T
        for j in range(d):
            c0, c1, c2, c3, c4, c5 = coef[0, j], coef[1, j], coef[2, j], coef[3, j], coef[4, j], coef[5, j]
            x[i, j] = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
            if inside:
                xd[i, j] = c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))
                xdd[i, j] = 2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))
            else:
                xd[i, j] = 0.0
                xdd[i, j] = 0.0
