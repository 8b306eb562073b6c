"""The board outline on the image side of the joint estimator (beyond the thesis, issue 10).

:func:`flexlib.fusion.detect_holes_image` measures the board's outer outline after the holes: sub-pixel points on
the four sides (``ImageHoles.outline_*``). Here the points are checked against the truth of the recorded
``F_study_joint`` scenes: each point is back-projected along its ray onto the TRUE board plane and its distance
to the TRUE side is expressed in px (scaled by the local image scale across the side).

Tolerance, from the measured image noise. The edge jitter of one point is ``sigma_n = sigma_I sqrt(2 pi)
sigma_b / C`` (noise over the slope of a blurred step): ``sigma_I`` is measured in each image (robust scatter of
the high-passed board, about 0.7 grey levels after the JPEG), ``C`` the measured board-vs-background step (about
65 grey levels) and ``sigma_b = 1.5 px`` an upper bound of the edge blur (renderer 0.7 px, detector 0.8 px, JPEG);
this gives ``sigma_n`` of about 0.04 px. On top of that, the renderer casts one ray per pixel centre (no
anti-aliasing), so the imaged edge is the true edge rounded to the pixel grid: an error uniform in +-0.5 px
(RMS ``1/sqrt(12) = 0.29 px``) that averages out along a side crossing many pixel rows or columns. Hence, per side:
every point within ``0.5 + 4 sigma_n`` px, RMS at most ``sqrt(1/12 + (3 sigma_n)^2)`` px, mean offset at most
``0.25 + 3 sigma_n`` px (half the rounding bound plus the noise).

Thick board (15 mm, j20 and j21): the image silhouette is the union of the front face (``z_B = 0``) and the back
face (``z_B = -t``). On a side whose wall faces the camera (the camera lies beyond that side's line in {B}, e.g.
``x_C^B < -W/2`` for the left side) the detected edge follows the back face; on every other side it follows the
front face (the back edge is hidden behind the board). Found on the recordings: j20 (yaw 20 deg, camera at
x_B = -0.66 m): left side back face (front/back lines only 0.5 px apart there, but the back face fits better),
right, bottom and top front face; j21 (yaw -28 deg, camera at x_B = +1.64 m): right side back face (2.9 px from
the front line, the lit wall between them), left, bottom and top front face. ``ImageHoles.outline_face`` says
which face each point lies on.
"""
from dataclasses import fields, replace
from functools import lru_cache

import numpy as np
import pytest

import flexlib.fusion as fu
import flexlib.fusion.holes_image as hi
from flexlib.fusion.camera import project_points
from flexlib.fusion.study import study_scene

SIGMA_BLUR_PX = 1.5
SIDES = {"left": (0, -1), "right": (0, 1), "bottom": (1, -1), "top": (1, 1)}


@lru_cache(maxsize=8)
def _scene(case):
    image, _, intr, target, _, row = study_scene(case)
    holes = fu.detect_holes_image(image, intr, target)
    return image, intr, target, np.array(row["T_cam_target"]), holes


def _grey(image):
    import cv2

    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(float)


def _edge_noise_px(image, intr, target, T):
    """sigma_n (px) from the measured image noise and board-vs-background step (see the module docstring)."""
    import cv2

    g = _grey(image)
    R, t = T[:3, :3], T[:3, 3]
    u, v = project_points(R @ np.zeros(3) + t, intr)[0].astype(int)        # board centre: between the holes
    patch = g[v - 40:v + 40, u - 40:u + 40]
    hp = patch - cv2.GaussianBlur(patch, (0, 0), 3)
    sigma_i = 1.4826 * np.median(np.abs(hp - np.median(hp)))
    ub, vb = project_points(R @ np.array([target.width / 2 + 0.06, 0, 0]) + t, intr)[0].astype(int)
    contrast = abs(patch.mean() - g[vb - 20:vb + 20, ub - 10:ub + 10].mean())
    assert contrast > 30, "the study scenes have a bright board on a dark wall"
    return sigma_i * np.sqrt(2 * np.pi) * SIGMA_BLUR_PX / contrast


def _errors_px(holes, intr, target, T, z_face):
    """Distance (px, + = outside the board) of each outline point, back-projected onto the plane z_B = z_face
    of the TRUE pose, to the TRUE side line; and the point's side name."""
    R, t = T[:3, :3], T[:3, 3]
    X = np.column_stack([holes.outline_xy, np.ones(len(holes.outline_xy))])
    n = R[:, 2]
    z = np.broadcast_to(np.asarray(z_face, float), (len(X),))
    lam = (n @ t + z) / (X @ n)                                  # n . (R [0, 0, z] + t) = n . t + z
    pb = (X * lam[:, None] - t) @ R                              # points in {B}
    i = np.arange(len(pb))
    ax = holes.outline_side
    coord = pb[i, ax]
    half = np.where(ax == 0, target.width / 2, target.height / 2)
    err_m = np.abs(coord) - half
    d = 1e-3
    moved = pb.copy()
    moved[i, ax] += np.sign(coord) * d
    scale = np.linalg.norm(project_points(moved @ R.T + t, intr) - project_points(pb @ R.T + t, intr), axis=1) / d
    names = np.array([("left", "right")[int(c > 0)] if a == 0 else ("bottom", "top")[int(c > 0)] for a, c in zip(ax, coord)])
    return err_m * scale, names


# ----------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["j03", "j00", "j07", "j18"])   # frontal, yaw -30 deg, tilted, strong distortion
def test_outline_points_lie_on_the_true_sides(case):
    image, intr, target, T, h = _scene(case)
    sn = _edge_noise_px(image, intr, target, T)
    assert 0 < sn < 0.2
    assert h.outline_sides == ("left", "right", "bottom", "top"), h.outline_reason
    assert h.outline_reason == ""
    assert h.outline_xy.shape == (len(h.outline_side), 2) and len(h.outline_face) == len(h.outline_side)
    assert np.all(h.outline_face == 0)                           # a thin board: front face only
    err, names = _errors_px(h, intr, target, T, 0.0)
    for name in SIDES:
        e = err[names == name]
        # one profile every 8 px over 90 % of the side: most of them must give an edge
        corners = project_points(target.outline() @ T[:3, :3].T + T[:3, 3], intr)
        k = {"bottom": (0, 1), "right": (1, 2), "top": (2, 3), "left": (3, 0)}[name]
        expected = 0.9 * np.linalg.norm(corners[k[0]] - corners[k[1]]) / 8.0
        assert len(e) >= 0.8 * expected, (name, len(e), expected)
        assert np.max(np.abs(e)) <= 0.5 + 4 * sn, (name, np.max(np.abs(e)))
        assert np.sqrt(np.mean(e ** 2)) <= np.sqrt(1 / 12 + (3 * sn) ** 2), (name, np.sqrt(np.mean(e ** 2)))
        assert abs(np.mean(e)) <= 0.25 + 3 * sn, (name, np.mean(e))
    # the stated scatter is that of the points about the truth (no bias hidden by the line fit)
    rms = np.sqrt(np.mean(err ** 2))
    assert 0.7 * rms <= h.outline_sigma_px <= 1.3 * rms, (h.outline_sigma_px, rms)


def _faces_expected(T, target):
    cam_b = -T[:3, :3].T @ T[:3, 3]
    return {name: int((cam_b[ax] * sgn) > (target.width if ax == 0 else target.height) / 2)
            for name, (ax, sgn) in SIDES.items()}


def _front_back_offset_px(intr, target, T, name):
    """Distance (px) between the front and back edge lines of one side, across the side, at its middle."""
    ax, sgn = SIDES[name]
    half = (target.width if ax == 0 else target.height) / 2
    p = np.zeros(3)
    p[ax] = sgn * half
    q = p.copy()
    q[1 - ax] = 0.01
    R, t = T[:3, :3], T[:3, 3]
    uf = project_points(np.array([p, q]) @ R.T + t, intr)
    ub = project_points((np.array([p, q]) - [0, 0, target.thickness]) @ R.T + t, intr)
    tan = (uf[1] - uf[0]) / np.linalg.norm(uf[1] - uf[0])
    d = ub[0] - uf[0]
    return abs(tan[0] * d[1] - tan[1] * d[0])


@pytest.mark.parametrize("case, back_sides", [("j20", {"left"}), ("j21", {"right"})])
def test_thick_board_edge_follows_the_silhouette_face(case, back_sides):
    image, intr, target, T, h = _scene(case)
    assert target.thickness == pytest.approx(0.015)
    sn = _edge_noise_px(image, intr, target, T)
    want = _faces_expected(T, target)
    assert {k for k, v in want.items() if v} == back_sides         # the recordings' geometry (docstring)
    e_front, names = _errors_px(h, intr, target, T, 0.0)
    e_back, _ = _errors_px(h, intr, target, T, -target.thickness)
    assert set(h.outline_sides) == set(SIDES), h.outline_reason
    for name in SIDES:
        m = names == name
        assert m.sum() >= 30
        assert np.all(h.outline_face[m] == want[name]), name  # the detector's face from the PnP pose
        e_on, e_off = (e_back, e_front) if want[name] else (e_front, e_back)
        rms_on, rms_off = np.sqrt(np.mean(e_on[m] ** 2)), np.sqrt(np.mean(e_off[m] ** 2))
        # the lit wall next to a back edge shifts the mid-contrast crossing a little: 0.1 px more allowed
        assert rms_on <= np.sqrt(1 / 12 + (3 * sn) ** 2) + 0.1, (name, rms_on)
        assert abs(np.mean(e_on[m])) <= 0.25 + 3 * sn, (name, np.mean(e_on[m]))
        gap = _front_back_offset_px(intr, target, T, name)
        if gap > 0.3:
            assert rms_on < rms_off, (name, rms_on, rms_off, gap)
        if gap > 1.0:                                           # clearly the followed face, not the other
            assert abs(np.mean(e_off[m])) >= gap - 0.25 - 3 * sn, (name, np.mean(e_off[m]), gap)


# ----------------------------------------------------------------------------------------------------------
def _right_of_side(intr, target, T, shape, margin_px=2.0, reach_px=250):
    """Mask of the pixels just outside the board's right side (between its corners +-60 rows)."""
    c = project_points(target.outline() @ T[:3, :3].T + T[:3, 3], intr)
    (u1, v1), (u2, v2) = c[1], c[2]                                   # lower right, upper right
    vv, uu = np.mgrid[0:shape[0], 0:shape[1]]
    u_line = u1 + (vv - v1) * (u2 - u1) / (v2 - v1)
    return (uu > u_line + margin_px) & (uu < u_line + reach_px) & (vv > min(v1, v2) - 60) & (vv < max(v1, v2) + 60)


def test_side_without_contrast_is_dropped():
    image, intr, target, T, h0 = _scene("j03")
    g = _grey(image)
    u, v = project_points(T[:3, 3], intr)[0].astype(int)
    level = np.median(g[v - 40:v + 40, u - 40:u + 40])                 # the board's own grey level
    img = image.copy()
    m = _right_of_side(intr, target, T, g.shape)
    rng = np.random.default_rng(3)
    img[m] = np.clip(level + rng.normal(0, 1.0, (m.sum(), 1)), 0, 255).astype(np.uint8)
    h = fu.detect_holes_image(img, intr, target)
    assert np.allclose(h.centres, h0.centres, atol=0.02)               # the holes are not affected
    assert h.outline_sides == ("left", "bottom", "top"), h.outline_reason
    assert "right" in h.outline_reason and "no contrast" in h.outline_reason
    _, names = _errors_px(h, intr, target, T, 0.0)
    assert "right" not in set(names)


def test_flat_grey_and_outside_the_image_give_no_edges():
    image, intr, target, T, h0 = _scene("j03")
    corners = project_points(target.outline() @ T[:3, :3].T + T[:3, 3], intr)
    # (a) the top of the board and everything above it flat grey 128 (as outside the rendered window)
    img = image.copy()
    v_top = int(np.floor(corners[2:, 1].min())) + 40
    img[:v_top] = 128
    h = fu.detect_holes_image(img, intr, target)
    assert "top" not in h.outline_sides and "top" in h.outline_reason, h.outline_reason
    assert set(h.outline_sides) == {"left", "right", "bottom"}
    uv = project_points(np.column_stack([h.outline_xy, np.ones(len(h.outline_xy))]), intr)
    assert np.all(uv[:, 1] > v_top - 1)                 # none in the flat rows (v < v_top - 1: no image data)
    # (b) the left side outside the image: content and principal point moved by dx (an exact model)
    dx = int(np.ceil(corners[[0, 3], 0].max())) + 6
    shifted = np.full_like(image, 128)
    shifted[:, :-dx] = image[:, dx:]
    intr2 = replace(intr, cx=intr.cx - dx)
    h2 = fu.detect_holes_image(shifted, intr2, target)
    assert "left" not in h2.outline_sides and "left: outside the image" in h2.outline_reason, h2.outline_reason
    assert set(h2.outline_sides) == {"right", "bottom", "top"}
    uv2 = project_points(np.column_stack([h2.outline_xy, np.ones(len(h2.outline_xy))]), intr2)
    assert np.all((uv2[:, 0] >= 0) & (uv2[:, 0] <= intr.width - 1))


def test_outline_failure_never_fails_the_detection(monkeypatch):
    image, intr, target, T, h0 = _scene("j03")

    def broken(*args, **kwargs):
        raise fu.FusionError("synthetic failure")

    monkeypatch.setattr(hi, "_board_outline", broken)
    h = fu.detect_holes_image(image, intr, target)
    assert h.outline_xy.shape == (0, 2) and h.outline_side.shape == (0,) and h.outline_sides == ()
    assert np.isnan(h.outline_sigma_px) and "synthetic failure" in h.outline_reason
    assert np.allclose(h.centres, h0.centres) and np.allclose(h.T_cam_target, h0.T_cam_target)
    h_off = fu.detect_holes_image(image, intr, target, outline=False)
    assert h_off.outline_sides == () and h_off.outline_reason == "outline not requested"
    # a blank image still fails on the holes (unchanged), not on the outline
    with pytest.raises(fu.FusionError, match="hole candidate"):
        fu.detect_holes_image(np.full_like(image, 128), intr, target)


def test_fields_kept_and_bad_input():
    names = [f.name for f in fields(fu.ImageHoles)]
    assert names[:12] == ["centres", "sigma_px", "conics", "ellipse_centres", "edge_rms_px", "n_edges",
                          "pnp_residual_px", "T_cam_target", "board_mask", "n_candidates", "edge_xy", "edge_hole"]
    assert names[12:16] == ["outline_xy", "outline_side", "outline_sigma_px", "outline_sides"]
    assert all(f.default is None for f in fields(fu.ImageHoles)[10:])
    image, intr, target, _, _ = _scene("j03")
    for bad in (0, -1.0, np.nan, np.inf, "x", True, None):
        with pytest.raises(fu.FusionError, match="outline_min_contrast"):
            fu.detect_holes_image(image, intr, target, outline_min_contrast=bad)
    for bad in ("yes", 1, None):
        with pytest.raises(fu.FusionError, match="outline"):
            fu.detect_holes_image(image, intr, target, outline=bad)
    with pytest.raises(fu.FusionError, match="image"):
        fu.detect_holes_image(image[:-1], intr, target)
