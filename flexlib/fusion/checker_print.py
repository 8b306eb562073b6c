"""Board first on a printed checkerboard: its corner lattice, its pose, the places it allows for the holes.

Beyond the thesis (issue 20); used by :func:`flexlib.fusion.holes_board.detect_holes_board_first`.
``cv2.findChessboardCornersSBWithMeta`` seeds the corners (its layout is not trusted: on a print cut by holes it
skips corners), a lattice is fitted to them (nearest-neighbour spacing and direction, rounding, a RANSAC
homography), every lattice point in reach is kept if it is an X-junction of the right parity (which diagonal is
bright flips with i + j) in the largest connected group, refined with ``cv2.cornerSubPix``, and the PnP pose of the
corners at the known square size is the print's pose. The board centre then lies on the print's half-square lattice
in one of four orientations; a quick ray test at every predicted rim ranks those placements.
"""
from __future__ import annotations

import numpy as np

from .camera import project_points
from .geometry import make_transform

__all__: list = []


def _lattices(pts):
    """Both lattice fits of :func:`_lattice` (basis from difference vectors; from nearest neighbours), those that
    succeed."""
    return [lat for lat in (_lattice(pts, basis) for basis in ("shortest", "nearest")) if lat is not None]


def _lattice(pts, basis="shortest"):
    """Integer lattice coordinates of checkerboard corners found in the image (their order not trusted): a basis of
    the two shortest independent difference vectors, rounding, then a RANSAC homography refitted with re-rounding
    four times. (ij, points, H) or None."""
    import cv2

    P = np.asarray(pts, float)
    if len(P) and not np.all(np.isfinite(P)):
        P = P[np.all(np.isfinite(P), axis=1)]
    # duplicate seed corners (the detector can return one corner twice) would make a zero spacing
    P = P[np.unique(np.round(P, 1), axis=0, return_index=True)[1]] if len(P) else P
    if len(P) < 5:
        return None
    # a basis: the shortest difference vector and the shortest one at least 30 deg off it (a seed that skips
    # corners along one direction gives a basis of one square by two; _densify tries the finer lattices)
    c0 = P[np.argmin(np.linalg.norm(P - P.mean(axis=0), axis=1))]
    if basis == "shortest":
        V = (P[:, None] - P[None]).reshape(-1, 2)
        L = np.linalg.norm(V, axis=1)
        V, L = V[L > 1e-6], L[L > 1e-6]
        o = np.argsort(L, kind="stable")
        a = V[o[0]]
        cosang = np.abs(V[o] @ a) / (L[o] * L[o[0]])
        second = np.nonzero(cosang < np.cos(np.radians(30)))[0]
        if not second.size:
            return None
        b = V[o[second[0]]]
        d0 = float(min(np.linalg.norm(a), np.linalg.norm(b)))
        ij = np.rint(np.linalg.solve(np.column_stack([a, b]), (P - c0).T).T)
    else:                                              # nearest-neighbour spacing and direction
        D = np.linalg.norm(P[:, None] - P[None], axis=2)
        np.fill_diagonal(D, np.inf)
        nn = np.argmin(D, axis=1)
        d0 = float(np.percentile(D[np.arange(len(P)), nn], 25))
        v = P[nn] - P
        th = np.angle(np.mean(np.exp(4j * np.arctan2(v[:, 1], v[:, 0])))) / 4
        Rm = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
        if d0 < 1.0:
            return None
        ij = np.rint((P - c0) @ Rm.T / d0)
    keep = np.ones(len(P), bool)
    H = None
    for _ in range(4):
        if keep.sum() < 5 or np.linalg.matrix_rank(np.column_stack([ij[keep], np.ones(keep.sum())])) < 3:
            return None
        H, _ = cv2.findHomography(ij[keep], P[keep], cv2.RANSAC, max(2.0, 0.1 * d0))
        if H is None:
            return None
        Hi = np.linalg.inv(H)
        q = np.column_stack([P, np.ones(len(P))]) @ Hi.T
        ij_new = np.rint(q[:, :2] / q[:, 2:])
        pr = np.column_stack([ij_new, np.ones(len(P))]) @ H.T
        res = np.linalg.norm(pr[:, :2] / pr[:, 2:] - P, axis=1)
        _, first = np.unique(ij_new, axis=0, return_index=True)
        uniq = np.zeros(len(P), bool)
        uniq[first] = True
        ij, keep = ij_new, (res < max(2.0, 0.08 * d0)) & uniq
    if keep.sum() < 5:
        return None
    return ij[keep], P[keep], H


def _checker_pose(small, grey, intr, square):
    """Pose of the printed checkerboard: seed corners from ``cv2.findChessboardCornersSBWithMeta`` on the half-size
    image (its layout is not trusted: on a print cut by holes it can skip corners), a lattice fitted to them, every
    lattice corner in reach refined with ``cv2.cornerSubPix`` at full size and kept if it is an X-junction, PnP.
    Returns (T_grid, obj (n, 3) m, n_corners) or (None, reason)."""
    import cv2

    ok, corners, _ = cv2.findChessboardCornersSBWithMeta(small, (3, 3), cv2.CALIB_CB_LARGER)
    if not ok or corners is None:
        return None, "no checkerboard (3 x 3 inner corners or more) found"
    got, why = _checker_from_seed(corners, grey, intr, square)
    if got is None:                                  # a second seed: the plain 3 x 3 search
        ok2, c2 = cv2.findChessboardCornersSB(small, (3, 3), 0)
        if ok2 and c2 is not None:
            got, why2 = _checker_from_seed(c2, grey, intr, square)
            why = why if got is None else why2
    return got, why


def _has_checkerboard(small, grey, min_corners=12):
    """Is a checkerboard (a lattice of at least ``min_corners`` alternating X-junctions) in the image?"""
    import cv2

    ok, corners, _ = cv2.findChessboardCornersSBWithMeta(small, (3, 3), cv2.CALIB_CB_LARGER)
    if not ok or corners is None:
        return False
    for ij, P, H0 in _lattices(corners.reshape(-1, 2).astype(float) * 2.0 + 0.5):
        for fx, fy in ((1.0, 1.0), (0.5, 1.0), (1.0, 0.5), (0.5, 0.5), (2.0, 2.0)):
            got = _densify(grey, H0 @ np.diag([fx, fy, 1.0]), ij / [fx, fy], P, 0.1)
            if got is not None and len(got[0]) >= min_corners:
                return True
    return False


def _checker_from_seed(corners, grey, intr, square):
    import cv2

    lats = _lattices(corners.reshape(-1, 2).astype(float) * 2.0 + 0.5)
    if not lats:
        return None, "checkerboard corners found but no lattice fits them"
    # the seed's spacing may be two squares (a seed that skips corners) or half of one, along either direction:
    # every such lattice is densified, and the one with most X-junctions of alternating parity whose corners a
    # PnP pose at the square size fits (a wrongly scaled lattice fits a homography, not a pose) wins
    tried = []
    for ij, P, H0 in lats:
        for fx, fy in ((1.0, 1.0), (0.5, 1.0), (1.0, 0.5), (0.5, 0.5), (2.0, 2.0)):
            got = _densify(grey, H0 @ np.diag([fx, fy, 1.0]), ij / [fx, fy], P, square)
            if got is not None:
                tried.append(got)
    if not tried:
        return None, "checkerboard lattice: fewer than 5 corners pass the X-junction test"
    why = ""
    for best in sorted(tried, key=lambda g: -len(g[0]))[:4]:
        # a second round from the refined corners: the seed's homography may be pulled by stray seeds (a window
        # grid behind the board), the refined corners' one is not
        for _ in range(2):
            cand, ref = best
            H1, _ = cv2.findHomography(cand, ref, cv2.RANSAC, 2.0)
            if H1 is None:
                break
            got = _densify(grey, H1, cand, ref, square)
            if got is None or len(got[0]) <= len(cand):
                break
            best = got
        out, why = _lattice_pose(*best, intr, square)
        if out is not None:
            return out, ""
    return None, why


def _densify(grey, H, ij, P, square):
    """Lattice points in reach that are X-junctions of the right parity, refined: (ij, uv) or None."""
    import cv2

    # densify: every lattice point within a board's reach of the corners found
    n_ext = int(np.ceil(1.5 / square))
    lo, hi = ij.min(axis=0) - n_ext, ij.max(axis=0) + n_ext
    gi, gj = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
    cand = np.column_stack([gi.ravel(), gj.ravel()]).astype(float)
    q = np.column_stack([cand, np.ones(len(cand))]) @ H.T
    okq = q[:, 2] > 0
    cand, q = cand[okq], q[okq]
    uv = q[:, :2] / q[:, 2:]
    h, w = grey.shape
    spacing = float(np.median(np.linalg.norm(np.diff(P, axis=0), axis=1) /
                              np.maximum(np.linalg.norm(np.diff(ij, axis=0), axis=1), 1e-9)))
    m = int(np.clip(0.3 * spacing, 3, 15)) + 2
    inside = (uv[:, 0] > m) & (uv[:, 0] < w - 1 - m) & (uv[:, 1] > m) & (uv[:, 1] < h - 1 - m)
    cand, uv = cand[inside], uv[inside]
    if not 5 <= len(cand) <= 20000:     # a lattice of a few px (a fine texture, not a print at 0.7-7 m) is not tried
        return None
    # X-junction test at the predicted corners: diagonal quadrant samples alike in pairs, the pairs apart
    d = 0.3
    quad = []
    for a, b in ((d, d), (-d, -d), (d, -d), (-d, d)):
        qq = np.column_stack([cand + [a, b], np.ones(len(cand))]) @ H.T
        quad.append(qq[:, :2] / qq[:, 2:])
    gfl = grey.astype(np.float32)
    val = [cv2.remap(gfl, qd[:, 0:1].astype(np.float32), qd[:, 1:2].astype(np.float32), cv2.INTER_LINEAR).ravel()
           for qd in quad]
    s1, s2 = 0.5 * (val[0] + val[1]), 0.5 * (val[2] + val[3])
    xj = (np.abs(s1 - s2) >= 25) & (np.abs(val[0] - val[1]) < 0.5 * np.abs(s1 - s2)) & \
         (np.abs(val[2] - val[3]) < 0.5 * np.abs(s1 - s2))
    # a checkerboard's corners alternate: which diagonal is bright flips with the parity of i + j
    par = np.sign(s1 - s2) * (1 - 2 * (np.abs(cand[:, 0] + cand[:, 1]) % 2))
    major = 1.0 if np.sum(par[xj] > 0) >= np.sum(par[xj] < 0) else -1.0
    xj &= par == major
    cand, uv = cand[xj], uv[xj]
    if len(cand) < 5:
        return None
    # the print is one piece: keep the largest 8-connected group of lattice corners (drops stray junctions of
    # the background that pass the test by chance)
    from scipy import ndimage

    g0 = cand.min(axis=0).astype(int)
    occ = np.zeros(tuple((cand.max(axis=0).astype(int) - g0 + 1)), bool)
    occ[tuple((cand.astype(int) - g0).T)] = True
    lab, nlab = ndimage.label(occ, structure=np.ones((3, 3)))
    if nlab > 1:
        sizes = np.bincount(lab.ravel())[1:]
        keep = lab[tuple((cand.astype(int) - g0).T)] == 1 + int(np.argmax(sizes))
        cand, uv = cand[keep], uv[keep]
    if len(cand) < 5:
        return None
    win = int(np.clip(0.3 * spacing, 3, 15))
    ref = cv2.cornerSubPix(grey, uv.astype(np.float32).reshape(-1, 1, 2).copy(), (win, win), (-1, -1),
                           (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)).reshape(-1, 2).astype(float)
    moved = np.linalg.norm(ref - uv, axis=1) < max(2.0, 0.15 * spacing)
    cand, ref = cand[moved], ref[moved]
    if len(cand) < 5:
        return None
    return cand, ref


def _lattice_pose(cand, ref, intr, square):
    """PnP of the refined lattice corners (either handedness; the one facing the camera), outliers dropped."""
    import cv2

    # the corners one plane maps onto (RANSAC homography, 1.5 px in undistorted pixels) -- a corner mis-refined
    # onto a neighbouring junction or a stray one is dropped before the PnP
    f = 0.5 * (intr.fx + intr.fy)
    und = intr.undistort_pixels(ref) * f
    Hh, inl = cv2.findHomography(cand, und, cv2.RANSAC, 1.5)
    if Hh is not None and inl is not None and inl.ravel().sum() >= 5:
        cand, ref = cand[inl.ravel() > 0], ref[inl.ravel() > 0]
    best = None
    for sgn in (1.0, -1.0):                                              # the lattice's handedness on the board
        obj = np.column_stack([cand[:, 0] * square, sgn * cand[:, 1] * square, np.zeros(len(cand))])
        okp, rvec, tvec = cv2.solvePnP(obj, ref.reshape(-1, 1, 2), intr.K, intr.dist_coeffs,
                                       flags=cv2.SOLVEPNP_IPPE)
        if not okp or not (np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec))):
            continue
        R, _ = cv2.Rodrigues(rvec)
        Tg = make_transform(R, tvec.ravel())
        pc = obj @ R.T + tvec.ravel()
        if Tg[:3, 2] @ Tg[:3, 3] >= 0 or np.any(pc[:, 2] <= 0):            # the print must face the camera
            continue
        e = np.linalg.norm(project_points(pc, intr) - ref, axis=1)
        if best is None or np.sqrt(np.mean(e ** 2)) < best[0]:
            best = (float(np.sqrt(np.mean(e ** 2))), Tg, obj, e)
    if best is None:
        return None, "checkerboard corners found but no pose facing the camera fits them"
    e_rms, Tg, obj, e = best
    for _ in range(3):                                                     # refits without outliers
        if e_rms <= 0.5:
            break
        good = e < max(3 * np.median(e), 0.5)
        if good.sum() < 5:
            break
        obj, ref = obj[good], ref[good]
        okp, rvec, tvec = cv2.solvePnP(obj, ref.reshape(-1, 1, 2), intr.K, intr.dist_coeffs,
                                       flags=cv2.SOLVEPNP_IPPE)
        if not (okp and np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec))):
            break
        R, _ = cv2.Rodrigues(rvec)
        Tg = make_transform(R, tvec.ravel())
        pc = obj @ R.T + tvec.ravel()
        if np.any(pc[:, 2] <= 0):
            break
        e = np.linalg.norm(project_points(pc, intr) - ref, axis=1)
        e_rms = float(np.sqrt(np.mean(e ** 2)))
    if e_rms > 1.0 or Tg[:3, 2] @ Tg[:3, 3] >= 0:
        return None, f"checkerboard pose fits its corners to {e_rms:.1f} px RMS only"
    return (Tg, obj, len(obj)), ""


def _checker_hypotheses(small, grey, gf, intr, target, square, cfg):
    """Poses of the board that put its holes at the places the checkerboard allows, best first."""
    got, why = _checker_pose(small, grey, intr, square)
    if got is None:
        return [], why
    Tg, obj, n_corners = got
    z = Tg[2, 3]
    if not (cfg["zrange"][0] * 0.8 <= z <= cfg["zrange"][1] * 1.2):
        return [], f"checkerboard {z:.2f} m away, outside the searched range"
    # board origin on the half-square lattice such that the corners found lie on the board, clear of the holes
    W2, H2 = target.width / 2, target.height / 2
    gmin, gmax = obj[:, :2].min(axis=0), obj[:, :2].max(axis=0)
    half = square / 2
    ox = np.arange(np.floor((gmax[0] - W2) / half), np.ceil((gmin[0] + W2) / half) + 1) * half
    oy = np.arange(np.floor((gmax[1] - H2) / half), np.ceil((gmin[1] + H2) / half) + 1) * half
    hc = target.centres()[:, :2]
    rad = target.radii()
    hyps = []
    for k in range(4):
        a = k * np.pi / 2
        Rk = np.round(np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]))
        hk = hc @ Rk.T
        for x0 in ox:
            for y0 in oy:
                holes = hk + [x0, y0]                                    # hole centres in grid coordinates
                d = np.linalg.norm(obj[:, None, :2] - holes[None], axis=2)
                cb = (obj[:, :2] - [x0, y0]) @ Rk                        # corners in board coordinates
                bad = np.any(d < rad[None, :], axis=1) | (np.abs(cb[:, 0]) > W2 + 1e-9) | \
                    (np.abs(cb[:, 1]) > H2 + 1e-9)
                if bad.sum() > max(2, 0.1 * len(obj)):                   # a few stray junctions allowed
                    continue
                hyps.append((k, x0, y0, holes))
    if not hyps:
        return [], "checkerboard found, but no placement of the board puts its holes clear of its corners"
    # quick rim test at every distinct predicted hole
    allh = np.concatenate([hh[3] for hh in hyps])
    key = np.round(allh / (0.1 * half)).astype(np.int64)
    uniq, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    rr = np.tile(rad, len(hyps))
    score = _quick_rims(gf, intr, Tg, allh[first], rr[first], cfg["min_contrast"])
    hs = score[inv.ravel()].reshape(len(hyps), -1)
    order = np.argsort(-hs.min(axis=1), kind="stable")
    out = []
    for i in order[:2]:
        if hs[i].min() < 0.25:
            break
        k, x0, y0, _ = hyps[i]
        a = k * np.pi / 2
        Rb = np.round(np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]]))
        T0 = Tg @ make_transform(Rb, [x0, y0, 0.0])
        out.append((T0, T0))
    if not out:
        return [], (f"checkerboard found ({n_corners} corners), but no placement of the board has a rim at each "
                    f"predicted hole (best: {hs.min(axis=1).max():.2f} of the rays)")
    return out, ""


def _quick_rims(gf, intr, T, centres, radii, min_contrast, n_rays=32, band=0.12):
    """Fraction of ``n_rays`` rays with an edge within +-max(2 px, 4 %) of each predicted rim (circles in the plane
    of ``T`` at ``centres`` (m) with ``radii``)."""
    import cv2

    R, t = T[:3, :3], T[:3, 3]
    f = 0.5 * (intr.fx + intr.fy)
    m = len(centres)
    ang = np.arange(n_rays) * (2 * np.pi / n_rays)
    u = np.linspace(1 - band, 1 + band, 29)
    bx = centres[:, 0, None, None] + radii[:, None, None] * u[None, None, :] * np.cos(ang)[None, :, None]
    by = centres[:, 1, None, None] + radii[:, None, None] * u[None, None, :] * np.sin(ang)[None, :, None]
    P = bx[..., None] * R[:, 0] + by[..., None] * R[:, 1] + t
    okz = np.all(P[..., 2] > 0.05, axis=(1, 2))
    P[~okz] = [0.0, 0.0, 1.0]
    uv = project_points(P.reshape(-1, 3), intr).reshape(m * n_rays, len(u), 2)
    h, w = gf.shape[:2]
    inside = ((uv[..., 0] >= 0) & (uv[..., 0] <= w - 1) & (uv[..., 1] >= 0) & (uv[..., 1] <= h - 1)).all(axis=1)
    prof = cv2.remap(gf, uv[..., 0].astype(np.float32), uv[..., 1].astype(np.float32), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE).astype(float)
    if prof.ndim == 2:
        prof = prof[..., None]
    z = (R[2, 0] * centres[:, 0] + R[2, 1] * centres[:, 1] + t[2])
    rpx = f * radii / np.maximum(z, 1e-6)                               # hole radius, px
    step = (u[1] - u[0]) * np.repeat(rpx, n_rays)                       # px per sample
    g = np.sqrt(np.sum((prof[:, 2:] - prof[:, :-2]) ** 2, axis=2)) * 0.5
    jc = len(u) // 2
    win = np.maximum(2.0, 0.04 * np.repeat(rpx, n_rays)) / step         # samples
    jidx = np.arange(1, len(u) - 1)
    near = np.abs(jidx[None, :] - jc) <= win[:, None]
    gbest = np.where(near, g, -1).max(axis=1)
    jbest = np.argmax(np.where(near, g, -1), axis=1) + 1
    k = np.maximum(np.rint(2.5 / step).astype(int), 1)
    rows = np.arange(len(prof))
    lo = prof[rows, np.clip(jbest - k, 0, len(u) - 1)]
    hi = prof[rows, np.clip(jbest + k, 0, len(u) - 1)]
    hit = (np.sqrt(np.sum((hi - lo) ** 2, axis=1)) >= min_contrast) & (gbest > 0) & inside
    # the edge must be a local maximum of the whole band, not a slope running through it
    gmax_all = g.max(axis=1)
    hit &= gbest >= 0.5 * gmax_all
    sc = hit.reshape(m, n_rays).mean(axis=1)
    sc[~okz] = 0.0
    return sc
