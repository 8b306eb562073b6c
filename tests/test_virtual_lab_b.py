"""Paper-B virtual lab: the FE truth meets its tuning targets, and its drop response is exact."""
import math

import numpy as np
import pytest
import scipy.linalg
from dataclasses import replace

from flexlib.models import fem
from flexlib.virtual_lab import paper_b as P


@pytest.fixture(scope="module")
def truth():
    return P.tune_truth()


def test_static_targets_round_to_thesis_values(truth):
    # Sec. B.3.2 delta_vE = 0.0403 m (4.5 kg) and Sec. B.4 0.0583 m (6.5 kg), both camera-measured
    assert round(truth.camera_static_deflection(4.5), 4) == 0.0403
    assert round(truth.camera_static_deflection(6.5), 4) == 0.0583
    # the camera sits 2 cm beyond the tip: it reads more than the tip node (lever arm x slope)
    assert truth.camera_static_deflection(4.5) > truth.tip_static_deflection(4.5)


def test_stiffness_knob_is_a_physical_clamp_compliance(truth):
    # nominal section (Eq. (B.19)), compliance in a finite clamp spring; its share of the deflection
    beam = truth.beam(None)
    assert truth.EI == pytest.approx(5062.2, rel=1e-4)
    assert 1e4 < truth.root_spring < 1e6
    F = 4.5 * truth.g
    share = F * truth.length**2 / truth.root_spring / truth.tip_static_deflection(4.5)
    assert 0.05 < share < 0.15
    assert beam.n_dof == 2 * truth.n_elements + 1


def test_damping_target_and_modal_ratios(truth):
    z = truth.damping_ratios(truth.drop_body, 3)
    assert z[0] == pytest.approx(0.002, rel=1e-9)
    assert z[1] > 5 * z[0]          # stiffness-proportional: higher modes damp faster
    # Eq. (B.22) as printed: c_tE = 2 zeta omega_d -> 0.08 with the truth's own f_E ~ 2.9 Hz gives ~0.07
    c_printed = 2 * z[0] * 2 * math.pi * truth.damped_frequency_hz(truth.drop_body)
    assert 0.05 < c_printed < 0.09


def test_fe_discretisation_is_converged(truth):
    fine = replace(truth, n_elements=80)
    np.testing.assert_allclose(truth.frequencies_hz(truth.drop_body, 2), fine.frequencies_hz(fine.drop_body, 2),
                               rtol=1e-6)
    # Hermite elements are nodally exact for static end and uniform loads: equal up to round-off (cond(K) ~ n^4)
    assert truth.camera_static_deflection(4.5) == pytest.approx(fine.camera_static_deflection(4.5), rel=1e-7)


def test_tension_is_quantified(truth):
    r = P.tension_report(truth)
    te = r["f_E_tension"]
    # with >= 2.5 kg + camera and the stiffness implied by 0.0403 m, 3.24 Hz is out of reach
    assert r["f_E_hz"]["truth"] < 3.24
    assert te["tip_mass_needed_for_3.24Hz_kg"] < 2.5 < te["tip_mass_stated_kg"]
    assert te["f_E_rigid_clamp_nominal_EI_hz"] < 3.24
    # the validation frequency is within a few per cent of 2.42 Hz
    assert abs(r["f_Ev_hz"]["truth"] / 2.42 - 1) < 0.04


def test_drop_response_exact_against_state_space(truth):
    # a coarse mesh keeps the state matrix non-stiff, so expm is an accurate independent reference
    truth = replace(truth, n_elements=6)
    body = truth.drop_body
    t_drop = 0.2
    t = np.array([0.0, 0.1, 0.2, 0.35, 0.8, 1.7])
    q = P.drop_response(truth, body, 4.5, t, t_drop)
    q0 = truth.static_state(body, 4.5)
    np.testing.assert_allclose(q[:, 0], q0)
    np.testing.assert_allclose(q[:, 2], q0)
    # independent solution: first-order state space, exact discretisation by the matrix exponential
    K, M = truth.beam(body).matrices()
    C = truth.rayleigh_beta_s * K
    n = K.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    q_eq = truth.static_state(body)
    for k in (3, 4, 5):
        x = scipy.linalg.expm(A * (t[k] - t_drop)) @ np.concatenate([q0 - q_eq, np.zeros(n)])
        b = truth.beam(body)
        assert q[b.tip_w, k] == pytest.approx(q_eq[b.tip_w] + x[b.tip_w], abs=1e-10)


def test_drop_frequency_and_decay_from_the_truth_signal(truth):
    body = truth.drop_body
    b = truth.beam(body)
    t = np.arange(0, 12.0, 1e-3)
    q = P.drop_response(truth, body, 4.5, t, 0.0)
    y = q[b.tip_w] - truth.static_state(body)[b.tip_w]
    up = np.where((y[:-1] < 0) & (y[1:] >= 0))[0]
    f = (len(up) - 1) / (t[up[-1]] - t[up[0]])
    assert f == pytest.approx(truth.damped_frequency_hz(body), rel=2e-3)
    # amplitude decays as exp(-zeta omega t): log decrement per cycle = 2 pi zeta / sqrt(1 - zeta^2)
    amp = np.abs(y[: len(y) // 12]).max(), np.abs(y[-len(y) // 12:]).max()
    zeta = truth.damping_ratios(body, 1)[0]
    expected = math.exp(-zeta * 2 * math.pi * truth.frequencies_hz(body, 1)[0] * (t[-1] - t[len(t) // 12]))
    assert amp[1] / amp[0] == pytest.approx(expected, rel=0.03)


def test_sensor_offset_rigid_rotation(truth):
    body = truth.camera
    q_ref = truth.static_state(body)
    q = truth.static_state(body, 4.5)
    d = truth.sensor_offset(q[:, None], q_ref, (0.0, 0.0, 0.0))[:, 0]
    b = truth.beam(body)
    assert d[1] == pytest.approx(q[b.tip_w] - q_ref[b.tip_w])
    assert d[0] < 0  # foreshortening pulls the tip towards the root
    assert abs(d[0]) < 1e-3


# ---------------------------------------------------------------------------------------------------------------
# the recorded datasets (data/B_*): schema, budget, and that the stored camera tracks are what they claim
# ---------------------------------------------------------------------------------------------------------------
CAMERA_SETS = ("B_static_load", "B_drop_test", "B_validation_drop")
META_KEYS = {"generator", "seed", "synthetic", "tuned_to", "camera", "board", "camera_mount", "tip_body_kg",
             "camera_kg", "dropped_kg", "schemas"}


@pytest.mark.parametrize("name", CAMERA_SETS)
def test_recorded_camera_dataset_schema_and_track(name):
    import flexlib as fl

    ds = fl.datasets.load(name)
    meta = ds.meta
    assert META_KEYS <= set(meta) and meta["synthetic"] is True
    cam = meta["camera"]
    assert {"model", "image_size", "fps", "pixel_size_m", "camera_matrix", "dist_coeffs", "exposure_s",
            "decimation"} <= set(cam)
    assert meta["board"]["squares"] == [7, 9] and meta["board"]["pattern_size"] == [8, 6]
    frames = ds.csv("frames.csv", required=meta["schemas"]["frames.csv"])
    assert len(ds.files("frames/*")) == frames["time_s"].size
    track = ds.csv("camera_track.csv", required=["time_s", "x_m", "y_m", "z_m"])
    true = ds.csv("truth_camera.csv", required=["time_s", "y_m"])
    idx = np.searchsorted(true["time_s"], track["time_s"])
    err = track["y_m"] - true["y_m"][idx]
    assert np.sqrt(np.mean(err**2)) < 2e-4          # camera-centre pipeline error well below 1 mm
    if name != "B_static_load":
        assert "drop_time_s" in meta and meta["dropped_kg"] == 4.5
        assert track["time_s"].size == frames["time_s"].size - len(meta["incomplete_frames"])


def test_recorded_static_deflections_match_thesis_figures():
    import flexlib as fl

    tr = fl.datasets.load("B_static_load").csv("camera_track.csv", required=["y_m", "load_kg"])
    y0 = tr["y_m"][tr["load_kg"] == 0].mean()
    d45 = y0 - tr["y_m"][tr["load_kg"] == 4.5].mean()
    d65 = y0 - tr["y_m"][tr["load_kg"] == 6.5].mean()
    assert round(d45, 4) == 0.0403   # Sec. B.3.2
    assert round(d65, 4) == 0.0583   # Sec. B.4


def test_recorded_tracker_and_budget():
    import flexlib as fl

    ds = fl.datasets.load("B_laser_tracker")
    tr = ds.csv("tracker.csv", required=["time_s", "x_m", "y_m", "z_m"])
    np.testing.assert_allclose(np.diff(tr["time_s"]), 1e-3, atol=1e-9)
    assert ds.meta["companion_dataset"] == "B_drop_test"
    # 10 um tracker noise: residual of a smooth local fit before the drop
    pre = tr["time_s"] < ds.meta["drop_time_s"] - 0.05
    assert 5e-6 < np.std(tr["y_m"][pre]) < 2e-5
    total = sum(p.stat().st_size for n in CAMERA_SETS + ("B_laser_tracker",)
                for p in (ds.root / n).rglob("*") if p.is_file())
    assert total <= 20 * 2**20
