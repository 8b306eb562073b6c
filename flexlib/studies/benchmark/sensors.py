"""The benchmark's sensors: ideal joint encoders, rates and link-end inclinations, plus the virtual lab's IMUs.

The measurement row is ``[q (n), q̇ (n), θ (n), a (3n), ω (3n)]``: the first three are the ideal quantities of
:class:`flexlib.control.loop.JointSensor` (what the joint-space controllers read), the last two the STIM300
accelerometers and gyros of Paper D's virtual lab (:class:`flexlib.virtual_lab.paper_d.SensorSuite`: flexible
truth kinematics at the IMU offsets of Sec. D.4, white noise, Gauss-Markov bias, turn-on bias), which the
compensated cascade reads through the streaming estimator (D.4)-(D.11) — no perfect inclination. Beyond the thesis.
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
    C, suite, row, slog = P
    _suite_sense(k, y, suite, S, row, slog)
    n = C.shape[0]
    N = y.size // 2
    for i in range(n):
        out[i] = y[i]
        out[n + i] = y[N + i]
        s = 0.0
        for j in range(N):
            s += C[i, j] * y[j]
        out[2 * n + i] = s
    for i in range(6 * n):
        out[3 * n + i] = row[2 * n + i]


class BenchmarkSensors:
    """Ideal q, q̇, θ and simulated IMUs for one benchmark case (module docstring). Beyond the thesis.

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
    """

    def __init__(self, model, inclination, n_samples: int, Ts: float, seed: int):
        self.n = n = model.n_links
        self.suite = SensorSuite(model, n_samples, Ts, seed)
        ss = self.suite.step
        C = np.ascontiguousarray(inclination, dtype=float)
        self.step = Step(_bench_sense, (C, ss.params, np.zeros(ss.n_out), np.zeros(ss.n_log)), ss.state, 9 * n, 0)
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
