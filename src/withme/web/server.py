"""An ASGI app served by uvicorn in a background thread of the calling process.

:class:`BackgroundServer` starts uvicorn on the address of a
:class:`~withme.web.safety.ServeSettings` in a daemon thread, waits until it listens (the
port bound, for ``--serve 0``) and stops it on :meth:`~BackgroundServer.stop`. Its own
signal handlers are not installed (uvicorn installs none outside the main thread: the
run's stay in charge); it logs warnings only, no
access log.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from withme.errors import BackendUnavailable, ConfigurationError
from withme.web.safety import Guard, ServeSettings

#: Seconds to wait for the server to listen, and for open streams to close on stop.
START_TIMEOUT = 10.0
STOP_TIMEOUT = 3


def require_live() -> None:
    """Raise a WithmeError naming the extra when Starlette or uvicorn is missing."""
    try:
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError as exc:
        raise BackendUnavailable(
            f"--serve needs the 'live' extra ({exc.name} is missing): pip install 'withme[live]'."
        ) from None


class BackgroundServer:
    """uvicorn serving ``app`` (behind :class:`~withme.web.safety.Guard`) in a thread."""

    def __init__(self, app: Any, settings: ServeSettings) -> None:
        require_live()
        import uvicorn

        self.settings = settings
        config = uvicorn.Config(Guard(app, settings.token), host=settings.host,
                                port=settings.port, log_level="warning", access_log=False,
                                lifespan="off", timeout_graceful_shutdown=STOP_TIMEOUT,
                                timeout_keep_alive=5)
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._run, name="withme-web", daemon=True)
        self._error: BaseException | None = None
        self.port = settings.port

    def _run(self) -> None:
        try:
            self._server.run()
        except BaseException as exc:  # SystemExit when the port cannot be bound
            self._error = exc

    def start(self) -> BackgroundServer:
        """Start and wait until listening; a WithmeError when the address cannot be bound."""
        self._thread.start()
        deadline = time.monotonic() + START_TIMEOUT
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                self.stop()
                raise ConfigurationError(
                    f"Cannot serve on {self.settings.host}:{self.settings.port} "
                    "(address in use, or not an address of this machine?)."
                )
            time.sleep(0.01)
        for server in getattr(self._server, "servers", []):
            for sock in server.sockets:
                self.port = int(sock.getsockname()[1])
                break
        return self

    @property
    def url(self) -> str:
        return self.settings.url(self.port)

    def stop(self) -> None:
        """Ask the server to stop and wait for its thread (open streams get
        :data:`STOP_TIMEOUT` seconds to close)."""
        self._server.should_exit = True
        if self._thread.is_alive():
            self._thread.join(STOP_TIMEOUT + 2.0)
