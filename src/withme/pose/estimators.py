"""Head-pose estimators: the paper's (dlib HOG + 68 landmarks + 8-point PnP) and FaceMesh.

Frames are numpy ``uint8`` arrays of shape (h, w, 3) in **BGR** order (OpenCV's); a (h, w)
array is taken as grey. ``estimate(frame, t)`` with ``t=None`` treats the frame as an
independent still image; with ``t`` (seconds, increasing) it is the next frame of a video:
faces are tracked, keep their ids, and their poses are smoothed (one-euro filter).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from withme.camera import CameraIntrinsics
from withme.errors import WithmeError, require_module
from withme.geometry import Transform
from withme.pose.headmodel import (
    HEAD_MODEL_MM,
    MESH_TO_68,
    model_points_from_68,
    model_points_from_mesh,
)
from withme.pose.models import (
    load_hog_detector,
    load_shape_predictor,
    quiet_native_logs,
    require_mediapipe,
)
from withme.pose.solve import (
    Fit,
    align_similarity,
    project,
    ray_rotation,
    solve_pnp,
    solve_translation,
    trusted_transform,
)
from withme.pose.tracking import Box, IdAssigner, Track, iou
from withme.pose.types import HeadPose

FloatArray = NDArray[np.float64]


def _check_frame(frame: Any) -> NDArray[np.uint8]:
    a = np.asarray(frame)
    if a.dtype != np.uint8 or a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (3, 4)):
        raise WithmeError(
            "Expected a frame as a uint8 array of shape (h, w, 3) in BGR order, "
            f"but got dtype {a.dtype} and shape {a.shape}."
        )
    if a.shape[0] < 8 or a.shape[1] < 8:
        raise WithmeError(f"Expected a frame of at least 8x8 pixels, but got {a.shape[:2]}.")
    return a


def _to_rgb(frame: NDArray[np.uint8]) -> NDArray[np.uint8]:
    import cv2

    if frame.ndim == 2:
        return np.asarray(cv2.cvtColor(frame, cv2.COLOR_GRAY2RGB))
    if frame.shape[2] == 4:
        return np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGRA2RGB))
    return np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))


@dataclass
class StageTimes:
    """Milliseconds spent in each stage by the last ``estimate`` call."""

    detect: float = 0.0
    landmarks: float = 0.0
    pnp: float = 0.0


@dataclass
class _Candidate:
    box: Box
    landmarks: FloatArray
    fit: Fit
    extra: Any = None
    quality: float | None = None  # overrides fit.quality (tracked faces)

    @property
    def score(self) -> float:
        return self.fit.quality if self.quality is None else self.quality


class PoseEstimator:
    """Base of the estimators: camera handling, face ids, smoothing, plausibility checks.

    ``estimate(frame_bgr, t=None)`` returns the plausible head poses of a frame (at most
    ``max_faces``); ``reset()`` forgets tracks (call it between videos); ``times`` holds the
    milliseconds of each stage of the last call; ``camera`` may be changed between calls
    (``None``: the default of :meth:`CameraIntrinsics.from_image_size` per frame size).
    """

    name = ""

    def __init__(
        self,
        camera: CameraIntrinsics | None = None,
        max_faces: int = 4,
        smoothing: bool = True,
    ) -> None:
        require_module("cv2", "pose")
        if max_faces < 1:
            raise WithmeError(f"Expected 'max_faces' of at least 1, but got {max_faces}.")
        self.camera = camera
        self.max_faces = int(max_faces)
        self.smoothing = bool(smoothing)
        self.ids = IdAssigner()
        self.times = StageTimes()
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

    def _candidates(
        self, frame: NDArray[np.uint8], camera: CameraIntrinsics, video: bool
    ) -> list[_Candidate]:
        raise NotImplementedError

    def estimate(self, frame_bgr: NDArray[np.uint8], t: float | None = None) -> list[HeadPose]:
        """Head poses of the faces in ``frame_bgr`` (BGR uint8); ``t`` in seconds for video."""
        frame = _check_frame(frame_bgr)
        camera = self.camera_for(frame)
        self.times = StageTimes()
        video = t is not None
        if video and self._last_t is not None and t is not None and t <= self._last_t:
            self.reset()
        cands = [c for c in self._candidates(frame, camera, video) if c.fit.plausible()]
        cands = cands[: self.max_faces]
        if not video:
            return [self._pose(i, c) for i, c in enumerate(cands)]
        assert t is not None
        self._last_t = t
        tracks = self.ids.assign([c.box for c in cands])
        return [self._smoothed(tr, c, t) for tr, c in zip(tracks, cands, strict=True)]

    @staticmethod
    def _pose(face_id: int, c: _Candidate) -> HeadPose:
        tf = c.fit.transform
        return HeadPose(face_id, tf.rotation, tf.translation, c.box, c.landmarks, c.score)

    def _smoothed(self, track: Track, c: _Candidate, t: float) -> HeadPose:
        tf = c.fit.transform
        r, p = tf.rotation, tf.translation
        if self.smoothing:
            r, p = track.filter(r, p, t)
        return HeadPose(track.face_id, r, p, c.box, c.landmarks, c.score)


def _box_of(points: FloatArray) -> Box:
    x0, y0 = points.min(axis=0)
    x1, y1 = points.max(axis=0)
    return (float(x0), float(y0), float(x1 - x0), float(y1 - y0))


class PaperEstimator(PoseEstimator):
    """The paper's method (gazr): dlib's HOG frontal face detector, dlib's 68-point
    regression-tree landmarks, 8 of them matched to the anthropometric head model, OpenCV's
    iterative PnP from the paper's initial guess in front of the camera.

    On still images the detector runs on the full-resolution image without upsampling, as in
    the paper. On video, it runs on a copy downscaled to at most ``detect_width`` pixels wide,
    every ``redetect_every`` frames or when a track is lost; in between, each face's landmarks
    are fitted at full resolution in a box placed from its previous landmarks.
    """

    name = "paper"

    def __init__(
        self,
        camera: CameraIntrinsics | None = None,
        max_faces: int = 4,
        smoothing: bool = True,
        upsample: int = 0,
        detect_width: int = 320,
        redetect_every: int = 10,
        predictor: str | None = None,
    ) -> None:
        super().__init__(camera, max_faces, smoothing)
        self.upsample = int(upsample)
        self.detect_width = int(detect_width)
        self.redetect_every = max(1, int(redetect_every))
        self._detector = load_hog_detector()
        self._predictor = load_shape_predictor(predictor)
        self._frames_since_detect = 0
        # tracked faces: last landmarks, the detector box relative to them, and the box's
        # thumbnail (see _patch)
        self._tracked: list[tuple[FloatArray, tuple[float, float, float, float], FloatArray]] = []

    def reset(self) -> None:
        super().reset()
        self._frames_since_detect = 0
        self._tracked = []

    def _detect(self, rgb: NDArray[np.uint8], video: bool) -> list[Box]:
        import cv2

        scale = 1.0
        img: NDArray[np.uint8] = rgb
        if video and rgb.shape[1] > self.detect_width:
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

    def _candidates(
        self, frame: NDArray[np.uint8], camera: CameraIntrinsics, video: bool
    ) -> list[_Candidate]:
        t0 = time.perf_counter()
        rgb = _to_rgb(frame)
        boxes: list[Box]
        gray = _gray(frame) if video else None
        if gray is not None:
            # a tracked face whose box no longer looks like it did in the previous frame
            # (a cut, the face gone) is lost; the landmark model alone would drift on
            self._tracked = [
                (lm, r, patch)
                for lm, r, patch in self._tracked
                if _ncc(patch, _patch(gray, _box_from_landmarks(lm, r))) >= MIN_PATCH_NCC
            ]
        redetect = not self._tracked or self._frames_since_detect + 1 >= self.redetect_every
        rel: list[tuple[float, float, float, float] | None]
        if not video or redetect:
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
        shapes = [self._landmarks(rgb, box) for box in boxes[: self.max_faces]]
        t2 = time.perf_counter()
        out = [
            _Candidate(box, lm, solve_pnp(model_points_from_68(lm), camera))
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
    lx, ly, lw, lh = _box_of(landmarks)
    lw, lh = max(lw, 1.0), max(lh, 1.0)
    return ((box[0] - lx) / lw, (box[1] - ly) / lh, box[2] / lw, box[3] / lh)


def _box_from_landmarks(landmarks: FloatArray, rel: tuple[float, float, float, float]) -> Box:
    lx, ly, lw, lh = _box_of(landmarks)
    return (lx + rel[0] * lw, ly + rel[1] * lh, rel[2] * lw, rel[3] * lh)


#: The 46 of the 68 points followed by optical flow between keyframes: every other jaw
#: point, brows, nose, eyes, mouth corners and mid-lips (the others add little to the pose).
FLOW_POINTS = np.array([*range(0, 17, 2), *range(17, 48), 48, 51, 54, 57, 62, 66], dtype=np.intp)


@dataclass
class _MeshTrack:
    """A face followed between FaceMesh keyframes: its 68 points in the image (pixels) and
    in its own face frame (mm, from the last keyframe's mesh), and its last pose."""

    points: FloatArray
    model_mm: FloatArray
    key: Transform  # the keyframe's pose (mesh fit)
    pnp_key: Transform  # PnP of the face's own shape on the keyframe's points
    pnp_last: Transform  # PnP of the face's own shape on the last frame's points
    quality: float


class MeshEstimator(PoseEstimator):
    """FaceMesh landmarks (MediaPipe, 468 vertices with depth), aligned in 3D to the paper's
    head model.

    MediaPipe's BlazeFace detector runs on a 128x128 copy of the frame; the landmark network
    runs on a 192x192 crop of the full-resolution frame. Its vertices (x, y in pixels, z in
    the same scale) are a weak-perspective 3D view of the face, so the rotation comes from a
    3D-3D least-squares alignment (Umeyama) of the 8 model points, which stays well
    conditioned at large yaw where 2D PnP on 8 points does not; it is then turned from the
    line of sight to the face into the camera frame. The translation reprojects the model
    onto the 8 image points. The zero pose is the paper's model's (see
    :mod:`withme.pose.headmodel`), not a fit to any labelled data.

    On video, the network runs on keyframes: at least every ``mesh_every`` frames, and at
    once when a face is lost or none is tracked (its own tracking gives the region of
    interest from the previous mesh; BlazeFace runs again on each keyframe while fewer than
    ``max_faces`` faces are tracked, and when a mesh is lost). In between, 46 of each face's
    68 mesh points (:data:`FLOW_POINTS`) are followed by Lucas-Kanade optical flow (11x11
    window, 2 pyramid levels) on the full-resolution grey image around the face, checked
    forward-backward (1 px); PnP against the face's own 3D shape, taken from its keyframe
    mesh, gives the motion since the keyframe, which is applied to the keyframe's pose (so
    keyframes and flow frames agree). A face losing over 40 % of its points, or whose PnP
    is implausible, triggers a keyframe at once.

    Thresholds: the face detector keeps faces scored >= ``min_detection_confidence`` (0.5,
    MediaPipe's default). On video, a tracked mesh is kept while its landmark-presence score
    is >= ``min_tracking_confidence`` (0.5, the default). On a still image (``t=None``) the
    graph runs in static mode, where the presence score is checked against
    ``min_presence_still`` (0.1): the detector has already accepted the face, and a strong
    profile often scores low presence although its mesh is usable; such fits are still
    screened by the plausibility checks.
    """

    name = "mesh"

    def __init__(
        self,
        camera: CameraIntrinsics | None = None,
        max_faces: int = 4,
        smoothing: bool = True,
        min_detection_confidence: float = 0.5,
        min_tracking_confidence: float = 0.5,
        min_presence_still: float = 0.1,
        mesh_every: int = 3,
    ) -> None:
        super().__init__(camera, max_faces, smoothing)
        for name, v in (
            ("min_detection_confidence", min_detection_confidence),
            ("min_tracking_confidence", min_tracking_confidence),
            ("min_presence_still", min_presence_still),
        ):
            if not 0.0 <= v <= 1.0:
                raise WithmeError(f"Expected '{name}' between 0 and 1, but got {v}.")
        if mesh_every < 1:
            raise WithmeError(f"Expected 'mesh_every' of at least 1, but got {mesh_every}.")
        self._mp = require_mediapipe()
        self._conf = (float(min_detection_confidence), float(min_tracking_confidence))
        self._still_presence = float(min_presence_still)
        self.mesh_every = int(mesh_every)
        self._graphs: dict[bool, Any] = {}
        self._tracks: list[_MeshTrack] = []
        self._prev_gray: NDArray[np.uint8] | None = None
        self._since_mesh = 0
        self._pnp_ms = 0.0

    def _graph(self, video: bool) -> Any:
        g = self._graphs.get(video)
        if g is None:
            with quiet_native_logs():
                g = self._mp.solutions.face_mesh.FaceMesh(
                    static_image_mode=not video,
                    max_num_faces=self.max_faces,
                    refine_landmarks=False,
                    min_detection_confidence=self._conf[0],
                    min_tracking_confidence=self._conf[1] if video else self._still_presence,
                )
                # the first run starts the TFLite interpreters, which log to stderr
                g.process(np.zeros((64, 64, 3), np.uint8))
            self._graphs[video] = g
        return g

    def reset(self) -> None:
        super().reset()
        g = self._graphs.pop(True, None)
        if g is not None:
            g.close()
        self._tracks = []
        self._prev_gray = None
        self._since_mesh = 0

    def close(self) -> None:
        """Release the MediaPipe graphs."""
        for g in self._graphs.values():
            g.close()
        self._graphs.clear()

    def _mesh_candidates(
        self, frame: NDArray[np.uint8], camera: CameraIntrinsics, video: bool
    ) -> list[_Candidate]:
        rgb = _to_rgb(frame)
        graph = self._graph(video)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*GetPrototype.*")
            result = graph.process(rgb)
        h, w = frame.shape[:2]
        out: list[_Candidate] = []
        for face in result.multi_face_landmarks or []:
            lm = face.landmark
            mesh = np.array([(lm[i].x * w, lm[i].y * h, lm[i].z * w) for i in MESH_TO_68])
            out.append(self.fit_mesh(mesh, camera))
        return out

    def _flow_candidates(
        self, gray: NDArray[np.uint8], camera: CameraIntrinsics
    ) -> list[_Candidate] | None:
        """Follow each tracked face by optical flow; None when a face is lost."""
        import cv2

        assert self._prev_gray is not None
        out: list[_Candidate] = []
        lk: dict[str, Any] = {
            "winSize": (11, 11),
            "maxLevel": 1,
            "criteria": (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 10, 0.03),
        }
        h, w = gray.shape[:2]
        for tr in self._tracks:
            # flow on a crop around the face (pyramids of the whole frame cost ~1 ms each)
            x0, y0, bw, bh = _box_of(tr.points)
            m = 0.25 * max(bw, bh) + 16.0
            cx0, cy0 = max(0, int(x0 - m)), max(0, int(y0 - m))
            cx1, cy1 = min(w, int(x0 + bw + m) + 1), min(h, int(y0 + bh + m) + 1)
            if cx1 - cx0 < 16 or cy1 - cy0 < 16:
                return None
            a = np.ascontiguousarray(self._prev_gray[cy0:cy1, cx0:cx1])
            b = np.ascontiguousarray(gray[cy0:cy1, cx0:cx1])
            off = np.array([cx0, cy0], dtype=np.float32)
            p0 = (tr.points[FLOW_POINTS].astype(np.float32) - off).reshape(-1, 1, 2)
            p1, st1, _ = cv2.calcOpticalFlowPyrLK(a, b, p0, None, **lk)
            p0b, st2, _ = cv2.calcOpticalFlowPyrLK(b, a, p1, None, **lk)
            fb = np.linalg.norm((p0b - p0).reshape(-1, 2), axis=1)
            good = (st1.reshape(-1) == 1) & (st2.reshape(-1) == 1) & (fb < 1.0)
            if good.mean() < 0.6:
                return None
            p1 = p1.reshape(-1, 2) + off
            pts = p1.reshape(-1, 2).astype(np.float64)
            model = tr.model_mm[FLOW_POINTS]
            t_pnp = time.perf_counter()
            pnp = solve_pnp(pts[good], camera, model[good], guess=tr.pnp_last, refine_only=True)
            if not pnp.plausible():
                return None
            # the motion since the keyframe, applied to the keyframe's pose, so that the pose
            # does not jump between keyframes and flow frames
            rot = pnp.transform.rotation @ tr.pnp_key.rotation.T @ tr.key.rotation
            shift = pnp.transform.translation - tr.pnp_key.translation
            fit = Fit(trusted_transform(rot, tr.key.translation + shift), pnp.residual)
            # all 68 landmarks: the face's own shape reprojected with the new pose
            landmarks = project(tr.model_mm, pnp.transform, camera)
            # quality: the keyframe's fit of the head model, scaled by the share of points
            # the flow kept
            quality = tr.quality * float(good.mean())
            nxt = _MeshTrack(landmarks, tr.model_mm, tr.key, tr.pnp_key, pnp.transform, tr.quality)
            self._pnp_ms += (time.perf_counter() - t_pnp) * 1e3
            out.append(_Candidate(_box_of(landmarks), landmarks, fit, nxt, quality))
        return out

    def _candidates(
        self, frame: NDArray[np.uint8], camera: CameraIntrinsics, video: bool
    ) -> list[_Candidate]:

        t0 = time.perf_counter()
        if not video:
            cands = self._mesh_candidates(frame, camera, False)
            self.times = StageTimes((time.perf_counter() - t0) * 1e3, 0.0, 0.0)
            return cands
        gray = _gray(frame)
        flow: list[_Candidate] | None = None
        self._pnp_ms = 0.0
        if self._tracks and self._prev_gray is not None and self._since_mesh + 1 < self.mesh_every:
            if self._prev_gray.shape == gray.shape:
                flow = self._flow_candidates(gray, camera)
        t1 = time.perf_counter()
        if flow is not None:
            cands = flow
            self._since_mesh += 1
            # flow frames: grey conversion + optical flow as 'landmarks', PnP as 'pnp'
            self.times = StageTimes(0.0, (t1 - t0) * 1e3 - self._pnp_ms, self._pnp_ms)
        else:
            cands = self._mesh_candidates(frame, camera, True)
            self._since_mesh = 0
            # keyframes: the graph runs detector and landmark network together ('detect');
            # the 3D fit is part of it
            self.times = StageTimes((time.perf_counter() - t1) * 1e3, (t1 - t0) * 1e3, 0.0)
        self._tracks = [
            self._track_of(c, camera) for c in cands[: self.max_faces] if c.fit.plausible()
        ]
        self._prev_gray = gray
        return cands

    @staticmethod
    def _track_of(c: _Candidate, camera: CameraIntrinsics) -> _MeshTrack:
        if isinstance(c.extra, _MeshTrack):
            return c.extra
        shape: FloatArray = c.extra
        pnp = solve_pnp(
            c.landmarks[FLOW_POINTS], camera, shape[FLOW_POINTS], c.fit.transform, True
        ).transform
        return _MeshTrack(c.landmarks, shape, c.fit.transform, pnp, pnp, c.score)

    @staticmethod
    def fit_mesh(mesh: FloatArray, camera: CameraIntrinsics) -> _Candidate:
        """Pose from FaceMesh vertices, (468, 3) or the (68, 3) of :data:`MESH_TO_68`: x, y
        in pixels, z depth in the same scale. The candidate's ``extra`` is the 68 points in
        the face frame (mm), the face's own shape for tracking."""
        m68 = mesh if len(mesh) == 68 else mesh[list(MESH_TO_68)]
        pts = model_points_from_mesh(m68)
        r_ortho, scale, shift = align_similarity(HEAD_MODEL_MM, pts)
        rotation = ray_rotation(camera, pts[0, :2]) @ r_ortho
        fit = solve_translation(pts[:, :2], rotation, camera)
        shape_mm = ((m68 - shift) @ r_ortho) / max(scale, 1e-9)
        return _Candidate(_box_of(m68[:, :2]), m68[:, :2].copy(), fit, shape_mm)


#: Estimator names -> classes. ``mesh`` is the default.
METHODS: dict[str, type[PoseEstimator]] = {"mesh": MeshEstimator, "paper": PaperEstimator}
DEFAULT_METHOD = "mesh"


def create_estimator(
    method: str = DEFAULT_METHOD, camera: CameraIntrinsics | None = None, **options: Any
) -> PoseEstimator:
    """A head-pose estimator by name (see :data:`METHODS`); ``options`` go to its class."""
    cls = METHODS.get(method)
    if cls is None:
        raise WithmeError(
            f"Expected a method among {', '.join(sorted(METHODS))}, but got {method!r}."
        )
    try:
        return cls(camera=camera, **options)
    except TypeError as exc:
        raise WithmeError(f"Invalid option for method {method!r}: {exc}.") from None
