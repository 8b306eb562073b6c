"""Paper A as data: the review's methods, techniques, control problems and every cited study, queryable.

The curated dataset ``data/A_review_catalogue/`` holds, in CSV files checked on load:

============================  ====================================================================================
``studies.csv``               one row per (reference number, citing section) of Paper A: what that section says
                              about the study (modelling method, equations of motion, number of links, planar/3D,
                              deflection regime, control technique(s), control problem(s), experiment/simulation);
                              unknown stays empty
``methods.csv``               modelling methods (Sec. A.2.1) and equation-of-motion methods (Sec. A.2.2)
``method_properties.csv``     their advantages and disadvantages as the review lists them (own short words)
``regimes.csv``               small / moderate / large deflection (Sec. A.2.3)
``model_types.csv``           ODE vs PDE models (Sec. A.2.4)
``problems.csv``              the control problems (a)-(h) of Sec. A.3
``techniques.csv``            model-based (Sec. A.3.1) and model-free (Sec. A.3.2) techniques, with a flag for the
                              ones of the lists that refer to Fig. A.1
``technique_properties.csv``  advantages and disadvantages of the two classes
============================  ====================================================================================

Every load validates the schema; a bad file raises :class:`CatalogueError` (a ``ValueError``) naming the file and
the row. Paper A numbers its references 1..159 (the thesis text carries no bibliography, so the numbers are the
only identifiers; the authors are given as the text names them).
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["CatalogueError", "N_REFS", "SECTIONS", "SCHEMA", "load_table", "catalogue", "studies", "methods",
           "method_properties", "techniques", "technique_properties", "problems", "regimes", "model_types",
           "methods_table", "techniques_problems_table", "studies_table", "statements_table", "statement_claims",
           "counts",
           "draw_fig_a1", "catalogue_root"]

#: Highest reference number of Paper A (references are cited as [1] .. [159]).
N_REFS = 159
DATASET = "A_review_catalogue"
SECTIONS = ("A.1", "A.2", "A.2.1", "A.2.1.1", "A.2.1.2", "A.2.1.3", "A.2.1.4", "A.2.2", "A.2.2.1", "A.2.2.2",
            "A.2.2.3", "A.2.3", "A.2.4", "A.3", "A.3.1", "A.3.2", "A.4")
ROLES = ("study", "review", "source", "property", "application", "tuning", "problem example")
CONTEXTS = ("text", "advantage", "disadvantage", "problem")
LINKS = ("", "1", "2", "3", "4", "multi")
SPACES = ("", "planar", "3D")
REGIMES = ("", "small", "moderate", "large")
EVIDENCE = ("", "experiment", "simulation")
TAGS = ("tip_position", "joint_position", "position", "tip_tracking", "joint_tracking", "vibration", "motion", "force")
#: ``position``: the text says "position" without saying whether of the tip or the joint.

#: Required columns of every file; ``key`` columns must be unique together.
SCHEMA = {
    "studies.csv": {"columns": ["ref", "section", "context", "authors", "role", "model", "eom", "links", "space",
                                "deflection", "technique", "problems", "evidence", "application", "note"],
                    "key": ["ref", "section"]},
    "methods.csv": {"columns": ["method", "category", "section", "main", "summary"], "key": ["method"]},
    "method_properties.csv": {"columns": ["method", "kind", "item", "statement", "refs", "section"],
                              "key": ["method", "kind", "item"]},
    "regimes.csv": {"columns": ["regime", "section", "summary", "refs"], "key": ["regime"]},
    "model_types.csv": {"columns": ["model", "kind", "item", "statement", "refs", "section"],
                        "key": ["model", "kind", "item"]},
    "problems.csv": {"columns": ["item", "problem", "tags", "refs", "section"], "key": ["item", "problem"]},
    "techniques.csv": {"columns": ["technique", "class", "listed_in_fig_A1", "section"], "key": ["technique"]},
    "technique_properties.csv": {"columns": ["class", "kind", "item", "statement", "refs", "section"],
                                 "key": ["class", "kind", "item"]},
}


class CatalogueError(ValueError):
    """A catalogue file is missing, has a missing column, a duplicate entry or a value outside its vocabulary."""


# ------------------------------------------------------------------------------------------------ loading
def catalogue_root(root=None) -> Path:
    """Folder holding the catalogue CSVs (beyond the thesis: dataset plumbing for Paper A).

    Parameters
    ----------
    root : path-like, optional
        A folder with the CSV files (tests write bad files to a temporary folder). ``None``: the recorded dataset
        ``data/A_review_catalogue`` (checksums verified through :func:`flexlib.datasets.load`).

    Returns
    -------
    Path
    """
    if root is not None:
        return Path(root)
    from flexlib.workbook import datasets

    ds = datasets.load(DATASET)
    for name in SCHEMA:
        ds.file(name)            # verify every file against the manifest
    return ds.path


def _read(name: str, root) -> tuple[Path, list[dict]]:
    folder = catalogue_root(root)
    path = folder / name
    if not path.is_file():
        raise CatalogueError(f"{path}: file missing from the review catalogue")
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        header = reader.fieldnames or []
        missing = [c for c in SCHEMA[name]["columns"] if c not in header]
        if missing:
            raise CatalogueError(f"{path}: missing required column(s) {missing}; found {header}")
        rows = [dict(r) for r in reader]
    seen = {}
    for i, r in enumerate(rows, start=2):
        if None in r or any(v is None for v in r.values()):
            raise CatalogueError(f"{path}: row {i} (line {i}) has a wrong number of fields")
        key = tuple(r[c].strip() for c in SCHEMA[name]["key"])
        if key in seen:
            raise CatalogueError(f"{path}: row {i} duplicates row {seen[key]} (same {SCHEMA[name]['key']} = {key})")
        seen[key] = i
    return path, rows


def _refs(path, i, text: str) -> list[int]:
    out = []
    for part in filter(None, (p.strip() for p in text.split(";"))):
        try:
            n = int(part)
        except ValueError:
            raise CatalogueError(f"{path}: row {i}: reference {part!r} is not an integer") from None
        if not 1 <= n <= N_REFS:
            raise CatalogueError(f"{path}: row {i}: reference number {n} outside Paper A's list 1..{N_REFS}")
        out.append(n)
    return out


def _check(path, i, field, value, allowed):
    if value not in allowed:
        raise CatalogueError(f"{path}: row {i}: unknown {field} {value!r}; allowed: {sorted(allowed)}")


def _check_section(path, i, sec):
    _check(path, i, "section", sec, SECTIONS)


def load_table(name: str, root=None):
    """One catalogue file as a validated pandas DataFrame (Paper A, Secs. A.2-A.3; beyond the thesis).

    Parameters
    ----------
    name : str
        File name, one of :data:`SCHEMA`.
    root : path-like, optional
        Folder of the CSVs (default: the recorded dataset).

    Returns
    -------
    pandas.DataFrame
        ``studies.csv`` gets an integer ``ref`` column.

    Raises
    ------
    CatalogueError
        Naming the file and the row.
    """
    import pandas as pd

    if name not in SCHEMA:
        raise CatalogueError(f"name must be one of {sorted(SCHEMA)}, got {name!r}")
    path, rows = _read(name, root)
    if name != "methods.csv" and name != "techniques.csv":
        method_names = {r["method"] for r in _read("methods.csv", root)[1]}
        technique_names = {r["technique"] for r in _read("techniques.csv", root)[1]}
    for i, r in enumerate(rows, start=2):
        if "section" in r:
            _check_section(path, i, r["section"])
        if "refs" in r:
            _refs(path, i, r["refs"])
        if name == "methods.csv":
            _check(path, i, "category", r["category"], ("modelling", "equations of motion"))
            _check(path, i, "main", r["main"], ("yes", "no"))
        elif name == "techniques.csv":
            _check(path, i, "class", r["class"], ("model-based", "model-free"))
            _check(path, i, "listed_in_fig_A1", r["listed_in_fig_A1"], ("yes", "no"))
        elif name == "method_properties.csv":
            _check(path, i, "method", r["method"], method_names)
            _check(path, i, "kind", r["kind"], ("advantage", "disadvantage"))
        elif name == "technique_properties.csv":
            _check(path, i, "class", r["class"], ("model-based", "model-free"))
            _check(path, i, "kind", r["kind"], ("advantage", "disadvantage"))
        elif name == "model_types.csv":
            _check(path, i, "model", r["model"], ("ODE", "PDE"))
            _check(path, i, "kind", r["kind"], ("advantage", "disadvantage"))
        elif name == "regimes.csv":
            _check(path, i, "regime", r["regime"], REGIMES[1:])
        elif name == "problems.csv":
            for t in r["tags"].split(";"):
                _check(path, i, "problem tag", t, TAGS)
        elif name == "studies.csv":
            try:
                r["ref"] = int(r["ref"])
            except ValueError:
                raise CatalogueError(f"{path}: row {i}: ref {r['ref']!r} is not an integer") from None
            if not 1 <= r["ref"] <= N_REFS:
                raise CatalogueError(f"{path}: row {i}: reference number {r['ref']} outside Paper A's list "
                                     f"1..{N_REFS}")
            for c in r["context"].split(";"):
                _check(path, i, "context", c, CONTEXTS)
            _check(path, i, "role", r["role"], ROLES)
            for field in ("model", "eom"):
                if r[field]:
                    _check(path, i, f"{field} (method name)", r[field], method_names)
            _check(path, i, "links", r["links"], LINKS)
            _check(path, i, "space", r["space"], SPACES)
            _check(path, i, "deflection", r["deflection"], REGIMES)
            _check(path, i, "evidence", r["evidence"], EVIDENCE)
            for t in filter(None, r["technique"].split(";")):
                _check(path, i, "technique", t, technique_names)
            for t in filter(None, r["problems"].split(";")):
                _check(path, i, "problem tag", t, TAGS)
    frame = pd.DataFrame(rows, columns=SCHEMA[name]["columns"])
    if name == "studies.csv":
        frame["ref"] = frame["ref"].astype(int)
    return frame


def catalogue(root=None):
    """Every citation of Paper A: one row per (study, citing section) with what that section says (Secs. A.1-A.4).

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs (default: the recorded dataset ``data/A_review_catalogue``).

    Returns
    -------
    pandas.DataFrame
        Columns of ``studies.csv``; ``ref`` (int) is Paper A's reference number, ``section`` the citing section.

    Examples
    --------
    >>> cat = catalogue()
    >>> int(cat["ref"].max()), bool(cat.duplicated(["ref", "section"]).any())
    (159, False)
    """
    return load_table("studies.csv", root)


def studies(root=None):
    """One row per cited reference: the union of what all citing sections say (Paper A, Secs. A.1-A.4).

    Beyond the thesis: an aggregation of :func:`catalogue`.

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
        ``ref``, ``authors``, ``sections`` and the ``;``-joined distinct facts per column.
    """
    import pandas as pd

    cat = catalogue(root)
    rows = []
    for ref, grp in cat.groupby("ref", sort=True):
        row = {"ref": int(ref), "authors": next((a for a in grp["authors"] if a), ""),
               "sections": ";".join(grp["section"])}
        for col in ("role", "model", "eom", "links", "space", "deflection", "technique", "problems", "evidence"):
            vals = []
            for v in grp[col]:
                for part in filter(None, str(v).split(";")):
                    if part not in vals:
                        vals.append(part)
            if col == "links":
                vals.sort(key=LINKS.index)
            row[col] = ";".join(vals)
        rows.append(row)
    return pd.DataFrame(rows)


def methods(root=None):
    """Modelling (Sec. A.2.1) and equation-of-motion (Sec. A.2.2) methods.

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
    """
    return load_table("methods.csv", root)


def method_properties(root=None):
    """Advantages and disadvantages of the methods as Secs. A.2.1-A.2.2 list them.

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
    """
    return load_table("method_properties.csv", root)


def techniques(root=None):
    """Model-based (Sec. A.3.1) and model-free (Sec. A.3.2) control techniques.

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
    """
    return load_table("techniques.csv", root)


def technique_properties(root=None):
    """Advantages and disadvantages of model-based and model-free control (Secs. A.3.1, A.3.2).

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
    """
    return load_table("technique_properties.csv", root)


def problems(root=None):
    """The control problems (a)-(h) of Sec. A.3.

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
    """
    return load_table("problems.csv", root)


def regimes(root=None):
    """Small, moderate and large deflection modelling (Sec. A.2.3).

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
    """
    return load_table("regimes.csv", root)


def model_types(root=None):
    """ODE versus PDE models, advantages and disadvantages (Sec. A.2.4).

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
    """
    return load_table("model_types.csv", root)


# ------------------------------------------------------------------------------------------------- tables
def methods_table(root=None):
    """Methods x advantages/disadvantages, the lists of Secs. A.2.1-A.2.2 regenerated from the data.

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
        One row per main method: category, section, counts and the ``|``-joined statements.
    """
    import pandas as pd

    m = methods(root)
    p = method_properties(root)
    rows = []
    for _, r in m[m["main"] == "yes"].iterrows():
        sub = p[p["method"] == r["method"]]
        adv, dis = sub[sub["kind"] == "advantage"], sub[sub["kind"] == "disadvantage"]
        rows.append({"method": r["method"], "category": r["category"], "section": r["section"],
                     "n_advantages": len(adv), "n_disadvantages": len(dis),
                     "advantages": " | ".join(adv["statement"]), "disadvantages": " | ".join(dis["statement"])})
    return pd.DataFrame(rows)


def techniques_problems_table(root=None):
    """Control techniques x control problems: distinct studies of Secs. A.3.1/A.3.2 per pair (beyond the thesis).

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
        ``technique``, ``class``, one column per problem tag (count of distinct studies), ``n_studies``.
    """
    import pandas as pd

    cat = catalogue(root)
    tech = techniques(root).set_index("technique")["class"]
    ctl = cat[cat["section"].isin(["A.3.1", "A.3.2"]) & (cat["technique"] != "")]
    counts = {t: {tag: set() for tag in TAGS} | {"all": set()} for t in tech.index}
    for _, r in ctl.iterrows():
        for t in r["technique"].split(";"):
            counts[t]["all"].add(r["ref"])
            for tag in filter(None, r["problems"].split(";")):
                counts[t][tag].add(r["ref"])
    rows = [{"technique": t, "class": tech[t], **{tag: len(counts[t][tag]) for tag in TAGS},
             "n_studies": len(counts[t]["all"])} for t in tech.index]
    return pd.DataFrame(rows).sort_values(["class", "n_studies", "technique"], ascending=[True, False, True],
                                          ignore_index=True)


def studies_table(root=None):
    """Studies x modelling method x number of links (Secs. A.2.1-A.2.4), as far as the text says.

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
        Counts of distinct studies per (model, links); ``""`` means not stated.
    """
    s = studies(root)
    s = s[s["role"].str.contains("study")]
    frame = s.assign(model=s["model"].replace("", "(not stated)"), links=s["links"].replace("", "(not stated)"))
    tab = frame.pivot_table(index="model", columns="links", values="ref", aggfunc="count", fill_value=0)
    tab = tab.reset_index()
    tab.columns.name = None
    return tab


def _link_class(value: str) -> str:
    parts = set(filter(None, value.split(";")))
    if not parts:
        return ""
    if parts <= {"1", "2"}:
        return "1-2"
    return "3+"


def counts(root=None) -> dict:
    """The catalogue's own counts used to check the review's quantitative statements (beyond the thesis).

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    dict
        Named integer counts (distinct reference numbers).
    """
    cat = catalogue(root)
    st = studies(root)
    study_rows = cat[cat["role"] == "study"]
    study_refs = set(study_rows["ref"])
    linked = st[st["ref"].isin(study_refs) & (st["links"] != "")]
    link_class = linked["links"].map(_link_class)
    mb = set(cat[(cat["section"] == "A.3.1") & (cat["role"] == "study") & (cat["technique"] != "")]["ref"])
    mf = set(cat[(cat["section"] == "A.3.2") & (cat["role"] == "study") & (cat["technique"] != "")]["ref"])
    models = study_rows[study_rows["model"] != ""]
    by_model = {m: len(set(models[models["model"] == m]["ref"])) for m in sorted(set(models["model"]))}
    ctl = cat[cat["section"].isin(["A.3.1", "A.3.2"]) & (cat["technique"] != "")]
    learning = set(ctl[ctl["technique"].str.contains("intelligent control|iterative learning control")]["ref"])
    combined = set(ctl[ctl["technique"].str.count(";") >= 1]["ref"])
    ident = set(cat[(cat["section"] == "A.3.1") & cat["technique"].str.contains("system identification")]["ref"])
    return {
        "cited_refs": int(cat["ref"].nunique()),
        "citations": int(len(cat)),
        "studies": len(study_refs),
        "studies_links_stated": int(len(linked)),
        "studies_1_or_2_links": int((link_class == "1-2").sum()),
        "studies_3plus_links": int((link_class == "3+").sum()),
        "studies_planar_stated": int((st["space"].str.contains("planar")).sum()),
        "studies_3D_stated": int((st["space"].str.contains("3D")).sum()),
        "model_based_studies": len(mb),
        "model_free_studies": len(mf),
        "both_sections": len(mb & mf),
        "control_studies": len(mb | mf),
        "learning_based_studies": len(learning),
        "combined_technique_studies": len(combined),
        "large_deflection_studies": int(len(set(cat[cat["deflection"] == "large"]["ref"]))),
        "small_deflection_stated": int(len(set(cat[cat["deflection"] == "small"]["ref"]))),
        "ode_model_studies": sum(by_model.get(m, 0) for m in ("LPM", "AMM", "FEM")),
        "pde_model_studies": by_model.get("PDE", 0) + by_model.get("ODE-PDE", 0),
        "experiment_stated": int(len(set(cat[cat["evidence"] == "experiment"]["ref"]))),
        "simulation_stated": int(len(set(cat[cat["evidence"] == "simulation"]["ref"]))),
        "identification_studies": len(ident),
        "model_based_control_studies": len(mb),
        **{f"model_{m}": n for m, n in by_model.items()},
    }


def statements_table(root=None):
    """The review's quantitative-sounding statements beside the catalogue's own counts (Secs. A.2.3, A.2.4, A.4).

    Beyond the thesis: each row gives the statement (paraphrased), where it is made, the counts and a verdict
    (``supported``, ``not supported`` or ``cannot decide`` with the reason).

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    pandas.DataFrame
    """
    import pandas as pd

    c = counts(root)
    n12, n3, nl = c["studies_1_or_2_links"], c["studies_3plus_links"], c["studies_links_stated"]
    mb, mf = c["model_based_studies"], c["model_free_studies"]
    models = {k[6:]: v for k, v in c.items() if k.startswith("model_") and not k.startswith("model_based")
              and not k.startswith("model_free")}
    top = max(models, key=models.get)
    rows = [
        ("most studies are limited to planar single-link and two-link manipulators", "A.4; Sec. 1.2",
         f"links stated for {nl} studies: {n12} with 1-2 links, {n3} with 3 or more; planar stated for "
         f"{c['studies_planar_stated']}, 3D for {c['studies_3D_stated']}",
         ("supported for the link count" if n12 > n3 else "not supported for the link count")
         + "; cannot decide 'planar' (the text states planar/3D for only "
         f"{c['studies_planar_stated'] + c['studies_3D_stated']} studies)"),
        ("model-free control methods are used more often than model-based ones", "A.4; Sec. 1.2",
         f"studies with a technique in A.3.2 (model-free): {mf}; in A.3.1 (model-based): {mb}; in both: "
         f"{c['both_sections']}",
         ("supported" if mf > mb else "not supported") + " within the review's own sample (its section placement "
         "decides the class; boundary control appears in both)"),
        ("limited research on FLMs undergoing large deflection", "A.4",
         f"large-deflection studies: {c['large_deflection_studies']} of {c['studies']} cited studies",
         "supported (few), but no threshold is stated: cannot decide what 'limited' means"),
        ("most standard modelling approaches assume small deflections", "A.2.3",
         f"small deflection stated for {c['small_deflection_stated']} study",
         "cannot decide: the text states the regime of too few studies"),
        ("the majority of works rely on ODE models (LPM, AMM, FEM)", "A.2.4",
         f"LPM/AMM/FEM studies: {c['ode_model_studies']}; PDE or ODE-PDE studies: {c['pde_model_studies']}",
         "supported" if c["ode_model_studies"] > c["pde_model_studies"] else "not supported"),
        ("AMM is more widely used than the other modelling methods", "Sec. 2.1.2",
         "; ".join(f"{k}: {v}" for k, v in sorted(models.items())),
         "supported" if top == "AMM" else f"not supported (most frequent: {top})"),
        ("many recent control techniques are based on neural networks and other learning algorithms", "A.4",
         f"studies with intelligent or iterative-learning control: {c['learning_based_studies']} of "
         f"{c['control_studies']} control studies",
         "supported as 'many'; cannot decide 'recent' (no publication years in the text)"),
        ("there is a trend of combining two or more control techniques", "A.3.2; A.4",
         f"control studies naming two or more techniques: {c['combined_technique_studies']} of "
         f"{c['control_studies']}",
         "cannot decide a trend (no publication years in the text); combinations are common"),
        ("most model-based controllers use system identification", "A.3.1",
         f"A.3.1 studies using identification: {c['identification_studies']} of {c['model_based_control_studies']}",
         "supported" if c["identification_studies"] > c["model_based_control_studies"] / 2 else
         "not supported by the studies the section cites (the claim may refer to the wider literature)"),
    ]
    return pd.DataFrame(rows, columns=["statement", "where", "catalogue_counts", "verdict"])


#: Share of the review's cited studies below which the workbook reads "limited research" (the text gives none).
LIMITED_SHARE = 0.10


def statement_claims(root=None) -> list:
    """The review's statements of :func:`statements_table` as claim rows for :class:`flexlib.workbook.Claims`.

    Beyond the thesis. Each statement becomes one claim, or two where one part can be counted in the catalogue and
    the other cannot (the review's "recent" and "trend" need publication years, which its text does not give;
    "planar" is stated for too few studies). The checks are computed from :func:`counts`; a part that cannot be
    counted has no check, so its verdict is ``not testable here`` with the reason. Every count is within the
    review's own sample (its citations), not the wider literature.

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.

    Returns
    -------
    list of dict
        Keyword arguments of :meth:`flexlib.workbook.Claims.add` (``claim, where, evidence, checks, why``).
    """
    c = counts(root)
    n12, n3, nl = c["studies_1_or_2_links"], c["studies_3plus_links"], c["studies_links_stated"]
    npl, n3d = c["studies_planar_stated"], c["studies_3D_stated"]
    mb, mf = c["model_based_studies"], c["model_free_studies"]
    models = {k[6:]: v for k, v in c.items() if k.startswith("model_") and not k.startswith("model_based")
              and not k.startswith("model_free")}
    top = max(models, key=models.get)
    others = max(v for k, v in models.items() if k != "AMM")
    n_ctl, n_st = c["control_studies"], c["studies"]
    sample = "in the review's own citations"
    return [
        dict(claim="most studies are limited to single-link and two-link manipulators", where="A.4; Sec. 1.2",
             evidence=f"links stated for {nl} studies: {n12} with 1-2 links, {n3} with 3 or more",
             checks={"1-2 link studies > half of those stating the link count": n12 > nl / 2},
             why=f"counted {sample}"),
        dict(claim="most studies are limited to planar manipulators", where="A.4; Sec. 1.2",
             evidence=f"planar stated for {npl} studies, 3D for {n3d}, neither for {n_st - npl - n3d} of {n_st}",
             checks={}, why=f"the text states planar or 3D for only {npl + n3d} of {n_st} cited studies"),
        dict(claim="model-free control methods are used more often than model-based ones", where="A.4; Sec. 1.2",
             evidence=f"studies with a technique in A.3.2 (model-free): {mf}; in A.3.1 (model-based): {mb}; "
                      f"in both: {c['both_sections']}",
             checks={"model-free studies > model-based studies": mf > mb},
             why=f"counted {sample}; the section a study is cited in decides its class"),
        dict(claim="research on FLMs undergoing large deflection is limited", where="A.4",
             evidence=f"large-deflection studies: {c['large_deflection_studies']} of {n_st} cited studies "
                      f"({100 * c['large_deflection_studies'] / n_st:.1f} %)",
             checks={f"large-deflection studies < {100 * LIMITED_SHARE:.0f} % of the cited studies (the "
                     f"workbook's reading of 'limited')": c["large_deflection_studies"] < LIMITED_SHARE * n_st},
             why=f"the text gives no threshold for 'limited'; counted {sample}"),
        dict(claim="most standard modelling approaches assume small deflections", where="A.2.3",
             evidence=f"small deflection stated for {c['small_deflection_stated']} study",
             checks={}, why="the text states the deflection regime of too few studies to count"),
        dict(claim="the majority of works rely on ODE models (LPM, AMM, FEM)", where="A.2.4",
             evidence=f"LPM/AMM/FEM studies: {c['ode_model_studies']}; PDE or ODE-PDE studies: "
                      f"{c['pde_model_studies']}",
             checks={"ODE-model studies > PDE and ODE-PDE studies": c["ode_model_studies"] > c["pde_model_studies"]},
             why=f"counted {sample} (studies naming a model)"),
        dict(claim="AMM is more widely used than the other modelling methods", where="Sec. 2.1.2",
             evidence="; ".join(f"{k}: {v}" for k, v in sorted(models.items())),
             checks={f"AMM is the most frequent model ({models['AMM']} against at most {others})": top == "AMM"},
             why=f"counted {sample}"),
        dict(claim="many control techniques are based on neural networks and other learning algorithms",
             where="A.4",
             evidence=f"studies with intelligent or iterative-learning control: {c['learning_based_studies']} of "
                      f"{n_ctl} control studies",
             checks={"learning-based studies >= a quarter of the control studies (the workbook's 'many')":
                     c["learning_based_studies"] >= n_ctl / 4},
             why=f"no threshold for 'many' in the text; counted {sample}"),
        dict(claim="the learning-based control techniques are recent", where="A.4",
             evidence=f"{c['learning_based_studies']} learning-based studies; no publication years in the text",
             checks={}, why="the text gives no publication years (it has no bibliography)"),
        dict(claim="combining two or more control techniques is common", where="A.3.2; A.4",
             evidence=f"control studies naming two or more techniques: {c['combined_technique_studies']} of {n_ctl}",
             checks={"combined-technique studies > half of the control studies":
                     c["combined_technique_studies"] > n_ctl / 2},
             why=f"counted {sample}"),
        dict(claim="combining control techniques is a trend (increasing over time)", where="A.3.2; A.4",
             evidence=f"{c['combined_technique_studies']} combined-technique studies; no publication years",
             checks={}, why="a trend needs publication years, which the text does not give"),
        dict(claim="most model-based controllers use system identification", where="A.3.1",
             evidence=f"A.3.1 studies using identification: {c['identification_studies']} of "
                      f"{c['model_based_control_studies']}",
             checks={"identification studies > half of the A.3.1 control studies":
                     c["identification_studies"] > c["model_based_control_studies"] / 2},
             why="not so among the studies A.3.1 cites; the claim may refer to the wider literature"),
    ]


# ------------------------------------------------------------------------------------------------- Fig. A.1
def draw_fig_a1(root=None, ax=None):
    """Fig. A.1 (control schemes) drawn by code from ``techniques.csv``: a two-level tree of boxes.

    The figure's image is not part of the thesis text; the techniques are the lists of Secs. A.3.1 and A.3.2 that
    refer to it (``listed_in_fig_A1 == "yes"``).

    Parameters
    ----------
    root : path-like, optional
        Folder of the CSVs.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into (a new figure otherwise).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    t = techniques(root)
    t = t[t["listed_in_fig_A1"] == "yes"]
    if ax is None:
        fig, ax = plt.subplots(figsize=(9.0, 6.5))
    else:
        fig = ax.figure
    ax.set_axis_off()
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    box = dict(boxstyle="round,pad=0.3", fc="white", ec="0.2", lw=1.0)

    def node(x, y, text, **kw):
        ax.text(x, y, text, ha="center", va="center", fontsize=kw.pop("fs", 8), bbox={**box, **kw})

    node(0.5, 0.95, "Control schemes for FLMs", fc="0.9", fs=10)
    for x, cls in ((0.25, "model-based"), (0.75, "model-free")):
        ax.plot([0.5, 0.5, x, x], [0.925, 0.89, 0.89, 0.855], color="0.3", lw=0.8)
        node(x, 0.83, f"{cls.capitalize()} control\n(Sec. A.3.{1 if cls == 'model-based' else 2})", fc="0.95", fs=9)
        leaves = list(t[t["class"] == cls]["technique"])
        ys = np.linspace(0.74, 0.04, max(len(leaves), 2))[: len(leaves)]
        xl = x - 0.17
        ax.plot([xl, xl], [0.80, ys[-1]], color="0.3", lw=0.8)
        for y, name in zip(ys, leaves):
            ax.plot([xl, xl + 0.03], [y, y], color="0.3", lw=0.8)
            ax.text(xl + 0.035, y, name, ha="left", va="center", fontsize=8,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.5", lw=0.6))
    return fig
