"""The scorecard's rules: every status path, every validation error, the CSV round trip and the aggregation."""
from __future__ import annotations

import numpy as np
import pytest

from flexlib.workbook import scorecard as scm
from flexlib.workbook.scorecard import REASONS, STATUSES, Scorecard, ScorecardError, aggregate, default_tolerance, last_digit_interval, read_scorecard


@pytest.mark.parametrize("printed, tol", [("0.0115", 5e-5), ("3.24", 5e-3), ("42.48", 5e-3), ("2", 0.5),
                                         ("3.8991e3", 0.05), ("1.87", 5e-3), ("-0.5", 0.05), (".5", 0.05)])
def test_default_tolerance_is_half_the_last_digit(printed, tol):
    assert default_tolerance(printed) == pytest.approx(tol)


@pytest.mark.parametrize("bad", ["about 3", "", "1.2.3", 0.5])
def test_default_tolerance_refuses_what_is_not_a_printed_number(bad):
    with pytest.raises(ValueError, match="printed"):
        default_tolerance(bad)


def test_last_digit_interval():
    low, high = last_digit_interval("0.0375")
    assert low == pytest.approx(0.03745) and high == pytest.approx(0.03755)


def test_statuses_are_the_published_set():
    assert STATUSES == ("match", "fitted", "constructed", "explained", "open", "mismatch")
    assert REASONS == ("erratum", "rounding", "integrator", "synthetic", "resolution")


# --- every status path --------------------------------------------------------------------------------------
def status(**kw):
    base = dict(item="x", thesis="0.0115", value=0.01154, unit="m")
    base.update(kw)
    return Scorecard("B").add(**base)


def test_match_within_the_default_tolerance():
    assert status().status == "match"
    assert status(value=0.01145).status == "match"          # exactly half a unit off: still in
    assert status(thesis=2.42, value=2.5, rtol=0.05).status == "match"
    assert status(thesis=2.42, value=2.5, tol=0.1).status == "match"


def test_outside_tolerance_without_anything_is_a_mismatch():
    assert status(value=0.01156).status == "mismatch"


def test_fitted_and_constructed_within_tolerance():
    row = status(fitted="hub mass m_h2 fitted to this row")
    assert row.status == "fitted" and row.basis == "hub mass m_h2 fitted to this row"
    row = status(constructed="truth tuned to it")
    assert row.status == "constructed" and row.basis == "truth tuned to it"


@pytest.mark.parametrize("kind", ["fitted", "constructed"])
def test_fitted_or_constructed_outside_tolerance_is_a_mismatch(kind):
    row = status(value=0.0125, **{kind: "some basis"})
    assert row.status == "mismatch" and "outside its tolerance" in row.note


@pytest.mark.parametrize("check", [True, np.True_, np.bool_(abs(0.01156 - 0.0115) < 1e-4)])
def test_explained_needs_reason_and_a_true_check(check):
    row = status(value=0.01156, explain="columns rounded", reason="rounding", check=check)
    assert row.status == "explained" and row.check is True and row.reason == "rounding"
    assert type(row.check) is bool


@pytest.mark.parametrize("kw", [dict(explain="a story"),
                                dict(explain="a story", reason="synthetic"),
                                dict(explain="a story", reason="rounding", check=False),
                                dict(explain="a story", reason="rounding", check=np.False_),
                                dict(explain="a story", check=True)])
def test_open_when_the_evidence_is_missing_or_fails(kw):
    row = status(value=0.01156, **kw)
    assert row.status == "open"


def test_explanation_of_a_row_within_tolerance_keeps_match():
    assert status(explain="x", reason="rounding", check=True).status == "match"


@pytest.mark.parametrize("kw", [{}, dict(explain="x", reason="erratum", check=True), dict(fitted="p")])
def test_nan_value_is_a_mismatch(kw):
    row = status(value=float("nan"), **kw)
    assert row.status == "mismatch" and "NaN" in row.note


# --- validation ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kw, word", [
    (dict(explain="x", reason="because", check=True), "reason"),
    (dict(explain="x", reason="rounding", check="True"), "check"),
    (dict(explain="x", reason="rounding", check=1), "check"),
    (dict(explain="x", reason="rounding", check=[True]), "check"),
    (dict(fitted="a", constructed="b"), "fitted or constructed"),
    (dict(reason="rounding"), "reason"),
    (dict(check=True), "check"),
    (dict(fitted=""), "fitted"),
    (dict(constructed=3), "constructed"),
    (dict(explain=""), "explain"),
    (dict(tol=1e-3, rtol=1e-3), "tol or rtol"),
    (dict(tol=-1.0), "tolerance"),
    (dict(thesis=1.0), "printed string"),
    (dict(thesis="about 3"), "must be a number"),
    (dict(value="x"), "must be a number"),
    (dict(value=True), "must be a number"),
    (dict(item=""), "item"),
])
def test_bad_input_names_the_argument(kw, word):
    with pytest.raises(ValueError, match=word):
        status(**kw)


def test_bad_paper_letter():
    with pytest.raises(ValueError, match="paper"):
        Scorecard("Z")


def test_assert_no_mismatch_allows_open_but_not_mismatch():
    sc = Scorecard("B")
    sc.add("a", "1.0", 1.0, "-")
    sc.add("b", "1.0", 2.0, "-", explain="only a story")
    sc.assert_no_mismatch()
    sc.add("c", "1.0", 2.0, "-")
    with pytest.raises(ScorecardError, match="c: thesis 1"):
        sc.assert_no_mismatch()
    with pytest.raises(ScorecardError, match="no rows"):
        Scorecard("A").assert_no_mismatch()


def test_rerunning_a_cell_replaces_its_row():
    sc = Scorecard("C")
    sc.add("x", "1.0", 5.0, "-")
    sc.add("x", "1.0", 1.0, "-")
    assert len(sc.rows) == 1
    sc.assert_no_mismatch()


def test_counts_cover_every_status():
    sc = Scorecard("C")
    sc.add("a", "1.0", 1.0, "-")
    sc.add("b", "1.0", 1.0, "-", fitted="p")
    sc.add("c", "1.0", 2.0, "-", explain="s")
    assert list(sc.counts()) == list(STATUSES)
    assert sc.counts() == {"match": 1, "fitted": 1, "constructed": 0, "explained": 0, "open": 1, "mismatch": 0}


# --- files --------------------------------------------------------------------------------------------------
def full_card():
    sc = Scorecard("B")
    sc.add("m", "0.0115", 0.01152, "m")
    sc.add("f", "3.24", 3.2401, "Hz", fitted="truth stiffness")
    sc.add("k", "0.0403", 0.04031, "m", constructed="synthetic truth tuned to it")
    sc.add("e", "0.0375", 0.03742, "m", explain="rounded columns", reason="rounding", check=True)
    sc.add("o, with | pipe", "2.42", 2.51, "Hz", explain="story", reason="synthetic", check=False)
    sc.add("x", "2.42", 2.51, "Hz", explain="story only")
    sc.erratum("Eq. (B.10)", "k' = k^2/(2k)", "k' = k/2", "series springs")
    return sc


def test_csv_round_trip(tmp_path):
    sc = full_card()
    path = sc.save(tmp_path / "B")
    header = path.read_text().splitlines()[0]
    assert header == "paper,item,thesis,value,unit,tolerance,status,reason,check,basis,note"
    rows = read_scorecard(path)
    assert [r["item"] for r in rows] == list(sc.rows)
    for r in rows:
        orig = sc.rows[r["item"]]
        assert r["status"] == orig.status and r["reason"] == orig.reason and r["check"] == orig.check
        assert r["basis"] == orig.basis and r["note"] == orig.note and r["unit"] == orig.unit
        assert r["thesis"] == pytest.approx(orig.thesis) and r["value"] == pytest.approx(orig.value, rel=1e-5)
    assert [r["check"] for r in rows] == [None, None, None, True, False, None]
    assert (tmp_path / "B" / "errata.csv").read_text().count("\n") == 2


def test_read_scorecard_names_the_file_with_missing_columns(tmp_path):
    path = tmp_path / "scorecard.csv"
    path.write_text("paper,item,thesis,value,unit,tolerance,status,note\nB,a,1,1,-,0.5,match,\n")
    with pytest.raises(ValueError, match="scorecard.csv.*missing"):
        read_scorecard(path)


def test_aggregate_table_has_one_column_per_status_and_lists_open_rows_first(tmp_path):
    full_card().save(tmp_path / "B")
    sc = Scorecard("C")
    sc.add("c-open", "1.0", 2.0, "-", explain="story")
    sc.add("c-match", "1.0", 1.0, "-")
    sc.save(tmp_path / "C")
    readme = tmp_path / "README.md"
    readme.write_text("x\n<!-- scorecard:start -->\nstale-block\n<!-- scorecard:end -->\ny\n")
    text = aggregate(tmp_path, readme=readme).read_text()
    table = readme.read_text()
    assert "| paper | rows | match | fitted | constructed | explained | open | mismatch | claims |" in table
    assert "| B | 6 | 1 | 1 | 1 | 1 | 2 | 0 | 0 |" in table and "| C | 2 | 1 | 0 | 0 | 0 | 1 | 0 | 0 |" in table
    assert "stale-block" not in table
    open_at = text.index("## Open deviations")
    assert open_at < text.index("## Paper B") < text.index("## Paper C")
    open_section = text[open_at:text.index("## Paper B")]
    assert "c-open" in open_section and "o, with \\| pipe" in open_section and "story only" in open_section
    assert "| m |" not in open_section
    assert "Eq. (B.10)" in text and "**explained**" in text


def test_aggregate_refuses_an_unknown_status(tmp_path):
    (tmp_path / "B").mkdir()
    (tmp_path / "B" / "scorecard.csv").write_text(",".join(scm.COLUMNS) + "\nB,a,1,1,-,0.5,great,,,,\n")
    with pytest.raises(ValueError, match="unknown status"):
        aggregate(tmp_path)


def test_claims_verdict_is_computed_from_the_checks_and_aggregated(tmp_path):
    from flexlib.workbook.claims import Claims, read_claims
    full_card().save(tmp_path / "B")
    cl = Claims("B")
    assert cl.add("shrinks", "Fig. B.1", "4 mm -> 1 mm", {"after < before": 1 < 4}) == "holds"
    assert cl.add("both", "Fig. B.2", "a 1, b 3", {"a < 2": True, "b < 2": np.bool_(False)}, why="b misses") \
        == "holds partly"
    assert cl.add("never", "Fig. B.3", "c 5", {"c < 2": False}, why="c is 5") == "fails"
    assert cl.add("untested", "Sec. B.4", "no data", why="no recording is public") == "not testable here"
    with pytest.raises(ValueError, match="needs `why`"):
        cl.add("no reason", "Fig. B.5", "d 5", {"d < 2": False})
    with pytest.raises(ValueError, match="computed boolean"):
        cl.add("typed", "Fig. B.6", "e", {"e": "True"})
    with pytest.raises(ValueError, match="twice"):
        cl.add("shrinks", "Fig. B.1", "again", {"x": True})
    rows = read_claims(cl.save(tmp_path / "B"))
    assert [r["verdict"] for r in rows] == ["holds", "holds partly", "fails", "not testable here"]
    assert rows[1]["checks"] == "a < 2: True; b < 2: False"
    readme = tmp_path / "README.md"
    readme.write_text("<!-- scorecard:start -->\n<!-- scorecard:end -->\n")
    text = aggregate(tmp_path, readme=readme).read_text()
    assert "| B | 6 | 1 | 1 | 1 | 1 | 2 | 0 | 4 | 1 | 1 | 1 | 1 |" in readme.read_text()
    weak = text[text.index("## Claims that fail"):text.index("## Open deviations")]
    assert weak.index("never") < weak.index("both") and "shrinks" not in weak and "untested" not in weak


# --- the set-up table: inputs read back ----------------------------------------------------------------------
def test_setup_rows_are_kept_apart_from_the_rows_and_their_counts(tmp_path):
    from flexlib.workbook.scorecard import SETUP_COLUMNS, read_setup
    sc = Scorecard("D")
    r = sc.setup("Sec. D.4 joint 1 start angle", thesis="90", value=90.0000001, unit="deg",
                 source="the dataset's first sample; the dataset was made by the same quintic")
    assert r.agrees and r.tolerance == 0.5 and not sc.rows
    assert sum(sc.counts().values()) == 0
    sc.setup("Sec. E.5 tip start x", thesis=3.0, value=3.0004, unit="m", source="rigid forward kinematics", tol=1e-3)
    sc.setup("Sec. E.5 tip start x", thesis=3.0, value=3.0, unit="m", source="rerun", tol=1e-3)   # re-run replaces
    assert len(sc.inputs) == 2
    sc.assert_no_mismatch()                       # set-up rows alone are something checked
    path = sc.save(tmp_path / "D")
    setup = tmp_path / "D" / "setup.csv"
    assert setup.read_text().splitlines()[0] == ",".join(SETUP_COLUMNS)
    rows = read_setup(setup)
    assert [x["item"] for x in rows] == list(sc.inputs) and all(x["agrees"] is True for x in rows)
    assert rows[1]["tolerance"] == pytest.approx(1e-3) and rows[1]["source"] == "rerun"
    assert read_scorecard(path) == []             # no reproduced row was written
    # a scorecard without set-up rows removes a stale setup.csv
    Scorecard("D").save(tmp_path / "D")
    assert not setup.exists()


def test_a_setup_row_that_disagrees_fails_the_notebook():
    sc = Scorecard("E")
    assert sc.setup("tip start y", thesis="1.5", value=1.7, unit="m", source="start chosen by hand").agrees is False
    with pytest.raises(ScorecardError, match="set-up tip start y: thesis 1.5, the run used 1.7"):
        sc.assert_no_mismatch()


@pytest.mark.parametrize("kw, word", [
    (dict(item="", thesis="1", value=1.0, unit="m", source="s"), "item"),
    (dict(item="a", thesis="1", value=1.0, unit="m", source=""), "source"),
    (dict(item="a", thesis="1", value=1.0, unit="m", source=None), "source"),
    (dict(item="a", thesis=1.0, value=1.0, unit="m", source="s"), "printed string"),
    (dict(item="a", thesis="1", value="x", unit="m", source="s"), "read-back value"),
    (dict(item="a", thesis="1", value=1.0, unit="m", source="s", tol=-1.0), "tolerance"),
])
def test_setup_bad_input_names_the_argument(kw, word):
    with pytest.raises(ValueError, match=word):
        Scorecard("D").setup(**kw)


def test_aggregate_shows_inputs_read_back_apart_and_counts_them(tmp_path):
    sc = Scorecard("D")
    sc.setup("joint 1 start angle | deg", thesis="90", value=90.0, unit="deg", source="the dataset")
    sc.setup("joint 1 end angle", thesis="80", value=80.0, unit="deg", source="the dataset")
    sc.save(tmp_path / "D")
    full_card().save(tmp_path / "B")
    readme = tmp_path / "README.md"
    readme.write_text("<!-- scorecard:start -->\n<!-- scorecard:end -->\n")
    text = aggregate(tmp_path, readme=readme).read_text()
    table = readme.read_text()
    assert table.splitlines()[1].endswith("| inputs read back |")
    assert "| D | 0 | 0 | 0 | 0 | 0 | 0 | 0 | 0 | 0 | 0 | 0 | 0 | 2 |" in table
    assert "| B | 6 | 1 | 1 | 1 | 1 | 2 | 0 | 0 | 0 | 0 | 0 | 0 | 0 |" in table
    d = text[text.index("## Paper D"):]
    assert "no reproduced thesis number" in d
    section = d[d.index("### Paper D: inputs read back"):]
    assert "joint 1 start angle \\| deg" in section and "| yes |" in section
    assert "inputs read back" not in text[text.index("## Paper B"):text.index("## Paper D")]
