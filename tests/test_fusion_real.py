"""Real camera and LiDAR data for Paper F (data/F_sensorscalib, flexlib.fusion.real).

Tolerances come from the sensors, not from the results: the factory LiDAR's stated range accuracy (+-2 cm,
Hesai Pandar64 data sheet), its 0.2 deg azimuth step and its 1 deg ring spacing below -6 deg elevation.
"""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import flexlib as fl
from flexlib.workbook.datasets import DatasetError
from flexlib.fusion import FusionError, real
from flexlib.ingest.sensorscalib import trim_sensorscalib

SCANS = ("02", "15")          # two scans in which the pipeline finds both boards (a test-time subset)


@pytest.fixture(scope="module")
def ds():
    return fl.datasets.load(real.SENSORSCALIB_DATASET)


@pytest.fixture(scope="module")
def pair():
    return real.road_pair()


@pytest.fixture(scope="module")
def boards():
    return real.factory_board_table(scans=SCANS)


# --- the stored copy ------------------------------------------------------------------------------------------
def test_licence_metadata_and_size(ds):
    from flexlib.virtual_lab import _kind

    lic = ds.file("LICENSE").read_text()
    assert "Apache License" in lic and "Version 2.0" in lic
    meta = ds.meta
    assert _kind(meta) == "real" and meta["kind"] == "real" and meta["synthetic"] is False
    src = meta["source"]
    assert src["repository"] == real.SENSORSCALIB_REPOSITORY
    assert src["commit"] == real.SENSORSCALIB_COMMIT and len(src["commit"]) == 40
    assert "Apache" in meta["licence"] and "OpenCalib" in meta["citation"]
    assert all(p.startswith(("lidar2camera/", "factory_calib/", "LICENSE")) for p in src["files"])
    for name in meta["files"]:                     # every declared file is there and matches the manifest
        ds.file(name)
    assert set(ds.files()) == set(meta["files"]) | {"metadata.json", "README.md"}
    size = sum(p.stat().st_size for p in ds.path.iterdir())
    assert size < 8 * 2**20, f"{size / 2**20:.1f} MB"


def test_road_pair_loads_with_opencv_distortion_order(pair, ds):
    img, P, inten, intr, T = pair
    assert img.shape == (1200, 1920, 3) and img.dtype == np.uint8
    assert P.ndim == 2 and P.shape[1] == 3 and P.shape[0] > 50_000 and np.all(np.isfinite(P))
    assert inten.shape == (P.shape[0],) and inten.min() >= 0 and inten.max() <= 255
    par = ds.json("center_camera-intrinsic.json")["center_camera-intrinsic"]["param"]
    np.testing.assert_allclose(intr.dist[:4], par["cam_dist"]["data"][0])       # k1, k2, p1, p2 as stored
    assert intr.dist[4] == 0.0
    np.testing.assert_allclose(intr.K, par["cam_K"]["data"])
    assert (intr.width, intr.height) == (1920, 1200)


def test_extrinsic_is_a_rigid_transform_of_a_forward_camera(pair):
    T = pair.T_cam_lidar
    R = T[:3, :3]
    # stored with 6 significant digits: orthonormal to ~1e-6
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-5
    assert abs(np.linalg.det(R) - 1.0) < 1e-5
    np.testing.assert_array_equal(T[3], [0, 0, 0, 1])
    # camera optical axis (row 2 of R, in LiDAR coordinates) looks along the LiDAR's x (forward), within 5 deg
    assert np.degrees(np.arccos(R[2] @ [1.0, 0.0, 0.0])) < 5.0
    assert np.linalg.norm(T[:3, 3]) < 2.0                       # both sensors on one car roof


def test_projection_is_right(pair):
    chk = real.road_projection_check(pair).set_index("check").value
    # the road is below the principal point and farther road is higher in the image
    assert chk["ground_below_cy_fraction"] > 0.95
    assert chk["ground_rank_correlation"] < -0.9
    # expected share of the front half-space inside the image: the horizontal field of view over 180 deg
    hfov = 2 * np.degrees(np.arctan(pair.intrinsics.width / 2 / pair.intrinsics.fx))
    assert abs(chk["in_image_fraction"] - hfov / 180) < 0.1
    # independent of the geometry above: lane markings are bright for the LiDAR and the camera alike, so the
    # intensity-grey correlation peaks at the right calibration; 1 deg or a 60 px principal-point shift lose it
    sc = real.road_alignment_scores(pair, angles_deg=(-1.0, 1.0), cy_shifts_px=(-60.0, 60.0))
    best = sc.lane_correlation[sc.perturbation == "none"].iloc[0]
    assert best > 0.3
    assert np.all(sc.lane_correlation[sc.perturbation != "none"] < best)


def test_colorized_road_is_road_coloured(pair):
    fused = fl.fusion.colorize(pair.points, pair.image, pair.intrinsics, pair.T_cam_lidar)
    assert len(fused) > 5000
    ground = set(real._ground(pair.points).tolist())
    on_road = np.array([i in ground for i in fused.index])
    # asphalt is grey and darker than the sky-lit upper scene: ground returns take darker, unsaturated pixels
    grey = fused.rgb.mean(axis=1)
    assert np.median(grey[on_road]) < np.median(grey[~on_road])
    assert np.median(np.ptp(fused.rgb[on_road], axis=1)) < 0.15


# --- factory scans ----------------------------------------------------------------------------------------------
def test_columns_from_azimuth_recovers_a_ring_grid():
    n = 1800
    rng = np.random.default_rng(3)
    rings, cols, pts = [], [], []
    for r in range(4):
        phase = rng.uniform(-0.5, 0.5) * 2 * np.pi / n               # each ring fires at its own phase
        c = np.sort(rng.choice(n, 300, replace=False))
        az = np.pi - 2 * np.pi * c / n - phase + rng.normal(0, 0.05 * 2 * np.pi / n, c.size)
        el = np.radians(-5 + r)
        pts.append(np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.full(c.size, np.sin(el))]) * 7)
        rings.append(np.full(c.size, r)), cols.append(c)
    got = real.columns_from_azimuth(np.vstack(pts), np.concatenate(rings), n)
    np.testing.assert_array_equal(got, np.concatenate(cols))
    with pytest.raises(FusionError, match="n_columns"):
        real.columns_from_azimuth(np.vstack(pts), np.concatenate(rings), 10)


def test_factory_scans_load_as_lidar_scans():
    scans = real.factory_scans()
    assert sorted(scans) == [f"{k:02d}" for k in range(1, 21)]
    s = scans["02"]
    assert s.ring_order == "bottom_up" and s.column_order == "clockwise" and s.n_columns == 1800
    assert s.ring.min() >= 0 and s.ring.max() <= 63 and len(s) > 5000
    # ring 0 is the lowest beam: elevation rises with the ring index
    el = np.degrees(np.arcsin(s.xyz[:, 2] / np.linalg.norm(s.xyz, axis=1)))
    assert np.median(el[s.ring == 20]) < np.median(el[s.ring == 50])


def test_factory_plane_and_holes_match_the_sensor_and_the_board(boards):
    left = boards[boards.board == "left"]
    right = boards[boards.board == "right"]
    assert len(left) == len(SCANS) and len(right) == len(SCANS), boards[["scan", "board"]]
    stated = real.FACTORY_STATED_ACCURACY_M * 1e3
    # plane residual within the stated accuracy (the refit admits residuals up to 3x that, so this can fail)
    assert np.all(boards.plane_rms_mm < stated)
    step_mm = boards.range_m * 1e3 * np.radians(0.2)                          # one azimuth step at the board
    # holes crossed by the same rings: their distance is set by azimuth edges, good to one azimuth step
    assert np.all(boards.horizontal_spacing_max_mm < step_mm)
    # vertical and diagonal pairs involve the bottom holes, crossed only by rings 1 deg apart: the centre
    # height is good to half a ring gap
    assert np.all(boards.spacing_max_mm < boards.range_m * 1e3 * np.radians(0.5))
    # the left board is clear of other objects: its measured width is the nominal 1.2 m to two azimuth steps
    assert np.all(np.abs(left.measured_width_m * 1e3 - 1200) < 2 * step_mm[left.index])


def test_ring_bias_is_a_property_of_the_sensor(boards):
    rt = real.factory_ring_table(scans=SCANS)
    piv = rt.pivot(index="ring", columns="board", values="mean_offset_mm").dropna()
    assert len(piv) > 30
    # the same ring is offset alike on two boards 0.8 m apart in range
    assert np.corrcoef(piv.left, piv.right)[0, 1] > 0.7
    # far more spread than noise alone gives; the ray-cast scenes have none beyond noise
    assert np.all(boards.ring_bias_rms_mm > 3 * boards.ring_noise_rms_mm)
    st = real.study_board_table(cases=("j14",))
    assert st.ring_bias_rms_mm.iloc[0] < 2 * st.ring_noise_rms_mm.iloc[0]
    assert st.mixed_fraction.iloc[0] == 0.0


def test_mixed_return_is_found_where_one_is_planted():
    """On a ray-cast scene (no mixed returns), move one background return beside a hole rim to halfway
    between the board and the background: exactly that return must be classified mixed."""
    from flexlib.fusion.lidar import LidarScan
    from flexlib.fusion.study import study_scene

    _, scan, _, target, _, _ = study_scene("j14")
    board = real.detect_factory_boards(scan, target, max_boards=1)[0]
    ret = real.board_returns(scan, board, target, holes=None)
    assert (ret.kind == "mixed").sum() == 0 and ret.crossings.sum() > 0
    by_index = ret.set_index("index")
    _, idx = scan.range_image()
    start = ret[(ret.kind == "plane") & (ret.crossings > 0)].iloc[0]
    nbrs = [idx[start.ring, start.column + s] for s in (1, -1)]
    j = next(k for k in nbrs if k >= 0 and k in by_index.index and by_index.kind[k] == "background")
    xyz = scan.xyz.copy()
    r_j = np.linalg.norm(xyz[j])
    xyz[j] *= (r_j - by_index.offset_m[j] + ret.attrs["gap_m"] / 2) / r_j
    moved = LidarScan(xyz, scan.ring, scan.column, scan.intensity, scan.n_beams, scan.n_columns,
                      range_noise_m=scan.range_noise_m)
    ret2 = real.board_returns(moved, board, target, holes=None)
    assert ret2.set_index("index").kind[j] == "mixed"
    assert (ret2.kind == "mixed").sum() == 1


# --- bad input --------------------------------------------------------------------------------------------------
@pytest.fixture()
def tmp_copy(tmp_path):
    src = fl.datasets.load(real.SENSORSCALIB_DATASET).path
    dst = tmp_path / real.SENSORSCALIB_DATASET
    dst.mkdir()
    for name in ("metadata.json", "LICENSE", "road_0.png", "road_scan.npz", "center_camera-intrinsic.json",
                 "top_center_lidar-to-center_camera-extrinsic.json", "factory_02.npz"):
        shutil.copy(src / name, dst / name)
    return tmp_path


def test_missing_or_corrupted_files_are_named(tmp_copy):
    (tmp_copy / real.SENSORSCALIB_DATASET / "road_scan.npz").unlink()
    fl.datasets.write_manifest(tmp_copy)
    with pytest.raises(DatasetError, match="road_scan.npz"):
        real.road_pair(fl.datasets.load(real.SENSORSCALIB_DATASET, root=tmp_copy))
    (tmp_copy / real.SENSORSCALIB_DATASET / "factory_02.npz").write_bytes(b"not a zip file")
    fl.datasets.write_manifest(tmp_copy)
    with pytest.raises(DatasetError, match="factory_02.npz"):
        real.factory_scans(fl.datasets.load(real.SENSORSCALIB_DATASET, root=tmp_copy))
    intr = tmp_copy / real.SENSORSCALIB_DATASET / "center_camera-intrinsic.json"
    doc = json.loads(intr.read_text())
    del doc["center_camera-intrinsic"]["param"]["cam_dist"]
    intr.write_text(json.dumps(doc))
    np.savez(tmp_copy / real.SENSORSCALIB_DATASET / "road_scan.npz", xyz=np.zeros((3, 3), np.float32),
             intensity=np.zeros(3, np.uint8))
    fl.datasets.write_manifest(tmp_copy)
    with pytest.raises(DatasetError, match="center_camera-intrinsic.json"):
        real.road_pair(fl.datasets.load(real.SENSORSCALIB_DATASET, root=tmp_copy))


def test_bad_arguments_raise_fusion_errors(tmp_path):
    scan = real.factory_scans(scans=[2])["02"]
    with pytest.raises(FusionError, match="missing"):
        real.read_pcd(tmp_path / "nope.pcd")
    bad = tmp_path / "bad.pcd"
    bad.write_bytes(b"\x00garbage")
    with pytest.raises(FusionError, match="bad.pcd"):
        real.read_pcd(bad)
    with pytest.raises(FusionError, match="repo_dir"):
        trim_sensorscalib(tmp_path / "no_repo", tmp_path / "out")
    with pytest.raises(AttributeError, match="ingest/sensorscalib.py"):            # the writer's old name says where
        real.trim_sensorscalib
    with pytest.raises(FusionError, match="max_boards"):
        real.detect_factory_boards(scan, max_boards=0)
    with pytest.raises(FusionError, match="min_width_m"):
        real.wide_returns(scan, min_width_m=-1)
    with pytest.raises(FusionError, match="scans"):
        real.factory_board_table(scans=["99"])


# --- the road pair's calibrations (issue 19) ---------------------------------------------------------------------
def test_manual_result_is_upstreams_printed_result(pair, ds):
    T, intr = real.manual_result(pair)
    np.testing.assert_allclose(T[:3, 3], [0.0134153, -0.352602, -0.575013])      # lidar2camera/README.md
    assert (intr.fx, intr.fy, intr.cx, intr.cy) == (2120.29, 2071.72, 949.828, 576.237)
    assert abs(np.linalg.det(T[:3, :3]) - 1) < 1e-4
    assert "initial values" in ds.meta["files"]["top_center_lidar-to-center_camera-extrinsic.json"]["what"]
    # the README block is parsed, not typed in: the parser on a copy of that block gives the same numbers
    from flexlib.ingest.sensorscalib import _manual_result

    block = ("json format ***\nExtrinsic:\n[1,0,0,0.5],[0,1,0,0],[0,0,1,0],[0,0,0,1]\n\nIntrinsic:\n"
             "[10,0,5],[0,11,6],[0,0,1]\n\nDistortion:\n[-0.1,0.2,0.001,0.002]\n")
    got = _manual_result(block)
    assert got["T_cam_lidar"][0][3] == 0.5 and got["K"][1][1] == 11 and got["distortion_k1_k2_p1_p2"][1] == 0.2
    with pytest.raises(FusionError, match="json format"):
        _manual_result("no block here")


def test_depth_edges_and_edge_alignment(pair):
    # a synthetic scene: one ring with a near pole in front of a wall 10 m away
    az = np.radians(np.linspace(-10, 10, 201))
    r = np.where(np.abs(np.degrees(az)) < 1.0, 4.0, 10.0)
    P = np.column_stack([r * np.cos(az), r * np.sin(az), np.zeros_like(az)])
    e = real.lidar_depth_edges(P)
    assert set(np.abs(np.degrees(az[e])).round(1)) == {0.9}           # the pole's two sides, near returns only
    # on the real pair: the measure falls when the extrinsic is turned
    base = real.edge_alignment(pair, pair.T_cam_lidar, pair.intrinsics)
    from scipy.spatial.transform import Rotation

    T = pair.T_cam_lidar.copy()
    T[:3, :3] = Rotation.from_euler("x", 1.0, degrees=True).as_matrix() @ T[:3, :3]
    assert real.edge_alignment(pair, T, pair.intrinsics) < base - 0.02
    with pytest.raises(FusionError, match="sigma_px"):
        real.edge_alignment(pair, T, pair.intrinsics, sigma_px=0)


def test_calibration_scores_side_by_side(pair):
    df = real.road_calibration_scores(pair, angles_deg=(0.5,))
    base = df[df.perturbation == "none"].set_index("calibration")
    assert list(base.index) == ["initial values (shipped JSON)", "manual result (upstream README)",
                                "workbook estimate (lane correlation)"]
    assert base.lane_correlation.idxmax() == "workbook estimate (lane correlation)"   # what it maximised
    assert 0 < df.attrs["angle_to_initial_deg"]["manual result (upstream README)"] < 1
