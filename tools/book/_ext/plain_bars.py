"""Docstrings write absolute values and norms as ``|x|`` and ``|x_d - f(q)|``; reStructuredText reads a pair of
bars as a substitution reference. Before autodoc parses a docstring, escape every ``|`` that does not open a
line (a line that starts with ``| `` or ``+-`` is a line block or a grid table and is left alone) and is not
inside a literal (double backquotes) — the text shows exactly as written in the source."""
from __future__ import annotations

import re

_LITERAL = re.compile(r"(``.+?``)")


def _escape(line: str) -> str:
    stripped = line.lstrip()
    if stripped.startswith(("| ", "+-", "+=")) or stripped == "|" or "|" not in line:
        return line
    parts = _LITERAL.split(line)
    return "".join(p if p.startswith("``") else p.replace("|", r"\|") for p in parts)


def escape_bars(app, what, name, obj, options, lines):
    lines[:] = [_escape(line) for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", escape_bars)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
