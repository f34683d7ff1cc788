"""The per-person logs of ``withme track`` and ``withme attend``, written row by row.

Every row is flushed to the OS as it is written, so that a killed process loses nothing it
had written.

* ``focus.csv``: ``t,person,targets,probabilities``, one row per frame per person in
  view, plus a ``?`` row per known person out of view. ``t`` in seconds (4 decimals);
  ``person`` the person's name (their role, else ``person_<id>``); ``targets`` the targets
  in focus separated by ``|``, nearest the cone's axis first (study targets, and people the
  configuration does not know by their name ``person_<id>``); empty = *other* (a face, no
  target); ``?`` = *unknown* (the person is out of view); ``probabilities`` the
  probabilistic attention model's ``name=p`` pairs joined by ``|``, ``none`` for *no
  target* (:func:`withme.io.focustable.format_probabilities`; empty for the other models
  and out of view).
* ``withmeness.csv``: ``t,person,phase,w,w_expected``, one row per frame per person as in
  ``focus.csv``; ``w`` the person's W over the trailing window, empty when undefined;
  ``w_expected`` the expected W from the probabilistic model's probabilities
  (:mod:`withme.softwithmeness`), empty when undefined or for the other models.
* ``pose.csv``: the columns of ``withme pose`` (:data:`withme.io.posecsv.POSE_COLUMNS`)
  plus ``person``, the person id (an integer) of each face.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import IO, Any

from withme.errors import WithmeError
from withme.io.files import ClosingWriter

FOCUS_HEADER = ("t", "person", "targets", "probabilities")
WITHMENESS_HEADER = ("t", "person", "phase", "w", "w_expected")
UNKNOWN_TEXT = "?"
SEPARATOR = "|"


def format_targets(targets: Iterable[str] | None) -> str:
    """The ``targets`` cell for a set of names (``None`` = unknown)."""
    return UNKNOWN_TEXT if targets is None else SEPARATOR.join(targets)


class _CsvLog(ClosingWriter):
    def __init__(self, path: str | Path, header: Iterable[str]) -> None:
        self.path = Path(path)
        try:
            self._file: IO[str] = self.path.open("w", encoding="utf-8", newline="")
        except OSError as exc:
            raise WithmeError(f"{self.path}: cannot write the CSV file ({exc.strerror}).") from None
        self._writer = csv.writer(self._file, lineterminator="\n")
        self._writer.writerow(tuple(header))
        self._file.flush()
        self.rows = 0

    def write_rows(self, rows: Iterable[Iterable[str]]) -> None:
        """Many rows of cells already formatted (as the ``write`` methods format them)."""
        try:
            self._writer.writerows(rows)
            self._file.flush()
        except OSError as exc:
            raise self._failed(exc) from None

    def flush(self) -> None:
        try:
            self._file.flush()
        except OSError as exc:  # a full disk: the error names the file
            raise self._failed(exc) from None

    def _failed(self, exc: OSError) -> WithmeError:
        return WithmeError(f"{self.path}: cannot write the CSV file ({exc.strerror or exc}).")

    def close(self) -> None:
        if not self._file.closed:
            try:
                self._file.flush()
            except OSError as exc:
                raise self._failed(exc) from None
            finally:
                try:
                    self._file.close()
                except OSError:
                    pass


class PersonFocusWriter(_CsvLog):
    """``focus.csv`` rows ``t,person,targets,probabilities``; :meth:`flush` after each
    frame."""

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, FOCUS_HEADER)

    def write(self, t: float, person: str, targets: Iterable[str] | None,
              probabilities: Mapping[str, float] | None = None) -> None:
        from withme.io.focustable import format_probabilities

        self._writer.writerow((f"{t:.4f}", person, format_targets(targets),
                               format_probabilities(probabilities)))
        self.rows += 1


class PersonWithmenessWriter(_CsvLog):
    """``withmeness.csv`` rows ``t,person,phase,w,w_expected`` (empty when NaN)."""

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, WITHMENESS_HEADER)

    def write(self, t: float, person: str, phase: str | None, w: float,
              w_expected: float = math.nan) -> None:
        cell = "" if math.isnan(w) else f"{w:.6f}"
        cell_e = "" if math.isnan(w_expected) else f"{w_expected:.6f}"
        self._writer.writerow((f"{t:.4f}", person, phase or "", cell, cell_e))
        self.rows += 1


class PersonPoseWriter(_CsvLog):
    """``pose.csv``: the columns of ``withme pose`` plus ``person`` (an integer id)."""

    def __init__(self, path: str | Path) -> None:
        from withme.io.posecsv import POSE_COLUMNS

        super().__init__(path, (*POSE_COLUMNS, "person"))

    def write(self, source: str, frame: int, t: float, pose: Any, person: int) -> None:
        yaw, pitch, roll = aflw_angles(pose.rotation)
        x, y, z = (float(v) for v in pose.translation)
        self._writer.writerow((source, frame, f"{t:.4f}", pose.face_id, f"{yaw:.3f}",
                               f"{pitch:.3f}", f"{roll:.3f}", f"{x:.4f}", f"{y:.4f}", f"{z:.4f}",
                               f"{pose.quality:.3f}", person))
        self.rows += 1


def aflw_angles(rotation: Any) -> tuple[float, float, float]:
    """(yaw, pitch, roll) degrees of a ``T_camera_face`` rotation: the closed form of
    :func:`withme.geometry.aflw_angles_from_rotation` (``M = Rx(a) Ry(b) Rz(c)``, yaw = -b,
    pitch = -a, roll = -c), in plain floats (the log writes one per face per frame)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation.tolist()
    # M = P F^T R P^T (F = R_CAMERA_FROM_FRONTAL_FACE, P the viewer permutation): its rows
    # are (r01, r02, r00), -(r11, r12, r10), -(r21, r22, r20)
    m00, m01, m02 = r01, r02, r00
    m12, m22 = -r10, -r20
    del r11, r12, r21, r22
    b = math.asin(max(-1.0, min(1.0, m02)))
    a = math.atan2(-m12, m22)
    c = math.atan2(-m01, m00)
    return -math.degrees(b), -math.degrees(a), -math.degrees(c)
