"""Writers that turn public recordings into the trimmed copies under ``data/`` (run by ``make data``, kept).

Nothing in an analysis imports this package: notebooks and studies read the files it writes through
:mod:`flexlib.workbook.datasets` and the loaders of their own subpackage. Each module here names the recording it
trims, its licence and its citation. Submodules are imported lazily on first access.
"""
from __future__ import annotations

from .._lazy import lazy_submodules

__getattr__, __dir__ = lazy_submodules(__name__, __path__)
