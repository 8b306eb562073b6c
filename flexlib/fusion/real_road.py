"""The real road pair's calibrations side by side (beyond the thesis; the fusion of Sec. F.3 on real sensors).

Upstream's ``lidar2camera/README.md`` (PJLab-ADG/SensorsCalibration) calls the shipped extrinsic JSON the *initial
values of extrinsic parameters* for its manual calibration tool, and prints the result that tool saves for the same
data (an extrinsic and an intrinsic matrix with adjusted fx and fy; ``data/F_sensorscalib/
manual_calibration_result.json``). Neither is a ground truth. This module scores each calibration of the road pair
with two measures that rest on different things:

* **lane correlation** (:func:`lane_correlation`): Pearson correlation of the LiDAR intensity of the road returns
  with the image grey level where they land -- lane markings are bright for both (appearance);
* **edge alignment** (:func:`edge_alignment`): how close the LiDAR's range discontinuities (the near side of a
  depth jump along a ring: poles, cars, kerbs, building corners) land to the image's edges, the mean of
  ``exp(-d / sigma)`` over the projected edge returns with ``d`` the distance to the nearest Canny edge (geometry;
  the measure of Levinson and Thrun, "Automatic online calibration of cameras and lasers", RSS 2013, in a
  distance-transform form). It uses no intensity and no road returns.

and makes the workbook's own estimate from the road scene (:func:`workbook_estimate`): the rotation that maximises
the lane correlation, started from the initial values (the translation is kept: a road scene at 5-60 m fixes it
poorly). Its edge alignment is then the independent test of that estimate.
"""
from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from ._validate import FusionError
from .camera import CameraIntrinsics
from .fuse import colorize
from .real_data import SENSORSCALIB_DATASET, RoadPair, _open, road_pair
from .real_study import _ground

__all__ = ["EDGE_JUMP_M", "EDGE_SIGMA_PX", "manual_result", "road_calibrations", "lidar_depth_edges",
           "lane_correlation", "edge_alignment", "workbook_estimate", "road_calibration_scores"]

#: Range jump (m) between azimuth neighbours of one ring that makes the nearer return a depth edge.
EDGE_JUMP_M = 1.0
#: Length scale (px) of the edge-alignment score ``exp(-d / sigma)``.
EDGE_SIGMA_PX = 5.0


def manual_result(pair: RoadPair | None = None, dataset=SENSORSCALIB_DATASET):
    """Upstream's manual calibration result for the road pair, as its ``lidar2camera/README.md`` prints it.

    Beyond the thesis (the input of the fusion of Sec. F.3 on real sensors).

    Parameters
    ----------
    pair : RoadPair, optional
        The road pair (its image size is used; default :func:`road_pair`).
    dataset : str or flexlib.datasets.Dataset
        The dataset holding ``manual_calibration_result.json``.

    Returns
    -------
    T_cam_lidar : (4, 4) ndarray
    intrinsics : CameraIntrinsics
        K of the result (the tool adjusts fx and fy) with its distortion (k1, k2, p1, p2; k3 = 0).
    """
    pair = road_pair(dataset) if pair is None else pair
    doc = _open(dataset).json("manual_calibration_result.json")
    try:
        T = np.asarray(doc["T_cam_lidar"], float)
        K = np.asarray(doc["K"], float)
        d = [float(x) for x in doc["distortion_k1_k2_p1_p2"]]
    except (KeyError, TypeError, ValueError) as exc:
        raise FusionError(f"manual_calibration_result.json: expected T_cam_lidar, K, distortion_k1_k2_p1_p2 "
                          f"({exc!r})") from exc
    if T.shape != (4, 4) or K.shape != (3, 3) or len(d) != 4:
        raise FusionError(f"manual_calibration_result.json: shapes {T.shape}, {K.shape}, {len(d)} "
                          "(expected 4 x 4, 3 x 3, 4)")
    intr = CameraIntrinsics(pair.intrinsics.width, pair.intrinsics.height, float(K[0, 0]), float(K[1, 1]),
                            float(K[0, 2]), float(K[1, 2]), (*d, 0.0))
    return T, intr


def lidar_depth_edges(points, jump_m: float = EDGE_JUMP_M, max_gap_deg: float = 1.0) -> np.ndarray:
    """Indices of the returns on the near side of a range discontinuity along their ring (beyond the thesis).

    The road scan carries no ring index; the rings are recovered from the elevation angles (sorted, split where
    consecutive elevations differ by more than 0.1 deg). Within a ring, sorted by azimuth, a return is an edge
    when an azimuth neighbour (closer than ``max_gap_deg``) is more than ``jump_m`` farther away.

    Parameters
    ----------
    points : (N, 3) array_like
        LiDAR returns, m.
    jump_m : float
        Range jump, m.
    max_gap_deg : float
        Largest azimuth gap to a neighbour, deg.

    Returns
    -------
    ndarray of int
    """
    P = np.asarray(points, float)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) < 10:
        raise FusionError(f"points must be N x 3 with N >= 10, got shape {P.shape}")
    rng = np.linalg.norm(P, axis=1)
    el = np.degrees(np.arctan2(P[:, 2], np.hypot(P[:, 0], P[:, 1])))
    az = np.degrees(np.arctan2(P[:, 1], P[:, 0]))
    o = np.argsort(el)
    ring = np.empty(len(P), int)
    ring[o] = np.concatenate([[0], np.cumsum(np.diff(el[o]) > 0.1)])
    key = np.lexsort((az, ring))
    r, a, g = rng[key], az[key], ring[key]
    same = (g[1:] == g[:-1]) & (np.abs(a[1:] - a[:-1]) < max_gap_deg)
    left_far = np.zeros(len(P), bool)
    right_far = np.zeros(len(P), bool)
    right_far[:-1] = same & (r[1:] - r[:-1] > jump_m)     # the next return is farther
    left_far[1:] = same & (r[:-1] - r[1:] > jump_m)       # the previous return is farther
    return np.sort(key[left_far | right_far])


def lane_correlation(pair: RoadPair, T, intr: CameraIntrinsics, ground=None) -> float:
    """Pearson correlation of LiDAR intensity and image grey level over the road returns (bilinear sampling).

    Beyond the thesis: a check of the projection of Sec. F.3 (Eqs. F.1-F.5) on real data.

    Parameters
    ----------
    pair : RoadPair
        The data.
    T : (4, 4) array_like
        ``{}^C T_L``.
    intr : CameraIntrinsics
        The camera.
    ground : array of int, optional
        Road-return indices (default: the largest near-horizontal plane).

    Returns
    -------
    float
    """
    ground = _ground(pair.points) if ground is None else ground
    grey = cv2.cvtColor(pair.image, cv2.COLOR_BGR2GRAY).astype(np.float32)
    fused = colorize(pair.points[ground], pair.image, intr, np.asarray(T, float))
    if fused.index.size < 50:
        return float("nan")
    uv = fused.uv.astype(np.float32)
    g = cv2.remap(grey, uv[:, 0:1], uv[:, 1:2], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()
    return float(np.corrcoef(pair.intensity[ground][fused.index], g)[0, 1])


def _edge_distance(image) -> np.ndarray:
    grey = cv2.GaussianBlur(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), (5, 5), 1.2)
    edges = cv2.Canny(grey, 50, 150)
    return cv2.distanceTransform((edges == 0).astype(np.uint8), cv2.DIST_L2, 5)


def edge_alignment(pair: RoadPair, T, intr: CameraIntrinsics, edges=None, sigma_px: float = EDGE_SIGMA_PX,
                   edge_distance=None) -> float:
    """Mean ``exp(-d / sigma_px)`` over the LiDAR depth edges that land in the image (beyond the thesis).

    ``d`` is the distance (px) from the projected edge return to the nearest Canny edge of the image: 1 when
    every depth edge lies on an image edge, about ``sigma / (sigma + mean spacing of image edges)`` for a random
    projection.

    Parameters
    ----------
    pair : RoadPair
        The data.
    T : (4, 4) array_like
        ``{}^C T_L``.
    intr : CameraIntrinsics
        The camera.
    edges : array of int, optional
        Depth-edge indices (default :func:`lidar_depth_edges`).
    sigma_px : float
        Length scale, px.
    edge_distance : (H, W) ndarray, optional
        Distance (px) of every pixel to the nearest image edge (default: computed from ``pair.image``; pass it to
        score many calibrations of one image).

    Returns
    -------
    float
    """
    if not (np.isfinite(sigma_px) and sigma_px > 0):
        raise FusionError(f"sigma_px must be positive, got {sigma_px!r}")
    edges = lidar_depth_edges(pair.points) if edges is None else edges
    dist = _edge_distance(pair.image) if edge_distance is None else edge_distance
    fused = colorize(pair.points[edges], pair.image, intr, np.asarray(T, float))
    if fused.index.size < 20:
        return float("nan")
    uv = fused.uv.astype(np.float32)
    d = cv2.remap(dist, uv[:, 0:1], uv[:, 1:2], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()
    return float(np.mean(np.exp(-d / sigma_px)))


def _rotated(T, angles_deg):
    Tp = np.asarray(T, float).copy()
    Tp[:3, :3] = Rotation.from_euler("xyz", angles_deg, degrees=True).as_matrix() @ Tp[:3, :3]
    return Tp


def workbook_estimate(pair: RoadPair | None = None, T_init=None, intr: CameraIntrinsics | None = None):
    """The workbook's own rotation estimate from the road scene: the lane correlation maximised (beyond the thesis).

    Nelder-Mead over the three rotation angles about the camera axes (x right, y down, z optical), started from
    ``T_init`` (default: the initial values shipped with the data), translation and intrinsics kept. The lane
    correlation is the objective; :func:`edge_alignment` is not used, so it can test the result.

    Parameters
    ----------
    pair : RoadPair, optional
        The data (default :func:`road_pair`).
    T_init : (4, 4) array_like, optional
        Start (default ``pair.T_cam_lidar``).
    intr : CameraIntrinsics, optional
        Camera (default ``pair.intrinsics``).

    Returns
    -------
    T_cam_lidar : (4, 4) ndarray
    angles_deg : ndarray (3,)
        The rotation applied to ``T_init`` about the camera's x, y, z axes.
    """
    from scipy.optimize import minimize

    pair = road_pair() if pair is None else pair
    T0 = pair.T_cam_lidar if T_init is None else np.asarray(T_init, float)
    intr = pair.intrinsics if intr is None else intr
    ground = _ground(pair.points)
    sol = minimize(lambda a: -lane_correlation(pair, _rotated(T0, a), intr, ground), np.zeros(3),
                   method="Nelder-Mead", options=dict(initial_simplex=np.vstack([np.zeros(3), 0.5 * np.eye(3)]),
                                                      xatol=0.01, fatol=1e-5, maxiter=400))
    return _rotated(T0, sol.x), np.asarray(sol.x, float)


def road_calibrations(pair: RoadPair | None = None, *, with_estimate: bool = True) -> dict:
    """The road pair's calibrations: upstream's initial values, upstream's manual result, the workbook's estimate.

    Beyond the thesis (calibrations for the fusion of Sec. F.3 on real sensors).

    Parameters
    ----------
    pair : RoadPair, optional
        The data (default :func:`road_pair`).
    with_estimate : bool
        Include :func:`workbook_estimate`.

    Returns
    -------
    dict
        Name -> ``(T_cam_lidar, intrinsics)``.
    """
    pair = road_pair() if pair is None else pair
    out = {"initial values (shipped JSON)": (pair.T_cam_lidar, pair.intrinsics),
           "manual result (upstream README)": manual_result(pair)}
    if with_estimate:
        out["workbook estimate (lane correlation)"] = (workbook_estimate(pair)[0], pair.intrinsics)
    return out


def road_calibration_scores(pair: RoadPair | None = None, calibrations: dict | None = None,
                            angles_deg=(-0.5, 0.5)):
    """Both measures for every calibration of the road pair, and for each turned about the camera axes.

    Beyond the thesis (the projection of Sec. F.3 scored on real data).

    Parameters
    ----------
    pair : RoadPair, optional
        The data (default :func:`road_pair`).
    calibrations : dict, optional
        Name -> ``(T, intrinsics)`` (default :func:`road_calibrations`).
    angles_deg : sequence of float
        Turns tried about each camera axis (x right, y down, z optical), deg.

    Returns
    -------
    pandas.DataFrame
        ``calibration, perturbation ("none", "rot_x", ...), amount, lane_correlation, edge_alignment``; the
        rotation of each calibration relative to the initial values in ``attrs["angle_to_initial_deg"]``.
    """
    pair = road_pair() if pair is None else pair
    cals = road_calibrations(pair) if calibrations is None else calibrations
    ground = _ground(pair.points)
    edges = lidar_depth_edges(pair.points)
    dist = _edge_distance(pair.image)
    rows = []
    for name, (T, intr) in cals.items():
        trials = [("none", 0.0, T)]
        for k, axis in enumerate("xyz"):
            for a in angles_deg:
                ang = np.zeros(3)
                ang[k] = a
                trials.append((f"rot_{axis}", float(a), _rotated(T, ang)))
        for pert, amount, Tp in trials:
            rows.append(dict(calibration=name, perturbation=pert, amount=amount,
                             lane_correlation=lane_correlation(pair, Tp, intr, ground),
                             edge_alignment=edge_alignment(pair, Tp, intr, edges, edge_distance=dist)))
    df = pd.DataFrame(rows)
    T0 = pair.T_cam_lidar
    df.attrs["angle_to_initial_deg"] = {
        name: float(np.degrees(Rotation.from_matrix(T[:3, :3] @ T0[:3, :3].T).magnitude())) for name, (T, _) in
        cals.items()}
    df.attrs["n_edges"] = int(len(edges))
    return df
