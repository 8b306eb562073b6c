"""The physics: models of flexible links and arms.

- :mod:`~flexlib.models.beam` — Euler–Bernoulli cantilever formulas (Paper B);
- :mod:`~flexlib.models.lpm` — the lumped-parameter beam (Paper B, Eqs. (B.9)-(B.18));
- :mod:`~flexlib.models.fem` — Hermite finite elements (independent reference);
- :mod:`~flexlib.models.tmm` — the transfer-matrix method (Paper A, Sec. A.2.1.4);
- :mod:`~flexlib.models.modes` — clamped-mass mode shapes and the ModeTable (Paper C), gathered from
  :mod:`~flexlib.models.clamped_modes` (the modes of a link and of an arm), :mod:`~flexlib.models.mode_table`
  (the lookup over (q2, q3)) and :mod:`~flexlib.models.mode_studies` (hub-mass inference, drawing);
- :mod:`~flexlib.models.kinematics` — flexible and rigid planar kinematics, inverse kinematics (Paper C);
- :mod:`~flexlib.models.simulate`, :mod:`~flexlib.models.ode23` — time integration;
- :mod:`~flexlib.models.amm` — the symbolic assumed-modes dynamics (Paper C, Eqs. (C.41)-(C.68)).
"""
from .._lazy import lazy_submodules

__getattr__, __dir__ = lazy_submodules(__name__, __path__)
