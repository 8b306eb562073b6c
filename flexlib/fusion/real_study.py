"""Tables over the real data (beyond the thesis): every board of the factory scans, the same numbers on the ray-cast
study scenes beside them (Sec. F.2.2), and whether the road pair's projection is right (Sec. F.3).
"""
from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation
from scipy.stats import spearmanr

from flexlib.config import data_dir

from ._validate import FusionError
from .fuse import colorize
from .geometry import transform_points
from .plane import fit_plane_ransac
from .real_boards import board_returns, board_summary, detect_factory_boards, hole_table, pair_table, ring_bias
from .real_data import FACTORY_BOARD, SENSORSCALIB_DATASET, RoadPair, factory_scans, road_pair
from .study import study_scene

__all__ = ["FACTORY_BOARD_SPLIT_AZIMUTH_DEG", "REAL_STUDY_CASES", "factory_board_table", "factory_ring_table",
           "factory_hole_table", "study_board_table", "compare_with_study", "road_projection_check",
           "road_alignment_scores"]

# ----------------------------------------------------------------------------------------------------------------
# tables over the dataset, and the same numbers on the ray-cast study scenes
# ----------------------------------------------------------------------------------------------------------------
#: Azimuth (deg) between the two boards of the factory scans: the left board (about 6.0 m) lies above it.
FACTORY_BOARD_SPLIT_AZIMUTH_DEG = -21.5

_CACHE: dict = {}


def _factory_results(dataset, scans):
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
    fit = fit_plane_ransac(points, 0.10, seed=0)
    if abs(fit.normal[2]) < np.cos(np.radians(10)):
        raise FusionError("the largest plane of the road scan is not horizontal in the LiDAR frame: no ground found")
    return fit.inliers


def _lane_correlation(pair: RoadPair, T, intr, ground) -> float:
    """Pearson correlation of LiDAR intensity and image grey level over the ground returns in the image."""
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

