"""Image side of the new estimator (beyond the thesis): ellipse fitting of the hole outlines with sub-pixel
edges and projective-correct centres, plausibility checks after refinement, and the board mask.

The thesis (Sec. F.2.1) takes circle-Hough centres; on a yawed board the holes are ellipses and a Hough centre
is off by pixels, and the centre of the ellipse is not the image of the circle's centre. Here:

1. candidates: closed edge contours (Canny) fitted with ellipses, plus the Hough circles as a fallback;
2. the n candidates that best fit the target's pattern (smallest PnP residual) are kept;
3. each outline is re-measured at full resolution: radial intensity profiles, mid-contrast crossing by linear
   interpolation (sub-pixel edges), undistorted, and a conic fitted to them in normalised coordinates;
4. projective-correct centre: the image of a circle's centre is the pole of the plane's vanishing line with
   respect to the conic, ``c = C^{-1} n`` (n = board normal in {C}), iterated with the PnP pose;
5. the plausibility checks (PnP residual of the refined centres) are applied after the refinement;
6. the board's outer outline (:func:`_board_outline`): the target's sides projected through the PnP pose and
   re-measured by short perpendicular profiles (sub-pixel, mid-contrast), one robust line per side in undistorted
   normalised coordinates -- the board outline as an extra image-side constraint (issue 10).
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from ._validate import FusionError, positive
from .camera import CameraIntrinsics, check_image, project_points, reprojection_error
from .geometry import transform_points
from .image_target import _grey, camera_target_pose
from .target import CircleTarget, sort_anticlockwise

__all__ = ["ImageHoles", "detect_holes_image"]


@dataclass(frozen=True)
class ImageHoles:
    """Hole centres in an image (projective-correct, px), their 1-sigma (px), conics and the board mask.

    Attributes
    ----------
    centres : np.ndarray
        (n, 2) px, anticlockwise from the lower left.
    sigma_px : np.ndarray
        (n,) 1-sigma of each centre (from the edge residuals).
    conics : np.ndarray
        (n, 3, 3) conic of each outline in normalised coordinates.
    ellipse_centres : np.ndarray
        (n, 2) px, centres of the fitted ellipses (biased on a tilted board).
    edge_rms_px : np.ndarray
        (n,) RMS distance of the sub-pixel edges to their ellipse.
    n_edges : np.ndarray
        (n,) sub-pixel edge points per outline.
    pnp_residual_px : float
        After refinement.
    T_cam_target : np.ndarray
        PnP pose from the refined centres.
    board_mask : np.ndarray
        (H, W) bool, the bright board region (holes excluded).
    n_candidates : int
    edge_xy : np.ndarray
        (E, 2) sub-pixel outline points, undistorted normalised coordinates.
    edge_hole : np.ndarray
        (E,) hole index (target order) of each outline point.
    outline_xy : np.ndarray
        (G, 2) sub-pixel points of the board's outer outline, undistorted normalised coordinates (beyond the
        thesis); empty when the outline was not found.
    outline_side : np.ndarray
        (G,) int, 0 = a left/right side (``|x_B| = W/2``), 1 = a bottom/top side (``|y_B| = H/2``) -- the
        convention of ``PoseObservation.border_side``.
    outline_sigma_px : float
        Robust RMS of the outline points about their side's fitted line, px (NaN without outline points).
    outline_sides : tuple of str
        The sides kept, from ``("left", "right", "bottom", "top")``.
    outline_face : np.ndarray
        (G,) int, the face whose edge the point lies on: 0 = front face (``z_B = 0``), 1 = back face
        (``z_B = -thickness``). On a thick board the image silhouette is the union of both faces: a side whose
        wall the camera sees (the camera lies beyond that side's line, e.g. ``x_C^B > W/2``) shows the back
        face's edge, every other side the front face's edge (the back edge is hidden behind the board).
        Always 0 for a thin board.
    outline_reason : str
        Why sides were dropped or the outline failed ("" when all four sides were kept).
    """

    centres: np.ndarray          # (n, 2) px, anticlockwise from the lower left
    sigma_px: np.ndarray         # (n,) 1-sigma of each centre (from the edge residuals)
    conics: np.ndarray           # (n, 3, 3) conic of each outline in normalised coordinates
    ellipse_centres: np.ndarray  # (n, 2) px, centres of the fitted ellipses (biased on a tilted board)
    edge_rms_px: np.ndarray      # (n,) RMS distance of the sub-pixel edges to their ellipse
    n_edges: np.ndarray          # (n,) sub-pixel edge points per outline
    pnp_residual_px: float       # after refinement
    T_cam_target: np.ndarray     # PnP pose from the refined centres
    board_mask: np.ndarray       # (H, W) bool, the bright board region (holes excluded)
    n_candidates: int
    edge_xy: np.ndarray = None   # (E, 2) sub-pixel outline points, undistorted normalised coordinates
    edge_hole: np.ndarray = None  # (E,) hole index (target order) of each outline point
    outline_xy: np.ndarray = None     # (G, 2) board-outline points, undistorted normalised coordinates
    outline_side: np.ndarray = None   # (G,) 0 = left/right (|x_B| = W/2), 1 = bottom/top (|y_B| = H/2)
    outline_sigma_px: float = None    # robust RMS of the outline points about their side's line, px
    outline_sides: tuple = None       # sides kept, e.g. ("left", "right", "bottom", "top")
    outline_face: np.ndarray = None   # (G,) 0 = front-face edge (z_B = 0), 1 = back-face edge (z_B = -t)
    outline_reason: str = None        # why sides were dropped / the outline failed ("" = all four kept)


def _ellipse_candidates(small, rmin, rmax):
    import cv2

    edges = cv2.Canny(small, 30, 90)
    contours, _ = cv2.findContours(edges, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    out = []
    for cnt in contours:
        if len(cnt) < 16:
            continue
        (cx, cy), (a, b), ang = cv2.fitEllipse(cnt)
        major, minor = max(a, b) / 2, min(a, b) / 2
        if not (0.8 * rmin <= major <= 1.25 * rmax) or minor < 0.3 * major or minor < 3:
            continue
        p = cnt.reshape(-1, 2).astype(float) - [cx, cy]
        t = np.radians(ang)
        x = p[:, 0] * np.cos(t) + p[:, 1] * np.sin(t)
        y = -p[:, 0] * np.sin(t) + p[:, 1] * np.cos(t)
        rho = np.hypot(x / (a / 2), y / (b / 2))
        if np.median(np.abs(rho - 1)) > 0.04:
            continue
        cover = np.unique(np.floor((np.arctan2(y / b, x / a) + np.pi) / (2 * np.pi) * 16)).size
        if cover < 13:
            continue
        out.append((cx, cy, major, minor, len(cnt)))
    out.sort(key=lambda c: -c[4])
    kept = []
    for c in out:                                    # one candidate per outline (Canny gives inner/outer)
        if all(np.hypot(c[0] - k[0], c[1] - k[1]) > 0.5 * min(c[3], k[3]) for k in kept):
            kept.append(c)
    return [(c[0], c[1], np.sqrt(c[2] * c[3])) for c in kept]


def _profile_edges(img, c, r, n_rays=96):
    """Sub-pixel edge points of the outline around ``c`` (px): mid-contrast crossings of radial profiles."""
    import cv2

    ang = np.linspace(0, 2 * np.pi, n_rays, endpoint=False)
    s = np.arange(0.45, 1.8, 0.5 / max(r, 1.0)) * r                  # samples every 0.5 px
    dx, dy = np.cos(ang), np.sin(ang)
    mx = (c[0] + dx[:, None] * s[None, :]).astype(np.float32)
    my = (c[1] + dy[:, None] * s[None, :]).astype(np.float32)
    prof = cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(float)
    i_in = np.median(prof[:, :max(3, len(s) // 8)])
    i_out = np.median(prof[:, -max(3, len(s) // 8):])
    if abs(i_out - i_in) < 12:
        return np.zeros((0, 2)), i_in, i_out
    sgn = np.sign(i_out - i_in)
    n8 = max(3, len(s) // 8)
    mids = 0.5 * (np.median(prof[:, :n8], axis=1) + np.median(prof[:, -n8:], axis=1))   # local mid-contrast
    pts = []
    for k in range(n_rays):
        p = sgn * (prof[k] - mids[k])
        idx = np.nonzero((p[:-1] < 0) & (p[1:] >= 0))[0]
        if idx.size == 0:
            continue
        j = idx[0]
        frac = -p[j] / (p[j + 1] - p[j])
        rr = s[j] + frac * (s[j + 1] - s[j])
        pts.append((c[0] + dx[k] * rr, c[1] + dy[k] * rr))
    return np.array(pts).reshape(-1, 2), i_in, i_out


def _fit_conic(xy):
    """Conic ``x^T C x = 0`` through normalised points (direct ellipse fit, Fitzgibbon) and its RMS (units of xy)."""
    import cv2

    m = xy.mean(axis=0)
    sc = 1.0 / max(np.std(xy), 1e-12)
    q = (xy - m) * sc
    (ex, ey), (a, b), ang = cv2.fitEllipseDirect(q.astype(np.float64).reshape(-1, 1, 2).astype(np.float32))
    t = np.radians(ang)
    R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    D = np.diag([1 / (a / 2) ** 2, 1 / (b / 2) ** 2])
    A = R @ D @ R.T                                            # (p - e)^T A (p - e) = 1 in q coordinates
    e = np.array([ex, ey])
    # back to xy: p = (x - m) sc
    A_xy = A * sc * sc
    e_xy = e / sc + m
    C = np.zeros((3, 3))
    C[:2, :2] = A_xy
    C[:2, 2] = C[2, :2] = -A_xy @ e_xy
    C[2, 2] = e_xy @ A_xy @ e_xy - 1.0
    d = xy - e_xy
    rho = np.sqrt(np.einsum("ij,jk,ik->i", d, A_xy, d))
    # radial distance to the ellipse ~ (rho - 1) * |d| / rho
    res = (rho - 1.0) * np.linalg.norm(d, axis=1) / np.maximum(rho, 1e-12)
    return C, e_xy, float(np.sqrt(np.mean(res ** 2)))


def _board_mask(grey, centres, radii, i_hole, i_board, roi=None):
    """The bright (board-coloured) connected region around the holes, searched inside ``roi`` = (u0, v0, u1,
    v1) px (the projected board with a margin; the whole image when None)."""
    import cv2

    h, w = grey.shape
    u0, v0, u1, v1 = (0, 0, w, h) if roi is None else roi
    sub = grey[v0:v1, u0:u1]
    thr = 0.5 * (i_hole + i_board)
    m = (sub > thr) if i_board > i_hole else (sub < thr)
    n, lab = cv2.connectedComponents(m.astype(np.uint8), connectivity=8)
    keep = np.zeros(n, bool)
    for c, r in zip(centres, radii):
        for a in np.linspace(0, 2 * np.pi, 12, endpoint=False):
            u, v = int(round(c[0] + 1.6 * r * np.cos(a))) - u0, int(round(c[1] + 1.6 * r * np.sin(a))) - v0
            if 0 <= u < sub.shape[1] and 0 <= v < sub.shape[0] and lab[v, u] > 0:
                keep[lab[v, u]] = True
    out = np.zeros((h, w), bool)
    out[v0:v1, u0:u1] = keep[lab]
    return out


def detect_holes_image(image, intr: CameraIntrinsics, target: CircleTarget = CircleTarget(), *,
                       distance_range=(0.7, 7.0), downscale: int = 2, max_pnp_residual_px: float = 2.0,
                       iterations: int = 3, outline: bool = True,
                       outline_min_contrast: float = 12.0, method: str = "plain",
                       checker_square_m: float | None = None) -> ImageHoles:
    """Find and measure the target's holes in an image (beyond the thesis; replaces Sec. F.2.1's Hough step).

    Parameters
    ----------
    image : (H, W[, 3]) array
        BGR or grey image of the size of ``intr``.
    intr : CameraIntrinsics
        The camera.
    target : CircleTarget
        The board.
    distance_range : (float, float)
        Distances (m) at which the target is searched (sets the hole sizes in px).
    downscale : int
        Candidate search on an image downscaled by this factor.
    max_pnp_residual_px : float
        Plausibility check applied *after* refinement: RMS PnP residual of the refined centres, px.
    iterations : int
        Pose / projective-centre iterations.
    outline : bool
        Also measure the board's outer outline (beyond the thesis, see :func:`_board_outline`); a failed outline
        never fails the detection -- it leaves empty ``outline_*`` arrays and says why in ``outline_reason``.
    outline_min_contrast : float
        Smallest board-vs-background step (grey levels of the 8-bit image, > 0) for an outline profile to count
        and for a side to be kept (default 12, as for the hole outlines).
    method : str
        ``"plain"`` (default): this detector, made for a plain board round each hole; ``"board_first"``: the
        detector for printed boards before textured scenes, :func:`flexlib.fusion.holes_board.detect_holes_board_first`
        (issue 20), with ``distance_range``, ``checker_square_m``, ``outline`` and ``outline_min_contrast``
        passed on (``downscale``, ``max_pnp_residual_px`` and ``iterations`` are this detector's own).
    checker_square_m : float, optional
        ``method="board_first"`` only: the square size of a checkerboard printed on the board, m.

    Returns
    -------
    ImageHoles

    Raises
    ------
    FusionError
        Too few candidates, or no set of them fits the target after refinement.
    """
    import cv2

    if method == "board_first":
        from .holes_board import detect_holes_board_first

        return detect_holes_board_first(image, intr, target, checker_square_m=checker_square_m,
                                        distance_range=distance_range, outline=outline,
                                        outline_min_contrast=outline_min_contrast)
    if method != "plain":
        raise FusionError(f"method must be 'plain' or 'board_first', got {method!r}")
    img = check_image(image, intr)
    if not isinstance(target, CircleTarget):
        raise FusionError(f"target must be a CircleTarget, got {type(target).__name__}")
    if not isinstance(outline, (bool, np.bool_)):
        raise FusionError(f"outline must be True or False, got {outline!r}")
    outline_min_contrast = positive("outline_min_contrast", outline_min_contrast)
    zmin, zmax = distance_range
    if not (0 < zmin < zmax):
        raise FusionError(f"distance_range must be (zmin, zmax) with 0 < zmin < zmax, got {distance_range!r}")
    grey = _grey(img)
    f = 0.5 * (intr.fx + intr.fy)
    small = cv2.resize(grey, None, fx=1 / downscale, fy=1 / downscale, interpolation=cv2.INTER_AREA) \
        if downscale > 1 else grey
    small = cv2.GaussianBlur(small, (0, 0), 1.0)
    rmin = max(f * target.min_radius / zmax / downscale, 3.0)
    rmax = f * target.max_radius / zmin / downscale
    cand = _ellipse_candidates(small, rmin, rmax)
    hough = cv2.HoughCircles(small, cv2.HOUGH_GRADIENT, dp=1, minDist=max(2 * rmin, 4), param1=80, param2=30,
                             minRadius=int(rmin), maxRadius=int(np.ceil(rmax)))
    if hough is not None:
        for hx, hy, hr in hough[0][:12]:
            if all(np.hypot(hx - c[0], hy - c[1]) > 0.5 * min(hr, c[2]) for c in cand):
                cand.append((float(hx), float(hy), float(hr)))
    cand = np.array(cand[:14], float).reshape(-1, 3)
    cand[:, :3] *= downscale
    cand[:, :2] += (downscale - 1) / 2.0
    n_h = target.n_holes
    if len(cand) < n_h:
        raise FusionError(f"found {len(cand)} hole candidate(s) in the image, need the target's {n_h}")
    rel_r = target.radii() / target.radii().mean()
    ranked = []
    for combo in combinations(range(len(cand)), n_h):
        c = cand[list(combo)]
        c = c[sort_anticlockwise(np.column_stack([c[:, 0], -c[:, 1]]))]
        rr = c[:, 2] / c[:, 2].mean()
        if np.max(np.abs(rr / rel_r - 1)) > 0.45:
            continue
        _, res = camera_target_pose(c[:, :2], intr, target)
        ranked.append((res, c))
    if not ranked:
        raise FusionError(f"found {len(cand)} hole candidate(s) but no {n_h} of similar size")
    ranked.sort(key=lambda x: x[0])
    gf = cv2.GaussianBlur(grey, (0, 0), 0.8).astype(np.float32)
    last = None
    for res0, c in ranked[:3]:                 # refine the best few; checks come after the refinement
        try:
            out = _refine(gf, grey, c, intr, target, iterations)
        except FusionError as exc:
            last = str(exc)
            continue
        if out.pnp_residual_px <= max_pnp_residual_px:
            ol = _outline_fields(gf, intr, target, out.T_cam_target, outline_min_contrast) if outline \
                else _no_outline("outline not requested")
            return ImageHoles(**{**out.__dict__, "n_candidates": len(cand), **ol})
        last = f"PnP residual after refinement {out.pnp_residual_px:.2f} px > {max_pnp_residual_px} px"
    raise FusionError(f"found {len(cand)} hole candidate(s) in the image but none fits the target after "
                      f"refinement ({last})")


def _refine(gf, grey, c, intr, target, iterations):
    conics, ecs, rms, nedge, sig, exy, eh = [], [], [], [], [], [], []
    f = 0.5 * (intr.fx + intr.fy)
    i_holes, i_boards = [], []
    for ci in c:
        pts, i_in, i_out = _profile_edges(gf, ci[:2], ci[2])
        if len(pts) < 24:
            raise FusionError(f"hole outline near ({ci[0]:.0f}, {ci[1]:.0f}) px: {len(pts)} sub-pixel edge "
                              f"points, too little contrast")
        # second pass around the refined ellipse centre
        xy = intr.undistort_pixels(pts)
        C, e, r_n = _fit_conic(xy)
        ec = project_points([[e[0], e[1], 1.0]], intr)[0]
        pts, i_in, i_out = _profile_edges(gf, ec, ci[2])
        if len(pts) < 24:
            raise FusionError("hole outline lost in the second refinement pass")
        xy = intr.undistort_pixels(pts)
        C, e, r_n = _fit_conic(xy)
        exy.append(xy)
        eh.append(np.full(len(xy), len(conics)))
        conics.append(C)
        ecs.append(project_points([[e[0], e[1], 1.0]], intr)[0])
        rms.append(r_n * f)
        nedge.append(len(pts))
        sig.append(max(r_n * f * np.sqrt(2.0 / len(pts)), 0.03))
        i_holes.append(i_in)
        i_boards.append(i_out)
    ecs = np.array(ecs)
    centres = ecs.copy()
    for _ in range(iterations):
        T, _ = camera_target_pose(centres, intr, target)
        n = T[:3, 2]                                   # board normal in {C}
        new = []
        for C in conics:
            p = np.linalg.solve(C, n)
            new.append(project_points([[p[0] / p[2], p[1] / p[2], 1.0]], intr)[0])
        centres = np.array(new)
    T, res = camera_target_pose(centres, intr, target)
    # the board region is searched in the projected board's bounding box with a 10 % margin (a fifth of the
    # work on a 5 MP image); bright background beyond it cannot join the board's component
    corners = project_points(transform_points(T, target.outline()), intr)
    pad = 0.1 * max(np.ptp(corners[:, 0]), np.ptp(corners[:, 1])) + 8
    h, w = grey.shape
    roi = (int(np.clip(corners[:, 0].min() - pad, 0, w)), int(np.clip(corners[:, 1].min() - pad, 0, h)),
           int(np.clip(corners[:, 0].max() + pad + 1, 0, w)), int(np.clip(corners[:, 1].max() + pad + 1, 0, h)))
    if roi[2] - roi[0] < 8 or roi[3] - roi[1] < 8:
        roi = None
    mask = _board_mask(grey, centres, c[:, 2], float(np.median(i_holes)), float(np.median(i_boards)), roi)
    return ImageHoles(centres, np.array(sig), np.array(conics), ecs, np.array(rms), np.array(nedge), float(res),
                      T, mask, 0, np.concatenate(exy), np.concatenate(eh))


# ----------------------------------------------------------------------------------------------------------
# the board's outer outline (beyond the thesis, issue 10)
_SIDES = ("left", "right", "bottom", "top")


def _no_outline(reason):
    return dict(outline_xy=np.zeros((0, 2)), outline_side=np.zeros(0, int), outline_sigma_px=float("nan"),
                outline_sides=(), outline_face=np.zeros(0, int), outline_reason=reason)


def _outline_fields(gf, intr, target, T, min_contrast):
    """:func:`_board_outline`, with every failure turned into an empty outline and its reason."""
    import cv2

    try:
        return _board_outline(gf, intr, target, T, min_contrast=min_contrast)
    except (ValueError, ArithmeticError, LookupError, np.linalg.LinAlgError, cv2.error) as exc:
        return _no_outline(f"outline detection failed: {type(exc).__name__}: {exc}")


def _line_tls(xy):
    """Centroid and unit normal of the total-least-squares line through 2-D points."""
    cen = xy.mean(axis=0)
    d = xy - cen
    _, vec = np.linalg.eigh(d.T @ d)
    return cen, vec[:, 0]


def _board_outline(gf, intr: CameraIntrinsics, target: CircleTarget, T_cam_target, *, min_contrast: float = 12.0,
                   spacing_px: float = 8.0, corner_skip: float = 0.05, window_frac: float = 0.03,
                   min_window_px: float = 6.0, plateau_px: tuple = (3.0, 6.0), step_px: float = 0.5,
                   min_points: int = 8, min_fraction: float = 0.3) -> dict:
    """Sub-pixel points of the board's outer outline, one robust line per side (beyond the thesis, issue 10).

    Each side of ``target.outline()`` is projected through ``T_cam_target`` (with distortion) and sampled every
    ``spacing_px`` along its image, leaving out ``corner_skip`` of its length at each corner. At each sample a
    straight profile perpendicular to the projected side (``step_px`` samples, all profiles of all sides read
    by one ``cv2.remap``) is searched within ``+-max(min_window_px, window_frac * side length)`` of the
    prediction for the strongest step of the side's sign (board -> background); the board and background
    levels are the medians of the profile between ``plateau_px`` before and after that step, and the edge is
    the crossing of their mean (mid-contrast) by linear interpolation, as for the hole outlines. A profile
    counts only when its step is at least ``min_contrast``: a flat profile (the study images' uniform grey
    outside the rendered window, a side against a background of the board's brightness) has no edge, and a
    profile that leaves the image is not used. Per side, the points are undistorted and a line is fitted in
    normalised coordinates (total least squares), refitted three times without the points farther than
    ``max(3 sigma_MAD, 0.2 px)``; a side with fewer than ``max(min_points, min_fraction * profiles)`` inliers is
    dropped and named in the reason.

    On a thick board the predicted edge is that of the face the camera sees as the silhouette: the back face
    (``z_B = -thickness``) on a side whose wall faces the camera (camera position in {B} beyond the side's
    line), the front face on every other side.

    Parameters
    ----------
    gf : (H, W) float32 array
        Lightly smoothed grey image.
    intr : CameraIntrinsics
        The camera.
    target : CircleTarget
        The board.
    T_cam_target : (4, 4) array
        Board pose in the camera frame (the PnP pose of the holes).
    min_contrast : float
        Smallest step (grey levels) of a profile and of a side's median profile.
    spacing_px : float
        Profile spacing along each side, px.
    corner_skip : float
        Fraction of each side left out at each corner.
    window_frac, min_window_px : float
        Search half-window ``max(min_window_px, window_frac * side length in px)``.
    plateau_px : (float, float)
        Distance range (px) from the step where the board / background levels are read.
    step_px : float
        Sample step along a profile, px.
    min_points : int
        Fewest inlier points per side.
    min_fraction : float
        Fewest inliers per side as a fraction of its profiles.

    Returns
    -------
    dict
        The ``outline_*`` fields of :class:`ImageHoles`.
    """
    import cv2

    T = np.asarray(T_cam_target, float)
    R, t = T[:3, :3], T[:3, 3]
    W2, H2, th = target.width / 2, target.height / 2, float(target.thickness)
    cam_b = -R.T @ t                                           # camera centre in {B}
    geo = {"left": ((-W2, -H2), (-W2, H2), (-1.0, 0.0), 0), "right": ((W2, -H2), (W2, H2), (1.0, 0.0), 0),
           "bottom": ((-W2, -H2), (W2, -H2), (0.0, -1.0), 1), "top": ((-W2, H2), (W2, H2), (0.0, 1.0), 1)}
    h_img, w_img = gf.shape
    a1, a2 = (int(round(p / step_px)) for p in plateau_px)
    reasons = []
    sides = []                                                 # (name, kind, face, uv0 (n,2), normal (n,2), w)
    for name in _SIDES:
        a, b, n_out, kind = geo[name]
        half = W2 if kind == 0 else H2
        face = int(th > 0 and float(np.dot(cam_b[:2], n_out)) > half)
        z = -th if face else 0.0
        a3, b3, n3 = np.array([a[0], a[1], z]), np.array([b[0], b[1], z]), np.array([n_out[0], n_out[1], 0.0])
        ends = np.array([a3, b3]) @ R.T + t
        if np.any(ends[:, 2] <= 0):
            reasons.append(f"{name}: behind the camera")
            continue
        uv_e = project_points(ends, intr)
        length = float(np.linalg.norm(uv_e[1] - uv_e[0]))
        n = int((1 - 2 * corner_skip) * length / spacing_px)
        if n < min_points:
            reasons.append(f"{name}: {length:.0f} px long, too short")
            continue
        sp = np.linspace(corner_skip, 1 - corner_skip, n)[:, None]
        pts = a3 + sp * (b3 - a3)
        eps = 1e-3 * max(W2, H2)
        tri = np.concatenate([pts, pts + eps * (b3 - a3) / np.linalg.norm(b3 - a3), pts + eps * n3]) @ R.T + t
        if np.any(tri[:, 2] <= 0):
            reasons.append(f"{name}: behind the camera")
            continue
        uv = project_points(tri, intr).reshape(3, n, 2)
        tan = uv[1] - uv[0]
        tan /= np.linalg.norm(tan, axis=1, keepdims=True)
        nrm = np.column_stack([-tan[:, 1], tan[:, 0]])
        nrm *= np.sign(np.sum(nrm * (uv[2] - uv[0]), axis=1))[:, None]        # outwards
        sides.append((name, kind, face, uv[0], nrm, max(min_window_px, window_frac * length)))
    if not sides:
        return _no_outline("; ".join(reasons))
    # one remap for every profile of every side
    w_max = max(sd[5] for sd in sides)
    k_half = int(np.ceil(w_max / step_px)) + a2 + 2
    off = np.arange(-k_half, k_half + 1) * step_px                            # (K,) px, + = outwards
    uv0 = np.concatenate([sd[3] for sd in sides])
    nrm = np.concatenate([sd[4] for sd in sides])
    wins = np.concatenate([np.full(len(sd[3]), sd[5]) for sd in sides])
    sid = np.concatenate([np.full(len(sd[3]), k) for k, sd in enumerate(sides)])
    mx = (uv0[:, 0:1] + nrm[:, 0:1] * off[None, :]).astype(np.float32)
    my = (uv0[:, 1:2] + nrm[:, 1:2] * off[None, :]).astype(np.float32)
    inside = (mx >= 0) & (mx <= w_img - 1) & (my >= 0) & (my <= h_img - 1)
    prof = cv2.remap(gf, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(float)
    k_mid = k_half
    P, K = prof.shape
    # sign of the step of each side: background minus board (medians of the two halves of the window)
    lo, hi = prof[:, :k_mid - a1].mean(axis=1), prof[:, k_mid + a1 + 1:].mean(axis=1)
    sgn = np.ones(P)
    for k in range(len(sides)):
        m = sid == k
        sgn[m] = 1.0 if np.median(hi[m] - lo[m]) >= 0 else -1.0
    grad = sgn[:, None] * np.diff(prof, axis=1)                                # (P, K-1), between j and j+1
    off_mid = 0.5 * (off[:-1] + off[1:])
    grad[np.abs(off_mid)[None, :] > wins[:, None]] = -np.inf
    j = np.argmax(grad, axis=1)                                                # step between samples j, j+1
    rows = np.arange(P)[:, None]
    idx_in = j[:, None] - np.arange(a1, a2 + 1)[None, :]
    idx_out = j[:, None] + 1 + np.arange(a1, a2 + 1)[None, :]
    lv_in = np.median(prof[rows, idx_in], axis=1)
    lv_out = np.median(prof[rows, idx_out], axis=1)
    contrast = sgn * (lv_out - lv_in)
    in_image = np.all(inside | (np.abs(off)[None, :] > wins[:, None] + plateau_px[1] + step_px), axis=1)
    ok = (contrast >= min_contrast) & in_image & (idx_in.min(axis=1) >= 0) & (idx_out.max(axis=1) <= K - 1)
    mid = 0.5 * (lv_in + lv_out)
    r_rel = np.arange(-a1, a1 + 1)
    loc = np.clip(j[:, None] + r_rel[None, :], 0, K - 1)
    q = sgn[:, None] * (prof[rows, loc] - mid[:, None])                        # (P, 2 a1 + 1)
    cross = (q[:, :-1] < 0) & (q[:, 1:] >= 0)
    dist = np.where(cross, np.abs(r_rel[:-1])[None, :], np.inf)    # r = 0: the strongest step itself
    c = np.argmin(dist, axis=1)
    ok &= np.isfinite(dist[np.arange(P), c])
    q0, q1 = q[np.arange(P), c], q[np.arange(P), c + 1]
    frac = -q0 / np.where(q1 - q0 == 0, 1.0, q1 - q0)
    pos = off[np.clip(j + r_rel[c], 0, K - 1)] + frac * step_px
    edge_uv = uv0 + pos[:, None] * nrm
    f = 0.5 * (intr.fx + intr.fy)
    xy_all = intr.undistort_pixels(edge_uv[ok]) if ok.any() else np.zeros((0, 2))
    ok_idx = np.nonzero(ok)[0]
    out_xy, out_side, out_face, res_all, kept = [], [], [], [], []
    for k, (name, kind, face, u0, _, _) in enumerate(sides):
        n_prof = len(u0)
        sel = sid[ok_idx] == k
        xy = xy_all[sel]
        need = max(min_points, int(np.ceil(min_fraction * n_prof)))
        seen = (sid == k) & in_image
        if not seen.any():
            reasons.append(f"{name}: outside the image")
            continue
        med_c = float(np.median(contrast[seen]))
        if med_c < min_contrast or len(xy) < need:
            reasons.append(f"{name}: no contrast (median step {med_c:.1f} < {min_contrast:g} grey levels, "
                           f"{len(xy)} of {n_prof} profiles with an edge)" if med_c < min_contrast else
                           f"{name}: {len(xy)} of {n_prof} profiles with an edge, need {need}")
            continue
        inl = np.ones(len(xy), bool)
        for _ in range(3):
            cen, nv = _line_tls(xy[inl])
            r = (xy - cen) @ nv
            med = np.median(r[inl])
            s_mad = 1.4826 * np.median(np.abs(r[inl] - med))
            inl = np.abs(r - med) <= max(3 * s_mad, 0.2 / f)
            if inl.sum() < need:
                break
        if inl.sum() < need:
            reasons.append(f"{name}: {int(inl.sum())} of {n_prof} points on a line, need {need}")
            continue
        cen, nv = _line_tls(xy[inl])
        res_all.append(((xy[inl] - cen) @ nv) * f)
        out_xy.append(xy[inl])
        out_side.append(np.full(int(inl.sum()), kind))
        out_face.append(np.full(int(inl.sum()), face))
        kept.append(name)
    if not kept:
        return _no_outline("; ".join(reasons) or "no side found")
    res = np.concatenate(res_all)
    return dict(outline_xy=np.concatenate(out_xy), outline_side=np.concatenate(out_side).astype(int),
                outline_sigma_px=float(np.sqrt(np.mean(res ** 2))), outline_sides=tuple(kept),
                outline_face=np.concatenate(out_face).astype(int), outline_reason="; ".join(reasons))
