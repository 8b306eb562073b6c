"""Camera-LiDAR data fusion (Sec. F.3): transform, drop points behind the camera, project, keep points inside
the image, colour them from the pixels (Figs. F.9a, b)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import CameraIntrinsics, check_image, project_points
from .geometry import FusionError

__all__ = ["FusedCloud", "colorize", "select_in_box", "select_in_mask"]


@dataclass(frozen=True)
class FusedCloud:
    """Points of a scan that see the image: indices into the scan, camera-frame xyz, pixels and RGB (0-1)."""

    index: np.ndarray
    points_cam: np.ndarray
    uv: np.ndarray
    rgb: np.ndarray

    def __len__(self) -> int:
        return self.index.size


def colorize(points_lidar, image, intr: CameraIntrinsics, T_cam_lidar, *, min_depth: float = 0.05) -> FusedCloud:
    """Colour a LiDAR cloud from a camera image with the extrinsic ``{}^C T_L`` (Sec. F.3, Eqs. F.1, F.5).

    Points are transformed into {C}; those with ``Z <= min_depth`` are dropped, because a point and its mirror
    through the camera centre (``-X``) project to the same pixel and would be coloured falsely. Points whose
    normalised coordinates fall outside the field of view are dropped before the distortion polynomial is
    applied (it folds far-off points back into the image); the rest are projected, kept when inside the
    image, and take the RGB of their nearest pixel.

    Parameters
    ----------
    points_lidar : (N, 3) array in {L}
    image : (H, W, 3) BGR uint8 image (OpenCV order); size must match ``intr``
    intr : CameraIntrinsics
    T_cam_lidar : (4, 4) transform of {L} in {C}
    """
    img = check_image(image, intr)
    P = np.asarray(points_lidar, float)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] == 0:
        raise FusionError(f"points_lidar must be a non-empty N x 3 array, got shape {P.shape}")
    T = np.asarray(T_cam_lidar, float)
    if T.shape != (4, 4):
        raise FusionError(f"T_cam_lidar must be 4 x 4, got shape {T.shape}")
    pc = P @ T[:3, :3].T + T[:3, 3]
    idx = np.nonzero(np.isfinite(pc).all(axis=1) & (pc[:, 2] > min_depth))[0]
    pc = pc[idx]
    xmin, xmax, ymin, ymax = intr.fov_limits()
    x, y = pc[:, 0] / pc[:, 2], pc[:, 1] / pc[:, 2]
    keep = (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)
    idx, pc = idx[keep], pc[keep]
    uv = project_points(pc, intr)
    ui, vi = np.rint(uv[:, 0]).astype(np.int64), np.rint(uv[:, 1]).astype(np.int64)
    inside = (ui >= 0) & (ui < intr.width) & (vi >= 0) & (vi < intr.height)
    idx, pc, uv, ui, vi = idx[inside], pc[inside], uv[inside], ui[inside], vi[inside]
    px = img[vi, ui]
    if img.ndim == 2:
        rgb = np.repeat(px[:, None], 3, axis=1)
    else:
        rgb = px[:, [2, 1, 0]] if img.shape[2] >= 3 else np.repeat(px[:, :1], 3, axis=1)
    scale = 255.0 if img.dtype == np.uint8 else float(np.iinfo(img.dtype).max) if img.dtype.kind == "u" else 1.0
    return FusedCloud(idx, pc, uv, rgb.astype(float) / scale)


def select_in_box(fused: FusedCloud, box) -> np.ndarray:
    """Boolean selection of fused points whose pixel lies in a box ``(u0, v0, u1, v1)`` (Sec. F.3.1)."""
    u0, v0, u1, v1 = [float(b) for b in box]
    if not (u1 > u0 and v1 > v0):
        raise FusionError(f"box must be (u0, v0, u1, v1) with u1 > u0 and v1 > v0, got {box!r}")
    u, v = fused.uv[:, 0], fused.uv[:, 1]
    return (u >= u0) & (u <= u1) & (v >= v0) & (v <= v1)


def select_in_mask(fused: FusedCloud, mask) -> np.ndarray:
    """Boolean selection of fused points whose pixel is set in an H x W boolean mask."""
    m = np.asarray(mask, bool)
    ui = np.clip(np.rint(fused.uv[:, 0]).astype(int), 0, m.shape[1] - 1)
    vi = np.clip(np.rint(fused.uv[:, 1]).astype(int), 0, m.shape[0] - 1)
    return m[vi, ui]
