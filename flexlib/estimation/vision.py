"""Camera-based tip tracking of Paper B (Sec. B.3.2): checkerboard -> camera pose -> camera-centre track.

The thesis mounts a calibrated camera at the beam tip and determines "the position of the checkerboard with
respect to the camera using OpenCV" (Sec. B.3.2). This module is that pipeline, with OpenCV doing the work:

1. ``cv2.findChessboardCorners`` (or ``cv2.findChessboardCornersSB``) finds the inner corners of the board;
2. ``cv2.cornerSubPix`` refines them to sub-pixel accuracy;
3. ``cv2.solvePnP`` (planar IPPE, then Levenberg–Marquardt refinement) with the recorded intrinsics gives the
   board pose in the camera frame, ``X_c = R_cb X_b + t_cb``;
4. the camera centre in the board frame is ``c_b = -R_cb^T t_cb`` and in the world frame
   ``c_w = R_wb c_b + t_wb`` with the surveyed board pose ``(R_wb, t_wb)``.

A frame in which the board is not found (or the pose is implausible) is skipped and counted; if too few frames
remain a :class:`TrackingError` names the dataset and the counts.

A 7 x 9 board has 6 x 8 inner corners and is symmetric under a half turn, so OpenCV may return the corners in
either of two orders; :func:`detect_board` fixes the order so that the first corner is the one nearest the
image's top-left, which is unambiguous for camera roll below 45 degrees.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = [
    "TrackingError",
    "BoardSpec",
    "board_object_points",
    "detect_board",
    "board_pose",
    "camera_centre_world",
    "Track",
    "track_frames",
    "track_dataset",
]


class TrackingError(RuntimeError):
    """Too few usable frames, or inconsistent inputs, when extracting a camera track."""


@dataclass(frozen=True)
class BoardSpec:
    """Checkerboard geometry and pose: ``pattern_size`` = (inner corners per row, per column), square size (m),
    pose in the world frame ``X_w = R_wb X_b + t_wb``. The checkerboard of Sec. B.3.2.

    Parameters
    ----------
    pattern_size : tuple of 2 int
        Inner corners per row and per column (each >= 2).
    square_m : float
        Square size, m (> 0).
    R_wb : ndarray
        Board-to-world rotation (3, 3).
    t_wb : ndarray
        Board origin in the world frame (3,), m.
    """

    pattern_size: tuple
    square_m: float
    R_wb: np.ndarray = field(default_factory=lambda: np.eye(3))
    t_wb: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        ps = tuple(int(v) for v in self.pattern_size)
        if len(ps) != 2 or min(ps) < 2:
            raise ValueError(f"pattern_size must be two integers >= 2 (inner corners), got {self.pattern_size!r}")
        if not np.isfinite(self.square_m) or self.square_m <= 0:
            raise ValueError(f"square_m must be > 0, got {self.square_m!r}")
        R = np.asarray(self.R_wb, dtype=float)
        if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise ValueError("R_wb must be a 3x3 rotation matrix")
        if np.asarray(self.t_wb, dtype=float).shape != (3,):
            raise ValueError("t_wb must have 3 components (m)")

    @classmethod
    def from_metadata(cls, board: dict) -> "BoardSpec":
        """From a dataset's ``metadata['board']`` (keys ``pattern_size``, ``square_m``, ``pose_in_world``). Beyond the thesis (the board of Sec. B.3.2 as stored by the virtual lab).

        Parameters
        ----------
        board : dict
            ``metadata['board']`` of a Paper B camera dataset.
        """
        pose = board["pose_in_world"]
        return cls(tuple(board["pattern_size"]), float(board["square_m"]), np.asarray(pose["R"], dtype=float),
                   np.asarray(pose["t_m"], dtype=float))


def board_object_points(pattern_size, square_m: float) -> np.ndarray:
    """Inner-corner coordinates ``(i s, j s, 0)`` of the 7x9 board of Sec. B.3.2, row by row (OpenCV order).

    Parameters
    ----------
    pattern_size : (int, int)
        Inner corners per row and per column, e.g. (8, 6) for a 7 x 9-square board.
    square_m : float
        Square size in m (> 0).

    Returns
    -------
    ndarray, shape (nx * ny, 3), float32
    """
    nx, ny = (int(v) for v in pattern_size)
    if nx < 2 or ny < 2:
        raise ValueError(f"pattern_size must be >= (2, 2), got {pattern_size!r}")
    if not square_m > 0:
        raise ValueError(f"square_m must be > 0, got {square_m!r}")
    g = np.mgrid[0:nx, 0:ny].T.reshape(-1, 2) * float(square_m)
    return np.hstack([g, np.zeros((g.shape[0], 1))]).astype(np.float32)


def detect_board(image: np.ndarray, pattern_size, method: str = "classic", refine: bool = True,
                 win: int = 5) -> np.ndarray | None:
    """Inner corners of the checkerboard (Sec. B.3.2) in a grey image, or ``None`` if the board is not found.

    ``method='classic'``: ``cv2.findChessboardCorners`` followed by ``cv2.cornerSubPix`` (``refine``);
    ``method='sb'``: ``cv2.findChessboardCornersSB`` (sub-pixel by construction). The order is made
    canonical (first corner nearest the image top-left), see the module docstring.

    Parameters
    ----------
    image : ndarray
        8-bit grey (or BGR, converted) image.
    pattern_size : (int, int)
        Inner corners per row and per column.
    method : {'classic', 'sb'}
    refine : bool
        Apply ``cornerSubPix`` (classic method only).
    win : int
        Half window of ``cornerSubPix`` in pixels (>= 2).

    Returns
    -------
    ndarray of shape (N, 2), float32, or None
    """
    if image is None or not isinstance(image, np.ndarray) or image.ndim not in (2, 3) or image.size == 0:
        raise ValueError("image must be a non-empty 2-D (grey) or 3-D (colour) array")
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if grey.dtype != np.uint8:
        raise ValueError(f"image must be 8-bit, got {grey.dtype}")
    ps = tuple(int(v) for v in pattern_size)
    if method == "classic":
        flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
        ok, corners = cv2.findChessboardCorners(grey, ps, flags=flags)
        if not ok:
            return None
        if refine:
            if win < 2:
                raise ValueError(f"win must be >= 2 pixels, got {win}")
            crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 40, 1e-3)
            corners = cv2.cornerSubPix(grey, corners, (win, win), (-1, -1), crit)
    elif method == "sb":
        ok, corners = cv2.findChessboardCornersSB(grey, ps, flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
        if not ok:
            return None
    else:
        raise ValueError(f"method must be 'classic' or 'sb', got {method!r}")
    c = corners.reshape(-1, 2).astype(np.float32)
    # half-turn ambiguity of a board with an odd number of squares both ways: first corner nearest top-left
    if c[0].sum() > c[-1].sum():
        c = c[::-1].copy()
    return c


def board_pose(corners: np.ndarray, object_points: np.ndarray, camera_matrix: np.ndarray,
               dist_coeffs) -> tuple[np.ndarray, np.ndarray, float]:
    """Board pose in the camera frame (Sec. B.3.2) from detected corners: ``cv2.solvePnP`` (IPPE) + LM.

    Parameters
    ----------
    corners : ndarray
        Detected inner corners (n, 2), px.
    object_points : ndarray
        The same corners in the board frame (n, 3), m.
    camera_matrix : ndarray
        3 x 3 intrinsic matrix K.
    dist_coeffs : array_like
        OpenCV distortion coefficients.

    Returns
    -------
    R_cb : ndarray (3, 3)
    t_cb : ndarray (3,)
        ``X_c = R_cb X_b + t_cb`` (m).
    rms_px : float
        Root-mean-square reprojection error in pixels.
    """
    obj = np.asarray(object_points, dtype=np.float64).reshape(-1, 1, 3)
    img = np.asarray(corners, dtype=np.float64).reshape(-1, 1, 2)
    if obj.shape[0] != img.shape[0]:
        raise ValueError(f"{img.shape[0]} corners but {obj.shape[0]} object points")
    K = np.asarray(camera_matrix, dtype=np.float64)
    D = np.asarray(dist_coeffs, dtype=np.float64).ravel()
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, D, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise TrackingError("solvePnP failed")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, D, rvec, tvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, D)
    rms = float(np.sqrt(np.mean(np.sum((proj - img) ** 2, axis=2))))
    R, _ = cv2.Rodrigues(rvec)
    return R, tvec.ravel(), rms


def camera_centre_world(R_cb: np.ndarray, t_cb: np.ndarray, board: BoardSpec) -> np.ndarray:
    """Camera optical centre in the world frame, ``c_w = R_wb (-R_cb^T t_cb) + t_wb`` (tip track, Fig. B.6).

    Parameters
    ----------
    R_cb : ndarray
        Board-to-camera rotation (3, 3).
    t_cb : ndarray
        Board origin in the camera frame (3,), m.
    board : BoardSpec
        Board geometry and pose in the world.
    """
    c_b = -np.asarray(R_cb).T @ np.asarray(t_cb)
    return np.asarray(board.R_wb, float) @ c_b + np.asarray(board.t_wb, float)


@dataclass
class Track:
    """Camera-centre track extracted from frames. Fig. B.6.

    ``time_s`` and ``xyz_m`` (N, 3) hold the frames where the board was found; ``frame_index`` their row in
    ``frames.csv``; ``skipped`` the indices of frames without a usable board; ``rms_px`` the reprojection
    error per used frame; ``angle_rad`` the camera rotation about the world z axis relative to the first
    used frame (the tip slope change, for a camera looking along z).

    Parameters
    ----------
    time_s : ndarray
        Times of the used frames, s.
    xyz_m : ndarray
        Camera centre per used frame (N, 3), m.
    frame_index : ndarray
        Row of each used frame in ``frames.csv``.
    skipped : list
        Indices of frames without a usable board.
    n_frames : int
        Frames read.
    rms_px : ndarray
        PnP reprojection RMS per used frame, px.
    angle_rad : ndarray
        Camera rotation about the world z axis relative to the first used frame, rad.
    seconds : float
        Processing time, s (not stored in datasets).
    """

    time_s: np.ndarray
    xyz_m: np.ndarray
    frame_index: np.ndarray
    skipped: list
    n_frames: int
    rms_px: np.ndarray
    angle_rad: np.ndarray
    seconds: float = 0.0

    @property
    def n_used(self) -> int:
        return int(self.time_s.size)

    @property
    def n_skipped(self) -> int:
        return len(self.skipped)

    def columns(self) -> dict:
        """``{'time_s', 'x_m', 'y_m', 'z_m'}``: the ``camera_track.csv`` schema. The camera track of Fig. B.6."""
        return {"time_s": self.time_s, "x_m": self.xyz_m[:, 0], "y_m": self.xyz_m[:, 1], "z_m": self.xyz_m[:, 2]}


def track_frames(frames, times, camera_matrix, dist_coeffs, board: BoardSpec, *, origin=None,
                 method: str = "classic", min_frames: int = 10, max_rms_px: float = 1.0,
                 stride: int = 1, max_frames: int | None = None, name: str = "frames") -> Track:
    """Camera-centre track from a sequence of frames (Sec. B.3.2, Figs B.6, B.8, B.9; see module docstring).

    Parameters
    ----------
    frames : sequence or callable
        Grey images, or a callable ``frames(k) -> image`` (lazy loading); ``len(times)`` frames.
    times : array_like
        Time stamp of each frame, s.
    camera_matrix, dist_coeffs : array_like
        Intrinsics of the frames as stored (OpenCV convention).
    board : BoardSpec
        Board geometry and its pose in the world frame.
    origin : array_like (3,), optional
        Subtracted from every position (e.g. the unloaded rest position of the camera centre).
    method : {'classic', 'sb'}
        Corner detector, see :func:`detect_board`.
    min_frames : int
        Fewer usable frames raise :class:`TrackingError`.
    max_rms_px : float
        Frames whose reprojection RMS exceeds this are skipped (a wrong detection).
    stride, max_frames : int
        Use every ``stride``-th frame, at most ``max_frames`` of them (fast mode).
    name : str
        Dataset name for error messages.
    """
    times = np.asarray(times, dtype=float).ravel()
    n = times.size
    if not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValueError(f"stride must be an integer >= 1, got {stride!r}")
    if max_frames is not None and (not isinstance(max_frames, (int, np.integer)) or max_frames < 1):
        raise ValueError(f"max_frames must be None or an integer >= 1, got {max_frames!r}")
    get = frames if callable(frames) else (lambda k: frames[k])
    if not callable(frames) and len(frames) != n:
        raise TrackingError(f"{name}: {len(frames)} frames but {n} time stamps")
    idx = np.arange(0, n, int(stride))
    if max_frames is not None:
        idx = idx[: int(max_frames)]
    obj = board_object_points(board.pattern_size, board.square_m)
    start = time.perf_counter()
    used, pos, rms_all, ang, skipped = [], [], [], [], []
    R_ref = None
    for k in idx:
        img = get(int(k))
        corners = detect_board(img, board.pattern_size, method=method)
        if corners is None:
            skipped.append(int(k))
            continue
        R_cb, t_cb, rms = board_pose(corners, obj, camera_matrix, dist_coeffs)
        if not np.isfinite(rms) or rms > max_rms_px or t_cb[2] <= 0:
            skipped.append(int(k))
            continue
        R_wc = np.asarray(board.R_wb, float) @ R_cb.T
        if R_ref is None:
            R_ref = R_wc
        dR = R_wc @ R_ref.T
        ang.append(float(np.arctan2(dR[1, 0], dR[0, 0])))
        used.append(int(k))
        pos.append(camera_centre_world(R_cb, t_cb, board))
        rms_all.append(rms)
    seconds = time.perf_counter() - start
    if len(used) < int(min_frames):
        raise TrackingError(f"{name}: board found in only {len(used)} of {idx.size} frames examined "
                            f"({len(skipped)} skipped); at least {min_frames} needed")
    xyz = np.array(pos)
    if origin is not None:
        xyz = xyz - np.asarray(origin, dtype=float).reshape(1, 3)
    used = np.array(used, dtype=int)
    return Track(times[used], xyz, used, skipped, int(idx.size), np.array(rms_all), np.array(ang), seconds)


def track_dataset(ds, *, stride: int = 1, max_frames: int | None = None, method: str = "classic",
                  min_frames: int = 10, max_rms_px: float = 1.0) -> Track:
    """Run :func:`track_frames` (Sec. B.3.2) on a recorded camera dataset (``fl.datasets.load('B_drop_test')``).

    Reads the intrinsics, board and world origin from ``metadata.json`` and the frame list from
    ``frames.csv``; every frame file is checksum-verified on reading.

    Parameters
    ----------
    ds : Dataset
        A recorded camera dataset (``fl.datasets.load("B_drop_test")``).
    stride : int
        Use every ``stride``-th frame (>= 1).
    max_frames : int, optional
        Stop after this many frames.
    method : str
        Corner detector: ``"classic"`` (findChessboardCorners + cornerSubPix) or ``"sb"``.
    min_frames : int
        Fewest successfully tracked frames accepted.
    max_rms_px : float
        Largest accepted PnP reprojection RMS of a frame, px (worse frames are skipped and counted).
    """
    meta = ds.meta
    try:
        cam = meta["camera"]
        K = np.asarray(cam["camera_matrix"], dtype=float)
        D = np.asarray(cam["dist_coeffs"], dtype=float)
        board = BoardSpec.from_metadata(meta["board"])
        ext = meta.get("frame_format", "png")
    except (KeyError, TypeError, ValueError) as exc:
        raise TrackingError(f"{ds.name}: metadata.json lacks camera/board entries ({exc})") from exc
    origin = meta.get("world_origin_in_board_survey_m")
    t = ds.csv("frames.csv", required=["time_s"])["time_s"]
    return track_frames(lambda k: ds.image(f"frames/frame_{k:05d}.{ext}", grey=True), t, K, D, board,
                        origin=origin, method=method, min_frames=min_frames, max_rms_px=max_rms_px,
                        stride=stride, max_frames=max_frames, name=ds.name)
