"""Benchmark tasks and start configurations (Beyond the thesis: the benchmark tests Paper A calls for).

A task turns a start configuration into a reference sampled at the control period: joint angles, rates and
accelerations ``(q_d, q̇_d, q̈_d)`` on ``[0, duration_s]``, the tip path the rigid kinematics of the reference gives,
and the tip target. Joint moves and Cartesian moves are quintic rest-to-rest motions (Eq. (D.3),
:func:`flexlib.trajectory.quintic`; for Cartesian moves the quintic is the path parameter of a straight tip line);
the circle is design requirement ii of chapter 4 (radius 1 m about (2.5, 1.5) m at a tangential speed of 2 m/s; the
thesis prints the unit as m/s^2, an erratum); the impulse task holds the start configuration while a tip impulse
sets the arm ringing.

Cartesian references use the rigid planar inverse kinematics with the orientation of the last link held, elbow
sign from the start configuration. A reference that leaves the reachable workspace raises ``ValueError`` before any
simulation.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from flexlib import lab
from flexlib.models import kinematics as _kin

__all__ = ["Task", "Reference", "TASKS", "CONFIGS", "CIRCLE_CENTER_M", "CIRCLE_RADIUS_M", "CIRCLE_SPEED_M_S",
           "rigid_tip", "ik_fixed_orientation", "torque_limits", "speed_limits"]

#: Design requirement ii of chapter 4: circle centre (m), radius (m) and tangential speed (m/s).
CIRCLE_CENTER_M = (2.5, 1.5)
CIRCLE_RADIUS_M = 1.0
CIRCLE_SPEED_M_S = 2.0

#: Start configurations (joint angles, rad). ``D_start`` is the start of the Paper D moves (Sec. D.4).
CONFIGS: dict[str, tuple] = {
    "D_start": tuple(np.radians([90.0, -90.0, -45.0])),
    "horizontal": tuple(np.radians([10.0, -20.0, 10.0])),
    "raised": tuple(np.radians([60.0, -60.0, -30.0])),
    "folded": tuple(np.radians([120.0, -100.0, -60.0])),
}


@dataclass(frozen=True)
class Reference:
    """A task's reference sampled at ``Ts``: times, joint motion, rigid tip path and the tip target.

    Beyond the thesis (the joint motion is the quintic of Eq. (D.3) for the point-to-point tasks).

    Parameters
    ----------
    t : ndarray (K,)
        Sample times, s.
    q, qd, qdd : ndarray (K, n)
        Joint angles (rad), rates (rad/s), accelerations (rad/s^2).
    tip : ndarray (K, 2)
        Rigid tip path of the reference, m.
    q_target : ndarray (n,)
        Final joint angles, rad.
    tip_target : ndarray (2,)
        Tip target (rigid kinematics of q_target), m.
    move_end_s : float
        End of the motion, s.
    kind : str
        Task family.
    impulse_ns : tuple
        Tip impulse (x, y), N s.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tip: np.ndarray
    q_target: np.ndarray
    tip_target: np.ndarray
    move_end_s: float
    kind: str
    impulse_ns: tuple = (0.0, 0.0)

    def index(self, t: float) -> int:
        """Sample index of time ``t`` (clamped to the reference).

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        int
            Beyond the thesis.
        """
        k = int(round(t / (self.t[1] - self.t[0])))
        return min(max(k, 0), self.t.size - 1)

    def __call__(self, t: float):
        """``(q_d, q̇_d, q̈_d)`` at time ``t`` (the sample at or nearest t).

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        tuple of ndarray (n,)
            Beyond the thesis.
        """
        k = self.index(t)
        return self.q[k], self.qd[k], self.qdd[k]


def rigid_tip(q, lengths) -> np.ndarray:
    """Rigid planar forward kinematics of the tip (Eq. (E.1)): :func:`flexlib.models.kinematics.rigid_forward`.

    Parameters
    ----------
    q : array_like (..., n)
        Joint angles, rad.
    lengths : sequence of float (n,)
        Link lengths, m.

    Returns
    -------
    ndarray (..., 2)
        Tip position, m.
    """
    return _kin.rigid_forward(q, lengths)


def ik_fixed_orientation(p, phi, lengths, elbow: float, *, name: str = "task") -> np.ndarray:
    """Planar 3R inverse kinematics with the absolute angle ``φ`` of the last link held (rigid links).

    Parameters
    ----------
    p : array_like (K, 2)
        Tip positions, m.
    phi : float
        Absolute angle of link 3, rad.
    lengths : sequence of 3 float
        Link lengths, m.
    elbow : float
        Sign of q2 (+1 or -1).
    name : str
        Task name for the error message.

    Returns
    -------
    ndarray (K, 3)
        Joint angles, rad (:func:`flexlib.models.kinematics.planar3_ik`, unwrapped along the path). Beyond the
        thesis.

    Raises
    ------
    ValueError
        If a point is outside the reachable workspace (the wrist farther than ℓ1 + ℓ2 or nearer than |ℓ1 - ℓ2|).
    """
    l1, l2, _ = (float(x) for x in lengths)
    p = np.atleast_2d(np.asarray(p, dtype=float))
    _, _, r2, c2 = _kin.planar3_wrist(p, phi, lengths)
    margin = 1e-3
    if np.any(c2 > 1 - margin) or np.any(c2 < -1 + margin):
        bad = int(np.argmax((c2 > 1 - margin) | (c2 < -1 + margin)))
        raise ValueError(f"{name} leaves the reachable workspace: tip {p[bad].round(3).tolist()} m needs a wrist "
                         f"distance {math.sqrt(r2[bad]):.3f} m outside [{abs(l1 - l2):.3f}, {l1 + l2:.3f}] m")
    return np.unwrap(_kin.planar3_ik(p, phi, lengths, elbow), axis=0)


def torque_limits(arm, efficiency: float = 0.95) -> np.ndarray:
    """Joint torque limits ``min(η N τ_peak, τ_gearbox,max)`` (Tables 4.2, 4.3), :func:`flexlib.lab.joint_torque_limits`.

    Parameters
    ----------
    arm : ArmParams
        Lab arm (gear ratios, motor peak torques, gearbox maximum torques).
    efficiency : float
        Gearbox efficiency η (the assumption of :func:`flexlib.lab.lab_drives`, 0.95).

    Returns
    -------
    ndarray (n,)
        N m at the joint.
    """
    return lab.joint_torque_limits(arm, dataclasses.replace(lab.lab_drives(), gearbox_efficiency=efficiency))


def speed_limits(arm) -> np.ndarray:
    """Joint speed limits, the rated motor speeds through the gears (Tables 4.2, 4.3): :func:`flexlib.lab.joint_speed_limits`.

    Parameters
    ----------
    arm : ArmParams
        Lab arm.

    Returns
    -------
    ndarray (n,)
        rad/s.
    """
    return lab.joint_speed_limits(arm)


def _derivatives(q: np.ndarray, Ts: float):
    qd = np.gradient(q, Ts, axis=0, edge_order=2)
    qdd = np.gradient(qd, Ts, axis=0, edge_order=2)
    return qd, qdd


@dataclass(frozen=True)
class Task:
    """One benchmark task (Beyond the thesis).

    Attributes
    ----------
    name : str
        Key in :data:`TASKS`.
    kind : {"joint", "cartesian", "impulse", "circle"}
        Family.
    duration_s : float
        Simulated time, s (move plus settling window).
    move_s : float
        Motion time t_f of the quintic (joint/Cartesian), s.
    joint_delta : tuple
        Joint displacement, rad (joint moves).
    distance_m : float
        Tip displacement along ``direction`` (Cartesian moves), m.
    direction : str
        ``"inward"`` (towards the base) or ``"down"`` (-y) for Cartesian moves.
    impulse_ns : tuple
        Tip impulse (x, y), N s (impulse task).
    """

    name: str
    kind: str
    duration_s: float
    move_s: float = 0.0
    joint_delta: tuple = ()
    distance_m: float = 0.0
    direction: str = "inward"
    impulse_ns: tuple = (0.0, 0.0)

    def reference(self, q0, lengths, Ts: float = 1e-3) -> Reference:
        """The sampled reference from the start configuration ``q0``.

        Parameters
        ----------
        q0 : array_like (3,)
            Start joint angles, rad.
        lengths : sequence of 3 float
            Link lengths, m.
        Ts : float
            Sample period, s.

        Returns
        -------
        Reference
            Beyond the thesis.

        Raises
        ------
        ValueError
            The task leaves the workspace.
        """
        from flexlib.control import trajectory

        q0 = np.asarray(q0, dtype=float)
        K = int(round(self.duration_s / Ts)) + 1
        t = np.arange(K) * Ts
        if self.kind == "joint":
            qf = q0 + np.asarray(self.joint_delta, float)
            q, qd, qdd = trajectory.quintic(q0, qf, self.move_s, t)
            end = self.move_s
        elif self.kind == "cartesian":
            p0 = rigid_tip(q0, lengths)
            d = -p0 / np.linalg.norm(p0) if self.direction == "inward" else np.array([0.0, -1.0])
            s, _, _ = trajectory.quintic(0.0, self.distance_m, self.move_s, t)
            p = p0 + s[:, :1] * d
            q = ik_fixed_orientation(p, float(np.sum(q0)), lengths, 1.0 if q0[1] >= 0 else -1.0, name=self.name)
            q = q + 2 * np.pi * np.round((q0 - q[0]) / (2 * np.pi))     # same branch as q0 (angles mod 2 pi)
            if not np.allclose(q[0], q0, atol=1e-6):
                raise ValueError(f"{self.name}: IK start {q[0]} does not match the start configuration {q0}")
            qd, qdd = _derivatives(q, Ts)
            qd[t >= self.move_s], qdd[t >= self.move_s] = 0.0, 0.0
            end = self.move_s
        elif self.kind == "impulse":
            q = np.tile(q0, (K, 1))
            qd = np.zeros_like(q)
            qdd = np.zeros_like(q)
            end = 0.0
        elif self.kind == "circle":
            q, qd, qdd, end = self._circle(t, lengths, Ts, q0)
        else:
            raise ValueError(f"task kind must be joint, cartesian, impulse or circle, got {self.kind!r}")
        tip = rigid_tip(q, lengths)
        return Reference(t=t, q=q, qd=qd, qdd=qdd, tip=tip, q_target=q[-1].copy(), tip_target=tip[-1].copy(),
                         move_end_s=float(end), kind=self.kind, impulse_ns=tuple(self.impulse_ns))

    def _circle(self, t, lengths, Ts, q0):
        """Arc-length profile: smooth ramp to 2 m/s in 1 s, one revolution at 2 m/s, ramp down in 1 s."""
        v, T_r = CIRCLE_SPEED_M_S, 1.0
        T_c = 2 * np.pi * CIRCLE_RADIUS_M / v
        x = np.clip(t / T_r, 0, 1)
        up = v * (10 * x**3 - 15 * x**4 + 6 * x**5)                  # quintic smoothstep of the speed
        y = np.clip((t - T_r - T_c) / T_r, 0, 1)
        speed = np.where(t < T_r + T_c, up, v * (1 - (10 * y**3 - 15 * y**4 + 6 * y**5)))
        s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * Ts)])
        ang = np.pi + s / CIRCLE_RADIUS_M                              # start at the left-most point (1.5, 1.5)
        p = np.array(CIRCLE_CENTER_M) + CIRCLE_RADIUS_M * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        elbow = 1.0 if q0[1] >= 0 else -1.0
        q = ik_fixed_orientation(p, 0.0, lengths, elbow, name=self.name)
        qd, qdd = _derivatives(q, Ts)
        return q, qd, qdd, 2 * T_r + T_c

    def start(self, q0, lengths) -> np.ndarray:
        """Start joint angles of the task from the configuration ``q0`` (the circle starts on its path).

        Parameters
        ----------
        q0 : array_like (3,)
            Configuration, rad.
        lengths : sequence of float
            Link lengths, m.

        Returns
        -------
        ndarray (3,)
            Beyond the thesis.
        """
        if self.kind == "circle":
            p = np.array(CIRCLE_CENTER_M) + np.array([-CIRCLE_RADIUS_M, 0.0])
            return ik_fixed_orientation(p[None], 0.0, lengths, 1.0 if q0[1] >= 0 else -1.0, name=self.name)[0]
        return np.asarray(q0, dtype=float)


#: The benchmark tasks (name -> Task).
TASKS: dict[str, Task] = {
    "joint_small": Task("joint_small", "joint", duration_s=4.0, move_s=1.5,
                        joint_delta=tuple(np.radians([10.0, -10.0, 10.0]))),
    "joint_large": Task("joint_large", "joint", duration_s=5.0, move_s=2.5,
                        joint_delta=tuple(np.radians([30.0, -30.0, 30.0]))),
    "cart_short": Task("cart_short", "cartesian", duration_s=4.0, move_s=1.5, distance_m=0.3),
    "cart_long": Task("cart_long", "cartesian", duration_s=5.0, move_s=2.5, distance_m=1.0, direction="down"),
    "tip_impulse": Task("tip_impulse", "impulse", duration_s=3.0, impulse_ns=(0.0, -5.0)),
    "circle": Task("circle", "circle", duration_s=6.5),
}
