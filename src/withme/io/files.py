"""Small shared pieces of the adapters: reading a text file with a clear error, and the
context-manager protocol of the incremental writers."""

from __future__ import annotations

from pathlib import Path
from types import TracebackType
from typing import Any

from withme.errors import WithmeError


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of ``path`` (a byte-order mark is dropped); ``what`` names the file in
    errors ("Phase file", ...)."""
    p = Path(path)
    if not p.is_file():
        raise WithmeError(f"{what} not found: {p}")
    try:
        return p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise WithmeError(f"Cannot read {what[0].lower() + what[1:]} {p}: {exc}") from None


def make_folder(path: str | Path, what: str = "output folder") -> Path:
    """Create ``path`` (and its parents) if needed; a clear error if that is impossible."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise WithmeError(f"{p}: the {what} exists and is not a folder.")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise WithmeError(f"{p}: cannot create the {what} ({exc.strerror or exc}).") from None
    return p


class ClosingWriter:
    """``with Writer(...) as w:`` closes ``w`` at the end; subclasses define ``close``."""

    def close(self) -> None:  # pragma: no cover - always overridden
        raise NotImplementedError

    def __enter__(self) -> Any:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
