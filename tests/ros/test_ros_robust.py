"""``withme ros`` on a bus that misbehaves, with a real rosmaster (make test-ros): a second
node of the same name, a bag played twice, a burst faster than the node, a node killed
with SIGKILL and started again on the same session folder, ``ros-play`` interrupted."""

from __future__ import annotations

import json
import random
import signal
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip(
    "rospy", reason="rospy imports only in Debian's python3 with python3-rospy: make test-ros"
)
pytest.importorskip("cv2", reason="the 'pose' extra is not installed")

from rosbus import PHASES, Ros, by, drive, fixtures, start_node

from rosfixtures import stamp_ns

pytestmark = pytest.mark.ros

ros, clip = fixtures()


def _wait_for(condition, timeout: float, what: str) -> None:  # type: ignore[no-untyped-def]
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, what
        time.sleep(0.1)


def _lookup(ros: Ros, name: str) -> str | None:
    import rosgraph

    try:
        return str(rosgraph.Master("/test", master_uri=ros.uri).lookupNode(name))
    except rosgraph.MasterException:
        return None


def _summary(err: str) -> dict[str, int]:
    """The counts of the node's last line (``N images processed of M received; ...``)."""
    import re

    m = re.search(r"(\d+) images processed of (\d+) received; (\d+) dropped \((\d+) replaced "
                  r"by a newer one, (\d+) missing from the stamps, (\d+) bad, (\d+) out of "
                  r"order, (\d+) left at the end\)", err)
    assert m, err[-3000:]
    keys = ("processed", "received", "dropped", "replaced", "missing", "bad", "order", "left")
    return dict(zip(keys, (int(v) for v in m.groups()), strict=True))


def test_a_second_node_of_the_same_name(ros: Ros, tmp_path: Path) -> None:
    first = tmp_path / "first"
    start_node(ros, first)
    _wait_for(lambda: _lookup(ros, "/withme") is not None, 60, ros.stderr("node"))
    uri = _lookup(ros, "/withme")
    # a second withme node of the default name refuses at once; the first one runs on
    second = ros.start("second", [sys.executable, "-m", "withme", "ros", "--scene", "hri2016"])
    assert second.wait(60) == 2
    err = ros.stderr("second")
    assert "error: A node named /withme is running already (pid " in err, err
    assert "--anonymous" in err and "Traceback" not in err
    assert ros.procs["node"].poll() is None and _lookup(ros, "/withme") == uri
    # --anonymous: a unique name, side by side
    third = ros.start("third", [sys.executable, "-m", "withme", "ros", "--scene", "hri2016",
                                "--anonymous"])
    import rosgraph

    def anonymous() -> list[str]:
        state = rosgraph.Master("/test", master_uri=ros.uri).getSystemState()
        nodes = {n for _, names in state[0] for n in names}
        return sorted(n for n in nodes if n.startswith("/withme_"))

    _wait_for(lambda: bool(anonymous()), 60, ros.stderr("third"))
    assert third.poll() is None and _lookup(ros, "/withme") == uri
    # another program that takes the name anyway (rospy shuts the first one down): the
    # first one ends with a clear error, logs nothing through rospy after its shutdown
    # (which used to register /withme again and shut the newcomer down in turn)
    taker = ros.start("taker", [sys.executable, "-c", (
        "import rospy, time\n"
        "rospy.init_node('withme')\n"
        "print('up', flush=True)\n"
        "time.sleep(8)\n"
        "print('still', rospy.get_name(), not rospy.is_shutdown(), flush=True)\n")])
    assert ros.procs["node"].wait(60) == 2
    err = ros.stderr("node")
    assert "error: /withme: shut down by the ROS master: another node took this name" in err
    assert "publish() to a closed topic" not in err and "Traceback" not in err, err[-3000:]
    assert taker.wait(60) == 0
    assert "still /withme True" in (tmp_path / "taker.out").read_text()
    assert _lookup(ros, "/withme") != uri


def test_a_bag_played_twice(ros: Ros, tmp_path: Path, clip: Path) -> None:
    """The same 40 images, with the same stamps, twice (a second ``rosbag play``): the
    second pass is processed as well, after one line about the new time origin."""
    start_node(ros, tmp_path)
    got = drive(ros, tmp_path, clip, frames=40, phases=PHASES, extra=[{"replay": 40}])
    assert ros.interrupt("node") == 0
    w = by(got, "withmeness")
    for i in range(40):  # each stamp answered once per pass
        assert sum(r["stamp"] == stamp_ns(i) for r in w) == 2, i
    err = ros.stderr("node")
    assert err.count("time went back from") == 1, err[-3000:]
    assert "new time origin, t goes on at 1.333 s" in err  # one period after 39/30 s
    counts = _summary(err)
    assert counts["processed"] == 80 and counts["dropped"] == 0
    # the session folder's time goes on: the second pass after the first
    rows = (tmp_path / "session" / "focus.csv").read_text().splitlines()[1:]
    times = [float(r.split(",")[0]) for r in rows]
    assert len(times) == 80 and times == sorted(times) and times[40] == pytest.approx(1.3333)


def test_a_burst_faster_than_the_node(ros: Ros, tmp_path: Path, clip: Path) -> None:
    """120 images sent at 200 Hz (stamped at 30 Hz: a bag played faster), not waited
    for, with every tenth one left out after the first 30 (as a lossy link would), then
    one more, waited for: the node works on the newest image and accounts for every image
    of the camera, those it replaced and those missing from the stamps (the 9 left out,
    and any that rospy's queue dropped); /diagnostics says so."""
    start_node(ros, tmp_path)
    plan = {"frames": 10, "phases": PHASES, "extra": [{"burst": 120, "rate": 200.0,
                                                        "skip_every": 10, "after": 1.0},
                                                       {"count": 1}, {"pause": 2.0}]}
    got = drive(ros, tmp_path, clip, **plan)
    assert ros.interrupt("node") == 0
    sent = len(by(got, "sent"))
    assert sent == 112  # 120 minus every tenth after the first 30, and the last one
    counts = _summary(ros.stderr("node"))
    # every image of the camera (131 stamps) is accounted for, none twice
    assert counts["received"] + counts["missing"] == 131
    assert counts["received"] <= 10 + sent and counts["missing"] >= 9
    assert counts["replaced"] > 0  # the node was slower than 200 Hz
    assert counts["processed"] + counts["replaced"] + counts["left"] == counts["received"]
    assert counts["dropped"] == counts["replaced"] + counts["missing"] + counts["left"]
    assert counts["bad"] == counts["order"] == 0
    status = [r for r in by(got, "diagnostics") if r["name"] == "withme: /withme"]
    assert status, "no /diagnostics"
    last = status[-1]["values"]
    assert int(last["dropped (missing from the stamps)"]) == counts["missing"]
    assert int(last["images received"]) == counts["received"]
    assert float(last["camera rate (Hz)"]) == pytest.approx(30.0, rel=0.01)
    assert any(r["level"] == 1 for r in status)  # a warning while images were dropped
    w_stamps = {r["stamp"] for r in by(got, "withmeness")}
    assert len(w_stamps) == counts["processed"]


def test_a_killed_run_restarted_on_its_folder(ros: Ros, tmp_path: Path, clip: Path) -> None:
    start_node(ros, tmp_path)
    drive(ros, tmp_path, clip, frames=20, phases=PHASES)
    session = tmp_path / "session"
    rows = (session / "focus.csv").read_text().splitlines()
    assert len(rows) == 21
    pid = ros.procs["node"].pid
    ros.procs["node"].send_signal(signal.SIGKILL)
    ros.procs["node"].wait(10)
    start_node(ros, tmp_path)  # the same --out
    drive(ros, tmp_path, clip, frames=5, phases=PHASES)
    assert ros.interrupt("node") == 0
    kept = tmp_path / f"session.killed-{pid}"
    assert (kept / "focus.csv").read_text().splitlines() == rows  # the killed run's data
    assert len((session / "focus.csv").read_text().splitlines()) == 6  # the new run's
    err = ros.stderr("node")
    assert f"the run of pid {pid} ended without closing this folder (killed?); its files " \
           f"were moved to {kept}" in err


def test_ros_play_stops_on_every_interrupt(ros: Ros, tmp_path: Path, clip: Path) -> None:
    """Ctrl-C at random times while ``ros-play`` publishes 30 images a second, with a
    subscriber connected (publish() then writes to a socket): it ends every time."""
    listener = ros.start("listener", [sys.executable, "-c", (
        "import rospy\nfrom sensor_msgs.msg import Image\n"
        "rospy.init_node('image_listener')\n"
        "rospy.Subscriber('/camera/image_raw', Image, lambda m: None, queue_size=1)\n"
        "rospy.spin()\n")])
    rng = random.Random(24)
    for k in range(6):
        name = f"play{k}"
        ros.start(name, [sys.executable, "-m", "withme", "ros-play", str(clip), "--loop"])
        _wait_for(lambda n=name: "withme_camera" in json.dumps(_nodes(ros)), 60,
                  ros.stderr(name))
        time.sleep(rng.uniform(0.3, 2.0))
        assert ros.interrupt(name, timeout=15) == 0, ros.stderr(name)[-2000:]
        assert "Traceback" not in ros.stderr(name)
    assert listener.poll() is None


def _nodes(ros: Ros) -> list[str]:
    import rosgraph

    state = rosgraph.Master("/test", master_uri=ros.uri).getSystemState()
    return sorted({n for group in state for _, names in group for n in names})


def test_two_cameras_a_namespace_and_a_remap(ros: Ros, tmp_path: Path, clip: Path) -> None:
    """One node in namespace robot2 with its image topic remapped, one in the root
    namespace: each on its own topics, with face ids that differ (no TF collision); the
    crop of each face on /cropped; a face's topics unregistered once it has left."""
    import rosgraph

    a, b = tmp_path / "a", tmp_path / "b"
    start_node(ros, a, "__ns:=robot2", "camera/image_raw:=usb_cam/image", name="node_a")
    start_node(ros, b, name="node_b")
    got_a = drive(ros, a, clip, frames=15, phases=PHASES, ns="/robot2",
                  topic="/robot2/usb_cam/image", extra=[{"pause": 0.5}, {"blank": 5},
                                                         {"pause": 1.5}])
    state_a = rosgraph.Master("/test", master_uri=ros.uri).getSystemState()
    got_b = drive(ros, b, clip, frames=15, phases=PHASES)
    pub = {t: set(n) for t, n in rosgraph.Master("/test", master_uri=ros.uri)
           .getSystemState()[0]}
    sub = {t: set(n) for t, n in state_a[1]}
    assert "/robot2/withme" in sub["/robot2/usb_cam/image"]
    assert "/robot2/withme" in sub["/robot2/usb_cam/camera_info"]  # next to the remapped one
    assert "/robot2/withme" in sub["/robot2/withme/phase"]
    for topic in ("/withme/focus", "/withme/withmeness", "/humans/faces/tracked",
                  "/withme/description"):
        assert pub["/robot2" + topic] == {"/robot2/withme"}, topic
        assert pub[topic] == {"/withme"}, topic
    assert {"/robot2/withme", "/withme"} <= pub["/tf"] and \
        {"/robot2/withme", "/withme"} <= pub["/diagnostics"]  # global by convention
    ids_a = {i for r in by(got_a, "tracked") for i in r["ids"]}
    ids_b = {i for r in by(got_b, "tracked") for i in r["ids"]}
    assert len(ids_a) == len(ids_b) == 1 and ids_a != ids_b  # the faces differ
    # the persons are the keys of each node's own session folder, in its own namespace
    assert {r["person"] for r in by(got_a, "focus")} == {"person_1"}
    assert {r["person"] for r in by(got_b, "focus")} == {"person_1"}
    assert "/robot2/humans/persons/tracked" in pub and "/humans/persons/tracked" in pub
    (pid_a,), (pid_b,) = ids_a, ids_b
    faces_a = {r["child"] for r in by(got_a, "tf")}
    assert f"face_{pid_a}" in faces_a and f"face_{pid_b}" not in faces_a
    crops = by(got_a, "cropped")
    assert crops and all(r["person"] == pid_a and r["encoding"] == "bgr8" for r in crops)
    assert all(40 < r["width"] < 640 and 40 < r["height"] < 360 for r in crops), crops[:3]
    # the face left with the black frames: its topics are gone, the others stay
    tracked_last = by(got_a, "tracked")[-1]["ids"]
    assert tracked_last == []
    pub_a = {t for t, _ in state_a[0]}
    assert f"/robot2/humans/faces/{pid_a}/roi" not in pub_a
    assert f"/robot2/humans/faces/{pid_a}/cropped" not in pub_a
    assert "/robot2/humans/persons/person_1/face_id" not in pub_a  # the person's too
    assert "/robot2/humans/faces/tracked" in pub_a
    assert f"/humans/faces/{pid_b}/roi" in pub  # b's face is still in view


def test_each_kind_of_bad_input_reported_once(ros: Ros, tmp_path: Path, clip: Path) -> None:
    """Problems whose messages begin alike are kinds of their own (a 0x0 image and rows
    too short; a camera_info without calibration and one with a NaN focal length): one
    line each, however often they come; the node goes on."""
    start_node(ros, tmp_path)
    bad = [{"bad": 2, "kind": k, "gap": 0.3} for k in ("empty", "step", "empty", "step")]
    info = [{"bad_info": k, "count": 2} for k in ("zero", "nan", "zero", "nan")]
    got = drive(ros, tmp_path, clip, frames=5, phases=PHASES,
                extra=[*bad, *info, {"pause": 0.5}, {"count": 2}])
    assert ros.interrupt("node") == 0
    err = ros.stderr("node")
    assert err.count("image dropped: empty bgr8 image: 0x0 pixels") == 1, err[-3000:]
    assert err.count("image dropped: invalid bgr8 image: 4x2 pixels with 6 bytes a row") == 1
    assert err.count("camera_info has no calibration (K is all zeros); keeping") == 1
    assert err.count("Expected a positive focal length 'fx', but got nan.; keeping") == 1
    assert "Traceback" not in err
    counts = _summary(err)
    assert counts["bad"] == 8 and counts["processed"] == 7  # the 5 and the 2 after
    assert [s["answered"] for s in by(got, "sent") if "answered" in s] == [True, True]
