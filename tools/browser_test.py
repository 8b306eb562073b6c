"""`make browser-test`: a real browser drives a real JupyterLab, as a new user would.

1. Copies the notebooks to ``build/browser-test/notebooks`` (the browser session must not write outputs into the
   stored, output-free sources) and starts JupyterLab on the loopback interface with a random token, in fast mode.
2. Headless Chromium (Debian's ``chromium`` + ``chromium-driver``, driven by Selenium; nothing downloads a
   browser) opens the Paper C notebook and runs every cell (Run > Run All Cells).
3. Finds the arm explorer (the cell tagged ``explorer``; its ipywidgets sliders), reads the drawn figure, moves a
   slider with the keyboard, and checks that the figure is redrawn with different pixels.
4. Checks that no cell shows an error and saves screenshots under ``build/browser-test/``.

Exit code 0 on success; on failure the message says which step failed (and the screenshot shows the page).
"""
from __future__ import annotations

import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

from _chromium import headless_chromium

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "build" / "browser-test"
NOTEBOOK = "C_assumed_modes.ipynb"
RUN_TIMEOUT_S = 1200


class BrowserTestError(AssertionError):
    """A step of the browser test failed; the message names the step."""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_lab(port: int, token: str, workdir: Path) -> subprocess.Popen:
    cmd = [str(ROOT / ".venv" / "bin" / "jupyter"), "lab", "--no-browser", "--ServerApp.ip=127.0.0.1",
           f"--ServerApp.port={port}", f"--ServerApp.root_dir={workdir}", f"--IdentityProvider.token={token}",
           "--ServerApp.port_retries=0", "--LabApp.news_url=", "--LabApp.check_for_updates_class="
           "jupyterlab.NeverCheckForUpdate"]
    if os.geteuid() == 0:
        cmd.append("--allow-root")
    # every cell in the DOM (JupyterLab 4 renders only the visible cells by default), so all can be checked
    settings = OUT / "lab-settings" / "@jupyterlab" / "notebook-extension"
    settings.mkdir(parents=True, exist_ok=True)
    (settings / "tracker.jupyterlab-settings").write_text('{"windowingMode": "none"}')
    env = dict(os.environ, FLEXLIB_FAST="1", MPLBACKEND="module://matplotlib_inline.backend_inline",
               FLEXLIB_FIGURES_DIR=str(OUT / "figures"), JUPYTERLAB_SETTINGS_DIR=str(OUT / "lab-settings"))
    log = open(OUT / "jupyterlab.log", "w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    deadline = time.time() + 90
    while time.time() < deadline:
        if proc.poll() is not None:
            raise BrowserTestError(f"JupyterLab exited at start (code {proc.returncode}); see {log.name}")
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/status?token={token}", timeout=2):
                return proc
        except OSError:
            time.sleep(0.5)
    raise BrowserTestError(f"JupyterLab did not answer on 127.0.0.1:{port} within 90 s; see {log.name}")


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)


def browser():
    return headless_chromium((1500, 1100), BrowserTestError)


def wait_for(driver, condition, timeout: float, what: str):
    from selenium.webdriver.support.ui import WebDriverWait

    try:
        return WebDriverWait(driver, timeout, poll_frequency=0.5).until(lambda d: condition(d))
    except Exception as exc:  # TimeoutException and friends: say which step
        shot(driver, "failure")
        raise BrowserTestError(f"timed out after {timeout:.0f} s waiting for {what}") from exc


def shot(driver, name: str) -> Path:
    path = OUT / f"{name}.png"
    driver.save_screenshot(str(path))
    return path


def click_menu(driver, menu: str, items, timeout: float = 120.0) -> None:
    """Open ``menu`` and click the first *enabled* entry whose label is one of ``items``.

    JupyterLab greys out (and may relabel: "Run All Cells" / "Run All") the notebook entries until the notebook
    panel is active and its kernel is ready, so the menu is reopened until the entry is enabled."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    items = (items,) if isinstance(items, str) else tuple(items)
    deadline = time.time() + timeout
    seen = []
    while time.time() < deadline:
        bar = wait_for(driver, lambda d: [e for e in d.find_elements(By.CSS_SELECTOR, ".lm-MenuBar-itemLabel")
                                          if e.text.strip() == menu], 60, f"the '{menu}' menu")
        bar[0].click()
        time.sleep(0.5)
        entries = driver.find_elements(By.CSS_SELECTOR, ".lm-Menu-item")
        seen = [e.text.strip().split("\n")[0] for e in entries]
        for e in entries:
            label = e.find_elements(By.CSS_SELECTOR, ".lm-Menu-itemLabel")
            if label and label[0].text.strip() in items and "lm-mod-disabled" not in (e.get_attribute("class") or ""):
                label[0].click()
                return
        driver.find_element(By.TAG_NAME, "body").send_keys(Keys.ESCAPE)
        focus_notebook(driver)
        time.sleep(2)
    raise BrowserTestError(f"timed out after {timeout:.0f} s waiting for an enabled menu item "
                           f"'{menu} > {' / '.join(items)}' (menu showed: {seen})")


def focus_notebook(driver) -> None:
    """Make the notebook the active panel, as a user's click into it does."""
    from selenium.webdriver.common.by import By

    cells = driver.find_elements(By.CSS_SELECTOR, ".jp-NotebookPanel .jp-Cell")
    if cells:
        try:
            cells[0].click()
        except Exception:                      # covered by a toast or a dialog: the next round retries
            pass


def dismiss_dialogs(driver) -> None:
    """Dismiss any start-up dialog (e.g. "Build recommended") without acting on it; print what it asked."""
    from selenium.webdriver.common.by import By

    time.sleep(2)
    for dialog in driver.find_elements(By.CSS_SELECTOR, ".jp-Dialog"):
        print(f"[browser-test] dialog: {dialog.text.strip()[:200]!r} -> dismissed", flush=True)
        # "Build recommended" (an extension of a dependency) and the like: never rebuild JupyterLab here
        buttons = dialog.find_elements(By.CSS_SELECTOR, ".jp-Dialog-footer button.jp-mod-reject")
        (buttons or dialog.find_elements(By.CSS_SELECTOR, ".jp-Dialog-footer button"))[0].click()
        time.sleep(1)


def dismiss_toasts(driver) -> None:
    """Answer "No" to JupyterLab's news notification (a toast that can cover the notebook)."""
    from selenium.webdriver.common.by import By

    for b in driver.find_elements(By.CSS_SELECTOR, ".Toastify button, .jp-toast-button"):
        if b.text.strip() in ("No", "Dismiss"):
            try:
                b.click()
            except Exception:
                pass


JS_BUSY = """
return Array.from(document.querySelectorAll('.jp-Notebook .jp-InputPrompt'))
    .filter(e => e.textContent.includes('*')).length;
"""
JS_EXECUTED = """
return Array.from(document.querySelectorAll('.jp-Notebook .jp-CodeCell .jp-InputPrompt'))
    .filter(e => /\\[\\d+\\]/.test(e.textContent)).length;
"""
JS_ERRORS = """
const outs = Array.from(document.querySelectorAll('.jp-Notebook .jp-OutputArea-output'));
return outs.filter(o => o.getAttribute('data-mime-type') === 'application/vnd.jupyter.error'
                     || /Traceback \\(most recent call last\\)|Error:/.test(o.textContent)
                        && (o.getAttribute('data-mime-type') || '').includes('error'))
           .map(o => o.textContent.slice(0, 400));
"""
JS_EXPLORER_IMG = """
const w = document.querySelector('.jp-Notebook .widget-interact');
if (!w) return null;
const img = w.querySelector('img');
return img ? img.getAttribute('src') : null;
"""


def run(driver, port: int, token: str) -> dict:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    driver.get(f"http://127.0.0.1:{port}/lab/tree/{NOTEBOOK}?token={token}")
    wait_for(driver, lambda d: d.find_elements(By.CSS_SELECTOR, ".jp-Notebook .jp-Cell"), 120,
             f"{NOTEBOOK} to open")
    wait_for(driver, lambda d: "Idle" in d.find_element(By.TAG_NAME, "body").text or
             d.find_elements(By.CSS_SELECTOR, ".jp-Notebook-ExecutionIndicator[data-status='idle']"),
             120, "the kernel to start")
    dismiss_dialogs(driver)
    dismiss_toasts(driver)
    focus_notebook(driver)
    n_code = len(driver.find_elements(By.CSS_SELECTOR, ".jp-Notebook .jp-CodeCell"))
    click_menu(driver, "Run", ("Run All Cells", "Run All"))
    started = time.time()
    wait_for(driver, lambda d: d.execute_script(JS_EXECUTED) >= n_code and d.execute_script(JS_BUSY) == 0,
             RUN_TIMEOUT_S, f"all {n_code} code cells to finish")
    run_s = time.time() - started
    errors = driver.execute_script(JS_ERRORS)
    if errors:
        shot(driver, "failure")
        raise BrowserTestError(f"{len(errors)} cell(s) show an error, first: {errors[0]}")
    # the explorer: ipywidgets interactive with sliders and a matplotlib image
    interact = wait_for(driver, lambda d: d.find_elements(By.CSS_SELECTOR, ".jp-Notebook .widget-interact"), 60,
                        "the arm explorer widget (.widget-interact) to render")[0]
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", interact)
    before = wait_for(driver, lambda d: d.execute_script(JS_EXPLORER_IMG), 60, "the explorer's figure")
    shot(driver, "explorer_before")
    handles = interact.find_elements(By.CSS_SELECTOR, ".noUi-handle, .ui-slider-handle, input[type=range]")
    if not handles:
        raise BrowserTestError("the explorer has no slider handle")
    handles[0].click()
    for _ in range(6):                       # six steps of the first slider (q2: 5 deg each)
        handles[0].send_keys(Keys.ARROW_RIGHT)
        time.sleep(0.2)
    after = wait_for(driver, lambda d: (s := d.execute_script(JS_EXPLORER_IMG)) and s != before and s, 60,
                     "the explorer's figure to be redrawn after moving the slider")
    shot(driver, "explorer_after")
    errors = driver.execute_script(JS_ERRORS)
    if errors:
        raise BrowserTestError(f"moving the slider produced an error: {errors[0]}")
    return {"code_cells": n_code, "run_all_s": round(run_s, 1), "figure_changed": before != after}


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    work = OUT / "notebooks"
    shutil.rmtree(work, ignore_errors=True)
    shutil.copytree(ROOT / "notebooks", work, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    port, token = free_port(), secrets.token_hex(16)
    print(f"[browser-test] JupyterLab on http://127.0.0.1:{port}/lab (copy of notebooks/ in {work})", flush=True)
    lab = start_lab(port, token, work)
    driver = None
    try:
        driver = browser()
        result = run(driver, port, token)
        print(f"[browser-test] {NOTEBOOK}: ran {result['code_cells']} code cells in {result['run_all_s']} s, "
              f"no cell error; moving a slider redrew the explorer figure; screenshots in {OUT}", flush=True)
        return 0
    except BrowserTestError as exc:
        print(f"[browser-test] FAILED: {exc}", file=sys.stderr)
        return 1
    finally:
        if driver is not None:
            driver.quit()
        stop(lab)


if __name__ == "__main__":
    sys.exit(main())
