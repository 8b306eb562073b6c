"""Assumed-modes dynamics of planar flexible-link arms (Paper C, Eqs. (C.41)-(C.68)).

- :mod:`flexlib.amm.symbolic` — sympy derivation for n links and n_f modes, generated code cached on disk;
- :mod:`flexlib.amm.numeric` — an independent numeric evaluation (automatic differentiation of the kinematics);
- :mod:`flexlib.amm.model` — :class:`AssumedModesModel` (M, c, g, K, D, energies, simulation);
- :mod:`flexlib.amm.statics`, :mod:`flexlib.amm.prescribed` — static deflection and the prescribed-motion
  response (Eq. (E.8)) behind the model's methods;
- :mod:`flexlib.amm.analysis` — linearisation, FFT of tip deflections;
- :mod:`flexlib.amm.fe_arm` — an independent finite-element model of the arm with locked joints.
"""
from __future__ import annotations

from .model import AssumedModesModel, Energies, pack_params

__all__ = ["AssumedModesModel", "Energies", "pack_params"]
