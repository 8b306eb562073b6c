"""Resonances and damping of a real flexible-arm recording (DaISy 96-009), beyond the thesis.

Paper C identifies its arm as a few lightly damped modes (Table C.3, Sec. C.4.3 with zeta = 0.005); Paper A asks for
benchmarks. This module identifies such modes from the public DaISy "flexible robot arm" record
(``data/A_daisy_robot_arm``): 1024 samples of a periodic odd-harmonic excitation, without a sample time.

Method (and why)
----------------
The excitation is periodic over the record with only odd harmonics, so each half-record is the sign-flipped copy
of the other (``x[n + 512] = -x[n]`` up to noise). The FRF at the excited bins is therefore leakage-free when a
half is extended antiperiodically to a full period (:func:`half_period_frf`). The identification is an FRF fit: a
discrete-time rational model ``B(z^-1)/A(z^-1)`` by Sanathanan-Koerner iterations (linear least squares), refined
by :func:`scipy.optimize.least_squares` on the complex FRF error weighted by the input amplitude ``|U|``
(:func:`fit_rational`; ``|U| |G - G_hat| = |Y - G_hat U|``, the output error, so a bin the input barely excites
counts little instead of being dropped by a threshold). The order is chosen by a stated criterion: the smallest
order whose held-out fit (the other half-record) is within 1 percentage point of the best (:func:`select_order`).
Then a modal model of Paper C's kind — a sum of lightly damped second-order sections plus a feedthrough — is
fitted the same way (:func:`fit_modal`) and compared, and an order-4 subspace model (PO-MOESP, :func:`moesp`; no
maintained Python subspace-identification library is installed here, so it is written out and tested on a
simulated system) is fitted in the time domain, as SLICOT's own demonstration ``slidemo1.m`` does on these data.

How well the record fixes each damping ratio: :func:`daisy_variants` repeats the order-4 fit on the first half,
the second half and the whole record, with the ``|U|`` weighting and with 5 % and 2 % input thresholds (the
earlier set-up), plus the subspace fit. The second mode's damping agrees between them; the first mode's does not
(the input spectrum dips at that resonance, so its peak rests on a few weakly excited bins), and is reported as a
range (``zeta_min``, ``zeta_max``).

Time-domain ERA as set up in :func:`era_attempt` — python-control 0.10.2's ``control.markov`` (least-squares
estimate of 100 Markov parameters from the first half-record repeated periodically) followed by
``control.eigensys_realization`` — gives realisations with unstable poles and held-out fits below 50 % on this
band-limited input (no power above about 0.2 cycles/sample, none at even bins): that Markov-parameter estimate is
ill-conditioned. The subspace fit on the same data is stable and fits the held-out half to about 95 %, so the
failure belongs to this ERA set-up, not to realisation-based identification of this record.

Frequencies are in cycles/sample (``f_hz = f_cycles_per_sample / T_s`` for any assumed sample time ``T_s``);
damping ratios from ``s = ln(z) / T_s`` do not depend on ``T_s``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from flexlib.checks import count as _count

__all__ = ["DAISY", "load_daisy", "half_period_frf", "full_record_frf", "RationalModel", "fit_rational",
           "select_order", "fit_modal", "ModalModel", "SubspaceModel", "moesp", "predict_periodic", "fit_percent",
           "modes_from_poles", "era_attempt", "daisy_variants", "identify_daisy", "plot_frf", "MOESP_BLOCK_ROWS"]

#: Block rows of the PO-MOESP Hankel matrices (past and future horizons; the order-4 gap in the singular values
#: is clear for 10..30 on DaISy 96-009, and the modes move within the spread of :func:`daisy_variants`).
MOESP_BLOCK_ROWS = 15

DAISY = "A_daisy_robot_arm"


def load_daisy():
    """Input ``u`` and output ``y`` of DaISy 96-009 (flexible robot arm) from the recorded dataset.

    Beyond the thesis: a real flexible-arm recording for the Paper A benchmark.

    Returns
    -------
    u, y : ndarray (1024,)
        Columns 1 and 2 of the DaISy file (arbitrary units; see the dataset's metadata).
    """
    from flexlib.workbook import datasets

    ds = datasets.load(DAISY)
    d = ds.csv("robot_arm.csv", required=["sample_index", "u_torque_arb", "y_acceleration_arb"])
    return d["u_torque_arb"], d["y_acceleration_arb"]


def half_period_frf(u, y, half: int):
    """FRF at the excited odd bins from one half-record extended antiperiodically (beyond the thesis).

    Parameters
    ----------
    u, y : array_like (2 h,)
        Input and output of the full record.
    half : int
        0 (first half) or 1 (second half, sign-flipped so that it continues the first).

    Returns
    -------
    f : ndarray
        Frequencies of the excited odd bins (cycles/sample); bins without input power are left out.
    G : ndarray (complex)
        Y/U at those bins.
    U : ndarray (complex)
        Input spectrum at those bins (for weighting).
    """
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if u.shape != y.shape or u.ndim != 1 or u.size % 2:
        raise ValueError(f"u and y must be 1-D arrays of the same even length, got {u.shape}, {y.shape}")
    if half not in (0, 1):
        raise ValueError(f"half must be 0 or 1, got {half!r}")
    h = u.size // 2
    sgn = 1.0 if half == 0 else -1.0
    us, ys = sgn * u[half * h:(half + 1) * h], sgn * y[half * h:(half + 1) * h]
    N = 2 * h
    Uf = np.fft.rfft(np.concatenate([us, -us]))
    Yf = np.fft.rfft(np.concatenate([ys, -ys]))
    k = np.arange(1, N // 2, 2)
    k = k[np.abs(Uf[k]) > 1e-9 * np.abs(Uf[k]).max()]      # bins the input actually excites
    return k / N, Yf[k] / Uf[k], Uf[k]


def _excited(U, rel: float = 0.05):
    p = np.abs(U)
    return p > rel * p.max()


def _u_weight(U):
    """Weights ``|U| / max |U|``: the FRF error times them is the output error ``|Y - G_hat U|`` (scaled)."""
    p = np.abs(np.asarray(U))
    return p / p.max()


def full_record_frf(u, y):
    """FRF at the excited odd bins from the whole record taken as one period (beyond the thesis).

    With ``x[n + h] = -x[n]`` the odd bins of the full record are the sum of the two half-records' spectra, so
    this FRF is the ratio of the averaged spectra.

    Parameters
    ----------
    u, y : array_like (N,)
        Input and output of the full record (N even).

    Returns
    -------
    f, G, U : ndarray
        As :func:`half_period_frf`.
    """
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if u.shape != y.shape or u.ndim != 1 or u.size % 2:
        raise ValueError(f"u and y must be 1-D arrays of the same even length, got {u.shape}, {y.shape}")
    N = u.size
    Uf, Yf = np.fft.rfft(u), np.fft.rfft(y)
    k = np.arange(1, N // 2, 2)
    k = k[np.abs(Uf[k]) > 1e-9 * np.abs(Uf[k]).max()]
    return k / N, Yf[k] / Uf[k], Uf[k]


@dataclass(frozen=True)
class RationalModel:
    """Discrete-time SISO model ``H(z) = B(z^-1) / A(z^-1)`` (beyond the thesis).

    Attributes
    ----------
    b : ndarray
        Numerator coefficients in powers of z^-1.
    a : ndarray
        Denominator coefficients, ``a[0] = 1``.
    """

    b: np.ndarray
    a: np.ndarray

    def frf(self, f):
        """Frequency response at ``f`` cycles/sample (beyond the thesis).

        Parameters
        ----------
        f : array_like
            Frequencies (cycles/sample).

        Returns
        -------
        ndarray (complex)
        """
        zi = np.exp(-2j * np.pi * np.asarray(f, dtype=float))
        return np.polyval(self.b[::-1], zi) / np.polyval(self.a[::-1], zi)

    @property
    def poles(self) -> np.ndarray:
        """Poles z (roots of z^n A(z^-1))."""
        return np.roots(self.a)

    @property
    def order(self) -> int:
        """Denominator order n."""
        return len(self.a) - 1


def fit_rational(f, G, order: int, weight=None, iterations: int = 20) -> RationalModel:
    """Rational FRF fit ``B/A`` of a given order: Sanathanan-Koerner, then nonlinear least squares (beyond the thesis).

    Parameters
    ----------
    f : array_like
        Frequencies (cycles/sample).
    G : array_like (complex)
        Measured FRF.
    order : int
        Denominator (and numerator) order, 1..30.
    weight : array_like, optional
        Positive weights per frequency (default 1).
    iterations : int
        Sanathanan-Koerner iterations.

    Returns
    -------
    RationalModel
    """
    n = _count("order", order, 1, 30)
    f = np.asarray(f, dtype=float)
    G = np.asarray(G, dtype=complex)
    w = np.ones_like(f) if weight is None else np.asarray(weight, dtype=float)
    zi = np.exp(-2j * np.pi * f)
    Z = zi[:, None] ** np.arange(n + 1)[None, :]
    a = np.r_[1.0, np.zeros(n)]
    for _ in range(iterations):
        den = np.abs(Z @ a)
        s = w / den
        # B(z) - G (A(z) - 1) = G  with a0 = 1
        M = np.hstack([Z, -G[:, None] * Z[:, 1:]]) * s[:, None]
        rhs = G * s
        sol, *_ = np.linalg.lstsq(np.vstack([M.real, M.imag]), np.r_[rhs.real, rhs.imag], rcond=None)
        a = np.r_[1.0, sol[n + 1:]]
        b = sol[:n + 1]

    def resid(p):
        bb, aa = p[:n + 1], np.r_[1.0, p[n + 1:]]
        e = (Z @ bb) / (Z @ aa) - G
        return np.r_[(w * e).real, (w * e).imag]

    sol = least_squares(resid, np.r_[b, a[1:]], method="lm", xtol=1e-12, ftol=1e-12, max_nfev=4000)
    return RationalModel(b=sol.x[:n + 1].copy(), a=np.r_[1.0, sol.x[n + 1:]])


def predict_periodic(model, u_half):
    """Steady-state periodic output for one antiperiodic half-record input (beyond the thesis).

    Parameters
    ----------
    model : RationalModel or ModalModel
        Anything with ``frf(f)``.
    u_half : array_like (h,)
        Input half-record (the full period is ``[u, -u]``).

    Returns
    -------
    ndarray (h,)
    """
    u_half = np.asarray(u_half, dtype=float)
    N = 2 * u_half.size
    U = np.fft.rfft(np.concatenate([u_half, -u_half]))
    f = np.arange(U.size) / N
    H = model.frf(f)
    H[0::2] = 0.0              # only odd harmonics exist in an antiperiodic signal
    return np.fft.irfft(H * U, N)[:u_half.size]


def fit_percent(y, y_hat) -> float:
    """Normalised fit 100 (1 - ||y - y_hat|| / ||y - mean y||) in percent (beyond the thesis).

    Parameters
    ----------
    y, y_hat : array_like
        Measured and predicted outputs.

    Returns
    -------
    float
    """
    y = np.asarray(y, dtype=float)
    return float(100.0 * (1.0 - np.linalg.norm(y - y_hat) / np.linalg.norm(y - y.mean())))


def modes_from_poles(poles, stable_only: bool = True):
    """Frequencies (cycles/sample) and damping ratios of the complex pole pairs (beyond the thesis).

    ``s T_s = ln z``; ``f = Im(s T_s) / (2 pi)``, ``zeta = -Re(ln z) / |ln z|`` (independent of ``T_s``).

    Parameters
    ----------
    poles : array_like (complex)
        Discrete-time poles.
    stable_only : bool
        Drop poles outside the unit circle.

    Returns
    -------
    f, zeta : ndarray
        Sorted by frequency.
    """
    p = np.asarray(poles, dtype=complex)
    p = p[p.imag > 1e-12]
    if stable_only:
        p = p[np.abs(p) < 1.0]
    s = np.log(p)
    f = s.imag / (2 * np.pi)
    zeta = -s.real / np.abs(s)
    o = np.argsort(f)
    return f[o], zeta[o]


def select_order(u, y, orders=(2, 4, 6, 8, 10, 12), tolerance_pct: float = 1.0):
    """Fit each order on the first half-record, validate on the second; pick by a stated criterion.

    Beyond the thesis.

    Criterion: the smallest order whose held-out fit is within ``tolerance_pct`` points of the best held-out fit.
    Every excited bin enters, weighted by the input amplitude ``|U|`` (the output error).

    Parameters
    ----------
    u, y : array_like
        Full record.
    orders : sequence of int
        Candidate denominator orders.
    tolerance_pct : float
        Allowed loss of held-out fit (percentage points).

    Returns
    -------
    table : pandas.DataFrame
        ``order``, ``fit_estimation_pct``, ``fit_validation_pct``, ``n_unstable``.
    best : int
        Selected order.
    models : dict
        ``{order: RationalModel}``.
    """
    import pandas as pd

    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    h = u.size // 2
    f1, G1, U1 = half_period_frf(u, y, 0)
    w1 = _u_weight(U1)
    rows, models = [], {}
    for n in orders:
        m = fit_rational(f1, G1, n, weight=w1)
        models[n] = m
        est = fit_percent(y[:h], predict_periodic(m, u[:h]))
        val = fit_percent(-y[h:], predict_periodic(m, -u[h:]))
        rows.append({"order": n, "fit_estimation_pct": est, "fit_validation_pct": val,
                     "n_unstable": int(np.sum(np.abs(m.poles) >= 1.0))})
    table = pd.DataFrame(rows)
    ok = table[table["n_unstable"] == 0]
    best_val = ok["fit_validation_pct"].max()
    best = int(ok[ok["fit_validation_pct"] >= best_val - tolerance_pct]["order"].min())
    return table, best, models


@dataclass(frozen=True)
class ModalModel:
    """Sum of lightly damped discrete second-order sections plus feedthrough (the kind of model of Paper C).

    ``H(z) = d + sum_k (b0_k + b1_k z^-1) / (1 - 2 r_k cos(2 pi f_k) z^-1 + r_k^2 z^-2)`` with
    ``r_k = exp(-2 pi f_k zeta_k / sqrt(1 - zeta_k^2))``.

    Attributes
    ----------
    f : ndarray
        Mode frequencies (cycles/sample).
    zeta : ndarray
        Damping ratios.
    b0, b1 : ndarray
        Section numerators.
    d : float
        Feedthrough.
    """

    f: np.ndarray
    zeta: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    d: float

    def frf(self, f):
        """Frequency response at ``f`` cycles/sample (Sec. C.4.3 kind of modal model; beyond the thesis).

        Parameters
        ----------
        f : array_like
            Frequencies (cycles/sample).

        Returns
        -------
        ndarray (complex)
        """
        zi = np.exp(-2j * np.pi * np.asarray(f, dtype=float))
        return self.d + sum(_section(zi, fk, zk, b0, b1) for fk, zk, b0, b1 in
                            zip(self.f, self.zeta, self.b0, self.b1))


def _section(zi, f, zeta, b0, b1):
    wd = 2 * np.pi * f
    r = np.exp(-wd * zeta / np.sqrt(max(1 - zeta * zeta, 1e-12)))
    return (b0 + b1 * zi) / (1 - 2 * r * np.cos(wd) * zi + r * r * zi * zi)


def fit_modal(f, G, f0, zeta0, weight=None) -> ModalModel:
    """Fit a modal model (lightly damped sections + feedthrough) to an FRF by nonlinear least squares.

    Beyond the thesis (the model kind is Paper C's, Sec. C.4.3).

    Parameters
    ----------
    f : array_like
        Frequencies (cycles/sample).
    G : array_like (complex)
        Measured FRF.
    f0, zeta0 : array_like
        Starting mode frequencies and damping ratios (e.g. from :func:`fit_rational`).
    weight : array_like, optional
        Weights per frequency.

    Returns
    -------
    ModalModel
    """
    f = np.asarray(f, dtype=float)
    G = np.asarray(G, dtype=complex)
    f0 = np.atleast_1d(np.asarray(f0, dtype=float))
    zeta0 = np.atleast_1d(np.asarray(zeta0, dtype=float))
    m = f0.size
    w = np.ones_like(f) if weight is None else np.asarray(weight, dtype=float)
    zi = np.exp(-2j * np.pi * f)

    def unpack(p):
        return p[:m], p[m:2 * m], p[2 * m:3 * m], p[3 * m:4 * m], p[4 * m]

    def resid(p):
        fk, zk, b0, b1, d = unpack(p)
        H = d + sum(_section(zi, *args) for args in zip(fk, zk, b0, b1))
        e = w * (H - G)
        return np.r_[e.real, e.imag]

    # linear start for the numerators with the poles fixed
    cols = [np.ones_like(zi)]
    for fk, zk in zip(f0, zeta0):
        cols += [_section(zi, fk, zk, 1.0, 0.0), _section(zi, fk, zk, 0.0, 1.0)]
    A = np.column_stack(cols)
    c, *_ = np.linalg.lstsq(np.vstack([A.real, A.imag]), np.r_[G.real, G.imag], rcond=None)
    p0 = np.r_[f0, zeta0, c[1::2], c[2::2], c[0]]
    lo = np.r_[np.full(m, 1e-4), np.full(m, 1e-5), np.full(2 * m + 1, -np.inf)]
    hi = np.r_[np.full(m, 0.5), np.full(m, 0.5), np.full(2 * m + 1, np.inf)]
    sol = least_squares(resid, np.clip(p0, lo + 1e-12, hi - 1e-12), bounds=(lo, hi), xtol=1e-12, ftol=1e-12,
                        max_nfev=4000)
    fk, zk, b0, b1, d = unpack(sol.x)
    o = np.argsort(fk)
    return ModalModel(f=fk[o], zeta=zk[o], b0=b0[o], b1=b1[o], d=float(d))


def era_attempt(u, y, orders=(2, 4, 6, 8, 10, 12), n_markov: int = 100):
    """Time-domain ERA with python-control (``markov`` + ``eigensys_realization``), held-out fit.

    Beyond the thesis.

    Kept to document why the FRF route is used: the band-limited odd-harmonic input leaves the Markov parameters
    poorly determined.

    Parameters
    ----------
    u, y : array_like
        Full record.
    orders : sequence of int
        ERA orders.
    n_markov : int
        Number of Markov parameters estimated from the first half-record.

    Returns
    -------
    pandas.DataFrame
        ``order``, ``fit_validation_pct``, ``n_unstable``.
    """
    import warnings

    import control
    import pandas as pd

    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    h = u.size // 2
    uu = np.concatenate([u[:h], -u[:h]] * 2)
    yy = np.concatenate([y[:h], -y[:h]] * 2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        H = np.asarray(control.markov(yy, uu, n_markov, truncate=True)).ravel()
    rows = []
    for r in orders:
        sysd, _ = control.eigensys_realization(H, r, m=n_markov // 2 - 1, n=n_markov // 2 - 1)
        A, B, C, D = (np.asarray(x) for x in (sysd.A, sysd.B, sysd.C, sysd.D))

        class _M:
            @staticmethod
            def frf(f):
                z = np.exp(2j * np.pi * np.asarray(f))
                return np.array([(C @ np.linalg.solve(zz * np.eye(r) - A, B) + D)[0, 0] for zz in z])

        val = fit_percent(-y[h:], predict_periodic(_M, -u[h:]))
        rows.append({"order": r, "fit_validation_pct": val,
                     "n_unstable": int(np.sum(np.abs(np.linalg.eigvals(A)) >= 1.0))})
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class SubspaceModel:
    """Discrete-time state-space model ``x+ = A x + B u, y = C x + D u`` from :func:`moesp` (beyond the thesis).

    Attributes
    ----------
    A : ndarray (n, n)
    B : ndarray (n,)
    C : ndarray (n,)
    D : float
    singular_values : ndarray
        Singular values of the projected Hankel matrix (normalised to the largest): the order gap.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    singular_values: np.ndarray

    def frf(self, f):
        """Frequency response ``C (zI - A)^-1 B + D`` at ``f`` cycles/sample, ``z = exp(2 pi i f)`` (beyond the thesis).

        Parameters
        ----------
        f : array_like
            Frequencies (cycles/sample).

        Returns
        -------
        ndarray (complex)
        """
        z = np.exp(2j * np.pi * np.atleast_1d(np.asarray(f, dtype=float)))
        n = self.A.shape[0]
        return np.array([self.C @ np.linalg.solve(zz * np.eye(n) - self.A, self.B) + self.D for zz in z])

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of A."""
        return np.linalg.eigvals(self.A)


def _block_hankel(x, s: int, n_cols: int):
    return np.array([x[i:i + n_cols] for i in range(s)])


def moesp(u, y, order: int, block_rows: int = MOESP_BLOCK_ROWS) -> SubspaceModel:
    """Order-``order`` subspace identification by PO-MOESP (past outputs as instruments; beyond the thesis).

    Verhaegen's PO-MOESP: the LQ factorisation of the stacked block Hankel matrices ``[U_f; U_p; Y_p; Y_f]``
    (``block_rows`` rows each) projects the future outputs onto the past data with the future inputs removed; the
    left singular vectors of that projection span the extended observability matrix, whose first block row is C
    and whose shift invariance gives A (least squares). With A and C fixed, B, D and the initial state enter the
    output linearly and are fitted by least squares to the record. SISO only.

    Parameters
    ----------
    u, y : array_like (N,)
        Input and output (N > 4 ``block_rows``).
    order : int
        State dimension (1 .. ``block_rows`` - 1).
    block_rows : int
        Past and future horizon.

    Returns
    -------
    SubspaceModel
    """
    u = np.asarray(u, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    s = _count("block_rows", block_rows, 2, 200)
    n = _count("order", order, 1, s - 1)
    if u.shape != y.shape or u.size <= 4 * s:
        raise ValueError(f"u and y must be 1-D of the same length > 4 block_rows = {4 * s}, got {u.shape}, "
                         f"{y.shape}")
    N = u.size - 2 * s + 1
    Z = np.vstack([_block_hankel(u[s:], s, N), _block_hankel(u, s, N), _block_hankel(y, s, N),
                   _block_hankel(y[s:], s, N)])
    L = np.linalg.qr(Z.T, mode="r").T                         # Z = L Q (LQ by QR of the transpose)
    L32 = L[3 * s:4 * s, s:3 * s]
    Us, S, _ = np.linalg.svd(L32)
    G = Us[:, :n] * np.sqrt(S[:n])                            # extended observability matrix
    C = G[0].copy()
    A = np.linalg.lstsq(G[:-1], G[1:], rcond=None)[0]
    # B, D, x0: y_k = C A^k x0 + sum_j C A^(k-1-j) B u_j + D u_k, linear in (x0, B, D)
    Phi = np.zeros((u.size, 2 * n + 1))
    Ak, Xb = np.eye(n), np.zeros((n, n))
    for k in range(u.size):
        Phi[k, :n] = C @ Ak
        Phi[k, n:2 * n] = C @ Xb
        Phi[k, 2 * n] = u[k]
        Xb = A @ Xb + np.eye(n) * u[k]
        Ak = A @ Ak
    th = np.linalg.lstsq(Phi, y, rcond=None)[0]
    return SubspaceModel(A=A, B=th[n:2 * n].copy(), C=C, D=float(th[2 * n]), singular_values=S / S[0])


def _periodic_half(u, y, half: int, periods: int = 2):
    """One half-record extended antiperiodically and repeated (a steady-state periodic record, no transient)."""
    h = u.size // 2
    sgn = 1.0 if half == 0 else -1.0
    us, ys = sgn * u[half * h:(half + 1) * h], sgn * y[half * h:(half + 1) * h]
    return np.concatenate([us, -us] * periods), np.concatenate([ys, -ys] * periods)


def daisy_variants(u, y, order: int = 4):
    """The order-``order`` DaISy fit repeated over data halves and weightings, and by PO-MOESP (beyond the thesis).

    Variants: the first half, the second half and the whole record (:func:`half_period_frf`,
    :func:`full_record_frf`), each with the ``|U|`` weighting over every excited bin and with 5 % and 2 % input
    thresholds (unweighted, the earlier set-up); and :func:`moesp` on each half extended periodically. Held-out
    fits are on the other half (for the whole record: none).

    Parameters
    ----------
    u, y : array_like
        Full record.
    order : int
        Model order (two modes: 4).

    Returns
    -------
    pandas.DataFrame
        ``variant, data, method, f1, zeta1, f2, zeta2, ...`` (cycles/sample; one pair per mode found) and
        ``fit_validation_pct``.
    """
    import pandas as pd

    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    h = u.size // 2
    rows = []
    datasets = {"first half": half_period_frf(u, y, 0), "second half": half_period_frf(u, y, 1),
                "whole record": full_record_frf(u, y)}

    def held_out(model, data):
        if data == "first half":
            return fit_percent(-y[h:], predict_periodic(model, -u[h:]))
        if data == "second half":
            return fit_percent(y[:h], predict_periodic(model, u[:h]))
        return float("nan")

    def row(variant, data, method, model, poles):
        f, z = modes_from_poles(poles)
        r = {"variant": variant, "data": data, "method": method}
        for k, (fk, zk) in enumerate(zip(f, z)):
            r[f"f{k + 1}"], r[f"zeta{k + 1}"] = float(fk), float(zk)
        r["fit_validation_pct"] = held_out(model, data)
        return r

    for data, (f, G, U) in datasets.items():
        m = fit_rational(f, G, order, weight=_u_weight(U))
        rows.append(row(f"{data}, |U| weight", data, f"rational order {order}", m, m.poles))
        for rel in (0.05, 0.02):
            keep = _excited(U, rel)
            m = fit_rational(f[keep], G[keep], order)
            rows.append(row(f"{data}, {100 * rel:.0f} % threshold", data, f"rational order {order}", m, m.poles))
    for half, data in ((0, "first half"), (1, "second half")):
        ss = moesp(*_periodic_half(u, y, half), order)
        rows.append(row(f"{data}, PO-MOESP", data, f"subspace order {order}", ss, ss.poles))
    return pd.DataFrame(rows)


def identify_daisy(orders=(2, 4, 6, 8, 10, 12)):
    """The full DaISy 96-009 identification: order table, modes of the chosen model, the modal and subspace models.

    Beyond the thesis (the modal model is of the kind of Paper C, Sec. C.4.3).

    Parameters
    ----------
    orders : sequence of int
        Candidate orders for :func:`select_order`.

    Returns
    -------
    dict
        ``orders`` (DataFrame), ``best`` (int), ``rational`` (RationalModel), ``modal`` (ModalModel),
        ``subspace`` (SubspaceModel), ``modes`` (DataFrame ``mode, f_cycles_per_sample, zeta, zeta_min,
        zeta_max, method``: each mode's damping from each model fitted to the first half, with the range over
        :func:`daisy_variants`), ``variants`` (that DataFrame), ``fits`` (DataFrame of held-out fits), ``frf``
        (f, G of both halves and the |U| weights of the first), ``u``, ``y``.
    """
    import pandas as pd

    u, y = load_daisy()
    table, best, models = select_order(u, y, orders)
    rat = models[best]
    f_r, z_r = modes_from_poles(rat.poles)
    f1, G1, U1 = half_period_frf(u, y, 0)
    f2, G2, U2 = half_period_frf(u, y, 1)
    w1 = _u_weight(U1)
    modal = fit_modal(f1, G1, f_r, z_r, weight=w1)
    sub = moesp(*_periodic_half(u, y, 0), best)
    f_s, z_s = modes_from_poles(sub.poles)
    var = daisy_variants(u, y, best)
    h = u.size // 2
    rows = []
    for name, (fs, zs) in ((f"FRF rational fit order {best}", (f_r, z_r)),
                           (f"modal model {modal.f.size} modes", (modal.f, modal.zeta)),
                           (f"PO-MOESP subspace order {best}", (f_s, z_s))):
        for k, (f, z) in enumerate(zip(fs, zs)):
            col = var.get(f"zeta{k + 1}", pd.Series(dtype=float))
            rows.append({"mode": k + 1, "f_cycles_per_sample": f, "zeta": z, "zeta_min": float(col.min()),
                         "zeta_max": float(col.max()), "method": name})
    fits = pd.DataFrame([
        {"model": f"rational order {best}", "fit_estimation_pct": fit_percent(y[:h], predict_periodic(rat, u[:h])),
         "fit_validation_pct": fit_percent(-y[h:], predict_periodic(rat, -u[h:]))},
        {"model": f"modal {modal.f.size} modes", "fit_estimation_pct": fit_percent(y[:h], predict_periodic(modal, u[:h])),
         "fit_validation_pct": fit_percent(-y[h:], predict_periodic(modal, -u[h:]))},
        {"model": f"PO-MOESP order {best}", "fit_estimation_pct": fit_percent(y[:h], predict_periodic(sub, u[:h])),
         "fit_validation_pct": fit_percent(-y[h:], predict_periodic(sub, -u[h:]))},
    ])
    return {"orders": table, "best": best, "rational": rat, "modal": modal, "subspace": sub,
            "modes": pd.DataFrame(rows), "variants": var, "fits": fits, "frf": (f1, G1, f2, G2, w1), "u": u, "y": y}


def plot_frf(result):
    """Figure: measured FRF of both half-records and the fitted models (beyond the thesis).

    Parameters
    ----------
    result : dict
        From :func:`identify_daisy`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    f1, G1, f2, G2, w1 = result["frf"]
    keep = w1 > 0.02                         # bins the input excites to 2 % of its peak (the fit weighs all by |U|)
    keep2 = np.isin(f2, f1[keep])
    fg = np.linspace(1e-4, f1[keep].max(), 4000)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
    a1.semilogy(f1[keep], np.abs(G1[keep]), ".", ms=3, label="FRF, half 1 (estimation)")
    a1.semilogy(f2[keep2], np.abs(G2[keep2]), "x", ms=3, label="FRF, half 2 (validation)")
    models = [(f"rational order {result['best']}", result["rational"]), ("modal model", result["modal"])]
    if "subspace" in result:
        models.append((f"PO-MOESP order {result['best']}", result["subspace"]))
    for lab_, m in models:
        H = m.frf(fg)
        a1.semilogy(fg, np.abs(H), lw=0.9, label=lab_)
        a2.plot(fg, np.degrees(np.angle(H)), lw=0.9, label=lab_)
    a2.plot(f1[keep], np.degrees(np.angle(G1[keep])), ".", ms=3)
    a1.set_ylabel("|Y/U| (arb)")
    a2.set_ylabel("phase (deg)")
    a2.set_xlabel("frequency (cycles/sample)")
    a1.legend(fontsize=7)
    fig.tight_layout()
    return fig
