"""The offline lookup table of Section C.3: modal quantities over (q2, q3), interpolated online.

The thesis computes the boundary masses J_D1, M_D1, M_D2 and the dependent mode quantities offline on a uniform
grid of the joint range and interpolates them online. :class:`ModeTable` tabulates the clamped-mass modes of
:mod:`flexlib.models.clamped_modes` over one period of (q2, q3) and blends them bilinearly with compiled kernels
(:mod:`flexlib.models._mode_kernels`): :meth:`ModeTable.at` (a few microseconds per scalar lookup, or vectorised),
:meth:`ModeTable.values_at` and :meth:`ModeTable.freq_hz_at`. Re-exported by :mod:`flexlib.models.modes`
(``fl.modes``).
"""
from __future__ import annotations

import functools
import math
import operator
from typing import NamedTuple

import numpy as np

from flexlib.checks import positive as _check_positive

from .clamped_modes import _check_n_modes, boundary_masses, link_modes

__all__ = ["ModeTable", "ModeSample", "wrap_angle"]


def wrap_angle(angle):
    """Wrap angles (rad) into [-pi, pi); joint angles are periodic, so the lookup table covers one period (Sec. C.3).

    Parameters
    ----------
    angle : array_like
        Angles, rad (finite).

    Returns
    -------
    ndarray
        Wrapped angles.

    Examples
    --------
    >>> float(wrap_angle(3 * np.pi / 2)) == -np.pi / 2
    True
    """
    a = np.asarray(angle, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"joint angles must be finite, got {angle!r}")
    return (a + np.pi) % (2 * np.pi) - np.pi


class ModeSample(NamedTuple):
    """Interpolated modal quantities of one link (see :class:`ModeTable`, Section C.3).

    A named tuple, so that :meth:`ModeTable.at` builds each sample in one step; read it by field name.

    Attributes
    ----------
    beta, omega, freq_hz, phi_e, dphi_e, v, w : ndarray (n_modes,)
        As in :class:`~flexlib.models.clamped_modes.LinkModes` (1/m, rad/s, Hz, -, 1/m, kg, kg m).
    z : ndarray (n_modes, n_modes)
        Cross moments Eq. (C.52), kg.
    m_D, J_D, M_D : float
        Boundary masses Eqs. (C.69)-(C.73) (kg, kg m^2, kg m).
    """

    beta: np.ndarray
    omega: np.ndarray
    freq_hz: np.ndarray
    phi_e: np.ndarray
    dphi_e: np.ndarray
    v: np.ndarray
    w: np.ndarray
    z: np.ndarray
    m_D: float
    J_D: float
    M_D: float


_TABLE_FIELDS = ("beta", "omega", "freq_hz", "phi_e", "dphi_e", "v", "w", "z")


class ModeTable:
    """Offline lookup table of modal quantities over (q2, q3) with bilinear interpolation (Section C.3).

    The thesis computes J_D1, M_D1, M_D2 and the dependent mode quantities (beta, omega, phi_e, phi'_e, v, w, z)
    offline on a uniform grid of the joint range and interpolates online. Joint angles are wrapped to
    [-pi, pi) and the grid covers a full period [-180, 180] deg (the two ends are the same configuration),
    so any finite angle is accepted; a NaN or infinite angle raises ``ValueError``.

    Parameters
    ----------
    arm : ArmParams
        Three-link (or n-link; only q2, q3 are tabulated, so n_links must be 3) arm.
    n_modes : int
        Modes per link.
    step_deg : float
        Grid step in degrees; must divide 360.
    distances : {"exact", "thesis"}
        See :func:`boundary_masses`.

    Examples
    --------
    >>> import flexlib as fl
    >>> tab = ModeTable(fl.lab.three_link_arm(2.0), n_modes=2, step_deg=90.0)
    >>> s = tab.at(0.0, 2 * np.pi)                  # angles wrap: q3 = 360 deg is q3 = 0
    >>> np.round(s[1].freq_hz, 2)
    array([ 2.67, 18.82])
    """

    def __init__(self, arm, n_modes: int = 2, step_deg: float = 10.0, distances: str = "exact"):
        if arm.n_links != 3:
            raise ValueError(f"ModeTable tabulates (q2, q3): arm.n_links must be 3, got {arm.n_links}")
        step = _check_positive("step_deg", step_deg)
        npts = 360.0 / step
        if abs(npts - round(npts)) > 1e-9 or step > 90:
            raise ValueError(f"step_deg must divide 360 and be <= 90, got {step_deg}")
        self.arm, self.n_modes, self.step_deg, self.distances = arm, _check_n_modes(n_modes), step, distances
        self.grid_deg = np.linspace(-180.0, 180.0, int(round(npts)) + 1)
        g = np.deg2rad(self.grid_deg)
        ng = g.size
        data = {f: np.empty((3, ng, ng) + ((n_modes, n_modes) if f == "z" else (n_modes,))) for f in _TABLE_FIELDS}
        bm = np.empty((3, ng, ng, 3))
        for a, q2 in enumerate(g):
            for b, q3 in enumerate(g):
                # link 2 depends only on q3 and link 3 on nothing: reuse instead of recomputing
                bms = boundary_masses(arm, [0.0, q2, q3], distances=distances)
                for i in range(3):
                    if (i == 1 and a > 0) or (i == 2 and (a > 0 or b > 0)):
                        src = (i, 0, b) if i == 1 else (i, 0, 0)
                        for f in _TABLE_FIELDS:
                            data[f][i, a, b] = data[f][src]
                        bm[i, a, b] = bm[src]
                        continue
                    md = link_modes(rho=arm.rho_A[i], EI=arm.EI[i], length=arm.length[i], m_D=bms[i].m_D,
                                    J_D=bms[i].J_D, M_D=bms[i].M_D, n_modes=n_modes)
                    for f in _TABLE_FIELDS:
                        data[f][i, a, b] = getattr(md, f)
                    bm[i, a, b] = (bms[i].m_D, bms[i].J_D, bms[i].M_D)
        self.data, self.boundary = data, bm
        # one contiguous (ng, ng, n_values) array of every tabulated number: a lookup is one bilinear blend of
        # four rows (compiled), instead of nine scipy interpolator calls (~0.5 ms -> a few microseconds)
        cols, self._layout = [], []
        start = 0
        for i in range(3):
            for f in _TABLE_FIELDS:
                block = data[f][i].reshape(ng, ng, -1)
                shape = data[f].shape[3:]
                self._layout.append((i, f, start, start + block.shape[2], shape))
                cols.append(block)
                start += block.shape[2]
            cols.append(bm[i])
            self._layout.append((i, "boundary", start, start + 3, (3,)))
            start += 3
        self._flat = np.ascontiguousarray(np.concatenate(cols, axis=2))
        self._slices = [([(f, slice(a, b)) for (li, f, a, b, _) in self._layout if li == i and f != "boundary"],
                         next(slice(a, b) for (li, f, a, b, _) in self._layout if li == i and f == "boundary"))
                        for i in range(3)]
        self._zshape = (n_modes, n_modes)
        self._freq_idx = np.array([np.arange(a, b) for (li, f, a, b, _) in self._layout if f == "freq_hz"])
        self._step_rad = math.radians(step)
        self._ng = ng
        self._rows, self._row_getters = _row_table(data, bm)
        self._rows_shape = self._rows.shape[2:]

    def _blend(self, q2: float, q3: float) -> np.ndarray:
        """All tabulated values at (q2, q3): bilinear interpolation of the four surrounding grid rows."""
        if not (math.isfinite(q2) and math.isfinite(q3)):
            raise ValueError(f"q2 and q3 must be finite joint angles (rad), got q2={q2!r}, q3={q3!r}")
        return _bilinear_kernel().blend(self._flat, self._step_rad, float(q2), float(q3))

    def values_at(self, q2, q3) -> np.ndarray:
        """Every tabulated number at (q2, q3) as one flat vector (the fast path for a 1 kHz control loop).

        Beyond the thesis (Section C.3 lookup, compiled). The layout is :attr:`layout`:
        ``(link, field, start, stop, shape)`` per block; field ``"boundary"`` holds (m_D, J_D, M_D).

        Parameters
        ----------
        q2, q3 : float
            Joint angles, rad (any finite value; wrapped to [-pi, pi)).

        Returns
        -------
        ndarray
            Interpolated values (a new array).
        """
        return self._blend(_as_angle("q2", q2), _as_angle("q3", q3))

    @property
    def layout(self) -> list:
        """Blocks of :meth:`values_at`: ``(link, field, start, stop, shape)`` (Beyond the thesis).

        Returns
        -------
        list of tuple
        """
        return list(self._layout)

    def freq_hz_at(self, q2, q3) -> np.ndarray:
        """Interpolated eigenfrequencies (3, n_modes) in Hz at (q2, q3), Section C.3 (Table C.3 quantities).

        Parameters
        ----------
        q2, q3 : float
            Joint angles, rad (wrapped to [-pi, pi)).

        Returns
        -------
        ndarray (3, n_modes)
            f_ij, Hz.
        """
        return self.values_at(q2, q3)[self._freq_idx]

    def at(self, q2, q3) -> list[ModeSample]:
        """Interpolated modal quantities of links 1..3 at joint angles q2, q3 (rad, wrapped to [-pi, pi)).

        Bilinear interpolation on the grid (Section C.3), compiled; about 5 us per scalar call on the workbook's
        2-core machine (``benchmarks/bench_benchmark.py``), fastest with Python floats. The numbers are those of
        :meth:`values_at` and of the vectorised call, bit for bit.

        Parameters
        ----------
        q2, q3 : float or array_like
            Joint angles, rad (any finite value); arrays broadcast against each other (vectorised lookup).

        Returns
        -------
        list of ModeSample, one per link. For arrays of K angles (vectorised lookup) every field gets a leading
        axis of length K (``freq_hz`` (K, n_modes), ``z`` (K, n_modes, n_modes), ``m_D`` (K,), ...).
        """
        if type(q2) is not float or type(q3) is not float:          # fast path: two Python floats
            if isinstance(q2, float) and isinstance(q3, float):     # numpy float64 (np.ndim would cost 1 us each)
                q2, q3 = float(q2), float(q3)
            elif np.ndim(q2) or np.ndim(q3):
                return self._at_many(q2, q3)
            else:
                q2, q3 = _as_angle("q2", q2), _as_angle("q3", q3)
        if not (math.isfinite(q2) and math.isfinite(q3)):
            _as_angle("q2", q2)
            _as_angle("q3", q3)                                       # one of the two raises, naming its angle
        V = np.empty(self._rows_shape)
        b1, b2, b3 = _bilinear_kernel().blend_rows(self._rows, self._step_rad, q2, q3, V)
        g1, g2, g3 = self._row_getters
        new = tuple.__new__
        return [new(ModeSample, g1(V) + b1), new(ModeSample, g2(V) + b2), new(ModeSample, g3(V) + b3)]

    def _at_many(self, q2, q3) -> list[ModeSample]:
        a2, a3 = np.broadcast_arrays(np.asarray(q2, dtype=float), np.asarray(q3, dtype=float))
        shape = a2.shape
        a2, a3 = np.ascontiguousarray(a2.ravel()), np.ascontiguousarray(a3.ravel())
        for name, a in (("q2", a2), ("q3", a3)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must hold finite joint angles (rad; any finite value, wrapped to [-pi, pi)), "
                                 f"got {a[~np.isfinite(a)][:3]!r}")
        V = _bilinear_kernel().blend_many(self._flat, self._step_rad, a2, a3).reshape(shape + (-1,))
        out = []
        for fields, bnd in self._slices:
            d = {f: V[..., sl] for f, sl in fields}
            d["z"] = d["z"].reshape(shape + self._zshape)
            d["m_D"], d["J_D"], d["M_D"] = (V[..., bnd.start + k] for k in range(3))
            out.append(ModeSample(**d))
        return out


def _row_table(data: dict, bm: np.ndarray):
    """The scalar lookup's table (ng, ng, n_rows, n_modes) and how :meth:`ModeTable.at` reads a blend of it.

    Per link: the seven vector fields as rows of length n_modes, then the n_modes rows of z; after the three links
    the nine boundary masses (link-major, zero-padded to whole rows). The fields of a sample are then single
    C-level subscripts of one blended (n_rows, n_modes) array (one ``itemgetter`` per link) instead of slices and
    reshapes. Returns the table and the three itemgetters.
    """
    ng, n = data["z"].shape[1], data["z"].shape[3]
    vectors = _TABLE_FIELDS[:-1]
    per_link = len(vectors) + n
    n_rows = 3 * per_link
    rows = np.zeros((ng, ng, n_rows + -(-9 // n), n))
    for i in range(3):
        o = i * per_link
        for r, f in enumerate(vectors):
            rows[:, :, o + r] = data[f][i]
        rows[:, :, o + len(vectors):o + per_link] = data["z"][i]
    rows.reshape(ng, ng, -1)[:, :, n_rows * n:n_rows * n + 9] = np.moveaxis(bm, 0, 2).reshape(ng, ng, 9)
    getters = tuple(operator.itemgetter(*range(o, o + len(vectors)), slice(o + len(vectors), o + per_link))
                    for o in range(0, n_rows, per_link))
    return rows, getters


def _as_angle(name: str, x) -> float:
    """A finite float (fast path for Python and numpy scalars), else ValueError naming the parameter and its range."""
    if type(x) is float:
        v = x
    else:
        try:
            v = float(x)
        except (TypeError, ValueError):
            v = math.nan
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite joint angle (rad; any finite value, wrapped to [-pi, pi)), "
                         f"got {x!r}")
    return v


@functools.lru_cache(maxsize=1)
def _bilinear_kernel():
    """The compiled bilinear blends (numba, cached on disk; imported on first use, numba being heavy)."""
    from flexlib.models import _mode_kernels

    return _mode_kernels
