"""The controller benchmark for the three-link flexible arm (Beyond the thesis: the benchmark tests Paper A asks for).

Paper A concludes that control methods for flexible manipulators cannot be compared without benchmark tests; this
package runs them on the workbook's three-link model (Paper C, Eq. (C.60)) with the thesis's own controller
(Paper D, Fig. D.3) as one entrant. ``CONTROLLERS`` (name -> factory), ``TASKS`` (name -> task with ``duration_s``),
``CONFIGS`` (name -> start joint angles, rad), :func:`run_case` and :func:`run_grid` (Dask, cached, resumable).
``python -m flexlib.studies.benchmark`` runs the full grid and writes ``figures/A/*benchmark*``.
"""
from __future__ import annotations

from flexlib.control import controllers  # noqa: F401  -- fl.benchmark.controllers, as before the layout by role
from flexlib.control import loop as plant  # noqa: F401  -- fl.benchmark.plant, likewise
from flexlib.control.controllers import CONTROLLERS, Design

from .metrics import METRIC_NAMES, SETTLE_TOL_M, compute_metrics
from .report import figures, notebook_grid
from .runner import TRUTHS, grid_case, run_case, run_grid, simulate_case
from .tasks import CONFIGS, TASKS, Task

__all__ = ["CONTROLLERS", "TASKS", "CONFIGS", "TRUTHS", "Task", "Design", "run_case", "run_grid", "simulate_case",
           "grid_case", "compute_metrics", "METRIC_NAMES", "SETTLE_TOL_M", "notebook_grid", "figures"]
