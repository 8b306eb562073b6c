"""The three-link lab arm (Tables 4.1, C.1, C.2) and its boundary masses (Eqs. (C.69)-(C.73))."""
import math

import numpy as np
import pytest

import flexlib as fl
from flexlib.models.modes import boundary_masses
from flexlib.workbook.scorecard import default_tolerance as _half  # the one rule: half a unit of the last printed digit

TABLE_C3 = {(1, 0.0): ("2.56", "17.38"), (1, 2.0): ("2.02", "15.03"), (2, 0.0): ("4.34", "28.74"),
            (2, 2.0): ("2.67", "18.82"), (3, 0.0): ("14.17", "88.82"), (3, 2.0): ("4.90", "63.97")}


def test_table_c2_parameters():
    arm = fl.lab.three_link_arm(2.0)
    printed = {"rho_A": ("1.9872", "1.1988", "0.7425"), "link_mass": ("2.9808", "1.7982", "1.1138"),
               "J_link": ("0.5589", "0.3372", "0.2088")}
    for attr, vals in printed.items():
        for got, t in zip(getattr(arm, attr), vals):
            assert abs(got - float(t)) <= _half(t) + 1e-12, (attr, got, t)
    for got, t in zip(arm.EI, ("1.8045e4", "7.0361e3", "2.4114e3")):
        assert abs(got - float(t)) <= _half(t) + 1e-9, (got, t)
    assert arm.n_links == 3 and len(arm.hub_masses_kg) == 3
    assert arm.payload_kg == 2.0 and arm.payload_inertia == pytest.approx(3.2e-4)
    assert fl.lab.three_link_arm(0.0).payload_inertia == 0.0


def test_boundary_masses_by_hand():
    """Eqs. (C.69)-(C.73) written out by hand for q = (0.1, 0.4, -0.9) rad, exact distances."""
    arm = fl.lab.three_link_arm(2.0)
    q2, q3 = 0.4, -0.9
    l2, l3 = arm.length[1], arm.length[2]
    ml2, ml3 = arm.link_mass[1], arm.link_mass[2]
    mh2, mh3 = arm.hub_masses_kg[1], arm.hub_masses_kg[2]
    Jh2, Jh3 = arm.hub_inertias[1], arm.hub_inertias[2]
    Jl2, Jl3 = arm.J_link[1], arm.J_link[2]
    mp, Jp = arm.payload_kg, arm.payload_inertia
    d_l32_sq = l2**2 + (l3 / 2) ** 2 + l2 * l3 * math.cos(q3)   # law of cosines
    d_p2_sq = l2**2 + l3**2 + 2 * l2 * l3 * math.cos(q3)
    J1 = Jh2 + Jl2 + ml2 * (l2 / 2) ** 2 + Jh3 + mh3 * l2**2 + Jl3 + ml3 * d_l32_sq + Jp + mp * d_p2_sq
    m1 = mh2 + ml2 + mh3 + ml3 + mp
    M1 = (ml2 * l2 / 2 * math.cos(q2) + mh3 * l2 * math.cos(q2)
          + ml3 * (l2 * math.cos(q2) + l3 / 2 * math.cos(q2 + q3)) + mp * (l2 * math.cos(q2) + l3 * math.cos(q2 + q3)))
    J2 = Jh3 + Jl3 + ml3 * (l3 / 2) ** 2 + Jp + mp * l3**2
    m2 = mh3 + ml3 + mp
    M2 = (ml3 * l3 / 2 + mp * l3) * math.cos(q3)
    b = boundary_masses(arm, [0.1, q2, q3])
    np.testing.assert_allclose([b[0].m_D, b[0].J_D, b[0].M_D], [m1, J1, M1], rtol=1e-13)
    np.testing.assert_allclose([b[1].m_D, b[1].J_D, b[1].M_D], [m2, J2, M2], rtol=1e-13)
    np.testing.assert_allclose([b[2].m_D, b[2].J_D, b[2].M_D], [mp, Jp, 0.0], rtol=1e-13, atol=1e-15)
    # the printed (C.70) distances: d_l32 = l2 + l3/2 cos q3, d_p2 = l2 + l3 cos q3
    bt = boundary_masses(arm, [0.1, q2, q3], distances="thesis")
    J1t = (Jh2 + Jl2 + ml2 * (l2 / 2) ** 2 + Jh3 + mh3 * l2**2 + Jl3 + ml3 * (l2 + l3 / 2 * math.cos(q3)) ** 2
           + Jp + mp * (l2 + l3 * math.cos(q3)) ** 2)
    np.testing.assert_allclose(bt[0].J_D, J1t, rtol=1e-13)
    assert bt[0].M_D == pytest.approx(M1) and bt[1].J_D == pytest.approx(J2)


def test_configuration_dependence():
    """J_D1, M_D2 depend on q3 only; M_D1 on q2 and q3; link 3 on nothing; q1 never (Section C.3)."""
    arm = fl.lab.three_link_arm(2.0)
    ref = boundary_masses(arm, [0.0, 0.3, 0.8])
    q1 = boundary_masses(arm, [1.2, 0.3, 0.8])
    q2 = boundary_masses(arm, [0.0, -1.0, 0.8])
    q3 = boundary_masses(arm, [0.0, 0.3, 2.0])
    assert q1 == ref
    assert q2[0].J_D == pytest.approx(ref[0].J_D) and q2[0].M_D != pytest.approx(ref[0].M_D)
    assert q2[1] == ref[1] and q3[2] == ref[2]
    assert q3[0].J_D != pytest.approx(ref[0].J_D) and q3[1].M_D != pytest.approx(ref[1].M_D)
    # the two distance conventions agree when the distal links are aligned (q3 = 0 or 180 deg)
    for qq in ([0, 0.5, 0.0], [0, 0.5, math.pi]):
        a, t = boundary_masses(arm, qq), boundary_masses(arm, qq, distances="thesis")
        assert a[0].J_D == pytest.approx(t[0].J_D)


def test_tip_mass_matrix_positive_definite_over_range():
    arm = fl.lab.three_link_arm(2.0)
    for q2 in np.deg2rad(np.arange(-180, 181, 30)):
        for q3 in np.deg2rad(np.arange(-180, 181, 30)):
            for b in boundary_masses(arm, [0, q2, q3]):
                assert b.m_D * b.J_D - b.M_D**2 > 0


def test_table_c3_reproduced_with_inferred_hub_masses():
    """The stored hub masses reproduce all 12 eigenfrequencies of Table C.3 to the printed digits ..."""
    for payload in (0.0, 2.0):
        md = fl.modes.arm_modes(fl.lab.three_link_arm(payload), [0.0, 0.0, 0.0], 2)
        for link in (1, 2, 3):
            for got, t in zip(md[link - 1].freq_hz, TABLE_C3[(link, payload)]):
                assert abs(got - float(t)) <= _half(t), (link, payload, got, t)


def test_hub_masses_are_identified():
    """... and a 1 % change of either hub mass breaks at least one printed number (they are identifiable)."""
    base = fl.lab.three_link_arm(2.0).hub_masses_kg
    for k in (1, 2):
        for factor in (0.99, 1.01):
            hub = list(base)
            hub[k] *= factor
            ok = True
            for payload in (0.0, 2.0):
                md = fl.modes.arm_modes(fl.lab.three_link_arm(payload, hub_masses_kg=hub), [0, 0, 0], 2)
                for link in (1, 2):
                    for got, t in zip(md[link - 1].freq_hz, TABLE_C3[(link, payload)]):
                        ok &= abs(got - float(t)) <= _half(t)
            assert not ok, (k, factor)


@pytest.mark.parametrize("payload", [-1.0, float("nan"), "two"])
def test_bad_payload(payload):
    with pytest.raises(ValueError, match="payload_kg"):
        fl.lab.three_link_arm(payload)


def test_bad_hub_masses_and_configuration():
    with pytest.raises(ValueError, match="hub_masses_kg"):
        fl.lab.three_link_arm(2.0, hub_masses_kg=(0.0, -1.0, 1.0))
    arm = fl.lab.three_link_arm(2.0)
    with pytest.raises(ValueError, match="q_r"):
        boundary_masses(arm, [0.0, 0.0])
    with pytest.raises(ValueError, match="q_r"):
        boundary_masses(arm, [0.0, float("nan"), 0.0])
    with pytest.raises(ValueError, match="distances"):
        boundary_masses(arm, [0.0, 0.0, 0.0], distances="projected")
    with pytest.raises(ValueError, match="payload_kg"):
        fl.modes.arm_modes(arm, [0.0, 0.0, 0.0], 2, payload_kg=-2.0)


def test_fit_hub_masses_recovers_stored_values():
    fit = fl.modes.fit_hub_masses(fl.lab.three_link_arm, TABLE_C3)
    arm = fl.lab.three_link_arm(2.0)
    assert fit["range_m_h2"][0] <= arm.hub_masses_kg[1] <= fit["range_m_h2"][1]
    assert fit["range_m_h3"][0] <= arm.hub_masses_kg[2] <= fit["range_m_h3"][1]
    assert max(abs(r) for v in fit["residual_hz"].values() for r in v) < 0.005


def test_payload_inertia_vanishes_with_payload():
    """Table C.3 (m_p = 0) needs J_p = 0: keeping the 2 kg payload's inertia moves f32 off the printed 88.82 Hz."""
    import dataclasses
    empty = fl.lab.three_link_arm(0.0)
    assert empty.payload_inertia == 0.0
    kept = dataclasses.replace(empty, payload_inertia=3.2e-4)
    assert abs(fl.modes.arm_modes(kept, [0, 0, 0], 2)[2].freq_hz[1] - 88.82) > 0.1


def test_joint_limits_have_one_home():
    arm = fl.lab.three_link_arm()
    eta = fl.lab.lab_drives().gearbox_efficiency
    peak = np.minimum(eta * np.array([61, 50, 35]) * [37.1, 35.0, 6.10], [1400, 380, 55])
    cont = np.minimum(eta * np.array([61, 50, 35]) * [16.1, 7.50, 1.34], [1100, 304, 40])
    np.testing.assert_array_equal(fl.lab.joint_torque_limits(arm), peak)
    np.testing.assert_array_equal(fl.lab.joint_torque_limits(arm, rating="continuous"), cont)
    np.testing.assert_allclose(fl.lab.joint_speed_limits(arm), np.array([1400, 2000, 3000]) * 2 * np.pi / 60 / [61, 50, 35])
    np.testing.assert_array_equal(fl.benchmark.tasks.torque_limits(arm), fl.lab.joint_torque_limits(arm))
    np.testing.assert_array_equal(fl.redundancy.joint_limits(arm)["speed"], fl.benchmark.tasks.speed_limits(arm))
    with pytest.raises(ValueError, match="rating"):
        fl.lab.joint_torque_limits(arm, rating="rms")
