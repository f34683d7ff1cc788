"""withme's results as ROS messages: names, types, and one frame's messages, ROS-free.

The ROS interface (REP-155 / ROS4HRI where it defines the thing, ``/withme/...`` where it
does not); stamps are the image's, ``frame_id`` the image's (the camera's optical frame):

=======================================  =========================================  =========
topic / TF frame                         type                                       per
=======================================  =========================================  =========
TF ``face_<id>`` (parent: the image's    ``tf2_msgs/TFMessage`` on ``/tf``          person in
frame): REP-155's face frame                                                        view
TF ``gaze_<id>`` (parent ``face_<id>``,  ``tf2_msgs/TFMessage`` on ``/tf``          person in
z along the face's x, x right, y down)                                              view
``/humans/faces/tracked``                ``hri_msgs/IdsList``                       image
``/humans/faces/<id>/roi``               ``hri_msgs/NormalizedRegionOfInterest2D``  person in
                                                                                    view
``/withme/focus``                        ``withme_msgs/Focus``                      person
``/withme/withmeness``                   ``withme_msgs/WithMeness``                 person
``/withme/phase`` (bags only)            ``std_msgs/String`` (``phase NAME``)       change
``/withme/description`` (latched)        ``std_msgs/String`` (JSON)                 run
=======================================  =========================================  =========

``<id>`` is the person's id, stable over a session: the core's integer in bags, a short
random id (unique across nodes, as REP-155 suggests) from the node. ``hri_msgs`` is not packaged
by Debian: withme carries the two definitions it needs (``withme/msg/hri_msgs``, written from
REP-155 and the hri_msgs message list; their MD5 sums are those of hri_msgs, so ROS4HRI tools
subscribe to them) and its own ``withme_msgs`` (a focus and a with-me-ness need fields no
standard message has: a person, ranked targets, a phase, W over a window). The ROI is
``NormalizedRegionOfInterest2D``, as the ROS4HRI tools read it (the REP's draft names
``sensor_msgs/RegionOfInterest``, which has no header: its stamp could not be matched to
the image).

:func:`frame_messages` gives one frame's messages in a neutral form (:class:`Message`: nested
dicts, :class:`Time` stamps) that :mod:`withme.ros` turns into rospy messages and
:mod:`withme.io.rosbag` into bag records.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from typing import Any

from withme.geometry.transforms import OPTICAL_FROM_BODY, Transform

#: The message types withme carries (``package/Name``), in dependency order.
CARRIED_TYPES: tuple[str, ...] = (
    "hri_msgs/IdsList",
    "hri_msgs/NormalizedRegionOfInterest2D",
    "withme_msgs/Focus",
    "withme_msgs/WithMeness",
    "tf2_msgs/TFMessage",  # standard (Debian has it); for bag type stores that lack it
)

TF_TOPIC = "/tf"
TRACKED_TOPIC = "/humans/faces/tracked"
FOCUS_TOPIC = "/withme/focus"
WITHMENESS_TOPIC = "/withme/withmeness"
PHASE_TOPIC = "/withme/phase"
DESCRIPTION_TOPIC = "/withme/description"

#: ``T_face_gaze``: REP-155's gaze frame (optical convention, z along the face's x axis).
FACE_FROM_GAZE = OPTICAL_FROM_BODY.inverse()


def roi_topic(person: int | str) -> str:
    """``/humans/faces/<id>/roi``."""
    return f"/humans/faces/{person}/roi"


def face_frame(person: int | str) -> str:
    """REP-155's TF frame of a face: ``face_<id>``."""
    return f"face_{person}"


def gaze_frame(person: int | str) -> str:
    """REP-155's TF frame of a gaze: ``gaze_<id>``."""
    return f"gaze_{person}"


def definition(msgtype: str) -> str:
    """The ``.msg`` text of a carried type (``package/Name``)."""
    package, name = msgtype.split("/")
    # one part per joinpath: Python 3.10's Traversable.joinpath takes one
    msg = resources.files("withme").joinpath("msg").joinpath(package).joinpath(f"{name}.msg")
    return msg.read_text("utf-8")


@dataclass(frozen=True)
class Time:
    """A ROS time, integer nanoseconds since the epoch."""

    ns: int

    @property
    def sec(self) -> int:
        return self.ns // 1_000_000_000

    @property
    def nanosec(self) -> int:
        return self.ns % 1_000_000_000


@dataclass(frozen=True)
class Message:
    """One message: ``fields`` are nested dicts (lists for arrays, :class:`Time` for times)
    in the names of the ``.msg`` definition; a ``header`` is ``{"stamp", "frame_id"}``."""

    topic: str
    msgtype: str
    stamp_ns: int
    fields: dict[str, Any]
    latched: bool = False


def header(stamp_ns: int, frame_id: str) -> dict[str, Any]:
    return {"stamp": Time(int(stamp_ns)), "frame_id": frame_id}


def transform_fields(
    stamp_ns: int, parent: str, child: str, transform: Transform
) -> dict[str, Any]:
    """A ``geometry_msgs/TransformStamped``."""
    x, y, z = (float(v) for v in transform.translation)
    qx, qy, qz, qw = (float(v) for v in transform.quaternion())
    return {
        "header": header(stamp_ns, parent),
        "child_frame_id": child,
        "transform": {
            "translation": {"x": x, "y": y, "z": z},
            "rotation": {"x": qx, "y": qy, "z": qz, "w": qw},
        },
    }


def phase_text(phase: str | None) -> str:
    """A phase change as a line of the ``--phases -`` protocol (``phase NAME``/``phase``)."""
    return "phase" if phase is None else f"phase {phase}"


def frame_messages(
    frame: Any,
    stamp_ns: int,
    frame_id: str,
    image_size: tuple[int, int] | None,
    window: float,
    phases: bool = False,
    ids: Callable[[int], str] = str,
) -> list[Message]:
    """The messages of one frame of the online core (a ``TrackFrame``: ``persons`` with
    ``person``, ``pose``, ``focus``, ``targets``, ``update``; ``phase_changes``), for the
    image stamped ``stamp_ns`` in ``frame_id`` of ``image_size`` (width, height) pixels.
    ``phases``: also the phase changes on :data:`PHASE_TOPIC` (bags). ``ids``: the id
    published for a person of the core (default: the integer as text; the node gives short
    random ids, unique across nodes, as REP-155 suggests)."""
    out: list[Message] = []
    transforms: list[dict[str, Any]] = []
    in_view: list[str] = []
    for p in frame.persons:
        pid = ids(p.person)
        u = p.update
        if p.pose is not None:
            in_view.append(pid)
            face = face_frame(pid)
            pose = Transform(p.pose.rotation, p.pose.translation)
            transforms.append(transform_fields(stamp_ns, frame_id, face, pose))
            transforms.append(transform_fields(stamp_ns, face, gaze_frame(pid), FACE_FROM_GAZE))
            if image_size is not None:
                out.append(Message(roi_topic(pid), "hri_msgs/NormalizedRegionOfInterest2D",
                                   stamp_ns, _roi(stamp_ns, frame_id, p.pose, image_size)))
        focus = p.focus
        probabilities = dict(getattr(p, "probabilities", None) or {})
        expected = getattr(p, "expected", None)
        out.append(Message(FOCUS_TOPIC, "withme_msgs/Focus", stamp_ns, {
            "header": header(stamp_ns, frame_id),
            "person": pid,
            "known": p.targets is not None,
            "targets": list(p.targets or ()),
            "scene_targets": [] if focus is None else list(focus.targets),
            "angles": [] if focus is None else [float(a) for a in focus.angles],
            "probability_targets": list(probabilities),
            "probabilities": [float(v) for v in probabilities.values()],
        }))
        out.append(Message(WITHMENESS_TOPIC, "withme_msgs/WithMeness", stamp_ns, {
            "header": header(stamp_ns, frame_id),
            "person": pid,
            "phase": u.phase or "",
            "w": float(u.w),
            "d_w": float(u.d_w),
            "d_e": float(u.d_e),
            "window": float(window),
            "w_expected": math.nan if expected is None else float(expected.w),
        }))
    out.insert(0, Message(TRACKED_TOPIC, "hri_msgs/IdsList", stamp_ns,
                          {"header": header(stamp_ns, frame_id), "ids": in_view}))
    if transforms:
        out.insert(0, Message(TF_TOPIC, "tf2_msgs/TFMessage", stamp_ns,
                              {"transforms": transforms}))
    if phases:
        for _, phase in getattr(frame, "phase_changes", ()):
            out.append(Message(PHASE_TOPIC, "std_msgs/String", stamp_ns,
                               {"data": phase_text(phase)}))
    return out


def _roi(
    stamp_ns: int, frame_id: str, pose: Any, image_size: tuple[int, int]
) -> dict[str, Any]:
    w, h = image_size
    x, y, bw, bh = (float(v) for v in pose.box)

    def clip(v: float) -> float:
        return min(max(v, 0.0), 1.0)

    quality = float(getattr(pose, "quality", 1.0))
    return {
        "header": header(stamp_ns, frame_id),
        "xmin": clip(x / w),
        "ymin": clip(y / h),
        "xmax": clip((x + bw) / w),
        "ymax": clip((y + bh) / h),
        "c": clip(quality) if math.isfinite(quality) else 0.0,
    }


def description_message(
    stamp_ns: int,
    scene: Any,
    config: Any,
    settings: dict[str, Any],
    tf_frames: dict[str, str] | None = None,
) -> Message:
    """The latched ``/withme/description``: scene, configuration and settings as JSON."""
    tf_frames = tf_frames or {}
    data = {
        "scene": {
            "name": scene.name,
            "source": scene.source,
            "targets": [
                {"name": n, "label": scene.frames[n].target_label, "tf_frame": tf_frames.get(n)}
                for n in scene.targets
            ],
        },
        "config": {
            "name": config.name,
            "source": config.source,
            "targets": list(config.targets),
            "phases": {k: list(v) for k, v in config.phases.items()},
            "window": config.window,
            "tick": config.tick,
        },
        "settings": settings,
        "topics": {
            "tf": ["face_<id>", "gaze_<id>"],
            TRACKED_TOPIC: "hri_msgs/IdsList",
            roi_topic("<id>"): "hri_msgs/NormalizedRegionOfInterest2D",
            FOCUS_TOPIC: "withme_msgs/Focus",
            WITHMENESS_TOPIC: "withme_msgs/WithMeness",
        },
    }
    return Message(DESCRIPTION_TOPIC, "std_msgs/String", stamp_ns,
                   {"data": json.dumps(data, sort_keys=True)}, latched=True)
