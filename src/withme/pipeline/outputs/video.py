"""The annotated frames of a run as a video file (``withme track --annotate OUT.mp4``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from withme.geometry.scene import Scene
    from withme.pipeline.online import TrackFrame


class AnnotatedVideo:
    """A :class:`~withme.pipeline.outputs.FrameSink` drawing each frame
    (:func:`withme.pipeline.draw.draw_track_frame`) into a video at ``fps`` frames per second,
    written
    so that a killed run leaves it playable up to its last half second
    (:class:`withme.io.video.VideoWriter`: fragmented MP4 / MOV, MKV, or MJPEG AVI). Frames
    without an image are skipped.
    ``fov`` (degrees) is the cone drawn; ``overlay``: ``minimal`` (heads, cones, labels,
    panel, legend) or ``full`` (also the face mesh and the head axes); ``audio_from``: the
    source video, whose audio is copied. The path is checked when the sink is made."""

    def __init__(self, path: str | Path, fps: float, scene: Scene, fov: float,
                 overlay: str = "minimal", audio_from: str | Path | None = None) -> None:
        from withme.io.video import VideoWriter

        self.path = Path(path)
        self.fps = float(fps)
        self.scene = scene
        self.fov = float(fov)
        self.overlay = overlay
        self._writer = VideoWriter(self.path, self.fps, audio_from=audio_from)
        self.frames = 0

    def write(self, frame: TrackFrame) -> None:
        if frame.image is None:
            return
        from withme.pipeline.draw import draw_track_frame

        drawn = draw_track_frame(frame.image, frame, self.scene, frame.camera, self.fov,
                                 self.overlay)
        if self.frames == 0:
            from withme.io.files import make_folder

            make_folder(self.path.parent, "folder of the annotated video")
        self._writer.write(drawn)
        self.frames += 1

    def close(self) -> None:
        self._writer.close()
