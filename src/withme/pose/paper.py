"""The paper's method (gazr, Lemaignan et al. 2016): dlib HOG + 68 landmarks + 8-point PnP."""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from withme.defaults import DEFAULT_MAX_FACES
from withme.errors import ConfigurationError
from withme.geometry.camera import CameraIntrinsics
from withme.pose.base import Candidate, PoseEstimator, StageTimes, box_of, to_gray, to_rgb
from withme.pose.headmodel import model_points_from_68
from withme.pose.models import load_hog_detector, load_shape_predictor
from withme.pose.solve import solve_pnp
from withme.pose.tracking import Box, iou

FloatArray = NDArray[np.float64]


class PaperEstimator(PoseEstimator):
    """The paper's method (gazr): dlib's HOG frontal face detector, dlib's 68-point
    regression-tree landmarks, 8 of them matched to the anthropometric head model, OpenCV's
    iterative PnP from the paper's initial guess in front of the camera.

    On still images the detector runs on the full-resolution image without upsampling, as in
    the paper. On video it runs at full resolution too (or on a copy downscaled to
    ``detect_width`` pixels wide when given: faster, but HOG's 80-pixel window then misses
    faces under 80 * width / detect_width pixels), every ``redetect_every`` frames while faces
    are tracked and every ``search_every`` frames while none is; in between, each face's landmarks
    are fitted at full resolution in a box placed from its previous landmarks.
    """

    name = "paper"

    def __init__(
        self,
        camera: CameraIntrinsics | None = None,
        max_faces: int = DEFAULT_MAX_FACES,
        smoothing: bool = True,
        upsample: int = 0,
        detect_width: int | None = None,
        redetect_every: int = 10,
        search_every: int = 2,
        predictor: str | None = None,
    ) -> None:
        super().__init__(camera, max_faces, smoothing)
        self.upsample = int(upsample)
        for name, v in (("redetect_every", redetect_every), ("search_every", search_every)):
            if v < 1:
                raise ConfigurationError(f"Expected {name!r} of at least 1, but got {v}.")
        if detect_width is not None and detect_width < 80:
            raise ConfigurationError(
                f"Expected 'detect_width' of at least 80, but got {detect_width}."
            )
        self.detect_width = None if detect_width is None else int(detect_width)
        self.redetect_every = int(redetect_every)
        self.search_every = int(search_every)
        self._searched = 0
        self._detector = load_hog_detector()
        self._predictor = load_shape_predictor(predictor)
        self._frames_since_detect = 0
        # tracked faces: last landmarks, the detector box relative to them, and the box's
        # thumbnail (see _patch)
        self._tracked: list[tuple[FloatArray, tuple[float, float, float, float], FloatArray]] = []

    def reset(self) -> None:
        super().reset()
        self._searched = 0
        self._frames_since_detect = 0
        self._tracked = []

    def _detect(self, rgb: NDArray[np.uint8], video: bool) -> list[Box]:
        import cv2

        scale = 1.0
        img: NDArray[np.uint8] = rgb
        if video and self.detect_width is not None and rgb.shape[1] > self.detect_width:
            scale = self.detect_width / rgb.shape[1]
            img = np.asarray(
                cv2.resize(rgb, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
            )
        rects = self._detector(img, self.upsample)
        boxes = []
        for r in rects:
            boxes.append((r.left() / scale, r.top() / scale, r.width() / scale, r.height() / scale))
        return boxes

    def _landmarks(self, rgb: NDArray[np.uint8], box: Box) -> FloatArray:
        import dlib

        x, y, w, h = box
        rect = dlib.rectangle(round(x), round(y), round(x + w) - 1, round(y + h) - 1)
        shape = self._predictor(rgb, rect)
        return np.array([[p.x, p.y] for p in shape.parts()], dtype=np.float64)

    def candidates(
        self, frame: NDArray[np.uint8], camera: CameraIntrinsics, video: bool
    ) -> list[Candidate]:
        t0 = time.perf_counter()
        rgb = to_rgb(frame)
        boxes: list[Box]
        gray = to_gray(frame) if video else None
        if gray is not None:
            # a tracked face whose box no longer looks like it did in the previous frame
            # (a cut, the face gone) is lost; the landmark model alone would drift on
            self._tracked = [
                (lm, r, patch)
                for lm, r, patch in self._tracked
                if _ncc(patch, _patch(gray, _box_from_landmarks(lm, r))) >= MIN_PATCH_NCC
            ]
        redetect = not self._tracked or self._frames_since_detect + 1 >= self.redetect_every
        if video and not self._tracked:
            # nothing tracked: look for faces every `search_every` frames (full-resolution
            # HOG costs about 25 ms on 640x360)
            self._searched = (self._searched + 1) % self.search_every
            redetect = self._searched == 1 % self.search_every
        rel: list[tuple[float, float, float, float] | None]
        if video and not self._tracked and not redetect:
            boxes, rel = [], []
        elif not video or redetect:
            boxes = self._detect(rgb, video)
            self._frames_since_detect = 0
            rel = [None] * len(boxes)
            if video:  # keep tracked faces the detector missed this time
                for lm, r, _ in self._tracked:
                    box = _box_from_landmarks(lm, r)
                    if all(iou(box, b) < 0.3 for b in boxes):
                        boxes.append(box)
                        rel.append(r)
        else:
            boxes = [_box_from_landmarks(lm, r) for lm, r, _ in self._tracked]
            rel = [r for _, r, _ in self._tracked]
            self._frames_since_detect += 1
        t1 = time.perf_counter()
        # stills: every face (so that a crowd beyond max_faces is counted); video: max_faces
        limit = self.max_faces if video else len(boxes)
        shapes = [self._landmarks(rgb, box) for box in boxes[:limit]]
        t2 = time.perf_counter()
        out = [
            Candidate(box, lm, solve_pnp(model_points_from_68(lm), camera))
            for box, lm in zip(boxes, shapes, strict=False)
        ]
        t3 = time.perf_counter()
        if gray is not None:
            tracked = []
            for c, r_opt in zip(out, rel, strict=False):
                if c.fit.plausible() and _inside(c.landmarks, frame.shape[1], frame.shape[0]):
                    r2 = r_opt if r_opt is not None else _relative_box(c.landmarks, c.box)
                    patch = _patch(gray, _box_from_landmarks(c.landmarks, r2))
                    tracked.append((c.landmarks, r2, patch))
            self._tracked = tracked
        self.times = StageTimes((t1 - t0) * 1e3, (t2 - t1) * 1e3, (t3 - t2) * 1e3)
        return out


#: A tracked face is lost when the normalised cross-correlation between its box's grey
#: 24x24 thumbnails in consecutive frames falls below this (a scene cut, the face gone).
MIN_PATCH_NCC = 0.5


def _gray(frame: NDArray[np.uint8]) -> NDArray[np.uint8]:
    import cv2

    if frame.ndim == 2:
        return frame
    code = cv2.COLOR_BGRA2GRAY if frame.shape[2] == 4 else cv2.COLOR_BGR2GRAY
    return np.asarray(cv2.cvtColor(frame, code), dtype=np.uint8)


def _patch(gray: NDArray[np.uint8], box: Box) -> FloatArray:
    """The box's content as a 24x24 zero-mean unit-norm vector (zeros if outside)."""
    import cv2

    h, w = gray.shape[:2]
    x0, y0 = max(0, int(box[0])), max(0, int(box[1]))
    x1, y1 = min(w, int(box[0] + box[2])), min(h, int(box[1] + box[3]))
    if x1 - x0 < 4 or y1 - y0 < 4:
        return np.zeros(576)
    small = cv2.resize(gray[y0:y1, x0:x1], (24, 24), interpolation=cv2.INTER_AREA)
    v = small.astype(np.float64).reshape(-1)
    v -= v.mean()
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else np.zeros(576)


def _ncc(a: FloatArray, b: FloatArray) -> float:
    return float(a @ b)


def _inside(landmarks: FloatArray, width: int, height: int) -> bool:
    """Whether most landmarks lie in the image (a face leaving the frame is lost)."""
    x, y = landmarks[:, 0], landmarks[:, 1]
    return float(np.mean((x >= 0) & (x < width) & (y >= 0) & (y < height))) > 0.8


def _relative_box(landmarks: FloatArray, box: Box) -> tuple[float, float, float, float]:
    """The detector's box relative to the landmarks' bounding box (offsets and sizes as
    fractions of the landmarks' box), to place the next frame's box from landmarks."""
    lx, ly, lw, lh = box_of(landmarks)
    lw, lh = max(lw, 1.0), max(lh, 1.0)
    return ((box[0] - lx) / lw, (box[1] - ly) / lh, box[2] / lw, box[3] / lh)


def _box_from_landmarks(landmarks: FloatArray, rel: tuple[float, float, float, float]) -> Box:
    lx, ly, lw, lh = box_of(landmarks)
    return (lx + rel[0] * lw, ly + rel[1] * lh, rel[2] * lw, rel[3] * lh)
