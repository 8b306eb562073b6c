"""MATLAB's ``ode23`` formula run with a fixed step: what "ode23 with a fixed step size of 0.01 s" can mean.

Paper B (Secs. B.3.1, B.3.3) computes its tables and drop responses "using MATLAB ode23 for time integration
with fixed step size of 0.01 s". ``ode23`` is the explicit Bogacki-Shampine 3(2) pair; its third-order formula
taken with a fixed step ``h`` is the Runge-Kutta method of :func:`bogacki_shampine_tableau`, integrated here by
:func:`flexlib.simulate.rk_fixed`. Its stability function is ``R(z) = 1 + z + z^2/2 + z^3/6`` (every explicit
3-stage third-order method has it), and a fixed-step run of a linear(ised) model stays bounded only when
``|R(lambda h)| <= 1`` for every eigenvalue ``lambda`` (:func:`amplification`).
"""
from __future__ import annotations

import numpy as np

from flexlib.checks import count, positive

__all__ = ["bogacki_shampine_tableau", "stability_function", "amplification", "fixed_step_run"]


def bogacki_shampine_tableau() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Butcher tableau ``(A, b, c)`` of the third-order Bogacki-Shampine formula used by MATLAB's ``ode23``.

    Beyond the thesis (the thesis names the solver, Sec. B.3.1).

    Returns
    -------
    tuple of ndarray
        ``A`` (3, 3), ``b`` (3,), ``c`` (3,).

    Examples
    --------
    >>> A, b, c = bogacki_shampine_tableau()
    >>> float(b.sum()), [float(x) for x in c]
    (1.0, [0.0, 0.5, 0.75])
    """
    A = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.75, 0.0]])
    b = np.array([2.0, 3.0, 4.0]) / 9.0
    c = np.array([0.0, 0.5, 0.75])
    return A, b, c


def stability_function(z):
    """Stability function ``R(z) = 1 + z + z^2/2 + z^3/6`` of a 3-stage third-order explicit method.

    Beyond the thesis.

    Parameters
    ----------
    z : complex or array_like
        ``lambda h``.

    Returns
    -------
    complex or ndarray
        ``R(z)``.

    Examples
    --------
    >>> abs(stability_function(-1.0))
    0.3333333333333333
    """
    z = np.asarray(z, dtype=complex) if np.ndim(z) else complex(z)
    return 1 + z + z ** 2 / 2 + z ** 3 / 6


def amplification(M, C, K, h: float) -> float:
    """Largest per-step amplification ``max |R(lambda h)|`` of a fixed-step ode23 run of ``M q'' + C q' + K q = 0``.

    Beyond the thesis: the linearised LPM of Eqs. (B.14)-(B.18) (:meth:`flexlib.lpm.LumpedBeam.linearization`).

    Parameters
    ----------
    M, C, K : array_like (n, n)
        Mass, damping and stiffness matrices.
    h : float
        Fixed step, s.

    Returns
    -------
    float
        ``> 1`` means the run diverges.
    """
    from scipy import linalg

    h = positive("h", h)
    M, C, K = (np.atleast_2d(np.asarray(x, float)) for x in (M, C, K))
    n = M.shape[0]
    if M.shape != (n, n) or C.shape != (n, n) or K.shape != (n, n):
        raise ValueError(f"M, C and K must be square of the same size, got {M.shape}, {C.shape}, {K.shape}")
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-linalg.solve(M, K), -linalg.solve(M, C)]])
    return float(np.max(np.abs(stability_function(linalg.eigvals(A) * h))))


def fixed_step_run(rhs, x0, h: float, n_steps: int) -> np.ndarray:
    """End state of a fixed-step ode23 (Bogacki-Shampine) run of ``x' = rhs(x)``.

    Beyond the thesis; uses :func:`flexlib.simulate.rk_fixed` with :func:`bogacki_shampine_tableau`.

    Parameters
    ----------
    rhs : callable
        ``rhs(x) -> x'`` (autonomous).
    x0 : array_like
        Initial state.
    h : float
        Fixed step, s.
    n_steps : int
        Number of steps.

    Returns
    -------
    ndarray
        The state after ``n_steps`` steps.

    Examples
    --------
    >>> x = fixed_step_run(lambda x: -x, [1.0], 0.01, 100)
    >>> bool(abs(x[0] - np.exp(-1.0)) < 1e-6)
    True
    """
    from .simulate import rk_fixed

    h = positive("h", h)
    n_steps = count("n_steps", n_steps)
    _, Y = rk_fixed(lambda t, x: rhs(x), x0, n_steps * h, h, tableau=bogacki_shampine_tableau(),
                    name="fixed-step ode23")
    return Y[-1]
