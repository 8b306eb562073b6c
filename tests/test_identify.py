"""Tests of flexlib.identify: Eqs. (B.12), (B.13), (B.20)-(B.23) on clean synthetic signals with known answers."""
import math

import numpy as np
import pytest

import flexlib as fl
from flexlib.estimation import identify as idf
from flexlib.models.lpm import LumpedBeam


def damped_sine(f_hz=3.24, zeta=0.004, A=0.02, offset=-0.01, fs=200.0, T=8.0, phase=0.3, noise=0.0, seed=0):
    t = np.arange(0.0, T, 1.0 / fs)
    wd = 2 * math.pi * f_hz
    wn = wd / math.sqrt(1 - zeta ** 2)
    y = A * np.exp(-zeta * wn * t) * np.cos(wd * t + phase) + offset
    if noise:
        y = y + np.random.default_rng(seed).normal(0, noise, t.size)
    return t, y


@pytest.fixture(scope="module")
def beam():
    return fl.lab.paper_b_beam()


def test_static_stiffness_recovers_beam_stiffness(beam):
    # a deflection computed with (B.3) gives back k_A = 2EI/L of (B.6) through (B.12)
    d = beam.end_load_tip_deflection(4.5 * 9.81)
    assert idf.stiffness_from_static(d, beam.length, tip_mass_kg=4.5) == pytest.approx(beam.equivalent_stiffness)
    assert idf.stiffness_from_static(d, beam.length, force=4.5 * 9.81) == pytest.approx(beam.equivalent_stiffness)
    assert idf.segment_stiffness(3899.1, 10) == pytest.approx(38991.0)
    with pytest.raises(ValueError, match="deflection_m"):
        idf.stiffness_from_static(0.0, 2.32, tip_mass_kg=4.5)
    with pytest.raises(ValueError, match="exactly one"):
        idf.stiffness_from_static(0.04, 2.32)


def test_log_decrement_and_damping_ratio_invert():
    for zeta in (0.001, 0.02, 0.3):
        d = 2 * math.pi * zeta / math.sqrt(1 - zeta ** 2)
        assert idf.damping_ratio(d) == pytest.approx(zeta, rel=1e-12)
        A1 = 1.0
        An = math.exp(-5 * d)
        assert idf.log_decrement(A1, An, 5) == pytest.approx(d)


def test_damping_coefficients():
    # the consistent form reproduces zeta for a 1-dof oscillator J phi'' + c phi' + k phi = 0
    k, J, zeta = 3899.1, 9.0, 0.004
    wn = math.sqrt(k / J)
    fd = wn * math.sqrt(1 - zeta ** 2) / (2 * math.pi)
    c = idf.damping_coefficient(zeta, k, fd)
    assert c / (2 * math.sqrt(k * J)) == pytest.approx(zeta, rel=1e-12)
    assert idf.damping_coefficient_thesis(zeta, fd) == pytest.approx(2 * zeta * 2 * math.pi * fd)
    assert idf.segment_damping(0.08, 10, 12) == pytest.approx(9.6)


@pytest.mark.parametrize("noise", [0.0, 2e-4])
def test_frequency_and_damping_from_synthetic_track(noise):
    f, zeta = 3.24, 0.004
    t, y = damped_sine(f, zeta, noise=noise)
    tt, yy = idf.oscillation_about_mean(t, y)
    assert idf.frequency_fft(t, y) == pytest.approx(f, rel=5e-3)
    assert idf.frequency_zero_crossings(tt, yy) == pytest.approx(f, rel=2e-3)
    dec = idf.decay_from_peaks(tt, yy)
    assert dec["freq_hz"] == pytest.approx(f, rel=2e-3)
    assert dec["zeta"] == pytest.approx(zeta, rel=0.05 if noise else 1e-3)
    fit = idf.fit_damped_sine(t, y)
    assert fit["freq_hz"] == pytest.approx(f, rel=1e-4 if not noise else 1e-3)
    assert fit["zeta"] == pytest.approx(zeta, rel=1e-4 if not noise else 0.03)
    assert fit["offset"] == pytest.approx(-0.01, abs=1e-4)
    two_point = idf.decay_from_peaks(tt, yy, n_periods=10)
    assert two_point["zeta"] == pytest.approx(zeta, rel=0.1 if noise else 1e-3)


def test_tune_beta_hits_target_and_identification_closes_the_loop(beam):
    # simulate a known LPM drop, identify f and zeta from its track, and tune beta back
    k_tE, c_tE, beta_true, n = 3899.1, 0.75, 1.3, 4
    truth = LumpedBeam.from_identified(beam, n, k_tE, c_tE, beta_true, tip_mass_kg=2.5)
    r = truth.drop_response(loaded_tip_kg=7.0, unloaded_tip_kg=2.5, t_end=3.0, dt=2e-3)
    t, y = idf.oscillation_about_mean(r.t, r.tip_y)
    fit = idf.fit_damped_sine(t, y)
    f_model, z_model = truth.damped_modes()
    assert fit["freq_hz"] == pytest.approx(f_model[0], rel=2e-3)
    assert fit["zeta"] == pytest.approx(z_model[0], rel=0.05)
    beta = idf.tune_beta(beam, n, k_tE, c_tE, z_model[0], tip_mass_kg=2.5)
    assert beta == pytest.approx(beta_true, rel=1e-6)


def test_nan_in_recording_is_rejected():
    t, y = damped_sine()
    y[17] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        idf.frequency_fft(t, y)
    t2, y2 = damped_sine()
    keep = np.ones(t2.size, bool)
    keep[[50, 51, 300]] = False                      # skipped frames
    with pytest.raises(ValueError, match="uniformly"):
        idf.frequency_fft(t2[keep], y2[keep])
    assert idf.frequency_fft(t2[keep], y2[keep], resample=True) == pytest.approx(3.24, rel=5e-3)
    with pytest.raises(ValueError, match="increasing"):
        idf.frequency_fft(t[::-1].copy(), np.zeros_like(t))


def test_log_decrement_rejects_a_growing_amplitude():
    with pytest.raises(ValueError, match="a_n must be smaller than a_1"):
        idf.log_decrement(1, 2, 3)
    with pytest.raises(ValueError, match="a_n"):
        idf.log_decrement(1.0, 1.0, 3)
