"""Hole candidates without a printed pattern: circles anywhere, sets of n in the target's pattern.

Beyond the thesis (issue 20); used by :func:`flexlib.fusion.holes_board.detect_holes_board_first` where no
checkerboard is in view. Every circle ``cv2.HOUGH_GRADIENT_ALT`` gives (up to ``max_candidates``) and every closed
contour ellipse is kept if a ray test finds a rim round most of it (a face-on circle in the image, free radius,
two passes); sets of n are ranked by the residual of an affine image of the pattern (vectorised over all sets and
their cyclic orders), or completed from two candidates and a face-on similarity when no n are found (a completed
set is kept if all but one of its holes show a rim: the last may be hidden in part by a background of the board's
colour; the verification decides).
"""
from __future__ import annotations

from itertools import combinations

import numpy as np

from .image_target import camera_target_pose

__all__: list = []


def _same_set(a, b, tol=3.0):
    """Do two sets of centres (px) name the same holes, in any order?"""
    d = np.linalg.norm(a[:, None] - b[None], axis=2)
    return bool(np.all(d.min(axis=1) < tol) and np.all(d.min(axis=0) < tol))


def _candidate_sets(small, gf, intr, target, cfg, max_candidates):
    """Initial poses of the best-ranked sets of hole candidates (list of 4 x 4), and a reason when empty."""
    import cv2

    from .holes_image import _ellipse_candidates

    f = 0.5 * (intr.fx + intr.fy)
    zmin, zmax = cfg["zrange"]
    rmin = max(f * target.min_radius / zmax / 2, 4.0)
    rmax = f * target.max_radius / zmin / 2
    sm = cv2.GaussianBlur(small, (0, 0), 1.0)
    cand = [(c[0], c[1], c[2]) for c in _ellipse_candidates(sm, rmin, rmax)]
    # every circle the gradient Hough transform (HOUGH_GRADIENT_ALT, on a third-size image) gives, up to
    # max_candidates: it ranks a hole among clutter and print far better than the accumulator of HOUGH_GRADIENT
    s3 = cv2.resize(small, None, fx=2 / 3, fy=2 / 3, interpolation=cv2.INTER_AREA)
    s3 = cv2.GaussianBlur(s3, (0, 0), 0.8)
    hough = cv2.HoughCircles(s3, cv2.HOUGH_GRADIENT_ALT, dp=1.0, minDist=max(rmin * 2 / 3, 4.0), param1=100,
                             param2=0.5, minRadius=int(max(rmin * 2 / 3, 3)), maxRadius=int(np.ceil(rmax * 2 / 3)))
    if hough is not None:
        for hx, hy, hr in hough[0][:max_candidates]:
            hx, hy, hr = (hx + 0.5) * 1.5 - 0.5, (hy + 0.5) * 1.5 - 0.5, hr * 1.5      # half-size pixels
            if all(np.hypot(hx - c[0], hy - c[1]) > 0.3 * min(hr, c[2]) for c in cand):
                cand.append((float(hx), float(hy), float(hr)))
    n = target.n_holes
    if len(cand) < 2:
        return [], f"{len(cand)} circle candidate(s), need at least 2 of the target's {n} holes"
    c = np.array(cand, float)
    c[:, :2] = c[:, :2] * 2.0 + 0.5
    c[:, 2] *= 2.0
    refined = [fr for fr in (_image_rim(gf, u, v, r, cfg["min_contrast"]) for u, v, r in c) if fr is not None]
    if len(refined) < 2:
        return [], f"{len(c)} circle candidates, {len(refined)} with a rim round most of them"
    cc = np.array(refined)
    order = np.argsort(-cc[:, 3], kind="stable")
    uniq = []
    for i in order:
        if all(np.hypot(*(cc[i, :2] - cc[j, :2])) > 0.5 * min(cc[i, 2], cc[j, 2]) for j in uniq):
            uniq.append(i)
    cc = cc[uniq][:30]
    pat = target.centres()[:, :2]
    rbar = target.radii().mean()
    quads = _pattern_sets(cc, pat, target.radii(), target.min_centre_distance())
    if not quads:                       # two holes and a near face-on view predict the others
        quads = _pair_sets(gf, cc, pat, target.radii(), cfg["min_contrast"])
    if not quads:
        return [], f"{len(cc)} rims, but no {n} of them (found or predicted from two) in the target's pattern"
    quads.sort(key=lambda x: x[0])
    out, seen = [], []
    for _, q in quads:
        if any(_same_set(q[:, :2], s_) for s_ in seen):
            continue
        seen.append(q[:, :2])
        T, res = camera_target_pose(q[:, :2], intr, target)
        if np.isfinite(res) and T[2, 3] > 0:
            out.append(T)
        if len(out) >= 6:
            break
    if not out:
        return [], "no candidate set gives a pose in front of the camera"
    return out, ""


def _pair_sets(gf, cc, pat, radii, min_contrast, max_hyp=2000):
    """Sets completed from two candidates: the similarity (face-on, board facing the camera) that maps two pattern
    holes onto them predicts the others, whose rims are then looked for there. (error, rows) best first."""
    n = len(pat)
    hyp = []
    for i, j in combinations(range(len(cc)), 2):
        for a in range(n):
            for b in range(n):
                if a == b:
                    continue
                # u = s Rot (x, -y) + t through the two correspondences (complex numbers)
                za, zb = complex(pat[a, 0], -pat[a, 1]), complex(pat[b, 0], -pat[b, 1])
                wi, wj = complex(cc[i, 0], cc[i, 1]), complex(cc[j, 0], cc[j, 1])
                m = (wj - wi) / (zb - za)
                scale = abs(m)
                rr = np.array([cc[i, 2] / radii[a], cc[j, 2] / radii[b]])
                if abs(rr[0] / rr[1] - 1) > 0.2 or abs(rr.mean() / scale - 1) > 0.2:
                    continue
                hyp.append((abs(np.log(rr.mean() / scale)), m, wi - m * za, {a: cc[i], b: cc[j]}))
    hyp.sort(key=lambda h: h[0])
    return _complete(gf, [h[1:] for h in hyp[:max_hyp]], pat, radii, min_contrast)


def _complete(gf, hyp, pat, radii, min_contrast):
    """Hypotheses ``(m, t0, {pattern hole: candidate row})`` of a face-on similarity ``u = m (x - i y) + t0``
    (complex image coordinates) completed to sets: one batched quick test of every predicted hole, a set kept if
    at least n - 1 of its holes have a rim (the last one may be hidden in part: a background of the board's colour
    behind it; the verification decides), the best ones' predicted rims then fitted. (error, rows) best first."""
    n = len(pat)
    if not hyp:
        return []
    others = [[k for k in range(n) if k not in h[2]] for h in hyp]
    if not all(len(o) == len(others[0]) for o in others):
        return []
    W = np.array([[h[0] * complex(pat[k, 0], -pat[k, 1]) + h[1] for k in ks] for h, ks in zip(hyp, others)])
    Rr = np.array([[abs(h[0]) * radii[k] for k in ks] for h, ks in zip(hyp, others)])
    C, Rv = np.column_stack([W.real.ravel(), W.imag.ravel()]), Rr.ravel()
    sc = np.concatenate([_quick_image_rims(gf, C[i:i + 1000], Rv[i:i + 1000], min_contrast)   # remap: < 2^15 rows
                         for i in range(0, len(C), 1000)]).reshape(W.shape)
    n_hit = (sc >= 0.4).sum(axis=1)
    need = max(W.shape[1] - 1, 1)
    best = [i for i in np.lexsort((-sc.min(axis=1), -n_hit)) if n_hit[i] >= need and sc[i].min() >= 0.1]
    tried, out, n_short = [], [], 0
    for i in best:
        m, t0, fixed = hyp[i]
        short = n_hit[i] < W.shape[1]                           # a predicted hole without a rim in the quick test
        if short and n_short >= 12:
            break                                             # (ranked after all the sets with every rim)
        key = np.array(sorted((round(w.real), round(w.imag)) for w in
                              [m * complex(pat[k, 0], -pat[k, 1]) + t0 for k in range(n)]), float)
        if any(np.abs(key - t).max() < 0.3 * abs(m) * radii.min() for t in tried):
            continue                                          # the same set predicted from another pair
        tried.append(key)
        n_short += short
        if len(tried) > 40:
            break
        rows = np.full((n, 4), np.nan)
        for a, row in fixed.items():
            rows[a] = row
        for j, k in enumerate(others[i]):
            w = m * complex(pat[k, 0], -pat[k, 1]) + t0
            fr = _image_rim(gf, w.real, w.imag, abs(m) * radii[k], min_contrast) if sc[i, j] >= 0.4 else None
            if fr is None or abs(complex(fr[0], fr[1]) - w) > 0.3 * abs(m) * radii[k]:
                fr = (w.real, w.imag, abs(m) * radii[k], 0.0)     # the prediction as it is: verified later
            rows[k] = fr
        A = np.column_stack([pat, np.ones(n)])
        X, *_ = np.linalg.lstsq(A, rows[:, :2], rcond=None)
        e = np.sqrt(np.mean(np.sum((A @ X - rows[:, :2]) ** 2, axis=1))) / max(abs(m), 1e-9)
        n_raw = int(np.sum(rows[:, 3] == 0.0))
        out.append((n_raw + float(e), rows))                  # sets whose rims were all found rank first
        if sum(1 for o in out if o[0] < 1) >= 6:
            break
    out.sort(key=lambda x: x[0])
    return out


def _quick_image_rims(gf, centres, radii, min_contrast, n_rays=32):
    """Fraction of rays with an edge within +-max(3 px, 20 %) of a face-on circle (u, v, r) in the image (a
    prediction from a face-on similarity is off by the perspective)."""
    import cv2

    m = len(centres)
    if m == 0:
        return np.zeros(0)
    ang = np.arange(n_rays) * (2 * np.pi / n_rays)
    u = np.linspace(0.7, 1.3, 49)
    r = radii[:, None, None] * u[None, None, :]
    mx = (centres[:, 0, None, None] + r * np.cos(ang)[None, :, None]).reshape(m * n_rays, -1).astype(np.float32)
    my = (centres[:, 1, None, None] + r * np.sin(ang)[None, :, None]).reshape(m * n_rays, -1).astype(np.float32)
    h, w = gf.shape[:2]
    inside = ((mx >= 0) & (mx <= w - 1) & (my >= 0) & (my <= h - 1)).all(axis=1)
    prof = cv2.remap(gf, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(float)
    g = np.abs(prof[:, 2:] - prof[:, :-2]) * 0.5
    step = np.repeat(radii, n_rays) * (u[1] - u[0])
    win = np.maximum(3.0, 0.2 * np.repeat(radii, n_rays)) / step
    near = np.abs(np.arange(1, len(u) - 1)[None, :] - len(u) // 2) <= win[:, None]
    gm = np.where(near, g, -1)
    jb = np.argmax(gm, axis=1) + 1
    k = np.maximum(np.rint(2.5 / step).astype(int), 1)
    rows = np.arange(len(prof))
    c = np.abs(prof[rows, np.clip(jb + k, 0, len(u) - 1)] - prof[rows, np.clip(jb - k, 0, len(u) - 1)])
    hit = (c >= min_contrast) & (gm.max(axis=1) >= 0.5 * g.max(axis=1)) & inside
    return hit.reshape(m, n_rays).mean(axis=1)


def _pattern_sets(cc, pat, radii, min_dist):
    """Sets of n candidates (u, v, r, score) that an affine image of the hole pattern fits: (error m, rows) best
    first, rows in the target's order. Vectorised over all sets of n of similar radii and their n cyclic orders."""
    n = len(pat)
    if len(cc) < n:
        return []
    combos = np.array(list(combinations(range(len(cc)), n)))
    Q = cc[combos]                                                       # (M, n, 4)
    rr = Q[:, :, 2] / Q[:, :, 2].mean(axis=1, keepdims=True)
    Q = Q[np.abs(rr - 1).max(axis=1) < 0.2 + np.ptp(radii / radii.mean())]
    if not len(Q):
        return []
    cen = Q[:, :, :2].mean(axis=1, keepdims=True)                        # anticlockwise as seen (image y down)
    ang = np.arctan2(-(Q[:, :, 1] - cen[:, :, 1]), Q[:, :, 0] - cen[:, :, 0])
    Q = np.take_along_axis(Q, np.argsort(ang, axis=1)[:, :, None], axis=1)
    A = np.column_stack([pat, np.ones(n)])                                # (n, 3)
    Ai = np.linalg.pinv(A)
    out = []
    for shift in range(n):
        Qs = np.roll(Q, -shift, axis=1)
        X = np.einsum("ij,mjk->mik", Ai, Qs[:, :, :2])                   # (M, 3, 2): pattern (m) -> image (px)
        L = X[:, :2, :]
        det = np.linalg.det(L)
        sv = np.linalg.svd(L, compute_uv=False)
        scale = np.sqrt(np.abs(det))                                     # px per m
        fit = np.einsum("ij,mjk->mik", A, X)
        e = np.sqrt(np.mean(np.sum((fit - Qs[:, :, :2]) ** 2, axis=2), axis=1)) / np.maximum(scale, 1e-9)
        good = (det < 0) & (sv[:, 0] / np.maximum(sv[:, 1], 1e-9) < 1.6) & (e < 0.05 * min_dist)   # facing, ~square
        good &= np.abs(Qs[:, :, 2].mean(axis=1) / np.maximum(scale * radii.mean(), 1e-9) - 1) < 0.25
        out += [(float(e[m]), Qs[m].copy()) for m in np.nonzero(good)[0]]
    out.sort(key=lambda x: x[0])
    return out


def _image_rim(gf, u, v, r, min_contrast, n_rays=48):
    """A circle candidate's rim by rays in the image (a face-on circle, free radius): (u, v, r, score) or None;
    a second pass about the first result."""
    a = _image_rim1(gf, u, v, r, min_contrast, 32, (0.65, 1.35))
    if a is None:
        return None
    b = _image_rim1(gf, a[0], a[1], a[2], min_contrast, n_rays, (0.85, 1.15))
    return a if b is None else b


def _image_rim1(gf, u, v, r, min_contrast, n_rays, band):
    import cv2

    h, w = gf.shape[:2]
    if not (r < u < w - 1 - r and r < v < h - 1 - r):
        return None
    ang = np.arange(n_rays) * (2 * np.pi / n_rays)
    step = 0.5
    s = np.arange(band[0] * r, band[1] * r, step)
    mx = (u + np.cos(ang)[:, None] * s[None, :]).astype(np.float32)
    my = (v + np.sin(ang)[:, None] * s[None, :]).astype(np.float32)
    prof = cv2.remap(gf, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(float)
    from .rim_fit import _circle_fit, _edges, _ransac

    pos, _ = _edges(prof, step, s, min_contrast, 3, 3, 8)
    cos, sin = np.cos(ang), np.sin(ang)
    model = _ransac(pos, cos, sin, (band[0] + 0.05) * r, (band[1] - 0.05) * r, 1.5, np.random.default_rng(0),
                    n_hyp=128)
    if model is None:
        return None
    pred = model[0] + model[1] * cos + model[2] * sin
    d = np.abs(pos - pred[:, None])
    d = np.where(np.isfinite(d), d, np.inf)
    jb = np.argmin(d, axis=1)
    sel = d[np.arange(n_rays), jb] < 2.0
    if sel.sum() < 0.4 * n_rays:
        return None
    rho = pos[np.arange(n_rays), jb][sel]
    pts = np.column_stack([u + rho * cos[sel], v + rho * sin[sel]])
    c, rr, res, keep = _circle_fit(pts, np.array([u, v]) + model[1:], model[0], 0.2)
    if keep.sum() < 0.4 * n_rays or np.sqrt(np.mean(res[keep] ** 2)) > 2.5:
        return None
    return (c[0], c[1], rr, float(keep.sum()) / n_rays)
