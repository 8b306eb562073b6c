"""Textured street-like scenes of Paper F's target: a printed board in front of a procedural background.

Beyond the thesis (issue 20). The workbook's own ray-cast scenes (:mod:`._raycast_f`) show a plain board in front
of a plain wall; a user's images do not. This renderer makes the harder kind, fast enough (about 0.2 s per
1920 x 1200 image) to be regenerated from its seed wherever it is needed:

* the board -- exact geometry: every pixel's ray (through the lens distortion) is intersected with the board
  plane; the board outline and the hole rims are anti-aliased analytically from the signed distance in the
  board plane over the pixel's footprint, so an edge's 50 % level lies exactly on the true rim;
* its print up to the hole rims -- an analytic (box-filtered) checkerboard of a given square size and phase, or
  text strokes and logo blobs rasterised in the board plane (1 mm texels);
* a background seen through the holes and around the board, drawn in image space by one of several procedural
  generators (:data:`BACKGROUNDS`), sometimes partly or wholly of the board's own colour;
* clutter circles elsewhere in view (wheels, round signs on poles, round windows, rings);
* a lighting gradient across the board and across the image, vignetting, mild optical blur, signal-dependent
  sensor noise, and JPEG compression (``cv2.imencode``).

The background is a picture far behind the board (a single view has no parallax to show otherwise); only the
board's geometry is ground truth. This module MAKES data; analysis code never imports it.
"""
from __future__ import annotations

import numpy as np

from ..fusion.camera import CameraIntrinsics, project_points
from ..fusion.target import CircleTarget

__all__ = ["textured_camera", "textured_target", "render_textured", "BACKGROUNDS", "board_pose"]

# a 1920 x 1200 automotive camera: the intrinsics of the OpenCalib road camera (data/F_sensorscalib)
_CAM = dict(width=1920, height=1200, fx=2109.75, fy=2071.72, cx=949.828, cy=576.237,
            dist=(-0.108145, 0.138668, -0.0037976, -0.0048413, 0.0))


def textured_camera() -> CameraIntrinsics:
    """The 1920 x 1200 camera of the textured scenes (the OpenCalib road camera's K and distortion)."""
    return CameraIntrinsics(**_CAM)


def textured_target() -> CircleTarget:
    """The board of the textured scenes: 1.2 x 1.2 m, four r = 0.105 m holes at (+-0.3, +-0.3) m."""
    return CircleTarget(width=1.2, height=1.2, hole_radius=0.105,
                        hole_centres=((-0.3, -0.3), (0.3, -0.3), (0.3, 0.3), (-0.3, 0.3)))


_RAYS: dict = {}


def _rays(intr: CameraIntrinsics):
    """Undistorted normalised coordinates of every pixel centre (cached per camera): (xn, yn), each (H, W)."""
    key = (intr.width, intr.height, intr.fx, intr.fy, intr.cx, intr.cy, tuple(intr.dist))
    if key not in _RAYS:
        uu, vv = np.meshgrid(np.arange(intr.width, dtype=np.float64), np.arange(intr.height, dtype=np.float64))
        xy = intr.undistort_pixels(np.column_stack([uu.ravel(), vv.ravel()]))
        _RAYS[key] = (xy[:, 0].reshape(intr.height, intr.width).astype(np.float32),
                      xy[:, 1].reshape(intr.height, intr.width).astype(np.float32))
    return _RAYS[key]


def _rot(yaw, pitch, roll):
    """Rotation of the board about the camera's y (yaw), x (pitch) and the board normal (roll), degrees."""
    a, b, c = np.radians([yaw, pitch, roll])
    Ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    Rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    Rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return Ry @ Rx @ Rz


def board_pose(pose: dict) -> np.ndarray:
    """``{}^C T_B`` of a pose dict (x, y, distance in m; yaw, pitch, roll in deg): face-on, then rotated.

    {B}: x right, y up as seen from the camera, z towards it (the convention of :class:`CircleTarget`).
    """
    R_face = np.diag([1.0, -1.0, -1.0])
    T = np.eye(4)
    T[:3, :3] = _rot(pose["yaw"], pose["pitch"], 0.0) @ R_face @ _rot(0.0, 0.0, pose["roll"])
    T[:3, 3] = (pose["x"], pose["y"], pose["distance"])
    return T


# ----------------------------------------------------------------------------------------------------------
# procedural image-space pieces
def _value_noise(rng, H, W, cells, octaves=4):
    """Fractal value noise in [0, 1] on an H x W grid, coarsest ``cells`` cells across."""
    import cv2

    out = np.zeros((H, W), np.float32)
    amp, tot = 1.0, 0.0
    for o in range(octaves):
        n = max(2, int(cells * 2 ** o))
        g = rng.random((max(2, n * H // W), n)).astype(np.float32)
        out += amp * cv2.resize(g, (W, H), interpolation=cv2.INTER_CUBIC)
        tot += amp
        amp *= 0.55
    out /= tot
    lo, hi = np.percentile(out[::8, ::8], [1, 99])
    return np.clip((out - lo) / max(hi - lo, 1e-6), 0, 1)


def _palette(rng, k):
    return rng.uniform(0.05, 0.95, (k, 3)).astype(np.float32)


def _mix(t, cols):
    """Piecewise-linear colour map of t in [0, 1] through the rows of ``cols``."""
    k = len(cols) - 1
    s = np.clip(t, 0, 1) * k
    i = np.minimum(s.astype(np.int32), k - 1)
    f = (s - i)[..., None]
    return cols[i] * (1 - f) + cols[i + 1] * f


def _bg_noise(rng, H, W):
    import cv2

    cols = _palette(rng, 3)
    t = _value_noise(rng, H // 2, W // 2, rng.uniform(3, 12))
    img = cv2.resize(_mix(t, cols), (W, H), interpolation=cv2.INTER_LINEAR)
    return img * (0.8 + 0.4 * _value_noise(rng, H, W, 30, 2)[..., None])


def _bg_stripes(rng, H, W):
    import cv2

    img = np.zeros((H, W, 3), np.float32) + _palette(rng, 1)[0]
    L = float(np.hypot(H, W))
    for _ in range(rng.integers(2, 4)):
        a = rng.uniform(0, np.pi)
        period = rng.uniform(10, 120)
        width = period * rng.uniform(0.2, 0.7)
        col = tuple(float(v) for v in _palette(rng, 1)[0])
        d, e = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
        layer = img.copy()
        for o in np.arange(-L / 2, L / 2, period) + rng.uniform(0, period):
            c = np.array([W / 2, H / 2]) + o * d
            poly = np.array([c - L * e, c + L * e, c + L * e + width * d, c - L * e + width * d]) * 16
            cv2.fillPoly(layer, [poly.astype(np.int32)], col, cv2.LINE_AA, 4)
        img = cv2.addWeighted(img, 0.2, layer, 0.8, 0.0)
    return img


def _bg_buildings(rng, H, W):
    import cv2

    sky = np.linspace(rng.uniform(0.7, 0.95), rng.uniform(0.45, 0.7), H, dtype=np.float32)[:, None, None]
    img = np.broadcast_to(sky * np.array([1.0, 0.95, 0.85], np.float32)[::-1], (H, W, 3)).copy()
    x = -rng.uniform(0, 200)
    while x < W:
        w = rng.uniform(150, 600)
        top = rng.uniform(-0.2, 0.5) * H
        col = tuple(float(c) for c in rng.uniform(0.15, 0.9, 3))
        cv2.rectangle(img, (int(x), int(top)), (int(x + w), H), col, -1)
        wc = tuple(float(c) for c in rng.uniform(0.05, 0.6, 3))
        ww, wh = rng.uniform(15, 60), rng.uniform(20, 80)
        gx, gy = ww * rng.uniform(1.4, 2.5), wh * rng.uniform(1.3, 2.2)
        round_w = rng.random() < 0.3
        for yy in np.arange(top + gy * 0.5, H - wh, gy):
            for xx in np.arange(x + gx * 0.3, x + w - ww, gx):
                if round_w:
                    cv2.circle(img, (int((xx + ww / 2) * 16), int((yy + wh / 2) * 16)), int(ww / 2 * 16), wc, -1,
                               cv2.LINE_AA, 4)
                else:
                    cv2.rectangle(img, (int(xx), int(yy)), (int(xx + ww), int(yy + wh)), wc, -1)
        x += w + rng.uniform(-50, 80)
    return img * (0.85 + 0.3 * _value_noise(rng, H, W, 40, 2)[..., None])


def _bg_foliage(rng, H, W):
    import cv2

    base = np.array([rng.uniform(0.05, 0.2), rng.uniform(0.25, 0.5), rng.uniform(0.1, 0.3)], np.float32)[::-1]
    img = np.zeros((H, W, 3), np.float32) + base
    for scale in (60, 25, 10):
        for _ in range(int(H * W / scale ** 2 / 6)):
            c = (int(rng.uniform(0, W) * 16), int(rng.uniform(0, H) * 16))
            ax = (int(rng.uniform(0.4, 1.0) * scale * 16), int(rng.uniform(0.3, 0.8) * scale * 16))
            g = base * rng.uniform(0.4, 2.2) + rng.uniform(-0.08, 0.08, 3).astype(np.float32)
            cv2.ellipse(img, c, ax, rng.uniform(0, 180), 0, 360, tuple(float(v) for v in np.clip(g, 0, 1)), -1,
                        cv2.LINE_AA, 4)
    return img


def _bg_bricks(rng, H, W):
    import cv2

    mortar = tuple(float(v) for v in rng.uniform(0.5, 0.85, 3))
    img = np.zeros((H, W, 3), np.float32) + np.array(mortar, np.float32)
    bh, bw = rng.uniform(14, 40), 0
    bw = bh * rng.uniform(2.0, 3.2)
    gap = max(1.5, bh * 0.12)
    base = rng.uniform(0.2, 0.7, 3)
    for r, y in enumerate(np.arange(-bh, H + bh, bh + gap)):
        off = (r % 2) * bw / 2
        for x in np.arange(-bw + off, W + bw, bw + gap):
            col = tuple(float(v) for v in np.clip(base * rng.uniform(0.7, 1.3) + rng.normal(0, 0.03, 3), 0, 1))
            cv2.rectangle(img, (int(x), int(y)), (int(x + bw), int(y + bh)), col, -1)
    return img * (0.8 + 0.4 * _value_noise(rng, H, W, 20, 3)[..., None])


def _bg_mosaic(rng, H, W):
    import cv2

    n = int(rng.integers(40, 250))
    h, w = H // 8, W // 8
    pts = np.column_stack([rng.uniform(0, w, n), rng.uniform(0, h, n)]).astype(np.float32)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    d = (xx[..., None] - pts[:, 0]) ** 2 + (yy[..., None] - pts[:, 1]) ** 2
    lab = np.argmin(d, axis=2)
    cols = _palette(rng, n)
    small = cols[lab]
    img = cv2.resize(small, (W, H), interpolation=cv2.INTER_NEAREST)
    return img * (0.85 + 0.3 * _value_noise(rng, H, W, 25, 2)[..., None])


def _bg_street(rng, H, W):
    import cv2

    hor = int(rng.uniform(0.35, 0.6) * H)
    img = np.zeros((H, W, 3), np.float32)
    img[:hor] = np.linspace(0.95, 0.7, hor, dtype=np.float32)[:, None, None] * np.array([0.95, 0.85, 0.7],
                                                                                         np.float32)
    x = 0.0
    while x < W:                                           # distant skyline
        w = rng.uniform(40, 200)
        top = hor - rng.uniform(20, 0.35 * H)
        cv2.rectangle(img, (int(x), int(top)), (int(x + w), hor), tuple(float(v) for v in rng.uniform(0.2, 0.7, 3)),
                      -1)
        x += w
    road = np.float32(rng.uniform(0.2, 0.45))
    img[hor:] = road * (0.85 + 0.3 * _value_noise(rng, H - hor, W, 60, 3)[..., None])
    vx = rng.uniform(0.3, 0.7) * W                          # vanishing point of the lane markings
    for k in range(-3, 4):
        xb = vx + k * rng.uniform(0.35, 0.5) * W
        for t0 in np.arange(0.02, 1.0, 0.12):
            t1 = t0 + 0.06
            ya, yb = hor + t0 ** 1.5 * (H - hor), hor + t1 ** 1.5 * (H - hor)
            xa, xb2 = vx + (xb - vx) * t0 ** 1.5, vx + (xb - vx) * t1 ** 1.5
            wa, wb = 2 + 18 * t0 ** 1.5, 2 + 18 * t1 ** 1.5
            poly = np.array([[xa - wa, ya], [xa + wa, ya], [xb2 + wb, yb], [xb2 - wb, yb]]) * 16
            cv2.fillPoly(img, [poly.astype(np.int32)], (0.9, 0.92, 0.92), cv2.LINE_AA, 4)
    for _ in range(rng.integers(1, 4)):                    # cars: body and two wheels
        cx, cy = rng.uniform(0, W), rng.uniform(hor, H)
        s = 0.3 + (cy - hor) / (H - hor) * 1.5
        bw, bh = 360 * s, 110 * s
        col = tuple(float(v) for v in rng.uniform(0.05, 0.9, 3))
        cv2.rectangle(img, (int(cx - bw / 2), int(cy - bh)), (int(cx + bw / 2), int(cy)), col, -1)
        for wx in (cx - bw / 3, cx + bw / 3):
            _wheel(img, wx, cy, 38 * s)
    return img


def _bg_graffiti(rng, H, W):
    import cv2

    img = np.zeros((H, W, 3), np.float32) + rng.uniform(0.3, 0.9, 3).astype(np.float32)
    img *= (0.85 + 0.3 * _value_noise(rng, H, W, 10, 3)[..., None])
    for _ in range(int(rng.integers(15, 40))):
        col = tuple(float(v) for v in rng.uniform(0, 1, 3))
        kind = rng.integers(0, 3)
        if kind == 0:
            pts = np.cumsum(rng.normal(0, 60, (int(rng.integers(3, 8)), 2)), axis=0) + [rng.uniform(0, W),
                                                                                        rng.uniform(0, H)]
            cv2.polylines(img, [(pts * 16).astype(np.int32)], False, col, int(rng.uniform(3, 25)), cv2.LINE_AA, 4)
        elif kind == 1:
            txt = "".join(rng.choice(list("ABCDEFGHKMNORSTWXZ0123456789"), int(rng.integers(2, 7))))
            _put_text(img, txt, (int(rng.uniform(-50, W)), int(rng.uniform(0, H))), cv2.FONT_HERSHEY_SIMPLEX,
                      rng.uniform(1.0, 6.0), col, int(rng.uniform(2, 16)))
        else:
            cv2.circle(img, (int(rng.uniform(0, W) * 16), int(rng.uniform(0, H) * 16)), int(rng.uniform(10, 120) * 16),
                       col, int(rng.uniform(3, 20)), cv2.LINE_AA, 4)
    return img


#: the background generators: the study set uses the first four, the held-out set the other four
BACKGROUNDS = {"noise": _bg_noise, "stripes": _bg_stripes, "buildings": _bg_buildings, "foliage": _bg_foliage,
               "bricks": _bg_bricks, "mosaic": _bg_mosaic, "street": _bg_street, "graffiti": _bg_graffiti}


def _put_text(img, txt, org, font, scale, col, thick):
    """``cv2.putText`` (8-bit only) onto a float image: draw an anti-aliased mask, blend the colour with it."""
    import cv2

    (tw, th), base = cv2.getTextSize(txt, font, scale, thick)
    x0, y0 = max(org[0] - thick, 0), max(org[1] - th - thick, 0)
    x1, y1 = min(org[0] + tw + thick, img.shape[1]), min(org[1] + base + thick, img.shape[0])
    if x1 <= x0 or y1 <= y0:
        return
    m = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.putText(m, txt, (org[0] - x0, org[1] - y0), font, scale, 255, thick, cv2.LINE_AA)
    a = (m.astype(np.float32) / 255.0)[..., None]
    img[y0:y1, x0:x1] = img[y0:y1, x0:x1] * (1 - a) + a * np.asarray(col, np.float32)


def _wheel(img, x, y, r):
    import cv2

    c = (int(x * 16), int(y * 16))
    cv2.circle(img, c, int(r * 16), (0.05, 0.05, 0.05), -1, cv2.LINE_AA, 4)
    cv2.circle(img, c, int(0.6 * r * 16), (0.55, 0.55, 0.58), -1, cv2.LINE_AA, 4)
    cv2.circle(img, c, int(0.2 * r * 16), (0.2, 0.2, 0.2), -1, cv2.LINE_AA, 4)


def _clutter(img, rng, n, r_range):
    """Circles elsewhere in view: wheels, round signs on poles, round windows, rings, plain discs."""
    import cv2

    H, W = img.shape[:2]
    for _ in range(n):
        kind = int(rng.integers(0, 5))
        x, y = rng.uniform(0, W), rng.uniform(0, H)
        r = rng.uniform(*r_range)
        if kind == 0:
            _wheel(img, x, y, r)
            if rng.random() < 0.7:
                _wheel(img, x + rng.choice([-1, 1]) * r * rng.uniform(5, 7), y, r)
        elif kind == 1:
            cv2.rectangle(img, (int(x - 0.08 * r), int(y)), (int(x + 0.08 * r), H), (0.35, 0.35, 0.35), -1)
            rim = (0.1, 0.1, 0.8) if rng.random() < 0.6 else (0.7, 0.3, 0.1)
            cv2.circle(img, (int(x * 16), int(y * 16)), int(r * 16), rim, -1, cv2.LINE_AA, 4)
            cv2.circle(img, (int(x * 16), int(y * 16)), int(0.75 * r * 16), (0.95, 0.95, 0.95), -1, cv2.LINE_AA, 4)
        elif kind == 2:
            cv2.circle(img, (int(x * 16), int(y * 16)), int(r * 1.15 * 16), (0.85, 0.85, 0.8), -1, cv2.LINE_AA, 4)
            cv2.circle(img, (int(x * 16), int(y * 16)), int(r * 16), tuple(float(v) for v in rng.uniform(0, 0.4, 3)),
                       -1, cv2.LINE_AA, 4)
        elif kind == 3:
            cv2.circle(img, (int(x * 16), int(y * 16)), int(r * 16), tuple(float(v) for v in rng.uniform(0, 1, 3)),
                       int(rng.uniform(3, 0.3 * r)), cv2.LINE_AA, 4)
        else:
            cv2.ellipse(img, (int(x * 16), int(y * 16)), (int(r * 16), int(r * rng.uniform(0.7, 1.0) * 16)),
                        rng.uniform(0, 180), 0, 360, tuple(float(v) for v in rng.uniform(0, 1, 3)), -1, cv2.LINE_AA, 4)


# ----------------------------------------------------------------------------------------------------------
# the print
_TEXT_CACHE: dict = {}


def _checker(x, y, w, square, phase, dark, light):
    """Box-filtered checkerboard albedo at board coordinates (x, y) for a footprint ``w`` (all m)."""
    def sq(t):
        u = (t - phase) / square
        f = u - np.floor(u)
        d = np.minimum(f, 1 - f) * square                      # distance to the nearest grid line
        s = 1 - 2 * (np.floor(u) % 2)
        return s * np.clip(d / (0.5 * w), 0, 1)
    m = 0.5 + 0.5 * sq(x) * sq(y)                              # 1 on "light" squares
    return dark[None, :] * (1 - m[:, None]) + light[None, :] * m[:, None]


def _text_print(seed, size_m, texel, base, ink):
    """Text strokes and logo blobs in the board plane (texel m), cached per seed."""
    import cv2

    key = (seed, size_m, texel)
    if key in _TEXT_CACHE:
        return _TEXT_CACHE[key]
    rng = np.random.default_rng(seed)
    n = int(round(size_m / texel))
    tex = np.zeros((n, n, 3), np.float32) + base
    for _ in range(int(rng.integers(8, 18))):                 # lines of text
        txt = "".join(rng.choice(list("ABCDEFGHIJKLMNOPRSTUVWXYZ0123456789 -"), int(rng.integers(3, 14))))
        col = tuple(float(v) for v in (ink if rng.random() < 0.6 else rng.uniform(0, 0.8, 3)))
        _put_text(tex, txt, (int(rng.uniform(-0.1, 0.8) * n), int(rng.uniform(0.05, 1.0) * n)),
                  int(rng.choice([cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_TRIPLEX])),
                  rng.uniform(1.5, 6.0), col, int(rng.uniform(3, 14)))
    for _ in range(int(rng.integers(2, 6))):                  # logos: discs, rings, polygons
        col = tuple(float(v) for v in rng.uniform(0, 0.9, 3))
        c = (int(rng.uniform(0, n) * 16), int(rng.uniform(0, n) * 16))
        rr = int(rng.uniform(0.03, 0.15) * n * 16)
        k = rng.integers(0, 3)
        if k == 0:
            cv2.circle(tex, c, rr, col, -1, cv2.LINE_AA, 4)
        elif k == 1:
            cv2.circle(tex, c, rr, col, max(int(rr / 16 * 0.3), 3), cv2.LINE_AA, 4)
        else:
            m = int(rng.integers(3, 7))
            a = np.linspace(0, 2 * np.pi, m, endpoint=False) + rng.uniform(0, 6)
            poly = np.column_stack([c[0] + rr * np.cos(a), c[1] + rr * np.sin(a)]).astype(np.int32)
            cv2.fillPoly(tex, [poly], col, cv2.LINE_AA, 4)
    tex = cv2.GaussianBlur(tex, (0, 0), 0.7)
    _TEXT_CACHE.clear()
    _TEXT_CACHE[key] = tex
    return tex


# ----------------------------------------------------------------------------------------------------------
def render_textured(p: dict, intr: CameraIntrinsics | None = None, target: CircleTarget | None = None):
    """Render one textured scene from its parameter dict (see :func:`flexlib.virtual_lab.paper_f_textured.scene`).

    Returns
    -------
    (ndarray, dict)
        The 8-bit BGR image (after JPEG compression) and the truth: ``T_cam_target`` and the projected true hole
        centres ``centres_px`` (n, 2), in the target's order (``None`` without a board).
    """
    import cv2

    intr = intr or textured_camera()
    target = target or textured_target()
    H, W = intr.height, intr.width
    rng = np.random.default_rng(p["seed"])
    bg = BACKGROUNDS[p["background"]](rng, H, W).astype(np.float32)
    _clutter(bg, rng, int(p["clutter"]), (25.0, 110.0))
    base = np.asarray(p["board_rgb"], np.float32)
    truth = {"T_cam_target": None, "centres_px": None}
    if p.get("board_colour_bg"):
        # a panel of the board's own colour (lit like the board) behind the board, or the whole background
        shade = np.float32(p["light"]["board_gain"])
        if p["board_colour_bg"] == "all":
            bg = bg * 0.08 + 0.92 * base * shade
        else:
            x0, y0 = rng.uniform(0, 0.6) * W, rng.uniform(0, 0.6) * H
            x1, y1 = x0 + rng.uniform(0.3, 0.7) * W, y0 + rng.uniform(0.3, 0.7) * H
            cv2.rectangle(bg, (int(x0), int(y0)), (int(x1), int(y1)), tuple(float(v) for v in base * shade), -1)
    img = bg
    if p.get("board", True):
        T = board_pose(p["pose"])
        img = _composite_board(img, p, intr, target, T, base)
        truth["T_cam_target"] = T
        truth["centres_px"] = project_points(target.centres() @ T[:3, :3].T + T[:3, 3], intr)
    occ = p.get("occluder")
    if occ:                                                     # something in front of the board (tests)
        c = truth["centres_px"][int(occ["hole"])]
        rr = float(occ["radius_px"])
        cv2.circle(img, (int(c[0] * 16), int(c[1] * 16)), int(rr * 16), tuple(occ.get("rgb", (0.3, 0.25, 0.2))), -1,
                   cv2.LINE_AA, 4)
    # lighting over the image, vignetting, optics, sensor, JPEG
    L = p["light"]
    yy = np.linspace(-1, 1, H, dtype=np.float32)[:, None]
    xx = np.linspace(-1, 1, W, dtype=np.float32)[None, :]
    gain = (1 + L["img_gx"] * xx + L["img_gy"] * yy) * (1 - L["vignette"] * (xx ** 2 + yy ** 2) / 2)
    img *= gain[..., None]
    img = cv2.GaussianBlur(img, (0, 0), float(p["blur_px"]))
    np.clip(img, 0, 1, out=img)
    # signal-dependent sensor noise (variance noise_dn^2 + 0.02 DN x signal), cv2's seeded normal generator
    noise = np.empty_like(img)
    cv2.setRNGSeed(int(p["seed"]) % (2 ** 31))
    cv2.randn(noise, 0.0, 1.0)
    img *= 255.0
    noise *= np.sqrt(np.float32(p["noise_dn"]) ** 2 + np.float32(0.02) * img)
    img += noise
    img = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    ok, buf = cv2.imencode(".jpg", img[:, :, ::-1].copy(), [cv2.IMWRITE_JPEG_QUALITY, int(p["jpeg_quality"])])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return cv2.imdecode(buf, cv2.IMREAD_COLOR), truth


def _composite_board(img, p, intr, target, T, base):
    """Alpha-composite the printed board with its holes over ``img`` (H, W, 3 float RGB in [0, 1])."""
    import cv2

    xn, yn = _rays(intr)
    W2, H2 = target.width / 2, target.height / 2
    corners = np.array([[-W2, -H2, 0], [W2, -H2, 0], [W2, H2, 0], [-W2, H2, 0]]) @ T[:3, :3].T + T[:3, 3]
    uv = project_points(corners, intr)
    u0, v0 = np.clip(np.floor(uv.min(axis=0)) - 4, 0, None).astype(int)
    u1, v1 = np.ceil(uv.max(axis=0)) + 5
    u1, v1 = int(min(u1, intr.width)), int(min(v1, intr.height))
    if u1 <= u0 or v1 <= v0:
        return img
    hh, ww = v1 - v0, u1 - u0
    x = xn[v0:v1, u0:u1]
    y = yn[v0:v1, u0:u1]
    R, t = T[:3, :3].astype(np.float32), T[:3, 3].astype(np.float32)
    n = R[:, 2]
    den = n[0] * x + n[1] * y + n[2]
    lam = np.float32(n @ t) / den                              # depth along (x, y, 1)
    px, py, pz = lam * x - t[0], lam * y - t[1], lam - t[2]
    bx = px * R[0, 0] + py * R[1, 0] + pz * R[2, 0]            # board coordinates, m
    by = px * R[0, 1] + py * R[1, 1] + pz * R[2, 1]
    f = np.float32(0.5 * (intr.fx + intr.fy))
    nr = np.sqrt(x * x + y * y + 1)
    w = lam * nr / f / np.maximum(np.abs(den) / nr, 0.2)      # pixel footprint on the board, m
    alpha = np.clip(0.5 + (W2 - np.abs(bx)) / w, 0, 1) * np.clip(0.5 + (H2 - np.abs(by)) / w, 0, 1)
    for c, r in zip(target.centres(), target.radii()):
        ring = np.array([[c[0] + 1.3 * r * np.cos(a), c[1] + 1.3 * r * np.sin(a), 0.0]
                         for a in np.linspace(0, 2 * np.pi, 16, endpoint=False)]) @ T[:3, :3].T + T[:3, 3]
        q = project_points(ring, intr)
        a0, b0 = np.clip(np.floor(q.min(axis=0)).astype(int) - [u0, v0], 0, [ww, hh])
        a1, b1 = np.clip(np.ceil(q.max(axis=0)).astype(int) + 1 - [u0, v0], 0, [ww, hh])
        sl = (slice(b0, b1), slice(a0, a1))
        alpha[sl] *= np.clip(0.5 + (np.hypot(bx[sl] - np.float32(c[0]), by[sl] - np.float32(c[1])) - np.float32(r))
                             / w[sl], 0, 1)
    alpha[lam <= 0] = 0
    bx, by, w = bx.ravel(), by.ravel(), w.ravel()
    pr = p["print"]
    if pr["kind"] == "checker":
        dark = np.asarray(pr["dark_rgb"], np.float32)
        alb = _checker(bx, by, w, np.float32(pr["square_m"]), np.float32(pr["phase_m"]), dark, base)
        if pr.get("margin_m", 0) > 0:                          # a plain margin round the pattern
            inner = W2 - pr["margin_m"]
            mm = np.clip(0.5 + (inner - np.maximum(np.abs(bx), np.abs(by))) / w, 0, 1)[:, None]
            alb = alb * mm + base[None, :] * (1 - mm)
    else:
        texel = 0.001
        tex = _text_print(int(pr["seed"]), target.width, texel, base, np.asarray(pr["dark_rgb"], np.float32))
        mx = ((bx + W2) / texel - 0.5).reshape(hh, ww)
        my = ((H2 - by) / texel - 0.5).reshape(hh, ww)
        alb = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).reshape(-1, 3)
    L = p["light"]
    shade = np.float32(L["board_gain"]) * (1 + np.float32(L["board_gx"] / W2) * bx + np.float32(L["board_gy"] / H2) * by)
    a = alpha.reshape(-1, 1)
    col = alb * (shade[:, None] * a)
    sub = img[v0:v1, u0:u1].reshape(-1, 3)
    img[v0:v1, u0:u1] = (sub * (1 - a) + col).reshape(hh, ww, 3)
    return img
