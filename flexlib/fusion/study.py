"""The accuracy study of the calibration (beyond the thesis): one case function per shot / pose set for the
shared sweep runner :func:`flexlib.sweep.run_sweep`, on the recorded ``F_study_joint`` scenes."""
from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

import flexlib as fl

from ._validate import FusionError
from .calibrate import RELIABLE_R_DEG, RELIABLE_T_M, _observe, calibrate, calibrate_multi
from .camera import CameraIntrinsics
from .geometry import make_transform, pose_error
from .joint import _Problem
from .scan import LidarScan
from .target import CircleTarget

__all__ = ["study_scene", "single_shot_case", "multi_pose_case", "mahalanobis2", "information_bound",
           "MULTI_POSE_GROUPS"]

#: scenes with the same rig, lens and LiDAR (64 beams, 1 cm noise): usable together as multi-pose sets
MULTI_POSE_GROUPS = ("yaw", "tilt", "distance")


@lru_cache(maxsize=2)
def _dataset():
    ds = fl.datasets.load("F_study_joint")
    return ds, ds.npz("scans.npz")


def study_scene(case: str):
    """One recorded study scene of ``F_study_joint`` (beyond the thesis).

    Parameters
    ----------
    case : str
        Case name (``"j00"`` ...).

    Returns
    -------
    tuple
        ``(image, scan, intrinsics, target, lidar_spec, truth_row)``.
    """
    ds, scans = _dataset()
    rows = {c["case"]: c for c in ds.truth["cases"]}
    if case not in rows:
        raise FusionError(f"case must be one of {sorted(rows)}, got {case!r}")
    c = rows[case]
    cam = ds.meta["camera"]
    intr = CameraIntrinsics(cam["width_px"], cam["height_px"], cam["fx_px"], cam["fy_px"], cam["cx_px"],
                            cam["cy_px"], tuple(c["dist"]))
    tgt = ds.truth["target"]
    target = CircleTarget(width=tgt["width"], height=tgt["height"], hole_radius=tgt["hole_radius"],
                          hole_centres=[tuple(x) for x in tgt["hole_centres"]], thickness=c["thickness"])
    spec = replace(fl.lab.ouster_os1_64(2048, n_beams=c["beams"], range_noise_m=c["noise"]),
                   beam_divergence_rad=c["divergence"])
    scan = LidarScan.from_npz(scans, case + "_", source=str(ds.path / "scans.npz"), directions=spec.directions(),
                              range_unit_m=1e-4, n_beams=c["beams"], n_columns=2048, range_noise_m=c["noise"])
    return ds.image(c["image"]), scan, intr, target, spec, c


def mahalanobis2(T_est, T_true, covariance) -> float:
    """Squared Mahalanobis distance of an extrinsic's error under its reported covariance (beyond the thesis).

    The error is ``(w, dt)`` with ``R_est = exp([w]x) R_true`` (rotation vector about the {C} axes) and
    ``dt = t_est - t_true``, the parametrisation of the joint fit's covariance.

    Parameters
    ----------
    T_est, T_true : (4, 4) array_like
        Estimated and true ``{}^C T_L``.
    covariance : (6, 6) array_like
        The reported covariance (rad, m).

    Returns
    -------
    float
        ``e C^-1 e``: chi-square with 6 degrees of freedom (mean 6) when the covariance is honest.
    """
    T_est, T_true, C = (np.asarray(a, float) for a in (T_est, T_true, covariance))
    if C.shape != (6, 6) or not np.all(np.isfinite(C)):
        raise FusionError(f"covariance must be a finite 6 x 6 matrix, got shape {C.shape}")
    w = Rotation.from_matrix(T_est[:3, :3] @ T_true[:3, :3].T).as_rotvec()
    e = np.r_[w, T_est[:3, 3] - T_true[:3, 3]]
    return float(e @ np.linalg.solve(C, e))


def information_bound(case: str, seed: int = 0) -> dict:
    """What one study shot can tell at best: the Cramer-Rao bound of the extrinsic (beyond the thesis).

    The joint problem's Jacobian is taken at the *true* extrinsic and board pose, with every residual group
    at its stated sigma (no variance components, no robust weights, no chi-square scaling), so the inverse of
    ``J^T J`` is the smallest covariance any unbiased estimator can reach from this shot's measurements under
    that noise model. A shot whose bound's 3 sigma exceeds 10 mm or 0.3 deg cannot give a reliable single-shot
    result whatever the estimator.

    Parameters
    ----------
    case : str
        Scene name.
    seed : int
        Seed of the detection's random draws.

    Returns
    -------
    dict
        ``bound_sigma_t_mm``, ``bound_sigma_r_deg`` (1-sigma, root of the trace as in the report) and
        ``bound_ok`` (3 sigma within 10 mm and 0.3 deg).
    """
    image, scan, intr, target, spec, c = study_scene(case)
    o = _observe(image, scan, intr, target, spec, seed)
    pb = _Problem([o], target, intr, np.asarray(c["T_cam_lidar"], float), [np.asarray(c["T_lidar_target"], float)])
    J = pb.jacobian(np.zeros(pb.n)).toarray()
    C = np.linalg.inv(J.T @ J)[:6, :6]
    st, sr = float(np.sqrt(np.trace(C[3:, 3:]))), float(np.degrees(np.sqrt(np.trace(C[:3, :3]))))
    return dict(bound_sigma_t_mm=st * 1000, bound_sigma_r_deg=sr,
                bound_ok=bool(3 * st <= RELIABLE_T_M and 3 * sr <= RELIABLE_R_DEG))


def single_shot_case(case: str, method: str) -> dict:
    """Calibrate one study scene with ``method`` and compare with the truth (a sweep case; beyond the thesis).

    Parameters
    ----------
    case : str
        Scene name.
    method : {"thesis", "joint"}
        Estimator of :func:`flexlib.fusion.calibrate`.

    Returns
    -------
    dict
        ``calibrated`` (a pose came back), ``reliable`` (not flagged), ``dt_mm``, ``dr_deg`` (error against the
        truth), ``sigma_t_mm``, ``sigma_r_deg``, ``reproj_px``, ``board_in_mask``, ``hole_rays_in_holes``,
        ``mahalanobis2`` (the error normalised by the reported covariance; chi-square with 6 degrees of freedom
        when the covariance is honest; NaN for the thesis method), ``why``.
    """
    image, scan, intr, target, spec, c = study_scene(case)
    out = dict(calibrated=False, reliable=False, dt_mm=np.nan, dr_deg=np.nan, sigma_t_mm=np.nan,
               sigma_r_deg=np.nan, reproj_px=np.nan, board_in_mask=np.nan, hole_rays_in_holes=np.nan,
               mahalanobis2=np.nan, why="")
    try:
        T, rep = calibrate(image, scan, intr, target, lidar_spec=spec, method=method)
    except FusionError as exc:
        out["why"] = str(exc)[:160]
        return out
    dt, dr = pose_error(T, c["T_cam_lidar"])
    if rep.covariance is not None:
        out["mahalanobis2"] = mahalanobis2(T, c["T_cam_lidar"], rep.covariance)
    out.update(calibrated=True, reliable=bool(rep.reliable), dt_mm=dt * 1000, dr_deg=dr,
               sigma_t_mm=rep.translation_sigma_m * 1000, sigma_r_deg=rep.rotation_sigma_deg,
               reproj_px=rep.reprojection_error_px, board_in_mask=rep.quality.get("board_in_mask", np.nan),
               hole_rays_in_holes=rep.quality.get("hole_rays_in_holes", np.nan), why="; ".join(rep.reasons)[:160])
    return out


def multi_pose_case(cases: list, method: str = "joint") -> dict:
    """Calibrate from several study scenes of one rig (a sweep case; beyond the thesis).

    ``method="joint"``: :func:`flexlib.fusion.calibrate_multi`. ``method="thesis"``: the thesis's single-shot
    extrinsics averaged (rotation by the chordal mean, translation by the mean) -- what a user of the thesis's
    method would do with several shots.

    Parameters
    ----------
    cases : list of str
        Scene names (same rig, lens and LiDAR).
    method : {"joint", "thesis"}
        Estimator.

    Returns
    -------
    dict
        ``n_poses``, ``n_used``, ``dt_mm``, ``dr_deg``, ``sigma_t_mm``, ``sigma_r_deg``, ``reliable``,
        ``lopo_max_px``.
    """
    scenes = [study_scene(k) for k in cases]
    intr, target, spec, truth = scenes[0][2], scenes[0][3], scenes[0][4], scenes[0][5]["T_cam_lidar"]
    out = dict(n_poses=len(cases), n_used=0, dt_mm=np.nan, dr_deg=np.nan, sigma_t_mm=np.nan, sigma_r_deg=np.nan,
               reliable=False, lopo_max_px=np.nan)
    if method == "joint":
        T, rep = calibrate_multi([s[0] for s in scenes], [s[1] for s in scenes], intr, target, lidar_spec=spec)
        out.update(n_used=len(rep.used), sigma_t_mm=rep.translation_sigma_m * 1000,
                   sigma_r_deg=rep.rotation_sigma_deg, reliable=bool(rep.reliable),
                   lopo_max_px=max(rep.lopo_residual_px.values()) if rep.lopo_residual_px else np.nan)
    else:
        Ts = []
        for s in scenes:
            try:
                Ts.append(calibrate(s[0], s[1], intr, target, lidar_spec=spec, method="thesis")[0])
            except FusionError:
                pass
        if not Ts:
            return out
        M = sum(t[:3, :3] for t in Ts)
        U, _, Vt = np.linalg.svd(M)
        R = U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt
        T = make_transform(R, np.mean([t[:3, 3] for t in Ts], axis=0))
        out.update(n_used=len(Ts), reliable=True)
    dt, dr = pose_error(T, truth)
    out.update(dt_mm=dt * 1000, dr_deg=dr)
    return out
