"""Euler–Bernoulli cantilever formulas of Paper B: sections, static tip deflection, eigenfrequencies.

Implements the analytic references that the lumped-parameter model (:mod:`flexlib.lpm`) is judged against:

* the hollow rectangular section, Eq. (B.19);
* tip deflection and slope of a clamped-free beam under its own weight (uniform load, Eqs. (B.1), (B.2)) and
  under an end load (Eqs. (B.3), (B.4)), and their sum (Eq. (B.5));
* the equivalent stiffness of one lumped element, Eq. (B.6), and the one-element approximations (B.7), (B.8);
* clamped-free bending eigenfrequencies with a tip mass and a tip rotary inertia (characteristic equation
  derived below; not printed in the thesis, it is the continuous reference for the LPM frequencies).

All quantities are SI. Bending is about the section's horizontal axis (vertical deflection), as in the thesis.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from flexlib.checks import count, nonnegative, positive
from flexlib.lab import GRAVITY

__all__ = ["HollowRect", "Beam", "G", "clamped_free_lambdas"]

#: Standard gravity used throughout Paper B, m/s^2 (the thesis's numbers are consistent with 9.81).
G = GRAVITY


@dataclass(frozen=True)
class HollowRect:
    """Hollow rectangular tube section, Eq. (B.19).

    Parameters
    ----------
    width : float
        Outer width W (horizontal), m, > 0.
    height : float
        Outer height H (in the bending plane), m, > 0.
    wall : float
        Wall thickness T, m, with 0 < T < min(W, H)/2.

    Examples
    --------
    >>> s = HollowRect(0.04, 0.04, 0.002)
    >>> round(s.second_moment * 1e8, 4)   # m^4 * 1e8
    7.3365
    >>> round(s.area * 1e4, 3)            # m^2 * 1e4
    3.04
    """

    width: float
    height: float
    wall: float

    def __post_init__(self):
        w = positive("width", self.width)
        h = positive("height", self.height)
        t = positive("wall", self.wall)
        if 2 * t >= min(w, h):
            raise ValueError(f"wall must be < min(width, height)/2 = {min(w, h) / 2!r} m "
                             f"(a solid or impossible section), got {t!r} m")

    @property
    def area(self) -> float:
        """Cross-section area a = WH - (W-2T)(H-2T), m^2."""
        return self.width * self.height - (self.width - 2 * self.wall) * (self.height - 2 * self.wall)

    @property
    def second_moment(self) -> float:
        """Area moment of inertia about the horizontal axis, Eq. (B.19), m^4."""
        w, h, t = self.width, self.height, self.wall
        return w * h ** 3 / 12.0 - (w - 2 * t) * (h - 2 * t) ** 3 / 12.0


@dataclass(frozen=True)
class Beam:
    """A uniform clamped-free (cantilever) beam: geometry and material.

    Parameters
    ----------
    length : float
        Length L, m, > 0.
    section : HollowRect
        Cross-section (anything with ``area`` and ``second_moment`` attributes).
    density : float
        Material density rho, kg/m^3, > 0.
    youngs_modulus : float
        Young's modulus E, Pa, > 0.

    Examples
    --------
    >>> b = Beam(2.32, HollowRect(0.04, 0.04, 0.002), 2700.0, 69e9)
    >>> round(b.EI), round(b.mass, 3)
    (5062, 1.904)
    >>> round(b.end_load_tip_deflection(4.5 * G), 4)     # Eq. (B.3), thesis: 0.0363 m
    0.0363
    """

    length: float
    section: HollowRect
    density: float
    youngs_modulus: float

    def __post_init__(self):
        positive("length", self.length)
        positive("density", self.density)
        positive("youngs_modulus", self.youngs_modulus)
        for attr in ("area", "second_moment"):
            if not hasattr(self.section, attr):
                raise TypeError(f"section must provide '{attr}' (e.g. HollowRect), got {type(self.section).__name__}")
            positive(f"section.{attr}", getattr(self.section, attr))

    # --- derived properties -------------------------------------------------------------------------------
    @property
    def EI(self) -> float:
        """Bending stiffness E*I, N m^2."""
        return self.youngs_modulus * self.section.second_moment

    @property
    def mass_per_length(self) -> float:
        """rho*a, kg/m."""
        return self.density * self.section.area

    @property
    def mass(self) -> float:
        """Total beam mass rho*a*L, kg."""
        return self.mass_per_length * self.length

    def uniform_load(self, g: float = G) -> float:
        """Distributed weight q = a*rho*g of the beam, N/m (the uniform load of Eq. (B.1)).

        Parameters
        ----------
        g : float
            Gravitational acceleration, m/s² (> 0; default 9.81).
        """
        return self.mass_per_length * positive("g", g)

    # --- statics, Eqs. (B.1)-(B.8) ---------------------------------------------------------------------------
    def uniform_load_tip_deflection(self, q: float | None = None) -> float:
        """Tip deflection under a uniform load, delta_vA^u = q L^4 / (8 EI), Eq. (B.1), m (positive down).

        ``q`` (N/m) defaults to the beam's own weight a*rho*g.

        Parameters
        ----------
        q : float, optional
            Uniform load, N/m (>= 0); default the beam's own weight.
        """
        q = self.uniform_load() if q is None else nonnegative("q", q)
        return q * self.length ** 4 / (8.0 * self.EI)

    def uniform_load_tip_slope(self, q: float | None = None) -> float:
        """Tip slope under a uniform load, delta_thetaA^u = q L^3 / (6 EI), Eq. (B.2), rad.

        Parameters
        ----------
        q : float, optional
            Uniform load, N/m (>= 0); default the beam's own weight.
        """
        q = self.uniform_load() if q is None else nonnegative("q", q)
        return q * self.length ** 3 / (6.0 * self.EI)

    def end_load_tip_deflection(self, force: float) -> float:
        """Tip deflection under an end force, delta_vA^e = F L^3 / (3 EI), Eq. (B.3), m (positive down).

        Parameters
        ----------
        force : float
            End force F at the tip, N (>= 0).
        """
        force = nonnegative("force", force)
        return force * self.length ** 3 / (3.0 * self.EI)

    def end_load_tip_slope(self, force: float) -> float:
        """Tip slope under an end force, delta_thetaA^e = F L^2 / (2 EI), Eq. (B.4), rad.

        Parameters
        ----------
        force : float
            End force F at the tip, N (>= 0).
        """
        force = nonnegative("force", force)
        return force * self.length ** 2 / (2.0 * self.EI)

    def tip_deflection(self, tip_mass_kg: float = 0.0, self_weight: bool = True, g: float = G) -> float:
        """Total tip deflection delta_vA = delta_vA^u + delta_vA^e, Eq. (B.5), m (positive down).

        Parameters
        ----------
        tip_mass_kg : float
            Mass hanging at the tip, kg (>= 0); its weight is the end load F.
        self_weight : bool
            Include the beam's own weight (uniform load).
        g : float
            Gravitational acceleration, m/s².
        """
        m = nonnegative("tip_mass_kg", tip_mass_kg)
        d = self.end_load_tip_deflection(m * g)
        return d + (self.uniform_load_tip_deflection(self.uniform_load(g)) if self_weight else 0.0)

    def tip_slope(self, tip_mass_kg: float = 0.0, self_weight: bool = True, g: float = G) -> float:
        """Total tip slope delta_thetaA = delta_thetaA^u + delta_thetaA^e, Eq. (B.5), rad.

        Parameters
        ----------
        tip_mass_kg : float
            Mass hanging at the tip, kg (>= 0); its weight is the end load F.
        self_weight : bool
            Include the beam's own weight (uniform load).
        g : float
            Gravitational acceleration, m/s².
        """
        m = nonnegative("tip_mass_kg", tip_mass_kg)
        s = self.end_load_tip_slope(m * g)
        return s + (self.uniform_load_tip_slope(self.uniform_load(g)) if self_weight else 0.0)

    @property
    def equivalent_stiffness(self) -> float:
        """Rotational stiffness of one lumped element, k_A = F L / delta_thetaA^e = 2 EI / L, Eq. (B.6), N m/rad."""
        return 2.0 * self.EI / self.length

    def one_element_tip_deflection(self, force: float) -> float:
        """One-element LPM approximation delta_vL^e = L * F L / k_A = F L^3 / (2 EI), Eqs. (B.7)-(B.8), m.

        It is 3/2 of the analytic Eq. (B.3): one rigid element rotating about the wall gets the tip slope right
        (Eq. (B.7) equals Eq. (B.4)) but not the deflection.

        Parameters
        ----------
        force : float
            End force F at the tip, N (>= 0).
        """
        force = nonnegative("force", force)
        return self.length * force * self.length / self.equivalent_stiffness

    # --- dynamics --------------------------------------------------------------------------------------------
    def eigenfrequencies_hz(self, n: int = 3, tip_mass_kg: float = 0.0, tip_inertia: float = 0.0):
        """First ``n`` bending eigenfrequencies of the clamped-free beam with a tip body, Hz.

        The tip body has mass ``tip_mass_kg`` (kg) and rotary inertia ``tip_inertia`` (kg m^2) about the beam
        tip. The eigenvalues lambda = beta*L solve the characteristic equation of
        :func:`clamped_free_lambdas`; f = lambda^2 / (2 pi L^2) * sqrt(EI / (rho a)).
        This is the continuous reference against which the LPM (Eqs. (B.14)-(B.18)) is judged; it is not
        printed in the thesis. Gravity (axial pre-stress) is neglected.

        Parameters
        ----------
        n : int
            Number of frequencies (>= 1).
        tip_mass_kg : float
            Mass of the tip body, kg (>= 0).
        tip_inertia : float
            Rotary inertia of the tip body about the beam tip, kg m² (>= 0).

        Examples
        --------
        >>> b = Beam(2.32, HollowRect(0.04, 0.04, 0.002), 2700.0, 69e9)
        >>> [round(float(f), 3) for f in b.eigenfrequencies_hz(2)]
        [8.165, 51.168]
        """
        mu = nonnegative("tip_mass_kg", tip_mass_kg) / self.mass
        j = nonnegative("tip_inertia", tip_inertia) / (self.mass * self.length ** 2)
        lam = clamped_free_lambdas(n, mu, j)
        return lam ** 2 / (2 * math.pi * self.length ** 2) * math.sqrt(self.EI / self.mass_per_length)


def _char_det(lam: float, mu: float, j: float) -> float:
    """Characteristic determinant of the clamped-free beam with tip mass/inertia, scaled by 1/cosh^2."""
    ch, sh, c, s = math.cosh(lam), math.sinh(lam), math.cos(lam), math.sin(lam)
    # Mode w = A(cosh - cos) + B(sinh - sin) satisfies the clamp. Free end with tip body:
    #   moment  EI w''(L)  =  J w^2 w'(L)   ->  row 1 (divided by EI beta^2)
    #   shear   EI w'''(L) = -M w^2 w(L)    ->  row 2 (divided by EI beta^3)
    a11 = (ch + c) - j * lam ** 3 * (sh + s)
    a12 = (sh + s) - j * lam ** 3 * (ch - c)
    a21 = (sh - s) + mu * lam * (ch - c)
    a22 = (ch + c) + mu * lam * (sh - s)
    return (a11 * a22 - a12 * a21) / ch ** 2


def clamped_free_lambdas(n: int, mass_ratio: float = 0.0, inertia_ratio: float = 0.0) -> np.ndarray:
    """First ``n`` roots lambda = beta L of the clamped-free characteristic equation with a tip body. Beyond the thesis (the continuous reference for Paper B's LPM).

    Parameters
    ----------
    n : int
        Number of roots (>= 1).
    mass_ratio : float
        Tip mass over beam mass, M / (rho a L) >= 0.
    inertia_ratio : float
        Tip rotary inertia over rho a L^3, J / (rho a L^3) >= 0.

    Examples
    --------
    >>> [round(float(x), 4) for x in clamped_free_lambdas(2)]       # bare cantilever
    [1.8751, 4.6941]
    >>> round(float(clamped_free_lambdas(1, 1.0)[0]), 4)      # tip mass = beam mass
    1.2479
    """
    n = count("n", n)
    mu = nonnegative("mass_ratio", mass_ratio)
    j = nonnegative("inertia_ratio", inertia_ratio)
    roots, lo, step = [], 1e-3, 2e-3     # fine scan: roots of a heavy tip body crowd together
    f_lo = _char_det(lo, mu, j)
    while len(roots) < n:
        hi = lo + step
        f_hi = _char_det(hi, mu, j)
        if f_lo == 0.0:
            roots.append(lo)
        elif f_lo * f_hi < 0:
            roots.append(brentq(_char_det, lo, hi, args=(mu, j), xtol=1e-13))
        lo, f_lo = hi, f_hi
        if lo > 10 * (n + 2) * math.pi:
            raise RuntimeError(f"found only {len(roots)} of {n} roots (mass_ratio={mu}, inertia_ratio={j})")
    return np.array(roots[:n])
