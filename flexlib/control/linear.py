"""Linear design tools of the benchmark's model-based controllers (LQR, composite, MPC); Beyond the thesis.

The linearisation of the assumed-modes design model (Paper C, Eq. (C.60)) about its static equilibria, the
zero-order-hold discretisation, the measurement matrix of what the filters read (encoders and gyro rates
``[q, ω]``, (C.7) differentiated), the noise and weight rules, a Riccati solver, and the scheduled steady-state
Kalman filter built from them.
"""
from __future__ import annotations

import math

import numpy as np

from flexlib import lab

__all__ = ["inclination_matrix", "imu_rate_matrix", "linearise", "measurement_matrix", "measurement_rows", "kalman_noise", "bryson_weights", "zoh", "dare",
           "schedule_times", "estimator_schedule", "slow_manifold_deflection", "KALMAN_TORQUE_FRACTION", "KALMAN_SIGMAS", "KALMAN_STATE_FLOOR",
           "BRYSON_SCALES", "SCHEDULE_S"]


def inclination_matrix(model) -> np.ndarray:
    """Linear map q -> absolute inclination of each link's end, ``θ_i = Σ_{j≤i} (q_j + w'_je)`` ((C.7), (D.4)).

    Parameters
    ----------
    model : AssumedModesModel
        Model (its modes' tip slopes φ'_e).

    Returns
    -------
    ndarray (n, N)
        Beyond the thesis.
    """
    return _rotation_matrix(model, [md.dphi_e for md in model.modes])


def _rotation_matrix(model, own_slopes) -> np.ndarray:
    """Rows ``Σ_{j≤i} q_j + Σ_{j<i} φ'_{j,e} q_{f,j} + s_i q_{f,i}``: link i's frame rotation at the point where its own
    mode slopes are ``own_slopes[i]`` (the end: φ'_e; an IMU: φ'(x_a))."""
    n, nf = model.n_links, model.n_modes
    C = np.zeros((n, model.N))
    for i in range(n):
        for j in range(i + 1):
            C[i, j] = 1.0
            slope = own_slopes[j] if j == i else model.modes[j].dphi_e
            C[i, n + j * nf:n + (j + 1) * nf] = np.asarray(slope, float)[:nf]
    return C


def linearise(model, q_r):
    """Continuous linearisation of the design model about its static equilibrium at the joint angles ``q_r``.

    The equilibrium is ``q_eq = (q_r, q_f*(q_r))`` with the static deflection of
    :meth:`~flexlib.models.amm.AssumedModesModel.static_equilibrium`, held by the joint torques
    ``τ_eq = g(q_eq) + K q_eq`` (rows of the joints). About it ``ẋ = A_c (x - x_eq) + B_c (τ - τ_eq)`` with
    ``A_c = [[0, I], [-M⁻¹(∂g/∂q + K), -M⁻¹ D]]`` and ``B_c = [0; M⁻¹ S]`` (the linearisation of
    ``flexlib.models.amm.analysis.linearize``; M holds the model's armature on its joint diagonal, ∂g/∂q by
    central differences, step 1e-6). Beyond the thesis.

    Parameters
    ----------
    model : AssumedModesModel
        Design model.
    q_r : array_like (n,)
        Joint angles, rad.

    Returns
    -------
    dict
        ``Ac`` (2N, 2N), ``Bc`` (2N, n), ``q_eq`` (N,), ``qf_eq`` (N - n,), ``tau_eq`` (n,) N m.
    """
    m = model
    n, N = m.n_links, m.N
    q_r = np.asarray(q_r, dtype=float)
    qf_eq = m.static_equilibrium(q_r)
    q_eq = np.r_[q_r, qf_eq]
    # M, g at q_eq and g at q_eq +- 1e-6 e_k in one compiled call (kernels.mcg_many, at rest)
    Q = np.vstack([q_eq, q_eq + 1e-6 * np.eye(N), q_eq - 1e-6 * np.eye(N)])
    Ms, _, G = np.empty((2 * N + 1, N, N)), np.empty((2 * N + 1, N)), np.empty((2 * N + 1, N))
    m.kernels.mcg_many(Q, np.zeros_like(Q), m.params, Ms, _, G)
    g_eq, M = G[0], Ms[0]
    M[range(n), range(n)] += m.armature           # the drives' reflected inertia, as in the model's mass_matrix
    dg = (G[1:N + 1] - G[N + 1:]).T / 2e-6
    Minv = np.linalg.inv(M)
    Ac = np.block([[np.zeros((N, N)), np.eye(N)], [-Minv @ (dg + m.stiffness), -Minv @ m.damping]])
    Bc = np.vstack([np.zeros((N, n)), Minv[:, :n]])
    tau_eq = g_eq + m.k_diag * q_eq
    return {"Ac": Ac, "Bc": Bc, "q_eq": q_eq, "qf_eq": qf_eq, "tau_eq": tau_eq[:n]}


def imu_rate_matrix(model) -> np.ndarray:
    """Linear map q̇ -> in-plane angular rate at each link's IMU: ``Σ_{j≤i} q̇_j + Σ_{j<i} w'_j(L_j) + w'_i(x_a,i)``.

    The gyro of link i sits at ``x_a,i = L_i + Δx_i`` along the link (the offsets of :data:`flexlib.lab.IMU_OFFSETS_M`,
    Sec. D.4), so it turns with the slope of link i there, not at the link's end, and with the joints and the
    end slopes of the links before it ((C.7) differentiated).

    Parameters
    ----------
    model : AssumedModesModel
        Model (its modes' slopes φ'_e at the ends and φ' at the IMUs).

    Returns
    -------
    ndarray (n, N)
        Beyond the thesis.
    """
    x_a = np.asarray(model.arm.length, float) + np.asarray(lab.IMU_OFFSETS_M, float)[:, 0]
    return _rotation_matrix(model, [md.dphi(x)[:, 0] for md, x in zip(model.modes, x_a)])


def measurement_matrix(model) -> np.ndarray:
    """``C`` of what the model-based filters read of the sensor row: encoders ``q`` and the gyros' rates ``ω``.

    The benchmark's sensor row is ``[q, q̇, ω, ...]`` (:mod:`flexlib.studies.benchmark.sensors`): encoder angles,
    the encoder difference over the sample, and each link's in-plane gyro rate at its IMU
    (:func:`imu_rate_matrix`). The filters read ``q`` and ``ω`` (:func:`measurement_rows`), not the encoder
    difference: that rate is the mean over the last sample, half a sample late, and a filter that took it for the
    rate made the LQR and MPC loops oscillate and saturate (24 of 351 nominal cases unbounded, measured 22 Dec 2026);
    the encoders resolve 1e-7 rad, so the filter differentiates them itself.

    Parameters
    ----------
    model : AssumedModesModel
        Design model.

    Returns
    -------
    ndarray (2n, 2N)
        Beyond the thesis.
    """
    n, N = model.n_links, model.N
    return np.vstack([np.hstack([np.eye(N)[:n], np.zeros((n, N))]),
                      np.hstack([np.zeros((n, N)), imu_rate_matrix(model)])])


def measurement_rows(n: int) -> np.ndarray:
    """Indices in the sensor row ``[q (n), q̇ (n), θ (n), ...]`` of what the filters read: ``q`` and ``θ``.

    Parameters
    ----------
    n : int
        Number of joints.

    Returns
    -------
    ndarray (2n,) of int64
        Beyond the thesis.
    """
    return np.r_[np.arange(n), np.arange(2 * n, 3 * n)].astype(np.int64)


#: Kalman design of the benchmark's estimators: torque-disturbance standard deviation as a fraction of the joint
#: limit, and the standard deviations of the encoder (rad) and gyro-rate (rad/s) measurements. The gyro's 0.3 rad/s
#: is a detuning, about 200 times the STIM300's white noise per 1 ms sample, chosen as the smallest of 2e-3, 2e-2,
#: 0.1 and 0.3 rad/s with which LQR and MPC stay bounded on eight probe cases (22 Dec 2026; the 5 s joint move,
#: cart_long, the tip impulse and the circle with 1 kg from D_start, the joint move with 2 kg from raised, the joint
#: move and the tip impulse with 0 kg from horizontal, the circle with 0 kg): with 2e-3 or 2e-2 rad/s the filter's
#: gain on the elastic rates passes the truth's unmodelled third mode per link (the design model has two) into the
#: loop and both diverge on every probe case (observation spillover: against a two-modes-per-link truth the 2e-3
#: rad/s design is stable); with 0.1 rad/s the LQR still diverges with 0 kg from horizontal
KALMAN_TORQUE_FRACTION, KALMAN_SIGMAS = 0.01, (1e-5, 0.3)
#: process-noise floor of the scheduled filters on every state, relative to the largest torque-noise variance
KALMAN_STATE_FLOOR = 1e-6


def kalman_noise(limits):
    """Process (torque) and measurement noise covariances ``(Q_N, R_N)`` of the benchmark's Kalman designs.

    Parameters
    ----------
    limits : ndarray (n,)
        Joint torque limits, N m.

    Returns
    -------
    tuple of ndarray
        ``Q_N`` (n, n) N² m², ``R_N`` (2n, 2n) for ``[q, ω]``. Beyond the thesis.
    """
    lim = np.asarray(limits, dtype=float)
    n = lim.size
    QN = np.diag((KALMAN_TORQUE_FRACTION * lim) ** 2)
    RN = np.diag(np.repeat(np.asarray(KALMAN_SIGMAS) ** 2, n))
    return QN, RN


#: Bryson scales of the model-based designs (LQR, MPC): joint error (rad), modal coordinate (m), joint rate
#: (rad/s), modal rate (m/s); the torque scale is the joint limit
BRYSON_SCALES = (0.01, 0.005, 0.1, 0.05)


def bryson_weights(n: int, N: int, limits):
    """Bryson state and input weights ``Q = diag(1/x_max²)``, ``R = diag(1/τ_max²)`` of the model-based designs.

    Parameters
    ----------
    n, N : int
        Joints and coordinates of the design model.
    limits : ndarray (n,)
        Joint torque limits, N m.

    Returns
    -------
    tuple of ndarray
        ``Q`` (2N, 2N), ``R`` (n, n). Beyond the thesis.
    """
    sq, sf, sqd, sfd = BRYSON_SCALES
    wq = np.r_[np.full(n, 1 / sq**2), np.full(N - n, 1 / sf**2)]
    wv = np.r_[np.full(n, 1 / sqd**2), np.full(N - n, 1 / sfd**2)]
    return np.diag(np.r_[wq, wv]), np.diag(1 / np.asarray(limits, dtype=float)**2)


#: spacing of the linearisation points of the scheduled estimators (and of the MPC) along the reference, s
SCHEDULE_S = 0.25


def zoh(Ac: np.ndarray, Bc: np.ndarray, h: float):
    """Zero-order-hold discretisation ``(e^{A h}, ∫_0^h e^{A s} ds B)`` by the augmented matrix exponential.

    Parameters
    ----------
    Ac, Bc : ndarray
        Continuous model (nx, nx), (nx, nu).
    h : float
        Hold period, s.

    Returns
    -------
    tuple of ndarray
        ``(A, B)``. Beyond the thesis.
    """
    import scipy.linalg as sla

    nx, nu = Bc.shape
    E = np.zeros((nx + nu, nx + nu))
    E[:nx, :nx], E[:nx, nx:] = Ac * h, Bc * h
    F = sla.expm(E)
    return F[:nx, :nx], F[:nx, nx:]


def dare(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, *, tol: float = 1e-12,
         max_iter: int = 80) -> np.ndarray:
    """Stabilising solution X of the discrete algebraic Riccati equation by the structure-preserving doubling.

    ``X = Aᵀ X A - Aᵀ X B (R + Bᵀ X B)⁻¹ Bᵀ X A + Q``. The doubling iteration (Chu, Fan and Lin 2005)
    ``A ← A (I + G H)⁻¹ A``, ``G ← G + A (I + G H)⁻¹ G Aᵀ``, ``H ← H + Aᵀ H (I + G H)⁻¹ A`` from ``G = B R⁻¹ Bᵀ``,
    ``H = Q`` converges quadratically to ``H = X`` when (A, B) is stabilisable and (A, Q) detectable; unlike the
    QZ-reordering solver of scipy it needs no eigenvalue ordering, which failed on the benchmark's filter pencils
    (slow modes near the unit circle, a rank-deficient Q and a tiny R) with one BLAS thread. Beyond the thesis.

    Parameters
    ----------
    A, B, Q, R : ndarray
        (nx, nx), (nx, nu), (nx, nx) symmetric PSD, (nu, nu) symmetric PD.
    tol : float
        Relative change of H that ends the iteration.
    max_iter : int
        Iterations allowed (each squares the closed-loop contraction).

    Returns
    -------
    ndarray (nx, nx)
        X, symmetric.

    Raises
    ------
    ValueError
        Shapes that do not fit, or no convergence (the residual of the equation is named).
    """
    A, B, Q, R = (np.asarray(x, dtype=float) for x in (A, B, Q, R))
    nx = A.shape[0]
    if A.shape != (nx, nx) or B.shape[0] != nx or Q.shape != (nx, nx) or R.shape != (B.shape[1],) * 2:
        raise ValueError(f"dare: shapes A {A.shape}, B {B.shape}, Q {Q.shape}, R {R.shape} do not fit")
    Ak = A.copy()
    G = B @ np.linalg.solve(R, B.T)
    G = 0.5 * (G + G.T)
    H = 0.5 * (Q + Q.T)
    eye = np.eye(nx)
    with np.errstate(all="ignore"):              # an unstabilisable pair overflows: reported below
        for _ in range(max_iter):
            W = eye + G @ H
            try:
                WA = np.linalg.solve(W, Ak)
                WG = np.linalg.solve(W, G)
            except np.linalg.LinAlgError:        # singular I + G H: no stabilising solution reached
                H = np.full_like(H, np.nan)
                break
            H_new = H + Ak.T @ H @ WA
            G = G + Ak @ WG @ Ak.T
            Ak = Ak @ WA
            H_new, G = 0.5 * (H_new + H_new.T), 0.5 * (G + G.T)
            done = not np.all(np.isfinite(H_new)) or np.max(np.abs(H_new - H)) <= tol * np.max(np.abs(H_new))
            H = H_new
            if done:
                break
        X = H
        finite = bool(np.all(np.isfinite(X)))
        if finite:
            BX = B.T @ X
            res = A.T @ X @ A - A.T @ X @ B @ np.linalg.solve(R + BX @ B, BX @ A) + Q - X
        else:
            res = np.full(1, np.inf)
    if not finite or np.max(np.abs(res)) > 1e-8 * max(1.0, np.max(np.abs(X))):
        raise ValueError(f"dare: the doubling did not converge (residual {np.max(np.abs(res)):.3g} against "
                         f"|X| {np.max(np.abs(X)):.3g}); is (A, B) stabilisable and (A, Q) detectable?")
    return X


def schedule_times(ref, spacing: float = SCHEDULE_S):
    """Times of the linearisation points along a reference (every ``spacing`` s and the end) and their joints.

    Parameters
    ----------
    ref : Reference
        Sampled reference.
    spacing : float
        Spacing, s (> 0).

    Returns
    -------
    tuple
        ``t_j`` (J,) s and ``q_j`` (J, n) rad (the last one the target). Beyond the thesis.
    """
    K, t_end = ref.t.size, float(ref.t[-1])
    Ts = float(ref.t[1] - ref.t[0]) if K > 1 else 1.0
    tj = np.arange(int(math.floor(t_end / spacing + 1e-9)) + 1) * spacing
    if t_end - tj[-1] > 1e-9:
        tj = np.r_[tj, t_end]
    kj = np.minimum(np.round(tj / Ts).astype(int), K - 1)
    qj = np.array(ref.q[kj], dtype=float)
    qj[-1] = ref.q_target
    return tj, qj


def estimator_schedule(design, q_points, disturbance_sigma: float = 0.0) -> list:
    """Scheduled steady-state Kalman filter of the benchmark's model-based controllers (LQR, composite, MPC).

    At each point the design model is linearised about its static equilibrium (:func:`linearise`) and discretised
    at the sample period (:func:`zoh`); the filter gain ``M = P Cᵀ (C P Cᵀ + R_N)⁻¹`` comes from the a-priori
    covariance P of the DARE with the noise of :func:`kalman_noise` and the measurement ``[q, ω]``
    (:func:`measurement_matrix`). With ``disturbance_sigma > 0`` the filter's state holds a constant joint-torque
    disturbance d beside x (``x⁺ = A x + B (u + d)``, d a random walk of that standard deviation per sample, as a
    fraction of each limit) and M has 2N + n rows. Beyond the thesis.

    Parameters
    ----------
    design : flexlib.control.controllers.Design
        Controller knowledge.
    q_points : array_like (J, n)
        Joint angles of the points, rad.
    disturbance_sigma : float
        Disturbance random walk per sample, fraction of the limit (>= 0).

    Returns
    -------
    list of dict
        Per point: ``A1``, ``B1`` (one-sample model), ``M`` (filter gain), ``x`` (2N,) equilibrium state, ``u``
        (n,) its torques N m, ``qf`` its static deflection, ``lz`` the continuous linearisation.
    """
    import scipy.linalg as sla

    m, n = design.model, design.n
    nx = 2 * m.N
    lim = np.asarray(design.limits, dtype=float)
    QN, RN = kalman_noise(lim)
    C = measurement_matrix(m)
    pts = []
    for qj in np.atleast_2d(np.asarray(q_points, dtype=float)):
        lz = linearise(m, qj)
        A1, B1 = zoh(lz["Ac"], lz["Bc"], design.Ts)
        Qx = B1 @ QN @ B1.T
        # + a floor of 1e-6 of its largest variance on every state (model error besides the torque noise, which
        # alone is of rank n)
        Qx = Qx + np.eye(nx) * (KALMAN_STATE_FLOOR * np.max(np.diag(Qx)))
        if disturbance_sigma > 0:
            Aa = np.block([[A1, B1], [np.zeros((n, nx)), np.eye(n)]])
            Ca = np.hstack([C, np.zeros((C.shape[0], n))])
            Qa = sla.block_diag(Qx, np.diag((disturbance_sigma * lim) ** 2))
        else:
            Aa, Ca, Qa = A1, C, Qx
        P = dare(Aa.T, Ca.T, Qa, RN)                                   # a-priori covariance
        M = P @ Ca.T @ np.linalg.inv(Ca @ P @ Ca.T + RN)
        pts.append({"A1": A1, "B1": B1, "M": M, "x": np.r_[lz["q_eq"], np.zeros(m.N)], "u": lz["tau_eq"],
                    "qf": lz["qf_eq"], "lz": lz})
    return pts


def slow_manifold_deflection(model, q_r, q_f, qd_r, qdd_r, every: int = 5) -> np.ndarray:
    """Elastic coordinates on the slow manifold along a joint reference, to first order in the loads.

    ``q̄_f = q_f - K_ff⁻¹ (M_fr(q) q̈_r + c_f(q, q̇_r))`` with ``q = [q_r, q_f]``: the given (static) deflection q_f
    plus that of the reference's inertial and centrifugal loads (the flexible rows of Eq. (C.60) with the elastic
    rates and accelerations neglected). Evaluated every ``every`` samples (and at the last) with the compiled
    ``mcg`` kernel and interpolated linearly in the sample index. The elastic reference of the MPC and of the
    composite's fast part. Beyond the thesis.

    Parameters
    ----------
    model : AssumedModesModel
        Design model.
    q_r, qd_r, qdd_r : ndarray (K, n)
        Joint reference: angles (rad), rates (rad/s), accelerations (rad/s²).
    q_f : ndarray (K, N - n)
        Static deflection along it, m.
    every : int
        Evaluation spacing, samples (>= 1).

    Returns
    -------
    ndarray (K, N - n)
        m.
    """
    n, N, K = model.n_links, model.N, len(q_r)
    idx = np.unique(np.r_[np.arange(0, K, every), K - 1])
    kern, prm = model.kernels, model.params
    Mw, cw, gw = np.empty((N, N)), np.empty(N), np.empty(N)
    kf = np.asarray(model.k_diag, float)[n:]
    qf_i = np.empty((idx.size, N - n))
    for r, k in enumerate(idx):
        kern.mcg(np.r_[q_r[k], q_f[k]], np.r_[qd_r[k], np.zeros(N - n)], prm, Mw, cw, gw)
        qf_i[r] = q_f[k] - (Mw[n:, :n] @ qdd_r[k] + cw[n:]) / kf
    return np.stack([np.interp(np.arange(K), idx, qf_i[:, i]) for i in range(N - n)], axis=1)
