"""A live preview window (``withme track --show``), only when a display and a GUI-enabled
OpenCV exist; otherwise a warning and nothing."""

from __future__ import annotations

import os
import sys
import warnings
from typing import TYPE_CHECKING

from withme.errors import WithmeWarning

if TYPE_CHECKING:
    from withme.geometry.scene import Scene
    from withme.pipeline.online import TrackFrame


class LiveWindow:
    """A :class:`~withme.pipeline.outputs.FrameSink` showing the annotated frames; q or Esc sets
    ``stop_requested``. The window opens with the first frame."""

    def __init__(self, title: str, scene: Scene, fov: float) -> None:
        self.title = title
        self.scene = scene
        self.fov = float(fov)
        self.stop_requested = False
        self._ok: bool | None = None

    def _open(self) -> bool:
        import cv2

        ok = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or (
            sys.platform in ("win32", "darwin")
        )
        if ok:
            try:
                cv2.namedWindow(self.title, cv2.WINDOW_NORMAL)
            except cv2.error:
                ok = False
        if not ok:
            warnings.warn("no display (or OpenCV without GUI): no live window", WithmeWarning,
                          stacklevel=4)
        return ok

    def write(self, frame: TrackFrame) -> None:
        if self._ok is None:
            self._ok = self._open()
        if not self._ok or frame.image is None:
            return
        import cv2

        from withme.pipeline.draw import draw_track_frame

        cv2.imshow(self.title, draw_track_frame(frame.image, frame, self.scene, frame.camera,
                                                self.fov))
        if (cv2.waitKey(1) & 0xFF) in (ord("q"), 27):
            self.stop_requested = True

    def close(self) -> None:
        if self._ok:
            import cv2

            cv2.destroyWindow(self.title)
