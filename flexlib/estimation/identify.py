"""Identification of the lumped beam parameters from recorded tip motion, Paper B Eqs. (B.12), (B.13), (B.20)-(B.23).

Static stiffness from a known end load (B.12) and its split over segments (B.13); oscillation frequency from a
track (FFT with interpolated peak, zero crossings, or a damped-sine least-squares fit); logarithmic decrement
(B.20) and damping ratio (B.21); damping coefficient (B.22, as printed and in a dimensionally consistent form);
segment damping with the tuning factor beta (B.23), and a tuner that picks beta so that the linearised LPM has
the recorded damping ratio.

Every function checks its input: times must be finite and strictly increasing, signals finite (a NaN in a
recording raises ``ValueError`` naming the array), parameters positive.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize, signal

from flexlib.models.beam import G
from flexlib.checks import count, nonnegative, positive

__all__ = [
    "check_track", "stiffness_from_static", "segment_stiffness", "log_decrement", "damping_ratio",
    "damping_coefficient_thesis", "damping_coefficient", "segment_damping", "oscillation_about_mean",
    "peaks", "decay_from_peaks", "frequency_fft", "frequency_zero_crossings", "fit_damped_sine", "tune_beta",
]


def check_track(t, y, name: str = "y"):
    """Return (t, y) as float arrays after checking a recording; raise ``ValueError`` naming what is wrong. Beyond the thesis (input validation for the Sec. B.3 identification).

    Parameters
    ----------
    t : array_like
        Sample times, s (strictly increasing).
    y : array_like
        Recorded signal, same length as ``t``.

    name : str
        Name of the signal used in error messages.

    Examples
    --------
    >>> t = np.arange(10) * 0.1
    >>> y = np.sin(t); y[3] = np.nan
    >>> check_track(t, y, "tip_y_m")
    Traceback (most recent call last):
    ...
    ValueError: tip_y_m contains 1 NaN/inf sample(s) (first at index 3)
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if t.ndim != 1 or y.ndim != 1 or t.size != y.size:
        raise ValueError(f"time and {name} must be 1-D arrays of equal length, got {t.shape} and {y.shape}")
    if t.size < 8:
        raise ValueError(f"{name}: need at least 8 samples, got {t.size}")
    for arr, what in ((t, "time"), (y, name)):
        bad = ~np.isfinite(arr)
        if bad.any():
            raise ValueError(f"{what} contains {int(bad.sum())} NaN/inf sample(s) "
                             f"(first at index {int(np.argmax(bad))})")
    if np.any(np.diff(t) <= 0):
        raise ValueError("time must be strictly increasing")
    return t, y


# --- stiffness ------------------------------------------------------------------------------------------------
def stiffness_from_static(deflection_m: float, length: float, tip_mass_kg: float | None = None,
                          force: float | None = None, g: float = G) -> float:
    """Total equivalent stiffness k_tE = F_E L / delta_thetaE = 2 F_E L^2 / (3 delta_vE), Eq. (B.12), N m/rad.

    The second form follows from the first with the Euler-Bernoulli end-load relations (B.3), (B.4):
    delta_theta = 3 delta_v / (2 L). Give the end load as ``tip_mass_kg`` (weight m g) or ``force`` (N).

    Parameters
    ----------
    deflection_m : float
        Measured static tip deflection delta_vE under the end load, m (> 0).
    length : float
        Beam length L, m (> 0).
    tip_mass_kg : float, optional
        End load as a mass, kg; give this or ``force``.
    force : float, optional
        End load F_E, N; give this or ``tip_mass_kg``.
    g : float
        Gravitational acceleration, m/s².

    Examples
    --------
    >>> round(stiffness_from_static(0.0403, 2.32, tip_mass_kg=4.5), 1)
    3930.6
    """
    d = positive("deflection_m", deflection_m)
    L = positive("length", length)
    if (tip_mass_kg is None) == (force is None):
        raise ValueError("give exactly one of tip_mass_kg or force")
    F = positive("force", force) if force is not None else positive("tip_mass_kg", tip_mass_kg) * g
    return 2.0 * F * L ** 2 / (3.0 * d)


def segment_stiffness(k_tE: float, n_segments: int) -> float:
    """Segment stiffness k_E = n_s k_tE, Eq. (B.13), N m/rad.

    Parameters
    ----------
    k_tE : float
        Total equivalent stiffness, N m/rad (> 0).
    n_segments : int
        Number of LPM segments n_s (>= 1).
    """
    return count("n_segments", n_segments) * positive("k_tE", k_tE)


# --- damping --------------------------------------------------------------------------------------------------
def log_decrement(a_1: float, a_n: float, n_periods: float) -> float:
    """Logarithmic decrement delta = (1/n) ln(A_1 / A_n), Eq. (B.20).

    A_1 and A_n are amplitudes ``n_periods`` periods apart (the thesis's wording "successive amplitudes n
    periods apart").

    Parameters
    ----------
    a_1 : float
        First amplitude (> 0).
    a_n : float
        Amplitude ``n_periods`` later (0 < a_n < a_1).
    n_periods : float
        Number of periods between the two (> 0).

    Examples
    --------
    >>> round(log_decrement(1.0, math.exp(-0.5), 10), 6)
    0.05
    """
    a_1 = positive("a_1", a_1)
    a_n = positive("a_n", a_n)
    n = positive("n_periods", n_periods)
    if not a_n < a_1:
        raise ValueError(f"a_n must be smaller than a_1 for a decaying oscillation (0 < a_n < a_1 = {a_1}), "
                         f"got a_n = {a_n}")
    return math.log(a_1 / a_n) / n


def damping_ratio(log_dec: float) -> float:
    """Damping ratio zeta = 1 / sqrt(1 + (2 pi / delta)^2), Eq. (B.21).

    Parameters
    ----------
    log_dec : float
        Logarithmic decrement delta (> 0).

    Examples
    --------
    >>> z = 0.02; d = 2 * math.pi * z / math.sqrt(1 - z * z)
    >>> round(damping_ratio(d), 12)
    0.02
    """
    d = positive("log_dec", log_dec)
    return 1.0 / math.sqrt(1.0 + (2.0 * math.pi / d) ** 2)


def damping_coefficient_thesis(zeta: float, freq_hz: float) -> float:
    """c_tE = 2 zeta omega_d with omega_d = 2 pi f_E, Eq. (B.22) *as printed* -- unit 1/s, not N m s/rad.

    Kept to reproduce the thesis's c_tE = 0.08; see :func:`damping_coefficient` for the consistent form.

    Parameters
    ----------
    zeta : float
        Damping ratio (> 0).
    freq_hz : float
        Damped frequency f_E, Hz (> 0).
    """
    return 2.0 * nonnegative("zeta", zeta) * 2.0 * math.pi * positive("freq_hz", freq_hz)


def damping_coefficient(zeta: float, stiffness: float, freq_hz: float) -> float:
    """Rotational damping coefficient c = 2 zeta sqrt(k J) = 2 zeta k / omega_n, N m s/rad (corrected Eq. (B.22)).

    For a single-degree-of-freedom oscillator J phi'' + c phi' + k phi = 0, zeta = c / (2 sqrt(k J)) and
    omega_n^2 = k / J. ``freq_hz`` is the measured (damped) frequency; omega_n = omega_d / sqrt(1 - zeta^2).

    Parameters
    ----------
    zeta : float
        Damping ratio (> 0).
    stiffness : float
        Rotational stiffness k, N m/rad (> 0).
    freq_hz : float
        Natural frequency f_n, Hz (> 0).

    Examples
    --------
    >>> round(damping_coefficient(0.01, 4000.0, 3.0), 4)    # 2 * 0.01 * 4000 / (2 pi 3) * sqrt(1 - 1e-4)
    4.2439
    """
    z = nonnegative("zeta", zeta)
    if z >= 1:
        raise ValueError(f"zeta must be < 1 for an oscillating record, got {z}")
    w_n = 2.0 * math.pi * positive("freq_hz", freq_hz) / math.sqrt(1.0 - z * z)
    return 2.0 * z * positive("stiffness", stiffness) / w_n


def segment_damping(c_tE: float, n_segments: int, beta: float) -> float:
    """Segment damping c_E = beta n_s c_tE, Eq. (B.23), N m s/rad.

    Parameters
    ----------
    c_tE : float
        Total damping coefficient, N m s/rad (>= 0).
    n_segments : int
        Number of LPM segments n_s (>= 1).
    beta : float
        Tuning factor beta (> 0).
    """
    return nonnegative("beta", beta) * count("n_segments", n_segments) * nonnegative("c_tE", c_tE)


# --- signal analysis ------------------------------------------------------------------------------------------
def oscillation_about_mean(t, y, tail_fraction: float = 0.3):
    """The track minus its final mean (the mean of the last ``tail_fraction`` of the record), (t, y - y_end). Beyond the thesis (pre-processing for Eqs. (B.20)-(B.21)).

    Parameters
    ----------
    t : array_like
        Sample times, s (strictly increasing).
    y : array_like
        Recorded signal, same length as ``t``.

    tail_fraction : float
        Fraction of the record (at its end) whose mean is taken as the rest position, in (0, 1).
    """
    t, y = check_track(t, y)
    if not 0 < tail_fraction <= 1:
        raise ValueError(f"tail_fraction must be in (0, 1], got {tail_fraction}")
    return t, y - y[int(len(y) * (1 - tail_fraction)):].mean()


def peaks(t, y, min_period_s: float = 0.05, prominence: float | None = None):
    """Times and heights of the local maxima of an oscillation y(t) (scipy.signal.find_peaks). Beyond the thesis (the amplitudes A_1, A_n of Eq. (B.20)).

    Peaks are refined by a parabola through the three samples around each maximum.

    Parameters
    ----------
    t : array_like
        Sample times, s (strictly increasing).
    y : array_like
        Recorded signal, same length as ``t``.

    min_period_s : float
        Smallest time between two peaks, s (> 0).
    prominence : float, optional
        Minimum peak prominence in the units of ``y`` (default: a fraction of the signal range).
    """
    t, y = check_track(t, y)
    dt = float(np.median(np.diff(t)))
    distance = max(1, int(positive("min_period_s", min_period_s) / dt))
    if prominence is None:
        prominence = 0.02 * float(np.ptp(y))
    idx, _ = signal.find_peaks(y, distance=distance, prominence=prominence)
    idx = idx[(idx > 0) & (idx < len(y) - 1)]
    y0, y1, y2 = y[idx - 1], y[idx], y[idx + 1]
    den = y0 - 2 * y1 + y2
    shift = np.where(den != 0, 0.5 * (y0 - y2) / np.where(den != 0, den, 1.0), 0.0)
    return t[idx] + shift * dt, y1 - 0.25 * (y0 - y2) * shift


def decay_from_peaks(t, y, n_periods: int | None = None):
    """Frequency, log decrement (B.20) and damping ratio (B.21) from the peaks of an oscillation. Eqs. (B.20)-(B.21).

    The amplitude of period k is half the drop from the k-th maximum to the following minimum, which removes
    any constant offset (the record need not be centred exactly); an exponential decay keeps its log-slope.
    Uses the amplitudes ``n_periods`` apart (thesis form, A_1 and A_n) or, by default, a straight-line fit of
    ln(A_k) over all periods (less sensitive to noise). Returns a dict with ``freq_hz``, ``log_dec``, ``zeta``,
    ``n_peaks``.

    Parameters
    ----------
    t : array_like
        Sample times, s (strictly increasing).
    y : array_like
        Recorded signal, same length as ``t``.

    n_periods : int, optional
        Use the amplitudes this many periods apart (thesis form of Eq. (B.20)); default a log-linear fit of all
        peaks.
    """
    tp, yp = peaks(t, y)
    tv, yv = peaks(t, -np.asarray(y, float))
    amps, times = [], []
    for tk, yk in zip(tp, yp):
        after = np.nonzero(tv > tk)[0]
        if after.size:
            amps.append(0.5 * (yk + yv[after[0]]))
            times.append(tk)
    amps, times = np.array(amps), np.array(times)
    if amps.size < 3 or np.any(amps <= 0):
        raise ValueError(f"need at least 3 clear oscillation periods to estimate a decay, found {amps.size}")
    period = float(np.mean(np.diff(times)))
    if n_periods is None:
        slope = np.polyfit(np.arange(amps.size), np.log(amps), 1)[0]
        d = -slope
    else:
        n = int(n_periods)
        if not 1 <= n < amps.size:
            raise ValueError(f"n_periods must be in [1, {amps.size - 1}] for this record, got {n_periods}")
        d = log_decrement(amps[0], amps[n], n)
    return {"freq_hz": 1.0 / period, "log_dec": d, "zeta": damping_ratio(d) if d > 0 else 0.0,
            "n_peaks": int(amps.size)}


def frequency_fft(t, y, pad_factor: int = 8, resample: bool = False) -> float:
    """Dominant frequency of y(t), Hz: Hann-windowed, zero-padded FFT with a parabolic fit of the log peak. Beyond the thesis (the thesis reads f_E off the track, Sec. B.3.2).

    The samples must be uniformly spaced; with ``resample=True`` a record with gaps (skipped camera frames) is
    first interpolated linearly onto a uniform grid at the median time step.

    Parameters
    ----------
    t : array_like
        Sample times, s (strictly increasing).
    y : array_like
        Recorded signal, same length as ``t``.

    pad_factor : int
        Zero padding as a multiple of the record length (>= 1).
    resample : bool
        Resample a record with skipped frames onto a uniform grid first.
    """
    t, y = check_track(t, y)
    dt = np.diff(t)
    if np.ptp(dt) > 1e-3 * np.mean(dt):
        if not resample:
            raise ValueError("frequency_fft needs uniformly sampled data (time steps vary by > 0.1 %); "
                             "pass resample=True to interpolate over gaps")
        step = float(np.median(dt))
        grid = np.arange(t[0], t[-1] + 0.5 * step, step)
        t, y = grid, np.interp(grid, t, y)
        dt = np.diff(t)
    y = (y - y.mean()) * np.hanning(y.size)
    nfft = int(2 ** math.ceil(math.log2(y.size * max(1, int(pad_factor)))))
    spec = np.abs(np.fft.rfft(y, nfft))
    freqs = np.fft.rfftfreq(nfft, float(np.mean(dt)))
    i = int(np.argmax(spec[1:]) + 1)
    if 1 <= i < spec.size - 1:
        a, b, c = np.log(spec[i - 1: i + 2] + 1e-300)
        p = 0.5 * (a - c) / (a - 2 * b + c)
    else:
        p = 0.0
    return float(freqs[i] + p * (freqs[1] - freqs[0]))


def frequency_zero_crossings(t, y) -> float:
    """Mean frequency from the upward zero crossings of y(t) (linearly interpolated), Hz. Beyond the thesis (a second estimate of f_E, Sec. B.3.2).

    Parameters
    ----------
    t : array_like
        Sample times, s (strictly increasing).
    y : array_like
        Recorded signal, same length as ``t``.
    """
    t, y = check_track(t, y)
    i = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    if i.size < 2:
        raise ValueError(f"need at least 2 upward zero crossings, found {i.size}")
    tc = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return float((i.size - 1) / (tc[-1] - tc[0]))


def fit_damped_sine(t, y, freq_guess_hz: float | None = None):
    """Least-squares fit y = A exp(-zeta w_n t') cos(w_d t' + phi) + y_0 (scipy.optimize.curve_fit). Beyond the thesis (cross-check of Eqs. (B.20)-(B.21)).

    t' = t - t[0]. Returns a dict with ``freq_hz`` (damped), ``zeta``, ``amplitude``, ``phase``, ``offset`` and
    ``rms_residual``.

    Parameters
    ----------
    t : array_like
        Sample times, s (strictly increasing).
    y : array_like
        Recorded signal, same length as ``t``.

    freq_guess_hz : float, optional
        Starting frequency, Hz (default from :func:`frequency_fft`).
    """
    t, y = check_track(t, y)
    tt = t - t[0]
    f0 = frequency_fft(t, y, resample=True) if freq_guess_hz is None else positive("freq_guess_hz", freq_guess_hz)
    y0 = float(np.mean(y[len(y) // 2:]))
    A0 = float(np.max(np.abs(y - y0)))
    w0 = 2 * math.pi * f0
    ph0 = math.atan2(-(y[1] - y[0]) / (tt[1] - tt[0]) / w0, (y[0] - y0))

    def model(x, A, f, z, ph, off):
        wd = 2 * math.pi * f
        wn = wd / math.sqrt(max(1e-12, 1 - z * z))
        return A * np.exp(-z * wn * x) * np.cos(wd * x + ph) + off

    best = None
    for z0 in (0.002, 0.01, 0.05):
        for ph in (ph0, ph0 + math.pi):
            try:
                p, _ = optimize.curve_fit(model, tt, y, p0=[A0, f0, z0, ph, y0],
                                          bounds=([0, 0.5 * f0, 0, -10, -np.inf], [10 * A0 + 1e-12, 2 * f0, 0.9, 10,
                                                                                   np.inf]), maxfev=5000)
            except RuntimeError:
                continue
            r = float(np.sqrt(np.mean((model(tt, *p) - y) ** 2)))
            if best is None or r < best[1]:
                best = (p, r)
    if best is None:
        raise RuntimeError("damped-sine fit did not converge")
    p, r = best
    return {"amplitude": p[0], "freq_hz": p[1], "zeta": p[2], "phase": p[3], "offset": p[4], "rms_residual": r}


# --- beta tuning ----------------------------------------------------------------------------------------------
def tune_beta(beam, n_segments: int, k_tE: float, c_tE: float, zeta_target: float, tip_mass_kg: float = 0.0,
              tip_inertia: float = 0.0, bracket=(1e-6, 1.0), **lpm_kwargs) -> float:
    """Tuning factor beta of Eq. (B.23) that gives the LPM's first mode the damping ratio ``zeta_target``.

    The thesis tuned beta by eye against the recording; here the first mode of the linearised model
    (:meth:`flexlib.lpm.LumpedBeam.damped_modes`) is matched with a root finder. In the lightly damped range the
    modal damping is proportional to beta, so the answer is unique.

    Parameters
    ----------
    beam : Beam
        The beam (``fl.lab.paper_b_beam()``).
    n_segments : int
        Number of LPM segments n_s (>= 1).
    k_tE : float
        Total equivalent stiffness, N m/rad.
    c_tE : float
        Total damping coefficient of Eq. (B.22), N m s/rad.
    zeta_target : float
        Damping ratio the first LPM mode should have (> 0).
    tip_mass_kg : float
        Tip body mass, kg.
    tip_inertia : float
        Tip body rotary inertia, kg m².
    bracket : tuple of 2 float
        Search interval for beta.
    **lpm_kwargs
        Further arguments of :class:`flexlib.lpm.LumpedBeam`.
    """
    from flexlib.models.lpm import LumpedBeam

    z_t = positive("zeta_target", zeta_target)
    c_tE = positive("c_tE", c_tE)

    def zeta(beta):
        lb = LumpedBeam.from_identified(beam, n_segments, k_tE, c_tE, beta, tip_mass_kg=tip_mass_kg,
                                        tip_inertia=tip_inertia, **lpm_kwargs)
        f_d, z = lb.damped_modes()
        return float(z[0]) if z.size else 1.0

    lo, hi = (positive("bracket[0]", bracket[0]), positive("bracket[1]", bracket[1]))
    if zeta(lo) > z_t:
        raise ValueError(f"zeta_target={z_t} is below the damping at beta={lo}; lower bracket[0]")
    while zeta(hi) < z_t:           # widen the bracket upwards until the first mode is damped enough
        lo, hi = hi, 2.0 * hi
        if hi > 1e12:
            raise ValueError(f"zeta_target={z_t} not reachable with beta <= 1e12")
    return float(optimize.brentq(lambda b: zeta(b) - z_t, lo, hi, xtol=1e-12, rtol=1e-10))
