"""Every code path of the assumed-modes model gives the same dynamics (issue 7 §4, STYLE "every code path").

Paths: the numba kernels and the plain-Python generated code (``backend=``), and the two generated forms of the
M, c, g assembly — straight-line code for N <= ``UNROLL_MAX_N`` (3 links x 2 modes, N = 9) and the loop form
above it (4 links x 3 modes, N = 16). Each is compared with the independent automatic-differentiation route of
``flexlib.amm.numeric`` (Eqs. (C.59), (C.62), (C.63)) and with the other backend.
"""
from dataclasses import replace

import numpy as np
import pytest

import flexlib as fl
from flexlib.models.amm.codegen import UNROLL_MAX_N
from flexlib.models.amm.numeric import numeric_mcg


def _arm(n_links):
    """The lab arm for 3 links; more links cycle its three link sections (as benchmarks/bench_amm.py does)."""
    a = fl.lab.three_link_arm(2.0)
    if n_links == 3:
        return a
    cyc = lambda t: tuple(t[i % 3] for i in range(n_links))   # noqa: E731
    return replace(a, length=cyc(a.length), width=cyc(a.width), height=cyc(a.height), wall=cyc(a.wall),
                   rho_A=cyc(a.rho_A), EI=cyc(a.EI), link_mass=cyc(a.link_mass), J_link=cyc(a.J_link),
                   hub_masses_kg=cyc(a.hub_masses_kg), hub_inertias=cyc(a.hub_inertias),
                   damping_ratio=cyc(a.damping_ratio), joint_friction=cyc(a.joint_friction))


SIZES = {"straight-line 3x2": (3, 2), "loop form 4x3": (4, 3)}


@pytest.fixture(scope="module", params=list(SIZES), ids=list(SIZES))
def pair(request):
    n, nf = SIZES[request.param]
    arm = _arm(n)
    py = fl.amm.AssumedModesModel(arm, nf, q_r0=np.linspace(0.2, -0.4, n), backend="python")
    nb = fl.amm.AssumedModesModel(arm, nf, q_r0=np.linspace(0.2, -0.4, n), modes=py.modes, backend="numba")
    return arm, py, nb


def _states(model, k=3, seed=7):
    rng = np.random.default_rng(seed)
    n = model.n_links
    for _ in range(k):
        q = np.r_[rng.uniform(-np.pi, np.pi, n), 0.02 * rng.standard_normal(model.N - n)]
        qd = np.r_[rng.uniform(-1, 1, n), 0.1 * rng.standard_normal(model.N - n)]
        yield q, qd


def test_the_sizes_exercise_both_generated_forms():
    assert SIZES["straight-line 3x2"][0] * (1 + SIZES["straight-line 3x2"][1]) <= UNROLL_MAX_N
    assert SIZES["loop form 4x3"][0] * (1 + SIZES["loop form 4x3"][1]) > UNROLL_MAX_N


def test_generated_mcg_equals_independent_autodiff(pair):
    arm, py, _ = pair
    for q, qd in _states(py):
        M, c, g = py.mcg(q, qd)
        Mn, cn, gn = numeric_mcg(q, qd, py.modes, arm.hub_masses_kg, arm.hub_inertias, arm.payload_kg,
                                 arm.payload_inertia, py.gravity_vector, quadrature=False)
        scale = np.abs(Mn).max()
        np.testing.assert_allclose(M, Mn, atol=1e-10 * scale, rtol=0)
        np.testing.assert_allclose(c, cn, atol=1e-10 * max(np.abs(cn).max(), 1.0), rtol=0)
        np.testing.assert_allclose(g, gn, atol=1e-10 * max(np.abs(gn).max(), 1.0), rtol=0)


def test_numba_and_python_backends_agree_on_the_right_hand_side(pair):
    _, py, nb = pair
    rng = np.random.default_rng(3)
    for q, qd in _states(py):
        y = np.r_[q, qd]
        tau = np.r_[rng.uniform(-5, 5, py.n_links), np.zeros(py.N - py.n_links)]
        a_py, a_nb = py.rhs(0.0, y, tau), nb.rhs(0.0, y, tau)
        np.testing.assert_allclose(a_nb, a_py, atol=1e-9 * np.abs(a_py).max(), rtol=0)


@pytest.mark.parametrize("method", ["rk4", "rk8"])
def test_numba_and_python_backends_agree_on_a_short_simulation(pair, method):
    _, py, nb = pair
    y0 = py.initial_state(q_r=py.q_r0, q_f=np.full(py.N - py.n_links, 1e-3))
    r_py = py.simulate(0.02, y0, dt=5e-4, method=method, energies=False)
    r_nb = nb.simulate(0.02, y0, dt=5e-4, method=method, energies=False)
    np.testing.assert_allclose(r_nb.q, r_py.q, atol=1e-10, rtol=0)
    assert np.abs(r_nb.q[-1] - y0[:py.N]).max() > 1e-6          # the state actually moved
