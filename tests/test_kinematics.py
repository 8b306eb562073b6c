"""Flexible kinematics (C.1)-(C.19): frames, rates (C.18 corrected), consistency with the AMM model."""
import numpy as np
import pytest

import flexlib as fl
from flexlib.models import kinematics as kin


def test_rigid_frames_are_rotations_and_tip_is_sum_of_lengths():
    f = kin.frames([0.3, -0.5, 1.1], [1.5, 1.5, 1.5], [0, 0, 0], [0, 0, 0])
    th = np.cumsum([0.3, -0.5, 1.1])
    for i in range(3):
        np.testing.assert_allclose(f.W[i], kin.rotation(th[i]), atol=1e-15)
    np.testing.assert_allclose(f.alpha, th)
    expect = sum(1.5 * np.array([np.cos(a), np.sin(a)]) for a in th)
    np.testing.assert_allclose(f.r[-1], expect, atol=1e-14)
    assert np.allclose(kin.frames([0, 0], [1, 2], [0, 0], [0, 0]).r[-1], [3, 0])


def test_elastic_slope_enters_next_frame_and_alpha():
    f = kin.frames([0.0, 0.0], [1.0, 1.0], [0.01, 0.0], [0.02, 0.0])
    np.testing.assert_allclose(f.W[1], kin.elastic_rotation(0.02))
    np.testing.assert_allclose(f.alpha, [0.0, 0.02])
    np.testing.assert_allclose(f.alpha_hat, [0.0, 0.02, 0.02])
    np.testing.assert_allclose(f.r[1], [1.0, 0.01])
    np.testing.assert_allclose(f.r[2], [1.0 + 1.0, 0.01 + 0.02])


def test_frame_rates_match_finite_differences():
    """Eqs. (C.16)-(C.19) with the product rule of (C.18) restored, against central differences."""
    rng = np.random.default_rng(0)
    q0, qd = rng.normal(size=3), rng.normal(size=3)
    s0, sd = rng.normal(scale=0.05, size=3), rng.normal(scale=0.5, size=3)
    L = [1.5, 1.5, 1.5]
    h = 1e-6

    def W(t):
        return kin.frames(q0 + t * qd, L, np.zeros(3), s0 + t * sd).W

    fd = (W(h) - W(-h)) / (2 * h)
    np.testing.assert_allclose(kin.frame_rates(q0, qd, s0, sd), fd, atol=1e-8)


def test_printed_c18_is_wrong():
    """(C.18) as printed (Ŵ_{i-1} A_i + Ŵ_{i-1} Ȧ_i) differs from the true rate once an inner joint moves."""
    q0, qd = np.array([0.2, 0.4]), np.array([1.0, 0.0])
    h = 1e-6
    L = [1.0, 1.0]

    def W(t):
        return kin.frames(q0 + t * qd, L, [0, 0], [0, 0]).W

    true = (W(h) - W(-h)) / (2 * h)
    f = kin.frames(q0, L, [0, 0], [0, 0])
    printed = f.W_hat[1] @ kin.rotation(q0[1]) + f.W_hat[1] @ (kin.S @ kin.rotation(q0[1]) * qd[1])
    assert np.abs(printed - true[1]).max() > 0.5
    np.testing.assert_allclose(kin.frame_rates(q0, qd, [0, 0], [0, 0])[1], true[1], atol=1e-8)


def test_model_tips_agree_with_kinematics():
    arm = fl.lab.three_link_arm()
    m = fl.amm.AssumedModesModel(arm, 2, backend="python")
    rng = np.random.default_rng(1)
    q = np.concatenate([rng.uniform(-3, 3, 3), rng.normal(scale=0.05, size=6)])
    qf = q[3:].reshape(3, 2)
    phie = np.array([md.phi_e for md in m.modes])
    dphie = np.array([md.dphi_e for md in m.modes])
    we = kin.tip_deflections(qf, phie)
    np.testing.assert_allclose(m.tip_deflections(q), we)
    f = kin.frames(q[:3], arm.length, we, kin.tip_deflections(qf, dphie))
    np.testing.assert_allclose(m.tip_positions(q), f.r[1:], atol=1e-13)
    # link_points at the tip coordinate equals r_{i+1}
    np.testing.assert_allclose(kin.link_points(f, 2, [1.5], we[2])[0], f.r[3], atol=1e-14)


def test_bad_input():
    with pytest.raises(ValueError, match="lengths"):
        kin.frames([0.0], [-1.0], [0.0], [0.0])
    with pytest.raises(ValueError, match="q_r"):
        kin.frames([np.nan], [1.0], [0.0], [0.0])
    with pytest.raises(ValueError, match="w_e"):
        kin.frames([0.0, 0.0], [1.0, 1.0], [0.0], [0.0, 0.0])
