"""The LiDAR pipeline of Sec. F.2.2 on the real factory scans (beyond the thesis): every board in a scan, and what
its returns do -- plane noise, per-ring bias, mixed returns at the rims, hole circles and spacings.

The data and the board's geometry are described in :mod:`flexlib.fusion.real_data`.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from ._validate import FusionError, positive, real_array
from .lidar import CloudCircles, detect_circles_cloud, find_target_plane, fit_circle_fixed_radius, lidar_target_pose
from .plane import fit_plane_ransac, plane_threshold as _thr
from .real_data import FACTORY_BOARD, FACTORY_HOLES, FACTORY_STATED_ACCURACY_M
from .scan import LidarScan
from .target import CircleTarget

__all__ = ["FactoryBoard", "wide_returns", "detect_factory_boards", "board_returns", "ring_bias", "hole_table",
           "pair_table", "board_summary"]


@dataclass(frozen=True)
class FactoryBoard:
    """One board found in a scan by the LiDAR pipeline of Sec. F.2.2 (plane, edges, circles, rigid fit F.6-F.10).

    Attributes
    ----------
    circles : CloudCircles
        Output of :func:`flexlib.fusion.detect_circles_cloud`; its indices refer to ``scan.subset(kept)``.
    kept : np.ndarray
        Indices (into the full scan) of the points the search ran on (boards found before are removed).
    T_lidar_board : np.ndarray
        (4, 4) pose ``{}^L T_B`` of the board from the SVD rigid fit of the hole centres (Eqs. F.6-F.10).
    """

    circles: CloudCircles
    kept: np.ndarray
    T_lidar_board: np.ndarray

    @property
    def plane_index(self) -> np.ndarray:
        """Indices into the full scan of the board-plane inliers."""
        return self.kept[self.circles.plane.inliers]

    @property
    def range_m(self) -> float:
        """Distance of the board centre from the LiDAR, m."""
        return float(np.linalg.norm(self.T_lidar_board[:3, 3]))


def wide_returns(scan: LidarScan, *, min_width_m: float = 0.1, jump: float = 0.1) -> np.ndarray:
    """Returns that belong to a run at least ``min_width_m`` wide along their ring (a thin-structure filter).

    Beyond the thesis. A run is a sequence of neighbouring columns of one ring whose ranges differ by at most
    ``jump``; its width is the number of columns times the azimuth step times its median range. The real boards
    stand on posts about 4 cm wide that lie in the board plane and touch it on the ring grid, so the plane piece
    of :func:`flexlib.fusion.find_target_plane` (Sec. F.2.2) is board plus stand and fails the size check; the
    narrowest part of the board itself (between a corner hole and the edge) is 0.18 m wide.

    Parameters
    ----------
    scan : LidarScan
        The scan.
    min_width_m : float
        Narrowest run kept, m (> 0).
    jump : float
        Range step (m) that ends a run (the edge jump of Sec. F.2.2).

    Returns
    -------
    (N,) bool ndarray
        True for returns in runs at least ``min_width_m`` wide.
    """
    if not isinstance(scan, LidarScan):
        raise FusionError(f"scan must be a LidarScan, got {type(scan).__name__}")
    w_min, jmp = positive("min_width_m", min_width_m), positive("jump", jump)
    R, idx = scan.range_image()
    keep = np.zeros(len(scan), bool)
    dphi = 2 * np.pi / scan.n_columns
    for r in np.unique(scan.ring):
        row = R[r]
        valid = np.isfinite(row)
        # a run breaks at a missing return or at a range jump between neighbouring columns
        brk = ~valid[1:] | ~valid[:-1] | (np.abs(np.diff(np.where(valid, row, 0.0))) > jmp)
        run = np.concatenate([[0], np.cumsum(brk)])
        cols = np.nonzero(valid)[0]
        lab = run[cols]
        n = np.bincount(lab)
        med = np.array([np.median(row[cols[lab == k]]) if n[k] else 0.0 for k in range(n.size)])
        wide = n * dphi * med >= w_min
        keep[idx[r, cols[wide[lab]]]] = True
    return keep


def detect_factory_boards(scan: LidarScan, target: CircleTarget = FACTORY_BOARD, *, max_boards: int = 2,
                          plane_threshold: float | None = None, min_width_m: float | None = 0.1,
                          seed: int = 0) -> list:
    """Run the existing LiDAR pipeline (Sec. F.2.2, Figs. F.7a-c) repeatedly to find every board in a scan.

    Thin structures (the boards' posts) are dropped first with :func:`wide_returns`; then
    :func:`flexlib.fusion.detect_circles_cloud` finds one board (the first RANSAC plane of the board's size with
    four holes in the pattern), its plane inliers are removed and the search repeats, until ``max_boards`` are
    found or no further board is (beyond the thesis: the thesis's scenes hold one board).

    Parameters
    ----------
    scan : LidarScan
        The scan.
    target : CircleTarget
        The board (default :data:`FACTORY_BOARD`).
    max_boards : int
        Boards looked for, >= 1.
    plane_threshold : float, optional
        Plane inlier distance, m; default from the scan's ``range_noise_m`` (3 sigma), 3 cm when unknown.
    min_width_m : float or None
        Thin-structure filter width (m); None = no filter.
    seed : int
        Seed of the RANSAC draws.

    Returns
    -------
    list of FactoryBoard
        The boards found, in the order found (may be empty).
    """
    if not isinstance(scan, LidarScan):
        raise FusionError(f"scan must be a LidarScan, got {type(scan).__name__}")
    if isinstance(max_boards, bool) or not isinstance(max_boards, (int, np.integer)) or max_boards < 1:
        raise FusionError(f"max_boards must be an integer >= 1, got {max_boards!r}")
    thr = _thr(scan.range_noise_m) if plane_threshold is None else positive("plane_threshold", plane_threshold)
    kept = np.arange(len(scan)) if min_width_m is None else np.nonzero(wide_returns(scan, min_width_m=min_width_m))[0]
    found = []
    for _ in range(max_boards + 2):          # a plane of the board's size without the pattern is skipped
        if kept.size < 50 or len(found) == max_boards:
            break
        sub = scan.subset(kept)
        try:
            plane = find_target_plane(sub, target, distance_threshold=thr, seed=seed)
        except FusionError:
            break
        try:                                  # same inputs and seed: the same plane as above
            cc = detect_circles_cloud(sub, target, plane_threshold=thr, seed=seed)
            found.append(FactoryBoard(cc, kept, lidar_target_pose(cc, target)))
        except FusionError:
            pass
        kept = np.setdiff1d(kept, kept[plane.inliers])
    return found


def _hole_layout(target: CircleTarget, holes) -> tuple[np.ndarray, np.ndarray]:
    """(centres (n, 2), radii (n,)) of all holes used to classify returns."""
    if holes is None:
        c = target.centres()[:, :2]
        return c, target.radii()
    c = real_array("holes", holes, cols=2, min_rows=1)
    return c, np.full(len(c), target.max_radius)


def board_returns(scan: LidarScan, board: FactoryBoard, target: CircleTarget = FACTORY_BOARD, *,
                  holes=FACTORY_HOLES, plane_threshold: float | None = None, edge_band_m: float | None = None):
    """Every return whose ray crosses a found board, classified by where it crosses and how far it came back.

    Beyond the thesis (what real returns do around the target of Sec. F.2.2). The board's front face is the
    plane ``z_B = 0`` of the pose ``{}^L T_B`` from the rigid fit (Eqs. F.6-F.10). Each return's ray is
    intersected with that plane; where it crosses, in board coordinates ``(x_B, y_B)``, gives the ``region``:
    ``"hole"`` (inside a hole by more than the band), ``"edge"`` (within ``edge_band_m`` of a hole rim or of the
    outline), ``"board"`` (on the material, away from rims) or ``"outside"`` (beyond the outline, kept up to
    0.15 m from it). ``offset_m`` is the range minus the range to the plane along the ray (+ = behind).

    ``kind`` says what came back: ``"plane"`` (``|offset| <= threshold``), ``"front"`` (nearer than
    ``-threshold``), ``"near"`` (one to two thresholds behind: the plane's noise tail), ``"background"``
    (farther) or ``"mixed"``. The *gap* behind the board is the smallest offset seen deep inside
    the holes (nothing is nearer there). Along each ring, a plane return whose azimuth neighbour falls in a
    hole (or its rim band) more than two thresholds behind the board makes a *crossing* from board to
    background; the crossing is mixed, and the neighbour a ``"mixed"`` return, when that neighbour is also more
    than two thresholds short of the gap: it lies between the board and what is behind it, where no surface
    is (a footprint that straddled the rim). Ideal rays, and the threshold detector of the ray-cast scenes,
    cannot give such returns.

    Parameters
    ----------
    scan : LidarScan
        The full scan the board was found in (not filtered).
    board : FactoryBoard
        A board found by :func:`detect_factory_boards`.
    target : CircleTarget
        The board's outline (and, with ``holes=None``, its holes).
    holes : sequence of (x, y) or None
        All hole centres in {B} (m; radius ``target.max_radius``); default :data:`FACTORY_HOLES` (five).
    plane_threshold : float, optional
        Distance (m) that counts as "on the plane"; default as the detection (3 sigma, 3 cm when unknown).
    edge_band_m : float, optional
        Half-width of the rim band, m; default one azimuth step at the board's range.

    Returns
    -------
    pandas.DataFrame
        One row per return: ``index`` (into the scan), ``ring``, ``column``, ``range_m``, ``elevation_deg``,
        ``offset_m``,
        ``normal_offset_m`` (signed distance from the plane, + behind), ``x_b_m``, ``y_b_m``, ``rim_m``
        (distance to the nearest hole rim or the outline, + on the material), ``region``, ``kind``,
        ``intensity``, ``crossings`` and ``mixed_crossings`` (crossings that start at this return, 0-2);
        ``attrs`` holds ``plane_threshold_m``, ``edge_band_m`` and ``gap_m``.
    """
    if not isinstance(scan, LidarScan):
        raise FusionError(f"scan must be a LidarScan, got {type(scan).__name__}")
    if not isinstance(board, FactoryBoard):
        raise FusionError(f"board must be a FactoryBoard, got {type(board).__name__}")
    thr = _thr(scan.range_noise_m) if plane_threshold is None else positive("plane_threshold", plane_threshold)
    T = board.T_lidar_board
    R, t = T[:3, :3], T[:3, 3]
    n = R[:, 2]
    band = board.range_m * 2 * np.pi / scan.n_columns if edge_band_m is None else positive("edge_band_m", edge_band_m)
    P = scan.xyz
    rng = np.linalg.norm(P, axis=1)
    d = P / rng[:, None]
    cos = d @ n
    ok = np.abs(cos) > 1e-6
    s = np.where(ok, (t @ n) / np.where(ok, cos, 1.0), -1.0)      # range to the plane along each ray
    ok &= s > 0
    q = d * s[:, None]
    xb = (q - t) @ R[:, 0]
    yb = (q - t) @ R[:, 1]
    W, H = target.width / 2, target.height / 2
    outline = np.minimum(W - np.abs(xb), H - np.abs(yb))              # + inside the outline
    ok &= outline > -0.15
    centres, radii = _hole_layout(target, holes)
    to_hole = np.min(np.hypot(xb[:, None] - centres[None, :, 0], yb[:, None] - centres[None, :, 1]) - radii[None, :],
                     axis=1)                                           # + outside every hole
    rim = np.minimum(outline, to_hole)
    region = np.where(np.abs(rim) <= band, "edge",
                      np.where(outline < 0, "outside", np.where(to_hole < 0, "hole", "board")))
    offset = rng - s
    # the empty gap behind the board: nothing is nearer than the nearest return deep inside the holes
    deep = ok & (to_hole < -band) & (offset > 2 * thr)
    gap = float(np.min(offset[deep])) if deep.sum() >= 10 else np.nan
    O = np.full((scan.n_beams, scan.n_columns), np.nan)
    O[scan.ring[ok], scan.column[ok]] = offset[ok]
    in_hole = np.zeros((scan.n_beams, scan.n_columns), bool)
    in_hole[scan.ring[ok], scan.column[ok]] = to_hole[ok] < band
    _, index_img = scan.range_image()
    on_plane = ok & (np.abs(offset) <= thr)
    mixed = np.zeros(len(scan), bool)
    n_cross = np.zeros(len(scan), np.int64)
    n_mixed = np.zeros(len(scan), np.int64)
    with np.errstate(invalid="ignore"):
        for step in (1, -1):
            c1 = scan.column + step
            o1 = np.full(len(scan), np.nan)
            has1 = on_plane & (c1 >= 0) & (c1 < scan.n_columns)
            o1[has1] = O[scan.ring[has1], c1[has1]]
            has1[has1] &= in_hole[scan.ring[has1], c1[has1]]
            cross = has1 & (o1 > 2 * thr)
            mix = cross & (o1 < gap - 2 * thr)
            n_cross += cross
            n_mixed += mix
            j = np.nonzero(mix)[0]
            mixed[index_img[scan.ring[j], c1[j]]] = True
    kind = np.where(on_plane, "plane", np.where(offset < -thr, "front", np.where(
        mixed, "mixed", np.where(offset > 2 * thr, "background", "near"))))
    idx = np.nonzero(ok)[0]
    out = pd.DataFrame({
        "index": idx, "ring": scan.ring[idx], "column": scan.column[idx], "range_m": rng[idx],
        "elevation_deg": np.degrees(np.arcsin(np.clip(d[idx, 2], -1, 1))),
        "offset_m": offset[idx], "normal_offset_m": (P[idx] - t) @ n, "x_b_m": xb[idx], "y_b_m": yb[idx],
        "rim_m": rim[idx], "region": region[idx], "kind": kind[idx], "intensity": scan.intensity[idx],
        "crossings": n_cross[idx], "mixed_crossings": n_mixed[idx]})
    out.attrs.update(plane_threshold_m=thr, edge_band_m=band, gap_m=gap)
    return out


def _plane_fit(returns, stated_m: float):
    """Refit the board plane on its material returns (seeded RANSAC + least squares, Sec. F.2.2)."""
    need = {"region", "x_b_m", "y_b_m", "normal_offset_m", "ring", "elevation_deg"}
    if not hasattr(returns, "columns") or not need <= set(returns.columns):
        raise FusionError(f"returns must be the DataFrame of board_returns (columns {sorted(need)}), got "
                          f"{type(returns).__name__}")
    mat = returns[returns.region == "board"]
    if len(mat) < 3:
        raise FusionError(f"returns holds {len(mat)} board-material return(s); a plane needs at least 3")
    return mat, fit_plane_ransac(np.column_stack([mat.x_b_m, mat.y_b_m, mat.normal_offset_m]),
                                 _thr(stated_m), seed=0)


def ring_bias(returns, *, stated_accuracy_m: float = FACTORY_STATED_ACCURACY_M, min_points: int = 10):
    """Per-ring mean offset of a board's material returns from its plane (beyond the thesis; Sec. F.2.2 data).

    The plane is refitted (:func:`flexlib.fusion.fit_plane_ransac`, inlier distance from
    :func:`flexlib.fusion.plane_threshold` of the stated accuracy) on the ``"board"`` region of
    :func:`board_returns`; each ring's mean signed distance from it is that ring's range bias. Noise alone
    gives ring means that scatter by their standard error ``sigma / sqrt(n)``.

    Parameters
    ----------
    returns : pandas.DataFrame
        Output of :func:`board_returns`.
    stated_accuracy_m : float
        The sensor's stated range accuracy, m (sets the refit's inlier distance, 3 x).
    min_points : int
        Rings with fewer material returns are left out, >= 2.

    Returns
    -------
    pandas.DataFrame
        ``ring``, ``n``, ``mean_offset_mm``, ``sem_mm``, ``elevation_deg`` (median elevation of its returns).
    """
    positive("stated_accuracy_m", stated_accuracy_m)
    if isinstance(min_points, bool) or not isinstance(min_points, (int, np.integer)) or min_points < 2:
        raise FusionError(f"min_points must be an integer >= 2, got {min_points!r}")
    mat, fit = _plane_fit(returns, stated_accuracy_m)
    inl = mat.iloc[fit.inliers]
    dist = np.column_stack([inl.x_b_m, inl.y_b_m, inl.normal_offset_m]) @ fit.normal - fit.d
    sign = 1.0 if fit.normal[2] >= 0 else -1.0             # + = behind the board, as normal_offset_m
    frame = pd.DataFrame({"ring": inl.ring.to_numpy(), "d": sign * dist})
    g = frame.groupby("ring").d
    out = pd.DataFrame({"n": g.size(), "mean_offset_mm": g.mean() * 1e3,
                        "sem_mm": g.std(ddof=1) / np.sqrt(g.size()) * 1e3,
                        "elevation_deg": inl.groupby("ring").elevation_deg.median()})
    out = out[out.n >= min_points].reset_index()
    return out


def _circle_fit_free(uv):
    c0 = uv.mean(axis=0)
    sol = least_squares(lambda p: np.hypot(*(uv - p[:2]).T) - p[2], [c0[0], c0[1], 0.1])
    return sol.x[:2], float(sol.x[2]), float(np.sqrt(np.mean(sol.fun ** 2)))


def hole_table(board: FactoryBoard, target: CircleTarget = FACTORY_BOARD, *, holes=FACTORY_HOLES,
               circle_threshold: float = 0.015):
    """Per hole: edge points, fixed-radius circle residual, free-radius fit, centre vs the nominal layout.

    Beyond the thesis (the circle step of Sec. F.2.2 on real returns). The four holes the detector matched
    come from :func:`flexlib.fusion.detect_circles_cloud`; any further hole of ``holes`` (the middle one of the
    round-hole board) is fitted here with :func:`flexlib.fusion.fit_circle_fixed_radius` on the hole-edge
    points near its nominal place. Residuals use the edge points within ``circle_threshold`` of each circle;
    centres are compared with the nominal layout in the board frame of the rigid fit (Eqs. F.6-F.10).

    Parameters
    ----------
    board : FactoryBoard
        A board found by :func:`detect_factory_boards`.
    target : CircleTarget
        The board the detector used.
    holes : sequence of (x, y)
        All nominal hole centres in {B}, m (default :data:`FACTORY_HOLES`).
    circle_threshold : float
        Edge points within this distance of a circle belong to it, m.

    Returns
    -------
    pandas.DataFrame
        ``hole`` (1-4 as matched, anticlockwise from the lower left; 5 = the extra one), ``nominal_x_m``,
        ``nominal_y_m``, ``x_m``, ``y_m`` (fitted centre in {B}), ``centre_error_mm``, ``n_points``,
        ``circle_rms_mm`` (fixed radius), ``radius_fit_mm`` and ``free_rms_mm`` (free radius; NaN below 5 points).
    """
    if not isinstance(board, FactoryBoard):
        raise FusionError(f"board must be a FactoryBoard, got {type(board).__name__}")
    thr = positive("circle_threshold", circle_threshold)
    cc = board.circles
    r = target.max_radius
    uv = cc.hole_edge_uv
    # plane (right, up) -> board frame: the rigid fit maps {B} to {L}; the plane axes live in {L}
    T = board.T_lidar_board
    to_b = lambda c: (cc.plane.from_plane(c) - T[:3, 3]) @ T[:3, :3]     # noqa: E731
    centres_uv = list(cc.centres_uv)
    nominal = [tuple(c[:2]) for c in target.centres()]
    extra = [h for h in (tuple(map(float, h)) for h in holes)
             if min(np.hypot(h[0] - a, h[1] - b) for a, b in nominal) > 1e-6]
    pred = {}
    for h in extra:                                  # nominal {B} position -> plane coordinates
        p_l = T[:3, :3] @ np.array([h[0], h[1], 0.0]) + T[:3, 3]
        pred[h] = cc.plane.to_plane(p_l[None])[0]
    rows = []
    for k, (c_uv, nom) in enumerate(list(zip(centres_uv, nominal)) + [(pred[h], h) for h in extra]):
        near = uv[np.abs(np.hypot(*(uv - c_uv).T) - r) < (thr if k < len(nominal) else r)]
        if k >= len(nominal):                        # the extra hole: refine the fixed-radius circle here
            if len(near) < 3:
                rows.append(dict(hole=k + 1, nominal_x_m=nom[0], nominal_y_m=nom[1], n_points=len(near)))
                continue
            c_uv, _ = fit_circle_fixed_radius(near, r, c_uv)
            near = uv[np.abs(np.hypot(*(uv - c_uv).T) - r) < thr]
        res = np.hypot(*(near - c_uv).T) - r if len(near) else np.array([np.nan])
        cb = to_b(np.asarray(c_uv)[None])[0]
        row = dict(hole=k + 1, nominal_x_m=nom[0], nominal_y_m=nom[1], x_m=cb[0], y_m=cb[1],
                   centre_error_mm=1e3 * float(np.hypot(cb[0] - nom[0], cb[1] - nom[1])), n_points=len(near),
                   circle_rms_mm=1e3 * float(np.sqrt(np.mean(res ** 2))))
        if len(near) >= 5:
            _, rf, rms = _circle_fit_free(near)
            row.update(radius_fit_mm=1e3 * rf, free_rms_mm=1e3 * rms)
        rows.append(row)
    return pd.DataFrame(rows)


def pair_table(board: FactoryBoard, target: CircleTarget = FACTORY_BOARD):
    """Distances between the four matched hole centres against the nominal pattern (Sec. F.2.2, Fig. F.3).

    Beyond the thesis: the check behind ``pattern_residual`` spelled out per pair.

    Parameters
    ----------
    board : FactoryBoard
        A board found by :func:`detect_factory_boards`.
    target : CircleTarget
        The board the detector used.

    Returns
    -------
    pandas.DataFrame
        ``pair`` ("1-2", ...), ``orientation`` ("horizontal" = the two holes share rings, "vertical",
        "diagonal"), ``nominal_m``, ``measured_m``, ``error_mm``.
    """
    if not isinstance(board, FactoryBoard):
        raise FusionError(f"board must be a FactoryBoard, got {type(board).__name__}")
    c = board.circles.centres
    nom = target.centres()
    rows = []
    for i, j in combinations(range(len(c)), 2):
        d = nom[j] - nom[i]
        orient = "horizontal" if abs(d[1]) < 1e-9 else "vertical" if abs(d[0]) < 1e-9 else "diagonal"
        m = float(np.linalg.norm(c[i] - c[j]))
        n = float(np.linalg.norm(d))
        rows.append(dict(pair=f"{i + 1}-{j + 1}", orientation=orient, nominal_m=n, measured_m=m,
                         error_mm=1e3 * (m - n)))
    return pd.DataFrame(rows)


def _median(x) -> float:
    return float(np.median(x)) if len(x) else float("nan")


def _dropouts(scan: LidarScan, ret) -> int:
    """Cells without a return between two material returns of the board (same ring, columns j -+ 1)."""
    mat = ret[(ret.region == "board") & (ret.kind == "plane")]
    G = np.zeros((scan.n_beams, scan.n_columns), bool)
    G[mat.ring.to_numpy(), mat.column.to_numpy()] = True
    R, _ = scan.range_image()
    return int((~np.isfinite(R[:, 1:-1]) & G[:, :-2] & G[:, 2:]).sum())


def board_summary(scan: LidarScan, board: FactoryBoard, target: CircleTarget = FACTORY_BOARD, *,
                  holes=FACTORY_HOLES, stated_accuracy_m: float = FACTORY_STATED_ACCURACY_M,
                  returns=None) -> dict:
    """One row of numbers on a found board: plane noise, ring bias, mixed returns, intensity, circles, spacing.

    Beyond the thesis (what real returns do on the target of Sec. F.2.2, compared with what the pipeline
    assumes). Plane numbers use the material returns of :func:`board_returns` (away from rims) about the
    refitted plane (:func:`ring_bias`); ``sigma_mad_mm`` is 1.4826 x the median absolute deviation;
    ``dropouts`` counts cells without a return between two material returns of one ring;
    ``measured_width_m`` is the median over rings of the extent across the board of its plane returns (rows
    within the middle half of its height) plus one azimuth step (half a step lies beyond the last hit on
    either side).

    Parameters
    ----------
    scan : LidarScan
        The full scan.
    board : FactoryBoard
        A board found by :func:`detect_factory_boards`.
    target : CircleTarget
        The board the detector used.
    holes : sequence of (x, y) or None
        All hole centres in {B} (see :func:`board_returns`).
    stated_accuracy_m : float
        The sensor's stated range accuracy (or the simulated 1-sigma noise), m.
    returns : pandas.DataFrame, optional
        :func:`board_returns` of this board if already computed.

    Returns
    -------
    dict
    """
    positive("stated_accuracy_m", stated_accuracy_m)
    ret = board_returns(scan, board, target, holes=holes) if returns is None else returns
    mat, fit = _plane_fit(ret, stated_accuracy_m)
    dist = np.column_stack([mat.x_b_m, mat.y_b_m, mat.normal_offset_m]) @ fit.normal - fit.d
    inl = dist[fit.inliers]
    rb = ring_bias(ret, stated_accuracy_m=stated_accuracy_m)
    holes_df = hole_table(board, target, holes=holes if holes is not None else [tuple(c[:2]) for c in target.centres()])
    pairs = pair_table(board, target)
    by_kind = lambda region, kind: ret.intensity[(ret.region.isin(region)) & (ret.kind == kind)]   # noqa: E731
    n_cross = int(ret.crossings.sum())
    matched = holes_df[holes_df.hole <= target.n_holes]
    rows_in = ret[(ret.kind == "plane") & (np.abs(ret.y_b_m) < 0.25 * target.height)]
    step = board.range_m * 2 * np.pi / scan.n_columns
    return dict(
        range_m=board.range_m,
        measured_width_m=float(np.median(rows_in.groupby("ring").x_b_m.agg(np.ptp))) + step if len(rows_in) else np.nan,
        n_material=len(mat),
        stated_mm=1e3 * stated_accuracy_m,
        plane_threshold_mm=1e3 * _thr(stated_accuracy_m),
        plane_rms_mm=1e3 * float(np.sqrt(np.mean(inl ** 2))),
        sigma_mad_mm=1e3 * 1.4826 * float(np.median(np.abs(inl - np.median(inl)))),
        outlier_fraction=1.0 - inl.size / max(dist.size, 1),
        ring_bias_span_mm=float(rb.mean_offset_mm.max() - rb.mean_offset_mm.min()) if len(rb) else np.nan,
        ring_bias_rms_mm=float(np.sqrt(np.mean(rb.mean_offset_mm ** 2))) if len(rb) else np.nan,
        ring_noise_rms_mm=float(np.sqrt(np.mean(rb.sem_mm ** 2))) if len(rb) else np.nan,
        n_rings=len(rb),
        rim_crossings=n_cross,
        mixed_fraction=float(ret.mixed_crossings.sum()) / n_cross if n_cross else np.nan,
        gap_behind_m=ret.attrs.get("gap_m", np.nan),
        dropouts=_dropouts(scan, ret),
        intensity_board=_median(by_kind(["board"], "plane")),
        intensity_rim=_median(by_kind(["edge"], "plane")),
        intensity_mixed=_median(by_kind(["edge", "hole"], "mixed")),
        intensity_through_holes=_median(by_kind(["hole"], "background")),
        circle_rms_mm=float(np.nanmean(matched.circle_rms_mm)),
        radius_fit_mm=float(np.nanmedian(holes_df.radius_fit_mm)) if "radius_fit_mm" in holes_df else np.nan,
        pattern_residual_mm=1e3 * board.circles.pattern_residual_m,
        spacing_rms_mm=float(np.sqrt(np.mean(pairs.error_mm ** 2))),
        spacing_max_mm=float(np.max(np.abs(pairs.error_mm))),
        horizontal_spacing_max_mm=float(np.max(np.abs(pairs.error_mm[pairs.orientation == "horizontal"]))),
        extra_hole_error_mm=float(holes_df.centre_error_mm[holes_df.hole > target.n_holes].iloc[0])
        if (holes_df.hole > target.n_holes).any() and "centre_error_mm" in holes_df else np.nan,
    )

