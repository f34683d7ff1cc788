"""ROS bags in and out (rosbags, no ROS): the same focus as the video, and a round trip."""

from __future__ import annotations

import math
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags", reason="the 'bags' extra (rosbags) is not installed")
pytest.importorskip("cv2", reason="the 'pose' extra is not installed")

from conftest import shared_path
from rosfixtures import (
    IMAGE_TOPIC,
    OPTICAL,
    PHASES,
    clip_frames,
    make_bag,
    sigint_default,
    stamp_ns,
    write_study,
)
from withme.cli import main
from withme.errors import WithmeError, WithmeWarning
from withme.io.rosbag import BagSource, RawBagWriter, is_bag, open_bag
from withme.io.rosmsg import Message, header

#: The paper's cone: the study's toy passes through it (the default, probabilistic model
#: keeps the focus on the robot for this short clip).
PAPER = ["--attention", "paper"]


def _rows(path: Path) -> list[str]:
    return path.read_text(encoding="utf-8").splitlines()


@pytest.fixture(scope="module")
def clip() -> Path:
    return shared_path(*("videos", "pyfeat_single_face.mp4"))


@pytest.fixture(scope="module")
def frames(clip: Path) -> list[np.ndarray]:
    return clip_frames(clip)


@pytest.fixture(scope="module")
def reference(clip: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``withme track`` on the video file, the toy moving by the scene's trajectory."""
    folder = tmp_path_factory.mktemp("video")
    scene, config, phases = write_study(folder, tf=False)
    out = folder / "out"
    assert main(["track", str(clip), "--scene", str(scene), "--config", str(config),
                 "--phases", str(phases), "--out", str(out), "--no-progress", *PAPER]) == 0
    return out


def test_reference_focus_changes(reference: Path) -> None:
    """The study is a real test: the toy enters and leaves the focus."""
    rows = [r.split(",")[3] for r in _rows(reference / "focus.csv")[1:]]
    assert len(rows) == 72
    with_toy = sum("Toy" in r for r in rows)
    assert 5 < with_toy < 60, with_toy
    assert rows[0] == "Robot" and rows[-1] == "Robot"


@pytest.mark.parametrize(("fmt", "name", "tf_option"), [
    ("rosbag1", "in.bag", []),  # the toy's TF frame from the scene's tf_frame key
    ("mcap", "in_mcap", ["--tf-target", "Toy=toy"]),  # ... and from the option
])
def test_bag_gives_the_focus_of_the_video_and_bag_out_round_trips(
    fmt: str, name: str, tf_option: list[str], frames: list[np.ndarray], reference: Path,
    tmp_path: Path,
) -> None:
    from rosbags.highlevel import AnyReader

    bag = make_bag(frames, tmp_path / name, fmt)
    assert is_bag(bag)
    scene, config, phases = write_study(tmp_path, tf=True)
    out, bag_out = tmp_path / "out", tmp_path / ("out.bag" if fmt == "rosbag1" else "out_mcap")
    assert main(["track", str(bag), "--image-topic", IMAGE_TOPIC, "--scene", str(scene),
                 "--config", str(config), "--phases", str(phases), *tf_option, *PAPER,
                 "--out", str(out), "--no-progress", "--bag-out", str(bag_out)]) == 0
    for log in ("focus.csv", "withmeness.csv"):
        assert _rows(out / log) == _rows(reference / log), log

    # read back with rosbags itself: every message there, stamped with its image's stamp
    focus_rows = [r.split(",") for r in _rows(out / "focus.csv")[1:]]
    w_rows = [r.split(",") for r in _rows(out / "withmeness.csv")[1:]]
    with AnyReader([bag_out]) as reader:
        got: dict[str, list[tuple[int, object]]] = {}
        for conn, ts, raw in reader.messages():
            got.setdefault(conn.topic, []).append((ts, reader.deserialize(raw, conn.msgtype)))
    from withme.data.cells import read_phase_cell

    stamps = [stamp_ns(i) for i in range(72)]
    for topic in ("/tf", "/humans/faces/tracked", "/humans/faces/1/roi", "/withme/focus",
                  "/withme/withmeness"):
        assert [ts for ts, _ in got[topic]] == stamps, topic
        assert all(_stamp(m) == ts for ts, m in got[topic] if hasattr(m, "header")), topic
    for (ts, tf), (_, focus), (_, w), row, wrow in zip(
        got["/tf"], got["/withme/focus"], got["/withme/withmeness"], focus_rows, w_rows,
        strict=True,
    ):
        assert [t.child_frame_id for t in tf.transforms] == ["face_1", "gaze_1"]
        assert tf.transforms[0].header.frame_id == OPTICAL
        assert _stamp(tf.transforms[0]) == ts
        assert focus.person == "person_1" and focus.known  # the key of focus.csv
        assert w.person == row[1] == wrow[1] == "person_1"
        assert row[2] == wrow[2] == "-"  # no seat: no role
        assert "|".join(focus.targets) == row[3]
        assert w.phase == read_phase_cell(wrow[3])  # no phase: "-" in the table, "" on the bus
        assert (math.isnan(w.w) and wrow[4] == "") or f"{w.w:.6f}" == wrow[4]
    assert [ids.ids for _, ids in got["/humans/faces/tracked"]] == [["1"]] * 72
    # REP-155's person: the tables' key, linked once (latched) to its face id
    assert [ids.ids for _, ids in got["/humans/persons/tracked"]] == [["person_1"]] * 72
    assert [ids.ids for _, ids in got["/humans/persons/known"]] == [["person_1"]] * 72
    assert [(ts, m.data) for ts, m in got["/humans/persons/person_1/face_id"]] == [
        (stamps[0], "1")]
    assert [m.data for _, m in got["/humans/persons/person_1/anonymous"]] == [True]
    roi = got["/humans/faces/1/roi"][0][1]
    assert 0 < roi.xmin < roi.xmax < 1 and 0 < roi.ymin < roi.ymax < 1
    phase_msgs = [(ts, m.data) for ts, m in got["/withme/phase"]]
    # Talk ends where Show starts (t = 1.2 s, frame 36): both changes, in order
    assert phase_msgs == [(stamp_ns(0), "phase Talk"), (stamp_ns(36), "phase"),
                          (stamp_ns(36), "phase Show")]
    assert [p for _, _, p in PHASES] == ["Talk", "Show"]
    assert len(got["/withme/description"]) == 1
    assert '"Toy"' in got["/withme/description"][0][1].data


def _stamp(msg: object) -> int:
    s = msg.header.stamp  # type: ignore[attr-defined]
    return int(s.sec) * 10**9 + int(s.nanosec)


@pytest.mark.parametrize("encoding", ["rgb8", "bgra8", "mono8", "yuv422", "yuv422_yuy2"])
def test_bag_image_encodings(encoding: str, frames: list[np.ndarray], tmp_path: Path) -> None:
    import cv2

    bag = make_bag(frames[:3], tmp_path / "enc.bag", "rosbag1", encoding=encoding, tf=False)
    got = [img for _, _, img in open_bag(bag, IMAGE_TOPIC)]
    assert len(got) == 3
    for ours, theirs in zip(got, frames[:3], strict=True):
        assert ours.shape == theirs.shape and ours.dtype == np.uint8
        if encoding == "mono8":
            grey = cv2.cvtColor(theirs, cv2.COLOR_BGR2GRAY)
            assert np.array_equal(ours[:, :, 0], grey)
        elif encoding.startswith("yuv"):  # chroma halved: close, not equal
            assert np.abs(ours.astype(int) - theirs.astype(int)).mean() < 4
        else:
            assert np.array_equal(ours, theirs)


def test_compressed_images_and_sqlite3(frames: list[np.ndarray], tmp_path: Path) -> None:
    bag = make_bag(frames[:3], tmp_path / "png_sqlite", "sqlite3", compressed=True, tf=False)
    src = open_bag(bag)  # its only image topic
    assert src.image_topic == IMAGE_TOPIC + "/compressed"
    assert src.camera is not None and src.camera.width == 640
    got = list(src)
    assert [t for _, t, _ in got] == pytest.approx([i / 30 for i in range(3)], abs=1e-9)
    assert all(np.array_equal(a, b) for (_, _, a), b in zip(got, frames[:3], strict=True))
    assert src.stamps == [stamp_ns(i) for i in range(3)]
    assert src.frame_ids == [OPTICAL] * 3


def test_missing_topic_lists_the_image_topics(frames: list[np.ndarray], tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    bag = make_bag(frames[:2], tmp_path / "two.bag", "rosbag1", tf=False)
    with pytest.raises(WithmeError, match=r"/camera/rgb is not in the bag; the bag's image "
                       r"topics: /camera/image_raw \(Image, 2\)"):
        open_bag(bag, "/camera/rgb")
    with pytest.raises(WithmeError, match=r"/camera/camera_info is a sensor_msgs/msg/"
                       r"CameraInfo; the bag's image topics: /camera/image_raw"):
        open_bag(bag, "/camera/camera_info")
    scene, config, _ = write_study(tmp_path, tf=True)
    assert main(["track", str(bag), "--image-topic", "/nope", "--scene", str(scene),
                 "--config", str(config), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and "/camera/image_raw (Image, 2)" in err and "Traceback" not in err


def test_no_camera_info_and_missing_tf_frame_warn_once(frames: list[np.ndarray],
                                                       tmp_path: Path) -> None:
    from withme.io.scenefile import read_scene

    bag = make_bag(frames[:4], tmp_path / "bare.bag", "rosbag1", camera_info=False)
    scene_path, _, _ = write_study(tmp_path, tf=True)
    scene = read_scene(scene_path)
    with pytest.warns(WithmeWarning, match="no camera_info on /camera/camera_info"):
        src = open_bag(bag, IMAGE_TOPIC)
    assert src.camera is None
    with pytest.warns(WithmeWarning, match=r"TF frames robot_head are not in the bag's /tf"):
        src.follow_tf(scene, {"Toy": "robot_head"})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        n = sum(1 for _ in src)
    assert n == 4
    missing = [w for w in caught if "no TF from 'camera_optical' to 'robot_head'" in str(w.message)]
    assert len(missing) == 1  # once, not per frame
    # the toy keeps its scene position (far away: out of any focus)
    assert np.allclose(scene.transform("Toy").translation, [0.0, 5.0, 5.0])


def test_tf_target_follows_the_bag(frames: list[np.ndarray], tmp_path: Path) -> None:
    from rosfixtures import toy_optical
    from withme.io.scenefile import read_scene

    bag = make_bag(frames[:3], tmp_path / "tf.bag", "rosbag1")
    scene = read_scene(write_study(tmp_path, tf=True)[0])
    src = open_bag(bag, IMAGE_TOPIC)
    src.follow_tf(scene, {"Toy": "toy"})
    for _, t, _ in src:
        view = scene.view(t)
        k = view.names.index("Toy")
        assert np.allclose(view.positions[k], toy_optical(round(t, 4)), atol=1e-9)


def test_corrupt_and_truncated_bags(frames: list[np.ndarray], tmp_path: Path) -> None:
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)) * 8)
    with pytest.raises(WithmeError, match=r"junk.bag: not a readable ROS 1 bag"):
        open_bag(junk)
    good = make_bag(frames[:6], tmp_path / "good.bag", "rosbag1", tf=False)
    cut = tmp_path / "cut.bag"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(WithmeError, match=r"cut.bag: .*(corrupt|truncated)"):
        list(open_bag(cut, IMAGE_TOPIC))
    ros2 = make_bag(frames[:2], tmp_path / "r2", "mcap", tf=False)
    (ros2 / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed", "utf-8")
    with pytest.raises(WithmeError, match=r"r2: not a readable ROS 2 bag"):
        open_bag(ros2)
    empty = tmp_path / "images"
    empty.mkdir()
    assert not is_bag(empty) and is_bag(ros2) and not is_bag(tmp_path / "x.mp4")
    shutil.rmtree(ros2)
    with pytest.raises(WithmeError, match="bag not found"):
        open_bag(tmp_path / "gone.bag")


def test_unsupported_encoding_names_the_bag_and_image(tmp_path: Path) -> None:
    bag = tmp_path / "depth.bag"
    w = RawBagWriter(bag, None)
    for i in range(2):
        w.write(Message(IMAGE_TOPIC, "sensor_msgs/Image", stamp_ns(i), {
            "header": header(stamp_ns(i), OPTICAL), "height": 2, "width": 2,
            "encoding": "16UC1", "step": 4, "data": np.zeros(8, np.uint8)}))
    w.close()
    with pytest.warns(WithmeWarning, match="no camera_info"):
        src = open_bag(bag, IMAGE_TOPIC)
    assert isinstance(src, BagSource)
    with pytest.raises(WithmeError, match=r"depth.bag: /camera/image_raw, image 0 \(t=1700000000"
                       r".000\): unsupported image encoding '16UC1'; expected one of bgr8"):
        list(src)
    with pytest.raises(WithmeError, match="exists already"):
        RawBagWriter(bag)


def test_bag_options_need_a_bag(tmp_path: Path, clip: Path,
                                capsys: pytest.CaptureFixture[str]) -> None:
    scene, config, _ = write_study(tmp_path, tf=True)
    assert main(["track", str(clip), "--image-topic", "/x", "--scene", str(scene),
                 "--config", str(config), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "are for a ROS bag" in capsys.readouterr().err
    assert main(["track", str(clip), "--tf-target", "Toy", "--scene", str(scene),
                 "--config", str(config), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "Expected --tf-target NAME=FRAME" in capsys.readouterr().err


def test_ctrl_c_leaves_a_complete_bag(frames: list[np.ndarray], tmp_path: Path) -> None:
    """Interrupted mid-run (SIGINT), the output bag is closed and holds every frame that
    the session folder holds."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from rosbags.highlevel import AnyReader

    # the clip five times (12 s at 30 fps, played in real time): the signal comes long
    # before the end, even when the first frames (models loading) were slow and the
    # player catches up without waiting
    frames = frames * 5
    bag = make_bag(frames, tmp_path / "in.bag", "rosbag1", tf=False)
    scene, config, _ = write_study(tmp_path, tf=True)
    out, bag_out = tmp_path / "out", tmp_path / "out_mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "withme", "track", str(bag), "--scene", str(scene),
         "--config", str(config), "--out", str(out), "--bag-out", str(bag_out),
         "--realtime", "--no-progress"], stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"}, preexec_fn=sigint_default)
    focus = out / "focus.csv"
    end = time.monotonic() + 60
    seen = 0  # rows on disk when the signal is sent
    while time.monotonic() < end and proc.poll() is None:
        seen = len(focus.read_text().splitlines()) - 1 if focus.exists() else 0
        if seen >= 12:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    rows = len(focus.read_text().splitlines()) - 1
    with AnyReader([bag_out]) as reader:
        conns = [c for c in reader.connections if c.topic == "/withme/focus"]
        n = sum(1 for _ in reader.messages(connections=conns))
    # every row written before the signal is in the bag, and the run was cut short
    assert 1 <= seen <= n == rows < len(frames)


def test_probabilistic_model_in_the_bag(frames: list[np.ndarray], tmp_path: Path) -> None:
    """With the default (probabilistic) attention model, the focus messages carry the
    probabilities and the W messages the expected W of the session folder."""
    from rosbags.highlevel import AnyReader

    bag = make_bag(frames[:15], tmp_path / "in.bag", "rosbag1")
    scene, config, phases = write_study(tmp_path, tf=True)
    out, bag_out = tmp_path / "out", tmp_path / "out.bag"
    assert main(["track", str(bag), "--scene", str(scene), "--config", str(config),
                 "--phases", str(phases), "--out", str(out), "--no-progress",
                 "--bag-out", str(bag_out)]) == 0
    focus_rows = [r.split(",") for r in _rows(out / "focus.csv")[1:]]
    w_rows = [r.split(",") for r in _rows(out / "withmeness.csv")[1:]]
    with AnyReader([bag_out]) as reader:
        msgs = {c.topic: [reader.deserialize(raw, c.msgtype)
                          for _, _, raw in reader.messages(connections=[c])]
                for c in reader.connections}
    assert len(msgs["/withme/focus"]) == len(focus_rows) == 15
    probs: dict[tuple[str, str], dict[str, str]] = {}
    for t, person, _, target, p in (r.split(",") for r in _rows(out / "probabilities.csv")[1:]):
        probs.setdefault((t, person), {})[target] = p
    for m, row in zip(msgs["/withme/focus"], focus_rows, strict=True):
        cells = probs[(row[0], row[1])]
        assert list(m.probability_targets) == list(cells)
        assert np.allclose(m.probabilities, [float(v) for v in cells.values()], atol=1e-4)
        assert abs(sum(m.probabilities) - 1) < 1e-4
    for m, row in zip(msgs["/withme/withmeness"], w_rows, strict=True):
        assert (math.isnan(m.w_expected) and row[5] == "") or f"{m.w_expected:.6f}" == row[5]
