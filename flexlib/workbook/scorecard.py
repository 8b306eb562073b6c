"""The reproduction scorecard: one row per numeric claim of the thesis that a notebook reproduces.

A row holds the thesis value (the *expected* value), the value the workbook computes, a unit, a tolerance and a
status that is computed from them, never passed in. The status says what kind of agreement the row is:

===============  ===============================================================================================
``match``        an independent prediction within the tolerance of the thesis value;
``fitted``       within tolerance, but the thesis value was used to fit a parameter (``fitted=`` says which):
                 agreement is expected, not evidence;
``constructed``  within tolerance by construction (``constructed=`` says why: an assumed constant, or synthetic
                 truth tuned to this number);
``explained``    outside the tolerance, with a reason kind (one of :data:`REASONS`) and a boolean ``check``
                 computed in the notebook that is True;
``open``         outside the tolerance with only a story (no check, or a check that came out False): allowed,
                 counted and listed first in ``figures/REPRODUCTION.md``;
``mismatch``     outside the tolerance and nobody knows why (also: a fitted or constructed row that misses, or a
                 NaN value). A notebook's last cell asserts there is none.
===============  ===============================================================================================

The default tolerance is half a unit of the last digit the thesis prints (:func:`default_tolerance`, the one
implementation of that rule in the package), so a thesis value is given as the string it is printed as
(``"0.0115"``); a wider tolerance must say why in its note, and is never widened to turn a row into a match.
Errata found while deriving equations are recorded beside the rows (:meth:`Scorecard.erratum`).

A number the thesis prints that is an *input* of the reproduction (a boundary angle, a task position, a gain) is
not a row: reading it back proves nothing. :meth:`Scorecard.setup` records it in the paper's set-up table
(``figures/<paper>/setup.csv``: the thesis value, the value the run used, its source and whether they agree within
the tolerance); ``figures/REPRODUCTION.md`` shows it as a separate section "Inputs read back", not counted as
reproduced rows, and :meth:`Scorecard.assert_no_mismatch` fails when a run did not use the input it claims to.
"""
from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, asdict, field
from pathlib import Path

import numpy as np

from flexlib.config import figures_dir
from flexlib.workbook.claims import VERDICTS, read_claims, read_table

__all__ = ["Row", "SetupRow", "Scorecard", "default_tolerance", "last_digit_interval", "aggregate",
           "read_scorecard", "read_setup", "STATUSES", "REASONS", "COLUMNS", "SETUP_COLUMNS", "ScorecardError"]

THESIS_SCOPE = "infrastructure"     # the workbook's bookkeeping: no thesis content (tests/test_docstrings.py)
STATUSES = ("match", "fitted", "constructed", "explained", "open", "mismatch")
REASONS = ("erratum", "rounding", "integrator", "synthetic", "resolution")
COLUMNS = ["paper", "item", "thesis", "value", "unit", "tolerance", "status", "reason", "check", "basis", "note"]
ERRATA_COLUMNS = ["paper", "where", "thesis", "correct", "evidence"]
SETUP_COLUMNS = ["paper", "item", "thesis", "value", "unit", "tolerance", "agrees", "source"]


class ScorecardError(AssertionError):
    """Raised by :meth:`Scorecard.assert_no_mismatch` when a row is a mismatch (or there are no rows)."""


def default_tolerance(printed: str) -> float:
    """Half a unit of the last printed digit of a thesis number.

    Beyond the thesis: the workbook's rule for comparing with a printed number.

    Parameters
    ----------
    printed : str
        The number as the thesis prints it (``"0.0115"``, ``"3.8991e3"``, ``"42"``).

    Returns
    -------
    float
        Half a unit of the last printed digit.

    Examples
    --------
    >>> default_tolerance("0.0115")
    5e-05
    >>> default_tolerance("3.8991e3")
    0.05
    >>> default_tolerance("42")
    0.5
    """
    if not isinstance(printed, str):
        raise ValueError(f"printed must be the thesis number as a string (e.g. '0.0115'), got {printed!r}")
    text = printed.strip().lower().replace("−", "-")
    match = re.fullmatch(r"[+-]?(\d*)(?:\.(\d*))?(?:e([+-]?\d+))?", text)
    if not match or not (match.group(1) or match.group(2)):
        raise ValueError(f"printed thesis value {printed!r} is not a plain number (e.g. '0.0115' or '3.8991e3')")
    decimals = len(match.group(2) or "")
    exponent = int(match.group(3) or 0)
    return round(0.5 * 10.0 ** (exponent - decimals), 15)


def last_digit_interval(printed: str) -> tuple[float, float]:
    """The interval of true values that round to a printed thesis number.

    Beyond the thesis: used to test whether two printed numbers (or a printed number and ours) can agree once
    rounding is counted.

    Parameters
    ----------
    printed : str
        The number as the thesis prints it.

    Returns
    -------
    tuple of float
        ``(low, high)``: the printed value minus and plus :func:`default_tolerance`.

    Examples
    --------
    >>> last_digit_interval("0.0375")
    (0.03745, 0.03755)
    """
    centre = float(printed.strip().replace("−", "-"))
    half = default_tolerance(printed)
    return (round(centre - half, 15), round(centre + half, 15))


def _as_float(x, what: str) -> float:
    if isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{what} must be a number, got {x!r}")
    try:
        return float(x)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be a number, got {x!r}") from exc


def _text(name: str, value) -> str | None:
    """``None`` for an absent argument, else a non-empty string (``ValueError`` naming ``name`` otherwise)."""
    if value is None:
        return None
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{name} must be a non-empty string saying why, got {value!r}")
    return value.strip()


@dataclass(frozen=True)
class Row:
    """One scorecard row; build it with :meth:`Scorecard.add`.

    Beyond the thesis.

    Parameters
    ----------
    paper : str
        Paper letter A-F.
    item : str
        What is compared, with its thesis reference.
    thesis : float
        The thesis value (expected).
    value : float
        The reproduced value.
    unit : str
        SI unit, ``"-"`` for dimensionless.
    tolerance : float
        Absolute tolerance used for the comparison.
    status : str
        One of :data:`STATUSES`, computed by :meth:`Scorecard.add`.
    reason : str
        Reason kind (one of :data:`REASONS`) of an explanation, or ``""``.
    check : bool or None
        The computed check that supports the explanation, ``None`` when there is none.
    basis : str
        For ``fitted`` rows which parameter was fitted, for ``constructed`` rows why it holds by construction.
    note : str
        Free text (the explanation, remarks on the tolerance).
    """

    paper: str
    item: str
    thesis: float
    value: float
    unit: str
    tolerance: float
    status: str
    reason: str = ""
    check: bool | None = None
    basis: str = ""
    note: str = ""

    def as_dict(self) -> dict:
        """The row as a plain dict keyed by :data:`COLUMNS`.

        Returns
        -------
        dict
            Field name -> value.
        """
        return asdict(self)


@dataclass(frozen=True)
class SetupRow:
    """One input of the reproduction that the thesis prints, read back from the run; build it with
    :meth:`Scorecard.setup`.

    Beyond the thesis.

    Parameters
    ----------
    paper : str
        Paper letter A-F.
    item : str
        The input, with its thesis reference.
    thesis : float
        The value the thesis prints.
    value : float
        The value the run used (read back from the data or the run, not retyped).
    unit : str
        SI unit, ``"-"`` for dimensionless.
    tolerance : float
        Absolute tolerance of the comparison.
    agrees : bool
        ``|value - thesis| <= tolerance`` (computed).
    source : str
        Where the value was read back from and why it equals the thesis's by construction.
    """

    paper: str
    item: str
    thesis: float
    value: float
    unit: str
    tolerance: float
    agrees: bool
    source: str

    def as_dict(self) -> dict:
        """The row as a plain dict keyed by :data:`SETUP_COLUMNS`.

        Returns
        -------
        dict
            Field name -> value.
        """
        return asdict(self)


@dataclass
class Scorecard:
    """The scorecard of one paper's notebook.

    Beyond the thesis.

    Parameters
    ----------
    paper : str
        Paper letter A-F.
    rows : dict, optional
        Rows by item (filled by :meth:`add`).
    errata : list, optional
        Errata entries (filled by :meth:`erratum`).
    inputs : dict, optional
        Set-up rows by item (filled by :meth:`setup`): inputs read back, not reproduced numbers.

    Examples
    --------
    >>> sc = Scorecard("B")
    >>> sc.add("Table B.1 n_s=1 delta_vL^u", thesis="0.0115", value=0.011523, unit="m").status
    'match'
    >>> sc.add("tuned", thesis="0.0403", value=0.04031, unit="m", constructed="synthetic truth tuned to it").status
    'constructed'
    >>> sc.add("rounded", thesis="2.42", value=2.43, unit="Hz", explain="printed columns rounded",
    ...        reason="rounding", check=abs(2.43 - 2.42) < 0.015).status
    'explained'
    >>> sc.add("story", thesis="2.42", value=2.51, unit="Hz", explain="synthetic data").status
    'open'
    >>> sc.add("other", thesis=1.0, value=2.0, unit="-", tol=0.1).status
    'mismatch'
    >>> {k: v for k, v in sc.counts().items() if v}
    {'match': 1, 'constructed': 1, 'explained': 1, 'open': 1, 'mismatch': 1}
    """

    paper: str
    rows: dict = field(default_factory=dict)
    errata: list = field(default_factory=list)
    inputs: dict = field(default_factory=dict)

    def __post_init__(self):
        if not re.fullmatch(r"[A-F]", str(self.paper)):
            raise ValueError(f"paper must be one letter A-F, got {self.paper!r}")

    def add(self, item: str, thesis, value, unit: str, tol: float | None = None, rtol: float | None = None,
            note: str = "", *, fitted: str | None = None, constructed: str | None = None,
            explain: str | None = None, reason: str | None = None, check=None) -> Row:
        """Add (or replace, when a cell is re-run) the row ``item`` and return it.

        Beyond the thesis.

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
        tol : float, optional
            Absolute tolerance instead of the default; say why in ``note``.
        rtol : float, optional
            Relative tolerance (times ``|thesis|``) instead of the default; say why in ``note``.
        note : str, optional
            Free-text remark stored with the row.
        fitted : str, optional
            Which parameter was fitted to this thesis value: a row within tolerance becomes ``fitted``.
        constructed : str, optional
            Why the agreement holds by construction: a row within tolerance becomes ``constructed``.
        explain : str, optional
            Why a value outside the tolerance is understood.
        reason : str, optional
            The kind of explanation, one of :data:`REASONS`; needs ``explain``.
        check : bool, optional
            A boolean computed in the notebook that supports the explanation (Python or numpy bool). With
            ``explain`` and ``reason`` and True, an out-of-tolerance row is ``explained``; otherwise ``open``.

        Returns
        -------
        Row
            The stored row with its computed status.
        """
        if not isinstance(item, str) or not item.strip():
            raise ValueError(f"item must be a non-empty string, got {item!r}")
        thesis_f = _as_float(thesis, f"thesis value of {item!r}")
        value_f = _as_float(value, f"reproduced value of {item!r}")
        fitted, constructed = _text("fitted", fitted), _text("constructed", constructed)
        explain = _text("explain", explain)
        if fitted is not None and constructed is not None:
            raise ValueError(f"{item!r}: give fitted or constructed, not both")
        if reason is not None and reason not in REASONS:
            raise ValueError(f"{item!r}: reason must be one of {REASONS}, got {reason!r}")
        if reason is not None and explain is None:
            raise ValueError(f"{item!r}: reason {reason!r} needs the explain text it classifies")
        if check is not None and not isinstance(check, (bool, np.bool_)):
            raise ValueError(f"{item!r}: check must be a computed bool (Python or numpy), got {check!r} "
                             f"of type {type(check).__name__}")
        if check is not None and explain is None:
            raise ValueError(f"{item!r}: check needs the explain text it supports")
        check = None if check is None else bool(check)
        if tol is not None and rtol is not None:
            raise ValueError(f"{item!r}: give tol or rtol, not both")
        if tol is not None:
            tolerance = _as_float(tol, "tol")
        elif rtol is not None:
            tolerance = abs(thesis_f) * _as_float(rtol, "rtol")
        elif isinstance(thesis, str):
            tolerance = default_tolerance(thesis)
        else:
            raise ValueError(f"{item!r}: give the thesis value as its printed string, or an explicit tol/rtol")
        if not tolerance >= 0 or math.isinf(tolerance):
            raise ValueError(f"tolerance of {item!r} must be finite and >= 0, got {tolerance}")

        notes = [n for n in (note, explain) if n]
        within = abs(value_f - thesis_f) <= tolerance * (1 + 1e-9)
        if math.isnan(value_f) or math.isnan(thesis_f):
            status, notes = "mismatch", notes + ["value is NaN"]
        elif within:
            status = "fitted" if fitted else "constructed" if constructed else "match"
        elif fitted or constructed:
            status = "mismatch"
            notes.append(f"{'fitted' if fitted else 'constructed'} row outside its tolerance")
        elif explain is None:
            status = "mismatch"
        elif reason is not None and check is True:
            status = "explained"
        else:
            status = "open"
        row = Row(self.paper, item, thesis_f, value_f, unit, tolerance, status, reason or "", check,
                  fitted or constructed or "", "; ".join(notes))
        self.rows[item] = row
        return row

    def erratum(self, where: str, thesis: str, correct: str, evidence: str) -> None:
        """Record a thesis misprint: where it is, what is printed, what is right, and the evidence.

        Beyond the thesis.

        Parameters
        ----------
        where : str
            Equation, table or page of the misprint.
        thesis : str
            What the thesis prints.
        correct : str
            What is right.
        evidence : str
            The computed evidence.

        Returns
        -------
        None
        """
        entry = {"paper": self.paper, "where": where, "thesis": thesis, "correct": correct, "evidence": evidence}
        self.errata = [e for e in self.errata if e["where"] != where] + [entry]

    def setup(self, item: str, thesis, value, unit: str, source: str, *, tol: float | None = None) -> SetupRow:
        """Record an input of the reproduction that the thesis prints (or replace it when a cell is re-run).

        Beyond the thesis. An input read back (a boundary angle of the trajectory that made the dataset, a task
        position the run was started at) agrees by construction, so it is kept out of the scorecard's rows and
        counts: it documents that the run used the thesis's set-up. A disagreement is a defect of the set-up and
        makes :meth:`assert_no_mismatch` fail.

        Parameters
        ----------
        item : str
            The input, with its thesis reference (``"Sec. D.4 joint 1 start angle"``).
        thesis : str or float
            The value the thesis prints; a string sets the default tolerance from its printed digits.
        value : float
            The value the run used, read back from the data or the run.
        unit : str
            SI unit (``"-"`` for dimensionless).
        source : str
            Where ``value`` was read from and why it equals the thesis's input.
        tol : float, optional
            Absolute tolerance instead of the default (half a unit of the last printed digit).

        Returns
        -------
        SetupRow
            The stored row, ``agrees`` computed.

        Examples
        --------
        >>> sc = Scorecard("D")
        >>> sc.setup("Sec. D.4 t_f", thesis="1", value=1.0, unit="s", source="the dataset's time axis").agrees
        True
        >>> sc.counts()["constructed"], len(sc.inputs)
        (0, 1)
        """
        if not isinstance(item, str) or not item.strip():
            raise ValueError(f"item must be a non-empty string, got {item!r}")
        source = _text("source", source)
        if source is None:
            raise ValueError(f"{item!r}: source must say where the value was read back from")
        thesis_f = _as_float(thesis, f"thesis value of {item!r}")
        value_f = _as_float(value, f"read-back value of {item!r}")
        if tol is not None:
            tolerance = _as_float(tol, "tol")
        elif isinstance(thesis, str):
            tolerance = default_tolerance(thesis)
        else:
            raise ValueError(f"{item!r}: give the thesis value as its printed string, or an explicit tol")
        if not tolerance >= 0 or math.isinf(tolerance):
            raise ValueError(f"tolerance of {item!r} must be finite and >= 0, got {tolerance}")
        agrees = bool(abs(value_f - thesis_f) <= tolerance * (1 + 1e-9))
        row = SetupRow(self.paper, item, thesis_f, value_f, unit, tolerance, agrees, source)
        self.inputs[item] = row
        return row

    def counts(self) -> dict:
        """Number of rows per status.

        Returns
        -------
        dict
            Every status of :data:`STATUSES` (in that order) -> number of rows, zeros included.
        """
        out = {s: 0 for s in STATUSES}
        for row in self.rows.values():
            out[row.status] += 1
        return out

    def table(self, prefix: str | None = None):
        """The rows as a pandas DataFrame.

        Parameters
        ----------
        prefix : str, optional
            Keep only the rows whose item starts with ``prefix + " "`` (e.g. ``"Table B.1"``).

        Returns
        -------
        pandas.DataFrame
            One row per scorecard row, columns :data:`COLUMNS`.
        """
        import pandas as pd

        rows = [r.as_dict() for r in self.rows.values() if prefix is None or r.item.startswith(prefix + " ")]
        return pd.DataFrame(rows, columns=COLUMNS)

    def show(self):
        """The rows for display in a notebook, with a one-line summary printed.

        Returns
        -------
        pandas.DataFrame
            As :meth:`table`.
        """
        print(f"Paper {self.paper}: " + ", ".join(f"{n} {s}" for s, n in self.counts().items() if n))
        return self.table()

    def save(self, folder: Path | None = None) -> Path:
        """Write ``scorecard.csv``, ``errata.csv`` and (with set-up rows) ``setup.csv`` under ``figures/<paper>/``.

        A ``setup.csv`` left from an earlier run is removed when this scorecard has no set-up rows.

        Parameters
        ----------
        folder : path, optional
            Destination folder (default ``figures/<paper>``).

        Returns
        -------
        pathlib.Path
            Path of the scorecard CSV.
        """
        folder = Path(folder) if folder else figures_dir() / self.paper
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "scorecard.csv"
        with path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=COLUMNS)
            writer.writeheader()
            for row in self.rows.values():
                writer.writerow({**row.as_dict(), "thesis": f"{row.thesis:.6g}", "value": f"{row.value:.6g}",
                                 "tolerance": f"{row.tolerance:.3g}",
                                 "check": "" if row.check is None else str(row.check)})
        errata_path = folder / "errata.csv"
        with errata_path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=ERRATA_COLUMNS)
            writer.writeheader()
            writer.writerows(self.errata)
        setup_path = folder / "setup.csv"
        if self.inputs:
            with setup_path.open("w", newline="") as fh:
                writer = csv.DictWriter(fh, fieldnames=SETUP_COLUMNS)
                writer.writeheader()
                for row in self.inputs.values():
                    writer.writerow({**row.as_dict(), "thesis": f"{row.thesis:.6g}", "value": f"{row.value:.6g}",
                                     "tolerance": f"{row.tolerance:.3g}", "agrees": str(row.agrees)})
        elif setup_path.exists():
            setup_path.unlink()
        return path

    def assert_no_mismatch(self) -> None:
        """Raise :class:`ScorecardError` listing every ``mismatch`` row and every set-up row that disagrees; also
        fail when there is neither a row nor a set-up row (nothing was checked).

        ``open`` rows are allowed (they are counted and listed first in ``figures/REPRODUCTION.md``). A paper whose
        thesis prints only inputs may have set-up rows and no rows.

        Returns
        -------
        None
        """
        if not self.rows and not self.inputs:
            raise ScorecardError(f"scorecard of Paper {self.paper} has no rows: nothing was checked")
        bad = [r for r in self.rows.values() if r.status == "mismatch"]
        wrong = [r for r in self.inputs.values() if not r.agrees]
        lines = [f"  {r.item}: thesis {r.thesis:g}, reproduced {r.value:g} {r.unit} "
                 f"(tolerance {r.tolerance:g}){'; ' + r.note if r.note else ''}" for r in bad]
        lines += [f"  set-up {r.item}: thesis {r.thesis:g}, the run used {r.value:g} {r.unit} "
                  f"(tolerance {r.tolerance:g}; {r.source})" for r in wrong]
        if lines:
            raise ScorecardError(f"Paper {self.paper}: {len(bad)} mismatch row(s), {len(wrong)} set-up row(s) "
                                 "that disagree:\n" + "\n".join(lines))


def read_scorecard(path: Path) -> list[dict]:
    """Read a ``scorecard.csv`` written by :meth:`Scorecard.save`.

    Beyond the thesis.

    Parameters
    ----------
    path : path
        The CSV file.

    Returns
    -------
    list of dict
        One dict per row keyed by :data:`COLUMNS`; ``thesis``, ``value`` and ``tolerance`` as floats, ``check`` as
        True, False or None.
    """
    rows = read_table(path, COLUMNS, "scorecard")
    for r in rows:
        for key in ("thesis", "value", "tolerance"):
            r[key] = float(r[key])
        r["check"] = {"True": True, "False": False, "": None}[r["check"]]
    return rows


def read_setup(path: Path) -> list[dict]:
    """Read a ``setup.csv`` written by :meth:`Scorecard.save`.

    Beyond the thesis.

    Parameters
    ----------
    path : path
        The CSV file.

    Returns
    -------
    list of dict
        One dict per input keyed by :data:`SETUP_COLUMNS`; ``thesis``, ``value``, ``tolerance`` as floats,
        ``agrees`` as bool.
    """
    rows = read_table(path, SETUP_COLUMNS, "set-up")
    for r in rows:
        for key in ("thesis", "value", "tolerance"):
            r[key] = float(r[key])
        if r["agrees"] not in ("True", "False"):
            raise ValueError(f"{path}: agrees must be True or False, got {r['agrees']!r} ({r['item']})")
        r["agrees"] = r["agrees"] == "True"
    return rows


def _md_setup(rows: list[dict]) -> list[str]:
    cols = ["item", "thesis", "used", "unit", "tolerance", "agrees", "source"]
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = [_md_escape(r["item"]), f"{r['thesis']:g}", f"{r['value']:g}", r["unit"], f"{r['tolerance']:g}",
                 "yes" if r["agrees"] else "**NO**", _md_escape(r["source"])]
        out.append("| " + " | ".join(str(c) for c in cells) + " |")
    return out


def _read_csv(path: Path) -> list[dict]:
    with Path(path).open(newline="") as fh:
        return list(csv.DictReader(fh))


def _md_escape(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _md_rows(rows: list[dict], with_paper: bool = False) -> list[str]:
    head = ["paper"] if with_paper else []
    cols = head + ["item", "thesis", "reproduced", "unit", "tolerance", "status", "reason", "check", "basis / note"]
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        basis_note = "; ".join(t for t in (r.get("basis", ""), r.get("note", "")) if t)
        cells = ([r["paper"]] if with_paper else []) + [
            _md_escape(r["item"]), r["thesis"], r["value"], r["unit"], r["tolerance"], f"**{r['status']}**",
            r.get("reason", ""), r.get("check", ""), _md_escape(basis_note)]
        out.append("| " + " | ".join(str(c) for c in cells) + " |")
    return out


def _md_claims(rows: list[dict]) -> list[str]:
    cols = ["paper", "claim", "where", "evidence", "verdict", "why", "checks"]
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        out.append("| " + " | ".join(f"**{r[c]}**" if c == "verdict" else _md_escape(r[c]) for c in cols) + " |")
    return out


def aggregate(folder: Path | None = None, readme: Path | None = None) -> Path:
    """Gather every ``figures/<paper>/scorecard.csv``, ``claims.csv`` and ``errata.csv`` into ``figures/REPRODUCTION.md``.

    Beyond the thesis. Claims that fail or hold only partly are listed first, then the ``open`` rows of every
    paper (section "Open deviations"), then each paper's rows, claims and inputs read back (``setup.csv``, shown
    apart and not counted as rows). When ``readme`` is given, the block between ``<!-- scorecard:start -->`` and
    ``<!-- scorecard:end -->`` in it is replaced by the summary table (one column per status, then the claim count,
    one column per claim verdict and the number of inputs read back).

    Parameters
    ----------
    folder : path, optional
        The figures folder (default :func:`flexlib.config.figures_dir`).
    readme : path, optional
        README whose scorecard and gallery blocks are refreshed.

    Returns
    -------
    pathlib.Path
        Path of REPRODUCTION.md.
    """
    folder = Path(folder) if folder else figures_dir()
    papers = sorted(p.parent.name for p in folder.glob("*/scorecard.csv"))
    summary = ["| paper | rows | " + " | ".join(STATUSES) + " | claims | " + " | ".join(VERDICTS)
               + " | inputs read back |",
               "|---|---|" + "---|" * len(STATUSES) + "---|" + "---|" * len(VERDICTS) + "---|"]
    body, errata_md, open_rows, weak_claims = [], [], [], []
    for paper in papers:
        rows = _read_csv(folder / paper / "scorecard.csv")
        unknown = {r.get("status") for r in rows} - set(STATUSES)
        if unknown:
            raise ValueError(f"{folder / paper / 'scorecard.csv'}: unknown status {sorted(unknown)}")
        n = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
        claims_file = folder / paper / "claims.csv"
        claims = read_claims(claims_file) if claims_file.exists() else []
        c = {v: sum(r["verdict"] == v for r in claims) for v in VERDICTS}
        setup_file = folder / paper / "setup.csv"
        inputs = read_setup(setup_file) if setup_file.exists() else []
        summary.append(f"| {paper} | {len(rows)} | " + " | ".join(str(n[s]) for s in STATUSES)
                       + f" | {len(claims)} | " + " | ".join(str(c[v]) for v in VERDICTS) + f" | {len(inputs)} |")
        open_rows += [r for r in rows if r["status"] == "open"]
        weak_claims += [r for r in claims if r["verdict"] in ("fails", "holds partly")]
        body += [f"\n## Paper {paper}\n",
                 *(_md_rows(rows) if rows else ["(no reproduced thesis number: every number this paper prints is an "
                                                "input of the reproduction, listed below)"])]
        if claims:
            body += [f"\n### Paper {paper}: claims\n", *_md_claims(claims)]
        if inputs:
            body += [f"\n### Paper {paper}: inputs read back (set-up, not counted as reproduced rows)\n",
                     "Numbers the thesis prints that the reproduction uses as inputs; reading them back shows the run "
                     "used the thesis's set-up, nothing more.\n", *_md_setup(inputs)]
        errata_file = folder / paper / "errata.csv"
        if errata_file.exists():
            errata_md += [f"| {paper} | {_md_escape(e['where'])} | {_md_escape(e['thesis'])} | "
                          f"{_md_escape(e['correct'])} | {_md_escape(e['evidence'])} |" for e in _read_csv(errata_file)]
    legend = ("Statuses: **match** an independent prediction within tolerance (half a unit of the thesis's last "
              "printed digit unless the note says otherwise); **fitted** the thesis value was used to fit the "
              "parameter named; **constructed** agreement holds by construction (assumed constant, or synthetic "
              "truth tuned to it); **explained** outside tolerance with a reason kind and a check computed in the "
              "notebook that holds; **open** outside tolerance with no computed evidence (or evidence that failed); "
              "**mismatch** unexplained.\n")
    text = ["# Reproduction scorecard\n",
            "Generated by `make figures` from `figures/<paper>/scorecard.csv`; do not edit by hand. "
            "Thesis values are the *expected* values; the reproduced values are computed by the notebooks.\n",
            legend, *summary,
            "\n## Claims that fail or hold only partly\n",
            *(_md_claims(sorted(weak_claims, key=lambda r: r["verdict"] != "fails")) if weak_claims else ["(none)"]),
            "\n## Open deviations\n",
            *(_md_rows(open_rows, with_paper=True) if open_rows else ["(none)"]),
            *body]
    if errata_md:
        text += ["\n## Errata found in the thesis\n",
                 "The thesis is read from a text transcription of the PDF (`shared/thesis/thesis.txt`), which also "
                 "drops accents in the prose (e.g. the dot of an angular acceleration): where the evidence says so, a "
                 "transcription error cannot be excluded and the printed original may be right.\n",
                 "| paper | where | printed | correct | evidence |",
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
