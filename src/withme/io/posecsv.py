"""Head-pose rows as CSV, written incrementally (each row flushed).

Header: ``source,frame,t,face,yaw,pitch,roll,x,y,z,quality`` — angles in degrees (AFLW2000-3D
``Pose_Para`` convention, see :func:`withme.geometry.transforms.aflw_angles_from_rotation`), x, y,
z the
sellion in the camera's optical frame in metres, t in seconds, quality in [0, 1].
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import IO, TYPE_CHECKING

from withme.errors import WithmeError
from withme.io.files import ClosingWriter

if TYPE_CHECKING:
    from withme.pose.types import HeadPose

POSE_COLUMNS = ("source", "frame", "t", "face", "yaw", "pitch", "roll", "x", "y", "z", "quality")


class PoseCsvWriter(ClosingWriter):
    """Writes one row per face per frame; use as a context manager."""

    def __init__(self, path: str | Path) -> None:
        from withme.io.files import make_folder

        self.path = Path(path)
        make_folder(self.path.parent, "folder of the pose table")
        try:
            self._file: IO[str] = self.path.open("w", newline="", encoding="utf-8")
        except OSError as exc:
            raise WithmeError(f"{self.path}: cannot write the CSV file ({exc.strerror}).") from None
        self._writer = csv.writer(self._file, lineterminator="\n")
        self._writer.writerow(POSE_COLUMNS)
        self._file.flush()
        self.rows = 0

    def write(self, source: str, frame: int, t: float, poses: list[HeadPose]) -> None:
        """The rows of one frame (none when no face)."""
        for p in poses:
            yaw, pitch, roll = p.angles
            x, y, z = (float(v) for v in p.translation)
            self._writer.writerow(
                [
                    source,
                    frame,
                    f"{t:.4f}",
                    p.face_id,
                    f"{yaw:.3f}",
                    f"{pitch:.3f}",
                    f"{roll:.3f}",
                    f"{x:.4f}",
                    f"{y:.4f}",
                    f"{z:.4f}",
                    f"{p.quality:.3f}",
                ]
            )
            self.rows += 1
        try:
            self._file.flush()
        except OSError as exc:  # a full disk: the error names the file
            raise WithmeError(f"{self.path}: cannot write the CSV file ({exc.strerror}).") \
                from None

    def close(self) -> None:
        try:
            self._file.close()
        except OSError as exc:
            raise WithmeError(f"{self.path}: cannot write the CSV file ({exc.strerror}).") \
                from None
