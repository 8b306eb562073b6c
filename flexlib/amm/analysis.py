"""Analyses of the assumed-modes model: spectra of tip deflections (Fig. C.14), linearisation, energy error.

Beyond the thesis: :func:`linearize` gives a state-space model (python-control) about an equilibrium, whose
poles and zeros show the non-minimum-phase behaviour of the non-collocated torque → tip transfer (Chapter 3).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Spectrum", "amplitude_spectrum", "spectral_peaks", "linearize", "energy_error_vs_step",
           "bang_bang"]


@dataclass(frozen=True)
class Spectrum:
    """One-sided amplitude spectrum |W(f)| of a uniformly sampled signal.

    Attributes
    ----------
    freq_hz : ndarray
        Bin frequencies k fs / n_fft in Hz.
    amplitude : ndarray
        |DFT| (unscaled, as a MATLAB ``abs(fft(x, n_fft))``) for the same bins.
    resolution_hz : float
        Bin spacing fs / n_fft (what the plot shows).
    rayleigh_hz : float
        The true frequency resolution 1 / (record length), independent of zero padding.
    """

    freq_hz: np.ndarray
    amplitude: np.ndarray
    resolution_hz: float
    rayleigh_hz: float


def amplitude_spectrum(x, dt: float, n_fft: int | None = None, detrend: bool = False) -> Spectrum:
    """Amplitude of the discrete Fourier transform of a tip deflection record, as used for Fig. C.14.

    Parameters
    ----------
    x : array_like (N_s,)
        Samples (thesis: N_s = 2000 at 1 ms).
    dt : float
        Sampling interval in s (> 0).
    n_fft : int, optional
        Transform length; default the next power of two >= N_s (MATLAB's ``nextpow2`` habit, which gives the
        thesis's 1000/2048 = 0.4883 Hz bins). The record is zero padded.
    detrend : bool
        Subtract the mean first.

    Returns
    -------
    Spectrum

    Examples
    --------
    >>> s = amplitude_spectrum(np.sin(2 * np.pi * 50 * np.arange(2000) * 1e-3), 1e-3)
    >>> round(s.resolution_hz, 4), round(s.rayleigh_hz, 3)
    (0.4883, 0.5)
    """
    x = np.asarray(x, dtype=float).ravel()
    if x.size < 4 or not np.all(np.isfinite(x)):
        raise ValueError("x must hold at least 4 finite samples")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive sampling interval in s, got {dt!r}")
    if n_fft is None:
        n_fft = 1 << int(np.ceil(np.log2(x.size)))
    if n_fft < x.size:
        raise ValueError(f"n_fft must be >= the number of samples {x.size}, got {n_fft}")
    if detrend:
        x = x - x.mean()
    X = np.fft.rfft(x, n=n_fft)
    f = np.fft.rfftfreq(n_fft, dt)
    return Spectrum(f, np.abs(X), 1.0 / (n_fft * dt), 1.0 / (x.size * dt))


def spectral_peaks(spec: Spectrum, n_peaks: int = 2, f_min_hz: float = 0.0, prominence_rel: float = 1e-3):
    """Frequencies of the ``n_peaks`` largest local maxima of a spectrum (``scipy.signal.find_peaks``).

    A peak at the first bin above ``f_min_hz`` counts when it exceeds its right neighbour (a slow drift puts
    its energy there). Returns frequencies in Hz sorted by frequency.
    """
    from scipy.signal import find_peaks

    f, A = spec.freq_hz, spec.amplitude
    sel = f >= f_min_hz
    fa, Aa = f[sel], A[sel]
    padded = np.concatenate([[0.0], Aa])
    idx, _ = find_peaks(padded, prominence=prominence_rel * Aa.max())
    idx = idx - 1
    idx = idx[np.argsort(Aa[idx])[::-1][:n_peaks]]
    return np.sort(fa[idx])


def bang_bang(amplitude: float = 50.0, period: float = 0.1, joint: int = 2, n: int = 9):
    """Symmetric bang-bang generalised force: +amplitude on ``joint`` for ``period`` s, then -amplitude for
    ``period`` s, then zero (Section C.4.3: 50 N m, 0.1 s, joint 3 → ``joint=2``)."""
    if not (np.isfinite(period) and period > 0):
        raise ValueError(f"period must be positive (s), got {period!r}")

    def tau(t):
        out = np.zeros(n)
        if t < period:
            out[joint] = amplitude
        elif t < 2 * period:
            out[joint] = -amplitude
        return out

    return tau


def linearize(model, q_eq, inputs=(0,), outputs="tip_y", locked=(), eps: float = 1e-6):
    """Linear state-space model ``ẋ = A x + B u``, ``y = C x`` of (C.60) about an equilibrium ``q_eq``, q̇ = 0.

    At q̇ = 0 the Coriolis vector and its Jacobian vanish (c is quadratic in q̇), so
    ``A = [[0, I], [-M⁻¹ (∂g/∂q + K), -M⁻¹ D]]`` and ``B = [[0], [M⁻¹ E_u]]`` with ``∂g/∂q`` by central
    differences. The equilibrium must satisfy ``g(q_eq) + K q_eq = τ_eq``; the constant torque ``τ_eq`` holding it
    is returned.

    Parameters
    ----------
    model : AssumedModesModel
    q_eq : array_like (N,)
        Equilibrium configuration.
    inputs : sequence of int
        Indices of the generalised forces used as inputs (joint torques: 0 .. n-1).
    outputs : {"tip_y", "tip_xy", "joints"} or ndarray (p, N)
        ``"tip_y"``: end-point coordinate normal to the straight arm direction (linearised ∂r_{n+1}/∂q);
        ``"joints"``: the joint angles; or an explicit output matrix on q.
    locked : sequence of int
        Joints (0-based) held fixed (brakes): their coordinates are removed from the model.
    eps : float
        Finite-difference step.

    Returns
    -------
    sys : control.StateSpace
    tau_eq : ndarray (N,)
    """
    import control

    q_eq = np.asarray(q_eq, dtype=float)
    N = model.N
    if q_eq.shape != (N,):
        raise ValueError(f"q_eq must have shape ({N},)")
    M = model.mass_matrix(q_eq)
    dg = np.empty((N, N))
    for k in range(N):
        e = np.zeros(N)
        e[k] = eps
        dg[:, k] = (model.gravity(q_eq + e) - model.gravity(q_eq - e)) / (2 * eps)
    keep = np.array([k for k in range(N) if k not in set(locked)])
    if any(i in set(locked) for i in inputs):
        raise ValueError("an input joint cannot be locked")
    Nk = keep.size
    Minv = np.linalg.inv(M[np.ix_(keep, keep)])
    Kt = (dg + model.stiffness)[np.ix_(keep, keep)]
    Dt = model.damping[np.ix_(keep, keep)]
    A = np.block([[np.zeros((Nk, Nk)), np.eye(Nk)], [-Minv @ Kt, -Minv @ Dt]])
    Eu = np.zeros((N, len(inputs)))
    for j, i in enumerate(inputs):
        Eu[i, j] = 1.0
    B = np.vstack([np.zeros((Nk, len(inputs))), Minv @ Eu[keep]])
    if isinstance(outputs, str):
        if outputs == "joints":
            Cq = np.eye(N)[[k for k in range(model.n_links) if k not in set(locked)]]
        elif outputs in ("tip_y", "tip_xy"):
            Cq = np.empty((2, N))
            for k in range(N):
                e = np.zeros(N)
                e[k] = eps
                Cq[:, k] = (model.tip_positions(q_eq + e)[-1] - model.tip_positions(q_eq - e)[-1]) / (2 * eps)
            if outputs == "tip_y":
                # coordinate normal to the line from the base to the end point
                r = model.tip_positions(q_eq)[-1]
                nrm = np.array([-r[1], r[0]]) / np.hypot(*r)
                Cq = nrm[None, :] @ Cq
        else:
            raise ValueError(f"outputs must be 'tip_y', 'tip_xy', 'joints' or a matrix, got {outputs!r}")
    else:
        Cq = np.atleast_2d(np.asarray(outputs, dtype=float))
    Cq = Cq[:, keep]
    C = np.hstack([Cq, np.zeros_like(Cq)])
    tau_eq = model.gravity(q_eq) + model.k_diag * q_eq
    return control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1]))), tau_eq


def energy_error_vs_step(model, y0, t_end: float, steps, reference=None):
    """Largest total-energy error of fixed-step RK4 runs for several steps (no damping expected).

    Parameters
    ----------
    model : AssumedModesModel
    y0 : array_like (2N,)
    t_end : float
        Duration in s.
    steps : sequence of float
        RK4 steps in s.
    reference : SimResult, optional
        If given, the largest deviation of the end-point position from it is also returned.

    Returns
    -------
    dict with ``dt``, ``rel_energy_error`` (``max|E - E0| / max T``; NaN marks a diverged run),
    ``abs_energy_error`` (J), ``tip_error`` (m, NaN without reference), ``diverged`` (bool array)
    """
    out = {k: [] for k in ("dt", "rel_energy_error", "abs_energy_error", "tip_error", "diverged")}
    for dt in steps:
        out["dt"].append(dt)
        try:
            r = model.simulate(t_end, y0, dt=dt, method="rk4")
        except FloatingPointError:
            for k in ("rel_energy_error", "abs_energy_error", "tip_error"):
                out[k].append(np.nan)
            out["diverged"].append(True)
            continue
        E = r.energies["total"]
        out["abs_energy_error"].append(float(np.max(np.abs(E - E[0]))))
        out["rel_energy_error"].append(r.energy_drift())
        if reference is not None:
            stride = int(round(dt / (reference.t[1] - reference.t[0]))) if dt >= reference.t[1] else None
            if stride:
                tip = model.tip_positions(r.q)[:, -1]
                tip_ref = model.tip_positions(reference.q[::stride])[:, -1]
                k = min(len(tip), len(tip_ref))
                out["tip_error"].append(float(np.max(np.linalg.norm(tip[:k] - tip_ref[:k], axis=1))))
            else:
                out["tip_error"].append(np.nan)
        else:
            out["tip_error"].append(np.nan)
        out["diverged"].append(False)
    return {k: np.array(v) for k, v in out.items()}
