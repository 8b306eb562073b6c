"""The one streaming estimator of Paper D's static deflection, Eqs. (D.4)-(D.11), one PLC sample at a time.

Per sample and link i (accelerometer frame of (D.11): y along the link, z across, gyro x out of the plane):

1. subtract the joint-induced acceleration of the planned motion (Eqs. (D.7)-(D.11) at zero gravity, tabulated
   beforehand by :func:`flexlib.imu.joint_induced_acceleration`) from the accelerometer reading;
2. the accelerometer inclination ``θ_a = atan2(a_y, a_z)`` (D.5);
3. the complementary filter ``θ ← α (θ + ω Ts) + (1 - α) θ_a``, ``α = τ / (τ + Ts)`` (D.6), started at θ_a;
4. the deflection ``Δq_i = θ_i - (q_i + θ_{i-1})`` (D.4, θ_0 = 0), optionally wrapped to [-π, π);
5. a first-order low-pass with the exact pole ``β = 1 - exp(-2π f_c Ts)``, started at the first Δq.

Steps 4-5 alone (:func:`deflection_step`) are the estimator fed with an inclination from elsewhere (the
benchmark's ideal inclination). The functions are numba-compiled and allocation free, so a compiled controller
(the cascade of Fig. D.3, :mod:`flexlib.control.cascade`) calls them inside the compiled closed loop
(:mod:`flexlib.control.loop`); :class:`flexlib.control.DeflectionCompensator` and the benchmark's
``InclinationCompensator`` are their Python faces. Beyond the thesis in its form (the thesis gives the equations,
not an implementation).
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["tilt_step", "deflection_step", "complementary_alpha_of", "lowpass_beta"]


def complementary_alpha_of(tau: float, Ts: float) -> float:
    """``α = τ / (τ + Ts)`` of the complementary filter (D.6). Beyond the thesis.

    Parameters
    ----------
    tau : float
        Time constant, s (> 0).
    Ts : float
        Sample period, s (> 0).

    Returns
    -------
    float
    """
    return tau / (tau + Ts)


def lowpass_beta(cutoff_hz: float, Ts: float) -> float:
    """Gain ``β = 1 - exp(-2π f_c Ts)`` of the first-order low-pass ``x ← x + β (u - x)`` (exact pole). Beyond the thesis.

    Parameters
    ----------
    cutoff_hz : float
        Cut-off, Hz.
    Ts : float
        Sample period, s.

    Returns
    -------
    float
    """
    return 1.0 - math.exp(-2 * math.pi * cutoff_hz * Ts)


@numba.njit(cache=True)
def tilt_step(acc, gyr, induced, alpha, Ts, theta, started):
    """(D.5)-(D.6) for every link: accelerometer inclination, complementary filter (in place on ``theta``).

    Parameters
    ----------
    acc : ndarray (3 n,)
        Accelerometer readings [x, y, z] per link (frames of (D.11)), m/s^2.
    gyr : ndarray (3 n,)
        Gyro readings [x, y, z] per link, rad/s (x is the rate in the arm's plane).
    induced : ndarray (n, 3)
        Joint-induced acceleration to subtract (D.7)-(D.11), m/s^2 (zeros: no compensation).
    alpha : float
        Complementary-filter coefficient τ / (τ + Ts).
    Ts : float
        Sample period, s.
    theta : ndarray (n,)
        Filter state θ (absolute link-end inclination), rad; updated.
    started : bool
        False on the first sample (θ starts at θ_a).

    Returns
    -------
    None
    """
    for i in range(theta.size):
        th_a = np.arctan2(acc[3 * i + 1] - induced[i, 1], acc[3 * i + 2] - induced[i, 2])      # (D.5)
        if started:
            theta[i] = alpha * (theta[i] + gyr[3 * i] * Ts) + (1 - alpha) * th_a              # (D.6)
        else:
            theta[i] = th_a


@numba.njit(cache=True)
def deflection_step(theta, q, beta, wrap, lp, started, gain, out):
    """(D.4) and the low-pass: ``Δq_i = θ_i - (q_i + θ_{i-1})``, ``lp ← lp + β (Δq - lp)``; ``out = gain lp``.

    Parameters
    ----------
    theta : ndarray (n,)
        Absolute link-end inclinations, rad.
    q : ndarray (n,)
        Joint angles (encoders), rad.
    beta : float
        Low-pass gain (:func:`lowpass_beta`).
    wrap : bool
        Wrap Δq to [-π, π) before filtering.
    lp : ndarray (n,)
        Low-pass state, rad; updated.
    started : bool
        False on the first sample (the low-pass starts at Δq).
    gain : float
        Fraction of the estimate returned.
    out : ndarray (n,)
        Output Δq̂, rad.

    Returns
    -------
    None
    """
    prev = 0.0
    for i in range(theta.size):
        d = theta[i] - (q[i] + prev)                                                            # (D.4)
        prev = theta[i]
        if wrap:
            d = (d + np.pi) % (2 * np.pi) - np.pi
        if started:
            lp[i] = lp[i] + beta * (d - lp[i])
        else:
            lp[i] = d
        out[i] = gain * lp[i]
