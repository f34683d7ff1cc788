"""A table of head poses: one row per face per frame, as arrays (no file formats here).

The readers (:func:`withme.io.posetable.read_pose_table`: withme's ``pose.csv`` and
OpenFace 2.x CSVs) build it; :mod:`withme.pipeline.attend` turns it into focus and with-me-ness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class PoseTable:
    """Head poses, ``n`` rows in time order, grouped by frame.

    ``frame`` the frame number, ``t`` seconds, ``person`` the person id of the row (the
    table's own ids), ``rotation`` (n, 3, 3) and ``translation`` (n, 3) ``T_camera_face``
    (face frame: x forward, y left, z up; camera optical frame: z forward, x right, y down;
    metres), ``lines`` the line of each row in its file (for messages), ``source`` the file.
    """

    frame: IntArray
    t: FloatArray
    person: IntArray
    rotation: FloatArray
    translation: FloatArray
    lines: IntArray
    source: str = "<poses>"
    kind: str = "withme"

    def __len__(self) -> int:
        return int(self.t.size)
