"""withme's results on ROS-2-named DDS topics (the ``ros2`` extra, Cyclone DDS), read back
by a second participant in another process over the loopback interface. No ROS 2 here:
this checks the names, types and contents on the wire, not a ROS 2 node (docs/ros-robot.md).
"""

from __future__ import annotations

import dataclasses
import json
import math
import random
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("cyclonedds", reason="the 'ros2' extra (cyclonedds) is not installed")
pytest.importorskip("cv2", reason="the 'pose' extra is not installed")

from conftest import ROOT, shared_path
from rosfixtures import write_study

FRAMES = 12


def test_dds_names_of_ros2() -> None:
    from withme.ros2.dds import dds_topic, dds_type, dds_type_name

    assert dds_topic("/withme/focus") == "rt/withme/focus"
    assert dds_type_name("hri_msgs/IdsList") == "hri_msgs::msg::dds_::IdsList_"
    focus = dds_type("withme_msgs/Focus")
    names = [f.name for f in dataclasses.fields(focus)]
    assert names == ["header", "person", "known", "targets", "scene_targets", "angles",
                     "probability_targets", "probabilities"]  # the .msg's fields, in order
    header = dataclasses.fields(dds_type("std_msgs/Header"))
    assert [f.name for f in header] == ["stamp", "frame_id"]  # ROS 2's: no seq


def test_focus_and_withmeness_read_back_by_another_participant(tmp_path: Path) -> None:
    from withme.cli.ros import DEFAULTS, build_core
    from withme.io.video import open_source
    from withme.ros2.dds import Ros2Publisher

    clip = shared_path("videos", "pyfeat_single_face.mp4")
    scene, config, _ = write_study(tmp_path, tf=False)
    core, _ = build_core({**DEFAULTS, "scene": str(scene), "config": str(config),
                          "attention": "paper"})
    domain = random.Random().randrange(100, 230)  # away from other tests' and ROS 2's 0
    out = tmp_path / "read.json"
    reader = subprocess.Popen([sys.executable, str(ROOT / "tests" / "ros2_reader.py"),
                               str(domain), str(FRAMES), str(out)], stdout=subprocess.PIPE,
                              text=True)
    try:
        assert reader.stdout is not None and reader.stdout.readline().strip() == "ready"
        base = 1_700_000_000_000_000_000
        pub = Ros2Publisher(core.config.window, domain=domain, frame_id="camera_optical",
                            stamp=lambda frame: base + round(frame.t * 1e9))
        assert pub.wait_for_subscribers(30), "the reader was not discovered"
        sent = []
        for index, t, image in open_source(clip):
            if index >= FRAMES:
                break
            frame = core.process(image, t, index)
            sent += pub.messages(frame)
            pub.write(frame)
        assert reader.wait(60) == 0
    finally:
        if reader.poll() is None:
            reader.kill()
    got = json.loads(out.read_text())
    assert ["rt/withme/focus", "withme_msgs::msg::dds_::Focus_"] in got["writers"]
    assert ["rt/withme/withmeness", "withme_msgs::msg::dds_::WithMeness_"] in got["writers"]
    assert ["rt/humans/faces/tracked", "hri_msgs::msg::dds_::IdsList_"] in got["writers"]
    for topic in ("/withme/focus", "/withme/withmeness", "/humans/faces/tracked",
                  "/humans/persons/tracked", "/humans/persons/known"):
        samples = got["samples"][topic]
        expected = [m.fields for m in sent if m.topic == topic]
        assert len(samples) == len(expected) == FRAMES, topic
        for s, e in zip(samples, expected, strict=True):
            stamp = e["header"]["stamp"]
            assert s["header"] == {"stamp": {"sec": stamp.sec, "nanosec": stamp.nanosec},
                                   "frame_id": "camera_optical"}
            for key, value in e.items():
                if key == "header":
                    continue
                if isinstance(value, float):
                    assert (s[key] is None and math.isnan(value)) or \
                        s[key] == pytest.approx(value, rel=1e-6, abs=1e-6), (topic, key)
                elif isinstance(value, list) and value and isinstance(value[0], float):
                    assert s[key] == pytest.approx(value, rel=1e-6), (topic, key)
                else:
                    assert s[key] == value, (topic, key)
    focus = got["samples"]["/withme/focus"]
    # the person by the tables' key; their face by the core's id, linked by face_id
    assert all(f["known"] and f["person"] == "person_1" for f in focus)
    assert {tuple(f["targets"]) for f in focus} >= {("Robot",)}
    samples = got["samples"]
    assert [s["ids"] for s in samples["/humans/persons/tracked"]] == [["person_1"]] * FRAMES
    assert [s["ids"] for s in samples["/humans/faces/tracked"]] == [["1"]] * FRAMES
    assert samples["/humans/persons/person_1/face_id"] == [{"data": "1"}]
    assert samples["/humans/persons/person_1/anonymous"] == [{"data": True}]
    assert ["rt/humans/persons/person_1/face_id", "std_msgs::msg::dds_::String_"] in \
        got["writers"]


def test_a_person_who_leaves_has_their_topics_taken_down() -> None:
    """A person out of view: their face_id's writer is deleted (a reader no longer matches
    it); back in view: written again."""
    import time
    from types import SimpleNamespace

    import numpy as np
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    from withme.ros2.dds import Ros2Publisher, dds_topic, dds_type, latched_qos

    pose = SimpleNamespace(rotation=np.eye(3), translation=np.array([0.0, 0.0, 0.5]))
    update = SimpleNamespace(phase="", w=float("nan"), d_w=0.0, d_e=0.0)

    def frame(t: float, in_view: bool) -> SimpleNamespace:
        person = SimpleNamespace(person=3, pose=pose if in_view else None, update=update,
                                 focus=None, targets=() if in_view else None)
        return SimpleNamespace(t=t, persons=[person])

    pub = Ros2Publisher(1.0, domain=random.Random().randrange(100, 230), ids=lambda p: "abcde")
    topic = "/humans/persons/person_3/face_id"
    qos = latched_qos()
    reader = DataReader(pub.participant, Topic(pub.participant, dds_topic(topic),
                                               dds_type("std_msgs/String"), qos=qos), qos=qos)

    def matched() -> int:
        end = time.monotonic() + 5
        n = len(reader.get_matched_publications())
        while time.monotonic() < end and n != (topic in pub.person_writers):
            time.sleep(0.05)
            n = len(reader.get_matched_publications())
        return n

    pub.write(frame(0.0, True))
    assert matched() == 1
    end = time.monotonic() + 5
    got: list = []
    while not got and time.monotonic() < end:
        got = [s.data for s in reader.take(10)]
        time.sleep(0.02)
    assert got == ["abcde"]
    assert [m.fields["ids"] for m in pub.messages(frame(0.1, False))
            if m.topic.startswith("/humans/persons/")] == [[], ["person_3"]]  # known, not seen
    pub.write(frame(0.1, False))
    assert topic not in pub.person_writers and matched() == 0
    pub.write(frame(0.2, True))
    assert matched() == 1
    pub.close()


def test_track_ros2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``withme track VIDEO --ros2``: the same focus on the DDS topic as in focus.csv."""
    from withme.cli import main

    clip = shared_path("videos", "pyfeat_single_face.mp4")
    domain = random.Random().randrange(100, 230)
    out = tmp_path / "read.json"
    reader = subprocess.Popen([sys.executable, str(ROOT / "tests" / "ros2_reader.py"),
                               str(domain), "72", str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert reader.stdout is not None and reader.stdout.readline().strip() == "ready"
        assert main(["track", str(clip), "--scene", "hri2016", "--out", str(tmp_path / "s"),
                     "--no-progress", "--ros2", "--ros2-domain", str(domain),
                     "--ros2-wait", "30"]) == 0
        assert reader.wait(60) == 0
    finally:
        if reader.poll() is None:
            reader.kill()
    got = json.loads(out.read_text())["samples"]["/withme/focus"]
    rows = (tmp_path / "s" / "focus.csv").read_text().splitlines()[1:]
    assert len(got) == len(rows) == 72
    assert ["|".join(f["targets"]) for f in got] == [r.split(",")[3] for r in rows]
