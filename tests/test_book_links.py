"""Link check over the built book (`make book` -> build/book/): every internal href/src resolves, and nothing is
loaded from the network. Skipped, saying so, when the book has not been built (`make book-test` runs it after
`make book`)."""
from __future__ import annotations

from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import sys

import pytest

BOOK = Path(__file__).resolve().parent.parent / "build" / "book"
needs_book = pytest.mark.skipif(not (BOOK / "index.html").exists(),
                                reason="build/book/index.html is absent: run `make book` first")


class _Page(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.refs: list[tuple[str, str, str]] = []      # (tag, attribute, value)
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("id", "name"):
            if a.get(key):
                self.ids.add(a[key])
        for key in ("href", "src"):
            if a.get(key) is not None:
                self.refs.append((tag, key, a[key]))


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def _pages() -> dict[Path, _Page]:
    """Every page of the site (not the theme's Jinja macro files it copies into _static/)."""
    return {p: _parse(p) for p in sorted(BOOK.rglob("*.html")) if "_static" not in p.relative_to(BOOK).parts}


def _broken(pages: dict[Path, _Page]) -> tuple[list[str], list[str], int]:
    broken, remote, checked = [], [], 0
    for path, page in pages.items():
        for tag, attr, value in page.refs:
            url = urlsplit(value)
            where = f"{path.relative_to(BOOK)}: <{tag} {attr}={value!r}>"
            if url.scheme in ("http", "https") or value.startswith("//"):
                # an outgoing link (<a href>) is fine; a resource fetched from the network is not
                if tag != "a":
                    remote.append(where)
                continue
            if url.scheme in ("mailto", "javascript", "data") or url.scheme:
                continue
            checked += 1
            target = path if not url.path else (path.parent / unquote(url.path)).resolve()
            if target.is_dir():
                target = target / "index.html"
            if not target.exists() or not target.is_relative_to(BOOK.resolve()):
                broken.append(f"{where}: no file {target}")
                continue
            frag = unquote(url.fragment)
            if frag and target.suffix == ".html":
                ids = (pages.get(target) or _parse(target)).ids
                if frag not in ids:
                    broken.append(f"{where}: no id {frag!r} in {target.relative_to(BOOK.resolve())}")
    return broken, remote, checked


@needs_book
def test_every_internal_link_and_resource_resolves():
    pages = _pages()
    assert (BOOK / "search.html") in pages and (BOOK / "searchindex.js").exists(), "site search is missing"
    broken, _, checked = _broken(pages)
    assert checked > 100, f"only {checked} internal references found: is build/book a complete build?"
    assert not broken, f"{len(broken)} broken internal references, first ones:\n" + "\n".join(broken[:20])


@needs_book
def test_nothing_is_loaded_from_the_network():
    _, remote, _ = _broken(_pages())
    assert not remote, "resources loaded from the network (the book must work offline):\n" + "\n".join(remote[:20])


@needs_book
def test_book_has_every_chapter_and_generated_page():
    chapters = sorted(p.stem for p in (BOOK / "papers").glob("*.html"))
    sources = sorted(p.stem for p in (BOOK.parent.parent / "notebooks").glob("*.ipynb") if ".part" not in p.name)
    assert chapters == sources, f"chapters {chapters} != notebooks {sources}"
    for page in ("results/scorecard", "results/claims", "results/setup", "results/errata", "data", "api/index"):
        assert (BOOK / f"{page}.html").exists(), f"{page}.html is missing"
    for chapter in (BOOK / "papers").glob("*.html"):
        assert "<img" in chapter.read_text(encoding="utf-8"), f"{chapter.name} shows no figure"


def test_link_check_finds_a_broken_link(tmp_path, monkeypatch):
    """The checker itself: a page with a missing target, a missing anchor and a remote script is caught."""
    (tmp_path / "index.html").write_text('<a href="gone.html">x</a><a href="#nope">y</a><div id="here"></div>'
                                         '<a href="#here">ok</a><script src="https://cdn.example/x.js"></script>')
    monkeypatch.setattr(sys.modules[__name__], "BOOK", tmp_path)
    pages = {tmp_path / "index.html": _parse(tmp_path / "index.html")}
    broken, remote, checked = _broken(pages)
    assert checked == 3 and len(broken) == 2 and len(remote) == 1, (broken, remote, checked)
