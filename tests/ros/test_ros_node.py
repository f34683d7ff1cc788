"""``withme ros`` on a real rosmaster, against real subscribers (needs rospy: make test-ros).

Each test starts its own ``rosmaster`` on a free loopback port, the node (``python -m withme
ros``) and the driver (tests/ros/ros_driver.py: the camera, TF and phases, and the subscribers),
each a process of its own, and stops them all at the end, also on failure.
"""

from __future__ import annotations

import csv
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip(
    "rospy", reason="rospy imports only in Debian's python3 with python3-rospy: make test-ros"
)
pytest.importorskip("cv2", reason="the 'pose' extra is not installed")

from rosbus import HERE, PHASES, Ros, by, drive, fixtures, start_node

from rosfixtures import OPTICAL, frame_time, stamp_ns, write_study
from withme.cli import main
from withme.data.cells import OTHER_TEXT, read_phase_cell

pytestmark = pytest.mark.ros

ros, clip = fixtures()


@pytest.fixture(scope="module")
def reference(clip: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[str]]:
    """``withme track`` on the same frames (the video file, the toy by trajectory)."""
    folder = tmp_path_factory.mktemp("ref")
    scene, config, phases = write_study(folder, tf=False)
    out = folder / "out"
    assert main(["track", str(clip), "--scene", str(scene), "--config", str(config),
                 "--phases", str(phases), "--out", str(out), "--no-progress",
                 "--attention", "paper"]) == 0
    return {name: (out / name).read_text().splitlines()[1:]
            for name in ("focus.csv", "withmeness.csv")}


def test_node_publishes_what_track_gives(ros: Ros, tmp_path: Path, clip: Path,
                                         reference: dict[str, list[str]]) -> None:
    start_node(ros, tmp_path, "--tf-target", "Robot=robot_head")  # robot_head: never on TF
    extra = [{"encoding": e, "count": 2} for e in ("rgb8", "bgra8", "mono8", "yuv422",
                                                    "yuv422_yuy2")]
    # the node keeps only the latest image (queue_size 1, as a real-time node should): the
    # pauses let it finish the frame before, and read a bad image before the next comes
    extra += [{"pause": 0.5}, {"bad": 3}, {"pause": 0.5}, {"encoding": "bgr8", "count": 1}]
    got = drive(ros, tmp_path, clip, frames=72, phases=PHASES, camera_info_from=3,
                 extra=extra)
    assert ros.interrupt("node") == 0

    stamps = [stamp_ns(i) for i in range(72)]
    focus = {r["stamp"]: r for r in by(got, "focus")}
    w = {r["stamp"]: r for r in by(got, "withmeness")}
    pid = focus[stamps[0]]["person"]  # a short random id (REP-155), the same throughout
    assert re.fullmatch("[a-z]{5}", pid), pid
    for i, (frow, wrow) in enumerate(zip(reference["focus.csv"], reference["withmeness.csv"],
                                         strict=True)):
        t, person, targets = frow.split(",")[:3]
        assert float(t) == frame_time(i) and person == "person_1"
        assert focus[stamps[i]]["person"] == pid and focus[stamps[i]]["known"]
        assert ("|".join(focus[stamps[i]]["targets"]) or OTHER_TEXT) == targets, i
        assert focus[stamps[i]]["frame_id"] == OPTICAL
        phase, wv = wrow.split(",")[2:4]
        assert w[stamps[i]]["phase"] == read_phase_cell(phase), i
        assert (w[stamps[i]]["w"] is None and wv == "") or f"{w[stamps[i]]['w']:.6f}" == wv, i
    assert any("Toy" in focus[s]["targets"] for s in stamps)  # TF moved the toy into focus
    tracked = {r["stamp"]: r["ids"] for r in by(got, "tracked")}
    assert all(tracked[s] == [pid] for s in stamps)
    tf = {(r["stamp"], r["child"]): r["parent"] for r in by(got, "tf")}
    assert all(tf[(s, f"face_{pid}")] == OPTICAL and tf[(s, f"gaze_{pid}")] == f"face_{pid}"
               for s in stamps)
    description = json.loads(by(got, "description")[0]["data"])
    assert description["scene"]["name"] == "toy-study"
    tf_of = {t["name"]: t["tf_frame"] for t in description["scene"]["targets"]}
    assert tf_of == {"Robot": "robot_head", "Toy": "toy"}

    # every encoding was read (a W per frame), the bad ones dropped, the node went on
    sent = by(got, "sent")
    assert [s["answered"] for s in sent if s["encoding"] != "16UC1"] == [True] * 11
    err = ros.stderr("node")
    assert err.count("unsupported image encoding '16UC1'") == 1, err[-3000:]
    assert err.count("no camera_info on /camera/camera_info yet") == 1
    assert err.count("no TF from 'camera_optical' to 'robot_head'") == 1
    assert "Traceback" not in err
    # the session folder has every frame the node took (72 + 11), complete after SIGINT
    rows = (tmp_path / "session" / "focus.csv").read_text().splitlines()[1:]
    assert len(rows) == 83


def test_compressed_images_and_their_camera_info(ros: Ros, tmp_path: Path,
                                                 clip: Path) -> None:
    """PNG CompressedImage frames, with a camera_info of another focal length than the
    default: the same focus as ``withme track`` with that calibration."""
    from withme.geometry.camera import CameraIntrinsics

    calibration = (420.0, 420.0, 330.0, 175.0)
    expected = _track_first_frames(clip, tmp_path / "ref", CameraIntrinsics(
        *calibration, width=640, height=360))
    default = _track_first_frames(clip, tmp_path / "ref_default", None)
    start_node(ros, tmp_path, "--image-topic", "/camera/image_raw/compressed")
    got = drive(ros, tmp_path, clip, frames=12, phases=PHASES, compressed="png",
                 camera=list(calibration))
    focus = {r["stamp"]: "|".join(r["targets"]) for r in by(got, "focus")}
    assert [focus[stamp_ns(i)] for i in range(12)] == [row[0] for row in expected]
    pid = by(got, "focus")[0]["person"]
    faces = {r["stamp"]: r["xyz"] for r in by(got, "tf") if r["child"] == f"face_{pid}"}
    for i in range(12):
        assert np.allclose(faces[stamp_ns(i)], expected[i][1], atol=2e-3), i
        # the default camera would put the face elsewhere: the camera_info was used
        assert not np.allclose(faces[stamp_ns(i)], default[i][1], atol=0.02), i


def _track_first_frames(clip: Path, folder: Path, camera: Any) -> list[tuple[str, list]]:
    """``withme track`` on the first 12 frames: (focus, sellion x y z) of each."""
    from withme.pipeline.track import run_tracker

    scene, config, phases = write_study(folder, tf=False)
    run_tracker(clip, scene, config, folder / "out", phases=phases, progress=False,
                camera=camera, max_frames=12, attention="paper")
    focus = [r.split(",")[2] for r in (folder / "out" / "focus.csv").read_text()
             .splitlines()[1:]]
    with (folder / "out" / "pose.csv").open() as f:
        poses = [[float(r["x"]), float(r["y"]), float(r["z"])] for r in csv.DictReader(f)]
    return list(zip(focus, poses, strict=True))


def test_master_goes_away_and_comes_back(ros: Ros, tmp_path: Path, clip: Path) -> None:
    import rosgraph

    start_node(ros, tmp_path)
    # 15 s of frames: the outage, the re-registration and the late listener all fit in it
    plan = {"clip": str(clip), "frames": 10, "phases": PHASES,
            "extra": [{"encoding": "bgr8", "count": 150, "gap": 0.1, "wait": False}]}
    (tmp_path / "plan.json").write_text(json.dumps(plan))
    out = tmp_path / "got.jsonl"
    driver = ros.start("driver", [sys.executable, str(HERE / "ros_driver.py"),
                                  str(tmp_path / "plan.json"), str(out)])

    def answered() -> int:
        return sum('"withmeness"' in line for line in out.read_text().splitlines()) \
            if out.exists() else 0

    end = time.monotonic() + 90
    while answered() < 12 and time.monotonic() < end:
        assert driver.poll() is None, ros.stderr("driver")[-2000:]
        time.sleep(0.1)
    assert answered() >= 12, ros.stderr("node")[-3000:]
    ros.stop_master()
    before = answered()
    end = time.monotonic() + 15  # the watchdog polls every second; a loaded machine is slower
    while "is gone;" not in ros.stderr("node") and time.monotonic() < end:
        time.sleep(0.2)
    time.sleep(2.0)
    during = answered() - before
    ros.start_master()  # the same port
    # the node logs "is back" once it has registered every topic again (publishers first,
    # then the image subscriber): waiting for the first publisher alone raced with the rest
    end = time.monotonic() + 15
    while "is back;" not in ros.stderr("node") and time.monotonic() < end:
        time.sleep(0.2)
    state: Any = rosgraph.Master("/test", master_uri=ros.uri).getSystemState()
    publishers = dict((t, n) for t, n in state[0])
    subscribers = dict((t, n) for t, n in state[1])
    assert "/withme" in publishers.get("/withme/focus", []), state
    assert "/withme" in subscribers.get("/camera/image_raw", []), state
    # a subscriber that starts now finds the node through the new master
    listener = ros.start("listener", [sys.executable, "-c", (
        "import rospy, sys\n"
        "from withme.ros.messages import message_class\n"
        "rospy.init_node('late_listener')\n"
        "m = rospy.wait_for_message('/withme/focus', message_class('withme_msgs/Focus'), 20)\n"
        "print('got', m.person)\n")])
    assert listener.wait(40) == 0, ros.stderr("listener")[-2000:]
    assert re.search("got [a-z]{5}", (tmp_path / "listener.out").read_text())
    assert driver.wait(60) == 0, ros.stderr("driver")[-2000:]
    assert ros.interrupt("node") == 0
    err = ros.stderr("node")
    assert err.count("is gone;") == 1 and err.count("is back;") == 1, err[-3000:]
    assert during > 5  # the node kept publishing to the connected driver meanwhile
    got = [json.loads(line) for line in out.read_text().splitlines()]
    w_stamps = {r["stamp"] for r in got if r["kind"] == "withmeness"}
    rows = (tmp_path / "session" / "focus.csv").read_text().splitlines()[1:]
    assert len(rows) == len(w_stamps) >= 60  # nothing written is lost
