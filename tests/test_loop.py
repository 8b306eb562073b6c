"""The one sampled-data closed loop (flexlib.control.loop): compiled and Python paths, delay, saturation, errors,
and the sub-stepping rule on the coupled arm's eigenfrequencies."""
import numpy as np
import pytest
import scipy.linalg

import flexlib as fl
from flexlib.control import loop

B = fl.benchmark


@pytest.fixture(scope="module")
def case():
    sim = B.simulate_case("pd", "joint_large", 1.0, "D_start")
    return sim


def test_compiled_loop_equals_the_same_step_called_from_python(case):
    """The PD law is one compiled step: the compiled loop and the Python path (the step called per sample) give
    the same bits."""
    m, ctrl = case["truth_model"], case["controller"]
    y0 = np.r_[case["run"].q[0], case["run"].qd[0]]
    sensor = loop.JointSensor(m, B.controllers.inclination_matrix(m))
    ctrl.reset()
    sub = case["substeps"]                       # the truth's stiffest coupled mode keeps omega h <= 2
    fast = loop.closed_loop(m, ctrl, 0.3, y0, sensor=sensor, torque_limit=case["limits"], substeps=sub)
    ctrl.reset()
    slow = loop.closed_loop(m, lambda t, mm: ctrl(t, mm), 0.3, y0, sensor=sensor, torque_limit=case["limits"],
                            substeps=sub)
    assert fast.info["compiled"] and not slow.info["compiled"]
    np.testing.assert_array_equal(fast.y, slow.y)
    np.testing.assert_array_equal(fast.info["tau"], slow.info["tau"])


def test_delay_and_saturation(case):
    m = case["truth_model"]
    y0 = np.r_[case["run"].q[0], case["run"].qd[0]]
    big = lambda t, y: np.full(3, 1e4)                           # noqa: E731
    r = loop.closed_loop(m, big, 0.01, y0, torque_limit=[5.0, 4.0, 3.0], delay=3, tau0=[1.0, 2.0, 3.0], substeps=1)
    np.testing.assert_array_equal(r.info["tau"][:3], np.tile([1.0, 2.0, 3.0], (3, 1)))   # held during the delay
    np.testing.assert_array_equal(r.info["tau"][3:], np.tile([5.0, 4.0, 3.0], (r.t.size - 3, 1)))
    np.testing.assert_array_equal(r.info["tau_requested"], np.full((r.t.size, 3), 1e4))


def test_bad_controller_output_names_time_and_controller(case):
    m = case["truth_model"]
    y0 = np.r_[case["run"].q[0], case["run"].qd[0]]

    def nan_late(t, y):
        return np.array([np.nan, 0.0, 0.0]) if t >= 0.004 else np.zeros(3)

    with pytest.raises(ValueError, match=r"nan_late.*non-finite.*t = 0.004 s"):
        loop.closed_loop(m, nan_late, 0.01, y0, substeps=1)
    with pytest.raises(ValueError, match="delay"):
        loop.closed_loop(m, nan_late, 0.01, y0, delay=-1)
    with pytest.raises(ValueError, match="sensor must carry a compiled step"):
        loop.closed_loop(m, nan_late, 0.01, y0, sensor=object())


def test_substeps_bound_the_coupled_arms_stiffest_mode():
    """Three modes per link: the coupled arm's top mode (~530 Hz) needs two RK4 steps per 1 ms sample (ω h ≈ 3.3
    > 2.8 with one); the clamped single-link modes (<= 195 Hz) would wrongly allow one. With the rule's steps the
    free arm (zero torque) stays bounded; with one step per sample it diverges."""
    arm = fl.lab.three_link_arm(1.0)
    q0 = np.array([np.pi / 2, -np.pi / 2, -np.pi / 4])
    m = fl.amm.AssumedModesModel(arm, n_modes=3, q_r0=q0, armature=fl.lab.joint_armature(arm))
    qq = np.r_[q0, m.static_equilibrium(q0)]
    w = np.sqrt(scipy.linalg.eigh(m.stiffness, m.mass_matrix(qq), eigvals_only=True)[-1])
    clamped = max(float(np.max(md.omega[:3])) for md in m.modes)
    assert clamped * 1e-3 < 2.0 < 2.8 < w * 1e-3
    k = loop.stable_substeps(m, 1e-3)
    assert k == int(np.ceil(w * 1e-3 / 2.0)) == 2
    y0 = np.r_[qq, np.zeros(m.N)]
    y0[m.n_links:m.N] *= 1.01                                    # a small modal disturbance excites every mode
    zero = lambda t, y: m.gravity(y[:m.N])[:3]                   # noqa: E731 -- hold the joints against gravity
    ok = loop.closed_loop(m, zero, 0.2, y0, substeps=k)
    assert np.all(np.isfinite(ok.y))
    with pytest.raises(FloatingPointError, match="diverged"):
        loop.closed_loop(m, zero, 0.2, y0, substeps=1)


def test_a_sensor_that_does_not_measure_what_the_controller_reads_is_refused(case):
    """LQR reads q, q̇ and the link-end inclinations at fixed places of the row; the default full-state sensor would
    feed it modal coordinates as rates: refused with the layouts named, never run."""
    sim = B.simulate_case("lqr", "joint_large", 1.0, "D_start")
    m, ctrl = sim["truth_model"], sim["controller"]
    y0 = np.r_[sim["run"].q[0], sim["run"].qd[0]]
    with pytest.raises(ValueError, match=r"reads 'q' at index 0.*StateSensor"):
        loop.closed_loop(m, ctrl, 0.01, y0)
