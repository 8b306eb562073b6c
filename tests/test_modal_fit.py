"""FRF identification of lightly damped modes (flexlib.modal_fit) on a known system and on DaISy 96-009."""
import numpy as np
import pytest

from flexlib.estimation import modal_fit as mf


def _synthetic(n=1024, seed=0):
    true = mf.ModalModel(f=np.array([0.05, 0.13]), zeta=np.array([0.004, 0.01]), b0=np.array([0.02, -0.05]),
                         b1=np.array([0.01, 0.03]), d=0.1)
    rng = np.random.default_rng(seed)
    k = np.arange(1, n // 2, 2)
    U = np.zeros(n // 2 + 1, complex)
    U[k[: 100]] = np.exp(2j * np.pi * rng.random(100)) * n / 20       # odd-harmonic multisine
    u = np.fft.irfft(U, n)
    y = np.fft.irfft(U * true.frf(np.arange(n // 2 + 1) / n), n)
    return true, u, y


def test_recovers_known_modes():
    true, u, y = _synthetic()
    assert np.allclose(u[512:], -u[:512])                   # antiperiodic by construction
    table, best, models = mf.select_order(u, y, orders=(2, 4, 6))
    assert best == 4
    f, z = mf.modes_from_poles(models[best].poles)
    np.testing.assert_allclose(f, true.f, rtol=1e-6)
    np.testing.assert_allclose(z, true.zeta, rtol=1e-4)
    f1, G1, U1 = mf.half_period_frf(u, y, 0)
    keep = np.abs(U1) > 0.05 * np.abs(U1).max()
    mm = mf.fit_modal(f1[keep], G1[keep], f * 1.0005, z * 1.2)     # started near the rational-fit poles
    np.testing.assert_allclose(mm.f, true.f, rtol=1e-6)
    np.testing.assert_allclose(mm.zeta, true.zeta, rtol=1e-4)


def test_bad_input():
    with pytest.raises(ValueError, match="half"):
        mf.half_period_frf(np.zeros(8), np.zeros(8), 2)
    with pytest.raises(ValueError, match="even length"):
        mf.half_period_frf(np.zeros(7), np.zeros(7), 0)
    with pytest.raises(ValueError, match="order"):
        mf.fit_rational([0.1], [1.0], 0)


def test_daisy_record_is_antiperiodic_and_two_modes_fit():
    u, y = mf.load_daisy()
    assert u.size == 1024
    h = 512
    assert np.std(u[:h] + u[h:]) < 0.15 * np.std(u)          # x[n + 512] = -x[n] up to noise
    table, best, models = mf.select_order(u, y, orders=(2, 4, 6))
    assert best == 4 and table.set_index("order").loc[4, "fit_validation_pct"] > 90
    f, z = mf.modes_from_poles(models[4].poles)
    assert f.size == 2 and np.all(z < 0.02)
