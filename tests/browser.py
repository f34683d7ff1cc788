"""A real browser for the tests: Debian's headless Chromium driven by Selenium.

``from browser import browser`` in a test module gives the fixture ``browser``: a
``selenium.webdriver.Chrome`` on ``/usr/bin/chromium`` through ``/usr/bin/chromedriver``
(``make browser`` installs both), with a fresh profile, no network of its own (no
background networking, updates, sync or QUIC). It skips with the reason when Selenium,
Chromium or chromedriver is missing. Nothing is downloaded at test time: Selenium's own
driver manager is not used (the driver's path is given).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

CHROMIUM_FLAGS = (
    "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-dev-shm-usage", "--window-size=1400,1000",
    "--autoplay-policy=no-user-gesture-required",
)


def chromium_paths() -> tuple[str, str] | str:
    """(chromium, chromedriver), or the reason they cannot be used."""
    chromium = next((p for p in (shutil.which("chromium"), shutil.which("chromium-browser"))
                     if p), None)
    driver = shutil.which("chromedriver")
    if chromium is None or driver is None:
        return ("chromium or chromedriver is not installed (make browser installs Debian's "
                "chromium and chromium-driver as root)")
    return chromium, driver


def launch(profile: Path) -> Any:
    """A headless Chromium with a fresh profile in ``profile``; skips when it cannot run."""
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed "
                                    "(the dev extra)")
    paths = chromium_paths()
    if isinstance(paths, str):
        pytest.skip(paths)
    chromium, driver = paths
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    options.binary_location = chromium
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    os.environ.setdefault("SE_AVOID_STATS", "true")
    return webdriver.Chrome(service=Service(executable_path=driver), options=options)


@pytest.fixture
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """A headless Chromium (Selenium ``WebDriver``), closed after the test."""
    driver = launch(tmp_path_factory.mktemp("chromium-profile"))
    driver.set_page_load_timeout(30)
    try:
        yield driver
    finally:
        driver.quit()
