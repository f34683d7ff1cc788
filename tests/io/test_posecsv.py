"""The one writer of pose.csv: ``withme pose``'s columns, and ``withme track``'s with the
person column."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from withme.geometry.transforms import rotation_from_aflw_angles
from withme.io.posecsv import PERSON_COLUMN, POSE_COLUMNS, PoseCsvWriter
from withme.io.posetable import read_pose_table
from withme.pose import HeadPose


def _pose(face: int, yaw: float, x: float) -> HeadPose:
    return HeadPose(face, rotation_from_aflw_angles(yaw, -5.0, 2.5), np.array([x, 0.2, 1.5]),
                    (0, 0, 1, 1), np.zeros((68, 2)), 0.75)


def test_person_column_rows_and_flush(tmp_path: Path) -> None:
    path = tmp_path / "pose.csv"
    with PoseCsvWriter(path, persons=True) as w:
        w.write("clip", 4, 0.125, [_pose(0, 20.0, -0.1), _pose(1, -30.0, 0.3)], [2, 7])
        w.write("clip", 5, 0.16, [], [])
        assert path.read_text().count("\n") == 3  # flushed frame by frame
        assert w.rows == 2
    rows = list(csv.reader(path.read_text(encoding="utf-8").splitlines()))
    assert tuple(rows[0]) == (*POSE_COLUMNS, PERSON_COLUMN)
    assert rows[1] == ["clip", "4", "0.1250", "0", "20.000", "-5.000", "2.500", "-0.1000",
                       "0.2000", "1.5000", "0.750", "person_2"]
    assert rows[2][3:5] == ["1", "-30.000"] and rows[2][-1] == "person_7"
    table = read_pose_table(path)  # the reader takes it: the person column is the id
    assert table.person.tolist() == [2, 7] and table.frame.tolist() == [4, 4]
    np.testing.assert_allclose(table.rotation[0], rotation_from_aflw_angles(20.0, -5.0, 2.5),
                               atol=1e-6)


def test_persons_given_exactly_with_the_column(tmp_path: Path) -> None:
    with PoseCsvWriter(tmp_path / "a.csv") as w:
        with pytest.raises(ValueError, match="person column"):
            w.write("clip", 0, 0.0, [_pose(0, 0.0, 0.0)], [1])
    with PoseCsvWriter(tmp_path / "b.csv", persons=True) as w:
        with pytest.raises(ValueError, match="person column"):
            w.write("clip", 0, 0.0, [_pose(0, 0.0, 0.0)])
        with pytest.raises(ValueError, match="person column"):
            w.write("clip", 0, 0.0, [_pose(0, 0.0, 0.0)], [1, 2])
