"""Camera-LiDAR calibration and fusion for bollard pose estimation -- Paper F (Eqs. F.1-F.12).

Pipeline: :func:`calibrate` (``method="thesis"``: (image circles + solvePnP, cloud circles + SVD rigid fit, composition F.11,
reprojection error F.12; default ``method="joint"``: the joint estimator of :mod:`.joint`, beyond the thesis;
:func:`calibrate_multi` for several poses) -> :func:`colorize` (fusion, Sec. F.3) -> a :class:`Segmenter` selects the bollard
(Sec. F.3.1) -> :func:`bollard_position` (Sec. F.3.2).
"""
from . import real  # real public recordings (``fl.fusion.real``), beyond the thesis
from .bollard import BollardEstimate, HorizontalPlane, bollard_position, horizontal_planes
from .calibrate import CalibrationReport, MultiReport, as_scan, calibrate, calibrate_multi
from .camera import CameraIntrinsics, check_image, project_points, reprojection_error
from .fuse import FusedCloud, colorize, select_in_box, select_in_mask
from .holes_image import ImageHoles, detect_holes_image
from .holes_board import detect_holes_board_first
from .plane import PlaneFit, fit_plane_ransac, plane_threshold
from .plots import save_panels
from .geometry import (FusionError, compose, invert_transform, make_transform, pose_error, rigid_transform_svd,
                       rotation_angle_deg, transform_points)
from .image_target import ImageCircles, camera_target_pose, detect_circles_image
from .lidar import (CloudCircles, LidarScan, LidarSpec, TargetPlane, detect_circles_cloud, edge_points,
                    find_circles_2d, find_target_plane, fit_circle_fixed_radius, lidar_target_pose, read_scan,
                    write_scan)
from .segment import ColourSegmenter, Detection, MaskRCNNSegmenter, Segmenter
from .target import CircleTarget, pattern_residual, sort_anticlockwise

__all__ = [
    "BollardEstimate", "HorizontalPlane", "bollard_position", "horizontal_planes",
    "CalibrationReport", "MultiReport", "as_scan", "calibrate", "calibrate_multi",
    "ImageHoles", "detect_holes_image", "detect_holes_board_first", "PlaneFit", "fit_plane_ransac", "plane_threshold", "save_panels",
    "CameraIntrinsics", "check_image", "project_points", "reprojection_error",
    "FusedCloud", "colorize", "select_in_box", "select_in_mask",
    "FusionError", "compose", "invert_transform", "make_transform", "pose_error", "rigid_transform_svd",
    "rotation_angle_deg", "transform_points",
    "ImageCircles", "camera_target_pose", "detect_circles_image",
    "CloudCircles", "LidarScan", "LidarSpec", "TargetPlane", "detect_circles_cloud", "edge_points",
    "find_circles_2d", "find_target_plane", "fit_circle_fixed_radius", "lidar_target_pose", "read_scan", "write_scan",
    "ColourSegmenter", "Detection", "MaskRCNNSegmenter", "Segmenter",
    "CircleTarget", "pattern_residual", "sort_anticlockwise",
]
