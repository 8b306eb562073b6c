"""Gain-scheduled linear MPC of the flexible arm at the 1 kHz sample rate, solved by OSQP (Beyond the thesis).

The thesis (Ch. 5, future work) and Paper A's review point at model-based control of multi-link flexible arms;
Paper C judged its model too slow for it. This controller predicts with the assumed-modes design model of Paper C
(Eq. (C.60), two modes per link, the drives' reflected rotor inertia on the joint diagonal) and solves one
quadratic programme per 1 ms sample.

**Reference.** The joint reference is shifted by the model's static deflection compensation
(:func:`compensated_joints`: the deflected design arm puts its tip on the rigid reference's tip). The elastic
part is the quasi-static deflection under gravity and under the reference motion's inertial and centrifugal loads
(first order, :meth:`MPC._reference`), so that joints and modes ask for the same motion; the input reference
``u_ref`` is the joint rows of the design model's inverse dynamics along that state. (With the gravity sag alone
as the elastic reference the 2 m/s circle diverged: the controller traded joint error against a deflection the
motion cannot have.)

**Model.** At schedule points ``t_j = j Δ_s`` (``Δ_s`` = :attr:`MPCSettings.schedule_s`, and the end of the task)
the design model is linearised about its static equilibrium ``(x_j, u_j)`` on the compensated reference
(:func:`flexlib.control.linear.linearise`: gravity, modal stiffness and armature included) and discretised
with a zero-order hold at the sample period: ``x_{i+1} = x_j + A_j (x_i - x_j) + B_j (u_i - u_j)``; the point
nearest in time is in force. The mode shapes are the design model's, frozen at the target (a stated deviation
from a mode-table schedule: changing the modes would change what the modal coordinates mean between points).

**Cost and constraints.** ``min Σ_{i=1..H-1} ‖x_i - r_i‖²_Q + ‖x_H - r_H‖²_P + Σ_{i=0..H-1} ‖u_i - u_ref,i‖²_R``
subject to ``|u_i| ≤ τ_max`` (the drives' limits, Tables 4.2/4.3), with the Bryson weights of the LQR
(:func:`flexlib.control.linear.bryson_weights`) and ``P`` the DARE solution of ``(A_j, B_j, Q, R)``: without
active limits, about the point, the first move is exactly the 1 kHz LQR's whatever the horizon (a test checks
it); the horizon (:attr:`MPCSettings.horizon` samples) is what the torque limits see ahead. The state is
condensed out: the QP in the scaled torques ``z = u / τ_max ∈ [-1, 1]^{nH}`` has the dense Hessian of its point
(refreshed in the solver when the point changes) and a gradient linear in the estimate and the reference.

**Estimate.** A scheduled steady-state Kalman filter on the encoders and the gyros' in-plane rates at the IMUs,
``[q, ω]`` (not the encoder-difference rate, :func:`flexlib.control.linear.measurement_matrix`; noise model
:func:`flexlib.control.linear.kalman_noise`, the gyro noise detuned):
measurement update with the filter gain of the point, then the point's affine prediction with the applied torque
(or the design model's nonlinear step, :attr:`MPCSettings.nonlinear_prediction`).
The estimate starts at rest on the start configuration (where the arm is), not on the compensated reference.

**Solver and what is compiled.** OSQP (Stellato et al. 2020; C library, warm started from the previous solution,
``eps_abs = eps_rel =`` :attr:`MPCSettings.eps` on the scaled torques); the estimate and the gradient are a few
BLAS matrix-vector products. The controller runs in the Python path of :func:`flexlib.control.loop.closed_loop`
(the plant's RK4 stays compiled). Every sample's wall time (estimate, gradient, solve) is kept in
``solve_times_s``; :func:`flexlib.studies.benchmark.run_case` reports its median, 99th percentile and maximum.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from flexlib.checks import count, positive
from flexlib.control.linear import (bryson_weights, dare, estimator_schedule, inclination_matrix, measurement_matrix,
                                    schedule_times, slow_manifold_deflection)

__all__ = ["MPCSettings", "MPC", "condensed_qp", "compensated_joints"]


@dataclass(frozen=True)
class MPCSettings:
    """Horizon, schedule, compensation and solver settings of :class:`MPC` (Beyond the thesis).

    Attributes
    ----------
    horizon : int
        Prediction samples H (>= 1).
    schedule_s : float
        Spacing of the linearisation points along the reference, s (> 0).
    eps : float
        OSQP's absolute and relative tolerance on the scaled torques (> 0).
    max_iter : int
        OSQP iteration cap per sample (>= 1).
    compensate : bool
        Track the compensated joint angles (:func:`compensated_joints`) so that the deflected tip reaches the
        rigid reference's tip, rather than the rigid reference's joint angles.
    nonlinear_prediction : bool
        Predict the estimate to the next sample with the design model's own RK4 step instead of the point's
        affine model. Measured on the benchmark (nominal truth, when the filter still read an ideal inclination):
        the 2 m/s circle ended 0.2 mm from its target instead of 44 mm, but after the tip impulse the loop went
        unbounded, so the default is off.
    disturbance_sigma : float
        Standard deviation per sample of the random walk of a constant joint-torque disturbance ``d`` that the
        Kalman filter estimates beside the state (``x⁺ = A x + B (u + d)``), as a fraction of each joint's limit
        (>= 0; 0: no disturbance model). The MPC then cancels ``d``, which removes most of the offset a wrong
        payload or stiffness causes: the joints end on their compensated targets, and what is left is the
        compensation computed for the wrong payload. Measured on the benchmark: on the soft truth with 2 kg (the
        controller assumes 1 kg) the joint move ends 446 mm from the target with 0 and 29 mm with 0.002.
    """

    horizon: int = 20
    schedule_s: float = 0.25
    eps: float = 1e-4
    max_iter: int = 400
    compensate: bool = True
    nonlinear_prediction: bool = False
    disturbance_sigma: float = 0.002

    def __post_init__(self):
        count("horizon", self.horizon)
        positive("schedule_s", self.schedule_s)
        positive("eps", self.eps)
        if not (math.isfinite(self.disturbance_sigma) and self.disturbance_sigma >= 0):
            raise ValueError(f"disturbance_sigma must be finite and >= 0, got {self.disturbance_sigma!r}")
        count("max_iter", self.max_iter)


def condensed_qp(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, P: np.ndarray, horizon: int,
                 scale: np.ndarray):
    """Condensed prediction matrices of the MPC cost in the scaled inputs ``z = u / scale``.

    With deviations ``δx_{i+1} = A δx_i + B δu_i`` from an equilibrium, stacked ``δX = Φ δx_0 + Γ δU``
    (δx_1..δx_H), ``U = S z`` (S = diag(scale) per sample), the cost ``(X - X_r)ᵀ Q̄ (X - X_r) + (U - U_r)ᵀ R̄
    (U - U_r)`` (Q̄ = diag(Q, …, Q, P), R̄ = diag(R, …)) is ``zᵀ H z + 2 zᵀ g + const`` with
    ``H = S (ΓᵀQ̄Γ + R̄) S`` and ``g = W (Φ δx_0 - Γ U_eq - (X_r - X_eq)) - S R̄ U_r``, ``W = S ΓᵀQ̄``.

    Parameters
    ----------
    A, B : ndarray
        One-sample model (nx, nx), (nx, n).
    Q, R, P : ndarray
        Stage state weight, input weight, terminal weight.
    horizon : int
        Samples H.
    scale : ndarray (n,)
        Input scale (the torque limits), N m.

    Returns
    -------
    dict
        ``H`` (nH, nH), ``W`` (nH, H nx), ``WPhi`` = WΦ (nH, nx), ``WG`` = WΓ (nH, nH), ``SR`` = SR̄ (nH, nH).
        Beyond the thesis.
    """
    nx, n = B.shape
    Hn = horizon
    # blocks: Φ_i = A^{i+1}, Γ_il = A^{i-l} B (l <= i), each product formed once; Q̄ and R̄ applied block by block
    Phi = np.empty((Hn * nx, nx))
    AkB = np.empty((Hn, nx, n))
    Ak, AB = A, B
    for i in range(Hn):
        Phi[i * nx:(i + 1) * nx] = Ak
        AkB[i] = AB
        Ak, AB = A @ Ak, A @ AB
    Gamma = np.zeros((Hn * nx, Hn * n))
    for i in range(Hn):                      # δx_{i+1} = A^{i+1} δx_0 + Σ_{l≤i} A^{i-l} B δu_l
        for l in range(i + 1):
            Gamma[i * nx:(i + 1) * nx, l * n:(l + 1) * n] = AkB[i - l]
    s = np.tile(np.asarray(scale, float), Hn)
    GtQ = np.empty((Hn * n, Hn * nx))        # Γᵀ Q̄
    for i in range(Hn):
        GtQ[:, i * nx:(i + 1) * nx] = Gamma[i * nx:(i + 1) * nx].T @ (Q if i < Hn - 1 else P)
    Rbar = sla.block_diag(*([R] * Hn))
    W = s[:, None] * GtQ                     # S Γᵀ Q̄
    Hm = s[:, None] * (GtQ @ Gamma + Rbar) * s[None, :]
    SR = s[:, None] * Rbar
    return {"H": 0.5 * (Hm + Hm.T), "W": W, "WPhi": W @ Phi, "WG": W @ Gamma, "SR": SR}


def compensated_joints(model, q_r, *, iterations: int = 3) -> np.ndarray:
    """Joint angles whose *static deflected* arm puts the tip where the rigid arm at ``q_r`` puts it.

    Model-based static deflection compensation (the feed-forward counterpart of Paper D's measured compensation,
    Eq. (D.4)): Newton iterations on the tip position and the last link's end inclination,
    ``p(q) = (r_tip(q, q_f*(q)), θ_n(q, q_f*(q))) = p_rigid(q_r)``, with the rigid Jacobian of ``p`` (central
    differences) as the iteration matrix; the static deflection ``q_f*`` of
    :meth:`~flexlib.models.amm.AssumedModesModel.static_equilibrium`. Beyond the thesis.

    Parameters
    ----------
    model : AssumedModesModel
        Design model.
    q_r : array_like (n,)
        Joint angles of the rigid reference, rad.
    iterations : int
        Newton iterations (>= 1); the residual shrinks by about the ratio of deflection to reach per iteration.

    Returns
    -------
    ndarray (n,)
        Compensated joint angles, rad.
    """
    iterations = count("iterations", iterations)
    n, N = model.n_links, model.N
    c_last = inclination_matrix(model)[-1]

    kern, prm, tips = model.kernels, model.params, np.empty(2 * n)

    def pose(q_full):                       # last tip (Eq. (C.4), compiled kernel) and last link's end inclination
        kern.tips(np.ascontiguousarray(q_full, dtype=float), prm, tips)
        return np.r_[tips[-2:], c_last @ q_full]

    q_r = np.asarray(q_r, dtype=float)
    target = pose(np.r_[q_r, np.zeros(N - n)])
    J = np.empty((3, n))
    for i in range(n):
        e = np.zeros(N)
        e[i] = 1e-6
        base = np.r_[q_r, np.zeros(N - n)]
        J[:, i] = (pose(base + e) - pose(base - e)) / 2e-6
    q = q_r.copy()
    for _ in range(iterations):
        q = q - np.linalg.lstsq(J, pose(np.r_[q, model.static_equilibrium(q)]) - target, rcond=None)[0]
    return q


class MPC:
    """Gain-scheduled linear MPC with a scheduled Kalman filter, one OSQP solve per sample (module docstring).

    Parameters
    ----------
    design : flexlib.control.controllers.Design
        Controller knowledge (design model, reference, sample period, torque limits).
    settings : MPCSettings, optional
        Horizon, schedule, compensation, solver tolerance.

    Attributes
    ----------
    solve_times_s : list of float
        Wall time of every sample's computation (estimate, gradient, QP solve), s.
    n_inexact : int
        Samples whose QP stopped before OSQP's tolerance (its iterate used as it stands).
    """

    def __init__(self, design, settings: MPCSettings | None = None):
        import osqp

        from flexlib.control.loop import stable_substeps

        if settings is not None and not isinstance(settings, MPCSettings):
            raise ValueError(f"settings must be an MPCSettings, got {settings!r}")
        self.settings = st = MPCSettings() if settings is None else settings
        self.d, self.Ts = design, float(design.Ts)
        m, ref = design.model, design.ref
        n, N = design.n, m.N
        nx, H = 2 * N, st.horizon
        self.n, self.nx = n, nx
        self.lim = lim = np.asarray(design.limits, dtype=float)
        Q, R = bryson_weights(n, N, lim)
        self.C = C = measurement_matrix(m)
        tj, q_pts = schedule_times(ref, st.schedule_s)
        # the points: static equilibria of the design arm on the compensated reference
        q_comp = np.array([compensated_joints(m, qj) for qj in q_pts]) if st.compensate else q_pts.copy()
        pts = estimator_schedule(design, q_comp, st.disturbance_sigma)
        Tn = np.tile(np.eye(n), (H, 1))
        for p in pts:
            if st.disturbance_sigma == 0:           # no disturbance model: d stays zero (zero gain rows)
                p["M"] = np.vstack([p["M"], np.zeros((n, C.shape[0]))])
            A1, B1, x_j, u_j = p["A1"], p["B1"], p["x"], p["u"]
            cq = condensed_qp(A1, B1, Q, R, dare(A1, B1, Q, R), H, lim)
            sig = 1.0 / float(np.mean(np.diag(cq["H"])))      # objective scale: conditions the solver, same argmin
            p.update({"H": sig * cq["H"], "WPhi": sig * cq["WPhi"], "W": sig * cq["W"], "SR": sig * cq["SR"],
                      "c": sig * (cq["WG"] @ np.tile(u_j, H) - cq["W"] @ np.tile(x_j, H)),
                      "D": sig * (cq["WG"] + cq["SR"]) @ Tn})
        self.points, self.t_points = pts, tj
        self._tp = [float(v) for v in tj]
        self.Xr, self.Ur = self._reference(q_comp - q_pts, tj, np.array([p["qf"] for p in pts]))
        self._sub = stable_substeps(m, self.Ts, q=pts[-1]["x"][:N])
        self._h = self.Ts / self._sub
        # OSQP: dense upper-triangular Hessian pattern (the same for every point), box on the scaled torques
        self.nz = nz = n * H
        Pu = sp.csc_matrix(np.triu(np.ones((nz, nz))))
        self._P_pattern = Pu
        self._P_rows = Pu.indices
        self._P_cols = np.repeat(np.arange(nz), np.diff(Pu.indptr))
        self._osqp = osqp
        S = osqp.SolverStatus
        self._solved = int(S.OSQP_SOLVED)
        #: statuses whose iterate is used: solved, solved inaccurate, iteration cap (a box QP is always feasible)
        self._usable = {int(S.OSQP_SOLVED), int(S.OSQP_SOLVED_INACCURATE), int(S.OSQP_MAX_ITER_REACHED)}
        self.reset()

    def _reference(self, dq_pts, tj, qf_pts, every: int = 5):
        """Reference state and input along the task, padded by the horizon (the target held after the end).

        Joints: the task's reference plus the compensation ``dq`` (interpolated between the points). Elastic
        coordinates: the quasi-static deflection under gravity *and* the reference's inertial and centrifugal
        loads, ``q_f = q_f*(q) - K_ff⁻¹ (M_fr(q) q̈_ref + c_f(q, q̇_ref))`` (first order in the loads; rates and
        accelerations by differences). Input: the joint rows of the design model's inverse dynamics
        ``M q̈ + c + g`` (Eq. (C.60), armature included) along that state. Evaluated every ``every`` samples with
        the compiled ``mcg`` kernel and interpolated.
        """
        m, ref = self.d.model, self.d.ref
        n, N, K, Ts = self.n, m.N, ref.t.size, self.Ts
        dq = np.stack([np.interp(ref.t, tj, dq_pts[:, i]) for i in range(n)], axis=1)
        self.q_offset = dq                                              # compensation along the reference, rad
        qs = ref.q + dq
        qf_s = np.stack([np.interp(ref.t, tj, qf_pts[:, i]) for i in range(N - n)], axis=1)
        qf = slow_manifold_deflection(m, qs, qf_s, ref.qd, ref.qdd, every)
        idx = np.unique(np.r_[np.arange(0, K, every), K - 1])
        kern, prm = m.kernels, m.params
        Mw, cw, gw = np.empty((N, N)), np.empty(N), np.empty(N)
        qfd = np.gradient(qf, Ts, axis=0)
        qfdd = np.gradient(qfd, Ts, axis=0)
        Ja = np.asarray(m.armature, float)
        u_i = np.empty((idx.size, n))
        for r, k in enumerate(idx):
            kern.mcg(np.r_[qs[k], qf[k]], np.r_[ref.qd[k], qfd[k]], prm, Mw, cw, gw)
            u_i[r] = (Mw @ np.r_[ref.qdd[k], qfdd[k]] + cw + gw)[:n] + Ja * ref.qdd[k]
        Ur = np.stack([np.interp(np.arange(K), idx, u_i[:, i]) for i in range(n)], axis=1)
        Xr = np.hstack([qs, qf, ref.qd, qfd])
        pad = self.settings.horizon + 1                # the horizon runs past the end: the target held
        Xr = np.vstack([Xr, np.repeat(Xr[-1:], pad, axis=0)])
        Xr[K:, N:] = 0.0
        Ur = np.vstack([Ur, np.repeat(Ur[-1:], pad, axis=0)])
        return Xr, Ur

    def _px(self, j: int) -> np.ndarray:
        return np.ascontiguousarray(self.points[j]["H"][self._P_rows, self._P_cols])

    def reset(self) -> None:
        """Restore the initial state: estimate at rest on the start, a fresh solver, no timings (Beyond the thesis).

        Returns
        -------
        None
        """
        self.xh = np.r_[self.Xr[0], np.zeros(self.n)]       # [x; d], no disturbance known
        self.xh[:self.n] = self.d.ref.q[0]          # the arm starts at rest on the (uncompensated) start
        self.j = 0
        Pu = self._P_pattern.copy()
        Pu.data[:] = self._px(0)
        st = self.settings
        self._solver = s = self._osqp.OSQP()
        s.setup(P=Pu, q=np.zeros(self.nz), A=sp.identity(self.nz, format="csc"), l=-np.ones(self.nz),
                u=np.ones(self.nz), eps_abs=st.eps, eps_rel=st.eps, max_iter=st.max_iter, warm_starting=True,
                polishing=False, verbose=False)
        self.solve_times_s: list = []
        self.n_inexact = 0
        self.last = {}

    def _point_at(self, t: float) -> int:
        """The schedule point nearest t (the first of two equally near): ``argmin |t_j - t|`` by a walk from the
        last point (|t_j - t| is unimodal in j for sorted t_j, so the walk stops where argmin does)."""
        tp, j = self._tp, self.j
        while j > 0 and abs(tp[j - 1] - t) <= abs(tp[j] - t):
            j -= 1
        while j + 1 < len(tp) and abs(tp[j + 1] - t) < abs(tp[j] - t):
            j += 1
        return j

    def gradient(self, k: int, j: int, xh: np.ndarray) -> np.ndarray:
        """Gradient of the QP at sample k, point j, filtered estimate x̂ (scaled like the point's Hessian).

        Parameters
        ----------
        k, j : int
            Sample and schedule point.
        xh : ndarray (2N,)
            State estimate.

        Returns
        -------
        ndarray (nH,)
            Beyond the thesis.
        """
        p, H = self.points[j], self.settings.horizon
        nx = self.nx
        return (p["WPhi"] @ (xh[:nx] - p["x"]) - p["c"] - p["W"] @ self.Xr[k + 1:k + H + 1].ravel()
                - p["SR"] @ self.Ur[k:k + H].ravel() + p["D"] @ xh[nx:])

    def __call__(self, t: float, m) -> np.ndarray:
        """Torques (n,) N m at sample time t from the measurement mapping (``q``, ``qd``, ``imu_rate``).

        Parameters
        ----------
        t : float
            Time, s.
        m : mapping
            Measurement: joint angles (rad), encoder-difference rates (rad/s), gyro rates at the IMUs (rad/s).

        Returns
        -------
        ndarray (n,)
            N m, within the limits.

        Raises
        ------
        ValueError
            A measurement without the gyro rates, or a QP the solver reports failed or non-finite.
        """
        t0 = time.perf_counter()
        if "imu_rate" not in m:
            raise ValueError("MPC needs the gyros' in-plane rates 'imu_rate' in the measurement (the benchmark's "
                             "sensor row, flexlib.studies.benchmark.sensors)")
        y = np.concatenate((m["q"], m["imu_rate"]))      # the encoder-difference rate is not read
        k = min(int(round(t / self.Ts)), self.Xr.shape[0] - self.settings.horizon - 1)
        j = self._point_at(t)
        p = self.points[j]
        if j != self.j:
            self._solver.update(Px=self._px(j))
            self.j = j
        nx = self.nx
        xh = self.xh + p["M"] @ (y - self.C @ self.xh[:nx])       # filtered estimate [x; d]
        self._solver.update(q=self.gradient(k, j, xh))
        res = self._solver.solve(raise_error=False)
        z = res.x
        status = res.info.status_val
        if status not in self._usable or z is None or not np.all(np.isfinite(z)):
            raise ValueError(f"MPC QP failed at t = {t:.6g} s: OSQP status {res.info.status!r}")
        if status != self._solved:
            self.n_inexact += 1
        u = self.lim * np.clip(z[:self.n], -1.0, 1.0)
        x, dist = xh[:nx], xh[nx:]
        if self.settings.nonlinear_prediction:    # the design model's own RK4 step over the sample
            self.xh = np.concatenate((self.d.model.step(x, u + dist, self._h, n_steps=self._sub), dist))
        else:                                     # the point's affine model (x_j, u_j its equilibrium)
            self.xh = np.concatenate((p["x"] + p["A1"] @ (x - p["x"]) + p["B1"] @ (u + dist - p["u"]), dist))
        self.solve_times_s.append(time.perf_counter() - t0)
        return u
