"""Static deflection compensation of Paper D (Sec. D.3.3): the Python faces of the streaming estimator.

:class:`DeflectionCompensator` estimates Δq̂ from the link IMUs, Eqs. (D.4)-(D.11) (joint-induced acceleration of
the planned motion removed, accelerometer angle, complementary filter, deflection, low-pass);
:class:`InclinationCompensator` does (D.4) and the low-pass on given link-end inclinations. Both run the compiled
steps of :mod:`flexlib.estimation.stream`, the same the cascade of Fig. D.3 (:mod:`flexlib.control.cascade`) runs
inside its compiled sample step; their :meth:`parameters` and :meth:`induced_table` are what that step reads.
"""
from __future__ import annotations

from typing import Callable, Mapping

import numpy as np

from flexlib.checks import positive
from flexlib.estimation import imu
from flexlib.estimation.stream import complementary_alpha_of, deflection_step, lowpass_beta, tilt_step

__all__ = ["InclinationCompensator", "DeflectionCompensator", "COMP_NONE", "COMP_INCLINATION", "COMP_IMU",
           "slope_chord_ratio"]

#: compensation modes of the compiled cascade step
COMP_NONE, COMP_INCLINATION, COMP_IMU = 0, 1, 2


class InclinationCompensator:
    """Static deflection estimate Δq̂ (Eq. (D.4)) from measured link-end inclinations, first-order low-passed.

    ``Δq_i = θ_i - (q_i + θ_{i-1})`` (θ_0 = 0) is the elastic slope of link i at its end; the thesis low-passes it
    (0.1 Hz, Sec. D.4); the benchmark uses 0.5 Hz so that it acts within its few-second tasks (stated deviation).
    Steps 4-5 of the streaming estimator (:func:`flexlib.estimation.stream.deflection_step`).

    Parameters
    ----------
    Ts : float
        Sample period, s.
    cutoff_hz : float
        Low-pass cut-off, Hz.
    """

    mode = COMP_INCLINATION
    tabulated = True

    def __init__(self, Ts: float, cutoff_hz: float = 0.5):
        self.Ts = positive("Ts", Ts)
        self.beta = lowpass_beta(positive("cutoff_hz", cutoff_hz), self.Ts)
        self.reset()

    def parameters(self) -> np.ndarray:
        """``[mode, α, β, gain, wrap]`` of the compiled cascade step. Beyond the thesis.

        Returns
        -------
        ndarray (5,)
        """
        return np.array([COMP_INCLINATION, 0.0, self.beta, 1.0, 0.0])

    def induced_table(self, n: int) -> np.ndarray:
        """No induced accelerations (the inclination is given). Beyond the thesis.

        Parameters
        ----------
        n : int
            Number of links.

        Returns
        -------
        ndarray (1, n, 3)
        """
        return np.zeros((1, n, 3))

    def reset(self) -> None:
        """Forget the filter state (Beyond the thesis).

        Returns
        -------
        None
        """
        self._lp = None
        self._started = False
        self.last: dict = {}

    def __call__(self, t: float, m, reference=None) -> np.ndarray:
        """Δq̂ (n,) rad at sample time t (standalone use; inside the cascade the compiled step does the same).

        Parameters
        ----------
        t : float
            Time, s.
        m : mapping
            Measurement with ``q`` and ``incl``.
        reference : tuple, optional
            Unused.

        Returns
        -------
        ndarray (n,)
        """
        th = np.ascontiguousarray(m["incl"], dtype=float)
        q = np.ascontiguousarray(m["q"], dtype=float)
        if self._lp is None:
            self._lp = np.zeros(th.size)
        out = np.empty(th.size)
        deflection_step(th, q, self.beta, False, self._lp, self._started, 1.0, out)
        self._started = True
        return out


class DeflectionCompensator:
    """Online static deflection estimate Δq̂ from the link IMUs, Eqs. (D.4)-(D.11), for the controller.

    Per PLC sample: subtract the joint-induced acceleration (rigid recursion (D.7)-(D.11) with zero gravity,
    ``fl.imu.joint_induced_acceleration``, evaluated on the planned motion ``(q_d, qd_d, qdd_d)``), compute the
    accelerometer inclination (D.5), fuse it with the gyro rate in the complementary filter (D.6), form the
    deflection (D.4) and low-pass it (first order, 0.1 Hz in Sec. D.4): the streaming estimator of
    :mod:`flexlib.estimation.stream`, which the cascade runs inside its compiled step.

    Parameters
    ----------
    lengths : sequence of float (n,)
        Link lengths ℓ_i (m).
    offsets : array_like (n, 3)
        IMU offsets r_{i,ia} in link frame i (Sec. D.4), m.
    Ts : float
        Sample period, s.
    tau : float
        Complementary-filter time constant τ of (D.6), s (α = τ/(τ + Ts)).
    cutoff_hz : float
        Low-pass cut-off, Hz (0 < f_c < Nyquist).
    induced : {"reference", "measured", "none"}
        Joint motion used for the induced-acceleration compensation: the planned (q_d, qd_d, qdd_d) (tabulated on
        the PLC grid by :meth:`precompute`, or evaluated per sample), the measured (q, qd) with the planned
        acceleration (one evaluation per sample, Python), or no compensation.
    gain : float
        Fraction of the estimate applied (1 = the thesis's ``w'_ie ≈ Δq_i``).
    input_offset : int
        Index in the cascade's measurement row where the accelerometer readings start (0: right after q, q̇; the
        benchmark's row has the inclinations in between, offset 3n).

    Returns
    -------
    Calling the object returns Δq̂ (n,) rad.
    """

    mode = COMP_IMU

    def __init__(self, lengths, offsets, *, Ts: float = 1e-3, tau: float = 0.5, cutoff_hz: float = 0.1,
                 induced: str = "reference", gain: float = 1.0, input_offset: int = 0):
        self.input_offset = int(input_offset)
        self.lengths = np.asarray(lengths, float).ravel()
        self.offsets = np.asarray(offsets, float).reshape(self.lengths.size, 3)
        self.Ts = positive("Ts", Ts)
        self.tau = positive("tau", tau)
        fc = positive("cutoff_hz", cutoff_hz)
        if fc >= 0.5 / self.Ts:
            raise ValueError(f"cutoff_hz must be below the Nyquist frequency {0.5 / self.Ts:g} Hz, got {cutoff_hz}")
        if induced not in ("reference", "measured", "none"):
            raise ValueError(f"induced must be 'reference', 'measured' or 'none', got {induced!r}")
        self.cutoff_hz, self.induced, self.gain = fc, induced, float(gain)
        self.alpha = complementary_alpha_of(self.tau, self.Ts)      # (D.6)
        self._table = None
        self.beta_lp = lowpass_beta(fc, self.Ts)                   # first-order low-pass, exact pole
        self.reset()

    @property
    def tabulated(self) -> bool:
        """True when every sample's induced acceleration is known beforehand (compiled loop possible).

        Returns
        -------
        bool
        """
        return self.induced == "none" or (self.induced == "reference" and self._table is not None)

    def parameters(self) -> np.ndarray:
        """``[mode, α, β, gain, wrap]`` of the compiled cascade step. Beyond the thesis.

        Returns
        -------
        ndarray (5,)
        """
        return np.array([COMP_IMU, self.alpha, self.beta_lp, self.gain, 1.0])

    def induced_table(self, n: int) -> np.ndarray:
        """The tabulated induced accelerations (K, n, 3), m/s^2, or one zero row (none / per-sample). Beyond the thesis.

        Parameters
        ----------
        n : int
            Number of links.

        Returns
        -------
        ndarray
        """
        if self.induced == "reference" and self._table is not None:
            return np.ascontiguousarray(self._table, dtype=float)
        return np.zeros((1, n, 3))

    def reset(self) -> None:
        """Forget the filter states of Eq. (D.6) and the low-pass (the next sample initialises them).

        Returns
        -------
        None
        """
        n = self.lengths.size
        self._theta, self._lp, self._flags = np.zeros(n), np.zeros(n), [False, False]
        self.last: dict = {}

    def _induced(self, q, qd, qdd):
        return imu.joint_induced_acceleration(q[None], qd[None], qdd[None], self.lengths, self.offsets)[0]

    def induced_now(self, t: float, measurement: Mapping, reference) -> np.ndarray:
        """Induced acceleration (n, 3) of one sample, from the reference or the measured joint motion, m/s^2. Beyond the thesis.

        Parameters
        ----------
        t : float
            Sample time, s.
        measurement : mapping
            ``"q"``, ``"qd"`` (measured mode).
        reference : callable or tuple
            ``reference(t)`` or the tuple ``(q_d, qd_d, qdd_d)`` at t.

        Returns
        -------
        ndarray (n, 3)
        """
        if self.induced == "none":
            return np.zeros((self.lengths.size, 3))
        k = int(round(t / self.Ts))
        if self.induced == "reference" and self._table is not None and 0 <= k < len(self._table):
            return self._table[k]
        q_d, qd_d, qdd_d = (np.asarray(x, float) for x in (reference(t) if callable(reference) else reference))
        if self.induced == "reference":
            return self._induced(q_d, qd_d, qdd_d)
        return self._induced(np.asarray(measurement["q"], float), np.asarray(measurement["qd"], float), qdd_d)

    def precompute(self, reference: Callable, t_end: float) -> None:
        """Tabulate the joint-induced accelerations, Eqs. (D.7)-(D.11) at zero gravity, of the planned motion.

        Parameters
        ----------
        reference : callable
            ``reference(t) -> (q_d, qd_d, qdd_d)``.
        t_end : float
            Last time, s (samples at ``k Ts``, k = 0 .. t_end / Ts).

        Returns
        -------
        None
        """
        t = np.arange(int(round(positive("t_end", t_end) / self.Ts)) + 1) * self.Ts
        R = [reference(tk) for tk in t]
        Q, QD, QDD = (np.array([r[j] for r in R], float) for j in range(3))
        self._table = imu.joint_induced_acceleration(Q, QD, QDD, self.lengths, self.offsets)

    def __call__(self, t: float, measurement: Mapping, reference) -> np.ndarray:
        """Update with one sample and return the low-passed deflection Δq̂ (rad), Eqs. (D.4)-(D.6).

        Parameters
        ----------
        t : float
            Sample time, s.
        measurement : mapping
            ``"q"`` (n,), ``"imu_accel"`` (n, 3) m/s^2, ``"imu_gyro"`` (n, 3) rad/s in the frames of (D.11).
        reference : tuple or callable
            ``(q_d, qd_d, qdd_d)`` of the planned motion at t (or the reference itself).

        Returns
        -------
        ndarray (n,)
        """
        acc = np.ascontiguousarray(measurement["imu_accel"], dtype=float).ravel()
        gyr = np.ascontiguousarray(measurement["imu_gyro"], dtype=float).ravel()
        q = np.ascontiguousarray(measurement["q"], dtype=float)
        ind = np.ascontiguousarray(self.induced_now(t, measurement, reference), dtype=float)
        out = np.empty(q.size)
        tilt_step(acc, gyr, ind, self.alpha, self.Ts, self._theta, self._flags[0])
        deflection_step(self._theta, q, self.beta_lp, True, self._lp, self._flags[1], self.gain, out)
        self._flags = [True, True]
        self.last = {"theta": self._theta.copy(), "dq_hat": out.copy()}
        return out


def slope_chord_ratio(arm, q) -> np.ndarray:
    """Tip slope over chord angle, ``w'_ie / (w_ie / l_i)``, of each link under gravity: the over-compensation of
    Sec. D.2 (``w'_ie > Δq_i``, Fig. D.1) predicted by Euler-Bernoulli cantilever theory.

    Each link is a cantilever clamped at its joint and loaded, in the rigid geometry at ``q``, by the transverse
    component of its own weight (uniform ``p``), of everything it carries (tip force ``F``: the next hubs, links
    and the payload) and by their moment about its tip (``M``). Then ``w'_ie = (p l^3/6 + F l^2/2 + M l)/EI`` and
    ``w_ie = (p l^4/8 + F l^3/3 + M l^2/2)/EI``. For loads that all bend the link the same way the ratio is a
    weighted mean of 4/3 (own weight), 3/2 (tip force) and 2 (tip moment), so it lies in [4/3, 2]; a load
    bending it the other way (a link near the vertical carries a small transverse force against its tip moment)
    moves it outside, and where the chord deflection nearly cancels the ratio is meaningless. Loads evaluated on
    the undeflected geometry: the neglected change is first order in the tip slope.

    Parameters
    ----------
    arm : ArmParams
        Lengths, ``rho_A``, ``EI``, ``link_mass``, ``hub_masses_kg`` (hub i at joint i), ``payload_kg`` (at the
        last tip), ``gravity``.
    q : array_like, shape (n,)
        Joint angles (rad).

    Returns
    -------
    numpy.ndarray, shape (n,)
        The ratio per link (-).

    Examples
    --------
    >>> import flexlib as fl
    >>> slope_chord_ratio(fl.lab.three_link_arm(0.0), np.radians([0.0, 0.0, 0.0])).round(4).tolist()
    [1.6594, 1.5442, 1.3333]
    """
    L = np.asarray(arm.length, dtype=float)
    n = L.size
    q = np.asarray(q, dtype=float).ravel()
    if q.shape != (n,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q must be {n} finite joint angles (rad), got {q!r}")
    g = np.asarray(arm.gravity, dtype=float)
    phi = np.cumsum(q)
    u = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    joints = np.vstack([[0.0, 0.0], np.cumsum(L[:, None] * u, axis=0)])       # joint i+1 = tip of link i
    # (mass, position, index of the first link that does NOT carry it)
    bodies = [(arm.link_mass[j], joints[j] + 0.5 * L[j] * u[j], j) for j in range(n)]
    bodies += [(arm.hub_masses_kg[j], joints[j], j) for j in range(1, n)]     # hub j sits on the tip of link j-1
    bodies += [(arm.payload_kg, joints[n], n)]
    out = np.empty(n)
    for i in range(n):
        normal = np.array([-u[i, 1], u[i, 0]])
        carried = [(m, r) for m, r, j in bodies if j > i]                     # outboard of link i's tip
        p = arm.rho_A[i] * (g @ normal)
        F = sum(m for m, _ in carried) * (g @ normal)
        M = sum(m * ((r[0] - joints[i + 1][0]) * g[1] - (r[1] - joints[i + 1][1]) * g[0]) for m, r in carried)
        l = L[i]
        slope = p * l ** 3 / 6 + F * l ** 2 / 2 + M * l
        chord = (p * l ** 4 / 8 + F * l ** 3 / 3 + M * l ** 2 / 2) / l
        out[i] = slope / chord
    return out
