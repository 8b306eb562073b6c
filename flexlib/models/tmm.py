"""Transfer-matrix method (TMM) for chains of Euler-Bernoulli beams (Paper A, Sec. A.2.1.4; beyond the thesis).

Paper A lists the TMM as the fourth way of modelling a flexible link: every element carries a state vector from
one of its ends to the other, and the system matrix is the product of the element matrices, so no spatial
discretisation and no assumed mode shapes are needed. The thesis never uses it; here it is the exact (to root
tolerance) reference of the Paper A model comparison.

State and sign convention
-------------------------
At every station the state is ``z = (w, theta, M, Q)`` with the transverse displacement ``w`` (m), the slope
``theta = w'`` (rad), the bending moment ``M = EI w''`` (N m) and the shear ``Q = EI w'''`` (N), for harmonic
motion of angular frequency ``omega``. For a uniform segment ``EI w'''' = rho_A omega^2 w``; with
``beta^4 = rho_A omega^2 / EI`` and the Krylov functions ``S, T, U, V = (cosh +- cos)/2, (sinh +- sin)/2`` of
``beta l`` the *field matrix* is the exact solution operator (:func:`field_matrix`). Stationarity of
``U - omega^2 T_kin - W_ext`` across a station gives the *point matrices* (:func:`point_matrix`): a rigid body with
mass matrix ``[[m, S], [S, J]]`` on (w, theta) adds ``omega^2 (m w + S theta)`` to ``Q`` and subtracts
``omega^2 (S w + J theta)`` from ``M``; a rotational joint spring ``k`` adds ``M / k`` to ``theta``.

Frequency equation and certification
------------------------------------
The chain is clamped at its start (``w = theta = 0``) and free at its end (``M = Q = 0``), so with the overall
matrix ``T`` the frequency equation is ``det T[2:4, 2:4](omega) = 0`` — an entire function of omega (no poles).
Its roots are bracketed by sign changes on a grid uniform in ``sqrt(omega)`` (the roots are asymptotically evenly
spaced in beta) and refined with :func:`scipy.optimize.brentq`. Two roots inside one grid cell would cancel their
sign changes, so the result is certified by an independent Wittrick-Williams count (:func:`count_below`): the
number of natural frequencies below omega equals the number of clamped-clamped member frequencies below omega plus
the number of negative eigenvalues of the assembled exact dynamic stiffness matrix. The count is evaluated between
consecutive roots and just above the last one; if it disagrees the grid is refined, and if it still disagrees a
:class:`TMMCertificationError` (a ``ValueError``) is raised. Members are subdivided for the count so that each has
``beta l <= 2`` (the count is exact for any subdivision, and short members keep the stiffness matrix well
conditioned), the same Wittrick-Williams idea that :func:`flexlib.modes.count_roots_below` applies to one link.

The static deflection under gravity uses the same field matrices at ``omega = 0`` augmented by the load column
(uniform self-weight, point weights).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from flexlib.checks import count as _count
from flexlib.checks import finite as _finite
from flexlib.checks import nonnegative as _nonneg
from flexlib.checks import positive as _positive
from flexlib.lab import GRAVITY

__all__ = ["Segment", "PointBody", "JointSpring", "Chain", "TMMCertificationError", "field_matrix",
           "point_matrix", "spring_matrix", "clamped_mass_frequencies_hz", "locked_arm_chain",
           "locked_arm_frequencies_hz", "link_chain", "count_below", "MAX_FREQ"]

#: Largest number of frequencies the root search attempts (beyond it the determinant loses too many digits).
MAX_FREQ = 12


class TMMCertificationError(ValueError):
    """The root search could not certify (by the Wittrick-Williams count) that no frequency was missed."""


# --------------------------------------------------------------------------------------------------- elements
@dataclass(frozen=True)
class Segment:
    """Uniform Euler-Bernoulli beam segment (Paper A, Sec. A.2.1.4: one element of the transfer-matrix chain).

    Attributes
    ----------
    length : float
        Segment length l (m), > 0.
    EI : float
        Flexural rigidity (N m^2), > 0.
    rho_A : float
        Mass per unit length (kg/m), > 0.
    """

    length: float
    EI: float
    rho_A: float

    def __post_init__(self):
        _positive("length", self.length)
        _positive("EI", self.EI)
        _positive("rho_A", self.rho_A)


@dataclass(frozen=True)
class PointBody:
    """Rigid body attached at a station: mass, first moment and rotary inertia about the station (Sec. A.2.1.4).

    The mass matrix on (w, theta) is ``[[mass, first_moment], [first_moment, inertia]]`` as for the tip body of
    the clamped-mass modes (Eqs. (C.23), (C.24)).

    Attributes
    ----------
    mass : float
        Mass (kg), >= 0.
    inertia : float
        Moment of inertia about the station (kg m^2), >= 0.
    first_moment : float
        Mass times the distance of its centre of mass along the beam axis from the station (kg m),
        with ``first_moment^2 <= mass * inertia``.
    """

    mass: float = 0.0
    inertia: float = 0.0
    first_moment: float = 0.0

    def __post_init__(self):
        m = _nonneg("mass", self.mass)
        J = _nonneg("inertia", self.inertia)
        S = _finite("first_moment", self.first_moment)
        if S * S > m * J * (1 + 1e-9) + 1e-300:
            raise ValueError(f"first_moment^2 must be <= mass*inertia (a positive semi-definite mass matrix); "
                             f"got mass={m}, inertia={J}, first_moment={S}")


@dataclass(frozen=True)
class JointSpring:
    """Rotational spring between two stations: the slope jumps by M/k (Sec. A.2.1.4; joint elasticity).

    Attributes
    ----------
    stiffness : float
        Rotational stiffness k (N m/rad), > 0.
    """

    stiffness: float

    def __post_init__(self):
        _positive("stiffness", self.stiffness)


def _krylov(lam: float):
    ch, sh, c, s = math.cosh(lam), math.sinh(lam), math.cos(lam), math.sin(lam)
    return 0.5 * (ch + c), 0.5 * (sh + s), 0.5 * (ch - c), 0.5 * (sh - s)


def field_matrix(segment: Segment, omega: float) -> np.ndarray:
    """Field (transfer) matrix of a uniform Euler-Bernoulli segment at angular frequency ``omega`` (Sec. A.2.1.4).

    Maps ``(w, theta, M, Q)`` at the start of the segment to the end; exact (no discretisation). At
    ``omega = 0`` it is the static matrix (polynomial limit).

    Parameters
    ----------
    segment : Segment
        The segment.
    omega : float
        Angular frequency (rad/s), >= 0.

    Returns
    -------
    ndarray (4, 4)

    Examples
    --------
    >>> T = field_matrix(Segment(1.0, 1.0, 1.0), 0.0)
    >>> T[0].tolist()          # w(l) = w0 + l theta0 + l^2/2 M0/EI + l^3/6 Q0/EI
    [1.0, 1.0, 0.5, 0.16666666666666666]
    """
    om = _nonneg("omega", omega)
    l, EI = segment.length, segment.EI
    beta = (segment.rho_A * om * om / EI) ** 0.25
    lam = beta * l
    if lam < 1e-3:          # series of the Krylov functions (static limit plus the first inertia terms)
        l4 = lam**4
        S, T, U, V = 1 + l4 / 24, l * (1 + l4 / 120), l * l / 2 * (1 + l4 / 360), l**3 / 6 * (1 + l4 / 840)
        b4 = beta**4
        A = np.array([
            [S, T, U / EI, V / EI],
            [b4 * V, S, T / EI, U / EI],
            [EI * b4 * U, EI * b4 * V, S, T],
            [EI * b4 * T, EI * b4 * U, b4 * V, S],
        ])
        return A
    S, T, U, V = _krylov(lam)
    b = beta
    return np.array([
        [S, T / b, U / (b * b * EI), V / (b**3 * EI)],
        [b * V, S, T / (b * EI), U / (b * b * EI)],
        [EI * b * b * U, EI * b * V, S, T / b],
        [EI * b**3 * T, EI * b * b * U, b * V, S],
    ])


def point_matrix(body: PointBody, omega: float) -> np.ndarray:
    """Point matrix of a rigid body at a station (Sec. A.2.1.4): inertia loads ``omega^2 [[m, S], [S, J]]``.

    Parameters
    ----------
    body : PointBody
        Mass, first moment and inertia.
    omega : float
        Angular frequency (rad/s).

    Returns
    -------
    ndarray (4, 4)
        ``Q+ = Q- + omega^2 (m w + S theta)``, ``M+ = M- - omega^2 (S w + J theta)``.
    """
    w2 = float(omega) ** 2
    P = np.eye(4)
    P[3, 0], P[3, 1] = w2 * body.mass, w2 * body.first_moment
    P[2, 0], P[2, 1] = -w2 * body.first_moment, -w2 * body.inertia
    return P


def spring_matrix(spring: JointSpring) -> np.ndarray:
    """Point matrix of a rotational joint spring: ``theta+ = theta- + M / k`` (Sec. A.2.1.4).

    Parameters
    ----------
    spring : JointSpring
        The spring.

    Returns
    -------
    ndarray (4, 4)
    """
    P = np.eye(4)
    P[1, 2] = 1.0 / spring.stiffness
    return P


# ------------------------------------------------------------------------------------------------------ chain
def _cc_count(lam: float) -> int:
    """Clamped-clamped eigenvalues of a uniform member below ``lam = beta l`` (the J0 of Wittrick-Williams)."""
    i = math.floor(lam / math.pi)
    sgn = np.sign(1.0 / math.cosh(lam) - math.cos(lam)) if lam < 700 else np.sign(-math.cos(lam)) or 1.0
    return int(round(i - (1 - (-1) ** i * sgn) / 2))


def _member_stiffness(seg: Segment, omega: float) -> np.ndarray:
    """Exact dynamic stiffness (4x4 on w0, theta0, w1, theta1) from the field matrix."""
    T = field_matrix(seg, omega)
    Tdd, Tdf, Tfd, Tff = T[:2, :2], T[:2, 2:], T[2:, :2], T[2:, 2:]
    inv = np.linalg.inv(Tdf)
    # f0 = inv (d1 - Tdd d0), f1 = Tfd d0 + Tff f0; nodal loads (Q0, -M0, -Q1, M1)
    F0 = np.hstack([-inv @ Tdd, inv])
    F1 = np.hstack([Tfd, np.zeros((2, 2))]) + Tff @ F0
    K = np.vstack([F0[1:2] * 1.0, -F0[0:1], -F1[1:2], F1[0:1]])
    return 0.5 * (K + K.T)


@dataclass(frozen=True)
class Chain:
    """A clamped-free chain of segments, point bodies and joint springs (Sec. A.2.1.4; beyond the thesis).

    Attributes
    ----------
    elements : tuple
        :class:`Segment`, :class:`PointBody` and :class:`JointSpring` objects from the clamp to the free end.
    """

    elements: tuple

    def __post_init__(self):
        if not self.elements or not any(isinstance(e, Segment) for e in self.elements):
            raise ValueError("elements must contain at least one Segment")
        for k, e in enumerate(self.elements):
            if not isinstance(e, (Segment, PointBody, JointSpring)):
                raise ValueError(f"elements[{k}] must be a Segment, PointBody or JointSpring, got {type(e).__name__}")

    @property
    def segments(self) -> list:
        """The segments in order (list of Segment)."""
        return [e for e in self.elements if isinstance(e, Segment)]

    @property
    def length(self) -> float:
        """Total length (m)."""
        return float(sum(s.length for s in self.segments))

    def transfer_matrix(self, omega: float) -> tuple[np.ndarray, float]:
        """Overall matrix ``T = P_n ... F_1`` at ``omega``, normalised: returns ``(T / s, log s)`` (Sec. A.2.1.4).

        Parameters
        ----------
        omega : float
            Angular frequency (rad/s).

        Returns
        -------
        T : ndarray (4, 4)
            The product divided by the positive scale ``s`` (kept to avoid overflow).
        log_scale : float
            ``log s``.
        """
        T = np.eye(4)
        log_s = 0.0
        for e in self.elements:
            if isinstance(e, Segment):
                T = field_matrix(e, omega) @ T
            elif isinstance(e, PointBody):
                T = point_matrix(e, omega) @ T
            else:
                T = spring_matrix(e) @ T
            n = float(np.abs(T).max())
            T /= n
            log_s += math.log(n)
        return T, log_s

    def frequency_function(self, omega: float) -> float:
        """Sign-preserving scaled frequency determinant ``det T[2:, 2:] / ||T[2:, 2:]||^2`` (Sec. A.2.1.4).

        Parameters
        ----------
        omega : float
            Angular frequency (rad/s).

        Returns
        -------
        float
            Zero at a natural frequency of the clamped-free chain; same sign as the determinant.
        """
        T, _ = self.transfer_matrix(omega)
        B = T[2:, 2:]
        return float((B[0, 0] * B[1, 1] - B[0, 1] * B[1, 0]) / max(np.sum(B * B), 1e-300))

    def count_below(self, omega: float) -> int:
        """Wittrick-Williams count: number of natural frequencies below ``omega`` (rad/s) (beyond the thesis).

        Parameters
        ----------
        omega : float
            Angular frequency (rad/s), > 0, not itself a natural frequency.

        Returns
        -------
        int
        """
        om = _positive("omega", omega)
        # nodes: one DOF pair per station; a spring duplicates theta
        dofs = [[0, 1]]                     # clamp node (removed at the end)
        n_dof = 2
        blocks = []                         # (dof indices, matrix)
        j0 = 0
        cur = dofs[0]
        for e in self.elements:
            if isinstance(e, Segment):
                beta = (e.rho_A * om * om / e.EI) ** 0.25
                n_sub = max(1, math.ceil(beta * e.length / 2.0))
                sub = Segment(e.length / n_sub, e.EI, e.rho_A)
                Ke = _member_stiffness(sub, om)
                j0 += n_sub * _cc_count(beta * sub.length)
                for _ in range(n_sub):
                    nxt = [n_dof, n_dof + 1]
                    n_dof += 2
                    blocks.append((cur + nxt, Ke))
                    cur = nxt
            elif isinstance(e, PointBody):
                Mb = np.array([[e.mass, e.first_moment], [e.first_moment, e.inertia]])
                blocks.append((cur, -om * om * Mb))
            else:
                nxt = [cur[0], n_dof]
                n_dof += 1
                k = e.stiffness
                blocks.append(([cur[1], nxt[1]], np.array([[k, -k], [-k, k]])))
                cur = nxt
        K = np.zeros((n_dof, n_dof))
        for idx, Kb in blocks:
            K[np.ix_(idx, idx)] += Kb
        K = K[2:, 2:]
        scale = np.sqrt(np.abs(np.diag(K))) + 1e-300
        K = K / scale[:, None] / scale[None, :]
        return j0 + int(np.sum(np.linalg.eigvalsh(K) < 0.0))

    def _upper_bound(self, n: int) -> float:
        # start from the lowest clamped-free frequency scale and double until the count reaches n
        seg = min(self.segments, key=lambda s: s.EI / s.rho_A)
        L = self.length
        om = (math.pi * (n + 0.5) / L) ** 2 * math.sqrt(seg.EI / seg.rho_A)
        for _ in range(80):
            if self.count_below(om) >= n:
                return om
            om *= 2.0
        raise TMMCertificationError(f"could not bound {n} natural frequencies from above; check the chain")

    def frequencies(self, n_freq: int) -> np.ndarray:
        """First ``n_freq`` natural angular frequencies (rad/s), bracketed and certified (Sec. A.2.1.4).

        Parameters
        ----------
        n_freq : int
            Number of frequencies, 1..MAX_FREQ.

        Returns
        -------
        ndarray (n_freq,)

        Raises
        ------
        TMMCertificationError
            If the Wittrick-Williams count does not confirm the roots (the message gives both counts).
        """
        n = _count("n_freq", n_freq, 1, MAX_FREQ)
        om_hi = self._upper_bound(n)
        f = self.frequency_function
        roots = []
        for per_root in (60, 600):
            s_grid = np.linspace(0.0, math.sqrt(om_hi), per_root * (n + 1) + 1)[1:]
            om_grid = s_grid**2
            vals = np.array([f(x) for x in om_grid])
            roots = []
            for k in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0):
                a, b = om_grid[k], om_grid[k + 1]
                r = a if vals[k] == 0.0 else brentq(f, a, b, xtol=1e-13 * b, rtol=1e-15, maxiter=200)
                if not roots or r - roots[-1] > 1e-12 * r:
                    roots.append(r)
                if len(roots) == n:
                    break
            if len(roots) == n and self._certified(roots):
                return np.asarray(roots)
        found = len(roots)
        raise TMMCertificationError(
            f"n_freq={n}: found {found} sign-change roots below {om_hi:.4g} rad/s that the Wittrick-Williams count "
            f"does not confirm (count there: {self.count_below(om_hi)}); ask for fewer frequencies")

    def _certified(self, roots) -> bool:
        below = [0.5 * roots[0]] + [0.5 * (a + b) for a, b in zip(roots[:-1], roots[1:])]
        if not all(self.count_below(x) == k for k, x in enumerate(below)):
            return False
        return self.count_below(roots[-1] * (1 + 1e-7)) == len(roots)

    def frequencies_hz(self, n_freq: int) -> np.ndarray:
        """First ``n_freq`` natural frequencies in Hz (see :meth:`frequencies`; Sec. A.2.1.4).

        Parameters
        ----------
        n_freq : int
            Number of frequencies, 1..MAX_FREQ.

        Returns
        -------
        ndarray (n_freq,)
        """
        return self.frequencies(n_freq) / (2 * math.pi)

    def n_evaluations(self, n_freq: int) -> int:
        """Number of frequency-determinant evaluations of the first-pass root search (a cost measure).

        Beyond the thesis: used by the Paper A comparison as an operation count instead of a wall time.

        Parameters
        ----------
        n_freq : int
            Number of frequencies.

        Returns
        -------
        int
            Grid points of the first pass (each a product of ``len(elements)`` 4x4 matrices).
        """
        n = _count("n_freq", n_freq, 1, MAX_FREQ)
        return 60 * (n + 1)

    def static_deflection(self, g: float = GRAVITY) -> np.ndarray:
        """Static displacement ``w`` (m, positive up) at every station under gravity ``g`` (Sec. A.2.1.4, beyond).

        Self-weight of the segments and the weight of every point body (its first moment gives a couple) act
        downwards; the clamp has ``w = theta = 0`` and the free end ``M = Q = 0``.

        Parameters
        ----------
        g : float
            Gravitational acceleration (m/s^2), >= 0.

        Returns
        -------
        ndarray
            ``w`` after each element (the last entry is the free end).
        """
        g = _nonneg("g", g)

        def propagate(z0):
            z = np.array(z0, dtype=float)
            out = []
            for e in self.elements:
                if isinstance(e, Segment):
                    q = -e.rho_A * g
                    l, EI = e.length, e.EI
                    z = field_matrix(e, 0.0) @ z[:4]
                    z = z + np.array([q * l**4 / (24 * EI), q * l**3 / (6 * EI), q * l * l / 2, q * l])
                elif isinstance(e, PointBody):
                    z = z.copy()
                    z[3] += -e.mass * g
                    z[2] += e.first_moment * g
                else:
                    z = spring_matrix(e) @ z
                out.append(z.copy())
            return out

        base = propagate([0, 0, 0, 0])
        e_m = propagate([0, 0, 1, 0])
        e_q = propagate([0, 0, 0, 1])
        # the unit responses minus the loaded one are the homogeneous responses (linear in the initial state)
        A = np.column_stack([e_m[-1] - base[-1], e_q[-1] - base[-1]])[2:]
        m0, q0 = np.linalg.solve(A, -base[-1][2:])
        return np.array([b[0] + m0 * (a[0] - b[0]) + q0 * (c[0] - b[0]) for b, a, c in zip(base, e_m, e_q)])

    def static_tip_deflection(self, g: float = GRAVITY) -> float:
        """Downward static deflection of the free end under gravity (m, positive down) (Sec. A.2.1.4, beyond).

        Parameters
        ----------
        g : float
            Gravitational acceleration (m/s^2).

        Returns
        -------
        float
        """
        return float(-self.static_deflection(g)[-1])


def count_below(chain: Chain, omega: float) -> int:
    """Wittrick-Williams count of natural frequencies of ``chain`` below ``omega`` (rad/s) (beyond the thesis).

    Parameters
    ----------
    chain : Chain
        The clamped-free chain.
    omega : float
        Angular frequency (rad/s).

    Returns
    -------
    int
    """
    return chain.count_below(omega)


# ------------------------------------------------------------------------------------------------ structures
def link_chain(EI, mass_per_length, length, m_D=0.0, J_D=0.0, M_D=0.0) -> Chain:
    """One clamped link carrying a tip body ``[[m_D, M_D], [M_D, J_D]]`` (Eqs. (C.20)-(C.24) as a TMM chain).

    Parameters
    ----------
    EI : float
        Flexural rigidity (N m^2), > 0.
    mass_per_length : float
        rho A (kg/m), > 0.
    length : float
        Link length (m), > 0.
    m_D : float
        Tip mass (kg), >= 0.
    J_D : float
        Inertia of the tip body about the tip (kg m^2), >= 0.
    M_D : float
        First moment of the tip body along the link axis (kg m).

    Returns
    -------
    Chain
    """
    seg = Segment(_positive("length", length), _positive("EI", EI), _positive("mass_per_length", mass_per_length))
    body = PointBody(_nonneg("m_D", m_D), _nonneg("J_D", J_D), _finite("M_D", M_D))
    return Chain((seg, body))


def clamped_mass_frequencies_hz(EI, mass_per_length, length, n_freq, m_D=0.0, J_D=0.0, M_D=0.0) -> np.ndarray:
    """Natural frequencies (Hz) of a clamped beam with a tip body by the transfer-matrix method.

    The same eigenvalue problem as the clamped-mass modes of Paper C (Eqs. (C.20)-(C.39)), solved here from the
    product of a field and a point matrix (Sec. A.2.1.4) instead of the closed-form determinant.

    Parameters
    ----------
    EI : float
        Flexural rigidity (N m^2), > 0.
    mass_per_length : float
        rho A (kg/m), > 0.
    length : float
        Length (m), > 0.
    n_freq : int
        Number of frequencies, 1..MAX_FREQ.
    m_D : float
        Tip mass (kg), >= 0.
    J_D : float
        Inertia of the tip body about the tip (kg m^2), >= 0.
    M_D : float
        First moment of the tip body (kg m), ``M_D^2 <= m_D J_D``.

    Returns
    -------
    ndarray (n_freq,)

    Examples
    --------
    >>> f = clamped_mass_frequencies_hz(1.0, 1.0, 1.0, 2)
    >>> np.round(np.sqrt(2 * np.pi * f), 5)          # beta L of the bare cantilever
    array([1.8751 , 4.69409])
    """
    return link_chain(EI, mass_per_length, length, m_D, J_D, M_D).frequencies_hz(n_freq)


def locked_arm_chain(arm, joint_stiffness=None) -> Chain:
    """The straight arm with locked joints as a TMM chain (hubs at joints 2..n, payload at the end point).

    Beyond the thesis: the same bodies as the assumed-modes model, Eqs. (C.41)-(C.44) with q̇_r = 0, and as
    :func:`flexlib.amm.fe_arm.locked_arm_matrices`; hub 1 sits on the clamped base.

    Parameters
    ----------
    arm : ArmParams
        From :func:`flexlib.lab.three_link_arm`.
    joint_stiffness : sequence of float, optional
        Rotational stiffness (N m/rad) of joints 2..n; ``None`` locks them rigidly.

    Returns
    -------
    Chain
    """
    n = arm.n_links
    if joint_stiffness is not None and len(joint_stiffness) != n - 1:
        raise ValueError(f"joint_stiffness must have n_links - 1 = {n - 1} entries, got {len(joint_stiffness)}")
    els = []
    for i in range(n):
        if i > 0:
            els.append(PointBody(arm.hub_masses_kg[i], arm.hub_inertias[i]))
            if joint_stiffness is not None:
                els.append(JointSpring(joint_stiffness[i - 1]))
        els.append(Segment(arm.length[i], arm.EI[i], arm.rho_A[i]))
    els.append(PointBody(arm.payload_kg, arm.payload_inertia))
    return Chain(tuple(els))


def locked_arm_frequencies_hz(arm, n_freq: int = 3) -> np.ndarray:
    """Natural frequencies (Hz) of the straight lab arm with locked joints by the transfer-matrix method.

    Beyond the thesis (Sec. A.2.1.4 method applied to the arm of Table C.2): hub masses and inertias of joints
    2..n as point matrices, the payload (mass and inertia) at the end point, joint 1 clamped.

    Parameters
    ----------
    arm : ArmParams
        From :func:`flexlib.lab.three_link_arm` (payload included).
    n_freq : int
        Number of frequencies, 1..MAX_FREQ.

    Returns
    -------
    ndarray (n_freq,)

    Examples
    --------
    >>> import flexlib as fl
    >>> np.round(locked_arm_frequencies_hz(fl.lab.three_link_arm(2.0), 2), 3)
    array([1.593, 5.517])
    """
    return locked_arm_chain(arm).frequencies_hz(n_freq)
