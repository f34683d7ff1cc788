"""The live view's sink: the latest frame and each person's state, for any number of pages.

:class:`LiveView` is a :class:`~withme.pipeline.outputs.FrameSink`. Its :meth:`~LiveView.write`
only keeps a reference to the frame and updates a few numbers per person under a lock
(no drawing, no encoding, no I/O): the pipeline never waits for a page. The pages' server
threads ask for :meth:`~LiveView.jpeg` (the latest frame drawn as ``--annotate`` draws it,
:func:`withme.pipeline.draw.draw_track_frame`, JPEG-encoded once per frame however many pages ask,
and only when one asks: at the pace of the fastest page; drawn in a process of its own, so
that the drawing's Python work does not hold the interpreter's lock the pipeline needs,
the image handed over through shared memory)
and :meth:`~LiveView.state` (a JSON-ready dict). A page that is slower than the camera
gets the latest frame when it is ready: it skips frames, counted in ``dropped``.

Per person: the current focus and probabilities, W over the trailing window (the core's),
W over the session so far (an :class:`~withme.withmeness.hard.OnlineWithmeness` over the whole
run, on the configuration's tick, fed the same focus and phases), and one sample of W per
:data:`SPARK_STEP` seconds of run time for the last :data:`SPARK_SPAN` seconds.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from withme.data.cells import person_key
from withme.data.phases import PhaseFeed
from withme.defaults import DEFAULT_FOV
from withme.errors import ConfigurationError, WithmeError

if TYPE_CHECKING:
    from withme.data.config import StudyConfig
    from withme.geometry.scene import Scene
    from withme.pipeline.online import TrackFrame
    from withme.withmeness.hard import OnlineWithmeness

#: Run time between two samples of a person's W on the sparkline, seconds.
SPARK_STEP = 1.0
#: Run time the sparkline covers, seconds (the last five minutes).
SPARK_SPAN = 300.0
#: The session W's window, seconds: longer than any run (a day).
SESSION_WINDOW = 86400.0
#: JPEG quality of the live image (OpenCV's 0-100).
JPEG_QUALITY = 80
#: Wall-clock seconds over which the frame rate is measured.
RATE_SPAN = 2.0


def _num(value: float | None, digits: int = 4) -> float | None:
    return None if value is None or math.isnan(value) else round(float(value), digits)


#: The drawing process's niceness increment: the run's own work comes first on a busy machine.
DRAW_NICENESS = 10
#: Seconds to wait for the drawing process to start (its imports), and for one image.
DRAW_START_TIMEOUT = 120.0
DRAW_TIMEOUT = 30.0


def draw_jpeg(image: Any, frame: TrackFrame, scene: Scene, fov: float) -> bytes | None:
    """``image`` with the overlay of ``--annotate`` (:func:`withme.pipeline.draw.draw_track_frame`)
    as JPEG bytes (``None`` if the encoder fails)."""
    import cv2

    from withme.pipeline.draw import draw_track_frame

    drawn = draw_track_frame(image, frame, scene, frame.camera, fov)
    ok, data = cv2.imencode(".jpg", drawn, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    return data.tobytes() if ok else None


_FAILED = b"failed: "  # a JPEG begins with the bytes FF D8


def _drawing_process(conn: Any, scene: Scene, fov: float) -> None:
    """The drawing process's loop: ``(shared memory name, shape, dtype, frame)`` in (the
    frame without its image, which is in the shared memory), the JPEG bytes out (empty
    when the encoder fails, :data:`_FAILED` and the reason when the drawing raised);
    ``None`` in, or the pipe closed: the end."""
    from multiprocessing import shared_memory

    import numpy as np

    import withme.pipeline.draw  # noqa: F401  (the imports before the first image)

    if hasattr(os, "nice"):
        try:
            os.nice(DRAW_NICENESS)
        except OSError:
            pass
    conn.send_bytes(b"ready")
    memory: Any = None
    try:
        while True:
            try:
                message = conn.recv()
            except EOFError:
                return
            if message is None:
                return
            name, shape, dtype, frame = message
            if memory is None or memory.name != name:
                if memory is not None:
                    memory.close()
                memory = shared_memory.SharedMemory(name)
            image = np.ndarray(shape, np.dtype(dtype), buffer=memory.buf)
            try:
                data = draw_jpeg(image, frame, scene, fov) or b""
            except Exception as exc:  # the caller draws it again, and sees the error
                data = _FAILED + f"{type(exc).__name__}: {exc}".encode()
            del image
            conn.send_bytes(data)
    finally:
        if memory is not None:
            memory.close()


class _Drawer:
    """Draws and encodes the pages' image in a process of its own (the drawing is Python
    work that would hold the interpreter's lock the pipeline needs); in this thread when
    that process cannot be had. The image goes through shared memory (one copy, without
    the interpreter's lock), the frame's small rest through a pipe: the server's threads
    pickle a few kilobytes per image. One image at a time (the caller's lock)."""

    def __init__(self, scene: Scene, fov: float) -> None:
        self.scene, self.fov = scene, fov
        self._process: Any = None
        self._conn: Any = None
        self._memory: Any = None
        self._failed = False
        self._closed = False
        self._lock = threading.RLock()  # the pipe and the memory: one image at a time

    @property
    def pid(self) -> int | None:
        """The drawing process's id (``None`` when there is none)."""
        return None if self._process is None else self._process.pid

    def start(self) -> None:
        """Start the drawing process and wait until it is ready (imports done)."""
        with self._lock:
            if self._process is None and not self._failed and not self._closed:
                self._spawn()

    def _spawn(self) -> None:
        import multiprocessing

        try:
            context = multiprocessing.get_context("spawn")
            ours, theirs = context.Pipe()
            self._process = context.Process(
                target=_drawing_process, args=(theirs, self.scene, self.fov),
                name="withme-draw", daemon=True)
            self._process.start()
            theirs.close()
            self._conn = ours
            if not ours.poll(DRAW_START_TIMEOUT) or ours.recv_bytes() != b"ready":
                raise WithmeError("the drawing process did not start")
        except Exception as exc:
            self._give_up(exc)

    def _give_up(self, exc: BaseException) -> None:
        import warnings

        from withme.errors import WithmeWarning

        warnings.warn(f"live view: drawing in this process ({type(exc).__name__}: {exc})",
                      WithmeWarning, stacklevel=3)
        self._failed = True
        self._stop()

    def _shared(self, image: Any) -> Any:
        """The shared-memory array for an image like ``image``."""
        from multiprocessing import shared_memory

        import numpy as np

        if self._memory is None or self._memory[1].shape != image.shape \
                or self._memory[1].dtype != image.dtype:
            self._release_memory()
            memory = shared_memory.SharedMemory(create=True, size=max(1, image.nbytes))
            self._memory = (memory, np.ndarray(image.shape, image.dtype, buffer=memory.buf))
        return self._memory

    def draw(self, frame: TrackFrame) -> bytes | None:
        import dataclasses

        import numpy as np

        if frame.image is None:
            return None
        with self._lock:
            self.start()
            if self._conn is not None:
                try:
                    memory, shared = self._shared(frame.image)
                    np.copyto(shared, frame.image)
                    self._conn.send((memory.name, shared.shape, shared.dtype.str,
                                     dataclasses.replace(frame, image=None)))
                    if not self._conn.poll(DRAW_TIMEOUT):
                        raise WithmeError(f"no image from the drawing process in "
                                          f"{DRAW_TIMEOUT:g} s")
                    data: bytes = self._conn.recv_bytes()
                    if data.startswith(_FAILED):
                        raise WithmeError(data[len(_FAILED):].decode(errors="replace"))
                    return data or None
                except Exception as exc:  # no process (a sandbox), or it died: draw here
                    self._give_up(exc)
        # without the process (it could not start, or the run has ended)
        return draw_jpeg(frame.image, frame, self.scene, self.fov)

    def _release_memory(self) -> None:
        if self._memory is not None:
            memory, self._memory = self._memory[0], None
            try:
                memory.close()
            except BufferError:  # an array on it is still alive: unmapped when it goes
                pass
            try:
                memory.unlink()
            except FileNotFoundError:
                pass

    def close(self) -> None:
        """End the drawing process and free the shared memory (later images are drawn in
        the caller's thread)."""
        with self._lock:
            self._closed = True
            self._stop()

    def _stop(self) -> None:
        conn, process, self._conn, self._process = self._conn, self._process, None, None
        if conn is not None:
            try:
                conn.send(None)
            except (OSError, ValueError):
                pass
            conn.close()
        if process is not None:
            process.join(1.0)
            if process.is_alive():
                process.terminate()
        self._release_memory()


@dataclass
class _Person:
    name: str
    session: OnlineWithmeness
    spark: deque[tuple[float, float | None]] = field(default_factory=deque)
    json: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class AlertSettings:
    """A person's W below ``below`` for ``after`` seconds of run time: an alert (the pages'
    starting values; each page may change its own)."""

    below: float = 0.5
    after: float = 10.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.below <= 1.0:
            raise ConfigurationError(f"--alert-below: expected a W from 0 to 1, got {self.below}.")
        if not self.after >= 0.0:
            raise ConfigurationError(f"--alert-after: expected seconds >= 0, got {self.after}.")


class LiveView:
    """The sink of ``--serve`` (see the module docstring).

    ``scene``, ``config`` (the run's, for the phases and the session W) and ``fov``
    (degrees, the cone drawn); ``feed``: the run's :class:`~withme.data.phases.PhaseFeed`
    that :meth:`set_phase` pushes into, ``None`` when the phases come from a file (the
    buttons are then refused); ``out_dir``: the session folder shown (and the files the
    pages may read); ``alerts``: the pages' starting alert settings.
    """

    def __init__(
        self,
        scene: Scene,
        config: StudyConfig,
        *,
        feed: PhaseFeed | None,
        out_dir: str | Path | None = None,
        fov: float = DEFAULT_FOV,
        alerts: AlertSettings | None = None,
        phases_from: str | None = None,
    ) -> None:
        self.scene = scene
        self.config = config
        self.feed = feed
        self.phases_from = phases_from
        self.out_dir = None if out_dir is None else Path(out_dir)
        self.fov = float(fov)
        self.alerts = alerts or AlertSettings()
        self.phases: tuple[str, ...] = tuple(config.phases)
        self._lock = threading.Lock()
        self._encode_lock = threading.Lock()
        self._drawer = _Drawer(scene, self.fov)
        self._frame: TrackFrame | None = None
        self._written = 0.0  # time.time() when the latest frame came, seconds
        self._jpeg: tuple[int, float, bytes] | None = None  # (index, written, bytes)
        self._persons: dict[int, _Person] = {}
        self._phase: str | None = None
        self._phase_t = 0.0
        self._pending: list[str | None] = []
        self._wall: deque[float] = deque()
        self.frames = 0
        self.dropped = 0  # frames a page skipped, summed over the pages
        self.encoded = 0  # frames drawn and JPEG-encoded for the pages
        self.pages = 0  # image streams open now
        self.version = 0  # grows with every frame and every phase request
        self.ended = False
        self.on_close: list[Callable[[], None]] = []  # called once, after the last frame
        self.listeners: list[Callable[[], None]] = []  # called after every frame (cheap!)

    # -- the sink (the pipeline's thread) ---------------------------------------------------
    def write(self, frame: TrackFrame) -> None:
        from withme.withmeness.hard import OnlineWithmeness

        now = time.time()
        with self._lock:
            for t, phase in frame.phase_changes:
                self._phase, self._phase_t = phase, t
                for p in self._persons.values():
                    p.session.set_phase(t, phase)
                if self._pending and self._pending[0] == phase:
                    self._pending.pop(0)
            for pf in frame.persons:
                person = self._persons.get(pf.person)
                if person is None:
                    session = OnlineWithmeness(self.config.targets, self.config.phases,
                                               window=SESSION_WINDOW, dt=self.config.tick,
                                               start=0.0)
                    if self._phase is not None:
                        session.set_phase(min(self._phase_t, frame.t), self._phase)
                    person = self._persons[pf.person] = _Person(pf.name, session)
                person.name = pf.name
                try:
                    total = person.session.update(frame.t, pf.targets).w
                except WithmeError:  # a time before the grid's start: no session W yet
                    total = math.nan
                w = pf.update.w
                if not person.spark or frame.t - person.spark[-1][0] >= SPARK_STEP:
                    person.spark.append((round(frame.t, 2), _num(w)))
                    while person.spark and person.spark[0][0] < frame.t - SPARK_SPAN:
                        person.spark.popleft()
                person.json = {
                    "person": pf.person,
                    "key": person_key(pf.person),  # the key of the session's tables
                    "role": pf.role,
                    "name": pf.name,
                    "in_view": pf.in_view,
                    "focus": None if pf.targets is None else list(pf.targets),
                    "probabilities": None if pf.probabilities is None else {
                        k: round(v, 3) for k, v in pf.probabilities.items()},
                    "w": _num(w),
                    "w_expected": None if pf.expected is None else _num(pf.expected.w),
                    "w_session": _num(total),
                }
            self._frame = frame
            self._written = now
            self.frames += 1
            self.version += 1
            self._wall.append(now)
            while self._wall and self._wall[0] < now - RATE_SPAN:
                self._wall.popleft()
        for listener in self.listeners:
            listener()

    def close(self) -> None:
        with self._lock:
            self.ended = True
            self.version += 1
        for listener in self.listeners:
            listener()
        for hook in self.on_close:
            hook()
        self._drawer.close()

    # -- the pages (server threads) ---------------------------------------------------------
    def start(self) -> None:
        """Start the process that draws the pages' image (before the run: it takes a few
        seconds of imports, which a run should not share its cores with)."""
        self._drawer.start()

    def set_phase(self, phase: str | None) -> None:
        """Ask for ``phase`` (``None``: no phase) from the next frame on, as ``--phases -``
        does; a WithmeError with the reason when it is unknown or the buttons are off."""
        if self.feed is None:
            raise WithmeError(f"the phases come from {self.phases_from or 'a file'}; "
                              "live phase changes are off")
        if self.ended:
            raise WithmeError("the run has ended")
        if phase is not None and phase not in self.phases:
            known = ", ".join(self.phases) or "none"
            raise WithmeError(f"unknown phase {phase!r} (phases of the configuration: {known})")
        with self._lock:
            self._pending.append(phase)
            self.version += 1
        self.feed.push(phase)
        for listener in self.listeners:
            listener()

    def latest(self) -> tuple[int, float]:
        """(index, time.time() it came) of the latest frame; (-1, 0) before the first."""
        with self._lock:
            return (-1, 0.0) if self._frame is None else (self._frame.index, self._written)

    def jpeg(self) -> tuple[int, float, bytes] | None:
        """The latest frame with an image, drawn and JPEG-encoded: ``(index, time.time()
        it came, bytes)``; encoded once per frame (``None``: no image yet)."""
        cached = self.cached_jpeg()
        if cached is not None:
            return cached
        with self._lock:
            frame, written, cached = self._frame, self._written, self._jpeg
        if frame is None or frame.image is None:
            return cached
        with self._encode_lock:
            cached = self._jpeg
            if cached is not None and cached[0] == frame.index:
                return cached
            data = self._drawer.draw(frame)
            if data is None:
                return cached
            self._jpeg = (frame.index, written, data)
            self.encoded += 1
            return self._jpeg

    def cached_jpeg(self) -> tuple[int, float, bytes] | None:
        """:meth:`jpeg` when it need not draw (the latest frame's image is encoded, or
        the latest frame has none), else ``None``; never waits for a drawing."""
        with self._lock:
            frame, cached = self._frame, self._jpeg
        if frame is None:
            return None
        if frame.image is None or (cached is not None and cached[0] == frame.index):
            return cached
        return None

    def count_skipped(self, n: int) -> None:
        with self._lock:
            self.dropped += max(0, n)

    def state(self) -> dict[str, Any]:
        """The run's state for the pages (JSON-ready)."""
        with self._lock:
            frame = self._frame
            rate = (len(self._wall) - 1) / (self._wall[-1] - self._wall[0]) \
                if len(self._wall) > 1 and self._wall[-1] > self._wall[0] else None
            persons = []
            for pid in sorted(self._persons):
                p = self._persons[pid]
                persons.append({**p.json, "spark": list(p.spark)})
            return {
                "frame": None if frame is None else frame.index,
                "t": None if frame is None else round(frame.t, 3),
                "frames": self.frames,
                "rate": None if rate is None else round(rate, 2),
                "dropped": self.dropped,
                "pages": self.pages,
                "in_view": 0 if frame is None else len(frame.in_view),
                "out_dir": None if self.out_dir is None else str(self.out_dir),
                "phase": self._phase,
                "pending": list(self._pending),
                "phases": list(self.phases),
                "phases_live": self.feed is not None,
                "phases_from": self.phases_from,
                "alert": {"below": self.alerts.below, "after": self.alerts.after},
                "ended": self.ended,
                "persons": persons,
            }

