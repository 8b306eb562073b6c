"""Lazy submodule access for flexlib's subpackages (``fl.models.beam`` imports ``beam`` on first use)."""
from __future__ import annotations

import importlib
import pkgutil

THESIS_SCOPE = "infrastructure"


def lazy_submodules(package: str, path) -> tuple:
    """A module ``__getattr__`` and ``__dir__`` that import the package's submodules on first access.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    path : list of str
        The package's ``__path__``.

    Returns
    -------
    tuple
        ``(__getattr__, __dir__)`` for the package's namespace. Beyond the thesis (infrastructure).
    """
    names = {m.name for m in pkgutil.iter_modules(path)}

    def __getattr__(name: str):
        if name in names:
            return importlib.import_module(f".{name}", package)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(names)

    return __getattr__, __dir__
