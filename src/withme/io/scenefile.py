"""Scene files (TOML) and target trajectories (CSV).

A scene file::

    name = "my-setup"        # optional (default: the file's stem)
    root = "world"           # optional: the root frame (x forward, y left, z up; metres)

    [camera]                 # required: the camera's body frame (x = optical axis, z up)
    parent = "world"         # optional, default: the root
    position = [0.3, 0.0, 0.05]            # metres, in the parent frame
    look_at = [-0.1, 0.0, 0.35]            # orientation: look_at (x axis towards a point of
    # rpy = [0, 10, 180]                   #   the parent frame, z up), or rpy (degrees,
    # quaternion = [0, 0, 1, 0]            #   fixed axes x, y, z as in URDF), or a quaternion
                                           #   (x, y, z, w); default: the parent's axes
    [frames.table]           # helper frames (not targets): same keys as [camera]

    [targets.Robot]          # a target: same keys, plus
    parent = "table"
    position = [0.4, 0.0, 0.4]
    radius = 0.12            # optional size: a sphere of this radius (m), or
    # box = [0.2, 0.3, 0.5]  #   a box of these full sizes along the target's axes (m)
    label = "robot"          # optional: the label reported (a target or label of the study)
    tf_frame = "robot_head"  # optional: the pose comes from this TF frame at run time (ROS
                             #   node, bags), the scene's pose until TF has it
    trajectory = "robot.csv" # optional: CSV t,x,y,z[,qx,qy,qz,qw] (s, m, relative to the
                             #   parent), path relative to the scene file; interpolated

    [seats.child_chair]      # a seat: where a person sits (same keys as [camera], plus
    position = [-0.1, 0, 0.35]
    box = [0.5, 0.5, 0.6]    #   a required radius or box: the region of their head)
    role = "Child"           # optional: the role of the person seated (default: the name)

Built-in scenes (:data:`BUILTIN_SCENES`) are package data in ``withme/scenes/``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from withme.data.cells import NO_ROLE_TEXT, is_person_key
from withme.errors import ConfigurationError, WithmeError, collect
from withme.geometry.scene import (
    CAMERA,
    Box,
    Frame,
    Scene,
    Shape,
    Sphere,
    Trajectory,
    look_at_rotation,
    shapes_overlap,
)
from withme.geometry.transforms import Transform
from withme.io.files import parse_toml, read_csv, read_text

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Names of the scenes shipped with withme.
BUILTIN_SCENES: tuple[str, ...] = ("hri2016",)

_TOP = {"name", "root", "camera", "frames", "targets", "seats", "attention", "fit"}
_PERSON_KEYS = {"tolerance", "targets", "frames"}
_TARGET_FIT_KEYS = {"offset", "seconds", "offset_sd", "frames"}
_FRAME_KEYS = {"parent", "position", "look_at", "rpy", "quaternion", "trajectory"}
_TARGET_KEYS = _FRAME_KEYS | {"radius", "box", "label", "tf_frame"}
_SEAT_KEYS = _FRAME_KEYS | {"radius", "box", "role"}


#: Largest magnitude of a number of a scene (metres, degrees, quaternion components): far
#: beyond any room, small enough that no product of two overflows.
MAX_SCENE_NUMBER = 1e6


def _plausible(v: Any) -> bool:
    """A number (not a boolean) of magnitude at most :data:`MAX_SCENE_NUMBER`."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and \
        -MAX_SCENE_NUMBER <= v <= MAX_SCENE_NUMBER  # False for NaN, no float() of a huge int


def _vector(value: Any, n: int, key: str, problems: list[str]) -> list[float] | None:
    ok = isinstance(value, list) and len(value) == n and all(_plausible(v) for v in value)
    if not ok:
        problems.append(f"{key}: expected {n} numbers (each within +-{MAX_SCENE_NUMBER:g}), "
                        f"but got {value!r}")
        return None
    return [float(v) for v in value]


def read_trajectory(path: str | Path) -> Trajectory:
    """A trajectory CSV: header ``t,x,y,z`` or ``t,x,y,z,qx,qy,qz,qw`` (s, m, quaternion)."""
    p = Path(path)
    rows = read_csv(p, "Trajectory file")
    header = tuple(c.strip() for c in rows[0]) if rows else ()
    long = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")
    if header not in (long[:4], long):
        raise ConfigurationError(
            f"{p}:1: expected the header 't,x,y,z' or 't,x,y,z,qx,qy,qz,qw', got {header!r}."
        )
    problems: list[str] = []
    values: list[list[float]] = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        try:
            v = [float(c) for c in row]
        except ValueError:
            v = []
        if len(v) != len(header) or not all(_plausible(x) for x in v[1:]) or not (
            math.isfinite(v[0]) if v else False
        ):
            problems.append(f"{p}:{lineno}: expected {len(header)} finite numbers, got {row!r}")
        elif values and v[0] <= values[-1][0]:
            problems.append(f"{p}:{lineno}: time {v[0]} s does not come after {values[-1][0]} s")
        elif len(v) == 8 and math.hypot(*v[4:]) < 1e-9:
            problems.append(f"{p}:{lineno}: the quaternion is zero")
        else:
            values.append(v)
    if not problems and not values:
        problems.append(f"{p}: no samples")
    if problems:
        raise collect(problems, f"Invalid trajectory file {p}", kind=ConfigurationError)
    a = np.asarray(values, dtype=np.float64)
    return Trajectory(a[:, 0], a[:, 1:4], a[:, 4:8] if a.shape[1] == 8 else None)


def _frame(
    name: str,
    data: Any,
    key: str,
    root: str,
    base: Path | None,
    is_target: bool,
    problems: list[str],
    is_seat: bool = False,
) -> Frame | None:
    if not isinstance(data, Mapping):
        problems.append(f"[{key}]: expected a table, but got {type(data).__name__}")
        return None
    allowed = _SEAT_KEYS if is_seat else _TARGET_KEYS if is_target else _FRAME_KEYS
    for k in sorted(set(data) - allowed):
        problems.append(f"{key}.{k}: unknown key; expected some of {sorted(allowed)}")
    n0 = len(problems)
    parent = data.get("parent", root)
    if not isinstance(parent, str) or not parent:
        problems.append(f"{key}.parent: expected a frame name, but got {parent!r}")
    pos = _vector(data.get("position", [0, 0, 0]), 3, f"{key}.position", problems)
    if "position" in data and "trajectory" in data:
        problems.append(f"{key}: give either position or trajectory (which sets the position)")
    orient = [k for k in ("look_at", "rpy", "quaternion") if k in data]
    if len(orient) > 1:
        problems.append(f"{key}: give at most one of look_at, rpy, quaternion; got {orient}")
    rotation = np.eye(3)
    if "look_at" in data:
        point = _vector(data["look_at"], 3, f"{key}.look_at", problems)
        if point is not None and pos is not None:
            if np.allclose(point, pos):
                problems.append(f"{key}.look_at: the point is the frame's own position")
            else:
                rotation = look_at_rotation(pos, point)
    elif "rpy" in data:
        rpy = _vector(data["rpy"], 3, f"{key}.rpy", problems)
        if rpy is not None:
            rotation = Transform.from_rpy(*np.radians(rpy)).rotation
    elif "quaternion" in data:
        q = _vector(data["quaternion"], 4, f"{key}.quaternion", problems)
        if q is not None:
            if math.hypot(*q) < 1e-9:
                problems.append(f"{key}.quaternion: expected a non-zero quaternion (x, y, z, w)")
            else:
                rotation = Transform.from_quaternion(q).rotation
    shape: Shape | None = None
    if "radius" in data and "box" in data:
        problems.append(f"{key}: give either radius or box, not both")
    elif "radius" in data:
        r = data["radius"]
        if not _plausible(r) or r <= 0:
            problems.append(f"{key}.radius: expected a positive number of metres, but got {r!r}")
        else:
            shape = Sphere(float(r))
    elif "box" in data:
        size = _vector(data["box"], 3, f"{key}.box", problems)
        if size is not None:
            if min(size) <= 0:
                problems.append(f"{key}.box: expected three positive sizes (m), but got {size}")
            else:
                shape = Box((size[0], size[1], size[2]))
    label = data.get("label")
    if label is not None and (not isinstance(label, str) or not label.strip()):
        problems.append(f"{key}.label: expected a non-empty string, but got {label!r}")
    role: str | None = None
    if is_seat:
        raw = data.get("role", name)
        if not isinstance(raw, str) or not raw.strip() or "|" in raw or raw.strip() in (
                "?", NO_ROLE_TEXT) or is_person_key(raw.strip()):
            # '-' is no role in the tables' role column, person_<n> a person's key
            problems.append(f"{key}.role: expected a name (no '|', not '?', '-' or "
                            f"person_<n>), but got {raw!r}")
        else:
            role = raw.strip()
        if shape is None and "radius" not in data and "box" not in data:
            problems.append(f"{key}: a seat needs a region: give radius or box (m)")
    trajectory = None
    if "trajectory" in data:
        tr = data["trajectory"]
        if not isinstance(tr, str) or not tr:
            problems.append(f"{key}.trajectory: expected a CSV file name, but got {tr!r}")
        else:
            path = Path(tr) if base is None or Path(tr).is_absolute() else base / tr
            try:
                trajectory = read_trajectory(path)
            except WithmeError as exc:
                problems.append(f"{key}.trajectory: {exc}")
    if len(problems) > n0 or pos is None:
        return None
    return Frame(
        name,
        str(parent),
        Transform(rotation, np.asarray(pos, dtype=np.float64)),
        trajectory,
        is_target,
        shape,
        None if label is None else str(label).strip(),
        role,
        _tf_frame(data, key, problems),
    )


def _tf_frame(data: Any, key: str, problems: list[str]) -> str | None:
    """A target's ``tf_frame`` (a TF frame name, without a leading ``/``)."""
    value = data.get("tf_frame")
    if value is None:
        return None
    if not isinstance(value, str) or not value.strip("/ "):
        problems.append(f"{key}.tf_frame: expected a TF frame name, but got {value!r}")
        return None
    return value.strip().lstrip("/")


def _key(frame: Frame) -> str:
    if frame.name == CAMERA:
        return CAMERA
    if frame.is_seat:
        return f"seats.{frame.name}"
    return f"{'targets' if frame.is_target else 'frames'}.{frame.name}"


def _line_of(text: str | None, section: str, name: str) -> int | None:
    """The line of the table header ``[section.name]`` in the TOML text (1-based)."""
    if text is None:
        return None
    quoted = {f"[{section}.{name}]", f'[{section}."{name}"]', f"[{section}.'{name}']"}
    for k, line in enumerate(text.splitlines(), start=1):
        if line.split("#", 1)[0].strip() in quoted:
            return k
    return None


def _seat_overlaps(frames: list[Frame], root: str, source: str, text: str | None) -> list[str]:
    """Overlapping seats, as ``file:line: ...`` problems (the line of the second seat)."""
    seats = [f for f in frames if f.is_seat]
    if len(seats) < 2:
        return []
    by_name = {f.name: f for f in frames}

    def placed(name: str) -> Transform:
        out = Transform()
        node = name
        chain: list[Transform] = []
        while node != root and node in by_name and len(chain) <= len(by_name):
            chain.append(by_name[node].pose)
            node = by_name[node].parent
        for pose in reversed(chain):
            out = out @ pose
        return out

    problems = []
    for i, a in enumerate(seats):
        for b in seats[i + 1 :]:
            assert a.shape is not None and b.shape is not None
            if shapes_overlap(a.shape, placed(a.name), b.shape, placed(b.name)):
                line = _line_of(text, "seats", b.name)
                where = f"{source}:{line}: " if line is not None else ""
                problems.append(f"{where}seats.{b.name} overlaps seats.{a.name}: a head would "
                                "be in both")
    return problems


def scene_from_dict(
    data: Mapping[str, Any],
    source: str = "<dict>",
    base: Path | None = None,
    text: str | None = None,
) -> Scene:
    """Build and check a scene from parsed TOML (see the module docstring).

    ``base`` is the folder that relative trajectory paths start from; ``text`` the TOML
    text, to give problems of seats their line.
    """
    problems: list[str] = []
    for k in sorted(set(data) - _TOP):
        problems.append(f"{k}: unknown key; expected some of {sorted(_TOP)}")
    root = data.get("root", "world")
    if not isinstance(root, str) or not root:
        problems.append(f"root: expected a frame name, but got {root!r}")
        root = "world"
    frames: list[Frame] = []
    if "camera" not in data:
        problems.append("[camera]: missing (the camera's pose in the scene)")
    else:
        cam = _frame(CAMERA, data["camera"], "camera", root, base, False, problems)
        if cam is not None:
            frames.append(cam)
    for section, is_target in (("frames", False), ("targets", True), ("seats", False)):
        table = data.get(section, {})
        if not isinstance(table, Mapping):
            problems.append(f"[{section}]: expected a table, but got {type(table).__name__}")
            continue
        for name, body in table.items():
            if name == CAMERA:
                problems.append(f"{section}.{name}: '{CAMERA}' is the name of the camera frame")
                continue
            frame = _frame(name, body, f"{section}.{name}", root, base, is_target, problems,
                           is_seat=section == "seats")
            if frame is not None:
                frames.append(frame)
    roles = [f.role for f in frames if f.role is not None]
    for role in sorted({r for r in roles if roles.count(r) > 1}):
        problems.append(f"seats: role {role!r} is given to {roles.count(role)} seats; a role "
                        "names one person")
    if not problems:
        problems.extend(_seat_overlaps(frames, root, source, text))
    if not isinstance(data.get("targets"), Mapping) or not data.get("targets"):
        problems.append("[targets]: expected at least one target")
    known = {root, *(f.name for f in frames)}
    for f in frames:
        if f.parent not in known:
            problems.append(f"{_key(f)}.parent: unknown frame {f.parent!r}")
    name = data.get("name", Path(source).stem)
    fitted = _fitted_gaze(data.get("attention", {}), problems)
    fit = data.get("fit", {})
    if not isinstance(fit, Mapping):
        problems.append(f"[fit]: expected a table, but got {type(fit).__name__}")
    if problems:
        raise collect(problems, f"Invalid scene {source}", kind=ConfigurationError)
    scene = Scene(frames, root=root, name=str(name), source=source)
    scene.fitted_gaze.update(fitted)
    scene.fit_record.update(fit)
    for f in frames:  # where each seat and target is written, for later messages
        section = "seats" if f.is_seat else "targets" if f.is_target else "frames"
        line = _line_of(text, section, f.name)
        if line is not None:
            scene.lines[f.name] = line
    return scene


def _fitted_gaze(section: Any, problems: list[str]) -> dict[str, object]:
    """The ``[attention.people.NAME]`` tables (``withme scene fit``): per person a
    tolerance and, per target, an offset: :class:`withme.attention.adaptive.PersonGaze`."""
    from withme.attention.adaptive import PersonGaze

    if not isinstance(section, Mapping):
        problems.append(f"[attention]: expected a table, but got {type(section).__name__}")
        return {}
    for k in sorted(set(section) - {"people"}):
        problems.append(f"attention.{k}: unknown key; expected 'people'")
    people = section.get("people", {})
    if not isinstance(people, Mapping):
        problems.append("[attention.people]: expected a table of people")
        return {}
    out: dict[str, object] = {}
    for person, body in people.items():
        where = f"attention.people.{person}"
        if not isinstance(body, Mapping):
            problems.append(f"[{where}]: expected a table")
            continue
        for k in sorted(set(body) - _PERSON_KEYS):
            problems.append(f"{where}.{k}: unknown key; expected some of {sorted(_PERSON_KEYS)}")
        targets = body.get("targets", {})
        if not isinstance(targets, Mapping):
            problems.append(f"[{where}.targets]: expected a table of targets")
            continue
        offsets: dict[str, Any] = {}
        seconds: dict[str, Any] = {}
        for name, t in targets.items():
            tw = f"{where}.targets.{name}"
            if not isinstance(t, Mapping) or "offset" not in t:
                problems.append(f"[{tw}]: expected a table with an offset = [pan, tilt]")
                continue
            for k in sorted(set(t) - _TARGET_FIT_KEYS):
                problems.append(f"{tw}.{k}: unknown key; expected some of "
                                f"{sorted(_TARGET_FIT_KEYS)}")
            offsets[name] = t["offset"]
            if "seconds" in t:
                seconds[name] = t["seconds"]
        try:
            out[str(person)] = PersonGaze(offsets, seconds, body.get("tolerance"))
        except WithmeError as exc:
            problems.append(f"[{where}]: {exc}")
    return out


def scene_from_toml(text: str, source: str = "<toml>") -> Scene:
    """A scene from TOML text (trajectory paths relative to the working folder)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigurationError(f"Invalid TOML in scene {source}: {exc}") from None
    return scene_from_dict(data, source=source, text=text)


def read_scene(path: str | Path) -> Scene:
    """Read a scene TOML file (trajectory files are relative to its folder)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigurationError(
            f"Scene file not found: {p} (built-in scenes: {', '.join(BUILTIN_SCENES)})"
        )
    text = read_text(p, "Scene file")
    data = parse_toml(text, p, "scene file")  # BOM, decoding errors with a line, nesting depth
    return scene_from_dict(data, source=str(p), base=p.parent, text=text)


def builtin_scene(name: str) -> Scene:
    """A scene shipped with withme (see :data:`BUILTIN_SCENES`)."""
    if name not in BUILTIN_SCENES:
        raise ConfigurationError(
            f"Unknown scene {name!r}; built-in scenes: {', '.join(BUILTIN_SCENES)}."
        )
    text = resources.files("withme.scenes").joinpath(f"{name}.toml").read_text("utf-8")
    return scene_from_dict(tomllib.loads(text), source=f"built-in scene {name!r}")


def load_scene(name_or_path: str | Path) -> Scene:
    """A built-in scene by name, or a scene file by path."""
    if isinstance(name_or_path, str) and name_or_path in BUILTIN_SCENES:
        return builtin_scene(name_or_path)
    return read_scene(name_or_path)


def check_scene(scene: Scene | str | Path) -> Scene:
    """A scene from a :class:`~withme.geometry.scene.Scene`, a built-in name or a TOML path."""
    if isinstance(scene, Scene):
        return scene
    return load_scene(str(scene))
