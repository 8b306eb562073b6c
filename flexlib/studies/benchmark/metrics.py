"""Benchmark metrics of one closed-loop run (Beyond the thesis).

All from the simulated tip path (flexible kinematics (C.4) of the truth model) and the applied joint torques:

* ``settling_time_s``: first time after which the tip stays within ``SETTLE_TOL_M`` = 1 mm of the tip target
  (the rigid forward kinematics of the final reference) until the end; NaN if it never settles;
* ``vibration_settling_s``: the same to within 1 mm of the tip's own final rest position (mean of the last
  0.5 s), i.e. the vibration decay regardless of a static offset;
* ``overshoot_pct``: largest excursion of the tip past the target along the move direction, % of the move;
* ``residual_rms_m``: RMS of the tip's deviation from its own mean after the move (vibration, static offset
  removed); ``final_error_m``: mean tip distance from the target over the last 0.5 s (static error);
* ``tracking_rms_m``: RMS tip distance from the reference's rigid tip path during the move;
* ``peak_torque_nm``: largest |τ_i|; ``peak_torque_ratio``: largest |τ_i| / limit_i; ``rms_torque_nm``: RMS of
  the torque vector norm; ``saturation_s``: time any joint spends at its limit;
* ``energy_j``: ∫ Σ |τ_i q̇_i| dt (positive mechanical work of the motors);
* ``stable``: the run finished with a finite, bounded state.
"""
from __future__ import annotations

import numpy as np

__all__ = ["SETTLE_TOL_M", "compute_metrics", "METRIC_NAMES"]

SETTLE_TOL_M = 1e-3

METRIC_NAMES = ("settling_time_s", "vibration_settling_s", "overshoot_pct", "residual_rms_m", "final_error_m", "tracking_rms_m",
                "peak_torque_nm", "peak_torque_ratio", "rms_torque_nm", "saturation_s", "energy_j")


def compute_metrics(t, tip, ref, tau, qd_r, limits) -> dict:
    """Metrics of one run (see the module docstring).

    Parameters
    ----------
    t : ndarray (K,)
        Sample times, s.
    tip : ndarray (K, 2)
        Tip positions of the truth model, m.
    ref : Reference
        The task's reference (tip path and target, move end).
    tau : ndarray (K, n)
        Applied joint torques, N m.
    qd_r : ndarray (K, n)
        Joint rates, rad/s.
    limits : ndarray (n,)
        Torque limits, N m.

    Returns
    -------
    dict
        Metric name -> float. Beyond the thesis.
    """
    Ts = float(t[1] - t[0])
    err = np.linalg.norm(tip - ref.tip_target, axis=1)
    outside = np.nonzero(err > SETTLE_TOL_M)[0]
    if outside.size == 0:
        settle = 0.0
    elif outside[-1] == t.size - 1:
        settle = float("nan")
    else:
        settle = float(t[outside[-1] + 1])
    rest = tip[t >= t[-1] - 0.5].mean(axis=0)
    out_v = np.nonzero(np.linalg.norm(tip - rest, axis=1) > SETTLE_TOL_M)[0]
    vib_settle = 0.0 if out_v.size == 0 else (float("nan") if out_v[-1] == t.size - 1 else float(t[out_v[-1] + 1]))
    after = t >= ref.move_end_s
    if ref.kind == "impulse":
        after = t >= 0.0
    move = tip[-1] - tip[0] if ref.kind != "impulse" else np.zeros(2)
    dist = float(np.linalg.norm(ref.tip_target - ref.tip[0]))
    if dist > 1e-9:
        u = (ref.tip_target - ref.tip[0]) / dist
        past = (tip[after] - ref.tip_target) @ u
        overshoot = float(max(0.0, past.max()) / dist * 100) if past.size else 0.0
    else:
        overshoot = float(np.max(err) * 1000) if ref.kind == "impulse" else 0.0  # impulse: peak deviation, mm
    window = tip[after]
    residual = float(np.sqrt(np.mean(np.sum((window - window.mean(axis=0)) ** 2, axis=1)))) if window.size else 0.0
    last = t >= t[-1] - 0.5
    moving = (t <= ref.move_end_s) if ref.move_end_s > 0 else np.ones_like(t, dtype=bool)
    track = float(np.sqrt(np.mean(np.sum((tip[moving] - ref.tip[moving]) ** 2, axis=1))))
    sat = np.any(np.abs(tau) >= limits * (1 - 1e-9), axis=1)
    power = np.sum(np.abs(tau * qd_r), axis=1)
    _ = move
    return {
        "settling_time_s": settle,
        "vibration_settling_s": vib_settle,
        "overshoot_pct": overshoot,
        "residual_rms_m": residual,
        "final_error_m": float(np.mean(err[last])),
        "tracking_rms_m": track,
        "peak_torque_nm": float(np.max(np.abs(tau))),
        "peak_torque_ratio": float(np.max(np.abs(tau) / limits)),
        "rms_torque_nm": float(np.sqrt(np.mean(np.sum(tau**2, axis=1)))),
        "saturation_s": float(np.sum(sat[:-1]) * Ts),
        "energy_j": float(np.sum(power[:-1]) * Ts),
    }
