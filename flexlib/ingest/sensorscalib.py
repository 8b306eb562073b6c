"""Writer of ``data/F_sensorscalib``: the trimmed copy of the PJLab-ADG/SensorsCalibration recordings (Paper F).

Recording: the camera and LiDAR data of the public calibration toolbox `PJLab-ADG/SensorsCalibration
<https://github.com/PJLab-ADG/SensorsCalibration>`_ at commit ``7fe8d46caac040cbcd89cc65e79e5519df01bcd4``:
the road pair of ``lidar2camera/manual_calib/data`` (one camera image, its LiDAR scan, the intrinsics and the
LiDAR-to-camera extrinsic that upstream's ``lidar2camera/README.md`` calls the *initial values* for its manual
calibration tool), the manual calibration result that README prints for the same data, and the twenty factory
scans of ``factory_calib/data/pcds`` (a 64-ring LiDAR in front
of two round-hole boards).

Licence: Apache License 2.0 (the repository's ``LICENSE`` is copied into the dataset folder); the changes made
here are listed in the dataset's ``metadata.json`` under ``licence`` and ``trimming``.

Citation: G. Yan, Z. Liu, C. Wang, C. Shi, P. Wei, X. Cai, T. Ma, Z. Liu, Z. Zhong, Y. Liu, M. Zhao, Z. Ma, Y. Li.
OpenCalib: A Multi-sensor Calibration Toolbox for Autonomous Driving. arXiv:2205.14087, 2022.

Run once by hand, never at test time or by ``make data`` (real recordings are kept as stored)::

    from flexlib.ingest.sensorscalib import trim_sensorscalib
    trim_sensorscalib("<SensorsCalibration checkout or bare git dir>", "data/F_sensorscalib")

then rewrite ``data/MANIFEST.sha256`` (``python -m flexlib.virtual_lab --manifest-only``). The data are read by
:func:`flexlib.fusion.real.road_pair` and :func:`flexlib.fusion.real.factory_scans`.
"""
from __future__ import annotations

import io
import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ..fusion import FusionError, find_target_plane
from ..fusion.cloud_files import read_pcd
from ..fusion.real_boards import wide_returns
from ..fusion.real_data import (FACTORY_BOARD, FACTORY_CROP_AZIMUTH_DEG, FACTORY_CROP_ELEVATION_DEG, FACTORY_HOLES,
                                FACTORY_N_COLUMNS, FACTORY_STATED_ACCURACY_M, SENSORSCALIB_REPOSITORY, factory_scan)
from ..fusion.scan import LidarScan

__all__ = ["trim_sensorscalib"]

_ROAD_DIR = "lidar2camera/manual_calib/data"
_ROAD_FILES = ("0.png", "0.pcd", "center_camera-intrinsic.json", "top_center_lidar-to-center_camera-extrinsic.json")
_FACTORY_DIR = "factory_calib/data/pcds"
_MANUAL_README = "lidar2camera/README.md"
_BOARD_SOURCES = ("factory_calib/pattern/round_hole_board.pdf", "factory_calib/src/round_hole_board/lidar_pattern.cpp",
                  "factory_calib/README.md")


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


def _manual_result(readme: str) -> dict:
    """The manual calibration result printed in ``lidar2camera/README.md`` (its "json format" block).

    The README shows what the manual tool saves for the shipped sample (``data/0.png``, ``data/0.pcd``): an
    extrinsic, an intrinsic matrix (the tool also adjusts fx and fy) and the distortion. Parsed, not typed in.
    """
    import re

    block = readme.split("json format", 1)
    if len(block) != 2:
        raise FusionError(f"{_MANUAL_README}: no 'json format' block of the manual tool's result")
    text = block[1]

    def rows(label: str, n_rows: int, n_cols: int):
        m = re.search(label + r":\s*((?:\[[^\]]*\],?\s*){" + str(n_rows) + "})", text)
        if not m:
            raise FusionError(f"{_MANUAL_README}: no {label} of {n_rows} rows in the 'json format' block")
        vals = [[float(x) for x in r.split(",")] for r in re.findall(r"\[([^\]]*)\]", m.group(1))]
        if len(vals) != n_rows or any(len(r) != n_cols for r in vals):
            raise FusionError(f"{_MANUAL_README}: {label} is not {n_rows} x {n_cols}: {vals}")
        return vals

    return {"T_cam_lidar": rows("Extrinsic", 4, 4), "K": rows("Intrinsic", 3, 3),
            "distortion_k1_k2_p1_p2": rows("Distortion", 1, 4)[0]}


def _crop_factory(d: dict) -> np.ndarray:
    P = d["xyz"]
    rng = np.linalg.norm(P, axis=1)
    az = np.degrees(np.arctan2(P[:, 1], P[:, 0]))
    el = np.degrees(np.arcsin(np.clip(P[:, 2] / np.where(rng > 0, rng, 1), -1, 1)))
    (a0, a1), (e0, e1) = FACTORY_CROP_AZIMUTH_DEG, FACTORY_CROP_ELEVATION_DEG
    return (rng > 0) & (az >= a0) & (az <= a1) & (el >= e0) & (el <= e1)


def _board_visible(scan: LidarScan) -> bool:
    """A plane piece of the board's size is in the scan (the holes need not be found)."""
    try:
        find_target_plane(scan.subset(wide_returns(scan)), FACTORY_BOARD, distance_threshold=0.03)
    except FusionError:
        return False
    return True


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
    * the manual calibration result that ``lidar2camera/README.md`` prints for the road pair, parsed from its
      "json format" block into ``manual_calibration_result.json`` (extrinsic, intrinsic, distortion);
    * the repository's LICENSE, a README.md and metadata.json (citation, provenance, file schemas).

    Parameters
    ----------
    repo_dir : path-like
        SensorsCalibration work tree or bare git directory.
    out_dir : path-like
        Dataset folder to write (created; existing files of the same names are overwritten).
    commit : str
        Commit to read from a bare git dir (default ``HEAD``; the stored copy used
        :data:`flexlib.fusion.real.SENSORSCALIB_COMMIT`).
    scans : iterable of int
        Factory scan numbers to consider (1-20).

    Returns
    -------
    list of str
        Names of the files written.
    """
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
    manual = _manual_result(read(_MANUAL_README).decode("utf-8"))
    manual["source"] = (f"{SENSORSCALIB_REPOSITORY}, {_MANUAL_README} at commit {sha}: the result the manual tool "
                        "saves for this road pair ('Save Image', json format block), parsed by "
                        "flexlib.ingest.sensorscalib")
    put("manual_calibration_result.json", (json.dumps(manual, indent=2, sort_keys=True) + "\n").encode())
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
        t = d["timestamp"]
        t0 = float(t.min())
        arrays = dict(xyz=d["xyz"][m].astype(np.float32), intensity=d["intensity"][m].astype(np.uint8),
                      ring=d["ring"][m].astype(np.uint8), t_s=(t[m] - t0).astype(np.float32),
                      t0_s=np.array(t0, dtype=np.float64))
        if not _board_visible(factory_scan(arrays, source=rel)):       # the scan as the loader will read it
            continue
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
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
             "top_center_lidar-to-center_camera-extrinsic.json": {
                 "what": ("sensor_calib: 4 x 4 {}^C T_L (m); upstream's lidar2camera/README.md calls this file the "
                          "initial values of the extrinsic for its manual calibration tool, not a calibration "
                          "result")},
             "manual_calibration_result.json": {
                 "what": ("the manual calibration result lidar2camera/README.md prints for this road pair: "
                          "T_cam_lidar (4 x 4, m), K (3 x 3, px; the tool also adjusts fx, fy) and "
                          "distortion_k1_k2_p1_p2, parsed from its json format block")},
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
        "generator": ("real recording: PJLab-ADG/SensorsCalibration, trimmed by "
                      "flexlib.ingest.sensorscalib.trim_sensorscalib"),
        "tuned_to": "nothing: measured data",
        "source": {
            "repository": SENSORSCALIB_REPOSITORY,
            "commit": sha,
            "files": [f"{_ROAD_DIR}/{n}" for n in _ROAD_FILES] + [f"{_FACTORY_DIR}/{k}.pcd" for k in kept]
                     + [_MANUAL_README, "LICENSE"],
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
            "command": ("flexlib.ingest.sensorscalib.trim_sensorscalib('<SensorsCalibration repo or git dir>', "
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
| `top_center_lidar-to-center_camera-extrinsic.json` | same name | unchanged (4 x 4 LiDAR-to-camera; upstream's *initial values* for its manual tool) |
| `manual_calibration_result.json` | `{_MANUAL_README}` | the manual tool's result printed there for this pair, parsed |
| `factory_NN.npz` | `{_FACTORY_DIR}/NN.pcd`, scans {kept[0]}-{kept[-1]} with a board | \
angular crop azimuth {FACTORY_CROP_AZIMUTH_DEG} deg, elevation {FACTORY_CROP_ELEVATION_DEG} deg; `xyz` float32, \
`intensity` and `ring` uint8, `t_s` float32 + `t0_s` |

Notes: the intrinsic JSON says 1920 x 1080 but the image has 1200 rows (K is used as given, as the source tool
does). The factory LiDAR is not named in the source; its channel layout is a Hesai Pandar64's (stated range
accuracy +-2 cm). Board: 1.2 m x 1.2 m, five r = 0.12 m holes at (+-0.3, +-0.3) m and (0, 0), from
`factory_calib/pattern/round_hole_board.pdf` (read in mm) and `factory_calib/src/round_hole_board/lidar_pattern.cpp`.
Made by `flexlib.ingest.sensorscalib.trim_sensorscalib`; loaded by `flexlib.fusion.real.road_pair` and `factory_scans`.
"""

