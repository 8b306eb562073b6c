"""The benchmark's sensors: the virtual lab's encoders and IMUs, nothing ideal.

The measurement row is ``[q (n), q̇ (n), ω (n), a (3n), g (3n)]``, all from the sensor models of Paper D's virtual
lab (:class:`flexlib.virtual_lab.paper_d.SensorSuite`, seeded per case): ``q`` the joint encoders (one 20-bit motor
count through the gear), ``q̇`` the difference of two encoder readings over the sample, ``a`` and ``g`` the STIM300
accelerometers and gyros at the IMU offsets of Sec. D.4 (flexible truth kinematics, white noise, Gauss-Markov and
turn-on bias; ``noise_scale`` multiplies every IMU error, the robustness grid's ``"noise_x3"``), and ``ω`` each
link's in-plane gyro rate (the x channel of ``g``, :func:`flexlib.control.linear.imu_rate_matrix`). The joint-space
controllers read ``q``, ``q̇``; the compensated cascade also the accelerometers and gyros, through its own
streaming estimator (D.4)-(D.11); the model-based ones (LQR, composite, MPC) read ``q`` and ``ω`` through their
Kalman filters, which infer the elastic deflection from the design model's dynamics.

Until 22 Dec 2026 the model-based controllers read an ideal link-end inclination ``θ = C q`` instead of ``ω``.
Two sensor-only replacements of θ were tried first (on five probe cases: the 5 s joint move, ``cart_long``, the
tip impulse and the circle with 1 kg from ``D_start``, and the joint move with 2 kg from ``raised``): Paper D's
fused inclination (D.5)-(D.11) with the measured joint motion's acceleration subtracted (τ = 0.5 s) leaves the MPC
unbounded on all five and the LQR on two, although on the joint move it stays within 2-4 mrad of the truth (why
the MPC diverges on errors of that size is not analysed); the gyro rates with the STIM300's noise (2e-3 rad/s) in
the filter diverge on all five through observation spillover of the truth's unmodelled third mode (with a
two-modes-per-link truth the same design is stable), which the detuned gyro noise of
:data:`flexlib.control.linear.KALMAN_SIGMAS` removes. Beyond the thesis.
"""
from __future__ import annotations

import zlib

import numba
import numpy as np

from flexlib.control.loop import Step
from flexlib.virtual_lab.paper_d_sensors import SensorSuite, _suite_sense

__all__ = ["BenchmarkSensors", "case_seed"]


def case_seed(*parts) -> int:
    """A seed that is the same in every process for the same case (CRC-32 of its description). Beyond the thesis.

    Parameters
    ----------
    *parts : object
        The case's description (controller, task, payload, configuration, truth ...).

    Returns
    -------
    int
    """
    return zlib.crc32(repr(parts).encode())


@numba.njit(cache=True)
def _bench_sense(k, y, P, S, out, log):
    suite, row, slog = P
    _suite_sense(k, y, suite, S, row, slog)
    n = (row.size - 2) // 8
    for i in range(n):
        out[i] = row[i]                      # encoder
        out[n + i] = row[n + i]              # encoder difference
        out[2 * n + i] = row[5 * n + 3 * i]  # gyro x: the in-plane rate at the IMU
    for i in range(6 * n):
        out[3 * n + i] = row[2 * n + i]      # accelerometers and gyros


class BenchmarkSensors:
    """Encoders and IMUs for one benchmark case (module docstring). Beyond the thesis.

    Parameters
    ----------
    model : AssumedModesModel
        Truth model.
    n_samples : int
        Samples of the run (noise is pre-drawn).
    Ts : float
        Sample period, s.
    seed : int
        Noise seed.
    noise_scale : float
        Factor on every IMU error (>= 0; 1: the STIM300 of :func:`flexlib.lab.stim300`).
    """

    def __init__(self, model, n_samples: int, Ts: float, seed: int, noise_scale: float = 1.0):
        if not (np.isfinite(noise_scale) and noise_scale >= 0):
            raise ValueError(f"noise_scale must be a finite factor >= 0, got {noise_scale!r}")
        self.n = n = model.n_links
        self.suite = SensorSuite(model, n_samples, Ts, seed, noise_scale=noise_scale)
        ss = self.suite.step
        self.step = Step(_bench_sense, (ss.params, np.zeros(ss.n_out), np.zeros(ss.n_log)), ss.state, 9 * n, 0)
        self.layout = (("q", n), ("qd", n), ("imu_rate", n), ("imu_accel", 3 * n), ("imu_gyro", 3 * n))

    def reset(self) -> None:
        """Restart the rate differences of the IMU suite. Beyond the thesis.

        Returns
        -------
        None
        """
        self.suite.reset()

    def unpack(self, row: np.ndarray) -> dict:
        """``q``, ``qd``, ``imu_rate`` (n,), ``imu_accel``, ``imu_gyro`` (n, 3) for a Python controller. Beyond the thesis.

        Parameters
        ----------
        row : ndarray (9n,)
            Measurement row.

        Returns
        -------
        dict
        """
        n = self.n
        return {"q": row[:n].copy(), "qd": row[n:2 * n].copy(), "imu_rate": row[2 * n:3 * n].copy(),
                "imu_accel": row[3 * n:6 * n].reshape(n, 3).copy(), "imu_gyro": row[6 * n:9 * n].reshape(n, 3).copy()}
