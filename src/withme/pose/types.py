"""The head pose of one face in one frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from withme.geometry.transforms import Transform, aflw_angles_from_rotation, rotation_to_direction

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class HeadPose:
    """One face's pose in one frame.

    ``rotation`` and ``translation`` form ``T_camera_face``: they map points of the face frame
    (origin at the sellion; x forward out of the face, y to the face's left, z up; metres) into
    the camera's optical frame (z forward, x right, y down). ``translation`` is the sellion in
    the optical frame, metres. ``box`` is (x, y, w, h) in pixels, ``landmarks`` the 68 points of
    the iBUG/dlib scheme in pixels, ``quality`` a score in [0, 1] (1 = landmarks fit the head
    model perfectly). ``mesh`` is the backend's dense face mesh when it has one ((468, 3)
    for ``mesh``: x, y pixels, z depth in the same scale, smaller = nearer), ``iris`` the
    iris points when asked for ((2, 5, 2) pixels: the subject's right eye then left, each
    centre first then 4 points on the rim) and ``eyelids`` the iris network's eyelid
    contour with them ((2, 16, 2) pixels: 0 and 8 the corners, 1-7 the lower lid, 9-15 the
    upper lid), else None.
    """

    face_id: int
    rotation: FloatArray
    translation: FloatArray
    box: tuple[float, float, float, float]
    landmarks: FloatArray
    quality: float
    mesh: FloatArray | None = None
    iris: FloatArray | None = None
    eyelids: FloatArray | None = None

    @property
    def transform(self) -> Transform:
        """``T_camera_face`` (face frame -> camera optical frame, metres)."""
        return Transform(self.rotation, self.translation)

    @property
    def angles(self) -> tuple[float, float, float]:
        """(yaw, pitch, roll), degrees, AFLW2000-3D ``Pose_Para`` convention."""
        return aflw_angles_from_rotation(self.rotation)

    @property
    def view_angles(self) -> tuple[float, float, float]:
        """(yaw, pitch, roll), degrees, AFLW signs, relative to the line of sight from the
        camera to the sellion: zero for a face that looks at the camera wherever it is in
        the image (``angles`` are relative to the optical axis)."""
        ray = rotation_to_direction(self.translation)
        return aflw_angles_from_rotation(ray.T @ self.rotation)

    @property
    def yaw(self) -> float:
        """Degrees; + = the nose turns toward the image's left."""
        return self.angles[0]

    @property
    def pitch(self) -> float:
        """Degrees; + = the face looks up."""
        return self.angles[1]

    @property
    def roll(self) -> float:
        """Degrees; + = the top of the head tips toward the image's right."""
        return self.angles[2]
