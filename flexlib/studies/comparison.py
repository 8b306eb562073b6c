"""The benchmark Paper A asks for: LPM, AMM, FEM and TMM on the same structures (Sec. A.4; beyond the thesis).

Paper A (Secs. A.2.1.1-A.2.1.4) lists advantages and disadvantages of the four modelling methods without measuring
them and concludes that benchmarking "is challenging without the development of suitable benchmark tests". This
module measures them on three structures of the thesis:

==========  =================================================================================================
``B_beam``  the Paper B cantilever (Sec. B.3) with its tip body (``body_kg + camera_kg`` as a point mass);
``link3``   link 3 of the lab arm with its boundary masses at the straight configuration (Eqs. (C.69)-(C.73),
            Table C.3, m_p = 2 kg);
``arm``     the whole lab arm, straight, joints locked, hubs 2 and 3 and the 2 kg payload (Table C.2).
==========  =================================================================================================

Methods and their resolution ``n``:

* LPM (Paper B, Eqs. (B.9)-(B.18)): ``n`` rigid segments per link. The single beams use
  :class:`flexlib.lpm.LumpedBeam`; the arm uses :func:`lpm_chain_matrices`, the same spring rule (segment stiffness
  2 EI/L_s, series springs where segments meet, Eq. (B.10)) for a chain of different links with hub bodies
  (checked against ``LumpedBeam`` on one link in the tests).
* AMM (Paper C): ``n`` clamped-mass modes per link (:func:`flexlib.modes.link_modes`; the arm through
  :class:`flexlib.amm.AssumedModesModel` with the joints locked).
* FEM: ``n`` Hermite elements per link (:class:`flexlib.fem.Cantilever`, :mod:`flexlib.amm.fe_arm`).
* TMM (:mod:`flexlib.tmm`): no discretisation; the reference.

Measured: the first three natural frequencies (gravity pre-stress left out, as in the TMM and FE references) and
the static tip deflection under gravity (linear theory), each as the relative error against the TMM reference,
versus degrees of freedom. Cost is counted in DOF in the tables; wall times are measured by :func:`time_tmm_vs_fem`
(the A notebook prints and asserts the ratio of one run, no tracked table holds it) and ``benchmarks/bench_tmm.py``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl

from flexlib.lab import GRAVITY

__all__ = ["Structure", "structures", "reference", "lpm_chain_matrices", "lpm_result", "amm_result", "fem_result",
           "convergence", "winners", "fem_from_above", "time_tmm_vs_fem", "pulse_response", "method_evidence",
           "plot_convergence", "plot_pulse", "N_FREQ", "RESOLUTIONS", "ROUNDOFF_RTOL"]

#: Number of natural frequencies compared.
N_FREQ = 3
#: Relative eigen-solver round-off allowed when an FE frequency is compared with the TMM reference (the FE solve
#: of the finest meshes agrees with the TMM to ~1e-9; a frequency more than this below the reference is a real
#: under-estimate).
ROUNDOFF_RTOL = 1e-7
#: Resolutions per method (full run); the fast run uses every other entry.
RESOLUTIONS = {"LPM": (3, 4, 6, 8, 12, 16, 24, 32, 48, 64), "AMM": (1, 2, 3, 4, 5, 6),
               "FEM": (1, 2, 3, 4, 6, 8, 12)}


@dataclass(frozen=True)
class Structure:
    """One benchmark structure as uniform links with bodies (Sec. A.4 benchmark; beyond the thesis).

    Attributes
    ----------
    name : str
        ``"B_beam"``, ``"link3"`` or ``"arm"``.
    length, EI, rho_A : tuple of float
        Per link (m, N m^2, kg/m).
    joint_bodies : tuple of (mass, inertia)
        Bodies at joints 2..n (kg, kg m^2 about the joint).
    tip_mass, tip_inertia, tip_first_moment : float
        Body at the free end (kg, kg m^2 about the end, kg m).
    """

    name: str
    length: tuple
    EI: tuple
    rho_A: tuple
    joint_bodies: tuple
    tip_mass: float
    tip_inertia: float
    tip_first_moment: float = 0.0

    @property
    def n_links(self) -> int:
        """Number of links."""
        return len(self.length)

    def chain(self):
        """The structure as a :class:`flexlib.tmm.Chain` (beyond the thesis).

        Returns
        -------
        flexlib.tmm.Chain
        """
        from flexlib.models import tmm

        els = []
        for i in range(self.n_links):
            if i > 0:
                els.append(tmm.PointBody(*self.joint_bodies[i - 1]))
            els.append(tmm.Segment(self.length[i], self.EI[i], self.rho_A[i]))
        els.append(tmm.PointBody(self.tip_mass, self.tip_inertia, self.tip_first_moment))
        return tmm.Chain(tuple(els))


def structures() -> dict:
    """The three benchmark structures of the Paper A comparison (Sec. B.3, Table C.2, Eqs. (C.69)-(C.73)).

    Returns
    -------
    dict of Structure
    """
    from flexlib import lab
    from flexlib.models import modes

    beam = lab.paper_b_beam()
    test = lab.paper_b_test()
    arm = lab.three_link_arm(2.0)
    bm = modes.boundary_masses(arm, [0.0, 0.0, 0.0])[2]
    return {
        "B_beam": Structure("B_beam", (beam.length,), (beam.EI,), (beam.mass_per_length,), (),
                            test.body_kg + test.camera_kg, 0.0),
        "link3": Structure("link3", (arm.length[2],), (arm.EI[2],), (arm.rho_A[2],), (), bm.m_D, bm.J_D, bm.M_D),
        "arm": Structure("arm", tuple(arm.length), tuple(arm.EI), tuple(arm.rho_A),
                         tuple((arm.hub_masses_kg[i], arm.hub_inertias[i]) for i in (1, 2)),
                         arm.payload_kg, arm.payload_inertia),
    }


def reference(structure: Structure, n_freq: int = N_FREQ) -> dict:
    """TMM reference: first ``n_freq`` frequencies (Hz) and static tip deflection (m, down) (Sec. A.2.1.4).

    Parameters
    ----------
    structure : Structure
        The structure.
    n_freq : int
        Number of frequencies.

    Returns
    -------
    dict
        ``freq_hz`` (ndarray) and ``static_m`` (float).
    """
    ch = structure.chain()
    return {"freq_hz": ch.frequencies_hz(n_freq), "static_m": ch.static_tip_deflection(GRAVITY)}


# ------------------------------------------------------------------------------------------------------ LPM
def lpm_chain_matrices(structure: Structure, n_segments: int):
    """Linear LPM of a chain of links: M, K on absolute segment angles and the gravity vector (Eqs. (B.9)-(B.18)).

    Each link is cut into ``n_segments`` rigid segments of mass rho_A L_s and inertia m L_s^2/12; each segment has
    stiffness k = 2 EI / L_s (B.9); where two segments meet the springs act in series (B.10), at the wall the
    first segment's k acts alone. Joint bodies ride on the first segment of the next link, the tip body on the
    last segment. Linearised about the straight horizontal configuration.

    Parameters
    ----------
    structure : Structure
        The structure.
    n_segments : int
        Segments per link, >= 1.

    Returns
    -------
    M, K : ndarray (N, N)
        Mass (kg m^2) and stiffness (N m/rad) on the absolute angles.
    b : ndarray (N,)
        Gravity lever vector: the static equilibrium is ``K phi = -g b``.
    lever : ndarray (N,)
        Tip height per unit angle (``y_tip = lever @ phi``).
    """
    from flexlib.checks import count

    n = count("n_segments", n_segments)
    segs = []
    for i in range(structure.n_links):
        Ls = structure.length[i] / n
        for j in range(n):
            segs.append((i, j, Ls, structure.rho_A[i] * Ls, 2 * structure.EI[i] / Ls))
    N = len(segs)
    lever = np.array([s[2] for s in segs])
    M = np.zeros((N, N))
    b = np.zeros(N)

    def add_point(mass, seg, d):
        a = np.zeros(N)
        a[:seg] = lever[:seg]
        a[seg] = d
        M[:, :] += mass * np.outer(a, a)
        b[:] += mass * a

    for k, (i, j, Ls, m, _) in enumerate(segs):
        add_point(m, k, Ls / 2)
        M[k, k] += m * Ls**2 / 12
        if j == 0 and i > 0:
            mh, Jh = structure.joint_bodies[i - 1]
            add_point(mh, k, 0.0)
            M[k, k] += Jh
    add_point(structure.tip_mass, N - 1, lever[-1])
    M[N - 1, N - 1] += structure.tip_inertia
    if structure.tip_first_moment:
        raise ValueError("tip_first_moment must be 0 for the LPM chain (offset tip bodies not modelled)")
    kj = np.empty(N)
    kj[0] = segs[0][4]
    for k in range(1, N):
        k1, k2 = segs[k - 1][4], segs[k][4]
        kj[k] = k1 * k2 / (k1 + k2)
    T = np.eye(N) - np.eye(N, k=-1)
    K = T.T @ np.diag(kj) @ T
    return M, K, b, lever


def lpm_result(structure: Structure, n: int, n_freq: int = N_FREQ) -> dict:
    """LPM frequencies (Hz) and static tip deflection (m) with ``n`` segments per link (Eqs. (B.9)-(B.18)).

    Single beams use :class:`flexlib.lpm.LumpedBeam` (gravity pre-stress removed for the frequencies); the arm
    uses :func:`lpm_chain_matrices`.

    Parameters
    ----------
    structure : Structure
        The structure.
    n : int
        Segments per link.
    n_freq : int
        Number of frequencies.

    Returns
    -------
    dict
        ``freq_hz``, ``static_m``, ``dof``.
    """
    if structure.n_links == 1 and structure.tip_first_moment == 0.0:
        from flexlib.models.beam import Beam
        from flexlib.models.lpm import LumpedBeam

        beam = _uniform_beam(structure)
        del Beam
        lb0 = LumpedBeam(beam, n, tip_mass_kg=structure.tip_mass, tip_inertia=structure.tip_inertia, g=1e-12)
        lb = LumpedBeam(beam, n, tip_mass_kg=structure.tip_mass, tip_inertia=structure.tip_inertia)
        return {"freq_hz": lb0.natural_frequencies_hz(n_freq),
                "static_m": lb.static_tip_deflection(structure.tip_mass, linear=True), "dof": n}
    M, K, b, lever = lpm_chain_matrices(structure, n)
    w2 = sl.eigh(K, M, eigvals_only=True, subset_by_index=[0, n_freq - 1])
    phi = np.linalg.solve(K, -GRAVITY * b)
    return {"freq_hz": np.sqrt(w2) / (2 * math.pi), "static_m": float(-lever @ phi), "dof": M.shape[0]}


class _SectionStub:
    def __init__(self, area, second_moment):
        self.area, self.second_moment = area, second_moment


def _uniform_beam(structure: Structure):
    """A :class:`flexlib.beam.Beam` with the structure's rho_A and EI (unit density and modulus scaling)."""
    from flexlib.models.beam import Beam

    return Beam(structure.length[0], _SectionStub(structure.rho_A[0], structure.EI[0]), 1.0, 1.0)


# ------------------------------------------------------------------------------------------------------ AMM
def amm_result(structure: Structure, n: int, n_freq: int = N_FREQ) -> dict:
    """AMM frequencies and static tip deflection with ``n`` clamped-mass modes per link (Eqs. (C.20)-(C.66)).

    Single links: the modes of Eq. (C.39) are exact eigenfunctions, so the first ``n`` frequencies are exact by
    construction; the static deflection is the truncated modal sum ``sum_j phi_j(L) f_j / k_j`` with the gravity
    loads projected on the modes. The arm: :class:`flexlib.amm.AssumedModesModel` with locked joints
    (``K_ff x = w^2 M_ff x``, :func:`flexlib.amm.fe_arm.amm_locked_frequencies`) and ``K_ff q_f = -g_f`` for the
    static deflection, the tip height linearised by central differences.

    Parameters
    ----------
    structure : Structure
        The structure.
    n : int
        Modes per link.
    n_freq : int
        Number of frequencies.

    Returns
    -------
    dict
        ``freq_hz`` (NaN-free; fewer than ``n_freq`` entries when DOF < n_freq), ``static_m``, ``dof``.
    """
    from flexlib.models import modes

    if structure.n_links == 1:
        s = structure
        md = modes.link_modes(s.rho_A[0], s.EI[0], s.length[0], s.tip_mass, s.tip_inertia, s.tip_first_moment, n)
        x, wq = np.polynomial.legendre.leggauss(80)
        x, wq = 0.5 * s.length[0] * (x + 1), 0.5 * s.length[0] * wq
        phi = md.phi(x)
        load = -GRAVITY * (s.rho_A[0] * phi @ wq + s.tip_mass * md.phi_e + s.tip_first_moment * md.dphi_e)
        k = md.link_mass * md.omega**2
        static = -float(np.sum(md.phi_e * load / k))
        return {"freq_hz": md.freq_hz[:n_freq], "static_m": static, "dof": n}
    from flexlib import lab
    from flexlib.models.amm import AssumedModesModel
    from flexlib.models.amm.fe_arm import amm_locked_frequencies

    arm = lab.three_link_arm(2.0)
    model = AssumedModesModel(arm, n_modes=n, backend="python")
    nl = model.n_links
    f = amm_locked_frequencies(model, n_freq=min(n_freq, model.N - nl))
    q0 = np.zeros(model.N)
    Kff = model.stiffness[nl:, nl:]
    qf = np.linalg.solve(Kff, -model.gravity(q0)[nl:])
    eps = 1e-6
    Cq = np.empty(model.N - nl)
    for j in range(model.N - nl):
        e = np.zeros(model.N)
        e[nl + j] = eps
        Cq[j] = (model.tip_positions(q0 + e)[-1, 1] - model.tip_positions(q0 - e)[-1, 1]) / (2 * eps)
    return {"freq_hz": f, "static_m": float(-Cq @ qf), "dof": model.N - nl}


# ------------------------------------------------------------------------------------------------------ FEM
def _fem_arm(structure: Structure, ne: int, free_root: bool = False, root_inertia: float = 0.0):
    """Assembled Hermite FE matrices of the structure (clamped, or pinned with a free root slope)."""
    from flexlib.models.fem import beam_element_matrices, element_uniform_load

    nl = structure.n_links
    nodes = nl * ne + 1
    K = np.zeros((2 * nodes, 2 * nodes))
    M = np.zeros((2 * nodes, 2 * nodes))
    f = np.zeros(2 * nodes)
    for i in range(nl):
        le = structure.length[i] / ne
        Ke, Me = beam_element_matrices(le, structure.EI[i], structure.rho_A[i])
        fe = element_uniform_load(le, -structure.rho_A[i] * GRAVITY)
        for e in range(ne):
            a = 2 * (i * ne + e)
            K[a:a + 4, a:a + 4] += Ke
            M[a:a + 4, a:a + 4] += Me
            f[a:a + 4] += fe
    for i in range(1, nl):
        node = i * ne
        mh, Jh = structure.joint_bodies[i - 1]
        M[2 * node, 2 * node] += mh
        M[2 * node + 1, 2 * node + 1] += Jh
        f[2 * node] -= mh * GRAVITY
    M[-2, -2] += structure.tip_mass
    M[-1, -1] += structure.tip_inertia
    M[-2, -1] += structure.tip_first_moment
    M[-1, -2] += structure.tip_first_moment
    f[-2] -= structure.tip_mass * GRAVITY
    f[-1] -= structure.tip_first_moment * GRAVITY      # couple of the offset weight
    M[1, 1] += root_inertia
    keep = slice(1, None) if free_root else slice(2, None)
    return K[keep, keep], M[keep, keep], f[keep]


def fem_result(structure: Structure, n: int, n_freq: int = N_FREQ) -> dict:
    """FEM frequencies and static tip deflection with ``n`` Hermite elements per link (beyond the thesis).

    Parameters
    ----------
    structure : Structure
        The structure.
    n : int
        Elements per link, >= 1.
    n_freq : int
        Number of frequencies.

    Returns
    -------
    dict
        ``freq_hz``, ``static_m``, ``dof``.
    """
    from flexlib.checks import count

    n = count("n", n)
    K, M, f = _fem_arm(structure, n)
    k = min(n_freq, K.shape[0])
    w2 = sl.eigh(K, M, eigvals_only=True, subset_by_index=[0, k - 1])
    u = np.linalg.solve(K, f)
    return {"freq_hz": np.sqrt(w2) / (2 * math.pi), "static_m": float(-u[-2]), "dof": K.shape[0]}


# --------------------------------------------------------------------------------------------- convergence
def convergence(fast: bool = False, n_freq: int = N_FREQ):
    """Error against the TMM reference versus DOF for every structure, method and resolution (Sec. A.4 benchmark).

    Beyond the thesis.

    Parameters
    ----------
    fast : bool
        Every other resolution only (for the test run).
    n_freq : int
        Number of frequencies compared.

    Returns
    -------
    pandas.DataFrame
        ``structure, method, n, dof, f1_hz.., err_f1.., max_err_f, err_static`` (relative errors; rows only where
        the model has at least ``n_freq`` DOF).
    """
    import pandas as pd

    rows = []
    runners = {"LPM": lpm_result, "AMM": amm_result, "FEM": fem_result}
    for name, s in structures().items():
        ref = reference(s, n_freq)
        rows.append({"structure": name, "method": "TMM", "n": 0, "dof": 0,
                     **{f"f{j + 1}_hz": ref["freq_hz"][j] for j in range(n_freq)},
                     **{f"err_f{j + 1}": 0.0 for j in range(n_freq)}, "max_err_f": 0.0,
                     "static_m": ref["static_m"], "err_static": 0.0})
        for method, run in runners.items():
            res = RESOLUTIONS[method]
            if method == "AMM" and s.n_links > 1:
                res = (1, 2, 3)           # generated assumed-modes code exists for n_f <= 3
            if fast:
                res = res[::2]
            for n in res:
                out = run(s, n, n_freq)
                if len(out["freq_hz"]) < n_freq:
                    continue
                err = np.abs(out["freq_hz"] / ref["freq_hz"] - 1)
                rows.append({"structure": name, "method": method, "n": n, "dof": out["dof"],
                             **{f"f{j + 1}_hz": out["freq_hz"][j] for j in range(n_freq)},
                             **{f"err_f{j + 1}": err[j] for j in range(n_freq)}, "max_err_f": float(err.max()),
                             "static_m": out["static_m"],
                             "err_static": abs(out["static_m"] / ref["static_m"] - 1)})
    return pd.DataFrame(rows)


def winners(conv, tol: float = 0.01):
    """Fewest DOF with which each method reaches ``tol`` on every compared quantity, per structure.

    Beyond the thesis (the benchmark asked for in Sec. A.4).

    Parameters
    ----------
    conv : pandas.DataFrame
        From :func:`convergence`.
    tol : float
        Relative error threshold (default 1 %).

    Returns
    -------
    pandas.DataFrame
        ``structure, method, dof_freq, dof_static, dof_both, n_both`` (empty string: not reached in the run) and
        ``best`` (the method(s) with the fewest DOF for both, ties joined by " = "; TMM excluded as the
        reference).
    """
    import pandas as pd

    rows = []
    for (s, m), g in conv[conv["method"] != "TMM"].groupby(["structure", "method"], sort=False):
        g = g.sort_values("dof")

        def first(mask):
            hit = g[mask]
            return (int(hit["dof"].iloc[0]), int(hit["n"].iloc[0])) if len(hit) else ("", "")

        df, _ = first(g["max_err_f"] <= tol)
        ds, _ = first(g["err_static"] <= tol)
        db, nb = first((g["max_err_f"] <= tol) & (g["err_static"] <= tol))
        rows.append({"structure": s, "method": m, "dof_freq": df, "dof_static": ds, "dof_both": db, "n_both": nb})
    out = pd.DataFrame(rows)
    best = {}
    for s, g in out.groupby("structure", sort=False):
        ok = g[g["dof_both"] != ""]
        if len(ok):
            d = ok["dof_both"].astype(int)
            best[s] = " = ".join(ok.loc[d == d.min(), "method"])     # ties are listed
        else:
            best[s] = ""
    out["best"] = out["structure"].map(best)
    return out


def fem_from_above(conv, rtol: float = ROUNDOFF_RTOL) -> dict:
    """Does the FEM converge to the TMM reference from above (a stiffer model), on signed errors?

    Beyond the thesis (the evidence for the FEM disadvantage (a) of Sec. A.2.1.3, "an over-estimated stiffness
    matrix"). With consistent mass matrices the Rayleigh-Ritz bound puts every FE frequency at or above the exact
    one, and refining the mesh lowers it. Both are tested on the signed relative error
    ``f_FEM / f_TMM - 1`` recomputed from the frequencies (``conv``'s ``err_f*`` columns are absolute values):

    ==============  =============================================================================================
    ``above``       every FE frequency of every run is at least ``-rtol`` (eigen-solver round-off) above the TMM;
    ``decreasing``  per structure and frequency, the signed error does not grow as elements are added (to
                    ``rtol``).
    ==============  =============================================================================================

    Either can fail: an FE model with lumped masses, a wrong element matrix or a wrong reference gives frequencies
    below the reference or errors that do not shrink (``tests/test_comparison.py`` builds such tables).

    Parameters
    ----------
    conv : pandas.DataFrame
        From :func:`convergence` (``structure, method, n, f1_hz..``; one ``TMM`` row per structure).
    rtol : float
        Relative round-off tolerance.

    Returns
    -------
    dict
        ``above`` (bool), ``decreasing`` (bool), ``min_signed_err`` (float, the most negative signed error),
        ``max_signed_err`` (float) and ``signed`` (DataFrame: ``structure, n, dof, s1..`` signed errors).
    """
    import pandas as pd

    cols = [c for c in conv.columns if c.startswith("f") and c.endswith("_hz")]
    ref = conv[conv["method"] == "TMM"].set_index("structure")
    fe = conv[conv["method"] == "FEM"].sort_values(["structure", "n"])
    if fe.empty:
        raise ValueError("conv has no FEM rows")
    missing = set(fe["structure"]) - set(ref.index)
    if missing:
        raise ValueError(f"conv has no TMM reference for {sorted(missing)}")
    signed = pd.DataFrame({"structure": fe["structure"].to_numpy(), "n": fe["n"].to_numpy(),
                           "dof": fe["dof"].to_numpy()})
    for j, c in enumerate(cols):
        signed[f"s{j + 1}"] = fe[c].to_numpy() / ref.loc[fe["structure"], c].to_numpy() - 1.0
    s_cols = [f"s{j + 1}" for j in range(len(cols))]
    vals = signed[s_cols].to_numpy()
    above = bool(np.all(vals >= -rtol))
    decreasing = all(bool(np.all(np.diff(g[c].to_numpy()) <= rtol)) for _, g in signed.groupby("structure")
                     for c in s_cols)
    return {"above": above, "decreasing": decreasing, "min_signed_err": float(vals.min()),
            "max_signed_err": float(vals.max()), "signed": signed}


def time_tmm_vs_fem(win, repeat: int = 5) -> "pandas.DataFrame":
    """Wall time of the TMM frequency root search against the FE eigen-solve, in one run (beyond the thesis).

    For each structure: the TMM reference (:func:`reference`: bracketed roots of the frequency determinant,
    Wittrick-Williams certified, plus the static deflection) against the FEM (:func:`fem_result`: assembly, one
    generalised eigen-solve and one static solve) at the resolution that reaches 1 % on frequencies and statics
    (``win``'s ``n_both``). The best of ``repeat`` runs each, after one warm-up call. The ratio, not the
    milliseconds, is the result: both run in the same process moments apart. Nothing here is written to a
    tracked table (wall times vary from run to run); the A notebook prints and asserts the ratio.

    This times frequency root-finding only. The claim of Sec. A.2.1.4 (d), that small matrices "significantly
    increase the computational speed" [67], is about the discrete-time TMM (DT-TMM) for multibody time-domain
    simulation, which the workbook does not implement.

    Parameters
    ----------
    win : pandas.DataFrame
        From :func:`winners`.
    repeat : int
        Timed runs per method (the best counts).

    Returns
    -------
    pandas.DataFrame
        ``structure, n_fem, dof_fem, tmm_ms, fem_ms, ratio`` (ratio = TMM time / FEM time).
    """
    import time

    import pandas as pd

    if repeat < 1:
        raise ValueError(f"repeat must be >= 1, got {repeat}")

    def best(fn):
        fn()
        out = float("inf")
        for _ in range(repeat):
            t0 = time.perf_counter()
            fn()
            out = min(out, time.perf_counter() - t0)
        return out

    w = win.set_index(["structure", "method"])
    rows = []
    for name, s in structures().items():
        if (name, "FEM") not in w.index or w.loc[(name, "FEM"), "n_both"] == "":
            continue
        n = int(w.loc[(name, "FEM"), "n_both"])
        t_tmm = best(lambda: reference(s))
        t_fem = best(lambda: fem_result(s, n))
        rows.append({"structure": name, "n_fem": n, "dof_fem": int(w.loc[(name, "FEM"), "dof_both"]),
                     "tmm_ms": 1e3 * t_tmm, "fem_ms": 1e3 * t_fem, "ratio": t_tmm / t_fem})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------------------- dynamic case
def pulse_response(n_modes: int = 3, n_elements: int = 12, t_end: float = 2.0, dt: float = 1e-3,
                   torque_nm: float = 20.0, pulse_s: float = 0.05):
    """Tip response of the straight arm to a joint-1 torque pulse, AMM versus FEM (beyond the thesis).

    Joints 2 and 3 locked, joint 1 free (hub inertia J_h1), no gravity, no damping; both models linear about the
    straight configuration (AMM: :func:`flexlib.amm.analysis.linearize` of Eq. (C.60); FEM: Hermite elements with
    a free root slope). Integrated exactly for the piecewise-constant input (zero-order hold).

    Parameters
    ----------
    n_modes : int
        Assumed modes per link (1..3).
    n_elements : int
        FE elements per link.
    t_end : float
        Duration (s).
    dt : float
        Output step (s).
    torque_nm : float
        Pulse height (N m).
    pulse_s : float
        Pulse length (s).

    Returns
    -------
    dict
        ``t`` (s), ``y_amm``, ``y_fem`` (tip displacement normal to the arm, m).
    """
    import control

    from flexlib import lab
    from flexlib.models.amm import AssumedModesModel
    from flexlib.models.amm.analysis import linearize

    arm = lab.three_link_arm(2.0)
    model = AssumedModesModel(arm, n_modes=n_modes, gravity=(0.0, 0.0), structural_damping=False, backend="python")
    sys_a, _ = linearize(model, np.zeros(model.N), inputs=(0,), outputs="tip_y", locked=(1, 2))
    s = structures()["arm"]
    K, M, _ = _fem_arm(s, n_elements, free_root=True, root_inertia=arm.hub_inertias[0])
    nd = K.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((nd, nd)), np.eye(nd)], [-Minv @ K, np.zeros((nd, nd))]])
    Bq = np.zeros(nd)
    Bq[0] = 1.0                                   # torque on the root slope (joint 1)
    B = np.r_[np.zeros(nd), Minv @ Bq][:, None]
    C = np.zeros((1, 2 * nd))
    C[0, nd - 2] = 1.0                            # end-point displacement
    sys_f = control.ss(A, B, C, 0)
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    u = np.where(t < pulse_s - 1e-12, torque_nm, 0.0)
    out = []
    for sysc in (sys_a, sys_f):
        sysd = control.c2d(sysc, dt, method="zoh")
        out.append(np.asarray(control.forced_response(sysd, T=t, U=u).outputs).ravel())
    return {"t": t, "y_amm": out[0], "y_fem": out[1]}


def method_evidence(conv, win):
    """The review's advantages/disadvantages of LPM, AMM, FEM, TMM beside the measured evidence (Sec. A.2.1).

    Beyond the thesis.

    Parameters
    ----------
    conv : pandas.DataFrame
        From :func:`convergence`.
    win : pandas.DataFrame
        From :func:`winners`.

    Returns
    -------
    pandas.DataFrame
        ``method, kind, item, statement, evidence, verdict``.
    """
    import pandas as pd

    from . import review

    props = review.method_properties()
    props = props[props["method"].isin(["LPM", "AMM", "FEM", "TMM"])]
    w = win.set_index(["structure", "method"])

    def dof(s, m, col="dof_both"):
        v = w.loc[(s, m), col] if (s, m) in w.index else ""
        return "not reached" if v == "" else str(v)

    lpm_err = conv[(conv["method"] == "LPM")].groupby("structure")["max_err_f"].min()
    up = fem_from_above(conv)
    fem_ok = up["above"] and up["decreasing"]
    ev = {
        ("LPM", "disadvantage", "a"): (
            "DOF to reach 1 % (frequencies and static): " + ", ".join(f"{s} {dof(s, 'LPM')}" for s in
                                                                      ("B_beam", "link3", "arm"))
            + f"; versus FEM {', '.join(dof(s, 'FEM') for s in ('B_beam', 'link3', 'arm'))}",
            "agrees"),
        ("LPM", "disadvantage", "b"): ("the stiffness rule 2EI/L_s (B.9) needs no identification here; with it the "
                                       "LPM converges (best max error " + ", ".join(
                                           f"{s} {lpm_err[s]:.1e}" for s in lpm_err.index) + ")",
                                       "not measurable here (identification is Paper B's topic)"),
        ("AMM", "advantage", "b"): ("AMM DOF to reach 1 %: " + ", ".join(f"{s} {dof(s, 'AMM')}" for s in
                                                                         ("B_beam", "link3", "arm")),
                                    "agrees"),
        ("AMM", "advantage", "a"): ("single links: the clamped-mass frequencies are the model's own constants "
                                    "(exact by construction)", "agrees"),
        ("FEM", "advantage", "a"): ("FE DOFs are nodal displacements and slopes", "agrees (by construction)"),
        ("FEM", "disadvantage", "a"): (
            f"signed error f_FEM/f_TMM - 1 of the first {N_FREQ} frequencies, every run: at or above the reference "
            f"(to {ROUNDOFF_RTOL:.0e}, round-off): {up['above']}; shrinking as elements are added: "
            f"{up['decreasing']} (largest {up['max_signed_err']:.1e})",
            "agrees on the stiffness (FE frequencies converge from above); the closed-loop instability is not "
            "measurable here" if fem_ok else "contradicts: FE frequencies do not converge from above"),
        ("FEM", "disadvantage", "b"): ("FEM DOF to reach 1 %: " + ", ".join(f"{s} {dof(s, 'FEM')}" for s in
                                                                            ("B_beam", "link3", "arm")),
                                       "agrees: more DOF than AMM for the same accuracy"),
        ("FEM", "disadvantage", "c"): ("frequencies come from an eigen-solve of the assembled matrices",
                                       "agrees"),
        ("TMM", "advantage", "d"): ("matrices stay 4x4 whatever the number of elements; the speed-up is claimed "
                                    "for the discrete-time TMM in multibody time-domain simulation [67], which the "
                                    "workbook does not implement. For frequency root-finding the A notebook times "
                                    "the TMM against the FE eigen-solve in the same run (time_tmm_vs_fem; ratio "
                                    "printed and asserted there, not tabled: wall times vary)",
                                    "agrees on matrix size; speed of DT-TMM simulation not measurable here"),
        ("TMM", "advantage", "a"): ("no truncation: the TMM gives every requested frequency exactly (certified by "
                                    "the Wittrick-Williams count)", "agrees"),
        ("TMM", "disadvantage", "text2"): ("the comparison's dynamic case uses AMM and FEM; the TMM here gives "
                                           "frequencies and statics only", "agrees"),
        ("TMM", "disadvantage", "a"): ("joints locked: gross motion is not part of the benchmark",
                                       "not measurable here"),
    }
    rows = []
    for _, r in props.iterrows():
        e, v = ev.get((r["method"], r["kind"], r["item"]), ("", "not measurable here"))
        rows.append({"method": r["method"], "kind": r["kind"], "item": r["item"], "statement": r["statement"],
                     "evidence": e, "verdict": v})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------------------------- figures
def plot_convergence(conv):
    """Figure: relative error against the TMM reference versus DOF, per structure and method (beyond the thesis).

    Parameters
    ----------
    conv : pandas.DataFrame
        From :func:`convergence`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    names = list(dict.fromkeys(conv["structure"]))
    fig, axes = plt.subplots(2, len(names), figsize=(4.0 * len(names), 6.5), sharey="row")
    marks = {"LPM": "o-", "AMM": "s-", "FEM": "^-"}
    for j, s in enumerate(names):
        for i, (col, label) in enumerate((("max_err_f", f"max rel. error, f1..f{N_FREQ}"),
                                          ("err_static", "rel. error, static tip deflection"))):
            ax = axes[i, j]
            for m, style in marks.items():
                g = conv[(conv["structure"] == s) & (conv["method"] == m)]
                ax.loglog(g["dof"], np.maximum(g[col], 1e-16), style, label=m, ms=4)
            ax.axhline(0.01, color="0.5", lw=0.8, ls="--")
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xticks([3, 10, 30, 100])
            ax.xaxis.set_major_formatter(ScalarFormatter())
            ax.set_xlabel("degrees of freedom (-)")
            ax.set_ylabel(label + " (-)")
            ax.set_title(s)
    axes[0, 0].legend()
    fig.tight_layout()
    return fig


def plot_pulse(t, y_ref, responses: dict):
    """Figure: tip response to the torque pulse and its error against the reference over time (beyond the thesis).

    Parameters
    ----------
    t : ndarray
        Time (s).
    y_ref : ndarray
        Reference tip displacement (m).
    responses : dict
        ``{label: y}`` to compare.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    a1.plot(t, 1e3 * y_ref, "k", lw=1.2, label="reference")
    scale = np.abs(y_ref).max()
    for lab_, y in responses.items():
        a1.plot(t, 1e3 * y, lw=0.8, label=lab_)
        a2.semilogy(t, np.maximum(np.abs(y - y_ref) / scale, 1e-12), lw=0.8, label=lab_)
    a1.set_ylabel("tip displacement (mm)")
    a2.set_ylabel("|error| / max|y_ref| (-)")
    a2.set_xlabel("time (s)")
    a1.legend()
    fig.tight_layout()
    return fig
