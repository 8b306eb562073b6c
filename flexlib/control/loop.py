"""The one sampled-data closed loop on the assumed-modes arm (C.60)-(C.61): sense, control, saturate, delay, hold.

Every closed loop of the workbook runs here: the controller benchmark, Paper D's virtual lab (cascade + IMU
compensation on the 3-modes-per-link truth) and ``AssumedModesModel.simulate_closed_loop``. One PLC sample k:

1. the **sensor** reads the true state ``y_k`` (quantised encoders, IMUs, tracker, or the state itself);
2. the **controller** maps the measurement to joint torques;
3. the torques are checked (finite), **saturated** to ±``torque_limit`` and **delayed** by ``delay`` samples;
4. the plant integrates the held torque over ``Ts`` with ``substeps`` Runge-Kutta steps of the model's own
   compiled kernel (``model.kernels.rk_step``: M(q) + diag(armature), Cholesky solve, Eq. (C.61)).

A *compiled* sensor or controller carries a :class:`Step`: a numba function ``fn(k, x, params, state, out, log)``
with its parameter tuple and state array. When both are compiled the whole loop runs in one compiled call (no
Python per sample); a plain Python controller ``controller(t, m) -> tau`` still plugs in for exploration and runs
the same steps with Python in between. The default sub-stepping keeps the stiffest clamped mode at ω h ≤ 2
(:func:`stable_substeps`, on the coupled arm's eigenfrequencies; RK4 is stable for |λ h| < 2.8 on the
imaginary axis). Beyond the thesis (the thesis
simulates open loop only and calls its model too slow for control).
"""
from __future__ import annotations

import math
import time
from functools import lru_cache
from typing import NamedTuple

import numba
import numpy as np
import scipy.linalg

from flexlib.checks import count, positive
from flexlib.models import simulate as _sim

__all__ = ["Step", "StateSensor", "JointSensor", "CompiledController", "closed_loop", "stable_substeps"]

_OK, _BAD_TORQUE, _DIVERGED = 0, 1, 2


class Step(NamedTuple):
    """A compiled sample step: ``fn(k, x, params, state, out, log)`` (numba), its parameters and state.

    Attributes
    ----------
    fn : numba dispatcher
        ``fn(k, x, params, state, out, log)``: sample index k (int), input x (1-D float array: the state for a
        sensor, the measurement for a controller), ``params`` (tuple of arrays, read only), ``state`` (1-D float
        array, updated in place), ``out`` (the measurement or the n torques), ``log`` (1-D row of signals to keep).
    params : tuple
        Read-only parameters (arrays and scalars).
    state : ndarray
        Internal state, modified in place by ``fn``.
    n_out : int
        Length of ``out``.
    n_log : int
        Length of the log row (0: nothing logged).
    """

    fn: object
    params: tuple
    state: np.ndarray
    n_out: int
    n_log: int = 0


# ------------------------------------------------------------------------------------------------- sensors
@numba.njit(cache=True)
def _state_sense(k, y, P, S, out, log):
    for i in range(y.size):
        out[i] = y[i]


@numba.njit(cache=True)
def _joint_sense(k, y, P, S, out, log):
    C, res = P
    n = C.shape[0]
    N = y.size // 2
    for i in range(n):
        q = y[i]
        if res[i] > 0.0:
            q = np.round(q / res[i]) * res[i]
        out[i] = q
        out[n + i] = y[N + i]
        s = 0.0
        for j in range(N):
            s += C[i, j] * y[j]
        out[2 * n + i] = s


class StateSensor:
    """The ideal full-state sensor: the controller receives a copy of ``y = [q, q̇]`` (2N,) (Beyond the thesis).

    Parameters
    ----------
    model : AssumedModesModel
        Plant model (its N).
    """

    def __init__(self, model):
        self.step = Step(_state_sense, (np.zeros(1),), np.zeros(0), 2 * model.N, 0)
        self.layout = (("y", 2 * model.N),)

    def reset(self) -> None:
        """Stateless. Beyond the thesis.

        Returns
        -------
        None
        """

    def unpack(self, row: np.ndarray):
        """The measurement a Python controller receives: the state vector itself (a copy). Beyond the thesis.

        Parameters
        ----------
        row : ndarray (2N,)
            Measurement row.

        Returns
        -------
        ndarray (2N,)
        """
        return row.copy()


class JointSensor:
    """Joint encoders (optionally quantised), joint rates and each link end's absolute inclination (Beyond the thesis).

    The measurement row is ``[q (n), q̇ (n), θ (n)]`` with ``θ_i = Σ_{j≤i} (q_j + w'_je)`` (:func:`inclination_matrix`
    of :mod:`flexlib.control.controllers`; ideal: the quantity Paper D's IMU fusion estimates).

    Parameters
    ----------
    model : AssumedModesModel
        Plant model.
    inclination : ndarray (n, N)
        Linear map q -> link-end inclinations.
    encoder_resolution : array_like (n,), optional
        Encoder step per joint, rad (None: no quantisation).
    """

    def __init__(self, model, inclination, encoder_resolution=None):
        n = model.n_links
        C = np.ascontiguousarray(inclination, dtype=float)
        if C.shape != (n, model.N):
            raise ValueError(f"inclination must have shape ({n}, {model.N}), got {C.shape}")
        res = np.zeros(n) if encoder_resolution is None else np.broadcast_to(
            np.asarray(encoder_resolution, float), (n,)).copy()
        self.n = n
        self.step = Step(_joint_sense, (C, res), np.zeros(0), 3 * n, 0)
        self.layout = (("q", n), ("qd", n), ("incl", n))

    def reset(self) -> None:
        """Stateless. Beyond the thesis.

        Returns
        -------
        None
        """

    def unpack(self, row: np.ndarray) -> dict:
        """``{"q", "qd", "incl"}`` (n,) each, for a Python controller. Beyond the thesis.

        Parameters
        ----------
        row : ndarray (3n,)
            Measurement row.

        Returns
        -------
        dict
        """
        n = self.n
        return {"q": row[:n].copy(), "qd": row[n:2 * n].copy(), "incl": row[2 * n:3 * n].copy()}


class CompiledController:
    """Base of the controllers that carry a compiled :class:`Step` (set ``self.step`` and ``self.Ts``).

    The compiled step is the only implementation: calling the object from Python packs the measurement mapping
    with :meth:`pack` and runs the step for the sample ``k = round(t / Ts)``. Beyond the thesis.
    """

    step: Step
    Ts: float
    _state0: np.ndarray

    def _set_step(self, fn, params: tuple, state0, n_out: int, n_log: int = 0, inputs=None) -> None:
        self._state0 = np.array(state0, dtype=float)
        self.step = Step(fn, tuple(params), self._state0.copy(), int(n_out), int(n_log))
        self.last: dict = {}
        #: where the step reads its inputs in the measurement row: name -> offset (checked against the sensor)
        self.inputs = {"q": 0, "qd": int(n_out)} if inputs is None else dict(inputs)

    def reset(self) -> None:
        """Restore the initial controller state (in place, the compiled loop shares the array). Beyond the thesis.

        Returns
        -------
        None
        """
        self.step.state[:] = self._state0

    def pack(self, m) -> np.ndarray:
        """The measurement row of the compiled step from a mapping (default: ``q``, ``qd``, ``incl`` when present). Beyond the thesis.

        Parameters
        ----------
        m : mapping
            Measurement.

        Returns
        -------
        ndarray
        """
        parts = [np.asarray(m["q"], float), np.asarray(m["qd"], float)]
        if "incl" in m:
            parts.append(np.asarray(m["incl"], float))
        return np.concatenate(parts)

    def log_names(self) -> list:
        """Names of the logged signals (one per log column; default none). Beyond the thesis.

        Returns
        -------
        list of str
        """
        return []

    def __call__(self, t: float, m) -> np.ndarray:
        """Torque at sample time t from a measurement mapping (the compiled step, one sample).

        Parameters
        ----------
        t : float
            Time, s.
        m : mapping or ndarray
            Measurement (mapping packed by :meth:`pack`, or the row itself).

        Returns
        -------
        ndarray (n,)
            N m.
        """
        row = np.ascontiguousarray(m if isinstance(m, np.ndarray) else self.pack(m), dtype=float)
        st = self.step
        tau = np.empty(st.n_out)
        log = np.empty(st.n_log)
        st.fn(int(round(t / self.Ts)), row, st.params, st.state, tau, log)
        self.last = dict(zip(self.log_names(), np.split(log, len(self.log_names())))) if st.n_log else {}
        return tau


# ------------------------------------------------------------------------------------------------- the loop
def stable_substeps(model, Ts: float, omega_h: float = 2.0, q=None) -> int:
    """RK4 steps per sample so that the stiffest mode of the *coupled* arm keeps ``ω h ≤ omega_h`` (Beyond the thesis).

    ω is the largest eigenfrequency of the undamped linearisation ``K v = ω² M(q) v`` (M with the armature) at the
    configuration q (default: the model's mode-freezing configuration ``q_r0`` at its static deflection). The
    clamped modes of the single links are not the bound: coupled through the joints the highest mode of three
    modes per link sits near 500-590 Hz against 195 Hz for the stiffest clamped link mode, and at 1 ms
    (ω h ≈ 3.3 > 2.8) RK4 would diverge. ``omega_h = 2`` leaves 40 % margin for the configuration dependence.

    Parameters
    ----------
    model : AssumedModesModel
        Plant.
    Ts : float
        Sample period, s.
    omega_h : float
        Bound on ω h (RK4 is stable below 2.8 on the imaginary axis).
    q : array_like (n,) or (N,), optional
        Joint angles (the static deflection is added) or full coordinates where M is evaluated.

    Returns
    -------
    int
    """
    positive("Ts", Ts)
    positive("omega_h", omega_h)
    n, N = model.n_links, model.N
    qr = np.asarray(model.q_r0 if q is None else q, float)
    qq = qr if qr.shape == (N,) else np.r_[qr[:n], model.static_equilibrium(qr[:n])]
    w = math.sqrt(max(float(scipy.linalg.eigh(model.stiffness, model.mass_matrix(qq), eigvals_only=True)[-1]), 0.0))
    return max(1, int(math.ceil(w * Ts / omega_h)))


def _loop_body(y, h, substeps, A, bw, theta, wk, lim, delay, tau0, rk_step, sense, sP, sS, ctrl, cP, cS, Y, TAU,
               TREQ, MEAS, SLOG, CLOG, Kst, tmp, taus, tau, ring):
    """The compiled loop (numba, one specialisation per parameter types, cached on disk): see the module docstring."""
    K, n = TAU.shape
    N = y.size // 2
    for k in range(K):
        for i in range(2 * N):
            Y[k, i] = y[i]
        sense(k, y, sP, sS, MEAS[k], SLOG[k])
        ctrl(k, MEAS[k], cP, cS, tau, CLOG[k])
        for i in range(n):
            t = tau[i]
            TREQ[k, i] = t
            if not np.isfinite(t):
                return _BAD_TORQUE * (K + 1) + k
            if lim[0] >= 0.0:
                t = min(max(t, -lim[i]), lim[i])
            ring[k % (delay + 1), i] = t
            TAU[k, i] = ring[(k - delay) % (delay + 1), i] if k >= delay else tau0[i]
        if k == K - 1:
            break
        for st in range(taus.shape[0]):          # the held torque at every stage (modal forces stay zero)
            for i in range(n):
                taus[st, i] = TAU[k, i]
        for _ in range(substeps):                 # the model's own compiled Runge-Kutta step (armature included)
            if not rk_step(y, taus, h, A, bw, theta, wk, Kst, tmp):
                return _DIVERGED * (K + 1) + k
        for i in range(2 * N):
            if not np.isfinite(y[i]):
                return _DIVERGED * (K + 1) + k
    return _OK


_F1, _F2, _I, _B = numba.types.float64[::1], numba.types.float64[:, ::1], numba.types.int64, numba.types.boolean


def _step_sig(params):
    return numba.types.void(_I, _F1, numba.typeof(params), _F1, _F1, _F1)


def _fn_type(fn, sig):
    """The first-class function type of ``fn`` compiled for ``sig`` (called through a pointer: no re-linking)."""
    fn.compile(sig)
    return numba.types.FunctionType(sig)


def _rk_type(rk_step, wk):
    """Function type of the model's compiled ``rk_step(y, taus, h, A, bw, theta, wk, K, tmp)``."""
    args = (_F1, _F2, numba.types.float64, _F2, _F1, _F1, numba.typeof(wk), _F2, _F1)
    rk_step.compile(args)
    return numba.types.FunctionType(rk_step.overloads[args].signature)


@lru_cache(maxsize=64)
def _runner(sig):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", numba.NumbaExperimentalFeatureWarning)
        return numba.njit(sig, cache=True)(_loop_body)


def _check_layout(sensor, controller, cname: str) -> None:
    """The controller's inputs sit where the sensor writes them (else a clear error, never silent nonsense)."""
    layout = getattr(sensor, "layout", None)
    inputs = getattr(controller, "inputs", None)
    if layout is None or inputs is None:
        return
    offsets, off = {}, 0
    for name, size in layout:
        offsets[name] = off
        off += size
    for name, want in inputs.items():
        if offsets.get(name) != want:
            raise ValueError(f"controller {cname} reads {name!r} at index {want} of the measurement row, but the sensor "
                             f"{type(sensor).__name__} writes {[f'{nm} ({sz})' for nm, sz in layout]}: pass a sensor "
                             "that measures what the controller reads")


def _is_compiled(obj) -> bool:
    """A compiled step the loop can run on every sample (a controller may need tables it does not have)."""
    return isinstance(getattr(obj, "step", None), Step) and bool(getattr(obj, "compiled_ready", True))


def closed_loop(model, controller, t_end: float, y0, *, Ts: float = 1e-3, sensor=None, measure=None,
                torque_limit=None, substeps=None, delay: int = 0, tau0=None, method: str = "rk4",
                progress: bool = False):
    """Run the sampled-data loop on ``model`` (with its armature); compiled end to end when it can be.

    Parameters
    ----------
    model : AssumedModesModel
        Plant (numba backend); its ``armature`` (reflected rotor inertia) is part of M.
    controller : CompiledController or callable
        A controller with a compiled :class:`Step` (the loop runs in one compiled call with a compiled sensor), or
        ``controller(t, m) -> tau`` (n,) N m (Python per sample).
    t_end : float
        Duration, s (whole number of samples).
    y0 : array_like (2N,)
        Initial state ``[q, q̇]``.
    Ts : float
        Sample period, s (> 0).
    sensor : object with a compiled ``step`` and ``unpack(row)``, optional
        Sensor model (default :class:`StateSensor`: the controller sees the state).
    measure : callable, optional
        ``measure(t, y) -> m``: a Python sensor instead of ``sensor`` (forces the Python path).
    torque_limit : float or array_like (n,), optional
        Saturation |τ_i| <= limit_i, N m (>= 0).
    substeps : int, optional
        Runge-Kutta steps per sample (default :func:`stable_substeps`).
    delay : int
        Samples of transport delay between the controller and the drives (>= 0).
    tau0 : array_like (n,), optional
        Torque applied during the first ``delay`` samples (default zero), N m.
    method : {"rk4", "rk8"}
        Fixed-step tableau of the plant integration.
    progress : bool
        Print progress every 10 % (Python path only).

    Returns
    -------
    SimResult
        ``t``, ``q``, ``qd`` at the samples; ``info``: ``tau`` (K, n) applied torques, ``tau_requested`` (K, n)
        before saturation and delay, ``meas`` (K, n_meas) sensor rows, ``sensor_log`` / ``controller_log``,
        ``compiled`` (bool), ``Ts``, ``substeps``, ``controller``.

    Raises
    ------
    ValueError
        Bad arguments, or a wrong-length / non-finite controller output (names the controller and the time).
    FloatingPointError
        Divergence of the state (names the sample interval).
    """
    n, N = model.n_links, model.N
    Ts = positive("Ts", Ts)
    nsamp = _sim.check_step(Ts, t_end)
    substeps = stable_substeps(model, Ts) if substeps is None else count("substeps", substeps)
    delay = count("delay", delay, minimum=0)
    if measure is not None and not callable(measure):
        raise ValueError(f"measure must be callable measure(t, y) -> m, got {measure!r}")
    if not (callable(controller) or _is_compiled(controller)):
        raise ValueError(f"controller must be callable controller(t, m) -> tau or carry a compiled step, "
                         f"got {controller!r}")
    y = np.array(y0, dtype=float)
    if y.shape != (2 * N,) or not np.all(np.isfinite(y)):
        raise ValueError(f"y0 must be {2 * N} finite values, got shape {y.shape}")
    if torque_limit is None:
        lim = np.full(1, -1.0)
    else:
        lim = np.broadcast_to(np.asarray(torque_limit, dtype=float), (n,)).copy()
        if not np.all(np.isfinite(lim)) or np.any(lim < 0):
            raise ValueError(f"torque_limit must be finite and >= 0 N m, got {torque_limit!r}")
    t0v = np.zeros(n) if tau0 is None else np.broadcast_to(np.asarray(tau0, float), (n,)).copy()
    sensor = StateSensor(model) if sensor is None else sensor
    if not _is_compiled(sensor):
        raise ValueError("sensor must carry a compiled step (StateSensor, JointSensor, a virtual-lab suite); "
                         "use measure= for a Python sensor")
    A, bw, _ = _sim.fixed_step_tableau(method)
    A, bw = np.ascontiguousarray(A, dtype=float), np.ascontiguousarray(bw, dtype=float)
    theta = np.ascontiguousarray(model.theta, dtype=float)
    hold_step = model.kernels.hold_step
    nolim, tau_app = np.full(1, -1.0), np.empty(n)
    K = nsamp + 1
    T = np.arange(K) * Ts
    Y = np.empty((K, 2 * N))
    TAU = np.zeros((K, n))
    TREQ = np.zeros((K, n))
    ss = sensor.step
    MEAS = np.zeros((K, ss.n_out))
    SLOG = np.zeros((K, ss.n_log))
    cname = getattr(controller, "__qualname__", None) or type(controller).__name__
    h = Ts / substeps
    compiled = measure is None and _is_compiled(controller) and model.backend == "numba"
    t_start = time.perf_counter()
    if compiled:
        cs = controller.step
        _check_layout(sensor, controller, cname)
        if cs.n_out != n:
            raise ValueError(f"controller {cname} outputs {cs.n_out} torques; the model has {n} joints")
        CLOG = np.zeros((K, cs.n_log))
        tau, ring = np.zeros(n), np.empty((delay + 1, n))
        wk = model.kernels.workspace(theta)
        Kst, tmp, taus = np.empty((bw.size, 2 * N)), np.empty(2 * N), np.zeros((bw.size, N))
        t_rk = _rk_type(model.kernels.rk_step, wk)
        t_sen = _fn_type(ss.fn, _step_sig(ss.params))
        t_ctl = _fn_type(cs.fn, _step_sig(cs.params))
        run = _runner(_I(_F1, numba.types.float64, _I, _F2, _F1, _F1, numba.typeof(wk), _F1, _I, _F1, t_rk, t_sen,
                         numba.typeof(ss.params), _F1, t_ctl, numba.typeof(cs.params), _F1, _F2, _F2, _F2, _F2, _F2,
                         _F2, _F2, _F1, _F2, _F1, _F2))
        with np.errstate(all="ignore"):
            code = run(y, h, substeps, A, bw, theta, wk, lim, delay, t0v, model.kernels.rk_step, ss.fn, ss.params,
                       ss.state, cs.fn, cs.params, cs.state, Y, TAU, TREQ, MEAS, SLOG, CLOG, Kst, tmp, taus, tau, ring)
        status, k = divmod(code, K + 1)
        if status == _BAD_TORQUE:
            raise ValueError(f"controller {cname} returned a non-finite torque {TREQ[k]!r} at t = {T[k]:.6g} s")
        if status == _DIVERGED:
            raise FloatingPointError(f"closed loop diverged between t = {T[k]:.6g} s and {T[k] + Ts:.6g} s "
                                     "(non-finite state or M(q) not positive definite)")
    else:
        CLOG = np.zeros((K, 0))
        ring = np.zeros((delay + 1, n))
        prog = _sim.Progress(t_end, label="closed loop") if progress else None
        for k in range(K):
            tk = T[k]
            Y[k] = y
            if measure is None:
                ss.fn(k, y, ss.params, ss.state, MEAS[k], SLOG[k])
                m = sensor.unpack(MEAS[k])
            else:
                m = measure(tk, y.copy())
            tau = controller(tk, m)
            if type(tau) is not np.ndarray or tau.dtype != np.float64:
                tau = np.asarray(tau, dtype=float)
            if tau.shape != (n,):
                raise ValueError(f"controller {cname} returned shape {tau.shape} at t = {tk:.6g} s; expected {n} "
                                 "joint torques")
            if not np.all(np.isfinite(tau)):
                raise ValueError(f"controller {cname} returned a non-finite torque {tau!r} at t = {tk:.6g} s")
            TREQ[k] = tau
            ring[k % (delay + 1)] = tau if lim[0] < 0 else np.minimum(np.maximum(tau, -lim), lim)
            TAU[k] = ring[(k - delay) % (delay + 1)] if k >= delay else t0v
            if k == nsamp:
                break
            with np.errstate(all="ignore"):
                ok = hold_step(y, TAU[k], nolim, h, substeps, A, bw, theta, tau_app) == 0
            if not ok:
                raise FloatingPointError(f"closed loop diverged between t = {tk:.6g} s and {tk + Ts:.6g} s "
                                         "(non-finite state or M(q) not positive definite)")
            if prog is not None:
                prog(tk + Ts)
    wall = time.perf_counter() - t_start
    return _sim.SimResult(t=T, q=Y[:, :N], qd=Y[:, N:], energies={}, method=method, wall_s=wall,
                          info={"tau": TAU, "tau_requested": TREQ, "meas": MEAS, "sensor_log": SLOG,
                                "controller_log": CLOG, "compiled": compiled, "Ts": Ts, "substeps": substeps,
                                "controller": cname})
