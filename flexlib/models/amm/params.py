"""The records the assumed-modes model is built from: :class:`ModelParams` (Tables C.1, C.2; (C.50)-(C.52)),
the packed parameter vector of the generated code (:func:`pack_params`) and the energy record (:class:`Energies`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from . import symbolic

__all__ = ["Energies", "ModelParams", "pack_params"]


@dataclass(frozen=True)
class Energies:
    """Energies of a state or trajectory in J: kinetic (Eq. (C.41)), gravitational (C.47)-(C.49), elastic (C.46).

    Parameters
    ----------
    kinetic, gravitational, elastic : ndarray or float
        The three energies, J.
    """

    kinetic: np.ndarray
    gravitational: np.ndarray
    elastic: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Total mechanical energy T + U_g + U_el."""
        return self.kinetic + self.gravitational + self.elastic

    def as_dict(self) -> dict:
        """The four energies of Eqs. (C.41)-(C.53) (kinetic, gravitational, elastic, total) as a dict, J.

        Returns
        -------
        dict of str -> ndarray
        """
        return {"kinetic": self.kinetic, "gravitational": self.gravitational, "elastic": self.elastic,
                "total": self.total}


def _positive(name, x):
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)) or np.any(x <= 0):
        raise ValueError(f"{name} must be positive and finite, got {x!r}")
    return x


def _nonneg(name, x):
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)) or np.any(x < 0):
        raise ValueError(f"{name} must be finite and >= 0, got {x!r}")
    return x


@dataclass(frozen=True)
class ModelParams:
    """The physical and modal constants the generated code needs, as one record (Tables C.1, C.2; (C.50)-(C.52)).

    Attributes
    ----------
    n_links, n_modes : int
        Model size (n, n_f >= 1).
    length, rho : sequence of float (n,)
        Link lengths ℓ_i (m, > 0) and mass per unit length ρ_i (kg/m, > 0), Table C.2.
    phi_e, dphi_e, v, w : sequence of arrays (n, >= n_f)
        Tip values φ_ij(ℓ_i), φ'_ij(ℓ_i) and modal moments (C.50), (C.51).
    z : sequence of arrays (n, >= n_f, >= n_f)
        Cross moments (C.52).
    hub_masses, hub_inertias : sequence of float (n,)
        m_hi (kg), J_hi (kg m²), >= 0.
    payload_mass, payload_inertia : float
        m_p (kg), J_p (kg m²), >= 0.
    gravity : sequence of 2 float
        g_v in m/s² (thesis: [0, -9.81]).
    """

    n_links: int
    n_modes: int
    length: Sequence
    rho: Sequence
    phi_e: Sequence
    dphi_e: Sequence
    v: Sequence
    w: Sequence
    z: Sequence
    hub_masses: Sequence
    hub_inertias: Sequence
    payload_mass: float
    payload_inertia: float
    gravity: Sequence

    @classmethod
    def from_modes(cls, arm, modes, n_modes: int, *, gravity=None) -> "ModelParams":
        """Record of an :class:`~flexlib.lab.ArmParams` with per-link modal constants (Section C.2).

        Parameters
        ----------
        arm : ArmParams
            Lengths, ρ, hub and payload masses/inertias, gravity.
        modes : sequence of LinkModes
            One per link (``phi_e``, ``dphi_e``, ``v``, ``w``, ``z``).
        n_modes : int
            Modes per link used (n_f; the first n_f of each LinkModes).
        gravity : sequence of 2 float, optional
            Overrides ``arm.gravity``.

        Returns
        -------
        ModelParams
        """
        return cls(int(arm.n_links), int(n_modes), arm.length, arm.rho_A, [m.phi_e for m in modes], [m.dphi_e for m in modes],
                   [m.v for m in modes], [m.w for m in modes], [m.z for m in modes], arm.hub_masses_kg,
                   arm.hub_inertias, arm.payload_kg, arm.payload_inertia,
                   arm.gravity if gravity is None else gravity)

    def vector(self) -> np.ndarray:
        """Flat parameter vector of the generated functions of Eqs. (C.59)-(C.63) (layout ``param_layout``).

        Returns
        -------
        ndarray (N_PARAMS,)
            Checked: every entry finite, lengths and ρ positive, masses and inertias >= 0.
        """
        symbolic._check_sizes(self.n_links, self.n_modes)
        n, nf = self.n_links, self.n_modes
        length = _positive("length", self.length)
        rho = _positive("rho (mass per unit length)", self.rho)
        if length.shape != (n,) or rho.shape != (n,):
            raise ValueError(f"length and rho must have {n} entries")
        out = []
        for i in range(n):
            arrs = {}
            for name, a in (("phi_e", self.phi_e), ("dphi_e", self.dphi_e), ("v", self.v), ("w", self.w)):
                ai = np.asarray(a[i], dtype=float).ravel()
                if ai.size < nf or not np.all(np.isfinite(ai[:nf])):
                    raise ValueError(f"{name}[{i}] must hold {nf} finite values, got {a[i]!r}")
                arrs[name] = ai[:nf]
            zi = np.asarray(self.z[i], dtype=float)
            if zi.ndim != 2 or zi.shape[0] < nf or zi.shape[1] < nf or not np.all(np.isfinite(zi[:nf, :nf])):
                raise ValueError(f"z[{i}] must be a finite {nf}x{nf} matrix")
            out += [length[i], rho[i], *arrs["phi_e"], *arrs["dphi_e"], *arrs["v"], *arrs["w"]]
            out += [zi[a, b] for a in range(nf) for b in range(a, nf)]
        mh = _nonneg("hub_masses", self.hub_masses)
        Jh = _nonneg("hub_inertias", self.hub_inertias)
        if mh.shape != (n,) or Jh.shape != (n,):
            raise ValueError(f"hub_masses and hub_inertias must have {n} entries")
        out += [*mh, *Jh, float(_nonneg("payload_mass", self.payload_mass)),
                float(_nonneg("payload_inertia", self.payload_inertia))]
        g = np.asarray(self.gravity, dtype=float).ravel()
        if g.shape != (2,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity must be 2 finite values (m/s^2), got {self.gravity!r}")
        out += list(g)
        return np.array(out, dtype=float)


def pack_params(n_links: int, n_modes: int, length, rho, phi_e, dphi_e, v, w, z, hub_masses, hub_inertias,
                payload_mass, payload_inertia, gravity) -> np.ndarray:
    """Flat parameter vector of the generated functions: ``ModelParams(...).vector()`` (thin wrapper).

    Kept with its positional signature for existing callers; new code should build a :class:`ModelParams`.
    Constants of Tables C.1, C.2 and (C.50)-(C.52).

    Parameters
    ----------
    n_links, n_modes : int
        Model size (n, n_f >= 1).
    length, rho : sequence of float (n,)
        Link lengths ℓ_i (m, > 0) and mass per unit length ρ_i (kg/m, > 0), Table C.2.
    phi_e, dphi_e, v, w : sequence of arrays (n, n_f)
        Tip values φ_ij(ℓ_i), φ'_ij(ℓ_i) and modal moments (C.50), (C.51).
    z : sequence of arrays (n, n_f, n_f)
        Cross moments (C.52).
    hub_masses, hub_inertias : sequence of float (n,)
        m_hi (kg), J_hi (kg m²), >= 0.
    payload_mass, payload_inertia : float
        m_p (kg), J_p (kg m²), >= 0.
    gravity : sequence of 2 float
        g_v in m/s² (thesis: [0, -9.81]).

    Returns
    -------
    ndarray
    """
    return ModelParams(n_links, n_modes, length, rho, phi_e, dphi_e, v, w, z, hub_masses, hub_inertias,
                       payload_mass, payload_inertia, gravity).vector()
