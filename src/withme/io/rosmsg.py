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
``/humans/persons/tracked``              ``hri_msgs/IdsList``                       image
``/humans/persons/known``                ``hri_msgs/IdsList``                       image
``/humans/persons/<key>/face_id``        ``std_msgs/String`` (latched)              person
                                                                                    comes in
                                                                                    view
``/humans/persons/<key>/anonymous``      ``std_msgs/Bool`` (latched, true)          person
                                                                                    comes in
                                                                                    view
``/withme/focus``                        ``withme_msgs/Focus``                      person
``/withme/withmeness``                   ``withme_msgs/WithMeness``                 person
``/withme/phase`` (bags only)            ``std_msgs/String`` (``phase NAME``)       change
``/withme/description`` (latched)        ``std_msgs/String`` (JSON)                 run
=======================================  =========================================  =========

Two ids, in REP-155's terms. A *face* ``<id>`` names the face (the TF frames, the face
topics, ``/humans/faces/tracked``): the core's integer in bags, a short random id (unique
across nodes, as REP-155 suggests) from the node. A *person* ``<key>`` is the person's key of
the session folder's tables, ``person_<n>`` (:func:`withme.data.cells.person_key`: the
tracker's id, stable over the session; a valid ROS name, so usable in topic names), on
``/humans/persons/...`` and in the ``person`` field of withme's own messages; the latched
``/humans/persons/<key>/face_id`` links a person to their face, and ``anonymous`` is true
(REP-155's person not identified across sessions: ``person_1`` of two runs are not the same
person). A person's topics are advertised when they come in view and taken down when they
leave it; ``/humans/persons/known`` lists every person of the session so far, in view or
not (a person out of view still has a focus message, with ``known`` false).

``hri_msgs`` is not packaged by Debian: withme carries the two definitions it needs
(``withme/msg/hri_msgs``, written from REP-155 and the hri_msgs message list; their MD5 sums
are those of hri_msgs, so ROS4HRI tools subscribe to them) and its own ``withme_msgs`` (a
focus and a with-me-ness need fields no standard message has: a person, ranked targets, a
phase, W over a window). The ROI is ``NormalizedRegionOfInterest2D``, as the ROS4HRI tools
read it (the REP's draft names ``sensor_msgs/RegionOfInterest``, which has no header: its
stamp could not be matched to the image).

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

from withme.data.cells import person_key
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
PERSONS_TOPIC = "/humans/persons/tracked"
KNOWN_TOPIC = "/humans/persons/known"
FOCUS_TOPIC = "/withme/focus"
WITHMENESS_TOPIC = "/withme/withmeness"
PHASE_TOPIC = "/withme/phase"
DESCRIPTION_TOPIC = "/withme/description"

#: ``T_face_gaze``: REP-155's gaze frame (optical convention, z along the face's x axis).
FACE_FROM_GAZE = OPTICAL_FROM_BODY.inverse()


def roi_topic(person: int | str) -> str:
    """``/humans/faces/<id>/roi``."""
    return f"/humans/faces/{person}/roi"


def person_topic(key: str, name: str) -> str:
    """REP-155's per-person topic ``/humans/persons/<key>/<name>`` (``face_id``,
    ``anonymous``)."""
    return f"/humans/persons/{key}/{name}"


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
    ``phases``: also the phase changes on :data:`PHASE_TOPIC` (bags). ``ids``: the face id
    published for a person of the core (default: the integer as text; the node gives short
    random ids, unique across nodes, as REP-155 suggests). The persons' own messages are
    named by their key (:func:`~withme.data.cells.person_key`); the per-person topics come
    from :class:`PersonLinks`."""
    out: list[Message] = []
    transforms: list[dict[str, Any]] = []
    in_view: list[str] = []
    persons_in_view: list[str] = []
    for p in frame.persons:
        pid = ids(p.person)
        key = person_key(p.person)
        u = p.update
        if p.pose is not None:
            in_view.append(pid)
            persons_in_view.append(key)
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
            "person": key,
            "known": p.targets is not None,
            "targets": list(p.targets or ()),
            "scene_targets": [] if focus is None else list(focus.targets),
            "angles": [] if focus is None else [float(a) for a in focus.angles],
            "probability_targets": list(probabilities),
            "probabilities": [float(v) for v in probabilities.values()],
        }))
        out.append(Message(WITHMENESS_TOPIC, "withme_msgs/WithMeness", stamp_ns, {
            "header": header(stamp_ns, frame_id),
            "person": key,
            "phase": u.phase or "",
            "w": float(u.w),
            "d_w": float(u.d_w),
            "d_e": float(u.d_e),
            "window": float(window),
            "w_expected": math.nan if expected is None else float(expected.w),
        }))
    out[0:0] = [
        Message(TRACKED_TOPIC, "hri_msgs/IdsList", stamp_ns,
                {"header": header(stamp_ns, frame_id), "ids": in_view}),
        Message(PERSONS_TOPIC, "hri_msgs/IdsList", stamp_ns,
                {"header": header(stamp_ns, frame_id), "ids": persons_in_view}),
        Message(KNOWN_TOPIC, "hri_msgs/IdsList", stamp_ns,
                {"header": header(stamp_ns, frame_id),
                 "ids": [person_key(p.person) for p in frame.persons]}),
    ]
    if transforms:
        out.insert(0, Message(TF_TOPIC, "tf2_msgs/TFMessage", stamp_ns,
                              {"transforms": transforms}))
    if phases:
        for _, phase in getattr(frame, "phase_changes", ()):
            out.append(Message(PHASE_TOPIC, "std_msgs/String", stamp_ns,
                               {"data": phase_text(phase)}))
    return out


def person_messages(key: str, face_id: str, stamp_ns: int) -> list[Message]:
    """The latched messages of person ``key`` whose face is ``face_id``: REP-155's
    ``/humans/persons/<key>/face_id`` and ``anonymous`` (true: see the module docstring)."""
    return [Message(person_topic(key, "face_id"), "std_msgs/String", stamp_ns,
                    {"data": face_id}, latched=True),
            Message(person_topic(key, "anonymous"), "std_msgs/Bool", stamp_ns,
                    {"data": True}, latched=True)]


class PersonLinks:
    """REP-155's per-person topics over a run's frames: :meth:`update` gives the messages
    of the persons who came in view (or whose face id changed) and the keys of those who
    left the view (whose topics :func:`person_topics` the node takes down)."""

    def __init__(self) -> None:
        #: person key -> face id, of the persons in view at the last frame
        self.in_view: dict[str, str] = {}

    def update(
        self, frame: Any, stamp_ns: int, ids: Callable[[int], str] = str
    ) -> tuple[list[Message], list[str]]:
        """(messages to publish, keys of the persons who left) after ``frame``."""
        now = {person_key(p.person): ids(p.person) for p in frame.persons
               if p.pose is not None}
        out: list[Message] = []
        for key, face in now.items():
            if self.in_view.get(key) != face:
                out += person_messages(key, face, stamp_ns)
        left = [key for key in self.in_view if key not in now]
        self.in_view = now
        return out, left


def person_topics(key: str) -> tuple[str, ...]:
    """The per-person topics of person ``key`` (taken down when they leave the view)."""
    return person_topic(key, "face_id"), person_topic(key, "anonymous")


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
            PERSONS_TOPIC: "hri_msgs/IdsList",
            KNOWN_TOPIC: "hri_msgs/IdsList",
            person_topic("<key>", "face_id"): "std_msgs/String",
            person_topic("<key>", "anonymous"): "std_msgs/Bool",
            FOCUS_TOPIC: "withme_msgs/Focus",
            WITHMENESS_TOPIC: "withme_msgs/WithMeness",
        },
    }
    return Message(DESCRIPTION_TOPIC, "std_msgs/String", stamp_ns,
                   {"data": json.dumps(data, sort_keys=True)}, latched=True)
