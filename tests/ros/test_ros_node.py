"""``withme ros`` on a real rosmaster, against real subscribers (needs rospy: make test-ros).

Each test starts its own ``rosmaster`` on a free loopback port, the node (``python -m withme
ros``) and the driver (tests/ros/ros_driver.py: the camera, TF and phases, and the subscribers),
each a process of its own, and stops them all at the end, also on failure.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip(
    "rospy", reason="rospy imports only in Debian's python3 with python3-rospy: make test-ros"
)
pytest.importorskip("cv2", reason="the 'pose' extra is not installed")

from conftest import shared_path
from rosfixtures import OPTICAL, frame_time, sigint_default, stamp_ns, write_study
from withme.cli import main

pytestmark = pytest.mark.ros
HERE = Path(__file__).resolve().parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Ros:
    """A rosmaster and the processes of one test; :meth:`stop` ends them all."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.port = _free_port()
        self.uri = f"http://127.0.0.1:{self.port}/"
        self.env = {**os.environ, "ROS_MASTER_URI": self.uri, "ROS_IP": "127.0.0.1",
                    "ROS_HOME": str(folder / "ros_home"), "ROS_LOG_DIR": str(folder / "log"),
                    "PYTHONUNBUFFERED": "1"}
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.master: subprocess.Popen[bytes] | None = None

    def start_master(self) -> None:
        import rosgraph

        self.master = subprocess.Popen(
            ["rosmaster", "--core", "-p", str(self.port)], env=self.env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        end = time.monotonic() + 20
        while not rosgraph.is_master_online(self.uri):
            if time.monotonic() > end or self.master.poll() is not None:
                raise RuntimeError("rosmaster did not start")
            time.sleep(0.05)

    def stop_master(self) -> None:
        if self.master is not None and self.master.poll() is None:
            os.killpg(self.master.pid, signal.SIGTERM)
            self.master.wait(10)
        self.master = None

    def start(self, name: str, args: list[str]) -> subprocess.Popen[bytes]:
        out = (self.folder / f"{name}.out").open("wb")
        err = (self.folder / f"{name}.err").open("wb")
        proc = subprocess.Popen(args, env=self.env, stdout=out, stderr=err,
                                start_new_session=True, cwd=self.folder,
                                preexec_fn=sigint_default)
        self.procs[name] = proc
        return proc

    def stderr(self, name: str) -> str:
        return (self.folder / f"{name}.err").read_text(errors="replace")

    def interrupt(self, name: str, timeout: float = 20) -> int:
        proc = self.procs[name]
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        return proc.wait(timeout)

    def stop(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGINT)
        for proc in self.procs.values():
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(5)
        self.stop_master()


@pytest.fixture
def ros(tmp_path: Path) -> Iterator[Ros]:
    r = Ros(tmp_path)
    r.start_master()
    try:
        yield r
    finally:
        r.stop()


@pytest.fixture(scope="module")
def clip() -> Path:
    return shared_path("videos", "pyfeat_single_face.mp4")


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


def _node(ros: Ros, folder: Path, *extra: str) -> None:
    scene, config, _ = write_study(folder, tf=True)
    ros.start("node", [sys.executable, "-m", "withme", "ros", "--scene", str(scene),
                       "--config", str(config), "--attention", "paper",  # the toy: tf_frame
                       "--out", str(folder / "session"), *extra])


def _drive(ros: Ros, folder: Path, clip: Path, timeout: float = 120, **plan: Any) -> list[dict]:
    plan_path = folder / "plan.json"
    plan_path.write_text(json.dumps({"clip": str(clip), **plan}))
    out = folder / "got.jsonl"
    driver = ros.start("driver", [sys.executable, str(HERE / "ros_driver.py"), str(plan_path),
                                  str(out)])
    try:
        rc = driver.wait(timeout)
    except subprocess.TimeoutExpired:
        rc = None
    assert rc == 0, (rc, ros.stderr("driver")[-2000:], ros.stderr("node")[-3000:])
    return [json.loads(line) for line in out.read_text().splitlines()]


def _by(records: list[dict], kind: str) -> list[dict]:
    return [r for r in records if r["kind"] == kind]


PHASES = ['{"t": 0.0, "phase": "Talk"}', '{"t": 1.2, "phase": "Show"}']


def test_node_publishes_what_track_gives(ros: Ros, tmp_path: Path, clip: Path,
                                         reference: dict[str, list[str]]) -> None:
    _node(ros, tmp_path, "--tf-target", "Robot=robot_head")  # robot_head: never on TF
    extra = [{"encoding": e, "count": 2} for e in ("rgb8", "bgra8", "mono8", "yuv422",
                                                    "yuv422_yuy2")]
    # the node keeps only the latest image (queue_size 1, as a real-time node should): the
    # pauses let it finish the frame before, and read a bad image before the next comes
    extra += [{"pause": 0.5}, {"bad": 3}, {"pause": 0.5}, {"encoding": "bgr8", "count": 1}]
    got = _drive(ros, tmp_path, clip, frames=72, phases=PHASES, camera_info_from=3,
                 extra=extra)
    assert ros.interrupt("node") == 0

    stamps = [stamp_ns(i) for i in range(72)]
    focus = {r["stamp"]: r for r in _by(got, "focus")}
    w = {r["stamp"]: r for r in _by(got, "withmeness")}
    for i, (frow, wrow) in enumerate(zip(reference["focus.csv"], reference["withmeness.csv"],
                                         strict=True)):
        t, person, targets = frow.split(",")[:3]
        assert float(t) == frame_time(i) and person == "person_1"
        assert focus[stamps[i]]["person"] == "1" and focus[stamps[i]]["known"]
        assert "|".join(focus[stamps[i]]["targets"]) == targets, i
        assert focus[stamps[i]]["frame_id"] == OPTICAL
        phase, wv = wrow.split(",")[2:4]
        assert w[stamps[i]]["phase"] == phase, i
        assert (w[stamps[i]]["w"] is None and wv == "") or f"{w[stamps[i]]['w']:.6f}" == wv, i
    assert any("Toy" in focus[s]["targets"] for s in stamps)  # TF moved the toy into focus
    tracked = {r["stamp"]: r["ids"] for r in _by(got, "tracked")}
    assert all(tracked[s] == ["1"] for s in stamps)
    tf = {(r["stamp"], r["child"]): r["parent"] for r in _by(got, "tf")}
    assert all(tf[(s, "face_1")] == OPTICAL and tf[(s, "gaze_1")] == "face_1" for s in stamps)
    description = json.loads(_by(got, "description")[0]["data"])
    assert description["scene"]["name"] == "toy-study"
    tf_of = {t["name"]: t["tf_frame"] for t in description["scene"]["targets"]}
    assert tf_of == {"Robot": "robot_head", "Toy": "toy"}

    # every encoding was read (a W per frame), the bad ones dropped, the node went on
    sent = _by(got, "sent")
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
    from withme.camera import CameraIntrinsics

    calibration = (420.0, 420.0, 330.0, 175.0)
    expected = _track_first_frames(clip, tmp_path / "ref", CameraIntrinsics(
        *calibration, width=640, height=360))
    default = _track_first_frames(clip, tmp_path / "ref_default", None)
    _node(ros, tmp_path, "--image-topic", "/camera/image_raw/compressed")
    got = _drive(ros, tmp_path, clip, frames=12, phases=PHASES, compressed="png",
                 camera=list(calibration))
    focus = {r["stamp"]: "|".join(r["targets"]) for r in _by(got, "focus")}
    assert [focus[stamp_ns(i)] for i in range(12)] == [row[0] for row in expected]
    faces = {r["stamp"]: r["xyz"] for r in _by(got, "tf") if r["child"] == "face_1"}
    for i in range(12):
        assert np.allclose(faces[stamp_ns(i)], expected[i][1], atol=2e-3), i
        # the default camera would put the face elsewhere: the camera_info was used
        assert not np.allclose(faces[stamp_ns(i)], default[i][1], atol=0.02), i


def _track_first_frames(clip: Path, folder: Path, camera: Any) -> list[tuple[str, list]]:
    """``withme track`` on the first 12 frames: (focus, sellion x y z) of each."""
    from withme.tracker import run_tracker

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

    _node(ros, tmp_path)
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
    assert "got 1" in (tmp_path / "listener.out").read_text()
    assert driver.wait(60) == 0, ros.stderr("driver")[-2000:]
    assert ros.interrupt("node") == 0
    err = ros.stderr("node")
    assert err.count("is gone;") == 1 and err.count("is back;") == 1, err[-3000:]
    assert during > 5  # the node kept publishing to the connected driver meanwhile
    got = [json.loads(line) for line in out.read_text().splitlines()]
    w_stamps = {r["stamp"] for r in got if r["kind"] == "withmeness"}
    rows = (tmp_path / "session" / "focus.csv").read_text().splitlines()[1:]
    assert len(rows) == len(w_stamps) >= 60  # nothing written is lost
