"""Tests of flexlib.fusion (Paper F): camera model, rigid fit, circle detection, fusion, bollard, end to end."""
from __future__ import annotations

import numpy as np
import pytest

import flexlib as fl
from flexlib import fusion as fu


def _cam(scale=1):
    return fl.lab.triton_tri050s().intrinsics() if scale == 1 else _scaled(fl.lab.triton_tri050s().intrinsics(), scale)


def _scaled(intr, s):
    return fu.CameraIntrinsics(int(intr.width / s), int(intr.height / s), intr.fx / s, intr.fy / s,
                               (intr.width / s - 1) / 2, (intr.height / s - 1) / 2, intr.dist)


def _random_rotation(rng):
    from scipy.spatial.transform import Rotation

    return Rotation.random(random_state=rng).as_matrix()


# ---------------------------------------------------------------------------------------------- camera (F.1-F.5)
def test_projection_matches_pinhole_matrix_without_distortion():
    intr = fu.CameraIntrinsics(640, 480, 500.0, 520.0, 319.5, 239.5)
    rng = np.random.default_rng(1)
    X = np.column_stack([rng.uniform(-1, 1, 50), rng.uniform(-1, 1, 50), rng.uniform(1, 5, 50)])
    x = intr.P() @ np.column_stack([X, np.ones(50)]).T            # Eq. (F.1) with P of Eq. (F.4)
    uv = (x[:2] / x[2]).T                                           # Eq. (F.5)
    np.testing.assert_allclose(fu.project_points(X, intr), uv, atol=1e-9)


def test_projection_agrees_with_opencv_and_round_trips():
    import cv2

    intr = _cam()
    rng = np.random.default_rng(2)
    X = np.column_stack([rng.uniform(-1, 1, 200), rng.uniform(-0.8, 0.8, 200), rng.uniform(1.5, 4, 200)])
    ours = fu.project_points(X, intr)
    ocv, _ = cv2.projectPoints(X, np.zeros(3), np.zeros(3), intr.K, intr.dist_coeffs)
    np.testing.assert_allclose(ours, ocv.reshape(-1, 2), atol=1e-6)
    xy = intr.undistort_pixels(ours)                                # pixel -> ray -> pixel
    np.testing.assert_allclose(xy, X[:, :2] / X[:, 2:], atol=1e-9)


def test_points_behind_camera_are_refused():
    with pytest.raises(fu.FusionError, match="not in front"):
        fu.project_points([[0, 0, -1.0]], _cam())


def test_reprojection_error_is_rms_of_distances():
    a = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    b = a + [[3, 4], [0, 0], [0, 0], [0, 0]]                       # one point off by 5 px
    assert fu.reprojection_error(a, b) == pytest.approx(5 / 2)      # sqrt(25 / 4), Eq. (F.12)


def test_intrinsics_validate():
    with pytest.raises(fu.FusionError, match="fx"):
        fu.CameraIntrinsics(640, 480, -1.0, 500.0, 320, 240)
    with pytest.raises(fu.FusionError, match="width"):
        fu.CameraIntrinsics(0, 480, 500.0, 500.0, 320, 240)


# ---------------------------------------------------------------------------------------------- rigid fit (F.6-F.10)
@pytest.mark.parametrize("seed", range(5))
def test_rigid_fit_recovers_random_motions(seed):
    rng = np.random.default_rng(seed)
    src = rng.normal(size=(10, 3))
    R, t = _random_rotation(rng), rng.normal(size=3)
    Re, te = fu.rigid_transform_svd(src, src @ R.T + t)
    np.testing.assert_allclose(Re, R, atol=1e-10)
    np.testing.assert_allclose(te, t, atol=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_rigid_fit_coplanar_four_points_needs_reflection_fix(seed):
    """For four coplanar centres the SVD has a zero singular value and V U^T can be a reflection (F.9)."""
    rng = np.random.default_rng(seed)
    src = fu.CircleTarget().centres()
    R, t = _random_rotation(rng), rng.normal(size=3)
    dst = src @ R.T + t
    Re, te = fu.rigid_transform_svd(src, dst)
    assert np.linalg.det(Re) == pytest.approx(1.0)
    np.testing.assert_allclose(Re, R, atol=1e-9)
    np.testing.assert_allclose(te, t, atol=1e-9)


def test_reflection_case_is_triggered_and_handled():
    # choose a motion for which det(V U^T) < 0 without the correction
    src = fu.CircleTarget().centres()
    hits = 0
    rng = np.random.default_rng(7)
    for _ in range(40):
        R, t = _random_rotation(rng), rng.normal(size=3)
        dst = src @ R.T + t
        a, b = src - src.mean(0), dst - dst.mean(0)
        U, _, Vt = np.linalg.svd(a.T @ b)
        if np.linalg.det(Vt.T @ U.T) < 0:
            hits += 1
            Re, _ = fu.rigid_transform_svd(src, dst)
            np.testing.assert_allclose(Re, R, atol=1e-9)
    assert hits > 0, "no reflection case among 40 random motions: the test would not exercise (F.9)"


def test_mirrored_data_gives_a_proper_rotation():
    rng = np.random.default_rng(3)
    src = rng.normal(size=(8, 3))
    dst = src * [1, 1, -1]                                          # a true mirror image
    R, _ = fu.rigid_transform_svd(src, dst)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_rigid_fit_cross_checks_scipy_align_vectors_on_noisy_data():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(4)
    src = rng.normal(size=(30, 3))
    R, t = _random_rotation(rng), rng.normal(size=3)
    dst = src @ R.T + t + rng.normal(scale=0.01, size=src.shape)
    Re, te = fu.rigid_transform_svd(src, dst)
    rot, _ = Rotation.align_vectors(dst - dst.mean(0), src - src.mean(0))
    np.testing.assert_allclose(Re, rot.as_matrix(), atol=1e-9)
    assert fu.rotation_angle_deg(Re.T @ R) < 1.0


@pytest.mark.parametrize("bad, msg", [
    (np.zeros((4, 3)), "duplicate"),
    (np.outer(np.arange(4.0), [1, 2, 3]), "collinear"),
])
def test_rigid_fit_rejects_degenerate_points(bad, msg):
    with pytest.raises(fu.FusionError, match=msg):
        fu.rigid_transform_svd(bad, bad + 1.0)


def test_rigid_fit_rejects_bad_shapes():
    with pytest.raises(fu.FusionError, match="same shape"):
        fu.rigid_transform_svd(np.eye(3), np.eye(4)[:, :3])
    with pytest.raises(fu.FusionError, match="at least 3"):
        fu.rigid_transform_svd(np.eye(3)[:2], np.eye(3)[:2])
    with pytest.raises(fu.FusionError, match="non-finite"):
        fu.rigid_transform_svd([[0, 0, np.nan], [1, 0, 0], [0, 1, 0]], np.eye(3))


def test_composition_is_eq_f11():
    rng = np.random.default_rng(5)
    T_cb = fu.make_transform(_random_rotation(rng), rng.normal(size=3))
    T_lb = fu.make_transform(_random_rotation(rng), rng.normal(size=3))
    T_cl = fu.compose(T_cb, T_lb)
    np.testing.assert_allclose(T_cl @ T_lb, T_cb, atol=1e-12)


# ---------------------------------------------------------------------------------------------- target, circles
def test_sort_anticlockwise_from_lower_left_under_roll():
    c = fu.CircleTarget().centres()[:, :2]
    for roll in (-30, -5, 0, 12, 40):
        a = np.radians(roll)
        Rm = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        perm = np.array([2, 0, 3, 1])
        order = fu.sort_anticlockwise((c @ Rm.T)[perm])
        np.testing.assert_array_equal(perm[order], [0, 1, 2, 3])


def test_circle_detection_on_synthetic_edge_points():
    """Two beams crossing each hole (four points per circle) plus border clutter and noise."""
    rng = np.random.default_rng(6)
    tg = fu.CircleTarget()
    pts = []
    for c in tg.centres()[:, :2]:
        for h in (-0.05, 0.04):                                     # two rings per hole
            w = np.sqrt(tg.hole_radius ** 2 - h ** 2)
            pts += [c + [-w, h], c + [w, h]]
    pts = np.array(pts) + rng.normal(scale=0.002, size=(16, 2))
    clutter = np.column_stack([rng.uniform(-0.6, 0.6, 10), rng.choice([-0.45, 0.45], 10)])
    found = fu.find_circles_2d(np.vstack([pts, clutter]), tg.hole_radius, seed=0)
    centres = np.array([f[0] for f in found[:4]])
    d = np.min(np.linalg.norm(centres[:, None] - tg.centres()[None, :, :2], axis=2), axis=1)
    assert len(found) >= 4 and d.max() < 0.01


def test_one_beam_per_circle_is_not_enough():
    tg = fu.CircleTarget()
    pts = []
    for c in tg.centres()[:, :2]:
        w = np.sqrt(tg.hole_radius ** 2 - 0.03 ** 2)
        pts += [c + [-w, 0.03], c + [w, 0.03]]
    assert fu.find_circles_2d(np.array(pts), tg.hole_radius) == []


def test_fixed_radius_fit_recovers_centre():
    a = np.linspace(0, 2 * np.pi, 9, endpoint=False)
    uv = np.column_stack([0.3 + 0.12 * np.cos(a), -0.2 + 0.12 * np.sin(a)])
    c, rms = fu.fit_circle_fixed_radius(uv, 0.12)
    np.testing.assert_allclose(c, [0.3, -0.2], atol=1e-10)
    assert rms < 1e-10


# ---------------------------------------------------------------------------------------------- bad input
def test_empty_and_all_nan_clouds_are_refused():
    with pytest.raises(fu.FusionError, match="empty"):
        fu.LidarScan.from_arrays(np.zeros((0, 3)))
    with pytest.raises(fu.FusionError, match="all 5 points"):
        fu.LidarScan.from_arrays(np.full((5, 3), np.nan))


def test_image_size_mismatch_is_refused():
    intr = _cam()
    with pytest.raises(fu.FusionError, match="2448 x 2048"):
        fu.detect_circles_image(np.zeros((100, 120, 3), np.uint8), intr)


def _circle_image(intr, centres, r):
    import cv2

    img = np.full((intr.height, intr.width, 3), 200, np.uint8)
    for c in centres:
        cv2.circle(img, (int(c[0]), int(c[1])), int(r), (40, 40, 40), -1, lineType=cv2.LINE_AA)
    return img


def test_fewer_than_four_circles_in_image():
    intr = _scaled(_cam(), 3)
    img = _circle_image(intr, [(300, 300), (500, 300), (300, 480)], 60)
    with pytest.raises(fu.FusionError, match="found 3 circle"):
        fu.detect_circles_image(img, intr)


def test_four_circles_off_pattern_in_image():
    intr = _scaled(_cam(), 3)
    img = _circle_image(intr, [(200, 300), (330, 300), (460, 300), (330, 520)], 50)   # a T, not a rectangle
    with pytest.raises(fu.FusionError, match="no four of them form"):
        fu.detect_circles_image(img, intr)


# ---------------------------------------------------------------------------------------------- fusion, segmentation
def test_colorize_keeps_front_points_inside_image_with_pixel_colour():
    intr = fu.CameraIntrinsics(200, 100, 100.0, 100.0, 99.5, 49.5)
    img = np.zeros((100, 200, 3), np.uint8)
    img[:, :100] = (255, 0, 0)         # left half blue (BGR)
    img[:, 100:] = (0, 0, 255)         # right half red
    pts = np.array([[-0.5, 0, 2.0], [0.5, 0, 2.0], [0.5, 0, -2.0], [30.0, 0, 1.0], [-0.4, 0.1, -2.0]])
    fz = fu.colorize(pts, img, intr, np.eye(4))
    np.testing.assert_array_equal(fz.index, [0, 1])
    np.testing.assert_allclose(fz.rgb, [[0, 0, 1], [1, 0, 0]])


def test_colorize_drops_points_the_distortion_would_fold_back():
    intr = fu.CameraIntrinsics(640, 480, 600.0, 600.0, 319.5, 239.5, (-0.2, 0.0, 0.0, 0.0, 0.0))
    x = 2.2                                    # far outside the field of view (strong barrel distortion folds it)
    assert 0 <= fu.project_points([[x, 0, 1.0]], intr)[0, 0] < 640
    fz = fu.colorize(np.array([[x, 0, 1.0]]), np.zeros((480, 640, 3), np.uint8), intr, np.eye(4))
    assert len(fz) == 0


def test_colour_segmenter_finds_yellow_box():
    import cv2

    img = np.full((300, 400, 3), 120, np.uint8)
    cv2.rectangle(img, (150, 80), (210, 220), (10, 170, 230), -1)   # yellow in BGR
    dets = fu.ColourSegmenter()(img)
    assert len(dets) == 1
    u0, v0, u1, v1 = dets[0].box
    assert abs(u0 - 150) <= 1 and abs(v0 - 80) <= 1 and abs(u1 - 210) <= 1 and abs(v1 - 220) <= 1


def test_mask_rcnn_adapter_is_optional():
    import importlib.util

    if importlib.util.find_spec("torch") is not None:
        pytest.skip("torch is installed here; the adapter's import error path cannot be exercised")
    with pytest.raises(ImportError, match="torch"):
        fu.MaskRCNNSegmenter("weights.pt")


def test_bollard_position_from_synthetic_points():
    rng = np.random.default_rng(8)
    ground = np.column_stack([rng.uniform(-1, 1, 400), rng.uniform(-1, 1, 400), rng.normal(0, 0.003, 400)])
    a, r = rng.uniform(0, 2 * np.pi, 300), 0.24 * np.sqrt(rng.uniform(0, 1, 300))
    top = np.column_stack([0.3 + r * np.cos(a), -0.2 + r * np.sin(a), 0.62 + rng.normal(0, 0.003, 300)])
    z = rng.uniform(0.05, 0.5, 300)
    barrel = np.column_stack([0.3 + 0.16 * np.cos(a), -0.2 + 0.16 * np.sin(a), z])
    est = fu.bollard_position(np.vstack([ground, top, barrel]))
    np.testing.assert_allclose(est.position, [0.3, -0.2, 0.62], atol=0.02)
    with pytest.raises(fu.FusionError, match="tell the top"):
        fu.bollard_position(ground)


# ---------------------------------------------------------------------------------------------- end to end
@pytest.fixture(scope="module")
def small_scene():
    from flexlib.virtual_lab import paper_f

    intr = _scaled(_cam(), 2)
    spec = fl.lab.ouster_os1_64(1024)
    img, scan, truth = paper_f.calibration_case(np.random.default_rng(11), intr, spec)
    return intr, img, scan, truth


def test_end_to_end_calibration_recovers_truth(small_scene):
    intr, img, scan, truth = small_scene
    T, rep = fu.calibrate(img, scan, intr)
    dt, dr = fu.pose_error(T, truth["T_cam_lidar"])
    # tolerance: about 10x what we measure here (1-2 mm, < 0.2 deg), far below the cm / 1 deg that users of
    # target-based tools report on real sensors
    assert dt < 0.01 and dr < 0.5, (dt, dr)
    assert rep.reprojection_error_px < 2.0
    assert rep.T_lidar_target.shape == (4, 4)


def test_calibrate_accepts_bare_xyz_cloud(small_scene):
    intr, img, scan, truth = small_scene
    T, rep = fu.calibrate(img, scan.xyz, intr, lidar_spec=fl.lab.ouster_os1_64(1024))
    assert fu.pose_error(T, truth["T_cam_lidar"])[0] < 0.01


def test_calibrate_infers_column_count_of_a_bare_cloud(small_scene):
    intr, img, scan, truth = small_scene                  # a 1024-column scan, no ring/column given
    T, _ = fu.calibrate(img, scan.xyz, intr)
    assert fu.pose_error(T, truth["T_cam_lidar"])[0] < 0.01


def test_cloud_circles_off_pattern_are_refused(small_scene):
    _, _, scan, _ = small_scene
    with pytest.raises(fu.FusionError, match="no four of them form"):
        fu.detect_circles_cloud(scan, fu.CircleTarget(spacing_x=0.6))      # the scene's holes are 0.5 m apart


def test_sparse_lidar_far_away_reports_too_few_circles():
    from flexlib.virtual_lab import paper_f

    intr = _scaled(_cam(), 4)
    spec = fl.lab.ouster_os1_64(1024, n_beams=16)
    img, scan, _ = paper_f.calibration_case(np.random.default_rng(12), intr, spec, distance=5.0)
    with pytest.raises(fu.FusionError, match=r"circle\(s\)"):
        fu.detect_circles_cloud(scan)
