"""How finely a frequency can be read off a trace sampled on a coarse grid (Paper B's 0.01 s output).

Beyond the thesis. Paper B reports model frequencies (3.42, 3.24, 2.51 Hz) of runs output every 0.01 s
(Sec. B.3.1) without saying how it read them. Counting the peaks of such a trace over a few seconds resolves a
frequency only to a fraction of a per cent: :func:`peak_count_frequencies` gives the spread for a pure tone over
every phase, which bounds what such a reading can tell.
"""
from __future__ import annotations

import numpy as np

from flexlib.checks import count, positive

__all__ = ["peak_count_frequencies"]


def peak_count_frequencies(freq_hz: float, dt: float = 0.01, windows=(3.0, 4.0), n_phase: int = 50) -> np.ndarray:
    """Frequencies that counting the peaks of a sampled cosine gives, over several windows and phases.

    Beyond the thesis.

    Parameters
    ----------
    freq_hz : float
        The true frequency, Hz.
    dt : float, optional
        Sampling step of the trace, s (Paper B: 0.01 s).
    windows : sequence of float, optional
        Lengths of the trace read, s.
    n_phase : int, optional
        Number of phases of the cosine tried per window.

    Returns
    -------
    ndarray
        One estimate ``(peaks - 1) / (t_last_peak - t_first_peak)`` per window and phase.

    Examples
    --------
    >>> est = peak_count_frequencies(2.5)
    >>> bool(est.min() < 2.5 < est.max() and np.ptp(est) < 0.05)
    True
    """
    from scipy.signal import find_peaks

    freq_hz, dt, n_phase = positive("freq_hz", freq_hz), positive("dt", dt), count("n_phase", n_phase)
    out = []
    for T in windows:
        T = positive("windows", T)
        t = np.arange(0.0, T, dt)
        for ph in np.linspace(0.0, 2 * np.pi, n_phase, endpoint=False):
            pk, _ = find_peaks(np.cos(2 * np.pi * freq_hz * t + ph))
            if pk.size < 2:
                raise ValueError(f"windows: a {T} s window holds fewer than two peaks at {freq_hz} Hz")
            out.append((len(pk) - 1) / (t[pk[-1]] - t[pk[0]]))
    return np.array(out)
