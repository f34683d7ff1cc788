"""See the scene: its targets drawn into the camera's image, from above and from the side.

:func:`preview` draws, for a few frames of an image, a video or a session folder, one
figure each (matplotlib, PNG):

* the camera image with every target projected into it (:mod:`withme.geometry.camera`'s model: the
  intrinsics, OpenCV's distortion): a box's edges, a sphere's outline, the name; the parts
  hidden from the camera by a nearer target or a person's head dashed; a target outside the
  image marked at the image's border, an arrow pointing its way, with its angle off the
  optical axis; each person's head and forward ray (red) and, where the attention model
  gives one, gaze ray (orange);
* a top view (the scene's root frame from above: x up the panel, y to the left) and a side
  view (x to the left, z up: seen from the root's +y side, as the camera sees a
  person facing it along -x) with the camera and its field of view, the targets, the seats
  (dashed), the people and their rays; a target whose tolerance (the attention model's
  plus its angular radius, from the person) holds the person's forward ray in that view
  is shaded: the region where a head pointing anywhere counts as looking at it;
* a legend.

People come from a pose table (``withme pose``, ``withme track``, OpenFace) or the
session folder given. Labels are placed by :mod:`withme.report.labels` inside their panel and
apart (:class:`~withme.fitting.figures.LabelLayer`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from withme.attention.models import AttentionSettings, bounding_radius
from withme.errors import ConfigurationError, InputFileError
from withme.fitting.figures import LabelLayer, draw_labels, new_figure, save_png, to_pixels
from withme.geometry.scene import Box, Scene, Sphere
from withme.pipeline.online import HEAD_CENTRE_BEHIND, HEAD_RADIUS

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from withme.data.poses import PoseTable
    from withme.geometry.camera import CameraIntrinsics

FloatArray = NDArray[np.float64]
#: Frames drawn from a video or a session.
PREVIEW_FRAMES = 4
#: Length of the drawn forward and gaze rays, metres.
RAY_LENGTH = 1.0
HIDDEN_EPS = 1e-6
#: Outline points are drawn when z > FRONT * sqrt(x^2 + y^2) (optical frame): within
#: about 80 degrees of the optical axis.
FRONT = 0.18
VIEWS = ("top", "side")


@dataclass
class TargetDrawing:
    """One target in the camera image: ``centre`` (pixels; ``None`` behind the camera),
    ``in_image``, the ``outline`` as pieces ``(points (m, 2) pixels, hidden)``, and for a
    target outside the image its ``border`` mark (pixels) and ``off_axis`` (degrees)."""

    name: str
    centre: FloatArray | None
    in_image: bool
    outline: list[tuple[FloatArray, bool]] = field(default_factory=list)
    border: tuple[float, float] | None = None
    off_axis: float = math.nan


@dataclass
class PreviewFrame:
    """One drawn frame: ``index``, ``t`` (s), ``image_size`` (w, h), the targets in the
    image, each person's forward ray in the image (pixels, (m, 2)), ``accepted``:
    ``(person, target, view) -> bool`` (the forward ray within the target's tolerance in
    that view), the label layers and the PNG written."""

    index: int
    t: float
    image_size: tuple[int, int]
    targets: dict[str, TargetDrawing]
    rays: dict[str, FloatArray]
    accepted: dict[tuple[str, str, str], bool]
    layers: list[LabelLayer]
    path: Path | None = None


@dataclass(frozen=True)
class _Person:
    name: str
    rotation: FloatArray  # T_camera_face
    position: FloatArray
    gaze: FloatArray | None  # unit, optical


# -- input ---------------------------------------------------------------------------------
def read_frames(source: str | Path, wanted: Sequence[int] | None,
                count: int = PREVIEW_FRAMES) -> list[tuple[int, float, NDArray[np.uint8]]]:
    """Frames ``wanted`` (indices) of an image or a video, else ``count`` of them evenly
    spread (the first frame of an image)."""
    from withme.io.video import open_source

    src = open_source(str(source))
    if wanted is None:
        total = src.frame_count or 1
        wanted = sorted({round(x) for x in np.linspace(0, max(0, total - 1), count)})
    keep = set(wanted)
    out = []
    for index, t, image in src:
        if index in keep:
            out.append((index, t, image))
        if index >= max(keep):
            break
    if not out:
        raise InputFileError(f"{source}: none of the frames {sorted(keep)[:8]} could be read.")
    return out


def _pose_frames(table: PoseTable, count: int) -> list[int]:
    frames = np.unique(table.frame)
    pick = np.linspace(0, len(frames) - 1, min(count, len(frames)))
    return sorted({int(frames[round(i)]) for i in pick})


def _people(table: PoseTable | None, index: int, gaze: FloatArray | None) -> list[_Person]:
    if table is None:
        return []
    from withme.pipeline.online import person_name

    rows = np.flatnonzero(table.frame == index)
    return [_Person(person_name(int(table.person[i])), table.rotation[i], table.translation[i],
                    None if gaze is None else gaze[i]) for i in rows]


def _gaze(table: PoseTable | None, settings: AttentionSettings) -> FloatArray | None:
    """The gaze of every row from the eye-head model (``None`` for the paper's model)."""
    if table is None or not settings.spec.gaze:
        return None
    from withme.attention.eyehead import EyeHeadModel, gaze_rows

    model = EyeHeadModel(settings.head_share, settings.reference_window, settings.up)
    out = np.full((len(table), 3), np.nan)
    for pid in np.unique(table.person):
        ix = np.flatnonzero(table.person == pid)
        out[ix] = gaze_rows(model, table.t[ix], table.rotation[ix], table.translation[ix])[1]
    return out


# -- geometry --------------------------------------------------------------------------------
def _box_edges(half: FloatArray, n: int = 24) -> list[FloatArray]:
    corners = [np.array([x, y, z]) * half for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    s = np.linspace(0, 1, n)[:, None]
    return [corners[i] + s * (corners[j] - corners[i]) for i in range(8) for j in range(i + 1, 8)
            if bin(i ^ j).count("1") == 1]


def _outline_3d(shape: object, pos: FloatArray, rot: FloatArray) -> list[FloatArray]:
    """Curves (m, 3; optical) outlining a target as the camera sees it."""
    if isinstance(shape, Box):
        return [pos + e @ rot.T for e in _box_edges(shape.half)]
    if isinstance(shape, Sphere):
        d = float(np.linalg.norm(pos))
        if d <= shape.radius:
            return []
        u = pos / d
        a = np.cross(u, [0.0, 1.0, 0.0] if abs(u[1]) < 0.9 else [1.0, 0.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(u, a)
        r2 = shape.radius**2 / d**2
        centre = pos * (1 - r2)
        rr = shape.radius * math.sqrt(1 - r2)
        phi = np.linspace(0, 2 * math.pi, 97)
        return [centre + rr * (np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b)]
    return []


def _hidden(points: FloatArray, occluders: list[tuple[object, FloatArray, FloatArray]]
            ) -> NDArray[np.bool_]:
    """Whether each point (n, 3; optical) is hidden from the camera by an occluder
    ``(shape, rotation, centre)``."""
    from withme.attention.cone import _ray_hits

    out = np.zeros(len(points), dtype=bool)
    for i, p in enumerate(points):
        for shape, rot, centre in occluders:
            if _ray_hits(shape, rot, centre, p) < 1 - HIDDEN_EPS:  # type: ignore[arg-type]
                out[i] = True
                break
    return out


def _runs(flags: NDArray[np.bool_]) -> list[tuple[int, int, bool]]:
    """Runs ``(start, end, flag)`` (end inclusive of the next run's first point, so that
    drawn pieces join)."""
    out = []
    start = 0
    for i in range(1, len(flags) + 1):
        if i == len(flags) or flags[i] != flags[start]:
            out.append((start, min(i, len(flags) - 1), bool(flags[start])))
            start = i
    return out


def project(points: FloatArray, camera: CameraIntrinsics) -> FloatArray:
    """Pixels (n, 2) of optical-frame points (n, 3; z > 0) through the camera's model."""
    from withme.pipeline.draw import _project

    return _project(points, camera)


def _border_point(direction: FloatArray, camera: CameraIntrinsics, w: int, h: int,
                  inset: float = 14.0) -> tuple[float, float]:
    """Where the ray from the principal point along ``direction`` (pixels) leaves the image
    shrunk by ``inset``."""
    cx = min(max(camera.cx, inset), w - inset)
    cy = min(max(camera.cy, inset), h - inset)
    dx, dy = float(direction[0]), float(direction[1])
    s = math.inf
    if dx > 1e-12:
        s = min(s, (w - inset - cx) / dx)
    elif dx < -1e-12:
        s = min(s, (inset - cx) / dx)
    if dy > 1e-12:
        s = min(s, (h - inset - cy) / dy)
    elif dy < -1e-12:
        s = min(s, (inset - cy) / dy)
    if not math.isfinite(s):
        return cx, h - inset
    return cx + s * dx, cy + s * dy


def _project_targets(scene: Scene, t: float, people: list[_Person], camera: CameraIntrinsics,
                     w: int, h: int) -> dict[str, TargetDrawing]:
    view = scene.view(t)
    occ: list[tuple[object, FloatArray, FloatArray]] = [
        (Sphere(HEAD_RADIUS), np.eye(3), p.position - HEAD_CENTRE_BEHIND * p.rotation[:, 0])
        for p in people]
    out = {}
    for k, name in enumerate(view.names):
        pos, rot, shape = view.positions[k], view.rotations[k], view.shapes[k]
        others = occ + [(view.shapes[j], view.rotations[j], view.positions[j])
                        for j in range(len(view.names))
                        if j != k and isinstance(view.shapes[j], Sphere | Box)]
        centre = project(pos[None], camera)[0] if pos[2] > 1e-3 else None
        inside = bool(centre is not None and 0 <= centre[0] < w and 0 <= centre[1] < h)
        drawing = TargetDrawing(name, centre, inside)
        for curve in _outline_3d(shape, pos, rot):
            # in front of the camera and within about 80 degrees of its axis (beyond, a
            # lens model folds points back into the image)
            front = curve[:, 2] > FRONT * np.hypot(curve[:, 0], curve[:, 1]) + 0.02
            for a, b, ok in _runs(front):
                if not ok or b - a < 1:
                    continue
                piece = curve[a:b + 1]
                px = project(piece, camera)
                hid = _hidden(piece, others)
                for c, d, flag in _runs(hid):
                    if d > c:
                        drawing.outline.append((px[c:d + 1], flag))
        if not inside:
            vec = np.array([camera.fx * pos[0], camera.fy * pos[1]])
            if pos[2] > 1e-3 and centre is not None:
                vec = centre - np.array([camera.cx, camera.cy])
            if float(np.hypot(*vec)) < 1e-9:
                vec = np.array([0.0, 1.0])
            drawing.border = _border_point(vec, camera, w, h)
            drawing.off_axis = math.degrees(math.atan2(math.hypot(pos[0], pos[1]), pos[2]))
        out[name] = drawing
    return out


# -- the views from above and from the side ----------------------------------------------------
def _plane(points: FloatArray, view: str) -> FloatArray:
    """Root-frame points (n, 3) on a panel (n, 2): top: (-y, x); side: (-x, z)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if view == "top":
        return np.column_stack([-p[:, 1], p[:, 0]])
    return np.column_stack([-p[:, 0], p[:, 2]])


def _hull(points: FloatArray) -> FloatArray:
    """The convex hull (m, 2) of 2-D points (monotone chain), closed."""
    pts = sorted({(round(float(x), 9), round(float(y), 9)) for x, y in points})
    if len(pts) < 3:
        return np.array(pts + pts[:1], dtype=np.float64)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    ring = lower[:-1] + upper[:-1]
    return np.array([*ring, ring[0]], dtype=np.float64)


def _footprint(shape: object, t_root: Any, view: str) -> FloatArray:
    """The outline (m, 2) of a shape placed at ``T_root_frame`` on a panel."""
    if isinstance(shape, Box):
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)],
                           dtype=np.float64) * shape.half
        return _hull(_plane(t_root.apply(corners), view))
    r = shape.radius if isinstance(shape, Sphere) else 0.02
    c = _plane(t_root.translation[None], view)[0]
    phi = np.linspace(0, 2 * math.pi, 49)
    return np.column_stack([c[0] + r * np.cos(phi), c[1] + r * np.sin(phi)])


def _angle2(v: FloatArray) -> float:
    return math.atan2(float(v[1]), float(v[0]))


def _draw_view(ax: Axes, view: str, scene: Scene, t: float, people: list[_Person],
               camera: CameraIntrinsics, settings: AttentionSettings,
               accepted: dict[tuple[str, str, str], bool]) -> LabelLayer:
    from matplotlib.patches import Polygon, Wedge

    t_ro = scene.optical_from_root(t).inverse()  # T_root_optical
    cam = scene.transform("camera", t)
    pts: list[FloatArray] = [_plane(cam.translation[None], view)]
    anchors: list[tuple[float, float]] = []
    texts, colours = [], []
    # the camera and its field of view
    c2 = _plane(cam.translation[None], view)[0]
    half_w = math.atan2(camera.width / 2.0, camera.fx) if camera.width else math.radians(30)
    half_h = math.atan2(camera.height / 2.0, camera.fy) if camera.height else math.radians(20)
    spread = half_w if view == "top" else half_h
    axis = cam.apply_vector([1.0, 0.0, 0.0])
    side = cam.apply_vector([0.0, 1.0, 0.0] if view == "top" else [0.0, 0.0, 1.0])
    for sign in (-1, 1):
        edge = math.cos(spread) * axis + sign * math.sin(spread) * side
        e2 = _plane((cam.translation + 0.6 * edge)[None], view)[0]
        ax.plot([c2[0], e2[0]], [c2[1], e2[1]], color="tab:blue", lw=0.7, ls=":")
    a2 = _plane((cam.translation + 0.15 * axis)[None], view)[0]
    ax.annotate("", xy=a2, xytext=c2, arrowprops={"arrowstyle": "->", "color": "tab:blue"})
    ax.plot([c2[0]], [c2[1]], marker="^", color="tab:blue", ms=8)
    anchors.append((float(c2[0]), float(c2[1])))
    texts.append("camera")
    colours.append("tab:blue")
    # seats
    for name in scene.seats:
        fr = scene.frames[name]
        ring = _footprint(fr.shape, scene.transform(name, t), view)
        ax.add_patch(Polygon(ring, closed=True, fill=False, ls="--", ec="tab:purple", lw=0.8))
        pts.append(ring)
    # targets
    centres: dict[str, FloatArray] = {}
    for name in scene.targets:
        fr = scene.frames[name]
        t_rt = scene.transform(name, t)
        ring = _footprint(fr.shape, t_rt, view)
        ax.add_patch(Polygon(ring, closed=True, fc="#dddddd", ec="dimgray", lw=0.8, alpha=0.9))
        pts.append(ring)
        centres[name] = t_rt.translation
        c = _plane(t_rt.translation[None], view)[0]
        anchors.append((float(c[0]), float(c[1])))
        texts.append(name)
        colours.append("dimgray")
    # people, their rays and the tolerance of the targets that hold the forward ray
    for p in people:
        head = t_ro.apply(p.position)
        fwd = t_ro.apply_vector(p.rotation[:, 0])
        h2 = _plane(head[None], view)[0]
        f2 = _plane((head + RAY_LENGTH * fwd)[None], view)[0]
        pts.append(np.array([h2]))
        ray_angle = _angle2(f2 - h2)
        for name, centre in centres.items():
            fr = scene.frames[name]
            d = centre - head
            dist = float(np.linalg.norm(d))
            r = bounding_radius(fr.shape) if settings.use_size else 0.0
            tol = settings.tolerance_of(name, fr.target_label) + (
                math.degrees(math.asin(min(1.0, r / dist))) if dist > 0 else 90.0)
            d2 = _plane(centre[None], view)[0] - h2
            if float(np.hypot(*d2)) < 1e-9:
                ok = True
            else:
                miss = abs((math.degrees(ray_angle - _angle2(d2)) + 180.0) % 360.0 - 180.0)
                ok = miss <= tol
            accepted[(p.name, name, view)] = ok
            if ok:
                mid = math.degrees(_angle2(d2))
                ax.add_patch(Wedge(tuple(h2), RAY_LENGTH, mid - tol, mid + tol,
                                   fc="tab:green", alpha=0.12, ec="none"))
        ax.plot([h2[0], f2[0]], [h2[1], f2[1]], color="tab:red", lw=1.2)
        if p.gaze is not None:
            g = t_ro.apply_vector(p.gaze)
            g2 = _plane((head + RAY_LENGTH * g)[None], view)[0]
            ax.plot([h2[0], g2[0]], [h2[1], g2[1]], color="darkorange", lw=1.0)
        ax.plot([h2[0]], [h2[1]], marker="o", color="black", ms=5)
        anchors.append((float(h2[0]), float(h2[1])))
        texts.append(p.name)
        colours.append("black")
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 0.3)) * 0.6 + 0.1
    mid2 = (lo + hi) / 2
    ax.set_xlim(mid2[0] - span, mid2[0] + span)
    ax.set_ylim(mid2[1] - span, mid2[1] + span)
    ax.set_aspect("equal", adjustable="box")
    ax.tick_params(labelsize=6)
    ax.grid(True, color="#eeeeee", lw=0.5)
    if view == "top":
        ax.set_title("top view (x up, y left; m)", fontsize=8)
    else:
        ax.set_title("side view (x left, z up; m)", fontsize=8)
    px = to_pixels(ax, np.array(anchors, dtype=np.float64))
    return draw_labels(ax, view, px.tolist(), texts, colours)


def _draw_image(ax: Axes, image: NDArray[np.uint8] | None, size: tuple[int, int],
                drawings: dict[str, TargetDrawing], people: list[_Person],
                camera: CameraIntrinsics) -> tuple[LabelLayer, dict[str, FloatArray]]:
    w, h = size
    from matplotlib.patches import Rectangle

    if image is not None:
        ax.imshow(image[:, :, ::-1], extent=(-0.5, w - 0.5, h - 0.5, -0.5))
    else:
        ax.add_patch(Rectangle((-0.5, -0.5), w, h, fc="#333333"))
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xticks([])
    ax.set_yticks([])
    anchors: list[tuple[float, float]] = []
    texts, colours = [], []
    for d in drawings.values():
        colour = "yellow" if d.in_image else "orange"
        for pts, hidden in d.outline:
            ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=1.2, ls="--" if hidden else "-",
                    clip_on=True)
        if d.in_image and d.centre is not None:
            ax.plot([d.centre[0]], [d.centre[1]], marker="+", color=colour, ms=8)
            anchors.append((float(d.centre[0]), float(d.centre[1])))
            texts.append(d.name)
        elif d.border is not None:
            bx, by = d.border
            vx, vy = bx - camera.cx, by - camera.cy
            n = math.hypot(vx, vy) or 1.0
            ax.annotate("", xy=(bx + 10 * vx / n, by + 10 * vy / n),
                        xytext=(bx - 14 * vx / n, by - 14 * vy / n),
                        arrowprops={"arrowstyle": "-|>", "color": "orange", "lw": 1.5})
            anchors.append((bx - 14 * vx / n, by - 14 * vy / n))
            where = "behind the camera" if d.centre is None else "off the image"
            texts.append(f"{d.name}: {where}, {d.off_axis:.0f}° off axis")
        colours.append(colour)
    rays: dict[str, FloatArray] = {}
    obstacles = []
    for p in people:
        s = np.linspace(0, RAY_LENGTH, 60)[:, None]
        ray = p.position + s * p.rotation[:, 0]
        ray = ray[ray[:, 2] > 0.05]
        if len(ray) >= 2:
            rp = project(ray, camera)
            rays[p.name] = rp
            ax.plot(rp[:, 0], rp[:, 1], color="red", lw=1.5)
        if p.gaze is not None:
            g = p.position + s * p.gaze
            g = g[g[:, 2] > 0.05]
            if len(g) >= 2:
                gp = project(g, camera)
                ax.plot(gp[:, 0], gp[:, 1], color="darkorange", lw=1.2)
        if p.position[2] > 0.05:
            c = project(p.position[None], camera)[0]
            r = camera.fx * HEAD_RADIUS / p.position[2]
            ax.plot([c[0]], [c[1]], marker="o", color="red", ms=4)
            anchors.append((float(c[0]), float(c[1])))
            texts.append(p.name)
            colours.append("red")
            obstacles.append((c[0] - 0.8 * r, c[1] - r, c[0] + 0.8 * r, c[1] + r))
    px = to_pixels(ax, np.array(anchors, dtype=np.float64).reshape(-1, 2))
    obst_px = []
    for x0, y0, x1, y1 in obstacles:
        q = to_pixels(ax, np.array([[x0, y0], [x1, y1]]))
        obst_px.append((float(q[:, 0].min()), float(q[:, 1].min()), float(q[:, 0].max()),
                        float(q[:, 1].max())))
    layer = draw_labels(ax, "camera", px.tolist(), texts, colours, obst_px)
    return layer, rays


def _legend(ax: Axes, settings: AttentionSettings, scene: Scene) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ax.axis("off")
    handles = [
        Line2D([], [], color="yellow", lw=1.5, label="target in the image (dashed: hidden)"),
        Line2D([], [], color="orange", marker=r"$\rightarrow$", lw=0,
               label="target outside the image: its way"),
        Line2D([], [], color="red", lw=1.5, label=f"head's forward ray ({RAY_LENGTH:g} m)"),
        Line2D([], [], color="darkorange", lw=1.2, label=f"gaze ({settings.model} model)"),
        Line2D([], [], color="tab:blue", marker="^", lw=0.7, ls=":",
               label="camera, field of view"),
        Patch(fc="#dddddd", ec="dimgray", label="target"),
        Patch(fc="none", ec="tab:purple", ls="--", label="seat"),
        Patch(fc="tab:green", alpha=0.3, label="tolerance of a target holding the ray"),
    ]
    ax.legend(handles=handles, loc="center", ncol=4, fontsize=7, frameon=False,
              title=f"scene {scene.name}: tolerance {settings.tolerance_of('', '') :.0f}° + "
              "each target's angular radius", title_fontsize=8)


def draw_preview(scene: Scene, t: float, index: int, image: NDArray[np.uint8] | None,
                 size: tuple[int, int], people: list[_Person], camera: CameraIntrinsics,
                 settings: AttentionSettings, title: str = "") -> tuple[Any, PreviewFrame]:
    """One preview figure and its data (see the module docstring)."""
    w, h = size
    cam_w = 960
    cam_h = round(cam_w * h / w)
    body = max(cam_h, 760)
    fig_w, fig_h = cam_w + 560, body + 200
    fig = new_figure(fig_w, fig_h)
    ax_img = fig.add_axes((10 / fig_w, (160 + body - cam_h) / fig_h, cam_w / fig_w,
                           cam_h / fig_h))
    view_h = (body - 60) / 2
    left = (cam_w + 60) / fig_w
    col_w = 480 / fig_w
    ax_top = fig.add_axes((left, (160 + view_h + 60) / fig_h, col_w, view_h / fig_h))
    ax_side = fig.add_axes((left, 160 / fig_h, col_w, view_h / fig_h))
    ax_leg = fig.add_axes((0.01, 0.0, 0.98, 120 / fig_h))
    drawings = _project_targets(scene, t, people, camera, w, h)
    layer, rays = _draw_image(ax_img, image, size, drawings, people, camera)
    accepted: dict[tuple[str, str, str], bool] = {}
    layers = [layer]
    for ax, view in ((ax_top, "top"), (ax_side, "side")):
        layers.append(_draw_view(ax, view, scene, t, people, camera, settings, accepted))
    _legend(ax_leg, settings, scene)
    fig.suptitle(title or f"scene {scene.name} at t = {t:.2f} s (frame {index})", fontsize=9,
                 x=0.01, ha="left", y=0.995)
    return fig, PreviewFrame(index, t, size, drawings, rays, accepted, layers)


def preview(
    source: str | Path | None,
    scene: Scene,
    out: str | Path,
    poses: PoseTable | None = None,
    camera: CameraIntrinsics | None = None,
    settings: AttentionSettings | None = None,
    count: int = PREVIEW_FRAMES,
    image_size: tuple[int, int] | None = None,
    estimator: Any = None,
) -> list[PreviewFrame]:
    """Draw the preview of ``source`` (an image or a video; ``None``: a blank image of
    ``image_size``) into ``out``: ``preview.png`` for one frame, else ``preview_<k>.png``
    for ``count`` frames (those of the pose table's, evenly spread, when ``poses`` are
    given). Without ``poses``, a head-pose ``estimator`` (``estimate(image, t)``; e.g.
    :func:`withme.pipeline.track.make_estimator`) gives the people of each frame drawn (their
    head axes, without a gaze model: one frame has no history). Returns the frames drawn."""
    from withme.geometry.camera import CameraIntrinsics

    s = settings or AttentionSettings()
    wanted = _pose_frames(poses, count) if poses is not None and len(poses) else None
    if source is not None:
        frames: list[tuple[int, float, NDArray[np.uint8] | None]] = list(
            read_frames(source, wanted, count))
    else:
        if image_size is None:
            raise ConfigurationError(
                "A preview without an image needs the image size "
                "(--camera-info with width and height)."
            )
        idx = wanted or [0]
        times = {int(f): float(t) for f, t in zip(poses.frame, poses.t, strict=True)} \
            if poses is not None else {}
        frames = [(i, times.get(i, 0.0), None) for i in idx]
    gaze = _gaze(poses, s)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    drawn = []
    for k, (index, t, image) in enumerate(frames):
        size = (int(image.shape[1]), int(image.shape[0])) if image is not None else image_size
        assert size is not None
        cam = (CameraIntrinsics.from_image_size(*size) if camera is None
               else camera.scaled_to(*size))
        if poses is not None and len(poses):
            hit = np.flatnonzero(poses.frame == index)
            if len(hit):
                t = float(poses.t[hit[0]])
        people = _people(poses, index, gaze)
        if poses is None and estimator is not None and image is not None:
            people = [_Person(f"face {k + 1}", np.asarray(h.rotation, dtype=np.float64),
                              np.asarray(h.translation, dtype=np.float64), None)
                      for k, h in enumerate(estimator.estimate(image, t))]
        fig, frame = draw_preview(scene, t, index, image, size, people, cam, s)
        name = "preview.png" if len(frames) == 1 else f"preview_{k + 1}.png"
        frame.path = save_png(fig, folder / name)
        drawn.append(frame)
    return drawn
