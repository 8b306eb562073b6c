"""Board poses from the board's outer outline (beyond the thesis, issue 20): straight sides -> U-shapes -> poses.

Used by :func:`flexlib.fusion.holes_board.detect_holes_board_first` where no checkerboard is in view and the
circle candidates give no verified set (a text print: text across a rim, other circles in the pattern's shape):
the board is found by its outline, the holes are then predicted from its pose and verified as every other set.

1. ``cv2.createLineSegmentDetector`` on the half-size image; the segment ends are undistorted (straight lines stay
   straight) and collinear segments (within ``tol_px`` of one line, ``2 deg``) are merged into lines, each with
   its supported extent and length (the union of its segments);
2. a **corner** is a pair of lines meeting at 25-155 deg whose crossing lies near a supported end of each (up to
   0.8 of the shortest board side the searched distances allow short of it: text across a corner, a background
   of the board's colour along most of a side; up to 25 px past it: a background edge running on); a ranking
   only, the rims verify (0.4 and 12 px missed the board on development scenes where a side was seen in part);
3. a **U-shape** is a line with a corner at each end whose other two lines leave on the same side: three sides of
   the board. Its two corners and the vanishing point of its two legs (parallel in space) give the board's pose at
   its known size in closed form: the legs' 3-D direction ``d`` is the back-projected vanishing point, the corner
   depths make the base perpendicular to ``d`` and as long as the board's side. A U-shape is kept if the board
   lies in the searched distances, faces the camera (within 75 deg) and no leg runs more than 10 % of the side
   past the far corner the pose predicts. Every 4-sided outline holds four U-shapes; one with a side hidden still
   holds one.

Only the hole rims verify a pose (:func:`.holes_board._verify`, the same test as for the other routes): a
U-shape of background lines predicts holes where there are none.
"""
from __future__ import annotations

import numpy as np

__all__: list = []

_GAP_FRAC = 0.8      # a corner may lie this fraction of the shortest side short of a line's supported end
_OVER_PX = 25.0      # ... or this many px past it


def _segments(small, intr, min_len_px=24.0):
    """LSD segments of the half-size image as (N, 2, 2) undistorted normalised end points, and their lengths (px)."""
    import cv2

    lsd = cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD)
    d = lsd.detect(small)[0]
    if d is None:
        return np.zeros((0, 2, 2)), np.zeros(0)
    s = d.reshape(-1, 4).astype(float) * 2.0 + 0.5                       # full-size pixels
    L = np.hypot(s[:, 2] - s[:, 0], s[:, 3] - s[:, 1])
    s, L = s[L >= min_len_px], L[L >= min_len_px]
    if not len(s):
        return np.zeros((0, 2, 2)), np.zeros(0)
    K = np.array([[intr.fx, 0, intr.cx], [0, intr.fy, intr.cy], [0, 0, 1.0]])
    xy = cv2.undistortPoints(s.reshape(-1, 1, 2), K, np.asarray(intr.dist, float)).reshape(-1, 2, 2)
    return xy, L


def _merge_lines(seg, L, f, tol_px, min_support_px, seed_len_px=40.0, max_lines=400):
    """Collinear segments merged into lines: list of dict(c, u, n, s0, s1, support), normalised coordinates."""
    p0, p1 = seg[:, 0], seg[:, 1]
    d = p1 - p0
    ln = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
    th = np.arctan2(d[:, 1], d[:, 0]) % np.pi
    tol, ang_tol = tol_px / f, np.radians(2.0)
    free = np.ones(len(seg), bool)
    lines = []
    for i in np.argsort(-L):
        if not free[i]:
            continue
        if L[i] < seed_len_px:
            break
        c, u = 0.5 * (p0[i] + p1[i]), d[i] / ln[i]
        n = np.array([-u[1], u[0]])
        # the free segments within 10 deg of the seed (the exact tests below on these only: the same lines, faster)
        sub = np.nonzero(free & (np.abs((th - th[i] + np.pi / 2) % np.pi - np.pi / 2) < np.radians(10.0)))[0]
        q0, q1, ths, Ls = p0[sub], p1[sub], th[sub], L[sub]
        for _ in range(2):
            da = np.abs((ths - np.arctan2(u[1], u[0]) + np.pi / 2) % np.pi - np.pi / 2)
            ms = (np.abs((q0 - c) @ n) < tol) & (np.abs((q1 - c) @ n) < tol) & (da < ang_tol)
            ms[sub == i] = True
            P = np.concatenate([q0[ms], q1[ms]])
            w = np.concatenate([Ls[ms], Ls[ms]])
            c = (P * w[:, None]).sum(axis=0) / w.sum()
            Q = (P - c) * np.sqrt(w[:, None])
            _, vec = np.linalg.eigh(Q.T @ Q)
            n = vec[:, 0]
            u = np.array([n[1], -n[0]])
        free[sub[ms]] = False
        iv = np.sort(np.column_stack([(q0[ms] - c) @ u, (q1[ms] - c) @ u]), axis=1)
        iv = iv[np.argsort(iv[:, 0])]
        sup, a0, a1 = 0.0, iv[0, 0], iv[0, 1]
        for a, b in iv[1:]:                                        # union of the segments' intervals
            if a > a1:
                sup, a0, a1 = sup + a1 - a0, a, b
            else:
                a1 = max(a1, b)
        sup += a1 - a0
        if sup * f >= min_support_px:
            lines.append(dict(c=c, u=u, n=n, s0=float(iv[:, 0].min()), s1=float(iv[:, 1].max()), support=sup))
    lines.sort(key=lambda q: -q["support"])
    return lines[:max_lines]


def _corners(lines, gap, over):
    """Corners: {(i, end_i): [(j, end_j, X)]} for line pairs meeting near a supported end of each."""
    out = {}
    m = len(lines)
    if m < 2:
        return out
    C = np.array([q["c"] for q in lines])
    U = np.array([q["u"] for q in lines])
    S0 = np.array([q["s0"] for q in lines])
    S1 = np.array([q["s1"] for q in lines])
    i, j = np.triu_indices(m, 1)
    cr = U[i, 0] * U[j, 1] - U[i, 1] * U[j, 0]                    # sin of the angle between the lines
    keep = np.abs(cr) > np.sin(np.radians(25))
    i, j, cr = i[keep], j[keep], cr[keep]
    dc = C[j] - C[i]
    s = (dc[:, 0] * U[j, 1] - dc[:, 1] * U[j, 0]) / cr             # crossing c_i + s u_i = c_j + t u_j
    t = (dc[:, 0] * U[i, 1] - dc[:, 1] * U[i, 0]) / cr

    def end(q, k):
        e0 = (S0[k] - gap <= q) & (q <= S0[k] + over)
        e1 = (S1[k] - over <= q) & (q <= S1[k] + gap)
        return np.where(e0, 0, np.where(e1, 1, -1))

    ei, ej = end(s, i), end(t, j)
    for k in np.nonzero((ei >= 0) & (ej >= 0))[0]:
        X = C[i[k]] + s[k] * U[i[k]]
        out.setdefault((int(i[k]), int(ei[k])), []).append((int(j[k]), int(ej[k]), X))
        out.setdefault((int(j[k]), int(ej[k])), []).append((int(i[k]), int(ei[k]), X))
    return out


def _cross3(a, b):
    """Cross product of two 3-vectors (``np.cross`` costs ~50 us a call, this ~2 us)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _leg_dir(line, end):
    """Unit image direction of a line leaving its corner at ``end`` (0: towards s1, 1: towards s0)."""
    return line["u"] if end == 0 else -line["u"]


def _u_pose(x1, x2, la, lc, ta, W, H):
    """Board pose from a U-shape: base corners x1, x2 (normalised), legs la, lc (homogeneous lines), ta the image
    direction of leg a from x1. Returns a 4 x 4 ``{}^C T_B`` or None."""
    v = _cross3(la, lc)                                          # vanishing point of the legs
    nv = np.linalg.norm(v)
    if nv < 1e-12:
        return None
    d = v / nv
    X1, X2 = np.array([x1[0], x1[1], 1.0]), np.array([x2[0], x2[1], 1.0])
    if (d[:2] - x1 * d[2]) @ ta < 0:                              # the legs run from the base into the board
        d = -d
    den = X2 @ d
    if abs(den) < 1e-12:
        return None
    lam2 = (X1 @ d) / den                                         # base perpendicular to the legs (lambda_1 = 1)
    if lam2 <= 0:
        return None
    P1, P2 = X1, lam2 * X2
    k = W / np.linalg.norm(P2 - P1)
    P1, P2 = k * P1, k * P2
    x = (P2 - P1) / W
    y = d - (d @ x) * x
    y /= np.linalg.norm(y)
    z = _cross3(x, y)
    centre = 0.5 * (P1 + P2) + 0.5 * H * y
    if z @ centre > 0:                                            # the board's z axis towards the camera
        x, z = -x, -z
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, centre
    return T


def _outline_poses(small, intr, target, zrange, tol_px=2.0, max_poses=120):
    """Board poses from U-shapes of the outline (see the module docstring): list of 4 x 4, and a reason when empty."""
    f = 0.5 * (intr.fx + intr.fy)
    W, H = float(target.width), float(target.height)
    side_min = f * min(W, H) / zrange[1]                           # shortest side the searched distances allow, px
    seg, L = _segments(small, intr)
    if not len(seg):
        return [], "no straight edges in the image"
    lines = _merge_lines(seg, L, f, tol_px, 0.25 * side_min)
    if len(lines) < 3:
        return [], f"{len(lines)} straight edges of a board side's length, need 3"
    gap, over = _GAP_FRAC * side_min / f, _OVER_PX / f
    corners = _corners(lines, gap, over)
    hom = [np.array([l["n"][0], l["n"][1], -(l["n"] @ l["c"])]) for l in lines]
    poses, seen = [], set()
    for b, lb in enumerate(lines):
        for (ja, ea, Xa) in corners.get((b, 0), []):
            for (jc, ec, Xc) in corners.get((b, 1), []):
                if ja == jc:
                    continue
                ta, tc = _leg_dir(lines[ja], ea), _leg_dir(lines[jc], ec)
                if np.sign(ta @ lb["n"]) != np.sign(tc @ lb["n"]):
                    continue                                      # legs on opposite sides of the base
                for Wb, Hb in ((W, H),) if W == H else ((W, H), (H, W)):
                    T = _u_pose(Xa, Xc, hom[ja], hom[jc], ta, Wb, Hb)
                    if T is None or not (zrange[0] <= T[2, 3] <= zrange[1]):
                        continue
                    if -T[:3, 2] @ T[:3, 3] / np.linalg.norm(T[:3, 3]) < np.cos(np.radians(75)):
                        continue
                    # the legs must end near the far corners the pose predicts
                    ok = True
                    for j, X0 in ((ja, Xa), (jc, Xc)):
                        l = lines[j]
                        P0 = np.array([X0[0], X0[1], 1.0])
                        # the far corner: the base corner (on the board plane) moved by the side along the legs
                        far = (T[:3, 3] @ T[:3, 2]) / (P0 @ T[:3, 2]) * P0 + Hb * T[:3, 1]
                        if far[2] <= 0:
                            ok = False
                            break
                        xf = far[:2] / far[2]
                        s_far = (xf - l["c"]) @ l["u"]
                        s_near = (X0 - l["c"]) @ l["u"]
                        lo, hi = sorted((s_near, s_far))
                        if l["s0"] < lo - 0.1 * abs(s_far - s_near) or l["s1"] > hi + 0.1 * abs(s_far - s_near):
                            ok = False
                            break
                    if not ok:
                        continue
                    key = tuple(np.round(T[:3, 3] / 0.02).astype(int))
                    if key in seen:
                        continue
                    seen.add(key)
                    poses.append(T)
    if not poses:
        return [], f"{len(lines)} straight edges, {sum(len(v) for v in corners.values()) // 2} corners, no three " \
                   f"sides of a board in the searched distances"
    return poses[:max_poses], ""



def _side_offsets(ol, T, target, f):
    """Median offset (px) of each measured outline side (``_outline_fields`` output, undistorted normalised
    points) from where the pose ``T`` puts that side: {side name: px}."""
    W2, H2, th = target.width / 2, target.height / 2, float(target.thickness)
    xy, kind, face = ol["outline_xy"], ol["outline_side"], ol["outline_face"]
    R, t = T[:3, :3], T[:3, 3]
    out = {}
    lines = {}
    for name, a, b, k in (("left", (-W2, -H2), (-W2, H2), 0), ("right", (W2, -H2), (W2, H2), 0),
                          ("bottom", (-W2, -H2), (W2, -H2), 1), ("top", (-W2, H2), (W2, H2), 1)):
        for fc in (0, 1):
            z = -th if fc else 0.0
            P = np.array([[a[0], a[1], z], [b[0], b[1], z]]) @ R.T + t
            if np.any(P[:, 2] <= 0):
                continue
            p0, p1 = P[0, :2] / P[0, 2], P[1, :2] / P[1, 2]
            d = (p1 - p0) / np.linalg.norm(p1 - p0)
            lines[(name, fc)] = (p0, np.array([-d[1], d[0]]), k)
    for name in ("left", "right", "bottom", "top"):
        cand = [(key, v) for key, v in lines.items() if key[0] == name]
        for (nm, fc), (p0, n, k) in cand:
            m = (kind == k) & (face == fc)
            if not m.any():
                continue
            dist = (xy[m] - p0) @ n
            # the points of this side: nearer to this side's line than to the opposite one
            opp = [v for key, v in lines.items() if key[1] == fc and key[0] != nm and v[2] == k]
            if opp:
                q0, qn, _ = opp[0]
                mine = np.abs(dist) < np.abs((xy[m] - q0) @ qn)
                dist = dist[mine]
            if len(dist):
                out[nm] = float(np.median(dist) * f)
    return out
