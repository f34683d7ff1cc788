"""Outputs of the online core: anything that consumes :class:`~withme.pipeline.online.TrackFrame`.

An output implements :class:`FrameSink`: ``write(frame)`` for every frame, in order, and
``close()`` once at the end (also after an error). A sink that wants the run to stop (a
window whose user pressed q) sets ``stop_requested = True``. :func:`withme.pipeline.track.
run_frames` composes a frame source, the core and any sinks; the commands pick sinks:

* :class:`withme.pipeline.outputs.session.SessionWriter`: the session folder (``pose.csv``,
  ``focus.csv``, ``withmeness.csv``, ``phases.csv``; see :mod:`withme.io.tracklogs`);
* :class:`withme.pipeline.outputs.jsonlines.JsonLinesSink`: one JSON object per frame on a stream;
* :class:`withme.pipeline.outputs.video.AnnotatedVideo`: the annotated frames as a video file;
* :class:`withme.pipeline.outputs.window.LiveWindow`: a live window (when a display exists).

To add an output (a ROS publisher, a web view), write a class with these two methods and
pass it in ``sinks=[...]``; nothing in the core changes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    from withme.pipeline.online import TrackFrame


@runtime_checkable
class FrameSink(Protocol):
    """Consumes the frames of a run: ``write`` each, in time order, then ``close``."""

    def write(self, frame: TrackFrame) -> None: ...

    def close(self) -> None: ...


__all__ = ["FrameSink"]
