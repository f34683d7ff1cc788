"""Head pose from one RGB camera: a 6D pose per face per frame.

``create_estimator(method, camera)`` returns an estimator whose ``estimate(frame_bgr, t)``
gives a list of :class:`HeadPose`. Methods (:data:`METHODS`): ``mesh`` (default; MediaPipe
FaceMesh aligned in 3D to the head model) and ``paper`` (dlib HOG + 68 landmarks + 8-point
PnP, as in Lemaignan et al. 2016). cv2, dlib and mediapipe are imported only when an
estimator is created.

Angles (``HeadPose.yaw/pitch/roll``) follow AFLW2000-3D's ``Pose_Para``, so that an error
against its labels is a plain difference: +yaw = the nose turns toward the image's left,
+pitch = the face looks up, +roll = the top of the head tips toward the image's right,
relative to a face looking along the optical axis, composed as 3DDFA's
``Rx(pitch) Ry(yaw) Rz(roll)`` (see :func:`withme.geometry.aflw_angles_from_rotation`).
How this was verified: (1) the signs on the shared AFLW2000 images (image00004, labelled
yaw +68: both methods give a positive yaw; image00075, pitch -31: negative pitch;
image00084, roll -20: negative roll) and by mirroring images (yaw and roll flip, pitch
stays; tested); (2) the composition order: with it the ``paper`` method reproduces the
reference implementation's published errors to 0.01 degree (pitch 6.99, yaw 3.83, roll
1.44), while the other common order (Rz Ry Rx) gives pitch 7.84.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from withme.pose.types import HeadPose

if TYPE_CHECKING:
    from withme.camera import CameraIntrinsics
    from withme.pose.estimators import PoseEstimator

#: The method names; the first is the default.
METHODS: tuple[str, ...] = ("mesh", "paper")
DEFAULT_METHOD = "mesh"


def create_estimator(
    method: str = DEFAULT_METHOD, camera: CameraIntrinsics | None = None, **options: Any
) -> PoseEstimator:
    """A head-pose estimator by name (``mesh`` or ``paper``), for frames of a camera with
    intrinsics ``camera`` (default: from each frame's size). ``options`` go to the class:
    ``max_faces`` (4), ``smoothing`` (True); for ``paper`` also ``upsample`` (0),
    ``detect_width`` (320), ``redetect_every`` (10); for ``mesh`` ``mesh_every`` (3),
    ``min_detection_confidence``, ``min_tracking_confidence``, ``min_presence_still``.
    Models load on first use, once per process (dlib) or once per estimator (MediaPipe)."""
    from withme.pose.estimators import create_estimator as _create

    return _create(method, camera, **options)


__all__ = ["DEFAULT_METHOD", "METHODS", "HeadPose", "create_estimator"]
