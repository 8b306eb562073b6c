"""The robustness study of Paper E's vibration claim (Sec. E.6) over the self-motion manifold (beyond the thesis).

The CLIK of Fig. E.1 (:mod:`flexlib.control.redundancy`) drives the flexible model (E.8) from start configurations
along the self-motion manifold of x₀, both elbow families, for each method, projector reading and gravity on/off;
:func:`vibration_metrics` scores the runs and :func:`robustness_summary` / :func:`variance_decomposition` test
the claim that the kinetic-energy methods vibrate less as a hypothesis. The names are also importable from
:mod:`flexlib.control.redundancy` (as before the split).
"""
from __future__ import annotations

import numpy as np

from flexlib import lab
from flexlib.control.redundancy import (PROJECTORS, THESIS_T_END, THESIS_T_MOVE, THESIS_X0, THESIS_XF,
                                        CLIKResult, CLIKSettings, FlexAware, cartesian_quintic, clik, rigid_arm,
                                        self_motion, self_motion_range)

__all__ = ["joint_limits", "flexible_response", "vibration_metrics", "weak_vibration_frequency", "study_configs",
           "robustness_cases", "simulate_case", "run_case", "robustness_case", "robustness_group", "robustness_study",
           "robustness_summary", "variance_decomposition", "switched_modes_response", "residual_vibration",
           "bending_state"]


def joint_limits(arm) -> dict:
    """Link-side joint limits of the lab arm from the motor and gearbox data (Tables 4.2, 4.3).

    Parameters
    ----------
    arm : ArmParams
        Gear ratios, motor peak torques and rated speeds, gearbox maximum torques.

    Returns
    -------
    dict
        ``speed`` (rad/s) = rated motor speed / gear ratio (:func:`flexlib.lab.joint_speed_limits`); ``torque``
        (N m) = min(η x gear ratio x motor peak torque, gearbox maximum torque)
        (:func:`flexlib.lab.joint_torque_limits`; the gearbox limit binds at every joint of the lab arm).
    """
    return {"speed": lab.joint_speed_limits(arm), "torque": lab.joint_torque_limits(arm)}


def flexible_response(model, res: CLIKResult, *, method: str = "rk4", substeps: int = 1):
    """Flexible response (E.8) of the arm to the CLIK joint motion (Fig. E.1, Fig. E.5).

    Parameters
    ----------
    model : AssumedModesModel
        Flexible model; gravity on starts from the static equilibrium of q_f at the start configuration.
    res : CLIKResult
        Joint trajectories on a uniform grid.
    method : {"rk4", "rk8", "DOP853"}
        Integrator of ``model.simulate_prescribed``.
    substeps : int
        Fixed steps per output interval.

    Returns
    -------
    SimResult
    """
    return model.simulate_prescribed(res.t, res.q, res.qd, res.qdd, method=method, substeps=substeps)


def vibration_metrics(model, res: CLIKResult, sim, *, arm, t_move: float = THESIS_T_MOVE) -> dict:
    """Vibration, tracking and actuator metrics of one run (Figs. E.4, E.5; the metrics are beyond the thesis).

    ``e(t) = x_flex(t) - f(q_r(t))`` is the elastic end-effector offset. Residual vibration after the move is
    ``e(t) - e_s`` for ``t >= t_move`` with ``e_s`` the static offset at the final configuration (zero without
    gravity). Tip deflections are relative to their start value (the static sag when gravity is on).

    Parameters
    ----------
    model : AssumedModesModel
        The model that produced ``sim``.
    res : CLIKResult
        The CLIK run (joint motion, desired tip path).
    sim : SimResult
        Flexible response (:func:`flexible_response`).
    arm : ArmParams
        For the joint limits (Tables 4.2, 4.3).
    t_move : float
        End of the commanded move, s.

    Returns
    -------
    dict
        Scalars: ``ee_resid_rms``, ``ee_resid_peak``, ``ee_dev_peak``, ``ee_y_resid_p2p`` (m),
        ``track_rigid_max``, ``track_flex_rms`` (m), per joint i = 1..n ``w{i}_rms``, ``w{i}_peak`` (m),
        ``travel{i}`` (rad), ``qd{i}_peak`` (rad/s), ``qdd{i}_peak`` (rad/s²), ``tau{i}_peak`` (N m),
        ``tau{i}_ratio``, ``qd{i}_ratio`` (peak / limit), ``q{i}_final`` (rad).
    """
    n = model.n_links
    t = res.t
    x_flex = model.tip_positions(sim.q)[:, -1]
    e = x_flex - res.x
    if np.any(model.gravity_vector != 0):
        qf_s = model.static_equilibrium(res.q[-1])
        e_s = model.tip_positions(np.concatenate([res.q[-1], qf_s]))[-1] - res.x[-1]
    else:
        e_s = np.zeros(2)
    after = t >= t_move - 1e-12
    er = np.linalg.norm(e[after] - e_s, axis=1)
    w = model.tip_deflections(sim.q)
    w = w - w[0]
    lim = joint_limits(arm)
    tau = np.abs(sim.info["joint_torque"])
    out = {"ee_resid_rms": float(np.sqrt(np.mean(er**2))), "ee_resid_peak": float(er.max()),
           "ee_dev_peak": float(np.linalg.norm(e - e[0], axis=1).max()),
           "ee_y_resid_p2p": float(np.ptp(x_flex[after, 1])),
           "track_rigid_max": float(res.tracking_error.max()),
           "track_flex_rms": float(np.sqrt(np.mean(np.sum((res.x_des - x_flex) ** 2, axis=1))))}
    for i in range(n):
        k = i + 1
        out[f"w{k}_rms"] = float(np.sqrt(np.mean(w[:, i] ** 2)))
        out[f"w{k}_peak"] = float(np.abs(w[:, i]).max())
        out[f"travel{k}"] = float(np.sum(np.abs(np.diff(res.q[:, i]))))
        out[f"qd{k}_peak"] = float(np.abs(res.qd[:, i]).max())
        out[f"qdd{k}_peak"] = float(np.abs(res.qdd[:, i]).max())
        out[f"tau{k}_peak"] = float(tau[:, i].max())
        out[f"tau{k}_ratio"] = out[f"tau{k}_peak"] / float(lim["torque"][i])
        out[f"qd{k}_ratio"] = out[f"qd{k}_peak"] / float(lim["speed"][i])
        out[f"q{k}_final"] = float(res.q[-1, i])
    return out


def weak_vibration_frequency(arm, q, n_modes: int = 2) -> float:
    """Lowest clamped-mass eigenfrequency of the arm at configuration q (Hz): a weak-vibration criterion.

    Beyond the thesis (Sec. E.5 cites a weak-vibration configuration without numbers): the first frequency of the
    configuration-dependent modes of Paper C (:func:`flexlib.modes.arm_modes`, the exact form of the lookup of
    :class:`flexlib.modes.ModeTable`). A higher value means a stiffer, faster-decaying configuration.

    Parameters
    ----------
    arm : ArmParams
        The arm.
    q : array_like (3,)
        Joint angles, rad.
    n_modes : int
        Modes per link.

    Returns
    -------
    float
    """
    from flexlib.models import modes as _modes

    return float(min(np.min(md.freq_hz) for md in _modes.arm_modes(arm, np.asarray(q, dtype=float), n_modes)))


def study_configs(n_configs: int, x0=THESIS_X0, lengths=(1.5, 1.5, 1.5)) -> list[dict]:
    """Start configurations along the self-motion manifold of x0, both elbow families (Sec. E.5; beyond the thesis).

    ``n_configs // 2`` per family at the mid-points of equal sub-intervals of the φ range of
    :func:`self_motion_range` (the ends, where the families meet at q₂ = 0, are left out).

    Parameters
    ----------
    n_configs : int
        Even number >= 2.
    x0 : array_like (2,)
        Start tip position, m.
    lengths : array_like (3,)
        Link lengths, m.

    Returns
    -------
    list of dict
        ``config`` (label), ``elbow``, ``phi`` (rad), ``q0`` (tuple, rad).
    """
    from flexlib.checks import count

    n_configs = count("n_configs", n_configs, minimum=2)
    if n_configs % 2:
        raise ValueError(f"n_configs must be even (two elbow families), got {n_configs}")
    lo, hi = self_motion_range(x0, lengths)
    k = n_configs // 2
    phis = lo + (np.arange(k) + 0.5) / k * (hi - lo)
    out = []
    for elbow in (1, -1):
        for phi in phis:
            q0 = self_motion(x0, lengths, phi, elbow)
            out.append({"config": f"{'up' if elbow < 0 else 'dn'}{np.degrees(phi):+06.1f}", "elbow": elbow,
                        "phi": float(phi), "q0": tuple(float(v) for v in q0)})
    return out


def robustness_cases(configs, methods=("LMJA", "LMKE", "GMKE"), projectors=PROJECTORS,
                     gravities=(True, False), *, fast: bool = False) -> list[dict]:
    """Cases of the robustness study: configuration x method x projector x gravity (beyond the thesis).

    Parameters
    ----------
    configs : list of dict
        From :func:`study_configs`.
    methods : sequence of str
        Cases of :data:`METHODS`.
    projectors : sequence of str
        Projector readings.
    gravities : sequence of bool
        Gravity on/off.
    fast : bool
        Coarser output grid (2 ms) for quick runs.

    Returns
    -------
    list of dict
        Picklable case dicts for :func:`run_case`.
    """
    return [{**c, "method": m, "projector": p, "gravity": bool(g), "fast": bool(fast)}
            for c in configs for m in methods for p in projectors for g in gravities]


_MODEL_CACHE: dict = {}
_CLIK_CACHE: dict = {}
_FREQ_CACHE: dict = {}


def _model_for(q0, gravity, n_modes=2, payload_kg=2.0):
    from flexlib.models import amm

    key = (tuple(np.round(q0, 12)), bool(gravity), n_modes, payload_kg)
    if key not in _MODEL_CACHE:
        if len(_MODEL_CACHE) > 8:
            _MODEL_CACHE.clear()
        arm = lab.three_link_arm(payload_kg)
        _MODEL_CACHE[key] = (arm, amm.AssumedModesModel(arm, n_modes=n_modes, q_r0=np.asarray(q0),
                                                        gravity=None if gravity else (0.0, 0.0)))
    return _MODEL_CACHE[key]


def _clik_for(q0, method, projector, fast, arm, model):
    eff_proj = projector if method in ("LMKE", "LMEE") else "printed"    # LMJA, GMKE: both readings coincide
    key = (tuple(np.round(q0, 12)), method, eff_proj, fast, arm.payload_kg)
    if key not in _CLIK_CACHE:
        if len(_CLIK_CACHE) > 16:
            _CLIK_CACHE.clear()
        L = np.asarray(arm.length)
        des = cartesian_quintic(THESIS_X0, THESIS_XF, THESIS_T_MOVE)
        settings = CLIKSettings(method=method, projector=eff_proj)
        dt_out = 2e-3 if fast else 1e-3
        if method == "LMEE":
            res = clik(np.asarray(q0), des, THESIS_T_END, lengths=L, settings=settings, integrator="DOP853",
                       dt_out=dt_out, flex=FlexAware(model), rtol=1e-8, atol=1e-10)
        else:
            res = clik(np.asarray(q0), des, THESIS_T_END, lengths=L, settings=settings, rigid=rigid_arm(arm),
                       dt_out=dt_out)
        _CLIK_CACHE[key] = res
    return _CLIK_CACHE[key]


def simulate_case(q0, method: str, *, projector: str = "printed", gravity: bool = True, fast: bool = False):
    """CLIK (Fig. E.1, Sec. E.5 task) and the flexible response (E.8) of one start configuration and method.

    Models and CLIK runs are cached per process (the CLIK does not depend on gravity).

    Parameters
    ----------
    q0 : array_like (3,)
        Start configuration on the self-motion manifold of x0, rad.
    method : str
        One of :data:`METHODS`.
    projector : {"printed", "consistent"}
        Projector reading.
    gravity : bool
        Gravity on (static equilibrium start) or off.
    fast : bool
        2 ms output grid with two RK4 substeps instead of 1 ms.

    Returns
    -------
    res : CLIKResult
    sim : SimResult
    model : AssumedModesModel
    metrics : dict
        :func:`vibration_metrics`.
    """
    q0 = np.asarray(q0, dtype=float)
    arm, model = _model_for(q0, gravity)
    res = _clik_for(q0, method, projector, fast, arm, model)
    sim = flexible_response(model, res, substeps=2 if fast else 1)
    return res, sim, model, vibration_metrics(model, res, sim, arm=arm)


def run_case(case: dict) -> dict:
    """One case of the robustness study: CLIK (Fig. E.1) + flexible response (E.8) + metrics (beyond the thesis).

    Parameters
    ----------
    case : dict
        ``config``, ``q0``, ``method``, ``projector``, ``gravity`` (bool), optional ``fast``, ``phi``, ``elbow``.

    Returns
    -------
    dict
        The case labels, :func:`vibration_metrics`, and ``f_low_final_hz`` (the weak-vibration criterion at the
        final configuration).
    """
    res, sim, model, met = simulate_case(case["q0"], case["method"], projector=case["projector"],
                                         gravity=case["gravity"], fast=bool(case.get("fast", False)))
    labels = {k: case[k] for k in ("config", "method", "projector", "gravity")}
    labels.update(elbow=case.get("elbow", 0), phi_deg=float(np.degrees(case.get("phi", np.nan))))
    labels.update({f"q{i + 1}_start": float(v) for i, v in enumerate(case["q0"])})
    key = (model.arm, tuple(res.q[-1].tolist()))         # gravity on and off share the CLIK, so the final q
    if key not in _FREQ_CACHE:
        if len(_FREQ_CACHE) > 16:
            _FREQ_CACHE.clear()
        _FREQ_CACHE[key] = weak_vibration_frequency(model.arm, res.q[-1])
    return {**labels, **met, "f_low_final_hz": _FREQ_CACHE[key]}


def robustness_case(**case) -> dict:
    """:func:`run_case` in the keyword form of the shared sweep runner (beyond the thesis).

    Parameters
    ----------
    **case
        The case dict of :func:`robustness_cases` as keywords.

    Returns
    -------
    dict
        The results of :func:`run_case` without the case's own entries.
    """
    out = run_case(case)
    return {k: v for k, v in out.items() if k not in case}


def robustness_group(*, config: str, cases: list) -> dict:
    """The cases of one start configuration in one sweep task, so that they share its models and CLIK runs.

    Beyond the thesis. A configuration's cases need two models (gravity on and off) and one CLIK per method and
    projector reading (the CLIK does not depend on gravity); run in one process they are built once
    (:func:`simulate_case`'s caches) instead of once per worker that draws one of the cases.

    Parameters
    ----------
    config : str
        The configuration label (the sweep's cache key; every case carries it too).
    cases : list of dict
        The configuration's cases (:func:`robustness_cases`).

    Returns
    -------
    dict
        ``rows``: the :func:`robustness_case` results, in the order of ``cases``.
    """
    if any(c["config"] != config for c in cases):
        raise ValueError(f"every case of the group must have config {config!r}")
    return {"rows": [robustness_case(**c) for c in cases]}


def robustness_study(cases, *, scheduler=None, **kwargs):
    """Run the robustness cases and return one row per case (beyond the thesis; the claim of Sec. E.6 tested).

    Uses the shared Dask runner ``flexlib.sweep.run_sweep`` when it exists, else a plain loop.

    Parameters
    ----------
    cases : list of dict
        From :func:`robustness_cases`.
    scheduler : optional
        Passed to the sweep runner (address or client); ``"serial"`` forces the plain loop.
    **kwargs
        Further options of the sweep runner.

    Returns
    -------
    pandas.DataFrame
    """
    import importlib.util

    import pandas as pd

    cases = list(cases)
    # LMJA and GMKE are metric-consistent as printed: both projector readings are the same run, computed once
    def key(c):
        p = c["projector"] if c["method"] in ("LMKE", "LMEE") else "printed"
        return (c["config"], c["method"], p, bool(c["gravity"]))

    unique = {}
    for c in cases:
        unique.setdefault(key(c), {**c, "projector": key(c)[2]})
    todo = list(unique.values())
    if scheduler != "serial" and importlib.util.find_spec("flexlib.sweep") is not None:
        from flexlib.workbook import sweep

        kwargs.setdefault("progress", False)
        groups: dict = {}
        for c in todo:                       # one task per configuration (robustness_group)
            groups.setdefault(c["config"], []).append(c)
        tasks = [{"config": k, "cases": v} for k, v in groups.items()]
        try:
            done = sweep.run_sweep(robustness_group, tasks, scheduler=scheduler, name="E_robustness", **kwargs)
        except RuntimeError as exc:          # a local cluster that cannot start (e.g. an overloaded machine)
            if scheduler is not None:
                raise
            print(f"robustness_study: local Dask cluster failed ({exc}); running in-process instead")
            done = sweep.run_sweep(robustness_group, tasks, scheduler="synchronous", name="E_robustness", **kwargs)
        if not done["ok"].all():
            raise RuntimeError("robustness cases failed: " + "; ".join(done.loc[~done["ok"], "error"].astype(str)))
        done = pd.DataFrame([{**c, **r} for g in done.to_dict("records") for c, r in zip(g["cases"], g["rows"])])
    else:
        done = pd.DataFrame([run_case(c) for c in todo])
    by_key = {(r["config"], r["method"], r["projector"], bool(r["gravity"])): r for r in done.to_dict("records")}
    rows = [{**by_key[key(c)], "projector": c["projector"]} for c in cases]
    return pd.DataFrame(rows).drop(columns=["q0", "fast"], errors="ignore")


def robustness_summary(df, metric: str = "ee_resid_rms", baseline: str = "LMJA"):
    """Per method, gravity and projector: in how many configurations ``metric`` is below the baseline's, and the
    median and spread of the relative change (beyond the thesis: the Sec. E.6 claim as a hypothesis).

    Parameters
    ----------
    df : pandas.DataFrame
        Robustness table (:func:`robustness_study`).
    metric : str
        Column compared (lower is better).
    baseline : str
        Reference method (LMJA, (E.30)).

    Returns
    -------
    pandas.DataFrame
        Columns method, gravity, projector, n_configs, n_better, median_change, q25_change, q75_change,
        min_change, max_change (relative change (m - m_base) / m_base).
    """
    import pandas as pd

    base = df[df.method == baseline].set_index(["config", "gravity", "projector"])[metric]
    rows = []
    for (method, g, p), grp in df[df.method != baseline].groupby(["method", "gravity", "projector"]):
        b = base.loc[[(c, g, p) for c in grp.config]].to_numpy()
        ch = (grp[metric].to_numpy() - b) / b
        rows.append({"method": method, "gravity": g, "projector": p, "n_configs": len(ch),
                     "n_better": int(np.sum(ch < 0)), "median_change": float(np.median(ch)),
                     "q25_change": float(np.quantile(ch, 0.25)), "q75_change": float(np.quantile(ch, 0.75)),
                     "min_change": float(ch.min()), "max_change": float(ch.max())})
    return pd.DataFrame(rows)


def variance_decomposition(df, metric: str = "ee_resid_rms", log: bool = True):
    """Two-way decomposition of ``metric`` into method, configuration and interaction (beyond the thesis).

    For each (gravity, projector) slice, the sums of squares of a balanced two-way layout (rows: configurations,
    columns: methods) of ``log(metric)`` (or the metric itself): the share of the total variation explained by the
    method main effect, the configuration main effect, and the remainder.

    Parameters
    ----------
    df : pandas.DataFrame
        Robustness table.
    metric : str
        Column analysed.
    log : bool
        Analyse the logarithm (relative effects).

    Returns
    -------
    pandas.DataFrame
        gravity, projector, share_method, share_config, share_interaction.
    """
    import pandas as pd

    rows = []
    for (g, p), grp in df.groupby(["gravity", "projector"]):
        tab = grp.pivot_table(index="config", columns="method", values=metric)
        Y = np.log(tab.to_numpy()) if log else tab.to_numpy()
        mu = Y.mean()
        ss_m = Y.shape[0] * np.sum((Y.mean(axis=0) - mu) ** 2)
        ss_c = Y.shape[1] * np.sum((Y.mean(axis=1) - mu) ** 2)
        ss_t = np.sum((Y - mu) ** 2)
        rows.append({"gravity": g, "projector": p, "share_method": ss_m / ss_t, "share_config": ss_c / ss_t,
                     "share_interaction": (ss_t - ss_m - ss_c) / ss_t})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------- validity of the flexible model
def _deflection_grid(md, n_modes: int, n_x: int = 41):
    x = np.linspace(0.0, md.length, n_x)
    return x, md.phi(x)[:n_modes], md.dphi(x)[:n_modes], md.ddphi(x)[:n_modes]


def _project_link(old, new, n_modes: int, coords):
    """Least-squares coordinates in ``new`` modes of the deflection field ``sum coords_k old_k(x)`` (and slope)."""
    _, p_old, dp_old, _ = _deflection_grid(old, n_modes)
    _, p_new, dp_new, _ = _deflection_grid(new, n_modes)
    scale = old.length                                  # slopes weighted by the length: both terms in m
    A = np.vstack([p_new.T, scale * dp_new.T])
    b = np.concatenate([p_old.T @ coords, scale * (dp_old.T @ coords)])
    return np.linalg.lstsq(A, b, rcond=None)[0]


def switched_modes_response(arm, res: CLIKResult, *, gravity: bool = True, n_modes: int = 2,
                            switch_every_s: float = 0.01, t_move: float = THESIS_T_MOVE, substeps: int = 1) -> dict:
    """The flexible response (E.8) with configuration-dependent modes: a reference for the frozen-mode model.

    Beyond the thesis. :func:`flexible_response` integrates (E.8) with the clamped-mass modes of Paper C frozen at
    the start configuration (as Paper E does). Here the modes are re-evaluated at the current joint angles every
    ``switch_every_s`` during the move and once at its end (the final configuration, held after ``t_move``); at
    each switch the deflection field ``w_i(x)`` and its rate are carried into the new basis by least squares on 41
    points of each link (deflection and length-weighted slope), and (E.8) runs on from there (RK4 on the CLIK grid).

    Parameters
    ----------
    arm : ArmParams
        The arm (``lab.three_link_arm``).
    res : CLIKResult
        The joint motion (uniform grid).
    gravity : bool
        Gravity on (start from the static equilibrium) or off.
    n_modes : int
        Modes per link.
    switch_every_s : float
        Interval between basis switches during the move (s), > 0.
    t_move : float
        End of the move (s): the last switch, to the final configuration.
    substeps : int
        RK4 steps per grid interval (a third mode per link needs about 4 on the 1 ms grid).

    Returns
    -------
    dict
        ``x_flex`` (K, 2) end-effector position (m), ``w`` (K, n) tip deflections (m), ``models`` the
        assumed-modes models used, ``switch_times`` (s), ``e_static`` (2,) the static end-effector offset at the
        final configuration (m), ``projection_error`` the largest relative least-squares residual of a switch.
    """
    from flexlib.models import amm

    if not switch_every_s > 0:
        raise ValueError(f"switch_every_s must be > 0 s, got {switch_every_s!r}")
    t = res.t
    dt = float(t[1] - t[0])
    step = max(1, int(round(switch_every_s / dt)))
    k_move = int(np.searchsorted(t, t_move - 1e-12))
    starts = sorted(set(list(range(0, k_move, step)) + [k_move]))
    grav = None if gravity else (0.0, 0.0)
    n = arm.n_links
    x_flex = np.empty((t.size, 2))
    w = np.empty((t.size, n))
    models, qf0, qfd0, worst = [], None, None, 0.0
    bounds = starts + [t.size - 1]
    for j, k0 in enumerate(starts):
        k1 = bounds[j + 1]
        model = amm.AssumedModesModel(arm, n_modes=n_modes, q_r0=res.q[k0], gravity=grav)
        if models:                                    # carry the deflection field across the switch
            prev = models[-1]
            qf_old, qfd_old = last[n:].reshape(n, n_modes), last_d[n:].reshape(n, n_modes)
            qf0 = np.concatenate([_project_link(prev.modes[i], model.modes[i], n_modes, qf_old[i])
                                  for i in range(n)])
            qfd0 = np.concatenate([_project_link(prev.modes[i], model.modes[i], n_modes, qfd_old[i])
                                   for i in range(n)])
            for i in range(n):
                _, p_old, _, _ = _deflection_grid(prev.modes[i], n_modes)
                _, p_new, _, _ = _deflection_grid(model.modes[i], n_modes)
                ref = p_old.T @ qf_old[i]
                if np.abs(ref).max() > 1e-9:
                    worst = max(worst, float(np.abs(p_new.T @ qf0.reshape(n, n_modes)[i] - ref).max()
                                         / np.abs(ref).max()))
        sl_ = slice(k0, k1 + 1)
        sim = model.simulate_prescribed(t[sl_], res.q[sl_], res.qd[sl_], res.qdd[sl_], qf0=qf0, qfd0=qfd0,
                                        substeps=substeps)
        x_flex[sl_] = model.tip_positions(sim.q)[:, -1]
        w[sl_] = model.tip_deflections(sim.q)
        last, last_d = sim.q[-1], sim.qd[-1]
        models.append(model)
    final = models[-1]
    if gravity:
        qf_s = final.static_equilibrium(res.q[-1])
        e_s = final.tip_positions(np.concatenate([res.q[-1], qf_s]))[-1] - res.x[-1]
    else:
        e_s = np.zeros(2)
    return {"x_flex": x_flex, "w": w, "models": models, "switch_times": t[starts], "e_static": e_s,
            "projection_error": worst}


def residual_vibration(t, x_flex, x_rigid, w, e_static, *, t_move: float = THESIS_T_MOVE) -> dict:
    """The vibration metrics of :func:`vibration_metrics` from the end-effector and tip-deflection series.

    Beyond the thesis.

    Parameters
    ----------
    t : array_like (K,)
        Time (s).
    x_flex, x_rigid : array_like (K, 2)
        Flexible and rigid (f(q_r)) end-effector positions (m).
    w : array_like (K, n)
        Tip deflections (m).
    e_static : array_like (2,)
        Static end-effector offset at the final configuration (m).
    t_move : float
        End of the move (s).

    Returns
    -------
    dict
        ``ee_resid_rms``, ``ee_resid_peak`` (m) and per link ``w{i}_rms``, ``w{i}_peak`` (m, relative to the
        start value).
    """
    t, e = np.asarray(t), np.asarray(x_flex) - np.asarray(x_rigid)
    after = t >= t_move - 1e-12
    er = np.linalg.norm(e[after] - np.asarray(e_static), axis=1)
    w = np.asarray(w) - np.asarray(w)[0]
    out = {"ee_resid_rms": float(np.sqrt(np.mean(er ** 2))), "ee_resid_peak": float(er.max())}
    for i in range(w.shape[1]):
        out[f"w{i + 1}_rms"] = float(np.sqrt(np.mean(w[:, i] ** 2)))
        out[f"w{i + 1}_peak"] = float(np.abs(w[:, i]).max())
    return out


def bending_state(model, sim) -> dict:
    """Peak bending strain, stress and axial foreshortening of each link along a run (small-deflection check).

    Beyond the thesis. The assumed-modes model (E.7), (E.8) is a linear (Euler-Bernoulli, small-deflection) beam:
    its curvature is ``w''(x) = sum_k phi_k''(x) q_k`` and it neglects the axial shortening
    ``u = 1/2 int_0^l w'(x)^2 dx`` of the deflected link (second order in the slope). This reports both along the
    run, with the outer-fibre strain ``w'' h/2`` and the stress ``E w'' h/2``.

    Parameters
    ----------
    model : AssumedModesModel
        The model of ``sim`` (modes, ``arm.height``, ``arm.youngs_modulus``).
    sim : SimResult
        A run of ``model`` (``q`` holds the modal coordinates).

    Returns
    -------
    dict
        Per link (arrays of length n): ``strain_peak`` (-), ``stress_peak_pa`` (Pa), ``slope_peak_rad``,
        ``foreshortening_peak_m`` (m), ``w_over_l_peak`` (-).
    """
    n, nf = model.n_links, model.n_modes
    qf = np.asarray(sim.q)[:, n:].reshape(-1, n, nf)
    arm = model.arm
    out = {k: np.zeros(n) for k in ("strain_peak", "stress_peak_pa", "slope_peak_rad", "foreshortening_peak_m",
                                    "w_over_l_peak")}
    for i, md in enumerate(model.modes):
        x, p, dp, ddp = _deflection_grid(md, nf, 81)
        kappa = qf[:, i] @ ddp                          # (K, n_x)
        slope = qf[:, i] @ dp
        wx = qf[:, i] @ p
        dx = x[1] - x[0]
        short = 0.5 * (np.sum(slope ** 2, axis=1) - 0.5 * (slope[:, 0] ** 2 + slope[:, -1] ** 2)) * dx
        out["strain_peak"][i] = float(np.abs(kappa).max() * arm.height[i] / 2)
        out["stress_peak_pa"][i] = out["strain_peak"][i] * arm.youngs_modulus
        out["slope_peak_rad"][i] = float(np.abs(slope).max())
        out["foreshortening_peak_m"][i] = float(short.max())
        out["w_over_l_peak"][i] = float(np.abs(wx[:, -1]).max() / arm.length[i])
    return out
