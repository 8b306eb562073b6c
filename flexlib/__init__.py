"""flexlib — helpers of the flexible-link manipulator workbook.

Reproduces and extends D. Subedi, *Modeling and Control of Flexible Link Manipulators* (PhD thesis, University
of Agder, 2022). The package is laid out by role (README "Architecture"):

- ``config``, ``checks``, ``lab`` — switches, input validation, the set-ups as data (every parameter once);
- ``models`` — beam, lpm, fem, tmm, modes, kinematics, simulate, ode23, amm (the physics);
- ``estimation`` — imu, identify, modal_fit, vision (what is inferred from sensors);
- ``control`` — cascade (Paper D), trajectory, redundancy (Paper E), controllers and the sampled-data loop;
- ``fusion`` — Paper F's camera–LiDAR calibration and fusion;
- ``studies`` — paper-level analyses the notebooks call: review, comparison, benchmark (the controller grid);
- ``virtual_lab`` — truth and sensor models that *make* the synthetic datasets (``make data``);
- ``workbook`` — scorecard, tables, datasets, sweep (Dask), plotting, readout and the notebook widgets.

Everything is imported lazily. The short names notebooks use keep working: ``fl.beam``, ``fl.amm``, ``fl.imu``,
``fl.benchmark``, ``fl.scorecard`` ... are the modules above (``fl.beam is fl.models.beam``), and so do the old
import paths (``from flexlib.beam import Beam``, ``import flexlib.amm.symbolic``), through :data:`ALIASES`.
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys

from ._lazy import lazy_submodules
from .config import FAST, fast_mode
from .workbook.plotting import save_table, savefig, use_style
from .workbook.scorecard import Scorecard
from .workbook.claims import Claims

__version__ = "0.1.0"
__all__ = ["FAST", "fast_mode", "savefig", "save_table", "use_style", "Scorecard", "Claims", "__version__", "ALIASES"]

#: short (pre-layout) name -> module under the role subpackages; the longest matching prefix wins.
ALIASES = {
    "beam": "models.beam", "lpm": "models.lpm", "fem": "models.fem", "tmm": "models.tmm", "modes": "models.modes",
    "kinematics": "models.kinematics", "simulate": "models.simulate", "ode23": "models.ode23", "amm": "models.amm",
    "imu": "estimation.imu", "identify": "estimation.identify", "modal_fit": "estimation.modal_fit",
    "vision": "estimation.vision",
    "trajectory": "control.trajectory", "redundancy": "control.redundancy",
    "benchmark": "studies.benchmark", "benchmark.controllers": "control.controllers",
    "benchmark.plant": "control.loop",
    "review": "studies.review", "comparison": "studies.comparison",
    "scorecard": "workbook.scorecard", "claims": "workbook.claims", "tables": "workbook.tables",
    "datasets": "workbook.datasets", "sweep": "workbook.sweep", "plotting": "workbook.plotting", "readout": "workbook.readout",
    "explorer": "workbook.arm_explorer", "deflection": "workbook.deflection_explorer",
}

_submodule, _submodule_names = lazy_submodules(__name__, __path__)


def _target(fullname: str) -> str | None:
    """``flexlib.<alias>[.rest]`` -> the real module name, or None when ``fullname`` is no alias."""
    rest = fullname[len(__name__) + 1:]
    best = max((k for k in ALIASES if rest == k or rest.startswith(k + ".")), key=len, default=None)
    if best is None:
        return None
    return f"{__name__}.{ALIASES[best]}{rest[len(best):]}"


class _AliasLoader(importlib.abc.Loader):
    """Loads an old import path as the very module object of its new home (one module, two names)."""

    def __init__(self, target: str):
        self.target = target
        self._spec = None

    def create_module(self, spec):
        module = importlib.import_module(self.target)
        self._spec = module.__spec__
        return module

    def exec_module(self, module):
        module.__spec__ = self._spec        # the import system set the alias spec; keep the module's own


class _AliasFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        if not fullname.startswith(__name__ + "."):
            return None
        real = _target(fullname)
        if real is None:
            return None
        return importlib.util.spec_from_loader(fullname, _AliasLoader(real))


# First in line, so that a stale folder of the flat layout (say flexlib/amm/__pycache__ in an old checkout) cannot
# shadow an alias as an empty namespace package; it answers for flexlib.<alias> names only.
if not any(isinstance(f, _AliasFinder) for f in sys.meta_path):
    sys.meta_path.insert(0, _AliasFinder())


def __getattr__(name: str):
    """Import an aliased module (``fl.lpm``) or a subpackage (``fl.models``) on first access."""
    if name in ALIASES:
        module = importlib.import_module(f"{__name__}.{ALIASES[name]}")
    else:
        module = _submodule(name)          # AttributeError for an unknown name
    globals()[name] = module
    return module


def __dir__():
    return sorted(set(globals()) | set(_submodule_names()) | {k for k in ALIASES if "." not in k})
