"""flexlib.amm.analysis: spectra of Fig. C.14 and bad input (issue 7, section 2)."""
from __future__ import annotations

import numpy as np
import pytest

from flexlib.models.amm import analysis


def test_spectrum_bins_follow_the_thesis_nextpow2():
    t = np.arange(2000) * 1e-3
    s = analysis.amplitude_spectrum(np.sin(2 * np.pi * 42.48 * t), 1e-3)
    assert s.freq_hz.size == 2048 // 2 + 1
    assert s.resolution_hz == pytest.approx(1000 / 2048) and s.rayleigh_hz == pytest.approx(0.5)
    peak = analysis.spectral_peaks(s, 1)[0]
    assert abs(peak - 42.48) <= s.resolution_hz / 2 + 1e-12


@pytest.mark.parametrize("shape", [(2000, 3), (3, 2000), (1, 2000), (10, 10)])
def test_amplitude_spectrum_refuses_2d_input(shape):
    with pytest.raises(ValueError, match=r"x must be a 1-D record.*shape"):
        analysis.amplitude_spectrum(np.ones(shape), 1e-3)


@pytest.mark.parametrize("kw, word", [(dict(x=np.ones(3)), "at least 4"), (dict(x=[1, 2, np.nan, 4, 5]), "finite"),
                                      (dict(dt=0.0), "dt"), (dict(dt=np.inf), "dt"), (dict(n_fft=10), "n_fft"),
                                      (dict(n_fft=4096.5), "n_fft")])
def test_amplitude_spectrum_bad_input(kw, word):
    args = dict(x=np.sin(np.arange(100.0)), dt=1e-3)
    args.update(kw)
    with pytest.raises(ValueError, match=word):
        analysis.amplitude_spectrum(**args)


def test_bang_bang_and_its_bad_input():
    tau = analysis.bang_bang(50.0, 0.1, joint=2, n=9)
    assert tau(0.05)[2] == 50.0 and tau(0.15)[2] == -50.0 and not tau(0.25).any()
    with pytest.raises(ValueError, match="period"):
        analysis.bang_bang(period=0.0)
    with pytest.raises(ValueError, match="joint"):
        analysis.bang_bang(joint=9, n=9)


def test_spectral_peaks_bad_count():
    s = analysis.amplitude_spectrum(np.sin(np.arange(100.0)), 1e-3)
    with pytest.raises(ValueError, match="n_peaks"):
        analysis.spectral_peaks(s, 0)
