"""Head pose from one RGB camera: a 6D pose per face per frame.

``create_estimator(method, camera)`` returns a :class:`PoseEstimator` whose
``estimate(frame_bgr, t)`` gives a list of :class:`HeadPose`. Methods (:func:`methods`, the
default first):

* ``mesh`` (:mod:`withme.pose.mesh`): MediaPipe's BlazeFace full-range detector and
  468-vertex face mesh (run by OpenCV's DNN module), aligned in 3D to the head model;
  optional iris points;
* ``paper`` (:mod:`withme.pose.paper`): dlib HOG + 68 landmarks + 8-point PnP, as in
  Lemaignan et al. 2016.

With no method named, the first one that can run here is used (a warning says so when it is
not ``mesh``). A new backend subclasses :class:`PoseEstimator`, implements ``candidates`` and
is registered with :func:`register_estimator`. cv2, dlib and the networks are loaded only
when an estimator is created.

Angles (``HeadPose.yaw/pitch/roll``) follow AFLW2000-3D's ``Pose_Para``, so that an error
against its labels is a plain difference: +yaw = the nose turns toward the image's left,
+pitch = the face looks up, +roll = the top of the head tips toward the image's right,
relative to a face looking along the optical axis, composed as 3DDFA's
``Rx(pitch) Ry(yaw) Rz(roll)`` (see :func:`withme.geometry.transforms.aflw_angles_from_rotation`).
How this was verified: (1) the signs on the shared AFLW2000 images (image00004, labelled
yaw +68: both methods give a positive yaw; image00075, pitch -31: negative pitch;
image00084, roll -20: negative roll) and by mirroring images (yaw and roll flip, pitch
stays; tested); (2) the composition order: with it the ``paper`` method reproduces the
reference implementation's published errors to 0.01 degree (pitch 6.99, yaw 3.83, roll
1.44), while the other common order (Rz Ry Rx) gives pitch 7.84.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from withme.pose.models import mesh_unavailable, paper_unavailable
from withme.pose.registry import (
    best_method,
    create_estimator,
    methods,
    register_estimator,
    summaries,
    unavailable_reason,
)

if TYPE_CHECKING:
    from withme.pose.types import HeadPose

register_estimator(
    "mesh",
    "withme.pose.mesh:MeshEstimator",
    "MediaPipe face mesh (BlazeFace full-range), 3D-aligned",
    mesh_unavailable,
)
register_estimator(
    "paper",
    "withme.pose.paper:PaperEstimator",
    "the paper's dlib HOG + 68 landmarks + PnP",
    paper_unavailable,
)

#: The preferred method (used when it can run here; see :func:`best_method`).
DEFAULT_METHOD = "mesh"


def __getattr__(name: str) -> Any:
    if name == "METHODS":  # the registered names, kept current
        return methods()
    if name in ("PoseEstimator", "Candidate", "StageTimes"):
        from withme.pose import base

        return getattr(base, name)
    if name == "HeadPose":  # on first use: its module imports SciPy (withme.geometry.transforms)
        from withme.pose.types import HeadPose

        return HeadPose
    raise AttributeError(f"module 'withme.pose' has no attribute {name!r}")


__all__ = [
    "DEFAULT_METHOD",
    "METHODS",
    "Candidate",
    "HeadPose",
    "PoseEstimator",
    "StageTimes",
    "best_method",
    "create_estimator",
    "methods",
    "register_estimator",
    "summaries",
    "unavailable_reason",
]
