"""Board-first detection of the target's holes on printed boards before textured scenes (beyond the thesis).

:func:`detect_holes_image` assumes a plain board round each hole and a uniform hole interior; on a board printed up
to the rims (a checkerboard, text, logos) before a street scene it finds the holes in few images and can return a
wrong set of four (issue 20). This detector finds the board first and only then the holes:

* **board first** -- with ``checker_square_m`` given, ``cv2.findChessboardCornersSBWithMeta`` finds any block of
  at least 3 x 3 inner corners of the printed checkerboard (holes and all: only the block is needed) on a 2x
  downscaled image; its PnP pose (known square size) predicts where holes may lie: the board centre sits on the
  half-square lattice of the block, in one of four 90-degree orientations, so the candidate hole sets are finite
  and a quick ray test at each predicted rim ranks them -- no hole has to be "found" by a circle detector;
* **candidates** (when no checkerboard is in view: its squares form scaled copies of the hole pattern that pass
  every rim test, so where one is seen only the board-first route may answer) -- every circle
  ``cv2.HoughCircles`` gives (up to ``max_candidates``, not a handful) plus closed-contour ellipses, each kept
  only if a quick ray test finds a rim round most of it; sets of n are ranked by how well an affine image of the
  target's pattern fits them, and the best few are verified;
* **outline** (:mod:`.board_outline`; where neither route above gives a verified set -- a text print whose rims
  text crosses, circles of the pattern's shape elsewhere -- and also where a checkerboard is in view but its pose
  fails) -- straight lines (LSD) of the board's sides, three of them (a U-shape) give the board's pose at its known
  size in closed form; the holes it predicts are ranked by the quick ray test and the best 3 verified. The holes'
  radius is tied to the board's size here, so checkerboard squares cannot stand in for them as they can for free
  circle candidates; a set must also put at least 3 of the board's sides (searched within 6 px) within 1.5 px of
  where its holes' pose puts them -- about 3 sigma of a side predicted from four centres of 0.2 px noise twice as
  far out: a rim fitted to another edge can tilt the pose so that the four centres still fit, the outline not;
* **verification**, the same for every route: every rim is fitted ray by ray in the board plane under the current
  pose (:func:`.rim_fit.fit_rim`: per-ray contrast test, RANSAC then a Huber circle fit), the projected circle
  centres give a new PnP pose, twice. A set is returned only if each rim has edges on enough rays round enough of
  its circumference, its RMS and its radius agree with the target and the stated noise, the PnP residual of the
  centres passes a chi-square test at the stated centre noise, the board faces the camera at a plausible distance
  and -- board first -- the hole pose agrees with the checkerboard's. Two different sets that both pass are
  refused as ambiguous. Every refusal is a :class:`FusionError` naming the reason. The edges of all four rims
  pooled must scatter at most 0.5 px RMS: edges of a fine texture picked within the fit's +-1.2 px window scatter
  about 1.2 / sqrt(3) = 0.69 px;
* **partial rims** (``partial_rims``): where a background of the board's colour hides part of a rim, up to two rims
  may be seen on fewer rays or octants than the above, each only if its centre -- with the radius held at the
  target's, so the two whole rims fix the scale -- is determined to the stated centre noise by the arc's geometry
  and its edges' scatter (``sigma^2 (sum u u^T)^-1`` over the edges' directions ``u``). Such a set must put 2 of
  the board's sides within 1.5 px of where its pose puts them with one partial rim (three whole rims already fix
  the pose and the partial one's centre is tested by the chi-square as a whole one's), 3 with two partial rims or
  on the checkerboard route (whose pose does not tell its placements on the half-square lattice apart). A rim
  with **gaps** (edges in clusters all round it: where the print's light squares meet a background of the board's
  colour) whose angular harmonics fail the whole-rim limit (4 sigma of a rim's edges spread evenly round it) but
  pass the limit of their own least-squares covariance is tested the same way, as a partial rim. A set
  without a checkerboard needs ``min_outline_sides`` sides within those 1.5 px. (Fitting the rims on the colour
  image was tried on the development scenes: it found more rim edges but also texture rims on board-less scenes,
  so the rims are fitted on the grey image.)

The centres are those of the circles fitted in the board plane, projected: the image of each hole's centre, not
the centre of its ellipse (no perspective bias), as :func:`detect_holes_image` gives them.
"""
from __future__ import annotations

import numpy as np

from ._validate import FusionError, positive
from .camera import CameraIntrinsics, check_image, project_points
from .holes_image import ImageHoles, _board_outline, _no_outline, _outline_fields
from .board_outline import _outline_poses, _side_offsets
from .checker_print import _checker_hypotheses, _has_checkerboard, _quick_rims
from .hole_candidates import _candidate_sets, _same_set
from .image_target import _grey, camera_target_pose
from .rim_fit import fit_rim
from .target import CircleTarget, sort_anticlockwise

__all__ = ["detect_holes_board_first"]

# chi-square 99.9 % quantiles for 1-12 degrees of freedom (scipy.stats.chi2.ppf(0.999, dof))
_CHI2_999 = (10.83, 13.82, 16.27, 18.47, 20.52, 22.46, 24.32, 26.12, 27.88, 29.59, 31.26, 32.91)


_SIDE_TOL_PX = 1.5        # largest offset of a board side from where the holes' pose puts it (outline route)
_PARTIAL_MIN_RAYS = 12    # fewest rays of a rim seen in part only (4 per parameter of a free circle)
_MAX_PARTIAL = 2          # at most this many rims of a set seen in part only (two whole ones fix the scale)
# largest RMS of all four rims' edges pooled, px: edges taken at random within the rim fit's +-1.2 px inlier window
# (a fine texture offers one on every ray) scatter about 1.2 / sqrt(3) = 0.69 px RMS, pooled over >= 100 edges
# within a few % of that; a rim localised at the image noise scatters far less (<= 0.36 px pooled on 322 sets
# verified on the development scenes, >= 0.73 px for the sets a board-less stripes background gave)
_MAX_SET_RMS_PX = 0.5


class _Reject(Exception):
    """A hole set that failed verification (internal)."""


def detect_holes_board_first(image, intr: CameraIntrinsics, target: CircleTarget = CircleTarget(), *,
                             checker_square_m: float | None = None, distance_range=(0.7, 7.0),
                             min_contrast: float = 10.0, centre_sigma_px: float = 0.2,
                             min_ray_fraction: float = 0.25, min_coverage: int = 5, radius_tol: float = 0.04,
                             max_edge_rms_px: float = 1.0, max_candidates: int = 120, min_outline_sides: int = 2,
                             outline: bool = True, outline_min_contrast: float = 12.0,
                             outline_route: bool = True, partial_rims: bool = True) -> ImageHoles:
    """Find the target's holes on a printed board before a textured scene: board first, rims ray by ray.

    Beyond the thesis (Sec. F.2.1 takes circle-Hough centres on a plain board); see the module docstring.

    Parameters
    ----------
    image : (H, W[, 3]) array
        BGR or grey image of the size of ``intr``.
    intr : CameraIntrinsics
        The camera.
    target : CircleTarget
        The board.
    checker_square_m : float, optional
        Square size of a checkerboard printed on the board, m, its lines parallel to the board's sides (the
        board-first route); None for a board without one (text, logos, plain): candidates only.
    distance_range : (float, float)
        Distances (m) at which the target is searched.
    min_contrast : float
        Smallest step (grey levels) of a rim edge on one ray.
    centre_sigma_px : float
        The stated noise of a hole centre, px (1 sigma, a floor under each fit's own estimate): the PnP residual
        of the centres must pass a chi-square test at 99.9 % with it.
    min_ray_fraction : float
        Fewest rays with an accepted rim edge, as a fraction of the rays cast.
    min_coverage : int
        Fewest octants (of 8) of each rim holding accepted edges.
    radius_tol : float
        Largest relative difference of a fitted hole radius from the target's (plus 4 sigma of the fit).
    max_edge_rms_px : float
        Largest RMS of the rim edges about their circle, px.
    max_candidates : int
        Largest number of Hough circles taken as candidates.
    min_outline_sides : int
        Candidates route only (no checkerboard to confirm the board): fewest sides of the board's outline that must
        be found where the holes' pose puts them, each within 1.5 px of it (0-4; 0 = no such check).
    outline : bool
        Also measure the board's outer outline (as :func:`detect_holes_image`); never fails the detection.
    outline_min_contrast : float
        Smallest step of an outline profile (grey levels).
    outline_route : bool
        Where the other routes give no verified set and no checkerboard pose is found, also try board poses from
        the board's outline (:mod:`.board_outline`: three straight sides at the board's known size); such a set
        must pass the same verification with at least 3 outline sides (whatever ``min_outline_sides``) and put at
        least 3 sides within 1.5 px of where its holes' pose puts them.
    partial_rims : bool
        Also accept up to two rims seen over part of their circumference only (a background of the board's own
        colour behind the rest of the rim: fewer rays than ``min_ray_fraction`` or fewer octants than
        ``min_coverage``), each on at least 12 rays and only if its centre, with the radius held at the target's,
        is determined to ``centre_sigma_px`` (1-sigma from the arc's geometry and the edges' own scatter); such a set
        must also put at least 2 of the board's sides within 1.5 px of where its pose puts them, 3 with two partial
        rims or on the checkerboard route.

    Returns
    -------
    ImageHoles
        As :func:`detect_holes_image`; ``board_mask`` is the board region predicted from the pose (holes
        excluded), ``n_candidates`` the hole sets tried.

    Raises
    ------
    FusionError
        Bad input; or no set of holes passes the verification (the message says what each route found and why
        its best set was refused); or two different sets pass (ambiguous).
    """
    import cv2

    img = check_image(image, intr)
    if not isinstance(target, CircleTarget):
        raise FusionError(f"target must be a CircleTarget, got {type(target).__name__}")
    if checker_square_m is not None:
        checker_square_m = positive("checker_square_m", checker_square_m)
    for name, v in (("min_contrast", min_contrast), ("centre_sigma_px", centre_sigma_px),
                    ("radius_tol", radius_tol), ("max_edge_rms_px", max_edge_rms_px),
                    ("outline_min_contrast", outline_min_contrast)):
        positive(name, v)
    if not (isinstance(min_ray_fraction, (int, float)) and 0 < min_ray_fraction < 1):
        raise FusionError(f"min_ray_fraction must be in (0, 1), got {min_ray_fraction!r}")
    if isinstance(min_coverage, bool) or not isinstance(min_coverage, (int, np.integer)) or \
            not 1 <= min_coverage <= 8:
        raise FusionError(f"min_coverage must be an integer 1-8, got {min_coverage!r}")
    if isinstance(max_candidates, bool) or not isinstance(max_candidates, (int, np.integer)) or max_candidates < 4:
        raise FusionError(f"max_candidates must be an integer >= 4, got {max_candidates!r}")
    if not isinstance(outline, (bool, np.bool_)):
        raise FusionError(f"outline must be True or False, got {outline!r}")
    if not isinstance(outline_route, (bool, np.bool_)):
        raise FusionError(f"outline_route must be True or False, got {outline_route!r}")
    if not isinstance(partial_rims, (bool, np.bool_)):
        raise FusionError(f"partial_rims must be True or False, got {partial_rims!r}")
    if isinstance(min_outline_sides, bool) or not isinstance(min_outline_sides, (int, np.integer)) or \
            not 0 <= min_outline_sides <= 4:
        raise FusionError(f"min_outline_sides must be an integer 0-4, got {min_outline_sides!r}")
    try:
        zmin, zmax = (float(v) for v in distance_range)
    except (TypeError, ValueError):
        raise FusionError(f"distance_range must be (zmin, zmax) with 0 < zmin < zmax, got {distance_range!r}") \
            from None
    if not (0 < zmin < zmax):
        raise FusionError(f"distance_range must be (zmin, zmax) with 0 < zmin < zmax, got {distance_range!r}")
    grey = _grey(img)
    gf = cv2.GaussianBlur(grey, (0, 0), 0.8).astype(np.float32)
    gfg = gf
    cfg = dict(min_contrast=float(min_contrast), centre_sigma_px=float(centre_sigma_px),
               min_ray_fraction=float(min_ray_fraction), min_coverage=int(min_coverage),
               radius_tol=float(radius_tol), max_edge_rms_px=float(max_edge_rms_px), zrange=(zmin, zmax),
               min_sides=int(min_outline_sides), outline_min_contrast=float(outline_min_contrast),
               partial_rims=bool(partial_rims))
    small = cv2.resize(grey, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
    reasons, tried = [], 0
    passed = []
    if checker_square_m is not None:
        hyps, why = _checker_hypotheses(small, grey, gf, intr, target, checker_square_m, cfg)
        if not hyps:
            reasons.append(f"board first: {why}")
        for T0, T_grid in hyps[:2]:
            tried += 1
            try:
                passed.append(_verify(gf, intr, target, T0, cfg, T_grid))
            except _Reject as exc:
                reasons.append(f"board first: {exc}")
        if hyps and not passed:
            reasons.append(f"board first: checkerboard found, none of its {len(hyps)} hole sets verified")
    checker_seen = not passed and _has_checkerboard(small, grey)
    if checker_seen and checker_square_m is None:
        # a checkerboard's squares form scaled copies of the hole pattern that pass every test of a rim; only
        # its pose at the known square size (or the board's outline at the board's size) tells them apart (the
        # lattice may also be a window grid behind a board of another print: the outline route is still tried)
        reasons.append("a checkerboard is printed on the board, whose squares can mimic the holes; give "
                       "checker_square_m (the board-first route)")
    elif checker_seen:
        # the candidates route is not taken where a checkerboard is in view: its circles are free in size, so the
        # squares' scaled copies of the pattern could pass; the outline route's holes have the board's scale
        reasons.append("candidates: not tried, a checkerboard is in view (its squares can mimic the holes)")
    elif not passed:
        sets, why = _candidate_sets(small, gf, intr, target, cfg, max_candidates)
        if not sets:
            reasons.append(f"candidates: {why}")
        for T0 in sets[:4]:
            tried += 1
            try:
                out = _verify(gf, intr, target, T0, cfg, None)
            except _Reject as exc:
                reasons.append(f"candidates: {exc}")
                continue
            if not any(_same_set(out["centres"], p["centres"]) for p in passed):
                passed.append(out)
        if sets and not passed:
            reasons.append(f"candidates: none of the best {min(len(sets), 4)} of {len(sets)} hole sets verified")
    if not passed and outline_route:
        tried += _outline_route(small, gf, intr, target, cfg, passed, reasons)
    if not passed:
        raise FusionError("no set of the target's holes found: " + "; ".join(dict.fromkeys(reasons)))
    best = passed[0]
    for p in passed[1:]:
        if not _same_set(p["centres"], best["centres"]):
            raise FusionError("ambiguous: two different sets of holes both fit the target (centres "
                              f"{np.round(best['centres'], 1).tolist()} and {np.round(p['centres'], 1).tolist()} px)")
    pre = best.pop("_outline", None)
    ol = (pre or _outline_fields(gfg, intr, target, best["T_cam_target"], outline_min_contrast)) if outline \
        else _no_outline("outline not requested")
    return ImageHoles(**{**best, "n_candidates": tried, **ol})


def _outline_route(small, gf, intr, target, cfg, passed, reasons):
    """Board poses from its outline (:func:`.board_outline._outline_poses`), ranked by a quick ray test at the
    holes they predict, the best 3 verified; appends to ``passed`` / ``reasons``, returns the sets tried."""
    poses, why = _outline_poses(small, intr, target, cfg["zrange"])
    if not poses:
        reasons.append(f"outline: {why}")
        return 0
    score = np.array([_quick_rims(gf, intr, T, target.centres()[:, :2], target.radii(), cfg["min_contrast"])
                      for T in poses])
    # a ranking only (the verification decides): a pose from three sides may put a rim a few px off; ranked by the
    # second weakest hole, as one rim may be seen in part only (a background of the board's colour behind it)
    s2 = np.sort(score, axis=1)[:, 1]
    order = [i for i in np.lexsort((-score.min(axis=1), -s2)) if s2[i] >= 0.15][:3]
    if not order:
        reasons.append(f"outline: {len(poses)} board outline(s), none with a rim at three predicted holes "
                       f"(best: {s2.max():.2f} of the rays)")
    # the route rests on three sides of the board in view: at the verified pose they must be found again
    ocfg = {**cfg, "min_sides": max(cfg["min_sides"], 3)}
    n_passed = len(passed)
    for i in order:
        try:
            out = _verify(gf, intr, target, poses[i], ocfg, None)
        except _Reject as exc:
            reasons.append(f"outline: {exc}")
            continue
        n_ok, msg = _sides_agree(gf, intr, target, out["T_cam_target"], cfg)
        if n_ok < 3:
            reasons.append(f"outline: {msg}")
            continue
        if not any(_same_set(out["centres"], p["centres"]) for p in passed):
            passed.append(out)
    if order and len(passed) == n_passed:
        reasons.append(f"outline: none of the best {len(order)} of {len(poses)} board outlines verified")
    return len(order)


def _sides_agree(gf, intr, target, T, cfg):
    """How many of the board's sides lie within ``_SIDE_TOL_PX`` of where pose ``T`` puts them: (n, message).

    1.5 px is about 3 sigma of a side predicted from four centres of 0.2 px noise twice as far out: a rim drawn onto
    another edge tilts the pose so that the four centres still fit one, not the outline. The sides are searched
    within 6 px of the prediction (not the outline measurement's 3 % of a side: print next to a side must not
    stand in for it)."""
    f = 0.5 * (intr.fx + intr.fy)
    try:
        near = _board_outline(gf, intr, target, T, min_contrast=cfg["outline_min_contrast"], window_frac=0.0,
                              min_window_px=6.0)
    except (ValueError, ArithmeticError, LookupError, np.linalg.LinAlgError) as exc:
        near = _no_outline(f"outline detection failed: {exc}")
    off = _side_offsets(near, T, target, f)
    n_ok = sum(abs(v) <= _SIDE_TOL_PX for v in off.values())
    return n_ok, (f"{n_ok} of the board's sides within {_SIDE_TOL_PX:g} px of where the holes' pose puts them, "
                  f"need 3 (offsets {', '.join(f'{k} {v:+.1f}' for k, v in off.items())} px)")


# ----------------------------------------------------------------------------------------------------------
# verification (both routes)
def _verify(gf, intr, target, T0, cfg, T_grid):
    """Fit every rim under the current pose, re-pose from the centres, check everything; dict or _Reject."""
    try:
        return _verify1(gf, intr, target, T0, cfg, T_grid)
    except FusionError as exc:                       # a degenerate pose on the way (NaN, behind the camera)
        raise _Reject(f"degenerate set ({exc})") from None


def _verify1(gf, intr, target, T0, cfg, T_grid):
    n = target.n_holes
    radii = target.radii()
    nominal = target.centres()[:, :2]
    T = np.asarray(T0, float)
    uv_prev = None
    for it in range(3):
        fits, partial = [], []
        for k in range(n):
            band = ((0.75, 1.25), (0.85, 1.15), (0.9, 1.1))[it]
            fr = fit_rim(gf, intr, T, nominal[k], radii[k], band=band, min_contrast=cfg["min_contrast"],
                         n_rays=96 if it == 0 else 120, seed=k)
            # with the checkerboard's pose to confirm the board, a rim half lost against a background of the
            # board's colour still counts; the first, wide pass only has to find the rim
            need = int(np.ceil((cfg["min_ray_fraction"] * (0.7 if T_grid is not None else 1.0)) * fr.n_total
                               * (0.5 if it == 0 else 1.0)))
            if fr.n_rays < need or (cfg["partial_rims"] and it > 0 and
                                    fr.coverage < cfg["min_coverage"] - (T_grid is not None)):
                # a rim seen over part of its circumference only (a background of the board's colour behind the
                # rest): kept as a partial rim if enough rays carry it (_partial_ok decides at the end)
                if not (cfg["partial_rims"] and it > 0 and fr.n_rays >= max(_PARTIAL_MIN_RAYS, need // 2)):
                    raise _Reject(f"hole {k + 1}: rim edges on {fr.n_rays} of {fr.n_total} rays, need {need} "
                                  f"(contrast >= {cfg['min_contrast']:g} grey levels)" if fr.n_rays < need else
                                  f"hole {k + 1}: rim edges in {fr.coverage} of 8 octants, need "
                                  f"{cfg['min_coverage'] - (T_grid is not None)}")
                partial.append(k)
            elif cfg["partial_rims"] and it > 0 and fr.n_rays >= _PARTIAL_MIN_RAYS and \
                    fr.harmonic_px > max(0.6, 4 * fr.rms_px / np.sqrt(fr.n_rays / 2.0)) and \
                    fr.harmonic_px <= max(0.6, 4 * fr.harmonic_sigma_px):
                # a rim with gaps (a background of the board's colour where the print beside the rim is light:
                # edges in clusters round it): its harmonics are not determined as round a whole rim, so it is
                # tested as a rim seen in part (its centre to the stated noise, the outline to confirm the set)
                partial.append(k)
            fits.append(fr)
        if len(partial) > _MAX_PARTIAL:
            k = partial[int(np.argmin([fits[j].n_rays for j in partial]))]
            raise _Reject(f"hole {k + 1}: rim edges on {fits[k].n_rays} of {fits[k].n_total} rays round "
                          f"{fits[k].coverage} of 8 octants, and {len(partial)} rims seen in part only (at most "
                          f"{_MAX_PARTIAL})")
        # a partial rim's centre with its radius held at the target's (the full rims fix the board's scale): on a
        # short arc the free radius and the centre along the arc's axis trade off, the held radius removes that
        cb = [fr.centre_known_r_b if k in partial else fr.centre_b for k, fr in enumerate(fits)]
        cen = np.array([T[:3, :3] @ np.array([c[0], c[1], 0.0]) + T[:3, 3] for c in cb])
        if np.any(cen[:, 2] <= 0):
            raise _Reject("a hole lies behind the camera")
        uv = project_points(cen, intr)
        T_sample = T
        T, _ = camera_target_pose(uv, intr, target)
        if it >= 1 and uv_prev is not None and np.abs(uv - uv_prev).max() < 0.3:
            break                                              # converged: the third pass would change nothing
        uv_prev = uv
    min_cov = cfg["min_coverage"] - (1 if T_grid is not None else 0)
    for k, fr in enumerate(fits):
        if k in partial:
            _partial_ok(k, fr, cfg)
        elif fr.coverage < min_cov:
            raise _Reject(f"hole {k + 1}: rim edges in {fr.coverage} of 8 octants, need {min_cov}")
        # a partial rim: 4 sigma of the harmonics from their least-squares covariance at the edges' scatter (on
        # a short arc they are not determined, so the test is weak there: the outline must confirm such a set)
        lim_h = max(0.6, 4 * (fr.harmonic_sigma_px if k in partial else fr.rms_px / np.sqrt(fr.n_rays / 2.0)))
        if fr.harmonic_px > lim_h:
            raise _Reject(f"hole {k + 1}: its edges are not a circle (angular harmonic {fr.harmonic_px:.2f} px > "
                          f"{lim_h:.2f} px)")
        if fr.rms_px > cfg["max_edge_rms_px"]:
            raise _Reject(f"hole {k + 1}: rim edges scatter {fr.rms_px:.2f} px RMS about their circle > "
                          f"{cfg['max_edge_rms_px']:g} px")
        s_r = max(fr.rms_px / np.sqrt(fr.n_rays / 2.0) / fr.px_per_m, fr.sigma_radius_m) / radii[k]
        if abs(fr.radius_m / radii[k] - 1) > cfg["radius_tol"] + 4 * s_r:
            raise _Reject(f"hole {k + 1}: radius {fr.radius_m * 1000:.1f} mm, the target's is "
                          f"{radii[k] * 1000:.1f} mm")
    n_e = np.array([fr.n_rays for fr in fits], float)
    pooled = float(np.sqrt(np.sum(n_e * np.array([fr.rms_px for fr in fits]) ** 2) / n_e.sum()))
    if pooled > _MAX_SET_RMS_PX:
        raise _Reject(f"the rims' edges scatter {pooled:.2f} px RMS pooled over the four holes > {_MAX_SET_RMS_PX:g} px "
                      "(edges of a texture within the fit's window, not rims)")
    proj = project_points(target.centres() @ T[:3, :3].T + T[:3, 3], intr) if T[2, 3] > 0 else uv + np.inf
    res = np.linalg.norm(proj - uv, axis=1)
    sig = np.maximum([fr.sigma_known_r_px if k in partial else fr.sigma_centre_px for k, fr in enumerate(fits)],
                     cfg["centre_sigma_px"])
    dof = max(2 * n - 6, 1)
    chi = float(np.sum((res / sig) ** 2))
    if not np.isfinite(chi) or chi > _CHI2_999[min(dof, 12) - 1]:
        raise _Reject(f"PnP residual of the centres {np.sqrt(np.mean(res ** 2)):.2f} px RMS: chi2 {chi:.1f} > "
                      f"{_CHI2_999[min(dof, 12) - 1]} ({dof} dof, centre noise {cfg['centre_sigma_px']:g} px)")
    z = T[2, 3]
    if not (cfg["zrange"][0] <= z <= cfg["zrange"][1]):
        raise _Reject(f"board {z:.2f} m away, outside the searched {cfg['zrange']} m")
    cosv = -T[:3, 2] @ T[:3, 3] / np.linalg.norm(T[:3, 3])
    if cosv < np.cos(np.radians(75)):
        raise _Reject("the board does not face the camera (more than 75 deg from face-on)")
    if T_grid is not None:
        dR = np.degrees(np.arccos(np.clip((np.trace(T_grid[:3, :3].T @ T[:3, :3]) - 1) / 2, -1, 1)))
        dt = np.linalg.norm(T_grid[:3, 3] - T[:3, 3])
        if dR > 2.0 or dt > 0.02 * z + 0.01:
            raise _Reject(f"the hole pose disagrees with the checkerboard's ({dR:.1f} deg, {dt * 100:.1f} cm)")
    # report the holes anticlockwise from the lower left as seen (as detect_holes_image does) where the target's
    # symmetry allows it: the relabelled set must pass the same test
    perm = sort_anticlockwise(np.column_stack([uv[:, 0], -uv[:, 1]]))
    if np.any(perm != np.arange(n)):
        T2, _ = camera_target_pose(uv[perm], intr, target)
        if T2[2, 3] > 0:
            res2 = np.linalg.norm(project_points(target.centres() @ T2[:3, :3].T + T2[:3, 3], intr) - uv[perm], axis=1)
            if float(np.sum((res2 / sig[perm]) ** 2)) <= _CHI2_999[min(dof, 12) - 1]:
                uv, T, res, fits = uv[perm], T2, res2, [fits[i] for i in perm]
    out = _result(gf.shape[:2], intr, target, T, T_sample, uv, fits, res)
    # without a printed pattern to confirm the board, its outline must be where the pose puts it: sides found
    # within 6 px of the prediction, each within 1.5 px of it (_sides_agree). One partial rim: the three whole ones
    # already fix the pose (6 coordinates) and the partial one, determined to the stated noise, is tested by the
    # chi-square as a whole one's centre; two partial rims, or a checkerboard's pose (which does not tell its
    # placements on the half-square lattice apart): 3 sides
    if partial:
        need_sides = 3 if (len(partial) >= 2 or T_grid is not None) else max(cfg["min_sides"], 2)
    else:
        need_sides = cfg["min_sides"] if T_grid is None else 0
    if need_sides:
        n_ok, msg = _sides_agree(gf, intr, target, T, cfg)
        if n_ok < need_sides:
            what = f"rims of hole(s) {', '.join(str(k + 1) for k in partial)} seen in part only, and " if partial \
                else "board outline: "
            raise _Reject(what + msg.replace("need 3", f"need {need_sides}"))
    if T_grid is None and cfg["min_sides"] > 0:
        ol = _outline_fields(gf, intr, target, T, cfg["outline_min_contrast"])
        if len(ol["outline_sides"]) < cfg["min_sides"]:
            raise _Reject(f"board outline: {len(ol['outline_sides'])} of 4 sides where the holes' pose puts them, "
                          f"need {cfg['min_sides']} ({ol['outline_reason']})")
        out["_outline"] = ol
    return out


def _partial_ok(k, fr, cfg):
    """A rim seen over part of its circumference only counts if its centre is still determined: with the radius
    held at the target's, the centre's 1-sigma from the arc's geometry and the edges' own scatter
    (:attr:`.RimFit.sigma_known_r_px`) is at most the stated centre noise, and the edges fit that circle about as
    well as a free one (their RMS about it within ``max_edge_rms_px``)."""
    if fr.sigma_known_r_px > cfg["centre_sigma_px"]:
        raise _Reject(f"hole {k + 1}: rim seen on {fr.n_rays} rays round {fr.coverage} of 8 octants only, its centre "
                      f"not determined to the centre noise ({fr.sigma_known_r_px:.2f} px > "
                      f"{cfg['centre_sigma_px']:g} px 1-sigma)")
    if fr.rms_known_r_px > cfg["max_edge_rms_px"]:
        raise _Reject(f"hole {k + 1}: rim seen in part only, its edges scatter {fr.rms_known_r_px:.2f} px RMS about "
                      f"the circle of the target's radius > {cfg['max_edge_rms_px']:g} px")


def _result(shape, intr, target, T, T_sample, uv, fits, res):
    import cv2

    f = 0.5 * (intr.fx + intr.fy)
    conics, ecs = [], []
    R, t = T_sample[:3, :3], T_sample[:3, 3]
    Hm = np.column_stack([R[:, 0], R[:, 1], t])                   # board (x, y, 1) -> normalised image
    Hi = np.linalg.inv(Hm)
    for fr in fits:
        cx, cy = fr.centre_b
        Cb = np.array([[1.0, 0, -cx], [0, 1.0, -cy], [-cx, -cy, cx * cx + cy * cy - fr.radius_m ** 2]])
        C = Hi.T @ Cb @ Hi
        e = -np.linalg.solve(C[:2, :2], C[:2, 2])                 # ellipse centre, normalised
        val = np.array([e[0], e[1], 1.0]) @ C @ np.array([e[0], e[1], 1.0])
        C = C / abs(val)                                          # -1 at the ellipse centre (negative inside)
        if C[2, 2] > 0 and np.array([e[0], e[1], 1.0]) @ C @ np.array([e[0], e[1], 1.0]) > 0:
            C = -C
        conics.append(C)
        ecs.append(project_points([[e[0], e[1], 1.0]], intr)[0])
    # the board region predicted from the pose, holes cut out
    h, w = shape
    W2, H2 = target.width / 2, target.height / 2
    s = np.linspace(-1, 1, 41)
    edge = np.concatenate([np.column_stack([W2 * s, -H2 + 0 * s]), np.column_stack([W2 + 0 * s, H2 * s]),
                           np.column_stack([-W2 * s, H2 + 0 * s]), np.column_stack([-W2 + 0 * s, -H2 * s])])
    mask = np.zeros((h, w), np.uint8)
    pb = np.column_stack([edge, np.zeros(len(edge))]) @ T[:3, :3].T + T[:3, 3]
    if np.all(pb[:, 2] > 0):
        cv2.fillPoly(mask, [np.rint(project_points(pb, intr) * 4).astype(np.int32)], 1, cv2.LINE_8, 2)
    a = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    for c, r in zip(target.centres(), target.radii()):
        ring = np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a), np.zeros(len(a))]) @ T[:3, :3].T + T[:3, 3]
        cv2.fillPoly(mask, [np.rint(project_points(ring, intr) * 4).astype(np.int32)], 0, cv2.LINE_8, 2)
    exy = np.concatenate([fr.edge_xy for fr in fits])
    eh = np.concatenate([np.full(len(fr.edge_xy), k) for k, fr in enumerate(fits)])
    return dict(centres=uv, sigma_px=np.array([max(fr.sigma_centre_px, 0.03) for fr in fits]),
                conics=np.array(conics), ellipse_centres=np.array(ecs), edge_rms_px=np.array([fr.rms_px for fr in fits]),
                n_edges=np.array([fr.n_rays for fr in fits]), pnp_residual_px=float(np.sqrt(np.mean(res ** 2))),
                T_cam_target=T, board_mask=mask.astype(bool), edge_xy=exy, edge_hole=eh)
