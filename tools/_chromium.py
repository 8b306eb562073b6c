"""Headless Debian Chromium through selenium, shared by the real-browser tests (tools/browser_test.py, tools/book_test.py).

``CHROMIUM`` and ``CHROMEDRIVER`` in the environment override the Debian paths.
"""
from __future__ import annotations

import os
from pathlib import Path

CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("CHROMEDRIVER", "/usr/bin/chromedriver")


def headless_chromium(window: tuple[int, int], error: type[Exception], console_log: bool = False):
    """A headless Chromium webdriver with the given window size; ``error`` is raised when a binary is missing."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    for path in (CHROMIUM, CHROMEDRIVER):
        if not Path(path).exists():
            raise error(f"{path} is missing: install Debian's chromium and chromium-driver (tools/setup.sh does this)")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                f"--window-size={window[0]},{window[1]}", "--no-first-run", "--disable-extensions"):
        opts.add_argument(arg)
    if console_log:
        opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
