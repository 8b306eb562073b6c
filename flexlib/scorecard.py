"""The reproduction scorecard: one row per numeric claim of the thesis that a notebook reproduces.

A row holds the thesis value (the *expected* value), the value the workbook computes, a unit, a tolerance and a
status that is computed, never passed in:

``match``      the reproduced value lies within the tolerance of the thesis value;
``explained``  it does not, and the row states why (a thesis erratum, its integrator, rounding, synthetic data);
``mismatch``   it does not and nobody knows why yet. A notebook's last cell asserts there is none.

The default tolerance is half a unit of the last digit the thesis prints, so a thesis value should be given as
the string it is printed as (``"0.0115"``); a wider tolerance must say why in its note.
Errata found while deriving equations are recorded beside the rows (:meth:`Scorecard.erratum`).
"""
from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, asdict, field
from pathlib import Path

from .config import figures_dir

__all__ = ["Row", "Scorecard", "default_tolerance", "aggregate", "STATUSES", "ScorecardError"]

STATUSES = ("match", "explained", "mismatch")
COLUMNS = ["paper", "item", "thesis", "value", "unit", "tolerance", "status", "note"]
ERRATA_COLUMNS = ["paper", "where", "thesis", "correct", "evidence"]


class ScorecardError(AssertionError):
    """Raised by :meth:`Scorecard.assert_no_mismatch` when a row is a mismatch."""


def default_tolerance(printed: str) -> float:
    """Half a unit of the last printed digit of a thesis number.

    Examples
    --------
    >>> default_tolerance("0.0115")
    5e-05
    >>> default_tolerance("3.8991e3")
    0.05
    >>> default_tolerance("42")
    0.5
    """
    text = printed.strip().lower().replace("−", "-")
    match = re.fullmatch(r"[+-]?(\d*)(?:\.(\d*))?(?:e([+-]?\d+))?", text)
    if not match or not (match.group(1) or match.group(2)):
        raise ValueError(f"thesis value {printed!r} is not a plain number (e.g. '0.0115' or '3.8991e3')")
    decimals = len(match.group(2) or "")
    exponent = int(match.group(3) or 0)
    return round(0.5 * 10.0 ** (exponent - decimals), 15)


def _as_float(x, what: str) -> float:
    try:
        return float(x)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be a number, got {x!r}") from exc


@dataclass(frozen=True)
class Row:
    """One scorecard row; build it with :meth:`Scorecard.add`."""

    paper: str
    item: str
    thesis: float
    value: float
    unit: str
    tolerance: float
    status: str
    note: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class Scorecard:
    """The scorecard of one paper's notebook.

    Examples
    --------
    >>> sc = Scorecard("B")
    >>> sc.add("Table B.1 n_s=1 delta_vL^u", thesis="0.0115", value=0.011523, unit="m").status
    'match'
    >>> sc.add("made-up", thesis="2.42", value=2.51, unit="Hz", explain="synthetic data").status
    'explained'
    >>> sc.add("other", thesis=1.0, value=2.0, unit="-", tol=0.1).status
    'mismatch'
    >>> sorted(sc.counts().items())
    [('explained', 1), ('match', 1), ('mismatch', 1)]
    """

    paper: str
    rows: dict = field(default_factory=dict)
    errata: list = field(default_factory=list)

    def __post_init__(self):
        if not re.fullmatch(r"[A-F]", str(self.paper)):
            raise ValueError(f"paper must be one letter A-F, got {self.paper!r}")

    def add(self, item: str, thesis, value, unit: str, tol: float | None = None, rtol: float | None = None,
            note: str = "", explain: str | None = None) -> Row:
        """Add (or replace, when re-run) the row ``item`` and return it.

        Parameters
        ----------
        item : str
            What is compared, with its thesis reference: ``"Table B.1 n_s=3 delta_vL"``.
        thesis : str or float
            The thesis value; a string sets the default tolerance from its printed digits.
        value : float
            The value this workbook computed.
        unit : str
            SI unit (``"-"`` for dimensionless).
        tol, rtol : float, optional
            Absolute or relative tolerance instead of the default; say why in ``note``.
        explain : str, optional
            Why a value outside the tolerance is still understood (erratum, integrator, synthetic data).
        """
        thesis_f = _as_float(thesis, f"thesis value of {item!r}")
        value_f = _as_float(value, f"reproduced value of {item!r}")
        if tol is not None and rtol is not None:
            raise ValueError("give tol or rtol, not both")
        if tol is not None:
            tolerance = _as_float(tol, "tol")
        elif rtol is not None:
            tolerance = abs(thesis_f) * _as_float(rtol, "rtol")
        elif isinstance(thesis, str):
            tolerance = default_tolerance(thesis)
        else:
            raise ValueError(f"{item!r}: give the thesis value as its printed string, or an explicit tol/rtol")
        if not tolerance >= 0:
            raise ValueError(f"tolerance of {item!r} must be >= 0, got {tolerance}")
        notes = [n for n in (note, explain) if n]
        if math.isnan(value_f):
            status, notes = "mismatch", notes + ["reproduced value is NaN"]
        elif abs(value_f - thesis_f) <= tolerance * (1 + 1e-9):
            status = "match"
        elif explain:
            status = "explained"
        else:
            status = "mismatch"
        row = Row(self.paper, item, thesis_f, value_f, unit, tolerance, status, "; ".join(notes))
        self.rows[item] = row
        return row

    def erratum(self, where: str, thesis: str, correct: str, evidence: str) -> None:
        """Record a thesis misprint: where it is, what is printed, what is right, and the evidence."""
        entry = {"paper": self.paper, "where": where, "thesis": thesis, "correct": correct, "evidence": evidence}
        self.errata = [e for e in self.errata if e["where"] != where] + [entry]

    def counts(self) -> dict:
        out = {s: 0 for s in STATUSES}
        for row in self.rows.values():
            out[row.status] += 1
        return {k: v for k, v in out.items() if v}

    def table(self):
        """The rows as a pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame([r.as_dict() for r in self.rows.values()], columns=COLUMNS)

    def show(self):
        """The rows for display in a notebook (a DataFrame), with a one-line summary printed."""
        print(f"Paper {self.paper}: " + ", ".join(f"{n} {s}" for s, n in self.counts().items()))
        return self.table()

    def save(self, folder: Path | None = None) -> Path:
        """Write ``scorecard.csv`` (and ``errata.csv``) under ``figures/<paper>/``; return the scorecard path."""
        folder = Path(folder) if folder else figures_dir() / self.paper
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "scorecard.csv"
        with path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=COLUMNS)
            writer.writeheader()
            for row in self.rows.values():
                writer.writerow({**row.as_dict(), "thesis": f"{row.thesis:.6g}", "value": f"{row.value:.6g}",
                                 "tolerance": f"{row.tolerance:.3g}"})
        errata_path = folder / "errata.csv"
        with errata_path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=ERRATA_COLUMNS)
            writer.writeheader()
            writer.writerows(self.errata)
        return path

    def assert_no_mismatch(self) -> None:
        """Raise :class:`ScorecardError` listing every ``mismatch`` row; also fail on an empty scorecard."""
        if not self.rows:
            raise ScorecardError(f"scorecard of Paper {self.paper} has no rows: nothing was checked")
        bad = [r for r in self.rows.values() if r.status == "mismatch"]
        if bad:
            lines = "\n".join(f"  {r.item}: thesis {r.thesis:g}, reproduced {r.value:g} {r.unit} "
                              f"(tolerance {r.tolerance:g})" for r in bad)
            raise ScorecardError(f"Paper {self.paper}: {len(bad)} mismatch row(s):\n{lines}")


def _read_csv(path: Path) -> list[dict]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _md_escape(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def aggregate(folder: Path | None = None, readme: Path | None = None) -> Path:
    """Gather every ``figures/<paper>/scorecard.csv`` and ``errata.csv`` into ``figures/REPRODUCTION.md``.

    When ``readme`` is given, the block between ``<!-- scorecard:start -->`` and ``<!-- scorecard:end -->`` in it
    is replaced by the summary table. Returns the path of REPRODUCTION.md.
    """
    folder = Path(folder) if folder else figures_dir()
    papers = sorted(p.parent.name for p in folder.glob("*/scorecard.csv"))
    summary = ["| paper | rows | match | explained | mismatch |", "|---|---|---|---|---|"]
    body, errata_md = [], []
    for paper in papers:
        rows = _read_csv(folder / paper / "scorecard.csv")
        n = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
        summary.append(f"| {paper} | {len(rows)} | {n['match']} | {n['explained']} | {n['mismatch']} |")
        body += [f"\n## Paper {paper}\n", "| item | thesis | reproduced | unit | tolerance | status | note |",
                 "|---|---|---|---|---|---|---|"]
        body += [f"| {_md_escape(r['item'])} | {r['thesis']} | {r['value']} | {r['unit']} | {r['tolerance']} | "
                 f"**{r['status']}** | {_md_escape(r['note'])} |" for r in rows]
        errata_file = folder / paper / "errata.csv"
        if errata_file.exists():
            errata_md += [f"| {paper} | {_md_escape(e['where'])} | {_md_escape(e['thesis'])} | "
                          f"{_md_escape(e['correct'])} | {_md_escape(e['evidence'])} |" for e in _read_csv(errata_file)]
    text = ["# Reproduction scorecard\n",
            "Generated by `make figures` from `figures/<paper>/scorecard.csv`; do not edit by hand. "
            "Thesis values are the *expected* values; the reproduced values are computed by the notebooks.\n",
            *summary, *body]
    if errata_md:
        text += ["\n## Errata found in the thesis\n", "| paper | where | printed | correct | evidence |",
                 "|---|---|---|---|---|", *errata_md]
    out = folder / "REPRODUCTION.md"
    out.write_text("\n".join(text) + "\n")
    if readme is not None and Path(readme).exists():
        readme = Path(readme)
        _update_block(readme, "scorecard", "\n".join(summary))
        _update_block(readme, "gallery", _gallery(folder, readme.parent))
    return out


def _gallery(folder: Path, base: Path) -> str:
    """HTML thumbnails of every regenerated figure, grouped by paper, for the README."""
    parts = []
    for paper_dir in sorted(p for p in folder.iterdir() if p.is_dir()):
        figs = sorted(paper_dir.glob("fig_*.png"), key=lambda p: _natural_key(p.stem))
        if not figs:
            continue
        parts.append(f"\n**Paper {paper_dir.name}** ({len(figs)} figures)\n")
        parts.append("<p>" + " ".join(
            f'<a href="{f.relative_to(base).as_posix()}"><img src="{f.relative_to(base).as_posix()}" '
            f'width="240" title="{f.stem[4:]}" alt="{f.stem[4:]}"></a>' for f in figs) + "</p>")
    return "\n".join(parts) if parts else "(run `make figures`)"


def _natural_key(text: str):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text)]


def _update_block(readme: Path, name: str, content: str) -> None:
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    text = readme.read_text()
    if start in text and end in text:
        head, rest = text.split(start, 1)
        _, tail = rest.split(end, 1)
        readme.write_text(f"{head}{start}\n{content}\n{end}{tail}")
