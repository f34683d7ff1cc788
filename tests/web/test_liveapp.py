"""The live page's server on frames with images (no browser): only the image routes draw,
and a frame is drawn once however many image streams are open."""

from __future__ import annotations

import http.client
import json
from typing import Any

import pytest

from web.test_livestate import frames_on_true_poses


def read_part(response: Any) -> tuple[int, bytes]:
    """The next part of an MJPEG response: (X-Frame-Index, the JPEG bytes)."""
    headers: dict[str, str] = {}
    while not response.readline().startswith(b"--"):
        pass
    while True:
        line = response.readline().strip()
        if not line:
            break
        key, _, value = line.decode().partition(":")
        headers[key.strip().lower()] = value.strip()
    return int(headers["x-frame-index"]), response.read(int(headers["content-length"]))


def test_only_the_image_routes_draw_and_each_frame_once_for_all_streams() -> None:
    pytest.importorskip("cv2")
    pytest.importorskip("uvicorn")
    from withme.data.phases import PhaseFeed
    from withme.web.liveapp import serve_live
    from withme.web.livestate import LiveView
    from withme.web.safety import ServeSettings

    core, scene, frames = frames_on_true_poses(PhaseFeed(), image=True)
    view = LiveView(scene, core.config, feed=None)
    server = serve_live(view, ServeSettings("127.0.0.1", 0), announce=None)

    def get(path: str) -> tuple[int, dict[str, str], bytes]:
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
        conn.request("GET", path)
        response = conn.getresponse()
        body = response.read()
        conn.close()
        return response.status, {k.lower(): v for k, v in response.getheaders()}, body

    try:
        for _ in range(5):
            view.write(next(frames))
        status, _, body = get("/state")
        assert status == 200 and json.loads(body)["frame"] == 4
        assert get("/")[0] == 200
        events = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
        events.request("GET", "/events")
        assert events.getresponse().readline().startswith(b"data:")
        assert view.encoded == 0  # the page, its state and its events: no drawing
        for _ in range(2):
            status, headers, body = get("/frame.jpg")
            assert status == 200 and headers["x-frame-index"] == "4"
            assert body[:2] == b"\xff\xd8"  # a JPEG
        assert view.encoded == 1
        streams = []
        for _ in range(3):
            conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
            conn.request("GET", "/stream.mjpg")
            streams.append((conn, conn.getresponse()))
        assert [read_part(r)[0] for _, r in streams] == [4, 4, 4]  # the image drawn
        assert view.encoded == 1
        view.write(next(frames))
        parts = [read_part(r) for _, r in streams]
        assert [index for index, _ in parts] == [5, 5, 5]
        assert parts[0][1] == parts[1][1] == parts[2][1]
        assert view.encoded == 2  # once for the three streams
        for conn, _ in streams:
            conn.close()
        events.close()
    finally:
        view.close()
