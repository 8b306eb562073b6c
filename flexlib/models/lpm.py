"""Lumped-parameter model (LPM) of a flexible cantilever, Paper B Eqs. (B.9)-(B.18).

The beam of length L is cut into n_s rigid segments of length L_s = L/n_s, joined by rotational springs and
dampers. The stiffness of one segment is k = 2EI/L_s (Eq. (B.9), from the end-load stiffness of Eq. (B.6));
where two segments meet, the two springs of stiffness k act in series, k' = k k / (k + k) = k/2 (Eq. (B.10)),
and likewise c' = c/2 (Eq. (B.11)). The wall joint P_1 has one spring only: k_1 = k, c_1 = c.

Read as a quadrature, this is the trapezoidal rule for the beam's curvature: an interior joint carries
the compliance L_s/EI of one segment, the wall joint half of it. The LPM therefore converges to the
Euler-Bernoulli result as n_s grows, with an error of order 1/n_s^2 (see the tests and the Paper B notebook).

Generalised coordinates are the absolute segment angles q = (phi_1, ..., phi_ns) of Eq. (B.17), measured
counter-clockwise from the horizontal, so a beam sagging under gravity has phi_i < 0. The Newton-Euler
equations (B.14)-(B.18) of this planar chain take the form

    M(q) q'' + h(q, q') = -g b cos(q) - T^T K T q - T^T C T q',

with M_jk = A_jk cos(phi_j - phi_k), h_j = sum_k A_jk sin(phi_j - phi_k) phi_k'^2, A = sum_p m_p d_p d_p^T +
diag(I_i), where d_p holds the lever arms of point mass p on each segment, b_j = sum_p m_p d_pj, and T maps
absolute to relative (spring) angles. ``tests/test_lpm.py`` checks M(q) and h against a sympy evaluation of the
Jacobian form (B.16)-(B.18) and the total energy against the damping-free simulation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg
from scipy.integrate import solve_ivp

from .beam import G, Beam
from flexlib.checks import count, nonnegative, positive

__all__ = ["LumpedBeam", "SimResult", "series_stiffness"]

_TIP_PLACEMENTS = ("tip", "segment_com")


def series_stiffness(k1: float, k2: float) -> float:
    """Stiffness of two springs in series, k1 k2 / (k1 + k2); with k1 = k2 = k it is k^2/(2k) = k/2, Eq. (B.10).

    The same rule gives the series damper, Eq. (B.11).

    Parameters
    ----------
    k1, k2 : float
        The two stiffnesses, N m/rad (> 0).

    Examples
    --------
    >>> series_stiffness(4.0, 4.0)
    2.0
    """
    k1 = positive("k1", k1)
    k2 = positive("k2", k2)
    return k1 * k2 / (k1 + k2)


@dataclass(frozen=True)
class SimResult:
    """A simulated LPM run: time ``t`` (s), angles ``q`` and rates ``qd`` (n_t x n_s), tip position (m). Eq. (B.18).

    Parameters
    ----------
    t : ndarray
        Times, s.
    q, qd : ndarray
        Segment angles (rad) and rates (rad/s), (n_t, n_s).
    tip_x, tip_y : ndarray
        Tip coordinates in frame O_I, m.
    info : dict
        Solver information (method, tolerances, nfev).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tip_x: np.ndarray
    tip_y: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def tip_deflection(self) -> np.ndarray:
        """Downward tip deflection -y_tip, m (positive down)."""
        return -self.tip_y


class LumpedBeam:
    """The n_s-segment lumped-parameter cantilever of Paper B (Eqs. (B.9)-(B.18)).

    Parameters
    ----------
    beam : flexlib.beam.Beam
        Geometry and material; the segment masses are beam.mass / n_s.
    n_segments : int
        n_s >= 1.
    segment_stiffness : float, optional
        Stiffness k of one segment, N m/rad. Default: analytic k = 2 EI / L_s, Eq. (B.9). For identified
        parameters use :meth:`from_identified` (k_E = n_s k_tE, Eq. (B.13)).
    segment_damping : float, optional
        Damping coefficient c of one segment, N m s/rad (default 0). The wall joint gets c, the others c/2.
    tip_mass_kg : float
        Body mounted at the tip, kg (default 0). Static loads can also be passed to the methods.
    tip_inertia : float
        Rotary inertia of the tip body about its centre of mass, kg m^2 (default 0).
    tip_load_at : {"tip", "segment_com"}
        Where tip masses act: at the free end (default, what reproduces Table B.1 for n_s >= 2), or lumped into
        the last segment's centre of mass (the literal reading of "the mass of tip load is added to m_ns").
    g : float
        Gravity, m/s^2.

    Examples
    --------
    >>> import flexlib as fl
    >>> lb = LumpedBeam(fl.lab.paper_b_beam(), 2)
    >>> round(lb.static_tip_deflection(0.0), 4), round(lb.static_tip_deflection(4.5), 4)   # Table B.1, n_s=2
    (0.0072, 0.048)
    """

    def __init__(self, beam: Beam, n_segments: int, segment_stiffness: float | None = None,
                 segment_damping: float = 0.0, tip_mass_kg: float = 0.0, tip_inertia: float = 0.0,
                 tip_load_at: str = "tip", g: float = G):
        if not isinstance(beam, Beam):
            raise TypeError(f"beam must be a flexlib.beam.Beam, got {type(beam).__name__}")
        if isinstance(n_segments, bool) or int(n_segments) != n_segments or n_segments < 1:
            raise ValueError(f"n_segments must be an integer >= 1, got {n_segments!r}")
        if tip_load_at not in _TIP_PLACEMENTS:
            raise ValueError(f"tip_load_at must be one of {_TIP_PLACEMENTS}, got {tip_load_at!r}")
        self.beam = beam
        self.n = int(n_segments)
        self.Ls = beam.length / self.n
        self.k = (2.0 * beam.EI / self.Ls if segment_stiffness is None
                  else positive("segment_stiffness", segment_stiffness))
        self.c = nonnegative("segment_damping", segment_damping)
        self.tip_mass_kg = nonnegative("tip_mass_kg", tip_mass_kg)
        self.tip_inertia = nonnegative("tip_inertia", tip_inertia)
        self.tip_load_at = tip_load_at
        self.g = positive("g", g)
        self.m_seg = beam.mass / self.n
        self.I_seg = self.m_seg * self.Ls ** 2 / 12.0    # slender rigid segment about its centre of mass
        # joint stiffness/damping: wall joint k, c; interior joints the series pair k/2, c/2 (Eqs. (B.10), (B.11))
        self.joint_stiffness = np.full(self.n, self.k / 2.0)
        self.joint_stiffness[0] = self.k
        self.joint_damping = np.full(self.n, self.c / 2.0)
        self.joint_damping[0] = self.c
        # T maps absolute angles to relative joint angles: theta_1 = phi_1, theta_i = phi_i - phi_(i-1)
        self.T = np.eye(self.n) - np.eye(self.n, k=-1)
        self.K_joint = self.T.T @ np.diag(self.joint_stiffness) @ self.T
        self.C_joint = self.T.T @ np.diag(self.joint_damping) @ self.T

    # ------------------------------------------------------------------------------------------------------
    @classmethod
    def from_identified(cls, beam: Beam, n_segments: int, k_tE: float, c_tE: float = 0.0, beta: float = 1.0,
                        **kwargs) -> "LumpedBeam":
        """LPM with identified parameters: k_E = n_s k_tE (Eq. (B.13)), c_E = beta n_s c_tE (Eq. (B.23)).

        Parameters
        ----------
        k_tE : float
            Total equivalent stiffness, N m/rad (Eq. (B.12)).
        c_tE : float
            Total damping coefficient, N m s/rad (Eq. (B.22)); 0 for none.
        beta : float
            Tuning factor of Eq. (B.23), >= 0.
        beam : Beam
            The beam.
        n_segments : int
            Number of segments n_s (>= 1).
        k_tE : float
            Identified total equivalent stiffness, N m/rad.
        c_tE : float
            Identified total damping coefficient, N m s/rad.
        beta : float
            Damping tuning factor of Eq. (B.23).
        **kwargs
            Further constructor arguments (``tip_mass_kg``, ...).
        """
        n = int(n_segments) if not isinstance(n_segments, bool) and int(n_segments) == n_segments else n_segments
        if not isinstance(n, int) or n < 1:
            raise ValueError(f"n_segments must be an integer >= 1, got {n_segments!r}")
        k_tE = positive("k_tE", k_tE)
        c_tE = nonnegative("c_tE", c_tE)
        beta = nonnegative("beta", beta)
        return cls(beam, n, segment_stiffness=n * k_tE, segment_damping=beta * n * c_tE, **kwargs)

    def with_(self, **changes) -> "LumpedBeam":
        """A copy with some constructor arguments changed (e.g. ``tip_mass_kg``, ``segment_damping``). Beyond the thesis (convenience for the parameter studies of Sec. B.4).

        Parameters
        ----------
        **changes
            Constructor arguments to replace.
        """
        args = dict(beam=self.beam, n_segments=self.n, segment_stiffness=self.k, segment_damping=self.c,
                    tip_mass_kg=self.tip_mass_kg, tip_inertia=self.tip_inertia, tip_load_at=self.tip_load_at,
                    g=self.g)
        args.update(changes)
        return LumpedBeam(**args)

    # --- mass geometry ------------------------------------------------------------------------------------
    def _points(self, tip_mass_kg: float):
        """Point masses (kg) and their lever arms on each segment, d[p, j] (m), for Eq. (B.17)."""
        n, Ls = self.n, self.Ls
        d_seg = np.tril(np.full((n, n), Ls), k=-1) + np.diag(np.full(n, Ls / 2.0))
        masses = np.full(n, self.m_seg)
        if tip_mass_kg > 0:
            arm = Ls if self.tip_load_at == "tip" else Ls / 2.0
            d_tip = np.full((1, n), Ls)
            d_tip[0, -1] = arm
            d_seg = np.vstack([d_seg, d_tip])
            masses = np.append(masses, tip_mass_kg)
        return masses, d_seg

    def _mass_terms(self, tip_mass_kg: float):
        masses, d = self._points(tip_mass_kg)
        A = (d.T * masses) @ d
        A[np.diag_indices(self.n)] += self.I_seg
        A[-1, -1] += self.tip_inertia if tip_mass_kg > 0 or self.tip_inertia > 0 else 0.0
        b = masses @ d                           # first moments: gravity torque on phi_j is -g b_j cos(phi_j)
        return A, b

    def _tip(self, tip_mass_kg):
        return None if tip_mass_kg is None else nonnegative("tip_mass_kg", tip_mass_kg)

    def mass_matrix(self, q, tip_mass_kg: float | None = None) -> np.ndarray:
        """M(q) = sum_i m_i J_Ti^T J_Ti + J_Ri^T I_i J_Ri of Eq. (B.18), kg m^2.

        Parameters
        ----------
        q : array_like
            Absolute segment angles (n_s,), rad.

        tip_mass_kg : float, optional
            Tip mass, kg (default: the model's own ``tip_mass_kg``).
        """
        m_t = self.tip_mass_kg if tip_mass_kg is None else self._tip(tip_mass_kg)
        A, _ = self._mass_terms(m_t)
        q = np.asarray(q, float)
        return A * np.cos(q[:, None] - q[None, :])

    def velocity_terms(self, q, qd, tip_mass_kg: float | None = None) -> np.ndarray:
        """Centripetal terms h(q, q') of Eq. (B.18), N m (h_j = sum_k A_jk sin(phi_j - phi_k) phi_k'^2).

        Parameters
        ----------
        q : array_like
            Absolute segment angles (n_s,), rad.
        qd : array_like
            Their rates (n_s,), rad/s.

        tip_mass_kg : float, optional
            Tip mass, kg (default: the model's own ``tip_mass_kg``).
        """
        m_t = self.tip_mass_kg if tip_mass_kg is None else self._tip(tip_mass_kg)
        A, _ = self._mass_terms(m_t)
        q = np.asarray(q, float)
        return (A * np.sin(q[:, None] - q[None, :])) @ (np.asarray(qd, float) ** 2)

    # --- kinematics and energy ----------------------------------------------------------------------------
    def tip_position(self, q) -> tuple:
        """Tip coordinates (x, y) in frame O_I, m, from Eq. (B.17); q may be (n_s,) or (n_t, n_s).

        Parameters
        ----------
        q : array_like
            Segment angles, (n_s,) or (n_t, n_s), rad.
        """
        q = np.asarray(q, float)
        return self.Ls * np.cos(q).sum(axis=-1), self.Ls * np.sin(q).sum(axis=-1)

    def joint_positions(self, q) -> np.ndarray:
        """Positions of the joints P_1..P_ns and of the tip, (n_s+1, 2), m (Eq. (B.17)).

        Parameters
        ----------
        q : array_like
            Segment angles (n_s,), rad.
        """
        q = np.asarray(q, float)
        xy = np.vstack([[0.0, 0.0], np.cumsum(self.Ls * np.column_stack([np.cos(q), np.sin(q)]), axis=0)])
        return xy

    def potential_energy(self, q, tip_mass_kg: float | None = None) -> float:
        """Spring plus gravity potential, J (zero for the straight, horizontal beam). The potential of the springs (B.9)-(B.10) and of gravity in Eq. (B.18).

        Parameters
        ----------
        q : array_like
            Segment angles (n_s,), rad.

        tip_mass_kg : float, optional
            Tip mass, kg (default: the model's own ``tip_mass_kg``).
        """
        m_t = self.tip_mass_kg if tip_mass_kg is None else self._tip(tip_mass_kg)
        _, b = self._mass_terms(m_t)
        q = np.asarray(q, float)
        return 0.5 * q @ self.K_joint @ q + self.g * b @ np.sin(q)

    def energy(self, q, qd, tip_mass_kg: float | None = None) -> float:
        """Total mechanical energy 1/2 q'^T M q' + V(q), J. Eq. (B.18) conserves it without damping.

        Parameters
        ----------
        q : array_like
            Segment angles (n_s,), rad.
        qd : array_like
            Their rates (n_s,), rad/s.

        tip_mass_kg : float, optional
            Tip mass, kg (default: the model's own ``tip_mass_kg``).
        """
        qd = np.asarray(qd, float)
        return 0.5 * qd @ self.mass_matrix(q, tip_mass_kg) @ qd + self.potential_energy(q, tip_mass_kg)

    # --- statics ------------------------------------------------------------------------------------------
    def static_equilibrium(self, tip_mass_kg: float | None = None, self_weight: bool = True,
                           linear: bool = False) -> np.ndarray:
        """Static angles q* under gravity: K q* + g b cos(q*) = 0 (Eq. (B.18) with q' = q'' = 0), rad.

        Parameters
        ----------
        tip_mass_kg : float, optional
            Mass at the tip, kg (defaults to the model's ``tip_mass_kg``).
        self_weight : bool
            Include the weight of the beam segments (False: end load only).
        linear : bool
            Small-angle solution (cos q = 1) instead of the exact nonlinear equilibrium.
        """
        m_t = self.tip_mass_kg if tip_mass_kg is None else self._tip(tip_mass_kg)
        masses, d = self._points(m_t)
        if not self_weight:
            masses = masses.copy()
            masses[: self.n] = 0.0
        b = masses @ d
        q = linalg.solve(self.K_joint, -self.g * b, assume_a="pos")
        if linear or not np.any(b):
            return q
        for _ in range(50):     # Newton on K q + g b cos(q) = 0, started from the linear solution
            step = linalg.solve(self.K_joint - np.diag(self.g * b * np.sin(q)),
                                -(self.K_joint @ q + self.g * b * np.cos(q)))
            q = q + step
            if np.max(np.abs(step)) < 1e-15 + 1e-12 * np.max(np.abs(q)):
                return q
        raise RuntimeError("static equilibrium did not converge (Newton, 50 iterations)")

    def static_tip_deflection(self, tip_mass_kg: float = 0.0, self_weight: bool = True,
                              linear: bool = False) -> float:
        """Downward static tip deflection under gravity, m (positive number); Table B.1 / B.2 columns.

        With ``self_weight=True`` (default) the beam's own weight is included: ``tip_mass_kg=0`` gives
        delta_vL^u, ``tip_mass_kg=4.5`` gives delta_vL of Table B.1. The tip mass acts where
        ``tip_load_at`` says (default: at the free end).

        Parameters
        ----------
        tip_mass_kg : float
            End load, kg (>= 0).
        self_weight : bool
            Include the beam's own weight.
        linear : bool
            Small-angle (linear) solution instead of the nonlinear equilibrium.

        Examples
        --------
        >>> import flexlib as fl
        >>> round(LumpedBeam(fl.lab.paper_b_beam(), 1).static_tip_deflection(0.0), 4)   # Table B.1: 0.0115
        0.0115
        """
        m_t = nonnegative("tip_mass_kg", tip_mass_kg)
        q = self.static_equilibrium(m_t, self_weight=self_weight, linear=linear)
        y = self.Ls * (q.sum() if linear else np.sin(q).sum())
        return float(-y)

    # --- linear dynamics ----------------------------------------------------------------------------------
    def linearization(self, tip_mass_kg: float | None = None):
        """(M, C, K) of the motion linearised about the static equilibrium under gravity (Eq. (B.18)).

        K includes the (small) gravity stiffness -g b_j sin(phi_j*) on the diagonal.

        Parameters
        ----------
        tip_mass_kg : float, optional
            Tip mass, kg (default: the model's own ``tip_mass_kg``).
        """
        m_t = self.tip_mass_kg if tip_mass_kg is None else self._tip(tip_mass_kg)
        q0 = self.static_equilibrium(m_t)
        _, b = self._mass_terms(m_t)
        M = self.mass_matrix(q0, m_t)
        K = self.K_joint - np.diag(self.g * b * np.sin(q0))
        return M, self.C_joint.copy(), K

    def natural_frequencies_hz(self, n_modes: int | None = None, tip_mass_kg: float | None = None) -> np.ndarray:
        """Undamped natural frequencies of the linearised LPM, Hz (generalised eigenproblem K v = w^2 M v).

        Linearisation of Eq. (B.18) about the straight beam.

        Parameters
        ----------
        n_modes : int, optional
            How many of the lowest frequencies to return, 1 to n_s (default: all n_s).
        tip_mass_kg : float, optional
            Tip mass (kg) instead of the beam's own ``tip_mass_kg``.

        Returns
        -------
        ndarray
            Ascending frequencies in Hz.
        """
        if n_modes is not None:
            n_modes = count("n_modes", n_modes, minimum=1, maximum=self.n)
        M, _, K = self.linearization(tip_mass_kg)
        w2 = linalg.eigh(K, M, eigvals_only=True)
        f = np.sqrt(np.clip(w2, 0, None)) / (2 * math.pi)
        return f if n_modes is None else f[:n_modes]

    def damped_modes(self, tip_mass_kg: float | None = None):
        """Damped frequencies (Hz) and damping ratios of the linearised LPM, sorted by frequency. Linearised Eq. (B.18).

        From the eigenvalues s = -zeta w_n +- i w_d of the first-order system; overdamped pairs are omitted.

        Parameters
        ----------
        tip_mass_kg : float, optional
            Tip mass, kg (default: the model's own ``tip_mass_kg``).
        """
        M, C, K = self.linearization(tip_mass_kg)
        n = self.n
        Minv = linalg.inv(M)
        Asys = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
        s = linalg.eigvals(Asys)
        s = s[s.imag > 1e-9]
        order = np.argsort(s.imag)
        s = s[order]
        return s.imag / (2 * math.pi), -s.real / np.abs(s)

    # --- nonlinear dynamics -------------------------------------------------------------------------------
    def rhs(self, t, x, tip_mass_kg: float | None = None, damping_scale: float = 1.0):
        """State derivative of Eq. (B.18), x = (q, q'): solves M(q) q'' = Q - h for q''.

        Parameters
        ----------
        t : float
            Time, s (unused: the system is autonomous).
        x : ndarray
            State (q, q') of length 2 n_s.

        tip_mass_kg : float, optional
            Tip mass, kg (default: the model's own ``tip_mass_kg``).

        damping_scale : float
            Factor on the segment damping (e.g. 5 before the drop, Sec. B.3.1).
        """
        m_t = self.tip_mass_kg if tip_mass_kg is None else tip_mass_kg
        A, b = self._mass_terms(m_t)
        return self._rhs(x, A, b, damping_scale)

    def _rhs(self, x, A, b, damping_scale):
        n = self.n
        q, qd = x[:n], x[n:]
        dq = q[:, None] - q[None, :]
        M = A * np.cos(dq)
        h = (A * np.sin(dq)) @ (qd * qd)
        Q = -self.g * b * np.cos(q) - self.K_joint @ q - damping_scale * (self.C_joint @ qd) - h
        return np.concatenate([qd, linalg.solve(M, Q, assume_a="pos")])

    def simulate(self, t_eval, q0=None, qd0=None, tip_mass_kg: float | None = None, damping_scale: float = 1.0,
                 method: str = "LSODA", rtol: float = 1e-8, atol: float = 1e-10) -> SimResult:
        """Integrate Eq. (B.18) with scipy's ``solve_ivp`` over the times ``t_eval`` (s, increasing).

        Parameters
        ----------
        q0, qd0 : array_like, optional
            Initial angles (rad) and rates (rad/s); default: straight beam at rest.
        tip_mass_kg : float, optional
            Tip mass during this run (defaults to the model's).
        damping_scale : float
            Multiplies every damper (the thesis raises beta 5x before a drop).
        method : str
            ``solve_ivp`` method (default ``"LSODA"``).
        rtol, atol : float
            Relative and absolute tolerances.
        t_eval : array_like
            Output times, s (finite, strictly increasing, at least 2).
        """
        t_eval = np.asarray(t_eval, float)
        if t_eval.ndim != 1 or t_eval.size < 2 or np.any(np.diff(t_eval) <= 0) or not np.all(np.isfinite(t_eval)):
            raise ValueError("t_eval must be a finite, strictly increasing 1-D array with at least 2 times")
        m_t = self.tip_mass_kg if tip_mass_kg is None else self._tip(tip_mass_kg)
        damping_scale = nonnegative("damping_scale", damping_scale)
        n = self.n
        q0 = np.zeros(n) if q0 is None else np.asarray(q0, float)
        qd0 = np.zeros(n) if qd0 is None else np.asarray(qd0, float)
        if q0.shape != (n,) or qd0.shape != (n,) or not (np.all(np.isfinite(q0)) and np.all(np.isfinite(qd0))):
            raise ValueError(f"q0 and qd0 must be finite arrays of shape ({n},)")
        A, b = self._mass_terms(m_t)
        sol = solve_ivp(lambda t, x: self._rhs(x, A, b, damping_scale), (t_eval[0], t_eval[-1]),
                        np.concatenate([q0, qd0]), t_eval=t_eval, method=method, rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"LPM integration failed: {sol.message}")
        q, qd = sol.y[:n].T, sol.y[n:].T
        x, y = self.tip_position(q)
        return SimResult(sol.t, q, qd, x, y, {"nfev": sol.nfev, "tip_mass_kg": m_t})

    def drop_response(self, loaded_tip_kg: float, unloaded_tip_kg: float, t_end: float, t_drop: float = 0.0,
                      dt: float = 1e-3, predrop_damping_factor: float = 5.0, settle_from_straight: bool = False,
                      **kwargs) -> SimResult:
        """Tip response when part of the tip load is dropped (Figs B.4, B.7, B.10).

        Before ``t_drop`` the tip carries ``loaded_tip_kg`` and the dampers are scaled by
        ``predrop_damping_factor`` (the thesis raises beta 5x); at ``t_drop`` the mass falls to
        ``unloaded_tip_kg`` and damping returns to nominal. With ``settle_from_straight`` the pre-drop phase is
        simulated from the straight beam, as in the thesis; otherwise it starts at the loaded static
        equilibrium (the same state once settled, much cheaper). Times are in s.

        Parameters
        ----------
        loaded_tip_kg : float
            Tip mass before the drop, kg.
        unloaded_tip_kg : float
            Tip mass after the drop, kg.
        t_end : float
            End of the record, s.
        t_drop : float
            Drop instant, s.
        dt : float
            Output interval, s.
        predrop_damping_factor : float
            Damping factor applied while settling before the drop (Secs. B.3.1, B.3.3).
        settle_from_straight : bool
            Settle from the straight beam (thesis procedure) instead of starting at the loaded equilibrium.
        **kwargs
            Passed to :meth:`simulate`.
        """
        loaded = nonnegative("loaded_tip_kg", loaded_tip_kg)
        unloaded = nonnegative("unloaded_tip_kg", unloaded_tip_kg)
        t_end = positive("t_end", t_end)
        t_drop = nonnegative("t_drop", t_drop)
        dt = positive("dt", dt)
        if t_drop >= t_end:
            raise ValueError(f"t_drop must be < t_end = {t_end} s, got {t_drop}")
        n = self.n
        parts_t, parts_q, parts_qd = [], [], []
        if t_drop > 0:
            t1 = np.arange(0.0, t_drop + 0.5 * dt, dt)
            t1[-1] = t_drop
            if settle_from_straight:
                r1 = self.simulate(t1, tip_mass_kg=loaded, damping_scale=predrop_damping_factor, **kwargs)
                q_start, qd_start = r1.q[-1], r1.qd[-1]
                parts_t.append(r1.t[:-1]); parts_q.append(r1.q[:-1]); parts_qd.append(r1.qd[:-1])
            else:
                q_eq = self.static_equilibrium(loaded)
                q_start, qd_start = q_eq, np.zeros(n)
                parts_t.append(t1[:-1]); parts_q.append(np.tile(q_eq, (t1.size - 1, 1)))
                parts_qd.append(np.zeros((t1.size - 1, n)))
        else:
            q_start, qd_start = self.static_equilibrium(loaded), np.zeros(n)
        t2 = np.arange(t_drop, t_end + 0.5 * dt, dt)
        r2 = self.simulate(t2, q0=q_start, qd0=qd_start, tip_mass_kg=unloaded, damping_scale=1.0, **kwargs)
        parts_t.append(r2.t); parts_q.append(r2.q); parts_qd.append(r2.qd)
        t, q, qd = np.concatenate(parts_t), np.vstack(parts_q), np.vstack(parts_qd)
        x, y = self.tip_position(q)
        return SimResult(t, q, qd, x, y, {"t_drop": t_drop, "loaded_tip_kg": loaded, "unloaded_tip_kg": unloaded})
