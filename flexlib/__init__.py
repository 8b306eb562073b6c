"""flexlib — helpers of the flexible-link manipulator workbook.

Reproduces and extends D. Subedi, *Modeling and Control of Flexible Link Manipulators* (PhD thesis, University
of Agder, 2022). Submodules follow the thesis (``beam``, ``lpm``, ``modes``, ``amm``, ``fusion``, ...) and are
imported lazily: ``import flexlib as fl; fl.beam.HollowRect(...)`` works without importing everything up front.
"""
from __future__ import annotations

import importlib
import pkgutil

from .config import FAST, fast_mode
from .plotting import savefig, save_table, use_style
from .scorecard import Scorecard

__version__ = "0.1.0"
__all__ = ["FAST", "fast_mode", "savefig", "save_table", "use_style", "Scorecard", "__version__"]

_SUBMODULES = {m.name for m in pkgutil.iter_modules(__path__)}


def __getattr__(name: str):
    """Import a submodule on first access (``fl.lpm``), so adding a module needs no edit here."""
    if name in _SUBMODULES:
        module = importlib.import_module(f".{name}", __name__)
        globals()[name] = module
        return module
    raise AttributeError(f"module 'flexlib' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | _SUBMODULES)
