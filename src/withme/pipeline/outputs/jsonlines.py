"""JSON lines: one JSON object per frame on a text stream (``withme track --json-lines``).

The record (:meth:`withme.pipeline.online.TrackFrame.to_json`): ``frame``, ``t`` (s), ``faces``,
``phase``, ``cut`` and ``persons``, a list of ``{person, name, role, head, focus, in_cone,
angles, w, d_w, d_e}`` (``head`` null and ``focus`` null for a known person out of view).
"""

from __future__ import annotations

import json
import warnings
from typing import TYPE_CHECKING, TextIO

from withme.errors import WithmeWarning
from withme.io.pipe import send_line, send_line_flush

if TYPE_CHECKING:
    from withme.pipeline.online import TrackFrame


class JsonLinesSink:
    """Writes and flushes one JSON object per frame to ``stream`` (not closed at the end).

    When the reader goes away (a broken pipe: ``withme track --json-lines | head -3``, a
    robot controller that exits) the sink sets ``stop_requested``: the run stops cleanly
    after that frame, every log closed (:func:`withme.io.pipe.send_line`).
    """

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.stop_requested = False
        self.frames = 0

    def write(self, frame: TrackFrame) -> None:
        if self.stop_requested:
            return
        if send_line(self.stream, json.dumps(frame.to_json())):
            self.frames += 1
        else:
            self.stop_requested = True
            warnings.warn(
                f"the reader of the JSON lines went away after {self.frames} frames: "
                "the run stops here",
                WithmeWarning,
                stacklevel=2,
            )

    def close(self) -> None:
        if not self.stop_requested:
            send_line_flush(self.stream)
