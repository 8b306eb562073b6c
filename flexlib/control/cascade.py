"""Independent joint control of Paper D: the per-joint cascade of Fig. D.3 with static deflection compensation.

Structure (Fig. D.3, Sec. D.3.2), per joint i, all at the link side of the gearbox unless said otherwise:

* **PI current loop** in the servo drive, on the winding model ``L di/dt = u - R i`` (R, L assumed in
  :func:`flexlib.lab.lab_drives`), run at the drive's current-loop period (8 kHz assumed). The back-EMF
  ``K_t N q̇`` is left out: a 500 Hz current loop rejects it and the 875 V DC link of the drives (chapter 4) leaves
  ample voltage headroom; modelling it from a velocity frozen over the PLC period would add an artificial delayed
  damping loop of gain ``K_t^2 N^2 / R`` that does not exist in the drive;
  the current command is limited by the motor peak torque (Table 4.2) and the gearbox maximum acceleration torque
  (Table 4.3). The delivered joint torque is ``τ = η N K_t i`` (gear ratio N of Table 4.3, efficiency η assumed).
* **PI velocity loop** and **P position loop** in the PLC at the sample period ``Ts`` (TwinCAT, 1 ms assumed), with
  one sample of computation delay, encoder quantisation on the motor side and velocity feed-forward of the reference.
* **Static deflection compensation** enters at the position level (Fig. D.3): the position reference becomes
  ``q_d - Δq̂`` with ``Δq̂`` the low-passed deflection estimate of Eq. (D.4) from the link IMUs
  (:class:`DeflectionCompensator`).

Gain design (:func:`design_cascade`): pole placement on the rigid per-joint model with the worst-case (largest)
reflected inertia over the workspace, then a discrete-time verification of every loop (python-control) at the
largest *and* the smallest inertia; unstable gains raise :class:`UnstableLoopError` naming the joint, loop and gain.
This is the root-locus style design of the thesis's references [16], [17] made explicit; it is Beyond the thesis in
its numbers (the thesis prints no gains).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Mapping

import numba
import numpy as np

from flexlib import lab
from flexlib.checks import count, positive
from flexlib.control.loop import CompiledController
from flexlib.control.compensation import (COMP_IMU, COMP_INCLINATION, DeflectionCompensator,  # noqa: F401
                                         InclinationCompensator)
from flexlib.estimation.stream import deflection_step, tilt_step

__all__ = ["CascadeGains", "UnstableLoopError", "joint_inertia_range", "design_cascade", "verify_gains",
           "CascadeController", "DeflectionCompensator", "InclinationCompensator", "encoder_quantise"]


class UnstableLoopError(ValueError):
    """A loop of the cascade is unstable (or not designable) with the given gains; the message names it."""


@dataclass(frozen=True)
class CascadeGains:
    """Gains of the per-joint cascade (Fig. D.3), one entry per joint.

    Attributes
    ----------
    kp_current, ki_current : tuple of float
        Current PI: V/A and V/(A s) (motor side).
    kp_velocity, ki_velocity : tuple of float
        Velocity PI: link-side torque per velocity error, N m s/rad and N m/rad.
    kp_position : tuple of float
        Position P: 1/s (velocity reference per position error).
    Ts, current_period : float
        PLC sample period and drive current-loop period, s.
    inertia_max, inertia_min : tuple of float
        Link-side inertia range per joint used in the design and the verification, kg m^2.
    inertia_hf : tuple of float
        Inertia the joint sees above the first link resonance: hub + reflected rotor ``J_h + N^2 J_m``, kg m^2.
    bandwidths_hz : dict
        The design targets (current, velocity, position), Hz.
    poles : dict
        Largest closed-loop pole magnitude |z| per loop and joint from the verification (< 1).
    """

    kp_current: tuple
    ki_current: tuple
    kp_velocity: tuple
    ki_velocity: tuple
    kp_position: tuple
    Ts: float
    current_period: float
    inertia_max: tuple
    inertia_min: tuple
    inertia_hf: tuple = ()
    bandwidths_hz: dict = field(default_factory=dict)
    poles: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.kp_position)


# ------------------------------------------------------------------------------------------ plant data
def _drive_data(arm, drives):
    d = lab.lab_drives() if drives is None else drives
    n = arm.n_links
    N = np.asarray(arm.gear_ratio, float)[:n]
    Kt = np.asarray(arm.motor_torque_constant, float)[:n]
    Jm = np.asarray(d.rotor_inertia, float)[:n]
    R = np.asarray(d.resistance_ohm, float)[:n]
    L = np.asarray(d.inductance_h, float)[:n]
    eta = float(d.gearbox_efficiency)
    # current limit: the joint torque limit (motor peak torque of Table 4.2 through the gearbox, capped by its max
    # acceleration torque of Table 4.3; lab.joint_torque_limits, the one home) over the torque per ampere
    i_max = lab.joint_torque_limits(arm, d) / (eta * N * Kt)
    return d, N, Kt, Jm, R, L, eta, i_max


def joint_inertia_range(arm, *, rotor_inertia=None, n_grid: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest link-side inertia seen by each joint over the workspace (rigid links).

    Joint i drives the bodies i..n (links as uniform rods, hubs, payload) with the joints beyond it held; its
    inertia depends on the outer joint angles, which are scanned on a grid over [-180, 180) deg. The reflected
    rotor inertia ``N_i^2 J_mi`` (Table 4.3; rotor inertia assumed) is added. Beyond the thesis (design input of
    the cascade of Fig. D.3).

    Parameters
    ----------
    arm : ArmParams
        Lab arm (``flexlib.lab.three_link_arm``).
    rotor_inertia : sequence of float, optional
        Rotor inertias J_m (kg m^2); default :func:`flexlib.lab.lab_drives`.
    n_grid : int
        Grid points per outer joint angle (>= 4).

    Returns
    -------
    (J_min, J_max) : ndarrays (n,), kg m^2
    """
    count("n_grid", n_grid, minimum=4)
    n = arm.n_links
    drives = None if rotor_inertia is None else replace(lab.lab_drives(), rotor_inertia=tuple(rotor_inertia))
    ang = np.linspace(-np.pi, np.pi, n_grid, endpoint=False)
    J_lo, J_hi = np.empty(n), np.empty(n)
    for i in range(n):
        outer = n - i - 1
        grids = np.meshgrid(*([ang] * outer), indexing="ij") if outer else []
        qs = np.stack([g.ravel() for g in grids], axis=1) if outer else np.zeros((1, 0))
        vals = []
        for qo in qs:
            phi, pos, J = 0.0, 0.0 + 0.0j, 0.0
            for k in range(i, n):
                if k > i:
                    phi += qo[k - i - 1]
                e = np.exp(1j * phi)
                m, l = arm.link_mass[k], arm.length[k]
                c = pos + e * l / 2
                J += arm.J_link[k] + m * abs(c) ** 2 + arm.hub_inertias[k] + (arm.hub_masses_kg[k] * abs(pos) ** 2
                                                                               if k > i else 0.0)
                pos = pos + e * l
            J += arm.payload_inertia + arm.payload_kg * abs(pos) ** 2
            vals.append(J)
        J_lo[i], J_hi[i] = min(vals), max(vals)
    refl = lab.joint_armature(arm, drives)          # N² J_m, the one home of the armature
    return J_lo + refl, J_hi + refl


# --------------------------------------------------------------------------------------------- design
def _loop_poles(ct, L_open_d):
    cl = ct.feedback(L_open_d, 1)
    p = np.asarray(ct.poles(cl))
    return float(np.max(np.abs(p))) if p.size else 0.0


def verify_gains(arm, gains: CascadeGains, *, drives=None) -> dict:
    """Discrete-time stability check of every loop of the cascade (python-control); raises if one is unstable.

    Current loop: ZOH-discretised winding ``1/(L s + R)`` at the current period with the (forward-Euler) PI. Velocity loop: ZOH-discretised ``η N K_t i -> q̇`` through ``1/(J s)`` with the closed current loop
    approximated by its first-order equivalent, PI at ``Ts`` with one sample of delay, at J = J_min, J_max and
    at the high-frequency inertia J_hf = J_h + N^2 J_m (what the joint sees above the first link resonance:
    a collocated loop that is stable for the rigid arm can still be unstable against the hub and rotor alone).
    Position loop: P around the closed velocity loop and an integrator, at the same inertias. Fig. D.3 / Beyond the
    thesis (the thesis designs by root locus [16], [17] and prints no gains).

    Parameters
    ----------
    arm : ArmParams
        Lab arm (gear ratios and torque constants of Tables 4.2, 4.3).
    gains : CascadeGains
        Gains to check.
    drives : DriveSpec, optional
        Motor-side assumptions (default :func:`flexlib.lab.lab_drives`).

    Returns
    -------
    dict
        ``{"current": [...], "velocity": [...], "position": [...]}`` largest |z| per joint (worst inertia).

    Raises
    ------
    UnstableLoopError
        Naming the joint, the loop and the gain, if a closed-loop pole lies on or outside the unit circle.
    """
    import control as ct

    _, N, Kt, Jm, R, L, eta, _ = _drive_data(arm, drives)
    Ts, Tc = gains.Ts, gains.current_period
    z = ct.tf([1, 0], [1], Ts)
    zc = ct.tf([1, 0], [1], Tc)
    out = {"current": [], "velocity": [], "position": []}
    for i in range(gains.n):
        # current loop (drive)
        Gi = ct.c2d(ct.tf([1], [L[i], R[i]]), Tc, "zoh")
        Ci = gains.kp_current[i] + gains.ki_current[i] * Tc / (zc - 1)
        rho_c = _loop_poles(ct, Ci * Gi)
        if not rho_c < 1.0:
            raise UnstableLoopError(f"joint {i + 1}: current loop unstable with kp_current={gains.kp_current[i]:.4g} "
                                    f"V/A, ki_current={gains.ki_current[i]:.4g} V/(A s) (max |z|={rho_c:.4f})")
        out["current"].append(float(rho_c))
        # equivalent bandwidth of the closed current loop (kp/L for the pole-zero cancelling PI)
        w_c = gains.kp_current[i] / L[i]
        rv, rp = 0.0, 0.0
        inertias = [gains.inertia_min[i], gains.inertia_max[i]] + ([gains.inertia_hf[i]] if gains.inertia_hf else [])
        for J in inertias:
            Gv = ct.c2d(ct.tf([1.0], [J / w_c, J, 0.0]), Ts, "zoh")      # τ -> q̇ with the current lag
            Cv = gains.kp_velocity[i] + gains.ki_velocity[i] * Ts / (z - 1)
            rho_v = _loop_poles(ct, Cv * Gv / z)
            if not rho_v < 1.0:
                raise UnstableLoopError(
                    f"joint {i + 1}: velocity loop unstable with kp_velocity={gains.kp_velocity[i]:.4g} N m s/rad, "
                    f"ki_velocity={gains.ki_velocity[i]:.4g} N m/rad at inertia {J:.4g} kg m^2 (max |z|={rho_v:.4f})")
            Tv = ct.feedback(Cv * Gv / z, 1)
            integ = ct.tf([Ts], [1, -1], Ts)
            rho_p = _loop_poles(ct, gains.kp_position[i] * Tv * integ)
            if not rho_p < 1.0:
                raise UnstableLoopError(
                    f"joint {i + 1}: position loop unstable with kp_position={gains.kp_position[i]:.4g} 1/s at "
                    f"inertia {J:.4g} kg m^2 (max |z|={rho_p:.4f})")
            rv, rp = max(rv, rho_v), max(rp, rho_p)
        out["velocity"].append(float(rv))
        out["position"].append(float(rp))
    return out


def _per_joint(name, value, n):
    v = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError(f"{name} must be positive and finite (one value or one per joint), got {value!r}")
    return v


def design_cascade(arm, *, Ts: float = 1e-3, current_bandwidth_hz=500.0, velocity_bandwidth_hz=None,
                   position_bandwidth_hz=None, damping: float = 0.8, hf_loop_gain: float = 0.4, drives=None,
                   kp_velocity=None, ki_velocity=None, kp_position=None) -> CascadeGains:
    """Gains of the cascade of Fig. D.3 by pole placement on the per-joint rigid model, then verified discretely.

    * Current PI: zero on the winding pole (``k_i/k_p = R/L``), closed-loop bandwidth ``ω_c``: ``k_p = L ω_c``.
    * Velocity PI on ``J_max s`` (worst-case reflected inertia, :func:`joint_inertia_range`): closed-loop
      ``s² + 2ζω_v s + ω_v²``, i.e. ``k_pv = 2ζω_v J_max``, ``k_iv = ω_v² J_max``.
    * Position P: ``k_pp = ω_p`` (first-order outer loop around the much faster velocity loop).
    * Default bandwidths: above the first link resonance the joint sees only hub and rotor, J_hf = J_h + N^2 J_m,
      so the sampled loop gain ``k_pv Ts / J_hf`` must stay well below 1; the default ω_v is the largest with
      ``k_pv Ts / J_hf = hf_loop_gain`` (0.4), and ω_p = ω_v / 4. This is why the thesis warns that large
      feedback gains "may not be verified in practice because of the links' flexibilities" (Sec. D.3.2).

    The result is checked by :func:`verify_gains` (discrete, with delays, at J_min and J_max). Fig. D.3,
    Sec. D.3.2; the numbers are Beyond the thesis.

    Parameters
    ----------
    arm : ArmParams
        Lab arm.
    Ts : float
        PLC sample period, s (> 0; TwinCAT typical 1 ms, assumption).
    current_bandwidth_hz, velocity_bandwidth_hz, position_bandwidth_hz : float or sequence of float, optional
        Design bandwidths per joint, Hz (> 0); velocity and position default to the rule above.
    damping : float
        Damping ratio ζ of the velocity-loop poles (> 0).
    hf_loop_gain : float
        Sampled loop gain ``k_pv Ts / J_hf`` of the default velocity bandwidth (0 < g < 1).
    drives : DriveSpec, optional
        Motor-side assumptions (default :func:`flexlib.lab.lab_drives`).
    kp_velocity, ki_velocity, kp_position : sequence of float, optional
        Override the designed gains (then only verified), e.g. to show that the design step rejects them.

    Returns
    -------
    CascadeGains

    Raises
    ------
    UnstableLoopError (a ValueError)
        If any loop is unstable in discrete time; the message names joint, loop and gain.
    """
    Ts = positive("Ts", Ts)
    positive("damping", damping)
    d, N, Kt, Jm, R, L, eta, _ = _drive_data(arm, drives)
    n = arm.n_links
    Tc = float(d.current_loop_period_s)
    if Tc > Ts:
        raise ValueError(f"drives.current_loop_period_s ({Tc}) must not exceed Ts ({Ts})")
    if not 0 < hf_loop_gain < 1:
        raise ValueError(f"hf_loop_gain must be in (0, 1), got {hf_loop_gain!r}")
    J_hi = joint_inertia_range(arm, rotor_inertia=Jm)[1]
    J_lo = joint_inertia_range(arm, rotor_inertia=Jm)[0]
    J_hf = np.asarray(arm.hub_inertias, float)[:n] + N**2 * Jm
    wc = 2 * np.pi * _per_joint("current_bandwidth_hz", current_bandwidth_hz, n)
    if velocity_bandwidth_hz is None:
        wv = hf_loop_gain * J_hf / (Ts * 2 * damping * J_hi)
    else:
        wv = 2 * np.pi * _per_joint("velocity_bandwidth_hz", velocity_bandwidth_hz, n)
    wp = wv / 4 if position_bandwidth_hz is None else 2 * np.pi * _per_joint("position_bandwidth_hz",
                                                                              position_bandwidth_hz, n)
    if np.any(wc / (2 * np.pi) >= 0.5 / Tc):
        raise ValueError(f"current_bandwidth_hz must be below the current-loop Nyquist {0.5 / Tc:.0f} Hz")
    if np.any(wv / (2 * np.pi) >= 0.5 / Ts):
        raise ValueError(f"velocity_bandwidth_hz must be below the PLC Nyquist frequency {0.5 / Ts:.0f} Hz")
    kpv = 2 * damping * wv * J_hi if kp_velocity is None else _per_joint("kp_velocity", kp_velocity, n)
    kiv = wv**2 * J_hi if ki_velocity is None else _per_joint("ki_velocity", ki_velocity, n)
    kpp = wp if kp_position is None else _per_joint("kp_position", kp_position, n)
    tup = lambda a: tuple(float(x) for x in a)  # noqa: E731
    gains = CascadeGains(kp_current=tup(L * wc), ki_current=tup(R * wc), kp_velocity=tup(kpv),
                         ki_velocity=tup(kiv), kp_position=tup(kpp), Ts=Ts, current_period=Tc,
                         inertia_max=tup(J_hi), inertia_min=tup(J_lo), inertia_hf=tup(J_hf),
                         bandwidths_hz={"current": tup(wc / 2 / np.pi), "velocity": tup(wv / 2 / np.pi),
                                        "position": tup(wp / 2 / np.pi)})
    poles = verify_gains(arm, gains, drives=drives)
    return replace(gains, poles=poles)


# ----------------------------------------------------------------------------------------- controller
def encoder_quantise(q, gear_ratio, bits: int):
    """Joint angles as read by a motor-side encoder of ``2**bits`` counts per motor revolution (rad).

    Parameters
    ----------
    q : array_like (n,) or (K, n)
        True joint angles, rad.
    gear_ratio : sequence of float (n,)
        Gear ratios N_i (Table 4.3).
    bits : int
        Encoder resolution in bits (1..32).

    Returns
    -------
    ndarray, same shape as ``q``: ``round(q N 2^bits / 2π) 2π / (N 2^bits)``. Beyond the thesis (sensor model).
    """
    res = lab.encoder_resolution(gear_ratio, bits)
    return np.round(np.asarray(q, float) / res) * res


@numba.njit(cache=True)
def _velocity_step(q, qd, q_cmd, ff, kpp, kpv, kiv, vint, gain_t, i_max, Ts, iref_delayed, i_ref):
    """P position + PI velocity step of Fig. D.3 with current limit and conditional-integration anti-windup."""
    for j in range(q.shape[0]):
        e_v = kpp[j] * (q_cmd[j] - q[j]) + ff[j] - qd[j]
        tau_ref = kpv[j] * e_v + vint[j]
        ir = tau_ref / gain_t[j]
        sat = abs(ir) > i_max[j]
        ir = min(max(ir, -i_max[j]), i_max[j])
        if not (sat and np.sign(e_v) == np.sign(tau_ref)):
            vint[j] = vint[j] + kiv[j] * Ts * e_v
        i_ref[j] = ir
        iref_delayed[j] = ir


@numba.njit(cache=True)
def _current_step(i_state, integ, i_ref, kp, ki, R, L, n_sub, Tc, i_avg):
    """The PI current loops sub-stepped over one PLC period (exact ZOH of L di/dt = u - R i); mean current out."""
    for j in range(i_state.shape[0]):
        a = np.exp(-R[j] / L[j] * Tc)
        b = (1.0 - a) / R[j]
        i_avg[j] = 0.0
        for _ in range(n_sub):
            e = i_ref[j] - i_state[j]
            integ[j] += ki[j] * Tc * e
            u = kp[j] * e + integ[j]
            i_state[j] = a * i_state[j] + b * u
            i_avg[j] += i_state[j] / n_sub


@numba.njit(cache=True)
def _cascade_step(k, m, P, S, tau, log):
    """One PLC sample of Fig. D.3 with the streaming deflection estimate (D.4)-(D.11); state S, log [q_cmd, Δq̂]."""
    (kpp, kpv, kiv, gain_t, i_max, kpc, kic, R, L, res, Qd, QDd, cpar, induced, scal) = P
    n = kpp.size
    Ts, Tc, n_sub, ff_on = scal[0], scal[1], int(scal[2]), scal[3] > 0.0
    mode, alpha, beta, gain, wrap = int(cpar[0]), cpar[1], cpar[2], cpar[3], cpar[4] > 0.0
    off = int(cpar[5]) if cpar[5] > 0.0 else 2 * n          # where the compensation's inputs start in m
    vint, ist, cint, ird = S[0:n], S[n:2 * n], S[2 * n:3 * n], S[3 * n:4 * n]
    theta, lp, flags = S[4 * n:5 * n], S[5 * n:6 * n], S[6 * n:6 * n + 2]
    w = S[6 * n + 2:]                             # scratch: q, dq, q_cmd, ff, i_apply, i_ref, i_avg
    q, dq, q_cmd, ff, i_apply, i_ref, i_avg = (w[0:n], w[n:2 * n], w[2 * n:3 * n], w[3 * n:4 * n],
                                               w[4 * n:5 * n], w[5 * n:6 * n], w[6 * n:7 * n])
    kr = min(k, Qd.shape[0] - 1)
    for j in range(n):
        q[j] = m[j]
        if res[j] > 0.0:
            q[j] = np.round(m[j] / res[j]) * res[j]          # encoder_quantise
        dq[j] = 0.0
    if mode == COMP_INCLINATION:
        deflection_step(m[off:off + n], m[0:n], beta, wrap, lp, flags[1] > 0.0, gain, dq)
        flags[1] = 1.0
    elif mode == COMP_IMU:
        ki = min(k, induced.shape[0] - 1)
        tilt_step(m[off:off + 3 * n], m[off + 3 * n:off + 6 * n], induced[ki], alpha, Ts, theta, flags[0] > 0.0)
        flags[0] = 1.0
        deflection_step(theta, m[0:n], beta, wrap, lp, flags[1] > 0.0, gain, dq)
        flags[1] = 1.0
    for j in range(n):
        q_cmd[j] = Qd[kr, j] - dq[j]                         # compensation at the position level (Fig. D.3)
        ff[j] = QDd[kr, j] if ff_on else 0.0
        i_apply[j] = ird[j]                                  # one PLC sample of delay to the drive
    _velocity_step(q, m[n:2 * n], q_cmd, ff, kpp, kpv, kiv, vint, gain_t, i_max, Ts, ird, i_ref)
    _current_step(ist, cint, i_apply, kpc, kic, R, L, n_sub, Tc, i_avg)
    for j in range(n):
        tau[j] = gain_t[j] * i_avg[j]
        log[j] = q_cmd[j]
        log[n + j] = dq[j]


_VERIFIED: dict = {}


class CascadeController(CompiledController):
    """Per-joint cascade of Fig. D.3 at the PLC rate: P position, PI velocity, PI current (drive), with limits.

    Call it once per PLC period: ``tau = ctrl(t, measurement)`` returns the link-side joint torques (N m) to hold
    over the next period. The position reference is ``q_d(t) - Δq̂`` when a ``compensation`` is given (Sec. D.3.3).
    The controller is one compiled step (:class:`flexlib.control.loop.Step`): in :func:`flexlib.control.loop.
    closed_loop` the whole loop runs compiled; a call from Python runs the same step for one sample.

    Parameters
    ----------
    arm : ArmParams
        Lab arm (gear ratios, torque constants and limits of Tables 4.2, 4.3).
    reference : Reference or callable
        The sampled reference (an object with arrays ``q``, ``qd`` (K, n) on the PLC grid, e.g. a benchmark
        ``Reference``) or ``reference(t) -> (q_d, qd_d, qdd_d)`` arrays (n,), rad, rad/s, rad/s^2 (e.g. the quintic
        (D.3)), tabulated on ``k Ts`` up to ``t_end`` when given (else evaluated per call, Python only).
    gains : CascadeGains, optional
        Default: :func:`design_cascade` with ``Ts``.
    Ts : float
        PLC sample period, s.
    compensation : DeflectionCompensator or InclinationCompensator, optional
        Static deflection compensation (Eq. (D.4)); None = uncompensated.
    drives : DriveSpec, optional
        Motor-side assumptions (default :func:`flexlib.lab.lab_drives`).
    velocity_feedforward : bool
        Add ``qd_d`` to the velocity reference (standard in cascaded drives; the thesis's Fig. D.3 does not show it).
    tau_hold : array_like (n,), optional
        Joint torques held before t = 0 (the gravity load), used to preload the velocity integrators.
    quantise : bool
        Quantise the measured joint angles with the motor encoder (:func:`encoder_quantise`).
    t_end : float, optional
        Last time of a callable reference to tabulate, s.

    Notes
    -----
    ``measurement`` is a mapping with ``"q"`` (joint angles, rad) and ``"qd"`` (rad/s); the compensation also
    reads ``"incl"`` (n,) rad (:class:`InclinationCompensator`) or ``"imu_accel"`` (n, 3) m/s^2 and ``"imu_gyro"``
    (n, 3) rad/s in the accelerometer frames of (D.11) (:class:`DeflectionCompensator`). After each Python call
    ``last`` holds the commanded position ``q_cmd`` and the compensation ``dq_hat``.
    """

    def __init__(self, arm, reference, *, gains: CascadeGains | None = None, Ts: float = 1e-3,
                 compensation=None, drives=None, velocity_feedforward: bool = True, tau_hold=None,
                 quantise: bool = True, t_end=None):
        self.arm = arm
        self.n = n = arm.n_links
        self.Ts = positive("Ts", Ts)
        table = _reference_table(reference, self.Ts, t_end)
        self.reference = reference
        self.gains = design_cascade(arm, Ts=Ts, drives=drives) if gains is None else gains
        if abs(self.gains.Ts - self.Ts) > 1e-15:
            raise ValueError(f"gains were designed for Ts={self.gains.Ts} s, controller Ts={self.Ts} s")
        if gains is not None:
            try:
                key = (arm, repr(self.gains), drives)
                hash(key)
            except TypeError:
                key = None
            if key is None or key not in _VERIFIED:   # python-control verification is slow; gains are frozen
                verify_gains(arm, self.gains, drives=drives)
                if key is not None:
                    _VERIFIED[key] = True
        self.drives, self.N, self.Kt, self.Jm, self.R, self.L, self.eta, self.i_max = _drive_data(arm, drives)
        self.compensation = compensation
        self.velocity_feedforward = bool(velocity_feedforward)
        self.quantise = bool(quantise)
        self.tau_hold = np.zeros(n) if tau_hold is None else np.asarray(tau_hold, float).reshape(n)
        g = self.gains
        gain_t = self.eta * self.N * self.Kt
        res = lab.encoder_resolution(self.N, self.drives.encoder_bits) if self.quantise else np.zeros(n)
        self._live = table is None
        Qd, QDd = (np.zeros((1, n)), np.zeros((1, n))) if table is None else table
        comp = compensation
        cpar = np.zeros(6) if comp is None else np.r_[comp.parameters(), float(getattr(comp, "input_offset", 0))]
        induced = np.zeros((1, n, 3)) if comp is None else comp.induced_table(n)
        n_sub = int(round(self.Ts / g.current_period))
        scal = np.array([self.Ts, g.current_period, n_sub, 1.0 if self.velocity_feedforward else 0.0])
        params = tuple(np.ascontiguousarray(x, dtype=float) for x in (
            g.kp_position, g.kp_velocity, g.ki_velocity, gain_t, self.i_max, g.kp_current, g.ki_current, self.R,
            self.L, res, Qd, QDd, cpar, induced, scal))
        i0 = self.tau_hold / gain_t
        state0 = np.concatenate([self.tau_hold, i0, self.R * i0, i0, np.zeros(2 * n + 2), np.zeros(7 * n)])
        off = int(cpar[5]) if cpar[5] > 0 else 2 * n
        inputs = {"q": 0, "qd": n}
        if comp is not None and comp.mode == COMP_INCLINATION:
            inputs["incl"] = off
        elif comp is not None:
            inputs.update(imu_accel=off, imu_gyro=off + 3 * n)
        self._set_step(_cascade_step, params, state0, n, 2 * n, inputs=inputs)
        self._meas_kind = 0 if comp is None else comp.mode

    def log_names(self) -> list:
        """The logged signals: commanded position and deflection estimate (n each), rad. Beyond the thesis.

        Returns
        -------
        list of str
        """
        return ["q_cmd", "dq_hat"]

    @property
    def compiled_ready(self) -> bool:
        """True when the reference (and the compensation's induced accelerations) are tabulated for the loop.

        Returns
        -------
        bool
        """
        return not self._live and (self.compensation is None or self.compensation.tabulated)

    def pack(self, m) -> np.ndarray:
        """Measurement row ``[q, q̇, (θ | a (3n), ω (3n))]`` of the compiled step from a mapping. Beyond the thesis.

        Parameters
        ----------
        m : mapping
            ``"q"``, ``"qd"`` and the compensation's inputs.

        Returns
        -------
        ndarray
        """
        q = np.asarray(m["q"], float)
        qd = np.asarray(m["qd"], float)
        if q.shape != (self.n,) or qd.shape != (self.n,) or not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise ValueError(f"measurement 'q' and 'qd' must be {self.n} finite values, got {q!r}, {qd!r}")
        parts = [q, qd]
        if self._meas_kind == COMP_INCLINATION:
            parts.append(np.asarray(m["incl"], float))
        elif self._meas_kind == COMP_IMU:
            if getattr(self.compensation, "input_offset", 0) == 3 * self.n:     # the benchmark's row keeps θ too
                parts.append(np.asarray(m.get("incl", np.zeros(self.n)), float))
            parts += [np.asarray(m["imu_accel"], float).ravel(), np.asarray(m["imu_gyro"], float).ravel()]
        return np.concatenate(parts)

    def __call__(self, t: float, measurement: Mapping) -> np.ndarray:
        """One PLC period: read the measurement, update the loops, return the joint torques (N m, link side).

        Parameters
        ----------
        t : float
            Time of the sample, s.
        measurement : mapping
            ``"q"``, ``"qd"`` (n,) and, for the compensation, ``"incl"`` or ``"imu_accel"``, ``"imu_gyro"``.

        Returns
        -------
        ndarray (n,)
            Average joint torque over the coming period, N m (Fig. D.3 output through the gearbox).
        """
        P = self.step.params
        if self._live:                                   # a callable reference without a table: this sample only
            q_d, qd_d, _ = (np.asarray(x, float) for x in self.reference(t))
            P[10][0], P[11][0] = q_d, qd_d
        comp = self.compensation
        if comp is not None and not comp.tabulated:      # induced accelerations of this sample only
            P[13][0] = comp.induced_now(t, measurement, self.reference)
        tau = super().__call__(t, self.pack(measurement))
        if comp is not None:
            comp.last = {"dq_hat": self.last["dq_hat"].copy(), "theta": self.step.state[4 * self.n:5 * self.n].copy()}
        self.last["tau"] = tau.copy()
        return tau


def _reference_table(reference, Ts: float, t_end):
    """(Q_d, Q̇_d) on the PLC grid from a sampled reference or a callable (None: evaluate per call)."""
    if hasattr(reference, "q") and hasattr(reference, "qd") and not callable(getattr(reference, "q")):
        return np.asarray(reference.q, float), np.asarray(reference.qd, float)
    if not callable(reference):
        raise ValueError("reference must be a sampled Reference or callable: reference(t) -> (q_d, qd_d, qdd_d)")
    if t_end is None:
        return None
    t = np.arange(int(round(positive("t_end", t_end) / Ts)) + 1) * Ts
    R = [reference(tk) for tk in t]
    return (np.array([np.asarray(r[0], float) for r in R]), np.array([np.asarray(r[1], float) for r in R]))
