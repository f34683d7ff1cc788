"""Shared by the ROS and bag tests: a small study around a shared clip, and bags made of it.

The clip (``pyfeat_single_face.mp4``: 72 frames, 30 fps, 640x360) shows a face about 0.55 m
in front of the camera, looking at it. The study has two targets: ``Robot`` at the camera,
and ``Toy``, which sweeps in front of the face from the image's left to its right
(optical x from -0.4 m to +0.4 m, 0.2 m from the camera, over the clip), so that the focus
changes: Robot, then Toy and Robot, then Robot again.

The same motion is given two ways: as a trajectory in the scene file (for ``withme track`` on
the video file: the reference) and as TF (for bags and the node): a tree ``world ->
camera_link -> camera_optical`` (static) and ``world -> toy`` (moving), the images in
``camera_optical``. Bags are written here with ``rosbags`` directly, not with withme's writer.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from withme.geometry.camera import CameraIntrinsics
from withme.geometry.transforms import OPTICAL_FROM_BODY, Transform

CLIP = ("videos", "pyfeat_single_face.mp4")
FPS = 30.0
BASE_NS = 1_700_000_000_000_000_000  # the first image's stamp
IMAGE_TOPIC = "/camera/image_raw"
OPTICAL = "camera_optical"

#: ``T_world_cameralink``: the camera 1 m up, turned 90 degrees to the left.
T_WORLD_LINK = Transform.from_rpy(0.0, 0.0, np.pi / 2, (0.5, -0.2, 1.0))
#: ``T_cameralink_optical``: REP-103's optical frame of a camera body frame.
T_LINK_OPTICAL = OPTICAL_FROM_BODY.inverse()


def stamp_ns(index: int) -> int:
    return BASE_NS + round(index * 1e9 / FPS)


def frame_time(index: int) -> float:
    """The time ``withme track`` gives frame ``index`` of the video (index / fps)."""
    return round(index / FPS, 4)


def toy_optical(t: float) -> np.ndarray:
    """The toy in the camera's optical frame at ``t`` seconds (metres)."""
    u = min(max(t / (71 / FPS), 0.0), 1.0)
    return np.array([-0.4 + 0.8 * u, 0.0, 0.2])


def toy_world(t: float) -> Transform:
    """``T_world_toy`` at ``t`` (orientation: the world's)."""
    p = (T_WORLD_LINK @ T_LINK_OPTICAL).apply(toy_optical(t))
    return Transform(np.eye(3), p)


CONFIG = """\
name = "toy-study"
tick = 0.1
[sliding]
window = 1.0
step = 0.5
[targets]
Robot = ["robot"]
Toy = ["toy"]
[phases]
Talk = ["Robot"]
Show = ["Toy"]
"""

PHASES = [(0.0, 1.2, "Talk"), (1.2, 2.4, "Show")]


def write_study(folder: Path, tf: bool) -> tuple[Path, Path, Path]:
    """(scene, config, phases) files; ``tf``: the toy follows TF frame ``toy`` (the scene
    key ``tf_frame``), not a trajectory (its scene position is then far away, so that only
    TF can put it in focus)."""
    folder.mkdir(parents=True, exist_ok=True)
    config = folder / "study.toml"
    config.write_text(CONFIG, encoding="utf-8")
    phases = folder / "phases.csv"
    phases.write_text("start,end,phase\n" + "".join(f"{a},{b},{p}\n" for a, b, p in PHASES),
                      encoding="utf-8")
    toy = ('position = [0.0, 5.0, 5.0]\ntf_frame = "toy"\n' if tf
           else 'trajectory = "toy.csv"\n')
    if not tf:
        with (folder / "toy.csv").open("w", encoding="utf-8", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t", "x", "y", "z"])
            for i in range(72):
                x, y, z = (OPTICAL_FROM_BODY.inverse()).apply(toy_optical(frame_time(i)))
                w.writerow([frame_time(i), x, y, z])
    scene = folder / ("scene_tf.toml" if tf else "scene.toml")
    scene.write_text(
        'name = "toy-study"\n[camera]\nposition = [0, 0, 0]\n'
        '[targets.Robot]\nposition = [0, 0, 0]\nradius = 0.05\n'
        '[targets.Toy]\nparent = "camera"\nradius = 0.03\n' + toy,
        encoding="utf-8",
    )
    return scene, config, phases


def clip_frames(shared_clip: Path) -> list[np.ndarray]:
    from withme.io.video import open_source

    return [img for _, _, img in open_source(shared_clip)]


def default_camera(width: int = 640, height: int = 360) -> CameraIntrinsics:
    """What ``withme track`` assumes without calibration: published as camera_info, so that
    the bag or the node and the video run see the same camera."""
    return CameraIntrinsics.from_image_size(width, height)


def make_bag(
    frames: list[np.ndarray],
    out: Path,
    fmt: str,
    *,
    encoding: str = "bgr8",
    camera_info: bool = True,
    tf: bool = True,
    compressed: bool = False,
    image_topic: str = IMAGE_TOPIC,
) -> Path:
    """A bag of the clip: images (``sensor_msgs/Image`` in ``encoding``, or JPEG
    ``CompressedImage``), ``camera_info``, ``/tf_static`` and ``/tf`` (the toy at every
    frame's stamp), written with rosbags' own writers. ``fmt``: rosbag1, mcap, sqlite3."""
    import cv2
    from rosbags.typesys import Stores, get_typestore

    from withme.io.rosimage import bgr_to_image

    ros2 = fmt != "rosbag1"
    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    if not ros2:  # the ROS 1 store of rosbags lacks tf2_msgs
        from rosbags.typesys import get_types_from_msg

        store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms",
                                          "tf2_msgs/msg/TFMessage"))
    T = store.types
    Time = T["builtin_interfaces/msg/Time"]

    def hdr(ns: int, frame_id: str) -> Any:
        kw = {"stamp": Time(sec=ns // 10**9, nanosec=ns % 10**9), "frame_id": frame_id}
        return T["std_msgs/msg/Header"](**({"seq": 0} if not ros2 else {}), **kw)

    def tstamped(ns: int, parent: str, child: str, tr: Transform) -> Any:
        q = tr.quaternion()
        x, y, z = tr.translation
        return T["geometry_msgs/msg/TransformStamped"](
            header=hdr(ns, parent), child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
                rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])))

    def ser(msg: Any, typ: str) -> bytes:
        return bytes(store.serialize_cdr(msg, typ) if ros2 else store.serialize_ros1(msg, typ))

    if ros2:
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
        writer: Any = Writer(out, version=9, storage_plugin=plugin)
    else:
        from rosbags.rosbag1 import Writer as Writer1

        writer = Writer1(out)
    img_type = ("sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image")
    topic = image_topic + ("/compressed" if compressed else "")
    with writer:
        c_img = writer.add_connection(topic, img_type, typestore=store)
        c_info = (writer.add_connection("/camera/camera_info", "sensor_msgs/msg/CameraInfo",
                                        typestore=store) if camera_info else None)
        c_tf = writer.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=store)
        c_static = writer.add_connection("/tf_static", "tf2_msgs/msg/TFMessage",
                                         typestore=store)
        TF = T["tf2_msgs/msg/TFMessage"]
        if tf:
            writer.write(c_static, stamp_ns(0), ser(TF(transforms=[
                tstamped(stamp_ns(0), "world", "camera_link", T_WORLD_LINK),
                tstamped(stamp_ns(0), "camera_link", OPTICAL, T_LINK_OPTICAL)]),
                "tf2_msgs/msg/TFMessage"))
        cam = default_camera(frames[0].shape[1], frames[0].shape[0])
        for i, bgr in enumerate(frames):
            ns = stamp_ns(i)
            if tf:
                writer.write(c_tf, ns, ser(TF(transforms=[
                    tstamped(ns, "world", "toy", toy_world(frame_time(i)))]),
                    "tf2_msgs/msg/TFMessage"))
            if c_info is not None:
                h, w = bgr.shape[:2]
                k = np.array([cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1], dtype=np.float64)
                fields = {"header": hdr(ns, OPTICAL), "height": h, "width": w,
                          "distortion_model": "plumb_bob",
                          "binning_x": 0, "binning_y": 0,
                          "roi": T["sensor_msgs/msg/RegionOfInterest"](
                              x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)}
                arrays = {"d": np.zeros(5), "k": k, "r": np.eye(3).reshape(-1),
                          "p": np.zeros(12)}
                fields.update(arrays if ros2 else {k.upper(): v for k, v in arrays.items()})
                writer.write(c_info, ns, ser(T["sensor_msgs/msg/CameraInfo"](**fields),
                                             "sensor_msgs/msg/CameraInfo"))
            if compressed:
                _, data = cv2.imencode(".png", bgr)
                msg = T["sensor_msgs/msg/CompressedImage"](
                    header=hdr(ns, OPTICAL), format="png",
                    data=np.asarray(data, dtype=np.uint8).reshape(-1))
            else:
                w, h, step, data = bgr_to_image(bgr, encoding)
                msg = T["sensor_msgs/msg/Image"](
                    header=hdr(ns, OPTICAL), height=h, width=w, encoding=encoding,
                    is_bigendian=0, step=step, data=np.frombuffer(data, dtype=np.uint8))
            writer.write(c_img, ns, ser(msg, img_type))
    return out


def sigint_default() -> None:
    """``preexec_fn`` of the processes the tests interrupt with SIGINT: the default
    disposition, as in a terminal. A shell without job control starts background jobs with
    SIGINT ignored, and Python then installs no KeyboardInterrupt handler, so that a test
    run from such a shell (``make test &``) would wait for a signal that never acts."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
