"""Property-style bad-input tests: every public function of flexlib.fusion refuses the usual bad inputs.

Every name in ``fusion.__all__`` that is a plain function must have an entry in ``VALID_CALLS`` (a call with
good arguments); a new public function fails ``test_every_public_function_is_covered`` until it is added. Each
array argument of each call is then replaced by: the wrong shape, NaN, inf, empty, and the wrong dtype, and the
call must raise a ``ValueError`` (``FusionError``) whose message names the argument.
"""
from __future__ import annotations

import inspect

import numpy as np
import pytest

from flexlib import fusion as fu

CAM = fu.CameraIntrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)
T0 = np.eye(4)
P3 = np.array([[0.1, 0.0, 2.0], [0.0, 0.1, 2.5], [-0.1, 0.05, 3.0], [0.2, -0.1, 2.2]])
IMG = np.full((48, 64, 3), 128, np.uint8)
TARGET = fu.CircleTarget()


def _fused():
    return fu.colorize(P3, IMG, CAM, T0)


def _scan():
    spec = fu.LidarSpec(n_beams=16, n_columns=256)
    d = spec.directions()
    return fu.LidarScan.from_arrays((d[4:12, :40] * 3.0).reshape(-1, 3), spec=spec)


def _uv4():
    return np.array([[10.0, 30.0], [50.0, 30.0], [50.0, 10.0], [10.0, 10.0]])


# name -> (function of no arguments giving (args, kwargs), names of the array arguments to corrupt)
VALID_CALLS = {
    "project_points": (lambda: ((P3, CAM), {}), ["pts_cam"]),
    "reprojection_error": (lambda: ((_uv4(), _uv4() + 1), {}), ["uv_projected", "uv_detected"]),
    "check_image": (lambda: ((IMG, CAM), {}), ["image"]),
    "colorize": (lambda: ((P3, IMG, CAM, T0), {}), ["points_lidar", "image", "T_cam_lidar"]),
    "select_in_box": (lambda: ((_fused(), (0, 0, 30, 30)), {}), ["box"]),
    "select_in_mask": (lambda: ((_fused(), np.ones((48, 64), bool)), {}), ["mask"]),
    "compose": (lambda: ((T0, T0), {}), ["T_cb", "T_lb"]),
    "invert_transform": (lambda: ((T0,), {}), ["T"]),
    "make_transform": (lambda: ((np.eye(3), np.zeros(3)), {}), ["R", "t"]),
    "pose_error": (lambda: ((T0, T0), {}), ["T_est", "T_true"]),
    "rigid_transform_svd": (lambda: ((P3, P3 + 1), {}), ["src", "dst"]),
    "rotation_angle_deg": (lambda: ((np.eye(3),), {}), ["R"]),
    "transform_points": (lambda: ((T0, P3), {}), ["T", "pts"]),
    "sort_anticlockwise": (lambda: ((_uv4(),), {}), ["pts_2d"]),
    "pattern_residual": (lambda: ((TARGET.centres(), TARGET), {}), ["centres_3d"]),
    "fit_circle_fixed_radius": (lambda: ((np.array([[1.0, 0], [0, 1], [-1, 0], [0, -1]]), 1.0), {}), ["uv"]),
    "find_circles_2d": (lambda: ((np.array([[1.0, 0], [0, 1], [-1, 0], [0, -1]]), 1.0), {}), ["uv"]),
    "horizontal_planes": (lambda: ((np.column_stack([np.random.default_rng(0).uniform(-1, 1, (60, 2)),
                                                     np.zeros(60)]),), {}), ["points_world"]),
    "bollard_position": (lambda: ((np.column_stack([np.random.default_rng(0).uniform(-1, 1, (60, 2)),
                                                    np.zeros(60)]),), {"min_planes": 1}), ["points"]),
    "fit_plane_ransac": (lambda: ((P3, 0.01), {}), ["points"]),
    "edge_points": (lambda: ((_scan(),), {}), []),
    "find_target_plane": (lambda: ((_scan(),), {}), []),
    "detect_circles_cloud": (lambda: ((_scan(),), {}), []),
    "lidar_target_pose": (None, []),
    "camera_target_pose": (lambda: ((_uv4(), CAM, TARGET), {}), ["centres_px"]),
    "detect_circles_image": (lambda: ((IMG, CAM), {}), ["image"]),
    "read_scan": (None, []),
    "write_scan": (None, []),
    "as_scan": (lambda: ((P3,), {}), ["cloud"]),
    "calibrate": (lambda: ((IMG, P3, CAM), {}), ["image", "cloud"]),
    "calibrate_multi": (lambda: (([IMG], [P3], CAM), {}), []),
    "detect_holes_image": (lambda: ((IMG, CAM), {}), ["image"]),
    "detect_holes_board_first": (lambda: ((IMG, CAM), {}), ["image"]),
    "save_panels": (None, []),
    "plane_threshold": (lambda: ((0.01,), {}), []),
}


def _public_functions():
    out = []
    for name in fu.__all__:
        obj = getattr(fu, name)
        if inspect.isfunction(obj):
            out.append(name)
    return out


def test_every_public_function_is_covered():
    missing = [n for n in _public_functions() if n not in VALID_CALLS]
    assert not missing, f"add these public fusion functions to VALID_CALLS: {missing}"


def _bad_versions(a):
    a = np.asarray(a)
    out = {"empty": np.zeros((0,) + a.shape[1:]) if a.ndim else np.zeros(0),
           "wrong dtype": np.full(a.shape, "x", dtype=object) if a.ndim else "x"}
    if a.ndim >= 1 and a.size:
        out["wrong shape"] = np.zeros(a.shape[:-1] + (a.shape[-1] + 1,)) if a.ndim >= 2 else np.zeros(a.size + 1)
        if a.dtype.kind in "fiu" and a.dtype != np.uint8 and not (a.ndim == 2 and a.dtype == bool):
            f = a.astype(float)
            nan, inf = f.copy(), f.copy()
            nan.flat[0], inf.flat[-1] = np.nan, np.inf
            out["NaN"], out["inf"] = nan, inf
    if a.ndim == 3:                                   # an image: a float image with NaN
        f = a.astype(float)
        f[0, 0, 0] = np.nan
        out["NaN"] = f
    return out


#: vectorised maps for which an empty input is a valid (empty) input
EMPTY_OK = {("project_points", "pts_cam"), ("transform_points", "pts")}

#: a NaN row in a bare cloud is a LiDAR "no return" and is dropped (documented in LidarScan.from_arrays)
NAN_IS_NO_RETURN = {("as_scan", "cloud")}

CASES = [(fn, arg, kind) for fn, (mk, args) in VALID_CALLS.items() if mk is not None for arg in args
         for kind in ("empty", "wrong dtype", "wrong shape", "NaN", "inf")]


@pytest.mark.parametrize("fn,arg,kind", CASES)
def test_bad_input_raises_value_error_naming_the_argument(fn, arg, kind):
    mk, _ = VALID_CALLS[fn]
    args, kwargs = mk()
    func = getattr(fu, fn)
    names = list(inspect.signature(func).parameters)
    pos = names.index(arg)
    bad = _bad_versions(args[pos])
    if kind not in bad:
        pytest.skip(f"{kind} does not apply to {arg}")
    args = list(args)
    args[pos] = bad[kind]
    if kind == "NaN" and (fn, arg) in NAN_IS_NO_RETURN:   # documented: NaN rows of a cloud = no return
        out = func(*args, **kwargs)
        assert np.all(np.isfinite(out.xyz))
        return
    if kind == "empty" and (fn, arg) in EMPTY_OK:            # a vectorised map: empty in, empty out (no NaN)
        out = func(*args, **kwargs)
        assert np.asarray(out).shape[0] == 0
        return
    with pytest.raises(ValueError) as exc:
        func(*args, **kwargs)
    msg = str(exc.value)
    names_ok = [arg, "image", "cloud", "points"] if fn in ("calibrate", "as_scan", "detect_circles_image",
                                                          "detect_holes_image", "detect_holes_board_first") \
        else [arg]
    assert any(n in msg for n in names_ok), f"{fn}({arg}={kind}) message does not name {arg}: {msg}"


@pytest.mark.parametrize("fn", [fn for fn, (mk, _) in VALID_CALLS.items() if mk is not None])
def test_valid_call_does_not_raise_an_input_error(fn):
    mk, _ = VALID_CALLS[fn]
    args, kwargs = mk()
    try:
        getattr(fu, fn)(*args, **kwargs)
    except fu.FusionError as exc:              # a failed detection on the toy input is fine, bad input is not
        msg = str(exc)
        assert not any(w in msg for w in ("must be a", "must be finite", "non-finite", "must have")), msg


# ---------------------------------------------------------------------------------------- the issue-7 list
def test_project_points_refuses_a_3_by_2_array():
    with pytest.raises(fu.FusionError, match="pts_cam"):
        fu.project_points(np.ones((3, 2)), CAM)


def test_project_points_refuses_nan_xy_and_infinite_z():
    with pytest.raises(fu.FusionError, match="pts_cam.*non-finite"):
        fu.project_points([[np.nan, 0.0, 2.0]], CAM)
    with pytest.raises(fu.FusionError, match="pts_cam.*non-finite"):
        fu.project_points([[0.1, 0.0, np.inf]], CAM)


def test_transform_points_and_pose_error_refuse_bad_shapes():
    with pytest.raises(fu.FusionError, match="T must be a 4 x 4"):
        fu.transform_points(np.eye(3), P3)
    with pytest.raises(fu.FusionError, match="pts must be an N x 3"):
        fu.transform_points(T0, np.ones((4, 2)))
    with pytest.raises(fu.FusionError, match="T_est"):
        fu.pose_error(np.eye(3), T0)
    with pytest.raises(fu.FusionError, match="T_true"):
        fu.pose_error(T0, np.ones(4))


def test_lidar_scan_constructor_validates():
    xyz = np.array([[3.0, 0, 0], [3.0, 0.1, 0]])
    with pytest.raises(fu.FusionError, match="xyz"):
        fu.LidarScan(np.ones((2, 2)), [0, 0], [0, 1], [0, 0], 16, 256)
    with pytest.raises(fu.FusionError, match="ring"):
        fu.LidarScan(xyz, [0], [0, 1], [0, 0], 16, 256)
    with pytest.raises(fu.FusionError, match="ring indices"):
        fu.LidarScan(xyz, [0, 16], [0, 1], [0, 0], 16, 256)
    with pytest.raises(fu.FusionError, match="column indices"):
        fu.LidarScan(xyz, [0, 0], [0, 300], [0, 0], 16, 256)
    with pytest.raises(fu.FusionError, match="share a"):
        fu.LidarScan(xyz, [0, 0], [1, 1], [0, 0], 16, 256)
    with pytest.raises(fu.FusionError, match="xyz.*non-finite"):
        fu.LidarScan(xyz * [1, np.nan, 1], [0, 0], [0, 1], [0, 0], 16, 256)
    with pytest.raises(fu.FusionError, match="ring_order"):
        fu.LidarScan(xyz, [0, 0], [0, 1], [0, 0], 16, 256, ring_order="up")


def test_lidar_scan_conventions_are_checked_and_detected():
    spec = fu.LidarSpec(n_beams=16, n_columns=256)
    d = spec.directions()[2:14, :60] * 4.0
    ring, col = np.meshgrid(np.arange(2, 14), np.arange(60), indexing="ij")
    xyz, ring, col = d.reshape(-1, 3), ring.ravel(), col.ravel()
    fu.LidarScan(xyz, ring, col, np.zeros(len(xyz)), 16, 256)                    # Ouster conventions: fine
    with pytest.raises(fu.FusionError, match="ring_order='bottom_up'"):
        fu.LidarScan(xyz, 15 - ring, col, np.zeros(len(xyz)), 16, 256)
    with pytest.raises(fu.FusionError, match="column_order='anticlockwise'"):
        fu.LidarScan(xyz, ring, 255 - col, np.zeros(len(xyz)), 16, 256)
    s = fu.LidarScan.from_arrays(xyz, 15 - ring, 255 - col, spec=spec)           # detected from the points
    assert (s.ring_order, s.column_order) == ("bottom_up", "anticlockwise")
    # the half-step edge correction moves towards the gap in both numberings
    a = fu.LidarScan.from_arrays(xyz, ring, col, spec=spec)
    _, pa = fu.edge_points(a)
    _, pb = fu.edge_points(s)
    key = lambda p: p[np.lexsort(p.T)]                                           # noqa: E731
    np.testing.assert_allclose(key(pa), key(pb), atol=1e-12)


def test_lidar_scan_from_npz_reads_every_stored_layout_and_names_what_is_missing(tmp_path):
    spec = fu.LidarSpec(n_beams=16, n_columns=256)
    ring, col = np.meshgrid(np.arange(2, 14), np.arange(60), indexing="ij")
    ring, col = ring.ravel(), col.ravel()
    xyz = spec.directions()[ring, col] * 4.0
    ref = fu.LidarScan(xyz, ring, col, np.zeros(len(xyz)), 16, 256)
    np.savez(tmp_path / "s.npz", a_xyz=xyz, a_ring=ring.astype(np.uint8), a_column=col.astype(np.uint16),
             b_range=np.full(len(xyz), 40000, np.uint16), b_ring=ring, b_column=col)
    for s in (fu.LidarScan.from_npz(tmp_path / "s.npz", "a_", n_beams=16, n_columns=256),          # points
              fu.LidarScan.from_npz(tmp_path / "s.npz", "b_", n_beams=16, n_columns=256,          # ranges on rays
                                    directions=spec.directions(), range_unit_m=1e-4),
              fu.LidarScan.from_npz({"xyz": xyz, "ring": ring}, n_beams=16, n_columns=256)):     # columns recovered
        np.testing.assert_allclose(s.xyz, ref.xyz, atol=1e-12)
        np.testing.assert_array_equal(s.ring, ref.ring)
        assert np.ptp(s.column - ref.column) == 0                 # the recovered grid is the stored one, shifted
    with pytest.raises(fu.FusionError, match=r"s\.npz: array 'a_intensity' missing"):
        fu.LidarScan.from_npz(tmp_path / "s.npz", "a_", required=("intensity",), n_beams=16, n_columns=256)
    with pytest.raises(fu.FusionError, match=r"scans\.npz: array 'c_ring' missing"):
        fu.LidarScan.from_npz(np.load(tmp_path / "s.npz"), "c_", source="scans.npz", n_beams=16, n_columns=256)
    with pytest.raises(fu.FusionError, match="'b_xyz' missing"):                    # ranges but no rays given
        fu.LidarScan.from_npz(tmp_path / "s.npz", "b_", n_beams=16, n_columns=256)
    with pytest.raises(fu.FusionError, match="n_columns="):
        fu.LidarScan.from_npz(tmp_path / "s.npz", "a_", n_beams=16)
    (tmp_path / "bad.npz").write_bytes(b"not a zip file")
    with pytest.raises(fu.FusionError, match="bad.npz: cannot read"):
        fu.LidarScan.from_npz(tmp_path / "bad.npz", n_beams=16, n_columns=256)


def test_colorize_refuses_a_nan_transform():
    T = np.eye(4)
    T[0, 3] = np.nan
    with pytest.raises(fu.FusionError, match="T_cam_lidar.*non-finite"):
        fu.colorize(P3, IMG, CAM, T)
    with pytest.raises(fu.FusionError, match="T_cam_lidar is not a rigid"):
        fu.colorize(P3, IMG, CAM, np.diag([2.0, 1, 1, 1]))


def test_select_in_mask_checks_the_mask_shape():
    f = _fused()
    with pytest.raises(fu.FusionError, match="mask has shape"):
        fu.select_in_mask(f, np.ones((10, 10), bool))
    with pytest.raises(fu.FusionError, match="mask must be a non-empty H x W"):
        fu.select_in_mask(f, np.ones(10, bool))
