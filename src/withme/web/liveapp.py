"""The live page's routes, on a :class:`~withme.web.livestate.LiveView`.

* ``GET /``: the page (``static/live.html``, its script and style inlined);
* ``GET /state``: the run's state, JSON (:meth:`LiveView.state`);
* ``GET /events``: server-sent events, the state after every change, at most
  :data:`EVENT_RATE` per second;
* ``GET /stream.mjpg``: the annotated image as MJPEG (``multipart/x-mixed-replace``), the
  latest frame whenever the page is ready for one; each part has the headers
  ``X-Frame-Index`` and ``X-Frame-Time`` (``time.time()`` it came);
* ``GET /frame.jpg``: the latest annotated image;
* ``POST /phase``: ``{"phase": NAME}`` or ``{"phase": null}``, a phase change from the next
  frame on; 400 with ``{"error": reason}`` for an unknown phase;
* ``GET /files/NAME``: a file of the session folder (see
  :func:`~withme.web.safety.session_file`).

:func:`serve_live` starts it in the background and stops it when the run's last frame is in.
"""

from __future__ import annotations

import asyncio
import json
import sys
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

from withme.errors import WithmeError
from withme.web.livestate import LiveView
from withme.web.safety import ServeSettings, session_file

#: Most state events per second sent to one page.
EVENT_RATE = 10.0
#: Seconds between keep-alive comments on an idle event stream.
KEEPALIVE = 10.0
#: Seconds the server stays up after the run's last frame, for the pages to see it end.
LINGER = 0.5
_BOUNDARY = "withmeframe"


class _Wake:
    """Waking the event loop's waiters from the pipeline's thread, once per frame."""

    def __init__(self) -> None:
        self.loop: asyncio.AbstractEventLoop | None = None
        self.event: asyncio.Event | None = None
        self.stopping = False

    def bind(self) -> asyncio.Event:
        if self.loop is None:
            self.loop = asyncio.get_running_loop()
        if self.event is None:
            self.event = asyncio.Event()
        return self.event

    def _set(self) -> None:
        event, self.event = self.event, asyncio.Event()
        if event is not None:
            event.set()

    def __call__(self) -> None:  # any thread
        loop = self.loop
        if loop is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(self._set)
            except RuntimeError:  # the loop closed in between
                pass

    async def wait(self, timeout: float) -> None:
        event = self.bind()
        try:
            await asyncio.wait_for(event.wait(), timeout)
        except asyncio.TimeoutError:
            pass


def folder_file_response(root: Path | None, name: str) -> Any:
    """A file of the session folder ``root`` by relative name (404 when refused)."""
    from starlette.responses import FileResponse, PlainTextResponse

    path = None if root is None else session_file(root, name)
    if path is None:
        return PlainTextResponse("not found in the session folder\n", status_code=404)
    return FileResponse(path)


def live_app(view: LiveView) -> Any:
    """The Starlette app of the live page (routes: the module docstring)."""
    from starlette.applications import Starlette
    from starlette.concurrency import run_in_threadpool
    from starlette.requests import Request
    from starlette.responses import JSONResponse, Response, StreamingResponse
    from starlette.routing import Route

    wake = _Wake()
    view.listeners.append(wake)
    cache: dict[str, Any] = {"version": None, "text": ""}

    def state_text() -> str:
        """The state as JSON, made once per version for every page."""
        version = view.version
        if cache["version"] != version:
            cache["text"], cache["version"] = json.dumps(view.state()), version
        return str(cache["text"])

    from starlette.responses import HTMLResponse

    from withme.web.pages import inline_page

    html = inline_page("live.html")

    async def page(request: Request) -> Any:
        wake.bind()
        return HTMLResponse(html, headers={"Cache-Control": "no-store"})

    async def state(request: Request) -> Any:
        return JSONResponse(view.state())

    async def events(request: Request) -> Any:
        wake.bind()

        async def stream() -> AsyncIterator[str]:
            sent = -1
            loop = asyncio.get_running_loop()
            last = 0.0
            while not wake.stopping:
                if view.version != sent:
                    wait = last + 1.0 / EVENT_RATE - loop.time()
                    if wait > 0:
                        await asyncio.sleep(wait)
                    sent, last = view.version, loop.time()
                    yield f"data: {state_text()}\n\n"
                    if view.ended:
                        return
                else:
                    await wake.wait(KEEPALIVE)
                    if view.version == sent:
                        yield ": keep-alive\n\n"

        return StreamingResponse(stream(), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-cache"})

    drawing: dict[str, Any] = {"task": None}

    async def latest_jpeg() -> Any:
        """:meth:`LiveView.jpeg` without a thread when the latest image is encoded, else
        drawn in one worker thread for all the streams that ask meanwhile."""
        got = view.cached_jpeg()
        if got is not None:
            return got
        wanted, _ = view.latest()
        for _ in range(2):  # the second when the drawing joined was of an older frame
            task = drawing["task"]
            if task is None or task.done():
                task = drawing["task"] = asyncio.ensure_future(run_in_threadpool(view.jpeg))
            got = await asyncio.shield(task)
            if got is None or got[0] >= wanted:
                break
        return got

    async def frame_jpg(request: Request) -> Any:
        got = await latest_jpeg()
        if got is None:
            return JSONResponse({"error": "no frame yet"}, status_code=503)
        return Response(got[2], media_type="image/jpeg",
                        headers={"X-Frame-Index": str(got[0]), "X-Frame-Time": f"{got[1]:.6f}",
                                 "Cache-Control": "no-store"})

    async def mjpeg(request: Request) -> Any:
        wake.bind()

        async def stream() -> AsyncIterator[bytes]:
            sent = None
            view.pages += 1
            try:
                while not wake.stopping:
                    index, _ = view.latest()
                    if index == sent or index < 0:
                        if view.ended:
                            return
                        await wake.wait(KEEPALIVE)
                        continue
                    got = await latest_jpeg()
                    if got is None or got[0] == sent:
                        await wake.wait(KEEPALIVE)
                        continue
                    if sent is not None:
                        view.count_skipped(got[0] - sent - 1)
                    sent = got[0]
                    head = (f"--{_BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                            f"Content-Length: {len(got[2])}\r\nX-Frame-Index: {got[0]}\r\n"
                            f"X-Frame-Time: {got[1]:.6f}\r\n\r\n").encode()
                    yield head + got[2] + b"\r\n"
            finally:
                view.pages -= 1

        return StreamingResponse(stream(),
                                 media_type=f"multipart/x-mixed-replace; boundary={_BOUNDARY}",
                                 headers={"Cache-Control": "no-store"})

    async def phase(request: Request) -> Any:
        body = await request.body()
        if len(body) > 4096:
            return JSONResponse({"error": "request too large"}, status_code=413)
        try:
            data = json.loads(body or b"null")
        except (json.JSONDecodeError, UnicodeDecodeError):
            return JSONResponse({"error": "expected a JSON object {\"phase\": NAME or null}"},
                                status_code=400)
        if not isinstance(data, dict) or "phase" not in data or not (
                data["phase"] is None or isinstance(data["phase"], str)):
            return JSONResponse({"error": "expected a JSON object {\"phase\": NAME or null}"},
                                status_code=400)
        name = data["phase"]
        try:
            view.set_phase(name.strip() or None if isinstance(name, str) else None)
        except WithmeError as exc:
            return JSONResponse({"error": str(exc)}, status_code=400)
        return JSONResponse({"ok": True, "phase": name})

    async def files(request: Request) -> Any:
        return folder_file_response(view.out_dir, request.path_params["name"])

    app = Starlette(routes=[
        Route("/", page),
        Route("/state", state),
        Route("/events", events),
        Route("/frame.jpg", frame_jpg),
        Route("/stream.mjpg", mjpeg),
        Route("/phase", phase, methods=["POST"]),
        Route("/files/{name:path}", files),
    ])
    app.state.wake = wake
    return app


def serve_live(view: LiveView, settings: ServeSettings, announce: Any = sys.stderr) -> Any:
    """Serve ``view`` in the background (a started
    :class:`~withme.web.server.BackgroundServer`), stopped once the run's last frame is in
    (:attr:`LiveView.on_close`); the address (with the token) is printed to ``announce``."""
    import time

    from withme.web.server import BackgroundServer

    app = live_app(view)
    view.start()
    server = BackgroundServer(app, settings).start()

    def stop() -> None:
        time.sleep(LINGER)
        app.state.wake.stopping = True
        app.state.wake()
        server.stop()

    view.on_close.append(stop)
    if announce is not None:
        print(f"live view: {server.url}", file=announce, flush=True)
        if settings.generated:
            print(f"live view: generated token {settings.token} (give --token to choose one)",
                  file=announce, flush=True)
    return server
