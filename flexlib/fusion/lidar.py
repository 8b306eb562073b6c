"""LiDAR side of the calibration (Sec. F.2.2): scan container, RANSAC target plane, range-discontinuity edges,
circle detection with known radius in the target plane, and the target pose by the SVD rigid fit (F.6-F.10).

LiDAR frame {L} as on an Ouster OS1: x forward, y left, z up. A scan point carries its beam ``ring`` (0 = the
highest beam) and its azimuth ``column``; column ``j`` looks at azimuth ``pi - 2 pi j / n_columns``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path

import numpy as np

from .geometry import FusionError, make_transform, rigid_transform_svd
from .target import CircleTarget, pattern_residual, sort_anticlockwise

__all__ = ["LidarSpec", "LidarScan", "read_scan", "write_scan", "TargetPlane", "find_target_plane",
           "edge_points", "fit_circle_fixed_radius", "find_circles_2d", "detect_circles_cloud", "CloudCircles",
           "lidar_target_pose"]


@dataclass(frozen=True)
class LidarSpec:
    """A spinning multi-beam LiDAR with uniformly spaced beams (Ouster OS1-like), SI units and degrees."""

    n_beams: int = 64
    n_columns: int = 2048
    fov_up_deg: float = 16.6
    fov_down_deg: float = -16.6
    range_noise_m: float = 0.01       # 1-sigma range noise
    min_range_m: float = 0.3
    max_range_m: float = 120.0

    def __post_init__(self):
        if not (isinstance(self.n_beams, (int, np.integer)) and 2 <= self.n_beams <= 256):
            raise FusionError(f"LidarSpec.n_beams must be an integer in [2, 256], got {self.n_beams!r}")
        if not (isinstance(self.n_columns, (int, np.integer)) and 64 <= self.n_columns <= 8192):
            raise FusionError(f"LidarSpec.n_columns must be an integer in [64, 8192], got {self.n_columns!r}")
        if not (-90 < self.fov_down_deg < self.fov_up_deg < 90):
            raise FusionError("LidarSpec: need -90 < fov_down_deg < fov_up_deg < 90 deg")
        if not (self.range_noise_m >= 0):
            raise FusionError(f"LidarSpec.range_noise_m must be >= 0, got {self.range_noise_m!r}")

    @property
    def elevations(self) -> np.ndarray:
        """Beam elevation angles (rad), ring 0 first (highest)."""
        return np.radians(np.linspace(self.fov_up_deg, self.fov_down_deg, self.n_beams))

    @property
    def azimuths(self) -> np.ndarray:
        """Column azimuth angles (rad)."""
        return np.pi - 2 * np.pi * np.arange(self.n_columns) / self.n_columns

    def directions(self) -> np.ndarray:
        """Unit ray directions, shape (n_beams, n_columns, 3)."""
        el = self.elevations[:, None]
        az = self.azimuths[None, :]
        return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el) + 0 * az], axis=-1)


@dataclass(frozen=True)
class LidarScan:
    """One LiDAR sweep: points (m, frame {L}) with ring, column and intensity per point."""

    xyz: np.ndarray
    ring: np.ndarray
    column: np.ndarray
    intensity: np.ndarray
    n_beams: int
    n_columns: int
    vertical_fov_deg: float = 33.2

    @staticmethod
    def from_arrays(xyz, ring=None, column=None, intensity=None, spec: LidarSpec | None = None,
                    source: str = "cloud") -> "LidarScan":
        """Validated scan; NaN and zero-range points (no return) are dropped, an empty cloud is an error.

        Without ``ring``/``column`` they are recovered from the point directions with ``spec`` (default: the
        OS1-64's beams, with the number of columns inferred from the azimuth spacing of the points).
        """
        column_count_known = spec is not None
        xyz = np.asarray(xyz, dtype=float)
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            raise FusionError(f"{source}: points must be an N x 3 array, got shape {xyz.shape}")
        if xyz.shape[0] == 0:
            raise FusionError(f"{source}: the cloud is empty")
        ok = np.all(np.isfinite(xyz), axis=1) & (np.linalg.norm(xyz, axis=1) > 0)
        if not ok.any():
            raise FusionError(f"{source}: all {xyz.shape[0]} points are NaN/inf or zero (no returns)")
        spec = spec or LidarSpec()
        if ring is None or column is None:
            r = np.linalg.norm(xyz[ok], axis=1)
            el = np.degrees(np.arcsin(xyz[ok, 2] / r))
            d_el = (spec.fov_up_deg - spec.fov_down_deg) / (spec.n_beams - 1)
            ring_ok = np.clip(np.rint((spec.fov_up_deg - el) / d_el), 0, spec.n_beams - 1).astype(int)
            az = np.arctan2(xyz[ok, 1], xyz[ok, 0])
            n_cols = spec.n_columns if column_count_known else _infer_columns(ring_ok, az, spec.n_columns)
            col_ok = np.mod(np.rint((np.pi - az) / (2 * np.pi) * n_cols), n_cols).astype(int)
            spec = LidarSpec(spec.n_beams, n_cols, spec.fov_up_deg, spec.fov_down_deg, spec.range_noise_m,
                             spec.min_range_m, spec.max_range_m)
        else:
            ring_ok = np.asarray(ring).astype(int).ravel()[ok]
            col_ok = np.asarray(column).astype(int).ravel()[ok]
        inten = np.zeros(int(ok.sum())) if intensity is None else np.asarray(intensity, float).ravel()[ok]
        n_beams = max(spec.n_beams, int(ring_ok.max()) + 1)
        n_cols = max(spec.n_columns, int(col_ok.max()) + 1)
        return LidarScan(xyz[ok], ring_ok, col_ok, inten, n_beams, n_cols, spec.fov_up_deg - spec.fov_down_deg)

    def __len__(self) -> int:
        return self.xyz.shape[0]

    def range_image(self) -> tuple[np.ndarray, np.ndarray]:
        """(range image with NaN where there is no return, index image with -1), shape (n_beams, n_columns)."""
        R = np.full((self.n_beams, self.n_columns), np.nan)
        idx = np.full((self.n_beams, self.n_columns), -1, dtype=np.int64)
        R[self.ring, self.column] = np.linalg.norm(self.xyz, axis=1)
        idx[self.ring, self.column] = np.arange(len(self))
        return R, idx

    def subset(self, keep) -> "LidarScan":
        keep = np.asarray(keep)
        return LidarScan(self.xyz[keep], self.ring[keep], self.column[keep], self.intensity[keep],
                         self.n_beams, self.n_columns, self.vertical_fov_deg)


def _infer_columns(ring, az, default: int) -> int:
    """Columns per revolution from the median azimuth step between neighbouring points of the same ring."""
    steps = []
    for r in np.unique(ring):
        a = np.sort(az[ring == r])
        if a.size > 10:
            d = np.diff(a)
            steps.append(d[d > 1e-6])
    if not steps:
        return default
    step = float(np.median(np.concatenate(steps)))
    n = int(np.rint(2 * np.pi / step))
    return n if 64 <= n <= 8192 else default


def write_scan(path: Path, scan: LidarScan) -> Path:
    """Write a scan as a binary-compressed PCD with fields x y z intensity ring column (Open3D)."""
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
    """Read a PCD/PLY scan written by :func:`write_scan` (ring/column recovered from ``spec`` if absent)."""
    import open3d as o3d

    path = Path(path)
    if not path.is_file():
        raise FusionError(f"{path}: point-cloud file missing")
    pc = o3d.t.io.read_point_cloud(str(path))
    if "positions" not in pc.point or pc.point.positions.shape[0] == 0:
        raise FusionError(f"{path}: no points could be read (empty or corrupted point cloud)")
    get = lambda k: pc.point[k].numpy().ravel() if k in pc.point else None  # noqa: E731
    return LidarScan.from_arrays(pc.point.positions.numpy().astype(float), get("ring"), get("column"),
                                 get("intensity"), spec=spec, source=str(path))


# ----------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TargetPlane:
    """The target's plane in {L}: unit normal towards the sensor, a point, in-plane axes and its inliers."""

    normal: np.ndarray
    origin: np.ndarray        # board centre estimate (centre of the inliers' bounding rectangle)
    e_right: np.ndarray       # in-plane unit axis, right as seen from the sensor
    e_up: np.ndarray          # in-plane unit axis, up
    inliers: np.ndarray       # indices into the scan
    size: tuple               # (width, height) of the inliers' bounding rectangle, m
    rect_uv: np.ndarray       # 4 x 2 corners of that rectangle in (right, up) plane coordinates

    def to_plane(self, pts) -> np.ndarray:
        d = np.asarray(pts, float) - self.origin
        return np.column_stack([d @ self.e_right, d @ self.e_up])

    def from_plane(self, uv) -> np.ndarray:
        uv = np.asarray(uv, float).reshape(-1, 2)
        return self.origin + uv[:, :1] * self.e_right + uv[:, 1:] * self.e_up


def _plane_basis(normal, centroid):
    n = normal / np.linalg.norm(normal)
    if n @ centroid > 0:                  # normal towards the sensor
        n = -n
    up = np.array([0.0, 0.0, 1.0])
    right = np.cross(up, n)
    if np.linalg.norm(right) < 1e-6:      # plane facing up/down: fall back to x
        right = np.cross(np.array([1.0, 0.0, 0.0]), n)
    right /= np.linalg.norm(right)
    upv = np.cross(n, right)
    return n, right, upv


def find_target_plane(scan: LidarScan, target: CircleTarget = CircleTarget(), *, distance_threshold: float = 0.03,
                      max_planes: int = 5, size_tol: float = 0.2, seed: int = 0) -> TargetPlane:
    """RANSAC planes (Open3D ``segment_plane``) until one has the target's size (Sec. F.2.2, Fig. F.7a).

    Each plane's inliers are split into pieces connected on the scan grid, refitted by least squares, and
    their minimum-area rectangle (OpenCV) must lie between the hole pattern's extent and the board's
    width x height (relative ``size_tol``): the board can be cut by the LiDAR's vertical field of view.
    """
    import cv2
    import open3d as o3d
    from scipy import ndimage

    o3d.utility.random.seed(seed)
    remaining = np.arange(len(scan))
    seen = []
    for _ in range(max_planes):
        if remaining.size < 50:
            break
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scan.xyz[remaining]))
        _, inl = pc.segment_plane(distance_threshold, 3, 500)
        inl = np.asarray(inl, dtype=int)
        if inl.size < 50:
            break
        idx_all = remaining[inl]
        remaining = np.setdiff1d(remaining, idx_all)
        # split the inliers into pieces connected on the scan grid (ring x column, 8-neighbourhood): as good
        # as a Euclidean clustering for one scan and far cheaper
        grid = np.zeros((scan.n_beams, scan.n_columns), bool)
        grid[scan.ring[idx_all], scan.column[idx_all]] = True
        lab_img, n_lab = ndimage.label(grid, structure=np.ones((3, 3), bool))
        if n_lab == 0:
            continue
        labels = lab_img[scan.ring[idx_all], scan.column[idx_all]] - 1
        for lab in np.argsort(-np.bincount(labels[labels >= 0]))[:3]:
            idx = idx_all[labels == lab]
            if idx.size < 30:
                continue
            P = scan.xyz[idx]
            c = P.mean(axis=0)
            _, _, Vt = np.linalg.svd(P - c, full_matrices=False)
            n, right, up = _plane_basis(Vt[2], c)
            uv = np.column_stack([(P - c) @ right, (P - c) @ up])
            (rc, (rw, rh), ang) = cv2.minAreaRect(uv.astype(np.float32))
            dims = sorted((rw, rh), reverse=True)
            seen.append(f"{dims[0]:.2f} x {dims[1]:.2f} m ({idx.size} pts)")
            # the board may be cut by the LiDAR's vertical field of view, so accept anything between the
            # hole pattern's extent and the board's size (+ size_tol)
            big = sorted((target.width, target.height), reverse=True)
            small = sorted((target.spacing_x + 2 * target.hole_radius, target.spacing_y), reverse=True)
            if all(lo * (1 - size_tol) <= d <= hi * (1 + size_tol) for d, lo, hi in zip(dims, small, big)):
                box = cv2.boxPoints(((rc[0], rc[1]), (rw, rh), ang)).astype(float)
                origin = c + rc[0] * right + rc[1] * up
                return TargetPlane(n, origin, right, up, idx, (dims[0], dims[1]),
                                   box - np.asarray(rc, float))
    raise FusionError(f"no plane of the target's size {target.width} x {target.height} m found in the cloud "
                      f"({len(scan)} points); planes seen: {seen or 'none'}")


def edge_points(scan: LidarScan, *, jump: float = 0.1, half_step: bool = True):
    """Foreground points at range discontinuities along each beam ring (Sec. F.2.2, Fig. F.7b).

    A point is an edge when its azimuth neighbour in the same ring has no return or is farther by more than
    ``jump`` metres. With ``half_step`` the edge point is rotated by half an azimuth step towards the gap:
    the true edge lies anywhere between the last hit and the first miss, so this removes the mean bias.

    Returns
    -------
    idx : (M,) indices of the edge points in the scan
    pts : (M, 3) edge positions (shifted when ``half_step``)
    """
    R, idx_img = scan.range_image()
    left = np.roll(R, 1, axis=1)      # column j-1
    right = np.roll(R, -1, axis=1)    # column j+1
    valid = np.isfinite(R)
    gap_l = valid & (~np.isfinite(left) | (left - R > jump))
    gap_r = valid & (~np.isfinite(right) | (right - R > jump))
    sel = gap_l ^ gap_r               # isolated single points (both sides gaps) are dropped
    rr, cc = np.nonzero(sel)
    idx = idx_img[rr, cc]
    pts = scan.xyz[idx].copy()
    if half_step:
        dphi = np.pi / scan.n_columns                 # half of 2 pi / n_columns
        sgn = np.where(gap_l[rr, cc], 1.0, -1.0)      # towards column j-1 is +azimuth
        a = sgn * dphi
        ca, sa = np.cos(a), np.sin(a)
        x, y = pts[:, 0].copy(), pts[:, 1].copy()
        pts[:, 0] = ca * x - sa * y
        pts[:, 1] = sa * x + ca * y
    return idx, pts


def fit_circle_fixed_radius(uv, radius: float, centre0=None) -> tuple[np.ndarray, float]:
    """Least-squares centre of a circle of known radius through 2-D points (scipy ``least_squares``).

    Returns ``(centre, rms_residual_m)``; needs at least 3 points.
    """
    from scipy.optimize import least_squares

    uv = np.asarray(uv, float).reshape(-1, 2)
    if uv.shape[0] < 3:
        raise FusionError(f"a circle of known radius needs >= 3 edge points, got {uv.shape[0]}")
    c0 = uv.mean(axis=0) if centre0 is None else np.asarray(centre0, float)
    sol = least_squares(lambda c: np.hypot(*(uv - c).T) - radius, c0, method="lm")
    return sol.x, float(np.sqrt(np.mean(sol.fun ** 2)))


def find_circles_2d(uv, radius: float, *, threshold: float = 0.015, min_points: int = 3, max_circles: int = 8,
                    seed: int = 0) -> list[tuple]:
    """Circles of known radius among 2-D edge points by greedy RANSAC (the circle step of Sec. F.2.2).

    Every pair of points closer than ``2 radius`` proposes the two centres of radius-``radius`` circles
    through it; the centre with most points within ``threshold`` of its circle wins, is refined by
    :func:`fit_circle_fixed_radius`, and its points (and anything inside it) are removed; repeat.

    Returns
    -------
    list of ``(centre (2,), n_points, rms_residual_m)``, strongest first; a circle needs ``min_points``.
    """
    uv = np.asarray(uv, float).reshape(-1, 2)
    if not (radius > 0):
        raise FusionError(f"radius must be > 0 m, got {radius!r}")
    if min_points < 3:
        raise FusionError(f"min_points must be >= 3 (two points fit two circles of a known radius), got {min_points}")
    return _ransac_circles(uv, radius, threshold, min_points, max_circles, np.random.default_rng(seed))


def _ransac_circles(uv, radius, thr, min_inliers, max_circles, rng):
    found = []
    pts = uv.copy()
    for _ in range(max_circles):
        n = len(pts)
        if n < min_inliers:
            break
        pairs = np.array(list(combinations(range(n), 2))) if n <= 120 else \
            rng.integers(0, n, size=(4000, 2))
        a, b = pts[pairs[:, 0]], pts[pairs[:, 1]]
        d = np.linalg.norm(b - a, axis=1)
        ok = (d > 1e-6) & (d < 2 * radius)
        a, b, d = a[ok], b[ok], d[ok]
        if len(d) == 0:
            break
        mid = (a + b) / 2
        h = np.sqrt(radius ** 2 - (d / 2) ** 2)
        perp = np.column_stack([-(b - a)[:, 1], (b - a)[:, 0]]) / d[:, None]
        centres = np.concatenate([mid + h[:, None] * perp, mid - h[:, None] * perp])
        # inlier counts of all candidates (chunked to bound memory)
        counts = np.concatenate([
            (np.abs(np.linalg.norm(pts[None, :, :] - centres[i:i + 2000, None, :], axis=2) - radius) < thr).sum(1)
            for i in range(0, len(centres), 2000)])
        k = int(np.argmax(counts))
        if counts[k] < min_inliers:
            break
        c = centres[k]
        inl = np.abs(np.linalg.norm(pts - c, axis=1) - radius) < thr
        c, rms = fit_circle_fixed_radius(pts[inl], radius, c)
        inl = np.abs(np.linalg.norm(pts - c, axis=1) - radius) < thr
        found.append((c, int(inl.sum()), rms))
        pts = pts[np.linalg.norm(pts - c, axis=1) > radius + thr]
    return found


@dataclass(frozen=True)
class CloudCircles:
    """Result of the LiDAR-side detection: ordered centres in {L} and the intermediate point sets."""

    centres: np.ndarray           # (4, 3) in {L}, anticlockwise from the lower left
    centres_uv: np.ndarray        # (4, 2) in the plane's (right, up) coordinates
    n_points: np.ndarray          # (4,) edge points supporting each circle
    plane: TargetPlane
    edge_idx: np.ndarray          # edge points on the target plane (indices into the scan)
    edge_pts: np.ndarray          # their (shifted) positions
    hole_edge_uv: np.ndarray      # edge points inside the board (candidates for the holes)
    pattern_residual_m: float
    n_candidates: int = 0
    extra: dict = field(default_factory=dict)


def detect_circles_cloud(scan: LidarScan, target: CircleTarget = CircleTarget(), *, jump: float = 0.1,
                         plane_threshold: float = 0.03, circle_threshold: float = 0.015, min_points: int = 3,
                         border_margin: float = 0.05, max_pattern_residual: float = 0.03,
                         seed: int = 0) -> CloudCircles:
    """Find the four holes of the target in a LiDAR scan (Sec. F.2.2, Figs. F.7a-c).

    Target plane by RANSAC, edges by range discontinuities, edges near the board border removed, then circles
    of the known radius by RANSAC in the plane (a circle needs ``min_points`` edge points: two beams crossing
    a hole give four), the four best matching the pattern, ordered anticlockwise from the lower left.

    Raises
    ------
    FusionError
        No target plane; fewer than four circles; or no four circles forming the pattern (with counts found).
    """
    import cv2

    plane = find_target_plane(scan, target, distance_threshold=plane_threshold, seed=seed)
    idx, pts = edge_points(scan, jump=jump)
    dist = np.abs((pts - plane.origin) @ plane.normal)
    on = dist < plane_threshold
    idx, pts = idx[on], pts[on]
    uv = plane.to_plane(pts)
    rect = plane.rect_uv.astype(np.float32).reshape(-1, 1, 2)
    inside = np.array([cv2.pointPolygonTest(rect, (float(u), float(v)), True) for u, v in uv]) > border_margin \
        if len(uv) else np.zeros(0, bool)
    huv = uv[inside]
    found = find_circles_2d(huv, target.hole_radius, threshold=circle_threshold, min_points=min_points, seed=seed)
    if len(found) < 4:
        raise FusionError(f"found {len(found)} circle(s) of radius {target.hole_radius} m in the target plane "
                          f"({len(huv)} hole-edge points from {len(idx)} edge points); need 4 -- each hole must "
                          f"be crossed by at least two beams")
    best = (np.inf, None)
    for combo in combinations(range(len(found)), 4):
        c = np.array([found[i][0] for i in combo])
        order = sort_anticlockwise(c)
        res = pattern_residual(plane.from_plane(c[order]), target)
        if res < best[0]:
            best = (res, [combo[i] for i in order])
    res, chosen = best
    if res > max_pattern_residual:
        raise FusionError(f"found {len(found)} circle(s) in the target plane but no four of them form the "
                          f"{target.spacing_x} x {target.spacing_y} m pattern (best distance residual "
                          f"{res * 1000:.0f} mm > {max_pattern_residual * 1000:.0f} mm)")
    cuv = np.array([found[i][0] for i in chosen])
    return CloudCircles(plane.from_plane(cuv), cuv, np.array([found[i][1] for i in chosen]), plane, idx, pts,
                        huv, res, len(found))


def lidar_target_pose(circles: CloudCircles, target: CircleTarget = CircleTarget()) -> np.ndarray:
    """Pose ``{}^L T_B`` of the target in the LiDAR frame by the SVD rigid fit of Eqs. (F.6)-(F.10)."""
    R, t = rigid_transform_svd(target.centres(), circles.centres)
    return make_transform(R, t)
