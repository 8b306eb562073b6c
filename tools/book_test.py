"""`make book-test` (second half): a real browser reads the built book (build/book/, from `make book`).

1. Serves build/book/ on the loopback interface (Python's http.server; the site is static) and opens it in
   headless Chromium (Debian's ``chromium`` + ``chromium-driver``, driven by Selenium, as `make browser-test`).
2. Opens the landing page and follows its links to every paper's chapter, then visits the scorecard, one API
   page and the search page with a query. On each page: every image has loaded (``naturalWidth > 0``), every
   internal link answers 200 (fetched by the page itself), every resource came from the site (nothing from the
   network), and the console shows no error.
3. On the scorecard: clicking a column header sorts the rows, typing in the filter box hides rows. On a chapter
   with formulas: MathJax (served from the site) typeset them. On the search page: the query finds pages.
4. Saves a screenshot of each page under build/book-test/.

Exit code 0 on success; on failure the message names the page and the check (and the screenshot shows it).
"""
from __future__ import annotations

import functools
import http.server
import sys
import threading
import time
from pathlib import Path
from urllib.parse import urljoin, urlsplit

from _chromium import headless_chromium

ROOT = Path(__file__).resolve().parent.parent
BOOK = ROOT / "build" / "book"
OUT = ROOT / "build" / "book-test"
API_PAGE = "api/flexlib.models.html"
SEARCH_QUERY = "scorecard"


class BookTestError(AssertionError):
    """A check of the book failed; the message names the page and the check."""


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def serve(directory: Path) -> tuple[http.server.ThreadingHTTPServer, str]:
    handler = functools.partial(_Quiet, directory=str(directory))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}/"


def browser():
    return headless_chromium((1400, 1000), BookTestError, console_log=True)


def wait_for(driver, condition, timeout: float, what: str, name: str):
    from selenium.webdriver.support.ui import WebDriverWait

    try:
        return WebDriverWait(driver, timeout, poll_frequency=0.25).until(lambda d: condition(d))
    except Exception as exc:
        shot(driver, f"failure_{name}")
        raise BookTestError(f"{name}: timed out after {timeout:.0f} s waiting for {what}") from exc


def shot(driver, name: str) -> Path:
    path = OUT / f"{name.replace('/', '_')}.png"
    driver.save_screenshot(str(path))
    return path


JS_IMAGES = """
const imgs = Array.from(document.images);
imgs.forEach(i => { i.loading = 'eager'; });
return imgs.map(i => [i.getAttribute('src'), i.complete, i.naturalWidth]);
"""
JS_LINKS = """
return Array.from(document.querySelectorAll('a[href]')).map(a => a.href);
"""
JS_FETCH = """
const urls = arguments[0], done = arguments[arguments.length - 1];
Promise.all(urls.map(u => fetch(u, {method: 'HEAD'}).then(r => [u, r.status]).catch(e => [u, String(e)])))
  .then(done);
"""
JS_RESOURCES = """
return performance.getEntriesByType('resource').map(e => e.name);
"""


def check_page(driver, base: str, path: str, name: str, checked: set[str]) -> dict:
    """Open ``path``, check its images, links, resources and console; return counts."""
    driver.get(urljoin(base, path))
    wait_for(driver, lambda d: d.execute_script("return document.readyState") == "complete", 60,
             "the page to load", name)
    driver.execute_script("window.scrollTo(0, document.body.scrollHeight);")
    wait_for(driver, lambda d: all(c for _, c, _ in d.execute_script(JS_IMAGES)), 60,
             "every image to finish loading", name)
    images = driver.execute_script(JS_IMAGES)
    bad = [src for src, _, width in images if not width]
    if bad:
        shot(driver, f"failure_{name}")
        raise BookTestError(f"{name}: {len(bad)} of {len(images)} images did not load, first: {bad[0]}")
    driver.execute_script("window.scrollTo(0, 0);")
    origin = urlsplit(base).netloc
    links = {u.split("#")[0] for u in driver.execute_script(JS_LINKS)
             if urlsplit(u).netloc == origin and urlsplit(u).scheme.startswith("http")}
    new = sorted(links - checked)
    if new:
        driver.set_script_timeout(120)
        answers = driver.execute_async_script(JS_FETCH, new)
        broken = [(u, s) for u, s in answers if s != 200]
        if broken:
            raise BookTestError(f"{name}: {len(broken)} internal link(s) do not resolve, first: {broken[0]}")
        checked.update(new)
    remote = [r for r in driver.execute_script(JS_RESOURCES) if urlsplit(r).netloc != origin]
    if remote:
        raise BookTestError(f"{name}: loaded from outside the site (the book must work offline): {remote[:3]}")
    # (the browser asks every site for /favicon.ico on its own; the book has none, and that 404 is no page's)
    errors = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"
              and "/favicon.ico " not in e.get("message", "")]
    if errors:
        shot(driver, f"failure_{name}")
        raise BookTestError(f"{name}: console error: {errors[0].get('message', '')[:300]}")
    shot(driver, name)
    return {"images": len(images), "links": len(links)}


def check_sorting(driver, name: str) -> None:
    from selenium.webdriver.common.by import By

    tables = driver.find_elements(By.CSS_SELECTOR, "table.datatable")
    if not tables:
        raise BookTestError(f"{name}: no generated table")
    table = max(tables, key=lambda t: len(t.find_elements(By.CSS_SELECTOR, "tbody tr")))
    headers = [h.text.strip() for h in table.find_elements(By.CSS_SELECTOR, "thead th")]
    col = headers.index("status") if "status" in headers else 0
    def column():
        return driver.execute_script(
            "return Array.from(arguments[0].tBodies[0].rows).filter(r => r.style.display !== 'none')"
            ".map(r => r.cells[arguments[1]].textContent.trim());", table, col)
    th = table.find_elements(By.CSS_SELECTOR, "thead th")[col]
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", th)
    th.click()
    asc = column()
    if asc != sorted(asc, key=str.lower):
        raise BookTestError(f"{name}: clicking '{headers[col]}' did not sort the rows ascending")
    th.click()
    if column() != asc[::-1] and column() != sorted(asc, key=str.lower, reverse=True):
        raise BookTestError(f"{name}: a second click on '{headers[col]}' did not reverse the order")
    box = driver.execute_script("return (arguments[0].closest('.pst-scrollable-table-container') || arguments[0])"
                                ".previousElementSibling;", table)
    if box is None or box.tag_name != "input":
        raise BookTestError(f"{name}: no filter box above the table")
    word = asc[0] if asc else ""
    box.send_keys(word)
    shown = column()
    if not shown or any(word.lower() not in r.lower() for r in shown) and len(shown) == len(asc):
        raise BookTestError(f"{name}: filtering on {word!r} did not narrow the rows ({len(shown)} of {len(asc)})")
    shot(driver, f"{name}_filtered")


def main() -> int:
    if not (BOOK / "index.html").exists():
        print("[book-test] FAILED: build/book/index.html is absent: run `make book` first", file=sys.stderr)
        return 1
    OUT.mkdir(parents=True, exist_ok=True)
    server, base = serve(BOOK)
    driver = None
    checked: set[str] = set()
    try:
        from selenium.webdriver.common.by import By

        driver = browser()
        done = {"index": check_page(driver, base, "index.html", "index", checked)}
        chapters = sorted({h for h in (a.get_attribute("href") for a in
                                       driver.find_elements(By.CSS_SELECTOR, "a.reference.internal"))
                           if h and "/papers/" in h and "#" not in h})
        expected = sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb") if ".part" not in p.name)
        found = [Path(urlsplit(h).path).stem for h in chapters]
        if found != expected:
            raise BookTestError(f"index: links to chapters {found}, expected one per notebook {expected}")
        math_pages = 0
        for url in chapters:
            rel = urlsplit(url).path.lstrip("/")
            name = Path(rel).stem
            done[name] = check_page(driver, base, rel, name, checked)
            if done[name]["images"] == 0:
                raise BookTestError(f"{name}: the chapter shows no figure")
            first = driver.find_elements(By.CSS_SELECTOR, "figure img, img")[0]
            driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", first)
            shot(driver, f"{name}_figure")
            if driver.find_elements(By.CSS_SELECTOR, ".math"):
                wait_for(driver, lambda d: d.find_elements(By.CSS_SELECTOR, ".MathJax_SVG, .MathJax, "
                                                           "mjx-container"), 60, "MathJax to typeset", name)
                if driver.find_elements(By.CSS_SELECTOR, ".MathJax_Error, merror"):
                    raise BookTestError(f"{name}: MathJax reports an error in a formula")
                math_pages += 1
        if not math_pages:
            raise BookTestError("no chapter has a formula to typeset: is the math extension on?")
        done["scorecard"] = check_page(driver, base, "results/scorecard.html", "scorecard", checked)
        check_sorting(driver, "scorecard")
        done["api"] = check_page(driver, base, API_PAGE, "api", checked)
        if not driver.find_elements(By.CSS_SELECTOR, "dl.py.class, dl.py.function"):
            raise BookTestError(f"api: {API_PAGE} documents no class or function")
        driver.get(urljoin(base, f"search.html?q={SEARCH_QUERY}"))
        hits = wait_for(driver, lambda d: d.find_elements(By.CSS_SELECTOR, "#search-results li, ul.search li"),
                        60, f"search results for {SEARCH_QUERY!r}", "search")
        shot(driver, "search")
        print(f"[book-test] index, {len(chapters)} chapters ({sum(done[Path(urlsplit(u).path).stem]['images'] for u in chapters)} "
              f"images, MathJax on {math_pages}), scorecard (sorted, filtered), {API_PAGE}, search "
              f"({len(hits)} hits for {SEARCH_QUERY!r}); {len(checked)} internal links answer 200; nothing "
              f"loaded from outside; screenshots in {OUT.relative_to(ROOT)}/", flush=True)
        return 0
    except BookTestError as exc:
        print(f"[book-test] FAILED: {exc}", file=sys.stderr)
        return 1
    finally:
        if driver is not None:
            driver.quit()
        server.shutdown()


if __name__ == "__main__":
    sys.exit(main())
