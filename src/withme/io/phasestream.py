"""The live phase protocol of ``withme track --phases -``: one phase change per line.

A line is ``phase NAME`` (``phase`` alone: no phase), or a JSON object
``{"t": 12.3, "phase": "Story telling"}`` (``t`` in seconds, optional: default now;
``"phase": null`` = no phase). Blank lines are ignored; a malformed line is a warning and
is skipped (the run goes on).
"""

from __future__ import annotations

import json
import math
import threading
from typing import IO

from withme.data.phases import PhaseEvent, PhaseFeed
from withme.errors import InputFileError, WithmeError, shorten, shorten_repr


def parse_phase_line(line: str) -> PhaseEvent | None:
    """A phase change from one line (see the module docstring); ``None`` for a blank line;
    a WithmeError for anything else."""
    text = line.strip()
    if not text:
        return None
    if text.startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputFileError(f"Invalid JSON phase change {shorten(text)}: {exc.msg}.") from None
        if not isinstance(data, dict) or "phase" not in data:
            raise InputFileError(f"Expected a JSON object with a 'phase', but got {shorten(text)}.")
        phase, t = data["phase"], data.get("t")
        if phase is not None and not isinstance(phase, str):
            raise InputFileError(
                f"Expected 'phase' to be a string or null, but got {shorten_repr(phase)}."
            )
        if t is not None and (
            isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t)
        ):
            raise InputFileError(f"Expected 't' in seconds, but got {shorten_repr(t)}.")
        return (None if t is None else float(t), (phase or "").strip() or None)
    head, _, rest = text.partition(" ")
    if head != "phase":
        raise InputFileError(
            f"Expected a phase change ('phase NAME' or a JSON object), but got {shorten(text)}."
        )
    return (None, rest.strip() or None)


def feed_from_stream(stream: IO[str], feed: PhaseFeed | None = None) -> PhaseFeed:
    """Push the phase changes read from ``stream`` (a daemon thread, line by line) into
    ``feed`` (default: a new one); the thread is ``feed.thread``."""
    out = PhaseFeed() if feed is None else feed
    if stream is None or getattr(stream, "closed", False):
        raise InputFileError(
            "The phase stream is closed (--phases - with no standard input?): "
            "send phase changes on stdin, or give a --phases FILE."
        )

    def read() -> None:
        try:
            for line in stream:
                try:
                    event = parse_phase_line(line)
                except WithmeError as exc:
                    out.push_error(exc)
                    continue
                if event is not None:
                    out.push(event[1], event[0])
        except (OSError, ValueError) as exc:  # closed under us, not text (UnicodeDecodeError)
            out.push_error(WithmeError(f"the phase stream stopped ({type(exc).__name__}: "
                                       f"{exc}); no more live phase changes"))

    out.thread = threading.Thread(target=read, name="withme-phases", daemon=True)
    out.thread.start()
    return out
