"""Figures E.3-E.5 of Paper E: the Cartesian quintic, the CLIK joint paths and the flexible response.

Plain matplotlib (imported inside the functions); the data come from :mod:`flexlib.control.redundancy` and
:mod:`flexlib.studies.redundancy_study`. The names are also importable from :mod:`flexlib.control.redundancy`.
"""
from __future__ import annotations

import numpy as np

__all__ = ["plot_cartesian", "plot_joints", "plot_deflections"]


def plot_cartesian(t, x, xd, xdd):
    """Fig. E.3: end-effector position, velocity and acceleration of the Cartesian quintic.

    Parameters
    ----------
    t : ndarray (K,)
        Times, s.
    x, xd, xdd : ndarray (K, 2)
        Position (m), velocity (m/s), acceleration (m/s²).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(6.5, 6.5), sharex=True)
    for ax, y, lab in zip(axes, (x, xd, xdd), ("position (m)", "velocity (m/s)", "acceleration (m/s²)")):
        ax.plot(t, y[:, 0], label="x")
        ax.plot(t, y[:, 1], label="y")
        ax.set_ylabel(lab)
    axes[0].legend()
    axes[-1].set_xlabel("time (s)")
    for ax, tag in zip(axes, "abc"):
        ax.set_title(f"({tag})", loc="left", fontsize=9)
    fig.tight_layout()
    return fig


def plot_joints(results: dict):
    """Fig. E.4: joint positions of the CLIK for each method.

    Parameters
    ----------
    results : dict
        Method name -> CLIKResult.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    n = next(iter(results.values())).q.shape[1]
    fig, axes = plt.subplots(n, 1, figsize=(6.5, 2.2 * n), sharex=True)
    for name, r in results.items():
        for i, ax in enumerate(axes):
            ax.plot(r.t, np.degrees(r.q[:, i]), label=name)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"q_r{i + 1} (deg)")
        ax.set_title(f"({'abc'[i]}) joint {i + 1}", loc="left", fontsize=9)
    axes[0].legend()
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return fig


def plot_deflections(t, deflections: dict, ee_y: dict):
    """Fig. E.5: link-tip deflections and end-effector y position per method.

    Parameters
    ----------
    t : ndarray (K,)
        Times, s.
    deflections : dict
        Method -> (K, n) tip deflections w_ie, m.
    ee_y : dict
        Method -> (K,) flexible end-effector y position, m.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    n = next(iter(deflections.values())).shape[1]
    fig, axes = plt.subplots(n + 1, 1, figsize=(6.5, 2.0 * (n + 1)), sharex=True)
    for name, w in deflections.items():
        for i in range(n):
            axes[i].plot(t, 1e3 * w[:, i], label=name, lw=1)
        axes[n].plot(t, ee_y[name], label=name, lw=1)
    for i in range(n):
        axes[i].set_ylabel(f"w_{i + 1}e (mm)")
        axes[i].set_title(f"({'abcd'[i]}) link {i + 1} deflection", loc="left", fontsize=9)
    axes[n].set_ylabel("y_EE (m)")
    axes[n].set_title(f"({'abcd'[n]}) end-effector y position", loc="left", fontsize=9)
    axes[0].legend(ncol=3, fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return fig
