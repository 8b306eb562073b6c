"""Recorded datasets: checksum-verified, schema-checked access with errors that name the file.

Layout (see ``data/README.md``)::

    data/MANIFEST.sha256          sha256sum-format list of every file below data/
    data/<name>/metadata.json     generator, seed, synthetic flag, sensor specs, file schemas
    data/<name>/truth.json        the virtual lab's truth parameters (optional)
    data/<name>/*.csv ...         recordings (CSV header names carry the unit: ``time_s``, ``y_m``)

Every problem raises :class:`DatasetError` whose message names the file and what is wrong.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from flexlib.config import data_dir

__all__ = ["DatasetError", "Dataset", "load", "available", "write_csv", "write_json", "read_csv",
           "sha256", "read_manifest", "write_manifest", "MANIFEST"]

#: Workbook infrastructure, not an implementation of thesis content (see tests/test_docstrings.py).
THESIS_SCOPE = "infrastructure"

MANIFEST = "MANIFEST.sha256"


class DatasetError(RuntimeError):
    """A recorded dataset is missing, corrupted or does not have the expected content."""


def sha256(path: Path) -> str:
    """Hex SHA-256 of a file.

    Parameters
    ----------
    path : Path
        The file to hash.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def read_manifest(root: Path | None = None) -> dict[str, str]:
    """The manifest as {relative path: sha256}.

    Parameters
    ----------
    root : Path, optional
        The data folder (default ``data/``, or ``FLEXLIB_DATA_DIR``).
    """
    root = Path(root) if root else data_dir()
    path = root / MANIFEST
    if not path.exists():
        raise DatasetError(f"{path}: manifest missing; regenerate the datasets with `make data`")
    entries = {}
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        parts = line.split(maxsplit=1)
        if len(parts) != 2 or len(parts[0]) != 64:
            raise DatasetError(f"{path}:{lineno}: not a 'sha256  path' line: {line!r}")
        entries[parts[1].strip().lstrip("*")] = parts[0]
    return entries


def write_manifest(root: Path | None = None) -> Path:
    """Rewrite ``MANIFEST.sha256`` over every file below ``root`` (sha256sum -c compatible).

    Parameters
    ----------
    root : Path, optional
        The data folder (default ``data/``, or ``FLEXLIB_DATA_DIR``).
    """
    root = Path(root) if root else data_dir()
    files = sorted(p for p in root.rglob("*") if p.is_file() and p.name != MANIFEST)
    lines = [f"{sha256(p)}  {p.relative_to(root).as_posix()}" for p in files]
    out = root / MANIFEST
    out.write_text("\n".join(lines) + "\n")
    return out


def _finite_columns(columns: dict, where: str) -> dict[str, np.ndarray]:
    out, length = {}, None
    for name, values in columns.items():
        arr = np.asarray(values, dtype=float)
        if arr.ndim != 1:
            raise ValueError(f"{where}: column {name!r} must be one-dimensional, got shape {arr.shape}")
        if length is None:
            length = arr.size
        elif arr.size != length:
            raise ValueError(f"{where}: column {name!r} has {arr.size} values, others have {length}")
        out[name] = arr
    return out


def write_csv(path: Path, columns: dict, fmt: str = "%.10g") -> Path:
    """Write a CSV whose header names quantity and unit (``time_s,y_m``); refuses NaN/inf values.

    Parameters
    ----------
    path : Path
        Output file.
    columns : dict
        ``{"quantity_unit": 1-D array}``, all of the same length and finite.
    fmt : str
        printf-style number format.
    """
    path = Path(path)
    cols = _finite_columns(columns, str(path))
    for name, arr in cols.items():
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{path}: column {name!r} contains NaN or inf")
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="",
               fmt=fmt)
    return path


def write_json(path: Path, obj) -> Path:
    """Write JSON (sorted keys, indented) converting numpy scalars/arrays.

    Parameters
    ----------
    path : Path
        Output file.
    obj : object
        JSON-serialisable data (numpy scalars and arrays are converted).
    """

    def default(o):
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, Path):
            return o.as_posix()
        raise TypeError(f"{type(o).__name__} is not JSON serialisable")

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=2, sort_keys=True, default=default) + "\n")
    return path


def read_csv(path: Path, required=()) -> dict[str, np.ndarray]:
    """Read a numeric CSV with a header row into {column: float array}; every problem names the file.

    Parameters
    ----------
    path : Path
        The file.
    required : sequence of str
        Columns that must be present.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "x.csv"
    >>> _ = write_csv(p, {"time_s": [0, 0.1], "y_m": [1.0, 2.0]})
    >>> read_csv(p, required=["time_s"])["y_m"]
    array([1., 2.])
    """
    path = Path(path)
    if not path.exists():
        raise DatasetError(f"{path}: file missing")
    with path.open() as fh:
        header = fh.readline().strip()
    names = [h.strip() for h in header.split(",")] if header else []
    if not names or any(not n for n in names):
        raise DatasetError(f"{path}: first line must be a header naming every column, got {header!r}")
    missing = [c for c in required if c not in names]
    if missing:
        raise DatasetError(f"{path}: missing column(s) {missing}; found {names}")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise DatasetError(f"{path}: not a numeric table ({exc})") from exc
    if data.shape[0] == 0:
        raise DatasetError(f"{path}: has a header but no data rows")
    if data.shape[1] != len(names):
        raise DatasetError(f"{path}: {data.shape[1]} columns of data but {len(names)} header names")
    bad = ~np.isfinite(data)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise DatasetError(f"{path}: {int(bad.sum())} NaN/inf value(s), first in column {names[col]!r} "
                           f"at data row {row + 1}")
    return {n: data[:, i].copy() for i, n in enumerate(names)}


@dataclass
class Dataset:
    """One recorded dataset folder; every file access is verified against the manifest.

    Parameters
    ----------
    name : str
        Folder name under the data root.
    root : Path
        The data folder.
    verify : bool
        Check every file against ``MANIFEST.sha256`` on first access.
    """

    name: str
    root: Path
    verify: bool = True
    _verified: set = field(default_factory=set, repr=False)

    @property
    def path(self) -> Path:
        return self.root / self.name

    @cached_property
    def _manifest(self) -> dict[str, str]:
        return read_manifest(self.root)

    def file(self, relative: str) -> Path:
        """Verified path of a file of this dataset (missing or corrupted files raise DatasetError).

        Parameters
        ----------
        relative : str
            Path of the file inside the dataset folder.
        """
        path = self.path / relative
        key = f"{self.name}/{relative}"
        if not path.is_file():
            raise DatasetError(f"{path}: file missing from dataset {self.name!r}; regenerate with `make data`")
        if self.verify and key not in self._verified:
            expected = self._manifest.get(key)
            if expected is None:
                raise DatasetError(f"{path}: not listed in {self.root / MANIFEST}; regenerate with `make data`")
            actual = sha256(path)
            if actual != expected:
                raise DatasetError(f"{path}: checksum mismatch (manifest {expected[:12]}…, file {actual[:12]}…): "
                                   "the file is corrupted or was edited; regenerate with `make data`")
            self._verified.add(key)
        return path

    def json(self, relative: str) -> dict:
        """A JSON file of the dataset, parsed (``metadata.json``, ``truth.json``, ...).

        Parameters
        ----------
        relative : str
            Path of the file inside the dataset folder.
        """
        path = self.file(relative)
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise DatasetError(f"{path}: invalid JSON ({exc})") from exc

    @cached_property
    def meta(self) -> dict:
        """``metadata.json`` of the dataset."""
        return self.json("metadata.json")

    @cached_property
    def truth(self) -> dict:
        """``truth.json``: the virtual lab's truth parameters (for checking what an identification recovers)."""
        return self.json("truth.json")

    def csv(self, relative: str, required=()) -> dict[str, np.ndarray]:
        """Numeric CSV as {column: array}; required columns, numbers and finiteness are checked.

        Parameters
        ----------
        relative : str
            Path of the file inside the dataset folder.

        required : sequence of str
            Columns that must be present.
        """
        return read_csv(self.file(relative), required=required)

    def npz(self, relative: str) -> dict[str, np.ndarray]:
        """NPZ arrays (pickles refused).

        Parameters
        ----------
        relative : str
            Path of the file inside the dataset folder.
        """
        path = self.file(relative)
        try:
            with np.load(path, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except (ValueError, OSError) as exc:
            raise DatasetError(f"{path}: unreadable NPZ ({exc})") from exc

    def image(self, relative: str, grey: bool = False) -> np.ndarray:
        """An image file as a numpy array (BGR or grey, as OpenCV reads it).

        Parameters
        ----------
        relative : str
            Path of the file inside the dataset folder.

        grey : bool
            Return a single-channel image.
        """
        import cv2

        path = self.file(relative)
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE if grey else cv2.IMREAD_UNCHANGED)
        if img is None:
            raise DatasetError(f"{path}: OpenCV could not decode the image")
        return img

    def files(self, pattern: str = "*") -> list[str]:
        """Relative names of the dataset's files matching a glob pattern, sorted.

        Parameters
        ----------
        pattern : str
            Glob pattern inside the dataset folder.
        """
        return sorted(p.relative_to(self.path).as_posix() for p in self.path.glob(pattern) if p.is_file())


def available(root: Path | None = None) -> list[str]:
    """Names of the dataset folders present.

    Parameters
    ----------
    root : Path, optional
        The data folder (default ``data/``, or ``FLEXLIB_DATA_DIR``).
    """
    root = Path(root) if root else data_dir()
    return sorted(p.name for p in root.iterdir() if p.is_dir() and (p / "metadata.json").exists()) \
        if root.exists() else []


def load(name: str, root: Path | None = None, verify: bool = True) -> Dataset:
    """Open the recorded dataset ``data/<name>`` (its ``metadata.json`` is read and verified at once).

    Parameters
    ----------
    name : str
        Dataset folder name, e.g. ``"B_drop_test"`` (see :func:`available`).

    root : Path, optional
        The data folder (default ``data/``, or ``FLEXLIB_DATA_DIR``).

    verify : bool
        Check every file against the manifest on first access.
    """
    root = Path(root) if root else data_dir()
    if not (root / name).is_dir():
        raise DatasetError(f"{root / name}: no such dataset; available: {available(root)}; run `make data`")
    ds = Dataset(name, root, verify)
    ds.meta  # fail early on a missing or corrupted metadata file
    return ds
