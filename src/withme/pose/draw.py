"""Drawing head poses on frames: landmarks, head axes, the field-of-attention cone."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from withme.defaults import DEFAULT_FOV
from withme.geometry.camera import CameraIntrinsics
from withme.pose.types import HeadPose

#: Aperture of the drawn field-of-attention cone, degrees: the default field's.
CONE_APERTURE_DEG = DEFAULT_FOV
CONE_LENGTH_M = 0.15
AXIS_LENGTH_M = 0.05


def _project(
    points_face: NDArray[np.float64], pose: HeadPose, camera: CameraIntrinsics
) -> NDArray[np.float64]:
    import cv2

    p_cam = points_face @ pose.rotation.T + pose.translation
    p_cam = p_cam[p_cam[:, 2] > 1e-3] if np.any(p_cam[:, 2] <= 1e-3) else p_cam
    if len(p_cam) == 0:
        return np.zeros((0, 2))
    pts, _ = cv2.projectPoints(
        p_cam.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), camera.matrix, camera.dist
    )
    return np.asarray(pts.reshape(-1, 2), dtype=np.float64)


def draw_poses(
    image: NDArray[np.uint8], poses: list[HeadPose], camera: CameraIntrinsics
) -> NDArray[np.uint8]:
    """A copy of ``image`` (BGR) with, per face: the 68 landmarks (green dots), the head axes
    (x red, y green, z blue; 5 cm), the 40-degree cone along the face's x axis (yellow, 15 cm)
    and the face id."""
    import cv2

    out = image.copy()
    for pose in poses:
        for x, y in pose.landmarks:
            cv2.circle(out, (round(x), round(y)), 1, (0, 255, 0), -1, cv2.LINE_AA)
        half = np.radians(CONE_APERTURE_DEG / 2.0)
        ring = np.array(
            [
                [
                    CONE_LENGTH_M,
                    CONE_LENGTH_M * np.tan(half) * np.cos(a),
                    CONE_LENGTH_M * np.tan(half) * np.sin(a),
                ]
                for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)
            ]
        )
        origin = np.zeros((1, 3))
        o = _project(origin, pose, camera)
        if len(o) == 0:
            continue
        o0 = tuple(int(v) for v in np.round(o[0]))
        ring2d = _project(ring, pose, camera)
        for p in ring2d[::3]:
            cv2.line(out, o0, tuple(int(v) for v in np.round(p)), (0, 220, 255), 1, cv2.LINE_AA)
        if len(ring2d) > 2:
            cv2.polylines(
                out, [np.round(ring2d).astype(np.int32)], True, (0, 220, 255), 1, cv2.LINE_AA
            )
        axes = np.eye(3) * AXIS_LENGTH_M
        for axis, color in zip(axes, ((0, 0, 255), (0, 255, 0), (255, 0, 0)), strict=True):
            p = _project(axis[None, :], pose, camera)
            if len(p):
                cv2.line(out, o0, tuple(int(v) for v in np.round(p[0])), color, 2, cv2.LINE_AA)
        bx, by = int(pose.box[0]), int(pose.box[1])
        cv2.putText(
            out,
            f"{pose.face_id}",
            (bx, max(12, by - 4)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.5,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
    return out
