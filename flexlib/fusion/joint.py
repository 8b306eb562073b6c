"""The new estimator (beyond the thesis): a joint least-squares calibration over one or more board poses.

Unknowns: the extrinsic ``{}^C T_L`` and, per pose k, the board pose ``{}^L T_B,k``. Residuals, each divided by
its 1-sigma, in one weighted least-squares problem with a robust (soft-L1) loss (``scipy.optimize.least_squares``):

* image holes: the sub-pixel hole-outline points (:func:`detect_holes_image`), back-projected onto the board,
  must lie on the hole's aperture -- on a board of thickness t the ray passes only where it clears both the
  front-face circle and the back-face circle (``max(d_front, d_back) = 0``); the projected outline is fitted to
  the edges directly, which carries the ellipse shape (board orientation), not just four centres;
* image outline: the sub-pixel board-outline points must lie on the board's silhouette (union of the front and
  back faces, ``min(s_front, s_back) = 0``);
* LiDAR plane: the board's returns on the front face ``z_B = 0`` (sigma = stated range noise): the plane normal
  as a pose constraint, far better determined than four centres. It enters as the exact square root of the
  plane's normal equations (4 rows per pose, the same sum of squares as one row per return);
* LiDAR hole edges and board outline: each range-discontinuity edge point, moved along its ray onto the board
  (so the range noise drops out), must lie on its hole's aperture or on the board's side. The edge lies anywhere
  in the gap between the last hit and the first miss, so its sigma is the gap on the board over sqrt(12), across
  the circle or side (the part along the edge does not count), plus half the beam footprint; beams that share
  an azimuth share that error, so the points of one hole or side in one column gap weigh together as one.

Variance components: each group's sigma is rescaled by the robust (MAD) scatter of its residuals, and inflated by
``sqrt((1 + rho) / (1 - rho))`` for the lag-1 correlation rho of neighbouring residuals; the covariance
``(J^T J)^{-1}`` then gives the 1-sigma of the extrinsic (``translation_sigma_m``, ``rotation_sigma_deg``), and
on the study scenes the error normalised by it follows chi-square with 6 degrees of freedom (notebook F, Sec. 9).
Quality measures that do not reuse the fitted correspondences: LiDAR board returns projected into the image must
fall in the image's board mask, and the rays that pass through the holes must land inside the image's hole outlines;
for several poses, leave-one-pose-out reprojection residuals (:func:`.joint_checks.refit_without`), set against the
residual that the *stated* noise predicts for them (:func:`.joint_checks.lopo_consistency`): the variance components
above can absorb a model error (a wrong lens distortion, a wrong board thickness) into larger sigmas, the prediction
from the stated noise cannot.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._validate import FusionError
from .camera import CameraIntrinsics
from .geometry import compose, invert_transform, make_transform, rigid_transform_svd, transform_points
from .lidar import CloudCircles, LidarScan, LidarSpec, detect_circles_cloud
from .holes_image import ImageHoles
from .target import CircleTarget

__all__ = ["PoseObservation", "JointResult", "lidar_observation", "joint_estimate"]



@dataclass(frozen=True)
class PoseObservation:
    """What one board pose gives the joint estimator (image holes and LiDAR board/edge points in {L}).

    Attributes
    ----------
    image : ImageHoles
    circles : CloudCircles
    board_pts : np.ndarray
        (M, 3) board returns (subsampled), {L}.
    edge_pts : np.ndarray
        (E, 3) hole-edge points (half-step shifted), {L}.
    edge_hole : np.ndarray
        (E,) hole index (target order) of each edge point.
    edge_sigma : np.ndarray
        (E,) 1-sigma of each edge point, in the plane, m.
    hole_ray_pts : np.ndarray
        (Q, 3) returns behind the board seen through the holes, {L}.
    range_sigma_m : float
    image_sigma_px : float
        1-sigma of one sub-pixel outline point.
    border_pts : np.ndarray
        (G, 3) board-outline edge points, {L}.
    border_side : np.ndarray
        (G,) 0 = left/right side (|x_B| = W/2), 1 = bottom/top (|y_B| = H/2).
    border_sigma : np.ndarray
        (G,) 1-sigma, m.
    T_lidar_target0 : np.ndarray
        Initial board pose (SVD rigid fit of the circle centres, Eqs. F.6-F.10).
    plane_R : np.ndarray
        (4, 4) R factor of ``[board_pts 1]``: ``sum_i ([p_i 1] v)^2 = |plane_R v|^2`` for any plane ``v``.
    edge_shared : np.ndarray
        (E,) number of edge points of the same hole in the same column gap (beams sharing an azimuth share
        the quantisation error: together they weigh as one point).
    border_shared : np.ndarray
        (G,) the same for the board-outline points (per side).
    """

    image: ImageHoles
    circles: CloudCircles
    board_pts: np.ndarray         # (M, 3) board returns (subsampled), {L}
    edge_pts: np.ndarray          # (E, 3) hole-edge points (half-step shifted), {L}
    edge_hole: np.ndarray         # (E,) hole index (target order) of each edge point
    edge_sigma: np.ndarray        # (E,) 1-sigma of each edge point, in the plane, m
    hole_ray_pts: np.ndarray      # (Q, 3) returns behind the board seen through the holes, {L}
    range_sigma_m: float
    image_sigma_px: float         # 1-sigma of one sub-pixel outline point
    border_pts: np.ndarray        # (G, 3) board-outline edge points, {L}
    border_side: np.ndarray       # (G,) 0 = left/right side (|x_B| = W/2), 1 = bottom/top (|y_B| = H/2)
    border_sigma: np.ndarray      # (G,) 1-sigma, m
    T_lidar_target0: np.ndarray   # initial board pose (SVD rigid fit of the circle centres, Eqs. F.6-F.10)
    plane_R: np.ndarray = None    # (4, 4) R factor of [board_pts 1]
    edge_shared: np.ndarray = None    # (E,) edge points sharing each one's column gap (one quantisation error)
    border_shared: np.ndarray = None  # (G,) the same for the outline points


def _rotations(w):
    """Rotation matrices (B, 3, 3) of rotation vectors (B, 3) (scipy's ``Rotation.from_rotvec``)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.asarray(w, float).reshape(-1, 3)).as_matrix()


#: floor of an edge point's 1-sigma (m): ray-cast mesh facets, the mid-gap ray approximation
_EDGE_FLOOR_M = 0.0003


def _cross2(a, b):
    """z component of the cross products of the rows of ``a`` and ``b`` (their x, y parts)."""
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def _edge_quantisation(scan, cc, step):
    """Along-scan 1-sigma (m) of each edge point and the scan-line direction in the plane's coordinates.

    The edge lies anywhere between the last hit and the first miss of its ring (uniform), so its error is the
    gap between the two rays' crossings of the board plane over sqrt(12), along the scan line; the range noise
    drops out because every edge point is moved along its ray onto the plane.
    """
    plane = cc.plane
    d0 = scan.xyz[cc.edge_idx]
    d0 = d0 / np.linalg.norm(d0, axis=1, keepdims=True)
    dm = cc.edge_pts / np.linalg.norm(cc.edge_pts, axis=1, keepdims=True)
    # the first miss: the last hit's ray turned by one full step about z, towards the shifted (mid-gap) ray
    a = np.sign(_cross2(d0, dm)) * step
    d1 = np.column_stack([np.cos(a) * d0[:, 0] - np.sin(a) * d0[:, 1], np.sin(a) * d0[:, 0] + np.cos(a) * d0[:, 1],
                          d0[:, 2]])
    p0n = plane.origin @ plane.normal

    def on_plane(d):
        return plane.to_plane(d * (p0n / np.where(np.abs(d @ plane.normal) > 1e-9, d @ plane.normal, 1e-9))[:, None])
    g = on_plane(d1) - on_plane(d0)
    glen = np.linalg.norm(g, axis=1)
    return glen / np.sqrt(12.0), g / np.maximum(glen, 1e-12)[:, None]


def lidar_observation(scan: LidarScan, target: CircleTarget, image: ImageHoles, *, spec: LidarSpec | None = None,
                      seed: int = 0, max_board_points: int = 20000) -> PoseObservation:
    """LiDAR-side measurements of one pose for :func:`joint_estimate` (beyond the thesis).

    Parameters
    ----------
    scan : LidarScan
        The scan.
    target : CircleTarget
        The board.
    image : ImageHoles
        The image-side result of the same pose (kept with the observation).
    spec : LidarSpec, optional
        Stated range noise and beam divergence; default: the scan's ``range_noise_m`` or 1 cm.
    seed : int
        Seed of the plane and circle RANSAC.
    max_board_points : int
        Board returns kept (evenly strided) for the plane residuals.

    Returns
    -------
    PoseObservation
    """
    sigma_r = (spec.range_noise_m if spec is not None else scan.range_noise_m)
    sigma_r = 0.01 if sigma_r is None else float(sigma_r)
    div = spec.beam_divergence_rad if spec is not None else 0.0
    plane_thr = max(3 * sigma_r, 0.01) + target.thickness
    step = 2 * np.pi / scan.n_columns
    circ_thr = max(0.015, 3 * np.sqrt((step * 4.0) ** 2 / 12 + sigma_r ** 2))
    cc = detect_circles_cloud(scan, target, plane_threshold=plane_thr, circle_threshold=circ_thr, seed=seed,
                              jump=max(0.1, 6 * sigma_r))
    plane = cc.plane
    board = scan.xyz[plane.inliers]
    stride = max(1, len(board) // max_board_points)
    board = board[::stride]
    # edge points on the board, assigned to the nearest found hole circle
    uv = plane.to_plane(cc.edge_pts)
    radii = target.radii()
    d = np.linalg.norm(uv[:, None, :] - cc.centres_uv[None, :, :], axis=2) - radii[None, :]
    hole = np.argmin(np.abs(d), axis=1)
    rng_e = np.linalg.norm(cc.edge_pts, axis=1)
    sig_e, u_scan = _edge_quantisation(scan, cc, step)
    keep = np.abs(d[np.arange(len(d)), hole]) < 3 * sig_e + 0.01 + target.thickness
    # returns behind the board whose ray crosses the plane inside a found hole
    P = scan.xyz
    dn = P @ plane.normal
    t_plane = (plane.origin @ plane.normal) / np.where(np.abs(dn) > 1e-9, dn, np.nan)
    behind = (t_plane > 0) & (t_plane < 0.97)
    cross = P * t_plane[:, None]
    cuv = plane.to_plane(np.nan_to_num(cross))
    inside = np.zeros(len(P), bool)
    for c, r in zip(cc.centres_uv, radii):
        inside |= np.linalg.norm(cuv - c, axis=1) < 0.8 * r
    hole_rays = P[behind & inside]
    T0 = make_transform(*rigid_transform_svd(target.centres(), cc.centres))
    sig_img = float(max(np.median(image.edge_rms_px), 0.1))
    # board outline: edge points on the plane away from the holes, near a side of the board (initial pose)
    far_holes = np.min(np.linalg.norm(uv[:, None, :] - cc.centres_uv[None, :, :], axis=2) - radii[None, :],
                       axis=1) > 0.03
    qb = transform_points(invert_transform(T0), cc.edge_pts)
    dx = np.abs(np.abs(qb[:, 0]) - target.width / 2)
    dy = np.abs(np.abs(qb[:, 1]) - target.height / 2)
    side = np.where(dx <= dy, 0, 1)
    near = far_holes & (np.minimum(dx, dy) < 0.04) & (np.abs(qb[:, 2]) < plane_thr)
    # the quantisation error lies along the scan line: its part across the hole circle / board side
    nrm = np.zeros_like(uv)
    rel = uv - cc.centres_uv[hole]
    nrm[keep] = rel[keep] / np.maximum(np.linalg.norm(rel[keep], axis=1, keepdims=True), 1e-9)
    ax = (plane.to_plane(np.array([plane.origin + T0[:3, 0]])) - plane.to_plane(np.array([plane.origin])))[0]  # x_B
    ax /= np.linalg.norm(ax)
    nrm[near] = np.where(side[near, None] == 0, ax, [-ax[1], ax[0]])
    across = np.abs(np.sum(nrm * u_scan, axis=1))
    sig_q = np.sqrt((sig_e * across) ** 2 + (0.5 * div * rng_e) ** 2 + _EDGE_FLOOR_M ** 2)
    # beams that share an azimuth share the quantisation error: points of one hole (or board side) in the same
    # column gap are one measurement, so each gets sqrt(n) times the sigma (n points = the weight of one)
    col = scan.column[cc.edge_idx].astype(np.int64)
    gap = np.sign(_cross2(scan.xyz[cc.edge_idx], cc.edge_pts)).astype(np.int64)
    positive = np.where(side == 0, qb[:, 0], qb[:, 1]) > 0           # right / top side of the board
    grp = np.where(keep, hole, np.where(near, 100 + 10 * side + positive, -1))
    key = np.stack([col, gap, grp], axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    n_grp = cnt[inv.ravel()]
    plane_R = np.linalg.qr(np.column_stack([board, np.ones(len(board))]), mode="r")
    return PoseObservation(image, cc, board, cc.edge_pts[keep], hole[keep], sig_q[keep], hole_rays, sigma_r,
                           sig_img, cc.edge_pts[near], side[near], sig_q[near], T0, plane_R, n_grp[keep],
                           n_grp[near])


@dataclass(frozen=True)
class JointResult:
    """Result of :func:`joint_estimate`: extrinsic, per-pose board poses, covariance and residual statistics.

    Attributes
    ----------
    T_cam_lidar : np.ndarray
    T_lidar_target : list
    covariance : np.ndarray
        6 x 6 of (rotation vector about {C} axes (rad), translation (m)).
    translation_sigma_m : float
    rotation_sigma_deg : float
    chi2_reduced : float
    image_rms_px : list
        Per pose.
    plane_rms_m : list
    edge_rms_m : list
    n_residuals : int
    extra : dict
    """

    T_cam_lidar: np.ndarray
    T_lidar_target: list
    covariance: np.ndarray          # 6 x 6 of (rotation vector about {C} axes (rad), translation (m))
    translation_sigma_m: float
    rotation_sigma_deg: float
    chi2_reduced: float
    image_rms_px: list              # per pose
    plane_rms_m: list
    edge_rms_m: list
    n_residuals: int
    extra: dict = field(default_factory=dict)


_GROUPS = ("image", "outline", "plane", "edges", "border")


@dataclass(frozen=True)
class _Geo:
    """Target geometry the residuals need (computed once per fit)."""

    cB: np.ndarray          # (n, 2) hole centres, target order
    radii: np.ndarray       # (n,)
    t: float                # thickness; the back face is z_B = -t
    half: np.ndarray        # (2,) W/2, H/2
    f_px: float


def _in_plane(rays, lam, t, R):
    """In-plane coordinates (B, E, 2) of the points ``rays * lam`` of a frame at ``t``, axes ``R`` (B, 3, 3)."""
    Q = rays[None] * lam[..., None]
    return np.matmul(Q - t[:, None, :], R[:, :, :2])


def _hole_distance(q_front, q_back, c, r):
    """Signed distance (> 0 on the board) of rays to a hole's aperture: the ray passes the hole only if it passes
    the front-face circle and the back-face circle, so the aperture boundary is ``max(d_front, d_back) = 0``."""
    d = np.linalg.norm(q_front - c, axis=-1) - r
    if q_back is not None:
        d = np.maximum(d, np.linalg.norm(q_back - c, axis=-1) - r)
    return d


def _side_distance(q_front, q_back, side, half):
    """Signed distance (> 0 outside) of rays to the board's silhouette side: the union of front and back face,
    so the boundary is ``min(s_front, s_back) = 0`` with ``s = |x_B| - W/2`` (side 0) or ``|y_B| - H/2`` (1)."""
    def s(q):
        return np.where(side == 0, np.abs(q[..., 0]), np.abs(q[..., 1])) - half[side]
    d = s(q_front)
    if q_back is not None:
        d = np.minimum(d, s(q_back))
    return d


def _pose_residuals(Rcl, tcl, Rlb, tlb, o, g: _Geo, cache):
    """Residuals (B, m) of one pose for a batch of B parameter sets, each group in units of its stated sigma.

    Groups (in ``_GROUPS`` order): image hole outlines, image board outline, LiDAR plane (4 rows: the exact
    square-root of the plane's normal equations), LiDAR hole edges, LiDAR board outline.
    """
    Rcb = Rcl @ Rlb
    tcb = np.matmul(Rcl, tlb[:, :, None])[:, :, 0] + tcl
    nC = Rcb[:, :, 2]
    dC = np.sum(tcb * nC, axis=1)                   # front face: nC . Q = dC (camera frame)
    out = []
    for X, kind, sig in ((cache["X_holes"], "holes", o.image_sigma_px), (cache["X_outline"], "outline",
                                                                         cache["outline_sigma_px"])):
        if not len(X):
            out.append(np.zeros((len(Rcl), 0)))
            continue
        den = nC @ X.T
        den = np.where(np.abs(den) > 1e-12, den, 1e-12)
        lam = dC[:, None] / den
        qf = _in_plane(X, lam, tcb, Rcb)
        qk = _in_plane(X, (dC - g.t)[:, None] / den, tcb, Rcb) if g.t > 0 else None
        if kind == "holes":
            h = o.image.edge_hole
            d = _hole_distance(qf, qk, g.cB[h], g.radii[h])
        else:
            d = _side_distance(qf, qk, cache["outline_side"], g.half)
        r = d * g.f_px / np.maximum(np.abs(lam), 1e-6) / sig
        out.append(np.where(np.all(lam > 0, axis=1, keepdims=True), r, 1e3))
    # LiDAR plane: sum_i ((p_i - t_lb) . n)^2 = |U [n; -t_lb . n]|^2 with U the R factor of [P 1]
    n = Rlb[:, :, 2]
    p0n = np.sum(tlb * n, axis=1)
    v = np.column_stack([n, -p0n])
    out.append(v @ o.plane_R.T / max(o.range_sigma_m, 0.002))
    for pts, kind, sig in ((o.edge_pts, "holes", o.edge_sigma), (o.border_pts, "outline", o.border_sigma)):
        if not len(pts):
            out.append(np.zeros((len(Rcl), 0)))
            continue
        en = n @ pts.T
        en = np.where(np.abs(en) > 1e-12, en, 1e-12)
        qf = _in_plane(pts, p0n[:, None] / en, tlb, Rlb)
        qk = _in_plane(pts, (p0n - g.t)[:, None] / en, tlb, Rlb) if g.t > 0 else None
        if kind == "holes":
            d = _hole_distance(qf, qk, g.cB[o.edge_hole], g.radii[o.edge_hole])
        else:
            d = _side_distance(qf, qk, o.border_side, g.half)
        out.append(d / sig)
    return out


class _Problem:
    """The joint least-squares problem: parameters ``x = [w_CL, dt_CL, (w_k, dt_k) per pose]`` about reference
    poses; residual evaluation and a batched central-difference Jacobian (one batched evaluation per pose)."""

    H = 1e-6

    def __init__(self, obs, target, intr, T_cl0, T_lb0):
        self.obs, self.T_cl0, self.T_lb0 = obs, T_cl0, T_lb0
        self.g = _Geo(target.centres()[:, :2].copy(), target.radii().copy(), float(target.thickness),
                      np.array([target.width / 2, target.height / 2]), 0.5 * (intr.fx + intr.fy))
        self.cache = []
        for o in obs:
            oxy = getattr(o.image, "outline_xy", None)
            oxy = np.zeros((0, 2)) if oxy is None else np.asarray(oxy, float).reshape(-1, 2)
            self.cache.append({
                "X_holes": np.column_stack([o.image.edge_xy, np.ones(len(o.image.edge_xy))]),
                "X_outline": np.column_stack([oxy, np.ones(len(oxy))]),
                "outline_side": (np.zeros(0, int) if not len(oxy) else np.asarray(o.image.outline_side, int)),
                "outline_sigma_px": float(max(np.nan_to_num(getattr(o.image, "outline_sigma_px", None) or 0.0),
                                              0.1))})
        self.scales = np.ones(len(_GROUPS))
        self.sizes = [[a.shape[1] for a in self._pose(np.zeros((1, 12)), k)] for k in range(len(obs))]
        # row weights: points that share one quantisation error weigh together as one
        self.weights = []
        for o, sz in zip(obs, self.sizes):
            w = [np.ones(n) for n in sz]
            for g, shared in (("edges", o.edge_shared), ("border", o.border_shared)):
                if shared is not None and len(shared):
                    w[_GROUPS.index(g)] = 1.0 / np.sqrt(np.asarray(shared, float))
            self.weights.append(w)
        self.n = 6 + 6 * len(obs)

    def _pose(self, xk, k):
        """Group residuals of pose k for parameter rows ``xk`` (B, 12) = (extrinsic 6, pose k 6)."""
        Rcl = _rotations(xk[:, :3]) @ self.T_cl0[:3, :3]
        tcl = self.T_cl0[:3, 3] + xk[:, 3:6]
        Rlb = _rotations(xk[:, 6:9]) @ self.T_lb0[k][:3, :3]
        tlb = self.T_lb0[k][:3, 3] + xk[:, 9:12]
        return _pose_residuals(Rcl, tcl, Rlb, tlb, self.obs[k], self.g, self.cache[k])

    def _xk(self, x, k):
        return np.concatenate([x[:6], x[6 + 6 * k:12 + 6 * k]])

    def pose_rows(self, xk, k):
        """Weighted, scaled residual rows (B, m_k) of pose k for parameter rows ``xk`` (B, 12)."""
        return np.concatenate([a * w / s for a, w, s in zip(self._pose(xk, k), self.weights[k], self.scales)],
                              axis=1)

    def pose_mask(self, k):
        """True for the rows of pose k under the robust loss (all but the plane's 4 square-root rows)."""
        return np.concatenate([np.full(n_g, g != "plane") for g, n_g in zip(_GROUPS, self.sizes[k])])

    def residuals(self, x):
        return np.concatenate([self.pose_rows(self._xk(x, k)[None], k)[0] for k in range(len(self.obs))])

    def parts(self, x):
        """Per pose, the group residuals (stated-sigma units, unscaled) at ``x``."""
        return [[a[0] for a in self._pose(self._xk(x, k)[None], k)] for k in range(len(self.obs))]

    def jacobian(self, x):
        """Sparse (CSR) Jacobian: each pose's rows depend on the extrinsic and on that pose only."""
        from scipy.sparse import csr_matrix

        vals, cols, m0 = [], [], 0
        E = np.eye(12) * self.H
        for k in range(len(self.obs)):
            xk = self._xk(x, k)
            f = self.pose_rows(np.vstack([xk + E, xk - E]), k)
            vals.append(((f[:12] - f[12:]) / (2 * self.H)).T)
            cols.append(np.broadcast_to(np.r_[np.arange(6), 6 + 6 * k + np.arange(6)], vals[-1].shape))
            m0 += f.shape[1]
        v, c = np.vstack(vals), np.vstack(cols)
        return csr_matrix((v.ravel(), c.ravel(), np.arange(0, v.size + 1, 12)), shape=(m0, self.n))

    def robust_mask(self):
        """True for the rows under the robust loss, all poses."""
        return np.concatenate([self.pose_mask(k) for k in range(len(self.obs))])

    def transforms(self, x):
        R = _rotations(x.reshape(-1, 3)[0::2])                 # rotation vectors: x[0:3], x[6:9], x[12:15], ...
        T_cl = make_transform(R[0] @ self.T_cl0[:3, :3], self.T_cl0[:3, 3] + x[3:6])
        T_lb = [make_transform(R[k + 1] @ T0[:3, :3], T0[:3, 3] + x[9 + 6 * k:12 + 6 * k])
                for k, T0 in enumerate(self.T_lb0)]
        return T_cl, T_lb


def _mixed_loss(mask, kind):
    """A loss for ``least_squares`` that is robust (``kind``) on ``mask`` rows and linear on the others."""
    def loss(z):
        rho = np.empty((3, z.size))
        rho[0], rho[1], rho[2] = z, 1.0, 0.0
        zm = z[mask]
        if kind == "soft_l1":
            t = 1 + zm
            rho[0, mask], rho[1, mask], rho[2, mask] = 2 * (t ** 0.5 - 1), t ** -0.5, -0.5 * t ** -1.5
        elif kind == "cauchy":
            rho[0, mask], rho[1, mask], rho[2, mask] = np.log1p(zm), 1 / (1 + zm), -1 / (1 + zm) ** 2
        elif kind == "huber":
            big = zm > 1
            rho[0, mask] = np.where(big, 2 * np.sqrt(zm) - 1, zm)
            rho[1, mask] = np.where(big, 1 / np.sqrt(np.maximum(zm, 1e-300)), 1.0)
            rho[2, mask] = np.where(big, -0.5 / np.maximum(zm, 1e-300) ** 1.5, 0.0)
        elif kind != "linear":
            raise FusionError(f"loss must be one of 'soft_l1', 'cauchy', 'huber', 'linear', got {kind!r}")
        return rho
    return loss


def _correlation_factor(r) -> float:
    """sqrt((1 + rho) / (1 - rho)) for the lag-1 autocorrelation rho of residuals in measurement order.

    Neighbouring outline points share pixel-grid and blur errors and neighbouring edge points share azimuth
    steps, so n correlated residuals carry the information of about n (1 - rho) / (1 + rho) independent ones
    (AR(1)); inflating the group's sigma by this factor keeps the covariance honest. rho is clipped to
    [0, 0.9] (a factor of 1 to 4.4)."""
    r = np.asarray(r, float)
    if r.size < 8:
        return 1.0
    r = r - np.median(r)
    den = float(np.sum(r * r))
    rho = float(np.sum(r[1:] * r[:-1]) / den) if den > 0 else 0.0
    rho = min(max(rho, 0.0), 0.9)
    return float(np.sqrt((1 + rho) / (1 - rho)))


def joint_estimate(obs: list, target: CircleTarget, intr: CameraIntrinsics, *, T_init=None,
                   T_lidar_target_init=None, loss: str = "soft_l1", f_scale: float = 3.0,
                   sigma_scales: dict | None = None) -> JointResult:
    """Joint weighted least squares over all correspondences of all poses (beyond the thesis).

    The board plane enters through the exact square root of its normal equations (4 rows per pose, the same
    sum of squares as one row per return), so the problem size does not grow with the number of returns; the
    robust loss acts on the image, edge and outline rows (the plane's returns are RANSAC inliers).

    Parameters
    ----------
    obs : list of PoseObservation
        One per board pose (same extrinsic).
    target : CircleTarget
        The board.
    intr : CameraIntrinsics
        The camera.
    T_init : (4, 4) array_like, optional
        Initial extrinsic; default: Eq. (F.11) from the first pose's PnP and SVD poses.
    T_lidar_target_init : list of (4, 4) array_like, optional
        Initial board poses in {L}, one per pose; default: each pose's SVD rigid fit (Eqs. F.6-F.10).
    loss : {"soft_l1", "cauchy", "huber", "linear"}
        Robust loss of ``scipy.optimize.least_squares``.
    f_scale : float
        Soft margin of the loss in units of sigma.
    sigma_scales : dict, optional
        Variance components (group -> factor on its stated sigma) to use as given, e.g. those of a previous
        fit (``JointResult.extra["sigma_scales"]``); default: estimated from the residuals of a first solve.

    Returns
    -------
    JointResult
    """
    from scipy.optimize import least_squares

    if not obs:
        raise FusionError("obs is empty: need at least one pose")
    if not (np.isfinite(f_scale) and f_scale > 0):
        raise FusionError(f"f_scale must be a positive number of sigmas, got {f_scale!r}")
    T0 = np.asarray(compose(obs[0].image.T_cam_target, obs[0].T_lidar_target0) if T_init is None else T_init,
                    float)
    T_lb0 = [o.T_lidar_target0 for o in obs] if T_lidar_target_init is None else \
        [np.asarray(T, float) for T in T_lidar_target_init]
    if len(T_lb0) != len(obs):
        raise FusionError(f"T_lidar_target_init must hold one pose per observation ({len(obs)}), got {len(T_lb0)}")
    pb = _Problem(obs, target, intr, T0, T_lb0)
    lossf = _mixed_loss(pb.robust_mask(), loss)
    kw = dict(jac=lambda x: pb.jacobian(x), loss=lossf, f_scale=f_scale, method="trf", x_scale="jac",
              tr_solver="lsmr", max_nfev=100)
    x0 = np.zeros(pb.n)
    if sigma_scales is not None:
        if set(sigma_scales) != set(_GROUPS) or not all(np.isfinite(v) and v > 0 for v in sigma_scales.values()):
            raise FusionError(f"sigma_scales must map each of {_GROUPS} to a positive factor, got {sigma_scales!r}")
        scales = [float(sigma_scales[g]) for g in _GROUPS]
    else:
        # variance components: each group's stated sigma rescaled by the robust RMS (MAD) of its normalised
        # residuals at a first solution, clipped to [0.33, 3]; then solved again, so the covariance rests on the
        # scatter the data show and not only on the noise model (the plane's from the per-return distances)
        # (the scatter needs only an approximate first solution: looser tolerances)
        x0 = least_squares(pb.residuals, x0, **{**kw, "ftol": 1e-6, "xtol": 1e-6}).x
        T_cl, T_lb = pb.transforms(x0)
        pr = pb.parts(x0)
        scales = []
        for gi, g in enumerate(_GROUPS):
            if g == "plane":
                rg = np.concatenate([((o.board_pts - T[:3, 3]) @ T[:3, 2]) / max(o.range_sigma_m, 0.002)
                                     for o, T in zip(obs, T_lb)])
            else:
                rg = np.concatenate([p[gi] for p in pr])
            s_g = 1.4826 * np.median(np.abs(rg)) if rg.size >= 8 else 1.0
            scales.append(float(np.clip(s_g, 0.33, 3.0)) * _correlation_factor(rg))
    pb.scales = np.array(scales)
    sol = least_squares(pb.residuals, x0, **kw)
    r = sol.fun
    J = sol.jac.toarray() if hasattr(sol.jac, "toarray") else np.asarray(sol.jac)
    n_plane = sum(len(o.board_pts) for o in obs)
    m = r.size - 4 * len(obs) + n_plane                   # residual count: one per plane return
    p = J.shape[1]
    chi2 = float(np.sum(r ** 2) / max(m - p, 1))
    try:
        cov = np.linalg.inv(J.T @ J) * max(chi2, 1.0)
    except np.linalg.LinAlgError:
        cov = np.full((p, p), np.inf)
    T_cl, T_lb = pb.transforms(sol.x)
    parts = pb.parts(sol.x)
    c6 = cov[:6, :6]
    gi = {g: i for i, g in enumerate(_GROUPS)}
    return JointResult(T_cl, T_lb, c6, float(np.sqrt(np.trace(c6[3:, 3:]))),
                       float(np.degrees(np.sqrt(np.trace(c6[:3, :3])))), chi2,
                       [float(np.sqrt(np.mean((pi[gi["image"]] * o.image_sigma_px) ** 2))) for pi, o in
                        zip(parts, obs)],
                       [float(np.sqrt(np.mean(((o.board_pts - T[:3, 3]) @ T[:3, 2]) ** 2)))
                        for o, T in zip(obs, T_lb)],
                       [float(np.sqrt(np.mean((pi[gi["edges"]] * o.edge_sigma) ** 2))) if len(o.edge_sigma)
                        else float("nan") for pi, o in zip(parts, obs)], m,
                       {"sigma_scales": dict(zip(_GROUPS, scales)), "nfev": int(sol.nfev),
                        "cost": float(sol.cost), "x": sol.x.copy()})
