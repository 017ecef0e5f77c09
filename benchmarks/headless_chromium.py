"""Debian's headless Chromium driven by selenium, as the dashboard's browser test and benchmarks use it.

The flags are those that work on these machines: no sandbox (root), no GPU, and none of Chromium's
background networking, whose connections a closed network refuses many at a time.
"""

from __future__ import annotations

from pathlib import Path

from selenium import webdriver
from selenium.webdriver.chrome.service import Service

CHROMIUM, CHROMEDRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


def browser(profile: Path, window: str = "1400,1200") -> webdriver.Chrome:
    """A headless Chromium with a fresh profile directory and a window of ``window`` ("width,height" px)."""
    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in (*FLAGS, f"--window-size={window}", f"--user-data-dir={profile}"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
