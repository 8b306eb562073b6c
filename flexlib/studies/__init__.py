"""Paper-level analyses the notebooks call.

- :mod:`~flexlib.studies.review` — Paper A's catalogue as data;
- :mod:`~flexlib.studies.comparison` — LPM, AMM, FEM and TMM on the same structures (Sec. A.4);
- :mod:`~flexlib.studies.benchmark` — the controller benchmark grid on Dask (beyond the thesis);
- :mod:`~flexlib.studies.redundancy_study` — Paper E's vibration claim tested over the self-motion manifold.
"""
from .._lazy import lazy_submodules

__getattr__, __dir__ = lazy_submodules(__name__, __path__)
