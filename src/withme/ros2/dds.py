"""withme's messages as ROS-2-named DDS topics and types (Cyclone DDS's Python binding).

:func:`dds_type` makes the IDL class of a message type from its ``.msg`` definition (the
types withme carries, :data:`withme.io.rosmsg.CARRIED_TYPES`, and the ``std_msgs/Header``
they use, and ``std_msgs/String`` and ``Bool``), under ROS 2's DDS name
(``pkg::msg::dds_::Name_``; ROS 2's ``Header`` has no ``seq`` and its stamp is
``builtin_interfaces/Time``). :class:`Ros2Publisher` is a frame sink of the online core:
each frame's ``/humans/faces/tracked``, ``/humans/persons/tracked`` and ``known``,
``/withme/focus`` and ``/withme/withmeness`` (:func:`withme.io.rosmsg.frame_messages`) on
``rt/<topic>``, with ROS 2's default QoS (reliable, volatile, keep last 10) and plain CDR;
and, for each person in view, REP-155's ``/humans/persons/<key>/face_id`` and ``anonymous``
(:class:`withme.io.rosmsg.PersonLinks`) with the QoS of ROS 2's latched topics (transient
local, keep last 1), their writers deleted when the person leaves the view.

Network: by default the participant talks on the loopback interface only, without
multicast (:data:`LOOPBACK_CONFIG`); set ``CYCLONEDDS_URI`` (Cyclone DDS's own setting) to
reach a robot's network, as ROS 2 nodes on it are configured.
"""

from __future__ import annotations

import dataclasses
import os
import time
import types
from collections.abc import Callable, Sequence
from typing import Any

from withme.errors import ConfigurationError, WithmeError
from withme.io.rosmsg import (
    FOCUS_TOPIC,
    KNOWN_TOPIC,
    PERSONS_TOPIC,
    TRACKED_TOPIC,
    WITHMENESS_TOPIC,
    Message,
    PersonLinks,
    Time,
    definition,
    frame_messages,
    person_topics,
)

#: The topics :class:`Ros2Publisher` publishes for every frame (ROS names; on DDS: ``rt`` +
#: name); the per-person topics come and go with the persons.
ROS2_TOPICS = {TRACKED_TOPIC: "hri_msgs/IdsList", PERSONS_TOPIC: "hri_msgs/IdsList",
               KNOWN_TOPIC: "hri_msgs/IdsList", FOCUS_TOPIC: "withme_msgs/Focus",
               WITHMENESS_TOPIC: "withme_msgs/WithMeness"}
#: Cyclone DDS's configuration when ``CYCLONEDDS_URI`` is not set: loopback, unicast.
LOOPBACK_CONFIG = (
    '<CycloneDDS><Domain Id="any"><General><Interfaces>'
    '<NetworkInterface address="127.0.0.1"/></Interfaces>'
    "<AllowMulticast>false</AllowMulticast></General><Discovery>"
    "<ParticipantIndex>auto</ParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers>"
    "</Discovery></Domain></CycloneDDS>"
)
_CLASSES: dict[str, Any] = {}


def dds_topic(topic: str) -> str:
    """ROS 2's DDS topic of a ROS topic name: ``/withme/focus`` -> ``rt/withme/focus``."""
    return "rt/" + topic.lstrip("/")


def dds_type_name(msgtype: str) -> str:
    """ROS 2's DDS type name: ``withme_msgs/Focus`` -> ``withme_msgs::msg::dds_::Focus_``."""
    package, name = msgtype.split("/")
    return f"{package}::msg::dds_::{name}_"


def _builtin(name: str) -> Any:
    from cyclonedds.idl.types import float32, float64, int8, int32, uint8, uint32

    table = {"string": str, "bool": bool, "float32": float32, "float64": float64,
             "int32": int32, "uint32": uint32, "int8": int8, "uint8": uint8}
    if name not in table:
        raise WithmeError(f"ROS 2 output: field type {name!r} is not supported.")
    return table[name]


def _struct(typename: str, fields: Sequence[tuple[str, Any]]) -> Any:
    """An IDL struct class (a dataclass of cyclonedds's ``IdlStruct``) named ``typename``."""
    from cyclonedds.idl import IdlStruct

    def body(ns: dict[str, Any]) -> None:
        ns["__annotations__"] = dict(fields)

    cls = types.new_class(typename.rsplit("::", 1)[-1], (IdlStruct,), {"typename": typename},
                          body)
    return dataclasses.dataclass(cls)


def dds_type(msgtype: str) -> Any:
    """The IDL class of ``package/Name`` under its ROS 2 DDS name (see the module)."""
    cls = _CLASSES.get(msgtype)
    if cls is not None:
        return cls
    from cyclonedds.idl import types as idl_types
    from cyclonedds.idl.types import int32, uint32

    sequence: Any = idl_types.sequence

    if msgtype == "builtin_interfaces/Time":
        cls = _struct(dds_type_name(msgtype), [("sec", int32), ("nanosec", uint32)])
    elif msgtype in ("std_msgs/Header", "Header"):
        cls = _struct(dds_type_name("std_msgs/Header"), [
            ("stamp", dds_type("builtin_interfaces/Time")), ("frame_id", str)])
    elif msgtype in ("std_msgs/String", "std_msgs/Bool"):
        data = {"std_msgs/String": str, "std_msgs/Bool": bool}[msgtype]
        cls = _struct(dds_type_name(msgtype), [("data", data)])
    else:
        try:
            text = definition(msgtype)
        except (FileNotFoundError, ValueError):
            raise WithmeError(f"Unknown message type {msgtype!r}.") from None
        fields = []
        for line in text.splitlines():
            parts = line.split("#", 1)[0].split()
            if len(parts) < 2:
                continue
            kind, name = parts[0], parts[1]
            array = kind.endswith("[]")
            base = kind[:-2] if array else kind
            py = dds_type(base) if "/" in base or base == "Header" else _builtin(base)
            fields.append((name, sequence[py] if array else py))
        cls = _struct(dds_type_name(msgtype), fields)
    _CLASSES[msgtype] = cls
    return cls


def sample(msgtype: str, fields: dict[str, Any]) -> Any:
    """An instance of :func:`dds_type` from a neutral message's ``fields`` (missing =
    zero/empty; :class:`~withme.io.rosmsg.Time` -> ``builtin_interfaces/Time``)."""
    cls = dds_type(msgtype)
    values = {}
    for f in dataclasses.fields(cls):
        v = fields.get(f.name)
        values[f.name] = _value(f.type, v)
    return cls(**values)


def _value(kind: Any, v: Any) -> Any:
    if isinstance(kind, type) and dataclasses.is_dataclass(kind):
        cls: Any = kind
        if isinstance(v, Time):
            return cls(sec=v.sec, nanosec=v.nanosec)
        return cls(**{f.name: _value(f.type, (v or {}).get(f.name))
                       for f in dataclasses.fields(kind)})
    if isinstance(v, (list, tuple)):
        return list(v)
    if v is None:  # a default: an empty sequence, "", False or 0
        if "sequence" in repr(kind).lower():
            return []
        return "" if kind is str else False if kind is bool else 0
    return v


def participant(domain: int | None = None) -> Any:
    """A Cyclone DDS participant in ``domain`` (default: ``ROS_DOMAIN_ID``, else 0), on
    the loopback interface unless ``CYCLONEDDS_URI`` says otherwise."""
    from withme.ros2 import require_cyclonedds

    require_cyclonedds()
    os.environ.setdefault("CYCLONEDDS_URI", LOOPBACK_CONFIG)
    from cyclonedds.domain import DomainParticipant

    if domain is None:
        raw = os.environ.get("ROS_DOMAIN_ID", "0") or "0"
        try:
            domain = int(raw)
        except ValueError:
            raise ConfigurationError(f"ROS_DOMAIN_ID: expected an integer, got {raw!r}.") from None
    if not 0 <= domain <= 232:
        raise ConfigurationError(f"ROS 2 domain id {domain}: expected 0 to 232.")
    return DomainParticipant(domain)


def ros2_qos() -> Any:
    """ROS 2's default QoS of a topic (reliable, volatile, keep last 10), plain CDR."""
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration

    return Qos(Policy.Reliability.Reliable(duration(milliseconds=100)),
               Policy.Durability.Volatile, Policy.History.KeepLast(10),
               Policy.DataRepresentation(use_cdrv0_representation=True))


def latched_qos() -> Any:
    """The QoS of a ROS 2 latched topic (reliable, transient local, keep last 1), plain
    CDR: a subscriber that comes later gets the last sample."""
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration

    return Qos(Policy.Reliability.Reliable(duration(milliseconds=100)),
               Policy.Durability.TransientLocal, Policy.History.KeepLast(1),
               Policy.DataRepresentation(use_cdrv0_representation=True))


class Ros2Publisher:
    """A frame sink (``write(frame)``, ``close()``) that publishes each frame's tracked ids,
    focus and with-me-ness, and the persons' face ids, on ROS-2-named DDS topics (see the
    module docstring).

    ``window``: the W window (s) the messages report; ``frame_id``: the camera's optical
    frame; ``stamp``: a frame's stamp (ns), by default the wall clock at the first frame
    plus the frame's time; ``ids``: the published id of a person of the core."""

    def __init__(self, window: float, *, domain: int | None = None,
                 frame_id: str = "camera_optical_frame",
                 stamp: Callable[[Any], int] | None = None,
                 ids: Callable[[int], str] = str) -> None:
        from cyclonedds.pub import DataWriter
        from cyclonedds.topic import Topic

        self.window = float(window)
        self.frame_id = frame_id
        self.ids = ids
        self._origin: int | None = None
        self._stamp = stamp
        self.participant = participant(domain)
        qos = ros2_qos()
        self.writers = {
            topic: DataWriter(self.participant, Topic(self.participant, dds_topic(topic),
                                                      dds_type(msgtype), qos=qos), qos=qos)
            for topic, msgtype in ROS2_TOPICS.items()}
        self.person_links = PersonLinks()
        #: the writers of the per-person topics of the persons in view (ROS topic -> writer)
        self.person_writers: dict[str, Any] = {}
        self.frames = 0

    def stamp_of(self, frame: Any) -> int:
        if self._stamp is not None:
            return int(self._stamp(frame))
        if self._origin is None:
            self._origin = time.time_ns() - round(frame.t * 1e9)
        return self._origin + round(frame.t * 1e9)

    def wait_for_subscribers(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s until every topic has a matched subscriber (DDS
        discovery takes a moment; samples written before are not kept: volatile)."""
        end = time.monotonic() + timeout
        while any(not w.get_matched_subscriptions() for w in self.writers.values()):
            if time.monotonic() >= end:
                return False
            time.sleep(0.05)
        return True

    def messages(self, frame: Any) -> list[Message]:
        """The frame's messages that go out (those of :data:`ROS2_TOPICS`)."""
        return [m for m in frame_messages(frame, self.stamp_of(frame), self.frame_id, None,
                                          self.window, ids=self.ids) if m.topic in ROS2_TOPICS]

    def write(self, frame: Any) -> None:
        self._persons(frame)
        for m in self.messages(frame):
            self.writers[m.topic].write(sample(m.msgtype, m.fields))
        self.frames += 1

    def _persons(self, frame: Any) -> None:
        """The per-person topics: written for the persons who came in view, their writers
        deleted (the topic taken down, as the ROS 1 node unregisters it) for those who
        left."""
        from cyclonedds.pub import DataWriter
        from cyclonedds.topic import Topic

        messages, left = self.person_links.update(frame, self.stamp_of(frame), self.ids)
        for key in left:
            for topic in person_topics(key):
                self.person_writers.pop(topic, None)  # the last reference: DDS deletes it
        for m in messages:
            writer = self.person_writers.get(m.topic)
            if writer is None:
                qos = latched_qos()
                writer = DataWriter(self.participant, Topic(
                    self.participant, dds_topic(m.topic), dds_type(m.msgtype), qos=qos), qos=qos)
                self.person_writers[m.topic] = writer
            writer.write(sample(m.msgtype, m.fields))

    def close(self) -> None:
        self.writers.clear()
        self.person_writers.clear()
