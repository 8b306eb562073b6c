"""The virtual lab: truth models and sensor models that MAKE the recorded datasets under ``data/``.

The thesis's measurements are not public, so every dataset here is a synthetic recording made by a model of
higher fidelity than the one the notebooks identify from it (a finite-element beam for Paper B's lumped model,
ray-cast geometry for Paper F). Analysis code never imports this package.

Each generator module defines ``generate(data_root: Path, seed: int) -> list[str]`` returning the dataset
names it wrote; ``python -m flexlib.virtual_lab`` (``make data``) discovers and runs them all, then rewrites
``data/MANIFEST.sha256``.
"""
from __future__ import annotations

import importlib
import pkgutil

__all__ = ["generators"]


def generators() -> dict:
    """{module name: generate function} for every generator module of the virtual lab."""
    found = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        if callable(getattr(module, "generate", None)):
            found[info.name] = module.generate
    return found
