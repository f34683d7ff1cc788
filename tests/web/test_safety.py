"""The page servers' safety: the address and token rules, the token on every request, the
session's own files only (``..``, encoded forms, symlinks), 4xx for bad requests and no
traceback, unknown phases refused with the reason. Servers on 127.0.0.1 only."""

from __future__ import annotations

import http.client
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")

from withme.errors import WithmeError
from withme.web.safety import ServeSettings, bad_path, serve_settings, session_file


def test_serve_settings() -> None:
    assert serve_settings("8080") == ServeSettings("127.0.0.1", 8080, None)
    assert serve_settings("localhost:0").token is None
    assert serve_settings("[::1]:81") == ServeSettings("::1", 81, None)
    wide = serve_settings("0.0.0.0:8080")
    assert wide.generated and wide.token is not None and len(wide.token) >= 16
    assert wide.url(9000) == f"http://0.0.0.0:9000/?token={wide.token}"
    assert serve_settings("192.0.2.1:80", token="s3cret-token").token == "s3cret-token"
    assert not serve_settings("192.0.2.1:80", token="s3cret-token").generated
    for bad in ("abc", "1:2:x", "70000", ":80", "host:"):
        with pytest.raises(WithmeError, match="--serve"):
            serve_settings(bad)
    with pytest.raises(WithmeError, match="--token"):
        serve_settings("8080", token="short")


def test_bad_paths() -> None:
    for bad in ("/files/../x", "/files/%2e%2e/x", "/files/%2E%2E%2Fx", "/files/a%2fb",
                "/files/%252e%252e/x", "/files/a\\b", "/files/./x", "/files/%5c"):
        assert bad_path(bad), bad
    for good in ("/", "/files/focus.csv", "/files/a%20b.csv", "/static/live.js"):
        assert bad_path(good) is None, good


def test_session_file_stays_in_the_folder(tmp_path: Path) -> None:
    root = tmp_path / "session"
    (root / "sub").mkdir(parents=True)
    (root / "focus.csv").write_text("t\n")
    (root / "sub" / "x.csv").write_text("t\n")
    (tmp_path / "secret.txt").write_text("no\n")
    os.symlink(tmp_path / "secret.txt", root / "link.txt")
    os.symlink(tmp_path, root / "up")
    assert session_file(root, "focus.csv") == (root / "focus.csv").resolve()
    assert session_file(root, "sub/x.csv") is not None
    for bad in ("../secret.txt", "/etc/passwd", "link.txt", "up/secret.txt", "sub", "",
                "sub//x.csv", "missing.csv", "sub/../focus.csv"):
        assert session_file(root, bad) is None, bad
    # the folder itself may be reached through a symlink
    os.symlink(root, tmp_path / "alias")
    assert session_file(tmp_path / "alias", "focus.csv") is not None


@pytest.fixture
def live(tmp_path: Path) -> Iterator[tuple[Any, Any]]:
    """A live view (no frames yet) served on 127.0.0.1 with a token: (view, server)."""
    from withme.data.config import StudyConfig
    from withme.data.phases import PhaseFeed
    from withme.io.scenefile import load_scene
    from withme.web.liveapp import serve_live
    from withme.web.livestate import LiveView

    out = tmp_path / "session"
    out.mkdir()
    (out / "focus.csv").write_text("t,person,targets\n0.0,Child,Robot\n")
    (tmp_path / "outside.txt").write_text("secret\n")
    os.symlink(tmp_path / "outside.txt", out / "escape.csv")
    config = StudyConfig(name="x", targets=("Robot",), phases={"Talk": ("Robot",), "Idle": ()})
    view = LiveView(load_scene("hri2016"), config, feed=PhaseFeed(), out_dir=out)
    server = serve_live(view, ServeSettings("127.0.0.1", 0, "tok-12345678"), announce=None)
    try:
        yield view, server
    finally:
        view.close()


def request(server: Any, method: str, path: str, body: bytes | None = None,
            token: str | None = "tok-12345678") -> tuple[int, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
    if token is not None:
        path += ("&" if "?" in path else "?") + f"token={token}"
    conn.request(method, path, body=body, headers={"Content-Type": "application/json"})
    response = conn.getresponse()
    data = response.read()
    conn.close()
    return response.status, data


def test_every_request_needs_the_token(live: tuple[Any, Any]) -> None:
    _, server = live
    for path in ("/", "/state", "/static/live.js", "/files/focus.csv", "/nowhere"):
        status, body = request(server, "GET", path, token=None)
        assert status == 403 and b"token" in body, path
        assert request(server, "GET", path, token="tok-wrong-123")[0] == 403
    assert request(server, "POST", "/phase", b'{"phase": "Talk"}', token=None)[0] == 403
    status, body = request(server, "GET", "/state")
    assert status == 200 and json.loads(body)["phases"] == ["Talk", "Idle"]
    status, page = request(server, "GET", "/")
    # one request: the page's style and scripts are in it (no request without the token)
    assert status == 200 and b"<style>" in page and b"EventSource" in page
    assert b'src="static/' not in page and b'href="static/' not in page
    status, body = request(server, "GET", "/files/focus.csv")
    assert status == 200 and body.startswith(b"t,person,targets")


def test_only_the_sessions_files_and_no_traceback(live: tuple[Any, Any]) -> None:
    _, server = live
    for path in ("/files/../outside.txt", "/files/%2e%2e/outside.txt", "/files/..%2foutside.txt",
                 "/files/%252e%252e/outside.txt", "/files/..%5coutside.txt",
                 "/static/../liveapp.py", "/static/%2e%2e/liveapp.py"):
        status, body = request(server, "GET", path)
        assert status == 400 and b"secret" not in body, (path, status)
    for path in ("/files/escape.csv", "/files/missing.csv", "/files/", "/static/nothing.js",
                 "/nowhere", "/files//etc/passwd"):
        status, body = request(server, "GET", path)
        assert status == 404 and b"secret" not in body and b"root:" not in body, (path, status)
    assert request(server, "GET", "/phase")[0] == 405
    assert request(server, "DELETE", "/state")[0] == 405
    for path in ("/files/escape.csv", "/x", "/files/%2e%2e/x"):
        assert b"Traceback" not in request(server, "GET", path)[1]


def test_phases_from_the_page(live: tuple[Any, Any]) -> None:
    view, server = live
    status, body = request(server, "POST", "/phase", b'{"phase": "Nope"}')
    assert status == 400
    assert json.loads(body)["error"] == ("unknown phase 'Nope' (phases of the configuration: "
                                         "Talk, Idle)")
    for bad in (b"not json", b"[1]", b'{"phase": 3}', b'{"t": 1}', b"\xff\xfe"):
        status, body = request(server, "POST", "/phase", bad)
        assert status == 400 and "expected a JSON object" in json.loads(body)["error"], bad
    assert request(server, "POST", "/phase", b"x" * 5000)[0] == 413
    assert view.feed.due(0.0) == []  # nothing refused reached the run
    assert request(server, "POST", "/phase", b'{"phase": "Talk"}')[0] == 200
    assert request(server, "POST", "/phase", b'{"phase": null}')[0] == 200
    assert view.feed.due(1.5) == [(1.5, "Talk"), (1.5, None)]
    assert json.loads(request(server, "GET", "/state")[1])["pending"] == ["Talk", None]


def test_no_buttons_when_the_phases_come_from_a_file(tmp_path: Path) -> None:
    from withme.data.config import StudyConfig
    from withme.io.scenefile import load_scene
    from withme.web.livestate import LiveView

    config = StudyConfig(name="x", targets=("Robot",), phases={"Talk": ("Robot",)})
    view = LiveView(load_scene("hri2016"), config, feed=None, phases_from="phases.csv")
    with pytest.raises(WithmeError, match=r"the phases come from phases\.csv"):
        view.set_phase("Talk")
    assert view.state()["phases_live"] is False


def test_cli_refuses_a_token_without_serve_and_a_bad_address(tmp_path: Path) -> None:
    import subprocess

    from web.livesession import child_env, withme_command

    page = str(tmp_path / "p.html")
    for extra, message in ((["--out", page, "--token", "abcdefgh1"], "--token needs --serve"),
                           (["--serve", "nohost:"], "expected [HOST:]PORT")):
        done = subprocess.run(withme_command("review", tmp_path, *extra), capture_output=True,
                              text=True, env=child_env(), timeout=60)
        assert done.returncode == 2 and message in done.stderr, done.stderr
        assert "Traceback" not in done.stderr
