"""Numeric kernels of the assumed-modes model: evaluation, right-hand side (Eq. (C.61)) and integration loops.

These are ordinary Python functions. They are *not* imported from here at run time: the code generator
(:mod:`flexlib.amm.codegen`) appends this file verbatim to every generated module, where the names they use but
do not define exist:

- ``N``, ``N_PARAMS``, ``N_LINKS``, ``NV``, ``NR``, ``NG``, ``COLS``, ``NC``, ``GROUPS``, ``GCOLS``, ``GNC``,
  ``TIPS`` — sizes and sparsity pattern of the derived model;
- ``kin(q, qd, p, V, J, Jd)``, ``pos(q, p, V)``, ``gram(p, G, mu, Jr, Ar)`` — generated kinematics;
- ``mcg_w(q, qd, p, M, c, g, ws)`` — generated assembly of M(q), c(q, q̇), g(q) (straight-line code for
  N <= ``UNROLL_MAX_N``, else a call of :func:`mcg_loop` below).

Appending (rather than importing) keeps one source file per model size, which is what numba's on-disk cache is
keyed on; the cache key of the generated file hashes this file too (:func:`flexlib.amm.codegen.derivation_hash`).
With ``backend="numba"`` every function of the generated module is compiled with ``numba.njit``; with
``backend="python"`` the same functions run as plain Python (slow, for cross-checks).

Conventions
-----------
``theta`` is the packed model vector ``[p (N_PARAMS), k_diag (N), d_diag (N), armature (N_LINKS)]`` (the
armature, reflected rotor inertia, adds to the joint diagonal of M in (C.61)): the parameter vector of
:func:`flexlib.amm.derivation.param_layout` followed by the diagonal stiffness K, Eqs. (C.65)-(C.66), and damping D,
Eqs. (C.67)-(C.68). States are ``y = [q, q̇]`` (2N). A Butcher tableau is ``(A, b, c)``; stage ``i`` of a step of
size h starting at t is evaluated at ``t + c[i] h``. Kernels that can fail return a status instead of raising (numba
cannot attach the state to an exception): ``OK``, ``BAD_INPUT`` (non-finite input), ``DIVERGED`` (non-finite
state or M(q) not positive definite).
"""
import numpy as np

OK = 0
BAD_INPUT = 1
DIVERGED = 2


# ----------------------------------------------------------------------------------------------- evaluation
def work_arrays(p):
    """Work arrays ``ws`` of ``mcg_w``; the Gram part (G, mu, Jr, Ar) depends on the parameters only.

    Implementation detail of the assembly of M, c and g (Eqs. (C.59), (C.62), (C.63)); ``mcg_w`` fills the
    kinematic part (V, J, Jd, H, hd) on every call.

    Parameters
    ----------
    p : numpy.ndarray, shape (N_PARAMS,)
        Parameter vector in the layout of :func:`flexlib.amm.derivation.param_layout` (SI units).

    Returns
    -------
    tuple of numpy.ndarray
        ``(V, J, Jd, G, mu, Jr, Ar, H, hd)``: point positions (NV, 2) [m], their Jacobians (NV, 2, N), the
        convective terms J̇ q̇ (NV, 2), the Gram matrix (NV, NV) and masses mu (NV,) [kg], the rotary inertias Jr
        (NR,) [kg m²] with their rows Ar (NR, N), and two scratch arrays.
    """
    V = np.empty((NV, 2))
    J = np.zeros((NV, 2, N))
    Jd = np.empty((NV, 2))
    G = np.zeros((NV, NV))
    mu = np.empty(NV)
    Jr = np.empty(NR)
    Ar = np.zeros((NR, N))
    gram(p, G, mu, Jr, Ar)
    H = np.empty((2, N))
    hd = np.empty(2)
    return (V, J, Jd, G, mu, Jr, Ar, H, hd)


def mcg(q, qd, p, M, c, g):
    """Inertia matrix M(q), Coriolis/centripetal vector c(q, q̇), gravity g(q), Eqs. (C.59), (C.62), (C.63).

    Parameters
    ----------
    q : numpy.ndarray, shape (N,)
        Generalised coordinates: joint angles [rad] followed by the modal amplitudes [m].
    qd : numpy.ndarray, shape (N,)
        Generalised velocities q̇ [rad/s, m/s].
    p : numpy.ndarray, shape (N_PARAMS,)
        Parameter vector (:func:`flexlib.amm.derivation.param_layout`).
    M : numpy.ndarray, shape (N, N)
        Output: the symmetric inertia matrix M(q) [kg m², kg m, kg].
    c : numpy.ndarray, shape (N,)
        Output: the velocity-dependent forces c(q, q̇) [N m or N].
    g : numpy.ndarray, shape (N,)
        Output: the gravity forces g(q) [N m or N].

    Returns
    -------
    None
        The results are written into ``M``, ``c`` and ``g``.
    """
    mcg_w(q, qd, p, M, c, g, work_arrays(p))


def mcg_loop(q, qd, p, M, c, g, ws):
    """Loop form of ``mcg_w`` over the sparsity pattern, Eqs. (C.59), (C.62), (C.63).

    Used for N > UNROLL_MAX_N, where straight-line code would take LLVM too long to compile:
    ``M = Σ G_ab J_aᵀ J_b + Σ J_r a_r a_rᵀ``, ``c = Σ G_ab J_aᵀ J̇_b q̇``, ``g = -Σ μ_a J_aᵀ g_v``.

    Parameters
    ----------
    q : numpy.ndarray, shape (N,)
        Generalised coordinates [rad, m].
    qd : numpy.ndarray, shape (N,)
        Generalised velocities [rad/s, m/s].
    p : numpy.ndarray, shape (N_PARAMS,)
        Parameter vector (:func:`flexlib.amm.derivation.param_layout`).
    M : numpy.ndarray, shape (N, N)
        Output: inertia matrix M(q).
    c : numpy.ndarray, shape (N,)
        Output: Coriolis/centripetal vector c(q, q̇).
    g : numpy.ndarray, shape (N,)
        Output: gravity vector g(q).
    ws : tuple
        Work arrays from :func:`work_arrays` for the same ``p``.

    Returns
    -------
    None
        The results are written into ``M``, ``c`` and ``g``.
    """
    V, J, Jd, G, mu, Jr, Ar, H, hd = ws
    kin(q, qd, p, V, J, Jd)
    for k in range(N):
        c[k] = 0.0
        g[k] = 0.0
        for l in range(N):
            M[k, l] = 0.0
    gx = p[N_PARAMS - 2]
    gy = p[N_PARAMS - 1]
    for gi in range(NG):
        s0 = GROUPS[gi, 0]
        s1 = GROUPS[gi, 1]
        ng = GNC[gi]
        for a in range(s0, s1):
            for d in range(2):
                hd[d] = 0.0
                for l in range(N):
                    H[d, l] = 0.0
            for b in range(s0, s1):
                Gab = G[a, b]
                if Gab != 0.0:
                    for d in range(2):
                        hd[d] += Gab * Jd[b, d]
                        for kk in range(NC[b]):
                            k = COLS[b, kk]
                            H[d, k] += Gab * J[b, d, k]
            for kk in range(NC[a]):
                k = COLS[a, kk]
                jx = J[a, 0, k]
                jy = J[a, 1, k]
                c[k] += jx * hd[0] + jy * hd[1]
                g[k] -= mu[a] * (jx * gx + jy * gy)
                for ll in range(ng):
                    l = GCOLS[gi, ll]
                    if l >= k:   # upper triangle only; mirrored below
                        M[k, l] += jx * H[0, l] + jy * H[1, l]
    for r in range(NR):
        for k in range(N):
            ak = Ar[r, k]
            if ak != 0.0:
                for l in range(k, N):
                    M[k, l] += Jr[r] * ak * Ar[r, l]
    for k in range(N):
        for l in range(k + 1, N):
            M[l, k] = M[k, l]


def ug(q, p):
    """Gravitational potential energy U_g = -g_vᵀ Σ μ_a V_a, Eqs. (C.47)-(C.49).

    Parameters
    ----------
    q : numpy.ndarray, shape (N,)
        Generalised coordinates [rad, m].
    p : numpy.ndarray, shape (N_PARAMS,)
        Parameter vector (:func:`flexlib.amm.derivation.param_layout`); its last two entries are the gravity
        vector g_v [m/s²].

    Returns
    -------
    float
        U_g [J].
    """
    V = np.empty((NV, 2))
    pos(q, p, V)
    G = np.zeros((NV, NV))
    mu = np.empty(NV)
    Jr = np.empty(NR)
    Ar = np.zeros((NR, N))
    gram(p, G, mu, Jr, Ar)
    u = 0.0
    for a in range(NV):
        u -= mu[a] * (p[N_PARAMS - 2] * V[a, 0] + p[N_PARAMS - 1] * V[a, 1])
    return u


def tips(q, p, out):
    """Tip positions r_2 .. r_{n+1}, Eq. (C.4), flattened [x2, y2, x3, y3, ...].

    Parameters
    ----------
    q : numpy.ndarray, shape (N,)
        Generalised coordinates [rad, m].
    p : numpy.ndarray, shape (N_PARAMS,)
        Parameter vector (:func:`flexlib.amm.derivation.param_layout`).
    out : numpy.ndarray, shape (2 * len(TIPS),)
        Output: the link tip coordinates [m] in the base frame.

    Returns
    -------
    None
        The positions are written into ``out``.
    """
    V = np.empty((NV, 2))
    pos(q, p, V)
    for i in range(TIPS.shape[0]):
        out[2 * i] = V[TIPS[i], 0]
        out[2 * i + 1] = V[TIPS[i], 1]


def tips_many(Q, p, out):
    """Tip positions, Eq. (C.4), of every row of Q (K, N) into out (K, 2 len(TIPS)): :func:`tips` row by row.

    Parameters
    ----------
    Q : numpy.ndarray, shape (K, N)
        Generalised coordinates, one state per row [rad, m].
    p : numpy.ndarray, shape (N_PARAMS,)
        Parameter vector.
    out : numpy.ndarray, shape (K, 2 * len(TIPS))
        Output: the link tip coordinates [m].

    Returns
    -------
    None
    """
    V = np.empty((NV, 2))
    for k in range(Q.shape[0]):
        pos(Q[k], p, V)
        for i in range(TIPS.shape[0]):
            out[k, 2 * i] = V[TIPS[i], 0]
            out[k, 2 * i + 1] = V[TIPS[i], 1]


def mcg_many(Q, QD, p, Mo, co, go):
    """M(q), c(q, q̇), g(q), Eqs. (C.59), (C.62), (C.63), of every row of Q, QD (K, N): ``mcg_w`` row by row with
    one workspace (the same arithmetic as :func:`mcg`, so the same bits).

    Parameters
    ----------
    Q, QD : numpy.ndarray, shape (K, N)
        Generalised coordinates and velocities, one state per row [rad, m, rad/s, m/s].
    p : numpy.ndarray, shape (N_PARAMS,)
        Parameter vector.
    Mo : numpy.ndarray, shape (K, N, N)
        Output: M(q) per row.
    co, go : numpy.ndarray, shape (K, N)
        Output: c(q, q̇) and g(q) per row [N m, N].

    Returns
    -------
    None
    """
    ws = work_arrays(p)
    M = np.empty((N, N))
    c = np.empty(N)
    g = np.empty(N)
    for k in range(Q.shape[0]):
        mcg_w(Q[k], QD[k], p, M, c, g, ws)
        for i in range(N):
            co[k, i] = c[i]
            go[k, i] = g[i]
            for j in range(N):
                Mo[k, i, j] = M[i, j]


# ----------------------------------------------------------------------------------------------- linear algebra
def chol_solve(A, b, off, m):
    """Solve ``A[s, s] x = b[s]`` for the block ``s = off:off+m`` of a symmetric positive definite A, in place.

    The Cholesky factor overwrites the lower triangle of the block (entries outside it are untouched) and x
    overwrites ``b[s]``. Used to solve Eq. (C.61) for q̈ (whole M) and Eq. (E.8) for q̈_f (the M_ff block). Beyond the
    thesis as an algorithm (the thesis does not say how M⁻¹ is applied).

    Parameters
    ----------
    A : numpy.ndarray, shape (n, n)
        Symmetric matrix; only the lower triangle of the block is read, and it is overwritten by the factor.
    b : numpy.ndarray, shape (n,)
        Right-hand side; ``b[off:off+m]`` is overwritten by the solution.
    off : int
        First row/column of the block.
    m : int
        Size of the block.

    Returns
    -------
    bool
        False when the block is not positive definite (or not finite), else True.
    """
    e = off + m
    for j in range(off, e):
        s = A[j, j]
        for k in range(off, j):
            s -= A[j, k] * A[j, k]
        if not s > 0.0:
            return False
        d = np.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, e):
            s = A[i, j]
            for k in range(off, j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(off, e):
        s = b[i]
        for k in range(off, i):
            s -= A[i, k] * b[k]
        b[i] = s / A[i, i]
    for i in range(e - 1, off - 1, -1):
        s = b[i]
        for k in range(i + 1, e):
            s -= A[k, i] * b[k]
        b[i] = s / A[i, i]
    return True


def all_finite(x):
    """True when every entry of the 1-D array x is finite (divergence check of the integrators of Eq. (C.61)).

    Parameters
    ----------
    x : numpy.ndarray, shape (n,)
        Array to check.

    Returns
    -------
    bool
        True when no entry is NaN or infinite.
    """
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return False
    return True


# ----------------------------------------------------------------------------------------------- free motion
def workspace(theta):
    """Everything one right-hand-side evaluation of Eq. (C.61) writes to: ``(ws, M, c, g, b)``.

    Parameters
    ----------
    theta : numpy.ndarray, shape (N_PARAMS + 2 N + N_LINKS,)
        Packed model vector ``[p, k_diag, d_diag]``.

    Returns
    -------
    tuple
        ``ws`` from :func:`work_arrays`, M (N, N), c, g and the scratch vector b (N,).
    """
    return (work_arrays(theta[:N_PARAMS]), np.empty((N, N)), np.empty(N), np.empty(N), np.empty(N))


def accel_w(y, tau, theta, wk, out):
    """First-order form of Eq. (C.61), ``out = [q̇, M⁻¹(τ - c - g - K q - D q̇)]``, with the workspace ``wk``.

    Parameters
    ----------
    y : numpy.ndarray, shape (2N,)
        State ``[q, q̇]`` [rad, m, rad/s, m/s].
    tau : numpy.ndarray, shape (N,)
        Generalised forces: joint torques [N m] followed by zeros (modal forces) [N].
    theta : numpy.ndarray, shape (N_PARAMS + 2 N + N_LINKS,)
        Packed model vector ``[p, k_diag, d_diag]`` (K: Eqs. (C.65)-(C.66), D: Eqs. (C.67)-(C.68)).
    wk : tuple
        Workspace from :func:`workspace`.
    out : numpy.ndarray, shape (2N,)
        Output: the state derivative ``[q̇, q̈]``.

    Returns
    -------
    bool
        False when M(q) is not positive definite (the state blew up).
    """
    ws, M, c, g, b = wk
    q = y[:N]
    qd = y[N:]
    mcg_w(q, qd, theta[:N_PARAMS], M, c, g, ws)
    for i in range(N_LINKS):                 # reflected rotor inertia on the joint coordinates
        M[i, i] += theta[N_PARAMS + 2 * N + i]
    for i in range(N):
        b[i] = tau[i] - c[i] - g[i] - theta[N_PARAMS + i] * q[i] - theta[N_PARAMS + N + i] * qd[i]
    ok = chol_solve(M, b, 0, N)
    for i in range(N):
        out[i] = qd[i]
        out[N + i] = b[i]
    return ok


def rhs(y, tau, theta, out):
    """Right-hand side of Eq. (C.61): :func:`accel_w` with its own workspace (one evaluation, e.g. from ``solve_ivp``).

    Parameters
    ----------
    y : numpy.ndarray, shape (2N,)
        State ``[q, q̇]`` [rad, m, rad/s, m/s].
    tau : numpy.ndarray, shape (N,)
        Generalised forces: joint torques [N m] followed by zeros for the modal coordinates.
    theta : numpy.ndarray, shape (N_PARAMS + 2 N + N_LINKS,)
        Packed model vector ``[p, k_diag, d_diag]``.
    out : numpy.ndarray, shape (2N,)
        Output: the state derivative ``[q̇, q̈]``.

    Returns
    -------
    bool
        False when M(q) is not positive definite.
    """
    return accel_w(y, tau, theta, workspace(theta), out)


def rk_step(y, taus, h, A, bw, theta, wk, K, tmp):
    """One explicit Runge-Kutta step of Eq. (C.61) of size h from y (in place); stage i uses the input ``taus[i]``.

    Parameters
    ----------
    y : numpy.ndarray, shape (2N,)
        State ``[q, q̇]``, advanced in place.
    taus : numpy.ndarray, shape (n_stages, N)
        Generalised forces at the stages [N m, N].
    h : float
        Step size [s].
    A : numpy.ndarray, shape (n_stages, n_stages)
        Butcher matrix (strictly lower triangular).
    bw : numpy.ndarray, shape (n_stages,)
        Butcher weights.
    theta : numpy.ndarray, shape (N_PARAMS + 2 N + N_LINKS,)
        Packed model vector.
    wk : tuple
        Workspace from :func:`workspace`.
    K : numpy.ndarray, shape (n_stages, 2N)
        Scratch: stage derivatives.
    tmp : numpy.ndarray, shape (2N,)
        Scratch: stage state.

    Returns
    -------
    bool
        False when M(q) was not positive definite at some stage.
    """
    n2 = 2 * N
    ns = bw.shape[0]
    for st in range(ns):
        for i in range(n2):
            acc = y[i]
            for l in range(st):
                a = A[st, l]
                if a != 0.0:
                    acc += h * a * K[l, i]
            tmp[i] = acc
        if not accel_w(tmp, taus[st], theta, wk, K[st]):
            return False
    for i in range(n2):
        acc = 0.0
        for st in range(ns):
            acc += bw[st] * K[st, i]
        y[i] += h * acc
    return True


def rk_run(y0, h, nsteps, A, bw, tau_st, theta, Y):
    """``nsteps`` fixed Runge-Kutta steps h of Eq. (C.61) from y0 with stage inputs ``tau_st[k, i]`` (step k, stage i).

    Parameters
    ----------
    y0 : numpy.ndarray, shape (2N,)
        Initial state ``[q, q̇]`` (not modified).
    h : float
        Step size [s].
    nsteps : int
        Number of steps.
    A : numpy.ndarray, shape (n_stages, n_stages)
        Butcher matrix of the explicit method.
    bw : numpy.ndarray, shape (n_stages,)
        Butcher weights.
    tau_st : numpy.ndarray, shape (nsteps, n_stages, N)
        Generalised forces at every stage of every step [N m, N].
    theta : numpy.ndarray, shape (N_PARAMS + 2 N + N_LINKS,)
        Packed model vector.
    Y : numpy.ndarray, shape (nsteps + 1, 2N)
        Output: ``Y[k] = y(k h)``.

    Returns
    -------
    int
        The number of steps completed (``nsteps`` unless the state diverged).
    """
    wk = workspace(theta)
    K = np.empty((bw.shape[0], 2 * N))
    tmp = np.empty(2 * N)
    y = y0.copy()
    Y[0, :] = y
    for s in range(nsteps):
        if not rk_step(y, tau_st[s], h, A, bw, theta, wk, K, tmp) or not all_finite(y):
            return s
        Y[s + 1, :] = y
    return nsteps


def hold_step(y, tau_req, limit, h, nsteps, A, bw, theta, tau_app):
    """A zero-order-hold sample of Eq. (C.61): ``nsteps`` fixed steps h from y (in place) with a constant input.

    ``tau_req`` holds N generalised forces or the first ``len(tau_req)`` of them (joint torques; the rest are
    zero). Every entry must be finite (else ``BAD_INPUT``, y untouched). The first ``len(limit)`` entries are
    clipped to ±limit when ``limit[0] >= 0`` (a negative first entry means no limit).

    Parameters
    ----------
    y : numpy.ndarray, shape (2N,)
        State ``[q, q̇]``, advanced in place.
    tau_req : numpy.ndarray, shape (n_in,)
        Requested input, n_in <= N [N m].
    limit : numpy.ndarray, shape (n_lim,)
        Saturation levels [N m]; ``limit[0] < 0`` disables saturation.
    h : float
        Step size [s].
    nsteps : int
        Number of steps per sample.
    A : numpy.ndarray, shape (n_stages, n_stages)
        Butcher matrix of the explicit method.
    bw : numpy.ndarray, shape (n_stages,)
        Butcher weights.
    theta : numpy.ndarray, shape (N_PARAMS + 2 N + N_LINKS,)
        Packed model vector.
    tau_app : numpy.ndarray, shape (n_in,)
        Output: the applied (clipped) input [N m].

    Returns
    -------
    int
        ``OK``, ``BAD_INPUT`` or ``DIVERGED``.
    """
    ns = bw.shape[0]
    taus = np.zeros((ns, N))
    for i in range(tau_req.shape[0]):
        t = tau_req[i]
        if not np.isfinite(t):
            return BAD_INPUT
        if limit[0] >= 0.0 and i < limit.shape[0]:
            if t > limit[i]:
                t = limit[i]
            elif t < -limit[i]:
                t = -limit[i]
        tau_app[i] = t
        for st in range(ns):
            taus[st, i] = t
    wk = workspace(theta)
    K = np.empty((ns, 2 * N))
    tmp = np.empty(2 * N)
    for s in range(nsteps):
        if not rk_step(y, taus, h, A, bw, theta, wk, K, tmp):
            return DIVERGED
    if not all_finite(y):
        return DIVERGED
    return OK


# ----------------------------------------------------------------------------------------------- prescribed joints
def prescribed_w(qr, qdr, qddr, yf, theta, wk, q, qd, out, tau_r):
    """Flexible response to prescribed joint motion (Paper E, Eq. (E.8)) and the joint torque that realises it.

    Writes ``out = [q̇_f, q̈_f]`` with ``q̈_f = M_ff⁻¹(-M_fr q̈_r - c_f - g_f - K_f q_f - D_f q̇_f)`` and
    ``tau_r = M_rr q̈_r + M_rf q̈_f + c_r + g_r + D_r q̇_r`` (the joint rows of Eq. (C.60); K_r = 0).

    Parameters
    ----------
    qr : numpy.ndarray, shape (n,)
        Prescribed joint angles [rad] (n = N_LINKS).
    qdr : numpy.ndarray, shape (n,)
        Prescribed joint rates [rad/s].
    qddr : numpy.ndarray, shape (n,)
        Prescribed joint accelerations [rad/s²].
    yf : numpy.ndarray, shape (2m,)
        Flexible state ``[q_f, q̇_f]`` [m, m/s] (m = N - n).
    theta : numpy.ndarray, shape (N_PARAMS + 2 N + N_LINKS,)
        Packed model vector.
    wk : tuple
        Workspace from :func:`workspace`.
    q : numpy.ndarray, shape (N,)
        Scratch.
    qd : numpy.ndarray, shape (N,)
        Scratch.
    out : numpy.ndarray, shape (2m,)
        Output: ``[q̇_f, q̈_f]``.
    tau_r : numpy.ndarray, shape (n,)
        Output: the joint torques [N m].

    Returns
    -------
    bool
        False when M_ff is not positive definite.
    """
    ws, M, c, g, b = wk
    n = N_LINKS
    m = N - n
    for i in range(n):
        q[i] = qr[i]
        qd[i] = qdr[i]
    for i in range(m):
        q[n + i] = yf[i]
        qd[n + i] = yf[m + i]
    mcg_w(q, qd, theta[:N_PARAMS], M, c, g, ws)
    for i in range(n):                       # reflected rotor inertia on the joint coordinates
        M[i, i] += theta[N_PARAMS + 2 * N + i]
    for i in range(n, N):
        s = -c[i] - g[i] - theta[N_PARAMS + i] * q[i] - theta[N_PARAMS + N + i] * qd[i]
        for j in range(n):
            s -= M[i, j] * qddr[j]
        b[i] = s
    ok = chol_solve(M, b, n, m)     # factorises the M_ff block only: M_rr and M_rf stay intact
    for i in range(m):
        out[i] = yf[m + i]
        out[m + i] = b[n + i]
    for i in range(n):
        s = c[i] + g[i] + theta[N_PARAMS + i] * q[i] + theta[N_PARAMS + N + i] * qd[i]
        for j in range(n):
            s += M[i, j] * qddr[j]
        for j in range(m):
            s += M[i, n + j] * b[n + j]
        tau_r[i] = s
    return ok


def prescribed_eval(qr, qdr, qddr, yf, theta, out, tau_r):
    """Eq. (E.8): :func:`prescribed_w` with its own workspace (one evaluation, e.g. from scipy's ``solve_ivp``).

    Parameters
    ----------
    qr : numpy.ndarray, shape (n,)
        Prescribed joint angles [rad].
    qdr : numpy.ndarray, shape (n,)
        Prescribed joint rates [rad/s].
    qddr : numpy.ndarray, shape (n,)
        Prescribed joint accelerations [rad/s²].
    yf : numpy.ndarray, shape (2m,)
        Flexible state ``[q_f, q̇_f]`` [m, m/s].
    theta : numpy.ndarray, shape (N_PARAMS + 2 N + N_LINKS,)
        Packed model vector.
    out : numpy.ndarray, shape (2m,)
        Output: ``[q̇_f, q̈_f]``.
    tau_r : numpy.ndarray, shape (n,)
        Output: the joint torques [N m].

    Returns
    -------
    bool
        False when M_ff is not positive definite.
    """
    return prescribed_w(qr, qdr, qddr, yf, theta, workspace(theta), np.empty(N), np.empty(N), out, tau_r)


def prescribed_run(yf0, QR, QDR, QDDR, substeps, h, A, bw, cs, theta, YF, TAU, QDDF):
    """Integrate Eq. (E.8) over the uniform grid of the prescribed joint motion ``QR, QDR, QDDR`` (K, n).

    Each grid interval is split into ``substeps`` fixed steps h (grid spacing / substeps). Stage i of substep s
    of interval k sits at the fraction ``θ = (s + c[i]) / substeps`` of the interval; the joint inputs there are
    the linear interpolation ``(1 - θ) X[k] + θ X[k+1]`` of the grid values (exactly the grid values at the
    interval ends). A first stage at the start of the interval (``c[0] = 0``, every explicit tableau) of the
    first substep is the grid-point evaluation itself and is not evaluated again.

    Parameters
    ----------
    yf0 : numpy.ndarray, shape (2m,)
        Initial flexible state ``[q_f, q̇_f]`` [m, m/s] (not modified).
    QR : numpy.ndarray, shape (K, n)
        Joint angles on the grid [rad].
    QDR : numpy.ndarray, shape (K, n)
        Joint rates on the grid [rad/s].
    QDDR : numpy.ndarray, shape (K, n)
        Joint accelerations on the grid [rad/s²].
    substeps : int
        Runge-Kutta steps per grid interval.
    h : float
        Step size [s] (grid spacing / substeps).
    A : numpy.ndarray, shape (n_stages, n_stages)
        Butcher matrix of the explicit method.
    bw : numpy.ndarray, shape (n_stages,)
        Butcher weights.
    cs : numpy.ndarray, shape (n_stages,)
        Butcher nodes c.
    theta : numpy.ndarray, shape (N_PARAMS + 2 N + N_LINKS,)
        Packed model vector.
    YF : numpy.ndarray, shape (K, 2m)
        Output: ``[q_f, q̇_f]`` at every grid point.
    TAU : numpy.ndarray, shape (K, n)
        Output: the joint torques at every grid point [N m].
    QDDF : numpy.ndarray, shape (K, m)
        Output: the modal accelerations q̈_f at every grid point [m/s²].

    Returns
    -------
    int
        The number of grid intervals completed (K - 1 unless the state diverged).
    """
    n = N_LINKS
    m2 = 2 * (N - n)
    Kg = QR.shape[0]
    ns = bw.shape[0]
    wk = workspace(theta)
    q = np.empty(N)
    qd = np.empty(N)
    Ks = np.empty((ns, m2))
    tmp = np.empty(m2)
    qr = np.empty(n)
    qdr = np.empty(n)
    qddr = np.empty(n)
    tau_r = np.empty(n)
    y = yf0.copy()
    m = m2 // 2
    reuse = cs[0] == 0.0           # stage 0 of substep 0 is the grid-point evaluation
    for k in range(Kg):
        YF[k, :] = y
        ok0 = prescribed_w(QR[k], QDR[k], QDDR[k], y, theta, wk, q, qd, tmp, TAU[k])
        for i in range(m):
            QDDF[k, i] = tmp[m + i]
        if k == Kg - 1:
            break
        for s in range(substeps):
            for st in range(ns):
                if reuse and s == 0 and st == 0:
                    if not ok0:
                        return k
                    for i in range(m2):
                        Ks[0, i] = tmp[i]
                    continue
                th = (s + cs[st]) / substeps
                for j in range(n):
                    qr[j] = (1.0 - th) * QR[k, j] + th * QR[k + 1, j]
                    qdr[j] = (1.0 - th) * QDR[k, j] + th * QDR[k + 1, j]
                    qddr[j] = (1.0 - th) * QDDR[k, j] + th * QDDR[k + 1, j]
                for i in range(m2):
                    acc = y[i]
                    for l in range(st):
                        a = A[st, l]
                        if a != 0.0:
                            acc += h * a * Ks[l, i]
                    tmp[i] = acc
                if not prescribed_w(qr, qdr, qddr, tmp, theta, wk, q, qd, Ks[st], tau_r):
                    return k
            for i in range(m2):
                acc = 0.0
                for st in range(ns):
                    acc += bw[st] * Ks[st, i]
                y[i] += h * acc
        if not all_finite(y):
            return k
    return Kg - 1
