"""Real recordings for Paper F (beyond the thesis): public camera and LiDAR data from PJLab-ADG/SensorsCalibration.

The thesis's own images and scans are not public, so the rest of the Paper F notebook runs on ray-cast scenes
of the virtual lab. This module brings two measured data sets beside them (stored trimmed, with the
Apache-2.0 licence, in ``data/F_sensorscalib``):

* **road pair** (``lidar2camera/manual_calib/data``): one camera image of a road crossing, the LiDAR scan taken
  with it, the camera intrinsics and the LiDAR-to-camera extrinsic that come with them -- the fusion of
  Sec. F.3 (Fig. F.9) on real sensors;
* **factory scans** (``factory_calib/data/pcds``): twenty consecutive sweeps (10 Hz) of a 64-ring LiDAR in a
  factory hall with two round-hole calibration boards -- the LiDAR side of Sec. F.2.2 (plane, range edges,
  circles of known radius) on real returns.

Board geometry (the source repository has no written specification of it): the board drawing
``factory_calib/pattern/round_hole_board.pdf`` has five circles of diameter 240 on an 1100 x 1100 sheet, four at
(250, 250), (850, 250), (250, 850), (850, 850) and one in the middle, i.e. in mm a quincunx of r = 0.12 m holes
whose corner holes are 0.6 m apart; the LiDAR detector ``factory_calib/src/round_hole_board/lidar_pattern.cpp``
searches a 1.2 m x 1.2 m window (240 cells of 5 mm) for four holes at 0.3 m and 0.9 m from its corner, i.e. at
(+-0.3, +-0.3) m about the board centre, and ignores the middle one. The unit (mm) of the drawing is our
reading, supported by that 0.6 m spacing. The scans agree: the board clear of other objects measures 1.195 m
across and its holes 0.6 m apart along the rings (:func:`factory_board_table`); the holes fit radii of 0.110 to
0.117 m, a little under 0.12 m, as expected when a footprint half on the rim still returns from the board.

LiDAR (not named in the source): the ring elevations in the scans (+14.9 deg to -24.9 deg, 0.167 deg apart
between -6 deg and +2 deg, coarser outside) and the 0.2 deg azimuth step at 10 Hz are the channel layout of a
Hesai Pandar64; its data sheet states a range accuracy of +-2 cm (typical), which is the "stated" accuracy used
below. Ring 0 is the lowest beam (``ring_order="bottom_up"``); the scans carry no column index, so it is
recovered from the azimuth ring by ring (:func:`columns_from_azimuth`).
"""
from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ._validate import FusionError, positive, real_array
from .camera import CameraIntrinsics
from .lidar import CloudCircles, LidarScan
from .target import CircleTarget

__all__ = ["SENSORSCALIB_REPOSITORY", "SENSORSCALIB_COMMIT", "SENSORSCALIB_DATASET", "FACTORY_BOARD", "FACTORY_HOLES",
           "FACTORY_N_COLUMNS", "FACTORY_STATED_ACCURACY_M", "FACTORY_CROP_AZIMUTH_DEG", "FACTORY_CROP_ELEVATION_DEG",
           "FACTORY_BOARD_SPLIT_AZIMUTH_DEG", "REAL_STUDY_CASES", "RoadPair", "FactoryBoard", "read_pcd",
           "columns_from_azimuth", "trim_sensorscalib", "road_pair", "factory_scans", "road_projection_check",
           "road_alignment_scores", "wide_returns", "detect_factory_boards", "board_returns", "board_summary",
           "ring_bias", "hole_table", "pair_table", "factory_board_table", "factory_ring_table", "factory_hole_table",
           "study_board_table", "compare_with_study", "figure_road_pair", "figure_factory"]

#: Where the data come from.
SENSORSCALIB_REPOSITORY = "https://github.com/PJLab-ADG/SensorsCalibration"
#: The commit the trimmed copy was made from.
SENSORSCALIB_COMMIT = "7fe8d46caac040cbcd89cc65e79e5519df01bcd4"
#: The dataset folder under ``data/``.
SENSORSCALIB_DATASET = "F_sensorscalib"

_ROAD_DIR = "lidar2camera/manual_calib/data"
_ROAD_FILES = ("0.png", "0.pcd", "center_camera-intrinsic.json", "top_center_lidar-to-center_camera-extrinsic.json")
_FACTORY_DIR = "factory_calib/data/pcds"
_BOARD_SOURCES = ("factory_calib/pattern/round_hole_board.pdf", "factory_calib/src/round_hole_board/lidar_pattern.cpp",
                  "factory_calib/README.md")

#: The round-hole board as the detector sees it: 1.2 m x 1.2 m, the four corner holes (r = 0.12 m) at
#: (+-0.3, +-0.3) m (see the module docstring for where these numbers come from).
FACTORY_BOARD = CircleTarget(width=1.2, height=1.2, hole_radius=0.12, spacing_x=0.6, spacing_y=0.6)
#: All five hole centres of the board in its frame {B}, m (four corners and the middle one).
FACTORY_HOLES = ((-0.3, -0.3), (0.3, -0.3), (0.3, 0.3), (-0.3, 0.3), (0.0, 0.0))
#: Azimuth steps per revolution of the factory LiDAR (0.2 deg at 10 Hz).
FACTORY_N_COLUMNS = 1800
#: Range accuracy stated in the Pandar64 data sheet (+-2 cm typical), m.
FACTORY_STATED_ACCURACY_M = 0.02
#: Angular window kept of each factory scan: both boards with the background seen through their holes.
FACTORY_CROP_AZIMUTH_DEG = (-40.0, -5.0)
#: Elevation window kept of each factory scan, deg.
FACTORY_CROP_ELEVATION_DEG = (-13.0, 4.0)


# ----------------------------------------------------------------------------------------------------------------
# reading the source files
# ----------------------------------------------------------------------------------------------------------------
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
    import open3d as o3d

    path = Path(path)
    if not path.is_file():
        raise FusionError(f"{path}: point-cloud file missing")
    head = path.read_bytes()[:11]
    if not head.startswith(b"# .PCD") and not head.startswith(b"VERSION"):
        raise FusionError(f"{path}: not a PCD file (header starts with {head!r})")
    pc = o3d.t.io.read_point_cloud(str(path))
    if "positions" not in pc.point or pc.point.positions.shape[0] == 0:
        raise FusionError(f"{path}: no points could be read (empty or corrupted point cloud)")
    out = {"xyz": pc.point.positions.numpy().astype(float)}
    for key in pc.point:
        if key != "positions":
            out[key] = pc.point[key].numpy().ravel()
    return out


def _source_reader(repo_dir, commit: str):
    """A function ``path -> bytes`` reading a file of the source repository (work tree or bare git dir)."""
    repo = Path(repo_dir)
    if not repo.is_dir():
        raise FusionError(f"repo_dir {repo}: no such folder (a checkout or bare git dir of SensorsCalibration)")
    bare = (repo / "HEAD").is_file() and (repo / "objects").is_dir()
    if not bare and (repo / _ROAD_DIR).is_dir():
        def read(rel: str) -> bytes:
            p = repo / rel
            if not p.is_file():
                raise FusionError(f"{p}: file missing from the SensorsCalibration checkout")
            return p.read_bytes()
        return read
    if not bare:
        raise FusionError(f"repo_dir {repo}: neither a SensorsCalibration checkout (no {_ROAD_DIR}) nor a bare git dir")

    def read(rel: str) -> bytes:
        res = subprocess.run(["git", "--git-dir", str(repo), "show", f"{commit}:{rel}"], capture_output=True)
        if res.returncode != 0:
            raise FusionError(f"{repo}:{commit}:{rel}: cannot read ({res.stderr.decode(errors='replace').strip()})")
        return res.stdout
    return read


def _resolve_commit(repo_dir, commit: str) -> str:
    res = subprocess.run(["git", "-C", str(repo_dir), "rev-parse", commit], capture_output=True, text=True)
    if res.returncode != 0:
        res = subprocess.run(["git", "--git-dir", str(repo_dir), "rev-parse", commit], capture_output=True, text=True)
    return res.stdout.strip() if res.returncode == 0 else "unknown (not a git repository)"


def columns_from_azimuth(xyz, ring, n_columns: int = FACTORY_N_COLUMNS) -> np.ndarray:
    """Azimuth column of each point of a spinning LiDAR, recovered ring by ring (beyond the thesis).

    The column convention of :class:`flexlib.fusion.LidarScan` (Sec. F.2.2 input): column ``j`` looks at azimuth
    ``pi - 2 pi j / n_columns`` (clockwise). A real sensor fires each ring at its own azimuth phase (channel
    offsets, firing order), so the phase is estimated per ring as the circular mean of the azimuth modulo one
    step, and each point goes to the nearest column of its ring's grid.

    Parameters
    ----------
    xyz : (N, 3) array_like
        Points in the LiDAR frame, m (x forward, y left, z up).
    ring : (N,) array_like of int
        Beam index of each point.
    n_columns : int
        Azimuth steps per revolution (1800 for 0.2 deg), in [64, 8192].

    Returns
    -------
    (N,) int ndarray
        Column indices in ``[0, n_columns)``.
    """
    P = real_array("xyz", xyz, cols=3, min_rows=1)
    r = np.asarray(ring).ravel()
    if r.size != P.shape[0] or r.dtype.kind not in "iuf":
        raise FusionError(f"ring must hold one integer per point ({P.shape[0]}), got {r.size} of dtype {r.dtype}")
    if isinstance(n_columns, bool) or not isinstance(n_columns, (int, np.integer)) or not 64 <= n_columns <= 8192:
        raise FusionError(f"n_columns must be an integer in [64, 8192], got {n_columns!r}")
    a = np.mod(np.pi - np.arctan2(P[:, 1], P[:, 0]), 2 * np.pi)
    step = 2 * np.pi / n_columns
    col = np.zeros(P.shape[0], dtype=np.int64)
    for k in np.unique(r):
        m = r == k
        phase = np.angle(np.mean(np.exp(2j * np.pi * a[m] / step))) * step / (2 * np.pi)
        col[m] = np.mod(np.rint((a[m] - phase) / step), n_columns).astype(np.int64)
    return col


def _crop_factory(d: dict) -> np.ndarray:
    P = d["xyz"]
    rng = np.linalg.norm(P, axis=1)
    az = np.degrees(np.arctan2(P[:, 1], P[:, 0]))
    el = np.degrees(np.arcsin(np.clip(P[:, 2] / np.where(rng > 0, rng, 1), -1, 1)))
    (a0, a1), (e0, e1) = FACTORY_CROP_AZIMUTH_DEG, FACTORY_CROP_ELEVATION_DEG
    return (rng > 0) & (az >= a0) & (az <= a1) & (el >= e0) & (el <= e1)


def _board_visible(scan: LidarScan) -> bool:
    """A plane piece of the board's size is in the scan (the holes need not be found)."""
    from .lidar import find_target_plane

    try:
        find_target_plane(scan.subset(wide_returns(scan)), FACTORY_BOARD, distance_threshold=0.03)
    except FusionError:
        return False
    return True


def _factory_scan_from_arrays(xyz, ring, intensity, source: str, range_noise_m=None) -> LidarScan:
    xyz = real_array(f"{source}: xyz", xyz, cols=3)
    ring = np.asarray(ring).astype(np.int64)
    col = columns_from_azimuth(xyz, ring, FACTORY_N_COLUMNS)
    # the spin rate is not exactly constant: now and then two returns of a ring round to one column; keep the
    # nearer, as LidarScan.from_arrays does
    key = ring * FACTORY_N_COLUMNS + col
    o = np.lexsort((np.linalg.norm(xyz, axis=1), key))
    first = np.ones(o.size, bool)
    first[1:] = np.diff(key[o]) != 0
    keep = np.sort(o[first])
    xyz, ring, col, intensity = xyz[keep], ring[keep], col[keep], np.asarray(intensity, float)[keep]
    return LidarScan(xyz, ring, col, intensity, 64, FACTORY_N_COLUMNS,
                     vertical_fov_deg=39.8, ring_order="bottom_up", column_order="clockwise",
                     range_noise_m=range_noise_m)


# ----------------------------------------------------------------------------------------------------------------
# the trimmed copy
# ----------------------------------------------------------------------------------------------------------------
def trim_sensorscalib(repo_dir, out_dir, *, commit: str = "HEAD", scans=range(1, 21)) -> list[str]:
    """Write the trimmed copy ``data/F_sensorscalib`` from a SensorsCalibration checkout or bare git dir.

    Beyond the thesis: how the real recordings of this workbook were made (run once by hand, never at test
    time). What is kept and how:

    * the road image ``0.png`` byte for byte; the intrinsic and extrinsic JSON files byte for byte;
    * the road scan ``0.pcd`` (ascii ``x y z intensity``, float32 fields) as ``road_scan.npz``: ``xyz`` float32
      (the file's own precision) and ``intensity`` uint8 (the file holds whole numbers 0-254);
    * of each factory scan ``<k>.pcd`` (binary_compressed ``x y z intensity ring timestamp``) only the returns
      in the angular window :data:`FACTORY_CROP_AZIMUTH_DEG` x :data:`FACTORY_CROP_ELEVATION_DEG` (both boards
      and, through their holes, the background), and only scans in which a plane piece of the board's size
      is found (:func:`flexlib.fusion.find_target_plane` after :func:`wide_returns`; the holes need not be
      found), as ``factory_<k>.npz``: ``xyz`` float32, ``intensity`` uint8, ``ring`` uint8, ``t_s`` float32
      (time since the scan's first return) and ``t0_s`` (that first return's timestamp, float64);
    * the repository's LICENSE, a README.md and metadata.json (citation, provenance, file schemas).

    Parameters
    ----------
    repo_dir : path-like
        SensorsCalibration work tree or bare git directory.
    out_dir : path-like
        Dataset folder to write (created; existing files of the same names are overwritten).
    commit : str
        Commit to read from a bare git dir (default ``HEAD``; the stored copy used
        :data:`SENSORSCALIB_COMMIT`).
    scans : iterable of int
        Factory scan numbers to consider (1-20).

    Returns
    -------
    list of str
        Names of the files written.
    """
    import io
    import tempfile

    read = _source_reader(repo_dir, commit)
    sha = _resolve_commit(repo_dir, commit)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []

    def put(name: str, data: bytes):
        (out / name).write_bytes(data)
        written.append(name)

    put("LICENSE", read("LICENSE"))
    put("road_0.png", read(f"{_ROAD_DIR}/0.png"))
    for name in _ROAD_FILES[2:]:
        put(name, read(f"{_ROAD_DIR}/{name}"))
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "0.pcd"
        p.write_bytes(read(f"{_ROAD_DIR}/0.pcd"))
        road = read_pcd(p)
    inten = road["intensity"]
    if not np.array_equal(inten, np.clip(np.rint(inten), 0, 255)):
        raise FusionError(f"{_ROAD_DIR}/0.pcd: intensity is not whole numbers 0-255; uint8 storage would lose data")
    buf = io.BytesIO()
    np.savez_compressed(buf, xyz=road["xyz"].astype(np.float32), intensity=inten.astype(np.uint8))
    put("road_scan.npz", buf.getvalue())

    kept, counts = [], {}
    for k in scans:
        rel = f"{_FACTORY_DIR}/{int(k)}.pcd"
        with tempfile.TemporaryDirectory() as tmp:
            p = Path(tmp) / f"{int(k)}.pcd"
            p.write_bytes(read(rel))
            d = read_pcd(p)
        for field in ("intensity", "ring", "timestamp"):
            if field not in d:
                raise FusionError(f"{rel}: field {field!r} missing (expected x y z intensity ring timestamp)")
        m = _crop_factory(d)
        scan = _factory_scan_from_arrays(d["xyz"][m].astype(np.float32).astype(float), d["ring"][m],
                                         d["intensity"][m], rel)
        if not _board_visible(scan):
            continue
        t = d["timestamp"]
        t0 = float(t.min())
        buf = io.BytesIO()
        np.savez_compressed(buf, xyz=d["xyz"][m].astype(np.float32), intensity=d["intensity"][m].astype(np.uint8),
                            ring=d["ring"][m].astype(np.uint8), t_s=(t[m] - t0).astype(np.float32),
                            t0_s=np.array(t0, dtype=np.float64))
        name = f"factory_{int(k):02d}.npz"
        put(name, buf.getvalue())
        kept.append(int(k))
        counts[name] = {"points_kept": int(m.sum()), "points_in_scan": int(m.size)}

    meta = _metadata(sha, kept, counts, road)
    (out / "metadata.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")
    written.append("metadata.json")
    (out / "README.md").write_text(_readme(sha, kept))
    written.append("README.md")
    return written


def _metadata(sha: str, kept: list, counts: dict, road: dict) -> dict:
    factory_cols = {"xyz": "float32 (N, 3), m, LiDAR frame (x forward, y left, z up)",
                    "intensity": "uint8 (N,), the sensor's reflectivity value 0-255",
                    "ring": "uint8 (N,), beam index, 0 = lowest beam",
                    "t_s": "float32 (N,), s since t0_s",
                    "t0_s": "float64 scalar, timestamp of the scan's first return, s"}
    files = {"road_0.png": {"what": "camera image, 1920 x 1200 px, 8-bit BGR as OpenCV reads it"},
             "road_scan.npz": {"arrays": {"xyz": "float32 (N, 3), m, LiDAR frame",
                                          "intensity": "uint8 (N,), 0-255"}},
             "center_camera-intrinsic.json": {"what": "cam_K (3 x 3, px) and cam_dist (k1, k2, p1, p2) as in the "
                                                      "source"},
             "top_center_lidar-to-center_camera-extrinsic.json": {"what": "sensor_calib: 4 x 4 {}^C T_L (m)"},
             "LICENSE": {"what": "Apache License 2.0, the source repository's LICENSE file"}}
    for name in counts:
        files[name] = {"arrays": factory_cols, **counts[name]}
    return {
        "kind": "real",
        "synthetic": False,
        "seed": "n/a (measured data)",
        "description": (
            "REAL camera and LiDAR data (not synthetic) from PJLab-ADG/SensorsCalibration: a road image with its "
            "LiDAR scan, intrinsics and LiDAR-to-camera extrinsic (fusion of Sec. F.3, Fig. F.9), and "
            f"{len(kept)} 64-ring LiDAR scans of a factory hall with two round-hole boards, cropped to the boards "
            "(LiDAR side of Sec. F.2.2)."),
        "citation": ("G. Yan, Z. Liu, C. Wang, C. Shi, P. Wei, X. Cai, T. Ma, Z. Liu, Z. Zhong, Y. Liu, M. Zhao, "
                     "Z. Ma, Y. Li. OpenCalib: A Multi-sensor Calibration Toolbox for Autonomous Driving. "
                     "arXiv:2205.14087, 2022. Data: github.com/PJLab-ADG/SensorsCalibration"),
        "licence": ("Apache License 2.0 (see LICENSE in this folder); changes: the road scan and factory scans "
                    "converted from PCD to NPZ, the factory scans cropped and filtered (see trimming); the image "
                    "and JSON files unchanged"),
        "generator": "real recording: PJLab-ADG/SensorsCalibration, trimmed by flexlib.fusion.real.trim_sensorscalib",
        "tuned_to": "nothing: measured data",
        "source": {
            "repository": SENSORSCALIB_REPOSITORY,
            "commit": sha,
            "files": [f"{_ROAD_DIR}/{n}" for n in _ROAD_FILES] + [f"{_FACTORY_DIR}/{k}.pcd" for k in kept]
                     + ["LICENSE"],
            "board_geometry_from": list(_BOARD_SOURCES),
        },
        "camera": {
            "sensor_name": "center_camera",
            "image_size_px": [1920, 1200],
            "note": ("the intrinsic JSON states img_dist_w x img_dist_h = 1920 x 1080 but 0.png has 1200 rows; the "
                     "source tool takes the size from the image and uses K as given, and so do we: the LiDAR "
                     "intensity of road points correlates best with the image at cy as given (checked in "
                     "flexlib.fusion.real.road_projection_check), not at cy + 60 px"),
            "distortion_order": "cam_dist = (k1, k2, p1, p2) in OpenCV order; k3 = 0",
        },
        "road_lidar": {"sensor_name": "top_center_lidar", "points": int(road["xyz"].shape[0]),
                       "fields": "x y z intensity (no ring, no time)"},
        "factory_lidar": {
            "model": ("not named in the source; the ring elevations (+14.9 to -24.9 deg, 0.167 deg between -6 and "
                      "+2 deg) and the 0.2 deg azimuth step at 10 Hz are those of a Hesai Pandar64"),
            "n_rings": 64, "n_columns": FACTORY_N_COLUMNS, "ring_order": "bottom_up (ring 0 = lowest beam)",
            "stated_range_accuracy_m": FACTORY_STATED_ACCURACY_M,
            "stated_range_accuracy_source": ("Hesai Pandar64 data sheet: range accuracy +-2 cm (typical); the model "
                                             "is inferred from the channel layout, the source does not name it"),
            "column": "not in the files: recovered from the azimuth per ring "
                      "(flexlib.fusion.real.columns_from_azimuth)",
        },
        "board": {
            "width_m": 1.2, "height_m": 1.2, "hole_radius_m": 0.12,
            "hole_centres_m": [list(c) for c in FACTORY_HOLES],
            "how": ("round_hole_board.pdf: five circles of diameter 240 on an 1100 x 1100 sheet at (250, 250), "
                    "(850, 250), (850, 850), (250, 850) and (550, 550), read in mm; lidar_pattern.cpp: a 1.2 m "
                    "search window with holes at 0.3 and 0.9 m from its corner (centre hole not used). Not "
                    "written out in the README; the scans agree (see the notebook's measured table)"),
        },
        "trimming": {
            "command": ("flexlib.fusion.real.trim_sensorscalib('<SensorsCalibration repo or git dir>', "
                        "'data/F_sensorscalib')"),
            "road": ("image and JSON files unchanged; 0.pcd -> road_scan.npz (float32 xyz as in the PCD, uint8 "
                     "intensity, lossless)"),
            "factory_crop": {"azimuth_deg": list(FACTORY_CROP_AZIMUTH_DEG),
                             "elevation_deg": list(FACTORY_CROP_ELEVATION_DEG),
                             "why": "both boards and, through their holes, the background (needed to see mixed "
                                    "returns)"},
            "factory_selection": ("scans in which a plane piece of the board's size is found (find_target_plane after "
                                  "the thin-structure filter wide_returns, 3 cm); the holes need not be found"),
            "factory_scans_kept": kept,
            "timestamps": ("per-point timestamps kept as float32 offsets t_s from t0_s (resolution below 1 us over "
                           "0.1 s)"),
        },
        "files": files,
    }


def _readme(sha: str, kept: list) -> str:
    return f"""# F_sensorscalib — real camera and LiDAR data (not synthetic)

Trimmed copy of data from [PJLab-ADG/SensorsCalibration]({SENSORSCALIB_REPOSITORY}) at commit `{sha}`,
Apache License 2.0 (the repository's `LICENSE` is in this folder). Cite: Yan et al., *OpenCalib: A Multi-sensor
Calibration Toolbox for Autonomous Driving*, arXiv:2205.14087 (2022).

| file | from | how |
|---|---|---|
| `road_0.png` | `{_ROAD_DIR}/0.png` | unchanged |
| `road_scan.npz` | `{_ROAD_DIR}/0.pcd` | `xyz` float32, `intensity` uint8 (lossless) |
| `center_camera-intrinsic.json` | same name | unchanged (K in px; cam_dist = k1, k2, p1, p2) |
| `top_center_lidar-to-center_camera-extrinsic.json` | same name | unchanged (4 x 4 LiDAR-to-camera) |
| `factory_NN.npz` | `{_FACTORY_DIR}/NN.pcd`, scans {kept[0]}-{kept[-1]} with a board | \
angular crop azimuth {FACTORY_CROP_AZIMUTH_DEG} deg, elevation {FACTORY_CROP_ELEVATION_DEG} deg; `xyz` float32, \
`intensity` and `ring` uint8, `t_s` float32 + `t0_s` |

Notes: the intrinsic JSON says 1920 x 1080 but the image has 1200 rows (K is used as given, as the source tool
does). The factory LiDAR is not named in the source; its channel layout is a Hesai Pandar64's (stated range
accuracy +-2 cm). Board: 1.2 m x 1.2 m, five r = 0.12 m holes at (+-0.3, +-0.3) m and (0, 0), from
`factory_calib/pattern/round_hole_board.pdf` (read in mm) and `factory_calib/src/round_hole_board/lidar_pattern.cpp`.
Made by `flexlib.fusion.real.trim_sensorscalib`; loaded by `flexlib.fusion.real.road_pair` and `factory_scans`.
"""


# ----------------------------------------------------------------------------------------------------------------
# loaders
# ----------------------------------------------------------------------------------------------------------------
def _scan_key(k) -> str:
    try:
        return f"{int(k):02d}"
    except (TypeError, ValueError):
        raise FusionError(f"scan numbers must be integers 1-20 (or '01'-'20'), got {k!r}") from None


class RoadPair(NamedTuple):
    """The real road image and LiDAR scan with their calibration (input of the fusion of Sec. F.3, Fig. F.9).

    Attributes
    ----------
    image : np.ndarray
        (H, W, 3) uint8 BGR image.
    points : np.ndarray
        (N, 3) LiDAR points, m, LiDAR frame.
    intensity : np.ndarray
        (N,) LiDAR intensity 0-255.
    intrinsics : CameraIntrinsics
        K and the distortion (k1, k2, p1, p2, k3 = 0) in OpenCV order; size of the image.
    T_cam_lidar : np.ndarray
        (4, 4) extrinsic ``{}^C T_L`` as stored in the source.
    """

    image: np.ndarray
    points: np.ndarray
    intensity: np.ndarray
    intrinsics: CameraIntrinsics
    T_cam_lidar: np.ndarray


def _open(dataset):
    import flexlib as fl

    if isinstance(dataset, fl.datasets.Dataset):
        return dataset
    if not isinstance(dataset, str):
        raise FusionError(f"dataset must be a dataset name or flexlib.datasets.Dataset, got {type(dataset).__name__}")
    return fl.datasets.load(dataset)


def _json_matrix(ds, name: str, key: str, field: str, shape) -> np.ndarray:
    from flexlib.workbook.datasets import DatasetError

    doc = ds.json(name)
    try:
        m = np.asarray(doc[key]["param"][field]["data"], dtype=float)
    except (KeyError, TypeError, ValueError) as exc:
        raise DatasetError(f"{ds.path / name}: no numeric {key}.param.{field}.data ({exc!r})") from exc
    if m.shape != shape or not np.all(np.isfinite(m)):
        raise DatasetError(f"{ds.path / name}: {field} must be {shape} finite numbers, got shape {m.shape}")
    return m


def road_pair(dataset=SENSORSCALIB_DATASET) -> RoadPair:
    """The real road image, LiDAR scan, intrinsics and extrinsic (data of Sec. F.3, Fig. F.9, on real sensors).

    The four distortion numbers of the source (``cam_dist``) are OpenCV's ``(k1, k2, p1, p2)``; ``k3 = 0``. The
    camera size is the image's (1920 x 1200; the JSON's 1080 rows do not match the file, see the metadata).

    Parameters
    ----------
    dataset : str or flexlib.datasets.Dataset
        The dataset (default ``"F_sensorscalib"``).

    Returns
    -------
    RoadPair
    """
    from flexlib.workbook.datasets import DatasetError

    ds = _open(dataset)
    img = ds.image("road_0.png")
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise DatasetError(f"{ds.path / 'road_0.png'}: expected an 8-bit 3-channel image, got {img.shape} {img.dtype}")
    arrays = ds.npz("road_scan.npz")
    for key in ("xyz", "intensity"):
        if key not in arrays:
            raise DatasetError(f"{ds.path / 'road_scan.npz'}: array {key!r} missing; found {sorted(arrays)}")
    xyz = arrays["xyz"].astype(float)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or arrays["intensity"].shape != (xyz.shape[0],):
        raise DatasetError(f"{ds.path / 'road_scan.npz'}: xyz must be N x 3 with one intensity per point")
    K = _json_matrix(ds, "center_camera-intrinsic.json", "center_camera-intrinsic", "cam_K", (3, 3))
    D = _json_matrix(ds, "center_camera-intrinsic.json", "center_camera-intrinsic", "cam_dist", (1, 4))[0]
    T = _json_matrix(ds, "top_center_lidar-to-center_camera-extrinsic.json",
                     "top_center_lidar-to-center_camera-extrinsic", "sensor_calib", (4, 4))
    intr = CameraIntrinsics(int(img.shape[1]), int(img.shape[0]), float(K[0, 0]), float(K[1, 1]), float(K[0, 2]),
                            float(K[1, 2]), (float(D[0]), float(D[1]), float(D[2]), float(D[3]), 0.0))
    return RoadPair(img, xyz, arrays["intensity"].astype(float), intr, T)


def factory_scans(dataset=SENSORSCALIB_DATASET, *, scans=None, range_noise_m: float | None = None) -> dict:
    """The real factory scans as :class:`~flexlib.fusion.LidarScan` (input of Sec. F.2.2 on real returns).

    Ring from the file (0 = lowest beam), column recovered from the azimuth (:func:`columns_from_azimuth`).

    Parameters
    ----------
    dataset : str or flexlib.datasets.Dataset
        The dataset (default ``"F_sensorscalib"``).
    scans : sequence of int or str, optional
        Scan numbers to load (default all).
    range_noise_m : float or None
        1-sigma range noise to attach to the scans (it sets the pipeline's plane threshold, 3 sigma); None =
        unknown (the pipeline then uses 3 cm). The data sheet states an accuracy (+-2 cm), not a 1-sigma noise.

    Returns
    -------
    dict
        ``{"01": LidarScan, ...}`` by scan number, in order.
    """
    from flexlib.workbook.datasets import DatasetError

    if range_noise_m is not None:
        positive("range_noise_m", range_noise_m)
    ds = _open(dataset)
    names = ds.files("factory_*.npz")
    if not names:
        raise DatasetError(f"{ds.path}: no factory_*.npz scans in the dataset")
    if scans is not None:
        want = [_scan_key(k) for k in scans]
        missing = [k for k in want if f"factory_{k}.npz" not in names]
        if missing:
            raise FusionError(f"scans {missing} are not in the dataset; available: {[n[8:10] for n in names]}")
        names = [f"factory_{k}.npz" for k in want]
    out = {}
    for name in names:
        a = ds.npz(name)
        missing = [k for k in ("xyz", "intensity", "ring") if k not in a]
        if missing:
            raise DatasetError(f"{ds.path / name}: array(s) {missing} missing; found {sorted(a)}")
        try:
            out[name[8:10]] = _factory_scan_from_arrays(a["xyz"].astype(float), a["ring"], a["intensity"],
                                                        str(ds.path / name), range_noise_m)
        except FusionError as exc:
            raise DatasetError(f"{ds.path / name}: {exc}") from exc
    return out


# ----------------------------------------------------------------------------------------------------------------
# the LiDAR pipeline of Sec. F.2.2 on the real factory scans
# ----------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FactoryBoard:
    """One board found in a scan by the LiDAR pipeline of Sec. F.2.2 (plane, edges, circles, rigid fit F.6-F.10).

    Attributes
    ----------
    circles : CloudCircles
        Output of :func:`flexlib.fusion.detect_circles_cloud`; its indices refer to ``scan.subset(kept)``.
    kept : np.ndarray
        Indices (into the full scan) of the points the search ran on (boards found before are removed).
    T_lidar_board : np.ndarray
        (4, 4) pose ``{}^L T_B`` of the board from the SVD rigid fit of the hole centres (Eqs. F.6-F.10).
    """

    circles: CloudCircles
    kept: np.ndarray
    T_lidar_board: np.ndarray

    @property
    def plane_index(self) -> np.ndarray:
        """Indices into the full scan of the board-plane inliers."""
        return self.kept[self.circles.plane.inliers]

    @property
    def range_m(self) -> float:
        """Distance of the board centre from the LiDAR, m."""
        return float(np.linalg.norm(self.T_lidar_board[:3, 3]))


def wide_returns(scan: LidarScan, *, min_width_m: float = 0.1, jump: float = 0.1) -> np.ndarray:
    """Returns that belong to a run at least ``min_width_m`` wide along their ring (a thin-structure filter).

    Beyond the thesis. A run is a sequence of neighbouring columns of one ring whose ranges differ by at most
    ``jump``; its width is the number of columns times the azimuth step times its median range. The real boards
    stand on posts about 4 cm wide that lie in the board plane and touch it on the ring grid, so the plane piece
    of :func:`flexlib.fusion.find_target_plane` (Sec. F.2.2) is board plus stand and fails the size check; the
    narrowest part of the board itself (between a corner hole and the edge) is 0.18 m wide.

    Parameters
    ----------
    scan : LidarScan
        The scan.
    min_width_m : float
        Narrowest run kept, m (> 0).
    jump : float
        Range step (m) that ends a run (the edge jump of Sec. F.2.2).

    Returns
    -------
    (N,) bool ndarray
        True for returns in runs at least ``min_width_m`` wide.
    """
    if not isinstance(scan, LidarScan):
        raise FusionError(f"scan must be a LidarScan, got {type(scan).__name__}")
    w_min, jmp = positive("min_width_m", min_width_m), positive("jump", jump)
    R, idx = scan.range_image()
    keep = np.zeros(len(scan), bool)
    dphi = 2 * np.pi / scan.n_columns
    for r in np.unique(scan.ring):
        row = R[r]
        valid = np.isfinite(row)
        # a run breaks at a missing return or at a range jump between neighbouring columns
        brk = ~valid[1:] | ~valid[:-1] | (np.abs(np.diff(np.where(valid, row, 0.0))) > jmp)
        run = np.concatenate([[0], np.cumsum(brk)])
        cols = np.nonzero(valid)[0]
        lab = run[cols]
        n = np.bincount(lab)
        med = np.array([np.median(row[cols[lab == k]]) if n[k] else 0.0 for k in range(n.size)])
        wide = n * dphi * med >= w_min
        keep[idx[r, cols[wide[lab]]]] = True
    return keep


def detect_factory_boards(scan: LidarScan, target: CircleTarget = FACTORY_BOARD, *, max_boards: int = 2,
                          plane_threshold: float | None = None, min_width_m: float | None = 0.1,
                          seed: int = 0) -> list:
    """Run the existing LiDAR pipeline (Sec. F.2.2, Figs. F.7a-c) repeatedly to find every board in a scan.

    Thin structures (the boards' posts) are dropped first with :func:`wide_returns`; then
    :func:`flexlib.fusion.detect_circles_cloud` finds one board (the first RANSAC plane of the board's size with
    four holes in the pattern), its plane inliers are removed and the search repeats, until ``max_boards`` are
    found or no further board is (beyond the thesis: the thesis's scenes hold one board).

    Parameters
    ----------
    scan : LidarScan
        The scan.
    target : CircleTarget
        The board (default :data:`FACTORY_BOARD`).
    max_boards : int
        Boards looked for, >= 1.
    plane_threshold : float, optional
        Plane inlier distance, m; default from the scan's ``range_noise_m`` (3 sigma), 3 cm when unknown.
    min_width_m : float or None
        Thin-structure filter width (m); None = no filter.
    seed : int
        Seed of the RANSAC draws.

    Returns
    -------
    list of FactoryBoard
        The boards found, in the order found (may be empty).
    """
    from .lidar import detect_circles_cloud, find_target_plane, lidar_target_pose
    from .plane import plane_threshold as _thr

    if not isinstance(scan, LidarScan):
        raise FusionError(f"scan must be a LidarScan, got {type(scan).__name__}")
    if isinstance(max_boards, bool) or not isinstance(max_boards, (int, np.integer)) or max_boards < 1:
        raise FusionError(f"max_boards must be an integer >= 1, got {max_boards!r}")
    thr = _thr(scan.range_noise_m) if plane_threshold is None else positive("plane_threshold", plane_threshold)
    kept = np.arange(len(scan)) if min_width_m is None else np.nonzero(wide_returns(scan, min_width_m=min_width_m))[0]
    found = []
    for _ in range(max_boards + 2):          # a plane of the board's size without the pattern is skipped
        if kept.size < 50 or len(found) == max_boards:
            break
        sub = scan.subset(kept)
        try:
            plane = find_target_plane(sub, target, distance_threshold=thr, seed=seed)
        except FusionError:
            break
        try:                                  # same inputs and seed: the same plane as above
            cc = detect_circles_cloud(sub, target, plane_threshold=thr, seed=seed)
            found.append(FactoryBoard(cc, kept, lidar_target_pose(cc, target)))
        except FusionError:
            pass
        kept = np.setdiff1d(kept, kept[plane.inliers])
    return found


def _hole_layout(target: CircleTarget, holes) -> tuple[np.ndarray, np.ndarray]:
    """(centres (n, 2), radii (n,)) of all holes used to classify returns."""
    if holes is None:
        c = target.centres()[:, :2]
        return c, target.radii()
    c = real_array("holes", holes, cols=2, min_rows=1)
    return c, np.full(len(c), target.max_radius)


def board_returns(scan: LidarScan, board: FactoryBoard, target: CircleTarget = FACTORY_BOARD, *,
                  holes=FACTORY_HOLES, plane_threshold: float | None = None, edge_band_m: float | None = None):
    """Every return whose ray crosses a found board, classified by where it crosses and how far it came back.

    Beyond the thesis (what real returns do around the target of Sec. F.2.2). The board's front face is the
    plane ``z_B = 0`` of the pose ``{}^L T_B`` from the rigid fit (Eqs. F.6-F.10). Each return's ray is
    intersected with that plane; where it crosses, in board coordinates ``(x_B, y_B)``, gives the ``region``:
    ``"hole"`` (inside a hole by more than the band), ``"edge"`` (within ``edge_band_m`` of a hole rim or of the
    outline), ``"board"`` (on the material, away from rims) or ``"outside"`` (beyond the outline, kept up to
    0.15 m from it). ``offset_m`` is the range minus the range to the plane along the ray (+ = behind).

    ``kind`` says what came back: ``"plane"`` (``|offset| <= threshold``), ``"front"`` (nearer than
    ``-threshold``), ``"near"`` (one to two thresholds behind: the plane's noise tail), ``"background"``
    (farther) or ``"mixed"``. The *gap* behind the board is the smallest offset seen deep inside
    the holes (nothing is nearer there). Along each ring, a plane return whose azimuth neighbour falls in a
    hole (or its rim band) more than two thresholds behind the board makes a *crossing* from board to
    background; the crossing is mixed, and the neighbour a ``"mixed"`` return, when that neighbour is also more
    than two thresholds short of the gap: it lies between the board and what is behind it, where no surface
    is (a footprint that straddled the rim). Ideal rays, and the threshold detector of the ray-cast scenes,
    cannot give such returns.

    Parameters
    ----------
    scan : LidarScan
        The full scan the board was found in (not filtered).
    board : FactoryBoard
        A board found by :func:`detect_factory_boards`.
    target : CircleTarget
        The board's outline (and, with ``holes=None``, its holes).
    holes : sequence of (x, y) or None
        All hole centres in {B} (m; radius ``target.max_radius``); default :data:`FACTORY_HOLES` (five).
    plane_threshold : float, optional
        Distance (m) that counts as "on the plane"; default as the detection (3 sigma, 3 cm when unknown).
    edge_band_m : float, optional
        Half-width of the rim band, m; default one azimuth step at the board's range.

    Returns
    -------
    pandas.DataFrame
        One row per return: ``index`` (into the scan), ``ring``, ``column``, ``range_m``, ``elevation_deg``,
        ``offset_m``,
        ``normal_offset_m`` (signed distance from the plane, + behind), ``x_b_m``, ``y_b_m``, ``rim_m``
        (distance to the nearest hole rim or the outline, + on the material), ``region``, ``kind``,
        ``intensity``, ``crossings`` and ``mixed_crossings`` (crossings that start at this return, 0-2);
        ``attrs`` holds ``plane_threshold_m``, ``edge_band_m`` and ``gap_m``.
    """
    import pandas as pd

    from .plane import plane_threshold as _thr

    if not isinstance(scan, LidarScan):
        raise FusionError(f"scan must be a LidarScan, got {type(scan).__name__}")
    if not isinstance(board, FactoryBoard):
        raise FusionError(f"board must be a FactoryBoard, got {type(board).__name__}")
    thr = _thr(scan.range_noise_m) if plane_threshold is None else positive("plane_threshold", plane_threshold)
    T = board.T_lidar_board
    R, t = T[:3, :3], T[:3, 3]
    n = R[:, 2]
    band = board.range_m * 2 * np.pi / scan.n_columns if edge_band_m is None else positive("edge_band_m", edge_band_m)
    P = scan.xyz
    rng = np.linalg.norm(P, axis=1)
    d = P / rng[:, None]
    cos = d @ n
    ok = np.abs(cos) > 1e-6
    s = np.where(ok, (t @ n) / np.where(ok, cos, 1.0), -1.0)      # range to the plane along each ray
    ok &= s > 0
    q = d * s[:, None]
    xb = (q - t) @ R[:, 0]
    yb = (q - t) @ R[:, 1]
    W, H = target.width / 2, target.height / 2
    outline = np.minimum(W - np.abs(xb), H - np.abs(yb))              # + inside the outline
    ok &= outline > -0.15
    centres, radii = _hole_layout(target, holes)
    to_hole = np.min(np.hypot(xb[:, None] - centres[None, :, 0], yb[:, None] - centres[None, :, 1]) - radii[None, :],
                     axis=1)                                           # + outside every hole
    rim = np.minimum(outline, to_hole)
    region = np.where(np.abs(rim) <= band, "edge",
                      np.where(outline < 0, "outside", np.where(to_hole < 0, "hole", "board")))
    offset = rng - s
    # the empty gap behind the board: nothing is nearer than the nearest return deep inside the holes
    deep = ok & (to_hole < -band) & (offset > 2 * thr)
    gap = float(np.min(offset[deep])) if deep.sum() >= 10 else np.nan
    O = np.full((scan.n_beams, scan.n_columns), np.nan)
    O[scan.ring[ok], scan.column[ok]] = offset[ok]
    in_hole = np.zeros((scan.n_beams, scan.n_columns), bool)
    in_hole[scan.ring[ok], scan.column[ok]] = to_hole[ok] < band
    _, index_img = scan.range_image()
    on_plane = ok & (np.abs(offset) <= thr)
    mixed = np.zeros(len(scan), bool)
    n_cross = np.zeros(len(scan), np.int64)
    n_mixed = np.zeros(len(scan), np.int64)
    with np.errstate(invalid="ignore"):
        for step in (1, -1):
            c1 = scan.column + step
            o1 = np.full(len(scan), np.nan)
            has1 = on_plane & (c1 >= 0) & (c1 < scan.n_columns)
            o1[has1] = O[scan.ring[has1], c1[has1]]
            has1[has1] &= in_hole[scan.ring[has1], c1[has1]]
            cross = has1 & (o1 > 2 * thr)
            mix = cross & (o1 < gap - 2 * thr)
            n_cross += cross
            n_mixed += mix
            j = np.nonzero(mix)[0]
            mixed[index_img[scan.ring[j], c1[j]]] = True
    kind = np.where(on_plane, "plane", np.where(offset < -thr, "front", np.where(
        mixed, "mixed", np.where(offset > 2 * thr, "background", "near"))))
    idx = np.nonzero(ok)[0]
    out = pd.DataFrame({
        "index": idx, "ring": scan.ring[idx], "column": scan.column[idx], "range_m": rng[idx],
        "elevation_deg": np.degrees(np.arcsin(np.clip(d[idx, 2], -1, 1))),
        "offset_m": offset[idx], "normal_offset_m": (P[idx] - t) @ n, "x_b_m": xb[idx], "y_b_m": yb[idx],
        "rim_m": rim[idx], "region": region[idx], "kind": kind[idx], "intensity": scan.intensity[idx],
        "crossings": n_cross[idx], "mixed_crossings": n_mixed[idx]})
    out.attrs.update(plane_threshold_m=thr, edge_band_m=band, gap_m=gap)
    return out


def _plane_fit(returns, stated_m: float):
    """Refit the board plane on its material returns (seeded RANSAC + least squares, Sec. F.2.2)."""
    from .plane import fit_plane_ransac, plane_threshold as _thr

    need = {"region", "x_b_m", "y_b_m", "normal_offset_m", "ring", "elevation_deg"}
    if not hasattr(returns, "columns") or not need <= set(returns.columns):
        raise FusionError(f"returns must be the DataFrame of board_returns (columns {sorted(need)}), got "
                          f"{type(returns).__name__}")
    mat = returns[returns.region == "board"]
    if len(mat) < 3:
        raise FusionError(f"returns holds {len(mat)} board-material return(s); a plane needs at least 3")
    return mat, fit_plane_ransac(np.column_stack([mat.x_b_m, mat.y_b_m, mat.normal_offset_m]),
                                 _thr(stated_m), seed=0)


def ring_bias(returns, *, stated_accuracy_m: float = FACTORY_STATED_ACCURACY_M, min_points: int = 10):
    """Per-ring mean offset of a board's material returns from its plane (beyond the thesis; Sec. F.2.2 data).

    The plane is refitted (:func:`flexlib.fusion.fit_plane_ransac`, inlier distance from
    :func:`flexlib.fusion.plane_threshold` of the stated accuracy) on the ``"board"`` region of
    :func:`board_returns`; each ring's mean signed distance from it is that ring's range bias. Noise alone
    gives ring means that scatter by their standard error ``sigma / sqrt(n)``.

    Parameters
    ----------
    returns : pandas.DataFrame
        Output of :func:`board_returns`.
    stated_accuracy_m : float
        The sensor's stated range accuracy, m (sets the refit's inlier distance, 3 x).
    min_points : int
        Rings with fewer material returns are left out, >= 2.

    Returns
    -------
    pandas.DataFrame
        ``ring``, ``n``, ``mean_offset_mm``, ``sem_mm``, ``elevation_deg`` (median elevation of its returns).
    """
    import pandas as pd

    positive("stated_accuracy_m", stated_accuracy_m)
    if isinstance(min_points, bool) or not isinstance(min_points, (int, np.integer)) or min_points < 2:
        raise FusionError(f"min_points must be an integer >= 2, got {min_points!r}")
    mat, fit = _plane_fit(returns, stated_accuracy_m)
    inl = mat.iloc[fit.inliers]
    dist = np.column_stack([inl.x_b_m, inl.y_b_m, inl.normal_offset_m]) @ fit.normal - fit.d
    sign = 1.0 if fit.normal[2] >= 0 else -1.0             # + = behind the board, as normal_offset_m
    frame = pd.DataFrame({"ring": inl.ring.to_numpy(), "d": sign * dist})
    g = frame.groupby("ring").d
    out = pd.DataFrame({"n": g.size(), "mean_offset_mm": g.mean() * 1e3,
                        "sem_mm": g.std(ddof=1) / np.sqrt(g.size()) * 1e3,
                        "elevation_deg": inl.groupby("ring").elevation_deg.median()})
    out = out[out.n >= min_points].reset_index()
    return out


def _circle_fit_free(uv):
    from scipy.optimize import least_squares

    c0 = uv.mean(axis=0)
    sol = least_squares(lambda p: np.hypot(*(uv - p[:2]).T) - p[2], [c0[0], c0[1], 0.1])
    return sol.x[:2], float(sol.x[2]), float(np.sqrt(np.mean(sol.fun ** 2)))


def hole_table(board: FactoryBoard, target: CircleTarget = FACTORY_BOARD, *, holes=FACTORY_HOLES,
               circle_threshold: float = 0.015):
    """Per hole: edge points, fixed-radius circle residual, free-radius fit, centre vs the nominal layout.

    Beyond the thesis (the circle step of Sec. F.2.2 on real returns). The four holes the detector matched
    come from :func:`flexlib.fusion.detect_circles_cloud`; any further hole of ``holes`` (the middle one of the
    round-hole board) is fitted here with :func:`flexlib.fusion.fit_circle_fixed_radius` on the hole-edge
    points near its nominal place. Residuals use the edge points within ``circle_threshold`` of each circle;
    centres are compared with the nominal layout in the board frame of the rigid fit (Eqs. F.6-F.10).

    Parameters
    ----------
    board : FactoryBoard
        A board found by :func:`detect_factory_boards`.
    target : CircleTarget
        The board the detector used.
    holes : sequence of (x, y)
        All nominal hole centres in {B}, m (default :data:`FACTORY_HOLES`).
    circle_threshold : float
        Edge points within this distance of a circle belong to it, m.

    Returns
    -------
    pandas.DataFrame
        ``hole`` (1-4 as matched, anticlockwise from the lower left; 5 = the extra one), ``nominal_x_m``,
        ``nominal_y_m``, ``x_m``, ``y_m`` (fitted centre in {B}), ``centre_error_mm``, ``n_points``,
        ``circle_rms_mm`` (fixed radius), ``radius_fit_mm`` and ``free_rms_mm`` (free radius; NaN below 5 points).
    """
    import pandas as pd

    from .lidar import fit_circle_fixed_radius

    if not isinstance(board, FactoryBoard):
        raise FusionError(f"board must be a FactoryBoard, got {type(board).__name__}")
    thr = positive("circle_threshold", circle_threshold)
    cc = board.circles
    r = target.max_radius
    uv = cc.hole_edge_uv
    # plane (right, up) -> board frame: the rigid fit maps {B} to {L}; the plane axes live in {L}
    T = board.T_lidar_board
    to_b = lambda c: (cc.plane.from_plane(c) - T[:3, 3]) @ T[:3, :3]     # noqa: E731
    centres_uv = list(cc.centres_uv)
    nominal = [tuple(c[:2]) for c in target.centres()]
    extra = [h for h in (tuple(map(float, h)) for h in holes)
             if min(np.hypot(h[0] - a, h[1] - b) for a, b in nominal) > 1e-6]
    pred = {}
    for h in extra:                                  # nominal {B} position -> plane coordinates
        p_l = T[:3, :3] @ np.array([h[0], h[1], 0.0]) + T[:3, 3]
        pred[h] = cc.plane.to_plane(p_l[None])[0]
    rows = []
    for k, (c_uv, nom) in enumerate(list(zip(centres_uv, nominal)) + [(pred[h], h) for h in extra]):
        near = uv[np.abs(np.hypot(*(uv - c_uv).T) - r) < (thr if k < len(nominal) else r)]
        if k >= len(nominal):                        # the extra hole: refine the fixed-radius circle here
            if len(near) < 3:
                rows.append(dict(hole=k + 1, nominal_x_m=nom[0], nominal_y_m=nom[1], n_points=len(near)))
                continue
            c_uv, _ = fit_circle_fixed_radius(near, r, c_uv)
            near = uv[np.abs(np.hypot(*(uv - c_uv).T) - r) < thr]
        res = np.hypot(*(near - c_uv).T) - r if len(near) else np.array([np.nan])
        cb = to_b(np.asarray(c_uv)[None])[0]
        row = dict(hole=k + 1, nominal_x_m=nom[0], nominal_y_m=nom[1], x_m=cb[0], y_m=cb[1],
                   centre_error_mm=1e3 * float(np.hypot(cb[0] - nom[0], cb[1] - nom[1])), n_points=len(near),
                   circle_rms_mm=1e3 * float(np.sqrt(np.mean(res ** 2))))
        if len(near) >= 5:
            _, rf, rms = _circle_fit_free(near)
            row.update(radius_fit_mm=1e3 * rf, free_rms_mm=1e3 * rms)
        rows.append(row)
    return pd.DataFrame(rows)


def pair_table(board: FactoryBoard, target: CircleTarget = FACTORY_BOARD):
    """Distances between the four matched hole centres against the nominal pattern (Sec. F.2.2, Fig. F.3).

    Beyond the thesis: the check behind ``pattern_residual`` spelled out per pair.

    Parameters
    ----------
    board : FactoryBoard
        A board found by :func:`detect_factory_boards`.
    target : CircleTarget
        The board the detector used.

    Returns
    -------
    pandas.DataFrame
        ``pair`` ("1-2", ...), ``orientation`` ("horizontal" = the two holes share rings, "vertical",
        "diagonal"), ``nominal_m``, ``measured_m``, ``error_mm``.
    """
    import pandas as pd
    from itertools import combinations

    if not isinstance(board, FactoryBoard):
        raise FusionError(f"board must be a FactoryBoard, got {type(board).__name__}")
    c = board.circles.centres
    nom = target.centres()
    rows = []
    for i, j in combinations(range(len(c)), 2):
        d = nom[j] - nom[i]
        orient = "horizontal" if abs(d[1]) < 1e-9 else "vertical" if abs(d[0]) < 1e-9 else "diagonal"
        m = float(np.linalg.norm(c[i] - c[j]))
        n = float(np.linalg.norm(d))
        rows.append(dict(pair=f"{i + 1}-{j + 1}", orientation=orient, nominal_m=n, measured_m=m,
                         error_mm=1e3 * (m - n)))
    return pd.DataFrame(rows)


def _median(x) -> float:
    return float(np.median(x)) if len(x) else float("nan")


def _dropouts(scan: LidarScan, ret) -> int:
    """Cells without a return between two material returns of the board (same ring, columns j -+ 1)."""
    mat = ret[(ret.region == "board") & (ret.kind == "plane")]
    G = np.zeros((scan.n_beams, scan.n_columns), bool)
    G[mat.ring.to_numpy(), mat.column.to_numpy()] = True
    R, _ = scan.range_image()
    return int((~np.isfinite(R[:, 1:-1]) & G[:, :-2] & G[:, 2:]).sum())


def board_summary(scan: LidarScan, board: FactoryBoard, target: CircleTarget = FACTORY_BOARD, *,
                  holes=FACTORY_HOLES, stated_accuracy_m: float = FACTORY_STATED_ACCURACY_M,
                  returns=None) -> dict:
    """One row of numbers on a found board: plane noise, ring bias, mixed returns, intensity, circles, spacing.

    Beyond the thesis (what real returns do on the target of Sec. F.2.2, compared with what the pipeline
    assumes). Plane numbers use the material returns of :func:`board_returns` (away from rims) about the
    refitted plane (:func:`ring_bias`); ``sigma_mad_mm`` is 1.4826 x the median absolute deviation;
    ``dropouts`` counts cells without a return between two material returns of one ring;
    ``measured_width_m`` is the median over rings of the extent across the board of its plane returns (rows
    within the middle half of its height) plus one azimuth step (half a step lies beyond the last hit on
    either side).

    Parameters
    ----------
    scan : LidarScan
        The full scan.
    board : FactoryBoard
        A board found by :func:`detect_factory_boards`.
    target : CircleTarget
        The board the detector used.
    holes : sequence of (x, y) or None
        All hole centres in {B} (see :func:`board_returns`).
    stated_accuracy_m : float
        The sensor's stated range accuracy (or the simulated 1-sigma noise), m.
    returns : pandas.DataFrame, optional
        :func:`board_returns` of this board if already computed.

    Returns
    -------
    dict
    """
    from .plane import plane_threshold as _thr

    positive("stated_accuracy_m", stated_accuracy_m)
    ret = board_returns(scan, board, target, holes=holes) if returns is None else returns
    mat, fit = _plane_fit(ret, stated_accuracy_m)
    dist = np.column_stack([mat.x_b_m, mat.y_b_m, mat.normal_offset_m]) @ fit.normal - fit.d
    inl = dist[fit.inliers]
    rb = ring_bias(ret, stated_accuracy_m=stated_accuracy_m)
    holes_df = hole_table(board, target, holes=holes if holes is not None else [tuple(c[:2]) for c in target.centres()])
    pairs = pair_table(board, target)
    by_kind = lambda region, kind: ret.intensity[(ret.region.isin(region)) & (ret.kind == kind)]   # noqa: E731
    n_cross = int(ret.crossings.sum())
    matched = holes_df[holes_df.hole <= target.n_holes]
    rows_in = ret[(ret.kind == "plane") & (np.abs(ret.y_b_m) < 0.25 * target.height)]
    step = board.range_m * 2 * np.pi / scan.n_columns
    return dict(
        range_m=board.range_m,
        measured_width_m=float(np.median(rows_in.groupby("ring").x_b_m.agg(np.ptp))) + step if len(rows_in) else np.nan,
        n_material=len(mat),
        stated_mm=1e3 * stated_accuracy_m,
        plane_threshold_mm=1e3 * _thr(stated_accuracy_m),
        plane_rms_mm=1e3 * float(np.sqrt(np.mean(inl ** 2))),
        sigma_mad_mm=1e3 * 1.4826 * float(np.median(np.abs(inl - np.median(inl)))),
        outlier_fraction=1.0 - inl.size / max(dist.size, 1),
        ring_bias_span_mm=float(rb.mean_offset_mm.max() - rb.mean_offset_mm.min()) if len(rb) else np.nan,
        ring_bias_rms_mm=float(np.sqrt(np.mean(rb.mean_offset_mm ** 2))) if len(rb) else np.nan,
        ring_noise_rms_mm=float(np.sqrt(np.mean(rb.sem_mm ** 2))) if len(rb) else np.nan,
        n_rings=len(rb),
        rim_crossings=n_cross,
        mixed_fraction=float(ret.mixed_crossings.sum()) / n_cross if n_cross else np.nan,
        gap_behind_m=ret.attrs.get("gap_m", np.nan),
        dropouts=_dropouts(scan, ret),
        intensity_board=_median(by_kind(["board"], "plane")),
        intensity_rim=_median(by_kind(["edge"], "plane")),
        intensity_mixed=_median(by_kind(["edge", "hole"], "mixed")),
        intensity_through_holes=_median(by_kind(["hole"], "background")),
        circle_rms_mm=float(np.nanmean(matched.circle_rms_mm)),
        radius_fit_mm=float(np.nanmedian(holes_df.radius_fit_mm)) if "radius_fit_mm" in holes_df else np.nan,
        pattern_residual_mm=1e3 * board.circles.pattern_residual_m,
        spacing_rms_mm=float(np.sqrt(np.mean(pairs.error_mm ** 2))),
        spacing_max_mm=float(np.max(np.abs(pairs.error_mm))),
        horizontal_spacing_max_mm=float(np.max(np.abs(pairs.error_mm[pairs.orientation == "horizontal"]))),
        extra_hole_error_mm=float(holes_df.centre_error_mm[holes_df.hole > target.n_holes].iloc[0])
        if (holes_df.hole > target.n_holes).any() and "centre_error_mm" in holes_df else np.nan,
    )


# ----------------------------------------------------------------------------------------------------------------
# tables over the dataset, and the same numbers on the ray-cast study scenes
# ----------------------------------------------------------------------------------------------------------------
#: Azimuth (deg) between the two boards of the factory scans: the left board (about 6.0 m) lies above it.
FACTORY_BOARD_SPLIT_AZIMUTH_DEG = -21.5

_CACHE: dict = {}


def _factory_results(dataset, scans):
    from flexlib.config import data_dir

    where = str(data_dir() / dataset) if isinstance(dataset, str) else str(getattr(dataset, "path", dataset))
    key = (where, None if scans is None else tuple(str(k) for k in scans))
    if key not in _CACHE:
        loaded = factory_scans(dataset, scans=scans)
        chosen = list(loaded)
        out = []
        for k in chosen:
            scan = loaded[k]
            for b in detect_factory_boards(scan):
                t = b.T_lidar_board[:3, 3]
                name = "left" if np.degrees(np.arctan2(t[1], t[0])) > FACTORY_BOARD_SPLIT_AZIMUTH_DEG else "right"
                out.append((k, name, scan, b, board_returns(scan, b)))
        _CACHE[key] = (chosen, out)
    return _CACHE[key]


def factory_board_table(dataset=SENSORSCALIB_DATASET, scans=None):
    """:func:`board_summary` of every board found in every factory scan (beyond the thesis; Sec. F.2.2).

    Parameters
    ----------
    dataset : str or flexlib.datasets.Dataset
        The dataset (default ``"F_sensorscalib"``).
    scans : sequence of int or str, optional
        Scan numbers to use (default all).

    Returns
    -------
    pandas.DataFrame
        One row per (scan, board) found: ``scan``, ``board`` ("left", about 6.0 m; "right", about 5.3 m) and
        the columns of :func:`board_summary`. Scans where a board was not found have no row for it; the
        attribute ``attrs["scans"]`` lists the scans searched.
    """
    import pandas as pd

    chosen, res = _factory_results(dataset, scans)
    rows = [dict(scan=k, board=name, **board_summary(scan, b, returns=ret)) for k, name, scan, b, ret in res]
    out = pd.DataFrame(rows)
    out.attrs["scans"] = list(chosen)
    return out


def factory_ring_table(dataset=SENSORSCALIB_DATASET, scans=None):
    """Per-ring range bias of each board, pooled over the scans (beyond the thesis; see :func:`ring_bias`).

    Parameters
    ----------
    dataset : str or flexlib.datasets.Dataset
        The dataset (default ``"F_sensorscalib"``).
    scans : sequence of int or str, optional
        Scan numbers to use (default all).

    Returns
    -------
    pandas.DataFrame
        ``board``, ``ring``, ``scans`` (how many contribute), ``mean_offset_mm`` (mean over scans),
        ``scan_std_mm`` (its scatter from scan to scan), ``sem_mm`` (typical within-scan standard error).
    """
    import pandas as pd

    _, res = _factory_results(dataset, scans)
    parts = []
    for k, name, scan, b, ret in res:
        rb = ring_bias(ret)
        rb["board"], rb["scan"] = name, k
        parts.append(rb)
    if not parts:
        return pd.DataFrame(columns=["board", "ring", "scans", "mean_offset_mm", "scan_std_mm", "sem_mm"])
    allr = pd.concat(parts, ignore_index=True)
    g = allr.groupby(["board", "ring"])
    return pd.DataFrame({"scans": g.size(), "mean_offset_mm": g.mean_offset_mm.mean(),
                         "scan_std_mm": g.mean_offset_mm.std(ddof=1), "sem_mm": g.sem_mm.median()}).reset_index()


def factory_hole_table(dataset=SENSORSCALIB_DATASET, scans=None):
    """:func:`hole_table` and :func:`pair_table` of every board found, stacked (beyond the thesis; Sec. F.2.2).

    Parameters
    ----------
    dataset : str or flexlib.datasets.Dataset
        The dataset (default ``"F_sensorscalib"``).
    scans : sequence of int or str, optional
        Scan numbers to use (default all).

    Returns
    -------
    (pandas.DataFrame, pandas.DataFrame)
        Holes and pairs, each with ``scan`` and ``board`` columns added.
    """
    import pandas as pd

    _, res = _factory_results(dataset, scans)
    holes, pairs = [], []
    for k, name, scan, b, ret in res:
        h, p = hole_table(b), pair_table(b)
        h.insert(0, "board", name), h.insert(0, "scan", k)
        p.insert(0, "board", name), p.insert(0, "scan", k)
        holes.append(h)
        pairs.append(p)
    return (pd.concat(holes, ignore_index=True) if holes else pd.DataFrame(),
            pd.concat(pairs, ignore_index=True) if pairs else pd.DataFrame())


#: Study scenes of ``F_study_joint`` compared with the real boards: 3.5 m and 4 m (64 beams, 1 cm noise) and
#: 3.5 m with a 15 mm board and 3 mrad beam divergence.
REAL_STUDY_CASES = ("j14", "j15", "j21")


def study_board_table(cases=REAL_STUDY_CASES):
    """:func:`board_summary` of the ray-cast study scenes, processed exactly as the real scans.

    Beyond the thesis: the reference for what the pipeline's synthetic data look like (data/F_study_joint,
    :func:`flexlib.fusion.study.study_scene`); the stated noise is the simulated 1-sigma range noise. The study
    scans store no intensity, so the intensity columns are NaN.

    Parameters
    ----------
    cases : sequence of str
        Study case names (``"j00"`` ...).

    Returns
    -------
    pandas.DataFrame
        One row per case found: ``case``, ``distance_m``, ``divergence_mrad``, ``thickness_mm``,
        ``nominal_radius_mm`` and the columns of :func:`board_summary`.
    """
    import pandas as pd

    from .study import study_scene

    rows = []
    for case in cases:
        _, scan, _, target, spec, row = study_scene(case)
        boards = detect_factory_boards(scan, target, max_boards=1)
        if not boards:
            continue
        summ = board_summary(scan, boards[0], target, holes=None, stated_accuracy_m=float(row["noise"]))
        if not np.any(scan.intensity):                # the study scans store no intensity
            summ.update({k: np.nan for k in summ if k.startswith("intensity")})
        rows.append(dict(case=case, distance_m=float(row["distance"]), divergence_mrad=1e3 * float(row["divergence"]),
                         thickness_mm=1e3 * float(row["thickness"]), nominal_radius_mm=1e3 * target.max_radius,
                         **summ))
    return pd.DataFrame(rows)


_COMPARE = (
    ("plane_rms_mm", "plane-fit residual RMS (mm)"),
    ("stated_mm", "stated range accuracy / simulated 1-sigma noise (mm)"),
    ("ring_bias_rms_mm", "RMS of per-ring mean offsets (mm)"),
    ("ring_noise_rms_mm", "same, expected from noise alone (mm)"),
    ("ring_bias_span_mm", "span of per-ring mean offsets (mm)"),
    ("mixed_fraction", "rim crossings with a mixed return (-)"),
    ("gap_behind_m", "nearest surface behind the holes (m)"),
    ("dropouts", "missing returns between material returns (count)"),
    ("intensity_board", "median intensity, board material"),
    ("intensity_rim", "median intensity, board returns at rims"),
    ("intensity_mixed", "median intensity, mixed returns"),
    ("intensity_through_holes", "median intensity, background through holes"),
    ("circle_rms_mm", "fixed-radius circle residual RMS (mm)"),
    ("radius_fit_mm", "free-radius fit of the holes (mm)"),
    ("pattern_residual_mm", "largest hole-spacing error (mm)"),
    ("horizontal_spacing_max_mm", "largest error, holes sharing rings (mm)"),
)


def compare_with_study(real=None, study=None):
    """Side by side: the real factory boards against the ray-cast study scenes (beyond the thesis; Sec. F.2.2).

    Parameters
    ----------
    real : pandas.DataFrame, optional
        :func:`factory_board_table` (default: computed on all scans).
    study : pandas.DataFrame, optional
        :func:`study_board_table` (default: :data:`REAL_STUDY_CASES`).

    Returns
    -------
    pandas.DataFrame
        One row per quantity: ``quantity``, ``real_left`` and ``real_right`` (median over the scans in which the
        board was found) and one column per study case; a row gives each board's nominal hole radius.
    """
    import pandas as pd

    real = factory_board_table() if real is None else real
    study = study_board_table() if study is None else study
    rows = []
    for col, label in _COMPARE:
        row = {"quantity": label}
        for name in ("left", "right"):
            g = real[real.board == name] if len(real) else real
            row[f"real_{name}"] = float(g[col].median()) if len(g) else np.nan
        for _, srow in study.iterrows():
            row[f"{srow.case} ({srow.distance_m:g} m)"] = float(srow[col]) if col in srow else np.nan
        rows.append(row)
    nominal = {"quantity": "nominal hole radius (mm)", "real_left": 1e3 * FACTORY_BOARD.max_radius,
               "real_right": 1e3 * FACTORY_BOARD.max_radius}
    for _, srow in study.iterrows():
        nominal[f"{srow.case} ({srow.distance_m:g} m)"] = srow.get("nominal_radius_mm", np.nan)
    rows.insert([r["quantity"] for r in rows].index("free-radius fit of the holes (mm)") + 1, nominal)
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------------------------------------------
# the road pair: is the given projection right?
# ----------------------------------------------------------------------------------------------------------------
def _ground(points) -> np.ndarray:
    """Indices of the road-surface returns: the plane with the most returns within 10 cm whose normal is
    within 10 deg of the LiDAR's z axis."""
    from .plane import fit_plane_ransac

    fit = fit_plane_ransac(points, 0.10, seed=0)
    if abs(fit.normal[2]) < np.cos(np.radians(10)):
        raise FusionError("the largest plane of the road scan is not horizontal in the LiDAR frame: no ground found")
    return fit.inliers


def _lane_correlation(pair: RoadPair, T, intr, ground) -> float:
    """Pearson correlation of LiDAR intensity and image grey level over the ground returns in the image."""
    import cv2

    from .fuse import colorize

    grey = cv2.cvtColor(pair.image, cv2.COLOR_BGR2GRAY).astype(float)
    fused = colorize(pair.points[ground], pair.image, intr, T)
    u, v = np.rint(fused.uv).astype(int).T
    if fused.index.size < 50:
        return float("nan")
    return float(np.corrcoef(pair.intensity[ground][fused.index], grey[v, u])[0, 1])


def road_projection_check(pair: RoadPair | None = None):
    """Checks that the real LiDAR-to-camera projection (Sec. F.3, Eqs. F.1-F.5, F.11) is right (beyond the thesis).

    * ``in_image_fraction``: returns in front of the camera that land in the image (the camera sees about
      49 deg of the LiDAR's 180 deg in front of it, so about a quarter is expected);
    * ``ground_below_cy_fraction``: road-surface returns (largest near-horizontal plane, 10 cm) that land
      below the principal point -- a camera above a road, looking along it, sees the road in the lower half;
    * ``ground_rank_correlation``: Spearman correlation of range and image row of those returns (farther road
      is higher in the image: -1 for a flat road);
    * ``lane_correlation``: Pearson correlation of LiDAR intensity and image grey level on the road; lane
      markings are bright in both, so it is high only when the projection puts them on top of each other
      (:func:`road_alignment_scores` perturbs the extrinsic to show how fast it falls).

    Parameters
    ----------
    pair : RoadPair, optional
        The data (default :func:`road_pair`).

    Returns
    -------
    pandas.DataFrame
        ``check``, ``value``, ``n`` (returns used).
    """
    import pandas as pd
    from scipy.stats import spearmanr

    from .fuse import colorize
    from .geometry import transform_points

    pair = road_pair() if pair is None else pair
    if not isinstance(pair, RoadPair):
        raise FusionError(f"pair must be a RoadPair, got {type(pair).__name__}")
    T, intr = pair.T_cam_lidar, pair.intrinsics
    front = transform_points(T, pair.points)[:, 2] > 0.05
    fused = colorize(pair.points, pair.image, intr, T)
    ground = _ground(pair.points)
    fg = colorize(pair.points[ground], pair.image, intr, T)
    rng = np.linalg.norm(pair.points[ground][fg.index], axis=1)
    rows = [
        dict(check="in_image_fraction", value=fused.index.size / max(int(front.sum()), 1), n=int(front.sum())),
        dict(check="ground_below_cy_fraction", value=float(np.mean(fg.uv[:, 1] > intr.cy)), n=fg.index.size),
        dict(check="ground_rank_correlation", value=float(spearmanr(rng, fg.uv[:, 1])[0]), n=fg.index.size),
        dict(check="lane_correlation", value=_lane_correlation(pair, T, intr, ground), n=fg.index.size),
    ]
    return pd.DataFrame(rows)


def road_alignment_scores(pair: RoadPair | None = None, *, angles_deg=(-1.0, -0.5, 0.5, 1.0),
                          cy_shifts_px=(-60.0, 60.0)):
    """The lane correlation of :func:`road_projection_check` under perturbed calibrations (beyond the thesis).

    Each row rotates the extrinsic about one camera axis (``x`` right, ``y`` down, ``z`` optical axis) by
    ``angle_deg``, or shifts the principal point row by ``cy_shift_px`` (the image has 120 more rows than the
    intrinsic file states: a crop of 60 rows top and bottom would move ``cy`` by 60 px). The unperturbed
    calibration is the first row.

    Parameters
    ----------
    pair : RoadPair, optional
        The data (default :func:`road_pair`).
    angles_deg : sequence of float
        Rotations tried about each axis, deg.
    cy_shifts_px : sequence of float
        Principal-point row shifts tried, px.

    Returns
    -------
    pandas.DataFrame
        ``perturbation`` ("none", "rot_x", "rot_y", "rot_z", "cy"), ``amount``, ``lane_correlation``.
    """
    import pandas as pd
    from dataclasses import replace

    from scipy.spatial.transform import Rotation

    pair = road_pair() if pair is None else pair
    if not isinstance(pair, RoadPair):
        raise FusionError(f"pair must be a RoadPair, got {type(pair).__name__}")
    T, intr = pair.T_cam_lidar, pair.intrinsics
    ground = _ground(pair.points)
    rows = [dict(perturbation="none", amount=0.0, lane_correlation=_lane_correlation(pair, T, intr, ground))]
    for axis in "xyz":
        for a in angles_deg:
            Tp = T.copy()
            Tp[:3, :3] = Rotation.from_euler(axis, float(a), degrees=True).as_matrix() @ T[:3, :3]
            rows.append(dict(perturbation=f"rot_{axis}", amount=float(a),
                             lane_correlation=_lane_correlation(pair, Tp, intr, ground)))
    for dv in cy_shifts_px:
        rows.append(dict(perturbation="cy", amount=float(dv),
                         lane_correlation=_lane_correlation(pair, T, replace(intr, cy=intr.cy + float(dv)), ground)))
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------------------------------------------
# figures
# ----------------------------------------------------------------------------------------------------------------
def figure_road_pair(pair: RoadPair | None = None, *, save: bool = True):
    """Fig. F.9 on real data: (a) the LiDAR cloud coloured from the image, (b) the cloud on the image by range.

    The fusion of Sec. F.3 (:func:`flexlib.fusion.colorize`) with the calibration that comes with the data.
    Saved (``save``) as ``figures/F/fig_F.9a_real.png`` and ``fig_F.9b_real.png`` by
    :func:`flexlib.fusion.save_panels`.

    Parameters
    ----------
    pair : RoadPair, optional
        The data (default :func:`road_pair`).
    save : bool
        Write the two panels.

    Returns
    -------
    (matplotlib.figure.Figure, list of pathlib.Path)
    """
    import matplotlib.pyplot as plt

    from .fuse import colorize
    from .plots import save_panels

    pair = road_pair() if pair is None else pair
    if not isinstance(pair, RoadPair):
        raise FusionError(f"pair must be a RoadPair, got {type(pair).__name__}")
    fused = colorize(pair.points, pair.image, pair.intrinsics, pair.T_cam_lidar)
    P = pair.points[fused.index]
    rng = np.linalg.norm(P, axis=1)
    fig = plt.figure(figsize=(15, 5.6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    near = rng < 60.0
    ax.scatter(P[near, 0], P[near, 1], P[near, 2], c=fused.rgb[near], s=0.6,
               label="LiDAR returns, colour from the image")
    ax.set(xlabel="x_L (m)", ylabel="y_L (m)", zlabel="z_L (m)",
           title="Fig. F.9a (real data)  Coloured point cloud (returns within 60 m)")
    ax.view_init(elev=22, azim=-165)
    ax.set_box_aspect((np.ptp(P[near, 0]), np.ptp(P[near, 1]), 3 * max(np.ptp(P[near, 2]), 1e-3)))
    ax.legend(loc="upper left", markerscale=8)
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.imshow(pair.image[:, :, ::-1])
    sc = ax2.scatter(*fused.uv.T, c=rng, s=1.0, cmap="turbo", vmin=0, vmax=np.percentile(rng, 95),
                     label="LiDAR returns (colour = range)")
    fig.colorbar(sc, ax=ax2, fraction=0.03, pad=0.01, label="range (m)")
    ax2.set(title="Fig. F.9b (real data)  Cloud projected on the image", xlabel="u (px)", ylabel="v (px)",
            xlim=(0, pair.intrinsics.width), ylim=(pair.intrinsics.height, 0))
    ax2.grid(False)
    ax2.legend(loc="lower right", markerscale=8)
    fig.tight_layout()
    paths = save_panels(fig, [ax, ax2], ["F.9a_real", "F.9b_real"]) if save else []
    return fig, paths


def figure_factory(scan_id: str = "15", dataset=SENSORSCALIB_DATASET, *, save: bool = True):
    """The LiDAR side of Sec. F.2.2 on a real factory scan: boards, hole circles, and what came back at the rims.

    (a) the scan's front view coloured by range, with the board-plane inliers and the fitted circles of every
    board found (Figs. F.7a-c on real returns); (b) the returns through one board in its frame {B}, coloured
    by :func:`board_returns` kind, with the nominal holes and the fitted circles. Saved (``save``) as
    ``figures/F/fig_F.real_factory.png``.

    Parameters
    ----------
    scan_id : str
        Factory scan number (``"01"`` ... ``"20"``).
    dataset : str or flexlib.datasets.Dataset
        The dataset (default ``"F_sensorscalib"``).
    save : bool
        Write the figure.

    Returns
    -------
    (matplotlib.figure.Figure, pathlib.Path or None)
    """
    import matplotlib.pyplot as plt

    import flexlib as fl

    key = _scan_key(scan_id)
    _, res = _factory_results(dataset, [key])
    if not res:
        raise FusionError(f"scan_id {key!r}: no board found in that scan; try another scan")
    scan = res[0][2]
    P = scan.xyz
    rng = np.linalg.norm(P, axis=1)
    fig, axs = plt.subplots(1, 2, figsize=(15, 7.0), gridspec_kw={"width_ratios": [1.2, 1]})
    ax = axs[0]
    sc = ax.scatter(P[:, 1], P[:, 2], c=rng, s=1.2, cmap="turbo", vmin=3, vmax=15, label="returns (colour = range)")
    fig.colorbar(sc, ax=ax, fraction=0.03, pad=0.01, label="range (m)")
    t = np.linspace(0, 2 * np.pi, 120)
    for k, name, _, b, _ in res:
        pts = P[b.plane_index]
        ax.scatter(pts[:, 1], pts[:, 2], s=1.2, c="0.35", label=f"board plane inliers ({name}, {b.range_m:.1f} m)")
        for j, c in enumerate(b.circles.centres_uv):
            ring = b.circles.plane.from_plane(np.column_stack([c[0] + FACTORY_BOARD.max_radius * np.cos(t),
                                                               c[1] + FACTORY_BOARD.max_radius * np.sin(t)]))
            first = j == 0 and name == res[0][1]
            ax.plot(ring[:, 1], ring[:, 2], "m-", lw=1.4, label="fitted hole circles (r = 0.12 m)" if first else None)
    ax.set(xlabel="y_L (m)  (left of the LiDAR to the left)", ylabel="z_L (m)", aspect="equal", xlim=(-0.5, -3.6),
           ylim=(-1.7, 0.9), title=f"Real factory scan {key}: boards found by the Sec. F.2.2 pipeline")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, markerscale=6, ncol=2)
    # panel b: the board with mixed returns if there is one (the right board, background 0.4 m behind)
    pick = sorted(res, key=lambda r: r[1] != "right")[0]
    _, name, _, b, ret = pick
    ax = axs[1]
    styles = {"plane": ("0.6", 3, "on the board plane"), "background": ("C0", 6, "background (through holes / beside)"),
              "mixed": ("C3", 22, "mixed: between board and background"), "front": ("C2", 6, "in front of the board"),
              "near": ("C1", 8, "1-2 thresholds behind (noise tail)")}
    for kind, (col, size, label) in styles.items():
        m = ret.kind == kind
        if m.any():
            ax.scatter(ret.x_b_m[m], ret.y_b_m[m], s=size, c=col, label=f"{label} ({int(m.sum())})")
    for j, (hx, hy) in enumerate(FACTORY_HOLES):
        ax.plot(hx + FACTORY_BOARD.max_radius * np.cos(t), hy + FACTORY_BOARD.max_radius * np.sin(t), "k--", lw=1,
                label="nominal holes" if j == 0 else None)
    T = b.T_lidar_board
    for j, c in enumerate(b.circles.centres_uv):
        cb = (b.circles.plane.from_plane(np.asarray(c)[None]) - T[:3, 3]) @ T[:3, :3]
        ax.plot(cb[0, 0] + FACTORY_BOARD.max_radius * np.cos(t), cb[0, 1] + FACTORY_BOARD.max_radius * np.sin(t),
                "m-", lw=1.2, label="fitted circles" if j == 0 else None)
    W, H = FACTORY_BOARD.width / 2, FACTORY_BOARD.height / 2
    ax.plot([-W, W, W, -W, -W], [-H, -H, H, H, -H], "k-", lw=0.8, label="nominal outline 1.2 x 1.2 m")
    ax.set(xlabel="x_B (m)", ylabel="y_B (m)", aspect="equal", xlim=(-0.8, 0.8), ylim=(-0.8, 0.8),
           title=f"{name} board ({b.range_m:.1f} m): returns along each ray, by kind")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, markerscale=1.5, ncol=2)
    fig.tight_layout()
    path = fl.savefig(fig, "F.real_factory") if save else None
    return fig, path
