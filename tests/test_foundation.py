"""The workbook's plumbing: scorecard rules, dataset checks, figure paths, notebook hygiene."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import flexlib as fl
from flexlib.workbook import datasets as dsm

ROOT = Path(__file__).resolve().parent.parent


# --- scorecard: see tests/test_scorecard.py ---------------------------------------------------------------


# --- figures ------------------------------------------------------------------------------------------------
def test_savefig_names_files_by_thesis_number(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    monkeypatch.setenv("FLEXLIB_FIGURES_DIR", str(tmp_path))
    fig, ax = plt.subplots()
    ax.plot([0, 1])
    assert fl.savefig(fig, "B.4") == tmp_path / "B" / "fig_B.4.png"
    assert (tmp_path / "B" / "fig_B.4.png").stat().st_size > 1000
    assert fl.save_table({"n_s": [1, 2]}, "B.1").name == "table_B.1.csv"
    plt.close(fig)
    with pytest.raises(ValueError, match="paper letter"):
        fl.savefig(fig, "fig4")


# --- datasets -----------------------------------------------------------------------------------------------
@pytest.fixture
def tiny_data(tmp_path):
    root = tmp_path / "data"
    dsm.write_csv(root / "demo" / "track.csv", {"time_s": [0.0, 0.1, 0.2], "y_m": [0.0, -0.01, 0.0]})
    dsm.write_json(root / "demo" / "metadata.json", {"generator": "test", "seed": 1, "synthetic": True})
    dsm.write_manifest(root)
    return root


def test_dataset_roundtrip(tiny_data):
    ds = dsm.load("demo", root=tiny_data)
    assert ds.meta["synthetic"] is True
    np.testing.assert_allclose(ds.csv("track.csv", required=["time_s", "y_m"])["y_m"], [0, -0.01, 0])


def test_corrupted_dataset_names_the_file(tiny_data):
    path = tiny_data / "demo" / "track.csv"
    path.write_text(path.read_text().replace("-0.01", "-0.02"))
    with pytest.raises(dsm.DatasetError, match=r"track\.csv: checksum mismatch"):
        dsm.load("demo", root=tiny_data).csv("track.csv")


def test_nan_and_missing_columns_are_reported(tiny_data):
    path = tiny_data / "demo" / "track.csv"
    path.write_text("time_s,y_m\n0,1\n0.1,nan\n")
    dsm.write_manifest(tiny_data)
    ds = dsm.load("demo", root=tiny_data)
    with pytest.raises(dsm.DatasetError, match=r"track\.csv: 1 NaN/inf value\(s\), first in column 'y_m'"):
        ds.csv("track.csv")
    with pytest.raises(dsm.DatasetError, match="missing column"):
        ds.csv("track.csv", required=["x_m"])
    with pytest.raises(dsm.DatasetError, match="no such dataset"):
        dsm.load("nope", root=tiny_data)
    with pytest.raises(dsm.DatasetError, match="file missing"):
        ds.csv("other.csv")


def test_write_csv_refuses_nan(tmp_path):
    with pytest.raises(ValueError, match="NaN"):
        dsm.write_csv(tmp_path / "x.csv", {"a_m": [1.0, np.nan]})


def test_recorded_data_match_the_manifest():
    """Every file under data/ is listed in the manifest with its current checksum (make data keeps it so)."""
    root = fl.config.data_dir()
    if not (root / dsm.MANIFEST).exists():
        pytest.skip("no recorded datasets yet")
    manifest = dsm.read_manifest(root)
    on_disk = {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file() and p.name != dsm.MANIFEST}
    assert on_disk == set(manifest), f"unlisted: {sorted(on_disk - set(manifest))[:5]}, " \
                                     f"missing: {sorted(set(manifest) - on_disk)[:5]}"
    bad = [k for k, h in manifest.items() if dsm.sha256(root / k) != h]
    assert not bad, f"checksum mismatch: {bad[:5]}"
    size_mb = sum((root / k).stat().st_size for k in manifest) / 2**20
    assert size_mb <= 60, f"data/ is {size_mb:.1f} MB, budget 60 MB"


# --- notebooks ----------------------------------------------------------------------------------------------
NOTEBOOKS = sorted(p for p in (ROOT / "notebooks").glob("*.ipynb") if ".part" not in p.name)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_hygiene(path):
    nb = json.loads(path.read_text())
    cells = nb["cells"]
    assert cells[0]["cell_type"] == "markdown", "a notebook opens with what it reproduces"
    assert not [c for c in cells if c["cell_type"] == "code" and c.get("outputs")], "stored outputs: make strip"
    last_code = [c for c in cells if c["cell_type"] == "code"][-1]
    assert "assert_no_mismatch()" in "".join(last_code["source"]), "the last cell asserts the scorecard"
