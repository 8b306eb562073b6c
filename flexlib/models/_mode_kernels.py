"""Compiled (numba) bilinear blends of the :class:`~flexlib.models.modes.ModeTable` lookup (Section C.3).

Kept in their own file so that edits of the table class do not invalidate numba's on-disk cache; imported at
the first lookup (numba is heavy to import). The grid is uniform over one period [-pi, pi] of both joint angles
(its two ends are the same configuration); every blend goes through :func:`blend_into`, so the scalar, flat and
vectorised lookups give the same bits.
"""
from __future__ import annotations

import numba
import numpy as np

_njit = numba.njit(cache=True, fastmath=False)


@_njit
def blend_into(flat, step, q2, q3, out):
    """Bilinear blend of the four grid rows of ``flat`` (ng, ng, K) around (q2, q3), written into ``out`` (K,)."""
    ng = flat.shape[0]
    two_pi = 2.0 * np.pi
    u = ((q2 + np.pi) % two_pi) / step
    w = ((q3 + np.pi) % two_pi) / step
    a = min(int(u), ng - 2)
    b = min(int(w), ng - 2)
    fa = u - a
    fb = w - b
    c00 = (1.0 - fa) * (1.0 - fb)
    c01 = (1.0 - fa) * fb
    c10 = fa * (1.0 - fb)
    c11 = fa * fb
    for k in range(flat.shape[2]):
        out[k] = c00 * flat[a, b, k] + c01 * flat[a, b + 1, k] + c10 * flat[a + 1, b, k] + c11 * flat[a + 1, b + 1, k]


@_njit
def blend(flat, step, q2, q3):
    """:func:`blend_into` into a new (K,) array."""
    out = np.empty(flat.shape[2])
    blend_into(flat, step, q2, q3, out)
    return out


@_njit
def blend_rows(rows, step, q2, q3, out):
    """:func:`blend_into` for a table of rows (ng, ng, R, n) into ``out`` (R, n), both C-contiguous.

    The last ``ceil(9 / n)`` rows hold the boundary masses of the three links (link-major, zero-padded); they are
    also returned as three Python triples, which saves the caller a ravel, a slice and a ``tolist``.
    """
    ng, nr, nc = rows.shape[0], rows.shape[2], rows.shape[3]
    o = out.reshape(nr * nc)
    blend_into(rows.reshape((ng, ng, nr * nc)), step, q2, q3, o)
    t = (nr - (9 + nc - 1) // nc) * nc
    return (o[t], o[t + 1], o[t + 2]), (o[t + 3], o[t + 4], o[t + 5]), (o[t + 6], o[t + 7], o[t + 8])


@_njit
def blend_many(flat, step, q2, q3):
    """:func:`blend_into` at K angle pairs: (K, n_values)."""
    out = np.empty((q2.shape[0], flat.shape[2]))
    for j in range(q2.shape[0]):
        blend_into(flat, step, q2[j], q3[j], out[j])
    return out
