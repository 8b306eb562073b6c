"""The workbook's services: how results leave a notebook and how sweeps run.

- :mod:`~flexlib.workbook.scorecard`, :mod:`~flexlib.workbook.tables` — the reproduction scorecard and table scoring;
- :mod:`~flexlib.workbook.claims` — the thesis's qualitative claims as rows with computed verdicts;
- :mod:`~flexlib.workbook.datasets` — checksum- and schema-checked recorded datasets;
- :mod:`~flexlib.workbook.sweep` — the one Dask sweep runner with its disk cache;
- :mod:`~flexlib.workbook.plotting` — house style, ``savefig`` and ``save_table``;
- :mod:`~flexlib.workbook.readout` — how finely a coarse trace resolves a frequency (evidence for the scorecard);
- :mod:`~flexlib.workbook.arm_explorer`, :mod:`~flexlib.workbook.deflection_explorer` — notebook widgets.
"""
from .._lazy import lazy_submodules

__getattr__, __dir__ = lazy_submodules(__name__, __path__)
