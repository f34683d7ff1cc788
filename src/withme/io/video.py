"""Frame sources: a video file, an image, a folder of images, or a camera index.

``open_source(source)`` returns a :class:`FrameSource`: iterate it for
``(frame_index, t_seconds, image)`` with ``image`` a BGR ``uint8`` array (OpenCV's order).
Images give frame 0 at t = 0; a folder gives its images in name order, one per frame index
(t = index / fps, fps = 1 unless told); a video file the frame's presentation timestamp (so
that a variable frame rate, common in phone recordings, keeps the times that ELAN and the
video's players show; ``index / fps`` drifted by up to 0.36 s on the shared ``.mov``
clips); a camera the seconds since its first frame. A missing, unreadable, corrupt or
truncated file raises a :class:`~withme.errors.WithmeError` naming it.

``source.at_rate(hz)`` gives the same source decimated to at most ``hz`` frames per second,
each with its own index and time: for a file or folder, the frame at or just before each time
``k / hz`` (the sample that a grid of ``1/hz`` s ticks takes at tick ``k`` by sample-and-hold,
as :meth:`~withme.data.timeline.FocusTimeline.from_samples` does); for a camera, the first frame
after each such time. A skipped video frame is only grabbed (demuxed and decoded, not
converted to BGR: about 25 % less decoding time than reading every frame, measured on the
shared clips; seeking instead was 10-15 times slower for H.264), a skipped image is not read.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from withme.data.timeline import MAX_SESSION
from withme.errors import (
    ConfigurationError,
    InputFileError,
    OutputError,
    WithmeWarning,
    last_line,
    require_module,
)

IMAGE_SUFFIXES = frozenset({".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp", ".ppm"})
VIDEO_SUFFIXES = frozenset({".mp4", ".mov", ".avi", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg"})

Frame = tuple[int, float, NDArray[np.uint8]]


def read_image(path: str | Path) -> NDArray[np.uint8]:
    """An image file as a BGR uint8 array; WithmeError if missing or unreadable."""
    require_module("cv2", "pose")
    import cv2

    p = Path(path)
    if not p.is_file():
        raise InputFileError(f"{p}: image file not found.")
    try:
        data = np.fromfile(str(p), dtype=np.uint8)
    except OSError as exc:
        raise InputFileError(f"{p}: cannot read the image ({exc.strerror or exc}).") from None
    try:
        img = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    except (cv2.error, MemoryError) as exc:  # e.g. a header claiming 100000 x 100000 pixels
        text = str(exc)
        if "MAX_IMAGE_PIXELS" in text or "MemoryError" in type(exc).__name__:
            reason = "its header claims more pixels than can be decoded"
        else:
            reason = last_line(exc)[:200]
        raise InputFileError(f"{p}: not a readable image ({reason}).") from None
    if img is None:
        raise InputFileError(f"{p}: not a readable image.")
    return np.asarray(img, dtype=np.uint8)


@dataclass
class FrameSource:
    """An iterable of ``(frame_index, t_seconds, bgr_image)``.

    ``kind`` is ``"image"``, ``"folder"``, ``"video"`` or ``"camera"``; ``fps`` is the frame
    rate (1.0 for images); ``frame_count`` the number of frames when known (else None);
    ``rate`` the decimation of :meth:`at_rate` (frames per second; None = every frame);
    ``decoder_threads`` the threads FFmpeg decodes a video file with (None: its default, one
    per core; see :meth:`with_decoder_threads`).
    """

    name: str
    kind: str
    fps: float
    frame_count: int | None
    _paths: list[Path] = field(default_factory=list, repr=False)
    _capture_arg: Any = field(default=None, repr=False)
    rate: float | None = None
    decoder_threads: int | None = None

    def with_decoder_threads(self, threads: int | None) -> FrameSource:
        """This source decoded by ``threads`` FFmpeg threads (None: FFmpeg's default). One
        thread for a process that shares the cores with others (a batch worker): FFmpeg's
        threads cost CPU time to hand frames over (measured on the shared clips with
        OpenCV 5.1: 76 instead of 111 ms of CPU for the 275 frames of the Hamilton clip,
        270 instead of 285 for the Pexels clip, 411 instead of 451 for a .mov)."""
        if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int)
                                    or threads < 1):
            raise ConfigurationError(f"Expected at least 1 decoder thread, but got {threads!r}.")
        return replace(self, decoder_threads=threads)

    def at_rate(self, rate: float | None) -> FrameSource:
        """This source keeping at most ``rate`` frames per second (None: every frame): for a
        file or folder the frame at or just before each time ``k / rate`` (the latest frame
        ``t <= k / rate``), for a camera the first frame at or after it."""
        if rate is not None and not (math.isfinite(rate) and rate > 0):
            raise ConfigurationError(f"Expected a frame rate above 0 per second, but got {rate}.")
        return replace(self, rate=rate)

    def _keeper(self) -> Callable[[float], bool]:
        """keep(t): whether the frame at time ``t`` (s, increasing) is kept."""
        if self.rate is None:
            return lambda t: True
        rate = self.rate
        if self.kind != "camera":  # a folder: the next image comes at t + 1 / fps
            period = 1.0 / self.fps
            return lambda t: _tick_between(t, t + period, rate)
        last = [-1]

        def keep_camera(t: float) -> bool:
            k = math.floor(t * rate + 1e-9)
            if k > last[0]:
                last[0] = k
                return True
            return False

        return keep_camera

    @property
    def is_video(self) -> bool:
        return self.kind in ("video", "camera")

    def frame_path(self, index: int) -> Path | None:
        """The file of frame ``index`` of an image or folder source (else None)."""
        return self._paths[index] if 0 <= index < len(self._paths) else None

    def __iter__(self) -> Iterator[Frame]:
        if self.kind in ("image", "folder"):
            keep = self._keeper()
            for i, p in enumerate(self._paths):
                if keep(i / self.fps):
                    yield i, i / self.fps, read_image(p)
            return
        yield from self._iter_capture()

    def _iter_capture(self) -> Iterator[Frame]:
        import cv2

        try:
            if self.kind == "video" and self.decoder_threads is not None:
                params = [cv2.CAP_PROP_N_THREADS, int(self.decoder_threads)]
                cap = cv2.VideoCapture(self._capture_arg, cv2.CAP_FFMPEG, params)
            else:
                cap = cv2.VideoCapture(self._capture_arg)
        except cv2.error as exc:
            raise InputFileError(
                f"{self.name}: cannot open the {self.kind} ({_cv2_reason(exc)})."
            ) from None
        if not cap.isOpened():
            raise InputFileError(f"{self.name}: cannot open the {self.kind}.")
        counted = [0]  # frames grabbed
        try:
            if self.kind == "video" and self.rate is not None:
                yield from self._decimated_file(cap, self.rate, counted)
            else:
                yield from self._every_frame(cap, counted)
        except cv2.error as exc:  # OpenCV's own readers assert on some corrupt files
            raise InputFileError(
                f"{self.name}: frame {counted[0]} cannot be decoded (corrupt "
                f"video? {_cv2_reason(exc)})."
            ) from None
        finally:
            cap.release()
        if self.kind == "video":
            if counted[0] == 0:
                raise InputFileError(f"{self.name}: no frame could be decoded (corrupt video?).")
            check_frames_read(self.name, counted[0], self.frame_count)

    def _every_frame(self, cap: Any, counted: list[int]) -> Iterator[Frame]:
        """Every frame of a file (times from :class:`_FrameClock`), or a camera's frames at
        most ``rate`` per second (seconds since its first frame, by the wall clock)."""
        clock = _FrameClock(self.name, self.fps) if self.kind == "video" else None
        start = time.monotonic()
        keep = self._keeper()
        index = 0
        while cap.grab():  # grab + retrieve = read; skipped frames are not retrieved
            t = clock.next(cap, index) if clock else time.monotonic() - start
            if keep(t):
                ok, img = cap.retrieve()
                if not ok or img is None:
                    break
                yield index, float(t), np.asarray(img, dtype=np.uint8)
            index += 1
            counted[0] = index

    def _decimated_file(self, cap: Any, rate: float, counted: list[int]) -> Iterator[Frame]:
        """The frame at or just before each tick ``k / rate`` of a video file: a frame is
        kept when a tick lies between its time and the next frame's, so each frame is
        decided once the next one is grabbed. Its BGR image is retrieved before that, when a
        tick lies within the widest frame gap seen so far after it (at a constant frame rate:
        exactly the frames kept); a wider gap than any before, with a tick in it, keeps the
        frame after the tick instead (then the sample is one frame late)."""
        clock = _FrameClock(self.name, self.fps)
        widest = gap = 1.0 / self.fps
        pending: tuple[int, float, NDArray[np.uint8] | None] | None = None
        index = 0
        while cap.grab():
            t = clock.next(cap, index)
            late = False  # the pending frame's tick is owed to this frame
            if pending is not None:
                k, tk, img = pending
                gap = t - tk
                widest = max(widest, gap)
                if _tick_between(tk, t, rate):
                    if img is not None:
                        yield k, tk, img
                    else:
                        late = True
            pending = (index, t, None)
            if late or _tick_between(t, t + widest, rate):
                ok, got = cap.retrieve()
                if not ok or got is None:
                    pending = None
                    break
                image = np.asarray(got, dtype=np.uint8)
                if late:
                    yield index, t, image  # and not again for a tick of its own
                else:
                    pending = (index, t, image)
            index += 1
            counted[0] = index
        # the last frame lasts as long as the gap before it
        if pending is not None and pending[2] is not None and _tick_between(
                pending[1], pending[1] + gap, rate):
            yield pending[0], pending[1], pending[2]


def _tick_between(a: float, b: float, rate: float) -> bool:
    """Whether a tick ``k / rate`` lies in ``[a, b)`` (s; 1e-9 s absorbs float error): the
    frame at ``a``, followed by one at ``b``, is the latest at or before that tick."""
    return math.ceil(a * rate - 1e-9) / rate < b - 1e-9


class _FrameClock:
    """The times of a video file's frames, s: each frame's presentation timestamp
    (``CAP_PROP_POS_MSEC`` after ``grab``, which FFmpeg gives from the container), shifted
    so that no time is negative; ``index / fps`` where the two agree within 1 us (a constant
    frame rate: the timestamps differ from it only by float rounding). A frame without a
    timestamp, or whose timestamp does not come after the previous frame's, gets
    ``index / fps`` if that comes after the previous time, else the previous time + 1 / fps
    (one warning per video); a time beyond :data:`~withme.data.timeline.MAX_SESSION` is an
    error (a corrupt container), not a plausible number."""

    def __init__(self, name: str, fps: float) -> None:
        import cv2

        self.name = name
        self.fps = fps
        self.last = -math.inf
        self.offset: float | None = None
        self.warned = False
        self._msec = cv2.CAP_PROP_POS_MSEC

    def next(self, cap: Any, index: int) -> float:
        stamp = float(cap.get(self._msec)) / 1000.0
        if self.offset is None:  # the first frame
            self.offset = min(0.0, stamp) if math.isfinite(stamp) else 0.0
        t = stamp - self.offset
        if abs(t - index / self.fps) < 1e-6:
            t = index / self.fps  # a constant rate: the times withme always gave
        if not (math.isfinite(t) and t > self.last):
            by_index = index / self.fps  # a stream without timestamps keeps these times
            fallback = by_index if by_index > self.last else self.last + 1.0 / self.fps
            if index > 0 and not self.warned:
                warnings.warn(f"{self.name}: frame {index} has no timestamp after the "
                              "previous frame's (a raw stream?); it and any other such frame "
                              f"get the time index / fps ({self.fps:g} fps), or 1 / fps after "
                              "the previous frame's where that is later.", WithmeWarning,
                              stacklevel=2)
                self.warned = True
            t = fallback
        if t > MAX_SESSION:
            raise InputFileError(
                f"{self.name}: frame {index} has the timestamp {t:.0f} s, "
                "beyond 7 days (corrupt video?)."
            )
        self.last = t
        return t


def _cv2_reason(exc: Exception) -> str:
    """OpenCV's own words from a cv2.error, without its source path: the last line, e.g.
    ``(-215:Assertion failed) chunk.m_size <= 67108864 in function 'readFrame'``."""
    return f"OpenCV: {last_line(exc).split(' error: ', 1)[-1].strip()}"


def _open_capture(path: Path) -> tuple[float, int | None]:
    import cv2

    try:
        cap = cv2.VideoCapture(str(path))
    except cv2.error as exc:
        raise InputFileError(f"{path}: not a readable video ({_cv2_reason(exc)}).") from None
    try:
        if not cap.isOpened():
            raise InputFileError(f"{path}: not a readable video (corrupt or unknown format).")
        ok, img = cap.read()
        if not ok or img is None:
            raise InputFileError(f"{path}: no frame could be decoded (corrupt or truncated video).")
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
    except cv2.error as exc:
        raise InputFileError(
            f"{path}: the first frame cannot be decoded (corrupt video? {_cv2_reason(exc)})."
        ) from None
    finally:
        cap.release()
    return (fps if 0 < fps < 1000 else 30.0), (count if 0 < count < MAX_FRAME_COUNT else None)


#: A container claiming more frames than this (a year at 30 fps) is not believed.
MAX_FRAME_COUNT = 10**9


def frames_missing_allowed(frame_count: int) -> int:
    """Frames a complete video may decode fewer than its container says: 1, or 0.2 % of a
    long one (containers without a frame table estimate the count from the duration)."""
    return max(1, round(0.002 * frame_count))


def check_frames_read(name: str, read: int, frame_count: int | None) -> None:
    """A WithmeError when a video decoded fewer frames than its container promises (a
    truncated or corrupt file), saying how many were read."""
    if frame_count is None or read >= frame_count - frames_missing_allowed(frame_count):
        return
    raise InputFileError(
        f"{name}: the video ends after {read} of the {frame_count} frames its container "
        f"announces ({read / frame_count:.1%} read): truncated or corrupt."
    )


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
    if fps is not None:
        fps = check_fps(fps)
    if isinstance(source, int) or (isinstance(source, str) and source.isdigit()):
        index = int(source)
        return FrameSource(f"camera {index}", "camera", float(fps or 30.0), None, [], index)
    p = Path(source)
    if p.is_dir():
        paths = sorted(q for q in p.iterdir() if q.suffix.lower() in IMAGE_SUFFIXES)
        if not paths:
            raise InputFileError(
                f"{p}: folder holds no images ({', '.join(sorted(IMAGE_SUFFIXES))})."
            )
        return FrameSource(str(p), "folder", float(fps or 1.0), len(paths), paths)
    if not p.exists():
        raise InputFileError(f"{p}: file not found.")
    if p.suffix.lower() in IMAGE_SUFFIXES:
        return FrameSource(str(p), "image", 1.0, 1, [p])
    video_fps, count = _open_capture(p)
    return FrameSource(str(p), "video", float(fps or video_fps), count, [], str(p))


# -- writing: a video that a killed process leaves playable -----------------------------------
#: Container of each video suffix the writer knows, and the codec it uses: H.264 (x264,
#: which PyAV's wheels carry; browsers and ELAN play it), MJPEG in AVI.
WRITER_FORMATS: dict[str, tuple[str, str]] = {
    ".mp4": ("mp4", "libx264"),
    ".m4v": ("mp4", "libx264"),
    ".mov": ("mov", "libx264"),
    ".mkv": ("matroska", "libx264"),
    ".avi": ("avi", "mjpeg"),
}
#: x264's constant rate factor (quality; 23 is its default, higher is smaller) and preset.
H264_CRF = 26
H264_PRESET = "veryfast"
#: Audio codecs copied as they are from the source into the annotated video.
COPIED_AUDIO = ("aac", "mp3", "opus", "ac3", "alac")

#: Longest stretch of video (seconds) a kill may lose: fragments (MP4, MOV) and clusters
#: (MKV) are closed and flushed to the OS at least this often.
FRAGMENT_SECONDS = 0.5


class VideoWriter:
    """Frames (BGR ``uint8``, all of one size) into a video file that stays playable when the
    process is killed at any moment, SIGKILL included: up to the last :data:`FRAGMENT_SECONDS`.

    MP4 and MOV are written *fragmented* (an empty ``moov`` up front, then a ``moof``/``mdat``
    pair per fragment, each flushed when it closes), MKV in short clusters, AVI as MJPEG
    (readable without its index); all through PyAV's FFmpeg. H.264 video (x264 at
    :data:`H264_CRF`, a key frame every fragment; MPEG-4 part 2 where this FFmpeg has no
    x264). ``audio_from``: a video file whose audio stream is copied into this one,
    interleaved with the frames by time (the source's codecs in :data:`COPIED_AUDIO`;
    another is left out with a warning). Odd widths and heights lose their last column or
    row (the codec needs even sizes), as with OpenCV.

    The target path is checked when the writer is made (see
    :func:`withme.io.files.check_output_file`); the file is created at the first frame.
    """

    def __init__(self, path: str | Path, fps: float, audio_from: str | Path | None = None
                 ) -> None:
        from withme.io.files import check_output_file

        self.path = check_output_file(path, "annotated video")
        suffix = self.path.suffix.lower()
        if suffix not in WRITER_FORMATS:
            raise OutputError(
                f"{self.path}: cannot write a video with the suffix {suffix or '(none)'!r}; "
                f"use one of {', '.join(WRITER_FORMATS)}."
            )
        self.fps = check_fps(fps)
        self.frames = 0
        self._container: Any = None
        self._stream: Any = None
        self._size: tuple[int, int] | None = None
        self.audio_from = Path(audio_from) if audio_from is not None else None
        self._audio_in: Any = None  # (input container, its stream, our stream, packets)
        self._pending: Any = None  # the next audio packet, not muxed yet

    def _open(self, width: int, height: int) -> None:
        require_module("av", "video")
        import av

        fmt, codec = WRITER_FORMATS[self.path.suffix.lower()]
        options = {"flush_packets": "1"}
        if fmt in ("mp4", "mov"):
            options.update(
                movflags="frag_keyframe+empty_moov+default_base_moof",
                frag_duration=str(int(FRAGMENT_SECONDS * 1e6)),
            )
        elif fmt == "matroska":
            options.update(cluster_time_limit=str(int(FRAGMENT_SECONDS * 1000)))
        w, h = width & ~1, height & ~1
        if w <= 0 or h <= 0:
            raise InputFileError(f"{self.path}: frames of {width}x{height} pixels are too small.")
        try:
            container = av.open(str(self.path), "w", format=fmt, options=options)
        except (OSError, av.FFmpegError) as exc:
            raise OutputError(f"{self.path}: cannot write the video ({exc}).") from None
        rate = _rate(self.fps)
        if codec == "libx264" and "libx264" not in av.codecs_available:
            codec = "mpeg4"
        stream: Any = container.add_stream(codec, rate=rate)
        # on the codec context: PyAV 19 deprecates the stream's own width/height/pix_fmt
        ctx = stream.codec_context
        ctx.width, ctx.height = w, h
        ctx.pix_fmt = "yuvj420p" if codec == "mjpeg" else "yuv420p"
        if codec == "libx264":
            # zerolatency: no look-ahead, no B-frames: each frame leaves the encoder at once,
            # so that a killed run loses no more than the open fragment
            ctx.options = {"crf": str(H264_CRF), "preset": H264_PRESET, "tune": "zerolatency"}
            ctx.profile = "High"
        else:
            ctx.bit_rate = int(min(w * h * self.fps, 2**31 - 1))
        # a key frame at least every fragment, so that each fragment can close on one
        ctx.gop_size = max(1, round(self.fps * FRAGMENT_SECONDS))
        self._container, self._stream, self._size = container, stream, (w, h)
        if self.audio_from is not None and fmt != "avi":
            self._open_audio(container)

    def _open_audio(self, container: Any) -> None:
        """The source's audio stream, copied (see the class)."""
        import av

        try:
            source = av.open(str(self.audio_from))
        except (OSError, av.FFmpegError):
            return  # not a file PyAV reads (a folder of images, a camera): no audio
        audio = next((a for a in source.streams.audio), None)
        if audio is None:
            source.close()
            return
        if audio.codec_context.name not in COPIED_AUDIO:
            warnings.warn(f"{self.audio_from}: its audio ({audio.codec_context.name}) is not "
                          f"copied into {self.path.name} (copied: {', '.join(COPIED_AUDIO)})",
                          WithmeWarning, stacklevel=4)
            source.close()
            return
        out = container.add_stream_from_template(audio)
        self._audio_in = (source, audio, out, source.demux(audio))

    def _mux_audio(self, until: float) -> None:
        """Mux the source's audio packets that start before ``until`` seconds."""
        import av

        if self._audio_in is None:
            return
        _, audio, out, packets = self._audio_in
        while True:
            packet = self._pending
            if packet is None:
                try:
                    packet = next(packets)
                except (StopIteration, av.FFmpegError):
                    self._close_audio()
                    return
                if packet.dts is None or packet.size == 0:
                    continue
            if float(packet.pts * audio.time_base) >= until:
                self._pending = packet
                return
            self._pending = None
            packet.stream = out
            self._container.mux(packet)

    def _close_audio(self) -> None:
        if self._audio_in is not None:
            self._audio_in[0].close()
            self._audio_in = None

    def write(self, image: NDArray[np.uint8]) -> None:
        """Append one BGR frame (the size of the first frame)."""
        import av

        height, width = int(image.shape[0]), int(image.shape[1])
        if self._container is None:
            self._open(width, height)
        w, h = self._size or (0, 0)
        if width & ~1 != w or height & ~1 != h:
            raise InputFileError(
                f"{self.path}: a frame of {width}x{height} pixels after frames of {w}x{h}."
            )
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image[:h, :w, :3]), "bgr24")
        try:
            self._mux_audio((self.frames + 1) / self.fps)
            for packet in self._stream.encode(frame):
                self._container.mux(packet)
        except (OSError, av.FFmpegError) as exc:
            raise OutputError(f"{self.path}: cannot write the video ({exc}).") from None
        self.frames += 1

    def close(self) -> None:
        """Finish the file (flush the encoder, write the trailer). Safe to call twice."""
        if self._container is None:
            return
        try:
            self._mux_audio(self.frames / self.fps)  # the audio up to the last frame's end
            for packet in self._stream.encode(None):
                self._container.mux(packet)
        finally:
            self._close_audio()
            container, self._container = self._container, None
            container.close()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _rate(fps: float) -> Any:
    """A frame rate as an exact fraction (29.97 -> 2997/100)."""
    from fractions import Fraction

    return Fraction(fps).limit_denominator(1001)


def check_fps(fps: float) -> float:
    """A frame rate in frames per second: finite, above 0 and at most 1000."""
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not 0 < fps <= 1000:
        raise ConfigurationError(
            f"Expected a frame rate above 0 and at most 1000 fps, but got {fps!r}."
        )
    return float(fps)
