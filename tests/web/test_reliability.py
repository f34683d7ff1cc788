"""The live view under bad visitors, on 127.0.0.1 (bounded in count and time): a browser
that leaves mid-run, a hundred pages opened and closed, a page that never reads its image
stream, a flood of bad paths. The run's logs are those of the same run without a page
server, row for row: no frame lost, none changed."""

from __future__ import annotations

import http.client
import socket
import threading
import time
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from browser import browser  # noqa: F401  (the fixture)
from web.livesession import DemoFiles, start_track

BAD_PATHS = ("/files/../focus.csv", "/files/%2e%2e/%2e%2e/etc/passwd", "/%2e%2e/x",
             "/static/..%2f..%2fsafety.py", "/files/%252e%252e/x", "/files/a\\b", "/nowhere",
             "/files/missing.csv", "/static/none.js", "/files//etc/passwd")
FLOOD = 500
PAGES = 100  # in four threads of 25
LOCK = threading.Lock()


def _open(base: tuple[str, int], path: str) -> http.client.HTTPResponse:
    conn = http.client.HTTPConnection(*base, timeout=20)
    conn.request("GET", path)
    return conn.getresponse()


def pages(base: tuple[str, int], query: str, result: dict[str, Any], count: int) -> None:
    """Open the page, its first state event and its first image, close; ``count`` times."""
    done = 0
    deadline = time.monotonic() + 60
    for _ in range(count):
        if time.monotonic() > deadline:
            break
        page = _open(base, "/" + query)
        assert page.status == 200 and b"withme live" in page.read()
        events = _open(base, "/events" + query)
        assert events.status == 200 and events.readline().startswith(b"data: {")
        events.close()
        image = _open(base, "/stream.mjpg" + query)
        assert image.status == 200 and image.readline().startswith(b"--withmeframe")
        image.close()
        done += 1
    with LOCK:
        result["pages"] = result.get("pages", 0) + done


def flood(base: tuple[str, int], query: str, result: dict[str, Any]) -> None:
    statuses: set[int] = set()
    deadline = time.monotonic() + 60
    sent = 0
    for k in range(FLOOD):
        if time.monotonic() > deadline:
            break
        response = _open(base, BAD_PATHS[k % len(BAD_PATHS)] + query)
        body = response.read()
        assert b"Traceback" not in body and b"root:" not in body
        statuses.add(response.status)
        sent += 1
    result["flood"] = sent
    result["statuses"] = statuses


def test_bad_visitors_change_nothing_in_the_logs(demo: DemoFiles, long_reference_run: Path,
                                                 browser: Any, tmp_path: Path) -> None:  # noqa: F811
    from selenium.webdriver.common.by import By

    out = tmp_path / "run"
    # the video twice (32 s at its own rate): the visitors come while the run goes
    proc, url = start_track(demo, out, "--realtime", "--phases", demo.phases, video=demo.twice)
    parts = urlsplit(url)
    base = (parts.hostname or "127.0.0.1", int(parts.port or 80))
    assert base[0] == "127.0.0.1"
    query = f"?{parts.query}" if parts.query else ""
    # a page that opens its image stream and never reads it
    stuck = socket.create_connection(base, timeout=10)
    stuck.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    stuck.sendall(f"GET /stream.mjpg{query} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
    result: dict[str, Any] = {}
    workers = [threading.Thread(target=pages, args=(base, query, result, PAGES // 4))
               for _ in range(4)]
    workers.append(threading.Thread(target=flood, args=(base, query, result)))
    assert proc.poll() is None
    try:
        for w in workers:
            w.start()
        # a browser that leaves mid-run (its page's event and image streams cut)
        browser.get(url)
        deadline = time.monotonic() + 30
        while int(browser.find_element(By.ID, "frames").text) < 3 and \
                time.monotonic() < deadline:
            time.sleep(0.1)
        assert int(browser.find_element(By.ID, "frames").text) >= 3
        browser.get("about:blank")  # the page goes: its streams are cut
        for w in workers:
            w.join(timeout=90)
        assert proc.poll() is None, "the run ended before the visitors were done"
        assert proc.wait(timeout=120) == 0
    finally:
        stuck.close()
        if proc.poll() is None:
            proc.kill()
    assert result.get("pages") == PAGES and result.get("flood") == FLOOD, result
    assert result["statuses"] <= {400, 404} and result["statuses"], result
    for name in ("pose.csv", "focus.csv", "withmeness.csv", "phases.csv"):
        got = (out / name).read_text(encoding="utf-8").splitlines()
        want = (long_reference_run / name).read_text(encoding="utf-8").splitlines()
        assert len(got) == len(want), name
        assert got == want, name
    assert sum(1 for _ in (out / "focus.csv").open()) >= 1 + 4 * demo.frames  # every frame
