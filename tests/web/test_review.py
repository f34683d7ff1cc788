"""``withme review`` on a real run of the two-person demo video, with a coding made from
the run's own estimate but for one known window: the data, the self-contained page, and
the served page in a real browser (a click on the time line seeks the video; n steps to
the disagreement)."""

from __future__ import annotations

import csv
import re
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest

from browser import browser  # noqa: F401  (the fixture)
from web.livesession import DemoFiles, child_env, withme_command

#: The window where the coding says Child looks at the Facilitator, seconds.
CHANGED = (3.0, 4.0)


def write_coding(run: Path, path: Path) -> list[float]:
    """A frame,t,person,vfoa coding equal to the run's estimate, except Child's frames in
    :data:`CHANGED`, coded as whatever the estimate is not; their times. A coder codes a
    seated person by their role (the ``role`` column), else by their key."""
    changed = []
    with (run / "focus.csv").open(encoding="utf-8") as f, path.open("w", newline="") as g:
        out = csv.writer(g)
        out.writerow(["frame", "t", "person", "vfoa"])
        for k, row in enumerate(csv.DictReader(f)):
            label = row["targets"] or "other"
            if label == "?":
                continue
            t = float(row["t"])
            person = row["role"] if row["role"] != "-" else row["person"]
            if person == "Child" and CHANGED[0] <= t < CHANGED[1]:
                label = "Facilitator" if label != "Facilitator" else "Robot"
                changed.append(t)
            out.writerow([k, row["t"], person, label])
    return changed


def test_review_data_marks_exactly_the_changed_frames(reference_run: Path, demo: DemoFiles,
                                                      tmp_path: Path) -> None:
    from withme.io.configfile import check_config
    from withme.web.review import review_data

    changed = write_coding(reference_run, tmp_path / "coding.csv")
    assert len(changed) == 10  # 10 frames/s
    data = review_data(reference_run, tmp_path / "coding.csv", check_config(demo.config))
    by_name = {p["name"]: p for p in data["persons"]}
    assert set(by_name) == {"Child", "Facilitator"}
    assert by_name["Facilitator"]["disagreements"] == []
    (start, end), = by_name["Child"]["disagreements"]
    assert start == pytest.approx(CHANGED[0]) and end == pytest.approx(CHANGED[1])
    assert data["duration"] == pytest.approx(demo.frames / demo.fps)
    assert data["phases"] == [[0.0, 8.0, "Robot talks"], [8.0, 16.0, "Pair work"]]
    for person in by_name.values():
        ws = [w for _, w in person["w"] if w is not None]
        assert len(ws) > 100 and all(0.0 <= w <= 1.0 for w in ws)


def test_review_page_without_server(reference_run: Path, demo: DemoFiles, tmp_path: Path,
                                    browser: Any) -> None:  # noqa: F811
    write_coding(reference_run, tmp_path / "coding.csv")
    page = tmp_path / "page" / "review.html"
    subprocess.run(withme_command("review", reference_run, "--video", demo.webm, "--coding",
                                  tmp_path / "coding.csv", "--config", demo.config, "--out",
                                  page), check=True, env=child_env(), timeout=120)
    text = page.read_text(encoding="utf-8")
    assert "<script src=" not in text and "stylesheet" not in text  # all inlined
    browser.get(page.as_uri())
    assert browser.execute_script("return window.withmeReview.disagreements.length") == 1
    src = browser.execute_script("return document.getElementById('video').src")
    assert src.endswith("two-person.webm")


def test_served_review_seeks_the_video(reference_run: Path, demo: DemoFiles, tmp_path: Path,
                                       browser: Any) -> None:  # noqa: F811
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    write_coding(reference_run, tmp_path / "coding.csv")
    log = tmp_path / "review.stderr"
    with log.open("wb") as err:
        proc = subprocess.Popen(
            withme_command("review", reference_run, "--video", demo.webm, "--coding",
                           tmp_path / "coding.csv", "--config", demo.config, "--serve",
                           "127.0.0.1:0"), stderr=err, env=child_env())
    try:
        url = None
        for _ in range(300):
            found = re.search(r"review: (http://\S+)", log.read_text())
            if found:
                url = found.group(1)
                break
            assert proc.poll() is None, log.read_text()
            time.sleep(0.1)
        assert url is not None
        browser.get(url)
        ready = "return document.getElementById('video').readyState"
        deadline = time.monotonic() + 30
        while browser.execute_script(ready) < 1 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert browser.execute_script(ready) >= 1, "the video did not load"
        duration = demo.frames / demo.fps
        track = browser.find_element(By.CSS_SELECTOR, "#timeline .lane .track")
        width = track.size["width"]
        # a click at three quarters of the time line (the offset is from its centre)
        ActionChains(browser).move_to_element_with_offset(track, int(width * 0.25), 0).click() \
            .perform()
        current = "return document.getElementById('video').currentTime"
        deadline = time.monotonic() + 10
        while abs(browser.execute_script(current) - 0.75 * duration) > 0.3 and \
                time.monotonic() < deadline:
            time.sleep(0.1)
        assert browser.execute_script(current) == pytest.approx(0.75 * duration, abs=0.3)
        cursor = browser.find_element(By.ID, "cursor").location["x"]
        assert cursor == pytest.approx(track.location["x"] + 0.75 * width, abs=3)
        # playing moves the cursor
        browser.execute_script("document.getElementById('video').play()")
        deadline = time.monotonic() + 20
        while browser.execute_script(current) < 0.75 * duration + 1.0 and \
                time.monotonic() < deadline:
            time.sleep(0.1)
        browser.execute_script("document.getElementById('video').pause()")
        time.sleep(0.3)
        played = browser.execute_script(current)
        assert played > 0.75 * duration + 1.0
        moved = browser.find_element(By.ID, "cursor").location["x"]
        assert moved == pytest.approx(track.location["x"] + played / duration * width, abs=3)
        assert browser.find_element(By.ID, "time").text == f"{played:.2f} s"
        # p: back to the disagreement (the only one, before the cursor: none after it)
        browser.find_element(By.TAG_NAME, "body").send_keys("p")
        deadline = time.monotonic() + 10
        while abs(browser.execute_script(current) - CHANGED[0]) > 0.05 and \
                time.monotonic() < deadline:
            time.sleep(0.1)
        assert browser.execute_script(current) == pytest.approx(CHANGED[0], abs=0.05)
        assert "1 / 1 (Child)" in browser.find_element(By.ID, "which").text
        shot = tmp_path / "review.png"
        browser.save_screenshot(str(shot))
        print(f"screenshot: {shot}")
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def test_review_data_from_an_elan_coding(reference_run: Path, demo: DemoFiles,
                                         tmp_path: Path) -> None:
    """The same coding as ELAN tiers named like the persons (runs of the frame coding):
    the same single disagreement, also without a configuration (names compared)."""
    from withme.errors import WithmeError
    from withme.io.configfile import check_config
    from withme.io.elan import write_elan
    from withme.web.review import read_coding, review_data

    write_coding(reference_run, tmp_path / "coding.csv")
    persons = ["Child", "Facilitator"]
    runs = read_coding(tmp_path / "coding.csv", persons, None)
    write_elan(tmp_path / "coding.eaf", runs)
    for config in (check_config(demo.config), None):
        data = review_data(reference_run, tmp_path / "coding.eaf", config)
        by_name = {p["name"]: p for p in data["persons"]}
        assert by_name["Facilitator"]["disagreements"] == []
        (start, end), = by_name["Child"]["disagreements"]
        assert (start, end) == (pytest.approx(CHANGED[0]), pytest.approx(CHANGED[1]))
        assert by_name["Child"]["coding"] == [
            (pytest.approx(a, abs=1e-3), pytest.approx(b, abs=1e-3), lab)
            for a, b, lab in runs["Child"]]
    # a coded person the session does not have: refused, naming the file and the persons
    with (tmp_path / "coding.csv").open("a", encoding="utf-8") as f:
        f.write("999,1.0,Nobody,Robot\n")
    with pytest.raises(WithmeError, match=r"coding\.csv: persons Nobody are not in the "
                       r"session \(persons: Child, Facilitator\)"):
        review_data(reference_run, tmp_path / "coding.csv", None)


def test_review_refuses_what_is_not_a_session(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    from withme.cli import main

    page = str(tmp_path / "p.html")
    assert main(["review", str(tmp_path), "--out", page]) == 2
    assert f"{tmp_path}: not a session folder (no focus.csv)" in capsys.readouterr().err
    assert main(["review", str(tmp_path / "none"), "--out", page]) == 2
    assert "no such session folder" in capsys.readouterr().err
    (tmp_path / "focus.csv").write_text("t,person,targets\n0.0,Child,Robot\n")
    assert main(["review", str(tmp_path), "--out", page, "--video", "nope.webm"]) == 2
    assert "nope.webm: no such video file" in capsys.readouterr().err
    coding = tmp_path / "c.txt"
    assert main(["review", str(tmp_path), "--out", page, "--coding", str(coding)]) == 2
    assert f"{coding}: no such coding file" in capsys.readouterr().err
    coding.write_text("x\n")
    assert main(["review", str(tmp_path), "--out", page, "--coding", str(coding)]) == 2
    assert f"{coding}: expected an ELAN .eaf file" in capsys.readouterr().err
    assert not Path(page).exists()
