"""Targets from TF: a small TF buffer (for bags, without ROS) and the scene targets it moves.

:class:`TfTree` keeps the transforms of a ``/tf`` and ``/tf_static`` stream (``T_parent_child``
per child frame, stamped in nanoseconds) and looks up ``T_a_b`` at a time, composing the
chain through the frames' common ancestor, interpolating each link between its two nearest
samples (positions linearly, rotations by slerp), as tf2 does. A time before the first or
after the last sample of a link is held for at most ``tolerance`` seconds (tf2 would refuse
it: a frame rate apart of a camera and a TF publisher would then lose frames).

:class:`TfTargets` moves scene targets that name a TF frame: before each image it looks up
``T_image_target`` (the image's ``frame_id`` is the camera's optical frame, as REP-103 has
it for images) at the image's stamp and pushes the target's pose into the scene with
:meth:`~withme.geometry.scene.Scene.set_pose`. A target whose TF frame cannot be looked up keeps its
pose from the scene file (its fixed position or trajectory), with one warning, not one per
frame. The live node uses tf2's own buffer through the same ``lookup`` function.

Units: nanoseconds for stamps, seconds for tolerances, metres.
"""

from __future__ import annotations

import bisect
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from withme.errors import ConfigurationError, WithmeError, WithmeWarning
from withme.geometry.scene import CAMERA, Scene
from withme.geometry.transforms import OPTICAL_FROM_BODY, Transform

#: How long a TF sample is held before its first or after its last stamp, seconds.
DEFAULT_TOLERANCE = 0.5

#: ``lookup(target_frame, source_frame, stamp_ns) -> T_target_source`` or ``None``.
Lookup = Callable[[str, str, int], Transform | None]


@dataclass
class _Link:
    parent: str
    stamps: list[int] = field(default_factory=list)
    transforms: list[Transform] = field(default_factory=list)
    static: bool = False


def _strip(frame: str) -> str:
    return frame[1:] if frame.startswith("/") else frame


class TfTree:
    """Stamped transforms ``T_parent_child`` of a TF stream; see the module docstring."""

    def __init__(self, tolerance: float = DEFAULT_TOLERANCE) -> None:
        self.tolerance_ns = round(float(tolerance) * 1e9)
        self._links: dict[str, _Link] = {}

    @property
    def frames(self) -> set[str]:
        """Every frame named so far (parents and children)."""
        return set(self._links) | {link.parent for link in self._links.values()}

    def add(
        self, parent: str, child: str, stamp_ns: int, transform: Transform, static: bool = False
    ) -> None:
        """One ``T_parent_child`` at ``stamp_ns`` (``static``: valid at every time)."""
        parent, child = _strip(parent), _strip(child)
        if not parent or not child or parent == child:
            raise WithmeError(f"invalid TF link {parent!r} -> {child!r}")
        link = self._links.get(child)
        if link is None or link.parent != parent or static != link.static:
            link = self._links[child] = _Link(parent, static=static)
        if static:
            link.stamps, link.transforms = [0], [transform]
            return
        k = bisect.bisect_left(link.stamps, int(stamp_ns))
        if k < len(link.stamps) and link.stamps[k] == int(stamp_ns):
            link.transforms[k] = transform
        else:
            link.stamps.insert(k, int(stamp_ns))
            link.transforms.insert(k, transform)

    def _link_at(self, child: str, stamp_ns: int) -> Transform | None:
        link = self._links[child]
        if link.static:
            return link.transforms[0]
        s = link.stamps
        k = bisect.bisect_left(s, stamp_ns)
        if k < len(s) and s[k] == stamp_ns:
            return link.transforms[k]
        if k == 0:
            return link.transforms[0] if s[0] - stamp_ns <= self.tolerance_ns else None
        if k == len(s):
            return link.transforms[-1] if stamp_ns - s[-1] <= self.tolerance_ns else None
        a, b = link.transforms[k - 1], link.transforms[k]
        u = (stamp_ns - s[k - 1]) / (s[k] - s[k - 1])
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([a.rotation, b.rotation])))
        rotation = slerp([u]).as_matrix()[0]
        return Transform(rotation, (1 - u) * a.translation + u * b.translation)

    def _chain(self, frame: str) -> list[str]:
        chain = [frame]
        while chain[-1] in self._links and len(chain) <= len(self._links) + 1:
            chain.append(self._links[chain[-1]].parent)
        return chain

    def lookup(self, target: str, source: str, stamp_ns: int) -> Transform | None:
        """``T_target_source`` at ``stamp_ns``, or ``None`` when the frames are not connected
        or a link has no sample near enough."""
        target, source = _strip(target), _strip(source)
        if target == source:
            return Transform()
        up_t, up_s = self._chain(target), self._chain(source)
        common = next((f for f in up_s if f in up_t), None)
        if common is None:
            return None

        def to_common(chain: list[str]) -> Transform | None:
            out = Transform()
            for child in chain[: chain.index(common)]:
                link = self._link_at(child, stamp_ns)
                if link is None:
                    return None
                out = link @ out
            return out

        t_common_source = to_common(up_s)
        t_common_target = to_common(up_t)
        if t_common_source is None or t_common_target is None:
            return None
        return t_common_target.inverse() @ t_common_source


class TfTargets:
    """Scene targets that follow TF frames (see the module docstring).

    ``frames``: scene target -> TF frame. ``lookup`` gives ``T_target_source`` at a stamp
    (:meth:`TfTree.lookup`, or tf2's buffer in the node).
    """

    def __init__(self, scene: Scene, frames: Mapping[str, str], lookup: Lookup) -> None:
        problems = [f"{name!r}" for name in frames if name not in scene.frames or name == CAMERA]
        if problems:
            raise ConfigurationError(
                f"TF targets {', '.join(problems)} are not targets of the scene "
                f"(targets: {', '.join(scene.targets)})"
            )
        self.scene = scene
        self.frames = {str(k): _strip(str(v)) for k, v in frames.items()}
        self.lookup = lookup
        self.seen: set[str] = set()  # targets placed from TF at least once
        self._warned: set[str] = set()

    def update(self, image_frame: str, stamp_ns: int, t: float) -> dict[str, bool]:
        """Place every TF target for the image of ``image_frame`` (its optical frame) at
        ``stamp_ns``; ``t`` is the scene's time (seconds). Returns target -> found."""
        found: dict[str, bool] = {}
        body_from_optical = OPTICAL_FROM_BODY.inverse()
        for name, tf_frame in self.frames.items():
            t_opt_target = self.lookup(image_frame, tf_frame, stamp_ns)
            found[name] = t_opt_target is not None
            if t_opt_target is None:
                self.scene.set_pose(name, None)
                if name not in self._warned:
                    self._warned.add(name)
                    warnings.warn(
                        f"target {name!r}: no TF from {image_frame!r} to {tf_frame!r} at "
                        f"{stamp_ns / 1e9:.3f} s; it keeps the scene's position until TF has it",
                        WithmeWarning,
                        stacklevel=2,
                    )
                continue
            self.seen.add(name)
            parent = self.scene.frames[name].parent
            t_root_parent = self.scene.transform(parent, t)
            t_root_camera = self.scene.transform(CAMERA, t)
            pose = t_root_parent.inverse() @ t_root_camera @ body_from_optical @ t_opt_target
            self.scene.set_pose(name, pose)
        return found

    @property
    def never_seen(self) -> list[str]:
        """``target (tf_frame)`` of the TF targets never found so far."""
        return [f"{n} ({f})" for n, f in self.frames.items() if n not in self.seen]
