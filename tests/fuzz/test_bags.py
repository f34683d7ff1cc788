"""ROS bags (ROS 1 ``.bag``, ROS 2 MCAP and SQLite folders) read by withme's bag reader and by
``withme track``: byte-mutated copies of bags generated here (truncations, flipped bytes,
inserted bytes, a mutated ``metadata.yaml``), and bags built wrong on purpose (a connection
whose bytes are another type, no image topic, absurd stamps, image sizes that are not their
data). Each ends in a result or a WithmeError naming the bag, never a traceback."""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import hardening as h
from fuzz.engine import TALLY, Tally, assert_no_findings, count, mutate, rng_for, run_cli, run_one

pytest.importorskip("rosbags", reason="the 'bags' extra (rosbags) is not installed")
pytestmark = pytest.mark.filterwarnings("ignore::withme.errors.WithmeWarning")

from rosfixtures import IMAGE_TOPIC, OPTICAL, make_bag, stamp_ns  # noqa: E402
from withme.errors import WithmeError  # noqa: E402


def _frames(n: int = 4) -> list[np.ndarray]:
    return [h.image(32, 24, i) for i in range(n)]


def read_bag(path: Path) -> int:
    """Open the bag, read its TF and every image; the number of images. A WithmeError must
    name the bag."""
    from withme.io.rosbag import open_bag

    try:
        src = open_bag(path, IMAGE_TOPIC if not path.name.startswith("any") else None)
        src.tf  # noqa: B018  (read on first use)
        n, last = 0, -math.inf
        for _, t, image in src:
            assert math.isfinite(t) and t >= last, f"image time {t} after {last}"
            assert image.ndim == 3 and image.shape[2] == 3
            last = t
            n += 1
        return n
    except WithmeError as exc:
        root = path.parent if path.suffix in (".db3", ".mcap") else path
        assert root.name in str(exc), f"the error does not name the bag: {exc}"
        raise


def _bag_file(root: Path) -> Path:
    """The file of a bag to mutate: the .bag itself, or a ROS 2 bag's storage file."""
    if root.is_file():
        return root
    return next(p for p in root.iterdir() if p.suffix in (".mcap", ".db3"))


@pytest.mark.parametrize("fmt", ["rosbag1", "mcap", "sqlite3"])
def test_mutated_bags(tmp_path: Path, fmt: str) -> None:
    seed = make_bag(_frames(), tmp_path / ("seed.bag" if fmt == "rosbag1" else "seed"), fmt)
    name = f"bag {fmt}"
    tally = TALLY.setdefault(name, Tally())
    rng = rng_for(name)
    storage = _bag_file(seed).read_bytes()
    meta = (seed / "metadata.yaml").read_bytes() if seed.is_dir() else b""
    for k in range(count(40)):
        run = tmp_path / f"run{k}"
        bag = run / ("b.bag" if fmt == "rosbag1" else "b")
        if seed.is_dir():
            shutil.copytree(seed, bag)
        else:
            run.mkdir()
            shutil.copyfile(seed, bag)
        target = _bag_file(bag)
        if meta and rng.random() < 0.25:
            target, data, binary = bag / "metadata.yaml", meta, False
        else:
            data, binary = storage, True
        mutated, ops = mutate(rng, data, binary=binary)
        target.write_bytes(mutated)
        found = len(tally.findings)
        run_one(tally, f"{name} #{k} ({target.name}: {ops}; kept in {run})",
                lambda bag=bag: read_bag(bag))
        if len(tally.findings) == found:
            shutil.rmtree(run)
    assert_no_findings(tally)


def _write(path: Path, ros2: bool, messages: list[tuple[str, str, int, Any]],
           store_type: dict[str, str] | None = None) -> Path:
    """A bag of ``messages`` (topic, msgtype the bytes are serialized as, log time in ns,
    the message); ``store_type`` declares a topic's connection as another type."""
    from withme.io.rosbag import _typestore

    store = _typestore(ros2)
    if ros2:
        from rosbags.rosbag2 import StoragePlugin, Writer

        writer: Any = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    else:
        from rosbags.rosbag1 import Writer as Writer1

        writer = Writer1(path)
    conns: dict[str, Any] = {}
    with writer:
        for topic, msgtype, ns, msg in messages:
            if topic not in conns:
                declared = (store_type or {}).get(topic, msgtype)
                conns[topic] = writer.add_connection(topic, declared, typestore=store)
            data = store.serialize_cdr(msg, msgtype) if ros2 else store.serialize_ros1(msg,
                                                                                      msgtype)
            writer.write(conns[topic], ns, bytes(data))
    return path


def _image(store: Any, ros2: bool, sec: int, nanosec: int, *, width: int = 4, height: int = 3,
           step: int | None = None, size: int | None = None, encoding: str = "bgr8") -> Any:
    T = store.types
    stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
    head = T["std_msgs/msg/Header"](**({"seq": 0} if not ros2 else {}), stamp=stamp,
                                    frame_id=OPTICAL)
    step = width * 3 if step is None else step
    data = np.zeros(step * height if size is None else size, np.uint8)
    return T["sensor_msgs/msg/Image"](header=head, height=height, width=width,
                                      encoding=encoding, is_bigendian=0, step=step, data=data)


def _camera_info(store: Any, ros2: bool, sec: int) -> Any:
    T = store.types
    head = T["std_msgs/msg/Header"](**({"seq": 0} if not ros2 else {}),
                                    stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=0),
                                    frame_id=OPTICAL)
    arrays = {"d": np.zeros(5), "k": np.array([3.0, 0, 2, 0, 3.0, 1.5, 0, 0, 1]),
              "r": np.eye(3).reshape(-1), "p": np.zeros(12)}
    return T["sensor_msgs/msg/CameraInfo"](
        header=head, height=3, width=4, distortion_model="plumb_bob", binning_x=0,
        binning_y=0, roi=T["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
        **(arrays if ros2 else {k.upper(): v for k, v in arrays.items()}))


IMG = "sensor_msgs/msg/Image"
INFO = "sensor_msgs/msg/CameraInfo"
#: sec values of header stamps: the epoch, before it (ROS 2's int32), the largest, 2038.
SECS = [0, 1, 1_700_000_000, 2**31 - 1, 2**32 - 1, -1, -(2**31)]


def _built_case(rng: Any, path: Path, ros2: bool) -> Path:
    """One bag built wrong on purpose (drawn with ``rng``)."""
    from withme.io.rosbag import _typestore

    store = _typestore(ros2)
    kind = rng.choice(["stamps", "stamps", "sizes", "wrong type", "no images", "info"])
    secs = [s for s in SECS if ros2 or s >= 0]
    if kind == "stamps":  # absurd, repeated and backwards stamps
        msgs = []
        for i in range(rng.randint(1, 5)):
            sec, nano = rng.choice(secs), rng.choice([0, 1, 999_999_999, 10**9, 2**32 - 1])
            msgs.append((IMAGE_TOPIC, IMG, stamp_ns(i), _image(store, ros2, sec, nano)))
        return _write(path, ros2, msgs)
    if kind == "sizes":  # width, height, step that are not the data
        w, hh = rng.choice([(0, 0), (4, 3), (10**6, 10**6), (2**31 - 1, 1), (1, 2**31 - 1)])
        step = rng.choice([None, 0, 1, w * 3 + 1, 2**32 - 1])
        size = rng.choice([None, 0, 5, 36])
        if size is None and (w * 3 if step is None else step) * hh > 1 << 24:
            size = 36  # sizes that claim gigabytes, without writing them (a 2 GB bag took
            #            longer than the time bound to write and read back under load)
        msg = _image(store, ros2, 1, 0, width=w, height=hh, step=step, size=size,
                     encoding=rng.choice(["bgr8", "rgb8", "mono8", "bgra8", "8UC3", "", "yuv422"]))
        return _write(path, ros2, [(IMAGE_TOPIC, IMG, stamp_ns(0), msg)])
    if kind == "wrong type":  # the bytes of one type under a connection of another
        if rng.random() < 0.5:
            return _write(path, ros2, [(IMAGE_TOPIC, INFO, stamp_ns(0), _camera_info(store, ros2,
                                                                                     1))],
                          store_type={IMAGE_TOPIC: IMG})
        return _write(path, ros2, [
            (IMAGE_TOPIC, IMG, stamp_ns(0), _image(store, ros2, 1, 0)),
            ("/camera/camera_info", IMG, stamp_ns(0), _image(store, ros2, 1, 0)),
            ("/tf", IMG, stamp_ns(0), _image(store, ros2, 1, 0))],
            store_type={"/camera/camera_info": INFO, "/tf": "tf2_msgs/msg/TFMessage"})
    if kind == "no images":
        return _write(path, ros2, [("/camera/camera_info", INFO, stamp_ns(0),
                                    _camera_info(store, ros2, 1))])
    # a camera_info of another size than the images, or none
    return _write(path, ros2, [("/camera/camera_info", INFO, stamp_ns(0),
                                _camera_info(store, ros2, 1)),
                               (IMAGE_TOPIC, IMG, stamp_ns(0),
                                _image(store, ros2, 1, 0, width=rng.choice([4, 8, 40])))])


@pytest.mark.parametrize("ros2", [False, True], ids=["ros1", "ros2"])
def test_bags_built_wrong(tmp_path: Path, ros2: bool) -> None:
    name = f"bag built wrong ({'ROS 2' if ros2 else 'ROS 1'})"
    tally = TALLY.setdefault(name, Tally())
    rng = rng_for(name)
    for k in range(count(40)):
        path = tmp_path / (f"any{k}" if ros2 else f"any{k}.bag")
        try:
            _built_case(rng, path, ros2)
        except Exception:  # rosbags refuses to write it (a value out of its type's range)
            continue
        found = len(tally.findings)
        run_one(tally, f"{name} #{k} (kept in {path})", lambda path=path: read_bag(path))
        if len(tally.findings) == found:
            shutil.rmtree(path) if path.is_dir() else path.unlink()
    assert_no_findings(tally)


def test_track_on_mutated_bags(tmp_path: Path) -> None:
    """``withme track`` on a mutated ROS 1 bag: exit 0, or exit 2 with one ``error:`` line."""
    seed = make_bag(_frames(3), tmp_path / "seed.bag", "rosbag1", tf=False)
    data = seed.read_bytes()
    name = "command track bag"
    tally = TALLY.setdefault(name, Tally())
    rng = rng_for(name)
    for k in range(count(12)):
        run = tmp_path / f"run{k}"
        run.mkdir()
        mutated, ops = mutate(rng, data, binary=True)
        (run / "b.bag").write_bytes(mutated)
        argv = ["track", str(run / "b.bag"), "--scene", "hri2016", "--preset", "hri2016",
                "--out", str(run / "out"), "--no-progress", "--quiet"]
        found = len(tally.findings)
        run_one(tally, f"{name} #{k} ({ops}; kept in {run})", lambda argv=argv: run_cli(argv))
        if len(tally.findings) == found:
            shutil.rmtree(run)
    assert_no_findings(tally)
