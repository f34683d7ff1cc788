"""The live page in a real browser (headless Chromium) on ``withme track --serve`` of the
two-person demo video: frames, each person's focus and W, a phase button that reaches
``phases.csv`` and changes W."""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from browser import browser  # noqa: F401  (the fixture)
from web.livesession import DemoFiles, start_track


def wait_for(what: str, check: Callable[[], Any], timeout: float = 60.0) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = check()
        if got:
            return got
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def person_cells(driver: Any) -> dict[str, dict[str, str]]:
    """name -> {focus, w, w-session} as the page shows them."""
    return dict(driver.execute_script("""
        const out = {};
        for (const card of document.querySelectorAll('#persons .person')) {
          const cell = cls => card.querySelector('dd.' + cls).textContent;
          out[card.dataset.name] = {focus: cell('focus'), w: cell('w'),
                                    'w-session': cell('w-session')};
        }
        return out;"""))


def test_live_page_shows_the_run_and_sends_phases(demo: DemoFiles, browser: Any,  # noqa: F811
                                                  tmp_path: Path) -> None:
    from selenium.webdriver.common.by import By

    out = tmp_path / "run"
    # with a token: the page must pass it on with every request it makes
    proc, url = start_track(demo, out, "--realtime", "--token", "live-page-token")
    try:
        assert url.endswith("/?token=live-page-token")
        browser.get(url)
        wait_for("frames on the page", lambda: int(browser.find_element(By.ID, "frames").text) > 5)
        wait_for("the image", lambda: browser.execute_script(
            "const i = document.getElementById('image'); return i.complete && i.naturalWidth;"))
        assert browser.execute_script("return document.getElementById('image').naturalWidth") == 640
        cells = wait_for("both persons", lambda: (c := person_cells(browser)).keys() ==
                         {"Child", "Facilitator"} and c)
        # no phase yet: W is undefined, the focus is shown
        for name in ("Child", "Facilitator"):
            assert cells[name]["w"] == "-"
            assert cells[name]["focus"] not in ("", "unknown")
        assert browser.find_element(By.ID, "phase").text == "no phase"
        browser.find_element(By.CSS_SELECTOR, "button[data-phase='Robot talks']").click()
        wait_for("the phase on the page",
                 lambda: browser.find_element(By.ID, "phase").text == "Robot talks")
        cells = wait_for("W of both persons", lambda: (c := person_cells(browser)) and all(
            c.get(n, {}).get("w", "-") != "-" for n in ("Child", "Facilitator")) and c,
            timeout=30)
        for name in ("Child", "Facilitator"):
            assert 0.0 <= float(cells[name]["w"]) <= 1.0
            assert 0.0 <= float(cells[name]["w-session"]) <= 1.0
        # the alert: W below 0.99 for half a second of run time (set in the page)
        alerts = "return document.querySelectorAll('#persons .person.alert .alert-text').length"
        assert browser.execute_script(alerts) == 0
        browser.execute_script("document.getElementById('alert-below').value = '0.99';"
                               "document.getElementById('alert-after').value = '0.5';")
        wait_for("an alert", lambda: browser.execute_script(alerts) >= 1, timeout=30)
        shot = tmp_path / "live.png"
        browser.save_screenshot(str(shot))
        print(f"screenshot: {shot}")
        assert shot.stat().st_size > 10_000
        assert proc.wait(timeout=120) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    with (out / "phases.csv").open(encoding="utf-8") as f:
        phases = list(csv.DictReader(f))
    pressed = [r for r in phases if r["phase"] == "Robot talks"]
    assert len(pressed) == 1 and float(pressed[0]["start"]) > 0.0
    start = float(pressed[0]["start"])
    with (out / "withmeness.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    for name in ("Child", "Facilitator"):
        before = [r["w"] for r in rows if r["role"] == name and float(r["t"]) < start]
        after = [float(r["w"]) for r in rows if r["role"] == name
                 and float(r["t"]) > start + 1.0]
        assert before and all(w in ("", "nan") for w in before)
        assert after and all(0.0 <= w <= 1.0 and not math.isnan(w) for w in after)
