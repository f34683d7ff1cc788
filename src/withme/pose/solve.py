"""Fitting the head model to image points: PnP, 3D alignment, plausibility checks.

All solvers work in millimetres internally (the model's unit) and return metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from withme.geometry.camera import CameraIntrinsics
from withme.geometry.transforms import R_CAMERA_FROM_FRONTAL_FACE, Transform
from withme.pose.headmodel import HEAD_MODEL_MM

FloatArray = NDArray[np.float64]

#: The paper's initial guess for solvePnP: the head 1 m in front of the camera, roughly facing
#: it (rotation vector (1.2, 1.2, -1.2) rad). Without it ITERATIVE may return the mirror
#: solution behind the camera.
PAPER_RVEC0 = np.array([1.2, 1.2, -1.2], dtype=np.float64)
PAPER_TVEC0_MM = np.array([0.0, 0.0, 1000.0], dtype=np.float64)

#: Plausibility limits: a head between 10 cm and 10 m from the camera, in front of it, and a
#: fit whose RMS reprojection residual stays under 25 % of the face's size in the image (the
#: square root of the area of the box around the 8 model points). A fit of the paper's model
#: to a real face typically leaves 5-10 %: the model is one generic adult head.
MIN_DISTANCE_M = 0.10
MAX_DISTANCE_M = 10.0
MAX_RELATIVE_RESIDUAL = 0.25


@dataclass(frozen=True)
class Fit:
    """A fitted pose: ``T_camera_face`` (metres) and the RMS reprojection residual relative
    to the face's size in the image (dimensionless)."""

    transform: Transform
    residual: float

    @property
    def quality(self) -> float:
        """1 for a perfect fit, 0 at the plausibility limit."""
        return float(np.clip(1.0 - self.residual / MAX_RELATIVE_RESIDUAL, 0.0, 1.0))

    def plausible(self) -> bool:
        t = self.transform.translation
        dist = float(np.linalg.norm(t))
        return bool(
            t[2] > 0
            and MIN_DISTANCE_M <= dist <= MAX_DISTANCE_M
            and self.residual <= MAX_RELATIVE_RESIDUAL
        )


def project(model_mm: FloatArray, transform: Transform, camera: CameraIntrinsics) -> FloatArray:
    """Project model points (mm, face frame) with ``T_camera_face`` (metres): pixels."""
    import cv2

    rvec, tvec = _rvec_tvec(transform)
    pts, _ = cv2.projectPoints(
        np.asarray(model_mm, dtype=np.float64).reshape(-1, 1, 3),
        rvec,
        tvec * 1000.0,
        camera.matrix,
        camera.dist,
    )
    return np.asarray(pts.reshape(-1, 2), dtype=np.float64)


def trusted_transform(rotation: FloatArray, translation: FloatArray) -> Transform:
    """A Transform from a rotation known to be proper (from cv2.Rodrigues or a product of
    rotations), without the orthonormality check of ``Transform`` (0.1 ms, per frame)."""
    tf = object.__new__(Transform)
    object.__setattr__(tf, "rotation", np.asarray(rotation, dtype=np.float64))
    object.__setattr__(tf, "translation", np.asarray(translation, dtype=np.float64).reshape(3))
    return tf


def _rvec_tvec(transform: Transform) -> tuple[FloatArray, FloatArray]:
    """OpenCV rotation vector and translation (metres), via cv2.Rodrigues (fast)."""
    import cv2

    rvec, _ = cv2.Rodrigues(transform.rotation)
    return np.asarray(rvec, dtype=np.float64).reshape(3), transform.translation


def _face_size(image_points: FloatArray) -> float:
    extent = np.ptp(np.asarray(image_points, dtype=np.float64), axis=0)
    return max(float(np.sqrt(extent[0] * extent[1])), 1.0)


def solve_pnp(
    image_points: FloatArray,
    camera: CameraIntrinsics,
    model_mm: FloatArray = HEAD_MODEL_MM,
    guess: Transform | None = None,
    refine_only: bool = False,
) -> Fit:
    """The paper's fit: ``cv2.solvePnP`` ITERATIVE from an initial guess in front of the
    camera (the paper's own, or ``guess``, e.g. the previous frame's pose). With
    ``refine_only`` and a guess, only a few Levenberg-Marquardt steps from the guess
    (``cv2.solvePnPRefineLM``; for tracking, where the guess is the previous frame's pose)."""
    import cv2

    pts = np.ascontiguousarray(image_points, dtype=np.float64).reshape(-1, 1, 2)
    obj = np.ascontiguousarray(model_mm, dtype=np.float64).reshape(-1, 1, 3)
    if guess is None:
        rvec, tvec = PAPER_RVEC0.copy(), PAPER_TVEC0_MM.copy()
    else:
        r, t = _rvec_tvec(guess)
        rvec, tvec = r.copy(), t * 1000.0
    rvec = rvec.reshape(3, 1)
    tvec = tvec.reshape(3, 1)
    if guess is None or not refine_only:
        ok, rvec_out, tvec_out = cv2.solvePnP(
            obj, pts, camera.matrix, camera.dist, rvec, tvec, True, cv2.SOLVEPNP_ITERATIVE
        )
    else:  # tracking: a few Levenberg-Marquardt steps from the previous frame's pose
        # from the previous frame LM converges in 3 steps (to 1e-5 deg from 5 deg off)
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 4, 1e-6)
        rvec_out, tvec_out = cv2.solvePnPRefineLM(
            obj, pts, camera.matrix, camera.dist, rvec, tvec, criteria
        )
        ok = bool(np.all(np.isfinite(rvec_out)) and np.all(np.isfinite(tvec_out)))
    r_out = np.asarray(rvec_out, dtype=np.float64).reshape(3)
    t_out = np.asarray(tvec_out, dtype=np.float64).reshape(3)
    rmat, _ = cv2.Rodrigues(r_out)
    if not (np.all(np.isfinite(rmat)) and np.all(np.isfinite(t_out))):
        return Fit(Transform(), np.inf)
    transform = trusted_transform(np.asarray(rmat, dtype=np.float64), t_out / 1000.0)
    residual = _residual(image_points, model_mm, transform, camera) if ok else np.inf
    return Fit(transform, residual)


def _residual(
    image_points: FloatArray, model_mm: FloatArray, transform: Transform, camera: CameraIntrinsics
) -> float:
    proj = project(model_mm, transform, camera)
    rms = float(np.sqrt(np.mean(np.sum((proj - image_points) ** 2, axis=1))))
    return rms / _face_size(image_points)


def align_similarity(
    model: FloatArray, observed: FloatArray
) -> tuple[FloatArray, float, FloatArray]:
    """Least-squares similarity (Umeyama 1991): ``observed ~ s R model + t``.

    Both are (n, 3) point sets; returns (R 3x3, s, t).
    """
    a = np.asarray(model, dtype=np.float64)
    b = np.asarray(observed, dtype=np.float64)
    am, bm = a.mean(axis=0), b.mean(axis=0)
    a0 = a - am
    b0 = b - bm
    u, sv, vt = np.linalg.svd(b0.T @ a0)
    d = 1.0 if np.linalg.det(u @ vt) >= 0 else -1.0
    r = np.asarray(u @ np.diag([1.0, 1.0, d]) @ vt, dtype=np.float64)
    s = float((sv[0] + sv[1] + d * sv[2]) / max(float(np.sum(a0 * a0)), 1e-12))
    return r, s, bm - s * (r @ am)


def align_rotation(model: FloatArray, observed: FloatArray) -> FloatArray:
    """The rotation of :func:`align_similarity`."""
    return align_similarity(model, observed)[0]


def solve_translation(
    image_points: FloatArray,
    rotation: FloatArray,
    camera: CameraIntrinsics,
    model_mm: FloatArray = HEAD_MODEL_MM,
) -> Fit:
    """Given the rotation, the translation (linear least squares on undistorted points)
    that best reprojects the model onto ``image_points`` (pixels)."""
    import cv2

    pts = cv2.undistortPoints(
        np.ascontiguousarray(image_points, dtype=np.float64).reshape(-1, 1, 2),
        camera.matrix,
        camera.dist,
    ).reshape(-1, 2)
    p = np.asarray(model_mm, dtype=np.float64) @ np.asarray(rotation).T  # (n, 3), mm
    # x_n (Z + tz) = X + tx ;  y_n (Z + tz) = Y + ty
    n = len(pts)
    a = np.zeros((2 * n, 3))
    b = np.zeros(2 * n)
    a[0::2, 0] = 1.0
    a[0::2, 2] = -pts[:, 0]
    b[0::2] = pts[:, 0] * p[:, 2] - p[:, 0]
    a[1::2, 1] = 1.0
    a[1::2, 2] = -pts[:, 1]
    b[1::2] = pts[:, 1] * p[:, 2] - p[:, 1]
    t_mm, *_ = np.linalg.lstsq(a, b, rcond=None)
    transform = Transform(rotation, np.asarray(t_mm, dtype=np.float64) / 1000.0)
    return Fit(transform, _residual(image_points, model_mm, transform, camera))


def ray_rotation(camera: CameraIntrinsics, pixel: FloatArray) -> FloatArray:
    """Rotation taking the optical axis onto the line of sight through ``pixel``.

    A face seen off-centre that looks "straight at us" in the picture looks along this line;
    weak-perspective (orthographic) rotations are relative to it.
    """
    import cv2

    xn = cv2.undistortPoints(
        np.asarray(pixel, dtype=np.float64).reshape(1, 1, 2), camera.matrix, camera.dist
    ).reshape(2)
    ray = np.array([xn[0], xn[1], 1.0])
    ray /= np.linalg.norm(ray)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, ray)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        return np.eye(3)
    angle = float(np.arctan2(s, float(z @ ray)))
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_rotvec(axis / s * angle).as_matrix(), dtype=np.float64)


__all__ = [
    "R_CAMERA_FROM_FRONTAL_FACE",
    "Fit",
    "align_rotation",
    "project",
    "ray_rotation",
    "solve_pnp",
    "solve_translation",
]
