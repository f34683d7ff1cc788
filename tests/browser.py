"""Headless Chromium for the tests that look at what withme writes as a person's browser
would (the annotated video in a ``<video>`` element, the report): the ``browser`` fixture.

Debian's ``chromium`` and ``chromium-driver`` (``apt-get install chromium chromium-driver``)
driven by Selenium (the ``dev`` extra); a test using the fixture is skipped, with the
reason, when either is absent. The browser runs headless, without a sandbox (CI runs as
root), without the GPU, with a fresh profile and no network of its own (no QUIC, no
background networking, no component updates, no sync). Use it in a test module with
``from browser import browser  # noqa: F401``.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

#: Where Debian puts the browser and its driver.
CHROMIUM = ("chromium", "chromium-browser", "google-chrome")
DRIVER = ("chromedriver",)
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--autoplay-policy=no-user-gesture-required", "--window-size=1280,900")


def _which(names: tuple[str, ...]) -> str | None:
    for name in names:
        path = shutil.which(name) or (f"/usr/lib/chromium/{name}"
                                      if Path(f"/usr/lib/chromium/{name}").exists() else None)
        if path:
            return path
    return None


@pytest.fixture
def browser() -> Iterator[Any]:
    """A Selenium WebDriver of headless Chromium with a fresh profile; quit afterwards."""
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed "
                                    "(the dev extra)")
    binary, driver = _which(CHROMIUM), _which(DRIVER)
    if binary is None or driver is None:
        pytest.skip("chromium and chromium-driver are not installed (apt-get install "
                    "chromium chromium-driver)")
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="withme-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for flag in (*FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    drv = webdriver.Chrome(service=Service(executable_path=driver), options=options)
    try:
        yield drv
    finally:
        drv.quit()
        shutil.rmtree(profile, ignore_errors=True)
