"""Symbolic assumed-modes dynamics of a planar n-link flexible arm, Eqs. (C.41)-(C.64).

The derivation follows Paper C step by step:

1. flexible kinematics (C.1)-(C.7) with the linearised elastic rotation ``E_i = I + w'_ie S`` (C.7);
2. kinetic energy of hubs, links and payload (C.41)-(C.44), with the spatial integrals replaced by the modal
   constants v, w, z of (C.50)-(C.52);
3. gravitational potential (C.47)-(C.49) and elastic potential (C.46), (C.53);
4. ``M(q)`` as the Hessian of T in q̇, ``c(q, q̇)`` from (C.62) in the equivalent form
   ``c = (∂(M q̇)/∂q) q̇ - ∂T/∂q`` (N² instead of N³ derivatives; identical after summation, see
   :func:`christoffel_c`), ``g = ∂U_g/∂q`` (C.63).

All modal constants, lengths, masses, inertias and gravity are *symbols*: the generated numeric code takes them
as a flat parameter vector (layout from :func:`param_layout`), so configuration-dependent modes (lookup table of
Section C.3) can be fed in without re-deriving.

Derivation note: every 2x2 matrix in (C.5)-(C.7) has the form ``a I + b S`` and such matrices commute, so
``W_i = A_1 E_1 A_2 ... E_{i-1} A_i = R(q_1+...+q_i) · Π_{k<i} E_k``. We use this product order; it is exact,
not an approximation, and keeps the trigonometric arguments short.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field


class _LazySympy:
    """sympy is imported on first use, so loading cached generated code does not pay sympy's import time."""

    def __getattr__(self, name):
        import sympy

        globals()["sp"] = sympy
        return getattr(sympy, name)


sp = _LazySympy()

__all__ = ["SymbolicArm", "StructuredArm", "derive", "derive_literal", "param_layout", "christoffel_c"]


def _check_sizes(n_links: int, n_modes: int) -> None:
    if not isinstance(n_links, (int,)) or isinstance(n_links, bool) or n_links < 1:
        raise ValueError(f"n_links must be an integer >= 1, got {n_links!r}")
    if not isinstance(n_modes, (int,)) or isinstance(n_modes, bool) or n_modes < 1:
        raise ValueError(f"n_modes (n_f) must be an integer >= 1, got {n_modes!r}")


def param_layout(n_links: int, n_modes: int) -> list[tuple[str, int]]:
    """Names and sizes of the entries of the flat parameter vector of the generated functions.

    Per link ``i`` (1-based): ``ell_i`` (m), ``rho_i`` (kg/m), ``phie_i`` (n_f), ``dphie_i`` (n_f, 1/m·m),
    ``v_i`` (n_f, C.50), ``w_i`` (n_f, C.51), ``z_i`` (upper triangle of the n_f x n_f matrix C.52, row major);
    then ``mh`` (n hub masses, kg), ``Jh`` (n hub inertias, kg m²), ``mp``, ``Jp`` (payload), ``gv`` (2, m/s²).
    The modal constants are those of Eqs. (C.50)-(C.52).

    Parameters
    ----------
    n_links, n_modes : int
        Number of links n and of assumed modes per link n_f (>= 1).

    Returns
    -------
    list of (name, size)

    Examples
    --------
    >>> [s for _, s in param_layout(1, 2)][:7]
    [1, 1, 2, 2, 2, 2, 3]
    """
    _check_sizes(n_links, n_modes)
    nz = n_modes * (n_modes + 1) // 2
    out: list[tuple[str, int]] = []
    for i in range(1, n_links + 1):
        out += [(f"ell_{i}", 1), (f"rho_{i}", 1), (f"phie_{i}", n_modes), (f"dphie_{i}", n_modes),
                (f"v_{i}", n_modes), (f"w_{i}", n_modes), (f"z_{i}", nz)]
    out += [("mh", n_links), ("Jh", n_links), ("mp", 1), ("Jp", 1), ("gv", 2)]
    return out


@dataclass
class SymbolicArm:
    """Result of :func:`derive`: symbols and expressions of the Lagrangian model (C.54)-(C.64).

    Attributes
    ----------
    n_links : int
        Number of links n.
    n_modes : int
        Number of assumed modes per link n_f.
    q, qd : list of sympy.Symbol
        Generalised coordinates ``[q_r1..q_rn, q_f11..q_fnnf]`` (C.56)-(C.58) and their rates.
    params : list of sympy.Symbol
        Flat parameter symbols in the order of :func:`param_layout`.
    T, Ug, Ue : sympy.Expr
        Kinetic (C.41), gravitational (C.47)-(C.49) and elastic (C.46) energy.
    M : sympy.Matrix
        Inertia matrix, Hessian of T in q̇.
    c, g : sympy.Matrix
        Coriolis/centripetal vector (C.62) and gravity vector (C.63).
    k_syms : list of sympy.Symbol
        Modal stiffness symbols ``k_ij`` [N/m] of the elastic energy Ue = ½ Σ k_ij q_fij² (C.46).
    seconds : float
        Wall time of the derivation [s].
    tip : list of tuple of sympy.Expr
        Tip positions r_2 .. r_{n+1} (C.4) as (x, y) expressions [m].
    """

    n_links: int
    n_modes: int
    q: list
    qd: list
    params: list
    T: sp.Expr
    Ug: sp.Expr
    Ue: sp.Expr
    M: sp.Matrix
    c: sp.Matrix
    g: sp.Matrix
    k_syms: list = field(default_factory=list)
    seconds: float = 0.0
    tip: list = field(default_factory=list)


def _symbols(n: int, nf: int):
    qr = [sp.Symbol(f"q_r{i}", real=True) for i in range(1, n + 1)]
    qf = [[sp.Symbol(f"q_f{i}{j}", real=True) for j in range(1, nf + 1)] for i in range(1, n + 1)]
    q = qr + [s for row in qf for s in row]
    qd = [sp.Symbol("d" + s.name, real=True) for s in q]
    P: dict[str, object] = {}
    flat = []
    for name, size in param_layout(n, nf):
        if name.startswith("z_"):
            i = name.split("_")[1]
            Z = [[None] * nf for _ in range(nf)]
            for a in range(nf):
                for b in range(a, nf):
                    s = sp.Symbol(f"z_{i}_{a + 1}{b + 1}", real=True)
                    Z[a][b] = Z[b][a] = s
                    flat.append(s)
            P[name] = Z
        elif name.startswith(("ell_", "rho_")) or name in ("mp", "Jp"):
            s = sp.Symbol(name, positive=True) if name.startswith(("ell", "rho")) else sp.Symbol(name, real=True)
            P[name] = s
            flat.append(s)
        else:
            syms = [sp.Symbol(f"{name}_{k + 1}", real=True) for k in range(size)]
            P[name] = syms
            flat += syms
    return qr, qf, q, qd, P, flat


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def _rot(theta):
    """Matrix a I + b S stored as the pair (a, b) (a planar rotation/scaling, commutes with every other)."""
    return (sp.cos(theta), sp.sin(theta))


def _mul(A, B):
    """Product of two (a I + b S) matrices: (a1 a2 - b1 b2, a1 b2 + b1 a2) since S² = -I."""
    return (A[0] * B[0] - A[1] * B[1], A[0] * B[1] + A[1] * B[0])


def _apply(A, v):
    """(a I + b S) v for a 2-vector v."""
    return (A[0] * v[0] - A[1] * v[1], A[1] * v[0] + A[0] * v[1])


def _time_derivative(expr_pair, q, qd):
    return tuple(sum(sp.diff(e, qk) * dqk for qk, dqk in zip(q, qd)) for e in expr_pair)


@dataclass
class StructuredArm:
    """Result of :func:`derive`: the arm as weighted "generalised points" and their Jacobians.

    Every body of the arm is written as a set of 2-vectors ``V_a(q)`` with a constant symmetric weight matrix
    ``G`` (a Gram matrix of mass moments), so that the kinetic energy (C.41)-(C.44) is exactly
    ``T = ½ Σ_ab G_ab V̇_a·V̇_b + ½ Σ_r J_r (a_r·q̇)²``. For link i the vectors are ``r_i``, ``W_i e_1`` and
    ``W_i e_2 q_fij`` (j = 1..n_f): the point at x is ``p_i(x) = r_i + x W_i e_1 + Σ_j φ_ij(x) W_i e_2 q_fij`` (C.3),
    so the Gram block holds ``ρℓ, ρℓ²/2, ρℓ³/3`` and the modal constants v (C.50), w (C.51), z (C.52).
    Hubs add their mass to ``r_i`` (C.42), the payload is the vector ``r_{n+1}`` (C.44), and hub/payload inertias
    act on the absolute angles α_i (C.8) and α̂_{n+1} (C.9), which are linear in q.

    With ``J_a = ∂V_a/∂q`` this gives ``M = Σ G_ab J_aᵀ J_b + Σ J_r a_r a_rᵀ`` (the Hessian of T in q̇),
    ``c = Σ G_ab J_aᵀ (J̇_b q̇)`` (equal to (C.62): Lagrange's equations of T with constant G) and
    ``g = -Σ μ_a J_aᵀ g_v`` (C.63) with first mass moments μ_a.

    Attributes
    ----------
    n_links : int
        Number of links n.
    n_modes : int
        Number of assumed modes per link n_f.
    q, qd : list of sympy.Symbol
        Generalised coordinates (C.56)-(C.58) and their rates.
    params : list of sympy.Symbol
        Flat parameter symbols in the order of :func:`param_layout`.
    V : list of tuple of sympy.Expr
        The generalised points ``V_a(q)`` as (x, y) expressions [m].
    J : list of list
        Jacobians ``J_a = ∂V_a/∂q`` as ``[row_x (N), row_y (N)]``.
    Jd : list of tuple of sympy.Expr
        Convective terms ``J̇_a q̇`` as (x, y) expressions.
    groups : list of tuple of int
        ``(start, stop)`` index ranges of V sharing a Gram block.
    G : sympy.Matrix
        Block-diagonal Gram matrix of mass moments (nvec x nvec).
    mu : list of sympy.Expr
        First mass moments μ_a per vector [kg] (gravity, Eq. (C.63)).
    rot : list of tuple
        Rotary inertias ``(J_r symbol, [a_k] N coefficients)`` of hubs and payload, Eqs. (C.8)-(C.9).
    tip_index : list of int
        Index in V of the vectors r_2 .. r_{n+1}.
    tips : list of tuple of sympy.Expr
        Tip positions (C.4) as (x, y) expressions [m].
    seconds : float
        Wall time of the derivation [s].
    """

    n_links: int
    n_modes: int
    q: list
    qd: list
    params: list
    V: list            # list of (x, y) sympy expressions
    J: list            # list of [row_x (N), row_y (N)]
    Jd: list           # list of (x, y): J̇_a q̇
    groups: list       # (start, stop) index ranges of V sharing a Gram block
    G: sp.Matrix       # nvec x nvec, block diagonal
    mu: list           # first mass moments per vector (gravity)
    rot: list          # (inertia symbol, [a_k] N coefficients)
    tip_index: list    # index of the vector r_{i+1} ... (tips computed from V)
    tips: list
    seconds: float = 0.0

    @property
    def N(self) -> int:
        """Number of generalised coordinates N = n + n n_f (C.56)."""
        return len(self.q)

    def matrices(self):
        """Assemble sympy ``M, c, g``, Eqs. (C.59), (C.62), (C.63) (slow for big arms; for display and checks).

        Returns
        -------
        tuple of sympy.Matrix
            ``(M, c, g)``: the N x N inertia matrix and the N x 1 Coriolis/centripetal and gravity vectors.
        """
        N = self.N
        gv = [s for s in self.params if s.name.startswith("gv_")]
        M = sp.zeros(N, N)
        c = sp.zeros(N, 1)
        g = sp.zeros(N, 1)
        for (s0, s1) in self.groups:
            for a in range(s0, s1):
                for b in range(s0, s1):
                    Gab = self.G[a, b]
                    if Gab == 0:
                        continue
                    for k in range(N):
                        for d in range(2):
                            if self.J[a][d][k] == 0:
                                continue
                            c[k] += Gab * self.J[a][d][k] * self.Jd[b][d]
                            for l in range(N):
                                M[k, l] += Gab * self.J[a][d][k] * self.J[b][d][l]
        for Jr, arow in self.rot:
            for k in range(N):
                for l in range(N):
                    M[k, l] += Jr * arow[k] * arow[l]
        for a, mu in enumerate(self.mu):
            for k in range(N):
                g[k] -= mu * (self.J[a][0][k] * gv[0] + self.J[a][1][k] * gv[1])
        return M, c, g


def _jmul(X, Y):
    """Product of two jets (value, rate, acceleration at q̈ = 0) of (a I + b S) pairs: Leibniz's rule."""
    v = _mul(X[0], Y[0])
    d1 = _mul(X[1], Y[0])
    d2 = _mul(X[0], Y[1])
    dot = (d1[0] + d2[0], d1[1] + d2[1])
    a1, a2, a3 = _mul(X[2], Y[0]), _mul(X[1], Y[1]), _mul(X[0], Y[2])
    acc = (a1[0] + 2 * a2[0] + a3[0], a1[1] + 2 * a2[1] + a3[1])
    return (v, dot, acc)


def _jadd(X, Y):
    return tuple((X[k][0] + Y[k][0], X[k][1] + Y[k][1]) for k in range(3))


def _jconst(pair):
    z = (sp.Integer(0), sp.Integer(0))
    return (pair, z, z)


def derive(n_links: int = 3, n_modes: int = 2) -> StructuredArm:
    """Derive the assumed-modes model of the planar n-link arm, Eqs. (C.1)-(C.19), (C.41)-(C.64).

    sympy differentiates the positions of the generalised points (see :class:`StructuredArm`) to obtain their
    Jacobians and the velocity-product terms ``J̇ q̇``; ``M``, ``c``, ``g`` follow from them without expanding the
    kinetic energy, which keeps a 6-link, 3-mode derivation to seconds. :func:`derive_literal` takes the
    thesis's literal route (energy → Hessian → Christoffel sum (C.62)) and agrees on small cases (tests).

    Parameters
    ----------
    n_links : int
        Number of links n (>= 1).
    n_modes : int
        Assumed modes per link n_f (>= 1), Eq. (C.25).

    Returns
    -------
    StructuredArm

    Examples
    --------
    >>> s = derive(2, 1)
    >>> s.N, len(s.V)
    (4, 7)
    """
    _check_sizes(n_links, n_modes)
    t0 = time.perf_counter()
    n, nf = n_links, n_modes
    qr, qf, q, qd, P, flat = _symbols(n, nf)
    N = len(q)
    I2 = (sp.Integer(1), sp.Integer(0))
    e1, e2 = (sp.Integer(1), sp.Integer(0)), (sp.Integer(0), sp.Integer(1))
    zero2 = (sp.Integer(0), sp.Integer(0))
    r = (zero2, zero2, zero2)                # jets (value, rate, acceleration at q̈ = 0)
    E_prod = _jconst(I2)
    theta, theta_dot = sp.Integer(0), sp.Integer(0)
    V, Vj, groups, mu = [], [], [], []
    Gblocks = []
    rot = []
    alpha = [sp.Integer(0)] * N            # coefficients of α_i in q (C.8)
    tips, tip_index = [], []
    for i in range(n):
        ell, rho = P[f"ell_{i + 1}"], P[f"rho_{i + 1}"]
        phie, dphie = P[f"phie_{i + 1}"], P[f"dphie_{i + 1}"]
        v, w, Z = P[f"v_{i + 1}"], P[f"w_{i + 1}"], P[f"z_{i + 1}"]
        qfi = qf[i]
        theta, theta_dot = theta + qr[i], theta_dot + qd[i]
        R = (_rot(theta), (-sp.sin(theta) * theta_dot, sp.cos(theta) * theta_dot),
             (-sp.cos(theta) * theta_dot**2, -sp.sin(theta) * theta_dot**2))
        W = _jmul(R, E_prod)                                 # (C.5)
        alpha = list(alpha)
        alpha[i] = sp.Integer(1)
        rot.append((P["Jh"][i], list(alpha)))                # hub i rotates with α_i (C.42)
        start = len(Vj)
        Vj.append(r)
        Vj.append(W)
        for j in range(nf):   # W e_2 q_fij = W (i q_fij) in the complex reading of a I + b S
            Vj.append(_jmul(W, ((sp.Integer(0), qfi[j]), (sp.Integer(0), qd[n + i * nf + j]), zero2)))
        m_l = rho * ell
        Gb = sp.zeros(2 + nf, 2 + nf)
        Gb[0, 0] = m_l + P["mh"][i]
        Gb[0, 1] = Gb[1, 0] = rho * ell**2 / 2
        Gb[1, 1] = rho * ell**3 / 3
        for j in range(nf):
            Gb[0, 2 + j] = Gb[2 + j, 0] = v[j]
            Gb[1, 2 + j] = Gb[2 + j, 1] = w[j]
            for k in range(nf):
                Gb[2 + j, 2 + k] = Z[j][k]
        Gblocks.append(Gb)
        groups.append((start, len(Vj)))
        mu += [m_l + P["mh"][i], rho * ell**2 / 2] + list(v)
        w_e = sum(phie[j] * qfi[j] for j in range(nf))
        dw_e = sum(dphie[j] * qfi[j] for j in range(nf))
        w_e_dot = sum(phie[j] * qd[n + i * nf + j] for j in range(nf))
        dw_e_dot = sum(dphie[j] * qd[n + i * nf + j] for j in range(nf))
        r = _jadd(r, _jmul(W, ((ell, w_e), (sp.Integer(0), w_e_dot), zero2)))          # (C.4)
        tips.append(r[0])
        E_prod = _jmul(E_prod, ((sp.Integer(1), dw_e), (sp.Integer(0), dw_e_dot), zero2))  # (C.7)
        for j in range(nf):
            alpha[n + i * nf + j] = dphie[j]                          # α gains w'_ie (C.8)
    # payload at r_{n+1}, rotating with α̂_{n+1} (C.9), (C.44)
    start = len(Vj)
    Vj.append(r)
    Gblocks.append(sp.Matrix([[P["mp"]]]))
    groups.append((start, len(Vj)))
    mu.append(P["mp"])
    rot.append((P["Jp"], list(alpha)))
    tip_index = [g[0] for g in groups[1:]]
    G = sp.diag(*Gblocks)
    # J_a = ∂V_a/∂q by differentiation; J̇_a q̇ is the acceleration part of the jet (forward-mode rule)
    V = [v[0] for v in Vj]
    J = [[[sp.diff(e, s) for s in q] for e in Va] for Va in V]
    Jd = [v[2] for v in Vj]
    return StructuredArm(n, nf, q, qd, flat, V, J, Jd, groups, G, mu, rot, tip_index, tips,
                         time.perf_counter() - t0)

def derive_literal(n_links: int = 2, n_modes: int = 1) -> SymbolicArm:
    """Literal route of Paper C: T, U from (C.41)-(C.49), M = ∂²T/∂q̇², c from (C.62) form, g from (C.63).

    Slow (it differentiates the full kinetic energy); used on small cases to check :func:`derive`.

    Parameters
    ----------
    n_links : int
        Number of links n (>= 1).
    n_modes : int
        Assumed modes per link n_f (>= 1), Eq. (C.25).

    Returns
    -------
    SymbolicArm

    Examples
    --------
    >>> s = derive_literal(1, 1)
    >>> s.M.shape
    (2, 2)
    """
    _check_sizes(n_links, n_modes)
    t0 = time.perf_counter()
    n, nf = n_links, n_modes
    qr, qf, q, qd, P, flat = _symbols(n, nf)
    I2 = (sp.Integer(1), sp.Integer(0))
    e1, e2 = (sp.Integer(1), sp.Integer(0)), (sp.Integer(0), sp.Integer(1))

    r = (sp.Integer(0), sp.Integer(0))       # r_1 = 0 (joint 1 at the origin)
    E_prod = I2                               # Π_{k<i} E_k, (C.7)
    theta = sp.Integer(0)
    T = sp.Integer(0)
    Ug = sp.Integer(0)
    Ue = sp.Integer(0)
    gv = P["gv"]
    alpha_dot = sp.Integer(0)                 # running sum of joint rates and elastic tip slopes, (C.14)
    tips = []
    k_syms = []
    for i in range(n):
        ell, rho = P[f"ell_{i + 1}"], P[f"rho_{i + 1}"]
        phie, dphie = P[f"phie_{i + 1}"], P[f"dphie_{i + 1}"]
        v, w, Z = P[f"v_{i + 1}"], P[f"w_{i + 1}"], P[f"z_{i + 1}"]
        qfi = qf[i]
        theta = theta + qr[i]
        W = _mul(_rot(theta), E_prod)                      # (C.5) with commuting factors
        alpha_dot = alpha_dot + qd[i]
        # hub i at r_i, rotating with alpha_i, (C.42), (C.47)
        rdot = _time_derivative(r, q, qd)
        T += sp.Rational(1, 2) * P["mh"][i] * _dot(rdot, rdot) + sp.Rational(1, 2) * P["Jh"][i] * alpha_dot**2
        Ug += -P["mh"][i] * _dot(gv, r)
        # link i: p(x) = r + W [x, Σ φ_j q_fj]  ->  ṗ(x) = a + b x + Σ_j c_j φ_j(x), (C.3), (C.12), (C.43)
        Wdot = _time_derivative(W, q, qd)                  # Ẇ_i (C.18, C.19)
        a = rdot
        b = _apply(Wdot, e1)
        cj = [tuple(_apply(Wdot, e2)[k] * qfi[j] + _apply(W, e2)[k] * qd[n + i * nf + j] for k in range(2))
              for j in range(nf)]
        m_l = rho * ell
        Tl = m_l * _dot(a, a) + rho * ell**2 * _dot(a, b) + rho * ell**3 / 3 * _dot(b, b)
        for j in range(nf):
            Tl += 2 * v[j] * _dot(a, cj[j]) + 2 * w[j] * _dot(b, cj[j])
            for k in range(nf):
                Tl += Z[j][k] * _dot(cj[j], cj[k])
        T += sp.Rational(1, 2) * Tl
        # gravity of link i, (C.48): -g^T (m r + W [ρℓ²/2, Σ v_j q_fj])
        Ug += -(m_l * _dot(gv, r) + _dot(gv, _apply(W, (rho * ell**2 / 2, sum(v[j] * qfi[j] for j in range(nf))))))
        # elastic energy (C.46) with (C.53): ½ Σ k_ij q_fij², k_ij = m_ℓi ω_ij² kept as symbols
        for j in range(nf):
            kij = sp.Symbol(f"k_{i + 1}{j + 1}", positive=True)
            k_syms.append(kij)
            Ue += sp.Rational(1, 2) * kij * qfi[j] ** 2
        # tip of link i: r_{i+1} = r_i + W_i [ℓ_i, w_ie] (C.4); slope w'_ie enters E_i (C.7)
        w_e = sum(phie[j] * qfi[j] for j in range(nf))
        dw_e = sum(dphie[j] * qfi[j] for j in range(nf))
        r = tuple(r[k] + _apply(W, (ell, w_e))[k] for k in range(2))
        tips.append(r)
        E_prod = _mul(E_prod, (sp.Integer(1), dw_e))
        alpha_dot = alpha_dot + sum(dphie[j] * qd[n + i * nf + j] for j in range(nf))
    # payload at r_{n+1} rotating with alpha_hat_{n+1}, (C.44), (C.49)
    rdot = _time_derivative(r, q, qd)
    alpha_hat = alpha_dot
    T += sp.Rational(1, 2) * P["mp"] * _dot(rdot, rdot) + sp.Rational(1, 2) * P["Jp"] * alpha_hat**2
    Ug += -P["mp"] * _dot(gv, r)

    N = len(q)
    # M(q): Hessian of T in q̇ (T is a quadratic form in q̇)
    dT = [sp.diff(T, s) for s in qd]
    M = sp.zeros(N, N)
    for i in range(N):
        for j in range(i, N):
            M[i, j] = M[j, i] = sp.diff(dT[i], qd[j])
    # c(q, q̇) of (C.62): c_i = Σ_k ∂(∂T/∂q̇_i)/∂q_k q̇_k - ∂T/∂q_i   (∂T/∂q̇ = M q̇)
    c = sp.zeros(N, 1)
    for i in range(N):
        c[i] = sum(sp.diff(dT[i], q[k]) * qd[k] for k in range(N)) - sp.diff(T, q[i])
    g = sp.Matrix([sp.diff(Ug, s) for s in q])          # (C.63)
    return SymbolicArm(n, nf, q, qd, flat, T, Ug, Ue, M, c, g, k_syms, time.perf_counter() - t0, tips)


def christoffel_c(M: sp.Matrix, q: list, qd: list) -> sp.Matrix:
    """Coriolis/centripetal vector from Christoffel symbols, Eq. (C.62) as printed.

    ``c_i = Σ_j Σ_k (∂M_ij/∂q_k - ½ ∂M_jk/∂q_i) q̇_j q̇_k``. Summed over the symmetric pair (j, k) this equals the
    textbook form ``Σ_jk ½(∂M_ij/∂q_k + ∂M_ik/∂q_j - ∂M_jk/∂q_i) q̇_j q̇_k``, so the printed placement of the ½
    is correct. Used to cross-check :func:`derive` on small cases (it costs N³ derivatives).

    Parameters
    ----------
    M : sympy.Matrix
        Inertia matrix.
    q, qd : list of sympy.Symbol
        Coordinates and rates.

    Returns
    -------
    sympy.Matrix
        Column vector c.
    """
    N = len(q)
    dM = [[[sp.diff(M[i, j], q[k]) for k in range(N)] for j in range(N)] for i in range(N)]
    return sp.Matrix([sum((dM[i][j][k] - sp.Rational(1, 2) * dM[j][k][i]) * qd[j] * qd[k]
                          for j in range(N) for k in range(N)) for i in range(N)])
