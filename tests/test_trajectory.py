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


def _printed_d3():
    """(D.3) transcribed from the thesis text as sympy expressions (independent of flexlib's code)."""
    import sympy as sp
    q0, qf, v0, vf, a0, af, T = sp.symbols("q0 qf v0 vf a0 af t_f", real=True)
    printed = [q0, v0, a0 / 2,
               (20 * (qf - q0) - (8 * vf + 12 * v0) * T - (3 * a0 - af) * T ** 2) / (2 * T ** 3),
               (30 * (q0 - qf) + (14 * vf + 16 * v0) * T) / (2 * T ** 4),
               (12 * (qf - q0) - (6 * vf + 6 * v0) * T - (a0 - af) * T ** 2) / (2 * T ** 5)]
    return (q0, qf, v0, vf, a0, af, T), printed


def _solved_d3():
    """The six boundary conditions of (D.3) solved by sympy."""
    import sympy as sp
    (q0, qf, v0, vf, a0, af, T), _ = _printed_d3()
    t = sp.Symbol("t")
    c = sp.symbols("c0:6")
    q = sum(ck * t ** k for k, ck in enumerate(c))
    eqs = [q.subs(t, 0) - q0, sp.diff(q, t).subs(t, 0) - v0, sp.diff(q, t, 2).subs(t, 0) - a0,
           q.subs(t, T) - qf, sp.diff(q, t).subs(t, T) - vf, sp.diff(q, t, 2).subs(t, T) - af]
    sol = sp.solve(eqs, c, dict=True)[0]
    return [sp.simplify(sol[ck]) for ck in c]


def test_printed_a4_misses_acceleration_term():
    """(D.3) as printed against sympy's solution: a_0..a_3 and a_5 agree, a_4 misses (3 a0 - 2 af)/(2 t_f^2)."""
    import sympy as sp
    (q0, qf, v0, vf, a0, af, T), printed = _printed_d3()
    solved = _solved_d3()
    for k in (0, 1, 2, 3, 5):                                   # "a_3 and a_5 as printed agree"
        assert sp.simplify(printed[k] - solved[k]) == 0, k
    assert sp.simplify(solved[4] - printed[4] - (3 * a0 - 2 * af) / (2 * T ** 2)) == 0
    end_miss = sp.simplify(sum(p * T ** k for k, p in enumerate(printed)) - qf)
    assert sp.simplify(end_miss + (3 * a0 - 2 * af) * T ** 2 / 2) == 0
    # the erratum's worked example: q0 = 0, qf = 1, t_f = 1, qdd_0 = 1
    ex = {q0: 0, qf: 1, v0: 0, vf: 0, a0: 1, af: 0, T: 1}
    coeffs = [p.subs(ex) for p in printed]
    assert coeffs == [0, 0, sp.Rational(1, 2), sp.Rational(17, 2), -15, sp.Rational(11, 2)]
    assert sum(coeffs) == sp.Rational(-1, 2)                    # q(t_f) of the printed polynomial
    assert "[0, 0, 0.5, 8.5, -15, 5.5]" in tr.ERRATA[0]["evidence"] and "-0.5" in tr.ERRATA[0]["evidence"]
    # flexlib's printed and correct coefficients are the sympy expressions, for random boundary values
    rng = np.random.default_rng(7)
    for _ in range(3):
        vals = {**dict(zip((q0, qf, v0, vf, a0, af), rng.normal(size=6))), T: rng.uniform(0.5, 3.0)}
        args = [vals[s] for s in (q0, qf)] + [vals[T]] + [vals[s] for s in (v0, vf, a0, af)]
        np.testing.assert_allclose(tr.quintic_coefficients_printed(*args)[:, 0],
                                   [float(p.subs(vals)) for p in printed], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(tr.quintic_coefficients(*args)[:, 0],
                                   [float(p.subs(vals)) for p in solved], rtol=1e-12, atol=1e-12)
    printed_end = tr.quintic_coefficients_printed(0.0, 1.0, 1.0, a0=1.0)[:, 0].sum()
    assert printed_end == pytest.approx(-0.5, abs=1e-12)        # q(t_f) = sum of the coefficients at t_f = 1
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
