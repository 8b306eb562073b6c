"""The Paper A catalogue (flexlib.review): schema checks on load, tables, Fig. A.1, statement counts."""
import shutil

import pytest

import flexlib as fl
from flexlib.studies import review


@pytest.fixture()
def copy(tmp_path):
    src = review.catalogue_root()
    for name in review.SCHEMA:
        shutil.copy(src / name, tmp_path / name)
    return tmp_path


def _edit(path, old, new):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_catalogue_probe():
    cat = review.catalogue()
    assert str(cat["ref"].dtype).startswith("int")
    assert "section" in cat.columns
    assert set(cat["ref"]) == set(range(1, review.N_REFS + 1))       # every reference is cited somewhere
    assert not cat.duplicated(["ref", "section"]).any()
    assert set(cat["section"]) <= set(review.SECTIONS)


def test_known_citations():
    cat = review.catalogue().set_index(["ref", "section"])
    assert cat.loc[(57, "A.2.1.3"), "links"] == "4" and cat.loc[(57, "A.2.1.3"), "model"] == "FEM"
    assert cat.loc[(22, "A.2.1.1"), "model"] == "LPM"
    assert cat.loc[(68, "A.2.1.4"), "evidence"] == "experiment"
    assert (38, "A.2.3") in cat.index and cat.loc[(38, "A.2.3"), "deflection"] == "small"


def test_bad_method_name(copy):
    _edit(copy / "studies.csv", "22,A.2.1.1,text,Subedi et al.,source,LPM", "22,A.2.1.1,text,Subedi et al.,source,LMP")
    with pytest.raises(review.CatalogueError, match=r"studies.csv: row \d+: unknown model.*'LMP'"):
        review.catalogue(copy)


def test_reference_outside_list(copy):
    _edit(copy / "studies.csv", "\n159,", "\n160,")
    with pytest.raises(ValueError, match=r"studies.csv: row \d+: reference number 160 outside"):
        review.catalogue(copy)
    _edit(copy / "method_properties.csv", "less accurate,9,", "less accurate,0,")
    with pytest.raises(ValueError, match=r"method_properties.csv: row 4: reference number 0"):
        review.method_properties(copy)


def test_duplicate_entry(copy):
    lines = (copy / "studies.csv").read_text().splitlines()
    (copy / "studies.csv").write_text("\n".join(lines + [lines[5]]) + "\n")
    with pytest.raises(review.CatalogueError, match=rf"studies.csv: row {len(lines) + 1} duplicates row 6"):
        review.catalogue(copy)


def test_missing_column(copy):
    _edit(copy / "techniques.csv", "technique,class,", "technique,klass,")
    with pytest.raises(review.CatalogueError, match=r"techniques.csv: missing required column\(s\) \['class'\]"):
        review.techniques(copy)


def test_missing_file_and_bad_values(copy):
    (copy / "regimes.csv").unlink()
    with pytest.raises(review.CatalogueError, match="regimes.csv: file missing"):
        review.regimes(copy)
    _edit(copy / "studies.csv", "28,A.2.1.1,text,Sun et al.,study,LPM,,1,", "28,A.2.1.1,text,Sun et al.,study,LPM,,7,")
    with pytest.raises(review.CatalogueError, match="unknown links '7'"):
        review.catalogue(copy)


def test_tables_regenerate_the_lists():
    mt = review.methods_table().set_index("method")
    assert list(mt.index[:4]) == ["LPM", "AMM", "FEM", "TMM"]            # the four main methods of A.2.1
    assert mt.loc["FEM", "n_advantages"] == 5 and mt.loc["Kane", "n_advantages"] == 6
    assert len(review.problems()["item"].unique()) == 8                    # items (a)-(h)
    tp = review.techniques_problems_table()
    assert tp["n_studies"].sum() > 0 and set(tp["class"]) == {"model-based", "model-free"}
    assert review.studies_table()["model"].str.contains("AMM").any()


def test_counts_and_statements_are_consistent():
    c = review.counts()
    assert c["studies_1_or_2_links"] + c["studies_3plus_links"] == c["studies_links_stated"]
    assert c["cited_refs"] == review.N_REFS
    st = review.statements_table()
    assert len(st) >= 5 and st["verdict"].str.contains("cannot decide").any()


def test_fig_a1_draws_every_listed_technique():
    import matplotlib
    matplotlib.use("Agg")
    fig = review.draw_fig_a1()
    texts = {t.get_text() for t in fig.axes[0].texts}
    listed = review.techniques()
    listed = listed[listed["listed_in_fig_A1"] == "yes"]["technique"]
    assert set(listed) <= texts and len(listed) == 8 + 14


def test_statement_claims_give_computed_verdicts():
    import flexlib as fl

    cl = fl.Claims("A")
    verdicts = {r["claim"]: cl.add(**r) for r in review.statement_claims()}
    assert verdicts["most model-based controllers use system identification"] == "fails"      # 10 of 35
    assert verdicts["AMM is more widely used than the other modelling methods"] == "holds"
    assert verdicts["the learning-based control techniques are recent"] == "not testable here"
    # every statement of the statements table is covered by at least one claim
    stm = review.statements_table()
    assert len(cl.rows) >= len(stm)
