"""Camera-LiDAR extrinsic calibration of Paper F (Secs. F.2.1-F.2.3, Eqs. F.6-F.12) and, beyond the thesis, a
joint multi-pose estimator with uncertainty and a non-circular quality measure."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._validate import FusionError
from .camera import CameraIntrinsics, check_image, project_points, reprojection_error
from .geometry import compose, pose_error, transform_points
from .image_target import ImageCircles, camera_target_pose, detect_circles_image
from .lidar import CloudCircles, LidarScan, LidarSpec, detect_circles_cloud, lidar_target_pose
from .target import CircleTarget

__all__ = ["CalibrationReport", "MultiReport", "calibrate", "calibrate_multi", "as_scan"]

#: accuracy the new estimator promises for a result it does not flag (issue 10): 10 mm, 0.3 deg at 3 sigma
RELIABLE_T_M = 0.010
RELIABLE_R_DEG = 0.3


@dataclass(frozen=True)
class CalibrationReport:
    """What the calibration found.

    ``reprojection_error_px`` is Eq. (F.12) against the image centres used; ``reprojection_error_hough_px``
    against the raw circle-Hough centres (the thesis's detector; NaN for the joint method, which has none).
    ``translation_sigma_m`` / ``rotation_sigma_deg`` are the 1-sigma of the extrinsic from the joint fit's
    covariance (NaN for the thesis method, which has no uncertainty); ``reliable`` is False when the quality
    checks fail or 3 sigma exceeds 10 mm / 0.3 deg; ``quality`` holds the non-circular checks.

    Attributes
    ----------
    reprojection_error_px : float
    reprojection_error_hough_px : float
    T_cam_target : np.ndarray
        {}^C T_B.
    T_lidar_target : np.ndarray
        {}^L T_B.
    image_centres_px : np.ndarray
        (n, 2).
    reprojected_px : np.ndarray
        (n, 2) LiDAR centres projected with {}^C T_L.
    lidar_centres : np.ndarray
        (n, 3) in {L}.
    image : object
    cloud : CloudCircles
    method : str
    translation_sigma_m : float
    rotation_sigma_deg : float
    reliable : bool
    quality : dict
    reasons : tuple
    covariance : np.ndarray
        6 x 6 covariance of the extrinsic (rotation vector about {C} axes (rad), translation (m)) from the joint
        fit (None for the thesis method). The error ``e`` of an honest fit has ``e C^-1 e ~ chi2(6)``.
    """

    reprojection_error_px: float
    reprojection_error_hough_px: float
    T_cam_target: np.ndarray             # {}^C T_B
    T_lidar_target: np.ndarray           # {}^L T_B
    image_centres_px: np.ndarray         # (n, 2)
    reprojected_px: np.ndarray           # (n, 2) LiDAR centres projected with {}^C T_L
    lidar_centres: np.ndarray            # (n, 3) in {L}
    image: object
    cloud: CloudCircles
    method: str = "thesis"
    translation_sigma_m: float = float("nan")
    rotation_sigma_deg: float = float("nan")
    reliable: bool = True
    quality: dict = field(default_factory=dict)
    reasons: tuple = ()
    covariance: np.ndarray = None


@dataclass(frozen=True)
class MultiReport:
    """Report of :func:`calibrate_multi`: used and left-out poses, leave-one-pose-out residuals, sigmas.

    Attributes
    ----------
    translation_sigma_m : float
    rotation_sigma_deg : float
    reliable : bool
    used : tuple
        Indices of the poses used.
    left_out : dict
        Index -> reason.
    lopo_residual_px : dict
        Index -> RMS image residual of that pose predicted from the others.
    quality : dict
        Index -> quality checks.
    per_pose : list
        CalibrationReport-like dicts.
    chi2_reduced : float
    reasons : tuple
    covariance : np.ndarray
        6 x 6 covariance of the extrinsic (as :class:`CalibrationReport`).
    lopo_expected_px : dict
        Index -> RMS leave-one-pose-out residual that the *stated* noise predicts
        (:func:`flexlib.fusion.joint_checks.lopo_consistency`; empty with fewer than three poses).
    lopo_d2 : dict
        Index -> chi-square statistic (8 degrees of freedom) of that pose's leave-one-pose-out residual under the
        stated noise.
    lopo_threshold : float
        The chi-square quantile above which a pose's inputs are inconsistent (NaN with fewer than three poses).
    """

    translation_sigma_m: float
    rotation_sigma_deg: float
    reliable: bool
    used: tuple                   # indices of the poses used
    left_out: dict                # index -> reason
    lopo_residual_px: dict        # index -> RMS image residual of that pose predicted from the others
    quality: dict                 # index -> quality checks
    per_pose: list                # CalibrationReport-like dicts
    chi2_reduced: float
    reasons: tuple = ()
    covariance: np.ndarray = None
    lopo_expected_px: dict = field(default_factory=dict)
    lopo_d2: dict = field(default_factory=dict)
    lopo_threshold: float = float("nan")


def as_scan(cloud, spec: LidarSpec | None = None) -> LidarScan:
    """A :class:`LidarScan` from a scan, an N x 3 array (ring/column recovered with ``spec``), or a path.

    The input side of Sec. F.2.2 (the thesis reads one OS1-64 sweep).

    Parameters
    ----------
    cloud : LidarScan, (N, 3) array, open3d point cloud, or path to a PCD/PLY
        The scan.
    spec : LidarSpec, optional
        The sensor, used to recover ring and column of a bare cloud.

    Returns
    -------
    LidarScan
    """
    from pathlib import Path

    from .lidar import read_scan

    if isinstance(cloud, LidarScan):
        if spec is not None and cloud.range_noise_m is None:
            from dataclasses import replace
            return replace(cloud, range_noise_m=spec.range_noise_m)
        return cloud
    if isinstance(cloud, (str, Path)):
        return read_scan(Path(cloud), spec)
    if hasattr(cloud, "point"):                    # an open3d.t PointCloud
        get = lambda k: cloud.point[k].numpy().ravel() if k in cloud.point else None  # noqa: E731
        return LidarScan.from_arrays(cloud.point.positions.numpy(), get("ring"), get("column"),
                                     get("intensity"), spec=spec)
    if hasattr(cloud, "points"):                   # a legacy open3d PointCloud
        return LidarScan.from_arrays(np.asarray(cloud.points), spec=spec)
    return LidarScan.from_arrays(cloud, spec=spec, source="cloud")


def _thesis(image, scan, intrinsics, target, refine, seed, lidar_options):
    circ_img = detect_circles_image(image, intrinsics, target, refine=refine)
    T_cb, _ = camera_target_pose(circ_img.centres, intrinsics, target)
    circ_cld = detect_circles_cloud(scan, target, seed=seed, **lidar_options)
    T_lb = lidar_target_pose(circ_cld, target)
    T_cl = compose(T_cb, T_lb)                                           # Eq. (F.11)
    pc = transform_points(T_cl, circ_cld.centres)
    if np.any(pc[:, 2] <= 0):
        raise FusionError("the LiDAR circle centres land behind the camera: the calibration is inconsistent")
    uv = project_points(pc, intrinsics)
    rep = CalibrationReport(reprojection_error(uv, circ_img.centres),
                            reprojection_error(uv, circ_img.centres_hough),
                            T_cb, T_lb, circ_img.centres, uv, circ_cld.centres, circ_img, circ_cld)
    return T_cl, rep


def _observe(image, scan, intrinsics, target, spec, seed):
    from .holes_image import detect_holes_image
    from .joint import lidar_observation

    holes = detect_holes_image(image, intrinsics, target)
    return lidar_observation(scan, target, holes, spec=spec, seed=seed)


def _flags(sig_t, sig_r, q):
    reasons = []
    if not (3 * sig_t <= RELIABLE_T_M):
        reasons.append(f"3 sigma translation {3 * sig_t * 1000:.1f} mm > {RELIABLE_T_M * 1000:.0f} mm")
    if not (3 * sig_r <= RELIABLE_R_DEG):
        reasons.append(f"3 sigma rotation {3 * sig_r:.3f} deg > {RELIABLE_R_DEG} deg")
    if q.get("board_in_mask", 1.0) < 0.97:
        reasons.append(f"only {q['board_in_mask'] * 100:.1f} % of the LiDAR board returns fall on the image's board")
    if np.isfinite(q.get("hole_rays_in_holes", np.nan)) and q["hole_rays_in_holes"] < 0.95:
        reasons.append(f"only {q['hole_rays_in_holes'] * 100:.1f} % of the rays through the holes land in the "
                       f"image's holes")
    return reasons


def _report_from(T_cl, res, k, o, intrinsics, target, q, reasons):
    T_lb = res.T_lidar_target[k]
    lc = transform_points(T_lb, target.centres())
    uv = project_points(transform_points(T_cl, lc), intrinsics)
    return CalibrationReport(reprojection_error(uv, o.image.centres), float("nan"), T_cl @ T_lb, T_lb,
                             o.image.centres, uv, lc, o.image, o.circles, "joint", res.translation_sigma_m,
                             res.rotation_sigma_deg, not reasons, q, tuple(reasons), res.covariance.copy())


def calibrate(image, cloud, intrinsics: CameraIntrinsics, target: CircleTarget = CircleTarget(), *,
              lidar_spec: LidarSpec | None = None, method: str = "joint", refine: bool = True, seed: int = 0,
              strict: bool = False, **lidar_options):
    """Pose ``{}^C T_L`` of the LiDAR in the camera frame from one image and one scan of the target.

    ``method="thesis"``: Paper F's chain. Camera side (Sec. F.2.1): circle Hough transform and solvePnP give
    ``{}^C T_B``. LiDAR side (Sec. F.2.2): RANSAC plane, range-discontinuity edges, known-radius circles, SVD
    rigid fit (Eqs. F.6-F.10) give ``{}^L T_B``. Composition, Eq. (F.11); reprojection error, Eq. (F.12).

    ``method="joint"`` (default, beyond the thesis): ellipse-fitted projective-correct hole centres, board plane
    and hole edges in one weighted robust least-squares problem (:mod:`flexlib.fusion.joint`), with the 1-sigma
    of the extrinsic and non-circular quality checks in the report.

    Parameters
    ----------
    image : (H, W[, 3]) array
        BGR as OpenCV reads it; its size must match ``intrinsics``.
    cloud : LidarScan, N x 3 array, open3d point cloud, or path to a PCD/PLY
        The scan.
    intrinsics : CameraIntrinsics
        The camera.
    target : CircleTarget
        The board.
    lidar_spec : LidarSpec, optional
        The LiDAR: recovers ring/column of a bare N x 3 cloud; its stated range noise sets the thresholds.
    method : {"joint", "thesis"}
        Estimator.
    refine : bool
        Thesis method: sub-pixel refinement of the Hough centres.
    seed : int
        Seed of all random draws (same inputs and seed give the same bytes).
    strict : bool
        Joint method: raise :class:`FusionError` instead of returning a result flagged unreliable.
    **lidar_options
        Thesis method: passed to :func:`detect_circles_cloud`.

    Returns
    -------
    T_cam_lidar : (4, 4) ndarray
    report : CalibrationReport
    """
    check_image(image, intrinsics)
    if not isinstance(target, CircleTarget):
        raise FusionError(f"target must be a CircleTarget, got {type(target).__name__}")
    scan = as_scan(cloud, lidar_spec)
    if method == "thesis":
        return _thesis(image, scan, intrinsics, target, refine, seed, lidar_options)
    if method != "joint":
        raise FusionError(f"method must be 'joint' or 'thesis', got {method!r}")
    from .joint import joint_estimate
    from .joint_checks import quality_checks

    o = _observe(image, scan, intrinsics, target, lidar_spec, seed)
    res = joint_estimate([o], target, intrinsics)
    q = quality_checks(res.T_cam_lidar, o, intrinsics, target)
    reasons = _flags(res.translation_sigma_m, res.rotation_sigma_deg, q)
    if strict and reasons:
        raise FusionError("calibration unreliable: " + "; ".join(reasons))
    return res.T_cam_lidar, _report_from(res.T_cam_lidar, res, 0, o, intrinsics, target, q, reasons)


def calibrate_multi(images, clouds, intrinsics: CameraIntrinsics, target: CircleTarget = CircleTarget(), *,
                    lidar_spec: LidarSpec | None = None, seed: int = 0, max_lopo_px: float = 3.0):
    """Extrinsic from several board poses (same rig) by the joint estimator (beyond the thesis).

    A pose whose target cannot be found, or that fails the quality checks with the extrinsic of the others, is
    left out and reported. Leave-one-pose-out: each used pose's image centres are predicted from its LiDAR
    board pose and the extrinsic fitted to the *other* poses; RMS residuals above ``max_lopo_px`` (and above
    three times the median) drop the pose.

    Model mismatch: with three or more poses, each pose's leave-one-pose-out residual is also set against the
    residual its *stated* noise predicts (:func:`flexlib.fusion.joint_checks.lopo_consistency`: LiDAR edge sigmas, the
    image centres' sigmas, the extrinsic's stated-noise covariance from the other poses; chi-square with 8
    degrees of freedom at an overall false-alarm probability of 0.1 %). The fitted sigmas cannot show such an
    error: their variance components grow with the residual scatter, so a lens distortion or a board thickness
    that the poses do not have leaves ``chi2_reduced`` near 1 and a small sigma. A pose above the threshold flags
    the result (``reliable=False``) with the reason; no pose is dropped for it (when most poses disagree with the
    stated model, none can be singled out).

    Parameters
    ----------
    images : sequence of images
        One per pose.
    clouds : sequence of clouds
        One per pose (as for :func:`calibrate`).
    intrinsics : CameraIntrinsics
        The camera.
    target : CircleTarget
        The board.
    lidar_spec : LidarSpec, optional
        The LiDAR.
    seed : int
        Seed of all random draws.
    max_lopo_px : float
        Leave-one-pose-out residual above which a pose is an outlier, px.

    Returns
    -------
    T_cam_lidar : (4, 4) ndarray
    report : MultiReport
    """
    from .joint import joint_estimate
    from .joint_checks import leave_one_out, lopo_consistency, quality_checks

    images, clouds = list(images), list(clouds)
    if len(images) != len(clouds) or not images:
        raise FusionError(f"images and clouds must be two non-empty sequences of equal length, got "
                          f"{len(images)} and {len(clouds)}")
    obs, left = {}, {}

    def observe(k):
        try:
            check_image(images[k], intrinsics)
            return k, _observe(images[k], as_scan(clouds[k], lidar_spec), intrinsics, target, lidar_spec, seed)
        except FusionError as exc:
            return k, f"target not found: {exc}"

    # the poses are measured independently (OpenCV and numpy release the GIL): one thread per core; each
    # pose's result depends on its own inputs and the seed only, so the order of completion does not matter
    import os
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=max(1, min(len(images), os.cpu_count() or 1))) as ex:
        for k, o in ex.map(observe, range(len(images))):
            if isinstance(o, str):
                left[k] = o
            else:
                obs[k] = o
    if not obs:
        raise FusionError(f"no pose usable: {left}")
    keys = sorted(obs)
    lopo, lopo_expected, lopo_d2, lopo_thr, mismatch, loo = {}, {}, {}, float("nan"), None, None
    res = joint_estimate([obs[k] for k in keys], target, intrinsics)
    if len(keys) >= 3:
        loo = leave_one_out([obs[j] for j in keys], target, intrinsics, res)
        for i, k in enumerate(keys):
            T_k = loo[i]
            o = obs[k]
            # board pose of pose k from its LiDAR data only (SVD rigid fit of its circle centres, F.6-F.10)
            T_lb = o.T_lidar_target0
            uv = project_points(transform_points(T_k @ T_lb, target.centres()), intrinsics)
            lopo[k] = reprojection_error(uv, o.image.centres)
            q = quality_checks(T_k, o, intrinsics, target)
            if q["hole_rays_in_holes"] < 0.9 or q["board_in_mask"] < 0.95:
                left[k] = (f"fails the quality checks with the extrinsic of the other poses (board returns on the "
                           f"image's board {q['board_in_mask'] * 100:.0f} %, hole rays in the image's holes "
                           f"{q['hole_rays_in_holes'] * 100:.0f} %)")
        med = float(np.median(list(lopo.values())))
        for k in keys:
            if k not in left and lopo[k] > max_lopo_px and lopo[k] > 3 * med:
                left[k] = f"leave-one-pose-out residual {lopo[k]:.2f} px > {max_lopo_px} px and 3 x median"
        if any(k in left for k in keys):
            kept = [i for i, k in enumerate(keys) if k not in left]
            if not kept:
                raise FusionError(f"every pose was left out: {left}")
            res = joint_estimate([obs[keys[i]] for i in kept], target, intrinsics, T_init=res.T_cam_lidar,
                                 T_lidar_target_init=[res.T_lidar_target[i] for i in kept])
            keys = [keys[i] for i in kept]
            loo = leave_one_out([obs[j] for j in keys], target, intrinsics, res) if len(keys) >= 3 else None
        # model mismatch: the leave-one-pose-out residuals against what the stated noise predicts
        if loo is not None:
            cons = lopo_consistency([obs[j] for j in keys], target, intrinsics, res, loo)
            lopo_expected = {keys[i]: v for i, v in cons["expected_px"].items()}
            lopo_d2 = {keys[i]: v for i, v in cons["d2"].items()}
            lopo_thr = cons["threshold"]
            bad = [keys[i] for i in cons["inconsistent"]]
            if bad:
                got = [cons["residual_px"][keys.index(k)] for k in bad]
                exp = [lopo_expected[k] for k in bad]
                mismatch = (f"model mismatch: leave-one-pose-out residuals of pose(s) {bad} are "
                            f"{min(got):.1f}-{max(got):.1f} px where the stated noise predicts "
                            f"{min(exp):.1f}-{max(exp):.1f} px (chi-square {max(lopo_d2[k] for k in bad):.0f} > "
                            f"{lopo_thr:.0f}, 8 dof): the intrinsics, the target or the LiDAR do not describe "
                            f"these poses")
    qual, per = {}, []
    for i, k in enumerate(keys):
        qual[k] = quality_checks(res.T_cam_lidar, obs[k], intrinsics, target)
        per.append(_report_from(res.T_cam_lidar, res, i, obs[k], intrinsics, target, qual[k], ()))
    reasons = []
    for k in keys:
        reasons += [f"pose {k}: {r}" for r in _flags(0.0, 0.0, qual[k])]
    reasons += _flags(res.translation_sigma_m, res.rotation_sigma_deg, {})
    if mismatch:
        reasons.append(mismatch)
    rep = MultiReport(res.translation_sigma_m, res.rotation_sigma_deg, not reasons, tuple(keys), left, lopo, qual,
                      per, res.chi2_reduced, tuple(reasons), res.covariance.copy(), lopo_expected, lopo_d2,
                      lopo_thr)
    return res.T_cam_lidar, rep
