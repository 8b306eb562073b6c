"""Control of the flexible arm.

- :mod:`~flexlib.control.cascade` — Paper D's per-joint cascade (Fig. D.3) with static deflection compensation;
- :mod:`~flexlib.control.trajectory` — the quintic joint trajectory of Eq. (D.3);
- :mod:`~flexlib.control.redundancy` — Paper E's redundancy resolution and closed-loop inverse kinematics
  (the pseudoinverse family in :mod:`~flexlib.control.pseudoinverse`, Figs. E.3-E.5 in
  :mod:`~flexlib.control.redundancy_plots`);
- :mod:`~flexlib.control.controllers` — the controllers of the benchmark (PD ... composite, MPC);
- :mod:`~flexlib.control.linear` — their linear design: linearisation, discretisation, Riccati, scheduled Kalman filter;
- :mod:`~flexlib.control.mpc` — the gain-scheduled MPC solved by OSQP every sample;
- :mod:`~flexlib.control.loop` — the sampled-data closed loop on the assumed-modes plant.

Before the layout by role the cascade was the module ``flexlib.control``; its names stay here
(``fl.control.design_cascade`` is ``fl.control.cascade.design_cascade``).
"""
from .._lazy import lazy_submodules
from .cascade import *  # noqa: F401,F403  -- the cascade's API under its pre-layout name
from .cascade import __all__  # noqa: F401

__getattr__, _dir_submodules = lazy_submodules(__name__, __path__)


def __dir__():
    return sorted(set(__all__) | set(_dir_submodules()))
