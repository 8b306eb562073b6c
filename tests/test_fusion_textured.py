"""Tests of the board-first hole detector on textured scenes (issue 20, beyond the thesis).

The scenes are rendered from their seeds by ``flexlib.virtual_lab.paper_f_textured`` (about 0.2 s each): a
1.2 x 1.2 m board with four r = 0.105 m holes, printed up to the rims, before a procedural background.
"""
from __future__ import annotations

import copy

import cv2
import numpy as np
import pytest

import flexlib as fl
from flexlib import fusion as fu
from flexlib.virtual_lab import paper_f_textured as pt
from flexlib.virtual_lab._textured_f import textured_camera, textured_target

INTR, TARGET = textured_camera(), textured_target()
TOL_PX = 0.5          # every centre of a detection within 0.5 px of the truth (measured: about 0.05 px)


def _scene(set_name, k):
    return pt.scene(set_name, k)


@pytest.fixture(scope="module")
def checker_scene():
    p = _scene("study", 0)                           # checkerboard of 0.2 m squares before value noise
    assert p["print"]["kind"] == "checker"
    return p, *pt.render(p)


@pytest.fixture(scope="module")
def text_scene():
    p = _scene("study", 3)                           # text and logos before noise, a panel of the board's colour
    assert p["print"]["kind"] == "text"
    return p, *pt.render(p)


def test_scenes_are_seeded_and_truth_is_the_projection(checker_scene):
    p, img, truth = checker_scene
    img2, truth2 = pt.render(copy.deepcopy(p))
    assert img.shape == (1200, 1920, 3) and img.dtype == np.uint8
    assert np.array_equal(img, img2)                                     # bit for bit from the parameters
    T = pt.board_pose(p["pose"])
    np.testing.assert_allclose(truth["centres_px"], fu.project_points(fu.transform_points(T, TARGET.centres()),
                                                                     INTR))
    assert 2.9 <= p["pose"]["distance"] <= 4.1
    assert pt.scene("study", 5) != pt.scene("heldout", 5)
    assert set(p["background"] for p in pt.scene_set("heldout", n=12)) <= set(pt.SETS["heldout"][2])


def test_stored_samples_match_a_re_render():
    ds = fl.datasets.load("F_textured")
    scenes = {s["name"]: s for s in ds.json("scenes.json")["sets"]["heldout"]}
    assert scenes["h000"] == {**pt.scene("heldout", 0), "T_cam_target": scenes["h000"]["T_cam_target"],
                              "centres_px": scenes["h000"]["centres_px"]}   # the stored parameters are the seed's
    k = "h000"
    stored = ds.image(f"sample_{k}.jpg").astype(float)
    img, truth = pt.render(scenes[k])
    assert np.abs(stored - img).mean() < 2.0                             # re-saved at JPEG q90
    np.testing.assert_allclose(truth["centres_px"], scenes[k]["centres_px"], atol=1e-3)


def test_board_first_finds_the_holes_on_a_checkerboard_print(checker_scene):
    p, img, truth = checker_scene
    h = fu.detect_holes_board_first(img, INTR, TARGET, checker_square_m=p["print"]["square_m"])
    err = np.linalg.norm(h.centres - truth["centres_px"], axis=1)
    assert err.max() < TOL_PX, err
    assert h.pnp_residual_px < 0.5 and h.board_mask.shape == img.shape[:2]
    assert len(h.edge_xy) == len(h.edge_hole) and set(h.edge_hole.tolist()) == {0, 1, 2, 3}
    dt, dr = fu.pose_error(h.T_cam_target, truth["T_cam_target"])
    assert dt < 0.02 and dr < 0.5
    # the same through the old entry point
    h2 = fu.detect_holes_image(img, INTR, TARGET, method="board_first", checker_square_m=p["print"]["square_m"])
    np.testing.assert_allclose(h2.centres, h.centres)


def test_candidates_route_finds_the_holes_on_a_text_print(text_scene):
    p, img, truth = text_scene
    h = fu.detect_holes_board_first(img, INTR, TARGET)
    err = np.linalg.norm(h.centres - truth["centres_px"], axis=1)
    assert err.max() < TOL_PX, err
    assert len(h.outline_sides) >= 2


def test_an_occluded_hole_is_refused_not_guessed(checker_scene):
    p = copy.deepcopy(checker_scene[0])
    p["occluder"] = {"hole": 2, "radius_px": 90.0, "rgb": [0.35, 0.3, 0.25]}
    img, _ = pt.render(p)
    with pytest.raises(fu.FusionError, match="no set of the target's holes"):
        fu.detect_holes_board_first(img, INTR, TARGET, checker_square_m=p["print"]["square_m"])
    with pytest.raises(fu.FusionError):
        fu.detect_holes_board_first(img, INTR, TARGET)


def test_no_board_is_refused():
    p = _scene("study", 1)
    p["board"] = False
    img, truth = pt.render(p)
    assert truth["centres_px"] is None
    for sq in (None, 0.1):
        with pytest.raises(fu.FusionError, match="no set of the target's holes"):
            fu.detect_holes_board_first(img, INTR, TARGET, checker_square_m=sq)


def test_a_checkerboard_without_its_square_size_is_refused(checker_scene):
    # its squares form scaled copies of the hole pattern: the candidates route is not taken, only the outline
    # route (holes at the board's scale) may answer, and then with the right set
    p, img, truth = checker_scene
    try:
        h = fu.detect_holes_board_first(img, INTR, TARGET)
    except fu.FusionError as exc:
        assert "checkerboard is printed" in str(exc) and "candidates" not in str(exc)
        return
    assert np.linalg.norm(h.centres - truth["centres_px"], axis=1).max() < TOL_PX


def test_a_wrong_square_size_does_not_give_a_wrong_set(checker_scene):
    p, img, truth = checker_scene
    try:
        h = fu.detect_holes_board_first(img, INTR, TARGET, checker_square_m=0.15)   # the print has 0.2 m
    except fu.FusionError:
        return
    assert np.linalg.norm(h.centres - truth["centres_px"], axis=1).max() < TOL_PX   # found by the candidates


@pytest.fixture(scope="module")
def outline_scene():
    p = _scene("study", 9)                           # text across the rims before buildings: candidates fail
    assert p["print"]["kind"] == "text"
    return p, *pt.render(p)


def test_outline_route_finds_the_holes_where_the_candidates_fail(outline_scene):
    p, img, truth = outline_scene
    with pytest.raises(fu.FusionError, match="candidates"):
        fu.detect_holes_board_first(img, INTR, TARGET, outline_route=False)
    h = fu.detect_holes_board_first(img, INTR, TARGET)
    err = np.linalg.norm(h.centres - truth["centres_px"], axis=1)
    assert err.max() < TOL_PX, err
    assert len(h.outline_sides) >= 3


def test_outline_route_refuses_an_occluded_hole(outline_scene):
    p = copy.deepcopy(outline_scene[0])
    p["occluder"] = {"hole": 1, "radius_px": 80.0, "rgb": [0.35, 0.3, 0.25]}
    img, _ = pt.render(p)
    with pytest.raises(fu.FusionError, match="outline"):
        fu.detect_holes_board_first(img, INTR, TARGET)


def test_a_pose_off_the_board_outline_is_refused(outline_scene):
    # a rim fitted to another edge can tilt the pose so that the four centres still fit one, not the board's sides:
    # at the true pose 3 or more sides are found within 1.5 px, at a pose 1.5 cm off sideways (about 6 px) the
    # left and right sides are not
    from flexlib.fusion.holes_board import _sides_agree
    from flexlib.fusion.image_target import _grey

    p, img, truth = outline_scene
    gf = cv2.GaussianBlur(_grey(img), (0, 0), 0.8).astype(np.float32)
    cfg = dict(outline_min_contrast=12.0)
    T = np.asarray(truth["T_cam_target"], float)
    assert _sides_agree(gf, INTR, TARGET, T, cfg)[0] >= 3
    T2 = T.copy()
    T2[:3, 3] += 0.015 * T[:3, 0]
    n_ok, msg = _sides_agree(gf, INTR, TARGET, T2, cfg)
    assert n_ok < 3 and "of the board's sides within 1.5 px" in msg


def test_partial_rims_where_the_background_has_the_boards_colour():
    # development scene s074: a panel of the board's colour behind hole 3 hides most of its rim (51 of 120 rays,
    # 4 octants); its centre with the radius held is still determined to 0.04 px, so the set is found -- and
    # refused without partial rims
    p = _scene("study", 74)
    assert p["board_colour_bg"] == "panel" and p["print"]["kind"] == "text"
    img, truth = pt.render(p)
    h = fu.detect_holes_board_first(img, INTR, TARGET)
    assert np.linalg.norm(h.centres - truth["centres_px"], axis=1).max() < TOL_PX
    with pytest.raises(fu.FusionError, match="octants|rays"):
        fu.detect_holes_board_first(img, INTR, TARGET, partial_rims=False)


def test_texture_rims_without_a_board_are_refused():
    # development scene s117 without its board: on fine stripes, four "rims" of texture edges once passed (edges
    # picked within the fit's window, ~0.8 px RMS); the pooled RMS test refuses them
    p = {**_scene("study", 117), "board": False}
    assert p["background"] == "stripes"
    img, _ = pt.render(p)
    with pytest.raises(fu.FusionError):
        fu.detect_holes_board_first(img, INTR, TARGET, checker_square_m=p["print"].get("square_m"))


def test_u_shape_pose_recovers_a_board_from_three_sides():
    from flexlib.fusion.board_outline import _u_pose

    T = pt.board_pose(_scene("study", 9)["pose"])
    W2 = TARGET.width / 2
    c = np.array([[-W2, -W2, 0], [W2, -W2, 0], [W2, W2, 0], [-W2, W2, 0]]) @ T[:3, :3].T + T[:3, 3]
    x = c[:, :2] / c[:, 2:]
    hom = lambda a, b: np.cross([*a, 1.0], [*b, 1.0])
    # base 0-1, legs 0-3 and 1-2
    T2 = _u_pose(x[0], x[1], hom(x[0], x[3]), hom(x[1], x[2]), x[3] - x[0], TARGET.width, TARGET.height)
    uv = fu.project_points(TARGET.centres() @ T2[:3, :3].T + T2[:3, 3], INTR)
    uv0 = fu.project_points(TARGET.centres() @ T[:3, :3].T + T[:3, 3], INTR)
    d = np.linalg.norm(uv[:, None] - uv0[None], axis=2).min(axis=1)        # the pattern is 90-degree symmetric
    assert d.max() < 1e-6, d


def test_refusal_reason_knows_the_outline_check():
    from flexlib.fusion.textured_study import refusal_reason

    assert refusal_reason("no set of the target's holes found: outline: 1 of the board's sides within 1.5 px of "
                          "where the holes' pose puts them, need 3") == "board outline disagrees with the holes"


@pytest.mark.parametrize("kwargs,match", [
    (dict(checker_square_m=-0.1), "checker_square_m"),
    (dict(checker_square_m="a"), "checker_square_m"),
    (dict(distance_range=(3.0, 1.0)), "distance_range"),
    (dict(min_ray_fraction=1.5), "min_ray_fraction"),
    (dict(min_coverage=9), "min_coverage"),
    (dict(max_candidates=2), "max_candidates"),
    (dict(min_outline_sides=5), "min_outline_sides"),
    (dict(centre_sigma_px=0.0), "centre_sigma_px"),
    (dict(outline="yes"), "outline"),
    (dict(outline_route="yes"), "outline_route"),
    (dict(partial_rims=1), "partial_rims"),
])
def test_bad_arguments_are_refused(kwargs, match):
    img = np.full((1200, 1920, 3), 128, np.uint8)
    with pytest.raises(fu.FusionError, match=match):
        fu.detect_holes_board_first(img, INTR, TARGET, **kwargs)


def test_bad_images_and_targets_are_refused():
    with pytest.raises(fu.FusionError, match="image"):
        fu.detect_holes_board_first(np.zeros((100, 100, 3), np.uint8), INTR, TARGET)
    with pytest.raises(fu.FusionError, match="target"):
        fu.detect_holes_board_first(np.zeros((1200, 1920, 3), np.uint8), INTR, "board")
    with pytest.raises(fu.FusionError, match="method"):
        fu.detect_holes_image(np.zeros((1200, 1920, 3), np.uint8), INTR, TARGET, method="magic")


def test_rim_fit_is_robust_to_a_textured_interior(checker_scene):
    from flexlib.fusion.rim_fit import fit_rim
    import cv2

    p, img, truth = checker_scene
    gf = cv2.GaussianBlur(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), (0, 0), 0.8).astype(np.float32)
    T = truth["T_cam_target"]
    for k, c in enumerate(TARGET.centres()):
        fr = fit_rim(gf, INTR, T, c[:2] + [0.012, -0.01], 0.105)          # started 1.6 cm off
        uv = fu.project_points(fu.transform_points(T, [[*fr.centre_b, 0.0]]), INTR)[0]
        assert np.linalg.norm(uv - truth["centres_px"][k]) < 0.3
        assert abs(fr.radius_m - 0.105) < 0.002 and fr.n_rays > 60 and fr.coverage >= 6


def test_a_rim_with_gaps_on_a_checkerboard_before_a_panel_of_the_boards_colour():
    # development scene s499: a panel of the board's colour behind hole 2, where the print's light squares meet the
    # rim, leaves its edges in clusters all round it (8 octants, ~30 of 120 rays): its angular harmonics are not
    # determined as round a whole rim, so it is tested as a rim seen in part (centre to the stated noise, the
    # outline confirming the set) -- without partial rims it is refused as "not a circle"
    p = _scene("study", 499)
    assert p["board_colour_bg"] == "panel" and p["print"]["kind"] == "checker"
    img, truth = pt.render(p)
    h = fu.detect_holes_board_first(img, INTR, TARGET, checker_square_m=p["print"]["square_m"])
    assert np.linalg.norm(h.centres - truth["centres_px"], axis=1).max() < TOL_PX
    with pytest.raises(fu.FusionError, match="not a circle"):
        fu.detect_holes_board_first(img, INTR, TARGET, checker_square_m=p["print"]["square_m"], partial_rims=False)


@pytest.mark.parametrize("k", [19, 358])
def test_text_prints_whose_holes_the_circle_candidates_miss(k):
    # development scenes: s019 (three holes among the candidates, the fourth behind a panel of the board's colour:
    # a set completed from two holes where one of the two predicted ones has a rim), s358 (one side of the board
    # seen only from about a third of its length on: its corner found that far short of the line's supported end)
    p = _scene("study", k)
    assert p["print"]["kind"] == "text"
    img, truth = pt.render(p)
    h = fu.detect_holes_board_first(img, INTR, TARGET)
    assert np.linalg.norm(h.centres - truth["centres_px"], axis=1).max() < TOL_PX
