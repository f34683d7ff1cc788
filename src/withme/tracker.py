"""The real-time pipeline, frame by frame: head pose -> focus -> online with-me-ness -> logs.

:class:`Tracker` turns one frame (or the head poses of one frame) into a
:class:`TrackFrame`: the face it follows, the targets in its field of attention, and W over
the trailing window. :class:`TrackWriters` writes a session folder incrementally (every
row is flushed to the OS, so a killed process loses nothing it had written):

* ``pose.csv``: the columns of ``withme pose`` (one row per face per frame);
* ``focus.csv``: ``t,targets`` (one row per frame; ``?`` = no face, empty = other), the log
  that ``withme analyze`` reads;
* ``withmeness.csv``: ``t,phase,w`` (one row per frame; empty ``w`` = undefined);
* ``phases.csv``: ``start,end,phase``, the phases the run was given (rewritten at every
  change), so that ``withme analyze DIR`` finds them.

:func:`run_tracker` runs it all over a frame source. Phases come from a list of intervals
(``--phases FILE``) or live from a stream of lines (``--phases -``), see :class:`PhaseFeed`.
"""

from __future__ import annotations

import bisect
import csv
import json
import math
import os
import queue
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, TextIO

import numpy as np
from numpy.typing import NDArray

from withme.attention import DEFAULT_FOV, AttentionField, Focus
from withme.config import PRESETS, StudyConfig, check_config, load_preset
from withme.errors import WithmeError, WithmeWarning, collect
from withme.io.files import ClosingWriter, make_folder
from withme.io.scenefile import check_scene
from withme.scene import Scene, SceneView
from withme.withmeness import OnlineUpdate, OnlineWithmeness

#: Samples are held this long (seconds) when put on the tick grid, online and by
#: :func:`withme.io.focuslog.read_focus_log` (its default), so both agree.
MAX_HOLD = 0.5

Image = NDArray[np.uint8]
PhaseEvent = tuple[float | None, str | None]  # (time or None = now, phase or None = no phase)


# -- configuration and scene ---------------------------------------------------------------
def default_config(scene: Scene) -> StudyConfig:
    """The preset named like the scene if there is one, else the scene's labels as targets
    (without phases: W stays undefined)."""
    if scene.name in PRESETS:
        return load_preset(scene.name)
    labels = list(dict.fromkeys(scene.labels))
    return StudyConfig(name=scene.name, targets=tuple(labels), source=f"scene {scene.source}")


def target_map(scene: Scene, config: StudyConfig) -> dict[str, tuple[str, ...]]:
    """Scene target -> the study targets it stands for, through the configuration's labels.

    A label the configuration does not know (or that means *unknown*) is an error; a label
    meaning *other* makes a target that counts as no target.
    """
    out: dict[str, tuple[str, ...]] = {}
    problems: list[str] = []
    for name in scene.targets:
        label = scene.frames[name].target_label
        meaning = config.resolve(label) if config.knows(label) else None
        if meaning is None:
            shown = f"label {label!r}" if label != name else "its name"
            problems.append(
                f"scene target {name!r}: {shown} is not a target of the configuration "
                f"(targets: {', '.join(config.targets)}); give it a 'label'"
            )
        else:
            out[name] = meaning
    if problems:
        raise collect(problems, f"Scene {scene.source} does not fit configuration {config.source}")
    return out


# -- phases -----------------------------------------------------------------------------
def parse_phase_line(line: str) -> PhaseEvent | None:
    """A phase change from one line: ``{"t": 12.3, "phase": "Story telling"}`` (``t``
    optional, ``"phase": null`` = no phase), ``phase NAME`` or ``phase`` (no phase).
    Blank lines give ``None``; anything else is a WithmeError."""
    text = line.strip()
    if not text:
        return None
    if text.startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise WithmeError(f"Invalid JSON phase change {text!r}: {exc.msg}.") from None
        if not isinstance(data, dict) or "phase" not in data:
            raise WithmeError(f"Expected a JSON object with a 'phase', but got {text!r}.")
        phase, t = data["phase"], data.get("t")
        if phase is not None and not isinstance(phase, str):
            raise WithmeError(f"Expected 'phase' to be a string or null, but got {phase!r}.")
        if t is not None and (
            isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t)
        ):
            raise WithmeError(f"Expected 't' in seconds, but got {t!r}.")
        return (None if t is None else float(t), (phase or "").strip() or None)
    head, _, rest = text.partition(" ")
    if head != "phase":
        raise WithmeError(
            f"Expected a phase change ('phase NAME' or a JSON object), but got {text!r}."
        )
    return (None, rest.strip() or None)


class PhaseFeed:
    """Phase changes in time order: from intervals, from a stream of lines, or pushed.

    :meth:`due` gives the changes to apply before the sample at time ``t``.
    """

    def __init__(self, events: Iterable[tuple[float, str | None]] = ()) -> None:
        self._timed: list[tuple[float, str | None]] = sorted(events, key=lambda e: e[0])
        self._k = 0
        self._live: queue.Queue[PhaseEvent | WithmeError] = queue.Queue()
        self.thread: threading.Thread | None = None  # the reader of from_stream

    @classmethod
    def from_intervals(cls, intervals: Sequence[tuple[float, float, str]]) -> PhaseFeed:
        """Phases ``[start, end)``: a change at each start, and an end unless another starts."""
        events: list[tuple[float, int, str | None]] = []
        for start, end, phase in intervals:
            events.append((end, 0, None))
            events.append((start, 1, phase))
        events.sort(key=lambda e: (e[0], e[1]))
        return cls((t, p) for t, _, p in events)

    @classmethod
    def from_stream(cls, stream: IO[str]) -> PhaseFeed:
        """Read phase changes (see :func:`parse_phase_line`) from ``stream`` in a thread."""
        feed = cls()

        def read() -> None:
            for line in stream:
                try:
                    event = parse_phase_line(line)
                except WithmeError as exc:
                    feed._live.put(exc)
                    continue
                if event is not None:
                    feed._live.put(event)

        feed.thread = threading.Thread(target=read, name="withme-phases", daemon=True)
        feed.thread.start()
        return feed

    def push(self, phase: str | None, t: float | None = None) -> None:
        """A phase change at ``t`` (seconds; ``None`` = from the next frame on)."""
        self._live.put((t, phase))

    def due(self, t: float) -> list[tuple[float, str | None]]:
        """Changes at or before ``t``, in time order. A live change without a time happens
        at ``t``; one with a later time waits for it."""
        now: list[tuple[float, str | None]] = []
        while True:
            try:
                item = self._live.get_nowait()
            except queue.Empty:
                break
            if isinstance(item, WithmeError):
                warnings.warn(f"ignored phase change: {item}", WithmeWarning, stacklevel=2)
                continue
            when, phase = item
            if when is None:
                now.append((t, phase))
            else:
                bisect.insort(self._timed, (when, phase), lo=self._k, key=lambda e: e[0])
        out: list[tuple[float, str | None]] = []
        while self._k < len(self._timed) and self._timed[self._k][0] <= t:
            out.append(self._timed[self._k])
            self._k += 1
        return out + now


# -- the tracker ----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class TrackFrame:
    """What the tracker found in one frame.

    ``head`` is the face followed (``None``: no face), ``focus`` the scene targets in its
    field of attention (``None`` = unknown), ``targets`` the study targets they stand for
    (``None`` = unknown, ``()`` = other), ``update`` the online W after this frame.
    """

    index: int
    t: float
    poses: list[Any]
    head: Any | None
    focus: Focus | None
    targets: tuple[str, ...] | None
    update: OnlineUpdate
    view: SceneView
    image_size: tuple[int, int] | None = None
    phase_changes: tuple[tuple[float, str | None], ...] = ()

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (the ``--json-lines`` record)."""
        u = self.update
        head = None
        if self.head is not None:
            yaw, pitch, roll = self.head.angles
            head = {
                "face": int(self.head.face_id),
                "yaw": round(yaw, 2),
                "pitch": round(pitch, 2),
                "roll": round(roll, 2),
                "position": [round(float(v), 4) for v in self.head.translation],
            }
        return {
            "frame": self.index,
            "t": round(self.t, 4),
            "faces": len(self.poses),
            "head": head,
            "focus": None if self.targets is None else list(self.targets),
            "in_cone": None if self.focus is None else list(self.focus.targets),
            "angles": None if self.focus is None else [round(a, 2) for a in self.focus.angles],
            "phase": u.phase,
            "w": None if math.isnan(u.w) else round(u.w, 6),
            "d_w": round(u.d_w, 4),
            "d_e": round(u.d_e, 4),
        }


class Tracker:
    """Head pose -> focus -> online with-me-ness, for the person in front of the camera.

    ``estimator`` is any object with ``estimate(frame_bgr, t) -> list[HeadPose]`` (default:
    ``withme.pose.create_estimator(method, camera)``). With several faces the tracker
    follows one: the same ``face_id`` as before when it is still there, else the largest.
    ``fov`` is the aperture of the cone (degrees), ``use_size`` and ``occlusion`` the options
    of :class:`~withme.attention.AttentionField`; W is over ``window`` seconds (default:
    the configuration's), on the configuration's tick, holding samples ``max_hold`` s.
    """

    def __init__(
        self,
        scene: Scene | str | Path,
        config: StudyConfig | str | Path | None = None,
        *,
        estimator: Any = None,
        method: str | None = None,
        camera: Any = None,
        fov: float = DEFAULT_FOV,
        use_size: bool = True,
        occlusion: bool = False,
        window: float | None = None,
        max_hold: float = MAX_HOLD,
        phases: PhaseFeed | None = None,
    ) -> None:
        self.scene = check_scene(scene)
        self.config = default_config(self.scene) if config is None else check_config(config)
        self.targets_of = target_map(self.scene, self.config)
        self.attention = AttentionField(fov, use_size, occlusion)
        self.online = OnlineWithmeness(
            self.config.targets,
            self.config.phases,
            window=self.config.window if window is None else window,
            dt=self.config.tick,
            max_hold=max_hold,
        )
        self.phases = phases or PhaseFeed()
        self._estimator = estimator
        self._method = method
        self._camera = camera
        self._face_id: int | None = None
        self._last_t = -math.inf
        self._unknown_phases: set[str] = set()

    @property
    def estimator(self) -> Any:
        """The head-pose estimator (created on first use)."""
        if self._estimator is None:
            from withme.pose import DEFAULT_METHOD, create_estimator

            self._estimator = create_estimator(self._method or DEFAULT_METHOD, self._camera)
        return self._estimator

    def set_phase(self, t: float | None, phase: str | None) -> None:
        """A phase change (applied before the next frame at or after ``t``)."""
        self.phases.push(phase, t)

    def _choose(self, poses: Sequence[Any]) -> Any | None:
        if not poses:
            self._face_id = None
            return None
        for p in poses:
            if p.face_id == self._face_id:
                return p
        best = max(poses, key=lambda p: float(p.box[2]) * float(p.box[3]))
        self._face_id = best.face_id
        return best

    def process(self, image: Image, t: float, index: int = 0) -> TrackFrame:
        """Run pose on one BGR frame at time ``t`` (seconds, increasing), then :meth:`step`."""
        poses = self.estimator.estimate(image, t)
        return self.step(poses, t, index, (int(image.shape[1]), int(image.shape[0])))

    def step(
        self,
        poses: Sequence[Any],
        t: float,
        index: int = 0,
        image_size: tuple[int, int] | None = None,
    ) -> TrackFrame:
        """Focus and W from the head poses of one frame (``HeadPose``-like objects)."""
        t = round(float(t), 4)  # the precision of the logs, so that analyze sees the same
        if t < self._last_t:
            raise WithmeError(
                f"Frames must come in time order, but got t={t} s after {self._last_t} s."
            )
        changes: list[tuple[float, str | None]] = []
        for when, phase in self.phases.due(t):
            if phase is not None and phase not in self.config.phases:
                if phase not in self._unknown_phases:
                    self._unknown_phases.add(phase)
                    warnings.warn(
                        f"phase {phase!r} is not in the configuration: no target is expected",
                        WithmeWarning,
                        stacklevel=2,
                    )
            # a late live change happens now, from the first tick that is not yet final:
            # log the time asked for unless that tick was final already
            asked = max(when, self._last_t)
            starts = self.online.set_phase(asked, phase)
            at = asked if starts - asked < self.online.dt - 1e-9 else round(starts, 4)
            changes.append((at, phase))
        self._last_t = t
        head = self._choose(poses)
        view = self.scene.view(t)
        focus = self.attention.focus(head, view)
        targets: tuple[str, ...] | None = None
        if focus is not None:
            targets = tuple(
                dict.fromkeys(s for name in focus.targets for s in self.targets_of[name])
            )
        update = self.online.update(t, targets)
        return TrackFrame(
            index, t, list(poses), head, focus, targets, update, view, image_size, tuple(changes)
        )


# -- writers ------------------------------------------------------------------------------
class TrackWriters(ClosingWriter):
    """The session folder of a run, written row by row (each row flushed)."""

    def __init__(self, out_dir: str | Path, source_name: str = "") -> None:
        from withme.io.focuslog import FocusLogWriter
        from withme.io.posecsv import PoseCsvWriter

        self.out = make_folder(out_dir)
        self.source_name = source_name
        self.pose = PoseCsvWriter(self.out / "pose.csv")
        self.focus = FocusLogWriter(self.out / "focus.csv")
        self._w_file: IO[str] = (self.out / "withmeness.csv").open("w", encoding="utf-8",
                                                                   newline="")
        self._w = csv.writer(self._w_file, lineterminator="\n")
        self._w.writerow(("t", "phase", "w"))
        self._w_file.flush()
        self._phases: list[tuple[float, float | None, str]] = []
        self._live_phases = True
        self._phases_written = -math.inf  # monotonic time of the last phases.csv write
        self._phases_t = -math.inf  # the frame time it was written at
        self.frames = 0

    def write(self, frame: TrackFrame) -> None:
        """All the rows of one frame."""
        self.pose.write(self.source_name, frame.index, frame.t, frame.poses)
        self.write_focus(frame)

    def write_focus(self, frame: TrackFrame) -> None:
        """The rows of one frame in focus.csv, withmeness.csv (and phases.csv)."""
        self.focus.write(frame.t, frame.targets)
        u = frame.update
        self._w.writerow((f"{frame.t:.4f}", u.phase or "", "" if math.isnan(u.w) else f"{u.w:.6f}"))
        self._w_file.flush()
        if self._live_phases:
            for when, phase in frame.phase_changes:
                self._track_phase(when, phase)
            open_phase = self._phases and self._phases[-1][1] is None
            stale = frame.t - self._phases_t >= 0.5 or time.monotonic() - self._phases_written >= 1
            if open_phase and stale:
                self._write_phases(frame.t)  # the open phase lasts until now, on disk too
        self.frames += 1

    def _track_phase(self, t: float, phase: str | None) -> None:
        current = self._phases[-1] if self._phases and self._phases[-1][1] is None else None
        if current is not None and current[2] == phase:
            return
        if current is not None:
            if t > current[0]:
                self._phases[-1] = (current[0], t, current[2])
            else:  # replaced at the same instant: drop it
                self._phases.pop()
        if phase is not None:
            self._phases.append((t, None, phase))
        self._write_phases(t)

    def _write_phases(self, t: float) -> None:
        """Rewrite phases.csv (atomically: a kill leaves the old or the new file); the open
        phase ends just after ``t``, so that it covers every frame written so far."""
        from withme.io.phases import write_phases_csv

        if not self._phases:
            return
        rows = [(s, e if e is not None else max(t, s) + 1e-3, p) for s, e, p in self._phases]
        tmp = self.out / "phases.csv.tmp"
        write_phases_csv(tmp, rows)
        os.replace(tmp, self.out / "phases.csv")
        self._phases_written, self._phases_t = time.monotonic(), t

    def write_given_phases(self, intervals: Sequence[tuple[float, float, str]]) -> None:
        """Copy the phases given up front (``--phases FILE``) as ``phases.csv``."""
        from withme.io.phases import write_phases_csv

        write_phases_csv(self.out / "phases.csv", intervals)
        self._live_phases = False

    def close(self, t: float | None = None) -> None:
        if t is not None and self._phases and self._phases[-1][1] is None:
            s, _, p = self._phases[-1]
            self._phases[-1] = (s, max(t, s + 1e-3), p)
            self._write_phases(t)
        self.pose.close()
        self.focus.close()
        if not self._w_file.closed:
            self._w_file.close()


# -- running over a source ----------------------------------------------------------------
@dataclass
class TrackSummary:
    """What a run did: frames, frames with a face, W at the end, speed (frames / s)."""

    out_dir: Path
    frames: int = 0
    with_face: int = 0
    last_w: float = math.nan
    seconds: float = 0.0
    annotated: Path | None = None
    files: list[Path] = field(default_factory=list)

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else math.nan


class _Window:
    """A live preview window, only when a display and a GUI-enabled OpenCV exist."""

    def __init__(self, title: str) -> None:
        import os

        import cv2

        self.title = title
        self.ok = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or (
            sys.platform in ("win32", "darwin")
        )
        if self.ok:
            try:
                cv2.namedWindow(title, cv2.WINDOW_NORMAL)
            except cv2.error:
                self.ok = False
        if not self.ok:
            warnings.warn("no display (or OpenCV without GUI): no live window", WithmeWarning,
                          stacklevel=3)

    def show(self, image: Image) -> bool:
        """Show a frame; False when the user pressed q or Esc."""
        import cv2

        if not self.ok:
            return True
        cv2.imshow(self.title, image)
        return (cv2.waitKey(1) & 0xFF) not in (ord("q"), 27)

    def close(self) -> None:
        if self.ok:
            import cv2

            cv2.destroyWindow(self.title)


def _frames(source: Any, fps: float | None) -> tuple[Iterable[tuple[int, float, Image]], str,
                                                      float, int | None, bool]:
    """(frames, name, fps, count, is_file) of a source path / camera index / iterable."""
    if isinstance(source, (str, Path, int)):
        from withme.io.video import open_source

        src = open_source(source, fps)
        return src, src.name, src.fps, src.frame_count, src.kind != "camera"
    name = getattr(source, "name", "<frames>")
    count = getattr(source, "frame_count", None)
    rate = fps or getattr(source, "fps", None) or 10.0
    return source, str(name), float(rate), count, True


def run_tracker(
    source: str | Path | int | Iterable[tuple[int, float, Image]],
    scene: Scene | str | Path,
    config: StudyConfig | str | Path | None = None,
    out_dir: str | Path = "track-out",
    *,
    phases: str | Path | Sequence[tuple[float, float, str]] | PhaseFeed | None = None,
    annotate: str | Path | None = None,
    json_lines: TextIO | None = None,
    fov: float = DEFAULT_FOV,
    use_size: bool = True,
    occlusion: bool = False,
    camera: Any = None,
    method: str | None = None,
    estimator: Any = None,
    show: bool = False,
    progress: bool = True,
    fps: float | None = None,
    max_frames: int | None = None,
    on_frame: Callable[[TrackFrame], None] | None = None,
) -> TrackSummary:
    """Track ``source`` (a video file, a folder of images, a camera index, or an iterable of
    ``(index, t, bgr_image)``) in ``scene`` and write the session folder ``out_dir``.

    ``phases``: a ``start,end,phase`` CSV path or intervals (copied to ``phases.csv``), or a
    :class:`PhaseFeed` (e.g. ``PhaseFeed.from_stream(sys.stdin)``). ``annotate``: an MP4 of the
    annotated frames. ``json_lines``: a text stream that gets one JSON object per frame.
    ``show``: a live window when a display exists. Returns a :class:`TrackSummary`.
    """
    from withme.io.phases import read_phases_csv

    intervals: Sequence[tuple[float, float, str]] | None = None
    if isinstance(phases, PhaseFeed):
        feed = phases
    elif phases is None:
        feed = PhaseFeed()
    else:
        intervals = read_phases_csv(phases) if isinstance(phases, (str, Path)) else list(phases)
        feed = PhaseFeed.from_intervals(intervals)
    tracker = Tracker(scene, config, estimator=estimator, method=method, camera=camera, fov=fov,
                      use_size=use_size, occlusion=occlusion, phases=feed)
    if intervals and not {p for _, _, p in intervals} & set(tracker.config.phases):
        warnings.warn("none of the given phases is in the configuration: W stays undefined",
                      WithmeWarning, stacklevel=2)
    frames, name, rate, count, is_file = _frames(source, fps)
    summary = TrackSummary(Path(out_dir))
    iterator: Iterator[tuple[int, float, Image]] = iter(frames)
    bar: Any = None
    if progress and is_file:
        from tqdm import tqdm

        bar = tqdm(total=count, desc=Path(name).name, unit="frame", file=sys.stderr,
                   leave=False)
    video: Any = None
    window: _Window | None = None
    t_last: float | None = None
    start = time.perf_counter()
    with TrackWriters(out_dir, name) as writers:
        if intervals is not None:
            writers.write_given_phases(intervals)
        try:
            for index, t, image in iterator:
                frame = tracker.process(image, t, index)
                writers.write(frame)
                t_last = frame.t
                summary.frames += 1
                summary.with_face += frame.head is not None
                summary.last_w = frame.update.w
                if json_lines is not None:
                    json_lines.write(json.dumps(frame.to_json()) + "\n")
                    json_lines.flush()
                if show and window is None:
                    window = _Window(f"withme track {name}")  # once a frame came
                if annotate is not None or window is not None:
                    from withme.draw import draw_track_frame

                    cam = _camera_of(tracker, image)
                    drawn = draw_track_frame(image, frame, tracker, cam)
                    if annotate is not None:
                        video = video or _open_video(Path(annotate), rate, drawn.shape)
                        video.write(drawn)
                    if window is not None and not window.show(drawn):
                        break
                if on_frame is not None:
                    on_frame(frame)
                if bar is not None:
                    bar.update(1)
                if max_frames is not None and summary.frames >= max_frames:
                    break
        finally:
            writers.close(t_last)
            if bar is not None:
                bar.close()
            if video is not None:
                video.release()
            if window is not None:
                window.close()
    if summary.frames == 0:
        raise WithmeError(f"{name}: no frame could be read.")
    summary.seconds = time.perf_counter() - start
    summary.annotated = Path(annotate) if annotate is not None else None
    summary.files = [writers.out / n for n in ("pose.csv", "focus.csv", "withmeness.csv")]
    if (writers.out / "phases.csv").exists():
        summary.files.append(writers.out / "phases.csv")
    return summary


def _camera_of(tracker: Tracker, image: Image) -> Any:
    est = tracker.estimator
    if hasattr(est, "camera_for"):
        return est.camera_for(image)
    from withme.camera import CameraIntrinsics

    h, w = image.shape[:2]
    cam = tracker._camera
    return cam.scaled_to(w, h) if cam is not None else CameraIntrinsics.from_image_size(w, h)


def _open_video(path: Path, fps: float, shape: tuple[int, ...]) -> Any:
    import cv2

    path.parent.mkdir(parents=True, exist_ok=True)
    h, w = shape[:2]
    fourcc = cv2.VideoWriter.fourcc(*("MJPG" if path.suffix.lower() == ".avi" else "mp4v"))
    writer = cv2.VideoWriter(str(path), fourcc, float(fps), (w, h))
    if not writer.isOpened():
        raise WithmeError(f"{path}: cannot write the annotated video.")
    return writer


# -- a built-in input -----------------------------------------------------------------------
def demo_frames(
    n: int = 60, fps: float = 10.0, size: tuple[int, int] = (640, 480)
) -> Iterator[tuple[int, float, Image]]:
    """A short synthetic video from ``skimage.data.astronaut()`` (a real photograph that
    scikit-image ships): the face drifts across the frame and tilts, so that the head pose,
    and with it the focus, changes. ``(index, t, bgr_image)``, ``t = index / fps``.
    Needs OpenCV and scikit-image."""
    from withme.errors import require_module

    require_module("cv2", "pose")
    require_module("skimage", "pose")
    import cv2
    from skimage import data

    rgb = data.astronaut()  # 512x512, a face in the upper middle
    bgr = np.ascontiguousarray(rgb[:, :, ::-1])
    w, h = size
    for i in range(n):
        phase = 2 * math.pi * i / max(n, 1)
        angle = 12.0 * math.sin(phase)
        scale = 0.95 + 0.15 * math.sin(phase / 2)
        m = cv2.getRotationMatrix2D((256.0, 180.0), angle, scale)
        m[0, 2] += (w - 512) / 2 + 90 * math.sin(phase)
        m[1, 2] += (h - 512) / 2 + 40 + 25 * math.cos(phase)
        img = cv2.warpAffine(bgr, m, (w, h), borderMode=cv2.BORDER_REFLECT)
        yield i, i / fps, np.asarray(img, dtype=np.uint8)
