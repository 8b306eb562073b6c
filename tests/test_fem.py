"""flexlib.fem: Hermite Euler–Bernoulli cantilever against analytic limits and convergence."""
import math

import numpy as np
import pytest

from flexlib.models import fem

L, EI, RHO_A = 2.32, 5062.2, 0.8208  # Paper-B beam (Sec. B.3, Eq. (B.19))


def test_element_matrices_symmetric_rigid_modes():
    K, M = fem.beam_element_matrices(0.3, EI, RHO_A)
    assert np.allclose(K, K.T) and np.allclose(M, M.T)
    # rigid translation and rigid rotation carry no strain energy
    l = 0.3
    for u in (np.array([1.0, 0, 1.0, 0]), np.array([0.0, 1.0, l, 1.0])):
        assert np.allclose(K @ u, 0.0, atol=1e-9 * np.abs(K).max())
    u = np.array([1.0, 0, 1.0, 0])
    assert u @ M @ u == pytest.approx(RHO_A * l)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_clamped_free_beta_l_roots():
    np.testing.assert_allclose(fem.clamped_free_beta_l(3), [1.8751, 4.6941, 7.8548], atol=5e-5)


@pytest.mark.parametrize("n_el", [20, 40])
def test_clamped_free_frequencies_converge(n_el):
    beam = fem.Cantilever(L, EI, RHO_A, n_el)
    bl = fem.clamped_free_beta_l(3)
    exact = bl**2 / (2 * math.pi * L**2) * math.sqrt(EI / RHO_A)
    f = beam.eigenfrequencies_hz(3)
    assert np.all(f >= exact * (1 - 1e-8))  # consistent-mass FE is an upper bound (Rayleigh-Ritz)
    np.testing.assert_allclose(f, exact, rtol=3e-5 if n_el == 20 else 2e-6)


def test_convergence_rate_is_fourth_order():
    exact = fem.clamped_free_beta_l(2)[1] ** 2 / (2 * math.pi * L**2) * math.sqrt(EI / RHO_A)
    errs = [fem.Cantilever(L, EI, RHO_A, n).eigenfrequencies_hz(2)[1] - exact for n in (4, 8)]
    rate = math.log2(errs[0] / errs[1])
    assert 3.5 < rate < 4.5


@pytest.mark.parametrize("mu,j", [(1.0, 0.0), (1.6, 0.0), (1.0, 0.05), (2.0, 0.2)])
def test_tip_body_frequency_equation(mu, j):
    beam = fem.Cantilever(1.0, 1.0, 1.0, 40, tip_mass=mu, tip_inertia=j)
    bl = fem.tip_mass_beta_l(3, mu, j)
    np.testing.assert_allclose(np.sqrt(2 * math.pi * beam.eigenfrequencies_hz(3)), bl, rtol=2e-6)


def test_tip_mass_equation_known_value():
    # mu = 1: beta_1 L = 1.24792 (classic tabulated root of the tip-mass frequency equation)
    assert fem.tip_mass_beta_l(1, 1.0)[0] == pytest.approx(1.24792, abs=2e-5)


def test_static_limits_end_and_uniform_load():
    beam = fem.Cantilever(L, EI, RHO_A, 4)  # cubic Hermite elements are nodally exact for these loads
    F = 4.5 * 9.81
    assert beam.static_tip_deflection(F, gravity=False) == pytest.approx(F * L**3 / (3 * EI), rel=1e-10)
    q = RHO_A * 9.81
    assert beam.static_tip_deflection(0.0) == pytest.approx(q * L**4 / (8 * EI), rel=1e-10)
    # Eq. (B.5): superposition, and the tip mass weight counts under gravity
    both = fem.Cantilever(L, EI, RHO_A, 4, tip_mass=4.5).static_tip_deflection(0.0)
    assert both == pytest.approx(F * L**3 / (3 * EI) + q * L**4 / (8 * EI), rel=1e-10)
    # Paper-B analytic value, Sec. B.3: 0.0363 m
    assert round(F * L**3 / (3 * EI), 4) == 0.0363


def test_root_spring_adds_rigid_rotation():
    kr = 6.0e4
    F = 44.145
    beam = fem.Cantilever(L, EI, RHO_A, 6, root_spring=kr)
    assert beam.static_tip_deflection(F, gravity=False) == pytest.approx(F * L**3 / (3 * EI) + F * L**2 / kr,
                                                                         rel=1e-10)
    stiff = fem.Cantilever(L, EI, RHO_A, 20, root_spring=1e12).eigenfrequencies_hz(3)
    np.testing.assert_allclose(stiff, fem.Cantilever(L, EI, RHO_A, 20).eigenfrequencies_hz(3), rtol=1e-6)
    soft = fem.Cantilever(L, EI, RHO_A, 20, root_spring=kr).eigenfrequencies_hz(1)
    assert soft[0] < stiff[0]


def test_mode_shapes_normalisation_and_orthogonality():
    beam = fem.Cantilever(L, EI, RHO_A, 30, tip_mass=2.8, tip_inertia=0.01)
    x, W = beam.mode_shapes(3)
    np.testing.assert_allclose(W[-1], 1.0)
    assert W[0] == pytest.approx(np.zeros(3), abs=1e-14)
    _, phi = beam.modes(3)
    _, M = beam.matrices()
    np.testing.assert_allclose(phi.T @ M @ phi, np.eye(3), atol=1e-10)
    # first mode of a heavily tip-loaded cantilever is close to the static end-load shape
    xi = x / L
    static = (3 * xi**2 - xi**3) / 2
    assert np.max(np.abs(W[:, 0] - static)) < 0.02


def test_geometric_matrix_gives_foreshortening():
    beam = fem.Cantilever(L, EI, RHO_A, 8)
    u = beam.static_displacement(beam.load_vector(tip_force=-10.0))
    w_tip = u[beam.tip_w]
    # w = w_tip (3 xi^2 - xi^3)/2  ->  1/2 int w'^2 dx = 0.6 w_tip^2 / L
    assert 0.5 * u @ beam.geometric_matrix() @ u == pytest.approx(0.6 * w_tip**2 / L, rel=1e-10)


@pytest.mark.parametrize(
    "kwargs,name",
    [
        (dict(length=0.0), "length"),
        (dict(length=-1.0), "length"),
        (dict(EI=0.0), "EI"),
        (dict(rho_A=-2.0), "rho_A"),
        (dict(n_elements=0), "n_elements"),
        (dict(n_elements=2.5), "n_elements"),
        (dict(tip_mass=-1.0), "tip_mass"),
        (dict(tip_inertia=float("nan")), "tip_inertia"),
        (dict(root_spring=0.0), "root_spring"),
    ],
)
def test_bad_input_names_parameter(kwargs, name):
    args = dict(length=L, EI=EI, rho_A=RHO_A, n_elements=4)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        fem.Cantilever(**args)


def test_bad_element_input():
    with pytest.raises(ValueError, match="length"):
        fem.beam_element_matrices(-0.1, EI, RHO_A)
    with pytest.raises(ValueError, match="EI"):
        fem.beam_element_matrices(0.1, 0.0, RHO_A)
    with pytest.raises(ValueError, match="rho_A"):
        fem.beam_element_matrices(0.1, EI, float("inf"))
    with pytest.raises(ValueError, match="n must"):
        fem.Cantilever(L, EI, RHO_A, 2).eigenfrequencies_hz(9)
