"""Clamped-mass modes of the links of a planar arm and their lookup table (Paper C, Eqs. (C.20)-(C.53), (C.69)-(C.73),
Section C.3): the names of ``fl.modes``, gathered from the files that hold them.

- :mod:`~flexlib.models.clamped_modes` — one link's eigenvalue problem (:func:`link_modes`, :class:`LinkModes`,
  the characteristic equations, the Wittrick-Williams count) and every link of an arm at a configuration
  (:func:`boundary_masses`, :func:`arm_modes`);
- :mod:`~flexlib.models.mode_table` — the offline lookup table over (q2, q3) (:class:`ModeTable`,
  :class:`ModeSample`, :func:`wrap_angle`);
- :mod:`~flexlib.models.mode_studies` — the hub masses behind Table C.3 (:func:`fit_hub_masses`) and the drawing
  of the mode shapes (:func:`arm_polylines`).
"""
from __future__ import annotations

from . import clamped_modes, mode_studies, mode_table
from .clamped_modes import (CLAMPED_FREE_BETA_L, BoundaryMasses, LinkModes, _certified, arm_modes, boundary_masses,
                            characteristic, characteristic_thesis_c39, count_roots_below, det_f_printed_f12,
                            link_modes)
from .mode_studies import arm_polylines, fit_hub_masses
from .mode_table import ModeSample, ModeTable, wrap_angle

__all__ = [*clamped_modes.__all__, *mode_table.__all__, *mode_studies.__all__]
