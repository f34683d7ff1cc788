"""Frame sources: a video file, an image, a folder of images, or a camera index.

``open_source(source)`` returns a :class:`FrameSource`: iterate it for
``(frame_index, t_seconds, image)`` with ``image`` a BGR ``uint8`` array (OpenCV's order).
Images give frame 0 at t = 0; a folder gives its images in name order, one per frame index
(t = index / fps, fps = 1 unless told); a video file t = index / fps; a camera the seconds
since its first frame. A missing, unreadable, corrupt or truncated file
raises a :class:`~withme.errors.WithmeError` naming it.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from withme.errors import WithmeError, require_module

IMAGE_SUFFIXES = frozenset({".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp", ".ppm"})
VIDEO_SUFFIXES = frozenset({".mp4", ".mov", ".avi", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg"})

Frame = tuple[int, float, NDArray[np.uint8]]


def read_image(path: str | Path) -> NDArray[np.uint8]:
    """An image file as a BGR uint8 array; WithmeError if missing or unreadable."""
    require_module("cv2", "pose")
    import cv2

    p = Path(path)
    if not p.is_file():
        raise WithmeError(f"{p}: image file not found.")
    try:
        data = np.fromfile(str(p), dtype=np.uint8)
    except OSError as exc:
        raise WithmeError(f"{p}: cannot read the image ({exc.strerror or exc}).") from None
    img = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if img is None:
        raise WithmeError(f"{p}: not a readable image.")
    return np.asarray(img, dtype=np.uint8)


@dataclass
class FrameSource:
    """An iterable of ``(frame_index, t_seconds, bgr_image)``.

    ``kind`` is ``"image"``, ``"folder"``, ``"video"`` or ``"camera"``; ``fps`` is the frame
    rate (1.0 for images); ``frame_count`` the number of frames when known (else None).
    """

    name: str
    kind: str
    fps: float
    frame_count: int | None
    _paths: list[Path] = field(default_factory=list, repr=False)
    _capture_arg: Any = field(default=None, repr=False)

    @property
    def is_video(self) -> bool:
        return self.kind in ("video", "camera")

    def frame_path(self, index: int) -> Path | None:
        """The file of frame ``index`` of an image or folder source (else None)."""
        return self._paths[index] if 0 <= index < len(self._paths) else None

    def __iter__(self) -> Iterator[Frame]:
        if self.kind in ("image", "folder"):
            for i, p in enumerate(self._paths):
                yield i, i / self.fps, read_image(p)
            return
        yield from self._iter_capture()

    def _iter_capture(self) -> Iterator[Frame]:
        import cv2

        cap = cv2.VideoCapture(self._capture_arg)
        if not cap.isOpened():
            raise WithmeError(f"{self.name}: cannot open the {self.kind}.")
        try:
            index = 0
            start = time.monotonic()
            while True:
                ok, img = cap.read()
                if not ok or img is None:
                    break
                # files: frame index / fps; cameras: seconds since the first frame (wall clock)
                t = index / self.fps if self.kind == "video" else time.monotonic() - start
                yield index, float(t), np.asarray(img, dtype=np.uint8)
                index += 1
        finally:
            cap.release()
        if self.kind == "video":
            if index == 0:
                raise WithmeError(f"{self.name}: no frame could be decoded (corrupt video?).")
            if self.frame_count is not None and index < 0.9 * self.frame_count - 1:
                raise WithmeError(
                    f"{self.name}: the video ends after {index} of its {self.frame_count} "
                    "frames (truncated or corrupt)."
                )


def _open_capture(path: Path) -> tuple[float, int | None]:
    import cv2

    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise WithmeError(f"{path}: not a readable video (corrupt or unknown format).")
        ok, img = cap.read()
        if not ok or img is None:
            raise WithmeError(f"{path}: no frame could be decoded (corrupt or truncated video).")
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
    finally:
        cap.release()
    return (fps if 0 < fps < 1000 else 30.0), (count if count > 0 else None)


def _quiet_native_logs() -> None:
    """Keep OpenCV's and FFmpeg's own warnings off stderr: our errors say what went wrong."""
    os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET
    import cv2

    logging = getattr(getattr(cv2, "utils", None), "logging", None)
    if logging is not None:  # absent from some OpenCV builds
        logging.setLogLevel(logging.LOG_LEVEL_ERROR)


def open_source(source: str | Path | int, fps: float | None = None) -> FrameSource:
    """Open a video file, an image, a folder of images, or a camera (an int, or a string of
    digits). ``fps`` overrides the frame rate (for folders and cameras)."""
    require_module("cv2", "pose")
    _quiet_native_logs()
    if isinstance(source, int) or (isinstance(source, str) and source.isdigit()):
        index = int(source)
        return FrameSource(f"camera {index}", "camera", float(fps or 30.0), None, [], index)
    p = Path(source)
    if p.is_dir():
        paths = sorted(q for q in p.iterdir() if q.suffix.lower() in IMAGE_SUFFIXES)
        if not paths:
            raise WithmeError(f"{p}: folder holds no images ({', '.join(sorted(IMAGE_SUFFIXES))}).")
        return FrameSource(str(p), "folder", float(fps or 1.0), len(paths), paths)
    if not p.exists():
        raise WithmeError(f"{p}: file not found.")
    if p.suffix.lower() in IMAGE_SUFFIXES:
        return FrameSource(str(p), "image", 1.0, 1, [p])
    video_fps, count = _open_capture(p)
    return FrameSource(str(p), "video", float(fps or video_fps), count, [], str(p))
