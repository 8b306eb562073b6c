"""Finite-element Euler–Bernoulli cantilever (Hermite cubic elements).

This is the *reference* beam model of the workbook: the truth model of the Paper-B virtual lab and the
yardstick against which the lumped-parameter model (Paper B, Eqs. (B.9)–(B.18)) and the assumed-modes
model (Paper C) are compared. It is not a model the thesis uses itself; the thesis only quotes the
analytic limits it must reproduce: the end-load and uniform-load deflections of Eqs. (B.1)–(B.4) and the
clamped-free eigenvalues beta_n L = 1.8751, 4.6941, 7.8548 used by the clamped-mass modes of Paper C.

Degrees of freedom: node ``j`` (``j = 0`` at the root, ``j = n_elements`` at the tip) carries the
transverse displacement ``w_j`` (m, positive upwards) and the slope ``theta_j = dw/dx`` (rad).
The clamp removes ``w_0`` always and ``theta_0`` unless a finite root (clamp) rotational spring is given,
in which case ``theta_0`` stays as a degree of freedom restrained by that spring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

from flexlib.checks import nonnegative as _check_nonnegative
from flexlib.checks import positive as _check_positive
from flexlib.lab import GRAVITY

__all__ = [
    "GRAVITY",
    "beam_element_matrices",
    "element_geometric_matrix",
    "element_uniform_load",
    "hermite_shape_functions",
    "Cantilever",
    "clamped_free_beta_l",
    "tip_mass_beta_l",
]



def beam_element_matrices(length: float, EI: float, rho_A: float) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass matrix of a 2-node Hermite Euler–Bernoulli element.

    The element is the standard cubic-Hermite discretisation of the Euler–Bernoulli beam whose static
    limits are Eqs. (B.1)–(B.4) of the thesis; element DOFs are ``(w_1, theta_1, w_2, theta_2)``.

    Parameters
    ----------
    length : float
        Element length l in m (> 0).
    EI : float
        Bending stiffness in N m^2 (> 0).
    rho_A : float
        Mass per unit length rho*a in kg/m (> 0).

    Returns
    -------
    K, M : ndarray, shape (4, 4)
        ``K = EI/l^3 [[12, 6l, -12, 6l], ...]`` and ``M = rho_A l / 420 [[156, 22l, 54, -13l], ...]``.

    Examples
    --------
    >>> K, M = beam_element_matrices(2.0, 3.0, 5.0)
    >>> u = np.array([1.0, 0.0, 1.0, 0.0])          # rigid translation
    >>> float(u @ M @ u), float(abs(K @ u).max())   # element mass rho_A l, no strain energy
    (10.0, 0.0)
    """
    l = _check_positive("length", length)
    EI = _check_positive("EI", EI)
    rho_A = _check_positive("rho_A", rho_A)
    K = EI / l**3 * np.array(
        [
            [12.0, 6 * l, -12.0, 6 * l],
            [6 * l, 4 * l * l, -6 * l, 2 * l * l],
            [-12.0, -6 * l, 12.0, -6 * l],
            [6 * l, 2 * l * l, -6 * l, 4 * l * l],
        ]
    )
    M = rho_A * l / 420.0 * np.array(
        [
            [156.0, 22 * l, 54.0, -13 * l],
            [22 * l, 4 * l * l, 13 * l, -3 * l * l],
            [54.0, 13 * l, 156.0, -22 * l],
            [-13 * l, -3 * l * l, -22 * l, 4 * l * l],
        ]
    )
    return K, M


def element_geometric_matrix(length: float) -> np.ndarray:
    """Element matrix ``G = int N'^T N' dx`` of the Hermite element. Beyond the thesis: the finite-element reference used to check Papers B and C.

    With it the axial foreshortening of the tip caused by bending is ``u_x = -1/2 q^T G q``
    (second-order kinematics, ``-1/2 int w'^2 dx``), which the virtual lab uses for the small
    x-motion of the tip camera.

    Parameters
    ----------
    length : float
        Element length in m (> 0).
    length : float
        Element length, m (> 0).

    Returns
    -------
    ndarray, shape (4, 4)
    """
    l = _check_positive("length", length)
    return 1.0 / (30.0 * l) * np.array(
        [
            [36.0, 3 * l, -36.0, 3 * l],
            [3 * l, 4 * l * l, -3 * l, -l * l],
            [-36.0, -3 * l, 36.0, -3 * l],
            [3 * l, -l * l, -3 * l, 4 * l * l],
        ]
    )


def element_uniform_load(length: float, q: float) -> np.ndarray:
    """Consistent nodal load vector of a uniform distributed load ``q`` (N/m, positive upwards).

    For self-weight ``q = -rho a g`` as in Eq. (B.1).

    Parameters
    ----------
    length : float
        Element length in m (> 0).
    q : float
        Load per unit length in N/m (sign as the DOF: positive upwards).

    Returns
    -------
    ndarray, shape (4,)
        ``q l [1/2, l/12, 1/2, -l/12]``.
    """
    l = _check_positive("length", length)
    return float(q) * l * np.array([0.5, l / 12.0, 0.5, -l / 12.0])


def hermite_shape_functions(xi: np.ndarray, length: float) -> np.ndarray:
    """Cubic Hermite shape functions ``N(xi)`` of an element of length ``length``, ``xi = x/l`` in [0, 1]. Beyond the thesis (FE reference).

    Parameters
    ----------
    xi : array_like
        Local coordinates in [0, 1].
    length : float
        Element length in m (> 0).

    Returns
    -------
    ndarray, shape (len(xi), 4)
        Columns multiply ``(w_1, theta_1, w_2, theta_2)``.
    """
    l = _check_positive("length", length)
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    if np.any(xi < -1e-12) or np.any(xi > 1 + 1e-12):
        raise ValueError("xi must lie in [0, 1]")
    return np.column_stack(
        [
            1 - 3 * xi**2 + 2 * xi**3,
            l * (xi - 2 * xi**2 + xi**3),
            3 * xi**2 - 2 * xi**3,
            l * (-(xi**2) + xi**3),
        ]
    )


@dataclass(frozen=True)
class Cantilever:
    """Clamped (or elastically clamped) Euler–Bernoulli cantilever with a tip body, FE-discretised.

    Reference model for the thesis's cantilever results: static deflections Eqs. (B.1)–(B.5),
    the lumped-parameter model of Eqs. (B.9)–(B.18) it is compared with, and the clamped-mass
    eigenvalue problem behind the mode shapes of Paper C (Eqs. (C.20)–(C.30)).

    Parameters
    ----------
    length : float
        Beam length L in m (> 0).
    EI : float
        Bending stiffness in N m^2 (> 0).
    rho_A : float
        Mass per unit length in kg/m (> 0).
    n_elements : int
        Number of Hermite elements (>= 1).
    tip_mass : float, optional
        Point mass at the tip node in kg (>= 0).
    tip_inertia : float, optional
        Rotary inertia of the tip body about the tip node (z-axis) in kg m^2 (>= 0).
    root_spring : float, optional
        Rotational stiffness of the clamp in N m/rad (> 0); ``inf`` (default) is a rigid clamp.

    Examples
    --------
    >>> beam = Cantilever(1.0, 1.0, 1.0, 20)
    >>> round(float(2 * math.pi * beam.eigenfrequencies_hz(1)[0]) ** 0.5, 4)  # beta_1 L
    1.8751
    """

    length: float
    EI: float
    rho_A: float
    n_elements: int
    tip_mass: float = 0.0
    tip_inertia: float = 0.0
    root_spring: float = float("inf")

    def __post_init__(self) -> None:
        _check_positive("length", self.length)
        _check_positive("EI", self.EI)
        _check_positive("rho_A", self.rho_A)
        if isinstance(self.n_elements, bool) or not isinstance(self.n_elements, (int, np.integer)):
            raise ValueError(f"n_elements must be an integer >= 1, got {self.n_elements!r}")
        if self.n_elements < 1:
            raise ValueError(f"n_elements must be an integer >= 1, got {self.n_elements!r}")
        _check_nonnegative("tip_mass", self.tip_mass)
        _check_nonnegative("tip_inertia", self.tip_inertia)
        try:
            kr = float(self.root_spring)
        except (TypeError, ValueError):
            raise ValueError(f"root_spring must be > 0 (inf = rigid clamp), got {self.root_spring!r}") from None
        if math.isnan(kr) or kr <= 0.0:
            raise ValueError(f"root_spring must be > 0 (inf = rigid clamp), got {self.root_spring!r}")

    # ------------------------------------------------------------------ structure
    @property
    def element_length(self) -> float:
        """Element length ``L / n_elements`` in m."""
        return float(self.length) / int(self.n_elements)

    @property
    def clamped(self) -> bool:
        """True for a rigid clamp (``root_spring = inf``)."""
        return math.isinf(float(self.root_spring))

    @property
    def n_dof(self) -> int:
        """Number of free DOFs of the reduced system."""
        return 2 * int(self.n_elements) + (0 if self.clamped else 1)

    @property
    def _offset(self) -> int:
        # index in the full DOF vector of the first kept DOF
        return 2 if self.clamped else 1

    def dof_index(self, node: int, kind: str) -> int:
        """Index in the reduced DOF vector of ``kind`` ('w' or 'theta') at ``node`` (0 = root). Beyond the thesis (FE reference).

        Parameters
        ----------
        node : int
            Node number, ``0 .. n_elements``; negative counts from the tip (-1 = tip).
        kind : {'w', 'theta'}
            Transverse displacement or slope.
        node : int
            Node number, 0 at the clamped root to n_elements at the tip.
        kind : str
            ``"w"`` (transverse displacement) or ``"theta"`` (slope).
        """
        n = int(self.n_elements)
        if node < 0:
            node = n + 1 + node
        if not 0 <= node <= n:
            raise ValueError(f"node must be in [0, {n}] (or negative from the tip), got {node}")
        if kind not in ("w", "theta"):
            raise ValueError(f"kind must be 'w' or 'theta', got {kind!r}")
        full = 2 * node + (0 if kind == "w" else 1)
        idx = full - self._offset
        if idx < 0:
            raise ValueError(f"DOF {kind} at node {node} is constrained by the clamp")
        return idx

    @property
    def tip_w(self) -> int:
        """Reduced index of the tip displacement."""
        return self.dof_index(-1, "w")

    @property
    def tip_theta(self) -> int:
        """Reduced index of the tip slope."""
        return self.dof_index(-1, "theta")

    def _assemble(self, elem: np.ndarray) -> np.ndarray:
        n = int(self.n_elements)
        full = np.zeros((2 * n + 2, 2 * n + 2))
        for e in range(n):
            s = slice(2 * e, 2 * e + 4)
            full[s, s] += elem
        return full

    @cached_property
    def _matrices(self) -> tuple[np.ndarray, np.ndarray]:
        Ke, Me = beam_element_matrices(self.element_length, self.EI, self.rho_A)
        K = self._assemble(Ke)
        M = self._assemble(Me)
        if not self.clamped:
            K[1, 1] += float(self.root_spring)
        M[-2, -2] += float(self.tip_mass)
        M[-1, -1] += float(self.tip_inertia)
        o = self._offset
        K = K[o:, o:]
        M = M[o:, o:]
        K.setflags(write=False)
        M.setflags(write=False)
        return K, M

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """Reduced stiffness and mass matrices ``(K, M)`` (copies). Beyond the thesis (FE reference).

        The tip body enters ``M`` at the tip DOFs: ``tip_mass`` at ``w``, ``tip_inertia`` at ``theta``;
        the clamp spring enters ``K`` at ``theta_0``.
        """
        K, M = self._matrices
        return K.copy(), M.copy()

    def geometric_matrix(self) -> np.ndarray:
        """Reduced ``G = int N'^T N' dx`` (see :func:`element_geometric_matrix`). Beyond the thesis (FE reference)."""
        G = self._assemble(element_geometric_matrix(self.element_length))
        o = self._offset
        return G[o:, o:]

    # ------------------------------------------------------------------ eigen
    @cached_property
    def _modes(self) -> tuple[np.ndarray, np.ndarray]:
        K, M = self._matrices
        lam, phi = scipy.linalg.eigh(K, M)
        lam = np.clip(lam, 0.0, None)
        # sign convention: tip displacement of each mode positive (slope if the tip w is ~0)
        for j in range(phi.shape[1]):
            ref = phi[self.tip_w, j] if abs(phi[self.tip_w, j]) > 1e-12 else phi[self.tip_theta, j]
            if ref < 0:
                phi[:, j] *= -1
        return np.sqrt(lam), phi

    def _check_n(self, n: int) -> int:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= self.n_dof:
            raise ValueError(f"n must be an integer in [1, {self.n_dof}] (number of DOFs), got {n!r}")
        return int(n)

    def modes(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """First ``n`` natural angular frequencies (rad/s) and mass-normalised mode vectors. Beyond the thesis (FE reference for the clamped-mass modes of Eqs. (C.20)-(C.40)).

        Solves ``K phi = omega^2 M phi`` (``phi^T M phi = 1``); the tip displacement of each mode is
        made positive.

        Parameters
        ----------
        n : int
            Number of modes, ``1 .. n_dof``.

        Returns
        -------
        omega : ndarray, shape (n,)
        phi : ndarray, shape (n_dof, n)
        """
        n = self._check_n(n)
        om, phi = self._modes
        return om[:n].copy(), phi[:, :n].copy()

    def eigenfrequencies_hz(self, n: int) -> np.ndarray:
        """First ``n`` natural frequencies in Hz (undamped). Beyond the thesis (FE reference).

        For ``tip_mass = tip_inertia = 0`` and a rigid clamp these converge to
        ``f = (beta L)^2 / (2 pi L^2) sqrt(EI / rho_A)`` with ``beta L = 1.8751, 4.6941, 7.8548``.

        Parameters
        ----------
        n : int
            Number of frequencies, ``1 .. n_dof``.
        """
        om, _ = self.modes(n)
        return om / (2 * math.pi)

    def mode_shapes(self, n: int, x: np.ndarray | None = None, normalise: str = "tip") -> tuple[np.ndarray, np.ndarray]:
        """Transverse mode shapes ``W_j(x)`` interpolated with the Hermite shape functions.

        Parameters
        ----------
        n : int
            Number of modes.
        x : array_like, optional
            Positions along the beam in m, within [0, L]; default 201 equally spaced points.
        normalise : {'tip', 'mass', 'max'}
            ``'tip'``: W_j(L) = 1 (clamped-mass convention of Paper C); ``'mass'``: phi^T M phi = 1;
            ``'max'``: max |W_j| = 1.

        Returns
        -------
        x : ndarray, shape (m,)
        W : ndarray, shape (m, n)
        """
        n = self._check_n(n)
        if normalise not in ("tip", "mass", "max"):
            raise ValueError(f"normalise must be 'tip', 'mass' or 'max', got {normalise!r}")
        L = float(self.length)
        x = np.linspace(0.0, L, 201) if x is None else np.atleast_1d(np.asarray(x, dtype=float))
        if np.any(x < -1e-12) or np.any(x > L + 1e-12):
            raise ValueError(f"x must lie within [0, {L}] m")
        _, phi = self.modes(n)
        W = self.interpolate(phi, x)
        if normalise == "tip":
            tip = phi[self.tip_w, :]
            if np.any(np.abs(tip) < 1e-12 * np.abs(phi).max(axis=0)):
                raise ValueError("a mode has a zero tip displacement; use normalise='max'")
            W = W / tip
        elif normalise == "max":
            W = W / np.abs(W).max(axis=0)
        return x, W

    def interpolate(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Displacement field ``w(x)`` of reduced DOF vector(s) ``q`` (shape (n_dof,) or (n_dof, k)). Beyond the thesis (FE reference).

        Parameters
        ----------
        q : ndarray
            Reduced DOF vector(s), shape (n_dof,) or (n_dof, k).
        x : ndarray
            Positions along the beam, m (0 at the root, in [0, L]).
        """
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        Q = q[:, None] if single else q
        if Q.shape[0] != self.n_dof:
            raise ValueError(f"q must have {self.n_dof} rows (n_dof), got {Q.shape[0]}")
        full = np.zeros((2 * int(self.n_elements) + 2, Q.shape[1]))
        full[self._offset :, :] = Q
        x = np.atleast_1d(np.asarray(x, dtype=float))
        le = self.element_length
        e = np.clip((x // le).astype(int), 0, int(self.n_elements) - 1)
        xi = np.clip((x - e * le) / le, 0.0, 1.0)
        N = hermite_shape_functions(xi, le)
        out = np.zeros((x.size, Q.shape[1]))
        for k in range(4):
            out += N[:, k : k + 1] * full[2 * e + k, :]
        return out[:, 0] if single else out

    # ------------------------------------------------------------------ statics
    def load_vector(self, tip_force: float = 0.0, tip_moment: float = 0.0, q: float = 0.0) -> np.ndarray:
        """Reduced load vector: tip force (N, +up), tip moment (N m, +ccw) and uniform load q (N/m, +up). Beyond the thesis (FE reference for the static cases of Eqs. (B.1)-(B.5)).

        Parameters
        ----------
        tip_force : float
            Transverse force at the tip, N (+ up).
        tip_moment : float
            Moment at the tip, N m (+ counter-clockwise).
        q : float
            Uniform distributed load, N/m (+ up).
        """
        full = self._assemble(np.zeros((4, 4)))[:, 0]
        fe = element_uniform_load(self.element_length, q) if q != 0.0 else np.zeros(4)
        for e in range(int(self.n_elements)):
            full[2 * e : 2 * e + 4] += fe
        full[-2] += float(tip_force)
        full[-1] += float(tip_moment)
        return full[self._offset :]

    def static_displacement(self, f: np.ndarray) -> np.ndarray:
        """Solve ``K u = f`` for the reduced static displacement vector. Beyond the thesis (FE reference).

        Parameters
        ----------
        f : ndarray
            Reduced load vector (n_dof,), e.g. from :meth:`load_vector`.
        """
        K, _ = self._matrices
        f = np.asarray(f, dtype=float)
        if f.shape[0] != self.n_dof:
            raise ValueError(f"load vector must have {self.n_dof} rows (n_dof), got {f.shape[0]}")
        return scipy.linalg.solve(K, f, assume_a="pos")

    def static_tip_deflection(self, tip_load_N: float, gravity: bool = True, g: float = GRAVITY) -> float:
        """Static downward tip deflection (m, positive downwards) under a downward tip load.

        With ``gravity=False`` it is ``F L^3 / (3 EI)`` (Eq. (B.3)) plus ``F L^2 / k_root`` for a compliant
        clamp; ``gravity=True`` adds the self-weight ``q = rho_A g`` (Eq. (B.1): ``q L^4 / (8 EI)``) and the
        weight of ``tip_mass``, as in the thesis's total deflection Eq. (B.5).

        Parameters
        ----------
        tip_load_N : float
            Downward tip force in N (>= 0; e.g. ``m_l g`` of a hanging load).
        gravity : bool
            Include self-weight and the weight of the tip mass.
        g : float
            Gravity in m/s^2 (> 0).
        """
        F = _check_nonnegative("tip_load_N", tip_load_N)
        g = _check_positive("g", g)
        if gravity:
            f = self.load_vector(tip_force=-(F + float(self.tip_mass) * g), q=-float(self.rho_A) * g)
        else:
            f = self.load_vector(tip_force=-F)
        return float(-self.static_displacement(f)[self.tip_w])


def clamped_free_beta_l(n: int) -> np.ndarray:
    """First ``n`` roots beta_n L = 1.8751, 4.6941, 7.8548, ... of ``1 + cos(bL) cosh(bL) = 0`` (no tip body). Beyond the thesis (the analytic limit the FE and clamped-mass modes are checked against).

    The analytic reference lives in :func:`flexlib.beam.clamped_free_lambdas`; this is a shorthand for it.

    Parameters
    ----------
    n : int
        Number of roots (>= 1).
    """
    return tip_mass_beta_l(n, 0.0)


def tip_mass_beta_l(n: int, mass_ratio: float, inertia_ratio: float = 0.0) -> np.ndarray:
    """Roots beta L of the clamped beam with a tip body (point mass and rotary inertia). Beyond the thesis (analytic reference for the tip bodies of Paper B and the boundary masses of Paper C).

    With ``mu = M / (rho_A L)``, ``j = J / (rho_A L^3)`` and ``b = beta L`` the frequency equation is::

        1 + cos b cosh b + mu b (cos b sinh b - sin b cosh b)
          - j b^3 (cosh b sin b + sinh b cos b) + mu j b^4 (1 - cos b cosh b) = 0

    solved by :func:`flexlib.beam.clamped_free_lambdas` (one implementation; the FE model is checked against it).
    ``omega_k = b_k^2 sqrt(EI / (rho_A L^4))``.

    Parameters
    ----------
    n : int
        Number of roots (>= 1).
    mass_ratio : float
        Tip mass over beam mass, M / (rho a L), >= 0.
    inertia_ratio : float
        Tip rotary inertia over rho a L^3, >= 0.
    """
    from .beam import clamped_free_lambdas

    return clamped_free_lambdas(n, mass_ratio, inertia_ratio)

