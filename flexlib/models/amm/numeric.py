"""Independent numeric evaluation of M(q), c(q, q̇), g(q) without sympy, Eqs. (C.3)-(C.9), (C.41)-(C.63).

Positions are evaluated in complex form (a planar 2x2 matrix ``a I + b S`` is the complex number ``a + i b``):
``A_i = e^{i q_ri}`` (C.6), ``E_i = 1 + i w'_ie`` (C.7), ``W_i = Ŵ_{i-1} A_i`` (C.5),
``p_i(x) = r_i + W_i (x + i w_i(x))`` (C.3). Derivatives are exact, by forward-mode automatic differentiation
with second-order Taylor jets ``f(q + s u) = f0 + f1 s + f2 s² + O(s³)``: the Jacobian from the directions
``u = e_k`` and the velocity-product acceleration ``J̇ q̇ = 2 f2`` from ``u = q̇``. The kinetic energy (C.43) is
integrated over each link by Gauss-Legendre quadrature of the actual mode shapes φ(x) (``quadrature=True``) or
from the modal moments v, w, z (``quadrature=False``). Then (Lagrange's equations of a mass distribution)

``M = ∫ Jᵀ J dm + Σ J_r a_r a_rᵀ``, ``c = ∫ Jᵀ (J̇ q̇) dm``, ``g = -∫ Jᵀ g_v dm``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["Jet", "numeric_mcg"]


class Jet:
    """Second-order Taylor jet ``c0 + c1 s + c2 s²`` with complex numpy coefficients (broadcasting).

    Used by :func:`numeric_mcg` to differentiate the kinematics (C.3)-(C.9) without sympy.

    Parameters
    ----------
    c0 : array_like
        Value (zeroth-order coefficient), complex or real.
    c1 : array_like
        First-order coefficient (default 0).
    c2 : array_like
        Second-order coefficient (default 0).
    """

    __slots__ = ("c0", "c1", "c2")

    def __init__(self, c0, c1=0.0, c2=0.0):
        self.c0 = np.asarray(c0, dtype=complex)
        self.c1 = np.asarray(c1, dtype=complex) + 0 * self.c0
        self.c2 = np.asarray(c2, dtype=complex) + 0 * self.c0

    def __add__(self, o):
        o = o if isinstance(o, Jet) else Jet(o)
        return Jet(self.c0 + o.c0, self.c1 + o.c1, self.c2 + o.c2)

    __radd__ = __add__

    def __mul__(self, o):
        if not isinstance(o, Jet):
            return Jet(self.c0 * o, self.c1 * o, self.c2 * o)
        return Jet(self.c0 * o.c0, self.c0 * o.c1 + self.c1 * o.c0,
                   self.c0 * o.c2 + self.c1 * o.c1 + self.c2 * o.c0)

    __rmul__ = __mul__

    @staticmethod
    def expi(theta: "Jet") -> "Jet":
        """``exp(i θ)`` of a real jet θ (a joint rotation, Eq. (C.6)).

        Parameters
        ----------
        theta : Jet
            Angle jet [rad] with real coefficients.

        Returns
        -------
        Jet
            The jet of ``exp(i θ)`` to second order.
        """
        e = np.exp(1j * theta.c0)
        return Jet(e, 1j * theta.c1 * e, (1j * theta.c2 - 0.5 * theta.c1**2) * e)


def _link_data(modes, nf, quadrature, n_gauss):
    out = []
    for md in modes:
        L, rho = float(md.length), float(md.rho)
        if quadrature:
            xg, wg = np.polynomial.legendre.leggauss(n_gauss)
            x = 0.5 * L * (xg + 1)
            wq = 0.5 * L * wg * rho
            phi = np.asarray(md.phi(x))[:nf]
            out.append(("quad", L, x, wq, phi, np.asarray(md.phi_e)[:nf], np.asarray(md.dphi_e)[:nf]))
        else:
            out.append(("moments", L, rho, np.asarray(md.v)[:nf], np.asarray(md.w)[:nf],
                        np.asarray(md.z)[:nf, :nf], np.asarray(md.phi_e)[:nf], np.asarray(md.dphi_e)[:nf]))
    return out


def numeric_mcg(q, qd, modes, hub_masses, hub_inertias, payload_mass, payload_inertia, gravity,
                quadrature: bool = True, n_gauss: int = 40):
    """M(q), c(q, q̇), g(q) of the planar arm by automatic differentiation of the kinematics (no sympy).

    An independent route to Eqs. (C.59), (C.62) and (C.63): the kinetic energy (C.41)-(C.44) is evaluated on
    jets of the positions (C.3)-(C.9) instead of symbolically.

    Parameters
    ----------
    q, qd : array_like (N,)
        Coordinates ``[q_r, q_f]`` (C.56)-(C.58) and rates.
    modes : sequence of LinkModes
        Per link: ``length``, ``rho``, ``phi(x)``, ``phi_e``, ``dphi_e`` (and ``v``, ``w``, ``z`` when
        ``quadrature=False``).
    hub_masses, hub_inertias : sequence (n,)
        m_hi (kg), J_hi (kg m²).
    payload_mass, payload_inertia : float
        m_p (kg), J_p (kg m²).
    gravity : sequence of 2 float
        g_v (m/s²).
    quadrature : bool
        Integrate (C.43), (C.48) over the mode shapes (True) or use the modal moments (C.50)-(C.52).
    n_gauss : int
        Gauss-Legendre points per link.

    Returns
    -------
    M : ndarray (N, N)
    c, g : ndarray (N,)
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    n = len(modes)
    N = q.size
    nf = (N - n) // n
    if nf < 1 or n + n * nf != N or qd.shape != q.shape:
        raise ValueError(f"q and qd must have n + n*n_f entries (n={n}), got {q.shape}, {qd.shape}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        raise ValueError("q or qd contains NaN or inf")
    data = _link_data(modes, nf, quadrature, n_gauss)
    # directions: e_1 .. e_N (Jacobian columns) and q̇ (second-order term); batch axis 0 of length N + 1
    U = np.vstack([np.eye(N), qd])

    def coord(k):
        return Jet(np.full(N + 1, q[k]), U[:, k], 0.0)

    gv = complex(gravity[0], gravity[1])
    M = np.zeros((N, N))
    c = np.zeros(N)
    g = np.zeros(N)

    def add_mass(P: Jet, dm, gravity=True):
        """Accumulate a (distributed) point mass: P jets over (N+1, K) points with mass weights dm (K,)."""
        Jc = P.c1[:N]                      # (N, K): ∂p/∂q_k
        acc = 2 * P.c2[N]                  # (K,): J̇ q̇
        # Re(conj(a) b) = Re a Re b + Im a Im b
        M[:, :] += (Jc.real * dm) @ Jc.real.T + (Jc.imag * dm) @ Jc.imag.T
        c[:] += np.real(np.conj(Jc) * acc * dm).sum(axis=1)
        if gravity:
            g[:] -= np.real(np.conj(Jc) * gv * dm).sum(axis=1)

    r = Jet(np.zeros(N + 1))
    W_hat = Jet(np.ones(N + 1))
    alpha_row = np.zeros(N)
    for i in range(n):
        W = W_hat * Jet.expi(coord(i))                                   # W_i = Ŵ_{i-1} A_i (C.5), (C.6)
        alpha_row[i] = 1.0
        M += hub_inertias[i] * np.outer(alpha_row, alpha_row)           # hub i turns with α_i (C.42)
        add_mass(Jet(r.c0[:, None], r.c1[:, None], r.c2[:, None]), np.array([hub_masses[i]]))
        d = data[i]
        qf = [coord(n + i * nf + j) for j in range(nf)]
        if d[0] == "quad":
            _, L, x, wq, phi, phie, dphie = d
            wx = Jet(np.zeros((N + 1, x.size)))
            for j in range(nf):
                wx = wx + Jet(qf[j].c0[:, None], qf[j].c1[:, None], 0.0) * phi[j][None, :]
            P = Jet(r.c0[:, None], r.c1[:, None], r.c2[:, None]) + \
                Jet(W.c0[:, None], W.c1[:, None], W.c2[:, None]) * (wx * 1j + x[None, :])
            add_mass(P, wq)
        else:
            _, L, rho, v, w, z, phie, dphie = d
            # moments: treat the basis {1, x, φ_j} through its Gram matrix, diagonalised into virtual points
            G = np.zeros((2 + nf, 2 + nf))
            G[0, 0], G[0, 1], G[1, 1] = rho * L, rho * L**2 / 2, rho * L**3 / 3
            G[1, 0] = G[0, 1]
            G[0, 2:], G[1, 2:], G[2:, 2:] = v, w, z
            G[2:, 0], G[2:, 1] = v, w
            lam, Q = np.linalg.eigh(G)
            if np.any(lam <= 0):
                raise ValueError(f"modal moments of link {i + 1} do not form a positive definite Gram matrix")
            # p = r + W (x + i w) = Σ_b B_b e_b with B = [r + ... ]: virtual points P_m = Σ_b Q_bm B_b
            # basis functions 1, x, φ_j multiply r_i, W_i and i W_i q_fj
            B = [r, W] + [W * qf[j] * 1j for j in range(nf)]
            for m_ in range(2 + nf):
                Pm = Jet(np.zeros(N + 1))
                for b in range(2 + nf):
                    Pm = Pm + B[b] * Q[b, m_]
                add_mass(Jet(Pm.c0[:, None], Pm.c1[:, None], Pm.c2[:, None]), np.array([lam[m_]]), gravity=False)
            for b in range(2 + nf):      # gravity uses the first moments G[0, b] (C.48)
                g[:] -= G[0, b] * np.real(np.conj(B[b].c1[:N]) * gv)
        w_e = Jet(np.zeros(N + 1))
        dw_e = Jet(np.zeros(N + 1))
        for j in range(nf):
            w_e = w_e + qf[j] * phie[j]
            dw_e = dw_e + qf[j] * dphie[j]
        r = r + W * (w_e * 1j + L)                                       # (C.4)
        W_hat = W * (dw_e * 1j + 1.0)                                    # Ŵ_i = W_i E_i (C.7)
        alpha_row[n + i * nf: n + (i + 1) * nf] = dphie
    add_mass(Jet(r.c0[:, None], r.c1[:, None], r.c2[:, None]), np.array([payload_mass]))
    M += payload_inertia * np.outer(alpha_row, alpha_row)               # payload turns with α̂_{n+1} (C.44)
    return M, c, g
