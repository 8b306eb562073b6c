"""``python -m flexlib.studies.benchmark`` (``make benchmark``): the full controller benchmark grid on Dask.

Writes ``figures/A/table_A.benchmark_results.csv`` (no wall times, byte-identical on a rerun),
``figures/A/table_A.benchmark_robustness.csv``, the figures ``figures/A/fig_A.benchmark_*.png`` and the timing copy
``build/benchmark/results.parquet`` (+ ``.meta.json``) with ``wall_s``. Options: ``--scheduler ADDRESS`` (or
``$FLEXLIB_DASK_SCHEDULER``), ``--workers N``, ``--no-robustness``. Beyond the thesis.
"""
from __future__ import annotations

import argparse
import time


def main(argv=None) -> int:
    """Run the benchmark grid and write its tables and figures.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        Exit status 0 (Beyond the thesis).
    """
    import matplotlib

    matplotlib.use("Agg")
    import flexlib as fl
    from flexlib.workbook.sweep import save_results

    from .report import FULL_GRID, ROBUST_GRID, ROBUST_TABLE_NAME, TABLE_NAME, figures, results_path
    from .runner import TIMING_COLUMNS, run_grid

    ap = argparse.ArgumentParser(prog="python -m flexlib.studies.benchmark", description=__doc__)
    ap.add_argument("--scheduler", default=None, help="Dask scheduler address (default: local cluster)")
    ap.add_argument("--workers", type=int, default=None, help="local-cluster workers (default: cores)")
    ap.add_argument("--no-robustness", action="store_true", help="skip the perturbed-truth grid")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    df = run_grid(**FULL_GRID, scheduler=args.scheduler, n_workers=args.workers)
    t_grid = time.perf_counter() - t0
    build = fl.config.repo_root() / "build" / "benchmark"
    save_results(df, build / "results.parquet")
    fl.save_table(df.drop(columns=list(TIMING_COLUMNS), errors="ignore"), TABLE_NAME)
    n_ok = int(df["ok"].sum())
    print(f"grid: {len(df)} cases ({n_ok} ok, {int(df['stable'].fillna(False).astype(bool).sum())} stable) in "
          f"{t_grid:.1f} s wall ({df.attrs.get('n_cached', 0)} from cache), "
          f"{len(df) / t_grid:.2f} cases/s")
    if not args.no_robustness:
        rb = run_grid(**ROBUST_GRID, scheduler=args.scheduler, n_workers=args.workers, name="benchmark_robust")
        save_results(rb, build / "robustness.parquet")
        fl.save_table(rb.drop(columns=list(TIMING_COLUMNS), errors="ignore"), ROBUST_TABLE_NAME)
    # the figures from the table as written (rounded), as the A notebook draws them: the same files either way
    import pandas as pd

    for name, fig in figures(pd.read_csv(results_path())).items():
        fl.savefig(fig, name)
    print(f"benchmark written in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
