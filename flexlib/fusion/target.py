"""The calibration target of Paper F (Fig. F.3): a planar board with four circular holes.

The thesis does not print the dimensions of Fig. F.3. We use a 1.4 m x 1.0 m board with four holes of
0.24 m diameter whose centres lie on a 0.5 m x 0.4 m rectangle about the board centre -- the hole pattern of
the velo2cam target (Guindel et al., the best-known tool of this kind, cited as [1] in Paper F).

Target frame {B}: origin at the board centre, x_B to the right and y_B up as seen from the sensors, z_B the
board normal towards the sensors. Hole centres are ordered anticlockwise from the lower left (Sec. F.2.1).
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from .geometry import FusionError

__all__ = ["CircleTarget", "sort_anticlockwise", "pattern_residual"]


@dataclass(frozen=True)
class CircleTarget:
    """Planar four-hole calibration board (Fig. F.3), dimensions in metres (our choice, see module doc)."""

    width: float = 1.4
    height: float = 1.0
    hole_radius: float = 0.12
    spacing_x: float = 0.5
    spacing_y: float = 0.4

    def __post_init__(self):
        for name in ("width", "height", "hole_radius", "spacing_x", "spacing_y"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise FusionError(f"CircleTarget.{name} must be a positive length in m, got {v!r}")
        if self.spacing_x / 2 + self.hole_radius >= self.width / 2 or \
                self.spacing_y / 2 + self.hole_radius >= self.height / 2:
            raise FusionError("CircleTarget: the holes must lie inside the board")
        if self.spacing_x <= 2 * self.hole_radius or self.spacing_y <= 2 * self.hole_radius:
            raise FusionError("CircleTarget: the holes must not overlap (spacing > 2 * hole_radius)")

    def centres(self) -> np.ndarray:
        """4 x 3 hole centres in {B}, anticlockwise from the lower left: LL, LR, UR, UL."""
        hx, hy = self.spacing_x / 2, self.spacing_y / 2
        return np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])

    def pair_distances(self) -> np.ndarray:
        """The six centre-to-centre distances in the order of ``itertools.combinations(range(4), 2)``."""
        c = self.centres()
        return np.array([np.linalg.norm(c[i] - c[j]) for i, j in combinations(range(4), 2)])


def sort_anticlockwise(pts_2d) -> np.ndarray:
    """Order indices of four 2-D points anticlockwise starting from the lower left (Sec. F.2.1).

    ``pts_2d`` must be in a right-handed "x right, y up" view (for image pixels pass ``(u, -v)``).

    Examples
    --------
    >>> sort_anticlockwise([[1, 1], [-1, -1], [-1, 1], [1, -1]]).tolist()
    [1, 3, 0, 2]
    """
    p = np.asarray(pts_2d, float).reshape(-1, 2)
    if p.shape[0] != 4:
        raise FusionError(f"need exactly 4 circle centres to sort, got {p.shape[0]}")
    d = p - p.mean(axis=0)
    ang = np.arctan2(d[:, 1], d[:, 0])
    start = np.argmin(np.abs(np.angle(np.exp(1j * (ang + 3 * np.pi / 4)))))   # closest to -135 deg
    rel = np.mod(ang - ang[start], 2 * np.pi)
    return np.argsort(rel, kind="stable")


def pattern_residual(centres_3d, target: CircleTarget) -> float:
    """Largest deviation (m) of the six pairwise distances of ordered centres from the target's pattern."""
    c = np.asarray(centres_3d, float)
    d = np.array([np.linalg.norm(c[i] - c[j]) for i, j in combinations(range(4), 2)])
    return float(np.max(np.abs(d - target.pair_distances())))
