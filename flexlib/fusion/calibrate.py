"""Single-shot camera-LiDAR extrinsic calibration of Paper F (Secs. F.2.1-F.2.3, Eqs. F.6-F.12)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import CameraIntrinsics, check_image, project_points, reprojection_error
from .geometry import FusionError, compose, transform_points
from .image_target import ImageCircles, camera_target_pose, detect_circles_image
from .lidar import CloudCircles, LidarScan, LidarSpec, detect_circles_cloud, lidar_target_pose
from .target import CircleTarget

__all__ = ["CalibrationReport", "calibrate", "as_scan"]


@dataclass(frozen=True)
class CalibrationReport:
    """What the calibration found; ``reprojection_error_px`` is Eq. (F.12) against the refined image centres."""

    reprojection_error_px: float
    reprojection_error_hough_px: float   # Eq. (F.12) against the raw circle-Hough centres (thesis detector)
    T_cam_target: np.ndarray             # {}^C T_B (solvePnP)
    T_lidar_target: np.ndarray           # {}^L T_B (SVD rigid fit)
    image_centres_px: np.ndarray         # (4, 2)
    reprojected_px: np.ndarray           # (4, 2) LiDAR centres projected with {}^C T_L
    lidar_centres: np.ndarray            # (4, 3) in {L}
    image: ImageCircles
    cloud: CloudCircles


def as_scan(cloud, spec: LidarSpec | None = None) -> LidarScan:
    """A :class:`LidarScan` from a scan, an N x 3 array (ring/column recovered with ``spec``), or a path."""
    from pathlib import Path

    from .lidar import read_scan

    if isinstance(cloud, LidarScan):
        return cloud
    if isinstance(cloud, (str, Path)):
        return read_scan(Path(cloud), spec)
    if hasattr(cloud, "point"):                    # an open3d.t PointCloud
        get = lambda k: cloud.point[k].numpy().ravel() if k in cloud.point else None  # noqa: E731
        return LidarScan.from_arrays(cloud.point.positions.numpy(), get("ring"), get("column"),
                                     get("intensity"), spec=spec)
    if hasattr(cloud, "points"):                   # a legacy open3d PointCloud
        return LidarScan.from_arrays(np.asarray(cloud.points), spec=spec)
    return LidarScan.from_arrays(cloud, spec=spec)


def calibrate(image, cloud, intrinsics: CameraIntrinsics, target: CircleTarget = CircleTarget(), *,
              lidar_spec: LidarSpec | None = None, refine: bool = True, seed: int = 0, **lidar_options):
    """Pose ``{}^C T_L`` of the LiDAR in the camera frame from one image and one scan of the target.

    Camera side (Sec. F.2.1): circle Hough transform and solvePnP give ``{}^C T_B``. LiDAR side (Sec. F.2.2):
    RANSAC plane, range-discontinuity edges, known-radius circles, SVD rigid fit (Eqs. F.6-F.10) give
    ``{}^L T_B``. Composition, Eq. (F.11): ``{}^C T_L = {}^C T_B ({}^L T_B)^{-1}``. The LiDAR circle centres are
    then projected with ``{}^C T_L`` and compared with the image centres, Eq. (F.12).

    Parameters
    ----------
    image : (H, W[, 3]) array, BGR as OpenCV reads it; its size must match ``intrinsics``
    cloud : LidarScan, N x 3 array, open3d point cloud, or path to a PCD/PLY
    intrinsics : CameraIntrinsics
    target : CircleTarget
    lidar_spec : LidarSpec, optional, to recover ring/column of a bare N x 3 cloud
    refine : bool, sub-pixel refinement of the Hough centres

    Returns
    -------
    T_cam_lidar : (4, 4) ndarray
    report : CalibrationReport (``report.reprojection_error_px``)
    """
    check_image(image, intrinsics)
    scan = as_scan(cloud, lidar_spec)
    circ_img = detect_circles_image(image, intrinsics, target, refine=refine)
    T_cb, _ = camera_target_pose(circ_img.centres, intrinsics, target)
    circ_cld = detect_circles_cloud(scan, target, seed=seed, **lidar_options)
    T_lb = lidar_target_pose(circ_cld, target)
    T_cl = compose(T_cb, T_lb)                                           # Eq. (F.11)
    pc = transform_points(T_cl, circ_cld.centres)
    if np.any(pc[:, 2] <= 0):
        raise FusionError("the LiDAR circle centres land behind the camera: the calibration is inconsistent")
    uv = project_points(pc, intrinsics)
    rep = CalibrationReport(reprojection_error(uv, circ_img.centres),
                            reprojection_error(uv, circ_img.centres_hough),
                            T_cb, T_lb, circ_img.centres, uv, circ_cld.centres, circ_img, circ_cld)
    return T_cl, rep
