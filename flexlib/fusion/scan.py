"""The LiDAR scan (Sec. F.2.2 input): the sensor's beam layout, the checked scan container and its one loader
from stored arrays.

LiDAR frame {L} as on an Ouster OS1: x forward, y left, z up. A scan point carries its beam ``ring`` (0 = the
highest beam) and its azimuth ``column``; column ``j`` looks at azimuth ``pi - 2 pi j / n_columns``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._validate import FusionError, real_array

__all__ = ["LidarSpec", "LidarScan", "columns_from_azimuth"]


@dataclass(frozen=True)
class LidarSpec:
    """A spinning multi-beam LiDAR with uniformly spaced beams (Ouster OS1-like), SI units and degrees.

    Attributes
    ----------
    n_beams : int
    n_columns : int
    fov_up_deg : float
    fov_down_deg : float
    range_noise_m : float
        1-sigma range noise.
    min_range_m : float
    max_range_m : float
    beam_divergence_rad : float
        Full beam divergence (footprint diameter / range); 0 = ideal ray.
    """

    n_beams: int = 64
    n_columns: int = 2048
    fov_up_deg: float = 16.6
    fov_down_deg: float = -16.6
    range_noise_m: float = 0.01       # 1-sigma range noise
    min_range_m: float = 0.3
    max_range_m: float = 120.0
    beam_divergence_rad: float = 0.0  # full beam divergence (footprint diameter / range); 0 = ideal ray

    def __post_init__(self):
        if not (isinstance(self.n_beams, (int, np.integer)) and 2 <= self.n_beams <= 256):
            raise FusionError(f"LidarSpec.n_beams must be an integer in [2, 256], got {self.n_beams!r}")
        if not (isinstance(self.n_columns, (int, np.integer)) and 64 <= self.n_columns <= 8192):
            raise FusionError(f"LidarSpec.n_columns must be an integer in [64, 8192], got {self.n_columns!r}")
        if not (-90 < self.fov_down_deg < self.fov_up_deg < 90):
            raise FusionError("LidarSpec: need -90 < fov_down_deg < fov_up_deg < 90 deg")
        if not (np.isfinite(self.beam_divergence_rad) and 0 <= self.beam_divergence_rad < 0.05):
            raise FusionError(f"LidarSpec.beam_divergence_rad must be in [0, 0.05) rad, got "
                              f"{self.beam_divergence_rad!r}")
        if not (self.range_noise_m >= 0):
            raise FusionError(f"LidarSpec.range_noise_m must be >= 0, got {self.range_noise_m!r}")

    @property
    def elevations(self) -> np.ndarray:
        """Beam elevation angles (rad), ring 0 first (highest)."""
        return np.radians(np.linspace(self.fov_up_deg, self.fov_down_deg, self.n_beams))

    @property
    def azimuths(self) -> np.ndarray:
        """Column azimuth angles (rad)."""
        return np.pi - 2 * np.pi * np.arange(self.n_columns) / self.n_columns

    def directions(self) -> np.ndarray:
        """Unit ray directions, shape (n_beams, n_columns, 3), of the OS1-like LiDAR of Sec. F.4.

        Returns
        -------
        (n_beams, n_columns, 3) ndarray
        """
        el = self.elevations[:, None]
        az = self.azimuths[None, :]
        return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el) + 0 * az], axis=-1)


_RING_ORDERS = ("top_down", "bottom_up")
_COLUMN_ORDERS = ("clockwise", "anticlockwise")


def _int_array(name: str, a, n: int) -> np.ndarray:
    arr = np.asarray(a)
    if arr.dtype == object or arr.dtype.kind not in "biuf":
        raise FusionError(f"{name} must be an integer array, got dtype {arr.dtype}")
    arr = arr.ravel()
    if arr.size != n:
        raise FusionError(f"{name} must have one entry per point ({n}), got {arr.size}")
    if arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)) or np.any(arr != np.rint(arr)):
            raise FusionError(f"{name} must hold whole numbers, got non-integer or non-finite values")
    return arr.astype(np.int64)


def _check_conventions(xyz, ring, column, n_columns, ring_order, column_order, source):
    """Refuse ring/column numbering that contradicts the declared conventions (checked on the points)."""
    if len(xyz) < 20:
        return
    r = np.linalg.norm(xyz, axis=1)
    el = np.arcsin(np.clip(xyz[:, 2] / r, -1, 1))
    rings = np.unique(ring)
    if rings.size >= 3:
        m = np.array([np.median(el[ring == k]) for k in rings])
        slope = np.polyfit(rings.astype(float), m, 1)[0]
        expect = -1.0 if ring_order == "top_down" else 1.0
        if np.sign(slope) != expect and abs(slope) > 1e-5:
            other = "bottom_up" if ring_order == "top_down" else "top_down"
            raise FusionError(f"{source}: ring numbering contradicts ring_order='{ring_order}' (elevation "
                              f"{'rises' if slope > 0 else 'falls'} with the ring index); pass "
                              f"ring_order='{other}'")
    key = ring * n_columns + column
    o = np.argsort(key, kind="stable")
    k = key[o]
    nxt = np.nonzero(np.diff(k) == 1)[0]
    if nxt.size >= 10:
        az = np.arctan2(xyz[o, 1], xyz[o, 0])
        d = np.angle(np.exp(1j * (az[nxt + 1] - az[nxt])))
        med = float(np.median(d))
        expect = -1.0 if column_order == "clockwise" else 1.0
        if np.sign(med) != expect and abs(med) > 1e-6:
            other = "anticlockwise" if column_order == "clockwise" else "clockwise"
            raise FusionError(f"{source}: column numbering contradicts column_order='{column_order}' (azimuth "
                              f"{'grows' if med > 0 else 'falls'} with the column index); pass "
                              f"column_order='{other}'")


@dataclass(frozen=True)
class LidarScan:
    """One LiDAR sweep: points (m, frame {L}) with ring, column and intensity per point (Sec. F.2.2 input).

    Conventions are explicit and checked against the points (beyond the thesis): ``ring_order`` says whether
    ring 0 is the highest beam (``"top_down"``, Ouster) or the lowest (``"bottom_up"``); ``column_order``
    whether the azimuth falls (``"clockwise"`` seen from above, Ouster: column ``j`` at ``pi - 2 pi j / n``)
    or rises with the column index. ``range_noise_m`` is the stated 1-sigma range noise (from the
    :class:`LidarSpec`), used to derive detection thresholds; None = unknown.

    Attributes
    ----------
    xyz : np.ndarray
    ring : np.ndarray
    column : np.ndarray
    intensity : np.ndarray
    n_beams : int
    n_columns : int
    vertical_fov_deg : float
    ring_order : str
    column_order : str
    range_noise_m : float | None
    """

    xyz: np.ndarray
    ring: np.ndarray
    column: np.ndarray
    intensity: np.ndarray
    n_beams: int
    n_columns: int
    vertical_fov_deg: float = 33.2
    ring_order: str = "top_down"
    column_order: str = "clockwise"
    range_noise_m: float | None = None

    def __post_init__(self):
        xyz = real_array("xyz", self.xyz, cols=3)
        n = xyz.shape[0]
        for name in ("n_beams", "n_columns"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise FusionError(f"LidarScan.{name} must be a positive integer, got {v!r}")
        ring = _int_array("ring", self.ring, n)
        column = _int_array("column", self.column, n)
        inten = real_array("intensity", np.ravel(self.intensity), ndim=1, min_rows=0)
        if inten.size != n:
            raise FusionError(f"intensity must have one entry per point ({n}), got {inten.size}")
        if ring.min() < 0 or ring.max() >= self.n_beams:
            raise FusionError(f"ring indices must be in [0, {self.n_beams - 1}] (n_beams), got "
                              f"[{ring.min()}, {ring.max()}]")
        if column.min() < 0 or column.max() >= self.n_columns:
            raise FusionError(f"column indices must be in [0, {self.n_columns - 1}] (n_columns), got "
                              f"[{column.min()}, {column.max()}]")
        if self.ring_order not in _RING_ORDERS:
            raise FusionError(f"ring_order must be one of {_RING_ORDERS}, got {self.ring_order!r}")
        if self.column_order not in _COLUMN_ORDERS:
            raise FusionError(f"column_order must be one of {_COLUMN_ORDERS}, got {self.column_order!r}")
        if self.range_noise_m is not None and not (np.isfinite(self.range_noise_m) and self.range_noise_m >= 0):
            raise FusionError(f"range_noise_m must be finite and >= 0 m (or None), got {self.range_noise_m!r}")
        key = ring * self.n_columns + column
        if np.unique(key).size != n:
            raise FusionError(f"{n - np.unique(key).size} point(s) share a (ring, column) cell: one return per "
                              f"cell expected")
        _check_conventions(xyz, ring, column, self.n_columns, self.ring_order, self.column_order, "LidarScan")
        object.__setattr__(self, "xyz", xyz)
        object.__setattr__(self, "ring", ring)
        object.__setattr__(self, "column", column)
        object.__setattr__(self, "intensity", inten)

    @staticmethod
    def from_arrays(xyz, ring=None, column=None, intensity=None, spec: LidarSpec | None = None,
                    source: str = "cloud", *, ring_order: str | None = None,
                    column_order: str | None = None) -> "LidarScan":
        """Validated scan; NaN and zero-range points (no return) are dropped, an empty cloud is an error.

        Without ``ring``/``column`` they are recovered from the point directions with ``spec`` (default: the
        OS1-64's beams, with the number of columns inferred from the azimuth spacing of the points).
        Input of Sec. F.2.2.

        Parameters
        ----------
        xyz : (N, 3) array_like
            Points in {L}, m; NaN or all-zero rows mean "no return" and are dropped.
        ring, column : (N,) array_like of int, optional
            Beam and azimuth indices of each point.
        intensity : (N,) array_like, optional
            Return intensity.
        spec : LidarSpec, optional
            The sensor (beam layout, columns, stated range noise).
        source : str
            Name used in error messages (e.g. a file path).
        ring_order, column_order : str, optional
            Conventions of given ``ring``/``column`` (see :class:`LidarScan`); None = detect from the points.

        Returns
        -------
        LidarScan
        """
        column_count_known = spec is not None
        xyz = np.asarray(xyz)
        if xyz.dtype == object or xyz.dtype.kind not in "biuf":
            raise FusionError(f"{source}: points must be a real N x 3 array, got dtype {xyz.dtype}")
        xyz = xyz.astype(float)
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            raise FusionError(f"{source}: points must be an N x 3 array, got shape {xyz.shape}")
        if xyz.shape[0] == 0:
            raise FusionError(f"{source}: the cloud is empty")
        if np.isinf(xyz).any():
            raise FusionError(f"{source}: points contain inf (NaN or all-zero rows mean 'no return'; inf is not "
                              f"a range)")
        ok = np.all(np.isfinite(xyz), axis=1) & (np.linalg.norm(np.nan_to_num(xyz), axis=1) > 0)
        if not ok.any():
            raise FusionError(f"{source}: all {xyz.shape[0]} points are NaN/inf or zero (no returns)")
        if spec is not None and not isinstance(spec, LidarSpec):
            raise FusionError(f"spec must be a LidarSpec, got {type(spec).__name__}")
        spec = spec or LidarSpec()
        noise = spec.range_noise_m if column_count_known else None
        if ring is None or column is None:
            r = np.linalg.norm(xyz[ok], axis=1)
            el = np.degrees(np.arcsin(xyz[ok, 2] / r))
            d_el = (spec.fov_up_deg - spec.fov_down_deg) / (spec.n_beams - 1)
            ring_ok = np.clip(np.rint((spec.fov_up_deg - el) / d_el), 0, spec.n_beams - 1).astype(int)
            az = np.arctan2(xyz[ok, 1], xyz[ok, 0])
            n_cols = spec.n_columns if column_count_known else _infer_columns(ring_ok, az, spec.n_columns)
            col_ok = np.mod(np.rint((np.pi - az) / (2 * np.pi) * n_cols), n_cols).astype(int)
            spec = LidarSpec(spec.n_beams, n_cols, spec.fov_up_deg, spec.fov_down_deg, spec.range_noise_m,
                             spec.min_range_m, spec.max_range_m, spec.beam_divergence_rad)
            # two returns rounded into one cell (irregular azimuths): keep the nearer
            keep_idx = _nearer_per_cell(ring_ok * n_cols + col_ok, r)
            sel = np.nonzero(ok)[0][keep_idx]
            ok = np.zeros_like(ok)
            ok[sel] = True
            ring_ok, col_ok = ring_ok[keep_idx], col_ok[keep_idx]
            ro, co = "top_down", "clockwise"
        else:
            ring_ok = _int_array("ring", ring, xyz.shape[0])[ok]
            col_ok = _int_array("column", column, xyz.shape[0])[ok]
            ro, co = ring_order, column_order
            if ro is None or co is None:
                d_ro, d_co = _detect_conventions(xyz[ok], ring_ok, col_ok)
                ro, co = ro or d_ro, co or d_co
        inten = np.zeros(int(ok.sum())) if intensity is None else \
            real_array("intensity", np.ravel(intensity), ndim=1, min_rows=0, finite=False)
        if intensity is not None:
            if inten.size != xyz.shape[0]:
                raise FusionError(f"{source}: intensity must have one entry per point ({xyz.shape[0]})")
            inten = np.nan_to_num(inten[ok])
        n_beams = max(spec.n_beams, int(ring_ok.max()) + 1)
        n_cols = max(spec.n_columns, int(col_ok.max()) + 1)
        return LidarScan(xyz[ok], ring_ok, col_ok, inten, n_beams, n_cols, spec.fov_up_deg - spec.fov_down_deg,
                         ro, co, noise)

    @classmethod
    def from_npz(cls, arrays, prefix: str = "", *, source: str | None = None, directions=None,
                 range_unit_m: float = 1.0, required=(), **fields) -> "LidarScan":
        """A scan from stored arrays: the one loader of the recorded scans (Sec. F.2.2 input; beyond the thesis).

        The arrays are read by name, each name starting with ``prefix`` (``"j14_"`` for one scene of a file that
        holds several): ``ring`` (required); the points, either ``xyz`` (m) or ``range`` (in units of
        ``range_unit_m``, along the unit rays ``directions[ring, column]``); ``column`` (optional: without it the
        column is recovered from the azimuth ring by ring, :func:`columns_from_azimuth`, and of two returns that
        fall in one cell the nearer is kept); ``intensity`` (optional: zeros).

        Parameters
        ----------
        arrays : path-like or mapping
            An ``.npz`` file (read without pickles) or its arrays as a mapping (``Dataset.npz``, ``np.load``).
        prefix : str
            Start of every array name.
        source : str, optional
            Name of the file in error messages (default: the path, or ``"npz arrays"``).
        directions : (n_beams, n_columns, 3) array_like, optional
            Unit ray of each cell (:meth:`LidarSpec.directions`); needed for stored ``range``.
        range_unit_m : float
            Unit of stored ``range`` values, m (``1e-4`` for ranges stored in 0.1 mm).
        required : sequence of str
            Optional arrays that must be there all the same (``("intensity",)``).
        **fields
            The other fields of :class:`LidarScan`: ``n_beams`` and ``n_columns`` (required),
            ``vertical_fov_deg``, ``ring_order``, ``column_order``, ``range_noise_m``.

        Returns
        -------
        LidarScan

        Raises
        ------
        FusionError
            The file cannot be read, an array is missing (the message names the file and the array), or the
            arrays do not make a valid scan.

        Examples
        --------
        >>> import numpy as np
        >>> spec = LidarSpec(n_beams=16, n_columns=256)
        >>> arrays = {"a_range": np.full(3, 40000, np.uint16), "a_ring": np.array([3, 3, 4]),
        ...           "a_column": np.array([10, 11, 10])}
        >>> s = LidarScan.from_npz(arrays, "a_", directions=spec.directions(), range_unit_m=1e-4, n_beams=16,
        ...                        n_columns=256)
        >>> len(s), round(float(np.linalg.norm(s.xyz[0])), 6)
        (3, 4.0)
        >>> LidarScan.from_npz(arrays, "b_", source="scans.npz", n_beams=16, n_columns=256)
        Traceback (most recent call last):
        ...
        flexlib.fusion._validate.FusionError: scans.npz: array 'b_ring' missing; found ['a_column', 'a_range', 'a_ring']
        """
        if isinstance(arrays, (str, Path)):
            source = str(arrays) if source is None else source
            try:
                with np.load(arrays, allow_pickle=False) as z:
                    arrays = {k: z[k] for k in z.files}
            except (OSError, ValueError) as exc:
                raise FusionError(f"{source}: cannot read the NPZ file ({exc})") from exc
        source = "npz arrays" if source is None else source
        for name in ("n_beams", "n_columns"):
            if name not in fields:
                raise FusionError(f"{source}: LidarScan.from_npz needs {name}= (the sensor's layout)")

        def get(key: str, needed: bool = True):
            if prefix + key in arrays:
                return arrays[prefix + key]
            if needed:
                raise FusionError(f"{source}: array {prefix + key!r} missing; found {sorted(arrays)}")
            return None

        for key in required:
            get(key)
        ring_raw = get("ring")
        column = get("column", needed=False)
        xyz = get("xyz", needed=False)
        if xyz is None:
            if directions is None:
                raise FusionError(f"{source}: array {prefix + 'xyz'!r} missing (or {prefix + 'range'!r} with "
                                  f"directions=); found {sorted(arrays)}")
            rng, column = get("range"), get("column")
            rays = real_array("directions", directions, cols=3, ndim=3)
            ring = _int_array(f"{source}: {prefix}ring", ring_raw, np.size(rng))
            column = _int_array(f"{source}: {prefix}column", column, ring.size)
            if ring.size and (min(ring.min(), column.min()) < 0 or ring.max() >= rays.shape[0]
                              or column.max() >= rays.shape[1]):
                raise FusionError(f"{source}: {prefix}ring / {prefix}column name cells outside the "
                                  f"{rays.shape[0]} x {rays.shape[1]} directions")
            xyz = rays[ring, column] * (np.asarray(rng).astype(float) * range_unit_m)[:, None]
        else:
            xyz = real_array(f"{source}: {prefix}xyz", np.asarray(xyz).astype(float), cols=3)
            ring = _int_array(f"{source}: {prefix}ring", ring_raw, xyz.shape[0])
        inten = get("intensity", needed=False)
        inten = np.zeros(len(xyz)) if inten is None else np.asarray(inten, float)
        if column is None:
            column = columns_from_azimuth(xyz, ring, fields["n_columns"])
            keep = _nearer_per_cell(ring * fields["n_columns"] + column, np.linalg.norm(xyz, axis=1))
            xyz, ring, column, inten = xyz[keep], ring[keep], column[keep], inten[keep]
        return cls(xyz, ring, column, inten, **fields)

    def __len__(self) -> int:
        return self.xyz.shape[0]

    def range_image(self) -> tuple[np.ndarray, np.ndarray]:
        """(range image with NaN where there is no return, index image with -1), shape (n_beams, n_columns).

        The ring-by-column view used for the edges of Sec. F.2.2.

        Returns
        -------
        (ndarray, ndarray)
        """
        R = np.full((self.n_beams, self.n_columns), np.nan)
        idx = np.full((self.n_beams, self.n_columns), -1, dtype=np.int64)
        R[self.ring, self.column] = np.linalg.norm(self.xyz, axis=1)
        idx[self.ring, self.column] = np.arange(len(self))
        return R, idx

    def subset(self, keep) -> "LidarScan":
        """The scan restricted to ``keep`` (boolean mask or indices), same conventions (pass-through filter,
        Sec. F.2.2).

        Parameters
        ----------
        keep : array_like of bool or int
            Points to keep.

        Returns
        -------
        LidarScan
        """
        keep = np.asarray(keep)
        return LidarScan(self.xyz[keep], self.ring[keep], self.column[keep], self.intensity[keep],
                         self.n_beams, self.n_columns, self.vertical_fov_deg, self.ring_order, self.column_order,
                         self.range_noise_m)

    @property
    def azimuth_sign(self) -> float:
        """+1 if the azimuth grows with the column index, -1 if it falls (``column_order``)."""
        return -1.0 if self.column_order == "clockwise" else 1.0


def _detect_conventions(xyz, ring, column):
    """Ring and column conventions read off the points (for scans that come with their own indices)."""
    ro, co = "top_down", "clockwise"
    if len(xyz) < 20:
        return ro, co
    el = np.arcsin(np.clip(xyz[:, 2] / np.linalg.norm(xyz, axis=1), -1, 1))
    rings = np.unique(ring)
    if rings.size >= 3:
        m = np.array([np.median(el[ring == k]) for k in rings])
        if np.polyfit(rings.astype(float), m, 1)[0] > 0:
            ro = "bottom_up"
    n_columns = int(column.max()) + 2
    key = ring * n_columns + column
    o = np.argsort(key, kind="stable")
    nxt = np.nonzero(np.diff(key[o]) == 1)[0]
    if nxt.size >= 10:
        az = np.arctan2(xyz[o, 1], xyz[o, 0])
        if np.median(np.angle(np.exp(1j * (az[nxt + 1] - az[nxt])))) > 0:
            co = "anticlockwise"
    return ro, co


def _nearer_per_cell(key, rng) -> np.ndarray:
    """Sorted indices of the points to keep when several share a cell ``key``: the nearest of each cell."""
    o = np.lexsort((rng, key))
    first = np.ones(o.size, bool)
    first[1:] = np.diff(key[o]) != 0
    return np.sort(o[first])


def _infer_columns(ring, az, default: int) -> int:
    """Columns per revolution from the median azimuth step between neighbouring points of the same ring."""
    steps = []
    for r in np.unique(ring):
        a = np.sort(az[ring == r])
        if a.size > 10:
            d = np.diff(a)
            steps.append(d[d > 1e-6])
    if not steps:
        return default
    step = float(np.median(np.concatenate(steps)))
    n = int(np.rint(2 * np.pi / step))
    return n if 64 <= n <= 8192 else default


def columns_from_azimuth(xyz, ring, n_columns: int = 1800) -> np.ndarray:
    """Azimuth column of each point of a spinning LiDAR, recovered ring by ring (beyond the thesis).

    The column convention of :class:`LidarScan` (Sec. F.2.2 input): column ``j`` looks at azimuth
    ``pi - 2 pi j / n_columns`` (clockwise). A real sensor fires each ring at its own azimuth phase (channel
    offsets, firing order), so the phase is estimated per ring as the circular mean of the azimuth modulo one
    step, and each point goes to the nearest column of its ring's grid.

    Parameters
    ----------
    xyz : (N, 3) array_like
        Points in the LiDAR frame, m (x forward, y left, z up).
    ring : (N,) array_like of int
        Beam index of each point.
    n_columns : int
        Azimuth steps per revolution, in [64, 8192] (default 1800: 0.2 deg, the factory LiDAR of
        :mod:`flexlib.fusion.real`).

    Returns
    -------
    (N,) int ndarray
        Column indices in ``[0, n_columns)``.
    """
    P = real_array("xyz", xyz, cols=3, min_rows=1)
    r = np.asarray(ring).ravel()
    if r.size != P.shape[0] or r.dtype.kind not in "iuf":
        raise FusionError(f"ring must hold one integer per point ({P.shape[0]}), got {r.size} of dtype {r.dtype}")
    if isinstance(n_columns, bool) or not isinstance(n_columns, (int, np.integer)) or not 64 <= n_columns <= 8192:
        raise FusionError(f"n_columns must be an integer in [64, 8192], got {n_columns!r}")
    a = np.mod(np.pi - np.arctan2(P[:, 1], P[:, 0]), 2 * np.pi)
    step = 2 * np.pi / n_columns
    col = np.zeros(P.shape[0], dtype=np.int64)
    for k in np.unique(r):
        m = r == k
        phase = np.angle(np.mean(np.exp(2j * np.pi * a[m] / step))) * step / (2 * np.pi)
        col[m] = np.mod(np.rint((a[m] - phase) / step), n_columns).astype(np.int64)
    return col
