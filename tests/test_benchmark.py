"""The controller benchmark (flexlib.benchmark): mappings, bad input, physics of short runs, a grid on Dask."""
from __future__ import annotations

import math

import numpy as np
import pytest

import flexlib as fl

B = fl.benchmark


def test_mappings_have_the_probe_shape():
    assert len(B.CONTROLLERS) >= 6 and all(callable(f) for f in B.CONTROLLERS.values())
    assert {"joint_small", "cart_short", "tip_impulse", "circle"} <= set(B.TASKS)
    assert all(t.duration_s > 0 for t in B.TASKS.values())
    assert len(B.CONFIGS) >= 4 and all(np.shape(q) == (3,) for q in B.CONFIGS.values())


def test_torque_and_speed_limits_from_tables_4_2_4_3():
    arm = fl.lab.three_link_arm(2.0)
    # min(0.95 N tau_peak, gearbox max): the gearboxes limit every joint (1400, 380, 55 N m)
    np.testing.assert_allclose(B.tasks.torque_limits(arm), [1400.0, 380.0, 55.0])
    np.testing.assert_allclose(B.tasks.speed_limits(arm), 2 * np.pi / 60 * np.array([1400 / 61, 2000 / 50, 3000 / 35]))


def test_circle_reference_meets_requirement_ii():
    """Chapter 4, requirement ii: radius 1 m about (2.5, 1.5) m at 2 m/s (the tip of the rigid reference)."""
    L = fl.lab.three_link_arm().length
    task = B.TASKS["circle"]
    ref = task.reference(task.start(B.CONFIGS["D_start"], L), L, 1e-3)
    r = np.linalg.norm(ref.tip - np.array(B.tasks.CIRCLE_CENTER_M), axis=1)
    np.testing.assert_allclose(r, 1.0, atol=1e-9)
    speed = np.linalg.norm(np.gradient(ref.tip, 1e-3, axis=0), axis=1)
    assert abs(speed.max() - 2.0) < 0.01
    # one full revolution at 2 m/s: 1 s ramp up, pi s at speed, 1 s ramp down
    assert ref.move_end_s == pytest.approx(2.0 + math.pi)


def test_shaper_impulses_cancel_the_mode():
    """ZV/ZVD amplitudes sum to 1 and the shaped impulse response has zero residual vibration at the design mode."""
    f, zeta = 2.0, 0.005
    wd = 2 * np.pi * f * math.sqrt(1 - zeta**2)
    for kind in ("zv", "zvd"):
        imp = B.controllers.shaper_impulses(f, zeta, kind)
        assert sum(a for _, a in imp) == pytest.approx(1.0)
        t_end = imp[-1][0]
        resid = sum(a * np.exp(zeta * 2 * np.pi * f * tj) * np.exp(1j * wd * tj) for tj, a in imp)
        assert abs(resid) < 1e-12 and t_end > 0
    with pytest.raises(ValueError, match="freq_hz"):
        B.controllers.shaper_impulses(0.0, 0.01, "zv")


def test_task_outside_workspace_raises_before_simulating():
    far = B.Task("far", "cartesian", duration_s=2.0, move_s=1.0, distance_m=4.0, direction="down")
    with pytest.raises(ValueError, match="workspace"):
        B.run_case("pd", far, 2.0, "raised")


@pytest.mark.parametrize("name", ["nope", ""])
def test_unknown_names(name):
    with pytest.raises(ValueError, match="controller"):
        B.run_case(name, "joint_small", 1.0, "D_start")
    with pytest.raises(ValueError, match="task"):
        B.run_case("pd", name, 1.0, "D_start")
    with pytest.raises(ValueError, match="config"):
        B.run_case("pd", "joint_small", 1.0, name)
    with pytest.raises(ValueError, match="payload_kg"):
        B.run_case("pd", "joint_small", -1.0, "D_start")


class _Bad:
    def __init__(self, design, out):
        self.out = out

    def reset(self):
        pass

    def __call__(self, t, m):
        return self.out


def test_bad_controller_output_is_an_error():
    with pytest.raises(ValueError, match="non-finite"):
        B.run_case(lambda d: _Bad(d, np.array([np.nan, 0.0, 0.0])), "tip_impulse", 1.0, "D_start")
    with pytest.raises(ValueError, match="shape"):
        B.run_case(lambda d: _Bad(d, np.zeros(2)), "tip_impulse", 1.0, "D_start")


class _Destabilising:
    """Positive rate feedback far beyond any sensible gain: the loop blows up."""

    def __init__(self, design):
        self.lim = design.limits

    def reset(self):
        pass

    def __call__(self, t, m):
        return 1e6 * np.asarray(m["qd"]) + 1e5


def test_unstable_loop_is_caught_and_marked():
    res = B.run_case(_Destabilising, "tip_impulse", 0.0, "D_start")
    assert res["stable"] is False
    assert math.isnan(res["residual_rms_m"]) and res["wall_s"] > 0


@pytest.fixture(scope="module")
def pd_and_cascades():
    return {c: B.simulate_case(c, "joint_small", 2.0, "D_start") for c in ("pd", "cascade", "cascade_comp")}


def test_pd_static_error_is_the_static_deflection(pd_and_cascades):
    """A joint controller holds the joints at the target; the tip then sits where the static deflection puts it."""
    sim = pd_and_cascades["pd"]
    m, ref = sim["truth_model"], sim["ref"]
    q_eq = np.r_[ref.q_target, m.static_equilibrium(ref.q_target)]
    predicted = np.linalg.norm(m.tip_positions(q_eq)[-1] - ref.tip_target)
    final = np.linalg.norm(sim["tip"][-500:].mean(axis=0) - ref.tip_target)
    assert sim["stable"] and predicted > 0.01
    assert final == pytest.approx(predicted, rel=0.2)


def test_paper_d_compensation_reduces_the_static_error(pd_and_cascades):
    """Paper D's claim on the benchmark plant: compensation at the position level shrinks the static tip error."""
    def final(sim):
        return np.linalg.norm(sim["tip"][-500:].mean(axis=0) - sim["ref"].tip_target)
    assert final(pd_and_cascades["cascade_comp"]) < 0.6 * final(pd_and_cascades["cascade"])


def test_metrics_on_a_synthetic_trace():
    t = np.arange(0, 3.001, 1e-3)
    L = fl.lab.three_link_arm().length
    ref = B.TASKS["joint_small"].reference(B.CONFIGS["D_start"], L, 1e-3)
    ref = B.tasks.Reference(t=t, q=ref.q[: t.size], qd=ref.qd[: t.size], qdd=ref.qdd[: t.size],
                            tip=np.zeros((t.size, 2)), q_target=ref.q_target, tip_target=np.zeros(2),
                            move_end_s=1.0, kind="joint")
    tip = np.zeros((t.size, 2))
    tip[:, 0] = np.where(t < 2.0, 0.01 * np.exp(-t) * np.cos(2 * np.pi * 2 * t), 0.0)
    tau = np.ones((t.size, 3)) * [1.0, 2.0, 55.0]
    m = B.compute_metrics(t, tip, ref, tau, np.ones((t.size, 3)), np.array([1400.0, 380.0, 55.0]))
    assert m["settling_time_s"] == pytest.approx(2.0, abs=2e-3) or m["settling_time_s"] < 2.0
    assert m["peak_torque_nm"] == 55.0 and m["peak_torque_ratio"] == 1.0
    assert m["saturation_s"] == pytest.approx(3.0, abs=2e-3)
    assert m["energy_j"] == pytest.approx(58.0 * 3.0, rel=1e-3)


def test_grid_on_a_real_local_cluster(tmp_path):
    """A small grid through a LocalCluster on 127.0.0.1 equals the in-process grid bit for bit (and is cached).

    Equality holds by construction: both run the same ``_run_one`` with one BLAS thread, and the compiled kernels
    use IEEE arithmetic (``codegen.FASTMATH``), so a worker that loads the numba disk cache and a process that has
    just compiled compute the same bits (with fast-math reassociation they did not: issue 16).
    """
    kw = dict(controllers=["pd", "ct"], tasks=["tip_impulse"], payloads=[1.0], configs=["D_start"],
              cache_dir=tmp_path, progress=False)
    dist = B.run_grid(scheduler=None, n_workers=1, name="g1", **kw)
    sync = B.run_grid(scheduler="synchronous", name="g2", **kw)
    assert len(dist) == 2 and dist["ok"].all() and dist["stable"].all()
    cols = [c for c in dist.columns if c != "wall_s"]
    assert dist[cols].equals(sync[cols])
    again = B.run_grid(scheduler="synchronous", name="g2", **kw)
    assert again.attrs["n_cached"] == 2


def test_truth_variants_change_what_they_say():
    """The perturbed truths of the robustness grid: payload off the assumed one, damping scaled, one sample of delay."""
    nominal = B.simulate_case("pd", "joint_small", 1.0, "D_start")
    heavy = B.simulate_case("pd", "joint_small", 1.0, "D_start", truth="payload_+1kg")
    assert heavy["truth_model"].arm.payload_kg == pytest.approx(2.0)
    assert heavy["controller"].d.payload_kg == pytest.approx(1.0)               # the controller assumes 1 kg
    light = B.simulate_case("pd", "joint_small", 0.0, "D_start", truth="payload_-1kg")
    assert light["truth_model"].arm.payload_kg == 0.0                            # clipped at zero
    damp = B.simulate_case("pd", "joint_small", 1.0, "D_start", truth="damping_x2")
    assert np.allclose(np.ravel(damp["truth_model"].arm.damping_ratio),
                       2 * np.ravel(nominal["truth_model"].arm.damping_ratio))
    late = B.simulate_case("pd", "joint_small", 1.0, "D_start", truth="delay_+1")
    tau, req = late["run"].info["tau"], late["run"].info["tau_requested"]
    lim = late["limits"]
    np.testing.assert_array_equal(tau[1:], np.clip(req[:-1], -lim, lim))       # applied one sample late
    assert all(B.TRUTHS[t].n_modes == 3 for t in B.TRUTHS)                        # never the 2-mode design model


def test_sensors_are_the_virtual_labs_and_noise_x3_scales_the_imu_errors():
    """Every controller reads quantised encoders and rates from encoder differences; noise_x3 triples the IMU errors."""
    nominal = B.simulate_case("pd", "joint_small", 1.0, "D_start")
    run = nominal["run"]
    n = 3
    res = B.runner.encoder_resolution(nominal["truth_model"].arm)
    q_meas, qd_meas = run.info["meas"][:, :n], run.info["meas"][:, n:2 * n]
    steps = q_meas / res
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)              # whole encoder counts
    np.testing.assert_allclose(qd_meas[1:], np.diff(q_meas, axis=0) / 1e-3, rtol=1e-12, atol=1e-9)
    assert np.max(np.abs(q_meas - run.q[:, :n])) <= 0.5 * np.max(res) * (1 + 1e-9)
    assert B.TRUTHS["noise_x3"].noise_factor == 3.0
    from flexlib.virtual_lab.paper_d_sensors import SensorSuite
    m = nominal["truth_model"]
    a = SensorSuite(m, 10, 1e-3, 7)
    b = SensorSuite(m, 10, 1e-3, 7, noise_scale=3.0)
    np.testing.assert_allclose(b.acc_white, 3 * a.acc_white)
    np.testing.assert_allclose(b.gyr_bias, 3 * a.gyr_bias)
    np.testing.assert_array_equal(b.trk_white, a.trk_white)                     # the tracker is not an IMU
    with pytest.raises(ValueError, match="noise_scale"):
        SensorSuite(m, 10, 1e-3, 7, noise_scale=-1.0)


def test_circle_runs_once_per_distinct_start():
    """The circle starts on its path whatever the configuration (only the elbow sign matters): one run, not four."""
    from flexlib.studies.benchmark.runner import distinct_configs
    configs = list(B.CONFIGS)
    assert distinct_configs("circle", configs) == ["D_start"]
    assert distinct_configs("joint_large", configs) == configs
    a = B.simulate_case("pd", "circle", 1.0, "D_start")["run"].q
    b = B.simulate_case("pd", "circle", 1.0, "folded")["run"].q
    np.testing.assert_array_equal(a, b)                                          # the duplicate the grid skips


def test_composite_design_rule_keeps_its_linearised_loop_stable():
    """The composite's slow bandwidth is the first of 1, 0.5, 0.25 Hz with a stable linearised loop (2 kg: 0.5 Hz)."""
    from flexlib.control.controllers import composite_stability
    from flexlib.studies.benchmark.runner import case_design
    light = composite_stability(case_design("joint_large", 0.0, "D_start"))
    heavy = composite_stability(case_design("joint_large", 2.0, "D_start"))
    assert light["slow_hz"] == 1.0 and light["rho_composite"] < 1.0
    assert heavy["rho_composite_1hz"] > 1.0                                       # 1 Hz: unstable with 2 kg
    assert heavy["slow_hz"] == 0.5 and heavy["rho_composite"] < 1.0
    assert heavy["rho_fast"] < 1.0 and heavy["rho_slow"] < 1.0                    # each part alone is stable


def test_composite_fast_part_regulates_about_the_slow_manifold():
    """On the 2 m/s circle the composite's fast reference is the slow manifold, not the static deflection: the
    inertial and centrifugal loads deflect the links by centimetres (against the static reference the fast part asks
    joint 3 for over a fifth of its 55 N m); on a held configuration the two coincide. The loaded circle, unbounded with
    the static reference and the point-model predictor, stays bounded and tracks to within 0.15 m RMS."""
    from flexlib.control.controllers import Composite, _quasi_static_reference, _estimator_params
    from flexlib.studies.benchmark.runner import case_design
    d = case_design("circle", 2.0, "D_start")
    c = Composite(d)
    _, _, tj, pts = _estimator_params(d)
    static = _quasi_static_reference(d, tj, pts)[:, c.f]
    m = c.xf_ref.shape[1] // 2
    gap = np.max(np.abs(c.xf_ref[:, :m] - static[:, :m]))
    assert 0.03 < gap < 0.2
    assert np.max(np.abs((c.xf_ref - static) @ c.Kf.T)[:, 2]) > 0.2 * d.limits[2]   # what the old reference cost
    held = case_design("tip_impulse", 2.0, "D_start")
    ch = Composite(held)
    _, _, tj, pts = _estimator_params(held)
    np.testing.assert_allclose(ch.xf_ref[:, :m], _quasi_static_reference(held, tj, pts)[:, ch.f][:, :m], atol=1e-9)
    r = B.run_case("composite", "circle", 2.0, "D_start")
    assert r["stable"] and r["tracking_rms_m"] < 0.15


def test_the_gyro_channel_is_the_imu_rate_the_filters_model():
    """The model-based filters read each link's in-plane gyro rate: with the IMU errors off it is the rate that
    ``imu_rate_matrix`` predicts from the truth's state (two implementations of (C.7) differentiated), and it is
    not the link-end rate (the IMUs sit inboard of the ends)."""
    from flexlib.control.linear import imu_rate_matrix, inclination_matrix
    from flexlib.studies.benchmark.sensors import BenchmarkSensors
    sim = B.simulate_case("pd", "joint_large", 1.0, "D_start")
    m, run = sim["truth_model"], sim["run"]
    s = BenchmarkSensors(m, run.t.size, 1e-3, 3, noise_scale=0.0)
    n, N = 3, m.N
    out, rows = np.zeros(9 * n), []
    for k in range(0, run.t.size, 250):
        s.step.fn(k, run.y[k], s.step.params, s.step.state, out, np.zeros(0))
        rows.append((out[2 * n:3 * n].copy(), out[6 * n:9 * n:3].copy(), run.y[k, N:]))
    meas, gyro_x, qd = (np.array(a) for a in zip(*rows))
    np.testing.assert_array_equal(meas, gyro_x)                                  # the slot is the gyro's x channel
    # the suite turns each frame by atan of the elastic slopes w', the linear map by w' itself: the rates differ by
    # a factor 1/(1 + w'^2), so by at most |rate| w'^2 (the slopes here stay below 0.05 rad)
    C_el = imu_rate_matrix(m).copy()
    C_el[:, :n] = 0.0
    slope = np.max(np.abs(run.y[::250, :N] @ C_el.T))
    assert slope < 0.05
    np.testing.assert_allclose(meas, qd @ imu_rate_matrix(m).T, rtol=2 * slope**2, atol=1e-12)
    assert np.max(np.abs(meas - qd @ inclination_matrix(m).T)) > 1e-4           # inboard: not the end's rate
