"""Integrators of flexlib.simulate: RK4 order, reference accuracy, step checks, result container."""
import numpy as np
import pytest

import flexlib as fl
from flexlib.models import simulate as sim


def _osc(t, y, w=3.0):
    return np.array([y[1], -w**2 * y[0]])


def test_rk4_fourth_order_on_oscillator():
    exact = np.cos(3.0 * 1.0)
    errs = []
    for dt in (0.02, 0.01, 0.005):
        _, Y = sim.rk4(_osc, [1.0, 0.0], 1.0, dt)
        errs.append(abs(Y[-1, 0] - exact))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 3.8) & (orders < 4.2)), orders


def test_rk4_order_on_assumed_modes_model():
    """Fourth order also on (C.61): errors against a tight DOP853 reference shrink by ~16 per halving."""
    arm = fl.lab.three_link_arm()
    m = fl.amm.AssumedModesModel(arm, 2, backend="python", structural_damping=False)
    y0 = m.initial_state(q_f=[0, 0, 0, 0, 0.1, 0.002])
    T = 0.016
    ref = m.simulate(T, y0, dt=T / 2, method="DOP853", rtol=1e-12, atol=1e-14, energies=False)
    errs = []
    for dt in (8e-4, 4e-4, 2e-4):
        r = m.simulate(T, y0, dt=dt, method="rk4", energies=False)
        errs.append(np.abs(r.q[-1] - ref.q[-1]).max())
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 3.5) & (orders < 4.5)), (errs, orders)


def test_rk_fixed_dop853_is_eighth_order_on_oscillator():
    exact = np.cos(3.0 * 1.0)
    errs = []
    for dt in (0.5, 0.25, 0.125):       # larger steps: smaller ones hit round-off
        _, Y = sim.rk_fixed(_osc, [1.0, 0.0], 1.0, dt)
        errs.append(abs(Y[-1, 0] - exact))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 7.5) & (orders < 9.2)), orders


def test_rk8_on_assumed_modes_model_compiled_equals_python_and_conserves_energy():
    """method="rk8": the compiled loop and the Python loop agree, and energy is kept far better than by RK4."""
    arm = fl.lab.three_link_arm()
    mp = fl.amm.AssumedModesModel(arm, 2, backend="python", structural_damping=False)
    y0 = mp.initial_state(q_f=[0, 0, 0, 0, 0.1, 0.002])
    r8 = mp.simulate(0.05, y0, dt=5e-4, method="rk8")
    r4 = mp.simulate(0.05, y0, dt=5e-4, method="rk4")
    assert r8.info["nfev"] == 12 * 100
    assert r8.energy_drift() < 1e-3 * r4.energy_drift()
    mc = fl.amm.AssumedModesModel(arm, 2, modes=mp.modes, structural_damping=False)
    rc = mc.simulate(0.01, y0, dt=5e-4, method="rk8", energies=False)
    np.testing.assert_allclose(rc.q, r8.q[:21], rtol=0, atol=1e-11)


def test_reference_accuracy_and_nfev():
    t = np.linspace(0, 2.0, 11)
    tt, Y, nfev = sim.reference(_osc, [1.0, 0.0], t)
    np.testing.assert_allclose(Y[:, 0], np.cos(3 * tt), atol=1e-9)
    assert nfev > 0


def test_step_checks_and_errors():
    assert sim.check_step(1e-3, 2.0) == 2000
    with pytest.raises(ValueError, match="dt"):
        sim.check_step(0.0, 1.0)
    with pytest.raises(ValueError, match="t_end"):
        sim.check_step(1e-3, -1.0)
    with pytest.raises(ValueError, match="whole number"):
        sim.check_step(0.3, 1.0)
    with pytest.raises(ValueError, match="y0"):
        sim.rk4(_osc, [np.nan, 0.0], 1.0, 0.1)
    with pytest.raises(ValueError, match="t_eval"):
        sim.reference(_osc, [1.0, 0.0], [0.0])


def test_rk4_divergence_is_reported():
    with pytest.raises(FloatingPointError, match="diverged"):
        with np.errstate(over="ignore", invalid="ignore"):
            sim.rk4(lambda t, y: 1e3 * y * y, [1.0], 1.0, 0.1)


def test_simresult_energy_drift():
    t = np.linspace(0, 1, 5)
    E = {"kinetic": np.array([1.0, 2, 3, 2, 1]), "total": np.array([10.0, 10, 10.5, 10, 10])}
    r = sim.SimResult(t=t, q=np.zeros((5, 1)), qd=np.zeros((5, 1)), energies=E)
    assert r.energy_drift() == pytest.approx(0.05)
    assert r.y.shape == (5, 2)
    with pytest.raises(ValueError, match="energies"):
        sim.SimResult(t=t, q=np.zeros((5, 1)), qd=np.zeros((5, 1))).energy_drift()


def test_progress_reporter(capsys):
    import io
    buf = io.StringIO()
    p = sim.Progress(1.0, every=0.5, stream=buf)
    for x in (0.25, 0.5, 0.75, 1.0):
        p(x)
    assert buf.getvalue().count("%") == 2
