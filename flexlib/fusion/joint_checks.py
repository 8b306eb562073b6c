"""Post-fit diagnostics of the joint estimator (:mod:`.joint`): leave-one-pose-out refits, the test of each
pose against the residual its stated noise predicts, and the quality checks of one calibration.

Beyond the thesis (the thesis calibrates from one pose and reports its reprojection error, Fig. F.12).
:func:`flexlib.fusion.calibrate_multi` calls them; they were part of :mod:`.joint` until 22 Dec 2026.
"""
from __future__ import annotations

import numpy as np

from ._validate import FusionError
from .camera import CameraIntrinsics, project_points
from .geometry import make_transform, transform_points
from .joint import _GROUPS, JointResult, PoseObservation, _mixed_loss, _Problem, _rotations
from .target import CircleTarget

__all__ = ["leave_one_out", "refit_without", "quality_checks", "lopo_consistency", "LOPO_FALSE_ALARM",
           "LIDAR_CENTRE_FLOOR_M"]

#: Overall probability that :func:`lopo_consistency` flags a set of consistent poses whose noise is as stated
#: (shared by the poses: each pose is tested at ``LOPO_FALSE_ALARM / K``).
LOPO_FALSE_ALARM = 0.001
#: Systematic 1-sigma of a LiDAR hole centre in the board plane that no averaging over edge points removes, m:
#: the half-step shift of the edges (:func:`flexlib.fusion.lidar.edge_points`) is right on average over a ring,
#: not on each of the few rings that cross a hole. Set from consistent study poses (F_study_joint, 1-4 m, yaw up
#: to 30 deg): with 1 mm the largest statistic of the study's multi-pose sets sat at the threshold, with 1.5 mm
#: they pass with a margin, and the inconsistent inputs of tests/test_fusion_joint.py still exceed it manyfold.
LIDAR_CENTRE_FLOOR_M = 0.0015


def leave_one_out(obs: list, target: CircleTarget, intr: CameraIntrinsics, res: JointResult, *,
                  poses=None, loss: str = "soft_l1", f_scale: float = 3.0, iterations: int = 4) -> dict:
    """For each pose k, the extrinsic fitted to all the *other* poses, by Gauss-Newton steps from the joint
    solution (the leave-one-pose-out refits of :func:`flexlib.fusion.calibrate_multi`; beyond the thesis).

    The full solution is an excellent start for each reduced problem: a few iteratively reweighted Gauss-Newton
    steps (the robust loss's weights, the variance components of ``res``) reach its minimum. Each pose's rows
    depend on the extrinsic and on that pose only, so the normal equations are an arrow matrix, solved by the
    Schur complement on the extrinsic; the Jacobian blocks are computed once, at the joint solution.

    Parameters
    ----------
    obs : list of PoseObservation
        The poses ``res`` was fitted to (at least two).
    target : CircleTarget
        The board.
    intr : CameraIntrinsics
        The camera.
    res : JointResult
        The joint solution over all of ``obs``.
    poses : iterable of int, optional
        Indices (into ``obs``) to leave out in turn; default: all.
    loss : str
        Robust loss (as :func:`joint_estimate`).
    f_scale : float
        Soft margin of the loss in units of sigma.
    iterations : int
        Gauss-Newton steps at most (stops when the step is below 1e-10).

    Returns
    -------
    dict
        Index k -> (4, 4) ``{}^C T_L`` from the poses other than k.
    """
    K = len(obs)
    poses = list(range(K)) if poses is None else [int(k) for k in poses]
    if K < 2 or any(not (0 <= k < K) for k in poses):
        raise FusionError(f"leave_out must be in 0..{K - 1} with at least two poses, got {poses!r}")
    pb = _Problem(obs, target, intr, res.T_cam_lidar, res.T_lidar_target)
    pb.scales = np.array([res.extra["sigma_scales"][g] for g in _GROUPS])
    x0 = np.zeros(pb.n)
    J = pb.jacobian(x0)
    off = np.cumsum([0] + [sum(s) for s in pb.sizes])
    masks = [pb.pose_mask(j) for j in range(K)]
    lossf = [_mixed_loss(m, loss) for m in masks]
    B = [J[off[j]:off[j + 1]][:, np.r_[0:6, 6 + 6 * j:12 + 6 * j]].toarray() for j in range(K)]

    out = {}
    for k in poses:
        others = [j for j in range(K) if j != k]
        xe, xp = np.zeros(6), {j: np.zeros(6) for j in others}
        for _ in range(iterations):
            S, rhs, keep = np.zeros((6, 6)), np.zeros(6), {}
            for j in others:
                r = pb.pose_rows(np.concatenate([xe, xp[j]])[None], j)[0]
                w = lossf[j]((r / f_scale) ** 2)[1]
                w[~masks[j]] = 1.0
                BW = B[j] * w[:, None]
                A, g = B[j].T @ BW, BW.T @ r
                Nej, Njj_inv = A[:6, 6:], np.linalg.inv(A[6:, 6:])
                S += A[:6, :6] - Nej @ Njj_inv @ Nej.T
                rhs += g[:6] - Nej @ Njj_inv @ g[6:]
                keep[j] = (Nej, Njj_inv, g[6:])
            dxe = -np.linalg.solve(S, rhs)
            step = np.max(np.abs(dxe))
            xe = xe + dxe
            for j, (Nej, Njj_inv, gj) in keep.items():
                dxj = -Njj_inv @ (gj + Nej.T @ dxe)
                xp[j] = xp[j] + dxj
                step = max(step, np.max(np.abs(dxj)))
            if step < 1e-10:
                break
        x = np.zeros(pb.n)
        x[:6] = xe
        out[k] = pb.transforms(x)[0]
    return out


def refit_without(obs: list, target: CircleTarget, intr: CameraIntrinsics, res: JointResult, leave_out: int, *,
                  loss: str = "soft_l1", f_scale: float = 3.0, iterations: int = 4):
    """Extrinsic fitted to all poses but ``leave_out`` (one entry of :func:`leave_one_out`; beyond the thesis).

    Parameters
    ----------
    obs : list of PoseObservation
        The poses ``res`` was fitted to.
    target : CircleTarget
        The board.
    intr : CameraIntrinsics
        The camera.
    res : JointResult
        The joint solution over all of ``obs``.
    leave_out : int
        Index (into ``obs``) of the pose to leave out.
    loss : str
        Robust loss (as :func:`joint_estimate`).
    f_scale : float
        Soft margin of the loss in units of sigma.
    iterations : int
        Gauss-Newton steps at most.

    Returns
    -------
    (4, 4) ndarray
        ``{}^C T_L`` from the other poses.
    """
    return leave_one_out(obs, target, intr, res, poses=[leave_out], loss=loss, f_scale=f_scale,
                         iterations=iterations)[leave_out]


def _pixel_jacobian(fun, x0, h=1e-7):
    """Central-difference Jacobian (2n, p) of the flattened pixel function ``fun(x)`` ((n, 2)) at ``x0``."""
    x0 = np.asarray(x0, float)
    cols = []
    for i in range(x0.size):
        e = np.zeros_like(x0)
        e[i] = h
        cols.append((fun(x0 + e) - fun(x0 - e)).ravel() / (2 * h))
    return np.column_stack(cols)


def _circle_centre_cov(o: PoseObservation, k_hole: int, floor_m: float) -> np.ndarray:
    """3 x 3 covariance {L} of a LiDAR hole centre fitted with the known radius to its edge points (stated sigma).

    Each edge point's residual ``|p - c| - r`` changes by ``-n`` (the in-plane radial unit vector) with the
    centre; points sharing a column gap weigh as one (``edge_shared``). Out of the plane the centre lies on the
    RANSAC plane of thousands of returns (a tenth of ``floor_m`` stands for it); in the plane ``floor_m`` is
    added as a systematic error that the fit does not average down.
    """
    plane = o.circles.plane
    sel = o.edge_hole == k_hole
    c_uv = o.circles.centres_uv[k_hole]
    if not np.any(sel):
        return np.eye(3) * 1e-2 ** 2
    uv = plane.to_plane(o.edge_pts[sel])
    n = uv - c_uv
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    shared = np.ones(sel.sum()) if o.edge_shared is None else np.asarray(o.edge_shared, float)[sel]
    w = 1.0 / (np.asarray(o.edge_sigma, float)[sel] ** 2 * shared)
    info = (n * w[:, None]).T @ n
    try:
        C2 = np.linalg.inv(info)
    except np.linalg.LinAlgError:
        C2 = np.eye(2) * 1e-2 ** 2
    # in-plane axes of the plane frame in {L}
    o0 = plane.from_plane(np.zeros((1, 2)))[0]
    ex = plane.from_plane(np.array([[1.0, 0.0]]))[0] - o0
    ey = plane.from_plane(np.array([[0.0, 1.0]]))[0] - o0
    E = np.column_stack([ex, ey])
    return E @ (C2 + np.eye(2) * floor_m ** 2) @ E.T + np.outer(plane.normal, plane.normal) * (0.1 * floor_m) ** 2


def lopo_consistency(obs: list, target: CircleTarget, intr: CameraIntrinsics, res: JointResult, loo: dict,
                     false_alarm: float = LOPO_FALSE_ALARM, floor_m: float = LIDAR_CENTRE_FLOOR_M) -> dict:
    """Are the leave-one-pose-out residuals as small as the *stated* noise predicts? (beyond the thesis)

    For each pose k the image hole centres are predicted from the extrinsic fitted to the other poses
    (``loo[k]``, :func:`leave_one_out`) and the pose's own LiDAR board pose (the SVD rigid fit of its circle
    centres, Eqs. (F.6)-(F.10)). Under the stated noise the 8 residual coordinates have the covariance

    * LiDAR: each hole centre's covariance from its edge points at their stated sigma (known-radius circle fit,
      points sharing a column gap as one) plus a systematic ``floor_m`` in the plane, carried through the rigid
      fit (its hat matrix) and projected;
    * extrinsic: the covariance of the extrinsic from the other poses with every residual group at its stated
      sigma (no variance components, no chi-square scaling: the inverse of the Schur complements of ``J^T J``
      summed over the other poses), projected;
    * image: each centre's own 1-sigma (``ImageHoles.sigma_px``).

    ``d2_k = e^T S^-1 e`` is then chi-square with 8 degrees of freedom; a pose is inconsistent when ``d2_k``
    exceeds the ``1 - false_alarm / K`` quantile (Bonferroni over the K poses). Unlike the fitted sigmas, whose
    variance components grow with the residual scatter, this prediction does not adapt to a model error: a lens
    distortion or a board thickness that the poses do not have shows up as a residual several times the
    predicted one.

    Parameters
    ----------
    obs : list of PoseObservation
        The poses ``res`` was fitted to.
    target : CircleTarget
        The board.
    intr : CameraIntrinsics
        The camera.
    res : JointResult
        The joint solution over all of ``obs``.
    loo : dict
        Index -> (4, 4) leave-one-pose-out extrinsic (:func:`leave_one_out`).
    false_alarm : float
        Probability of flagging any of the K consistent poses.
    floor_m : float
        Systematic in-plane 1-sigma of a LiDAR hole centre, m (:data:`LIDAR_CENTRE_FLOOR_M`).

    Returns
    -------
    dict
        ``residual_px`` (index -> RMS residual of the 4 centres, px), ``expected_px`` (index -> RMS residual the
        stated noise predicts, px), ``d2`` (index -> chi-square statistic), ``threshold`` (the chi-square
        quantile), ``inconsistent`` (list of indices).
    """
    from scipy.stats import chi2

    K = len(obs)
    if K < 2 or set(loo) - set(range(K)):
        raise FusionError(f"loo must map pose indices 0..{K - 1} (at least two poses), got {sorted(loo)}")
    if not (0 < false_alarm < 1):
        raise FusionError(f"false_alarm must be in (0, 1), got {false_alarm!r}")
    # stated-noise information of the extrinsic per pose (Schur complement on the extrinsic)
    pb = _Problem(obs, target, intr, res.T_cam_lidar, res.T_lidar_target)
    pb.scales = np.ones(len(_GROUPS))
    J = pb.jacobian(np.zeros(pb.n))
    off = np.cumsum([0] + [sum(s) for s in pb.sizes])
    S = []
    for j in range(K):
        B = J[off[j]:off[j + 1]][:, np.r_[0:6, 6 + 6 * j:12 + 6 * j]].toarray()
        A = B.T @ B
        S.append(A[:6, :6] - A[:6, 6:] @ np.linalg.solve(A[6:, 6:], A[6:, :6]))
    cB = target.centres()
    n = len(cB)
    # hat matrix of the rigid fit of n points (small motions about the fitted pose)
    thr = float(chi2.ppf(1 - false_alarm / K, 2 * n))
    out = {"residual_px": {}, "expected_px": {}, "d2": {}, "threshold": thr, "inconsistent": []}
    for k, T_k in sorted(loo.items()):
        o = obs[k]
        T_lb = o.T_lidar_target0
        P = transform_points(T_lb, cB)                               # predicted centres {L}
        A = np.zeros((3 * n, 6))
        rel = P - P.mean(axis=0)
        for i in range(n):
            A[3 * i:3 * i + 3, :3] = -np.array([[0, -rel[i, 2], rel[i, 1]], [rel[i, 2], 0, -rel[i, 0]],
                                                [-rel[i, 1], rel[i, 0], 0]])
            A[3 * i:3 * i + 3, 3:] = np.eye(3)
        H = A @ np.linalg.solve(A.T @ A, A.T)
        C_meas = np.zeros((3 * n, 3 * n))
        for i in range(n):
            C_meas[3 * i:3 * i + 3, 3 * i:3 * i + 3] = _circle_centre_cov(o, i, floor_m)
        C_P = H @ C_meas @ H.T
        Rk, tk = T_k[:3, :3], T_k[:3, 3]

        def pix_pts(x):
            return project_points(transform_points(T_k, x.reshape(n, 3)), intr)

        def pix_ext(x):
            Tn = make_transform(_rotations(x[None, :3])[0] @ Rk, tk + x[3:])
            return project_points(transform_points(Tn, P), intr)

        JL = _pixel_jacobian(pix_pts, P.ravel())
        JE = _pixel_jacobian(pix_ext, np.zeros(6))
        others = [j for j in range(K) if j != k]
        C_E = np.linalg.inv(sum(S[j] for j in others))
        sig_c = np.repeat(np.asarray(o.image.sigma_px, float), 2)
        Cov = JL @ C_P @ JL.T + JE @ C_E @ JE.T + np.diag(sig_c ** 2)
        e = (pix_pts(P.ravel()) - o.image.centres).ravel()
        d2 = float(e @ np.linalg.solve(Cov, e))
        out["residual_px"][k] = float(np.sqrt(np.mean(np.sum(e.reshape(n, 2) ** 2, axis=1))))
        out["expected_px"][k] = float(np.sqrt(np.trace(Cov) / n))
        out["d2"][k] = d2
        if d2 > thr:
            out["inconsistent"].append(k)
    return out


def quality_checks(T_cam_lidar, obs: PoseObservation, intr: CameraIntrinsics, target: CircleTarget) -> dict:
    """Quality of an extrinsic on one pose from data the fit did not use as correspondences (beyond the thesis).

    Parameters
    ----------
    T_cam_lidar : (4, 4) array_like
        The extrinsic to check.
    obs : PoseObservation
        The pose.
    intr : CameraIntrinsics
        The camera.
    target : CircleTarget
        The board.

    Returns
    -------
    dict
        ``board_in_mask`` (fraction of all LiDAR board returns whose pixel is in the image's board mask, with a
        2 px tolerance), ``hole_rays_in_holes`` (fraction of the rays through the holes whose crossing of the
        board plane lands inside an image hole outline), ``hole_ray_offset_px`` (mean pixel offset of those
        crossings from the hole centres, per hole, averaged).
    """
    import cv2

    T = np.asarray(T_cam_lidar, float)
    plane = obs.circles.plane
    mask = obs.image.board_mask.astype(np.uint8)
    mask = cv2.dilate(mask, np.ones((5, 5), np.uint8)) > 0
    h, w = mask.shape
    out = {}
    pts = transform_points(T, obs.board_pts)
    ok = pts[:, 2] > 0
    uv = project_points(pts[ok], intr)
    ui, vi = np.rint(uv[:, 0]).astype(int), np.rint(uv[:, 1]).astype(int)
    inside = (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)
    hit = np.zeros(len(ui), bool)
    hit[inside] = mask[vi[inside], ui[inside]]
    out["board_in_mask"] = float(hit.mean()) if len(hit) else float("nan")
    P = obs.hole_ray_pts
    if len(P):
        dn = P @ plane.normal
        cross = P * ((plane.origin @ plane.normal) / dn)[:, None]
        pc = transform_points(T, cross)
        uvh = project_points(pc[pc[:, 2] > 0], intr)
        xy = intr.undistort_pixels(uvh)
        X = np.column_stack([xy, np.ones(len(xy))])
        vals = np.stack([np.einsum("ij,jk,ik->i", X, C, X) for C in obs.image.conics], axis=1)
        # the conic's sign: negative inside for our fit (C[2,2] = e A e - 1 < 0 at the centre)
        out["hole_rays_in_holes"] = float(np.mean(np.any(vals < 0, axis=1)))
        d = np.linalg.norm(uvh[:, None, :] - obs.image.centres[None], axis=2)
        near = np.argmin(d, axis=1)
        offs = [np.linalg.norm(uvh[near == k].mean(axis=0) - obs.image.centres[k])
                for k in range(len(obs.image.centres)) if np.any(near == k)]
        out["hole_ray_offset_px"] = float(np.mean(offs)) if offs else float("nan")
    else:
        out["hole_rays_in_holes"] = float("nan")
        out["hole_ray_offset_px"] = float("nan")
    return out
