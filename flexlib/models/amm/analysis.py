"""Analyses of the assumed-modes model: spectra of tip deflections (Fig. C.14), response figures (Figs. C.8-C.13),
linearisation, energy error.

Beyond the thesis: :func:`linearize` gives a state-space model (python-control) about an equilibrium, whose
poles and zeros show the non-minimum-phase behaviour of the non-collocated torque → tip transfer (Chapter 3), and
:func:`energy_error_vs_step` measures how well a fixed RK4 step keeps the energy.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Spectrum", "amplitude_spectrum", "spectral_peaks", "linearize", "energy_error_vs_step",
           "bang_bang", "response_figure", "energy_figure"]


@dataclass(frozen=True)
class Spectrum:
    """One-sided amplitude spectrum |W(f)| of a uniformly sampled signal (the spectra of Fig. C.14).

    Parameters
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
        Samples of one signal (thesis: N_s = 2000 at 1 ms); a 2-D array is refused (pass one column at a time).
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
        Bin frequencies, amplitudes, bin spacing and true resolution.

    Examples
    --------
    >>> s = amplitude_spectrum(np.sin(2 * np.pi * 50 * np.arange(2000) * 1e-3), 1e-3)
    >>> round(s.resolution_hz, 4), round(s.rayleigh_hz, 3)
    (0.4883, 0.5)
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"x must be a 1-D record of samples (N_s,), got shape {x.shape}; "
                         "pass one signal (column) at a time")
    if x.size < 4 or not np.all(np.isfinite(x)):
        raise ValueError("x must hold at least 4 finite samples")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive sampling interval in s, got {dt!r}")
    if n_fft is None:
        n_fft = 1 << int(np.ceil(np.log2(x.size)))
    if isinstance(n_fft, bool) or int(n_fft) != n_fft:
        raise ValueError(f"n_fft must be an integer >= the number of samples {x.size}, got {n_fft!r}")
    n_fft = int(n_fft)
    if n_fft < x.size:
        raise ValueError(f"n_fft must be >= the number of samples {x.size}, got {n_fft}")
    if detrend:
        x = x - x.mean()
    X = np.fft.rfft(x, n=n_fft)
    f = np.fft.rfftfreq(n_fft, dt)
    return Spectrum(f, np.abs(X), 1.0 / (n_fft * dt), 1.0 / (x.size * dt))


def spectral_peaks(spec: Spectrum, n_peaks: int = 2, f_min_hz: float = 0.0, prominence_rel: float = 1e-3):
    """Frequencies of the ``n_peaks`` largest local maxima of a spectrum (the peak values listed for Fig. C.14).

    A peak at the first bin above ``f_min_hz`` counts when it exceeds its right neighbour (a slow drift puts
    its energy there). Uses ``scipy.signal.find_peaks``.

    Parameters
    ----------
    spec : Spectrum
        From :func:`amplitude_spectrum`.
    n_peaks : int, optional
        How many of the largest peaks to return.
    f_min_hz : float, optional
        Ignore bins below this frequency, Hz.
    prominence_rel : float, optional
        Minimum prominence relative to the largest amplitude.

    Returns
    -------
    ndarray
        Peak frequencies in Hz, sorted by frequency.
    """
    from scipy.signal import find_peaks

    if isinstance(n_peaks, bool) or int(n_peaks) != n_peaks or n_peaks < 1:
        raise ValueError(f"n_peaks must be an integer >= 1, got {n_peaks!r}")

    f, A = spec.freq_hz, spec.amplitude
    sel = f >= f_min_hz
    fa, Aa = f[sel], A[sel]
    padded = np.concatenate([[0.0], Aa])
    idx, _ = find_peaks(padded, prominence=prominence_rel * Aa.max())
    idx = idx - 1
    idx = idx[np.argsort(Aa[idx])[::-1][:n_peaks]]
    return np.sort(fa[idx])


def bang_bang(amplitude: float = 50.0, period: float = 0.1, joint: int = 2, n: int = 9):
    """Symmetric bang-bang generalised force of Sec. C.4.3 (Figs. C.12, C.13).

    +amplitude on ``joint`` for ``period`` s, then -amplitude for ``period`` s, then zero (the thesis: 50 N m,
    0.1 s, joint 3, i.e. ``joint=2``).

    Parameters
    ----------
    amplitude : float, optional
        Torque, N m.
    period : float, optional
        Duration of each half of the pulse, s (> 0).
    joint : int, optional
        Index of the generalised force that carries it (0-based).
    n : int, optional
        Number of generalised coordinates N.

    Returns
    -------
    callable
        ``tau(t) -> ndarray (n,)``.
    """
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    if isinstance(joint, bool) or int(joint) != joint or not 0 <= joint < n:
        raise ValueError(f"joint must be an integer in [0, {n - 1}], got {joint!r}")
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
    """Linear state-space model ``ẋ = A x + B u``, ``y = C x`` of Eq. (C.60) about an equilibrium ``q_eq``, q̇ = 0.

    Beyond the thesis (the linearisation; the model is Eq. (C.60)).

    At q̇ = 0 the Coriolis vector and its Jacobian vanish (c is quadratic in q̇), so
    ``A = [[0, I], [-M⁻¹ (∂g/∂q + K), -M⁻¹ D]]`` and ``B = [[0], [M⁻¹ E_u]]`` with ``∂g/∂q`` by central
    differences. The equilibrium must satisfy ``g(q_eq) + K q_eq = τ_eq``; the constant torque ``τ_eq`` holding it
    is returned.

    Parameters
    ----------
    model : AssumedModesModel
        The model (mass matrix, gravity vector, stiffness and damping of Eqs. (C.60)-(C.68)).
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
        The linear model.
    tau_eq : ndarray (N,)
        Generalised force that holds the equilibrium.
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

    Beyond the thesis: Sec. C.4.3 integrates with RK4 at 1 ms; this measures what that step does to the energy.

    Parameters
    ----------
    model : AssumedModesModel
        An undamped model.
    y0 : array_like (2N,)
        Initial state.
    t_end : float
        Duration in s.
    steps : sequence of float
        RK4 steps in s.
    reference : SimResult, optional
        If given, the largest deviation of the end-point position from it is also returned.

    Returns
    -------
    dict
        ``dt``, ``rel_energy_error`` (``max|E - E0| / max T``; NaN marks a diverged run), ``abs_energy_error`` (J),
        ``tip_error`` (m, NaN without reference), ``diverged`` (bool array).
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


def response_figure(model, res, title: str, energy: bool = False):
    """Time-response panels of Figs. C.8, C.9 (free vibration) and C.12, C.13 (bang-bang torque).

    Panels: (a) joint positions, (b)-(d) modal coordinates of links 1-3, (e) end-point position, and with
    ``energy`` (f) kinetic, gravitational, elastic and total energy.

    Parameters
    ----------
    model : AssumedModesModel
        The model simulated (for the end-point position, Eqs. (C.3)-(C.7)).
    res : SimResult
        Its simulation (``t``, ``q``, and ``energies`` when ``energy``).
    title : str
        Figure title.
    energy : bool, optional
        Add the energy panel (f).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    q = np.asarray(res.q)
    n_links = getattr(model, "n_links", 3)
    if q.ndim != 2 or q.shape[0] != len(res.t) or n_links != 3 or q.shape[1] != 9:
        raise ValueError(f"res.q must be (len(t), 9) for the three-link arm with two modes per link, got {q.shape}")
    n_rows = 3
    fig, axs = plt.subplots(n_rows, 2, figsize=(11, 2.6 * n_rows), sharex=True)
    axs = axs.ravel()
    t = res.t
    for i in range(3):
        axs[0].plot(t, np.rad2deg(q[:, i]), label=f"$q_{{r{i + 1}}}$")
    axs[0].set(ylabel="joint position (deg)", title="(a) joint positions")
    for i in range(3):
        ax = axs[i + 1]
        for j in range(2):
            ax.plot(t, q[:, 3 + 2 * i + j], label=f"$q_{{f{i + 1}{j + 1}}}$")
        ax.set(ylabel="modal coordinate (m)", title=f"({'bcd'[i]}) deflections of link {i + 1}")
    tip = model.tip_positions(q)[:, -1]
    axs[4].plot(t, tip[:, 0], label="$x$")
    axs[4].plot(t, tip[:, 1], label="$y$")
    axs[4].set(ylabel="tip position (m)", title="(e) manipulator tip position")
    n_pan = 6 if energy else 5
    if energy:
        for k in ("kinetic", "gravitational", "elastic", "total"):
            axs[5].plot(t, res.energies[k], label=k)
        axs[5].set(ylabel="energy (J)", title="(f) energies")
    else:
        axs[5].axis("off")
    for ax in axs[:n_pan]:
        ax.legend(fontsize=8, loc="best")
    for ax in axs[-2:]:
        ax.set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def energy_figure(res, ref, title: str):
    """Energies of Figs. C.10, C.11: elastic energy, and gravitational, kinetic and total energy, against a reference.

    Parameters
    ----------
    res : SimResult
        The fixed-step run (thesis: RK4 at 1 ms), with ``energies``.
    ref : SimResult
        An accurate reference run of the same case.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(11, 3.6))
    axs[0].plot(res.t, res.energies["elastic"], label="$U_{el}$ RK4 1 ms")
    axs[0].plot(ref.t, ref.energies["elastic"], "--", lw=0.8, label="$U_{el}$ DOP853 reference")
    axs[0].set(xlabel="time (s)", ylabel="energy (J)", title="(a) elastic energy")
    for k, lab in (("gravitational", "$U_g$"), ("kinetic", "$T$"), ("total", "total")):
        axs[1].plot(res.t, res.energies[k], label=lab + " RK4 1 ms")
    axs[1].plot(ref.t, ref.energies["total"], "k--", lw=0.8, label="total, DOP853 reference")
    axs[1].set(xlabel="time (s)", ylabel="energy (J)", title="(b) gravity, kinetic and total energy")
    for ax in axs:
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig
