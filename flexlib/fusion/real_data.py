"""Real recordings for Paper F (beyond the thesis): public camera and LiDAR data from PJLab-ADG/SensorsCalibration.

The thesis's own images and scans are not public, so the rest of the Paper F notebook runs on ray-cast scenes
of the virtual lab. Two measured data sets stand beside them (stored trimmed, with the Apache-2.0 licence, in
``data/F_sensorscalib``):

* **road pair** (``lidar2camera/manual_calib/data``): one camera image of a road crossing, the LiDAR scan taken
  with it, the camera intrinsics and the LiDAR-to-camera extrinsic JSON that upstream's ``lidar2camera/README.md``
  calls the *initial values* for its manual calibration tool (not a calibration result), and the result that
  README prints for the same data (``manual_calibration_result.json``, :func:`flexlib.fusion.real_road.manual_result`)
  -- the fusion of Sec. F.3 (Fig. F.9) on real sensors;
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
across and its holes 0.6 m apart along the rings (:func:`flexlib.fusion.real.factory_board_table`); the holes
fit radii of 0.110 to 0.117 m, a little under 0.12 m, as expected when a footprint half on the rim still returns
from the board.

LiDAR (not named in the source): the ring elevations in the scans (+14.9 deg to -24.9 deg, 0.167 deg apart
between -6 deg and +2 deg, coarser outside) and the 0.2 deg azimuth step at 10 Hz are the channel layout of a
Hesai Pandar64; its data sheet states a range accuracy of +-2 cm (typical), which is the "stated" accuracy of
the board analysis (:mod:`flexlib.fusion.real_boards`). Ring 0 is the lowest beam (``ring_order="bottom_up"``);
the scans carry no column index, so it is recovered from the azimuth ring by ring (:func:`factory_scan`).

This module holds the data's constants and loaders; the trimmed copy is written by
``flexlib/ingest/sensorscalib.py`` (never imported here: analyses read the files).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

import flexlib as fl
from flexlib.workbook.datasets import DatasetError

from ._validate import FusionError, positive
from .camera import CameraIntrinsics
from .scan import LidarScan
from .target import CircleTarget

__all__ = ["SENSORSCALIB_REPOSITORY", "SENSORSCALIB_COMMIT", "SENSORSCALIB_DATASET", "FACTORY_BOARD", "FACTORY_HOLES",
           "FACTORY_N_COLUMNS", "FACTORY_STATED_ACCURACY_M", "FACTORY_CROP_AZIMUTH_DEG", "FACTORY_CROP_ELEVATION_DEG",
           "RoadPair", "road_pair", "factory_scan", "factory_scans"]

#: Where the data come from.
SENSORSCALIB_REPOSITORY = "https://github.com/PJLab-ADG/SensorsCalibration"
#: The commit the trimmed copy was made from.
SENSORSCALIB_COMMIT = "7fe8d46caac040cbcd89cc65e79e5519df01bcd4"
#: The dataset folder under ``data/``.
SENSORSCALIB_DATASET = "F_sensorscalib"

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
        (4, 4) extrinsic ``{}^C T_L`` as stored in the source: upstream's initial values for its manual
        calibration tool (``lidar2camera/README.md``), not a calibration result.
    """

    image: np.ndarray
    points: np.ndarray
    intensity: np.ndarray
    intrinsics: CameraIntrinsics
    T_cam_lidar: np.ndarray


def _open(dataset):
    if isinstance(dataset, fl.datasets.Dataset):
        return dataset
    if not isinstance(dataset, str):
        raise FusionError(f"dataset must be a dataset name or flexlib.datasets.Dataset, got {type(dataset).__name__}")
    return fl.datasets.load(dataset)


def _json_matrix(ds, name: str, key: str, field: str, shape) -> np.ndarray:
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


def factory_scan(arrays, *, source: str = "factory scan", range_noise_m: float | None = None) -> LidarScan:
    """One factory scan from its stored arrays ``xyz``, ``ring``, ``intensity`` (Sec. F.2.2 input; beyond the thesis).

    The factory LiDAR's layout (:meth:`~flexlib.fusion.scan.LidarScan.from_npz`): 64 rings, ring 0 the lowest
    beam, :data:`FACTORY_N_COLUMNS` columns recovered from the azimuth; the spin rate is not exactly constant, so
    now and then two returns of a ring round to one column and the nearer is kept.

    Parameters
    ----------
    arrays : path-like or mapping
        A ``factory_NN.npz`` file or its arrays.
    source : str
        Name of the file in error messages.
    range_noise_m : float or None
        1-sigma range noise to attach to the scan (see :func:`factory_scans`).

    Returns
    -------
    LidarScan
    """
    return LidarScan.from_npz(arrays, source=source, required=("intensity",), n_beams=64,
                              n_columns=FACTORY_N_COLUMNS, vertical_fov_deg=39.8, ring_order="bottom_up",
                              column_order="clockwise", range_noise_m=range_noise_m)


def factory_scans(dataset=SENSORSCALIB_DATASET, *, scans=None, range_noise_m: float | None = None) -> dict:
    """The real factory scans as :class:`~flexlib.fusion.LidarScan` (input of Sec. F.2.2 on real returns).

    Ring from the file (0 = lowest beam), column recovered from the azimuth (:func:`factory_scan`).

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
        try:
            out[name[8:10]] = factory_scan(ds.npz(name), source=str(ds.path / name), range_noise_m=range_noise_m)
        except FusionError as exc:
            raise DatasetError(str(exc)) from exc
    return out
