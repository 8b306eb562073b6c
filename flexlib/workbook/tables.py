"""Scoring a printed thesis table against computed values, with evidence computed from the table itself.

Beyond the thesis. A printed number stands for an interval: every value within half a unit of its last digit
(:func:`flexlib.scorecard.default_tolerance`, the one implementation of that rule). When a computed value falls
outside that interval, the printed table can still say something about it, and these helpers compute what:

* :func:`trend_test` -- a column that must follow a smooth series in ``1/n^2`` (the LPM's trapezoidal error,
  Paper B Sec. 3) predicts each row from its *other* rows; the prediction carries the rounding of those rows
  (``half * sum |w_i|`` for the least-squares weights ``w_i``). A printed value outside prediction +- (that bound
  + its own half unit) is an outlier of its own sequence.
* :func:`scaled_interval` -- a table that is another table times a known factor (Table B.2 = Table B.1 x
  ``k_A / k_tE``) maps the first table's intervals onto the second; only intervals that do not overlap show a
  disagreement.
* :func:`difference_bound` -- a column printed as the difference of two rounded columns is uncertain by the sum of
  their half units.

:func:`score_deflection_table` applies them to the static-deflection tables of Paper B (Tables B.1, B.2) and
writes one scorecard row per printed number: ``explained`` only where one of these computed checks holds,
``open`` otherwise.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .scorecard import Scorecard, default_tolerance, last_digit_interval

__all__ = ["TrendTest", "trend_test", "scaled_interval", "intervals_overlap", "difference_bound",
           "lpm_deflection_table", "score_deflection_table", "DEFLECTION_COLUMNS"]

#: Column labels of Tables B.1 / B.2 (own weight, own weight + end load, their difference).
DEFLECTION_COLUMNS = ("delta_vL^u", "delta_vL", "delta_vL^e")
_EPS = 1e-9


@dataclass(frozen=True)
class TrendTest:
    """Prediction of one table row from the other rows of its column (see :func:`trend_test`).

    Beyond the thesis.

    Parameters
    ----------
    n : int
        The row predicted.
    prediction : float
        The fitted series evaluated at ``n``.
    bound : float
        How far the rounding of the other rows can move the prediction (``half * sum |w_i|``).
    printed : float
        The printed value of the row.
    half : float
        Half a unit of its last printed digit.
    value : float
        Our computed value of the row.
    """

    n: int
    prediction: float
    bound: float
    printed: float
    half: float
    value: float

    @property
    def printed_is_outlier(self) -> bool:
        """True when the printed value lies outside everything its neighbours allow.

        Returns
        -------
        bool
            ``|prediction - printed| > bound + half``.
        """
        return bool(abs(self.prediction - self.printed) > (self.bound + self.half) * (1 + _EPS))

    @property
    def value_is_consistent(self) -> bool:
        """True when our (unrounded) value lies within what the neighbours allow.

        Returns
        -------
        bool
            ``|prediction - value| <= bound``.
        """
        return bool(abs(self.prediction - self.value) <= self.bound * (1 + _EPS))


def trend_test(column: Mapping[int, str], n: int, value: float, rows=range(2, 11)) -> TrendTest:
    """Predict row ``n`` of a printed column from its other rows with ``a + b/n^2 + c/n^4``.

    Beyond the thesis: the LPM's error falls as ``1/n^2`` (the series rule (B.10) is the trapezoidal rule), so the
    rows of Tables B.1/B.2 must lie on such a series.

    Parameters
    ----------
    column : mapping of int to str
        Printed values by row number, as printed (``"0.0060"``).
    n : int
        The row to predict (it is left out of the fit).
    value : float
        Our computed value of that row.
    rows : iterable of int, optional
        Rows used for the fit (``n`` is excluded); default 2..10.

    Returns
    -------
    TrendTest
        Prediction, its rounding bound, and the comparison with the printed and the computed value.
    """
    ns = np.array([m for m in rows if m != n], float)
    if ns.size < 4:
        raise ValueError(f"rows must leave at least 4 rows besides n={n} for a 3-term fit, got {list(rows)}")
    if n not in column:
        raise ValueError(f"n={n} is not a row of the column (rows {sorted(column)})")
    y = np.array([float(column[int(m)]) for m in ns])
    halves = np.array([default_tolerance(column[int(m)]) for m in ns])
    A = np.column_stack([np.ones_like(ns), ns ** -2, ns ** -4])
    a_n = np.array([1.0, n ** -2.0, n ** -4.0])
    w = a_n @ np.linalg.pinv(A)                     # prediction = w @ y
    return TrendTest(n=int(n), prediction=float(w @ y), bound=float(np.abs(w) @ halves),
                     printed=float(column[n]), half=default_tolerance(column[n]), value=float(value))


def scaled_interval(printed: str, factor: float) -> tuple[float, float]:
    """The rounding interval of a printed number times a positive factor.

    Beyond the thesis.

    Parameters
    ----------
    printed : str
        The number as printed.
    factor : float
        Positive scale (e.g. ``k_A / k_tE`` from Table B.1 to Table B.2).

    Returns
    -------
    tuple of float
        ``(low, high)``.
    """
    if not factor > 0:
        raise ValueError(f"factor must be > 0, got {factor!r}")
    lo, hi = last_digit_interval(printed)
    return lo * factor, hi * factor


def intervals_overlap(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether two closed intervals share a point.

    Beyond the thesis.

    Parameters
    ----------
    a, b : tuple of float
        ``(low, high)`` each.

    Returns
    -------
    bool
    """
    return bool(max(a[0], b[0]) <= min(a[1], b[1]) * (1 + _EPS))


def difference_bound(minuend: str, subtrahend: str) -> float:
    """How far the difference of two printed numbers can be from the difference of the true values.

    Beyond the thesis.

    Parameters
    ----------
    minuend, subtrahend : str
        The two printed numbers.

    Returns
    -------
    float
        The sum of their half units.
    """
    return default_tolerance(minuend) + default_tolerance(subtrahend)


def lpm_deflection_table(make, load_kg: float, n_values=range(1, 11)):
    """Static tip deflections of Tables B.1/B.2 computed with the LPM for each number of segments.

    Static equilibrium of Eq. (B.18) (:meth:`flexlib.lpm.LumpedBeam.static_tip_deflection`): own weight only,
    own weight plus the end load, their difference; and the same with the end load at the last segment's centre of
    mass (the placement the thesis's ``n_s = 1`` rows show).

    Parameters
    ----------
    make : callable
        ``make(n_s) -> LumpedBeam`` (analytic stiffness for Table B.1, identified for Table B.2).
    load_kg : float
        End load, kg (4.5 kg in the thesis).
    n_values : iterable of int, optional
        Numbers of segments (default 1..10).

    Returns
    -------
    pandas.DataFrame
        Indexed by ``n_s``; columns ``delta_u_m``, ``delta_m``, ``delta_e_m``, ``delta_m_load_at_com``,
        ``delta_e_m_load_at_com`` (m).
    """
    import pandas as pd

    from flexlib.checks import nonnegative

    load_kg = nonnegative("load_kg", load_kg)
    rows = []
    for n in n_values:
        lb = make(n)
        du, dt_ = lb.static_tip_deflection(0.0), lb.static_tip_deflection(load_kg)
        dc = lb.with_(tip_load_at="segment_com").static_tip_deflection(load_kg)
        rows.append(dict(n_s=int(n), delta_u_m=du, delta_m=dt_, delta_e_m=dt_ - du, delta_m_load_at_com=dc,
                         delta_e_m_load_at_com=dc - du))
    return pd.DataFrame(rows).set_index("n_s")


def _within(value: float, printed: str) -> bool:
    return abs(value - float(printed)) <= default_tolerance(printed) * (1 + _EPS)


def score_deflection_table(sc: Scorecard, name: str, printed: Mapping[int, tuple[str, str, str]], computed,
                           *, companion: tuple[Mapping[int, tuple[str, str, str]], object] | None = None) -> list:
    """One scorecard row per printed number of a static-deflection table (Tables B.1, B.2).

    Beyond the thesis (the scoring); the table is Table B.1 or B.2. A row outside its tolerance is ``explained``
    only when one of the checks below holds, else ``open``:

    * ``n_s = 1``, columns 2 and 3 (reason ``erratum``): the printed value is what the model gives with the end load
      at the segment centre (``computed.delta_m_load_at_com``), within half a unit.
    * columns 1 and 2 (``erratum``): :func:`trend_test` finds the printed value an outlier of its own column and
      our value consistent with it; or, with ``companion``, the companion table's rounding interval times the
      factor excludes the printed interval and contains our value (the two thesis tables disagree), or the
      companion row is itself an explained outlier and its scaled interval overlaps the printed one while
      excluding our value (the printed row inherits it).
    * column 3 (``rounding``): it is printed as the difference of the rounded columns 1 and 2, our value lies
      within the sum of their half units of it (:func:`difference_bound`), and neither column-1 nor column-2 row
      of that ``n_s`` is ``open``.

    Parameters
    ----------
    sc : Scorecard
        The scorecard to add the rows to.
    name : str
        Row prefix, e.g. ``"Table B.1"``.
    printed : mapping
        ``n_s -> (delta_u, delta_total, delta_e)`` as printed strings.
    computed : pandas.DataFrame
        Indexed by ``n_s`` with columns ``delta_u_m``, ``delta_m``, ``delta_e_m``, ``delta_m_load_at_com``,
        ``delta_e_m_load_at_com``.
    companion : tuple, optional
        ``(other_printed_table, factor)``: this table should be ``factor`` times the other one; ``factor`` is a
        float, or a mapping ``(n_s, column) -> factor`` (the model's own ratio of the two tables, row by row, which
        carries the small geometric nonlinearity that a single stiffness ratio misses).

    Returns
    -------
    list of Row
        The rows added, in table order.
    """
    added = []
    for n, prow in printed.items():
        r = computed.loc[n]
        statuses = {}
        for col, (label, value) in enumerate(zip(DEFLECTION_COLUMNS[:2], (r.delta_u_m, r.delta_m))):
            kw = {}
            if not _within(value, prow[col]):
                kw = _explain_value(name, printed, n, col, value, r, companion, sc)
            row = sc.add(f"{name} n_s={n} {label}", thesis=prow[col], value=value, unit="m", **kw)
            statuses[col] = row.status
            added.append(row)
        kw = {}
        if not _within(r.delta_e_m, prow[2]):
            kw = _explain_difference(prow, n, r, statuses)
        added.append(sc.add(f"{name} n_s={n} {DEFLECTION_COLUMNS[2]}", thesis=prow[2], value=r.delta_e_m, unit="m",
                            **kw))
    return added


def _explain_value(name, printed, n, col, value, r, companion, sc) -> dict:
    pr = printed[n][col]
    if n == 1:
        ok = col == 1 and _within(r.delta_m_load_at_com, pr)
        return dict(explain=f"the thesis's n_s=1 row carries the end load at the segment centre L/2 (load lumped "
                            f"into m_1): that placement gives {r.delta_m_load_at_com:.5f} m; rows n_s>=2 carry it "
                            "at the tip", reason="erratum", check=ok)
    tt = trend_test({m: p[col] for m, p in printed.items()}, n, value)
    if tt.printed_is_outlier and tt.value_is_consistent:
        return dict(explain=f"outlier of the thesis's own column: its other rows (fit a+b/n^2+c/n^4) predict "
                            f"{tt.prediction:.5f} +- {tt.bound:.5f} m (rounding of those rows), which excludes the "
                            f"printed {pr} and contains ours", reason="erratum", check=True)
    story = (f"last-digit deviation ({abs(value - float(pr)) / default_tolerance(pr):.1f} half-units); trend "
             f"test: prediction {tt.prediction:.5f} +- {tt.bound:.5f} m "
             f"{'excludes' if tt.printed_is_outlier else 'is compatible with'} the printed value and "
             f"{'is compatible with' if tt.value_is_consistent else 'excludes'} ours")
    if companion is not None:
        other, factors = companion
        factor = float(factors[(n, col)]) if isinstance(factors, Mapping) else float(factors)
        lo, hi = scaled_interval(other[n][col], factor)
        mine = last_digit_interval(pr)
        inside = lo * (1 - _EPS) <= value <= hi * (1 + _EPS)
        if not intervals_overlap((lo, hi), mine) and inside:
            return dict(explain=f"the two thesis tables disagree here: the companion table's {other[n][col]} x "
                                f"{factor:.4f} = [{lo:.5f}, {hi:.5f}] m (the model's ratio of the two tables "
                                f"for this row) excludes the printed {pr} and contains ours", reason="erratum",
                        check=True)
        comp_row = sc.rows.get(f"{_companion_name(name)} n_s={n} {DEFLECTION_COLUMNS[col]}")
        if comp_row is not None and comp_row.status == "explained" and intervals_overlap((lo, hi), mine) \
                and not inside:
            return dict(explain=f"inherited from the companion table's outlier at n_s={n}: {other[n][col]} x "
                                f"{factor:.4f} = [{lo:.5f}, {hi:.5f}] m overlaps the printed {pr} and excludes ours",
                        reason="erratum", check=True)
        story += (f"; companion table x {factor:.4f} gives [{lo:.5f}, {hi:.5f}] m, which "
                  f"{'overlaps' if intervals_overlap((lo, hi), mine) else 'misses'} the printed interval and "
                  f"{'contains' if inside else 'excludes'} ours: no test separates the two values")
    return dict(explain=story)


def _companion_name(name: str) -> str:
    return "Table B.1" if name.strip() == "Table B.2" else name


def _explain_difference(prow, n, r, statuses) -> dict:
    pu, pt, pe = prow
    if n == 1:
        ok = _within(r.delta_e_m_load_at_com, pe)
        return dict(explain=f"n_s=1 end load at the segment centre: {r.delta_e_m_load_at_com:.5f} m = F L^3/(4EI) "
                            "(at the tip it is F L^3/(2EI), Eq. (B.8))", reason="erratum", check=ok)
    premise = abs(round(float(pt) - float(pu) + 1e-12, 4) - float(pe)) < 1e-9
    bound = difference_bound(pt, pu)
    close = abs(r.delta_e_m - float(pe)) <= bound * (1 + _EPS)
    parents_ok = all(s != "open" for s in statuses.values())
    text = (f"printed as the difference of the rounded columns ({pt} - {pu} = {pe}: {premise}), which is "
            f"uncertain by {bound:.0e} m; ours {r.delta_e_m:.5f} m is {abs(r.delta_e_m - float(pe)):.1e} m away"
            + ("" if parents_ok else "; a column it is the difference of is itself an open deviation"))
    return dict(explain=text, reason="rounding", check=bool(premise and close and parents_ok))
