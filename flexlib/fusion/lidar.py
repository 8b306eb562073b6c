"""LiDAR side of the calibration (Sec. F.2.2): RANSAC target plane, range-discontinuity edges, circle detection
with known radius in the target plane, and the target pose by the SVD rigid fit (F.6-F.10).

The scan container and its loader live in :mod:`.scan`, the point-cloud files in :mod:`.cloud_files`; both are
re-exported here (``flexlib.fusion.lidar.LidarScan`` keeps working). LiDAR frame {L} as on an Ouster OS1: x
forward, y left, z up; conventions of ``ring`` and ``column`` in :class:`~flexlib.fusion.scan.LidarScan`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations

import cv2
import numpy as np
from scipy import ndimage
from scipy.optimize import least_squares

from ._validate import FusionError, real_array
from .cloud_files import read_scan, write_scan
from .geometry import make_transform, rigid_transform_svd
from .plane import fit_plane_ransac, plane_threshold as _thr, smallest_axis
from .scan import LidarScan, LidarSpec
from .target import CircleTarget, pattern_residual, sort_anticlockwise

__all__ = ["LidarSpec", "LidarScan", "read_scan", "write_scan", "TargetPlane", "find_target_plane",
           "edge_points", "fit_circle_fixed_radius", "find_circles_2d", "detect_circles_cloud", "CloudCircles",
           "lidar_target_pose"]


@dataclass(frozen=True)
class TargetPlane:
    """The target's plane in {L}: unit normal towards the sensor, a point, in-plane axes and its inliers.

    Attributes
    ----------
    normal : np.ndarray
    origin : np.ndarray
        Board centre estimate (centre of the inliers' bounding rectangle).
    e_right : np.ndarray
        In-plane unit axis, right as seen from the sensor.
    e_up : np.ndarray
        In-plane unit axis, up.
    inliers : np.ndarray
        Indices into the scan.
    size : tuple
        (width, height) of the inliers' bounding rectangle, m.
    rect_uv : np.ndarray
        4 x 2 corners of that rectangle in (right, up) plane coordinates.
    """

    normal: np.ndarray
    origin: np.ndarray        # board centre estimate (centre of the inliers' bounding rectangle)
    e_right: np.ndarray       # in-plane unit axis, right as seen from the sensor
    e_up: np.ndarray          # in-plane unit axis, up
    inliers: np.ndarray       # indices into the scan
    size: tuple               # (width, height) of the inliers' bounding rectangle, m
    rect_uv: np.ndarray       # 4 x 2 corners of that rectangle in (right, up) plane coordinates

    def to_plane(self, pts) -> np.ndarray:
        """In-plane (right, up) coordinates of points (Sec. F.2.2 circle step).

        Parameters
        ----------
        pts : (N, 3) array_like
            Points in {L}.

        Returns
        -------
        (N, 2) ndarray
        """
        d = np.asarray(pts, float) - self.origin
        return np.column_stack([d @ self.e_right, d @ self.e_up])

    def from_plane(self, uv) -> np.ndarray:
        """Points in {L} of in-plane (right, up) coordinates (Sec. F.2.2 circle step).

        Parameters
        ----------
        uv : (N, 2) array_like
            In-plane coordinates, m.

        Returns
        -------
        (N, 3) ndarray
        """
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


def find_target_plane(scan: LidarScan, target: CircleTarget = CircleTarget(), *,
                      distance_threshold: float | None = None, max_planes: int = 5, size_tol: float = 0.2,
                      seed: int = 0) -> TargetPlane:
    """RANSAC planes until one has the target's size (Sec. F.2.2, Fig. F.7a).

    The plane fit is :func:`flexlib.fusion.plane.fit_plane_ransac` (seeded, on numpy, repeatable; beyond the
    thesis, which used a library RANSAC). Each plane's inliers are split into pieces connected on the scan grid,
    refitted by least squares, and their minimum-area rectangle (OpenCV) must lie between the hole pattern's
    extent and the board's width x height (relative ``size_tol``): the board can be cut by the LiDAR's
    vertical field of view.

    Parameters
    ----------
    scan : LidarScan
        The scan.
    target : CircleTarget
        The board.
    distance_threshold : float, optional
        Plane inlier distance (m); default from the scan's stated range noise (3 sigma, at least 1 cm;
        3 cm when unknown).
    max_planes : int
        Planes tried before giving up.
    size_tol : float
        Relative size tolerance.
    seed : int
        Seed of the RANSAC draws.

    Returns
    -------
    TargetPlane

    Raises
    ------
    FusionError
        No plane of the target's size.
    """
    if not isinstance(scan, LidarScan):
        raise FusionError(f"scan must be a LidarScan, got {type(scan).__name__}")
    thr = _thr(scan.range_noise_m) if distance_threshold is None else float(distance_threshold)
    if not (np.isfinite(thr) and thr > 0):
        raise FusionError(f"distance_threshold must be finite and > 0 m, got {distance_threshold!r}")
    remaining = np.arange(len(scan))
    seen = []
    big = sorted((target.width, target.height), reverse=True)
    small = sorted(target.pattern_extent(), reverse=True)
    for attempt in range(max_planes):
        if remaining.size < 50:
            break
        fit = fit_plane_ransac(scan.xyz[remaining], thr, seed=seed + attempt)
        inl = fit.inliers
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
        for lab in np.argsort(-np.bincount(labels[labels >= 0]), kind="stable")[:3]:
            idx = idx_all[labels == lab]
            if idx.size < 30:
                continue
            P = scan.xyz[idx]
            c = P.mean(axis=0)
            n, right, up = _plane_basis(smallest_axis(P - c), c)
            uv = np.column_stack([(P - c) @ right, (P - c) @ up])
            (rc, (rw, rh), ang) = cv2.minAreaRect(uv.astype(np.float32))
            dims = sorted((rw, rh), reverse=True)
            seen.append(f"{dims[0]:.2f} x {dims[1]:.2f} m ({idx.size} pts)")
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

    Parameters
    ----------
    scan : LidarScan
        The scan.
    jump : float
        Range jump (m) that makes an edge.
    half_step : bool
        Move each edge half an azimuth step towards the gap.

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
        # towards column j-1 is +azimuth for clockwise numbering, -azimuth for anticlockwise
        sgn = np.where(gap_l[rr, cc], 1.0, -1.0) * (-scan.azimuth_sign)
        a = sgn * dphi
        ca, sa = np.cos(a), np.sin(a)
        x, y = pts[:, 0].copy(), pts[:, 1].copy()
        pts[:, 0] = ca * x - sa * y
        pts[:, 1] = sa * x + ca * y
    return idx, pts


def fit_circle_fixed_radius(uv, radius: float, centre0=None) -> tuple[np.ndarray, float]:
    """Least-squares centre of a circle of known radius through 2-D points (scipy ``least_squares``).

    The circle step of Sec. F.2.2. Returns ``(centre, rms_residual_m)``; needs at least 3 points.

    Parameters
    ----------
    uv : (N, 2) array_like
        Edge points in the plane, m.
    radius : float
        Known radius, m.
    centre0 : (2,) array_like, optional
        Start of the iteration.

    Returns
    -------
    (ndarray, float)
    """
    uv = real_array("uv", uv, cols=2, min_rows=0)
    if uv.shape[0] < 3:
        raise FusionError(f"uv: a circle of known radius needs >= 3 edge points, got {uv.shape[0]}")
    if not (np.isfinite(radius) and radius > 0):
        raise FusionError(f"radius must be finite and > 0 m, got {radius!r}")
    c0 = uv.mean(axis=0) if centre0 is None else np.asarray(centre0, float)
    sol = least_squares(lambda c: np.hypot(*(uv - c).T) - radius, c0, method="lm")
    return sol.x, float(np.sqrt(np.mean(sol.fun ** 2)))


def find_circles_2d(uv, radius: float, *, threshold: float = 0.015, min_points: int = 3, max_circles: int = 8,
                    seed: int = 0) -> list[tuple]:
    """Circles of known radius among 2-D edge points by greedy RANSAC (the circle step of Sec. F.2.2).

    Every pair of points closer than ``2 radius`` proposes the two centres of radius-``radius`` circles
    through it; the centre with most points within ``threshold`` of its circle wins, is refined by
    :func:`fit_circle_fixed_radius`, and its points (and anything inside it) are removed; repeat.

    Parameters
    ----------
    uv : (N, 2) array_like
        Edge points in the plane, m.
    radius : float
        Known radius, m.
    threshold : float
        Inlier distance, m.
    min_points : int
        Points needed per circle.
    max_circles : int
        Circles looked for.
    seed : int
        Seed of the pair sampling.

    Returns
    -------
    list of ``(centre (2,), n_points, rms_residual_m)``, strongest first; a circle needs ``min_points``.
    """
    uv = real_array("uv", uv, cols=2, min_rows=0)
    if uv.shape[0] == 0:
        raise FusionError("uv is empty: no edge points to find circles in")
    if not (np.isfinite(radius) and radius > 0):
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
    """Result of the LiDAR-side detection: ordered centres in {L} and the intermediate point sets.

    Attributes
    ----------
    centres : np.ndarray
        (4, 3) in {L}, anticlockwise from the lower left.
    centres_uv : np.ndarray
        (4, 2) in the plane's (right, up) coordinates.
    n_points : np.ndarray
        (4,) edge points supporting each circle.
    plane : TargetPlane
    edge_idx : np.ndarray
        Edge points on the target plane (indices into the scan).
    edge_pts : np.ndarray
        Their (shifted) positions.
    hole_edge_uv : np.ndarray
        Edge points inside the board (candidates for the holes).
    pattern_residual_m : float
    n_candidates : int
    extra : dict
    """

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
                         plane_threshold: float | None = None, circle_threshold: float = 0.015, min_points: int = 3,
                         border_margin: float = 0.05, max_pattern_residual: float = 0.03,
                         seed: int = 0) -> CloudCircles:
    """Find the target's holes in a LiDAR scan (Sec. F.2.2, Figs. F.7a-c).

    Target plane by RANSAC, edges by range discontinuities, edges near the board border removed, then circles
    of the known radius (radii) by RANSAC in the plane (a circle needs ``min_points`` edge points: two beams
    crossing a hole give four), the set best matching the pattern, ordered anticlockwise from the lower left.

    Parameters
    ----------
    scan : LidarScan
        The scan.
    target : CircleTarget
        The board.
    jump : float
        Range jump (m) that makes an edge.
    plane_threshold : float, optional
        Plane inlier distance (m); default from the scan's stated range noise (see :func:`find_target_plane`).
    circle_threshold : float
        Circle inlier distance, m.
    min_points : int
        Edge points needed per circle.
    border_margin : float
        Edge points closer than this to the board outline are dropped, m.
    max_pattern_residual : float
        Largest allowed deviation of the centre distances from the pattern, m.
    seed : int
        Seed of the RANSAC draws.

    Returns
    -------
    CloudCircles

    Raises
    ------
    FusionError
        No target plane; too few circles; or no set of circles forming the pattern (with counts found).
    """
    if not isinstance(scan, LidarScan):
        raise FusionError(f"scan must be a LidarScan, got {type(scan).__name__}")
    if plane_threshold is None:
        plane_threshold = _thr(scan.range_noise_m)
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
    n_h = target.n_holes
    radii = target.radii()
    found = []
    for r in np.unique(radii):
        if len(huv):
            found += [(c, n, rms, float(r)) for c, n, rms in
                      find_circles_2d(huv, float(r), threshold=circle_threshold, min_points=min_points, seed=seed,
                                      max_circles=2 * n_h)]
    if len(found) < n_h:
        raise FusionError(f"found {len(found)} circle(s) of radius {np.unique(radii).tolist()} m in the target "
                          f"plane ({len(huv)} hole-edge points from {len(idx)} edge points); need {n_h} -- each "
                          f"hole must be crossed by at least two beams")
    best = (np.inf, None)
    for combo in combinations(range(len(found)), n_h):
        c = np.array([found[i][0] for i in combo])
        order = sort_anticlockwise(c)
        if any(abs(found[combo[i]][3] - radii[k]) > 1e-12 for k, i in enumerate(order)):
            continue
        res = pattern_residual(plane.from_plane(c[order]), target)
        if res < best[0]:
            best = (res, [combo[i] for i in order])
    res, chosen = best
    if chosen is None or res > max_pattern_residual:
        raise FusionError(f"found {len(found)} circle(s) in the target plane but no {'four' if n_h == 4 else n_h} of them form the "
                          f"target's pattern (best distance residual {res * 1000:.0f} mm > "
                          f"{max_pattern_residual * 1000:.0f} mm)")
    cuv = np.array([found[i][0] for i in chosen])
    return CloudCircles(plane.from_plane(cuv), cuv, np.array([found[i][1] for i in chosen]), plane, idx, pts,
                        huv, res, len(found))


def lidar_target_pose(circles: CloudCircles, target: CircleTarget = CircleTarget()) -> np.ndarray:
    """Pose ``{}^L T_B`` of the target in the LiDAR frame by the SVD rigid fit of Eqs. (F.6)-(F.10).

    Parameters
    ----------
    circles : CloudCircles
        The detected hole centres.
    target : CircleTarget
        The board.

    Returns
    -------
    (4, 4) ndarray
    """
    R, t = rigid_transform_svd(target.centres(), circles.centres)
    return make_transform(R, t)
