"""The benchmark's grids, tables and figures (Beyond the thesis: Paper A's call for benchmark tests).

``FULL_GRID`` is what ``python -m flexlib.studies.benchmark`` (``make benchmark``) runs; ``FAST_GRID`` is the reduced grid
the Paper A notebook runs in fast mode. :func:`notebook_grid` reads the full results table when it exists;
:func:`figures` draws the heat map (metric × controller × task), the Pareto plot (settling vs peak torque) and
the time responses of the best and worst case.
"""
from __future__ import annotations

import numpy as np

from flexlib.checks import count
from flexlib.config import fast_mode
from flexlib.workbook.plotting import figure_path, use_style

from .runner import TIMING_COLUMNS, TRUTHS, run_grid, simulate_case

__all__ = ["FULL_GRID", "FAST_GRID", "ROBUST_GRID", "TABLE_NAME", "ROBUST_TABLE_NAME", "results_path",
           "robustness_path", "notebook_grid", "figures", "best_and_worst", "summary", "unstable_cases"]

FULL_GRID = {"controllers": ["pd", "cascade", "cascade_comp", "zv", "zvd", "ct", "lqr", "composite", "mpc"],
             "tasks": ["joint_large", "cart_short", "tip_impulse", "circle"],
             "payloads": [0.0, 1.0, 2.0],
             "configs": ["D_start", "horizontal", "raised", "folded"]}
FAST_GRID = {"controllers": ["pd", "cascade", "cascade_comp", "zv", "ct", "lqr"],
             "tasks": ["joint_small"],
             "payloads": [2.0],
             "configs": ["D_start"]}
ROBUST_GRID = {"controllers": FULL_GRID["controllers"], "tasks": ["joint_large"], "payloads": [0.0, 1.0, 2.0],
               "configs": ["D_start"], "truth": [t for t in TRUTHS if t != "nominal"]}
TABLE_NAME = "A.benchmark_results"
ROBUST_TABLE_NAME = "A.benchmark_robustness"

HEAT_METRICS = ("final_error_m", "residual_rms_m", "vibration_settling_s", "tracking_rms_m", "peak_torque_ratio",
                "energy_j")


def results_path():
    """Path of the full results table (``figures/A/table_A.benchmark_results.csv``).

    Returns
    -------
    Path
        Beyond the thesis.
    """
    return figure_path(TABLE_NAME, kind="table", suffix=".csv")


def robustness_path():
    """Path of the robustness table (``figures/A/table_A.benchmark_robustness.csv``, written by ``make benchmark``).

    Returns
    -------
    Path
        Beyond the thesis.
    """
    return figure_path(ROBUST_TABLE_NAME, kind="table", suffix=".csv")


def notebook_grid(fast=None):
    """The benchmark table for the Paper A notebook: the full results when written, else a reduced grid.

    Parameters
    ----------
    fast : bool or None
        Fast mode (default :func:`flexlib.fast_mode`). In fast mode, or when the full table does not exist, the
        reduced :data:`FAST_GRID` is run in-process (about 30 s).

    Returns
    -------
    pandas.DataFrame
        One row per case (Beyond the thesis).
    """
    import pandas as pd

    fast = fast_mode() if fast is None else bool(fast)
    path = results_path()
    if not fast and path.exists():
        return pd.read_csv(path)
    df = run_grid(**FAST_GRID, scheduler="synchronous", name="benchmark_fast", progress=False)
    return df.drop(columns=list(TIMING_COLUMNS), errors="ignore")


def summary(df):
    """Median of each metric per controller and task (stable, ok cases), a tidy pivot for tables.

    Parameters
    ----------
    df : pandas.DataFrame
        Results table.

    Returns
    -------
    pandas.DataFrame
        Beyond the thesis.
    """
    ok = df[df["ok"] & df["stable"].astype(bool)]
    return ok.groupby(["task", "controller"])[list(HEAT_METRICS)].median().reset_index()


def unstable_cases(df, refine: int = 4):
    """The cases that did not stay bounded, each re-run with a finer plant integration to say who is at fault.

    A case is re-run with the plant's RK4 sub-steps multiplied by ``refine`` (same controller, same 1 kHz sampling
    and hold). If it is still unbounded, the sampled-data closed loop itself is unstable: the *controller* is at
    fault. If it then stays bounded, the instability was numerical: the *integrator* is at fault.

    Parameters
    ----------
    df : pandas.DataFrame
        Results table (:func:`flexlib.benchmark.run_grid` or the saved CSV).
    refine : int
        Factor (>= 2) on the plant's sub-steps in the re-run.

    Returns
    -------
    pandas.DataFrame
        One row per unstable (or failed) case: controller, task, payload_kg, config, truth, ``error`` (a failed
        case's message), ``stable_refined`` (bounded in the re-run) and ``fault`` (``"controller"``,
        ``"integrator"`` or ``"error"`` for a case that raised). Beyond the thesis.
    """
    import pandas as pd

    refine = count("refine", refine, minimum=2)
    bad = df[~(df["ok"].astype(bool) & df["stable"].fillna(False).astype(bool))]
    rows = []
    for _, row in bad.iterrows():
        truth = row["truth"] if isinstance(row.get("truth"), str) else "nominal"
        rec = {k: row[k] for k in ("controller", "task", "payload_kg", "config")}
        rec["truth"] = truth
        rec["error"] = row["error"] if isinstance(row.get("error"), str) else ""
        if not bool(row["ok"]):
            rec.update(stable_refined=False, fault="error")
        else:
            sim = simulate_case(row["controller"], row["task"], float(row["payload_kg"]), row["config"],
                                truth=truth, substep_factor=refine)
            rec["stable_refined"] = bool(sim["stable"])
            rec["fault"] = "integrator" if sim["stable"] else "controller"
        rows.append(rec)
    cols = ["controller", "task", "payload_kg", "config", "truth", "error", "stable_refined", "fault"]
    return pd.DataFrame(rows, columns=cols)


def best_and_worst(df, task: str | None = None):
    """The best and worst stable case by residual vibration RMS (first task with moves if ``task`` is None).

    Parameters
    ----------
    df : pandas.DataFrame
        Results table.
    task : str, optional
        Restrict to one task.

    Returns
    -------
    tuple of dict
        (best row, worst row) as dicts (Beyond the thesis).
    """
    ok = df[df["ok"] & df["stable"].astype(bool)]
    if task is not None:
        ok = ok[ok["task"] == task]
    ok = ok.sort_values(["residual_rms_m", "controller", "task", "config", "payload_kg"], kind="mergesort")
    return ok.iloc[0].to_dict(), ok.iloc[-1].to_dict()


def figures(df) -> dict:
    """Heat map, settling-vs-torque plot, error-vs-vibration trade-off and best/worst responses of a results table.

    Parameters
    ----------
    df : pandas.DataFrame
        Results table (:func:`flexlib.benchmark.run_grid` or the saved CSV).

    Returns
    -------
    dict
        ``{"A.benchmark_heatmap": Figure, "A.benchmark_pareto": Figure, "A.benchmark_tradeoff": Figure,
        "A.benchmark_responses": Figure}`` (Beyond the thesis).
    """
    import matplotlib.pyplot as plt

    use_style()
    out = {}
    summ = summary(df)
    tasks = list(dict.fromkeys(df["task"]))
    ctrls = list(dict.fromkeys(df["controller"]))
    fig, axes = plt.subplots(1, len(HEAT_METRICS), figsize=(3.0 * len(HEAT_METRICS), 0.45 * len(ctrls) + 2.2),
                             sharey=True)
    for ax, metric in zip(np.atleast_1d(axes), HEAT_METRICS):
        piv = summ.pivot(index="controller", columns="task", values=metric).reindex(index=ctrls, columns=tasks)
        vals = piv.to_numpy(dtype=float)
        # colour: rank within each task column (lower is better), numbers: the median value
        rank = np.full_like(vals, np.nan)
        for j in range(vals.shape[1]):
            col = vals[:, j]
            good = np.isfinite(col)
            if good.any():
                r = np.argsort(np.argsort(col[good]))
                rank[good, j] = r / max(1, good.sum() - 1)
        ax.imshow(rank, cmap="RdYlGn_r", vmin=0, vmax=1, aspect="auto")
        for (i, j), v in np.ndenumerate(vals):
            ax.text(j, i, "—" if not np.isfinite(v) else f"{v:.3g}", ha="center", va="center", fontsize=6)
        ax.set_xticks(range(len(tasks)), tasks, rotation=45, ha="right", fontsize=7)
        ax.set_yticks(range(len(ctrls)), ctrls, fontsize=7)
        ax.set_title(metric, fontsize=8)
    fig.suptitle("Benchmark medians over payloads and start configurations (colour: rank within the task)",
                 fontsize=9)
    fig.tight_layout()
    out["A.benchmark_heatmap"] = fig

    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    ok = df[df["ok"] & df["stable"].astype(bool) & (df["task"] != "circle")]
    for c in ctrls:
        sub = ok[ok["controller"] == c]
        st = sub["vibration_settling_s"].to_numpy(dtype=float)
        ax.scatter(sub["peak_torque_ratio"], np.where(np.isfinite(st), st, np.nan), s=12, label=c, alpha=0.75)
    ax.set_xlabel("peak torque / joint limit (-)")
    ax.set_ylabel("vibration settling time to 1 mm (s)")
    ax.set_title("Settling time vs peak torque (point-to-point and impulse tasks)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    out["A.benchmark_pareto"] = fig

    # the trade-off the benchmark asks about: static error vs residual vibration, coloured by the peak torque
    fig, ax = plt.subplots(figsize=(6.0, 4.4))
    ok_all = df[df["ok"] & df["stable"].astype(bool)]
    med = ok_all.groupby("controller")[["final_error_m", "residual_rms_m", "peak_torque_ratio"]].median()
    med = med.reindex([c for c in ctrls if c in med.index])
    sc = ax.scatter(1e3 * med["final_error_m"], 1e3 * med["residual_rms_m"], c=med["peak_torque_ratio"],
                    cmap="viridis", vmin=0, vmax=1, s=60, edgecolors="k", linewidths=0.5, zorder=3)
    for c, row in med.iterrows():
        ax.annotate(c, (1e3 * row["final_error_m"], 1e3 * row["residual_rms_m"]), textcoords="offset points",
                    xytext=(5, 4), fontsize=7)
    front = [c for c in med.index if not any((med.loc[o, "final_error_m"] <= med.loc[c, "final_error_m"])
                                             and (med.loc[o, "residual_rms_m"] <= med.loc[c, "residual_rms_m"])
                                             and o != c for o in med.index)]
    pf = med.loc[front].sort_values("final_error_m")
    ax.plot(1e3 * pf["final_error_m"], 1e3 * pf["residual_rms_m"], "k--", lw=0.8, zorder=2,
            label="Pareto front (medians)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    x = 1e3 * med["final_error_m"].to_numpy(dtype=float)
    ax.set_xlim(np.nanmin(x) / 1.5, np.nanmax(x) * 3.0)         # room for the labels
    ax.set_xlabel("median final tip error (mm)")
    ax.set_ylabel("median residual vibration RMS (mm)")
    ax.set_title("Static error vs residual vibration, bounded cases of every task", fontsize=9)
    fig.colorbar(sc, ax=ax, label="median peak torque / joint limit (-)")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    out["A.benchmark_tradeoff"] = fig

    moving = df[df["task"] != "tip_impulse"]
    best, worst = best_and_worst(moving if len(moving) else df)
    fig, axes = plt.subplots(2, 1, figsize=(6.5, 5.0), sharex=True)
    for row, label in ((best, "best"), (worst, "worst")):
        sim = simulate_case(row["controller"], row["task"], float(row["payload_kg"]), row["config"],
                            truth=row.get("truth", "nominal") if isinstance(row.get("truth"), str) else "nominal")
        if sim["run"] is None:
            continue
        t, tip, ref = sim["run"].t, sim["tip"], sim["ref"]
        err = np.linalg.norm(tip - ref.tip_target, axis=1)
        axes[0].plot(t, err * 1000, label=f"{label}: {row['controller']}, {row['task']}, {row['payload_kg']:g} kg, "
                                          f"{row['config']}")
        axes[1].plot(t, sim["run"].info["tau"][:, 2], label=f"{label}: joint 3")
    axes[0].set_ylabel("tip distance to target (mm)")
    axes[0].set_yscale("log")
    axes[0].legend(fontsize=7)
    axes[1].set_ylabel("joint 3 torque (N m)")
    axes[1].set_xlabel("time (s)")
    axes[1].legend(fontsize=7)
    fig.suptitle("Best and worst case by residual vibration RMS", fontsize=9)
    fig.tight_layout()
    out["A.benchmark_responses"] = fig
    return out
