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


def test_moesp_recovers_known_modes_and_agrees_with_the_frf_fit():
    true, u, y = _synthetic()
    uu, yy = np.concatenate([u, u]), np.concatenate([y, y])          # two periods of the steady state
    ss = mf.moesp(uu, yy, 4)
    f, z = mf.modes_from_poles(ss.poles)
    np.testing.assert_allclose(f, true.f, rtol=1e-6)
    np.testing.assert_allclose(z, true.zeta, rtol=1e-4)
    assert ss.singular_values[4] < 1e-6 * ss.singular_values[3]      # noise-free: an exact order-4 gap
    fg = np.linspace(0.01, 0.2, 50)
    np.testing.assert_allclose(ss.frf(fg), true.frf(fg), rtol=1e-5, atol=1e-8)
    # with output noise it still agrees with the |U|-weighted FRF fit of the same data
    rng = np.random.default_rng(1)
    yn = y + 0.01 * np.std(y) * rng.standard_normal(y.size)
    ssn = mf.moesp(np.concatenate([u, u]), np.concatenate([yn, yn]), 4)
    _, best, models = mf.select_order(u, yn, orders=(4,))
    fr, zr = mf.modes_from_poles(models[4].poles)
    fs, zs = mf.modes_from_poles(ssn.poles)
    np.testing.assert_allclose(fs, fr, rtol=1e-3)
    np.testing.assert_allclose(zs, zr, rtol=0.1)
    with pytest.raises(ValueError, match="order"):
        mf.moesp(uu, yy, 20, block_rows=15)
    with pytest.raises(ValueError, match="length"):
        mf.moesp(uu[:40], yy[:40], 4, block_rows=15)


def test_daisy_first_mode_damping_is_a_range():
    u, y = mf.load_daisy()
    var = mf.daisy_variants(u, y)
    assert len(var) == 11 and var.f1.between(0.057, 0.059).all() and var.f2.between(0.126, 0.128).all()
    assert var.zeta2.max() / var.zeta2.min() < 1.15                  # the second mode's damping is fixed
    assert var.zeta1.max() / var.zeta1.min() > 3                     # the first mode's is not (issue 19)
    res = mf.identify_daisy()
    m = res["modes"]
    assert {"zeta_min", "zeta_max"} <= set(m.columns)
    assert (m.zeta_min <= m.zeta + 1e-12).all() and (m.zeta <= m.zeta_max + 1e-12).all()
