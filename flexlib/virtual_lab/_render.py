"""Camera sensor model of the Paper-B virtual lab: renders grey-level frames of a wall checkerboard.

Image formation, per frame (all in float, then 8-bit):

1. geometry: per camera pose the wall texture is mapped into an ideal pinhole image through the plane
   homography ``K [r1 r2 t]`` (``cv2.warpPerspective``), then the lens distortion is applied with a fixed
   ``cv2.remap`` whose map (distorted pixel -> ideal pixel) is computed once with ``cv2.undistortPoints``;
2. motion blur: the exposure is integrated by averaging ``n_sub`` poses spread over the exposure time;
3. optics: vignetting (``1 - v r^2``) and a Gaussian point-spread function;
4. sensor: software 4x4 binning of the native pixels (area average), shot noise (full well ~11 ke-) and read
   noise, 8-bit quantisation; then JPEG or PNG encoding by the caller.

Generator-only code: analysis never imports it.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["CameraModel", "BoardModel", "Renderer", "rot_z"]


def rot_z(angle: float) -> np.ndarray:
    """Rotation matrix about z by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class CameraModel:
    """Basler acA2040-180kc class camera with a 12.5 mm 1-inch C-mount lens, as recorded.

    ``roi`` = (x0, y0, width, height) in *binned* pixels; the stored frames are that window of the binned image.
    """

    model: str = "Basler ace acA2040-180kc (CMOSIS CMV4000, global shutter) class, grey-level output"
    lens: str = "12.5 mm f/1.4 1-inch C-mount lens (Kowa LM12HC class), focus ~1.2 m"
    native_size: tuple = (2048, 2048)
    pixel_size_m: float = 5.5e-6
    focal_length_m: float = 12.5e-3
    principal_offset_px: tuple = (3.2, -2.1)     # native pixels, a typical decentring
    dist_coeffs: tuple = (-0.085, 0.045, 0.0, 0.0, 0.0)   # k1, k2, p1, p2, k3 (normalised coordinates)
    binning: int = 4
    roi: tuple = (0, 0, 512, 512)
    fps_native: float = 180.0
    decimation: int = 3
    exposure_s: float = 2.0e-3
    full_well_e: float = 11000.0
    read_noise_e: float = 13.0
    vignetting: float = 0.12
    psf_sigma_px: float = 0.55                    # stored (binned) pixels

    @property
    def fps(self) -> float:
        """Frame rate of the stored frames."""
        return self.fps_native / self.decimation

    @property
    def image_size(self) -> tuple:
        """(width, height) of the stored frames."""
        return (int(self.roi[2]), int(self.roi[3]))

    def camera_matrix_native(self) -> np.ndarray:
        f = self.focal_length_m / self.pixel_size_m
        cx = (self.native_size[0] - 1) / 2 + self.principal_offset_px[0]
        cy = (self.native_size[1] - 1) / 2 + self.principal_offset_px[1]
        return np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])

    def camera_matrix(self, supersample: int = 1) -> np.ndarray:
        """Intrinsics of the stored (binned, cropped) frames; ``supersample`` > 1 for the render grid."""
        Kn = self.camera_matrix_native()
        b = self.binning
        f = Kn[0, 0] / b
        cx = (Kn[0, 2] + 0.5) / b - 0.5 - self.roi[0]
        cy = (Kn[1, 2] + 0.5) / b - 0.5 - self.roi[1]
        s = supersample
        return np.array([[f * s, 0, (cx + 0.5) * s - 0.5], [0, f * s, (cy + 0.5) * s - 0.5], [0, 0, 1.0]])

    def with_roi(self, roi) -> "CameraModel":
        from dataclasses import replace

        return replace(self, roi=tuple(int(v) for v in roi))


@dataclass(frozen=True)
class BoardModel:
    """A checkerboard of ``squares`` = (rows, cols) squares of ``square_m`` on the wall, with a white margin.

    Board frame: origin at the first inner corner, x along the columns, y along the rows, z into the wall;
    the OpenCV object points are ``(i s, j s, 0)``. ``R_wb``, ``t_wb``: board pose in the world frame.
    """

    squares: tuple = (7, 9)
    square_m: float = 0.06
    margin_m: float = 0.03
    R_wb: tuple = ((-1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0))
    t_wb: tuple = (0.21, 0.13, 1.2)
    black: float = 0.07
    white: float = 0.86
    wall: float = 0.52

    @property
    def pattern_size(self) -> tuple:
        """(inner corners per row, inner corners per column) = (cols - 1, rows - 1), OpenCV order."""
        return (self.squares[1] - 1, self.squares[0] - 1)

    def object_points(self) -> np.ndarray:
        nx, ny = self.pattern_size
        g = np.mgrid[0:nx, 0:ny].T.reshape(-1, 2) * self.square_m
        return np.hstack([g, np.zeros((g.shape[0], 1))])

    def corners_world(self) -> np.ndarray:
        return self.object_points() @ np.asarray(self.R_wb).T + np.asarray(self.t_wb)


class Renderer:
    """Renders stored frames of :class:`BoardModel` seen by :class:`CameraModel` from given camera poses."""

    def __init__(self, camera: CameraModel, board: BoardModel, rng: np.random.Generator, supersample: int = 2,
                 n_sub: int = 4, texel_m: float = 0.5e-3, apron_m: float = 0.35):
        self.camera, self.board, self.rng = camera, board, rng
        self.ss, self.n_sub, self.texel = int(supersample), int(n_sub), float(texel_m)
        w, h = camera.image_size
        W, H = w * self.ss, h * self.ss
        # fixed distortion map: for every render-grid pixel (distorted image) its location in an ideal pinhole
        # canvas with the same K (padded so the barrel-distorted field of view fits)
        u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
        pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
        Kss = camera.camera_matrix(self.ss)
        D = np.asarray(camera.dist_coeffs, dtype=np.float64)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 60, 1e-14)
        und = cv2.undistortPoints(pts, Kss, D, None, None, None, crit).reshape(H, W, 2)
        ui = und[..., 0] * Kss[0, 0] + Kss[0, 2]
        vi = und[..., 1] * Kss[1, 1] + Kss[1, 2]
        self._pad = (int(np.ceil(max(0.0, -ui.min()))) + 2, int(np.ceil(max(0.0, -vi.min()))) + 2)
        self._canvas = (int(np.ceil(ui.max())) + self._pad[0] + 3, int(np.ceil(vi.max())) + self._pad[1] + 3)
        self._mapx = (ui + self._pad[0]).astype(np.float32)
        self._mapy = (vi + self._pad[1]).astype(np.float32)
        self._Kss = Kss
        r2 = (((u - Kss[0, 2]) / Kss[0, 0]) ** 2 + ((v - Kss[1, 2]) / Kss[1, 1]) ** 2)
        self._gain = (1.0 - camera.vignetting * r2 / max(r2.max(), 1e-12)).astype(np.float32)
        # texture of board + margin + wall apron (board frame, metres)
        s, (rows, cols) = board.square_m, board.squares
        m = board.margin_m
        self.x0 = -s - m - apron_m
        self.y0 = -s - m - apron_m
        x1 = (cols - 1) * s + m + apron_m
        y1 = (rows - 1) * s + m + apron_m
        nx = int(np.ceil((x1 - self.x0) / self.texel))
        ny = int(np.ceil((y1 - self.y0) / self.texel))
        xs = self.x0 + (np.arange(nx) + 0.5) * self.texel
        ys = self.y0 + (np.arange(ny) + 0.5) * self.texel
        X, Y = np.meshgrid(xs, ys)
        tex = np.full((ny, nx), board.wall, dtype=np.float32)
        # faint wall texture (plaster): smooth noise, +-2 %
        blot = cv2.GaussianBlur(rng.normal(0, 1, (ny // 20 + 1, nx // 20 + 1)).astype(np.float32), (0, 0), 1.5)
        tex += 0.02 * cv2.resize(blot, (nx, ny), interpolation=cv2.INTER_CUBIC) / max(float(np.abs(blot).max()), 1e-6)
        inb = (X > -s - m) & (X < (cols - 1) * s + m) & (Y > -s - m) & (Y < (rows - 1) * s + m)
        tex[inb] = board.white
        i = np.floor(X / s).astype(int) + 1  # column index of the square, 0..cols-1
        j = np.floor(Y / s).astype(int) + 1
        sq = (X > -s) & (X < (cols - 1) * s) & (Y > -s) & (Y < (rows - 1) * s)
        black = sq & ((i + j) % 2 == 0)     # corner squares black (odd x odd board)
        tex[black] = board.black
        # the printed board seen at ~1 mm sampling: pre-filter the texture to avoid aliasing
        self._tex = cv2.GaussianBlur(tex, (0, 0), 0.6)

    def _sample(self, R_wc: np.ndarray, c_w: np.ndarray) -> np.ndarray:
        """Ideal pinhole image of the wall (``cv2.warpPerspective`` of the texture), then lens distortion
        (fixed ``cv2.remap``)."""
        R_cw = R_wc.T
        R_wb = np.asarray(self.board.R_wb, dtype=float)
        t_wb = np.asarray(self.board.t_wb, dtype=float)
        Rcb = R_cw @ R_wb
        t = R_cw @ (t_wb - c_w)
        H_bn = np.column_stack([Rcb[:, 0], Rcb[:, 1], t])        # board (x, y, 1) -> normalised ray
        A = np.array([[self.texel, 0, self.x0 + 0.5 * self.texel], [0, self.texel, self.y0 + 0.5 * self.texel],
                      [0, 0, 1.0]])                              # texel index -> board metres
        T = np.array([[1.0, 0, self._pad[0]], [0, 1.0, self._pad[1]], [0, 0, 1.0]])
        Hm = T @ self._Kss @ H_bn @ A
        ideal = cv2.warpPerspective(self._tex, Hm, self._canvas, flags=cv2.INTER_LINEAR,
                                    borderMode=cv2.BORDER_CONSTANT, borderValue=float(self.board.wall))
        return cv2.remap(ideal, self._mapx, self._mapy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    def render(self, poses: list[tuple[np.ndarray, np.ndarray]], incomplete_from_row: int | None = None) -> np.ndarray:
        """One stored 8-bit frame; ``poses`` = [(R_wc, c_w), ...] spread over the exposure (motion blur).

        ``incomplete_from_row``: simulate a frame whose transfer was cut off (rows from there on are black),
        as a USB3 camera delivers when packets are lost.
        """
        acc = None
        for R_wc, c_w in poses:
            img = self._sample(np.asarray(R_wc, float), np.asarray(c_w, float))
            acc = img if acc is None else acc + img
        img = acc / len(poses) * self._gain
        img = cv2.GaussianBlur(img, (0, 0), self.camera.psf_sigma_px * self.ss)
        w, h = self.camera.image_size
        img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
        # sensor: electrons per native pixel, binned average of b^2 native pixels
        b2 = self.camera.binning**2
        e = np.clip(img, 0, None) * self.camera.full_well_e
        sigma = np.sqrt(e + self.camera.read_noise_e**2) / np.sqrt(b2)
        e = e + self.rng.normal(0.0, 1.0, e.shape) * sigma
        out = np.clip(np.round(e / self.camera.full_well_e * 255.0), 0, 255).astype(np.uint8)
        if incomplete_from_row is not None:
            out[int(incomplete_from_row):, :] = 0
        return out
