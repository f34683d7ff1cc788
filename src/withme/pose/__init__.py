"""Head pose from one RGB camera: a 6D pose per face per frame.

``create_estimator(method, camera)`` returns an estimator whose ``estimate(frame_bgr, t)``
gives a list of :class:`HeadPose`. Methods (:data:`METHODS`): ``mesh`` (default; MediaPipe
FaceMesh aligned in 3D to the head model) and ``paper`` (dlib HOG + 68 landmarks + 8-point
PnP, as in Lemaignan et al. 2016). cv2, dlib and mediapipe are imported only when an
estimator is created.
"""

from __future__ import annotations

from typing import Any

from withme.pose.types import HeadPose

#: The method names; the first is the default.
METHODS: tuple[str, ...] = ("mesh", "paper")
DEFAULT_METHOD = "mesh"


def create_estimator(method: str = DEFAULT_METHOD, camera: Any = None, **options: Any) -> Any:
    """A head-pose estimator by name (``mesh`` or ``paper``); see
    :func:`withme.pose.estimators.create_estimator`."""
    from withme.pose.estimators import create_estimator as _create

    return _create(method, camera, **options)


__all__ = ["DEFAULT_METHOD", "METHODS", "HeadPose", "create_estimator"]
