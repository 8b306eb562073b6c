"""Drawing the three-link arm with its configuration-dependent mode shapes (Fig. C.5) and the arm explorer.

The explorer of the Paper C notebook redraws the arm for any joint angles and payload; the drawing is the one of
Fig. C.5: each link's first (solid) and second (dashed) clamped-mass mode (Eqs. (C.20)-(C.40), tip loads
(C.69)-(C.73)) superposed on its undeformed axis, the rigid links dashed and thick.
"""
from __future__ import annotations

import numpy as np

from flexlib.checks import finite, nonnegative

__all__ = ["LINK_COLORS", "draw_arm", "arm_figure"]

#: Colours of links 1-3 in every Paper C figure.
LINK_COLORS = ("tab:red", "tab:green", "tab:blue")


def draw_arm(ax, q_deg, payload_kg: float = 2.0, amplitude: float = 0.25):
    """Draw the arm at joint angles ``q_deg`` with the mode shapes of every link into ``ax`` (Fig. C.5).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    q_deg : sequence of 3 float
        Joint angles q_r1, q_r2, q_r3 in degrees.
    payload_kg : float, optional
        Payload at the end point, kg (Table C.2: 2 kg nominal).
    amplitude : float, optional
        Tip deflection each drawn mode shape is scaled to, m (exaggerated for visibility).

    Returns
    -------
    list of LinkModes
        The modes of the three links at this configuration (:func:`flexlib.modes.arm_modes`).
    """
    from flexlib import lab
    from flexlib.models import modes

    payload_kg = nonnegative("payload_kg", payload_kg)
    amplitude = finite("amplitude", amplitude)
    q = np.deg2rad(np.asarray(q_deg, dtype=float).ravel())
    if q.size != 3 or not np.all(np.isfinite(q)):
        raise ValueError(f"q_deg must be 3 finite joint angles in degrees, got {q_deg!r}")
    arm = lab.three_link_arm(payload_kg)
    mds = modes.arm_modes(arm, q, 2)
    rigid, _ = modes.arm_polylines(arm, q)
    for i in range(3):
        ax.plot(*rigid[i:i + 2].T, color=LINK_COLORS[i], lw=3, ls=(0, (4, 2)), alpha=0.6)
    for jm, ls in ((0, "-"), (1, "--")):
        _, shapes = modes.arm_polylines(arm, q, mds, mode=jm, amplitude=amplitude)
        for i, sh in enumerate(shapes):
            ax.plot(*sh.T, color=LINK_COLORS[i], lw=1, ls=ls)
    ax.plot(*rigid[:-1].T, "ko", ms=4)
    return mds


def arm_figure(q2_deg: float = 45.0, q3_deg: float = -60.0, payload_kg: float = 2.0):
    """One frame of the arm explorer: the arm at (0, q2, q3) with its mode shapes, titled with the configuration.

    Beyond the thesis (an interactive version of Fig. C.5).

    Parameters
    ----------
    q2_deg : float, optional
        Joint 2 angle, degrees.
    q3_deg : float, optional
        Joint 3 angle, degrees.
    payload_kg : float, optional
        Payload, kg.

    Returns
    -------
    fig : matplotlib.figure.Figure
        The drawing.
    modes : list of LinkModes
        The link modes drawn (their ``freq_hz`` are the link eigenfrequencies at this configuration).
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 5))
    mds = draw_arm(ax, [0.0, q2_deg, q3_deg], payload_kg=payload_kg)
    ax.plot([], [], "k-", lw=1, label="mode 1")
    ax.plot([], [], "k--", lw=1, label="mode 2")
    ax.set(xlabel="$X_0$ (m)", ylabel="$Y_0$ (m)", aspect="equal",
           title=f"$q_2$ = {q2_deg:.0f}°, $q_3$ = {q3_deg:.0f}°, $m_p$ = {payload_kg:.1f} kg")
    ax.legend(fontsize=8)
    return fig, mds
