"""Independent finite-element model of the straight arm with locked joints (beyond the thesis).

The three links are chained Hermite Euler-Bernoulli beam elements (``flexlib.fem.beam_element_matrices``),
clamped at joint 1. Locked joints 2 and 3 make the chain a continuous beam of piecewise section, carrying the hub
masses and inertias at the joints and the payload mass and inertia at the end point, i.e. the same bodies as the
assumed-modes model (C.41)-(C.44) with q̇_r = 0. Its eigenfrequencies converge from above as elements are added
and bound the assumed-modes (Rayleigh-Ritz) estimate from below.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sl

__all__ = ["locked_arm_matrices", "locked_arm_frequencies", "amm_locked_frequencies"]


def locked_arm_matrices(arm, n_elements_per_link: int = 10):
    """Global stiffness and mass matrices of the straight, joint-locked arm (clamped DOFs removed).

    Beyond the thesis: an independent finite-element check of the assumed-modes model (C.41)-(C.46) with
    q̇_r = 0 (the thesis validates its model against experiments only).

    Parameters
    ----------
    arm : ArmParams
        Lengths [m], EI [N m²], ρA [kg/m], hub masses [kg]/inertias [kg m²], payload mass and inertia.
    n_elements_per_link : int
        Hermite elements per link (>= 1).

    Returns
    -------
    K, M : ndarray (2 n_e, 2 n_e)
        DOFs (w [m], θ [rad]) of every node but the clamped base node.
    """
    from .. import fem

    ne = int(n_elements_per_link)
    if ne < 1:
        raise ValueError(f"n_elements_per_link must be >= 1, got {n_elements_per_link!r}")
    n = arm.n_links
    nodes = n * ne + 1
    K = np.zeros((2 * nodes, 2 * nodes))
    M = np.zeros((2 * nodes, 2 * nodes))
    for i in range(n):
        Ke, Me = fem.beam_element_matrices(arm.length[i] / ne, arm.EI[i], arm.rho_A[i])
        for e in range(ne):
            a = 2 * (i * ne + e)
            K[a:a + 4, a:a + 4] += Ke
            M[a:a + 4, a:a + 4] += Me
    # hubs 2..n at the joints, payload at the end: point mass on w, inertia on θ
    for i in range(1, n):
        node = i * ne
        M[2 * node, 2 * node] += arm.hub_masses_kg[i]
        M[2 * node + 1, 2 * node + 1] += arm.hub_inertias[i]
    M[-2, -2] += arm.payload_kg
    M[-1, -1] += arm.payload_inertia
    return K[2:, 2:], M[2:, 2:]


def locked_arm_frequencies(arm, n_elements_per_link: int = 10, n_freq: int = 3) -> np.ndarray:
    """First ``n_freq`` eigenfrequencies (Hz) of the straight arm with locked joints by finite elements.

    Beyond the thesis (reference values for the assumed-modes frequencies, cf. Table C.3).

    Parameters
    ----------
    arm : ArmParams
        Arm geometry and bodies, as in :func:`locked_arm_matrices`.
    n_elements_per_link : int
        Hermite elements per link (>= 1).
    n_freq : int
        Number of frequencies returned (lowest first).

    Returns
    -------
    numpy.ndarray, shape (n_freq,)
        Eigenfrequencies [Hz], ascending.
    """
    K, M = locked_arm_matrices(arm, n_elements_per_link)
    lam = sl.eigh(K, M, eigvals_only=True, subset_by_index=[0, n_freq - 1])
    return np.sqrt(lam) / (2 * np.pi)


def amm_locked_frequencies(model, q_r=None, n_freq: int = 3) -> np.ndarray:
    """Eigenfrequencies (Hz) of the assumed-modes model with joints locked at ``q_r`` (no gravity).

    The generalised eigenproblem of the flexible block ``K_ff x = ω² M_ff(q_r) x`` of Eq. (C.60).

    Parameters
    ----------
    model : AssumedModesModel
        The assumed-modes model (provides ``n_links``, ``N``, ``mass_matrix`` and ``stiffness``).
    q_r : array_like, shape (n,), optional
        Locked joint angles [rad]; None means the straight arm (all zeros).
    n_freq : int
        Number of frequencies returned (lowest first).

    Returns
    -------
    numpy.ndarray, shape (n_freq,)
        Eigenfrequencies [Hz], ascending.
    """
    n = model.n_links
    q = np.zeros(model.N)
    if q_r is not None:
        q[:n] = q_r
    M = model.mass_matrix(q)[n:, n:]
    K = model.stiffness[n:, n:]
    lam = sl.eigh(K, M, eigvals_only=True)
    return np.sqrt(lam[:n_freq]) / (2 * np.pi)
