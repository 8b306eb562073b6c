"""Ray-by-ray rim fit of one hole in the board plane (beyond the thesis, issue 20).

The outline of a hole in a printed board seen before a textured background is not "the first mid-level crossing
outwards": the background inside the hole has edges of its own, the print outside has edges (a checkerboard
square may meet the rim), and where the background has the print's colour a stretch of the rim has no contrast
at all. Here, for a board pose ``{}^C T_B`` and an approximate hole centre and radius in the board plane:

1. ``n_rays`` radial rays are laid out *in the board plane* from the approximate centre over a band of radii and
   projected through the pose and the lens (so they sample the image along the hole's perspective), one
   ``cv2.remap`` for all of them, samples about ``step_px`` apart in the image;
2. on each ray every local maximum of the gradient magnitude is an edge candidate, kept only if its own step --
   the mean level 1.5-4 px outside minus the mean level 1.5-4 px inside -- is at least ``min_contrast`` grey levels
   (a contrast test per ray, not one median over the ring); its position is refined to sub-sample precision by a
   parabola through the gradient peak; the ``per_ray`` strongest are kept;
3. the radial distance of a circle of centre ``c0 + d`` and radius ``r`` along ray direction ``u`` is
   ``r + d . u`` to first order, so RANSAC on that linear 3-parameter model picks, among all candidates of all
   rays, the circle that most rays agree on (at most one candidate per ray);
4. the chosen points (one per ray) are fitted with a geometric circle (Gauss-Newton on centre and radius, Huber
   weights, scale from the MAD), points beyond 3 sigma dropped.

The result gives the circle in board coordinates (under the pose used), its RMS in pixels, the rays that carry an
edge, their angular coverage, and the edge points in undistorted normalised image coordinates.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import CameraIntrinsics, project_points

__all__ = ["RimFit", "fit_rim"]


@dataclass(frozen=True)
class RimFit:
    """A hole rim fitted in the board plane under one pose.

    Attributes
    ----------
    centre_b : np.ndarray
        (2,) circle centre in board coordinates, m (under the pose the rays were laid out with).
    radius_m : float
        Fitted radius, m.
    n_rays : int
        Rays with an accepted edge point (after the contrast test and the robust fit).
    n_total : int
        Rays cast.
    coverage : int
        Octants of the rim (0-8) holding at least two accepted points.
    rms_px : float
        RMS distance of the accepted points to the circle, px.
    sigma_centre_px : float
        1-sigma of the centre from the point scatter, px.
    edge_xy : np.ndarray
        (E, 2) accepted edge points, undistorted normalised image coordinates.
    edge_b : np.ndarray
        (E, 2) the same points in board coordinates, m.
    px_per_m : float
        Image scale at the hole, px per metre of board.
    harmonic_px : float
        Largest amplitude (px) of the 2nd-4th angular harmonics of the residuals: a circle fitted to something
        that is not a circle (a printed square, an ellipse of the wrong pose) leaves a systematic pattern.
    n_edge_rays : int
        Rays with an edge candidate anywhere in the band searched.
    straight_fraction : float
        Of the octants holding at least 6 points, the fraction in which a straight line fits the points better
        than the circle does: a circle fitted through the sides of a printed square (whose points lie on straight
        lines) scores high, a true rim (an arc bulges from its chord by r (1 - cos 22.5 deg), 8 % of r) near 0.
    harmonic_sigma_px : float
        1-sigma of the largest harmonic amplitude from the least-squares covariance of the harmonic fit at the
        points' own scatter: about ``rms_px * sqrt(2 / n_rays)`` round a whole rim, large on a short arc (where
        the harmonics are not determined).
    centre_known_r_b : np.ndarray
        (2,) the centre fitted with the radius held at the nominal ``radius_m`` (board coordinates, m).
    sigma_known_r_px : float
        1-sigma (largest principal axis) of that centre, px, from ``sigma^2 (sum u u^T)^-1`` over the points' unit
        directions ``u`` at the points' own scatter (floor 0.05 px): the arc's geometry decides it -- round a whole
        rim ``rms_px * sqrt(2 / n)``, along the axis of an arc of half-angle a ``rms_px / sqrt(n (1/2 -
        sin 2a / 4a))``.
    rms_known_r_px : float
        RMS of the points about the circle of nominal radius, px.
    sigma_radius_m : float
        1-sigma of the free fit's radius, m, from its full (centre and radius) covariance: on a short arc the
        radius and the centre along the arc's axis trade off.
    """

    centre_b: np.ndarray
    radius_m: float
    n_rays: int
    n_total: int
    coverage: int
    rms_px: float
    sigma_centre_px: float
    edge_xy: np.ndarray
    edge_b: np.ndarray
    px_per_m: float
    harmonic_px: float = float("inf")
    n_edge_rays: int = 0
    straight_fraction: float = 1.0
    harmonic_sigma_px: float = float("inf")
    centre_known_r_b: np.ndarray | None = None
    sigma_known_r_px: float = float("inf")
    rms_known_r_px: float = float("inf")
    sigma_radius_m: float = float("inf")


def _empty(c0, r0, n, px_per_m):
    return RimFit(np.asarray(c0, float), float(r0), 0, n, 0, float("inf"), float("inf"), np.zeros((0, 2)),
                  np.zeros((0, 2)), px_per_m, centre_known_r_b=np.asarray(c0, float))


def _known_radius_fit(pts, c, r0):
    """Centre of the circle of radius ``r0`` through ``pts`` (Gauss-Newton from ``c``): (centre, residuals,
    sum of u u^T over the points' unit directions)."""
    cf = np.asarray(c, float).copy()
    for _ in range(6):
        d = pts - cf
        rho = np.maximum(np.linalg.norm(d, axis=1), 1e-12)
        u = d / rho[:, None]
        res = rho - r0
        M = u.T @ u
        try:
            step = np.linalg.solve(M + 1e-12 * np.eye(2), u.T @ res)
        except np.linalg.LinAlgError:
            break
        cf += step
        if np.abs(step).max() < 1e-10:
            break
    d = pts - cf
    rho = np.maximum(np.linalg.norm(d, axis=1), 1e-12)
    u = d / rho[:, None]
    return cf, rho - r0, u.T @ u


def _edges(prof, step, s, min_contrast, per_ray, k1, k2):
    """Edge candidates on each ray: (K, per_ray) radial positions (NaN = none) and their steps (outside - inside)."""
    if prof.ndim == 2:
        prof = prof[..., None]
    K, S, _ = prof.shape
    g = np.zeros_like(prof)
    g[:, 1:-1] = 0.5 * (prof[:, 2:] - prof[:, :-2])
    a = np.sqrt(np.sum(g * g, axis=2))                         # colour gradient magnitude
    peak = np.zeros((K, S), bool)
    peak[:, 1:-1] = (a[:, 1:-1] >= a[:, :-2]) & (a[:, 1:-1] > a[:, 2:])
    cs = np.concatenate([np.zeros((K, 1, prof.shape[2])), np.cumsum(prof, axis=1)], axis=1)
    j = np.arange(S)
    lo_o, hi_o = np.clip(j + k1, 0, S), np.clip(j + k2 + 1, 0, S)
    lo_i, hi_i = np.clip(j - k2, 0, S), np.clip(j - k1 + 1, 0, S)
    n_o, n_i = np.maximum(hi_o - lo_o, 1)[:, None], np.maximum(hi_i - lo_i, 1)[:, None]
    out = (cs[:, hi_o] - cs[:, lo_o]) / n_o
    inn = (cs[:, hi_i] - cs[:, lo_i]) / n_i
    contrast = np.sqrt(np.sum((out - inn) ** 2, axis=2))       # size of the colour step (grey levels)
    valid = (j - k2 >= 0) & (j + k2 < S)
    ok = peak & valid[None, :] & (contrast >= min_contrast) & np.isfinite(contrast) & np.isfinite(a)
    score = np.where(ok, a, -1.0)
    idx = np.argsort(-score, axis=1)[:, :per_ray]
    rows = np.arange(K)[:, None]
    good = score[rows, idx] > 0
    jm = np.clip(idx - 1, 0, S - 1)
    jp = np.clip(idx + 1, 0, S - 1)
    am, a0, ap = a[rows, jm], a[rows, idx], a[rows, jp]
    den = am - 2 * a0 + ap
    delta = np.where(np.abs(den) > 1e-12, 0.5 * (am - ap) / np.where(den == 0, 1, den), 0.0)
    pos = s[idx] + np.clip(delta, -0.5, 0.5) * step
    pos[~good] = np.nan
    return pos, np.where(good, contrast[rows, idx], np.nan)


def _ransac(pos, cos, sin, r_lo, r_hi, thr, rng, n_hyp=128):
    """Best (r, dx, dy) of the model rho = r + dx cos + dy sin over candidates ``pos`` (K, m); returns the model."""
    K, m = pos.shape
    have = np.nonzero(np.isfinite(pos).any(axis=1))[0]
    if have.size < 6:
        return None
    # hypotheses: three distinct rays with an edge, a random candidate of each (valid candidates come first)
    n_c = np.isfinite(pos).sum(axis=1)
    rr = have[np.argsort(rng.random((n_hyp, have.size)), axis=1)[:, :3]]
    pick = np.minimum((rng.random((n_hyp, 3)) * n_c[rr]).astype(int), m - 1)
    rho = pos[rr, pick]                                                       # (n_hyp, 3)
    A = np.stack([np.ones_like(rho), cos[rr], sin[rr]], axis=2)               # (n_hyp, 3, 3)
    det = np.linalg.det(A)
    okh = np.abs(det) > 1e-3
    if not okh.any():
        return None
    sol = np.linalg.solve(A[okh], rho[okh][..., None])[..., 0]                # (h, 3): r, dx, dy
    sol = sol[(sol[:, 0] >= r_lo) & (sol[:, 0] <= r_hi)]
    if not len(sol):
        return None
    model = sol[:, 0:1] + sol[:, 1:2] * cos[None, :] + sol[:, 2:3] * sin[None, :]   # (h, K)
    d = np.abs(pos[None, :, :] - model[:, :, None])                                 # (h, K, m)
    d = np.where(np.isfinite(d), d, np.inf).min(axis=2)
    inl = d < thr
    score = inl.sum(axis=1) - 0.5 * np.where(inl, d / thr, 0).sum(axis=1) / max(K, 1)
    return sol[int(np.argmax(score))]


def _med(x):
    """Median (the upper one for an even count): ``np.partition`` is much cheaper than ``np.median`` on short rows."""
    k = len(x) // 2
    return float(np.partition(x, k)[k])


def _circle_fit(p, c0, r0, min_scale):
    """Geometric circle fit (Gauss-Newton, Huber weights); returns (centre, r, residuals, inlier mask)."""
    c, r = np.asarray(c0, float).copy(), float(r0)
    keep = np.ones(len(p), bool)
    for it in range(6):
        d = p - c
        rho = np.linalg.norm(d, axis=1)
        res = rho - r
        med = _med(res[keep])
        scale = max(1.4826 * _med(np.abs(res[keep] - med)), min_scale)
        if it >= 2:
            keep = np.abs(res) <= 3.0 * scale
            if keep.sum() < 6:
                break
        k = 1.345 * scale
        w = np.where(np.abs(res) <= k, 1.0, k / np.maximum(np.abs(res), 1e-12)) * keep
        J = np.column_stack([-d[:, 0] / np.maximum(rho, 1e-12), -d[:, 1] / np.maximum(rho, 1e-12), -np.ones(len(p))])
        JW = J * w[:, None]
        try:
            step = np.linalg.solve(JW.T @ J + 1e-12 * np.eye(3), -JW.T @ res)
        except np.linalg.LinAlgError:
            break
        c += step[:2]
        r += step[2]
        if np.abs(step).max() < 1e-9:
            break
    res = np.linalg.norm(p - c, axis=1) - r
    return c, r, res, keep


def fit_rim(gf, intr: CameraIntrinsics, T, centre_b, radius_m, *, band=(0.75, 1.25), n_rays: int = 120,
            step_px: float = 0.35, min_contrast: float = 10.0, per_ray: int = 3, radius_range=(0.85, 1.15),
            inlier_px: float = 1.2, seed: int = 0) -> RimFit:
    """Fit one hole's rim by rays laid out in the board plane (see the module docstring). Beyond the thesis.

    Parameters
    ----------
    gf : (H, W) or (H, W, 3) float32 array
        Lightly smoothed grey or colour image (a colour image: the gradient and the step of an edge are those of
        the colour vector, so a rim between two colours of one brightness counts).
    intr : CameraIntrinsics
        The camera.
    T : (4, 4) array
        Board pose ``{}^C T_B`` the rays are laid out with.
    centre_b : (2,) array_like
        Approximate hole centre in board coordinates, m.
    radius_m : float
        Nominal hole radius, m.
    band : (float, float)
        Radii searched, as fractions of ``radius_m``.
    n_rays : int
        Rays cast.
    step_px : float
        Sample spacing along a ray in the image, px.
    min_contrast : float
        Smallest step of an edge (grey levels; the length of the colour step for a colour image).
    per_ray : int
        Edge candidates kept per ray.
    radius_range : (float, float)
        Radii a RANSAC circle may have, as fractions of ``radius_m``.
    inlier_px : float
        RANSAC inlier distance, px.
    seed : int
        Seed of the RANSAC sampling (the fit is deterministic).

    Returns
    -------
    RimFit
    """
    import cv2

    T = np.asarray(T, float)
    R, t = T[:3, :3], T[:3, 3]
    c0 = np.asarray(centre_b, float)
    pc = R @ np.array([c0[0], c0[1], 0.0]) + t
    f = 0.5 * (intr.fx + intr.fy)
    if pc[2] <= 0:
        return _empty(c0, radius_m, n_rays, float("nan"))
    px_per_m = f / pc[2]                                        # image scale at the hole (face-on)
    step = step_px / px_per_m
    s = np.arange(band[0] * radius_m, band[1] * radius_m + 0.5 * step, step)
    ang = np.arange(n_rays) * (2 * np.pi / n_rays)
    cos, sin = np.cos(ang), np.sin(ang)
    bx = c0[0] + cos[:, None] * s[None, :]
    by = c0[1] + sin[:, None] * s[None, :]
    P = bx[..., None] * R[:, 0] + by[..., None] * R[:, 1] + t                    # (K, S, 3)
    if np.any(P[..., 2] <= 0):
        return _empty(c0, radius_m, n_rays, px_per_m)
    uv = project_points(P.reshape(-1, 3), intr).reshape(n_rays, len(s), 2)
    h, w = gf.shape[:2]
    inside = (uv[..., 0] >= 0) & (uv[..., 0] <= w - 1) & (uv[..., 1] >= 0) & (uv[..., 1] <= h - 1)
    prof = cv2.remap(gf, uv[..., 0].astype(np.float32), uv[..., 1].astype(np.float32), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE).astype(float)
    prof[~inside] = np.nan
    k1, k2 = max(int(round(1.5 / step_px)), 1), max(int(round(4.0 / step_px)), 2)
    pos, _ = _edges(prof, step, s, min_contrast, per_ray, k1, k2)
    pos[~inside.all(axis=1)] = np.nan
    thr = inlier_px / px_per_m
    rng = np.random.default_rng(seed)
    model = _ransac(pos, cos, sin, radius_range[0] * radius_m, radius_range[1] * radius_m, thr, rng)
    if model is None:
        return _empty(c0, radius_m, n_rays, px_per_m)
    pred = model[0] + model[1] * cos + model[2] * sin
    d = np.abs(pos - pred[:, None])
    d = np.where(np.isfinite(d), d, np.inf)
    jbest = np.argmin(d, axis=1)
    dbest = d[np.arange(n_rays), jbest]
    sel = dbest < 2.0 * thr
    if sel.sum() < 6:
        return _empty(c0, radius_m, n_rays, px_per_m)
    rho = pos[np.arange(n_rays), jbest][sel]
    pts = c0 + rho[:, None] * np.column_stack([cos[sel], sin[sel]])
    c, r, res, keep = _circle_fit(pts, c0 + model[1:], model[0], 0.15 / px_per_m)
    pts, res, a_sel = pts[keep], res[keep], ang[sel][keep]
    n = int(len(pts))
    if n < 6:
        return _empty(c0, radius_m, n_rays, px_per_m)
    rms_px = float(np.sqrt(np.mean(res ** 2)) * px_per_m)
    octant = np.floor(np.mod(np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0]), 2 * np.pi) / (np.pi / 4)).astype(int)
    coverage = int((np.bincount(np.clip(octant, 0, 7), minlength=8) >= 2).sum())
    Pc = pts[:, 0:1] * R[:, 0] + pts[:, 1:2] * R[:, 1] + t
    exy = Pc[:, :2] / Pc[:, 2:3]
    phi = np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0])
    A = np.column_stack([np.ones(n)] + [f(k * phi) for k in (2, 3, 4) for f in (np.cos, np.sin)])
    coef = np.linalg.lstsq(A, res * px_per_m, rcond=None)[0] if n > 10 else np.full(7, np.inf)
    harm = float(np.max(np.hypot(coef[1::2], coef[2::2])))
    sig_e = max(rms_px, 0.05)                                             # edge noise, px (the points' own)
    try:
        ch = np.diag(np.linalg.inv(A.T @ A)) if n > 10 else np.full(7, np.inf)
        harm_sig = float(sig_e * np.sqrt(np.max(np.maximum(ch[1::2], ch[2::2]))))
    except np.linalg.LinAlgError:
        harm_sig = float("inf")
    ck, res_k, M = _known_radius_fit(pts, c, radius_m)
    u_all = (pts - c) / np.maximum(np.linalg.norm(pts - c, axis=1), 1e-12)[:, None]
    J3 = np.column_stack([u_all, np.ones(n)])
    try:
        sig_known = float(sig_e * np.sqrt(1.0 / max(np.linalg.eigvalsh(M)[0], 1e-12)))
        sig_r = float(sig_e / px_per_m * np.sqrt(np.linalg.inv(J3.T @ J3)[2, 2]))
    except np.linalg.LinAlgError:
        sig_known, sig_r = float("inf"), float("inf")
    rms_known = float(np.sqrt(np.mean(res_k ** 2)) * px_per_m)
    n_edge = int(np.isfinite(pos).any(axis=1).sum())
    n_oct, n_straight = 0, 0
    for o in range(8):
        q = pts[octant == o]
        if len(q) < 6:
            continue
        n_oct += 1
        cen = q.mean(axis=0)
        _, sv, vt = np.linalg.svd(q - cen, full_matrices=False)
        line_rms = sv[-1] / np.sqrt(len(q))
        circ_rms = np.sqrt(np.mean((np.linalg.norm(q - c, axis=1) - r) ** 2))
        n_straight += int(line_rms < circ_rms)
    straight = n_straight / n_oct if n_oct else 1.0
    return RimFit(c, float(r), n, n_rays, coverage, rms_px, float(max(rms_px, 0.05) * np.sqrt(2.0 / n)), exy, pts,
                  float(px_per_m), harm, n_edge, float(straight), harm_sig, ck, sig_known, rms_known, sig_r)
