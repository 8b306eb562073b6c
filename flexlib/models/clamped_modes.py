"""Clamped-mass mode shapes of a flexible link and their modal integrals (Paper C, Eqs. (C.20)-(C.53), (C.69)-(C.73)).

Each link is an Euler-Bernoulli beam, clamped at its joint (C.21, C.22) and loaded at its tip by the rigid body
formed by everything distal to it, in the undeformed configuration. That body has mass ``m_D``, first moment
``M_D`` (mass times the distance of its centre of mass along the link axis, measured from the tip) and moment of
inertia ``J_D`` about the tip (C.23, C.24), i.e. the tip carries the 2x2 mass matrix ``[[m_D, M_D], [M_D, J_D]]``
acting on (tip deflection, tip slope). This file solves one link (:func:`link_modes`) and every link of an arm
at a configuration (:func:`boundary_masses`, :func:`arm_modes`); the offline lookup table over (q2, q3) is
:mod:`flexlib.models.mode_table`, the drawing and the hub-mass inference :mod:`flexlib.models.mode_studies`, and
:mod:`flexlib.models.modes` (``fl.modes``) gathers all of them.

Numerics
--------
With ``lam = beta*L`` and the dimensionless tip loads ``mu = m_D/(rho L)``, ``eta = M_D/(rho L^2)``,
``j = J_D/(rho L^3)`` the characteristic equation det F(beta) = 0 of Eq. (C.38) reads (derived with sympy;
``det F = -2 rho^2 g(lam)``)::

    g(lam) = 1 + cos cosh + mu lam (cos sinh - sin cosh) - j lam^3 (sin cosh + cos sinh)
             - 2 eta lam^2 sin sinh + (mu j - eta^2) lam^4 (1 - cos cosh)

which for ``eta = 0`` is the classical tip-mass/tip-inertia frequency equation. Roots are bracketed by sign
changes of ``g / (cosh * scale)`` on a fine grid (log-spaced near zero, so huge tip masses whose first root tends
to zero are still caught) and refined with :func:`scipy.optimize.brentq`; a Wittrick-Williams eigenvalue count
(:func:`count_roots_below`, independent of sign changes) then certifies that no root was skipped (two roots
inside one grid cell would cancel their sign changes) — if not, the scan is repeated 40x finer. Mode shapes are evaluated in the
numerically stable basis ``A sin + B cos + C exp(-beta x) + D exp(-beta (L - x))``; the constants ``c1..c4`` of
(C.28) are reported as well (they satisfy C.37 exactly).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import brentq

from flexlib.checks import finite as _check_finite
from flexlib.checks import nonnegative as _check_nonneg
from flexlib.checks import positive as _check_positive

__all__ = [
    "LinkModes",
    "characteristic",
    "characteristic_thesis_c39",
    "link_modes",
    "BoundaryMasses",
    "boundary_masses",
    "arm_modes",
    "CLAMPED_FREE_BETA_L",
    "det_f_printed_f12",
    "count_roots_below",
]

#: First clamped-free roots beta*L of 1 + cos cosh = 0 (reference values for tests and docs).
CLAMPED_FREE_BETA_L = (1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349, 14.1371683910)


# ----------------------------------------------------------------------------------------------- validation
def _check_n_modes(n_modes) -> int:
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)):
        raise ValueError(f"n_modes must be an integer >= 1, got {n_modes!r}")
    if n_modes < 1 or n_modes > 30:
        raise ValueError(f"n_modes must be in 1..30, got {n_modes}")
    return int(n_modes)


# ------------------------------------------------------------------------------------- characteristic eqs
def characteristic(lam, mu: float, eta: float, j: float):
    """Dimensionless characteristic function g(lam) of the clamped-mass beam, Eqs. (C.38)-(C.39).

    ``det F(beta) = -2 rho^2 g(beta L)`` with F from Eq. (C.38) (F12 corrected, see module notes).

    Parameters
    ----------
    lam : array_like
        ``beta * L`` (dimensionless).
    mu, eta, j : float
        ``m_D/(rho L)``, ``M_D/(rho L^2)``, ``J_D/(rho L^3)``.

    Returns
    -------
    ndarray
        g(lam); its positive roots are the eigenvalues ``beta_j L``.

    Examples
    --------
    >>> round(float(characteristic(1.8751040687, 0, 0, 0)), 8)
    0.0
    """
    lam = np.asarray(lam, dtype=float)
    s, c, sh, ch = np.sin(lam), np.cos(lam), np.sinh(lam), np.cosh(lam)
    return (1 + c * ch + mu * lam * (c * sh - s * ch) - j * lam**3 * (s * ch + c * sh)
            - 2 * eta * lam**2 * s * sh + (mu * j - eta**2) * lam**4 * (1 - c * ch))


def _characteristic_scaled(lam, mu, eta, j):
    """g(lam) divided by a positive envelope, bounded for large lam and large loads (same sign, same roots)."""
    lam = np.asarray(lam, dtype=float)
    s, c, th = np.sin(lam), np.cos(lam), np.tanh(lam)
    sech = 1.0 / np.cosh(lam)
    g_over_ch = (sech + c + mu * lam * (c * th - s) - j * lam**3 * (s + c * th)
                 - 2 * eta * lam**2 * s * th + (mu * j - eta**2) * lam**4 * (sech - c))
    env = 1.0 + mu * lam + j * lam**3 + abs(eta) * lam**2 + abs(mu * j - eta**2) * lam**4
    return g_over_ch / env


def characteristic_thesis_c39(beta, rho, length, m_D, J_D, M_D):
    """Eq. (C.39) exactly as printed, written as LHS - RHS (dimensional).

    Used only to show that the printed transcendental equation equals ``-det F / 2`` of Eq. (C.38).

    Parameters
    ----------
    beta : array_like
        Wave numbers beta, 1/m.
    rho : float
        Mass per length rho, kg/m.
    length : float
        Link length L, m.
    m_D, J_D, M_D : float
        Tip mass (kg), inertia (kg m^2) and first moment (kg m), Eqs. (C.69)-(C.73).

    Returns
    -------
    ndarray
        LHS - RHS of the printed (C.39).
    """
    b = np.asarray(beta, dtype=float)
    s, c, sh, ch = (np.sin(b * length), np.cos(b * length), np.sinh(b * length), np.cosh(b * length))
    lhs = rho**2 + rho**2 * c * ch + J_D * b**4 * m_D + M_D**2 * b**4 * c * ch + b * m_D * rho * c * sh
    rhs = (M_D**2 * b**4 + b * m_D * rho * ch * s + J_D * b**4 * m_D * c * ch + J_D * b**3 * rho * c * sh
           + J_D * b**3 * rho * ch * s + 2 * M_D * b**2 * rho * s * sh)
    return lhs - rhs


def det_f_printed_f12(lam, mu: float, eta: float, j: float):
    """det F of Eq. (C.38) with F12 exactly as printed (extra ``- beta^2 M_D (cos - cosh)`` inside the bracket).

    Dimensionless (divided by rho^2, beta = lam/L), for showing what the misprint would do to the roots.

    Parameters
    ----------
    lam : array_like
        ``beta * L``.
    mu, eta, j : float
        ``m_D/(rho L)``, ``M_D/(rho L^2)``, ``J_D/(rho L^3)``.

    Returns
    -------
    ndarray
        det F with the printed F12.
    """
    lam = np.asarray(lam, dtype=float)
    s, c, sh, ch = np.sin(lam), np.cos(lam), np.sinh(lam), np.cosh(lam)
    F11 = (s + sh) + lam**2 * (eta * (s - sh) + j * lam * (c - ch))
    F12 = (c + ch) + lam**2 * (eta * (c - ch) - lam**2 * eta * (c - ch) - j * lam * (s + sh))
    F21 = (c + ch) - lam * (mu * (s - sh) + eta * lam * (c - ch))
    F22 = -lam * (mu * (c - ch) - eta * lam * (s + sh)) - (s - sh)
    return F11 * F22 - F12 * F21


def count_roots_below(lam: float, mu: float, eta: float, j: float) -> int:
    """Number of eigenvalues ``beta L`` below ``lam`` of the clamped-mass beam (Wittrick-Williams count).

    The count is ``J0 + s{K}``: ``J0`` eigenvalues of the clamped-clamped beam below ``lam``
    (``J0 = i - (1 - (-1)^i sgn(1 - cos cosh))/2``, ``i = floor(lam/pi)``) plus the number of negative
    eigenvalues of the 2x2 tip dynamic stiffness ``K_beam(lam) - lam^4 [[mu, eta], [eta, j]]`` (dimensionless,
    EI = rho = L = 1). It does not rely on sign changes, so it certifies that the bracketing of
    Eq. (C.39) missed no root. Undefined exactly at an eigenvalue.

    Parameters
    ----------
    lam : float
        ``beta * L`` bound.
    mu, eta, j : float
        ``m_D/(rho L)``, ``M_D/(rho L^2)``, ``J_D/(rho L^3)``.

    Returns
    -------
    int
        Number of eigenvalues below ``lam``.

    Examples
    --------
    >>> count_roots_below(3.0, 0.0, 0.0, 0.0), count_roots_below(5.0, 0.0, 0.0, 0.0)   # 1.8751, 4.6941
    (1, 2)
    """
    s, c, E = math.sin(lam), math.cos(lam), math.exp(-lam)
    p0, p1 = np.array([s, c, E, 1.0]), np.array([c, -s, -E, 1.0])
    p2, p3 = np.array([-s, -c, E, 1.0]), np.array([-c, s, -E, 1.0])
    N = np.array([[1.0, -E], [-1.0, -E], [1.0, 0.0], [0.0, 1.0]])   # stable-basis coefficients with w(0)=w'(0)=0
    kin = np.array([p0 @ N, lam * (p1 @ N)])                        # (w, w') at the tip
    force = np.array([-lam**3 * (p3 @ N), lam**2 * (p2 @ N)])        # (shear force, moment) applied at the tip
    Kb = force @ np.linalg.inv(kin)
    K = 0.5 * (Kb + Kb.T) - lam**4 * np.array([[mu, eta], [eta, j]])
    i = math.floor(lam / math.pi)
    j0 = i - (1 - (-1) ** i * np.sign(1.0 / math.cosh(lam) - c)) / 2
    return int(round(j0)) + int(np.sum(np.linalg.eigvalsh(K) < 0))


def _find_roots(n_modes: int, mu: float, eta: float, j: float) -> np.ndarray:
    """First ``n_modes`` positive roots of g: bracketed by sign changes, certified by a Wittrick-Williams count."""
    f = lambda x: float(_characteristic_scaled(x, mu, eta, j))  # noqa: E731
    # Adding (positive semi-definite) tip mass lowers every eigenvalue (Rayleigh), so root n lies below the
    # clamped-free root n < (n - 1/2) pi + 0.02; the grid is log-spaced near zero, then uniform.
    lam_hi = (n_modes - 0.5) * math.pi + 0.5
    for step in (0.004, 0.0001):
        grid = np.unique(np.concatenate([np.geomspace(1e-6, 0.2, 400), np.arange(0.2, lam_hi, step)]))
        vals = _characteristic_scaled(grid, mu, eta, j)
        roots = []
        for k in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0):
            a, b = grid[k], grid[k + 1]
            r = a if vals[k] == 0.0 else brentq(f, a, b, xtol=1e-14, rtol=1e-15, maxiter=200)
            if not roots or r - roots[-1] > 1e-9:
                roots.append(r)
            if len(roots) == n_modes:
                break
        if len(roots) == n_modes and _certified(roots, mu, eta, j):
            return np.asarray(roots)
    raise RuntimeError(f"could not certify {n_modes} roots below beta*L={lam_hi:.2f} (mu={mu}, eta={eta}, j={j}); "
                       f"found {len(roots)}; please report")


def _certified(roots, mu, eta, j) -> bool:
    """True if exactly k roots lie below the midpoint before root k+1 and n just above the last one."""
    below = [0.5 * roots[0]] + [0.5 * (a + b) for a, b in zip(roots[:-1], roots[1:])]
    ok = all(count_roots_below(x, mu, eta, j) == k for k, x in enumerate(below))
    return ok and count_roots_below(roots[-1] * (1 + 1e-7) + 1e-9, mu, eta, j) == len(roots)


# ------------------------------------------------------------------------------------------------ modes
@dataclass(frozen=True)
class LinkModes:
    """Clamped-mass modes of one link, normalised by the orthonormality condition Eq. (C.40).

    Attributes
    ----------
    rho, EI, length, m_D, J_D, M_D, n_modes
        The inputs (kg/m, N m^2, m, kg, kg m^2, kg m).
    beta : ndarray (n_modes,)
        Roots of Eq. (C.39) in 1/m.
    omega, freq_hz : ndarray (n_modes,)
        Natural frequencies from Eq. (C.29), rad/s and Hz.
    c1, c2, c3, c4 : ndarray (n_modes,)
        Constants of Eq. (C.28) (``c3 = -c1``, ``c4 = -c2``, Eq. (C.37)).
    phi_e, dphi_e : ndarray (n_modes,)
        Tip values phi(L), phi'(L).
    v, w : ndarray (n_modes,)
        Modal integrals Eqs. (C.50), (C.51) (kg, kg m).
    z, k : ndarray (n_modes, n_modes)
        Cross moments Eq. (C.52) (kg) and cross elasticity Eq. (C.53) (N/m) by quadrature.
    link_mass : float
        m_l = rho L (kg).
    """

    rho: float
    EI: float
    length: float
    m_D: float
    J_D: float
    M_D: float
    n_modes: int
    beta: np.ndarray
    omega: np.ndarray
    freq_hz: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    c3: np.ndarray
    c4: np.ndarray
    phi_e: np.ndarray
    dphi_e: np.ndarray
    v: np.ndarray
    w: np.ndarray
    z: np.ndarray
    k: np.ndarray
    link_mass: float
    _stable: np.ndarray = field(repr=False)  # (n_modes, 4): A, B, C, D of the stable basis

    def _eval(self, x, order: int) -> np.ndarray:
        x = np.atleast_1d(np.asarray(x, dtype=float))
        if not np.all(np.isfinite(x)):
            raise ValueError("x must be finite")
        if np.any(x < -1e-12) or np.any(x > self.length * (1 + 1e-12)):
            raise ValueError(f"x must lie in [0, length={self.length}] m")
        b = self.beta[:, None]
        bx = b * x[None, :]
        em = np.exp(-bx)
        ep = np.exp(-b * (self.length - x[None, :]))
        A, B, C, D = (self._stable[:, i:i + 1] for i in range(4))
        # d^n/dx^n of [sin, cos, e^{-bx}, e^{-b(L-x)}] cycles with period 4 (trig) / 2 (exp)
        trig = [(np.sin, np.cos), (np.cos, lambda t: -np.sin(t)), (lambda t: -np.sin(t), lambda t: -np.cos(t)),
                (lambda t: -np.cos(t), np.sin)][order]
        sgn = (-1.0) ** order
        return b**order * (A * trig[0](bx) + B * trig[1](bx) + sgn * C * em + D * ep)

    def phi(self, x) -> np.ndarray:
        """Mode shapes phi_j(x), Eq. (C.28).

        Parameters
        ----------
        x : array_like
            Positions along the link, m (0 <= x <= L).

        Returns
        -------
        ndarray (n_modes, len(x))
        """
        return self._eval(x, 0)

    def dphi(self, x) -> np.ndarray:
        """Slopes phi_j'(x) of Eq. (C.28).

        Parameters
        ----------
        x : array_like
            Positions along the link, m (0 <= x <= L).

        Returns
        -------
        ndarray (n_modes, len(x))
        """
        return self._eval(x, 1)

    def ddphi(self, x) -> np.ndarray:
        """Curvatures phi_j''(x) of Eq. (C.28) (bending moment / EI).

        Parameters
        ----------
        x : array_like
            Positions along the link, m (0 <= x <= L).

        Returns
        -------
        ndarray (n_modes, len(x))
        """
        return self._eval(x, 2)

    def dddphi(self, x) -> np.ndarray:
        """Third derivatives phi_j'''(x) of Eq. (C.28) (shear force / EI).

        Parameters
        ----------
        x : array_like
            Positions along the link, m (0 <= x <= L).

        Returns
        -------
        ndarray (n_modes, len(x))
        """
        return self._eval(x, 3)

    def orthonormality(self) -> np.ndarray:
        """Left side of Eq. (C.40) (with J_D in place of the printed k_D) divided by m_l; identity if normalised."""
        xg, wg = _gauss(self.length, self.n_modes)
        P = self.phi(xg)
        G = self.rho * (P * wg) @ P.T
        xe = np.array([self.length])
        pe, de = self.phi(xe)[:, 0], self.dphi(xe)[:, 0]
        G += (self.m_D * np.outer(pe, pe) + self.M_D * (np.outer(pe, de) + np.outer(de, pe))
              + self.J_D * np.outer(de, de))
        return G / self.link_mass


@functools.lru_cache(maxsize=64)
def _gauss_unit(n: int):
    return np.polynomial.legendre.leggauss(n)


def _gauss(length: float, n_modes: int):
    """Gauss-Legendre nodes/weights on [0, L]; exact for the smooth mode products up to ~1e-14."""
    xi, wi = _gauss_unit(48 + 12 * n_modes)
    return 0.5 * length * (xi + 1.0), 0.5 * length * wi


def link_modes(rho, EI, length, m_D, J_D, M_D, n_modes) -> LinkModes:
    """Solve the clamped-mass eigenvalue problem of one link, Eqs. (C.20)-(C.40), and its modal integrals (C.50)-(C.53).

    Parameters
    ----------
    rho : float
        Mass per unit length (kg/m), > 0.
    EI : float
        Flexural rigidity (N m^2), > 0.
    length : float
        Link length (m), > 0.
    m_D : float
        Tip mass (kg), >= 0.
    J_D : float
        Moment of inertia of the distal body about the tip (kg m^2), >= 0.
    M_D : float
        First moment of the distal body along the link axis (kg m), any sign, with ``m_D J_D >= M_D^2``.
    n_modes : int
        Number of modes n_f, 1..30.

    Returns
    -------
    LinkModes

    Raises
    ------
    ValueError
        If a parameter is out of range (the message names it).

    Examples
    --------
    >>> md = link_modes(rho=1.0, EI=1.0, length=1.0, m_D=0.0, J_D=0.0, M_D=0.0, n_modes=2)
    >>> np.round(md.beta, 4)
    array([1.8751, 4.6941])
    """
    rho = _check_positive("rho", rho)
    EI = _check_positive("EI", EI)
    L = _check_positive("length", length)
    m_D = _check_nonneg("m_D", m_D)
    J_D = _check_nonneg("J_D", J_D)
    M_D = _check_finite("M_D", M_D)
    n_modes = _check_n_modes(n_modes)
    if M_D**2 > m_D * J_D * (1 + 1e-9) + 1e-300:
        raise ValueError(f"tip mass matrix [[m_D, M_D], [M_D, J_D]] must be positive semi-definite "
                         f"(M_D^2 <= m_D*J_D); got m_D={m_D}, J_D={J_D}, M_D={M_D}")
    return _solve_link(rho, EI, L, m_D, J_D, M_D, n_modes)


@functools.lru_cache(maxsize=512)
def _solve_link(rho: float, EI: float, L: float, m_D: float, J_D: float, M_D: float, n_modes: int) -> LinkModes:
    """:func:`link_modes` on validated inputs, memoised: the result is a pure function of these seven numbers and
    immutable (frozen dataclass, read-only arrays), so equal inputs share one object (a benchmark case builds the
    truth's and the design model's modes, 2-3 ms a link, on every call)."""
    mu, eta, j = m_D / (rho * L), M_D / (rho * L**2), J_D / (rho * L**3)
    lam = _find_roots(n_modes, mu, eta, j)
    beta = lam / L
    omega = beta**2 * math.sqrt(EI / rho)  # Eq. (C.29)
    m_l = rho * L

    stable = np.empty((n_modes, 4))
    for i, lm in enumerate(lam):
        s, c, E = math.sin(lm), math.cos(lm), math.exp(-lm)
        # basis values at the tip: [sin, cos, e^{-bx}, e^{-b(L-x)}] and derivatives / beta^n
        p0 = np.array([s, c, E, 1.0])
        p1 = np.array([c, -s, -E, 1.0])
        p2 = np.array([-s, -c, E, 1.0])
        p3 = np.array([-c, s, -E, 1.0])
        Mx = np.array([
            [0.0, 1.0, 1.0, E],                       # phi(0) = 0, Eq. (C.31)
            [1.0, 0.0, -1.0, E],                      # phi'(0)/beta = 0, Eq. (C.32)
            p2 - j * lm**3 * p1 - eta * lm**2 * p0,   # Eq. (C.35) / beta^2
            p3 + mu * lm * p0 + eta * lm**2 * p1,     # Eq. (C.36) / beta^3
        ])
        _, sv, vt = np.linalg.svd(Mx)
        if sv[-1] > 1e-7 * sv[0]:  # the boundary-condition matrix must be singular at a true root
            raise RuntimeError(f"beta*L={lm} is not an accurate root (singular values {sv}); please report")
        stable[i] = vt[-1]
    # normalisation, Eq. (C.40): int rho phi_j phi_k + [phi, phi'](L) [[m, M], [M, J]] [phi, phi'](L)^T = m_l delta
    tmp = LinkModes(rho, EI, L, m_D, J_D, M_D, n_modes, beta, omega, omega / (2 * math.pi),
                    *(np.zeros(n_modes),) * 6, np.zeros(n_modes), np.zeros(n_modes), np.zeros((n_modes,) * 2),
                    np.zeros((n_modes,) * 2), m_l, stable)
    diag = np.diag(tmp.orthonormality())
    stable = stable / np.sqrt(diag)[:, None]
    # sign convention: tip deflection phi(L) > 0 (falls back to phi''(0) > 0 if the tip is a node)
    tmp = _replace_stable(tmp, stable)
    pe = tmp.phi(np.array([L]))[:, 0]
    d2 = tmp.ddphi(np.array([0.0]))[:, 0]
    scale = np.max(np.abs(tmp.phi(np.linspace(0, L, 41))), axis=1)
    sign = np.where(np.abs(pe) > 1e-6 * scale, np.sign(pe), np.sign(d2))
    stable = stable * sign[:, None]
    tmp = _replace_stable(tmp, stable)

    A, B, C, D = stable.T
    c1, c2 = A, B
    c3, c4 = D * np.exp(-lam) - C, D * np.exp(-lam) + C
    xe = np.array([L])
    phi_e = tmp.phi(xe)[:, 0]
    dphi_e = tmp.dphi(xe)[:, 0]
    xg, wg = _gauss(L, n_modes)
    P = tmp.phi(xg)
    P2 = tmp.ddphi(xg)
    v = rho * P @ wg                       # Eq. (C.50)
    w = rho * P @ (wg * xg)                # Eq. (C.51)
    z = rho * (P * wg) @ P.T               # Eq. (C.52)
    k = EI * (P2 * wg) @ P2.T              # Eq. (C.53), by quadrature (not by the identity it claims)
    arrays = [beta, omega, omega / (2 * math.pi), c1, c2, c3, c4, phi_e, dphi_e, v, w, z, k]
    for a in arrays + [stable]:
        a.setflags(write=False)  # the dataclass is frozen; keep its arrays immutable too
    return LinkModes(rho, EI, L, m_D, J_D, M_D, n_modes, *arrays, m_l, stable)


def _replace_stable(md: LinkModes, stable: np.ndarray) -> LinkModes:
    return replace(md, _stable=stable)


# ------------------------------------------------------------------------------------- boundary masses
@dataclass(frozen=True)
class BoundaryMasses:
    """Tip loads of one link, Eqs. (C.69)-(C.73).

    Parameters
    ----------
    m_D : float
        Tip mass, kg.
    J_D : float
        Tip inertia about the link end, kg m^2.
    M_D : float
        First moment of the tip body, kg m.
    """

    m_D: float
    J_D: float
    M_D: float


def boundary_masses(arm, q_r, payload_kg=None, distances: str = "exact") -> list[BoundaryMasses]:
    """Boundary masses m_Di, J_Di, M_Di of every link at configuration ``q_r``, Eqs. (C.69)-(C.73).

    For link i the distal body (hubs i+1.., links i+1.., payload) is treated as rigid in the undeformed
    configuration; with r_b the position of body b's centre of mass relative to the tip of link i (in the frame
    of link i): ``m_D = sum m_b``, ``M_D = sum m_b r_b,x`` (the projection on the link axis) and
    ``J_D = sum (J_b + m_b |r_b|^2)`` (about the tip). For three links this is (C.69)-(C.73) with the link-2
    distances (C.72, missing in the text) ``d_l33 = l_3/2``, ``d_p3 = l_3``.

    Parameters
    ----------
    arm : ArmParams
        From :func:`flexlib.lab.three_link_arm` (any ``n_links``).
    q_r : array_like (n_links,)
        Joint angles (rad); only q_2..q_n matter.
    payload_kg : float, optional
        Overrides ``arm.payload_kg`` (the payload inertia is scaled with the mass, see ``ArmParams``).
    distances : {"exact", "thesis"}
        ``"exact"``: |r_b|^2 by the law of cosines. ``"thesis"``: Eq. (C.70) as printed,
        ``d_l32 = l_2 + l_3/2 cos q_3`` and ``d_p2 = l_2 + l_3 cos q_3`` (projections on link 2; erratum).

    Returns
    -------
    list of BoundaryMasses, one per link.

    Examples
    --------
    >>> import flexlib as fl
    >>> b = boundary_masses(fl.lab.three_link_arm(2.0), [0.0, 0.0, 0.0])
    >>> round(b[2].m_D, 3), round(b[1].M_D, 4)     # link 3 carries the payload; M_D2 = (m_l3 l3/2 + m_p l3)
    (2.0, 3.8353)
    """
    n = arm.n_links
    q = np.asarray(q_r, dtype=float).ravel()
    if q.size != n:
        raise ValueError(f"q_r must have n_links={n} entries, got {q.size}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"q_r must be finite, got {q_r!r}")
    if distances not in ("exact", "thesis"):
        raise ValueError(f"distances must be 'exact' or 'thesis', got {distances!r}")
    if payload_kg is not None:
        arm = arm.with_payload(payload_kg)
    L = arm.length
    m_l = arm.link_mass
    m_h = arm.hub_masses_kg
    out = []
    for i in range(n):
        # bodies distal to link i: (mass, inertia about own centre, position in link-i tip frame,
        # position of the same point in the frame of link i+1 expressed along link i+1 -> for "thesis")
        bodies = []
        ang = 0.0          # orientation of link k relative to link i
        pos = np.zeros(2)  # joint k position relative to tip of link i
        along = 0.0        # projection on link i+1 of joint k position (thesis's distances)
        for k in range(i + 1, n):
            ang += q[k]
            u = np.array([math.cos(ang), math.sin(ang)])
            rel = ang - q[i + 1]
            bodies.append((m_h[k], arm.hub_inertias[k], pos.copy(), along))
            bodies.append((m_l[k], arm.J_link[k], pos + 0.5 * L[k] * u, along + 0.5 * L[k] * math.cos(rel)))
            pos = pos + L[k] * u
            along = along + L[k] * math.cos(rel)
        bodies.append((arm.payload_kg, arm.payload_inertia, pos.copy(), along))
        m_D = sum(b[0] for b in bodies)
        M_D = sum(b[0] * b[2][0] for b in bodies)
        if distances == "exact":
            J_D = sum(b[1] + b[0] * float(b[2] @ b[2]) for b in bodies)
        else:
            J_D = sum(b[1] + b[0] * b[3] ** 2 for b in bodies)
        out.append(BoundaryMasses(m_D=float(m_D), J_D=float(J_D), M_D=float(M_D)))
    return out


def arm_modes(arm, q_r, n_modes: int = 2, payload_kg=None, distances: str = "exact") -> list[LinkModes]:
    """Clamped-mass modes of every link of ``arm`` at configuration ``q_r`` (Section C.3).

    Parameters
    ----------
    arm : ArmParams
    q_r : array_like (n_links,)
        Joint angles (rad).
    n_modes : int
        Modes per link n_f.
    payload_kg : float, optional
        Overrides the arm's payload.
    distances : {"exact", "thesis"}
        See :func:`boundary_masses`.

    Returns
    -------
    list of LinkModes

    Examples
    --------
    >>> import flexlib as fl
    >>> md = arm_modes(fl.lab.three_link_arm(2.0), [0.0, 0.0, 0.0], 2)
    >>> np.round(md[2].freq_hz, 2)                  # Table C.3, link 3, m_p = 2 kg
    array([ 4.9 , 63.97])
    """
    n_modes = _check_n_modes(n_modes)
    if payload_kg is not None:
        arm = arm.with_payload(payload_kg)
    bms = boundary_masses(arm, q_r, distances=distances)
    return [link_modes(rho=arm.rho_A[i], EI=arm.EI[i], length=arm.length[i], m_D=b.m_D, J_D=b.J_D, M_D=b.M_D,
                       n_modes=n_modes)
            for i, b in enumerate(bms)]
