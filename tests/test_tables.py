"""Scoring printed tables (flexlib.tables), fixed-step ode23 (flexlib.ode23), frequency read-out (flexlib.readout)."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import flexlib as fl
from flexlib.models import ode23
from flexlib.workbook import readout, tables


def printed_series(a=0.042, b=0.01, scale=1.0, n_values=range(1, 11)):
    return {n: f"{round(scale * (a + b / n ** 2), 4):.4f}" for n in n_values}


def test_trend_test_recovers_a_smooth_column_and_flags_an_outlier():
    col = printed_series()
    exact = 0.042 + 0.01 / 16
    tt = tables.trend_test(col, 4, exact)
    assert abs(tt.prediction - exact) <= tt.bound and tt.value_is_consistent and not tt.printed_is_outlier
    col[4] = f"{float(col[4]) - 0.0003:.4f}"          # a misprint three units of the last digit low
    tt = tables.trend_test(col, 4, exact)
    assert tt.printed_is_outlier and tt.value_is_consistent
    assert 0 < tt.bound < 2e-4                         # half a unit times sum |w|


def test_trend_test_bad_input():
    with pytest.raises(ValueError, match="n=11"):
        tables.trend_test(printed_series(), 11, 0.0)
    with pytest.raises(ValueError, match="at least 4"):
        tables.trend_test(printed_series(), 2, 0.0, rows=range(2, 5))


def test_intervals_and_difference_bound():
    assert tables.scaled_interval("0.0425", 2.0) == pytest.approx((0.0849, 0.0851))
    assert tables.intervals_overlap((0, 1), (1, 2)) and not tables.intervals_overlap((0, 1), (1.1, 2))
    assert tables.difference_bound("0.0435", "0.0060") == pytest.approx(1e-4)
    with pytest.raises(ValueError, match="factor"):
        tables.scaled_interval("0.1", 0.0)


def table_of(values):
    return pd.DataFrame([dict(n_s=n, delta_u_m=u, delta_m=t, delta_e_m=t - u, delta_m_load_at_com=c,
                              delta_e_m_load_at_com=c - u) for n, (u, t, c) in values.items()]).set_index("n_s")


def test_score_deflection_table_statuses():
    ns = range(1, 11)
    u = {n: 0.0058 + 0.0057 / n ** 2 for n in ns}
    t = {n: 0.0422 + 0.0235 / n ** 2 for n in ns}
    printed = {n: (f"{u[n]:.4f}", f"{t[n]:.4f}", f"{round(t[n], 4) - round(u[n], 4):.4f}") for n in ns}
    printed[1] = (printed[1][0], "0.0400", f"{0.0400 - round(u[1], 4):.4f}")      # n_s = 1: load at the centre
    printed[5] = (f"{float(printed[5][0]) - 0.0003:.4f}", printed[5][1],          # a misprint in column 1
                  f"{float(printed[5][1]) - float(printed[5][0]) + 0.0003:.4f}")
    computed = table_of({n: (u[n], t[n], 0.04 if n == 1 else t[n]) for n in ns})
    sc = fl.Scorecard("B")
    rows = tables.score_deflection_table(sc, "Table B.1", printed, computed)
    assert len(rows) == 30
    st = {r.item: r.status for r in rows}
    assert st["Table B.1 n_s=1 delta_vL"] == "explained" and sc.rows["Table B.1 n_s=1 delta_vL"].reason == "erratum"
    assert st["Table B.1 n_s=5 delta_vL^u"] == "explained"
    assert st["Table B.1 n_s=3 delta_vL"] == "match"
    assert all(r.status != "mismatch" for r in rows)
    assert all(r.check is True for r in rows if r.status == "explained")
    # a value a few units off with no supporting evidence stays open
    computed.loc[7, "delta_m"] += 2e-4
    computed.loc[7, "delta_e_m"] += 2e-4
    tables.score_deflection_table(sc, "Table B.1", printed, computed)
    assert sc.rows["Table B.1 n_s=7 delta_vL"].status == "open"
    assert sc.rows["Table B.1 n_s=7 delta_vL^e"].status == "open"       # its parent column is open


def test_lpm_deflection_table_reproduces_table_b1_row_2():
    beam = fl.lab.paper_b_beam()
    tab = tables.lpm_deflection_table(lambda n: fl.lpm.LumpedBeam(beam, n), 4.5, n_values=[2])
    assert round(tab.loc[2, "delta_u_m"], 4) == 0.0072 and round(tab.loc[2, "delta_m"], 4) == 0.0480
    with pytest.raises(ValueError, match="load_kg"):
        tables.lpm_deflection_table(lambda n: fl.lpm.LumpedBeam(beam, n), -1.0)


def test_ode23_fixed_step_is_third_order():
    err = [abs(ode23.fixed_step_run(lambda x: -x, [1.0], h, int(round(1 / h)))[0] - np.exp(-1)) for h in (0.1, 0.05)]
    assert 7.0 < err[0] / err[1] < 9.0


def test_ode23_amplification_limits():
    M, C = np.eye(1), np.zeros((1, 1))
    # undamped oscillator: |R(i w h)| = sqrt(1 - (wh)^4/12 + (wh)^6/36) > 1 beyond wh = sqrt(3)
    assert ode23.amplification(M, C, np.array([[1.0]]), 1.0) < 1.0
    assert ode23.amplification(M, C, np.array([[4.0]]), 1.0) > 1.0
    assert abs(ode23.stability_function(-1.0)) == pytest.approx(1 / 3)
    with pytest.raises(ValueError, match="square"):
        ode23.amplification(np.eye(2), np.zeros((1, 1)), np.eye(2), 0.01)
    with pytest.raises(ValueError, match="h"):
        ode23.amplification(M, C, M, 0.0)


def test_peak_count_spread_brackets_the_frequency():
    est = readout.peak_count_frequencies(2.5195)
    assert est.min() < 2.5195 < est.max() and np.ptp(est) < 0.03
    with pytest.raises(ValueError, match="fewer than two peaks"):
        readout.peak_count_frequencies(0.1, windows=(3.0,))
