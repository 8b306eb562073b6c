"""`make book`: the workbook as a static HTML site under build/book/, built offline.

Generates the Sphinx sources into build/book-src/ and runs ``sphinx-build -W --keep-going`` on them:

- one chapter per paper, A..F: the notebooks **as ``make figures`` executed them** (build/notebooks/*.ipynb,
  copied; never executed again here);
- a landing page (what the workbook is, how to run it, what each paper reproduces: the title and first paragraph
  of each notebook's opening cell, and the row counts of its scorecard);
- the scorecard, the claims, the inputs read back (setup) and the errata, each one page generated from
  figures/<paper>/{scorecard,claims,setup,errata}.csv, as sortable and filterable tables;
- the data provenance page: data/README.md (written by ``make data`` from the metadata) and the checksum
  manifest data/MANIFEST.sha256, per dataset;
- the API reference of ``flexlib``, one page per subpackage, by autodoc + napoleon from the numpydoc docstrings;
- Sphinx's own search (a static index, no server).

Usage: python tools/build_book.py [--out build/book] [--jobs N] [--papers C]   (--papers: a preview of some
chapters in build/book-preview/)
Fails with the reason when an executed notebook is missing or was executed from other sources than
notebooks/ holds now (run ``make figures``), and on any Sphinx warning.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BOOK_TOOLS = ROOT / "tools" / "book"
EXECUTED = ROOT / "build" / "notebooks"
SRC = ROOT / "build" / "book-src"
KINDS = {  # page name -> (CSV under figures/<paper>/, title, what it is, columns shown or None for all)
    "scorecard": ("scorecard.csv", "Reproduction scorecard",
                  "Every number of the thesis a notebook reproduces: the thesis value, the value computed here, "
                  "the tolerance and the kind of agreement (the status). The statuses are explained on the "
                  "landing page.", None),
    "claims": ("claims.csv", "Claims",
               "Statements of the thesis that are not a single number, each tested in its notebook: the evidence "
               "computed, the verdict and the checks behind it.", None),
    "setup": ("setup.csv", "Inputs read back",
              "Numbers the thesis states as inputs of an experiment (a start angle, a count curated from a "
              "sentence). The notebook reads them back from what it used; their agreement is no evidence of "
              "reproduction, so they are kept out of the scorecard.", None),
    "errata": ("errata.csv", "Errata",
               "Misprints found in the thesis while reproducing it: what is printed, what is correct, and the "
               "evidence computed in the notebook.", None),
}
STATUSES = ["match", "fitted", "constructed", "explained", "open", "mismatch"]


class BookError(RuntimeError):
    """The book cannot be built; the message says why and what to run."""


ONLY: str | None = None      # --papers: build only these chapters (a quick preview of one paper)


def papers() -> list[Path]:
    """The paper notebooks in the thesis's order (A..F), as in the Makefile's NOTEBOOKS."""
    found = sorted(p for p in (ROOT / "notebooks").glob("*.ipynb")
                   if not p.name.endswith((".part1.ipynb", ".part2.ipynb")))
    if ONLY is not None:
        found = [p for p in found if p.name[0] in ONLY]
    if not found:
        raise BookError("no notebooks under notebooks/" + (f" for papers {ONLY}" if ONLY else ""))
    return found


def _code(nb: dict) -> list[str]:
    return ["".join(c["source"]) if isinstance(c["source"], list) else c["source"]
            for c in nb["cells"] if c["cell_type"] == "code"]


def executed_notebooks() -> list[tuple[Path, dict]]:
    """Each paper's executed notebook, checked to be complete and executed from the current sources."""
    missing = [p.name for p in papers() if not (EXECUTED / p.name).exists()]
    if missing:
        raise BookError(f"build/notebooks/ has no executed {', '.join(missing)}: run `make figures` first "
                        "(the book shows the notebooks as make figures executed them; it never runs them)")
    out = []
    for src in papers():
        nb = json.loads((EXECUTED / src.name).read_text(encoding="utf-8"))
        if _code(nb) != _code(json.loads(src.read_text(encoding="utf-8"))):
            raise BookError(f"build/notebooks/{src.name} was executed from other code than notebooks/{src.name} "
                            "holds now: run `make figures` again")
        unexecuted = sum(1 for c in nb["cells"] if c["cell_type"] == "code" and c["source"]
                         and c.get("execution_count") is None)
        if unexecuted:
            raise BookError(f"build/notebooks/{src.name} has {unexecuted} code cell(s) that did not run "
                            "(an interrupted or failed make figures): run `make figures` again")
        out.append((src, nb))
    return out


def opening(nb: dict) -> tuple[str, str]:
    """Title (the first heading) and first paragraph of a notebook's opening markdown cell."""
    for cell in nb["cells"]:
        if cell["cell_type"] != "markdown":
            continue
        text = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
        title, paras, cur = None, [], []
        for line in text.splitlines():
            if line.startswith("# ") and title is None:
                title = line[2:].strip()
            elif not line.strip():
                if cur:
                    paras.append(" ".join(cur))
                    cur = []
            elif not line.startswith("#"):
                cur.append(line.strip())
        if cur:
            paras.append(" ".join(cur))
        first = paras[0] if paras else ""
        return title or "", re.sub(r"(\*\*|__|`)", "", first)    # plain text: no Markdown emphasis or code marks
    return "", ""


def read_csv(path: Path) -> tuple[list[str], list[dict]]:
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames or []), list(reader)


def combined_csv(name: str, letters: list[str]) -> tuple[Path | None, list[dict]]:
    """All papers' figures/<paper>/<name> as one CSV under build/book-src/_data (None when no rows)."""
    header, rows = None, []
    for letter in letters:
        path = ROOT / "figures" / letter / name
        if not path.exists():
            continue
        h, r = read_csv(path)
        if header is None:
            header = h
        elif h != header:
            raise BookError(f"figures/{letter}/{name} has columns {h}, other papers {header}")
        rows += r
    if not rows:
        return None, []
    out = SRC / "_data" / name
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=header)
        w.writeheader()
        w.writerows(rows)
    return out, rows


def write_csv(path: Path, header: list[str], rows: list[list]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def status_counts(letters: list[str]) -> dict[str, dict[str, int]]:
    counts = {}
    for letter in letters:
        c = {s: 0 for s in STATUSES}
        for kind in ("scorecard", "claims", "setup"):
            path = ROOT / "figures" / letter / KINDS[kind][0]
            rows = read_csv(path)[1] if path.exists() else []
            if kind == "scorecard":
                for r in rows:
                    c[r["status"]] = c.get(r["status"], 0) + 1
                c["rows"] = len(rows)
            else:
                c[kind] = len(rows)
        errata = ROOT / "figures" / letter / "errata.csv"
        c["errata"] = len(read_csv(errata)[1]) if errata.exists() else 0
        counts[letter] = c
    return counts


def page_results(letters: list[str]) -> list[str]:
    names = []
    counts = status_counts(letters)
    for kind, (csv_name, title, what, columns) in KINDS.items():
        path, rows = combined_csv(csv_name, letters)
        lines = [f"# {title}", "", what, ""]
        lines += ["Generated by `tools/build_book.py` from "
                  + ", ".join(f"`figures/{x}/{csv_name}`" for x in letters
                              if (ROOT / "figures" / x / csv_name).exists())
                  + ". Click a column header to sort; type in the box to filter.", ""]
        if kind == "scorecard":
            summary = SRC / "_data" / "scorecard_summary.csv"
            write_csv(summary, ["paper", "rows"] + STATUSES,
                      [[x, counts[x]["rows"]] + [counts[x].get(s, 0) for s in STATUSES] for x in letters])
            lines += ["## Rows per paper and status", "", "```{datatable} ../_data/scorecard_summary.csv", "```", "",
                      "## All rows", ""]
        if path is None:
            lines += [f"No paper has a row in its `{csv_name}` yet.", ""]
        else:
            lines += [f"{len(rows)} rows from {len({r['paper'] for r in rows})} papers.", "",
                      f"```{{datatable}} ../_data/{csv_name}"]
            if columns:
                lines.append(f":columns: {', '.join(columns)}")
            lines += ["```", ""]
        (SRC / "results" / f"{kind}.md").write_text("\n".join(lines), encoding="utf-8")
        names.append(f"results/{kind}")
    return names


def page_data() -> str:
    """data/README.md (generated from the metadata) and the checksum manifest, per dataset."""
    readme = (ROOT / "data" / "README.md").read_text(encoding="utf-8")
    rows = []
    for line in (ROOT / "data" / "MANIFEST.sha256").read_text(encoding="utf-8").splitlines():
        if not line.strip():
            continue
        digest, name = line.split(maxsplit=1)
        name = name.lstrip("*").strip()
        dataset, _, rest = name.partition("/")
        size = (ROOT / "data" / name).stat().st_size if (ROOT / "data" / name).exists() else ""
        rows.append([dataset, rest, size, digest])
    write_csv(SRC / "_data" / "manifest.csv", ["dataset", "file", "bytes", "sha256"], rows)
    meta_rows = []
    for meta in sorted((ROOT / "data").glob("*/metadata.json")):
        m = json.loads(meta.read_text(encoding="utf-8"))
        meta_rows.append([meta.parent.name, m.get("kind", ""), m.get("generator", m.get("source", "")),
                          m.get("seed", ""), ", ".join(map(str, m.get("tuned_to", []) or []))
                          if isinstance(m.get("tuned_to"), list) else m.get("tuned_to", "")])
    write_csv(SRC / "_data" / "metadata.csv", ["dataset", "kind", "generator or source", "seed", "tuned to"],
              meta_rows)
    text = readme.rstrip() + "\n\n" + "\n".join([
        "## The checksum manifest", "",
        f"`data/MANIFEST.sha256` lists {len(rows)} files in {len({r[0] for r in rows})} datasets; "
        "`flexlib.datasets` checks a file's checksum on every read.", "",
        "```{datatable} _data/manifest.csv", "```", "",
        "## Metadata at a glance", "",
        "From each dataset's `metadata.json`.", "",
        "```{datatable} _data/metadata.csv", "```", ""])
    (SRC / "data.md").write_text(text, encoding="utf-8")
    return "data"


def modules() -> dict[str, list[str]]:
    """Subpackage -> its public modules, found on disk (no import): no private or __main__ module."""
    pkg = ROOT / "flexlib"
    groups: dict[str, list[str]] = {"flexlib": []}
    for path in sorted(pkg.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if any(p.startswith("_") and p != "__init__" for p in parts):
            continue
        if parts[-1] == "__init__":
            parts = parts[:-1]
        name = ".".join(parts)
        group = ".".join(parts[:2]) if len(parts) >= 2 and (pkg / parts[1]).is_dir() else "flexlib"
        groups.setdefault(group, []).append(name)
    return groups


def page_api() -> list[str]:
    (SRC / "api").mkdir(parents=True, exist_ok=True)
    names = []
    for group, mods in modules().items():
        title = f"``{group}``" if group != "flexlib" else "``flexlib`` (top level)"
        lines = [title, "=" * len(title), ""]
        if group == "flexlib":
            lines += [".. automodule:: flexlib", "   :no-members:", ""]
            mods = [m for m in mods if m != "flexlib"]
        else:
            lines += [f".. automodule:: {group}", "   :no-members:", ""]
            mods = [m for m in mods if m != group]
        for mod in mods:
            head = f"``{mod}``"
            lines += [head, "-" * len(head), "", f".. automodule:: {mod}", ""]
        (SRC / "api" / f"{group}.rst").write_text("\n".join(lines), encoding="utf-8")
        names.append(group)
    index = ["API reference", "=============", "",
             "The package ``flexlib``, generated from its numpydoc docstrings (autodoc and napoleon); the "
             "equations they cite are the thesis's (``Eq. (B.9)``). One page per subpackage, laid out by role "
             "as in the README's *Architecture*.", "",
             ".. toctree::", "   :maxdepth: 1", ""] + [f"   {n}" for n in names] + [""]
    (SRC / "api" / "index.rst").write_text("\n".join(index), encoding="utf-8")
    return ["api/index"]


def page_index(chapters: list[tuple[str, str, str]], results: list[str], data: str, api: list[str],
               letters: list[str]) -> None:
    counts = status_counts(letters)
    rows = []
    for (doc, title, summary), letter in zip(chapters, letters):
        c = counts[letter]
        rows.append([letter, title, summary, c["rows"], c.get("match", 0), c["claims"], c["errata"]])
    write_csv(SRC / "_data" / "papers.csv",
              ["paper", "chapter", "what it reproduces (the notebook's opening)", "scorecard rows", "match",
               "claims", "errata"], rows)
    lines = [
        "# The flexible-link manipulator workbook", "",
        "An executable companion to D. Subedi's PhD thesis *Modeling and Control of Flexible Link "
        "Manipulators* (University of Agder, 2022). Each of the thesis's six papers is a Jupyter notebook that "
        "derives its models again, regenerates its figures and tables from code, and compares every number it "
        "can with the thesis. This site shows those notebooks with the outputs of the last `make figures`, "
        "so they can be read without installing or running anything.", "",
        "## Running it yourself", "",
        "On a Debian or Ubuntu machine with Python 3.11 and `make`, in a clone of the repository:", "",
        "```bash",
        "make figures   # executes the six notebooks; writes figures/ and figures/REPRODUCTION.md",
        "make test      # unit tests, doctests and every notebook in fast mode",
        "make verify    # compares the regenerated tables with the committed ones",
        "make book      # this site, from the notebooks make figures executed (build/book/index.html)",
        "```", "",
        "The first target run creates `.venv/` with the exact versions of `environment.txt`.", "",
        "## The papers", "",
        "```{datatable} _data/papers.csv", "```", "",
        "## How to read the scorecard", "",
        "Each reproduced number carries a status: `match` (an independent prediction inside the tolerance), "
        "`fitted` (the thesis value was used to fit a parameter), `constructed` (agreement holds by construction), "
        "`explained` (outside the tolerance, with a reason and a check computed in the notebook), `open` "
        "(outside, with only a story) and `mismatch` (outside and unexplained; every notebook asserts there is "
        "none). Statements that are not a single number are tested as claims.", "",
        "```{toctree}", ":caption: Papers", ":maxdepth: 1", ""] + [d for d, _, _ in chapters] + [
        "```", "",
        "```{toctree}", ":caption: Results", ":maxdepth: 1", ""] + results + [
        "```", "",
        "```{toctree}", ":caption: Data and code", ":maxdepth: 1", "", data] + api + ["```", ""]
    (SRC / "index.md").write_text("\n".join(lines), encoding="utf-8")


def _figure_key(name: str) -> tuple:
    """Thesis order of a figure name: "D.8" < "D.10" < "D.10a" < slugs ("D.broad_filters"), alphabetical."""
    m = re.fullmatch(r"[A-F]\.(\d+)([a-z]?)(.*)", name)
    return (0, int(m.group(1)), m.group(2), m.group(3)) if m else (1, 0, "", name)


def _figure_cell(letter: str, name: str, caption: str) -> dict:
    path = f"../figures/{letter}/fig_{name}.png"
    return {"cell_type": "markdown", "metadata": {"tags": ["book-figure"]}, "source": "\n".join([
        f"```{{figure}} {path}", f":alt: {caption}", "", f"{caption} (`figures/{letter}/fig_{name}.png`)", "```"])}


def attach_figures(nb: dict, letter: str) -> tuple[int, int]:
    """Show each figure the notebook saved, after the code cell that names it.

    The notebooks save their figures with ``fl.savefig(fig, "D.8")`` and display none inline, so the executed
    notebook holds no image. Each ``figures/<paper>/fig_<name>.png`` is placed in a markdown cell right after the
    first code cell that calls ``savefig`` and holds the name as a string literal (else the first code cell that
    holds it); the figures no cell names literally (names built at run time) follow in a last section, in the
    thesis's order. Returns (placed after a cell, placed in the last section)."""
    files = sorted((ROOT / "figures" / letter).glob("fig_*.png"), key=lambda p: _figure_key(p.stem[4:]))
    code = [(i, "".join(c["source"]) if isinstance(c["source"], list) else c["source"])
            for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code"]
    after: dict[int, list[str]] = {}
    rest = []
    for f in files:
        name = f.stem[4:]
        quoted = (f'"{name}"', f"'{name}'")
        hits = [i for i, src in code if "savefig" in src and any(q in src for q in quoted)] or \
               [i for i, src in code if any(q in src for q in quoted)]
        (after.setdefault(hits[0], []).append(name) if hits else rest.append(name))

    def caption(name: str) -> str:
        return f"Fig. {name}" if _figure_key(name)[0] == 0 else f"Figure {name} (beyond the thesis)"

    cells = []
    for i, cell in enumerate(nb["cells"]):
        cells.append(cell)
        cells += [_figure_cell(letter, n, caption(n)) for n in after.get(i, [])]
    if rest:
        cells.append({"cell_type": "markdown", "metadata": {}, "source":
                      f"## Further figures of Paper {letter}\n\nFigures under `figures/{letter}/` whose names the "
                      "notebook builds at run time, in the thesis's order."})
        cells += [_figure_cell(letter, n, caption(n)) for n in rest]
    if nb.get("nbformat", 4) == 4 and nb.get("nbformat_minor", 0) >= 5:     # cell ids are required from 4.5 on
        for k, cell in enumerate(cells):
            cell.setdefault("id", f"book-{k}")
    nb["cells"] = cells
    return sum(len(v) for v in after.values()), len(rest)


WIDGET = "application/vnd.jupyter.widget-view+json"


def static_widgets(nb: dict) -> int:
    """A static page cannot run ipywidgets: each widget output becomes a note saying where it runs (its text
    fallback is the widget's repr, ``interactive(children=(FloatSlider(...``, no help to a reader), and the saved
    widget state is dropped. Returns the number of widgets replaced."""
    n = 0
    for cell in nb["cells"]:
        for out in cell.get("outputs", []):
            if WIDGET in out.get("data", {}):
                out["data"] = {"text/plain": "[an interactive explorer (ipywidgets) is here when the notebook runs in "
                                             "JupyterLab: make lab]"}
                n += 1
    nb.get("metadata", {}).pop("widgets", None)
    return n


def copy_mathjax() -> None:
    """MathJax 2 from the pinned jupyter-server-mathjax package (no CDN), without the unused SVG output."""
    import jupyter_server_mathjax

    static = Path(jupyter_server_mathjax.__file__).parent / "static"
    shutil.copytree(static, SRC / "_static" / "mathjax",
                    ignore=shutil.ignore_patterns("SVG", "localization"))


def generate() -> list[str]:
    shutil.rmtree(SRC, ignore_errors=True)
    SRC.mkdir(parents=True)
    notebooks = executed_notebooks()
    shutil.copy2(BOOK_TOOLS / "conf.py", SRC / "conf.py")
    shutil.copytree(BOOK_TOOLS / "_ext", SRC / "_ext", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(BOOK_TOOLS / "_static", SRC / "_static")
    copy_mathjax()
    (SRC / "papers").mkdir()
    (SRC / "results").mkdir()
    chapters, letters = [], []
    shutil.copytree(ROOT / "figures", SRC / "figures", ignore=shutil.ignore_patterns("*.csv", "*.md"))
    for src, nb in notebooks:
        letter = src.name[0]
        placed, rest = attach_figures(nb, letter)
        static_widgets(nb)
        (SRC / "papers" / src.name).write_text(json.dumps(nb, ensure_ascii=False), encoding="utf-8")
        print(f"[book] {src.name}: {placed} figures after the cell that saves them, {rest} in a last section",
              flush=True)
        title, summary = opening(nb)
        chapters.append((f"papers/{src.stem}", title, summary))
        letters.append(src.name[0])
    every = sorted(p.name for p in (ROOT / "figures").iterdir() if p.is_dir())
    results = page_results(every)
    data = page_data()
    api = page_api()
    page_index(chapters, results, data, api, letters)
    return [c[0] for c in chapters]


def build(out: Path, jobs: str) -> int:
    shutil.rmtree(out, ignore_errors=True)
    doctrees = ROOT / "build" / "book-doctrees"
    shutil.rmtree(doctrees, ignore_errors=True)
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    cmd = [sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q", "-j", jobs,
           "-d", str(doctrees), str(SRC), str(out)]
    return subprocess.call(cmd, cwd=ROOT, env=env)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="output folder (default build/book; build/book-preview with --papers)")
    ap.add_argument("--jobs", default="2", help="sphinx-build -j (default 2)")
    ap.add_argument("--papers", default=None,
                    help="only these chapters, e.g. 'C' or 'AD' (a preview; the result pages keep every paper)")
    args = ap.parse_args(argv)
    global ONLY
    ONLY = args.papers
    if args.out is None:   # a partial preview never replaces the complete book the tests check
        args.out = str(ROOT / "build" / ("book-preview" if ONLY else "book"))
    start = time.perf_counter()
    try:
        chapters = generate()
    except BookError as exc:
        print(f"[book] cannot build: {exc}", file=sys.stderr)
        return 2
    print(f"[book] sources in {SRC.relative_to(ROOT)} ({len(chapters)} chapters); running sphinx-build", flush=True)
    rc = build(Path(args.out), args.jobs)
    seconds = time.perf_counter() - start
    if rc != 0:
        print(f"[book] sphinx-build failed (exit {rc}; warnings are errors) after {seconds:.0f} s", file=sys.stderr)
        return rc
    print(f"[book] built in {seconds:.0f} s: open {Path(args.out).relative_to(ROOT) if Path(args.out).is_relative_to(ROOT) else args.out}/index.html", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
