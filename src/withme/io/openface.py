"""OpenFace 2.x CSV (``FeatureExtraction`` / ``FaceLandmarkVidMulti`` output) as head poses.

The columns used (OpenFace writes ``, `` between headers; spaces are stripped):
``frame`` (1-based), ``face_id`` (the tracker's id of the face: the person id here),
``timestamp`` (seconds), ``confidence`` (0-1), ``success`` (1 = a face was tracked; rows
with 0 carry no pose and are skipped), ``pose_Tx, pose_Ty, pose_Tz`` and
``pose_Rx, pose_Ry, pose_Rz``. Conventions (from OpenFace's wiki "Output Format" and its
``RotationHelpers.h``):

* ``pose_T*``: the head's position in millimetres in the camera frame (x right, y down,
  z forward, away from the camera: withme's optical frame), read as metres / 1000. It is the
  origin of OpenFace's 3D landmark model (near the middle of the head's landmarks), not
  withme's sellion: the apex of the cone is a few centimetres from where withme's own
  estimator puts it.
* ``pose_R*``: radians, the rotation ``R = Rx(pose_Rx) Ry(pose_Ry) Rz(pose_Rz)`` (standard
  right-handed matrices, as ``Euler2RotationMatrix`` builds them) that maps the head model,
  whose axes at zero rotation are the camera's (a face looking into the camera, along -z),
  into the camera frame. So ``T_camera_face = R @ R_CAMERA_FROM_FRONTAL_FACE``: zero angles
  are a face looking straight into the camera; +pose_Ry turns the nose toward the image's
  left, +pose_Rx turns it down (image +y) ... as the matrices say.

OpenFace 2.x is recognised by ``face_id`` beside ``frame, timestamp, confidence, success``;
a file with the pose columns but without ``face_id`` is an older OpenFace (0.x/1.x), whose
rows are per frame of one face: an error, because its ids and conventions differ.
"""

from __future__ import annotations

import math

import numpy as np

from withme.data.poses import PoseTable
from withme.errors import InputFileError
from withme.geometry.transforms import R_CAMERA_FROM_FRONTAL_FACE, euler_xyz
from withme.io.files import RowTally

REQUIRED = ("frame", "face_id", "timestamp", "confidence", "success",
            "pose_Tx", "pose_Ty", "pose_Tz", "pose_Rx", "pose_Ry", "pose_Rz")


def is_openface(header: list[str]) -> bool:
    """Does the header look like OpenFace's (any version)?"""
    names = {h.strip() for h in header}
    return "pose_Rx" in names or ({"timestamp", "success"} <= names and "frame" in names)


def rotation_from_openface(rx: np.ndarray, ry: np.ndarray, rz: np.ndarray) -> np.ndarray:
    """``T_camera_face`` rotations (n, 3, 3) from OpenFace's pose_Rx/Ry/Rz (radians)."""
    return np.asarray(euler_xyz(rx, ry, rz) @ R_CAMERA_FROM_FRONTAL_FACE, dtype=np.float64)


def read_openface_rows(rows: list[list[str]], source: str) -> tuple[PoseTable, list[str]]:
    """Parse the rows of an OpenFace CSV (header first): the table of the good rows and the
    problems of the others (``file:line: ...``)."""
    header = [h.strip() for h in rows[0]]
    col = {name: k for k, name in enumerate(header)}
    if "face_id" not in col and "pose_Rx" in col:
        raise InputFileError(
            f"{source}:1: unknown OpenFace version: the header has the pose columns but no "
            "'face_id' (OpenFace 2.x writes 'frame, face_id, timestamp, confidence, "
            "success, ...'; older versions are not supported)."
        )
    missing = [c for c in REQUIRED if c not in col]
    if missing:
        raise InputFileError(
            f"{source}:1: an OpenFace 2.x CSV needs the columns {', '.join(missing)} (missing)."
        )
    idx = [col[c] for c in REQUIRED]
    width = len(header)
    tally = RowTally(source, "OpenFace pose table")
    problems: list[str] = []
    values: list[list[float]] = []
    lines: list[int] = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        if len(row) != width:
            problems.append(f"{source}:{lineno}: expected {width} fields, got {len(row)}")
            continue
        try:
            v = [float(row[k]) for k in idx]
        except ValueError:
            bad = [REQUIRED[j] for j, k in enumerate(idx) if not _is_number(row[k])]
            problems.append(f"{source}:{lineno}: not a number in {', '.join(bad)}")
            continue
        if not all(math.isfinite(x) for x in v):
            problems.append(f"{source}:{lineno}: a value is not finite")
            continue
        if v[0] != int(v[0]) or v[1] != int(v[1]) or max(abs(v[0]), abs(v[1])) > 2**53:
            problems.append(f"{source}:{lineno}: frame and face_id must be integers (at most "
                            "2**53)")
            continue
        if v[4] < 0.5:  # success = 0: no face tracked, no pose
            tally.drop(NO_FACE, lineno)
            continue
        values.append(v)
        lines.append(lineno)
    tally.keep(len(values))
    if not problems:
        tally.report()
    a = np.asarray(values, dtype=np.float64).reshape(-1, len(REQUIRED))
    return openface_table(a, np.asarray(lines, dtype=np.int64), source), problems


#: Why :func:`openface_table` leaves a row out (the one warning of the reader says so).
NO_FACE = "with success = 0 (OpenFace tracked no face: no pose)"


def report_untracked(a: np.ndarray, lines: np.ndarray, source: str) -> None:
    """The one warning (:class:`~withme.io.files.RowTally`) of the rows :data:`REQUIRED`
    ``a`` (their ``lines``) that :func:`openface_table` leaves out: ``success`` = 0."""
    tally = RowTally(source, "OpenFace pose table")
    untracked = a[:, 4] < 0.5
    for line in lines[untracked].tolist():
        tally.drop(NO_FACE, int(line))
    tally.keep(int((~untracked).sum()))
    tally.report()


def openface_table(a: np.ndarray, lines: np.ndarray, source: str) -> PoseTable:
    """Columns :data:`REQUIRED` (n, 11) -> the table of the rows with ``success`` = 1."""
    keep = a[:, 4] >= 0.5
    a, lines = a[keep], lines[keep]
    return PoseTable(
        frame=a[:, 0].astype(np.int64),
        t=a[:, 2],
        person=a[:, 1].astype(np.int64),
        rotation=rotation_from_openface(a[:, 8], a[:, 9], a[:, 10]),
        translation=a[:, 5:8] / 1000.0,
        lines=lines,
        source=source,
        kind="openface",
    )


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
