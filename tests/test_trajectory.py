"""Quintic of Eq. (D.3): coefficients against the solved boundary-value system, held ends, erratum, bad input."""
import numpy as np
import pytest

import flexlib as fl
from flexlib.control import trajectory as tr


def _solved(q0, qf, T, v0, vf, a0, af):
    """Independent: the six boundary conditions as a 6x6 linear system, solved numerically."""
    def rows(t):
        return [[t ** k for k in range(6)],
                [k * t ** (k - 1) if k else 0.0 for k in range(6)],
                [k * (k - 1) * t ** (k - 2) if k > 1 else 0.0 for k in range(6)]]
    A = np.array(rows(0.0) + rows(T))
    return np.linalg.solve(A, np.array([q0, v0, a0, qf, vf, af]))


@pytest.mark.parametrize("seed", range(5))
def test_coefficients_solve_the_six_boundary_conditions(seed):
    rng = np.random.default_rng(seed)
    q0, qf, v0, vf, a0, af = rng.normal(size=(6, 3))
    T = rng.uniform(0.3, 5.0)
    c = tr.quintic_coefficients(q0, qf, T, v0, vf, a0, af)
    for j in range(3):
        np.testing.assert_allclose(c[:, j], _solved(q0[j], qf[j], T, v0[j], vf[j], a0[j], af[j]),
                                   rtol=1e-10, atol=1e-10)
    q, qd, qdd = tr.quintic(q0, qf, T, np.array([0.0, T]), v0=v0, vf=vf, a0=a0, af=af)
    np.testing.assert_allclose(q, [q0, qf], atol=1e-12)
    np.testing.assert_allclose(qd, [v0, vf], atol=1e-10)
    np.testing.assert_allclose(qdd, [a0, af], atol=1e-9)


def test_derivatives_match_finite_differences_and_rest_to_rest_shape():
    q0, qf = np.radians([90, -90, -45]), np.radians([80, -45, -90])
    t = np.linspace(0, 1, 2001)
    q, qd, qdd = fl.trajectory.quintic(q0, qf, 1.0, t)
    assert q.shape == qd.shape == qdd.shape == (2001, 3)
    np.testing.assert_allclose(np.gradient(q, t, axis=0)[5:-5], qd[5:-5], atol=1e-5)
    np.testing.assert_allclose(np.gradient(qd, t, axis=0)[5:-5], qdd[5:-5], atol=1e-4)
    # rest-to-rest symmetry: half-way position at t_f/2, peak speed 15/8 (qf-q0)/t_f there
    np.testing.assert_allclose(q[1000], (q0 + qf) / 2, atol=1e-12)
    np.testing.assert_allclose(qd[1000], 15 / 8 * (qf - q0), rtol=1e-12)


def test_outside_the_interval_the_end_state_is_held():
    q, qd, qdd = tr.quintic([0.0], [2.0], 1.0, np.array([-1.0, -1e-9, 1.0 + 1e-9, 3.0]))
    np.testing.assert_allclose(q[:, 0], [0, 0, 2, 2], atol=1e-8)
    assert np.all(qd == 0) and np.all(qdd == 0)


def test_scalar_boundary_values_give_one_column():
    q, qd, qdd = tr.quintic(0.0, 1.0, 2.0, np.linspace(0, 2, 7))
    assert q.shape == (7, 1)


def test_printed_a4_misses_acceleration_term():
    """(D.3) as printed: with a start acceleration the printed polynomial misses q(t_f)."""
    printed = tr.quintic_coefficients_printed(0.0, 1.0, 1.0, a0=1.0)
    assert abs(printed[:, 0].sum() - 1.0) > 0.4            # q(t_f) = sum of coefficients at t_f = 1
    np.testing.assert_allclose(tr.quintic_coefficients(0.0, 1.0, 1.0, a0=1.0)[:, 0].sum(), 1.0)
    # and rest to rest they coincide: the erratum does not touch Sec. D.4's moves
    np.testing.assert_allclose(tr.quintic_coefficients_printed([0.3, 1], [1, 2], 5.0),
                               tr.quintic_coefficients([0.3, 1], [1, 2], 5.0))
    assert tr.ERRATA[0]["where"].startswith("Eq. (D.3)")


@pytest.mark.parametrize("kwargs, word", [
    (dict(q0=[0.0], qf=[1.0], t_f=0.0, t=[0.0]), "t_f"),
    (dict(q0=[0.0], qf=[1.0], t_f=-1.0, t=[0.0]), "t_f"),
    (dict(q0=[0.0], qf=[1.0], t_f=np.nan, t=[0.0]), "t_f"),
    (dict(q0=[np.nan], qf=[1.0], t_f=1.0, t=[0.0]), "q0"),
    (dict(q0=[0.0, 1.0], qf=[1.0, 2.0, 3.0], t_f=1.0, t=[0.0]), "qf"),
    (dict(q0=[0.0], qf=[1.0], t_f=1.0, t=[0.0, np.nan]), "sample 1"),
    (dict(q0=[[0.0]], qf=[1.0], t_f=1.0, t=[0.0]), "q0"),
])
def test_bad_input_names_the_parameter(kwargs, word):
    with pytest.raises(ValueError, match=word):
        tr.quintic(**kwargs)
