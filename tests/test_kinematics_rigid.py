"""Rigid kinematics of Paper E, Eqs. (E.1)-(E.3): finite differences, DH limits (Table E.1), bad input."""
import numpy as np
import pytest

import flexlib as fl
from flexlib.models import kinematics as kin

L3 = np.array([1.5, 1.5, 1.5])


def test_forward_straight_and_folded():
    np.testing.assert_allclose(kin.rigid_forward([0, 0, 0], L3), [4.5, 0.0])
    np.testing.assert_allclose(kin.rigid_forward([np.pi / 2, 0, 0], L3), [0.0, 4.5], atol=1e-12)
    np.testing.assert_allclose(kin.rigid_forward([0, np.pi, np.pi], L3), [1.5, 0.0], atol=1e-12)
    pts = kin.rigid_joint_positions([0.3, -0.7, 1.1], L3)
    np.testing.assert_allclose(np.linalg.norm(np.diff(pts, axis=0), axis=1), L3)
    np.testing.assert_allclose(pts[-1], kin.rigid_forward([0.3, -0.7, 1.1], L3))


def test_forward_matches_flexible_frames_when_undeformed():
    """The rigid limit of Paper C's flexible kinematics (C.4) is (E.1)."""
    q = np.array([0.4, -1.2, 0.9])
    f = kin.frames(q, L3, np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(f.r[-1], kin.rigid_forward(q, L3), atol=1e-14)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_jacobian_and_jdot_against_finite_differences(n):
    rng = np.random.default_rng(n)
    lengths = rng.uniform(0.5, 2.0, n)
    for _ in range(5):
        q, qd = rng.uniform(-np.pi, np.pi, n), rng.normal(size=n)
        h = 1e-6
        Jfd = np.stack([(kin.rigid_forward(q + h * e, lengths) - kin.rigid_forward(q - h * e, lengths)) / (2 * h)
                        for e in np.eye(n)], axis=1)
        np.testing.assert_allclose(kin.rigid_jacobian(q, lengths), Jfd, atol=1e-8)
        # J̇ = d/dt J(q + t q̇)
        Jdfd = (kin.rigid_jacobian(q + h * qd, lengths) - kin.rigid_jacobian(q - h * qd, lengths)) / (2 * h)
        np.testing.assert_allclose(kin.rigid_jacobian_dot(q, qd, lengths), Jdfd, atol=1e-8)
        # (E.3): ẍ = J q̈ + J̇ q̇ along q(t) = q + q̇ t + ½ q̈ t²
        qdd = rng.normal(size=n)
        x = [kin.rigid_forward(q + qd * t + 0.5 * qdd * t * t, lengths) for t in (-1e-4, 0.0, 1e-4)]
        xdd_fd = (x[0] - 2 * x[1] + x[2]) / 1e-8
        xdd = kin.rigid_jacobian(q, lengths) @ qdd + kin.rigid_jacobian_dot(q, qd, lengths) @ qd
        np.testing.assert_allclose(xdd, xdd_fd, atol=1e-5)


def test_vectorised_over_leading_dims():
    rng = np.random.default_rng(7)
    Q, QD = rng.normal(size=(4, 2, 3)), rng.normal(size=(4, 2, 3))
    X, J, Jd = kin.rigid_forward(Q, L3), kin.rigid_jacobian(Q, L3), kin.rigid_jacobian_dot(Q, QD, L3)
    assert X.shape == (4, 2, 2) and J.shape == (4, 2, 2, 3) and Jd.shape == (4, 2, 2, 3)
    np.testing.assert_allclose(J[2, 1], kin.rigid_jacobian(Q[2, 1], L3))
    np.testing.assert_allclose(Jd[3, 0], kin.rigid_jacobian_dot(Q[3, 0], QD[3, 0], L3))
    np.testing.assert_allclose(X[1, 1], kin.rigid_forward(Q[1, 1], L3))


def test_bad_input():
    with pytest.raises(ValueError, match="lengths"):
        kin.rigid_forward([0, 0, 0], [1.0, 1.0])
    with pytest.raises(ValueError, match="lengths"):
        kin.rigid_jacobian([0, 0], [1.0, -1.0])
    with pytest.raises(ValueError, match="q contains NaN"):
        kin.rigid_forward([0, np.nan, 0], L3)
    with pytest.raises(ValueError, match="qd"):
        kin.rigid_jacobian_dot([0, 0, 0], [0, np.inf, 0], L3)
    with pytest.raises(ValueError, match="qd must have the shape"):
        kin.rigid_jacobian_dot(np.zeros((2, 3)), np.zeros(3), L3)


def test_lab_arm_lengths_are_table_e1():
    assert tuple(fl.lab.three_link_arm().length) == (1.5, 1.5, 1.5)


def test_planar3_ik_inverts_the_forward_kinematics_for_both_elbows():
    rng = np.random.default_rng(3)
    L = [1.5, 1.2, 0.9]
    q = rng.uniform(-2.5, 2.5, size=(200, 3))
    q[:, 1] = np.abs(q[:, 1]) + 0.05                       # elbow +1 family
    for sign in (1, -1):
        qs = q * [1, sign, 1]
        p, phi = kin.rigid_forward(qs, L), qs.sum(axis=1)
        back = kin.planar3_ik(p, phi, L, sign)
        np.testing.assert_allclose(kin.rigid_forward(back, L), p, atol=1e-12)
        np.testing.assert_allclose(np.angle(np.exp(1j * (back - qs))), 0.0, atol=1e-9)
    _, _, r2, c2 = kin.planar3_wrist([[9.0, 0.0]], 0.0, L)    # out of reach: |cos q2| > 1, the IK clips
    assert c2[0] > 1 and np.isclose(r2[0], (9.0 - 0.9) ** 2)


def test_planar3_ik_bad_input():
    with pytest.raises(ValueError, match="elbow"):
        kin.planar3_ik([1.0, 1.0], 0.0, [1.0, 1.0, 1.0], 0)
    with pytest.raises(ValueError, match="phi"):
        kin.planar3_ik([1.0, 1.0], np.nan, [1.0, 1.0, 1.0], 1)
    with pytest.raises(ValueError, match="lengths"):
        kin.planar3_ik([1.0, 1.0], 0.0, [1.0, -1.0, 1.0], 1)
