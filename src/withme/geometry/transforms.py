"""Rigid transforms and the frame conventions of withme, in one place.

Conventions (ROS REP-103 / REP-155):

* A face frame ``face_<id>`` has its origin at the sellion (the deepest point of the nose
  bridge), **x forward** out of the face, **y to the face's left**, **z up**.
* A camera's optical frame has **z forward**, **x right**, **y down** (OpenCV's frame).
* A world or robot frame is x forward, y left, z up.

A :class:`Transform` ``T_a_b`` maps coordinates expressed in frame ``b`` into frame ``a``:
``p_a = T_a_b.apply(p_b)``; ``T_a_c = T_a_b @ T_b_c``. Lengths are in metres unless said.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from withme.errors import WithmeError

FloatArray = NDArray[np.float64]

#: Rotation taking vectors from a REP-103 body frame (x fwd, y left, z up) into the camera
#: optical frame (x right, y down, z fwd): body x -> optical z, body y -> optical -x,
#: body z -> optical -y. Its columns are the body axes expressed in the optical frame.
R_OPTICAL_FROM_BODY: FloatArray = np.array(
    [[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]], dtype=np.float64
)


_EYE3 = np.eye(3)
#: ``np.allclose(r @ r.T, I, atol=1e-6)``'s tolerance, element by element (rtol 1e-5)
_ORTHO_TOL = 1e-6 + 1e-5 * _EYE3


def _as_rotation_matrix(rotation: ArrayLike) -> FloatArray:
    r = np.asarray(rotation, dtype=np.float64)
    if r.shape != (3, 3):
        raise WithmeError(f"Expected a 3x3 rotation matrix, but got shape {r.shape}.")
    # the test of np.allclose(r @ r.T, I, atol=1e-6) and det(r) >= 0, written out (it runs
    # for every pose of every frame; a NaN fails it as it fails allclose). Orthonormal, the
    # determinant is +-1, so the cofactor expansion has its sign
    orthonormal = bool((np.abs(r @ r.T - _EYE3) <= _ORTHO_TOL).all())
    (a, b, c), (d, e, f), (g, h, i) = r.tolist()
    if not orthonormal or a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) < 0:
        raise WithmeError("Expected a proper rotation matrix (orthonormal, det = +1).")
    return r


@dataclass(frozen=True)
class Transform:
    """A rigid transform: ``p_parent = rotation @ p_child + translation`` (metres)."""

    rotation: FloatArray = field(default_factory=lambda: np.eye(3))
    translation: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotation", _as_rotation_matrix(self.rotation))
        t = np.asarray(self.translation, dtype=np.float64).reshape(-1)
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise WithmeError(f"Expected a finite 3-vector translation, but got {t!r}.")
        object.__setattr__(self, "translation", t)

    @classmethod
    def identity(cls) -> Transform:
        return cls()

    @classmethod
    def from_rvec_tvec(cls, rvec: ArrayLike, tvec: ArrayLike) -> Transform:
        """From an OpenCV rotation vector (axis * angle, radians) and translation."""
        r = Rotation.from_rotvec(np.asarray(rvec, dtype=np.float64).reshape(3)).as_matrix()
        return cls(r, np.asarray(tvec, dtype=np.float64).reshape(3))

    @classmethod
    def from_quaternion(cls, xyzw: ArrayLike, translation: ArrayLike = (0, 0, 0)) -> Transform:
        """From a unit quaternion in ROS order (x, y, z, w)."""
        q = np.asarray(xyzw, dtype=np.float64).reshape(-1)
        if q.shape != (4,) or not np.isfinite(q).all() or np.linalg.norm(q) < 1e-9:
            raise WithmeError(f"Expected a non-zero quaternion (x, y, z, w), but got {q!r}.")
        rotation = Rotation.from_quat(q / np.linalg.norm(q)).as_matrix()
        return cls(rotation, np.asarray(translation, dtype=np.float64))

    @classmethod
    def from_rpy(
        cls, roll: float, pitch: float, yaw: float, translation: ArrayLike = (0, 0, 0)
    ) -> Transform:
        """From fixed-axis roll (x), pitch (y), yaw (z) in radians, as in ROS/URDF."""
        r = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()
        return cls(r, np.asarray(translation, dtype=np.float64))

    @property
    def matrix(self) -> FloatArray:
        """The 4x4 homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3] = self.rotation
        m[:3, 3] = self.translation
        return m

    def rvec_tvec(self) -> tuple[FloatArray, FloatArray]:
        """As an OpenCV rotation vector and translation."""
        return Rotation.from_matrix(self.rotation).as_rotvec(), self.translation.copy()

    def quaternion(self) -> FloatArray:
        """Rotation as a unit quaternion in ROS order (x, y, z, w)."""
        return np.asarray(Rotation.from_matrix(self.rotation).as_quat(), dtype=np.float64)

    def inverse(self) -> Transform:
        rt = self.rotation.T
        return Transform(rt, -rt @ self.translation)

    def __matmul__(self, other: Transform) -> Transform:
        return Transform(
            self.rotation @ other.rotation, self.rotation @ other.translation + self.translation
        )

    def apply(self, points: ArrayLike) -> FloatArray:
        """Map points (shape (3,) or (n, 3)) from the child frame into the parent frame."""
        p = np.asarray(points, dtype=np.float64)
        return np.asarray(p @ self.rotation.T + self.translation, dtype=np.float64)

    def apply_vector(self, vectors: ArrayLike) -> FloatArray:
        """Rotate directions (no translation) from the child frame into the parent frame."""
        return np.asarray(np.asarray(vectors, dtype=np.float64) @ self.rotation.T)


#: ``T_optical_body``: a body-convention frame at the same origin as an optical frame.
OPTICAL_FROM_BODY = Transform(R_OPTICAL_FROM_BODY)


# --- Head-pose angles in the AFLW2000-3D ``Pose_Para`` convention -------------------------
#
# The one home of withme's head-pose angle convention: the readers and writers of pose
# tables (``pose.csv``, OpenFace CSVs) and the estimators all use the names below.
#
# AFLW2000-3D labels a head with (pitch, yaw, roll) of its 3DMM fit. Their signs, checked on
# the images themselves: +yaw = the nose turns toward the image's left, +pitch = the face looks
# up, +roll = the top of the head tips toward the image's right. We compute them from the
# rotation of the face relative to a face that looks straight into the camera, expressed in a
# viewer frame C (x = image right, y = image up, z = toward the camera; the 3DMM's own frame),
# decomposed as ``M = Rx(alpha) @ Ry(beta) @ Rz(gamma)`` (the order of 3DDFA's
# ``angle2matrix``, which produced the labels); then pitch = -alpha, yaw = -beta,
# roll = -gamma (a positive alpha about image-right turns the nose down, a positive beta about
# image-up turns it toward the image's right, a positive gamma about the viewing axis tips the
# top of the head toward the image's left: hence the minus signs). The angles are relative
# to a face looking into the camera along the optical axis (not along the line of sight to
# the face). Angles are in degrees in the public functions, radians in :func:`euler_xyz`.

#: ``T_camera_face`` rotation of a face looking straight into the camera (zero pose): face x
#: (forward) -> optical -z, face y (the face's left, the image's right) -> optical +x, face z
#: (up) -> optical -y.
R_CAMERA_FROM_FRONTAL_FACE: FloatArray = np.array(
    [[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]], dtype=np.float64
)

#: Permutation from the face frame (x fwd, y left, z up) of the frontal face to the viewer
#: frame C of the AFLW angles (x = image right, y = image up, z = toward the camera):
#: C.x = face y, C.y = face z, C.z = face x.
P_VIEWER_FROM_FACE: FloatArray = np.array(
    [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], dtype=np.float64
)


def euler_xyz(a: ArrayLike, b: ArrayLike, c: ArrayLike) -> FloatArray:
    """``Rx(a) @ Ry(b) @ Rz(c)`` for arrays of n angles (radians, right-handed), (n, 3, 3):
    scipy's intrinsic ``"XYZ"`` Euler angles, without its per-call overhead (the readers of
    pose tables build one per row)."""
    a, b, c = (np.asarray(v, dtype=np.float64) for v in (a, b, c))
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    r = np.empty((np.size(a), 3, 3))
    r[:, 0, 0] = cb * cc
    r[:, 0, 1] = -cb * sc
    r[:, 0, 2] = sb
    r[:, 1, 0] = ca * sc + sa * sb * cc
    r[:, 1, 1] = ca * cc - sa * sb * sc
    r[:, 1, 2] = -sa * cb
    r[:, 2, 0] = sa * sc - ca * sb * cc
    r[:, 2, 1] = sa * cc + ca * sb * sc
    r[:, 2, 2] = ca * cb
    return r


def aflw_angles_from_rotation(rotation: ArrayLike) -> tuple[float, float, float]:
    """(yaw, pitch, roll) in degrees, AFLW2000-3D ``Pose_Para`` signs, of a ``T_camera_face``.

    ``rotation`` maps face-frame vectors (x forward, y left, z up) into the camera optical
    frame; it is checked to be a proper rotation. The angles are those of the head relative
    to a face looking into the camera along the optical axis (not relative to the line of
    sight to the face). :func:`aflw_angles` is the same, unchecked and faster.
    """
    r = _as_rotation_matrix(rotation)
    m_face = R_CAMERA_FROM_FRONTAL_FACE.T @ r  # head rotation, in the frontal face's frame
    m = P_VIEWER_FROM_FACE @ m_face @ P_VIEWER_FROM_FACE.T
    alpha, beta, gamma = Rotation.from_matrix(m).as_euler("XYZ", degrees=True)
    return float(-beta), float(-alpha), float(-gamma)


def aflw_angles(rotation: ArrayLike) -> tuple[float, float, float]:
    """(yaw, pitch, roll) in degrees, AFLW2000-3D signs, of a ``T_camera_face`` rotation: the
    closed form of :func:`aflw_angles_from_rotation` (``M = Rx(a) Ry(b) Rz(c)``, yaw = -b,
    pitch = -a, roll = -c), unchecked, in plain floats (the pose logs write one per face per
    frame). Away from yaw = +-90 degrees both agree to rounding."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(rotation).tolist()
    # M = P F^T R P^T (F = R_CAMERA_FROM_FRONTAL_FACE, P = P_VIEWER_FROM_FACE): its rows
    # are (r01, r02, r00), -(r11, r12, r10), -(r21, r22, r20)
    m00, m01, m02 = r01, r02, r00
    m12, m22 = -r10, -r20
    del r11, r12, r21, r22
    b = math.asin(max(-1.0, min(1.0, m02)))
    a = math.atan2(-m12, m22)
    c = math.atan2(-m01, m00)
    return -math.degrees(b), -math.degrees(a), -math.degrees(c)


def rotation_from_aflw_angles(yaw: float, pitch: float, roll: float) -> FloatArray:
    """The ``T_camera_face`` rotation of (yaw, pitch, roll) degrees in AFLW2000-3D signs.

    Inverse of :func:`aflw_angles_from_rotation` (for ``|yaw| < 90`` degrees).
    """
    m = Rotation.from_euler("XYZ", [-pitch, -yaw, -roll], degrees=True).as_matrix()
    m_face = P_VIEWER_FROM_FACE.T @ m @ P_VIEWER_FROM_FACE
    return np.asarray(R_CAMERA_FROM_FRONTAL_FACE @ m_face, dtype=np.float64)


def rotations_from_aflw_angles(yaw: ArrayLike, pitch: ArrayLike, roll: ArrayLike) -> FloatArray:
    """``T_camera_face`` rotations (n, 3, 3) of n AFLW2000-3D (yaw, pitch, roll) in degrees:
    :func:`rotation_from_aflw_angles` for many rows at once (the same
    ``Rx(-pitch) Ry(-yaw) Rz(-roll)`` in the viewer frame, in numpy)."""
    m = euler_xyz(np.radians(-np.asarray(pitch)), np.radians(-np.asarray(yaw)),
                  np.radians(-np.asarray(roll)))
    m_face = P_VIEWER_FROM_FACE.T @ m @ P_VIEWER_FROM_FACE
    return np.asarray(R_CAMERA_FROM_FRONTAL_FACE @ m_face, dtype=np.float64)


def rotation_to_direction(direction: ArrayLike) -> FloatArray:
    """The smallest rotation taking the optical axis (0, 0, 1) onto ``direction``."""
    d = np.asarray(direction, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(d))
    if not np.isfinite(n) or n < 1e-12:
        raise WithmeError(f"Expected a non-zero direction, but got {d!r}.")
    d = d / n
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, d)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        return np.eye(3) if d[2] > 0 else np.diag([1.0, -1.0, -1.0])
    angle = float(np.arctan2(s, float(z @ d)))
    return np.asarray(Rotation.from_rotvec(axis / s * angle).as_matrix(), dtype=np.float64)
