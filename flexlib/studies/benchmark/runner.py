"""Run benchmark cases: truth model, sampled-data closed loop, metrics; the grid through :mod:`flexlib.sweep`.

One case = (controller, task, payload, start configuration, truth variant). The *truth* is the assumed-modes model
of Paper C (Eq. (C.60)) with the payload of the case; the controller is designed on a *design* model (two modes
per link, modes at the target). Both include the motors' reflected rotor inertia ``J_m N²`` at the joints
(:mod:`flexlib.control.loop`; rotor inertias assumed in :func:`flexlib.lab.lab_drives`, the thesis prints none).
The loop runs at the control period (1 kHz): torque held over the sample, compiled RK4 between samples
(:func:`flexlib.control.loop.closed_loop`, the armature version of ``AssumedModesModel.simulate_closed_loop``),
with the joint torque limits of Tables 4.2/4.3.

Truth variants (Beyond the thesis, :data:`TRUTHS`). The truth is never a controller's design model: it has three
modes per link (the design model two). ``"nominal"``: the case's payload, known to the controller, and the nominal
stiffness and damping. The robustness grid's perturbed truths: ``"soft"`` / ``"stiff"`` (EI -10 % / +10 % and the
controller designed for the mid payload, 1 kg, whatever the case's payload is), ``"ei_-20%"`` / ``"ei_+20%"``,
``"payload_-1kg"`` / ``"payload_+1kg"`` (the true payload off the assumed one, clipped at 0 kg),
``"damping_x0.5"`` / ``"damping_x2"`` (modal damping ratios) and ``"delay_+1"`` (one extra sample between the
controller and the drives) and ``"noise_x3"`` (every IMU error three times the STIM300's). (Until 22 Dec 2026 the
nominal truth was the design model itself: the model-based controllers were judged on the model they were designed
on; and until 22 Dec 2026 every controller but the compensated cascade read ideal joint rates, and LQR, composite
and MPC an ideal link-end inclination.) Every controller reads only the virtual lab's sensors (:mod:`.sensors`):
quantised joint encoders (one motor-encoder count through the gear), rates from encoder differences and the
STIM300 IMUs.
"""
from __future__ import annotations

import dataclasses
import math
import time
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from flexlib.control.controllers import CONTROLLERS, Design
from .metrics import METRIC_NAMES, compute_metrics
from flexlib.checks import count
from flexlib.control.loop import closed_loop, stable_substeps
from flexlib.lab import encoder_resolution as encoder_resolution_of, joint_armature, three_link_arm
from flexlib.models.amm import AssumedModesModel
from .sensors import BenchmarkSensors, case_seed
from .tasks import CONFIGS, TASKS, Task, speed_limits, torque_limits

__all__ = ["TRUTHS", "Truth", "TIMING_COLUMNS", "encoder_resolution", "run_case", "run_grid", "lab_arm", "grid_case",
           "simulate_case", "distinct_configs", "case_design"]

#: result columns that are wall-clock measurements: kept in the timing copy, dropped from the tracked tables
#: (they would make ``make figures`` non-deterministic)
TIMING_COLUMNS = ("wall_s", "solve_median_ms", "solve_p99_ms", "solve_max_ms")

class Truth(NamedTuple):
    """A truth variant of the benchmark: how the simulated arm differs from what the controller knows.

    Attributes
    ----------
    ei_factor : float
        Factor on every link's EI.
    n_modes : int
        Modes per link in the truth (the design model has two).
    design_payload : float or None
        Payload the controller assumes, kg (None: the case's payload).
    payload_offset : float
        True payload minus the case's payload, kg (the true payload is clipped at 0).
    damping_factor : float
        Factor on every modal damping ratio of the truth.
    delay : int
        Extra samples of delay between the controller and the drives.
    noise_factor : float
        Factor on every IMU error (white noise and biases).
    """

    ei_factor: float = 1.0
    n_modes: int = 3
    design_payload: float | None = None
    payload_offset: float = 0.0
    damping_factor: float = 1.0
    delay: int = 0
    noise_factor: float = 1.0


#: truth variants (Beyond the thesis): the nominal truth and the perturbed ones of the robustness grid
TRUTHS = {"nominal": Truth(),
          "soft": Truth(ei_factor=0.9, design_payload=1.0), "stiff": Truth(ei_factor=1.1, design_payload=1.0),
          "ei_-20%": Truth(ei_factor=0.8), "ei_+20%": Truth(ei_factor=1.2),
          "payload_-1kg": Truth(payload_offset=-1.0), "payload_+1kg": Truth(payload_offset=1.0),
          "damping_x0.5": Truth(damping_factor=0.5), "damping_x2": Truth(damping_factor=2.0),
          "delay_+1": Truth(delay=1), "noise_x3": Truth(noise_factor=3.0)}


def encoder_resolution(arm) -> np.ndarray:
    """Link-side step of the joint encoders: one count of the motor encoder through the gear, rad (per joint).

    :func:`flexlib.lab.encoder_resolution` of the arm's gear ratios (Table 4.3) with the motor encoders of
    :func:`flexlib.lab.lab_drives` (an assumption, 20 bit). Beyond the thesis.

    Parameters
    ----------
    arm : ArmParams
        Arm (its gear ratios).

    Returns
    -------
    ndarray (n,)
        rad.
    """
    return encoder_resolution_of(arm.gear_ratio)


@lru_cache(maxsize=64)
def lab_arm(payload_kg: float, ei_factor: float = 1.0, damping_factor: float = 1.0):
    """The lab arm (Tables 4.1-4.3, C.1, C.2) with payload and scaled EI (the rotor inertia: :mod:`.plant`).

    Parameters
    ----------
    payload_kg : float
        Payload at the tip, kg (>= 0).
    ei_factor : float
        Factor on every link's flexural rigidity EI (> 0).
    damping_factor : float
        Factor on every modal damping ratio (> 0).

    Returns
    -------
    ArmParams
        Beyond the thesis.
    """
    arm = three_link_arm(payload_kg=float(payload_kg))
    return dataclasses.replace(arm, EI=tuple(float(e * ei_factor) for e in arm.EI),
                               damping_ratio=tuple(tuple(float(z * damping_factor) for z in link)
                                                   for link in arm.damping_ratio))


def _resolve(controller, task, payload_kg, config):
    if isinstance(controller, str):
        if controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {sorted(CONTROLLERS)}, got {controller!r}")
        factory = CONTROLLERS[controller]
    elif callable(controller):
        factory = controller
    else:
        raise ValueError(f"controller must be a name of CONTROLLERS or a factory, got {controller!r}")
    if isinstance(task, str):
        if task not in TASKS:
            raise ValueError(f"task must be one of {sorted(TASKS)}, got {task!r}")
        task = TASKS[task]
    elif not isinstance(task, Task):
        raise ValueError(f"task must be a name of TASKS or a Task, got {task!r}")
    if isinstance(config, str):
        if config not in CONFIGS:
            raise ValueError(f"config must be one of {sorted(CONFIGS)}, got {config!r}")
        q0 = np.asarray(CONFIGS[config], float)
    else:
        q0 = np.asarray(config, float)
        if q0.shape != (3,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"config must be a name of CONFIGS or 3 finite joint angles (rad), got {config!r}")
    p = float(payload_kg)
    if not (math.isfinite(p) and 0 <= p <= 10):
        raise ValueError(f"payload_kg must be in [0, 10] kg, got {payload_kg!r}")
    return factory, task, p, q0


def _design(ref, limits, payload_kg: float, Ts: float) -> Design:
    """What every controller of a case knows: the two-modes-per-link design model at the target, with armature."""
    arm_design = lab_arm(payload_kg)
    design_model = AssumedModesModel(arm_design, n_modes=2, q_r0=ref.q_target, armature=joint_armature(arm_design))
    return Design(arm=arm_design, model=design_model, ref=ref, Ts=Ts, limits=limits, payload_kg=payload_kg)


def case_design(task, payload_kg, config, *, truth: str = "nominal", Ts: float = 1e-3) -> Design:
    """The :class:`~flexlib.control.controllers.Design` a controller of this case is built from (Beyond the thesis).

    Parameters
    ----------
    task : str or Task
        Name in :data:`TASKS` or a Task.
    payload_kg : float
        Payload of the case, kg.
    config : str or array_like (3,)
        Name in :data:`CONFIGS` or start joint angles, rad.
    truth : str
        Truth variant (:data:`TRUTHS`; its assumed payload and true torque limits).
    Ts : float
        Control period, s.

    Returns
    -------
    Design
    """
    _, task, payload, q0 = _resolve("pd", task, payload_kg, config)
    return _case(task, payload, q0, truth, Ts)[-1]


def _case(task, payload: float, q0, truth: str, Ts: float):
    """The truth variant, the true arm, the start, the reference, the true torque limits and the design of a case."""
    if truth not in TRUTHS:
        raise ValueError(f"truth must be one of {sorted(TRUTHS)}, got {truth!r}")
    tv = TRUTHS[truth]
    arm_true = lab_arm(max(0.0, payload + tv.payload_offset), tv.ei_factor, tv.damping_factor)
    q_start = task.start(q0, arm_true.length)
    ref = task.reference(q_start, arm_true.length, Ts)   # raises ValueError outside the workspace
    limits = torque_limits(arm_true)
    design = _design(ref, limits, payload if tv.design_payload is None else tv.design_payload, Ts)
    return tv, arm_true, q_start, ref, limits, design


def simulate_case(controller, task, payload_kg, config, *, truth: str = "nominal", Ts: float = 1e-3,
                  substep_factor: int = 1):
    """Set up and run one closed loop; returns the raw run and what the metrics need (Beyond the thesis).

    Parameters
    ----------
    controller : str or callable
        Name in :data:`CONTROLLERS` or a factory ``factory(design) -> controller``.
    task : str or Task
        Name in :data:`TASKS` or a Task.
    payload_kg : float
        True payload, kg.
    config : str or array_like (3,)
        Name in :data:`CONFIGS` or start joint angles, rad.
    truth : str
        Truth variant (:data:`TRUTHS`).
    Ts : float
        Control period, s.
    substep_factor : int
        Factor (>= 1) on the RK4 sub-steps of the held sample: an integrator check (the sampled controller and
        its period are unchanged, only the plant's integration gets finer).

    Returns
    -------
    dict
        ``run`` (SimResult or None when unstable), ``ref``, ``truth_model``, ``limits``, ``stable``, ``reason``,
        ``tip`` (K, 2), ``feasibility`` (dict), ``controller`` and ``sensor`` (reset them before re-running).

    Raises
    ------
    ValueError
        Unknown names, a task outside the workspace, or a controller returning NaN / a wrong-length torque.
    """
    factory, task, payload, q0 = _resolve(controller, task, payload_kg, config)
    substep_factor = count("substep_factor", substep_factor)
    tv, arm_true, q_start, ref, limits, design = _case(task, payload, q0, truth, Ts)
    ctrl = factory(design)
    # the truth is never the design model: three modes per link (the design has two), its own payload and EI
    truth_model = AssumedModesModel(arm_true, n_modes=tv.n_modes, armature=joint_armature(arm_true),
                                    q_r0=ref.q_target)
    N, n = truth_model.N, truth_model.n_links
    y0 = np.zeros(2 * N)
    y0[:n] = q_start
    y0[n:N] = truth_model.static_equilibrium(q_start)
    if any(ref.impulse_ns):
        y0[N:] = _impulse_velocity(truth_model, y0[:N], np.asarray(ref.impulse_ns, float))
    # the virtual lab's encoders and IMUs, seeded per case (.sensors)
    sensor = BenchmarkSensors(truth_model, int(round(task.duration_s / Ts)) + 1, Ts,
                              case_seed(getattr(factory, "__name__", str(factory)), task.name, payload,
                                        tuple(np.round(q0, 9)), truth), noise_scale=tv.noise_factor)
    feas = _feasibility(design, arm_true, limits)
    ctrl.reset()
    out = {"ref": ref, "truth_model": truth_model, "limits": limits, "feasibility": feas, "controller": ctrl,
           "sensor": sensor}
    # the coupled truth's stiffest mode keeps omega h <= 2 at the start (2 modes/link: ~195 Hz, one step at 1 ms;
    # 3 modes/link: 480-590 Hz, two steps; the clamped link modes, 195 Hz at most, are not the bound)
    substeps = stable_substeps(truth_model, Ts, q=q_start) * substep_factor
    out["substeps"] = substeps
    try:
        with np.errstate(all="ignore"):
            run = closed_loop(truth_model, ctrl, task.duration_s, y0, Ts=Ts, sensor=sensor,
                              torque_limit=limits, substeps=substeps, delay=tv.delay,
                              tau0=design.rigid(q_start, np.zeros(n))[2] if tv.delay else None)
    except FloatingPointError as exc:
        out.update(run=None, stable=False, reason=str(exc), tip=None)
        return out
    tip = truth_model.tip_positions(run.q)[:, -1]
    bounded = bool(np.all(np.isfinite(tip)) and np.max(np.abs(run.q[:, n:])) < 1.0
                   and np.linalg.norm(tip[-1] - ref.tip_target) < 0.5)
    out.update(run=run, stable=bounded, reason="" if bounded else "state left the bounded region", tip=tip)
    return out


def _impulse_velocity(model, q, impulse) -> np.ndarray:
    """Generalised velocity jump of a tip impulse: q̇ = M⁻¹ Jᵀ p (J = ∂r_tip/∂q by central differences)."""
    N = model.N
    J = np.empty((2, N))
    for k in range(N):
        e = np.zeros(N)
        e[k] = 1e-7
        J[:, k] = (model.tip_positions(q + e)[-1] - model.tip_positions(q - e)[-1]) / 2e-7
    return np.linalg.solve(model.mass_matrix(q), J.T @ impulse)


def _feasibility(design: Design, arm, limits) -> dict:
    """Can the motors and gearboxes follow the reference? Rigid inverse dynamics and joint speeds along it."""
    ref = design.ref
    idx = np.arange(0, ref.t.size, 20)
    M, c, g = design.rigid_many(ref.q[idx], ref.qd[idx])
    tau = np.array([M[j] @ ref.qdd[k] + c[j] + g[j] for j, k in enumerate(idx)])
    vmax = speed_limits(arm)
    return {"required_torque_ratio": float(np.max(np.abs(tau) / limits)),
            "required_speed_ratio": float(np.max(np.abs(ref.qd) / vmax)),
            "feasible": bool(np.max(np.abs(tau) / limits) <= 1.0 and np.max(np.abs(ref.qd) / vmax) <= 1.0)}


def run_case(controller, task, payload_kg, config, *, truth: str = "nominal", Ts: float = 1e-3) -> dict:
    """Metrics of one benchmark case (Beyond the thesis: the benchmark tests Paper A's conclusion asks for).

    Parameters
    ----------
    controller : str or callable
        Name in :data:`CONTROLLERS` (or a factory ``factory(design)``).
    task : str or Task
        Name in :data:`TASKS` (or a Task).
    payload_kg : float
        Payload, kg (0, 1, 2 in the grid).
    config : str or array_like (3,)
        Name in :data:`CONFIGS` (or start joint angles, rad).
    truth : str
        Truth variant: ``"nominal"``, ``"soft"``, ``"stiff"`` (:data:`TRUTHS`).
    Ts : float
        Control period, s.

    Returns
    -------
    dict
        The metrics of :mod:`flexlib.benchmark.metrics` (NaN when unstable), ``stable``, ``required_torque_ratio``,
        ``required_speed_ratio``, ``feasible`` (can the motors/gearboxes follow the reference), ``wall_s``, and
        for a controller that optimises online (``solve_times_s``, e.g. ``"mpc"``) the median, 99th percentile and
        maximum of its per-sample computation time ``solve_median_ms``, ``solve_p99_ms``, ``solve_max_ms`` (NaN
        for the others, and for a run that diverged).

    Raises
    ------
    ValueError
        Unknown names, a task outside the workspace (before simulating), a controller returning NaN or a
        wrong-length torque.
    """
    t0 = time.perf_counter()
    sim = simulate_case(controller, task, payload_kg, config, truth=truth, Ts=Ts)
    if sim["run"] is None or not sim["stable"]:
        res = {k: float("nan") for k in METRIC_NAMES}
    else:
        run = sim["run"]
        n = sim["truth_model"].n_links
        N = sim["truth_model"].N
        res = compute_metrics(run.t, sim["tip"], sim["ref"], run.info["tau"], run.qd[:, :n], sim["limits"])
        _ = N
    res["stable"] = bool(sim["stable"])
    res.update(sim["feasibility"])
    st = np.asarray(getattr(sim["controller"], "solve_times_s", ()), dtype=float) * 1e3
    ok = st.size > 0 and sim["run"] is not None
    for key, fn in (("solve_median_ms", np.median), ("solve_p99_ms", lambda a: np.percentile(a, 99)),
                    ("solve_max_ms", np.max)):
        res[key] = float(fn(st)) if ok else float("nan")
    res["wall_s"] = time.perf_counter() - t0
    return res


def distinct_configs(task: str, configs) -> list:
    """The configurations of ``configs`` that give ``task`` distinct starts (the first of each), in order.

    The circle starts on its path whatever the configuration (only the elbow sign of ``q0[1]`` selects the
    branch), so four configurations of one elbow give one run (until 22 Dec 2026 the grid ran it four times).
    Beyond the thesis.

    Parameters
    ----------
    task : str
        Name in :data:`TASKS`.
    configs : sequence of str
        Names in :data:`CONFIGS`.

    Returns
    -------
    list of str
    """
    tk = TASKS[task]
    seen, out = [], []
    for g in configs:
        start = np.round(tk.start(np.asarray(CONFIGS[g], float), lab_arm(0.0).length), 12)
        if not any(np.array_equal(start, s) for s in seen):
            seen.append(start)
            out.append(g)
    return out


def grid_case(controller: str, task: str, payload_kg: float, config: str, truth: str = "nominal") -> dict:
    """One grid case for :func:`flexlib.sweep.run_sweep` (top-level, picklable): :func:`run_case`.

    Parameters
    ----------
    controller, task : str
        Names in :data:`CONTROLLERS`, :data:`TASKS`.
    payload_kg : float
        Payload, kg.
    config : str
        Name in :data:`CONFIGS`.
    truth : str
        Truth variant.

    Returns
    -------
    dict
        Metrics (Beyond the thesis).
    """
    return run_case(controller, task, payload_kg, config, truth=truth)


def run_grid(controllers, tasks, payloads, configs, scheduler=None, *, truth="nominal", n_workers=None,
             name: str = "benchmark", progress: bool = True, cache_dir=None):
    """The benchmark grid controllers × tasks × payloads × configurations on Dask (Beyond the thesis).

    Parameters
    ----------
    controllers, tasks : sequence of str
        Names in :data:`CONTROLLERS`, :data:`TASKS`.
    payloads : sequence of float
        Payloads, kg.
    configs : sequence of str
        Names in :data:`CONFIGS`.
    scheduler : None, str or distributed.Client
        ``None``: a local cluster (or ``$FLEXLIB_DASK_SCHEDULER``); an address; ``"synchronous"``.
    truth : str or sequence of str
        Truth variant(s) (:data:`TRUTHS`).
    n_workers : int or None
        Workers of the local cluster.
    name : str
        Sweep name (cache folder).
    progress : bool
        Progress bar.
    cache_dir : path or None
        Cache root (default ``build/cache/sweeps``).

    Returns
    -------
    pandas.DataFrame
        One row per case: controller, task, payload_kg, config, truth, the metrics, ``ok``, ``error``. A task
        whose start does not depend on the configuration (the circle starts on its path; only the elbow sign of
        the configuration matters) runs once per distinct start (:func:`distinct_configs`), not once per
        configuration.
    """
    from flexlib.workbook.sweep import run_sweep

    truths = [truth] if isinstance(truth, str) else list(truth)
    for label, names, valid in (("controllers", controllers, CONTROLLERS), ("tasks", tasks, TASKS),
                                ("configs", configs, CONFIGS), ("truth", truths, TRUTHS)):
        bad = [x for x in names if x not in valid]
        if bad or not len(names):
            raise ValueError(f"{label} must be a non-empty list of names from {sorted(valid)}, got {list(names)}")
    cases = [{"controller": c, "task": t, "payload_kg": float(p), "config": g, "truth": tr}
             for tr in truths for t in tasks for g in distinct_configs(t, configs) for p in payloads
             for c in controllers]
    return run_sweep(grid_case, cases, scheduler=scheduler, n_workers=n_workers, name=name, progress=progress,
                     cache_dir=cache_dir)
