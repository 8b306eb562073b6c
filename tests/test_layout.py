"""The package's layout by role (issue 17): short names and old import paths keep naming the same modules."""
import importlib
from pathlib import Path

import pytest

import flexlib as fl

ROOT = Path(fl.__file__).resolve().parent
ROLES = {"models", "estimation", "control", "fusion", "studies", "virtual_lab", "workbook", "ingest"}
TOP_MODULES = {"__init__.py", "_lazy.py", "config.py", "checks.py", "lab.py"}


def test_top_level_holds_only_the_roles_and_the_shared_foundations():
    files = {p.name for p in ROOT.glob("*.py")}
    folders = {p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert files == TOP_MODULES, f"flat modules at the top of flexlib/: {sorted(files - TOP_MODULES)}"
    assert folders == ROLES, sorted(folders ^ ROLES)


@pytest.mark.parametrize("short", sorted(k for k in fl.ALIASES if "." not in k))
def test_short_name_is_the_module_of_its_new_home(short):
    target = importlib.import_module(f"flexlib.{fl.ALIASES[short]}")
    assert getattr(fl, short) is target
    assert importlib.import_module(f"flexlib.{short}") is target        # the old import path
    assert target.__spec__.name == target.__name__                      # the module keeps its own spec


def test_old_dotted_paths_and_from_imports():
    from flexlib.amm import AssumedModesModel
    from flexlib.benchmark.controllers import CONTROLLERS
    from flexlib.beam import Beam

    assert AssumedModesModel is fl.models.amm.AssumedModesModel
    assert Beam is fl.models.beam.Beam
    assert CONTROLLERS is fl.control.controllers.CONTROLLERS is fl.benchmark.CONTROLLERS
    assert importlib.import_module("flexlib.amm.symbolic") is fl.models.amm.symbolic
    assert importlib.import_module("flexlib.benchmark.plant") is fl.control.loop


def test_the_names_notebooks_call():
    assert callable(fl.amm.AssumedModesModel) and callable(fl.modes.ModeTable) and callable(fl.lab.three_link_arm)
    assert callable(fl.benchmark.run_case) and callable(fl.benchmark.run_grid)
    assert fl.benchmark.CONTROLLERS and fl.benchmark.TASKS and fl.benchmark.CONFIGS
    assert fl.control.design_cascade is fl.control.cascade.design_cascade      # the cascade kept its old name
    assert callable(fl.imu.inclination) and callable(fl.redundancy.weighted_pinv) and fl.fusion.real


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nonsense'"):
        fl.nonsense
    with pytest.raises(AttributeError, match="nonsense"):
        fl.models.nonsense


def _model_private_names():
    from flexlib.models.amm.model import AssumedModesModel

    names = {n for n in vars(AssumedModesModel) if n.startswith("_") and not n.startswith("__")}
    model = AssumedModesModel(fl.lab.three_link_arm(), 2, backend="python")
    return names | {n for n in vars(model) if n.startswith("_") and not n.startswith("__")}


def _sources():
    import json

    repo = ROOT.parent
    for path in sorted(ROOT.rglob("*.py")):
        if "amm" not in path.relative_to(ROOT).parts:
            yield str(path.relative_to(repo)), path.read_text()
    for path in sorted((repo / "benchmarks").glob("*.py")) + sorted((repo / "tools").glob("*.py")):
        yield str(path.relative_to(repo)), path.read_text()
    for path in sorted((repo / "notebooks").glob("*.ipynb")):
        cells = json.loads(path.read_text())["cells"]
        code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
        yield str(path.relative_to(repo)), "\n".join(l for l in code.splitlines() if not l.lstrip().startswith(("%", "!")))


def test_no_consumer_reads_a_private_attribute_of_the_model():
    """Consumers use the model's public API (``mcg``, ``kernels``, ``generated``, ...), never its private state."""
    import ast

    private = _model_private_names()
    found = []
    for name, src in _sources():
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, ast.Attribute) and node.attr in private:
                owner = node.value
                if isinstance(owner, ast.Name) and owner.id in ("self", "cls"):
                    continue                     # a class's own private state
                found.append(f"{name}:{node.lineno} .{node.attr}")
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "getattr"
                  and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant) and node.args[1].value in private
                  and not (isinstance(node.args[0], ast.Name) and node.args[0].id in ("self", "cls"))):
                found.append(f"{name}:{node.lineno} getattr(..., {node.args[1].value!r})")
    assert not found, found


def test_no_analysis_imports_the_ingest_writers():
    """``flexlib.ingest`` writes ``data/`` from public recordings; analyses read the files, never the writers."""
    offenders = []
    for path in ROOT.rglob("*.py"):
        if "ingest" in path.relative_to(ROOT).parts:
            continue
        text = path.read_text()
        if "flexlib.ingest" in text or "from ..ingest" in text or "from .ingest" in text:
            offenders.append(str(path.relative_to(ROOT)))
    assert not offenders, offenders


def test_modes_keeps_every_public_name_after_the_split():
    """``flexlib.models.modes`` (``fl.modes``) gathers the clamped-mass modes, the lookup table and the studies
    (issue 17.6): every name it exported before, the same objects as in their new homes."""
    from flexlib.models import clamped_modes, mode_studies, mode_table, modes

    before = {"LinkModes", "characteristic", "characteristic_thesis_c39", "link_modes", "BoundaryMasses",
              "boundary_masses", "arm_modes", "ModeTable", "wrap_angle", "fit_hub_masses", "CLAMPED_FREE_BETA_L",
              "det_f_printed_f12", "count_roots_below", "arm_polylines"}
    assert before <= set(modes.__all__) and len(set(modes.__all__)) == len(modes.__all__)
    homes = (clamped_modes, mode_table, mode_studies)
    for name in before | {"ModeSample", "_certified"}:
        obj = getattr(modes, name)
        assert getattr(fl.modes, name) is obj
        assert sum(getattr(home, name, None) is obj for home in homes) >= 1, name
    assert importlib.import_module("flexlib.modes") is modes
