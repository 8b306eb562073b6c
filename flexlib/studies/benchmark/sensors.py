"""The benchmark's sensors: the virtual lab's encoders and IMUs, and one ideal signal, the link-end inclinations.

The measurement row is ``[q (n), q̇ (n), θ (n), a (3n), ω (3n)]``. From the sensor models of Paper D's virtual lab
(:class:`flexlib.virtual_lab.paper_d.SensorSuite`, seeded per case): ``q`` the joint encoders (one 20-bit motor
count through the gear), ``q̇`` the difference of two encoder readings over the sample, ``a`` and ``ω`` the STIM300
accelerometers and gyros at the IMU offsets of Sec. D.4 (flexible truth kinematics, white noise, Gauss-Markov and
turn-on bias; ``noise_scale`` multiplies every IMU error, the robustness grid's ``"noise_x3"``). The joint-space
controllers read ``q``, ``q̇``; the compensated cascade also the raw IMU channels, through its own streaming
estimator (D.4)-(D.11). ``θ``, the absolute inclination of every link's end (``C q`` of
:func:`flexlib.control.linear.inclination_matrix`), is ideal: it is what the model-based controllers (LQR,
composite, MPC) read besides the encoders. Two sensor-only replacements were tried (22 Dec 2026, with the filters
reading ``[q, θ]`` as they do now, on five probe cases: the 5 s joint move, ``cart_long``, the tip impulse and the
circle with 1 kg from ``D_start``, and the joint move with 2 kg from ``raised``) and fail. Paper D's fused
inclination (D.5)-(D.11), the measured joint motion's acceleration subtracted, τ = 0.5 s: the MPC leaves the
bounded region on all five, the LQR on two and ends 0.6 m off on a third, although on the joint move the fused
angle stays within 2-4 mrad of the truth (with the rigid computed torque and with the LQR): errors of that size, a
bias and the elastic accelerations that (D.7)-(D.11) do not subtract, are large against the modal deflections the
filters infer from θ; why the MPC diverges on them is not yet analysed. The
gyros' in-plane rates in the filter instead of θ (measurement ``C q̇``, 2e-3 rad/s): both unbounded on all five,
not yet understood (the gyro readings agree with ``C q̇`` to about 1e-3 rad/s, so it is no sign or scale error).
A model-based estimator of the accelerometers themselves is the open step. Beyond the thesis.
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
    suite, row, slog, C = P
    _suite_sense(k, y, suite, S, row, slog)
    n = C.shape[0]
    N = y.size // 2
    for i in range(n):
        out[i] = row[i]                      # encoder
        out[n + i] = row[n + i]              # encoder difference
        s = 0.0
        for j in range(N):
            s += C[i, j] * y[j]
        out[2 * n + i] = s                   # ideal link-end inclination
    for i in range(6 * n):
        out[3 * n + i] = row[2 * n + i]      # accelerometers and gyros


class BenchmarkSensors:
    """Encoders, IMUs and the ideal inclinations for one benchmark case (module docstring). Beyond the thesis.

    Parameters
    ----------
    model : AssumedModesModel
        Truth model.
    inclination : ndarray (n, N)
        Map q -> link-end inclinations.
    n_samples : int
        Samples of the run (noise is pre-drawn).
    Ts : float
        Sample period, s.
    seed : int
        Noise seed.
    noise_scale : float
        Factor on every IMU error (>= 0; 1: the STIM300 of :func:`flexlib.lab.stim300`).
    """

    def __init__(self, model, inclination, n_samples: int, Ts: float, seed: int, noise_scale: float = 1.0):
        if not (np.isfinite(noise_scale) and noise_scale >= 0):
            raise ValueError(f"noise_scale must be a finite factor >= 0, got {noise_scale!r}")
        self.n = n = model.n_links
        self.suite = SensorSuite(model, n_samples, Ts, seed, noise_scale=noise_scale)
        ss = self.suite.step
        C = np.ascontiguousarray(inclination, dtype=float)
        self.step = Step(_bench_sense, (ss.params, np.zeros(ss.n_out), np.zeros(ss.n_log), C), ss.state, 9 * n, 0)
        self.layout = (("q", n), ("qd", n), ("incl", n), ("imu_accel", 3 * n), ("imu_gyro", 3 * n))

    def reset(self) -> None:
        """Restart the rate differences of the IMU suite. Beyond the thesis.

        Returns
        -------
        None
        """
        self.suite.reset()

    def unpack(self, row: np.ndarray) -> dict:
        """``q``, ``qd``, ``incl`` (n,), ``imu_accel``, ``imu_gyro`` (n, 3) for a Python controller. Beyond the thesis.

        Parameters
        ----------
        row : ndarray (9n,)
            Measurement row.

        Returns
        -------
        dict
        """
        n = self.n
        return {"q": row[:n].copy(), "qd": row[n:2 * n].copy(), "incl": row[2 * n:3 * n].copy(),
                "imu_accel": row[3 * n:6 * n].reshape(n, 3).copy(), "imu_gyro": row[6 * n:9 * n].reshape(n, 3).copy()}
