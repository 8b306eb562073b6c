"""House style and the single way figures and tables leave a notebook.

``savefig(fig, "B.4")`` writes ``figures/B/fig_B.4.png``; the name before the first dot is the paper letter, so
the folder reads side by side with the thesis. A figure the thesis does not have gets a descriptive name
(``"C.energy_vs_step"``). Tables go to ``figures/<paper>/table_<name>.csv`` the same way.
"""
from __future__ import annotations

import re
from pathlib import Path

import matplotlib

from flexlib.config import figures_dir

__all__ = ["use_style", "savefig", "save_table", "figure_path", "STYLE"]

#: Workbook infrastructure, not an implementation of thesis content (see tests/test_docstrings.py).
THESIS_SCOPE = "infrastructure"

#: The house style: readable at the README gallery's thumbnail size and in print.
STYLE = {
    "figure.figsize": (6.4, 4.0),
    "figure.dpi": 100,
    "savefig.dpi": 110,
    "savefig.bbox": "tight",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "legend.fontsize": 9,
    "legend.frameon": False,
    "lines.linewidth": 1.4,
    "image.cmap": "viridis",
}

_NAME = re.compile(r"^(?P<paper>[A-F])\.(?P<rest>[A-Za-z0-9_.\-]+)$")


def use_style() -> None:
    """Apply the house matplotlib style (call once in a notebook's first code cell)."""
    matplotlib.rcParams.update(STYLE)


def _split(name: str) -> tuple[str, str]:
    match = _NAME.match(name)
    if not match:
        raise ValueError(
            f"figure/table name {name!r} must look like '<paper letter A-F>.<number or slug>', e.g. 'B.4' or "
            "'C.energy_vs_step'"
        )
    return match["paper"], name


def figure_path(name: str, kind: str = "fig", suffix: str = ".png") -> Path:
    """Path of figure/table ``name`` under :func:`flexlib.config.figures_dir`, creating its folder.

    Parameters
    ----------
    name : str
        ``"<paper letter>.<number or slug>"``.
    kind : str
        File-name prefix: ``"fig"`` or ``"table"``.
    suffix : str
        File extension including the dot.

    Examples
    --------
    >>> figure_path("B.4").parts[-2:]
    ('B', 'fig_B.4.png')
    >>> figure_path("B.1", kind="table", suffix=".csv").name
    'table_B.1.csv'
    """
    paper, full = _split(name)
    folder = figures_dir() / paper
    folder.mkdir(parents=True, exist_ok=True)
    return folder / f"{kind}_{full}{suffix}"


def savefig(fig, name: str, **kwargs) -> Path:
    """Save a matplotlib figure as ``figures/<paper>/fig_<name>.png`` and return the path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    name : str
        Thesis figure number (``"B.4"``, ``"F.7a"``) or ``"<paper>.<slug>"`` for figures beyond the thesis.
    **kwargs
        Passed to ``Figure.savefig`` (e.g. ``dpi``); the PNG carries no software/version metadata, so identical
        figures are identical bytes.
    """
    path = figure_path(name)
    kwargs.setdefault("metadata", {"Software": None})   # no version string: same figure, same bytes
    fig.savefig(path, **kwargs)
    return path


def save_table(table, name: str, float_format: str = "%.6g") -> Path:
    """Save a table (pandas DataFrame or dict of columns) as ``figures/<paper>/table_<name>.csv``.

    Parameters
    ----------
    table : pandas.DataFrame or dict
        The table; a dict of equal-length columns is turned into a DataFrame.
    name : str
        ``"<paper letter>.<number or slug>"``, e.g. ``"B.1"`` or ``"E.metrics"``.
    float_format : str
        printf-style format of floating-point cells (fixed, so re-runs give identical bytes).
    """
    import pandas as pd

    frame = table if isinstance(table, pd.DataFrame) else pd.DataFrame(table)
    path = figure_path(name, kind="table", suffix=".csv")
    frame.to_csv(path, index=False, float_format=float_format)
    return path
