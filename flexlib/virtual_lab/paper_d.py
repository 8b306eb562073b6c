"""Virtual lab for Paper D: flexible truth arm + drives + cascade control + STIM300 IMUs + AT960 tracker.

Truth model (higher fidelity than the estimator's rigid-link assumption)
------------------------------------------------------------------------
* The lab arm of Paper C (``fl.lab.three_link_arm(payload_kg)``, 2 kg payload assumed: the thesis does not state
  the payload of the Paper D experiments) as an assumed-modes model with **three modes per link**
  (``fl.amm.AssumedModesModel(arm, n_modes=3)``, modes frozen at the start configuration), integrated by the
  compiled RK4 kernel, torques held over each 1 ms PLC period.
* Drives and controller: :class:`flexlib.control.CascadeController` (Fig. D.3) at the PLC rate, current loops
  sub-stepped at 8 kHz inside it. The reflected rotor inertias ``N^2 J_m`` (J_m assumed in
  :func:`flexlib.lab.lab_drives`) act on the *joint coordinates*, ``M + diag(J_a, 0)`` in (C.61): the rotor spins
  at ``N q̇_i`` relative to link i-1, so its kinetic energy is ``J_m N^2 q̇_i^2 / 2`` to within the slow
  ``J_m`` share of the previous link's rotation. The plant is :func:`flexlib.control.loop.closed_loop` (compiled
  RK4, 2 sub-steps per 1 ms period: the highest mode, 531 Hz, needs ω h < 2.8). Lumping the rotors into the hubs
  instead (the earlier model) put 3.2 / 0.70 / 0.06 kg m^2 on the previous link's tip slope and the cascade went
  into a saturated limit cycle.
* IMU truth: specific force and angular rate of the sensor body attached at ``x = ℓ_i + r_x`` of link i with the
  perpendicular offset ``r_y`` (offsets ``r_{i,ia}`` of Sec. D.4), from the *flexible* kinematics (C.3)-(C.9)
  differentiated twice in closed form (complex-number planar kinematics; :func:`sensor_kinematics`), with the
  true q̈ from the model's dynamics. This is independent of the rigid recursion (D.7)-(D.11) the estimator uses.
* IMU errors (STIM300 datasheet, :func:`flexlib.lab.stim300`): white noise from the angular / velocity random walk,
  bias instability as a first-order Gauss-Markov process (correlation 100 s), accelerometer turn-on bias.
* AT960 tracker at 1 kHz on the reflector offset ``r_{3,3L}``; noise (15 um + 6 um/m) / 2 per axis (1 sigma).
* Motor encoders: 20 bit per motor revolution (assumption), velocity by encoder differences.

Datasets
--------
``D_inclination_sim`` (rigid links, Figs. D.8-D.19), ``D_static_compensation`` (closed loop with and without
compensation, Figs. D.20-D.25), ``D_joint3_move`` (Figs. D.26-D.30). See each ``metadata.json``.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import lab
from flexlib.control import trajectory
from flexlib.models import kinematics
from flexlib.control.cascade import CascadeController, DeflectionCompensator, design_cascade, encoder_quantise
from flexlib.control.loop import closed_loop
from flexlib.models.amm import AssumedModesModel
from flexlib.workbook.datasets import write_csv, write_json

from .paper_d_sensors import SensorSuite, sensor_kinematics  # noqa: F401  -- part of this module's API

__all__ = ["sensor_kinematics", "SensorSuite", "ClosedLoopRun", "run_closed_loop",
           "truth_model", "quintic_reference", "overcompensation_grid", "reflector_rigid", "make_inclination_sim", "static_compensation", "generate"]

GENERATOR = "flexlib.virtual_lab.paper_d"
Q0_DEG = (90.0, -90.0, -45.0)
QF_DEG = (80.0, -45.0, -90.0)
J3_Q0_DEG = (90.0, -90.0, -90.0)   # joints 1, 2 held at the D.20 start (assumption; the thesis does not say)
J3_QF_DEG = (90.0, -90.0, 0.0)

def truth_model(payload_kg: float = 2.0, q_r0_deg=Q0_DEG, n_modes: int = 3):
    """The truth arm: assumed-modes model with ``n_modes`` modes per link, modes frozen at ``q_r0_deg``.

    Paper C's lab arm (Tables C.1-C.3) with the drives' reflected rotor inertias ``N^2 J_m`` on the joint
    coordinates (``armature=`` :func:`flexlib.lab.joint_armature`, on the diagonal of M in (C.61)), not on the hubs,
    which turn with the previous link's tip slope.

    Parameters
    ----------
    payload_kg : float
        Payload mass (kg, >= 0; 2 kg assumed for Paper D).
    q_r0_deg : sequence of 3 float
        Configuration at which the clamped-mass modes are computed, deg.
    n_modes : int
        Modes per link (>= 3 for the Paper D truth).

    Returns
    -------
    AssumedModesModel
    """
    arm = lab.three_link_arm(payload_kg)
    return AssumedModesModel(arm, n_modes=n_modes, q_r0=np.deg2rad(q_r0_deg), armature=lab.joint_armature(arm))


@dataclass
class ClosedLoopRun:
    """Record of a closed-loop run at the PLC rate (one row per sample). Beyond the thesis.

    Attributes
    ----------
    t : ndarray (K,)
        Sample times, s.
    y : ndarray (K, 2N)
        Truth states.
    qdd : ndarray (K, N)
        Truth accelerations.
    tau : ndarray (K, n)
        Joint torques held from each sample, N m.
    q_enc : ndarray (K, n)
        Encoder readings, rad.
    imu_accel, imu_gyro : ndarray (K, n, 3)
        IMU readings (frames of (D.11)), m/s^2 and rad/s.
    tracker, reflector : ndarray (K, 2)
        Tracker reading and true reflector position, m.
    imu_true_f : ndarray (K, n, 2)
        True specific force [along, across], m/s^2.
    q_cmd, dq_hat : ndarray (K, n)
        Commanded position and deflection estimate of the controller, rad.
    wall_s : float
        Wall-clock seconds of the sampled loop (benchmarks only; never written to data).
    """

    t: np.ndarray
    y: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    q_enc: np.ndarray
    imu_accel: np.ndarray
    imu_gyro: np.ndarray
    tracker: np.ndarray
    reflector: np.ndarray
    imu_true_f: np.ndarray
    q_cmd: np.ndarray
    dq_hat: np.ndarray
    wall_s: float = float("nan")


def run_closed_loop(model, controller, t_end: float, y0, *, Ts: float = 1e-3, substeps: int = 2, sensors=None,
                    tau0=None) -> ClosedLoopRun:
    """Truth arm + sensors + controller at the PLC rate on the benchmark plant (armature on the joints).

    The plant is :func:`flexlib.control.loop.closed_loop`: the assumed-modes model (C.61) with
    ``M + diag(J_a, 0)``, ``J_a = N^2 J_m`` (the model's ``armature``, :func:`flexlib.lab.joint_armature`; rotor inertias assumed in
    :func:`flexlib.lab.lab_drives`), compiled RK4, torque held over each period and clipped nowhere (the cascade
    limits its currents itself). Its ``measure`` step is the sensor suite: encoders, IMUs, tracker from the truth
    kinematics, with the acceleration taken as the mean over the last period, ``(q̇_k - q̇_{k-1}) / Ts`` (exact for
    the integrated state; zero at the first sample, which starts at rest; it lags the instantaneous q̈ by half a
    period, like the sensor's own averaging); the encoder velocity is the difference of two readings. Beyond the
    thesis.

    Parameters
    ----------
    model : AssumedModesModel
        Truth model (numba backend), e.g. :func:`truth_model`.
    controller : callable
        ``controller(t, measurement) -> tau`` (n,), e.g. :class:`flexlib.control.CascadeController`.
    t_end : float
        Duration, s (whole number of periods).
    y0 : array_like (2N,)
        Initial state.
    Ts : float
        PLC period, s.
    substeps : int
        RK4 steps per period.
    sensors : SensorSuite, optional
        Default: noisy sensors with seed 0.
    tau0 : array_like (n,), optional
        Unused (kept for callers of the earlier runner; the first sample starts at rest).

    Returns
    -------
    ClosedLoopRun
    """
    K = int(round(t_end / Ts)) + 1
    n, N = model.n_links, model.N
    if sensors is None:
        sensors = SensorSuite(model, K, Ts, seed=0)
    if sensors.n_samples < K:
        raise ValueError(f"sensors.n_samples ({sensors.n_samples}) must cover the {K} samples of the run")
    sensors.reset()
    compiled = getattr(controller, "compiled_ready", False)
    rec_q = np.full((K, n), np.nan)
    rec_dq = np.zeros((K, n))
    ctrl = controller
    if not compiled:                     # a Python controller: keep what it reports in ``last``
        def ctrl(t, meas):
            tau = np.asarray(controller(t, meas), float)
            last = getattr(controller, "last", {})
            k = int(round(t / Ts))
            rec_q[k] = last.get("q_cmd", np.full(n, np.nan))
            rec_dq[k] = last.get("dq_hat", np.zeros(n))
            return tau
        ctrl.__qualname__ = getattr(controller, "__qualname__", None) or type(controller).__name__
    res = closed_loop(model, ctrl, t_end, y0, Ts=Ts, sensor=sensors, substeps=substeps)
    meas, slog = res.info["meas"], res.info["sensor_log"]
    if compiled:
        clog = res.info["controller_log"]
        rec_q, rec_dq = clog[:, :n], clog[:, n:2 * n]
    y = np.hstack([res.q, res.qd])
    return ClosedLoopRun(t=res.t, y=y, qdd=slog[:, :N], tau=res.info["tau"], q_enc=meas[:, :n],
                         imu_accel=meas[:, 2 * n:5 * n].reshape(K, n, 3), imu_gyro=meas[:, 5 * n:8 * n].reshape(K, n, 3),
                         tracker=meas[:, 8 * n:8 * n + 2], reflector=slog[:, N:N + 2],
                         imu_true_f=slog[:, N + 2:].reshape(K, n, 2), q_cmd=rec_q, dq_hat=rec_dq, wall_s=res.wall_s)


def quintic_reference(q0_deg, qf_deg, t_f: float, t_start: float = 0.0, *, t_end=None, Ts=None):
    """Reference ``r(t) -> (q_d, qd_d, qdd_d)`` of the rest-to-rest quintic, Eq. (D.3), starting at ``t_start``.

    Parameters
    ----------
    q0_deg, qf_deg : sequence of float
        Start and end joint angles, deg.
    t_f : float
        Duration of the move, s.
    t_start : float
        Start time of the move, s (the reference holds q0 before).
    t_end, Ts : float, optional
        If both are given the reference is tabulated on ``k Ts`` (k = 0 .. t_end / Ts) and looked up there
        (times off the grid are evaluated directly): one vectorised evaluation instead of one per PLC sample.

    Returns
    -------
    callable
    """
    q0, qf = np.deg2rad(q0_deg), np.deg2rad(qf_deg)
    table = None
    if t_end is not None and Ts is not None:
        tg = np.arange(int(round(t_end / Ts)) + 1) * Ts
        table = trajectory.quintic(q0, qf, t_f, tg - t_start)

    def ref(t):
        if table is not None:
            k = int(round(t / Ts))
            if 0 <= k < table[0].shape[0] and abs(k * Ts - t) < 1e-9:
                return table[0][k], table[1][k], table[2][k]
        q, qd, qdd = trajectory.quintic(q0, qf, t_f, np.array([t - t_start]))
        return q[0], qd[0], qdd[0]

    return ref


# --------------------------------------------------------------------------------------------- datasets
def make_inclination_sim(seed: int, Ts: float = 1e-3):
    """Rigid-link move of Figs. D.8-D.19: the IMU readings from the truth kinematics with zero deflection.

    Parameters
    ----------
    seed : int
        Noise seed.
    Ts : float
        Sample period, s.

    Returns
    -------
    dict of column name -> array (CSV columns with units in the names)
    """
    model = truth_model(2.0)
    n, nf = model.n_links, model.n_modes
    t = np.arange(int(round(1.0 / Ts)) + 1) * Ts
    q, qd, qdd = trajectory.quintic(np.deg2rad(Q0_DEG), np.deg2rad(QF_DEG), 1.0, t)
    Z = np.zeros((t.size, n * nf))
    sens = SensorSuite(model, t.size, Ts, seed)
    F, G, _, _ = sens.kinematics(np.hstack([q, Z]), np.hstack([qd, Z]), np.hstack([qdd, Z]))
    F0, _, _, _ = SensorSuite(model, 1, Ts, seed, noise=False).kinematics(
        np.hstack([q, Z]), np.hstack([qd, Z]), np.hstack([qdd, Z]))
    cols = {"t_s": t}
    for i in range(n):
        cols[f"q{i + 1}_rad"], cols[f"qd{i + 1}_rad_s"], cols[f"qdd{i + 1}_rad_s2"] = q[:, i], qd[:, i], qdd[:, i]
    # zero-gravity readings of the same motion (the joint-induced part, Figs. D.14-D.16), truth kinematics
    model0 = truth_model(2.0)
    model0.gravity_vector = np.zeros(2)
    Fz, _, _, _ = SensorSuite(model0, 1, Ts, seed, noise=False).kinematics(
        np.hstack([q, Z]), np.hstack([qd, Z]), np.hstack([qdd, Z]))
    for i in range(n):
        acc = np.zeros((t.size, 3))
        acc[:, 1], acc[:, 2] = F[:, i, 0], F[:, i, 1]
        acc += sens.acc_white[:, i] + sens.acc_bias[:, i]
        for a, ax in enumerate("xyz"):
            cols[f"imu{i + 1}_a{ax}_m_s2"] = acc[:, a]
        cols[f"imu{i + 1}_gx_rad_s"] = G[:, i] + sens.gyr_white[:, i, 0] + sens.gyr_bias[:, i, 0]
        cols[f"imu{i + 1}_true_ay_m_s2"], cols[f"imu{i + 1}_true_az_m_s2"] = F0[:, i, 0], F0[:, i, 1]
        cols[f"imu{i + 1}_true0g_ay_m_s2"], cols[f"imu{i + 1}_true0g_az_m_s2"] = Fz[:, i, 0], Fz[:, i, 1]
    return cols


def _closed_loop_case(*, q0_deg, qf_deg, t_f, t_pre, t_post, compensate, seed, Ts=1e-3, payload_kg=2.0,
                      tau=0.5, cutoff_hz=0.1, noise=True):
    """One closed-loop run (pre-hold, move, post-hold); returns the model, the run, the reference."""
    model = truth_model(payload_kg, q_r0_deg=q0_deg)
    arm = lab.three_link_arm(payload_kg)          # the controller's arm: rotors come from the drive data
    q_eq = np.concatenate([np.deg2rad(q0_deg), model.static_equilibrium(np.deg2rad(q0_deg))])
    tau_hold = model.gravity(q_eq)[: model.n_links]
    y0 = np.concatenate([q_eq, np.zeros(model.N)])
    t_end = t_pre + t_f + t_post
    ref = quintic_reference(q0_deg, qf_deg, t_f, t_start=t_pre, t_end=t_end, Ts=Ts)
    comp = None
    if compensate:
        comp = DeflectionCompensator(arm.length, lab.IMU_OFFSETS_M, Ts=Ts, tau=tau, cutoff_hz=cutoff_hz)
        comp.precompute(ref, t_end)
    gains = _gains(arm, Ts)
    ctrl = CascadeController(arm, ref, gains=gains, Ts=Ts, compensation=comp, tau_hold=tau_hold,
                             quantise=False, t_end=t_end)      # the SensorSuite's encoders quantise already
    sens = SensorSuite(model, int(round(t_end / Ts)) + 1, Ts, seed, noise=noise)
    run = run_closed_loop(model, ctrl, t_end, y0, Ts=Ts, sensors=sens, tau0=tau_hold)
    return model, run, ref, sens


_GAINS: dict = {}
CL_T_PRE, CL_T_F, CL_T_POST, CL_DECIM = 0.5, 5.0, 4.5, 10


def _gains(arm, Ts):
    key = (arm, Ts)
    if key not in _GAINS:
        _GAINS[key] = design_cascade(arm, Ts=Ts)
    return _GAINS[key]


def _truth_columns(model, run, sens, ref, decim):
    n = model.n_links
    idx = np.arange(0, run.t.size, decim)
    cols = {"t_s": run.t[idx]}
    R = np.array([ref(t)[0] for t in run.t[idx]])
    wq = run.y[idx, : model.N]
    for i in range(n):
        cols[f"q{i + 1}_ref_rad"] = R[:, i]
        cols[f"q{i + 1}_enc_rad"] = run.q_enc[idx, i]
        cols[f"q{i + 1}_cmd_rad"] = run.q_cmd[idx, i]
        cols[f"dq{i + 1}_hat_rad"] = run.dq_hat[idx, i]
        cols[f"tau{i + 1}_Nm"] = run.tau[idx, i]
    cols["tracker_x_m"], cols["tracker_y_m"] = run.tracker[idx, 0], run.tracker[idx, 1]
    cols["reflector_true_x_m"], cols["reflector_true_y_m"] = run.reflector[idx, 0], run.reflector[idx, 1]
    s_a, s_e, w_e = _truth_slopes(model, sens, wq)
    for i in range(n):
        cols[f"q{i + 1}_true_rad"] = wq[:, i]
        cols[f"slope{i + 1}_imu_true_rad"], cols[f"slope{i + 1}_tip_true_rad"] = s_a[:, i], s_e[:, i]
        cols[f"w{i + 1}_tip_true_m"] = w_e[:, i]
    # reflector from rigid forward kinematics at the reference joint angles (what D.22-D.25 compare against)
    x_ref, y_ref = reflector_rigid(model.arm.length, R)
    cols["reflector_ref_x_m"], cols["reflector_ref_y_m"] = x_ref, y_ref
    return cols, wq, idx


def reflector_rigid(lengths, q):
    """Reflector position of the rigid arm (DH of Table D.1, offset r_{3,3L} of Sec. D.4), shape (K,) twice.

    Parameters
    ----------
    lengths : sequence of float (3,)
        Link lengths, m.
    q : array_like (K, 3)
        Joint angles, rad.

    Returns
    -------
    (x, y) : ndarrays (K,), m
    """
    q = np.atleast_2d(np.asarray(q, float))
    tip = kinematics.rigid_forward(q, lengths)                  # Eq. (E.1): the one rigid forward kinematics
    th = np.sum(q, axis=1)                                      # absolute angle of the last link
    ox, oy = lab.REFLECTOR_OFFSET_M[:2]                       # in-plane components (Sec. D.4)
    return tip[:, 0] + np.cos(th) * ox - np.sin(th) * oy, tip[:, 1] + np.sin(th) * ox + np.cos(th) * oy


def _truth_slopes(model, sens, q):
    """True slopes w'_i at the IMU points, tip slopes w'_ie and tip deflections w_ie (K, n) each."""
    n, nf = model.n_links, model.n_modes
    qf = q[:, n:].reshape(-1, n, nf)
    return (np.einsum("kij,ij->ki", qf, sens.dphi_a), np.einsum("kij,ij->ki", qf, sens.dphi_e),
            np.einsum("kij,ij->ki", qf, sens.phi_e))


def static_compensation(model, q_d, *, iters: int = 30, tol: float = 1e-12):
    """Static end state of the compensation loop on the truth arm: ``q = q_d - Δq(q)`` at equilibrium (Sec. D.3.3).

    At rest the IMU inclination is the absolute angle of the deflected link at the sensor, so (D.4) returns the
    slope of each link at its IMU, ``w'_i(x_a)``, relative to the previous IMU's slope. The compensation of
    Fig. D.3 settles where the joint angles equal the reference minus that estimate; the fixed point is found by
    iteration (each step a static equilibrium of the flexible arm). Beyond the thesis (the steady state that
    Figs. D.22-D.25 approach).

    Parameters
    ----------
    model : AssumedModesModel
        Truth model.
    q_d : array_like (n,)
        Reference joint angles, rad.
    iters : int
        Maximum fixed-point iterations.
    tol : float
        Convergence on the joint angles, rad.

    Returns
    -------
    dict
        ``q_r`` compensated joint angles, ``dq`` the estimate Δq (rad), ``q_f`` modal coordinates, and the
        uncompensated ``q_f0``.
    """
    n = model.n_links
    q_d = np.asarray(q_d, float)
    sens = SensorSuite(model, 1, 1e-3, 0, noise=False)
    qf0 = model.static_equilibrium(q_d)

    def estimate(qr, qf):
        s = np.einsum("ij,ij->i", qf.reshape(n, -1), sens.dphi_a)
        e = np.einsum("ij,ij->i", qf.reshape(n, -1), sens.dphi_e)
        theta = np.cumsum(qr) + np.concatenate([[0.0], np.cumsum(e)[:-1]]) + s     # inclination at each IMU
        return theta - (qr + np.concatenate([[0.0], theta[:-1]]))                   # (D.4)

    qr, qf = q_d.copy(), qf0
    for _ in range(iters):
        dq = estimate(qr, qf)
        new = q_d - dq
        if np.max(np.abs(new - qr)) < tol:
            qr = new
            break
        qr = new
        qf = model.static_equilibrium(qr)
    return {"q_r": qr, "dq": estimate(qr, qf), "q_f": qf, "q_f0": qf0}


OVERCOMP_PAYLOADS_KG = (0.0, 2.0, 4.0)
OVERCOMP_CONFIGS_DEG = ((90.0, -90.0, -45.0), (80.0, -45.0, -90.0), (60.0, -30.0, 30.0), (120.0, -60.0, -60.0))


def overcompensation_grid(payloads_kg=OVERCOMP_PAYLOADS_KG, configs_deg=OVERCOMP_CONFIGS_DEG) -> list[dict]:
    """Static reflector error without and with compensation over configurations and payloads (Sec. D.3.3).

    For each payload and configuration: the truth arm's static equilibrium at q_d (uncompensated) and the fixed
    point of the compensation loop (:func:`static_compensation`), the true reflector minus the rigid forward
    kinematics at q_d, the compensation Δq (D.4) and the tip-slope to chord-angle ratio w'_ie / (w_ie / ℓ_i)
    that makes the compensation overshoot. Beyond the thesis (the thesis shows one configuration).

    Parameters
    ----------
    payloads_kg : sequence of float
        Payload masses, kg.
    configs_deg : sequence of 3-sequences
        Joint configurations q_d, deg.

    Returns
    -------
    list of dict
        One row per (payload, configuration): ``payload_kg``, ``q_deg``, ``err_uncomp_m`` and ``err_comp_m``
        (x, y), ``dq_rad`` (n,), ``slope_ratio`` (n,).
    """
    rows = []
    for p in payloads_kg:
        for q in configs_deg:
            m = truth_model(float(p), q_r0_deg=q)
            qd = np.deg2rad(q)
            r = static_compensation(m, qd)
            s = SensorSuite(m, 1, 1e-3, 0, noise=False)
            xr, yr = reflector_rigid(m.arm.length, qd[None])
            errs = []
            for qr, qf in ((qd, r["q_f0"]), (r["q_r"], r["q_f"])):
                y = np.concatenate([qr, qf])
                Z = np.zeros(m.N)
                PL = s.kinematics(y[None], Z[None], Z[None])[3][0]
                errs.append([float(PL[0] - xr[0]), float(PL[1] - yr[0])])
            _, se, we = _truth_slopes(m, s, np.concatenate([r["q_r"], r["q_f"]])[None])
            rows.append({"payload_kg": float(p), "q_deg": [float(x) for x in q], "err_uncomp_m": errs[0],
                         "err_comp_m": errs[1], "dq_rad": [float(x) for x in r["dq"]],
                         "slope_ratio": [float(x) for x in se[0] / (we[0] / np.asarray(m.arm.length))]})
    return rows


def generate(data_root: Path, seed: int) -> list[str]:
    """Write the three Paper D datasets under ``data_root`` (seeded, bit-for-bit repeatable).

    Parameters
    ----------
    data_root : Path
        The data folder.
    seed : int
        Base seed.

    Returns
    -------
    list of str
        The dataset names written.
    """
    data_root = Path(data_root)
    written = []
    common = {"generator": GENERATOR, "seed": seed, "licence": "CC BY 4.0 (synthetic, this workbook)",
              "synthetic": True, "imu": lab.stim300().__dict__, "tracker": lab.at960().__dict__,
              "drives": lab.lab_drives().__dict__, "imu_offsets_m": lab.IMU_OFFSETS_M,
              "reflector_offset_m": lab.REFLECTOR_OFFSET_M}
    # ---- D_inclination_sim
    d = data_root / "D_inclination_sim"
    d.mkdir(parents=True, exist_ok=True)
    write_csv(d / "readings.csv", make_inclination_sim(seed))
    write_json(d / "metadata.json", {**common, "description": (
        "Rigid-link move q0=[90,-90,-45] deg -> qf=[80,-45,-90] deg in 1 s (quintic D.3), IMU readings at 1 kHz "
        "from the truth kinematics with zero deflection (complex planar kinematics, not the recursion D.7-D.11): "
        "noisy accelerometer (3 axes, D.11 frame) and gyro x per IMU, plus the noise-free readings with gravity "
        "and with zero gravity."), "tuned_to": "Figs. D.8-D.19 (motion of Sec. D.4); nothing fitted",
        "figures": "D.8-D.19"})
    write_json(d / "truth.json", {"q0_deg": Q0_DEG, "qf_deg": QF_DEG, "t_f_s": 1.0, "rigid": True})
    written.append(d.name)
    # ---- D_static_compensation: the closed-loop 5 s move (Figs. D.20-D.25) and the static end states
    d = data_root / "D_static_compensation"
    d.mkdir(parents=True, exist_ok=True)
    truth = {"payload_kg": 2.0, "n_modes": 3, "q0_deg": Q0_DEG, "qf_deg": QF_DEG, "states": {}}
    Ts, K = 1e-3, 2001
    for tag, qdeg in (("q0", Q0_DEG), ("qf", QF_DEG)):
        model = truth_model(2.0, q_r0_deg=qdeg)
        sens = SensorSuite(model, K, Ts, seed + (1 if tag == "qf" else 0))
        qd_ = np.deg2rad(qdeg)
        res = static_compensation(model, qd_)
        st = {}
        for case, qr, qf in (("uncompensated", qd_, res["q_f0"]), ("compensated", res["q_r"], res["q_f"])):
            q = np.concatenate([qr, qf])
            Z = np.zeros(model.N)
            F, G, P, PL = sens.kinematics(q[None], Z[None], Z[None])
            s_a, s_e, w_e = _truth_slopes(model, sens, q[None])
            st[case] = {"q_r_rad": qr, "reflector_m": PL[0], "slope_imu_rad": s_a[0], "slope_tip_rad": s_e[0],
                        "w_tip_m": w_e[0]}
            if case == "uncompensated":
                imu = {"t_s": np.arange(K) * Ts}
                enc = encoder_quantise(qr, model.arm.gear_ratio, lab.lab_drives().encoder_bits)
                for i in range(model.n_links):
                    imu[f"q{i + 1}_enc_rad"] = np.full(K, enc[i])
                    acc = np.zeros((K, 3))
                    acc[:, 1], acc[:, 2] = F[0, i, 0], F[0, i, 1]
                    acc += sens.acc_white[:, i] + sens.acc_bias[:, i]
                    for a_, ax in enumerate("xyz"):
                        imu[f"imu{i + 1}_a{ax}_m_s2"] = acc[:, a_]
                    imu[f"imu{i + 1}_gx_rad_s"] = G[0, i] + sens.gyr_white[:, i, 0] + sens.gyr_bias[:, i, 0]
                write_csv(d / f"rest_{tag}_imu_1khz.csv", imu, fmt="%.8g")
        xr, yr = reflector_rigid(model.arm.length, qd_[None])
        st["reflector_reference_m"] = (float(xr[0]), float(yr[0]))
        st["dq_estimate_rad"] = res["dq"]
        truth["states"][tag] = st
    cl = {"t_pre_s": CL_T_PRE, "t_f_s": CL_T_F, "t_post_s": CL_T_POST, "Ts_s": 1e-3, "decimation": CL_DECIM,
          "substeps": 2, "tau_s": 0.5, "cutoff_hz": 0.1,
          "armature_kg_m2": [float(j) for j in lab.joint_armature(lab.three_link_arm(2.0))]}
    for j, case in enumerate(("uncompensated", "compensated")):
        model, run, ref, sens = _closed_loop_case(q0_deg=Q0_DEG, qf_deg=QF_DEG, t_f=CL_T_F, t_pre=CL_T_PRE,
                                                  t_post=CL_T_POST, compensate=case == "compensated",
                                                  seed=seed + 10 + j)
        cols, _, _ = _truth_columns(model, run, sens, ref, CL_DECIM)
        write_csv(d / f"closed_loop_{case}_100hz.csv", cols, fmt="%.9g")
        R = np.array([ref(t)[0] for t in run.t])
        xr, yr = reflector_rigid(model.arm.length, R)
        e = np.hypot(run.reflector[:, 0] - xr, run.reflector[:, 1] - yr)
        cl[case] = {"reflector_error_end_m": float(e[-1]), "reflector_error_max_m": float(e.max()),
                    "joint_error_max_rad": np.abs(run.y[:, :3] - R).max(axis=0).tolist(),
                    "tau_max_Nm": np.abs(run.tau).max(axis=0).tolist()}
    truth["closed_loop"] = cl
    truth["overcompensation_grid"] = overcompensation_grid()
    write_json(d / "metadata.json", {**common, "description": (
        "Closed-loop 5 s move q0=[90,-90,-45] -> qf=[80,-45,-90] deg (quintic D.3, after a 0.5 s hold, then a "
        "4.5 s hold) on the flexible truth arm (3 modes/link, 2 kg payload, reflected rotor inertias N^2 J_m on "
        "the joint coordinates as armature; J_m ASSUMED in flexlib.lab.lab_drives) with the cascade of Fig. D.3 "
        "at 1 kHz (flexlib.control.design_cascade), STIM300-class IMUs, AT960-class tracker and 20-bit motor "
        "encoders, without and with static deflection compensation (tau = 0.5 s, low-pass 0.1 Hz): "
        "closed_loop_{uncompensated,compensated}_100hz.csv, simulated at 1 kHz and stored DECIMATED to 100 Hz "
        "(every 10th sample; reference, encoder, commanded and true joint angles, deflection estimate, torques, "
        "tracker reading and true reflector, rigid-FK reflector at the reference, true slopes and tip deflections). "
        "Plus the "
        "static end states of the static deflection compensation on the flexible truth arm (3 modes/link, 2 kg "
        "payload) at q0=[90,-90,-45] and qf=[80,-45,-90] deg: 2 s of noisy IMU and "
        "encoder readings at rest (1 kHz) in the uncompensated equilibrium (rest_*_imu_1khz.csv), and in truth.json "
        "the true reflector, slopes and tip deflections without and with compensation (fixed point q = q_d - dq "
        "of Fig. D.3 with dq from (D.4) on the true inclinations); truth.json 'overcompensation_grid': the same static "
        "end states over payloads 0/2/4 kg and four configurations (overcompensation_grid)."),
        "tuned_to": "Sec. D.4 configurations; truth arm of Paper C (Tables C.1-C.3); nothing fitted to Paper D",
        "figures": "D.20-D.25"})
    write_json(d / "truth.json", truth)
    written.append(d.name)
    # ---- D_joint3_move

    d = data_root / "D_joint3_move"
    d.mkdir(parents=True, exist_ok=True)
    model = truth_model(2.0, q_r0_deg=J3_Q0_DEG)
    Ts = 1e-3
    t = np.arange(int(round(6.0 / Ts)) + 1) * Ts
    qr, qdr, qddr = trajectory.quintic(np.deg2rad(J3_Q0_DEG), np.deg2rad(J3_QF_DEG), 2.0, t - 1.0)
    sim = model.simulate_prescribed(t, qr, qdr, qddr, substeps=4)
    qdd = np.hstack([qddr, sim.info["qdd_f"]])
    sens = SensorSuite(model, t.size, Ts, seed + 2)
    F, G, P, PL = sens.kinematics(sim.q, sim.qd, qdd)
    cols = {"t_s": t}
    s_a, s_e, w_e = _truth_slopes(model, sens, sim.q)
    enc = encoder_quantise(qr, sens.gear, sens.drives.encoder_bits)
    for i in range(model.n_links):
        cols[f"q{i + 1}_ref_rad"], cols[f"qd{i + 1}_ref_rad_s"] = qr[:, i], qdr[:, i]
        cols[f"qdd{i + 1}_ref_rad_s2"] = qddr[:, i]
        cols[f"q{i + 1}_enc_rad"] = enc[:, i]
        acc = np.zeros((t.size, 3))
        acc[:, 1], acc[:, 2] = F[:, i, 0], F[:, i, 1]
        acc += sens.acc_white[:, i] + sens.acc_bias[:, i]
        for a_, ax in enumerate("xyz"):
            cols[f"imu{i + 1}_a{ax}_m_s2"] = acc[:, a_]
        cols[f"imu{i + 1}_gx_rad_s"] = G[:, i] + sens.gyr_white[:, i, 0] + sens.gyr_bias[:, i, 0]
        cols[f"slope{i + 1}_imu_true_rad"] = s_a[:, i]
    write_csv(d / "run_1khz.csv", cols, fmt="%.8g")
    write_json(d / "metadata.json", {**common, "description": (
        "Flexible truth arm (3 modes/link, 2 kg payload) with the joints following the quintic exactly (ideal "
        "servo, prescribed joint motion, Eq. (E.8); the closed-loop cascade is not used, see the Paper D report): "
        "joint 3 from -90 to 0 deg in 2 s after a 1 s hold, joints 1 and 2 held at 90 and -90 deg (assumption), "
        "3 s hold after. Noisy IMU, encoder and reference signals at 1 kHz, true slopes at the IMU points."),
        "tuned_to": "Figs. D.26-D.30 (motion of Sec. D.4); nothing fitted", "figures": "D.26-D.30"})
    write_json(d / "truth.json", {"q0_deg": J3_Q0_DEG, "qf_deg": J3_QF_DEG, "t_f_s": 2.0, "t_pre_s": 1.0,
                                  "t_post_s": 3.0, "payload_kg": 2.0, "n_modes": 3, "prescribed_joints": True})
    written.append(d.name)
    return written
