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
    tracked = {r["stamp"]: r["ids"] for r in by(got, "tracked")}
    pid = tracked[stamps[0]][0]  # a short random face id (REP-155), the same throughout
    assert re.fullmatch("[a-z]{5}", pid), pid
    for i, (frow, wrow) in enumerate(zip(reference["focus.csv"], reference["withmeness.csv"],
                                         strict=True)):
        t, person, role, targets = frow.split(",")[:4]
        assert float(t) == frame_time(i) and person == "person_1" and role == "-"
        assert focus[stamps[i]]["person"] == person and focus[stamps[i]]["known"]
        assert ("|".join(focus[stamps[i]]["targets"]) or OTHER_TEXT) == targets, i
        assert focus[stamps[i]]["frame_id"] == OPTICAL
        phase, wv = wrow.split(",")[3:5]
        assert w[stamps[i]]["phase"] == read_phase_cell(phase), i
        assert (w[stamps[i]]["w"] is None and wv == "") or f"{w[stamps[i]]['w']:.6f}" == wv, i
    assert any("Toy" in focus[s]["targets"] for s in stamps)  # TF moved the toy into focus
    assert all(tracked[s] == [pid] for s in stamps)
    assert {r["person"]: r["face"] for r in by(got, "face_id")} == {"person_1": pid}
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
    pid = by(got, "tracked")[0]["ids"][0]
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
    focus = [r.split(",")[3] for r in (folder / "out" / "focus.csv").read_text()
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
    assert "got person_1" in (tmp_path / "listener.out").read_text()
    assert driver.wait(60) == 0, ros.stderr("driver")[-2000:]
    assert ros.interrupt("node") == 0
    err = ros.stderr("node")
    assert err.count("is gone;") == 1 and err.count("is back;") == 1, err[-3000:]
    assert during > 5  # the node kept publishing to the connected driver meanwhile
    got = [json.loads(line) for line in out.read_text().splitlines()]
    w_stamps = {r["stamp"] for r in got if r["kind"] == "withmeness"}
    rows = (tmp_path / "session" / "focus.csv").read_text().splitlines()[1:]
    assert len(rows) == len(w_stamps) >= 60  # nothing written is lost


def test_one_person_key_on_the_bus_and_in_the_session_folder(ros: Ros, tmp_path: Path) -> None:
    """The generated two-person video through the node with ``--out``: the persons on
    REP-155's ``/humans/persons/tracked`` are the keys of the session folder's focus.csv
    and pose.csv, frame by frame; each person's latched ``face_id`` is their face on
    ``/humans/faces/tracked``; withme's focus and W name them by the same key, with the
    focus of focus.csv; the person who leaves the view has their per-person topics taken
    down, and up again with the same face when they are back."""
    pytest.importorskip("skimage")
    from withme.pose import unavailable_reason

    if unavailable_reason("mesh"):
        pytest.skip(f"mesh: {unavailable_reason('mesh')}")
    from withme.synthetic.session import TWO_PERSON_SCENE, two_person_video

    fps = 10.0
    video = two_person_video(fps=fps)  # the Facilitator (right) is away from 8 to 10 s
    scene = tmp_path / "scene.toml"  # without its seats: no roles, persons by their key
    scene.write_text(TWO_PERSON_SCENE.split("[seats.", 1)[0], encoding="utf-8")
    session = tmp_path / "session"
    ros.start("node", [sys.executable, "-m", "withme", "ros", "--scene", str(scene),
                       "--out", str(session)])
    c = video.camera
    got = drive(ros, tmp_path, Path("unused"), timeout=400, video={"fps": fps},
                camera=[c.fx, c.fy, c.cx, c.cy], size=list(video.size), graph=True)
    assert ros.interrupt("node") == 0
    assert "Traceback" not in ros.stderr("node")

    stamps = [stamp_ns(i) for i in range(video.n)]
    stamp_of = {frame_time(i): stamp_ns(i) for i in range(video.n)}
    with (session / "focus.csv").open(encoding="utf-8") as f:
        focus_rows = list(csv.DictReader(f))
    with (session / "pose.csv").open(encoding="utf-8") as f:
        pose_rows = list(csv.DictReader(f))
    keys = {r["person"] for r in focus_rows}
    assert len(keys) == 2 and all(re.fullmatch(r"person_\d+", k) for k in keys), keys
    assert len({r["t"] for r in focus_rows}) == video.n  # every frame was processed

    # the persons on the bus are the session folder's, frame by frame
    persons = {r["stamp"]: r["ids"] for r in by(got, "persons")}
    known = {r["stamp"]: r["ids"] for r in by(got, "known")}
    faces = {r["stamp"]: r["ids"] for r in by(got, "tracked")}
    assert set(persons) == set(faces) == set(stamps)
    assert set().union(*map(set, persons.values())) == keys
    in_pose: dict[int, set[str]] = {s: set() for s in stamps}
    for r in pose_rows:
        in_pose[stamp_of[float(r["t"])]].add(r["person"])
    assert all(set(persons[s]) == in_pose[s] for s in stamps)

    # each person is linked (latched) to one face id, the one on /humans/faces/tracked
    links: dict[str, set[str]] = {}
    for r in by(got, "face_id"):
        links.setdefault(r["person"], set()).add(r["face"])
    assert set(links) == keys and all(len(v) == 1 for v in links.values()), links
    face_of = {k: next(iter(v)) for k, v in links.items()}
    assert len(set(face_of.values())) == 2
    assert all(re.fullmatch("[a-z]{5}", f) for f in face_of.values())  # REP-155's short ids
    assert all(sorted(face_of[k] for k in persons[s]) == sorted(faces[s]) for s in stamps)
    assert {(r["person"], r["data"]) for r in by(got, "anonymous")} == {(k, True) for k in keys}

    # withme's messages name the persons by the same key, with focus.csv's focus
    focus = {(r["stamp"], r["person"]): r for r in by(got, "focus")}
    assert {p for _, p in focus} == {r["person"] for r in by(got, "withmeness")} == keys
    for row in focus_rows:
        m = focus[(stamp_of[float(row["t"])], row["person"])]
        expected = ("|".join(m["targets"]) or OTHER_TEXT) if m["known"] else "?"
        assert expected == row["targets"], row

    # the one who left: out of tracked, still known, per-person and per-face topics down
    graph = {r["stamp"]: set(r["topics"]) for r in by(got, "graph")}
    everyone = sorted(keys)
    away = [s for s in stamps if len(persons[s]) == 1]
    assert len(away) >= 10, "nobody left the view"
    (gone,) = set(keys) - set(persons[away[0]])
    back = [s for s in stamps if s > away[-1] and gone in persons[s]]
    assert back, f"{gone} did not come back"
    for s in away:
        assert sorted(known[s]) == everyone
        assert not {f"/humans/persons/{gone}/face_id", f"/humans/persons/{gone}/anonymous",
                    f"/humans/faces/{face_of[gone]}/roi"} & graph[s], graph[s]
        (stayed,) = persons[s]
        assert f"/humans/persons/{stayed}/face_id" in graph[s]
    assert {f"/humans/persons/{gone}/face_id", f"/humans/persons/{gone}/anonymous"} <= \
        graph[back[0]]
    # their latched face id came again from the new publisher, the same face
    assert sum(r["person"] == gone for r in by(got, "face_id")) >= 2
