"""Flexible response of the assumed-modes model to prescribed joint motion, Paper E, Eq. (E.8).

The implementation behind :meth:`flexlib.amm.AssumedModesModel.simulate_prescribed` (whose docstring states the
method and its arguments): compiled fixed-step RK4/RK8 loops with linearly interpolated joint inputs, or scipy's
adaptive DOP853 with cubic inputs as the accurate reference.
"""
from __future__ import annotations

import time

import numpy as np

from ... import checks
from .. import simulate as _sim

__all__ = ["simulate_prescribed"]


def simulate_prescribed(model, t, q_r, qd_r, qdd_r, *, qf0=None, qfd0=None, method: str = "rk4", substeps: int = 1,
                        energies: bool = False, rtol: float = 1e-10, atol: float = 1e-12) -> _sim.SimResult:
    """``q̈_f = M_ff⁻¹(-M_fr q̈_r - c_f - g_f - K_f q_f - D_f q̇_f)``, Eq. (E.8), for the joint motion given on a
    uniform grid; see :meth:`flexlib.amm.AssumedModesModel.simulate_prescribed` for the parameters and result.

    Parameters
    ----------
    model : AssumedModesModel
        The arm.
    t, q_r, qd_r, qdd_r, qf0, qfd0, method, substeps, energies, rtol, atol
        As :meth:`~flexlib.amm.AssumedModesModel.simulate_prescribed`.

    Returns
    -------
    SimResult
    """
    n, N = model.n_links, model.N
    m = N - n
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)):
        raise ValueError(f"t must be a finite 1-D time grid of at least 2 points, got shape {t.shape}")
    dts = np.diff(t)
    dt = float(dts.mean())
    if not dt > 0 or np.max(np.abs(dts - dt)) > 1e-9 * max(dt, abs(t[-1])):
        raise ValueError("t must be uniformly spaced and increasing")
    K = t.size
    arrs = []
    for name, x in (("q_r", q_r), ("qd_r", qd_r), ("qdd_r", qdd_r)):
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != (K, n) or not np.all(np.isfinite(x)):
            raise ValueError(f"{name} must be a finite ({K}, {n}) array (one row per time), got {x.shape}")
        arrs.append(x)
    QR, QDR, QDDR = arrs
    substeps = checks.count("substeps", substeps)
    qf0 = (model.static_equilibrium(QR[0]) if np.any(model.gravity_vector != 0) else np.zeros(m)) \
        if qf0 is None else np.asarray(qf0, dtype=float)
    qfd0 = np.zeros(m) if qfd0 is None else np.asarray(qfd0, dtype=float)
    for name, x in (("qf0", qf0), ("qfd0", qfd0)):
        if x.shape != (m,) or not np.all(np.isfinite(x)):
            raise ValueError(f"{name} must be {m} finite modal values, got {x!r}")
    yf0 = np.concatenate([qf0, qfd0])
    YF = np.empty((K, 2 * m))
    TAU = np.empty((K, n))
    t0 = time.perf_counter()
    info = {"dt": dt}
    kern = model._kernels
    if method in _sim.FIXED_STEP_TABLEAUS:
        A, bw, cs = _sim.fixed_step_tableau(method)
        h = dt / substeps
        qdd_f = np.empty((K, m))
        done = kern.prescribed_run(yf0, QR, QDR, QDDR, substeps, h, A, bw, cs, model.theta, YF, TAU, qdd_f)
        if done < K - 1:
            raise FloatingPointError(f"simulate_prescribed ({method}) diverged at t = {t[done]:.6g} s "
                                     f"with step {h} s; use more substeps")
        info.update(substeps=substeps, h=h, nfev=len(bw) * substeps * (K - 1))
    elif method == "DOP853":
        from scipy.interpolate import CubicHermiteSpline, CubicSpline

        # q_r and q̇_r as Hermite cubics through their given derivatives, q̈_r as a cubic spline
        sp_ = [CubicHermiteSpline(t, QR, QDR), CubicHermiteSpline(t, QDR, QDDR), CubicSpline(t, QDDR)]
        tau_r = np.empty(n)

        def f(tt, y):
            out = np.empty(2 * m)
            if not kern.prescribed_eval(sp_[0](tt), sp_[1](tt), sp_[2](tt), np.ascontiguousarray(y),
                                        model.theta, out, tau_r):
                raise FloatingPointError(f"M_ff not positive definite at t = {tt:.6g} s")
            return out

        _, YF, nfev = _sim.reference(f, yf0, t, method="DOP853", rtol=rtol, atol=atol)
        YF = np.ascontiguousarray(YF)
        qdd_f = np.empty((K, m))
        tmp = np.empty(2 * m)
        for k in range(K):      # torques and modal accelerations at the grid
            kern.prescribed_eval(QR[k], QDR[k], QDDR[k], YF[k], model.theta, tmp, TAU[k])
            qdd_f[k] = tmp[m:]
        info.update(nfev=nfev, rtol=rtol, atol=atol)
    else:
        raise ValueError(f"method must be 'rk4', 'rk8' or 'DOP853', got {method!r}")
    wall = time.perf_counter() - t0
    q = np.hstack([QR, YF[:, :m]])
    qd = np.hstack([QDR, YF[:, m:]])
    info.update(joint_torque=TAU, qdd_f=qdd_f)
    en = model.energy(q, qd).as_dict() if energies else {}
    return _sim.SimResult(t=t.copy(), q=q, qd=qd, energies=en, method=method, wall_s=wall, info=info)
