"""Figures of the real data (beyond the thesis): Fig. F.9 on the real road pair and the boards of a factory scan."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

import flexlib as fl

from ._validate import FusionError
from .fuse import colorize
from .plots import save_panels
from .real_data import FACTORY_BOARD, FACTORY_HOLES, SENSORSCALIB_DATASET, RoadPair, _scan_key, road_pair
from .real_study import _factory_results

__all__ = ["figure_road_pair", "figure_factory"]


def figure_road_pair(pair: RoadPair | None = None, *, save: bool = True):
    """Fig. F.9 on real data: (a) the LiDAR cloud coloured from the image, (b) the cloud on the image by range.

    The fusion of Sec. F.3 (:func:`flexlib.fusion.colorize`) with the extrinsic that comes with the data (upstream's
    initial values for its manual tool; :mod:`flexlib.fusion.real_road` scores it beside the manual result).
    Saved (``save``) as ``figures/F/fig_F.9a_real.png`` and ``fig_F.9b_real.png`` by
    :func:`flexlib.fusion.save_panels`.

    Parameters
    ----------
    pair : RoadPair, optional
        The data (default :func:`road_pair`).
    save : bool
        Write the two panels.

    Returns
    -------
    (matplotlib.figure.Figure, list of pathlib.Path)
    """
    pair = road_pair() if pair is None else pair
    if not isinstance(pair, RoadPair):
        raise FusionError(f"pair must be a RoadPair, got {type(pair).__name__}")
    fused = colorize(pair.points, pair.image, pair.intrinsics, pair.T_cam_lidar)
    P = pair.points[fused.index]
    rng = np.linalg.norm(P, axis=1)
    fig = plt.figure(figsize=(15, 5.6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    near = rng < 60.0
    ax.scatter(P[near, 0], P[near, 1], P[near, 2], c=fused.rgb[near], s=0.6,
               label="LiDAR returns, colour from the image")
    ax.set(xlabel="x_L (m)", ylabel="y_L (m)", zlabel="z_L (m)",
           title="Fig. F.9a (real data)  Coloured point cloud (returns within 60 m)")
    ax.view_init(elev=22, azim=-165)
    ax.set_box_aspect((np.ptp(P[near, 0]), np.ptp(P[near, 1]), 3 * max(np.ptp(P[near, 2]), 1e-3)))
    ax.legend(loc="upper left", markerscale=8)
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.imshow(pair.image[:, :, ::-1])
    sc = ax2.scatter(*fused.uv.T, c=rng, s=1.0, cmap="turbo", vmin=0, vmax=np.percentile(rng, 95),
                     label="LiDAR returns (colour = range)")
    fig.colorbar(sc, ax=ax2, fraction=0.03, pad=0.01, label="range (m)")
    ax2.set(title="Fig. F.9b (real data)  Cloud projected on the image", xlabel="u (px)", ylabel="v (px)",
            xlim=(0, pair.intrinsics.width), ylim=(pair.intrinsics.height, 0))
    ax2.grid(False)
    ax2.legend(loc="lower right", markerscale=8)
    fig.tight_layout()
    paths = save_panels(fig, [ax, ax2], ["F.9a_real", "F.9b_real"]) if save else []
    return fig, paths


def figure_factory(scan_id: str = "15", dataset=SENSORSCALIB_DATASET, *, save: bool = True):
    """The LiDAR side of Sec. F.2.2 on a real factory scan: boards, hole circles, and what came back at the rims.

    (a) the scan's front view coloured by range, with the board-plane inliers and the fitted circles of every
    board found (Figs. F.7a-c on real returns); (b) the returns through one board in its frame {B}, coloured
    by :func:`board_returns` kind, with the nominal holes and the fitted circles. Saved (``save``) as
    ``figures/F/fig_F.real_factory.png``.

    Parameters
    ----------
    scan_id : str
        Factory scan number (``"01"`` ... ``"20"``).
    dataset : str or flexlib.datasets.Dataset
        The dataset (default ``"F_sensorscalib"``).
    save : bool
        Write the figure.

    Returns
    -------
    (matplotlib.figure.Figure, pathlib.Path or None)
    """
    key = _scan_key(scan_id)
    _, res = _factory_results(dataset, [key])
    if not res:
        raise FusionError(f"scan_id {key!r}: no board found in that scan; try another scan")
    scan = res[0][2]
    P = scan.xyz
    rng = np.linalg.norm(P, axis=1)
    fig, axs = plt.subplots(1, 2, figsize=(15, 7.0), gridspec_kw={"width_ratios": [1.2, 1]})
    ax = axs[0]
    sc = ax.scatter(P[:, 1], P[:, 2], c=rng, s=1.2, cmap="turbo", vmin=3, vmax=15, label="returns (colour = range)")
    fig.colorbar(sc, ax=ax, fraction=0.03, pad=0.01, label="range (m)")
    t = np.linspace(0, 2 * np.pi, 120)
    for k, name, _, b, _ in res:
        pts = P[b.plane_index]
        ax.scatter(pts[:, 1], pts[:, 2], s=1.2, c="0.35", label=f"board plane inliers ({name}, {b.range_m:.1f} m)")
        for j, c in enumerate(b.circles.centres_uv):
            ring = b.circles.plane.from_plane(np.column_stack([c[0] + FACTORY_BOARD.max_radius * np.cos(t),
                                                               c[1] + FACTORY_BOARD.max_radius * np.sin(t)]))
            first = j == 0 and name == res[0][1]
            ax.plot(ring[:, 1], ring[:, 2], "m-", lw=1.4, label="fitted hole circles (r = 0.12 m)" if first else None)
    ax.set(xlabel="y_L (m)  (left of the LiDAR to the left)", ylabel="z_L (m)", aspect="equal", xlim=(-0.5, -3.6),
           ylim=(-1.7, 0.9), title=f"Real factory scan {key}: boards found by the Sec. F.2.2 pipeline")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, markerscale=6, ncol=2)
    # panel b: the board with mixed returns if there is one (the right board, background 0.4 m behind)
    pick = sorted(res, key=lambda r: r[1] != "right")[0]
    _, name, _, b, ret = pick
    ax = axs[1]
    styles = {"plane": ("0.6", 3, "on the board plane"), "background": ("C0", 6, "background (through holes / beside)"),
              "mixed": ("C3", 22, "mixed: between board and background"), "front": ("C2", 6, "in front of the board"),
              "near": ("C1", 8, "1-2 thresholds behind (noise tail)")}
    for kind, (col, size, label) in styles.items():
        m = ret.kind == kind
        if m.any():
            ax.scatter(ret.x_b_m[m], ret.y_b_m[m], s=size, c=col, label=f"{label} ({int(m.sum())})")
    for j, (hx, hy) in enumerate(FACTORY_HOLES):
        ax.plot(hx + FACTORY_BOARD.max_radius * np.cos(t), hy + FACTORY_BOARD.max_radius * np.sin(t), "k--", lw=1,
                label="nominal holes" if j == 0 else None)
    T = b.T_lidar_board
    for j, c in enumerate(b.circles.centres_uv):
        cb = (b.circles.plane.from_plane(np.asarray(c)[None]) - T[:3, 3]) @ T[:3, :3]
        ax.plot(cb[0, 0] + FACTORY_BOARD.max_radius * np.cos(t), cb[0, 1] + FACTORY_BOARD.max_radius * np.sin(t),
                "m-", lw=1.2, label="fitted circles" if j == 0 else None)
    W, H = FACTORY_BOARD.width / 2, FACTORY_BOARD.height / 2
    ax.plot([-W, W, W, -W, -W], [-H, -H, H, H, -H], "k-", lw=0.8, label="nominal outline 1.2 x 1.2 m")
    ax.set(xlabel="x_B (m)", ylabel="y_B (m)", aspect="equal", xlim=(-0.8, 0.8), ylim=(-0.8, 0.8),
           title=f"{name} board ({b.range_m:.1f} m): returns along each ray, by kind")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, markerscale=1.5, ncol=2)
    fig.tight_layout()
    path = fl.savefig(fig, "F.real_factory") if save else None
    return fig, path
