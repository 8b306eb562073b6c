"""Point-cloud files (Open3D): write and read the PCD/PLY scans of the recordings (Sec. F.2.2 input, Sec. F.4).

Open3D is imported inside each function: it is heavy and only these readers and writers need it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ._validate import FusionError
from .scan import LidarScan, LidarSpec

__all__ = ["read_pcd", "read_scan", "write_scan"]


def _read_cloud(path, *, pcd_header: bool = False):
    """The Open3D tensor cloud of a file; missing, (``pcd_header``) not a PCD, or empty files are refused."""
    import open3d as o3d

    path = Path(path)
    if not path.is_file():
        raise FusionError(f"{path}: point-cloud file missing")
    if pcd_header:
        with open(path, "rb") as fh:
            head = fh.read(11)
        if not head.startswith((b"# .PCD", b"VERSION")):
            raise FusionError(f"{path}: not a PCD file (header starts with {head!r})")
    pc = o3d.t.io.read_point_cloud(str(path))
    if "positions" not in pc.point or pc.point.positions.shape[0] == 0:
        raise FusionError(f"{path}: no points could be read (empty or corrupted point cloud)")
    return pc


def read_pcd(path) -> dict:
    """Every field of a PCD file (ascii or binary_compressed, read with Open3D) as numpy arrays.

    Beyond the thesis (reader of the public recordings; Sec. F.2.2 input).

    Parameters
    ----------
    path : path-like
        The ``.pcd`` file.

    Returns
    -------
    dict
        ``{"xyz": (N, 3) float64, <field>: (N,) array}`` for the other fields (``intensity``, ``ring``, ...).

    Raises
    ------
    FusionError
        The file is missing or holds no points (empty or corrupted); the message names the file.
    """
    pc = _read_cloud(path, pcd_header=True)
    out = {"xyz": pc.point.positions.numpy().astype(float)}
    for key in pc.point:
        if key != "positions":
            out[key] = pc.point[key].numpy().ravel()
    return out


def write_scan(path: Path, scan: LidarScan) -> Path:
    """Write a scan as a binary-compressed PCD with fields x y z intensity ring column (Open3D).

    Storage of the Sec. F.4 recordings (beyond the thesis: the thesis's scans are not public).

    Parameters
    ----------
    path : Path
        Output file (.pcd).
    scan : LidarScan
        The scan.

    Returns
    -------
    Path
    """
    import open3d as o3d

    pc = o3d.t.geometry.PointCloud()
    pc.point.positions = o3d.core.Tensor(scan.xyz.astype(np.float32))
    pc.point.intensity = o3d.core.Tensor(scan.intensity.astype(np.float32).reshape(-1, 1))
    pc.point.ring = o3d.core.Tensor(scan.ring.astype(np.uint16).reshape(-1, 1))
    pc.point.column = o3d.core.Tensor(scan.column.astype(np.uint16).reshape(-1, 1))
    path = Path(path)
    if not o3d.t.io.write_point_cloud(str(path), pc, compressed=True):
        raise OSError(f"{path}: Open3D could not write the point cloud")
    return path


def read_scan(path: Path, spec: LidarSpec | None = None) -> LidarScan:
    """Read a PCD/PLY scan written by :func:`write_scan` (ring/column recovered from ``spec`` if absent).

    Input of Sec. F.2.2.

    Parameters
    ----------
    path : Path
        The file.
    spec : LidarSpec, optional
        The sensor (for ring/column recovery and the stated range noise).

    Returns
    -------
    LidarScan
    """
    path = Path(path)
    pc = _read_cloud(path)
    get = lambda k: pc.point[k].numpy().ravel() if k in pc.point else None  # noqa: E731
    return LidarScan.from_arrays(pc.point.positions.numpy().astype(float), get("ring"), get("column"),
                                 get("intensity"), spec=spec, source=str(path))
