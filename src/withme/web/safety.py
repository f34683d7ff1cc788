"""What a page server may do: where it listens, who may ask, which files it gives.

* :func:`serve_settings`: ``[HOST:]PORT`` -> host, port and token. The host is 127.0.0.1
  unless given; any address that is not loopback needs a token (one is generated when none
  is given, and the command prints it).
* :class:`Guard`: an ASGI middleware in front of every route: with a token, every request
  carries it (``?token=``, or the ``X-Withme-Token`` header); paths with ``..`` segments,
  backslashes, NUL or percent-encoded dots, slashes and backslashes are refused with 400;
  any error of a route is a short 500 text, never a traceback.
* :func:`session_file`: a file of the session folder by its relative name, refused when it
  leaves the folder (``..``, an absolute path, a symlink anywhere on the way).
"""

from __future__ import annotations

import hmac
import ipaddress
import logging
import re
import secrets
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs

from withme.errors import ConfigurationError

#: The address served on when ``--serve`` names only a port.
DEFAULT_HOST = "127.0.0.1"
#: The header that may carry the token instead of ``?token=``.
TOKEN_HEADER = "x-withme-token"

_ENCODED = re.compile(r"%(2e|2f|5c|00|25)", re.IGNORECASE)
log = logging.getLogger("withme.web")


@dataclass(frozen=True)
class ServeSettings:
    """Where a page server listens and the token every request must carry (``None``: none,
    only on a loopback address)."""

    host: str
    port: int
    token: str | None = None
    generated: bool = False  # the token was made here: the command prints it

    def url(self, port: int | None = None, path: str = "/") -> str:
        """The page's address (``port``: the one bound, for ``--serve 0``), with the token."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        query = f"?token={self.token}" if self.token else ""
        return f"http://{host}:{self.port if port is None else port}{path}{query}"


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (127.0.0.0/8, ::1, ``localhost``)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def serve_settings(text: str, token: str | None = None, option: str = "--serve") -> ServeSettings:
    """``PORT``, ``HOST:PORT`` or ``[IPv6]:PORT`` -> :class:`ServeSettings`; a host that is
    not loopback gets ``token``, or a generated one."""
    text = str(text).strip()
    host, port_text = DEFAULT_HOST, text
    if text.startswith("["):
        inside, _, rest = text[1:].partition("]")
        host, port_text = inside, rest[1:] if rest.startswith(":") else ""
    elif ":" in text:
        host, _, port_text = text.rpartition(":")
    if not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
        raise ConfigurationError(
            f"{option} {text!r}: expected [HOST:]PORT with a port from 0 to 65535."
        )
    if not host:
        raise ConfigurationError(f"{option} {text!r}: the host is empty.")
    if token is not None and (len(token) < 8 or not re.fullmatch(r"[A-Za-z0-9_\-.~]+", token)):
        raise ConfigurationError(
            "--token: expected at least 8 characters of A-Z, a-z, 0-9, _-.~ "
            "(it is sent in the address)."
        )
    generated = False
    if token is None and not is_loopback(host):
        token, generated = secrets.token_urlsafe(16), True
    return ServeSettings(host, int(port_text), token, generated)


def bad_path(raw_path: bytes | str) -> str | None:
    """Why a request path is refused (``None``: it is not): ``..`` segments, backslashes,
    NUL, and percent-encoded forms of dots, slashes, backslashes, NUL or ``%``."""
    text = raw_path.decode("latin-1") if isinstance(raw_path, bytes) else raw_path
    if _ENCODED.search(text):
        return "percent-encoded dots, slashes or backslashes are not accepted"
    if "\\" in text or "\x00" in text:
        return "backslashes and NUL are not accepted"
    if any(part in ("..", ".") for part in text.split("/")):
        return "'.' and '..' segments are not accepted"
    return None


def _token_of(scope: dict[str, Any]) -> str | None:
    query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
    if query.get("token"):
        return query["token"][0]
    for name, value in scope.get("headers", []):
        if name.decode("latin-1").lower() == TOKEN_HEADER:
            return str(value.decode("latin-1"))
    return None


class Guard:
    """ASGI middleware: the token, the path check and errors without tracebacks (see the
    module docstring). ``token=None``: no token asked (a loopback address)."""

    def __init__(self, app: Any, token: str | None = None) -> None:
        self.app = app
        self.token = token

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        reason = bad_path(scope.get("raw_path") or scope.get("path", ""))
        if reason is not None:
            await _plain(send, 400, f"bad path: {reason}\n")
            return
        if self.token is not None:
            given = _token_of(scope)
            if given is None or not hmac.compare_digest(given.encode(), self.token.encode()):
                await _plain(send, 403, "a valid token is needed (?token=...)\n")
                return
        started = False

        async def tracked(message: dict[str, Any]) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, receive, tracked)
        except Exception as exc:  # a route's bug: a short 500, the reason in the log
            log.warning("error on %s: %s: %s", scope.get("path"), type(exc).__name__, exc)
            if not started:
                await _plain(send, 500, "internal error\n")


async def _plain(send: Any, status: int, text: str) -> None:
    body = text.encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"text/plain; charset=utf-8"),
                            (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


def session_file(root: Path, name: str) -> Path | None:
    """The regular file ``name`` (relative, ``/``-separated) inside the folder ``root``, or
    ``None`` when there is none or it would leave the folder: an absolute name, ``..``,
    a symlink on the way (the folder itself may be reached through one)."""
    if not name or name.startswith("/") or bad_path(name) is not None:
        return None
    base = root.resolve()
    path = base
    for part in name.split("/"):
        if not part:
            return None
        path = path / part
        if path.is_symlink():
            return None
    try:
        if not path.resolve().is_relative_to(base) or not path.is_file():
            return None
    except OSError:
        return None
    return path
