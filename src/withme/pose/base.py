"""The base of every head-pose backend: :class:`PoseEstimator` and :class:`Candidate`.

A backend subclasses :class:`PoseEstimator` and implements one method,
:meth:`PoseEstimator.candidates`: the faces it finds in one frame, each as a
:class:`Candidate` (box, 68 landmarks, a :class:`~withme.pose.solve.Fit` of the head model).
The base does the rest: it checks the frame, picks the camera intrinsics, drops implausible
fits, keeps at most ``max_faces``, gives face ids across frames and smooths the poses (video).
Register the class with :func:`withme.pose.register_estimator` to make it a method.

Frames are numpy ``uint8`` arrays of shape (h, w, 3) in **BGR** order (OpenCV's); a (h, w)
array is taken as grey. ``estimate(frame, t)`` with ``t=None`` treats the frame as an
independent still image; with ``t`` (seconds, increasing) it is the next frame of a video:
faces are tracked, keep their ids, and their poses are smoothed (one-euro filter).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from withme.defaults import DEFAULT_MAX_FACES
from withme.errors import ConfigurationError, WithmeError, require_module
from withme.geometry.camera import CameraIntrinsics
from withme.pose.solve import Fit
from withme.pose.tracking import Box, IdAssigner, Track
from withme.pose.types import HeadPose

FloatArray = NDArray[np.float64]


@dataclass
class StageTimes:
    """Milliseconds spent in each stage by the last ``estimate`` call."""

    detect: float = 0.0
    landmarks: float = 0.0
    pnp: float = 0.0


@dataclass
class Candidate:
    """One face found in one frame by a backend.

    ``box`` (x, y, w, h) and ``landmarks`` (68, 2, iBUG/dlib order) are in pixels of the
    frame; ``fit`` is the head model's pose (``T_camera_face``) with its residual.
    ``quality`` overrides ``fit.quality`` when given; ``mesh`` (n, 3), ``iris`` (2, 5, 2) and
    ``eyelids`` (2, 16, 2) are passed on to :class:`HeadPose` when the backend has them;
    ``extra`` is the backend's own (e.g. tracking state), never read by the base.
    """

    box: Box
    landmarks: FloatArray
    fit: Fit
    quality: float | None = None
    mesh: FloatArray | None = None
    iris: FloatArray | None = None
    eyelids: FloatArray | None = None
    extra: Any = None

    @property
    def score(self) -> float:
        """The quality reported for this face, in [0, 1]."""
        return self.fit.quality if self.quality is None else self.quality


def check_frame(frame: Any) -> NDArray[np.uint8]:
    """The frame as a uint8 (h, w[, 3|4]) array, or a WithmeError saying what it is."""
    a = np.asarray(frame)
    if a.dtype != np.uint8 or a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (3, 4)):
        raise WithmeError(
            "Expected a frame as a uint8 array of shape (h, w, 3) in BGR order, "
            f"but got dtype {a.dtype} and shape {a.shape}."
        )
    if a.shape[0] < 8 or a.shape[1] < 8:
        raise WithmeError(f"Expected a frame of at least 8x8 pixels, but got {a.shape[:2]}.")
    return a


def to_rgb(frame: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """An RGB copy of a BGR, BGRA or grey frame."""
    import cv2

    if frame.ndim == 2:
        return np.asarray(cv2.cvtColor(frame, cv2.COLOR_GRAY2RGB))
    if frame.shape[2] == 4:
        return np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGRA2RGB))
    return np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))


def to_gray(frame: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """A grey copy of a BGR or BGRA frame (a grey frame as it is)."""
    import cv2

    if frame.ndim == 2:
        return frame
    code = cv2.COLOR_BGRA2GRAY if frame.shape[2] == 4 else cv2.COLOR_BGR2GRAY
    return np.asarray(cv2.cvtColor(frame, code), dtype=np.uint8)


def box_of(points: FloatArray) -> Box:
    """The (x, y, w, h) bounding box of (n, 2+) points."""
    x0, y0 = points[:, :2].min(axis=0)
    x1, y1 = points[:, :2].max(axis=0)
    return (float(x0), float(y0), float(x1 - x0), float(y1 - y0))


class PoseEstimator:
    """Base of the estimators: camera handling, face ids, smoothing, plausibility checks.

    ``estimate(frame_bgr, t=None)`` returns the plausible head poses of a frame (at most
    ``max_faces``, best first); ``reset()`` forgets tracks (call it between videos);
    ``times`` holds the milliseconds of each stage of the last call; ``camera`` may be
    changed between calls (``None``: the default of
    :meth:`CameraIntrinsics.from_image_size` per frame size). ``more_faces`` is the number
    of plausible faces beyond ``max_faces`` dropped from the last frame; ``frame_t`` the
    ``t`` of the frame being estimated (None for a still), for :meth:`candidates`.

    Subclasses set ``name`` and implement :meth:`candidates`; a subclass that holds state
    across video frames extends :meth:`reset`.
    """

    name = ""

    def __init__(
        self,
        camera: CameraIntrinsics | None = None,
        max_faces: int = DEFAULT_MAX_FACES,
        smoothing: bool = True,
    ) -> None:
        require_module("cv2", "pose")
        if max_faces < 1:
            raise ConfigurationError(f"Expected 'max_faces' of at least 1, but got {max_faces}.")
        self.camera = camera
        self.max_faces = int(max_faces)
        self.smoothing = bool(smoothing)
        self.ids = IdAssigner()
        self.times = StageTimes()
        self.more_faces = 0
        self.frame_t: float | None = None
        self._last_t: float | None = None
        self._camera_cache: tuple[tuple[int, int, int], CameraIntrinsics] | None = None

    def reset(self) -> None:
        """Forget tracks, ids and filter states (e.g. at a scene cut or a new video)."""
        self.ids.reset()
        self._last_t = None

    def camera_for(self, frame: NDArray[np.uint8]) -> CameraIntrinsics:
        """The intrinsics used for ``frame``: the given camera scaled to the frame size, or
        the default of :meth:`CameraIntrinsics.from_image_size`."""
        h, w = frame.shape[:2]
        key = (w, h, id(self.camera))
        cached = self._camera_cache
        if cached is not None and cached[0] == key:
            return cached[1]
        cam = (
            CameraIntrinsics.from_image_size(w, h)
            if self.camera is None
            else self.camera.scaled_to(w, h)
        )
        self._camera_cache = (key, cam)
        return cam

    def candidates(
        self, frame: NDArray[np.uint8], camera: CameraIntrinsics, video: bool
    ) -> list[Candidate]:
        """The faces of one frame (BGR uint8, checked), best first; ``video`` says whether
        it follows the previous frame (tracking allowed) or stands alone. Set
        ``self.times`` here to report per-stage times."""
        raise NotImplementedError(f"{type(self).__name__} does not implement candidates()")

    def estimate(self, frame_bgr: NDArray[np.uint8], t: float | None = None) -> list[HeadPose]:
        """Head poses of the faces in ``frame_bgr`` (BGR uint8); ``t`` in seconds for video."""
        frame = check_frame(frame_bgr)
        camera = self.camera_for(frame)
        self.times = StageTimes()
        video = t is not None
        if video and self._last_t is not None and t is not None and t <= self._last_t:
            self.reset()
        self.frame_t = t
        cands = [c for c in self.candidates(frame, camera, video) if c.fit.plausible()]
        self.more_faces = max(0, len(cands) - self.max_faces)
        cands = cands[: self.max_faces]
        if not video:
            return [self._pose(i, c) for i, c in enumerate(cands)]
        assert t is not None
        self._last_t = t
        tracks = self.ids.assign([c.box for c in cands])
        return [self._smoothed(tr, c, t) for tr, c in zip(tracks, cands, strict=True)]

    @staticmethod
    def _pose(face_id: int, c: Candidate) -> HeadPose:
        tf = c.fit.transform
        return HeadPose(
            face_id, tf.rotation, tf.translation, c.box, c.landmarks, c.score, c.mesh, c.iris,
            c.eyelids,
        )

    def _smoothed(self, track: Track, c: Candidate, t: float) -> HeadPose:
        tf = c.fit.transform
        r, p = tf.rotation, tf.translation
        if self.smoothing:
            r, p = track.filter(r, p, t)
        return HeadPose(track.face_id, r, p, c.box, c.landmarks, c.score, c.mesh, c.iris,
                        c.eyelids)
