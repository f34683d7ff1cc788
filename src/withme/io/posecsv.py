"""Head-pose rows as CSV, written incrementally (each frame's rows flushed): the one writer of
the ``pose.csv`` of ``withme pose`` and of ``withme track``.

Header: ``source,frame,t,face,yaw,pitch,roll,x,y,z,quality`` (:data:`POSE_COLUMNS`), and
``withme track`` adds ``person`` (:data:`PERSON_COLUMN`), the person's key ``person_<id>``.
Angles in degrees, 3 decimals (AFLW2000-3D ``Pose_Para`` convention, see
:func:`withme.geometry.transforms.aflw_angles`); x, y, z the sellion in the camera's optical
frame in metres, 4 decimals; t in seconds, 4 decimals; quality in [0, 1], 3 decimals.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from withme.data.cells import person_key
from withme.geometry.transforms import aflw_angles
from withme.io.files import CsvLog, make_folder

if TYPE_CHECKING:
    from withme.pose.types import HeadPose

POSE_COLUMNS = ("source", "frame", "t", "face", "yaw", "pitch", "roll", "x", "y", "z", "quality")
#: The column ``withme track`` adds after :data:`POSE_COLUMNS`: whose face it is.
PERSON_COLUMN = "person"


class PoseCsvWriter(CsvLog):
    """Writes one row per face per frame; use as a context manager. With ``persons`` (the
    ``pose.csv`` of ``withme track``) every row ends with the person's key. The folder of
    ``path`` is made if needed."""

    def __init__(self, path: str | Path, persons: bool = False) -> None:
        path = Path(path)
        make_folder(path.parent, "folder of the pose table")
        self.persons = persons
        super().__init__(path, (*POSE_COLUMNS, PERSON_COLUMN) if persons else POSE_COLUMNS)

    def write(self, source: str, frame: int, t: float, poses: Sequence[HeadPose],
              persons: Sequence[int] | None = None) -> None:
        """The rows of one frame (none when no face), then a flush; ``persons`` the person id
        of each pose, given exactly when the writer has the ``person`` column."""
        if (persons is not None) != self.persons or (
                persons is not None and len(persons) != len(poses)):
            raise ValueError(f"{self.path}: expected a person for each pose exactly when the "
                             "pose table has a person column.")
        time = f"{t:.4f}"
        for k, p in enumerate(poses):
            yaw, pitch, roll = aflw_angles(p.rotation)
            x, y, z = (float(v) for v in p.translation)
            row = [source, frame, time, p.face_id, f"{yaw:.3f}", f"{pitch:.3f}", f"{roll:.3f}",
                   f"{x:.4f}", f"{y:.4f}", f"{z:.4f}", f"{p.quality:.3f}"]
            if persons is not None:
                row.append(person_key(persons[k]))
            self._writer.writerow(row)
        self.rows += len(poses)
        self.flush()
