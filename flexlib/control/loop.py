"""The sampled-data closed loop on the assumed-modes arm (C.60), with the drives' armature (beyond the thesis).

The model carries the motors' reflected rotor inertia ``J_m N²`` as ``AssumedModesModel(..., armature=...)``
(:func:`flexlib.lab.joint_armature`), i.e. ``M + diag(J_a, 0)`` in (C.61). Without it a joint torque sees only the
small hub inertia (0.03 / 0.012 / 0.004 kg m^2 for joints 1-3 at the Paper D start), and no rate feedback sampled
at 1 kHz is stable (K_d T_s / J must stay below about 2); the lab's motors add 3.2 / 0.70 / 0.061 kg m^2. This
module integrates the held sample compiled (numba RK4 on the model's compiled ``mcg`` kernel) and runs the loop like
``AssumedModesModel.simulate_closed_loop`` (same checks, same result layout).
"""
from __future__ import annotations

import time
from functools import lru_cache

import numpy as np

__all__ = ["closed_loop"]


@lru_cache(maxsize=8)
def _hold_kernel(kern):
    import numba

    mcg_w, chol_solve, work_arrays = kern.mcg_w, kern.chol_solve, kern.work_arrays

    @numba.njit(cache=False)
    def accel(y, tau, p, kd, dd, Ja, M, c, g, b, ws, out):
        N = y.size // 2
        q = y[:N]
        qd = y[N:]
        mcg_w(q, qd, p, M, c, g, ws)
        for i in range(Ja.size):
            M[i, i] += Ja[i]
        for i in range(N):
            b[i] = tau[i] - c[i] - g[i] - kd[i] * q[i] - dd[i] * qd[i]
        ok = chol_solve(M, b, 0, N)         # in place, the model's own Cholesky kernel
        for i in range(N):
            out[i] = qd[i]
            out[N + i] = b[i]
        return ok

    @numba.njit(cache=False)
    def hold(y, tau, h, nsteps, p, kd, dd, Ja):
        N = y.size // 2
        M = np.empty((N, N))
        c = np.empty(N)
        g = np.empty(N)
        b = np.empty(N)
        ws = work_arrays(p)
        k1 = np.empty(2 * N)
        k2 = np.empty(2 * N)
        k3 = np.empty(2 * N)
        k4 = np.empty(2 * N)
        tmp = np.empty(2 * N)
        for _ in range(nsteps):
            ok = accel(y, tau, p, kd, dd, Ja, M, c, g, b, ws, k1)
            for i in range(2 * N):
                tmp[i] = y[i] + 0.5 * h * k1[i]
            ok &= accel(tmp, tau, p, kd, dd, Ja, M, c, g, b, ws, k2)
            for i in range(2 * N):
                tmp[i] = y[i] + 0.5 * h * k2[i]
            ok &= accel(tmp, tau, p, kd, dd, Ja, M, c, g, b, ws, k3)
            for i in range(2 * N):
                tmp[i] = y[i] + h * k3[i]
            ok &= accel(tmp, tau, p, kd, dd, Ja, M, c, g, b, ws, k4)
            if not ok:
                return False
            for i in range(2 * N):
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                if not np.isfinite(y[i]):
                    return False
        return True

    return hold


def closed_loop(model, controller, t_end: float, y0, *, Ts: float = 1e-3, measure=None, torque_limit=None,
                substeps: int = 1):
    """Sampled-data closed loop on ``model`` (with its armature): measure, control, clip, hold, RK4 (compiled).

    Parameters
    ----------
    model : AssumedModesModel
        Arm model (numba backend); its ``armature`` (reflected rotor inertia) is part of the plant.
    controller : callable
        ``controller(t, m) -> tau`` (n,), N m.
    t_end : float
        Duration, s (whole number of samples).
    y0 : array_like (2N,)
        Initial state.
    Ts : float
        Sample period, s.
    measure : callable, optional
        ``measure(t, y) -> m`` (default: a copy of the state).
    torque_limit : array_like (n,), optional
        |tau_i| <= limit_i, N m.
    substeps : int
        RK4 steps per sample.

    Returns
    -------
    SimResult
        ``t``, ``q``, ``qd`` at the samples, ``info["tau"]`` applied torques (K, n) (Beyond the thesis).

    Raises
    ------
    ValueError
        Wrong-length or non-finite controller output (names the time).
    FloatingPointError
        Divergence of the state.
    """
    from flexlib.models import simulate as _sim
    from ..checks import count, positive

    n, N = model.n_links, model.N
    Ts = positive("Ts", Ts)
    nsamp = _sim.check_step(Ts, t_end)
    substeps = count("substeps", substeps)
    Ja = np.ascontiguousarray(model.armature, dtype=float)
    lim = None if torque_limit is None else np.broadcast_to(np.asarray(torque_limit, float), (n,)).copy()
    if model.backend != "numba":
        raise ValueError("closed_loop compiles its hold on the model's kernels: the model needs backend='numba'")
    hold = _hold_kernel(model.kernels)
    y = np.array(y0, dtype=float)
    if y.shape != (2 * N,) or not np.all(np.isfinite(y)):
        raise ValueError(f"y0 must be {2 * N} finite values, got shape {y.shape}")
    K = nsamp + 1
    T = np.arange(K) * Ts
    Y = np.empty((K, 2 * N))
    TAU = np.zeros((K, n))
    tau_full = np.zeros(N)
    p, kd, dd = model.params, model.k_diag, model.d_diag
    h = Ts / substeps
    cname = getattr(controller, "__qualname__", None) or type(controller).__name__
    t0 = time.perf_counter()
    for k in range(K):
        tk = T[k]
        Y[k] = y
        tau = np.asarray(controller(tk, y.copy() if measure is None else measure(tk, y)), dtype=float)
        if tau.shape != (n,):
            raise ValueError(f"controller {cname} returned shape {tau.shape} at t = {tk:.6g} s; expected {n} "
                             "joint torques")
        if not np.all(np.isfinite(tau)):
            raise ValueError(f"controller {cname} returned a non-finite torque {tau!r} at t = {tk:.6g} s")
        if lim is not None:
            tau = np.minimum(np.maximum(tau, -lim), lim)
        TAU[k] = tau
        if k == nsamp:
            break
        tau_full[:n] = tau
        try:
            ok = hold(y, tau_full, h, substeps, p, kd, dd, Ja)
        except np.linalg.LinAlgError:  # numba's solve refuses a non-finite or singular mass matrix
            ok = False
        if not ok:
            raise FloatingPointError(f"closed loop diverged between t = {tk:.6g} s and {tk + Ts:.6g} s")
    wall = time.perf_counter() - t0
    return _sim.SimResult(t=T, q=Y[:, :N], qd=Y[:, N:], energies={}, method="rk4", wall_s=wall,
                          info={"tau": TAU, "Ts": Ts, "substeps": substeps, "controller": cname})
