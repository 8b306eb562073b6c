"""The thesis's qualitative claims as rows: what a notebook tests in its asserts, shown in a table.

Many statements of the thesis are not numbers ("the compensated inclination is accurate", "the KE methods lower
the vibration"). A notebook that tests one records it here: the claim in the workbook's words, where the thesis
makes it, the measured evidence (numbers with units) and one or more boolean checks computed in the notebook. The
verdict is computed from the checks, never passed in:

``holds``              every check is True;
``holds partly``       some checks are True, some False;
``fails``              every check is False;
``not testable here``  no check (``why`` must say what is missing: data, a model, a definition).

A verdict other than ``holds`` needs ``why``. :meth:`Claims.add` returns the verdict, so the notebook asserts the
one it expects (``assert claims.add(...) == "holds"``): that assert is the one that backs the row, and a notebook
run fails when the evidence changes the verdict. :meth:`Claims.save` writes ``figures/<paper>/claims.csv``;
:func:`flexlib.workbook.scorecard.aggregate` counts the claims in the README and lists those that fail or hold
partly first in ``figures/REPRODUCTION.md``.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, asdict
from pathlib import Path

import numpy as np

from flexlib.config import figures_dir

__all__ = ["Claims", "Claim", "VERDICTS", "CLAIM_COLUMNS", "read_claims", "verdict_of", "read_table"]

THESIS_SCOPE = "infrastructure"     # the workbook's bookkeeping: no thesis content (tests/test_docstrings.py)
VERDICTS = ("holds", "holds partly", "fails", "not testable here")
CLAIM_COLUMNS = ["paper", "claim", "where", "evidence", "verdict", "why", "checks"]


def verdict_of(checks: dict) -> str:
    """The verdict that a set of boolean checks gives (see the module docstring).

    Beyond the thesis: the workbook's bookkeeping rule.

    Parameters
    ----------
    checks : dict of str to bool
        Each check's description and its computed outcome (``numpy.bool_`` accepted).

    Returns
    -------
    str
        One of :data:`VERDICTS`.

    Examples
    --------
    >>> verdict_of({"a < 1 mm": True, "b < 2 mm": False})
    'holds partly'
    >>> verdict_of({})
    'not testable here'
    """
    values = []
    for name, value in checks.items():
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"check {name!r} must be a computed boolean, got {value!r} ({type(value).__name__})")
        values.append(bool(value))
    if not values:
        return "not testable here"
    if all(values):
        return "holds"
    return "fails" if not any(values) else "holds partly"


@dataclass
class Claim:
    """One qualitative claim of the thesis and the workbook's verdict on it (one row of ``claims.csv``).

    Beyond the thesis; build it with :meth:`Claims.add`.

    Parameters
    ----------
    paper : str
        The paper's letter.
    claim : str
        The claim in the workbook's words.
    where : str
        Where the thesis makes it.
    evidence : str
        The measured numbers, with units.
    verdict : str
        One of :data:`VERDICTS`, computed from the checks.
    why : str
        Why a verdict other than ``holds``.
    checks : str
        The checks and their outcomes, ``"desc: True; desc: False"``.
    """
    paper: str
    claim: str
    where: str
    evidence: str
    verdict: str
    why: str
    checks: str


class Claims:
    """The claims of one paper that its notebook tests.

    Beyond the thesis: bookkeeping for the thesis's qualitative statements.

    Parameters
    ----------
    paper : str
        The paper's letter (``"D"``), which names the output folder ``figures/<paper>/``.

    Examples
    --------
    >>> cl = Claims("X")
    >>> cl.add("the error shrinks", "Fig. X.1", "4.1 mm -> 1.2 mm", {"after < before": 1.2 < 4.1})
    'holds'
    """

    def __init__(self, paper: str):
        if not isinstance(paper, str) or not paper.strip():
            raise ValueError(f"paper must be a non-empty letter such as 'D', got {paper!r}")
        self.paper = paper.strip()
        self.rows: dict[str, Claim] = {}

    def add(self, claim: str, where: str, evidence: str, checks: dict | None = None, why: str = "") -> str:
        """Record a claim with its evidence and checks; return the computed verdict.

        Parameters
        ----------
        claim : str
            The thesis's statement in the workbook's words (unique within the paper).
        where : str
            Where the thesis makes it (section, figure, equation).
        evidence : str
            The measured numbers, with units, that the checks test.
        checks : dict of str to bool, optional
            Each check's description (the condition as code or words) and its computed outcome.
        why : str, optional
            Required unless the verdict is ``holds``: why it holds only partly, fails or cannot be tested.

        Returns
        -------
        str
            The verdict, one of :data:`VERDICTS`.
        """
        for name, text in (("claim", claim), ("where", where), ("evidence", evidence)):
            if not isinstance(text, str) or not text.strip():
                raise ValueError(f"{name} must be a non-empty string, got {text!r}")
        if claim in self.rows:
            raise ValueError(f"claim {claim!r} of Paper {self.paper} is recorded twice")
        checks = dict(checks or {})
        verdict = verdict_of(checks)
        if verdict != "holds" and not str(why).strip():
            raise ValueError(f"claim {claim!r}: verdict {verdict!r} needs `why` (what fails, or what is missing)")
        self.rows[claim] = Claim(self.paper, claim.strip(), where.strip(), evidence.strip(), verdict, str(why).strip(),
                                 "; ".join(f"{k}: {bool(v)}" for k, v in checks.items()))
        return verdict

    def counts(self) -> dict:
        """Number of claims per verdict.

        Returns
        -------
        dict
            ``{verdict: count}`` over :data:`VERDICTS`.
        """
        return {v: sum(r.verdict == v for r in self.rows.values()) for v in VERDICTS}

    def table(self):
        """The claims as a table.

        Returns
        -------
        pandas.DataFrame
            One row per claim, columns :data:`CLAIM_COLUMNS`.
        """
        import pandas as pd
        return pd.DataFrame([asdict(r) for r in self.rows.values()], columns=CLAIM_COLUMNS)

    def show(self):
        """The table for display in a notebook, with a one-line summary printed.

        Returns
        -------
        pandas.DataFrame
            As :meth:`table`.
        """
        print(f"Paper {self.paper} claims: " + ", ".join(f"{n} {v}" for v, n in self.counts().items() if n))
        return self.table()

    def save(self, folder: Path | None = None) -> Path:
        """Write ``claims.csv`` under ``figures/<paper>/`` (or ``folder``).

        Parameters
        ----------
        folder : path, optional
            Destination folder (default ``figures/<paper>``).

        Returns
        -------
        pathlib.Path
            Path of the CSV.
        """
        if not self.rows:
            raise ValueError(f"Paper {self.paper} has no claims to save")
        folder = Path(folder) if folder else figures_dir() / self.paper
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "claims.csv"
        with path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=CLAIM_COLUMNS)
            writer.writeheader()
            writer.writerows(asdict(r) for r in self.rows.values())
        return path


def read_claims(path: Path) -> list[dict]:
    """Read a ``claims.csv`` written by :meth:`Claims.save`, checking its columns and verdicts.

    Beyond the thesis.

    Parameters
    ----------
    path : path
        The CSV file.

    Returns
    -------
    list of dict
        One dict per claim keyed by :data:`CLAIM_COLUMNS`.
    """
    rows = read_table(path, CLAIM_COLUMNS, "claim")
    bad = {r["verdict"] for r in rows} - set(VERDICTS)
    if bad:
        raise ValueError(f"{path}: unknown verdict(s) {sorted(bad)}; allowed {VERDICTS}")
    return rows


def read_table(path: Path, columns, what: str) -> list[dict]:
    """Rows of one of the workbook's bookkeeping CSVs (claims, scorecard, set-up), with its columns checked.

    Beyond the thesis.

    Parameters
    ----------
    path : path
        The CSV file.
    columns : sequence of str
        Columns the file must have.
    what : str
        What the table holds, for the error message (``"claim"``, ``"scorecard"``, ``"set-up"``).

    Returns
    -------
    list of dict
        One dict of strings per row.
    """
    path = Path(path)
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    missing = sorted(set(columns) - set(rows[0])) if rows else []
    if missing:
        raise ValueError(f"{path}: {what} columns {missing} missing")
    return rows
