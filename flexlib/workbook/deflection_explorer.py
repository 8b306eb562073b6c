"""Interactive explorer of the deflection estimate of Paper D: τ of (D.6) and the low-pass cut-off vs the truth.

The pipeline is the notebook's: joint-induced acceleration (D.7)-(D.11) at zero gravity subtracted from the
recorded accelerometer, inclination (D.5), complementary filter (D.6) with time constant τ, deflection (D.4),
first-order low-pass at f_c (0.1 Hz in Sec. D.4), compared with the true slope at the IMU of the virtual lab's
flexible arm (``D_joint3_move``). Beyond the thesis (the thesis fixes τ and f_c; the sliders show the trade-off).
"""
from __future__ import annotations

import numpy as np

from flexlib.checks import positive

__all__ = ["estimate_link", "plot_estimate", "explorer"]


def _cols(run, fmt, links=(1, 2, 3)):
    return np.column_stack([np.asarray(run[fmt.format(i)], float) for i in links])


def estimate_link(run, *, tau: float = 0.5, cutoff_hz: float = 0.1, link: int = 3, compensate: bool = True):
    """Low-passed deflection estimate of one link from a recorded run, Eqs. (D.4)-(D.11) and the Sec. D.4 filter.

    Parameters
    ----------
    run : mapping
        Columns of ``D_joint3_move/run_1khz.csv`` (``t_s``, ``q{i}_ref_rad``, ``qd{i}_ref_rad_s``,
        ``qdd{i}_ref_rad_s2``, ``q{i}_enc_rad``, ``imu{i}_a{x,y,z}_m_s2``, ``imu{i}_gx_rad_s``).
    tau : float
        Complementary-filter time constant of (D.6), s (> 0).
    cutoff_hz : float
        Low-pass cut-off, Hz (0 < f_c < Nyquist of the sample rate).
    link : int
        Link 1..3.
    compensate : bool
        Subtract the joint-induced acceleration (D.7)-(D.11) at zero gravity before (D.5).

    Returns
    -------
    (t, raw, lp) : ndarrays (K,)
        Time (s), raw deflection (D.4) and the low-passed estimate of ``link`` (rad).
    """
    from flexlib.estimation import imu
    from flexlib import lab

    if link not in (1, 2, 3):
        raise ValueError(f"link must be 1, 2 or 3, got {link!r}")
    t = np.asarray(run["t_s"], float)
    dt = float(np.median(np.diff(t)))
    tau = positive("tau", tau)
    fc = positive("cutoff_hz", cutoff_hz)
    if fc >= 0.5 / dt:
        raise ValueError(f"cutoff_hz must be below the Nyquist frequency {0.5 / dt:g} Hz, got {cutoff_hz}")
    A = np.stack([_cols(run, f"imu{{}}_a{ax}_m_s2") for ax in "xyz"], axis=-1)
    if compensate:
        Q, QD, QDD = (_cols(run, f) for f in ("q{}_ref_rad", "qd{}_ref_rad_s", "qdd{}_ref_rad_s2"))
        A = A - imu.joint_induced_acceleration(Q, QD, QDD, lab.three_link_arm(2.0).length, lab.IMU_OFFSETS_M)
    th = imu.complementary_filter(imu.inclination(A[..., 1], A[..., 2]), _cols(run, "imu{}_gx_rad_s"), dt, tau)
    d = imu.deflection(th, _cols(run, "q{}_enc_rad"))[:, link - 1]
    return t, d, imu.lowpass(d, dt, fc, x0=d[:200].mean())


def plot_estimate(run, *, tau: float = 0.5, cutoff_hz: float = 0.1, link: int = 3, ax=None):
    """Estimate vs truth for one link, with and without the joint-induced compensation (Figs. D.29, D.30 style).

    Parameters
    ----------
    run : mapping
        Columns of ``D_joint3_move/run_1khz.csv`` incl. ``slope{link}_imu_true_rad``.
    tau : float
        Complementary-filter time constant, s.
    cutoff_hz : float
        Low-pass cut-off, Hz.
    link : int
        Link 1..3.
    ax : matplotlib Axes, optional
        Axes to draw into (default: a new figure).

    Returns
    -------
    (fig, rms_deg) : Figure and the RMS error of the compensated estimate against the true slope, deg.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 3))
    else:
        fig = ax.figure
    truth = np.asarray(run[f"slope{link}_imu_true_rad"], float)
    for comp, style in ((False, ":"), (True, "-")):
        t, _, lp = estimate_link(run, tau=tau, cutoff_hz=cutoff_hz, link=link, compensate=comp)
        ax.plot(t, np.rad2deg(lp), style, label="estimate, " + ("compensated" if comp else "uncompensated"))
    ax.plot(t, np.rad2deg(truth), "k--", label=f"true slope at IMU {link}")
    ax.set(xlabel="time (s)", ylabel=f"link {link} deflection (deg)",
           title=f"τ = {tau:.2g} s, f_c = {cutoff_hz:.2g} Hz")
    ax.legend(fontsize=7)
    rms = float(np.rad2deg(np.sqrt(np.mean((lp - truth) ** 2))))
    return fig, rms


def explorer(run, *, link: int = 3):
    """Sliders for τ and the cut-off that redraw :func:`plot_estimate` (ipywidgets). Beyond the thesis.

    Parameters
    ----------
    run : mapping
        Columns of ``D_joint3_move/run_1khz.csv``.
    link : int
        Link 1..3.

    Returns
    -------
    ipywidgets.interactive
    """
    import ipywidgets as w
    import matplotlib.pyplot as plt

    def show(tau=0.5, cutoff_hz=0.1):
        fig, rms = plot_estimate(run, tau=tau, cutoff_hz=cutoff_hz, link=link)
        fig.axes[0].set_title(f"τ = {tau:.2g} s, f_c = {cutoff_hz:.2g} Hz: RMS error {rms:.3f} deg")
        plt.show()

    return w.interactive(show, tau=w.FloatLogSlider(value=0.5, base=10, min=-1.5, max=1, step=0.1, description="τ (s)"),
                         cutoff_hz=w.FloatLogSlider(value=0.1, base=10, min=-2, max=1, step=0.1,
                                                    description="f_c (Hz)"))
