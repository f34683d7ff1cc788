"""Annotated frames of ``withme track`` (the paper's Fig. 3): what the core saw.

Drawing takes data (the frame's image, a :class:`~withme.pipeline.online.TrackFrame`, the scene, the
camera intrinsics and the cone's aperture), never the core. On a copy of the frame, for
every person in view: the face box, the rim of the attention cone (its aperture, along the
face's x axis; green when a target is in focus) and one label with the person's name and
focus; the scene's targets projected into the image (those in anyone's focus in green), a
panel with the phase, each person's W and a legend of the colours. Targets are often
outside the camera's view (behind it, beside it), so a top-down map of the scene (the root
frame seen from above, x up the map, y to the left) shows every target, the camera, the
heads and the cones. ``overlay="full"`` adds the 68 landmarks, the head axes (x red, y
green, z blue) and the cone's spokes, thin.

Labels are laid out by :func:`withme.report.labels.place_labels`: inside the frame, never over
each other, the faces, the panel or the map (a leader line when one had to move; the
people's first, a target's name left out where no room is left); the
panel and the map take the corners with the least face in them. Colours: the Okabe-Ito
palette (safe for colour-blind readers). Needs OpenCV.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from withme.defaults import DEFAULT_FOV
from withme.geometry.scene import Box, Sphere
from withme.geometry.transforms import Transform

if TYPE_CHECKING:
    from withme.geometry.scene import Scene
    from withme.pipeline.online import TrackFrame

Image = NDArray[np.uint8]
#: Okabe-Ito colours, BGR: bluish green (in focus), orange (a cone, nothing in focus), sky
#: blue (the camera on the map), vermillion (the facing direction on the map)
FOCUS_COLOUR = (115, 158, 0)
CONE_COLOUR = (0, 159, 230)
CAMERA_COLOUR = (233, 180, 86)
FACING_COLOUR = (0, 94, 213)
TARGET_COLOUR = (200, 200, 200)
LABEL_BACK = (30, 30, 30)
FONT_SCALE = 0.45
#: What the video draws: ``minimal`` (boxes, cone rims, labels, panel, map) or ``full``.
OVERLAYS = ("minimal", "full")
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


def draw_head(image: Image, head: Any, camera: Any, fov: float, in_focus: bool,
              full: bool = False) -> None:
    """The cone of one head (its rim, lightly filled), in place; ``full``: also the
    landmarks, the cone's spokes and the head axes, 1 px."""
    import cv2

    h, w = image.shape[:2]
    if full:
        for x, y in np.asarray(head.landmarks, dtype=np.float64).reshape(-1, 2):
            if np.isfinite(x) and np.isfinite(y):
                image[min(max(round(y), 0), h - 1), min(max(round(x), 0), w - 1)] = FOCUS_COLOUR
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
            cv2.addWeighted(overlay, 0.12, image, 0.88, 0, dst=image)
            cv2.polylines(image, [np.round(rim).astype(np.int32)], True, colour, 1, cv2.LINE_AA)
            if full:
                for k in range(0, len(rim), 8):
                    cv2.line(image, _pt(o), _pt(rim[k]), colour, 1, cv2.LINE_AA)
    if full:
        axes = t_cf.apply(np.eye(3) * 0.04)
        for k, colour in enumerate(((0, 0, 255), (0, 255, 0), (255, 0, 0))):
            if axes[k, 2] > 1e-3:
                p = _project(axes[k][None], camera)[0]
                if _ok(p, w, h):
                    cv2.line(image, _pt(o), _pt(p), colour, 1, cv2.LINE_AA)


@dataclass(frozen=True)
class Label:
    """A text to place: what it names (``anchor``, pixels), its colour (BGR), its priority
    (higher first)."""

    text: str
    anchor: tuple[float, float]
    colour: tuple[int, int, int]
    priority: float = 0.0


def draw_targets(image: Image, frame: TrackFrame, camera: Any) -> list[Label]:
    """The targets in front of the camera, projected, those in focus in green, in place;
    their name labels (to place), not drawn. People are not drawn as targets: each has
    their own label."""
    import cv2

    h, w = image.shape[:2]
    view = frame.view
    focused = _focused(frame)
    people = {p.name for p in frame.persons}
    labels: list[Label] = []
    for k, name in enumerate(view.names):
        if name in people:
            continue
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
        if 0 <= c[0] < w and 0 <= c[1] < h:
            labels.append(Label(name, (float(c[0]), float(c[1])), colour, 1.0))
    return labels


def _focused(frame: TrackFrame) -> set[str]:
    """Scene targets and people in anyone's focus."""
    return {n for p in frame.persons if p.focus for n in p.focus.targets}


def map_size(image: Image, size: int = 150) -> int:
    """The side of the top-down map on ``image`` (pixels; 0: too small for one)."""
    h, w = image.shape[:2]
    size = min(size, w // 3, h // 2)
    return size if size >= 60 else 0


def draw_map(image: Image, frame: TrackFrame, scene: Scene, fov: float, size: int = 150,
             origin: tuple[int, int] | None = None) -> list[Box2]:
    """Top-down map of the scene (root x up, root y to the left) with its top-left corner at
    ``origin`` (default: the bottom-right corner), in place: targets and people (in focus:
    green), the camera (blue triangle), each head (white) with its facing direction
    (vermillion) and its cone's edges (orange); the names placed apart. Returns the boxes
    of its labels (pixels of ``image``)."""
    import cv2

    from withme.report.labels import place_labels

    h, w = image.shape[:2]
    size = map_size(image, size)
    if not size:
        return []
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
                 FACING_COLOUR, 2, cv2.LINE_AA)
        cv2.circle(canvas, px(head_t.translation), 4, (255, 255, 255), -1, cv2.LINE_AA)
    cv2.drawMarker(canvas, px(cam), CAMERA_COLOUR, cv2.MARKER_TRIANGLE_UP, 9, 2, cv2.LINE_AA)
    names = list(pts)
    font = cv2.FONT_HERSHEY_SIMPLEX
    sizes = []
    for n in names:
        (tw, th), base = cv2.getTextSize(n, font, 0.3, 1)
        sizes.append((tw + 2, th + base + 2))
    anchors = [px(pts[n]) for n in names]
    for n, dot in zip(names, anchors, strict=True):
        colour = FOCUS_COLOUR if n in focused else TARGET_COLOUR
        cv2.circle(canvas, dot, 4 if n in focused else 3, colour, -1, cv2.LINE_AA)
    dots = [(a[0] - 4, a[1] - 4, a[0] + 4, a[1] + 4) for a in anchors]
    places = place_labels(anchors, sizes, (0, 0, size, size), dots, gap=2.0,
                          priorities=[1.0 if n in focused else 0.0 for n in names])
    for n, place, dot in zip(names, places, anchors, strict=True):
        if not place.clear:
            continue  # no room left on the map for this name
        colour = FOCUS_COLOUR if n in focused else TARGET_COLOUR
        x0, y0, _, y1 = (round(v) for v in place.box)
        if place.leader is not None:
            cv2.line(canvas, dot, _pt(np.asarray(place.leader)), colour, 1, cv2.LINE_AA)
        cv2.putText(canvas, n, (x0 + 1, y1 - 3), font, 0.3, colour, 1, cv2.LINE_AA)
    x0, y0 = origin if origin is not None else (w - size - 8, h - size - 8)
    roi = image[y0 : y0 + size, x0 : x0 + size]
    cv2.addWeighted(canvas, 0.85, roi, 0.15, 0, dst=roi)
    cv2.rectangle(image, (x0, y0), (x0 + size, y0 + size), (120, 120, 120), 1)
    return [(x0 + p.box[0], y0 + p.box[1], x0 + p.box[2], y0 + p.box[3]) for p in places]


def _focus_text(targets: tuple[str, ...] | None) -> str:
    if targets is None:
        return "out of view"
    return ", ".join(targets) if targets else "other"


#: The legend of the panel: (colour, what it means).
LEGEND = ((FOCUS_COLOUR, "in focus"), (CONE_COLOUR, "cone, no target"),
          (TARGET_COLOUR, "target"), (CAMERA_COLOUR, "camera (map)"))
_LINE = 20  # panel line height, pixels


def panel_lines(frame: TrackFrame, max_rows: int = 6) -> list[tuple[str, float]]:
    """The panel's lines: time, phase, then the focus and W of each person in view (with
    W, NaN if undefined), at most ``max_rows`` (the others summed up), then the persons out
    of view on one line."""
    cut = "   (cut)" if frame.cut else ""
    lines: list[tuple[str, float]] = [
        (f"t = {frame.t:.1f} s   phase: {frame.phase or '-'}{cut}", math.nan)
    ]
    seen = [p for p in frame.persons if p.targets is not None]
    for p in seen[:max_rows]:
        w_text = "W --" if math.isnan(p.update.w) else f"W {p.update.w:.2f}"
        lines.append((f"{p.name}: {_focus_text(p.targets)}  {w_text}", p.update.w))
    if len(seen) > max_rows:
        lines.append((f"+ {len(seen) - max_rows} more in view", math.nan))
    away = [p.name for p in frame.persons if p.targets is None]
    if away:
        text = ", ".join(away)
        lines.append((f"out of view: {text if len(text) <= 40 else text[:37] + '...'}",
                      math.nan))
    return lines


def panel_size(image: Image, frame: TrackFrame) -> tuple[int, int]:
    """(width, height) of the panel, pixels: its lines, then the legend."""
    import cv2

    widths = [cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, FONT_SCALE, 1)[0][0]
              for text, _ in panel_lines(frame)]
    legend = sum(cv2.getTextSize(t, cv2.FONT_HERSHEY_SIMPLEX, 0.35, 1)[0][0] + 22
                 for _, t in LEGEND)
    width = min(max([*widths, legend // 2 + 10]) + 16, image.shape[1] - 16)
    return width, _LINE * len(panel_lines(frame)) + 2 * 16 + 10


def draw_panel(image: Image, frame: TrackFrame, origin: tuple[int, int] = (8, 8),
               size: tuple[int, int] | None = None) -> None:
    """Time, phase, each person's focus and W (with a bar), and the legend, with its
    top-left corner at ``origin``, in place."""
    import cv2

    lines = panel_lines(frame)
    pw, ph = size if size is not None else panel_size(image, frame)
    x, y = origin
    overlay = image.copy()
    cv2.rectangle(overlay, (x, y), (x + pw, y + ph), LABEL_BACK, -1)
    cv2.addWeighted(overlay, 0.75, image, 0.25, 0, dst=image)
    for k, (text, w) in enumerate(lines):
        base = y + 16 + _LINE * k
        cv2.putText(image, text, (x + 6, base), cv2.FONT_HERSHEY_SIMPLEX, FONT_SCALE,
                    (255, 255, 255), 1, cv2.LINE_AA)
        if k and not math.isnan(w):
            cv2.rectangle(image, (x + 6, base + 3), (x + 6 + int(100 * w), base + 5),
                          FOCUS_COLOUR, -1)
    # the legend: two rows of swatches
    lx, ly = x + 6, y + 16 + _LINE * len(lines) - 4
    for k, (colour, text) in enumerate(LEGEND):
        cx = lx + (k % 2) * (pw // 2)
        cy = ly + (k // 2) * 16
        cv2.rectangle(image, (cx, cy - 8), (cx + 10, cy), colour, -1)
        cv2.putText(image, text, (cx + 14, cy), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                    (230, 230, 230), 1, cv2.LINE_AA)


#: A box in pixels: (x0, y0, x1, y1).
Box2 = tuple[float, float, float, float]


@dataclass(frozen=True)
class FrameLayout:
    """Where things went on an annotated frame: the faces, the panel and the map (boxes,
    pixels), and every label (text, box, leader end or None)."""

    faces: list[Box2]
    panel: Box2
    map: Box2 | None
    labels: list[tuple[str, Box2, tuple[float, float] | None]]


def _corners(w: int, h: int, bw: int, bh: int, m: int = 8) -> list[tuple[int, int]]:
    """Top-left points of a ``bw`` x ``bh`` box in the four corners: TL, TR, BL, BR."""
    return [(m, m), (w - bw - m, m), (m, h - bh - m), (w - bw - m, h - bh - m)]


def _covered(box: Box2, faces: list[Box2]) -> float:
    """Pixels of the faces that ``box`` covers."""
    return sum(max(0.0, min(box[2], f[2]) - max(box[0], f[0]))
               * max(0.0, min(box[3], f[3]) - max(box[1], f[1])) for f in faces)


def _corner_box(corners: list[tuple[int, int]], bw: int, bh: int, faces: list[Box2],
                taken: list[int], prefer: int) -> tuple[int, Box2]:
    """The corner whose box covers the least face (``prefer`` on ties), not in ``taken``."""
    best: tuple[float, int] | None = None
    for k, (x, y) in enumerate(corners):
        if k in taken:
            continue
        cost = (_covered((x, y, x + bw, y + bh), faces), 0 if k == prefer else 1)
        if best is None or cost < (best[0], 0 if best[1] == prefer else 1):
            best = (cost[0], k)
    assert best is not None
    x, y = corners[best[1]]
    return best[1], (float(x), float(y), float(x + bw), float(y + bh))


def annotate_frame(
    image: Image, frame: TrackFrame, scene: Scene, camera: Any = None, fov: float = DEFAULT_FOV,
    overlay: str = "minimal",
) -> tuple[Image, FrameLayout]:
    """An annotated copy of ``image`` (BGR), and where its parts went (see the module)."""
    import cv2

    from withme.report.labels import image_bounds, place_labels

    if overlay not in OVERLAYS:
        from withme.errors import ConfigurationError

        raise ConfigurationError(
            f"Expected an overlay of {', '.join(OVERLAYS)}, but got {overlay!r}."
        )
    out = np.ascontiguousarray(image.copy())
    h, w = out.shape[:2]
    if camera is None:
        from withme.geometry.camera import CameraIntrinsics

        camera = CameraIntrinsics.from_image_size(w, h)
    in_view = [p for p in frame.persons if p.pose is not None]
    faces: list[Box2] = []
    for p in in_view:
        x, y, bw, bh = (float(v) for v in p.pose.box)  # type: ignore[union-attr]
        x0, y0 = min(max(0.0, x), float(w)), min(max(0.0, y), float(h))
        faces.append((x0, y0, max(x0, min(float(w), x + bw)), max(y0, min(float(h), y + bh))))
    pw, ph = panel_size(out, frame)
    k_panel, panel = _corner_box(_corners(w, h, pw, ph), pw, ph, faces, [], 0)
    side = map_size(out)
    map_box: Box2 | None = None
    if side:
        _, map_box = _corner_box(_corners(w, h, side, side), side, side, faces, [k_panel], 3)
    labels = draw_targets(out, frame, camera)
    for p, face in zip(in_view, faces, strict=True):
        draw_head(out, p.pose, camera, fov, bool(p.focus), full=overlay == "full")
        colour = FOCUS_COLOUR if p.focus else CONE_COLOUR
        cv2.rectangle(out, (round(face[0]), round(face[1])), (round(face[2]), round(face[3])),
                      colour, 1)
        labels.append(Label(f"{p.name}: {_focus_text(p.targets)}",
                            ((face[0] + face[2]) / 2, face[1]), colour, 2.0))
    font = cv2.FONT_HERSHEY_SIMPLEX
    sizes = []
    for lab in labels:
        (tw, th), base = cv2.getTextSize(lab.text, font, FONT_SCALE, 1)
        sizes.append((min(tw + 8, w), th + base + 6))
    obstacles = [*faces, panel, *([map_box] if map_box else [])]
    places = place_labels([lab.anchor for lab in labels], sizes, image_bounds(w, h),
                          obstacles, priorities=[lab.priority for lab in labels])
    shown = [(lab, place) for lab, place in zip(labels, places, strict=True)
             # no room for a target's name: its marker stays, its name is on the map
             if place.clear or lab.priority >= 2]
    for lab, place in shown:  # leader lines first: under the panel, the map and the labels
        if place.leader is not None:
            cv2.line(out, _pt(np.asarray(lab.anchor)), _pt(np.asarray(place.leader)),
                     lab.colour, 1, cv2.LINE_AA)
    if map_box is not None:
        draw_map(out, frame, scene, fov, origin=(round(map_box[0]), round(map_box[1])))
    draw_panel(out, frame, (round(panel[0]), round(panel[1])), (pw, ph))
    placed: list[tuple[str, Box2, tuple[float, float] | None]] = []
    for lab, place in shown:
        x0, y0, x1, y1 = (round(v) for v in place.box)
        cv2.rectangle(out, (x0, y0), (x1 - 1, y1 - 1), LABEL_BACK, -1)
        cv2.putText(out, lab.text, (x0 + 4, y1 - 6), font, FONT_SCALE, lab.colour, 1,
                    cv2.LINE_AA)
        placed.append((lab.text, place.box, place.leader))
    return out, FrameLayout(faces, panel, map_box, placed)


def draw_track_frame(
    image: Image, frame: TrackFrame, scene: Scene, camera: Any = None, fov: float = DEFAULT_FOV,
    overlay: str = "minimal",
) -> Image:
    """An annotated copy of ``image`` (BGR): every person's head, cone and label, the
    targets, the map, W and the legend (:func:`annotate_frame`). ``camera``: the intrinsics
    (default: from the image size, the uncalibrated default of :mod:`withme.geometry.camera`);
    ``fov`` the cone's aperture, degrees; ``overlay`` ``minimal`` or ``full``."""
    return annotate_frame(image, frame, scene, camera, fov, overlay)[0]
