"""One session of a batch, as a worker runs it: ``withme track`` into its folder, then the stamp.

:func:`run_session` is what a worker process (local or Dask) calls: it empties the session
folder, tracks the video exactly as ``withme track`` does (through :func:`track`, the one
place that calls the tracker), copies the manual coding next to the logs (where
``withme analyze`` looks for it), and writes the stamp last. Any error becomes a failed
:class:`SessionOutcome` with its message: a bad row never stops the others.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import socket
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from withme.defaults import DEFAULT_FOV
from withme.io.files import write_text_atomic
from withme.io.manifest import SessionSpec
from withme.io.stamps import InputRecord, write_stamp

#: The keyframe intervals of the pose methods, in frames at the video's own rate, scaled
#: to the decimated rate so that they stay the same in seconds (or shorter): attribute name
#: of the estimator -> nothing more (the estimator's own default is the reference).
RATE_SCALED = ("mesh_every", "redetect_every")


@dataclass(frozen=True)
class BatchSettings:
    """How every session of a batch is tracked (the options of ``withme track``).

    ``rate``: frames per second processed (None = every frame); ``method``: head-pose method
    (None = the default); ``fov`` in degrees; ``use_size``/``occlusion`` as in
    :class:`~withme.attention.cone.AttentionField`; ``strict``: unknown labels are errors in the
    analysis.
    """

    rate: float | None = None
    method: str | None = None
    fov: float = DEFAULT_FOV
    use_size: bool = True
    occlusion: bool = False
    strict: bool = False

    def key_items(self) -> dict[str, Any]:
        """What the session outputs depend on (hashed into each session's key)."""
        from withme._version import __version__

        return {
            "rate": self.rate,
            "method": self.method,
            "fov": self.fov,
            "use_size": self.use_size,
            "occlusion": self.occlusion,
            "withme": __version__,
        }


@dataclass(frozen=True)
class SessionTask:
    """A session to run: its row, settings, folder, progress file, key and inputs."""

    spec: SessionSpec
    settings: BatchSettings
    folder: Path
    progress: Path
    key: str
    inputs: Mapping[str, InputRecord] = field(default_factory=dict)


@dataclass(frozen=True)
class SessionOutcome:
    """What became of a session: ``error`` is None when it completed; ``kind`` is the kind
    of its error (:func:`withme.errors.error_kind`)."""

    name: str
    error: str | None = None
    frames: int = 0
    with_face: int = 0
    seconds: float = 0.0
    host: str = ""
    pid: int = 0
    kind: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def limit_threads() -> None:
    """One session per core: no extra threads inside a worker (OpenCV, BLAS)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:  # pragma: no cover - the pose extra is needed to track anyway
        pass


def estimator_for_rate(method: str | None, camera: Any, rate: float | None,
                       fps: float) -> Any:
    """The head-pose estimator of ``method``; at a decimated rate its keyframe intervals
    (counted in frames) are scaled by ``rate / fps`` so that, in seconds, they stay those of
    the video's own rate or shorter (at least 1: every processed frame)."""
    from withme.pose import DEFAULT_METHOD, create_estimator

    est = create_estimator(method or DEFAULT_METHOD, camera)
    if rate is not None and rate < fps:
        for attr in RATE_SCALED:
            frames = getattr(est, attr, None)
            if isinstance(frames, int):
                setattr(est, attr, max(1, math.floor(frames * rate / fps + 0.5)))
    return est


def track(source: Any, scene: Any, config: Any, out_dir: Path, *, phases: Path | None,
          estimator: Any, settings: BatchSettings,
          on_frame: Callable[[int, bool], None]) -> tuple[int, int]:
    """The one call of the tracker: ``withme track`` on ``source`` into ``out_dir``.
    ``on_frame(index, with_face)`` after each processed frame. Returns (frames, with a face)."""
    from withme.pipeline.track import run_tracker

    summary = run_tracker(
        source, scene, config, out_dir,
        phases=phases,
        fov=settings.fov,
        use_size=settings.use_size,
        occlusion=settings.occlusion,
        estimator=estimator,
        progress=False,
        on_frame=lambda frame: on_frame(frame.index, bool(frame.poses)),
    )
    return summary.frames, summary.with_face


class _Progress:
    """The worker's progress file: ``{"pid", "host", "frames", "done"}`` (frames of video
    covered), replaced atomically at most every 0.2 s; not synced to disk (only the live
    batch reads it, and it is removed when the batch ends)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.pid = os.getpid()
        self.host = socket.gethostname()
        self._last = 0.0
        path.parent.mkdir(parents=True, exist_ok=True)
        self.write(0)

    def write(self, frames: int, done: bool = False) -> None:
        now = time.monotonic()
        if not done and frames and now - self._last < 0.2:
            return
        self._last = now
        write_text_atomic(self.path, json.dumps({"pid": self.pid, "host": self.host,
                                                 "frames": frames, "done": done}),
                          "progress file", durable=False)


def run_session(task: SessionTask) -> SessionOutcome:
    """Track one session into ``task.folder`` (emptied first) and stamp it complete."""
    from withme.errors import WithmeError, error_kind

    limit_threads()
    start = time.perf_counter()
    progress = _Progress(task.progress)
    try:
        frames, with_face = _run(task, progress)
    except WithmeError as exc:
        return SessionOutcome(task.spec.name, str(exc), host=progress.host, pid=progress.pid,
                              kind=error_kind(exc))
    except Exception as exc:  # a row never stops the batch: record it, no traceback
        return SessionOutcome(task.spec.name, f"{type(exc).__name__}: {exc}",
                              host=progress.host, pid=progress.pid, kind=error_kind(exc))
    return SessionOutcome(task.spec.name, None, frames, with_face,
                          time.perf_counter() - start, progress.host, progress.pid)


def _run(task: SessionTask, progress: _Progress) -> tuple[int, int]:
    from withme.io.configfile import load_study
    from withme.io.video import open_source

    spec = task.spec
    if task.folder.exists():
        shutil.rmtree(task.folder)  # a session cut off midway is redone from the start
    task.folder.mkdir(parents=True)
    scene, config, camera = load_study(spec.scene, spec.preset, spec.config, spec.camera)
    # one decoder thread: a worker has its core, FFmpeg's threads only cost hand-overs
    source = open_source(spec.video, spec.fps).at_rate(task.settings.rate)
    source = source.with_decoder_threads(1)  # used by video files only
    estimator = estimator_for_rate(task.settings.method, camera, task.settings.rate, source.fps)
    covered = [0]

    def on_frame(index: int, _face: bool) -> None:
        covered[0] = index + 1
        progress.write(index + 1)

    try:
        frames, with_face = track(source, scene, config, task.folder, phases=spec.phases,
                                  estimator=estimator, settings=task.settings,
                                  on_frame=on_frame)
    finally:
        close = getattr(estimator, "close", None)
        if close is not None:
            close()  # MediaPipe's graphs: a worker runs many sessions
    if spec.coding is not None:
        shutil.copyfile(spec.coding, task.folder / spec.coding.name)
    write_stamp(task.folder, task.key, task.inputs, task.settings.key_items(), frames, with_face)
    progress.write(source.frame_count or covered[0], done=True)
    return frames, with_face
