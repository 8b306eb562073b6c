"""``.. datatable:: path.csv`` — a CSV file as a table whose cells are plain text.

``csv-table`` parses each cell as reStructuredText, so a cell such as ``max |a - b|`` or ``x_`` becomes a
substitution or a reference; the workbook's CSVs hold formulas and evidence strings, so here every cell is
text. The table gets the class ``datatable``: ``_static/datatable.js`` makes its columns sortable and adds a
filter box. Options: ``:columns:`` (comma-separated subset, in that order), ``:caption:``.
"""
from __future__ import annotations

import csv
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive, directives


class DataTable(Directive):
    required_arguments = 1
    has_content = False
    option_spec = {"columns": directives.unchanged, "caption": directives.unchanged}

    def run(self):
        env = self.state.document.settings.env
        rel, path = env.relfn2path(self.arguments[0])
        env.note_dependency(rel)
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
        if not rows:
            raise self.error(f"{self.arguments[0]}: empty CSV (no header)")
        header, body = rows[0], rows[1:]
        if "columns" in self.options:
            wanted = [c.strip() for c in self.options["columns"].split(",")]
            missing = [c for c in wanted if c not in header]
            if missing:
                raise self.error(f"{self.arguments[0]}: no column(s) {missing} (has {header})")
            idx = [header.index(c) for c in wanted]
            header, body = wanted, [[r[i] if i < len(r) else "" for i in idx] for r in body]
        table = nodes.table(classes=["datatable"])
        if "caption" in self.options:
            table += nodes.title(text=self.options["caption"])
        group = nodes.tgroup(cols=len(header))
        table += group
        for _ in header:
            group += nodes.colspec(colwidth=1)
        thead, tbody = nodes.thead(), nodes.tbody()
        group += thead
        group += tbody
        thead += self._row(header)
        for r in body:
            tbody += self._row(r + [""] * (len(header) - len(r)))
        return [table]

    @staticmethod
    def _row(cells):
        row = nodes.row()
        for c in cells:
            entry = nodes.entry()
            entry += nodes.paragraph(text=c)
            row += entry
        return row


def setup(app):
    app.add_directive("datatable", DataTable)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
