"""Tests of the Paper F virtual lab: board mesh, LiDAR and camera ray casting against analytic geometry."""
from __future__ import annotations

import numpy as np
import pytest

import flexlib as fl
from flexlib import fusion as fu
from flexlib.virtual_lab import _raycast_f as rc


def _cast(mesh, rays):
    import open3d as o3d

    rs = o3d.t.geometry.RaycastingScene()
    rs.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    return rs.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))["t_hit"].numpy()


def test_board_mesh_has_round_holes_of_the_target_size():
    tg = fu.CircleTarget()
    mesh = rc.board_with_holes(tg, np.eye(4))
    assert mesh.get_surface_area() == pytest.approx(tg.width * tg.height - 4 * np.pi * tg.hole_radius ** 2,
                                                    rel=1e-4)
    x, y = np.meshgrid(np.linspace(-0.69, 0.69, 400), np.linspace(-0.49, 0.49, 300))
    rays = np.zeros((x.size, 6))
    rays[:, 0], rays[:, 1], rays[:, 2], rays[:, 5] = x.ravel(), y.ravel(), 1.0, -1.0
    hit = np.isfinite(_cast(mesh, rays))
    c = tg.centres()
    d = np.min(np.hypot(x.ravel()[:, None] - c[:, 0], y.ravel()[:, None] - c[:, 1]), axis=1)
    assert not hit[d < tg.hole_radius - 5e-4].any()
    assert hit[d > tg.hole_radius + 5e-4].all()


def test_lidar_ranges_on_a_wall_are_analytic():
    spec = fu.LidarSpec(n_beams=16, n_columns=512, range_noise_m=0.0)
    scene = rc.Scene()
    scene.add("wall", rc.box((0.1, 40.0, 40.0), (3.05, 0.0, 0.0)), rc.Material((0.5, 0.5, 0.5)))
    scan = rc.scan_lidar(scene, spec, np.eye(4), np.random.default_rng(0))
    np.testing.assert_allclose(scan.xyz[:, 0], 3.0, atol=1e-4)              # the wall face at x = 3 m
    d = spec.directions()[scan.ring, scan.column]                            # ring/column index the right ray
    np.testing.assert_allclose(scan.xyz / np.linalg.norm(scan.xyz, axis=1, keepdims=True), d, atol=1e-6)


def test_lidar_noise_has_the_stated_sigma():
    spec = fu.LidarSpec(n_beams=64, n_columns=1024, range_noise_m=0.02)
    scene = rc.Scene()
    scene.add("wall", rc.box((0.1, 40.0, 40.0), (3.05, 0.0, 0.0)), rc.Material((0.5, 0.5, 0.5)))
    scan = rc.scan_lidar(scene, spec, np.eye(4), np.random.default_rng(1))
    r = np.linalg.norm(scan.xyz, axis=1)
    r_true = 3.0 / (scan.xyz[:, 0] / r)
    assert np.std(r - r_true) == pytest.approx(0.02, rel=0.1)


def test_camera_sees_a_disc_where_the_pinhole_model_puts_it():
    intr = fu.CameraIntrinsics(320, 240, 300.0, 300.0, 159.5, 119.5, (-0.1, 0.02, 0.0, 0.0, 0.0))
    scene = rc.Scene()
    scene.add("disc", rc.cylinder(0.2, 0.01, (0.3, -0.2, 3.0)), rc.Material((0.9, 0.9, 0.9), texture=0.0))
    # camera frame = world frame here (the camera looks along +z)
    img = rc.render_camera(scene, intr, np.eye(4), np.random.default_rng(2), noise_dn=0.0, blur_px=0.0,
                           sky_rgb=(0.0, 0.0, 0.0))
    mask = img[:, :, 1] > 20
    v, u = np.nonzero(mask)
    expected = fu.project_points([[0.3, -0.2, 3.0]], intr)[0]
    assert np.hypot(u.mean() - expected[0], v.mean() - expected[1]) < 0.5


def test_calibration_case_truth_is_consistent():
    from flexlib.virtual_lab import paper_f

    intr = fu.CameraIntrinsics(306, 256, 217.4, 217.4, 152.5, 127.5)
    _, scan, truth = paper_f.calibration_case(np.random.default_rng(3), intr, fl.lab.ouster_os1_64(512))
    T = {k: np.array(v) for k, v in truth.items() if k.startswith("T_")}
    np.testing.assert_allclose(T["T_cam_lidar"] @ T["T_lidar_target"], T["T_cam_target"], atol=1e-8)
    assert 1.3 < truth["target_distance_from_camera_m"] < 1.5         # "about 1.4 m" (Sec. F.4)
    assert len(scan) > 1000
