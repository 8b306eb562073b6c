"""flexlib.vision: the OpenCV checkerboard pipeline recovers known camera poses from rendered frames."""
import cv2
import numpy as np
import pytest

from flexlib.estimation import vision
from flexlib.virtual_lab._render import CameraModel, Renderer, rot_z
from flexlib.virtual_lab.paper_b import Rig


@pytest.fixture(scope="module")
def scene():
    rig = Rig()
    board = rig.board()
    cam = CameraModel().with_roi((96, 80, 320, 352))
    rend = Renderer(cam, board, np.random.default_rng(7))
    spec = vision.BoardSpec(board.pattern_size, board.square_m, np.asarray(board.R_wb), np.asarray(board.t_wb))
    return rig, cam, rend, spec


def _jpeg(img, q=85):
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, q])
    return cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)


POSES = [((0.0, 0.0, 0.0), 0.0), ((0.0005, -0.040, 0.0), -0.026), ((-0.0003, 0.035, 0.0), 0.022)]


def test_known_poses_are_recovered(scene):
    rig, cam, rend, spec = scene
    frames = [_jpeg(rend.render([(rot_z(th) @ rig.R_mount(), np.array(c))])) for c, th in POSES]
    trk = vision.track_frames(frames, np.arange(3) / 36.0, cam.camera_matrix(), cam.dist_coeffs, spec,
                              min_frames=3, name="synthetic")
    assert trk.n_used == 3 and trk.n_skipped == 0
    truth = np.array([c for c, _ in POSES])
    # sub-millimetre camera-centre accuracy (0.04 px corners at ~0.9 m)
    np.testing.assert_allclose(trk.xyz_m, truth, atol=5e-4)
    # roll of the camera about world z relative to the first frame = change of tip slope
    np.testing.assert_allclose(trk.angle_rad, [0.0, -0.026, 0.022], atol=2e-3)
    assert np.all(trk.rms_px < 0.3)


def test_missing_board_is_skipped_and_counted(scene):
    rig, cam, rend, spec = scene
    good = _jpeg(rend.render([(rig.R_mount(), np.zeros(3))]))
    cut = rend.render([(rig.R_mount(), np.zeros(3))], incomplete_from_row=100)   # lost USB packets
    blank = np.full_like(good, 120)
    trk = vision.track_frames([good, cut, blank, good], np.arange(4) * 0.1, cam.camera_matrix(), cam.dist_coeffs,
                              spec, min_frames=2, name="synthetic")
    assert trk.skipped == [1, 2]
    assert trk.n_used == 2 and trk.n_frames == 4
    np.testing.assert_allclose(trk.time_s, [0.0, 0.3])


def test_too_few_frames_raise_with_name_and_counts(scene):
    rig, cam, rend, spec = scene
    blank = np.full(cam.image_size[::-1], 120, np.uint8)
    good = _jpeg(rend.render([(rig.R_mount(), np.zeros(3))]))
    with pytest.raises(vision.TrackingError, match=r"B_fake: board found in only 1 of 3 frames.*2 skipped"):
        vision.track_frames([good, blank, blank], [0, 1, 2], cam.camera_matrix(), cam.dist_coeffs, spec,
                            min_frames=2, name="B_fake")


def test_stride_and_max_frames(scene):
    rig, cam, rend, spec = scene
    good = _jpeg(rend.render([(rig.R_mount(), np.zeros(3))]))
    calls = []

    def frames(k):
        calls.append(k)
        return good

    trk = vision.track_frames(frames, np.arange(10) * 0.1, cam.camera_matrix(), cam.dist_coeffs, spec, stride=3,
                              max_frames=2, min_frames=1)
    assert calls == [0, 3] and trk.n_frames == 2


def test_corner_order_is_canonical_under_half_turn(scene):
    rig, cam, rend, spec = scene
    img = _jpeg(rend.render([(rig.R_mount(), np.zeros(3))]))
    c = vision.detect_board(img, spec.pattern_size)
    c180 = vision.detect_board(np.ascontiguousarray(img[::-1, ::-1]), spec.pattern_size)
    for corners in (c, c180):
        assert corners[0].sum() < corners[-1].sum()


def test_sb_detector_agrees(scene):
    rig, cam, rend, spec = scene
    img = _jpeg(rend.render([(rig.R_mount(), np.zeros(3))]))
    a = vision.detect_board(img, spec.pattern_size)
    b = vision.detect_board(img, spec.pattern_size, method="sb")
    assert np.abs(a - b).max() < 0.5


def test_bad_inputs(scene):
    rig, cam, rend, spec = scene
    with pytest.raises(ValueError, match="pattern_size"):
        vision.BoardSpec((1, 6), 0.06)
    with pytest.raises(ValueError, match="square_m"):
        vision.BoardSpec((8, 6), -0.06)
    with pytest.raises(ValueError, match="method"):
        vision.detect_board(np.zeros((50, 50), np.uint8), (8, 6), method="magic")
    with pytest.raises(ValueError, match="stride"):
        vision.track_frames([], [], cam.camera_matrix(), cam.dist_coeffs, spec, stride=0)
    with pytest.raises(ValueError, match="image"):
        vision.detect_board(np.zeros((0, 0), np.uint8), (8, 6))
