"""Head pose from one RGB camera: a 6D pose per face per frame.

``create_estimator(method, camera)`` returns an estimator whose ``estimate(frame_bgr, t)``
gives a list of :class:`HeadPose`. Methods (:data:`METHODS`): ``mesh`` (default; MediaPipe
FaceMesh aligned in 3D to the head model) and ``paper`` (dlib HOG + 68 landmarks + 8-point
PnP, as in Lemaignan et al. 2016). cv2, dlib and mediapipe are imported only when an
estimator is created.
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
