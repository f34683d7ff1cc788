"""Annotated frames of ``withme track`` (the paper's Fig. 3): what the core saw.

Drawing takes data (the frame's image, a :class:`~withme.online.TrackFrame`, the scene, the
camera intrinsics and the cone's aperture), never the core. On a copy of the frame, for
every person in view: the 68 landmarks, the head axes (x red, y green, z blue), the
attention cone (its aperture, along the face's x axis; green when a target is in focus)
and a label with the person's name and focus; the scene's targets projected into the image
(those in anyone's focus in green), and a panel with the phase and each person's W.
Targets are often outside the camera's view (behind it, beside it), so a top-down map of
the scene (the root frame seen from above, x up the map, y to the left) shows every
target, the camera, the head and the cone. Needs OpenCV.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from withme.defaults import DEFAULT_FOV
from withme.geometry import Transform
from withme.scene import Box, Sphere

if TYPE_CHECKING:
    from withme.online import TrackFrame
    from withme.scene import Scene

Image = NDArray[np.uint8]
FOCUS_COLOUR = (60, 220, 60)  # BGR
TARGET_COLOUR = (200, 200, 200)
CONE_COLOUR = (0, 215, 255)
CONE_LENGTH = 0.12  # m, drawn length of the cone (at most 40% of the head's depth)


def _project(points: NDArray[np.float64], camera: Any) -> NDArray[np.float64]:
    """Pixels of points (n, 3) in the optical frame (all with z > 0)."""
    import cv2

    pts, _ = cv2.projectPoints(
        np.asarray(points, dtype=np.float64).reshape(-1, 1, 3),
        np.zeros(3),
        np.zeros(3),
        camera.matrix,
        camera.dist,
    )
    return np.asarray(pts.reshape(-1, 2), dtype=np.float64)


def _pt(p: NDArray[np.float64]) -> tuple[int, int]:
    return round(float(p[0])), round(float(p[1]))


def _ok(p: NDArray[np.float64], w: int, h: int) -> bool:
    m = 4 * max(w, h)
    return bool(np.all(np.isfinite(p)) and abs(p[0]) < m and abs(p[1]) < m)


def cone_points(fov: float, length: float, n: int = 32) -> NDArray[np.float64]:
    """A ring of the cone's rim at ``length`` m along the face's x axis (face frame)."""
    r = length * math.tan(math.radians(fov) / 2.0)
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack([np.full(n, length), r * np.cos(a), r * np.sin(a)])


def draw_head(image: Image, head: Any, camera: Any, fov: float, in_focus: bool) -> None:
    """Landmarks, head axes and the cone of one head, in place."""
    import cv2

    h, w = image.shape[:2]
    for x, y in np.asarray(head.landmarks, dtype=np.float64).reshape(-1, 2):
        if np.isfinite(x) and np.isfinite(y):
            cv2.circle(image, (round(x), round(y)), 1, (0, 255, 0), -1, cv2.LINE_AA)
    t_cf: Transform = head.transform
    apex = t_cf.translation
    if apex[2] <= 1e-3:
        return
    ring = t_cf.apply(cone_points(fov, min(CONE_LENGTH, 0.4 * float(apex[2]))))
    o = _project(apex[None], camera)[0]
    if ring[:, 2].min() > 1e-3:
        rim = _project(ring, camera)
        if all(_ok(p, w, h) for p in rim):
            colour = FOCUS_COLOUR if in_focus else CONE_COLOUR
            overlay = image.copy()
            cv2.fillPoly(overlay, [np.round(rim).astype(np.int32)], colour, cv2.LINE_AA)
            cv2.addWeighted(overlay, 0.15, image, 0.85, 0, dst=image)
            cv2.polylines(image, [np.round(rim).astype(np.int32)], True, colour, 1, cv2.LINE_AA)
            for k in range(0, len(rim), 4):
                cv2.line(image, _pt(o), _pt(rim[k]), colour, 1, cv2.LINE_AA)
    axes = t_cf.apply(np.eye(3) * 0.06)
    for k, colour in enumerate(((0, 0, 255), (0, 255, 0), (255, 0, 0))):
        if axes[k, 2] > 1e-3:
            p = _project(axes[k][None], camera)[0]
            if _ok(p, w, h):
                cv2.arrowedLine(image, _pt(o), _pt(p), colour, 2, cv2.LINE_AA, tipLength=0.2)


def draw_targets(image: Image, frame: TrackFrame, camera: Any) -> None:
    """The targets in front of the camera, projected; those in focus in green. In place."""
    import cv2

    h, w = image.shape[:2]
    view = frame.view
    focused = _focused(frame)
    for k, name in enumerate(view.names):
        pos, rot, shape = view.positions[k], view.rotations[k], view.shapes[k]
        if pos[2] <= 0.05:
            continue
        colour = FOCUS_COLOUR if name in focused else TARGET_COLOUR
        thick = 2 if name in focused else 1
        c = _project(pos[None], camera)[0]
        if not _ok(c, w, h):
            continue
        if isinstance(shape, Box):
            corners = pos + (np.array(
                [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float
            ) * shape.half) @ rot.T
            if corners[:, 2].min() > 0.02:
                px = _project(corners, camera)
                for i in range(8):
                    for j in range(i + 1, 8):
                        if bin(i ^ j).count("1") == 1:
                            cv2.line(image, _pt(px[i]), _pt(px[j]), colour, thick, cv2.LINE_AA)
        elif isinstance(shape, Sphere):
            r = max(3, int(camera.fx * shape.radius / pos[2]))
            cv2.circle(image, _pt(c), r, colour, thick, cv2.LINE_AA)
        cv2.drawMarker(image, _pt(c), colour, cv2.MARKER_CROSS, 12, thick, cv2.LINE_AA)
        cv2.putText(image, name, (_pt(c)[0] + 6, _pt(c)[1] - 6), cv2.FONT_HERSHEY_SIMPLEX,
                    0.45, colour, 1, cv2.LINE_AA)


def _focused(frame: TrackFrame) -> set[str]:
    """Scene targets and people in anyone's focus."""
    return {n for p in frame.persons if p.focus for n in p.focus.targets}


def draw_map(image: Image, frame: TrackFrame, scene: Scene, fov: float, size: int = 150) -> None:
    """Top-down map of the scene (root x up, root y to the left) in the bottom-right corner,
    in place: targets and people (in focus: green), the camera (blue triangle), each head
    (white) with its facing direction (red) and its cone's edges (yellow)."""
    import cv2

    h, w = image.shape[:2]
    size = min(size, w // 3, h // 2)
    if size < 60:
        return
    t_ro = scene.optical_from_root(frame.t).inverse()  # T_root_optical
    pts = {n: t_ro.apply(frame.view.positions[k]) for k, n in enumerate(frame.view.names)}
    cam = scene.transform("camera", frame.t).translation
    heads = [t_ro @ p.pose.transform for p in frame.persons if p.pose is not None]
    allp = np.array([*pts.values(), cam] + [hd.translation for hd in heads])
    centre = (allp.min(axis=0) + allp.max(axis=0)) / 2
    extent = float(max(np.ptp(allp[:, 0]), np.ptp(allp[:, 1]), 0.3)) * 1.3
    scale = size / extent
    canvas = np.full((size, size, 3), 30, dtype=np.uint8)

    def px(p: NDArray[np.float64]) -> tuple[int, int]:
        u = size / 2 - (p[1] - centre[1]) * scale
        v = size / 2 - (p[0] - centre[0]) * scale
        return round(float(np.clip(u, -4 * size, 5 * size))), round(
            float(np.clip(v, -4 * size, 5 * size))
        )

    focused = _focused(frame)
    for head_t in heads:
        for sign in (-1, 1):
            a = math.radians(sign * fov / 2)
            d = head_t.apply_vector([math.cos(a), math.sin(a), 0.0])
            end = head_t.translation + 2 * extent * d
            cv2.line(canvas, px(head_t.translation), px(end), CONE_COLOUR, 1, cv2.LINE_AA)
        d = head_t.apply_vector([1.0, 0.0, 0.0])
        cv2.line(canvas, px(head_t.translation), px(head_t.translation + 0.1 * extent * d),
                 (0, 0, 255), 2, cv2.LINE_AA)
        cv2.circle(canvas, px(head_t.translation), 4, (255, 255, 255), -1, cv2.LINE_AA)
    cv2.drawMarker(canvas, px(cam), (255, 180, 80), cv2.MARKER_TRIANGLE_UP, 9, 2, cv2.LINE_AA)
    for n, p in pts.items():
        colour = FOCUS_COLOUR if n in focused else TARGET_COLOUR
        cv2.circle(canvas, px(p), 4 if n in focused else 3, colour, -1, cv2.LINE_AA)
        cv2.putText(canvas, n[:10], (px(p)[0] + 4, px(p)[1] - 3), cv2.FONT_HERSHEY_SIMPLEX,
                    0.3, colour, 1, cv2.LINE_AA)
    x0, y0 = w - size - 8, h - size - 8
    roi = image[y0 : y0 + size, x0 : x0 + size]
    cv2.addWeighted(canvas, 0.8, roi, 0.2, 0, dst=roi)
    cv2.rectangle(image, (x0, y0), (x0 + size, y0 + size), (120, 120, 120), 1)


def _focus_text(targets: tuple[str, ...] | None) -> str:
    if targets is None:
        return "out of view"
    return ", ".join(targets) if targets else "other"


def draw_panel(image: Image, frame: TrackFrame, max_rows: int = 6) -> None:
    """Time, phase, and each person's focus and W (with a bar), top-left, in place."""
    import cv2

    cut = "   (cut)" if frame.cut else ""
    lines: list[tuple[str, float]] = [
        (f"t = {frame.t:.1f} s   phase: {frame.phase or '-'}{cut}", math.nan)
    ]
    for p in frame.persons[:max_rows]:
        w_text = "W --" if math.isnan(p.update.w) else f"W {p.update.w:.2f}"
        lines.append((f"{p.name}: {_focus_text(p.targets)}  {w_text}", p.update.w))
    width = 360
    overlay = image.copy()
    cv2.rectangle(overlay, (8, 8), (8 + width, 8 + 22 * len(lines) + 8), (30, 30, 30), -1)
    cv2.addWeighted(overlay, 0.7, image, 0.3, 0, dst=image)
    for k, (text, w) in enumerate(lines):
        y = 28 + 22 * k
        cv2.putText(image, text[:52], (14, y), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1, cv2.LINE_AA)
        if k and not math.isnan(w):
            cv2.rectangle(image, (14, y + 4), (14 + int(120 * w), y + 7), FOCUS_COLOUR, -1)


def draw_label(image: Image, pose: Any, text: str, colour: tuple[int, int, int]) -> None:
    """The person's name (and focus) above their face box, in place."""
    import cv2

    x, y, w, _ = (round(float(v)) for v in pose.box)
    cv2.rectangle(image, (x, y), (x + w, y + round(float(pose.box[3]))), colour, 1)
    (tw, th), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)
    top = max(y - 6, th + 4)
    cv2.rectangle(image, (x, top - th - 4), (x + tw + 6, top + 3), (30, 30, 30), -1)
    cv2.putText(image, text, (x + 3, top), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1,
                cv2.LINE_AA)


def draw_track_frame(
    image: Image, frame: TrackFrame, scene: Scene, camera: Any = None, fov: float = DEFAULT_FOV
) -> Image:
    """An annotated copy of ``image`` (BGR): every person's head, cone and label, the
    targets, the map and W. ``camera``: the intrinsics (default: from the image size, the
    uncalibrated default of :mod:`withme.camera`); ``fov`` the cone's aperture, degrees."""
    out = np.ascontiguousarray(image.copy())
    if camera is None:
        from withme.camera import CameraIntrinsics

        camera = CameraIntrinsics.from_image_size(out.shape[1], out.shape[0])
    draw_targets(out, frame, camera)
    for p in frame.persons:
        if p.pose is None:
            continue
        draw_head(out, p.pose, camera, fov, bool(p.focus))
        colour = FOCUS_COLOUR if p.focus else CONE_COLOUR
        draw_label(out, p.pose, f"{p.name}: {_focus_text(p.targets)}"[:40], colour)
    draw_map(out, frame, scene, fov)
    draw_panel(out, frame)
    return out
