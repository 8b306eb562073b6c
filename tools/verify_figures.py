"""`make verify`: does this machine's regeneration reproduce the committed results?

Usage: python tools/verify_figures.py [--against REV] [--report PATH]

Compares every file under figures/ as left by the last `make figures` with the version committed at REV (default
HEAD); README.md's generated blocks come from the scorecards compared here:

* tables (CSV) and text (Markdown): the same rows, columns and words; every number within a relative tolerance
  (default 1e-6, per-file/column overrides with a reason in tools/verify_tolerances.toml) or within one unit of
  the last digit both sides printed (a value that moved by 1e-15 across a rounding boundary prints one unit apart;
  a table cannot resolve less than its printed digit, and such flips are counted, not hidden);
* PNG figures: by pixels (share of pixels whose colour moved by more than 16/255); reported, never failed — font
  hinting and anti-aliasing differ between machines;
* files: a committed table that the last `make figures` did not write (and that no other target owns, see the
  [[elsewhere]] entries) or a new table that is not committed is a change.

It prints a reproduction report (identical / within tolerance / changed, with the file, row and column of every
change beyond tolerance), writes it to build/verify_report.md, and exits 1 only when something changed beyond
tolerance (2 on a usage error).
"""
from __future__ import annotations

import argparse
import csv
import io
import math
import re
import subprocess
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TOLERANCES = ROOT / "tools" / "verify_tolerances.toml"
STAMP = ROOT / "build" / "figures.stamp"
TEXT_SUFFIXES = {".csv", ".md"}
PIXEL_DELTA = 16 / 255          # a pixel counts as changed when a channel moved by more than this
NUMBER = re.compile(r"(?<![A-Za-z_])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![A-Za-z_\d])"
                    r"|(?<![A-Za-z_])[-+]?(?:nan|inf)(?![A-Za-z_])")


# ------------------------------------------------------------------------------------------------ tolerances

@dataclass(frozen=True)
class Tolerance:
    rtol: float
    atol: float
    reason: str = ""


@dataclass
class Rules:
    default: Tolerance
    overrides: list[dict] = field(default_factory=list)
    elsewhere: dict[str, str] = field(default_factory=dict)

    def for_cell(self, path: str, column: str | None) -> Tolerance:
        tol = self.default
        for o in self.overrides:
            if o["file"] == path and (not o.get("columns") or column in o["columns"]):
                tol = Tolerance(float(o.get("rtol", tol.rtol)), float(o.get("atol", tol.atol)), o["reason"])
        return tol


def load_rules(path: Path = TOLERANCES) -> Rules:
    """Read tools/verify_tolerances.toml; every override must give its reason."""
    try:
        raw = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SystemExit(f"verify: cannot read {path}: {exc}")
    d = raw.get("default", {})
    default = Tolerance(float(d.get("rtol", 1e-6)), float(d.get("atol", 0.0)), "default")
    overrides = raw.get("override", [])
    for o in overrides:
        if not o.get("file") or not str(o.get("reason", "")).strip():
            raise SystemExit(f"verify: every [[override]] in {path} needs 'file' and a 'reason': {o}")
        for k in ("rtol", "atol"):
            if k in o and not (isinstance(o[k], (int, float)) and 0 <= o[k] < 1):
                raise SystemExit(f"verify: {k} of the override for {o['file']} must be in [0, 1), got {o[k]!r}")
    elsewhere = {}
    for e in raw.get("elsewhere", []):
        if not e.get("file") or not str(e.get("target", "")).strip():
            raise SystemExit(f"verify: every [[elsewhere]] in {path} needs 'file' and 'target': {e}")
        elsewhere[e["file"]] = e["target"]
    return Rules(default, overrides, elsewhere)


# ------------------------------------------------------------------------------------------------ numbers

def _last_digit_unit(text: str) -> float:
    """One unit of the last printed digit of a number as written (``'3.28757e-09'`` -> 1e-14)."""
    t = text.lower().lstrip("+-")
    if t in ("nan", "inf"):
        return 0.0
    mant, _, exp = t.partition("e")
    decimals = len(mant.partition(".")[2])
    return 10.0 ** (int(exp or 0) - decimals)


def compare_numbers(a: str, b: str, tol: Tolerance) -> str:
    """``'identical'``, ``'close'`` (within rtol/atol), ``'digit'`` (one printed unit apart) or ``'changed'``."""
    if a == b:
        return "identical"
    x, y = float(a), float(b)
    if math.isnan(x) or math.isnan(y):
        return "identical" if math.isnan(x) and math.isnan(y) else "changed"
    if math.isinf(x) or math.isinf(y):
        return "identical" if x == y else "changed"
    diff = abs(x - y)
    if diff <= max(tol.rtol * max(abs(x), abs(y)), tol.atol):
        return "close"
    if diff <= max(_last_digit_unit(a), _last_digit_unit(b)) * (1 + 1e-9):
        return "digit"
    return "changed"


def compare_text(a: str, b: str, tol: Tolerance) -> tuple[str, str]:
    """Compare two strings: words exactly, numbers by :func:`compare_numbers`. Returns (verdict, detail)."""
    if a == b:
        return "identical", ""
    ta, tb = NUMBER.split(a), NUMBER.split(b)
    na, nb = NUMBER.findall(a), NUMBER.findall(b)
    if ta != tb or len(na) != len(nb):
        return "changed", f"{a!r} -> {b!r}"
    worst = "identical"
    order = ["identical", "close", "digit", "changed"]
    for x, y in zip(na, nb):
        v = compare_numbers(x, y, tol)
        if order.index(v) > order.index(worst):
            worst = v
            detail = f"{x} -> {y}"
    return worst, (detail if worst != "identical" else "")


# ------------------------------------------------------------------------------------------------ files

@dataclass
class FileResult:
    path: str
    verdict: str                  # identical | within | changed | pixels | new | missing | elsewhere
    cells: int = 0
    close: int = 0
    digit: int = 0
    changes: list[str] = field(default_factory=list)
    note: str = ""

    def tally(self, verdict: str, where: str) -> None:
        """Count one compared cell or line; a change beyond tolerance is listed with ``where``."""
        self.cells += 1
        if verdict == "close":
            self.close += 1
        elif verdict == "digit":
            self.digit += 1
        elif verdict == "changed":
            self.changes.append(where)

    def finish(self) -> "FileResult":
        self.verdict = "changed" if self.changes else ("within" if self.close or self.digit else "identical")
        return self


def _csv_rows(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


def compare_csv(path: str, old: str, new: str, rules: Rules) -> FileResult:
    ro, rn = _csv_rows(old), _csv_rows(new)
    res = FileResult(path, "identical")
    if not ro or not rn or ro[0] != rn[0]:
        res.verdict = "changed"
        res.changes.append(f"header {ro[:1]} -> {rn[:1]}")
        return res
    header = ro[0]
    if len(ro) != len(rn):
        res.changes.append(f"{len(ro) - 1} rows -> {len(rn) - 1} rows")
    for i, (a, b) in enumerate(zip(ro[1:], rn[1:]), start=1):
        if len(a) != len(b):
            res.changes.append(f"row {i}: {len(a)} cells -> {len(b)} cells")
            continue
        for col, x, y in zip(header, a, b):
            v, detail = compare_text(x, y, rules.for_cell(path, col))
            res.tally(v, f"row {i} ({a[0]}), column {col!r}: {detail}")
    return res.finish()


def compare_lines(path: str, old: str, new: str, rules: Rules) -> FileResult:
    lo, ln = old.splitlines(), new.splitlines()
    res = FileResult(path, "identical")
    if len(lo) != len(ln):
        res.changes.append(f"{len(lo)} lines -> {len(ln)} lines")
    for i, (a, b) in enumerate(zip(lo, ln), start=1):
        v, detail = compare_text(a, b, rules.for_cell(path, None))
        res.tally(v, f"line {i}: {detail[:300]}")
    return res.finish()


def compare_png(path: str, old: bytes, new: bytes) -> FileResult:
    import numpy as np
    from PIL import Image

    if old == new:
        return FileResult(path, "identical")
    a = np.asarray(Image.open(io.BytesIO(old)).convert("RGB"), float) / 255
    b = np.asarray(Image.open(io.BytesIO(new)).convert("RGB"), float) / 255
    if a.shape != b.shape:
        return FileResult(path, "pixels", note=f"size {a.shape[1]}x{a.shape[0]} -> {b.shape[1]}x{b.shape[0]} px")
    moved = np.max(np.abs(a - b), axis=2) > PIXEL_DELTA
    return FileResult(path, "pixels", note=f"{100 * moved.mean():.3f} % of pixels moved by > 16/255")


# ------------------------------------------------------------------------------------------------ git

def _git(*args: str, binary: bool = False):
    out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"verify: git {' '.join(args)} failed: {out.stderr.decode().strip()}")
    return out.stdout if binary else out.stdout.decode()


def committed_files(rev: str) -> list[str]:
    names = _git("ls-tree", "-r", "--name-only", rev, "--", "figures").split()
    return sorted(names)


def verify(rev: str = "HEAD", rules: Rules | None = None) -> list[FileResult]:
    """Compare the working tree's figures/ with ``rev``."""
    rules = rules or load_rules()
    _git("rev-parse", "--verify", f"{rev}^{{commit}}")
    stamp = STAMP.stat().st_mtime if STAMP.exists() else None
    old_names = committed_files(rev)
    new_names = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "figures").rglob("*") if p.is_file())
    results = []
    for name in sorted(set(old_names) | set(new_names)):
        p = ROOT / name
        if name in rules.elsewhere:
            results.append(FileResult(name, "elsewhere", note=f"written by `{rules.elsewhere[name]}`, not compared"))
            continue
        if name not in old_names:
            results.append(FileResult(name, "new", note="written by make figures but not committed"))
            continue
        if not p.exists():
            results.append(FileResult(name, "missing", note="committed but absent from the working tree"))
            continue
        if stamp is not None and p.stat().st_mtime < stamp:
            results.append(FileResult(name, "missing", note="committed, but the last make figures did not write it"))
            continue
        old = _git("show", f"{rev}:{name}", binary=True)
        new = p.read_bytes()
        suffix = p.suffix.lower()
        if suffix == ".png":
            results.append(compare_png(name, old, new))
        elif suffix == ".csv":
            results.append(compare_csv(name, old.decode(), new.decode(), rules))
        elif suffix in TEXT_SUFFIXES:
            results.append(compare_lines(name, old.decode(), new.decode(), rules))
        else:
            results.append(FileResult(name, "identical" if old == new else "changed",
                                      changes=[] if old == new else ["bytes differ"]))
    return results


FAILING = {"changed", "new", "missing"}


def report(results: list[FileResult], rev: str, rules: Rules) -> str:
    counts = {}
    for r in results:
        counts[r.verdict] = counts.get(r.verdict, 0) + 1
    lines = [f"# Reproduction report: working tree vs {rev}", "",
             f"Default tolerance: rtol {rules.default.rtol:g}, atol {rules.default.atol:g}, or one unit of the last "
             "printed digit; PNGs by pixels (reported only).", "",
             "| verdict | files |", "|---|---|"]
    for k in ("identical", "within", "pixels", "elsewhere", "changed", "new", "missing"):
        if counts.get(k):
            lines.append(f"| {k} | {counts[k]} |")
    within = [r for r in results if r.verdict == "within"]
    if within:
        lines += ["", "## Within tolerance", ""]
        lines += [f"- {r.path}: {r.close} cells within rtol/atol, {r.digit} one printed digit apart "
                  f"(of {r.cells})" for r in within]
    pixels = [r for r in results if r.verdict == "pixels"]
    if pixels:
        lines += ["", "## Figures whose pixels differ (reported, not failed)", ""]
        lines += [f"- {r.path}: {r.note}" for r in pixels]
    bad = [r for r in results if r.verdict in FAILING]
    if bad:
        lines += ["", "## Changed beyond tolerance", ""]
        for r in bad:
            lines.append(f"- **{r.path}** ({r.verdict}){': ' + r.note if r.note else ''}")
            lines += [f"  - {c}" for c in r.changes[:20]]
            if len(r.changes) > 20:
                lines.append(f"  - ... and {len(r.changes) - 20} more")
    lines += ["", "Result: " + ("REPRODUCED (nothing beyond tolerance)" if not bad else
                                f"{len(bad)} file(s) changed beyond tolerance")]
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default="HEAD", help="git revision holding the committed results (default HEAD)")
    ap.add_argument("--report", default=str(ROOT / "build" / "verify_report.md"), help="where to write the report")
    args = ap.parse_args(argv)
    rules = load_rules()
    results = verify(args.against, rules)
    text = report(results, args.against, rules)
    out = Path(args.report)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(text, end="")
    print(f"[verify] report written to {out}")
    return 1 if any(r.verdict in FAILING for r in results) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
