"""The physical set-ups of the thesis as data — the single source of truth for every parameter.

Each set-up is built by a function returning frozen dataclasses in SI units, with the thesis table or equation
each number comes from. Sections, one per paper: Paper B (the 2.32 m cantilever test beam), Paper C (the
three-link lab arm, Tables 4.1-4.3, C.1, C.2), Paper F (camera and LiDAR).
"""
from __future__ import annotations

from dataclasses import dataclass, field  # noqa: F401  (used by the sections below)

import numpy as np  # noqa: F401

GRAVITY = 9.81  # m/s^2, the value the thesis's simulations use

# ---------------------------------------------------------------------------------------------------------------
# Sections are added below, one per paper.


# ---------------------------------------------------------------------------------------------------------------
# Paper B — the 2.32 m hollow aluminium cantilever (Section B.3)
# ---------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PaperBTest:
    """Loads, masses and identified values of the Paper B experiments (Sections B.3-B.4), SI units.

    ``camera_kg`` is not given in the thesis: 0.3 kg is our assumption (a Basler ace housing is about 0.08 kg;
    lens and mount add the rest). Notebooks prefer the value in the dataset's ``metadata.json``.
    """

    drop_load_kg: float = 4.5          # m_l, dropped / static end load (Sec. B.3, Table B.1)
    body_kg: float = 2.5               # m_d, body mounted at the tip for Figs B.4, B.6, B.7 (excl. camera)
    validation_body_kg: float = 4.5    # m_d of Figs B.9, B.10, *including* the camera
    static_check_kg: float = 6.5       # the 6.5 kg static check of Sec. B.4
    camera_kg: float = 0.3             # assumption, see docstring
    beta_analytic: float = 2.2e-4      # c = beta k, Fig. B.4 (s)
    beta_experimental: float = 12.0    # c_E = beta n_s c_tE, Eq. (B.23)
    predrop_beta_factor: float = 5.0   # beta raised 5x before the drop (Secs B.3.1, B.3.3)
    n_segments: int = 10               # n_s of Figs B.4, B.7, B.10
    # identified in the thesis (Sec. B.3.2) -- expected values, never inputs to our identification
    delta_vE_thesis_m: float = 0.0403
    k_tE_thesis: float = 3.8991e3      # N m/rad
    f_E_thesis_hz: float = 3.24
    c_tE_thesis: float = 0.08          # as printed, "N m s/rad" (see the Eq. (B.22) erratum)


def paper_b_beam():
    """The Paper B test beam (Sec. B.3): L = 2.32 m, 40 x 40 x 2 mm aluminium tube, rho = 2700, E = 69 GPa.

    Returns a :class:`flexlib.beam.Beam`; its section's second moment follows Eq. (B.19).

    Examples
    --------
    >>> b = paper_b_beam()
    >>> round(b.section.second_moment, 12), round(b.EI, 1), round(b.mass, 3)
    (7.3365e-08, 5062.2, 1.904)
    """
    from .beam import Beam, HollowRect

    return Beam(length=2.32, section=HollowRect(width=0.04, height=0.04, wall=0.002), density=2700.0,
                youngs_modulus=69e9)


def paper_b_test() -> PaperBTest:
    """Loads, tip bodies, tuning factors and thesis-identified values of the Paper B experiments."""
    return PaperBTest()
