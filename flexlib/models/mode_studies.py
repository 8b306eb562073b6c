"""Studies on the clamped-mass modes of Paper C: the hub masses behind Table C.3, and a drawing of the mode shapes.

:func:`fit_hub_masses` infers the hub masses that Table C.2 does not give from the eigenfrequencies printed in
Table C.3 (by the modes of :mod:`flexlib.models.clamped_modes`); :func:`arm_polylines` draws the arm with one
mode shape per link (Eqs. (C.1)-(C.9)), for the notebook's arm explorer. Both are re-exported by
:mod:`flexlib.models.modes` (``fl.modes``).
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import least_squares

from flexlib.workbook.scorecard import default_tolerance  # the workbook's one rounding rule

from .clamped_modes import LinkModes, arm_modes

__all__ = ["fit_hub_masses", "arm_polylines"]


# ------------------------------------------------------------------------------------- hub-mass inference
def fit_hub_masses(arm_factory: Callable[..., object], table: dict, n_modes: int = 2):
    """Infer the hub masses m_h2, m_h3 (not given in Table C.2) from the eigenfrequencies of Table C.3.

    Link 2's tip load involves m_h3 only (C.71), link 1's involves m_h2 and m_h3 (C.69), at q2 = q3 = 0. The
    masses are found by least squares on the relative frequency errors of the 8 hub-dependent numbers
    (links 1 and 2, payload 0 and 2 kg); the uncertainty is the range of each mass over which every printed
    frequency of the link(s) it affects still rounds to the printed value (half a unit of the last digit).

    Parameters
    ----------
    arm_factory : callable
        ``arm_factory(payload_kg=..., hub_masses_kg=(m_h1, m_h2, m_h3))`` -> ArmParams.
    table : dict
        ``{(link, payload_kg): (f1_hz, f2_hz)}`` with printed thesis values as strings (links 1-based).
    n_modes : int
        Modes per link used for the frequencies.

    Returns
    -------
    dict with ``m_h2``, ``m_h3`` (kg), ``range_m_h2``, ``range_m_h3`` (kg, intervals consistent with rounding)
    and ``residual_hz`` (per entry).
    """
    def freqs(mh2, mh3, link, payload):
        arm = arm_factory(payload_kg=payload, hub_masses_kg=(0.0, mh2, mh3))
        md = arm_modes(arm, [0.0, 0.0, 0.0], n_modes)
        return md[link - 1].freq_hz[:2]

    keys = [k for k in table if k[0] in (1, 2)]

    def resid(p):
        return np.concatenate([(freqs(p[0], p[1], *k) - np.array([float(t) for t in table[k]]))
                               / np.array([float(t) for t in table[k]]) for k in keys])

    sol = least_squares(resid, x0=[2.0, 1.0], bounds=([0.0, 0.0], [50.0, 50.0]), xtol=1e-12, ftol=1e-12)
    mh2, mh3 = sol.x

    def consistent(mh2_, mh3_, links):
        for k in keys:
            if k[0] not in links:
                continue
            f = freqs(mh2_, mh3_, *k)
            for fv, t in zip(f, table[k]):
                if abs(fv - float(t)) > default_tolerance(t) + 1e-12:
                    return False
        return True

    def interval(which, links):
        centre = (mh2, mh3)[which]
        res = []
        for direction in (-1, 1):
            lo, hi = 0.0, 1.0  # search the step at which consistency is lost
            def ok(step):
                p = [mh2, mh3]
                p[which] = max(centre + direction * step, 0.0)
                return consistent(p[0], p[1], links)
            if not ok(0.0):
                res.append(centre)
                continue
            while ok(hi) and hi < 20:
                hi *= 2
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if ok(mid) else (lo, mid)
            res.append(max(centre + direction * lo, 0.0))
        return tuple(sorted(res))

    return {
        "m_h2": float(mh2), "m_h3": float(mh3),
        "range_m_h3": interval(1, (2,)), "range_m_h2": interval(0, (1,)),
        "residual_hz": {k: (freqs(mh2, mh3, *k) - np.array([float(t) for t in table[k]])).tolist() for k in keys},
    }


# ------------------------------------------------------------------------------------------------ drawing
def arm_polylines(arm, q_r, modes: Sequence[LinkModes] | None = None, mode: int = 0, amplitude: float = 0.0,
                  n_points: int = 61):
    """Planar drawing of the arm (Eqs. (C.1)-(C.9) with the deflection of one mode per link).

    Each link i is drawn as its points ``r_i + W_i [x, a phi_i,mode(x)]``, where the frames W_i follow the rigid
    joint angles only (the undeformed configuration used for the boundary masses), so every link shows its own
    mode shape ``mode`` scaled to a tip deflection ``amplitude`` (m) about its undeformed axis.

    Parameters
    ----------
    arm : ArmParams
    q_r : array_like (n_links,)
        Joint angles (rad).
    modes : list of LinkModes, optional
        Needed when ``amplitude != 0``.
    mode : int
        Mode index (0-based).
    amplitude : float
        Largest deflection of the drawn mode shape (m).
    n_points : int
        Points drawn per link.

    Returns
    -------
    rigid : ndarray (n_links + 1, 2)
        Joint positions and end point.
    shapes : list of ndarray (n_points, 2)
        The mode-shape polyline of each link.
    """
    q = np.asarray(q_r, dtype=float).ravel()
    if q.size != arm.n_links or not np.all(np.isfinite(q)):
        raise ValueError(f"q_r must be {arm.n_links} finite angles, got {q_r!r}")
    if amplitude != 0.0 and modes is None:
        raise ValueError("modes must be given when amplitude != 0")
    r = np.zeros(2)
    ang = 0.0
    rigid = [r.copy()]
    shapes = []
    for i in range(arm.n_links):
        ang += q[i]
        R = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
        x = np.linspace(0.0, arm.length[i], n_points)
        y = np.zeros_like(x)
        if amplitude != 0.0:
            if not 0 <= mode < modes[i].n_modes:
                raise ValueError(f"mode must be in 0..{modes[i].n_modes - 1}, got {mode}")
            ph = modes[i].phi(x)[mode]
            y = amplitude * ph / np.max(np.abs(ph))
        shapes.append(r + (R @ np.vstack([x, y])).T)
        r = r + R @ np.array([arm.length[i], 0.0])
        rigid.append(r.copy())
    return np.array(rigid), shapes
