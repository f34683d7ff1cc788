"""Checking a scene against the people of a run: is each target where people look?

The material is one row per person and frame with a face: the head pose ``T_camera_face``
(face frame x forward, y left, z up; camera optical frame z forward, x right, y down;
metres), the gaze direction where the attention model gives one (optical frame, unit), and
the scene targets in that person's focus; and the scene's targets in the optical frame at
each frame. :class:`CheckRecorder` gathers it from the frames of a run (as a
:class:`~withme.pipeline.outputs.FrameSink`: :class:`SceneCheckSink`) or from a pose table and its
:func:`~withme.pipeline.attend.attend` result (:func:`check_pose_table`).

Per target (:class:`TargetCheck`): the share of rows with a face that have it in focus
(pooled and per person), the share of frames it is *in view* (its origin projects into the
image, pinhole model: the camera's distortion is left out) and, of those, *occluded* (the
line of sight from the camera to its origin meets a nearer sized target or a person's head:
a sphere of :data:`~withme.pipeline.online.HEAD_RADIUS` m centred
:data:`~withme.pipeline.online.HEAD_CENTRE_BEHIND` m behind the sellion); its distance and angular
radius (degrees; ``asin(r / d)``, ``r`` the sphere's radius or the box's half diagonal)
from each person, medians over their rows.

Per person (:class:`PersonCheck`): the head's (and gaze's) pan and tilt (degrees) in the
person frame of :mod:`withme.attention.eyehead` (x from the head horizontally toward the camera,
z up), each target's direction and tolerance (the model's tolerance plus the angular
radius) in the same frame, and the share of rows whose gaze (the head's axis for the
paper's model) misses every target by more than its tolerance (the other people of the
frame count as targets, with the default tolerance).

Warnings (:func:`SceneCheck.warnings`), each with what to do:

* a target in focus on more than :data:`ALWAYS_IN_FOCUS` of the rows with a face (a scene
  that answers the same whatever people do), or on none, once there are at least
  :data:`MIN_ROWS_TO_WARN` rows;
* a person whose gaze misses every target on more than :data:`MOSTLY_OUTSIDE` of their
  rows (at least :data:`MIN_ROWS_TO_WARN` rows);
* a target behind the camera's image plane that is also behind every person (more than
  90 degrees from their median head direction): nobody can look at it without turning round;
* a target that holds a person's head (the sellion inside its shape, or its origin inside
  the head's sphere) on more than half of that person's rows.

Only numpy (the figures: :mod:`withme.fitting.figures`).
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from withme.attention.eyehead import EyeHeadModel, gaze_rows, pan_tilt, person_frame
from withme.attention.models import AttentionSettings, bounding_radius
from withme.errors import InputFileError, WithmeError, WithmeWarning
from withme.geometry.scene import Box, Scene, SceneView, Sphere
from withme.pipeline.online import HEAD_CENTRE_BEHIND, HEAD_RADIUS

if TYPE_CHECKING:
    from withme.data.config import StudyConfig
    from withme.data.poses import PoseTable
    from withme.geometry.camera import CameraIntrinsics
    from withme.pipeline.attend import AttendResult
    from withme.pipeline.online import TrackFrame

FloatArray = NDArray[np.float64]

#: A target in focus on more than this share of the rows with a face is reported.
ALWAYS_IN_FOCUS = 0.90
#: A person whose gaze misses every target on more than this share of rows is reported.
MOSTLY_OUTSIDE = 0.50
#: "Nearly always", "never in focus" and "mostly outside" need at least this many rows
#: with a face (four seconds at 25 fps): a shorter run says little about a scene.
MIN_ROWS_TO_WARN = 100
#: A target holding a person's head on more than this share of their rows is reported.
INSIDE_SHARE = 0.5
#: The files of a check in a session folder.
CHECK_CSV = "scene_check.csv"
CHECK_JSON = "scene_check.json"
CSV_COLUMNS = ("target", "label", "person", "rows", "focus_pct", "in_view_pct",
               "occluded_pct", "distance_m", "angular_radius_deg", "tolerance_deg")


@dataclass(frozen=True, eq=False)
class CheckRows:
    """The material of a check (see the module docstring).

    Per row (``n``): ``t`` seconds, ``frame`` the index of its frame in ``frame_t``,
    ``person`` the name, ``rotation`` (n, 3, 3) and ``position`` (n, 3) ``T_camera_face``,
    ``gaze`` (n, 3) unit optical directions (NaN rows: no gaze model), ``focus`` (n, k)
    whether each scene target is in the row's focus. Per frame (``f``): ``frame_t``,
    ``target_positions`` (f, k, 3) and ``target_rotations`` (f, k, 3, 3) ``T_optical_target``.
    ``image_size``: (width, height) pixels, when known.
    """

    t: FloatArray
    frame: NDArray[np.int64]
    person: tuple[str, ...]
    rotation: FloatArray
    position: FloatArray
    gaze: FloatArray
    focus: NDArray[np.bool_]
    frame_t: FloatArray
    target_positions: FloatArray
    target_rotations: FloatArray
    image_size: tuple[int, int] | None = None

    def __len__(self) -> int:
        return int(self.t.size)


class CheckRecorder:
    """Gathers :class:`CheckRows` frame by frame (:meth:`add`), for ``scene``'s targets."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.targets = scene.targets
        self._index: dict[tuple[str, ...], list[int]] = {}
        self._rows: list[tuple[float, int, str, FloatArray, FloatArray, FloatArray, list[bool]]]
        self._rows = []
        self._frames: list[tuple[float, int]] = []  # (t, index into _views)
        self._views: list[tuple[FloatArray, FloatArray]] = []  # distinct target poses
        self._view_of: dict[bytes, int] = {}
        self.image_size: tuple[int, int] | None = None

    def add(
        self,
        t: float,
        view: SceneView,
        people: Iterable[tuple[str, Any, Any, Iterable[str], Any]],
        image_size: tuple[int, int] | None = None,
    ) -> None:
        """One frame at ``t`` s: ``view`` (the scene's targets, maybe with people's heads,
        in the optical frame) and its people, each ``(name, rotation, translation,
        focus target names, gaze direction or None)``."""
        idx = self._index.get(view.names)
        if idx is None:
            idx = self._index[view.names] = [view.names.index(n) for n in self.targets]
        f = len(self._frames)
        pos, rot = view.positions[idx], view.rotations[idx]
        key = pos.tobytes() + rot.tobytes()
        v = self._view_of.get(key)
        if v is None:
            v = self._view_of[key] = len(self._views)
            self._views.append((pos, rot))
        self._frames.append((float(t), v))
        if image_size is not None:
            self.image_size = (int(image_size[0]), int(image_size[1]))
        nan = np.full(3, np.nan)
        for name, rot, pos, focus, gaze in people:
            focused = set(focus)
            self._rows.append((
                float(t), f, str(name), np.asarray(rot, dtype=np.float64).reshape(3, 3),
                np.asarray(pos, dtype=np.float64).reshape(3),
                nan if gaze is None else np.asarray(gaze, dtype=np.float64).reshape(3),
                [n in focused for n in self.targets],
            ))

    def add_frame(self, frame: TrackFrame) -> None:
        """A frame of a run (:class:`~withme.pipeline.online.TrackFrame`): the people in view."""
        size = None
        if frame.image is not None:
            size = (int(frame.image.shape[1]), int(frame.image.shape[0]))
        elif frame.camera is not None and getattr(frame.camera, "width", 0) > 0:
            size = (int(frame.camera.width), int(frame.camera.height))
        people = [
            (p.name, p.pose.rotation, p.pose.translation,
             p.focus.targets if p.focus is not None else (),
             None if p.gaze is None else p.gaze.direction)
            for p in frame.persons if p.pose is not None
        ]
        self.add(frame.t, frame.view, people, size)

    def rows(self) -> CheckRows:
        """Everything added so far."""
        k = len(self.targets)
        r = self._rows
        views = np.array([v[0] for v in self._views]).reshape(-1, k, 3)
        turns = np.array([v[1] for v in self._views]).reshape(-1, k, 3, 3)
        which = np.array([f[1] for f in self._frames], dtype=np.int64)
        frame_t = np.array([f[0] for f in self._frames], dtype=np.float64)
        return CheckRows(
            np.array([x[0] for x in r], dtype=np.float64),
            np.array([x[1] for x in r], dtype=np.int64), tuple(x[2] for x in r),
            np.array([x[3] for x in r]).reshape(-1, 3, 3),
            np.array([x[4] for x in r]).reshape(-1, 3),
            np.array([x[5] for x in r]).reshape(-1, 3),
            np.array([x[6] for x in r], dtype=bool).reshape(-1, k),
            frame_t, views[which] if len(which) else np.zeros((0, k, 3)),
            turns[which] if len(which) else np.zeros((0, k, 3, 3)), self.image_size)


@dataclass(frozen=True)
class TargetCheck:
    """One target (see the module docstring): shares in [0, 1] (NaN: not known), per-person
    medians of distance (m), angular radius and tolerance (degrees)."""

    name: str
    label: str
    rows: int
    focus: float
    focus_by_person: Mapping[str, float]
    in_view: float
    occluded: float
    behind_camera: float
    distance: Mapping[str, float]
    angular_radius: Mapping[str, float]
    tolerance: Mapping[str, float]
    holds_head: Mapping[str, float]
    behind_person: Mapping[str, bool]


@dataclass(frozen=True, eq=False)
class PersonCheck:
    """One person: ``rows`` with a face; ``frame`` the pan/tilt frame (3x3, optical);
    ``head`` and ``gaze`` (rows, 2) pan and tilt (degrees; ``gaze`` ``None`` without a gaze
    model); ``targets``: each target's median (pan, tilt); ``tolerance``: each target's
    tolerance plus angular radius, degrees; ``outside``: the share of rows whose gaze (the
    head's axis without a gaze model) misses every target; ``uses``: ``"gaze"`` or ``"head"``;
    ``people`` and ``people_tolerance``: the same for the other people's heads (median over
    the frames they share)."""

    name: str
    rows: int
    frame: FloatArray
    head: FloatArray
    gaze: FloatArray | None
    targets: Mapping[str, tuple[float, float]]
    tolerance: Mapping[str, float]
    outside: float
    uses: str
    people: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    people_tolerance: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class SceneCheck:
    """The check of one scene on one run."""

    scene: str
    model: str
    frames: int
    rows: int
    targets: tuple[TargetCheck, ...]
    persons: tuple[PersonCheck, ...]
    warnings: tuple[str, ...] = field(default=())

    def table(self) -> list[dict[str, str]]:
        """The rows of ``scene_check.csv`` (:data:`CSV_COLUMNS`): per target, one row for all
        people (``person`` ``all``) and one per person; percentages, empty when unknown."""
        out = []
        for tc in self.targets:
            base = {"target": tc.name, "label": tc.label, "in_view_pct": _pct(tc.in_view),
                    "occluded_pct": _pct(tc.occluded)}
            out.append({**base, "person": "all", "rows": str(tc.rows), "focus_pct": _pct(tc.focus),
                        "distance_m": "", "angular_radius_deg": "", "tolerance_deg": ""})
            for p in self.persons:
                out.append({**base, "person": p.name, "rows": str(p.rows),
                            "focus_pct": _pct(tc.focus_by_person.get(p.name, math.nan)),
                            "distance_m": _num(tc.distance.get(p.name, math.nan), 3),
                            "angular_radius_deg": _num(tc.angular_radius.get(p.name, math.nan)),
                            "tolerance_deg": _num(tc.tolerance.get(p.name, math.nan))})
        return out

    def to_json(self) -> dict[str, Any]:
        """Everything but the per-row angles, JSON-ready (NaN as ``null``)."""
        def clean(v: Any) -> Any:
            if isinstance(v, float):
                return None if math.isnan(v) else round(v, 6)
            if isinstance(v, Mapping):
                return {str(k): clean(x) for k, x in v.items()}
            if isinstance(v, list | tuple):
                return [clean(x) for x in v]
            return v

        return clean({
            "scene": self.scene, "model": self.model, "frames": self.frames, "rows": self.rows,
            "thresholds": {"always_in_focus": ALWAYS_IN_FOCUS, "mostly_outside": MOSTLY_OUTSIDE,
                           "min_rows_to_warn": MIN_ROWS_TO_WARN,
                           "inside_share": INSIDE_SHARE},
            "targets": [{
                "name": t.name, "label": t.label, "rows": t.rows, "focus": t.focus,
                "focus_by_person": dict(t.focus_by_person), "in_view": t.in_view,
                "occluded": t.occluded, "behind_camera": t.behind_camera,
                "distance_m": dict(t.distance), "angular_radius_deg": dict(t.angular_radius),
                "tolerance_deg": dict(t.tolerance), "holds_head": dict(t.holds_head),
            } for t in self.targets],
            "persons": [{
                "name": p.name, "rows": p.rows, "outside": p.outside, "uses": p.uses,
                "targets_pan_tilt_deg": {k: list(v) for k, v in p.targets.items()},
                "tolerance_deg": dict(p.tolerance),
                "people_pan_tilt_deg": {k: list(v) for k, v in p.people.items()},
                "people_tolerance_deg": dict(p.people_tolerance),
            } for p in self.persons],
            "warnings": list(self.warnings),
        })

    def summary(self) -> str:
        """A few lines for the end of a run: per target focus / in view / occluded."""
        lines = [f"scene check ({self.scene}, {self.rows} rows with a face): "
                 "target: in focus, in view, occluded"]
        for t in self.targets:
            lines.append(f"  {t.name}: {_pct(t.focus) or '-'} %, {_pct(t.in_view) or '?'} %, "
                         f"{_pct(t.occluded) or '?'} %")
        return "\n".join(lines)

    def write(self, folder: str | Path) -> list[Path]:
        """``scene_check.csv`` and ``scene_check.json`` in ``folder``."""
        out = Path(folder)
        out.mkdir(parents=True, exist_ok=True)
        csv_path, json_path = out / CHECK_CSV, out / CHECK_JSON
        with csv_path.open("w", encoding="utf-8", newline="") as f:
            w = csv.DictWriter(f, CSV_COLUMNS, lineterminator="\n")
            w.writeheader()
            w.writerows(self.table())
        json_path.write_text(json.dumps(self.to_json(), indent=1) + "\n", encoding="utf-8")
        return [csv_path, json_path]

    def warn(self) -> None:
        """Each warning as a :class:`~withme.errors.WithmeWarning`."""
        for text in self.warnings:
            warnings.warn(text, WithmeWarning, stacklevel=2)


def _pct(share: float) -> str:
    return "" if share is None or math.isnan(share) else f"{100.0 * share:.1f}"


def _num(value: float, digits: int = 1) -> str:
    return "" if math.isnan(value) else f"{value:.{digits}f}"


def _median(values: FloatArray) -> float:
    return float(np.median(values)) if values.size else math.nan


def _hidden_by_sphere(targets: FloatArray, centres: FloatArray, radius: float) -> FloatArray:
    """(k,) whether the segment camera -> each target (k, 3) meets any sphere (m, 3) before
    reaching the target (a camera inside a sphere sees through it)."""
    if not len(centres):
        return np.zeros(len(targets), dtype=bool)
    a = np.einsum("kj,kj->k", targets, targets)[:, None]
    b = -2.0 * targets @ centres.T
    c = (np.einsum("mj,mj->m", centres, centres) - radius**2)[None, :]
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        s = (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a)
    hit = (disc >= 0) & (c > 0) & (s >= 0) & (s < 1 - 1e-9)
    return np.asarray(hit.any(axis=1))


def _hidden_by_targets(positions: FloatArray, rotations: FloatArray,
                       shapes: Sequence[object]) -> FloatArray:
    """(k,) whether each target's origin is hidden from the camera by another sized
    target (the test of :mod:`withme.attention.cone`'s occlusion, seen from the camera)."""
    from withme.attention.cone import _ray_hits

    k = len(shapes)
    out = np.zeros(k, dtype=bool)
    for i in range(k):
        for j in range(k):
            if i != j and isinstance(shapes[j], Sphere | Box):
                s = _ray_hits(shapes[j], rotations[j], positions[j], positions[i])  # type: ignore[arg-type]
                if s < 1 - 1e-9:
                    out[i] = True
                    break
    return out


def _holds(shape: object, rot: FloatArray, centre: FloatArray, points: FloatArray) -> FloatArray:
    """(n,) whether points (n, 3, optical) lie inside ``shape`` at (rot (n, 3, 3), centre
    (n, 3)); a point target holds nothing."""
    local = np.einsum("nji,nj->ni", rot, points - centre)
    if isinstance(shape, Sphere):
        return np.asarray(np.linalg.norm(local, axis=1) <= shape.radius)
    if isinstance(shape, Box):
        return np.asarray(np.all(np.abs(local) <= shape.half, axis=1))
    return np.zeros(len(points), dtype=bool)


def _on_someone(frame: NDArray[np.int64], position: FloatArray, gaze: FloatArray,
                centres: FloatArray, tolerance: float) -> NDArray[np.bool_]:
    """(n,) whether each row's gaze is on another person of its frame (their head a sphere
    of :data:`~withme.pipeline.online.HEAD_RADIUS` m, the default ``tolerance`` in degrees): people
    are targets for each other."""
    out = np.zeros(len(frame), dtype=bool)
    if not len(frame):
        return out
    order = np.argsort(frame, kind="stable")
    cuts = np.flatnonzero(np.diff(frame[order])) + 1
    for group in np.split(order, cuts):
        if len(group) < 2:
            continue
        d = centres[group][None, :, :] - position[group][:, None, :]  # row -> other head
        dist = np.linalg.norm(d, axis=2)
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.einsum("abj,aj->ab", d, gaze[group]) / dist
            size = np.degrees(np.arcsin(np.minimum(1.0, HEAD_RADIUS / dist)))
        on = np.degrees(np.arccos(np.clip(cos, -1, 1))) <= tolerance + size
        np.fill_diagonal(on, False)
        out[group] = on.any(axis=1)
    return out


def _others(rows: CheckRows, centres: FloatArray, person: str, frame: FloatArray,
            tolerance: float) -> tuple[dict[str, tuple[float, float]], dict[str, float]]:
    """The median pan and tilt (degrees, in ``frame``) of the other people's heads seen from
    ``person``, over the frames they share, and their tolerance plus angular radius."""
    by_frame: dict[int, dict[str, int]] = {}
    for i, (f, name) in enumerate(zip(rows.frame.tolist(), rows.person, strict=True)):
        by_frame.setdefault(f, {})[name] = i
    pairs: dict[str, list[tuple[int, int]]] = {}
    for members in by_frame.values():
        me = members.get(person)
        if me is None:
            continue
        for name, i in members.items():
            if name != person:
                pairs.setdefault(name, []).append((me, i))
    where, tol = {}, {}
    for name, ij in pairs.items():
        a = np.array([x[0] for x in ij])
        b = np.array([x[1] for x in ij])
        d = centres[b] - rows.position[a]
        dist = np.linalg.norm(d, axis=1)
        pt = pan_tilt(np.median(d / dist[:, None], axis=0), frame)
        where[name] = (float(pt[0]), float(pt[1]))
        size = np.degrees(np.arcsin(np.minimum(1.0, HEAD_RADIUS / np.median(dist))))
        tol[name] = float(tolerance + size)
    return where, tol


def check_rows(
    rows: CheckRows,
    scene: Scene,
    settings: AttentionSettings | None = None,
    camera: CameraIntrinsics | None = None,
) -> SceneCheck:
    """The check of ``rows`` (see the module docstring). ``camera``: the intrinsics for
    *in view* (default: the 60-degree default for ``rows.image_size``; neither: unknown)."""
    s = settings or AttentionSettings()
    names = scene.targets
    frames = [scene.frames[n] for n in names]
    labels = [f.target_label for f in frames]
    shapes = [f.shape for f in frames]
    k, n = len(names), len(rows)
    radius = np.array([bounding_radius(sh) if s.use_size else 0.0 for sh in shapes])
    tol = np.array([s.tolerance_of(nm, lab) for nm, lab in zip(names, labels, strict=True)])
    # -- the camera's view: in the image, hidden ---------------------------------------
    fpos, frot = rows.target_positions, rows.target_rotations
    nf = len(rows.frame_t)
    if camera is None and rows.image_size is not None:
        from withme.geometry.camera import CameraIntrinsics

        camera = CameraIntrinsics.from_image_size(*rows.image_size)
    elif camera is not None and rows.image_size is not None:
        if camera.width <= 0:  # a calibration without its image size: the run's
            from dataclasses import replace

            camera = replace(camera, width=rows.image_size[0], height=rows.image_size[1])
        camera = camera.scaled_to(*rows.image_size)
    in_view = np.full(k, math.nan)
    occluded = np.full(k, math.nan)
    z = fpos[..., 2] if nf else np.zeros((0, k))
    behind = (z <= 0).mean(axis=0) if nf else np.full(k, math.nan)
    if camera is not None and camera.width > 0 and nf:
        with np.errstate(divide="ignore", invalid="ignore"):
            u = camera.fx * fpos[..., 0] / z + camera.cx
            v = camera.fy * fpos[..., 1] / z + camera.cy
        seen = (z > 0) & (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height)
        hidden = np.zeros((nf, k), dtype=bool)
        cache: dict[bytes, FloatArray] = {}
        for f in range(nf):
            key = fpos[f].tobytes() + frot[f].tobytes()
            if key not in cache:
                cache[key] = _hidden_by_targets(fpos[f], frot[f], shapes)
            hidden[f] = cache[key]
        if n:
            order = np.argsort(rows.frame, kind="stable")
            bounds = np.searchsorted(rows.frame[order], np.arange(nf + 1))
            centres = rows.position - HEAD_CENTRE_BEHIND * rows.rotation[:, :, 0]
            for f in range(nf):
                members = order[bounds[f]:bounds[f + 1]]
                if len(members):
                    hidden[f] |= _hidden_by_sphere(fpos[f], centres[members], HEAD_RADIUS)
        in_view = seen.mean(axis=0)
        with np.errstate(invalid="ignore"):
            occluded = (seen & hidden).sum(axis=0) / seen.sum(axis=0)
        occluded = np.where(seen.sum(axis=0) > 0, occluded, math.nan)
    # -- each row against each target ------------------------------------------------
    head = rows.rotation[:, :, 0] if n else np.zeros((0, 3))
    has_gaze = n > 0 and bool(np.all(np.isfinite(rows.gaze)))
    gaze = rows.gaze if has_gaze else head
    tpos = fpos[rows.frame] if n else np.zeros((0, k, 3))
    trot = frot[rows.frame] if n else np.zeros((0, k, 3, 3))
    d = tpos - rows.position[:, None, :]
    dist = np.linalg.norm(d, axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = d / dist[..., None]
        ang_r = np.degrees(np.arcsin(np.minimum(1.0, radius[None, :] / dist)))
        ang_r = np.where(dist > 0, ang_r, 90.0)
    miss = np.degrees(np.arccos(np.clip(np.einsum("nkj,nj->nk", unit, gaze), -1, 1)))
    facing = np.degrees(np.arccos(np.clip(np.einsum("nkj,nj->nk", unit, head), -1, 1)))
    outside = np.all(miss > tol[None, :] + ang_r, axis=1)
    centres = rows.position - HEAD_CENTRE_BEHIND * head
    outside &= ~_on_someone(rows.frame, rows.position, gaze, centres, s.tolerance_of("", ""))
    holds = np.zeros((n, k), dtype=bool)
    for j in range(k):
        sell = _holds(shapes[j], trot[:, j], tpos[:, j], rows.position)
        near = np.linalg.norm(tpos[:, j] - centres, axis=1) <= HEAD_RADIUS
        holds[:, j] = sell | near
    people = list(dict.fromkeys(rows.person))
    pidx = {p: np.flatnonzero(np.array(rows.person) == p) for p in people}
    persons = []
    for p in people:
        ix = pidx[p]
        frame = person_frame(np.median(rows.position[ix], axis=0), s.up)
        tdir: dict[str, tuple[float, float]] = {}
        for j, nm in enumerate(names):
            pt = pan_tilt(np.median(unit[ix, j], axis=0), frame)
            tdir[nm] = (float(pt[0]), float(pt[1]))
        others, others_tol = _others(rows, centres, p, frame, s.tolerance_of("", ""))
        persons.append(PersonCheck(
            p, len(ix), frame, pan_tilt(head[ix], frame),
            pan_tilt(rows.gaze[ix], frame) if has_gaze else None,
            tdir, {nm: float(tol[j] + _median(ang_r[ix, j])) for j, nm in enumerate(names)},
            float(outside[ix].mean()), "gaze" if has_gaze else "head", others, others_tol))
    targets = []
    for j, nm in enumerate(names):
        targets.append(TargetCheck(
            nm, labels[j], n, float(rows.focus[:, j].mean()) if n else math.nan,
            {p: float(rows.focus[pidx[p], j].mean()) for p in people},
            float(in_view[j]), float(occluded[j]), float(behind[j]),
            {p: _median(dist[pidx[p], j]) for p in people},
            {p: _median(ang_r[pidx[p], j]) for p in people},
            {p: float(tol[j] + _median(ang_r[pidx[p], j])) for p in people},
            {p: float(holds[pidx[p], j].mean()) for p in people},
            {p: bool(_median(facing[pidx[p], j]) > 90.0) for p in people}))
    check = SceneCheck(scene.name, s.model, nf, n, tuple(targets), tuple(persons))
    return SceneCheck(check.scene, check.model, nf, n, check.targets, check.persons,
                      tuple(_warnings(check)))


def _warnings(check: SceneCheck) -> list[str]:
    out: list[str] = []
    n = check.rows
    if not n:
        return ["scene check: no row with a face, nothing to check"]
    for t in check.targets:
        if t.focus > ALWAYS_IN_FOCUS and n >= MIN_ROWS_TO_WARN:
            near = min(check.persons, key=lambda p: t.distance.get(p.name, math.inf))
            out.append(
                f"target {t.name!r} is in focus on nearly every frame: "
                f"{round(t.focus * n)} of {n} rows with a face ({100 * t.focus:.0f} %, "
                f"more than {100 * ALWAYS_IN_FOCUS:.0f} %). From {near.name} it is "
                f"{t.distance[near.name]:.2f} m away and "
                f"{t.angular_radius[near.name]:.0f} degrees in radius (accepted within "
                f"{t.tolerance[near.name]:.0f} degrees of the gaze), whatever they look at: "
                "check its position and size against the video with `withme scene preview`")
    never = [t.name for t in check.targets if t.focus == 0.0]
    if never and n >= MIN_ROWS_TO_WARN:
        out.append(f"never in focus in {n} rows with a face: {', '.join(never)}; if people "
                   "do look at them, their positions are off (see `withme scene preview` "
                   "and the angular maps of `withme scene check`)")
    for p in check.persons:
        if p.rows >= MIN_ROWS_TO_WARN and p.outside > MOSTLY_OUTSIDE:
            out.append(f"{p.name}'s {p.uses} direction misses every target on "
                       f"{100 * p.outside:.0f} % of their {p.rows} rows (more than "
                       f"{100 * MOSTLY_OUTSIDE:.0f} %): the scene has no target where "
                       "they look; see their angular map (`withme scene check`)")
    for t in check.targets:
        if t.behind_camera > 0.5 and t.behind_person and all(t.behind_person.values()):
            out.append(f"target {t.name!r} is behind the camera and behind every person: "
                       "nobody can look at it without turning round; check the signs of its "
                       "position (the camera's body frame: x along the optical axis, y left, "
                       "z up)")
        for person, share in t.holds_head.items():
            if share > INSIDE_SHARE:
                out.append(f"target {t.name!r} holds {person}'s head on {100 * share:.0f} % "
                           "of their rows: a person cannot look at a target they are inside; "
                           "move it away from where the people sit (or make it a seat)")
    return out


def check_pose_table(
    table: PoseTable,
    scene: Scene,
    config: StudyConfig | None = None,
    settings: AttentionSettings | None = None,
    camera: CameraIntrinsics | None = None,
    result: AttendResult | None = None,
) -> SceneCheck:
    """The check of a pose table: focus from ``result`` (``attend``'s, computed here when
    ``None``), the gaze from the eye-head model of ``settings`` (none for ``paper``).

    The focus of ``attend`` names study targets: a scene target counts as in focus when
    one of the study targets it stands for is (targets sharing a label count together).
    """
    from withme.pipeline.attend import attend
    from withme.pipeline.online import default_config, target_map

    s = settings or AttentionSettings()
    if not len(table):
        raise InputFileError(f"{table.source}: the pose table has no rows, nothing to check.")
    if result is None:
        result = attend(table, scene, config, attention=s)
    cfg = default_config(scene) if config is None else config
    stands = target_map(scene, cfg)
    keep = [i for i, tg in enumerate(result.targets) if tg is not None]
    if len(keep) != len(table) or not np.allclose(result.t[keep], np.round(table.t, 4),
                                                  atol=1e-4):
        raise WithmeError(f"{table.source}: the focus rows do not line up with the pose "
                          "rows (internal error; please report it)")
    gaze = np.full((len(table), 3), np.nan)
    if s.spec.gaze:
        model = EyeHeadModel(s.head_share, s.reference_window, s.up)
        for pid in np.unique(table.person):
            ix = np.flatnonzero(table.person == pid)
            gaze[ix] = gaze_rows(model, table.t[ix], table.rotation[ix], table.translation[ix])[1]
    # per frame: the scene's targets (one view per distinct time)
    recorder = CheckRecorder(scene)
    start = 0
    names = [result.names[i] for i in keep]
    focus = [result.targets[i] for i in keep]
    while start < len(table):
        end = start
        while end < len(table) and table.frame[end] == table.frame[start]:
            end += 1
        view = scene.view(float(table.t[start]))
        people = []
        for i in range(start, end):
            tg = set(focus[i] or ())
            in_focus = [nm for nm in scene.targets if set(stands.get(nm, ())) & tg]
            people.append((names[i], table.rotation[i], table.translation[i], in_focus,
                           gaze[i] if s.spec.gaze else None))
        recorder.add(float(table.t[start]), view, people)
        start = end
    size = None if camera is None or camera.width <= 0 else (camera.width, camera.height)
    rows = recorder.rows()
    if size is not None:
        rows = CheckRows(rows.t, rows.frame, rows.person, rows.rotation, rows.position,
                         rows.gaze, rows.focus, rows.frame_t, rows.target_positions,
                         rows.target_rotations, size)
    return check_rows(rows, scene, s, camera)


class SceneCheckSink:
    """A :class:`~withme.pipeline.outputs.FrameSink` that checks the scene on the frames of a run;
    on :meth:`close` it writes ``scene_check.csv`` and ``.json`` into ``out_dir`` (when
    given) and keeps the :class:`SceneCheck` in :attr:`check` (warn with
    :meth:`SceneCheck.warn`)."""

    def __init__(self, scene: Scene, settings: AttentionSettings | None = None,
                 camera: CameraIntrinsics | None = None,
                 out_dir: str | Path | None = None) -> None:
        self.recorder = CheckRecorder(scene)
        self.scene = scene
        self.settings = settings
        self.camera = camera
        self.out_dir = None if out_dir is None else Path(out_dir)
        self.check: SceneCheck | None = None
        self.files: list[Path] = []
        self.stop_requested = False

    def write(self, frame: TrackFrame) -> None:
        self.recorder.add_frame(frame)
        if self.camera is None and frame.camera is not None:
            self.camera = frame.camera

    def close(self) -> None:
        if self.check is not None or not self.recorder._frames:
            return
        try:
            self.check = check_rows(self.recorder.rows(), self.scene, self.settings,
                                    self.camera)
        except WithmeError as exc:  # the run's own files are complete: say so, go on
            warnings.warn(f"the scene check could not be made: {exc}", WithmeWarning,
                          stacklevel=2)
            return
        if self.out_dir is not None and self.out_dir.is_dir():
            self.files = self.check.write(self.out_dir)
