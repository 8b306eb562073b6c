"""Every public function and method documents its parameters and says where it comes from.

The rule (issue 7, STYLE.md "check the docstrings with a test"): a public callable of ``flexlib`` has a numpydoc
docstring whose ``Parameters`` section names every parameter, and it cites the thesis (``Eq. (C.39)``,
``Table 4.2``, ``Fig. D.8``, ``Sec. B.3``, ``Paper E``) or says it is *beyond the thesis*. Modules that implement no
thesis content (paths, plotting, datasets, validation, the sweep runner) declare
``THESIS_SCOPE = "infrastructure"`` and are held to the parameter rule only.

The test is parametrised per module so each module's owner can run ``pytest tests/test_docstrings.py -k imu``.
"""
from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import flexlib

CITATION = re.compile(r"\b(Eqs?\.|Equations?|Tables?|Figs?\.|Figures?|Secs?\.|Sections?|Papers?|Chapter)\s*\(?"
                      r"[A-F0-9]", re.IGNORECASE)
BEYOND = re.compile(r"beyond\s+the\s+thesis", re.IGNORECASE)
SKIP_MODULES = {"flexlib.models.amm._generated"}          # generated source (M, c, g), documented by its generator


def _modules():
    names = ["flexlib"]
    for info in pkgutil.walk_packages(flexlib.__path__, prefix="flexlib."):
        if any(part.startswith("_") and part != "__main__" for part in info.name.split(".")[1:]):
            continue
        if info.name.endswith("__main__") or info.name in SKIP_MODULES:
            continue
        names.append(info.name)
    return sorted(names)


def _public_callables(module):
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n in vars(module) if not n.startswith("_")]
    for name in names:
        obj = getattr(module, name, None)
        if obj is None or getattr(obj, "__module__", None) != module.__name__:
            continue                                  # re-exported: checked where it is defined
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj):
            yield name, obj
            for meth_name, meth in vars(obj).items():
                if meth_name.startswith("_"):
                    continue
                if isinstance(meth, (staticmethod, classmethod)):
                    meth = meth.__func__
                if inspect.isfunction(meth):
                    yield f"{name}.{meth_name}", meth


def _parameters(func):
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls"):
            continue
        out.append(("*" if p.kind == p.VAR_POSITIONAL else "**" if p.kind == p.VAR_KEYWORD else "") + p.name)
    return out


def _documented_names(doc: str) -> set[str]:
    """Parameter names listed in the numpydoc ``Parameters`` (and ``Other Parameters``) sections."""
    names: set[str] = set()
    lines = doc.splitlines()
    inside = False
    for i, line in enumerate(lines):
        stripped = line.strip()
        nxt = lines[i + 1].strip() if i + 1 < len(lines) else ""
        if stripped in ("Parameters", "Other Parameters", "Attributes") and set(nxt) == {"-"}:
            inside = True
            continue
        if inside and nxt and set(nxt) == {"-"} and stripped:
            inside = False                               # the next section starts
            continue
        if inside and stripped and not line.startswith((" " * 8, "\t\t")) and (":" in stripped or
                                                                                re.fullmatch(r"[\w*, ]+", stripped)):
            head = stripped.split(":")[0]
            for part in head.split(","):
                names.add(part.strip())
    return names


def _problems(module) -> list[str]:
    infrastructure = getattr(module, "THESIS_SCOPE", None) == "infrastructure"
    out = []
    for name, obj in _public_callables(module):
        doc = inspect.getdoc(obj) or ""
        if not doc.strip():
            out.append(f"{name}: no docstring")
            continue
        if inspect.isclass(obj):
            continue                                     # a class: its methods and __init__ parameters below
        params = _parameters(obj)
        if params:
            documented = _documented_names(doc)
            missing = [p for p in params if p not in documented and p.lstrip("*") not in documented]
            if missing:
                out.append(f"{name}: parameters not documented: {', '.join(missing)}")
        if not infrastructure and not (CITATION.search(doc) or BEYOND.search(doc)):
            out.append(f"{name}: cites no thesis equation/table/figure and does not say 'beyond the thesis'")
    return out


def _class_init_problems(module) -> list[str]:
    """Constructors: the class docstring documents the parameters of ``__init__`` (numpydoc ``Parameters``, or
    ``Attributes`` for a dataclass whose fields are its parameters)."""
    out = []
    for name, obj in _public_callables(module):
        if not inspect.isclass(obj) or "__init__" not in vars(obj):
            continue
        params = [p for p in _parameters(vars(obj)["__init__"]) if not p.lstrip("*").startswith("_")]
        if not params:
            continue
        documented = _documented_names(inspect.getdoc(obj) or "") | _documented_names(
            inspect.getdoc(vars(obj)["__init__"]) or "")
        missing = [p for p in params if p not in documented and p.lstrip("*") not in documented]
        if missing:
            out.append(f"{name}(): constructor parameters not documented: {', '.join(missing)}")
    return out


@pytest.mark.parametrize("module_name", _modules())
def test_public_callables_are_documented_and_cite_the_thesis(module_name):
    module = importlib.import_module(module_name)
    problems = _problems(module) + _class_init_problems(module)
    assert not problems, f"{module_name}:\n  " + "\n  ".join(problems)


def test_the_checker_catches_an_undocumented_parameter():
    import types

    mod = types.ModuleType("flexlib_fake")

    def f(a, b):
        """Do something, Eq. (C.1).

        Parameters
        ----------
        a : float
            The first.
        """
    f.__module__ = "flexlib_fake"
    mod.f = f
    mod.__all__ = ["f"]
    assert _problems(mod) == ["f: parameters not documented: b"]

    def g(a):
        """Do something.

        Parameters
        ----------
        a : float
            The first.
        """
    g.__module__ = "flexlib_fake"
    mod.g, mod.__all__ = g, ["g"]
    assert _problems(mod) == ["g: cites no thesis equation/table/figure and does not say 'beyond the thesis'"]
