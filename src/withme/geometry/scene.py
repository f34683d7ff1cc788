"""Scenes: the camera and the targets of attention as named frames in a tree.

A scene has one root frame (``world`` by default: x forward, y left, z up, metres). Every
other frame has a parent (the root or another frame) and a pose relative to it: static, a
time series (a :class:`Trajectory`, interpolated), or pushed at run time with
:meth:`Scene.set_pose`. Frames that are *targets* may have a size (:class:`Sphere` or
:class:`Box`, centred on the frame's origin) and a ``label``: the name of the target in the
study's configuration (two observers can both be ``Observer``).

A frame with a ``role`` is a *seat*: a region (a sphere or a box, not a target) where a
person sits; a tracked person whose head is in a seat takes its role (e.g. ``Child``,
``Facilitator``), which names them as a target of the others and names their rows. Seats
may not overlap (a head would be in two seats at once).

The frame ``camera`` is the camera's body frame (REP-103: x forward along the optical axis,
y left, z up); its optical frame (z forward, x right, y down) follows from it.

Scenes are written in TOML (see :mod:`withme.io.scenefile` and the built-in
``withme/scenes/hri2016.toml``); this module has no file formats.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

from withme.errors import ConfigurationError, collect
from withme.geometry.transforms import OPTICAL_FROM_BODY, Transform

FloatArray = NDArray[np.float64]

#: Name of the camera's (body-convention) frame in every scene.
CAMERA = "camera"


@dataclass(frozen=True)
class Sphere:
    """A ball of ``radius`` metres centred on the target frame's origin."""

    radius: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ConfigurationError(f"Expected a positive sphere radius, but got {self.radius}.")


@dataclass(frozen=True)
class Box:
    """A box of full ``size`` (x, y, z) metres along the target frame's axes, centred on it."""

    size: tuple[float, float, float]

    def __post_init__(self) -> None:
        s = tuple(float(v) for v in self.size)
        if len(s) != 3 or not all(math.isfinite(v) and v > 0 for v in s):
            raise ConfigurationError(
                f"Expected three positive box sizes (x, y, z), but got {self.size}."
            )
        object.__setattr__(self, "size", s)

    @property
    def half(self) -> FloatArray:
        return np.asarray(self.size, dtype=np.float64) / 2.0


Shape = Sphere | Box


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Poses of a frame over time, relative to its parent; interpolated between samples.

    ``times`` in seconds (increasing), ``positions`` (n, 3) metres, ``quaternions`` (n, 4)
    in ROS order (x, y, z, w) or ``None`` (the frame keeps the orientation it is given).
    Positions are interpolated linearly and orientations by slerp; before the first sample
    and after the last one the pose is held.
    """

    times: FloatArray
    positions: FloatArray
    quaternions: FloatArray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=np.float64).reshape(-1)
        p = np.asarray(self.positions, dtype=np.float64).reshape(-1, 3)
        if t.size == 0 or p.shape[0] != t.size:
            raise ConfigurationError(
                f"Expected one position per time in a trajectory, but got {p.shape[0]} "
                f"for {t.size} times."
            )
        if not (np.isfinite(t).all() and np.isfinite(p).all()):
            raise ConfigurationError("Expected finite times and positions in a trajectory.")
        if t.size > 1 and np.any(np.diff(t) <= 0):
            raise ConfigurationError("Expected strictly increasing times in a trajectory.")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "positions", p)
        slerp = None
        if self.quaternions is not None:
            q = np.asarray(self.quaternions, dtype=np.float64).reshape(-1, 4)
            norms = np.linalg.norm(q, axis=1)
            if q.shape[0] != t.size or not np.isfinite(q).all() or np.any(norms < 1e-9):
                raise ConfigurationError(
                    "Expected one non-zero quaternion per time in a trajectory."
                )
            q = q / norms[:, None]
            object.__setattr__(self, "quaternions", q)
            if t.size > 1:
                slerp = Slerp(t, Rotation.from_quat(q))
        object.__setattr__(self, "_slerp", slerp)

    def position(self, t: float) -> FloatArray:
        """Position at time ``t`` (s), metres, in the parent frame."""
        return np.array([np.interp(t, self.times, self.positions[:, k]) for k in range(3)])

    def rotation(self, t: float) -> FloatArray | None:
        """Rotation matrix at time ``t`` (s), or ``None`` without orientations."""
        if self.quaternions is None:
            return None
        slerp = self.__dict__["_slerp"]
        if slerp is None:
            return np.asarray(Rotation.from_quat(self.quaternions[0]).as_matrix())
        tc = float(np.clip(t, self.times[0], self.times[-1]))
        return np.asarray(slerp([tc]).as_matrix()[0])


@dataclass(frozen=True, eq=False)
class Frame:
    """One named frame: its parent and its pose ``T_parent_frame`` (metres).

    ``trajectory`` (optional) makes it move; ``is_target`` makes it a target of attention,
    with an optional ``shape`` and the study ``label`` it reports (default: its name).
    ``tf_frame``: a target's TF frame, whose pose (looked up at each image's stamp) replaces
    the scene's at run time (see :mod:`withme.geometry.tf`).
    """

    name: str
    parent: str
    pose: Transform = field(default_factory=Transform)
    trajectory: Trajectory | None = None
    is_target: bool = True
    shape: Shape | None = None
    label: str | None = None
    role: str | None = None
    tf_frame: str | None = None

    @property
    def target_label(self) -> str:
        return self.label if self.label is not None else self.name

    @property
    def is_seat(self) -> bool:
        """A seat: a region with a role, where a person sits (see the module docstring)."""
        return self.role is not None


@dataclass(frozen=True, eq=False)
class SceneView:
    """The targets of a scene at one time, in the camera's optical frame.

    ``names`` and ``labels`` per target; ``positions`` (n, 3) metres and ``rotations``
    (n, 3, 3) give ``T_optical_target``; ``shapes`` per target (``None`` = a point).
    """

    t: float | None
    names: tuple[str, ...]
    labels: tuple[str, ...]
    positions: FloatArray
    rotations: FloatArray
    shapes: tuple[Shape | None, ...]

    def __len__(self) -> int:
        return len(self.names)

    def extended(
        self,
        names: Iterable[str],
        labels: Iterable[str],
        positions: FloatArray,
        shapes: Iterable[Shape | None],
    ) -> SceneView:
        """This view plus more targets (e.g. people's heads): ``positions`` (k, 3) metres in
        the optical frame; their rotations are the identity."""
        p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        k = p.shape[0]
        return SceneView(
            self.t,
            (*self.names, *names),
            (*self.labels, *labels),
            np.concatenate([self.positions, p]),
            np.concatenate([self.rotations, np.broadcast_to(np.eye(3), (k, 3, 3))]),
            (*self.shapes, *shapes),
        )


class Scene:
    """A tree of frames rooted at ``root``, with a ``camera`` frame and targets.

    Frames are given in any order; the tree is checked (known parents, no cycles). All
    poses are ``T_parent_child`` in metres; :meth:`transform` composes them down the tree.
    """

    def __init__(
        self,
        frames: Iterable[Frame],
        root: str = "world",
        name: str = "scene",
        source: str = "<scene>",
    ) -> None:
        self.root = str(root)
        self.name = str(name)
        self.source = str(source)
        self.frames: dict[str, Frame] = {}
        problems: list[str] = []
        for frame in frames:
            if frame.name == self.root:
                problems.append(f"frame {frame.name!r} has the name of the root frame")
            elif frame.name in self.frames:
                problems.append(f"frame {frame.name!r} is defined twice")
            else:
                self.frames[frame.name] = frame
        if CAMERA not in self.frames:
            problems.append(f"no '{CAMERA}' frame (the camera's pose in the scene)")
        elif self.frames[CAMERA].is_target:
            problems.append(f"the '{CAMERA}' frame cannot be a target")
        for frame in self.frames.values():
            if frame.parent != self.root and frame.parent not in self.frames:
                problems.append(f"frame {frame.name!r} has an unknown parent {frame.parent!r}")
        if not problems:
            problems.extend(self._cycles())
        if not any(f.is_target for f in self.frames.values()):
            problems.append("no target")
        for frame in self.frames.values():
            if frame.is_seat and (frame.is_target or frame.shape is None):
                problems.append(f"seat {frame.name!r} must be a region (radius or box), "
                                "not a target")
        if problems:
            raise collect(problems, f"Invalid scene {self.source}", kind=ConfigurationError)
        #: The line of each frame in its scene file, when read from one (for messages).
        self.lines: dict[str, int] = {}
        #: Fitted gaze by person name (``[attention.people]`` of a scene file written by
        #: ``withme scene fit``): :class:`withme.attention.adaptive.PersonGaze`.
        self.fitted_gaze: dict[str, object] = {}
        #: What a fitted scene was fitted on (its ``[fit]`` table), else empty.
        self.fit_record: dict[str, object] = {}
        self._pushed: dict[str, Transform] = {}
        self._static: dict[str, Transform] = {}
        self._static_views: dict[str, SceneView] = {}
        self._moving = {n for n in self.frames if self._moves(n)}
        self.targets: tuple[str, ...] = tuple(n for n, f in self.frames.items() if f.is_target)
        #: The seats (frames with a role), in the order given.
        self.seats: tuple[str, ...] = tuple(n for n, f in self.frames.items() if f.is_seat)
        overlaps = self._overlapping_seats()
        if overlaps:
            raise collect(overlaps, f"Invalid scene {self.source}", kind=ConfigurationError)

    @property
    def is_static(self) -> bool:
        """Whether every frame keeps its pose (no trajectory, nothing pushed at run time):
        :meth:`view` is then the same at every time."""
        return not self._moving and not self._pushed

    @property
    def has_trajectories(self) -> bool:
        """Whether some frame moves along a trajectory (its own or a parent's): the file's
        poses of :meth:`view` then depend on the time (poses pushed at run time aside, see
        :attr:`has_pushed_poses`)."""
        return bool(self._moving)

    @property
    def has_pushed_poses(self) -> bool:
        """Whether a pose pushed at run time (:meth:`set_pose`) overrides a frame's pose."""
        return bool(self._pushed)

    def _cycles(self) -> list[str]:
        problems = []
        for name in self.frames:
            seen = [name]
            node = self.frames[name].parent
            while node != self.root:
                if node in seen:
                    problems.append(f"frames {' -> '.join([*seen, node])} form a cycle")
                    break
                seen.append(node)
                node = self.frames[node].parent
        return problems[:1]

    def _moves(self, name: str) -> bool:
        node = name
        while node != self.root:
            if self.frames[node].trajectory is not None:
                return True
            node = self.frames[node].parent
        return False

    # -- targets ------------------------------------------------------------------------
    @property
    def labels(self) -> tuple[str, ...]:
        """The study label of every target (in the order of :attr:`targets`)."""
        return tuple(self.frames[n].target_label for n in self.targets)

    def target(self, name: str) -> Frame:
        if name not in self.frames or not self.frames[name].is_target:
            raise ConfigurationError(
                f"Unknown target {name!r}; the scene has {list(self.targets)}."
            )
        return self.frames[name]

    @property
    def roles(self) -> tuple[str, ...]:
        """The role of every seat (in the order of :attr:`seats`)."""
        return tuple(str(self.frames[n].role) for n in self.seats)

    def _overlapping_seats(self) -> list[str]:
        problems = []
        placed = [(n, self.transform(n), self.frames[n].shape) for n in self.seats]
        for i, (a, ta, sa) in enumerate(placed):
            for b, tb, sb in placed[i + 1 :]:
                assert sa is not None and sb is not None
                if shapes_overlap(sa, ta, sb, tb):
                    problems.append(f"seat {a!r} overlaps seat {b!r}: a head would be in both")
        return problems

    def where(self, name: str) -> str:
        """``file:line:`` and a space for a frame when known, else ``file:`` and a space, for
        messages."""
        line = self.lines.get(name)
        return f"{self.source}:{line}: " if line is not None else f"{self.source}: "

    def seat_at(self, point_optical: ArrayLike, t: float | None = None) -> str | None:
        """The role of the seat that holds a point given in the camera's optical frame
        (metres) at time ``t``, or ``None``. Seats do not overlap, so at most one does."""
        if not self.seats:
            return None
        p_root = self.optical_from_root(t).inverse().apply(np.asarray(point_optical, float))
        for name in self.seats:
            frame = self.frames[name]
            local = self.transform(name, t).inverse().apply(p_root)
            assert frame.shape is not None
            if shape_contains(frame.shape, local):
                return frame.role
        return None

    # -- poses ----------------------------------------------------------------------------
    def set_pose(self, name: str, pose: Transform | None) -> None:
        """Push the pose ``T_parent_frame`` of a frame at run time (``None``: forget it).

        A pushed pose overrides the static pose and the trajectory until replaced.
        """
        if name not in self.frames:
            raise ConfigurationError(f"Unknown frame {name!r}; the scene has {list(self.frames)}.")
        if pose is None:
            self._pushed.pop(name, None)
        else:
            self._pushed[name] = pose
        self._static.clear()
        self._static_views.clear()

    def local_pose(self, name: str, t: float | None = None) -> Transform:
        """``T_parent_frame`` at time ``t`` (seconds; ``None`` = the first sample)."""
        if name in self._pushed:
            return self._pushed[name]
        frame = self.frames[name]
        traj = frame.trajectory
        if traj is None:
            return frame.pose
        when = float(traj.times[0]) if t is None else float(t)
        rot = traj.rotation(when)
        return Transform(frame.pose.rotation if rot is None else rot, traj.position(when))

    def transform(self, name: str, t: float | None = None) -> Transform:
        """``T_root_frame`` at time ``t`` (seconds): the poses composed down the tree."""
        if name == self.root:
            return Transform()
        if name not in self.frames:
            raise ConfigurationError(f"Unknown frame {name!r}; the scene has {list(self.frames)}.")
        static = name not in self._moving and not self._pushed
        if static and name in self._static:
            return self._static[name]
        frame = self.frames[name]
        out = self.transform(frame.parent, t) @ self.local_pose(name, t)
        if static:
            self._static[name] = out
        return out

    def transform_between(self, a: str, b: str, t: float | None = None) -> Transform:
        """``T_a_b``: maps coordinates in frame ``b`` into frame ``a``."""
        return self.transform(a, t).inverse() @ self.transform(b, t)

    def optical_from_root(self, t: float | None = None) -> Transform:
        """``T_optical_root``: root-frame coordinates into the camera's optical frame."""
        return OPTICAL_FROM_BODY @ self.transform(CAMERA, t).inverse()

    def view(self, t: float | None = None) -> SceneView:
        """Every target at time ``t`` in the camera's optical frame."""
        static = not self._moving and not self._pushed
        if static and "view" in self._static_views:
            return self._static_views["view"]
        t_or = self.optical_from_root(t)
        poses = [t_or @ self.transform(n, t) for n in self.targets]
        view = SceneView(
            None if static else t,
            self.targets,
            self.labels,
            np.array([p.translation for p in poses], dtype=np.float64).reshape(-1, 3),
            np.array([p.rotation for p in poses], dtype=np.float64).reshape(-1, 3, 3),
            tuple(self.frames[n].shape for n in self.targets),
        )
        if static:
            self._static_views["view"] = view
        return view


def look_at_rotation(position: ArrayLike, target: ArrayLike) -> FloatArray:
    """Rotation of a body frame at ``position`` whose x axis points at ``target``, z up.

    Both points in the parent frame (z up). Looking straight up or down, y is kept left.
    """
    p = np.asarray(position, dtype=np.float64).reshape(3)
    q = np.asarray(target, dtype=np.float64).reshape(3)
    x = q - p
    n = np.linalg.norm(x)
    if n < 1e-9:
        raise ConfigurationError("Expected 'look_at' to differ from the frame's position.")
    x = x / n
    y = np.cross([0.0, 0.0, 1.0], x)
    if np.linalg.norm(y) < 1e-9:
        y = np.array([0.0, 1.0, 0.0])
    y = y / np.linalg.norm(y)
    z = np.cross(x, y)
    return np.column_stack([x, y, z])



def shape_contains(shape: Shape, point_local: ArrayLike) -> bool:
    """Is a point (in the shape's own frame, metres) inside the shape (boundary included)?"""
    p = np.asarray(point_local, dtype=np.float64).reshape(3)
    if isinstance(shape, Sphere):
        return float(np.linalg.norm(p)) <= shape.radius
    return bool(np.all(np.abs(p) <= shape.half))


def shapes_overlap(a: Shape, t_a: Transform, b: Shape, t_b: Transform) -> bool:
    """Do two shapes placed at ``T_root_a`` and ``T_root_b`` share a volume (touching
    counts as not overlapping)? Exact for spheres and boxes (separating axes for two
    boxes, the nearest point for a sphere and a box)."""
    if isinstance(a, Sphere) and isinstance(b, Sphere):
        return bool(np.linalg.norm(t_a.translation - t_b.translation) < a.radius + b.radius)
    if isinstance(a, Sphere):
        a, t_a, b, t_b = b, t_b, a, t_a
    if isinstance(b, Sphere):  # a is a box
        assert isinstance(a, Box)
        local = t_a.inverse().apply(t_b.translation)
        nearest = np.clip(local, -a.half, a.half)
        return bool(np.linalg.norm(local - nearest) < b.radius)
    assert isinstance(a, Box) and isinstance(b, Box)
    ra, rb = t_a.rotation, t_b.rotation
    d = t_b.translation - t_a.translation
    axes = [ra[:, k] for k in range(3)] + [rb[:, k] for k in range(3)]
    for i in range(3):
        for j in range(3):
            c = np.cross(ra[:, i], rb[:, j])
            if np.linalg.norm(c) > 1e-9:
                axes.append(c / np.linalg.norm(c))
    for axis in axes:
        pa = float(np.sum(a.half * np.abs(ra.T @ axis)))
        pb = float(np.sum(b.half * np.abs(rb.T @ axis)))
        if abs(float(d @ axis)) >= pa + pb - 1e-12:
            return False  # a separating axis
    return True
