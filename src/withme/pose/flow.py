"""Following faces between landmark keyframes by optical flow: :class:`FlowTracker`.

Between two runs of a landmark network (keyframes), 46 of each face's 68 points
(:data:`FLOW_POINTS`) are followed by Lucas-Kanade optical flow (11x11 window, 2 pyramid
levels) on the full-resolution grey image around the face, checked forward-backward
(1 px); PnP against the face's own 3D shape, taken from its keyframe, gives the motion since
the keyframe, which is applied to the keyframe's pose (so keyframes and flow frames agree).
A face losing over 40 % of its points, or whose PnP is implausible, ends the flow: the
caller runs its network again.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from withme.geometry.camera import CameraIntrinsics
from withme.geometry.transforms import Transform
from withme.pose.base import Candidate, box_of, to_gray
from withme.pose.solve import Fit, project, solve_pnp, trusted_transform

FloatArray = NDArray[np.float64]

#: The 46 of the 68 points followed by optical flow between keyframes: every other jaw
#: point, brows, nose, eyes, mouth corners and mid-lips (the others add little to the pose).
FLOW_POINTS = np.array([*range(0, 17, 2), *range(17, 48), 48, 51, 54, 57, 62, 66], dtype=np.intp)
#: Share of a face's flow points that must survive the forward-backward check.
MIN_KEPT = 0.6


@dataclass
class FlowTrack:
    """A face followed between keyframes: its 68 points in the image (pixels) and in its own
    face frame (mm, from the keyframe), and its last pose."""

    points: FloatArray
    model_mm: FloatArray
    key: Transform  # the keyframe's pose
    #: PnP of the face's own shape on the keyframe's points, and on the last frame's (None
    #: until the first flow frame needs them: at 10 frames/s every frame is a keyframe)
    pnp_key: Transform | None
    pnp_last: Transform | None
    quality: float


class FlowTracker:
    """The faces of the last frame, followed into the next by optical flow."""

    def __init__(self) -> None:
        self.tracks: list[FlowTrack] = []
        #: the last frame (BGR, BGRA or grey, as given): the flow converts the crops it
        #: needs to grey, so a frame that no flow frame follows is never converted
        self.prev_frame: NDArray[np.uint8] | None = None
        self.pnp_ms = 0.0

    def reset(self) -> None:
        self.tracks = []
        self.prev_frame = None

    def start(self, cands: list[Candidate], frame: NDArray[np.uint8]) -> None:
        """Follow these faces from now on, from ``frame`` (BGR, BGRA or grey). A keyframe
        candidate's ``extra`` is its 68 points in the face frame (mm); a flow candidate's
        is its :class:`FlowTrack`. The keyframe's PnP waits for the first :meth:`follow`
        (which is given the camera). The frame is kept, not copied: it must not be drawn on
        in place before the next one is followed (withme's sources give a new array for
        each frame, and its drawing works on copies)."""
        self.tracks = [self._track_of(c) for c in cands if c.fit.plausible()]
        self.prev_frame = frame

    @staticmethod
    def _track_of(c: Candidate) -> FlowTrack:
        if isinstance(c.extra, FlowTrack):
            return c.extra
        shape: FloatArray = c.extra
        return FlowTrack(c.landmarks, shape, c.fit.transform, None, None, c.score)

    @staticmethod
    def _keyframe_pnp(tr: FlowTrack, camera: CameraIntrinsics) -> None:
        """The PnP of a keyframe's track (once, when a flow frame first follows it)."""
        pnp = solve_pnp(
            tr.points[FLOW_POINTS], camera, tr.model_mm[FLOW_POINTS], tr.key, True
        ).transform
        tr.pnp_key = tr.pnp_last = pnp

    def follow(
        self, frame: NDArray[np.uint8], camera: CameraIntrinsics
    ) -> list[Candidate] | None:
        """Every tracked face in the new frame (BGR, BGRA or grey); None when one is lost
        (or nothing is tracked, or the frame size changed)."""
        import cv2

        self.pnp_ms = 0.0
        prev = self.prev_frame
        if not self.tracks or prev is None or prev.shape != frame.shape:
            return None
        out: list[Candidate] = []
        lk: dict[str, Any] = {
            "winSize": (11, 11),
            "maxLevel": 1,
            "criteria": (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 10, 0.03),
        }
        h, w = frame.shape[:2]
        for tr in self.tracks:
            if tr.pnp_key is None:
                t_key = time.perf_counter()
                self._keyframe_pnp(tr, camera)
                self.pnp_ms += (time.perf_counter() - t_key) * 1e3
            assert tr.pnp_key is not None and tr.pnp_last is not None
            # flow on a crop around the face (pyramids of the whole frame cost ~1 ms each)
            x0, y0, bw, bh = box_of(tr.points)
            m = 0.25 * max(bw, bh) + 16.0
            cx0, cy0 = max(0, int(x0 - m)), max(0, int(y0 - m))
            cx1, cy1 = min(w, int(x0 + bw + m) + 1), min(h, int(y0 + bh + m) + 1)
            if cx1 - cx0 < 16 or cy1 - cy0 < 16:
                return None
            # grey crops: the same pixels as crops of the grey frames
            a = np.ascontiguousarray(to_gray(prev[cy0:cy1, cx0:cx1]))
            b = np.ascontiguousarray(to_gray(frame[cy0:cy1, cx0:cx1]))
            off = np.array([cx0, cy0], dtype=np.float32)
            p0 = (tr.points[FLOW_POINTS].astype(np.float32) - off).reshape(-1, 1, 2)
            p1, st1, _ = cv2.calcOpticalFlowPyrLK(a, b, p0, None, **lk)
            p0b, st2, _ = cv2.calcOpticalFlowPyrLK(b, a, p1, None, **lk)
            fb = np.linalg.norm((p0b - p0).reshape(-1, 2), axis=1)
            good = (st1.reshape(-1) == 1) & (st2.reshape(-1) == 1) & (fb < 1.0)
            if good.mean() < MIN_KEPT:
                return None
            pts = (p1.reshape(-1, 2) + off).astype(np.float64)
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
            if not fit.plausible():
                return None
            # all 68 landmarks: the face's own shape reprojected with the new pose
            landmarks = project(tr.model_mm, pnp.transform, camera)
            # quality: the keyframe's fit of the head model, scaled by the share of points
            # the flow kept
            quality = tr.quality * float(good.mean())
            nxt = FlowTrack(landmarks, tr.model_mm, tr.key, tr.pnp_key, pnp.transform, tr.quality)
            self.pnp_ms += (time.perf_counter() - t_pnp) * 1e3
            out.append(Candidate(box_of(landmarks), landmarks, fit, quality, extra=nxt))
        return out
