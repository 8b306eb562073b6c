"""Packaging: every third-party module flexlib imports is declared in pyproject.toml, and the exact pins of
environment.txt satisfy the declared ranges (Beyond the thesis: `pip install .` must bring what flexlib needs)."""
import ast
import importlib.metadata as md
import re
import sys
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def _requirements():
    reqs = [Requirement(r) for r in PYPROJECT["dependencies"]]
    optional = [Requirement(r) for group in PYPROJECT.get("optional-dependencies", {}).values() for r in group]
    return reqs, optional


def _imported_top_modules():
    """Top-level module names of every absolute import in flexlib/, at module level or inside functions."""
    found = {}
    for path in sorted((ROOT / "flexlib").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top != "flexlib" and top not in sys.stdlib_module_names:
                    found.setdefault(top, str(path.relative_to(ROOT)))
    return found


# module name -> distribution for the optional modules that are not installed here (no metadata to ask)
NOT_INSTALLED = {"torch": "torch", "torchvision": "torchvision"}


def test_every_third_party_import_is_declared():
    reqs, optional = _requirements()
    declared = {canonicalize_name(r.name) for r in reqs}
    declared_optional = {canonicalize_name(r.name) for r in optional}
    dists = md.packages_distributions()
    missing = []
    for module, where in sorted(_imported_top_modules().items()):
        names = dists.get(module) or [NOT_INSTALLED.get(module, module)]
        names = {canonicalize_name(n) for n in names}
        if not names & (declared | declared_optional):
            missing.append(f"{module} (imported in {where}; distribution {sorted(names)})")
    assert not missing, f"imported by flexlib but not declared in pyproject.toml: {missing}"


def test_optional_imports_are_lazy():
    """A module declared only as optional is never imported at a module's top level."""
    _, optional = _requirements()
    opt = {canonicalize_name(r.name) for r in optional}
    top_level = []
    for path in sorted((ROOT / "flexlib").rglob("*.py")):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, (ast.Import, ast.ImportFrom)) and getattr(node, "level", 0) == 0:
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                top_level += [(m.split(".")[0], path.name) for m in mods if canonicalize_name(m.split(".")[0]) in opt]
    assert not top_level, f"optional dependencies imported at module top: {top_level}"


def test_pins_satisfy_the_declared_ranges():
    pins = {}
    for line in (ROOT / "environment.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            m = re.fullmatch(r"([A-Za-z0-9_.\-]+)==([^\s;]+)", line)
            assert m, f"environment.txt: not an exact pin: {line!r}"
            pins[canonicalize_name(m.group(1))] = m.group(2)
    reqs, _ = _requirements()
    for r in reqs:
        name = canonicalize_name(r.name)
        assert name in pins, f"{r.name} is declared in pyproject.toml but not pinned in environment.txt"
        assert r.specifier.contains(pins[name], prereleases=True), \
            f"environment.txt pins {r.name}=={pins[name]}, outside the declared range {r}"
