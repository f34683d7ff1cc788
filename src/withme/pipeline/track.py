"""Running the online core over a frame source into outputs: ``withme track`` in Python.

:func:`run_tracker` is the composed entry point: a source (video file, folder of images,
camera index, or any iterable of ``(index, t, bgr_image)``) -> head pose ->
:class:`~withme.pipeline.online.OnlineCore` -> the session folder and any other
:class:`~withme.pipeline.outputs.FrameSink`. :func:`run_frames` is the loop itself, for callers that
build their own core and sinks (a ROS node, a batch over videos at a lower rate: pass a
decimated iterable as ``frames``). :func:`paced` plays frames at their own rate
(``--realtime``).
"""

from __future__ import annotations

import math
import signal
import threading
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np
from numpy.typing import NDArray

from withme.data.config import StudyConfig
from withme.data.phases import PhaseFeed
from withme.defaults import DEFAULT_FOV, DEFAULT_MAX_PEOPLE, DESCRIBE_BUDGET
from withme.errors import ConfigurationError, InputFileError, WithmeError, WithmeWarning
from withme.geometry.scene import Scene
from withme.io.configfile import check_config
from withme.pipeline.online import OnlineCore, TrackFrame
from withme.pipeline.outputs import FrameSink

if TYPE_CHECKING:
    from withme.io.sessiontables import SessionTables

Image = NDArray[np.uint8]
Frames = Iterable[tuple[int, float, Image]]


@dataclass
class TrackSummary:
    """What a run did: frames, frames with a face, persons seen, the last W of each
    person (by name), wall time (s) and speed (frames / s), the files written."""

    out_dir: Path | None = None
    frames: int = 0
    with_face: int = 0
    persons: int = 0
    last_w: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0
    annotated: Path | None = None
    files: list[Path] = field(default_factory=list)

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else math.nan

    @property
    def tables(self) -> SessionTables:
        """The session folder's tables as DataFrames (:func:`withme.read_session`)."""
        from withme.io.sessiontables import read_session

        if self.out_dir is None:
            raise WithmeError("This run wrote no session folder (out_dir=None): no tables.")
        return read_session(self.out_dir)


def paced(frames: Frames, speed: float = 1.0) -> Iterator[tuple[int, float, Image]]:
    """The frames, each released no earlier than its time ``t`` (seconds from the first
    frame, divided by ``speed``) on the wall clock: a video file played at its own rate, so
    that phases sent live line up with video time. A slow consumer is not waited for."""
    start: float | None = None
    t0 = 0.0
    for index, t, image in frames:
        now = time.monotonic()
        if start is None:
            start, t0 = now, t
        wait = start + (t - t0) / speed - now
        if wait > 0:
            time.sleep(wait)
        yield index, t, image


class _WholeFrames:
    """While a frame is given to the sinks (``hold()`` ... ``release()``), Ctrl-C, SIGTERM
    and SIGHUP wait: the signal's handler (Python's KeyboardInterrupt, or the one the
    command installed) runs once the frame is in every sink, so that an interrupted run's
    outputs (session folder, bag, JSON lines, video) end on the same frame. Signals with
    the default or an ignoring disposition are left as they are; in other threads (Python
    delivers signals to the main one only) nothing changes."""

    NAMES = ("SIGINT", "SIGTERM", "SIGHUP")

    def __init__(self) -> None:
        self._previous: dict[int, Any] = {}
        self._holding = False
        self._pending: tuple[int, Any] | None = None

    def __enter__(self) -> _WholeFrames:
        if threading.current_thread() is threading.main_thread():
            for name in self.NAMES:
                signum = getattr(signal, name, None)
                if signum is None:  # SIGHUP on Windows
                    continue
                handler = signal.getsignal(signum)
                if callable(handler):
                    self._previous[signum] = handler
                    signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def _handle(self, signum: int, frame: Any) -> None:
        if self._holding:
            self._pending = self._pending or (signum, frame)
        else:
            self._previous[signum](signum, frame)

    def hold(self) -> None:
        self._holding = True

    def release(self) -> None:
        """End the hold; a signal that came during it is handled now."""
        self._holding = False
        pending, self._pending = self._pending, None
        if pending is not None:
            self._previous[pending[0]](*pending)


def run_frames(
    frames: Frames,
    core: OnlineCore,
    sinks: Sequence[FrameSink] = (),
    *,
    max_frames: int | None = None,
    on_frame: Callable[[TrackFrame], None] | None = None,
    progress: Any = None,
) -> TrackSummary:
    """Run ``core.process`` on every ``(index, t, bgr_image)`` of ``frames`` and give each
    :class:`~withme.pipeline.online.TrackFrame` to every sink (in order), then close the sinks
    (also after an error). Stops after ``max_frames`` or when a sink sets
    ``stop_requested``. ``progress``: an object with ``update(1)`` (e.g. tqdm). A Ctrl-C
    (or SIGTERM) that comes while a frame is given to the sinks stops the run once every
    sink has it (:class:`_WholeFrames`)."""
    summary = TrackSummary()
    start = time.perf_counter()
    last: TrackFrame | None = None
    whole = _WholeFrames()
    try:
        with whole:
            for index, t, image in frames:
                frame = last = core.process(image, t, index)
                whole.hold()
                try:
                    for sink in sinks:
                        sink.write(frame)
                finally:
                    whole.release()
                summary.frames += 1
                summary.with_face += bool(frame.poses)
                if on_frame is not None:
                    on_frame(frame)
                if progress is not None:
                    progress.update(1)
                if max_frames is not None and summary.frames >= max_frames:
                    break
                if any(getattr(s, "stop_requested", False) for s in sinks):
                    break
    finally:
        for sink in sinks:
            sink.close()
    summary.seconds = time.perf_counter() - start
    if last is not None:
        summary.last_w = {p.name: p.update.w for p in last.persons}
        summary.persons = len(last.persons)
    return summary


def _frames(source: Any, fps: float | None) -> tuple[Frames, str, float, int | None, bool]:
    """(frames, name, fps, count, is_file) of a source path / camera index / iterable."""
    if isinstance(source, (str, Path, int)):
        from withme.io.video import open_source

        src = open_source(source, fps)
        return src, src.name, src.fps, src.frame_count, src.kind != "camera"
    name = getattr(source, "name", "<frames>")
    count = getattr(source, "frame_count", None)
    rate = fps or getattr(source, "fps", None) or 10.0
    return source, str(name), float(rate), count, True


def make_estimator(method: str | None, camera: Any, max_people: int,
                   iris: bool = False, mesh_mirror: bool = True,
                   smoothing: bool = True) -> Any:
    """The head-pose estimator of a run (``withme.pose.create_estimator``); ``iris``: with
    the iris points (the eyes of the attention models), which only ``mesh`` has;
    ``mesh_mirror=False``: ``mesh`` without the mirror image of each face's crop (see
    :class:`~withme.pose.mesh.MeshEstimator`), which names ``mesh`` when no method is."""
    from withme.pose import create_estimator

    # what only mesh has: the iris points, and a mirror image to go without
    mesh_only = [why for wanted, why in (
        (iris, "The eyes (--eyes) need the iris points of"),
        (not mesh_mirror, "--no-mesh-mirror is an option of"),
    ) if wanted]
    if mesh_only:
        if method not in (None, "mesh"):
            raise ConfigurationError(
                f"{mesh_only[0]} the head-pose method 'mesh', not {method!r} (--method mesh)."
            )
        method = "mesh"
    options: dict[str, Any] = {"max_faces": max_people, "smoothing": smoothing}
    if iris:
        options["iris"] = True
    if not mesh_mirror:
        options["mirror"] = False
    # None: the best method that can run here (mesh, else paper with a warning)
    return create_estimator(method, camera, **options)


def read_phases(
    phases: str | Path | Sequence[tuple[float, float, str]] | PhaseFeed | None,
) -> tuple[PhaseFeed, list[tuple[float, float, str]] | None]:
    """The feed and, for phases given up front, the intervals (``start, end, phase``)."""
    from withme.io.phases import read_phases_csv

    if isinstance(phases, PhaseFeed):
        return phases, None
    if phases is None:
        return PhaseFeed(), None
    intervals = read_phases_csv(phases) if isinstance(phases, (str, Path)) else list(phases)
    return PhaseFeed.from_intervals(intervals), intervals


def estimator_name(estimator: Any) -> str:
    """The head-pose method of an estimator, for the record (its ``name``, else its class)."""
    return str(getattr(estimator, "name", type(estimator).__name__))


def run_tracker(
    source: str | Path | int | Frames,
    scene: Scene | str | Path,
    config: StudyConfig | str | Path | None = None,
    out_dir: str | Path | None = "track-out",
    *,
    phases: str | Path | Sequence[tuple[float, float, str]] | PhaseFeed | None = None,
    annotate: str | Path | None = None,
    json_lines: TextIO | None = None,
    sinks: Sequence[FrameSink] = (),
    fov: float = DEFAULT_FOV,
    use_size: bool = True,
    occlusion: bool = False,
    attention: Any = None,
    camera: Any = None,
    method: str | None = None,
    estimator: Any = None,
    max_people: int = DEFAULT_MAX_PEOPLE,
    mesh_mirror: bool = True,
    appearance: Any = "auto",
    describe_budget: int | None = DESCRIBE_BUDGET,
    cuts: Any = "auto",
    show: bool = False,
    progress: bool | None = None,
    fps: float | None = None,
    realtime: bool = False,
    max_frames: int | None = None,
    on_frame: Callable[[TrackFrame], None] | None = None,
    overlay: str = "minimal",
) -> TrackSummary:
    """Track ``source`` (a video file, a folder of images, a camera index, or an iterable
    of ``(index, t, bgr_image)``, e.g. a decimated one) in ``scene`` and write the session
    folder ``out_dir`` (``None``: no folder, only the other sinks).

    ``phases``: a ``start,end,phase`` CSV path or intervals (copied to ``phases.csv``), or a
    :class:`~withme.data.phases.PhaseFeed` (e.g. ``sys.stdin``'s,
    :func:`withme.io.phasestream.feed_from_stream`).
    ``annotate``: an MP4 of the annotated frames (H.264, the source's audio copied;
    ``overlay``: ``minimal`` or ``full``, see
    :class:`~withme.pipeline.outputs.video.AnnotatedVideo`);
    ``json_lines``: a text stream that gets
    one JSON object per frame; ``show``: a live window when a display exists; ``sinks``:
    more outputs. ``max_people``: faces followed at once; ``mesh_mirror``: see
    :func:`make_estimator`; ``appearance``: the
    re-identification model (``"auto"``: dlib's face descriptor when dlib is installed,
    ``None``: position only), computing at most ``describe_budget`` face descriptors a frame
    (``None``: no bound; see :mod:`withme.people.identity`); ``cuts``: the shot-cut detector
    (``"auto"``: :class:`withme.people.appearance.ShotCutDetector`, ``None``: none).
    ``realtime``: play the source at its own frame rate (:func:`paced`). ``attention``: the
    attention model (see :class:`~withme.pipeline.online.OnlineCore`). Returns a
    :class:`TrackSummary`.
    """
    from withme.io.scenefile import check_scene

    scene_obj = check_scene(scene)
    config_obj = None if config is None else check_config(config)
    feed, intervals = read_phases(phases)
    lock = None  # before any slow work: a second run on the same folder refuses at once
    if out_dir is not None:
        from withme.pipeline.outputs.session import lock_session_folder

        lock = lock_session_folder(out_dir)  # held by the session writer from here on
    if annotate is not None:
        from withme.io.files import check_output_file

        check_output_file(annotate, "annotated video")
    if appearance == "auto":
        from withme.people.appearance import default_appearance

        appearance = default_appearance()
    if cuts == "auto":
        from withme.people.appearance import ShotCutDetector

        cuts = ShotCutDetector()
    if estimator is None:
        estimator = make_estimator(method, camera, max_people,
                                   iris=bool(getattr(attention, "eyes", False)),
                                   mesh_mirror=mesh_mirror)
    core = OnlineCore(scene_obj, config_obj, estimator=estimator, max_people=max_people,
                      appearance=appearance, describe_budget=describe_budget, cuts=cuts,
                      fov=fov, use_size=use_size, occlusion=occlusion, phases=feed,
                      attention=attention)
    if intervals and not {p for _, _, p in intervals} & set(core.config.phases):
        warnings.warn("none of the given phases is in the configuration: W stays undefined",
                      WithmeWarning, stacklevel=2)
    frames, name, rate, count, is_file = _frames(source, fps)
    outputs: list[FrameSink] = []
    session = None
    try:
        if out_dir is not None:
            from withme.io.record import command_line, inputs_of
            from withme.pipeline.outputs.session import SessionWriter

            settings = {"fov": fov, "use_size": use_size, "occlusion": occlusion,
                        "attention": attention, "method": method or estimator_name(estimator),
                        # the mesh's mirror image (None: a method without one)
                        "mesh_mirror": getattr(getattr(estimator, "landmarker", None),
                                               "mirror", None),
                        "max_people": max_people, "fps": fps, "realtime": realtime,
                        "max_frames": max_frames, "appearance": appearance is not None,
                        "cuts": cuts is not None, "annotate": annotate}
            inputs = inputs_of(source=source if isinstance(source, (str, Path)) else None,
                               scene=scene, config=config,
                               phases=phases if isinstance(phases, (str, Path)) else None)
            session = SessionWriter(out_dir, name, intervals, lock=lock, record={
                "command": command_line(), "settings": settings, "inputs": inputs})
            outputs.append(session)
        if json_lines is not None:
            from withme.pipeline.outputs.jsonlines import JsonLinesSink

            outputs.append(JsonLinesSink(json_lines))
        if annotate is not None:
            from withme.pipeline.outputs.video import AnnotatedVideo

            audio = source if isinstance(source, (str, Path)) and is_file else None
            outputs.append(AnnotatedVideo(annotate, rate, scene_obj, fov, overlay=overlay,
                                          audio_from=audio))
        if show:
            from withme.pipeline.outputs.window import LiveWindow

            outputs.append(LiveWindow(f"withme track {name}", scene_obj, fov))
    except BaseException:
        for sink in outputs:
            sink.close()
        raise
    outputs.extend(sinks)
    bar: Any = None
    if is_file:
        from withme.progress import bar as progress_bar

        label = "frames" if name.startswith("<") else Path(name).name  # not "<frames>"
        bar = progress_bar(total=count, label=label, unit="frame", show=progress)
    try:
        source_frames = paced(frames) if realtime and is_file else frames
        summary = run_frames(source_frames, core, outputs, max_frames=max_frames,
                             on_frame=on_frame, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    if summary.frames == 0:
        raise InputFileError(f"{name}: no frame could be read.")
    summary.out_dir = None if out_dir is None else Path(out_dir)
    summary.annotated = Path(annotate) if annotate is not None else None
    summary.files = session.files if session is not None else []
    return summary
