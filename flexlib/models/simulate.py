"""Time integration of the equations of motion (C.61): the thesis's fixed-step RK4 and an adaptive reference.

Section C.4.3 integrates with a classical fourth-order Runge-Kutta method at a fixed 1 ms step. We provide that
integrator (:func:`rk4`) and an accurate reference (:func:`reference`, scipy's ``solve_ivp`` with DOP853 or
Radau at tight tolerances) so the fixed-step results can be judged; :class:`SimResult` holds the time series.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

__all__ = ["SimResult", "rk4", "rk_fixed", "reference", "check_step", "Progress", "fixed_step_tableau",
           "dop853_tableau", "FIXED_STEP_TABLEAUS"]


@dataclass(frozen=True)
class SimResult:
    """A simulated trajectory.

    Attributes
    ----------
    t : ndarray (K,)
        Time in s.
    q, qd : ndarray (K, N)
        Generalised coordinates (C.56) and rates.
    energies : dict of str -> ndarray (K,)
        ``kinetic``, ``gravitational``, ``elastic``, ``total`` in J (empty if not computed).
    method : str
        Integrator used.
    wall_s : float
        Wall time of the integration in s.
    info : dict
        Integrator details (step, number of right-hand-side evaluations, ...).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    energies: dict = field(default_factory=dict)
    method: str = ""
    wall_s: float = 0.0
    info: dict = field(default_factory=dict)

    @property
    def y(self) -> np.ndarray:
        """State history ``[q, q̇]`` of shape (K, 2N)."""
        return np.hstack([self.q, self.qd])

    def energy_drift(self) -> float:
        """Largest relative change of the total energy, ``max|E(t) - E(0)| / max(|E(0)|, max T)``.

        Beyond the thesis (an accuracy measure of the integrators of Section C.4.3).

        Returns
        -------
        float
        """
        if "total" not in self.energies:
            raise ValueError("energies were not computed for this result")
        E = self.energies["total"]
        scale = max(abs(E[0]), float(np.max(np.abs(self.energies["kinetic"]))), 1e-300)
        return float(np.max(np.abs(E - E[0])) / scale)


class Progress:
    """Minimal progress reporter for long runs: prints at every ``every`` fraction to ``stream``. Beyond the thesis.

    Parameters
    ----------
    total : float
        Value that means "done" (e.g. the simulated duration, s).
    every : float
        Fraction between two reports.
    stream : file, optional
        Output (default ``sys.stderr``).
    label : str
        Prefix of the printed lines.
    """

    def __init__(self, total: float, every: float = 0.1, stream=None, label: str = "simulate"):
        self.total, self.every, self.label = float(total), float(every), label
        self.stream = stream if stream is not None else sys.stderr
        self._next = every
        self._t0 = time.perf_counter()

    def __call__(self, done: float) -> None:
        frac = done / self.total if self.total > 0 else 1.0
        if frac + 1e-12 >= self._next:
            el = time.perf_counter() - self._t0
            print(f"[{self.label}] {100 * frac:5.1f} %  ({el:.1f} s)", file=self.stream, flush=True)
            while self._next <= frac + 1e-12:
                self._next += self.every


def check_step(dt: float, t_end: float) -> int:
    """Validate a fixed step and return the number of steps ``round(t_end / dt)``. Beyond the thesis.

    Parameters
    ----------
    dt : float
        Step, s (> 0).
    t_end : float
        Duration, s (> 0, a whole number of steps).

    Returns
    -------
    int

    Raises
    ------
    ValueError
        If ``dt`` or ``t_end`` is not positive and finite, or ``t_end`` is not a whole number of steps.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive finite step in s, got {dt!r}")
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end must be a positive finite time in s, got {t_end!r}")
    n = int(round(t_end / dt))
    if n < 1 or abs(n * dt - t_end) > 1e-9 * max(1.0, t_end):
        raise ValueError(f"t_end={t_end} must be a whole number of steps dt={dt}")
    return n


def rk4(f: Callable[[float, np.ndarray], np.ndarray], y0, t_end: float, dt: float = 1e-3,
        progress: Callable[[float], None] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Classical fixed-step fourth-order Runge-Kutta integration (the thesis's integrator, Section C.4.3).

    Parameters
    ----------
    f : callable
        Right-hand side ``f(t, y) -> dy/dt``, e.g. Eq. (C.61) in first-order form.
    y0 : array_like
        Initial state.
    t_end : float
        Final time in s (a whole number of steps).
    dt : float
        Step in s (thesis: 1e-3).
    progress : callable, optional
        Called with the current time after every step.

    Returns
    -------
    t : ndarray (K,)
    Y : ndarray (K, len(y0))

    Examples
    --------
    >>> t, Y = rk4(lambda t, y: -y, [1.0], 1.0, 0.1)
    >>> bool(abs(Y[-1, 0] - np.exp(-1.0)) < 1e-6)
    True
    """
    return rk_fixed(f, y0, t_end, dt, RK4_TABLEAU, progress=progress, name="RK4")


#: Butcher tableau (A, b, c) of the classical fourth-order Runge-Kutta method.
RK4_TABLEAU = (np.array([[0.0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]]),
               np.array([1.0, 2.0, 2.0, 1.0]) / 6.0, np.array([0.0, 0.5, 0.5, 1.0]))


def dop853_tableau() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Butcher tableau ``(A, b, c)`` of the 12-stage, 8th-order Dormand-Prince method (scipy's DOP853 coefficients).

    Used at a fixed step (:func:`rk_fixed`, ``AssumedModesModel.simulate(method="rk8")``): for the lab arm it
    conserves energy ~100x better than RK4 at a quarter of the RHS evaluations (see ``benchmarks/bench_amm.py``).

    Examples
    --------
    >>> A, b, c = dop853_tableau()
    >>> A.shape, round(float(b.sum()), 12), bool(np.allclose(A.sum(axis=1), c))
    ((12, 12), 1.0, True)
    """
    from scipy.integrate._ivp import dop853_coefficients as dc

    n = dc.N_STAGES
    return np.array(dc.A[:n, :n], dtype=float), np.array(dc.B, dtype=float), np.array(dc.C[:n], dtype=float)


#: Fixed-step methods of the models, by name: their Butcher tableaux (A, b, c).
FIXED_STEP_TABLEAUS = ("rk4", "rk8")


def fixed_step_tableau(method: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Butcher tableau ``(A, b, c)`` of a fixed-step method: ``"rk4"`` (classical RK4, Section C.4.3) or ``"rk8"``
    (the 8th-order Dormand-Prince tableau of :func:`dop853_tableau`, beyond the thesis).

    Parameters
    ----------
    method : {"rk4", "rk8"}
        Method name.

    Returns
    -------
    A : ndarray (s, s)
    b, c : ndarray (s,)
    """
    if method == "rk4":
        return RK4_TABLEAU
    if method == "rk8":
        if "rk8" not in _TABLEAU_CACHE:
            _TABLEAU_CACHE["rk8"] = dop853_tableau()
        return _TABLEAU_CACHE["rk8"]
    raise ValueError(f"method must be one of {FIXED_STEP_TABLEAUS}, got {method!r}")


_TABLEAU_CACHE: dict = {}


def rk_fixed(f: Callable[[float, np.ndarray], np.ndarray], y0, t_end: float, dt: float,
             tableau: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
             progress: Callable[[float], None] | None = None, name: str = "Runge-Kutta") -> tuple[np.ndarray, np.ndarray]:
    """Fixed-step explicit Runge-Kutta with any Butcher tableau (default: 8th-order DOP853, :func:`dop853_tableau`).

    Beyond the thesis (the thesis's RK4 of Section C.4.3 is the special case ``RK4_TABLEAU``).

    Parameters
    ----------
    f : callable
        Right-hand side ``f(t, y)``.
    y0 : array_like
        Initial state.
    t_end : float
        Final time, s (a whole number of steps).
    dt : float
        Step, s.
    tableau : (A, b, c), optional
        Butcher tableau (default 8th-order Dormand-Prince).
    progress : callable, optional
        Called with the current time after every step.
    name : str
        Labels the error raised when the state becomes non-finite.

    Returns
    -------
    t : ndarray (K,)
    Y : ndarray (K, len(y0))

    Examples
    --------
    >>> t, Y = rk_fixed(lambda t, y: -y, [1.0], 1.0, 0.25)
    >>> bool(abs(Y[-1, 0] - np.exp(-1.0)) < 1e-9)
    True
    """
    A, b, c = dop853_tableau() if tableau is None else tableau
    y = np.array(y0, dtype=float)
    if not np.all(np.isfinite(y)):
        raise ValueError("y0 contains NaN or inf")
    n = check_step(dt, t_end)
    t = np.arange(n + 1) * dt
    Y = np.empty((n + 1, y.size))
    Y[0] = y
    K = np.empty((len(b), y.size))
    for k in range(n):
        for i in range(len(b)):
            K[i] = f(t[k] + c[i] * dt, y + dt * (A[i, :i] @ K[:i]))
        y = y + dt * (b @ K)
        Y[k + 1] = y
        if progress is not None:
            progress(t[k + 1])
    if not np.all(np.isfinite(Y[-1])):
        raise FloatingPointError(f"{name} diverged (non-finite state) with dt={dt}; use a smaller step")
    return t, Y


def reference(f: Callable[[float, np.ndarray], np.ndarray], y0, t_eval, method: str = "DOP853",
              rtol: float = 1e-10, atol: float = 1e-12, max_step: float = np.inf):
    """Accurate adaptive integration with ``scipy.integrate.solve_ivp`` (reference for the fixed-step RK4 of
    Section C.4.3; beyond the thesis).

    Parameters
    ----------
    f : callable
        Right-hand side ``f(t, y)``.
    y0 : array_like
        Initial state.
    t_eval : array_like
        Output times in s, increasing, starting at 0.
    method : {"DOP853", "Radau", "RK45", "LSODA", "BDF"}
        scipy integrator.
    rtol, atol : float
        Tolerances.
    max_step : float
        Largest step (useful to resolve discontinuous inputs such as a bang-bang torque).

    Returns
    -------
    t : ndarray (K,)
    Y : ndarray (K, len(y0))
    nfev : int
        Number of right-hand-side evaluations.
    """
    from scipy.integrate import solve_ivp   # imported here: loading the package stays fast

    t_eval = np.asarray(t_eval, dtype=float)
    if t_eval.ndim != 1 or t_eval.size < 2 or np.any(np.diff(t_eval) <= 0):
        raise ValueError("t_eval must be a strictly increasing 1-D array of at least two times")
    sol = solve_ivp(f, (t_eval[0], t_eval[-1]), np.asarray(y0, float), method=method, t_eval=t_eval,
                    rtol=rtol, atol=atol, max_step=max_step)
    if not sol.success:
        raise RuntimeError(f"solve_ivp ({method}) failed: {sol.message}")
    return sol.t, sol.y.T, int(sol.nfev)
