"""The per-person logs of ``withme track`` and ``withme attend``, written row by row.

Every row is flushed to the OS as it is written, so that a killed process loses nothing it
had written. The cells follow :mod:`withme.data.cells` (docs/formats-tables.md); rows come in
time order, one frame after the other.

* ``focus.csv``: ``t,person,targets``, one row per frame per person in view, plus a ``?``
  row per known person out of view. ``t`` in seconds (4 decimals); ``person`` the person's
  name (their role, else ``person_<id>``); ``targets`` the targets in focus separated by
  ``|``, nearest the cone's axis first (study targets, and people the configuration does
  not know by their name ``person_<id>``); ``other`` = *other* (a face, no target); ``?``
  = *unknown* (the person is out of view). A person first seen after the run began has no
  row before that (read: unknown since the run's first row). withme 0.1 wrote *other* as an
  empty cell, a back-dated ``?`` row, and a ``probabilities`` column of packed ``name=p``
  pairs; the readers take those too.
* ``probabilities.csv`` (the probabilistic attention model only): ``t,person,target,p``, one
  row per frame, person in view and candidate target (``none`` = no target), the
  probabilities of one frame and person summing to 1.
* ``withmeness.csv``: ``t,person,phase,w,w_expected``, one row per frame per person as in
  ``focus.csv``; ``phase`` ``-`` for no phase; ``w`` the person's W over the trailing window,
  empty when undefined; ``w_expected`` the expected W from the probabilistic model's
  probabilities (:mod:`withme.withmeness.expected`), empty when undefined or for the other models.
* ``pose.csv``: the columns of ``withme pose`` (:data:`withme.io.posecsv.POSE_COLUMNS`)
  plus ``person``, the person's key ``person_<id>`` (0.1 wrote the bare id).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import IO, Any

from withme.data.cells import OTHER_TEXT, UNKNOWN_TEXT, person_key, phase_cell
from withme.errors import WithmeError
from withme.io.files import ClosingWriter

FOCUS_HEADER = ("t", "person", "targets")
PROBABILITIES_HEADER = ("t", "person", "target", "p")
WITHMENESS_HEADER = ("t", "person", "phase", "w", "w_expected")
SEPARATOR = "|"


def format_targets(targets: Iterable[str] | None) -> str:
    """The ``targets`` cell for a set of names (``None`` = unknown, none = other)."""
    if targets is None:
        return UNKNOWN_TEXT
    return SEPARATOR.join(targets) or OTHER_TEXT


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
    """``focus.csv`` rows ``t,person,targets``; :meth:`flush` after each frame. The
    probabilities given to :meth:`write` go to ``probabilities.csv`` beside it (made at the
    first, :class:`ProbabilitiesWriter`)."""

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, FOCUS_HEADER)
        self.probabilities: ProbabilitiesWriter | None = None

    def write(self, t: float, person: str, targets: Iterable[str] | None,
              probabilities: Mapping[str, float] | None = None) -> None:
        self._writer.writerow((f"{t:.4f}", person, format_targets(targets)))
        self.rows += 1
        if probabilities:
            if self.probabilities is None:
                self.probabilities = ProbabilitiesWriter(self.path.with_name(PROBABILITIES_CSV))
            self.probabilities.write(t, person, probabilities)

    def flush(self) -> None:
        super().flush()
        if self.probabilities is not None:
            self.probabilities.flush()

    def close(self) -> None:
        super().close()
        if self.probabilities is not None:
            self.probabilities.close()


#: The file of the probabilistic model's probabilities, beside ``focus.csv``.
PROBABILITIES_CSV = "probabilities.csv"


class ProbabilitiesWriter(_CsvLog):
    """``probabilities.csv`` rows ``t,person,target,p`` (4 decimals), one per target."""

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, PROBABILITIES_HEADER)

    def write(self, t: float, person: str, probabilities: Mapping[str, float]) -> None:
        cell = f"{t:.4f}"
        self._writer.writerows((cell, person, name, f"{p:.4f}")
                               for name, p in probabilities.items())
        self.rows += len(probabilities)


class PersonWithmenessWriter(_CsvLog):
    """``withmeness.csv`` rows ``t,person,phase,w,w_expected`` (numbers empty when NaN,
    ``-`` for no phase)."""

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, WITHMENESS_HEADER)

    def write(self, t: float, person: str, phase: str | None, w: float,
              w_expected: float = math.nan) -> None:
        cell = "" if math.isnan(w) else f"{w:.6f}"
        cell_e = "" if math.isnan(w_expected) else f"{w_expected:.6f}"
        self._writer.writerow((f"{t:.4f}", person, phase_cell(phase), cell, cell_e))
        self.rows += 1


class PersonPoseWriter(_CsvLog):
    """``pose.csv``: the columns of ``withme pose`` plus ``person`` (``person_<id>``)."""

    def __init__(self, path: str | Path) -> None:
        from withme.io.posecsv import POSE_COLUMNS

        super().__init__(path, (*POSE_COLUMNS, "person"))

    def write(self, source: str, frame: int, t: float, pose: Any, person: int) -> None:
        yaw, pitch, roll = aflw_angles(pose.rotation)
        x, y, z = (float(v) for v in pose.translation)
        self._writer.writerow((source, frame, f"{t:.4f}", pose.face_id, f"{yaw:.3f}",
                               f"{pitch:.3f}", f"{roll:.3f}", f"{x:.4f}", f"{y:.4f}", f"{z:.4f}",
                               f"{pose.quality:.3f}", person_key(person)))
        self.rows += 1


def aflw_angles(rotation: Any) -> tuple[float, float, float]:
    """(yaw, pitch, roll) degrees of a ``T_camera_face`` rotation: the closed form of
    :func:`withme.geometry.transforms.aflw_angles_from_rotation` (``M = Rx(a) Ry(b) Rz(c)``, yaw =
    -b,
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
