"""Tests of the new estimator (beyond the thesis): general target, plane fit, image holes, joint single/multi-pose.

Runs on the recorded ``F_study_joint`` scenes (a 1.2 x 0.9 m board with r = 0.10 m holes at (+-0.3, +-0.2) m).
"""
from __future__ import annotations

import numpy as np
import pytest

import flexlib as fl
from flexlib import fusion as fu
from flexlib.fusion.study import study_scene


# ------------------------------------------------------------------------------------------ target and plane fit
def test_circle_target_with_own_centres_radii_and_thickness():
    t = fu.CircleTarget(width=1.2, height=0.9, hole_radius=0.10, hole_centres=[(0.3, 0.2), (-0.3, -0.2),
                                                                               (0.3, -0.2), (-0.3, 0.2)],
                        thickness=0.015)
    np.testing.assert_allclose(t.centres()[:, :2], [[-0.3, -0.2], [0.3, -0.2], [0.3, 0.2], [-0.3, 0.2]])
    assert t.n_holes == 4 and t.thickness == 0.015
    t3 = fu.CircleTarget(width=1.0, height=0.8, hole_radius=(0.05, 0.08, 0.1),
                         hole_centres=[(-0.3, -0.2), (0.3, -0.2), (0.0, 0.2)])
    assert t3.n_holes == 3 and sorted(t3.radii().tolist()) == [0.05, 0.08, 0.1]
    assert fu.CircleTarget().pattern_extent() == pytest.approx((0.74, 0.64))     # default target unchanged
    with pytest.raises(fu.FusionError, match="inside the board"):
        fu.CircleTarget(width=1.0, height=0.8, hole_radius=0.1, hole_centres=[(-0.45, 0), (0.3, 0), (0, 0.2)])
    with pytest.raises(fu.FusionError, match="overlap"):
        fu.CircleTarget(hole_radius=0.1, hole_centres=[(0, 0), (0.15, 0), (0, 0.3)])
    with pytest.raises(fu.FusionError, match="thickness"):
        fu.CircleTarget(thickness=-0.01)


def test_plane_fit_is_repeatable_and_accurate():
    rng = np.random.default_rng(3)
    n = np.array([0.2, -0.1, 1.0]) / np.linalg.norm([0.2, -0.1, 1.0])
    u = np.cross(n, [1.0, 0, 0]); u /= np.linalg.norm(u)
    v = np.cross(n, u)
    P = 3.0 * n + rng.uniform(-0.5, 0.5, (3000, 1)) * u + rng.uniform(-0.5, 0.5, (3000, 1)) * v
    P += rng.normal(0, 0.005, (3000, 1)) * n
    P = np.vstack([P, rng.uniform(-2, 2, (1500, 3))])                       # outliers
    a = fu.fit_plane_ransac(P, 0.015, seed=7)
    b = fu.fit_plane_ransac(P, 0.015, seed=7)
    assert a.normal.tobytes() == b.normal.tobytes() and np.array_equal(a.inliers, b.inliers)
    ang = np.degrees(np.arccos(abs(a.normal @ n)))
    assert ang < 0.05 and abs(abs(a.d) - 3.0) < 1e-3                        # 0.005 m noise over 1 m board
    assert fu.plane_threshold(0.03) == pytest.approx(0.09) and fu.plane_threshold(None) == 0.03


# ------------------------------------------------------------------------------------------ on recorded scenes
@pytest.fixture(scope="module")
def yaw0():
    return study_scene("j03")            # yaw 0, 2.5 m, 64 beams


def test_image_holes_are_sub_pixel_on_a_yawed_board():
    image, scan, intr, target, spec, c = study_scene("j00")                 # yaw -30 deg
    h = fu.detect_holes_image(image, intr, target)
    truth = fu.project_points(fu.transform_points(np.array(c["T_cam_target"]), target.centres()), intr)
    err = np.linalg.norm(h.centres - truth, axis=1)
    err_ellipse = np.linalg.norm(h.ellipse_centres - truth, axis=1)
    assert err.max() < 0.5, err                      # projective-correct centres
    assert err_ellipse.max() > 2 * err.max()         # the ellipse centres are biased on a yawed board
    assert h.pnp_residual_px < 0.5


def test_joint_single_shot_recovers_truth_with_honest_sigma(yaw0):
    image, scan, intr, target, spec, c = yaw0
    T, rep = fu.calibrate(image, scan, intr, target, lidar_spec=spec)
    dt, dr = fu.pose_error(T, c["T_cam_lidar"])
    assert rep.method == "joint" and rep.reliable
    assert dt < 0.010 and dr < 0.3
    # the stated 1-sigma covers the error within 4 sigma (a single draw)
    assert dt < 4 * rep.translation_sigma_m + 1e-3 and dr < 4 * rep.rotation_sigma_deg + 0.02
    assert rep.quality["board_in_mask"] > 0.97 and rep.quality["hole_rays_in_holes"] > 0.95


def test_joint_single_shot_is_byte_repeatable(yaw0):
    image, scan, intr, target, spec, _ = yaw0
    T1, _ = fu.calibrate(image, scan, intr, target, lidar_spec=spec, seed=3)
    T2, _ = fu.calibrate(image, scan, intr, target, lidar_spec=spec, seed=3)
    assert T1.tobytes() == T2.tobytes()


def test_bare_xyz_cloud_with_spec_works(yaw0):
    image, scan, intr, target, spec, c = yaw0
    T, rep = fu.calibrate(image, scan.xyz, intr, target, lidar_spec=spec)
    assert fu.pose_error(T, c["T_cam_lidar"])[0] < 0.010


def test_quality_check_catches_a_wrong_extrinsic(yaw0):
    import importlib

    cm = importlib.import_module("flexlib.fusion.calibrate")
    from flexlib.fusion.joint_checks import quality_checks

    image, scan, intr, target, spec, c = yaw0
    o = cm._observe(image, fu.as_scan(scan, spec), intr, target, spec, 0)
    T = np.array(c["T_cam_lidar"])
    good = quality_checks(T, o, intr, target)
    bad_T = T.copy()
    bad_T[0, 3] += 0.04                                   # 40 mm off
    bad = quality_checks(bad_T, o, intr, target)
    assert good["hole_rays_in_holes"] > 0.95 and bad["hole_rays_in_holes"] < 0.9, (good, bad)


def test_multi_pose_leaves_out_a_wrong_pose_and_improves():
    scenes = [study_scene(k) for k in ("j01", "j03", "j05")]
    intr, target, spec, truth = scenes[0][2], scenes[0][3], scenes[0][4], scenes[0][5]["T_cam_lidar"]
    images = [s[0] for s in scenes] + [scenes[0][0]]
    clouds = [s[1] for s in scenes] + [scenes[1][1]]      # pose 3: an image with another pose's scan
    T, rep = fu.calibrate_multi(images, clouds, intr, target, lidar_spec=spec)
    dt, dr = fu.pose_error(T, truth)
    assert 3 in rep.left_out, rep.left_out
    assert 3 not in rep.used and len(rep.used) >= 2
    assert dt < 0.005 and dr < 0.15, (dt, dr)
    assert np.isfinite(rep.translation_sigma_m) and np.isfinite(rep.rotation_sigma_deg)


def _relens(image, intr, dist):
    """The image the same scene gives through a lens with distortion ``dist`` (same K and pixel grid)."""
    import cv2
    from dataclasses import replace

    h, w = image.shape[:2]
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    new = replace(intr, dist=tuple(dist))
    xy = cv2.undistortPoints(np.column_stack([u.ravel(), v.ravel()])[:, None], new.K, new.dist_coeffs,
                             criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10))[:, 0]
    uv, _ = cv2.projectPoints(np.column_stack([xy, np.ones(len(xy))]), np.zeros(3), np.zeros(3), intr.K,
                              intr.dist_coeffs)
    mx, my = (uv[:, 0, i].reshape(h, w).astype(np.float32) for i in (0, 1))
    return cv2.remap(image, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def test_multi_pose_flags_inputs_that_do_not_describe_the_poses():
    """Issue 19: four poses, three of which have neither the stated lens (their k1 is 0.06 above the stated
    one) nor the stated 15 mm board (theirs is a sheet): the fitted sigma stays small and chi2_reduced near 1
    (the variance components absorb the misfit), but the leave-one-pose-out residuals are several times what the
    stated noise predicts, and the result must say so. The same poses with their own inputs are not flagged."""
    thick = study_scene("j21")                             # 15 mm board, the stated lens: consistent
    intr, target, spec, truth = thick[2], thick[3], thick[4], thick[5]["T_cam_lidar"]
    assert target.thickness == 0.015
    other = [study_scene(k) for k in ("j13", "j14", "j12")]     # 0 mm boards
    dist = list(intr.dist)
    dist[0] += 0.06
    images = [thick[0]] + [_relens(s[0], intr, dist) for s in other]
    T, rep = fu.calibrate_multi(images, [thick[1]] + [s[1] for s in other], intr, target, lidar_spec=spec)
    dt, dr = fu.pose_error(T, truth)
    assert dt > 0.01                                       # the pose is off by more than the promised 10 mm
    assert 3 * rep.translation_sigma_m < 0.010 and 0.5 < rep.chi2_reduced < 1.5   # ... which the sigmas hide
    assert not rep.reliable and any(r.startswith("model mismatch") for r in rep.reasons), rep.reasons
    d2 = np.array(list(rep.lopo_d2.values()))
    assert (d2 > rep.lopo_threshold).sum() >= 3 and d2.min() > 5 * rep.lopo_threshold / 2, rep.lopo_d2
    # consistent: the same 0 mm poses (with a fourth of the same rig) and their own lens and board
    cons = [study_scene(k) for k in ("j13", "j14", "j12", "j11")]
    T2, rep2 = fu.calibrate_multi([s[0] for s in cons], [s[1] for s in cons], cons[0][2], cons[0][3],
                                  lidar_spec=cons[0][4])
    assert rep2.reliable, rep2.reasons
    assert max(rep2.lopo_d2.values()) < rep2.lopo_threshold
    assert fu.pose_error(T2, cons[0][5]["T_cam_lidar"])[0] < 0.005


def test_lopo_consistency_refuses_bad_arguments(obs_yaw0):
    from flexlib.fusion import joint as J, joint_checks as JC

    o, intr, target, c = obs_yaw0
    res = J.joint_estimate([o], target, intr)
    with pytest.raises(fu.FusionError, match="at least two poses"):
        JC.lopo_consistency([o], target, intr, res, {0: res.T_cam_lidar})
    with pytest.raises(fu.FusionError, match="false_alarm"):
        JC.lopo_consistency([o, o], target, intr, J.joint_estimate([o, o], target, intr),
                           {0: res.T_cam_lidar, 1: res.T_cam_lidar}, false_alarm=0.0)


def test_calibrate_multi_refuses_mismatched_lists(yaw0):
    image, scan, intr, target, spec, _ = yaw0
    with pytest.raises(fu.FusionError, match="equal length"):
        fu.calibrate_multi([image], [scan, scan], intr, target)


# ------------------------------------------------------------------------------------------ estimator internals
@pytest.fixture(scope="module")
def obs_yaw0(yaw0):
    import importlib

    cm = importlib.import_module("flexlib.fusion.calibrate")
    image, scan, intr, target, spec, c = yaw0
    return cm._observe(image, fu.as_scan(scan, spec), intr, target, spec, 0), intr, target, c


def test_plane_square_root_rows_carry_the_per_return_sum_of_squares(obs_yaw0):
    o = obs_yaw0[0]
    rng = np.random.default_rng(0)
    for _ in range(5):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        p0 = rng.normal(size=3)
        v = np.r_[n, -p0 @ n]
        per_return = np.sum(((o.board_pts - p0) @ n) ** 2)
        assert np.sum((o.plane_R @ v) ** 2) == pytest.approx(per_return, rel=1e-9)


def test_batched_sparse_jacobian_matches_plain_finite_differences(obs_yaw0):
    from flexlib.fusion import joint as J, joint_checks as JC

    o, intr, target, c = obs_yaw0
    T0 = fu.compose(o.image.T_cam_target, o.T_lidar_target0)
    pb = J._Problem([o, o], target, intr, T0, [o.T_lidar_target0, o.T_lidar_target0])
    x = np.random.default_rng(1).normal(0, 1e-3, pb.n)
    Jb = pb.jacobian(x).toarray()
    h = 1e-6
    Jf = np.column_stack([(pb.residuals(x + h * e) - pb.residuals(x - h * e)) / (2 * h) for e in np.eye(pb.n)])
    assert Jb.shape == Jf.shape
    np.testing.assert_allclose(Jb, Jf, rtol=1e-5, atol=1e-5 * np.abs(Jf).max())
    m0 = sum(pb.sizes[0])
    assert np.all(Jb[:m0, 12:] == 0) and np.all(Jb[m0:, 6:12] == 0)        # each pose moves only its own rows


def test_leave_one_out_refit_equals_a_full_refit():
    from flexlib.fusion import joint as J, joint_checks as JC
    import importlib

    cm = importlib.import_module("flexlib.fusion.calibrate")
    scenes = [study_scene(k) for k in ("j01", "j03", "j05", "j08")]
    intr, target, spec = scenes[0][2], scenes[0][3], scenes[0][4]
    obs = [cm._observe(s[0], fu.as_scan(s[1], spec), intr, target, spec, 0) for s in scenes]
    res = J.joint_estimate(obs, target, intr)
    T_gn = JC.refit_without(obs, target, intr, res, 2)
    full = J.joint_estimate([o for k, o in enumerate(obs) if k != 2], target, intr, T_init=res.T_cam_lidar,
                            T_lidar_target_init=[T for k, T in enumerate(res.T_lidar_target) if k != 2],
                            sigma_scales=res.extra["sigma_scales"])
    dt, dr = fu.pose_error(T_gn, full.T_cam_lidar)
    dt0, dr0 = fu.pose_error(res.T_cam_lidar, full.T_cam_lidar)
    assert dt < 5e-5 and dr < 2e-3, (dt, dr)
    assert dt < dt0 or dt0 < 1e-5                                  # it moved towards the refit, not stayed put
    with pytest.raises(fu.FusionError, match="leave_out"):
        JC.refit_without(obs, target, intr, res, 4)


def test_thick_board_aperture_model_removes_the_bias():
    from dataclasses import replace

    import importlib

    from flexlib.fusion import joint as J, joint_checks as JC

    cm = importlib.import_module("flexlib.fusion.calibrate")
    image, scan, intr, target, spec, c = study_scene("j20")                  # 15 mm board, 3 mrad divergence
    o = cm._observe(image, fu.as_scan(scan, spec), intr, target, spec, 0)
    thick = J.joint_estimate([o], target, intr)
    thin = J.joint_estimate([o], replace(target, thickness=0.0), intr)
    dt_thick = fu.pose_error(thick.T_cam_lidar, c["T_cam_lidar"])[0]
    assert dt_thick < 0.005, dt_thick
    # the hole outlines of a thick board seen at 20 deg are not circles of the front face: the aperture model
    # fits them, the thin model cannot (the robust loss and the board outline keep the thin fit's pose close)
    assert thick.image_rms_px[0] < 0.5 * thin.image_rms_px[0], (thick.image_rms_px, thin.image_rms_px)


def test_beams_sharing_an_azimuth_count_as_one_measurement(obs_yaw0):
    o = obs_yaw0[0]
    # a frontal board's vertical sides: every ring crosses a side in the same column gap
    assert np.median(o.border_shared[o.border_side == 0]) > 5
    # a hole edge is crossed by each ring at its own azimuth: mostly single points
    assert np.median(o.edge_shared) <= 2
    assert np.all(o.edge_sigma > 0) and np.all(o.border_sigma > 0)


def test_reported_covariance_is_honest_on_study_scenes():
    from scipy.stats import chi2

    from flexlib.fusion.study import single_shot_case

    cases = ("j02", "j05", "j08", "j11", "j16", "j19", "j22", "j24")          # yaw, tilt, distance, noise, ...
    m2 = np.array([single_shot_case(k, "joint")["mahalanobis2"] for k in cases])
    assert np.all(np.isfinite(m2))
    # sum of 8 independent chi2(6) variables: reject an over-confident covariance at the 0.1 % level
    assert m2.sum() < chi2.ppf(0.999, 6 * len(cases)), m2


def test_information_bound_separates_what_one_shot_can_and_cannot_tell():
    from flexlib.fusion.study import information_bound, single_shot_case

    near, far = information_bound("j03"), information_bound("j15")            # 2.5 m and 4 m, 64 beams
    assert near["bound_ok"] and not far["bound_ok"]
    assert far["bound_sigma_t_mm"] > 2 * near["bound_sigma_t_mm"]             # the lever arm grows with distance
    fit = single_shot_case("j03", "joint")
    assert 0.7 < fit["sigma_t_mm"] / near["bound_sigma_t_mm"] < 1.3           # the fit reaches about the bound


def test_calibrate_multi_is_byte_repeatable_and_reports_every_pose():
    scenes = [study_scene(k) for k in ("j02", "j04", "j06")]
    intr, target, spec = scenes[0][2], scenes[0][3], scenes[0][4]
    images = [s[0] for s in scenes] + [np.full_like(scenes[0][0], 128)]       # pose 3: no target in view
    clouds = [s[1] for s in scenes] + [scenes[0][1]]
    T1, r1 = fu.calibrate_multi(images, clouds, intr, target, lidar_spec=spec, seed=5)
    T2, r2 = fu.calibrate_multi(images, clouds, intr, target, lidar_spec=spec, seed=5)
    assert T1.tobytes() == T2.tobytes() and r1.covariance.tobytes() == r2.covariance.tobytes()
    assert 3 in r1.left_out and "target not found" in r1.left_out[3] and r1.used == (0, 1, 2)
    assert set(r1.lopo_residual_px) == {0, 1, 2}
