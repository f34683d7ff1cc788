"""withme's ROS messages without ROS: the person key of the tables on REP-155's persons and
in withme's own messages, the per-person links over frames."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from withme.io.rosmsg import (
    KNOWN_TOPIC,
    PERSONS_TOPIC,
    TRACKED_TOPIC,
    PersonLinks,
    frame_messages,
    person_topics,
)

UPDATE = SimpleNamespace(phase="", w=float("nan"), d_w=0.0, d_e=0.0)
POSE = SimpleNamespace(rotation=np.eye(3), translation=np.array([0.0, 0.0, 0.5]),
                       box=(10.0, 20.0, 30.0, 40.0), quality=0.9)


def person(pid: int, in_view: bool, name: str | None = None) -> SimpleNamespace:
    """A person of the core's frame; ``name``: the role a seat gave them."""
    return SimpleNamespace(person=pid, name=name or f"person_{pid}", pose=POSE if in_view else None,
                           update=UPDATE, focus=None, targets=("Robot",) if in_view else None)


def test_persons_are_named_by_the_tables_key_and_faces_by_their_id() -> None:
    """A person with a role (focus.csv names them ``Child``) is still ``person_<n>`` on the
    bus, the key of pose.csv and session.json; the face keeps the node's face id."""
    frame = SimpleNamespace(persons=[person(2, True, "Child"), person(5, False)])
    ids = {2: "qwert", 5: "asdfg"}
    got = frame_messages(frame, 1000, "cam", (640, 480), 30.0, ids=ids.__getitem__)
    by_topic: dict[str, list] = {}
    for m in got:
        by_topic.setdefault(m.topic, []).append(m.fields)
    assert [f["ids"] for f in by_topic[TRACKED_TOPIC]] == [["qwert"]]  # faces in view
    assert [f["ids"] for f in by_topic[PERSONS_TOPIC]] == [["person_2"]]  # persons in view
    assert [f["ids"] for f in by_topic[KNOWN_TOPIC]] == [["person_2", "person_5"]]
    assert [f["person"] for f in by_topic["/withme/focus"]] == ["person_2", "person_5"]
    assert [f["known"] for f in by_topic["/withme/focus"]] == [True, False]
    assert [f["person"] for f in by_topic["/withme/withmeness"]] == ["person_2", "person_5"]
    assert "/humans/faces/qwert/roi" in by_topic and "/humans/faces/asdfg/roi" not in by_topic
    tf = [t["child_frame_id"] for t in by_topic["/tf"][0]["transforms"]]
    assert tf == ["face_qwert", "gaze_qwert"]


def test_person_links_come_with_the_person_and_go_with_them() -> None:
    links = PersonLinks()
    faces = {1: "aaaaa", 2: "bbbbb"}

    def step(*in_view: int) -> tuple[list[tuple[str, object, bool]], list[str]]:
        frame = SimpleNamespace(persons=[person(p, p in in_view) for p in (1, 2)])
        messages, left = links.update(frame, 7, faces.__getitem__)
        return [(m.topic, m.fields["data"], m.latched) for m in messages], left

    assert step(1, 2) == ([
        ("/humans/persons/person_1/face_id", "aaaaa", True),
        ("/humans/persons/person_1/anonymous", True, True),
        ("/humans/persons/person_2/face_id", "bbbbb", True),
        ("/humans/persons/person_2/anonymous", True, True)], [])
    assert step(1, 2) == ([], [])  # latched: nothing new while nothing changes
    assert step(1) == ([], ["person_2"])  # person_2 left: their topics come down
    assert person_topics("person_2") == ("/humans/persons/person_2/face_id",
                                         "/humans/persons/person_2/anonymous")
    faces[2] = "ccccc"
    assert step(1, 2) == ([("/humans/persons/person_2/face_id", "ccccc", True),
                           ("/humans/persons/person_2/anonymous", True, True)], [])
    faces[1] = "ddddd"  # a new face of a person in view: the link changes
    assert step(1, 2)[0] == [("/humans/persons/person_1/face_id", "ddddd", True),
                             ("/humans/persons/person_1/anonymous", True, True)]
