"""ROS bags in and out, ROS 1 and ROS 2, without ROS (the ``rosbags`` library).

In: :func:`open_bag` gives a :class:`BagSource`, a frame source like
:func:`withme.io.video.open_source`'s (iterate it for ``(index, t, bgr_image)``) over the
images of one topic (``sensor_msgs/Image`` in the encodings of :mod:`withme.io.rosimage`, or
``sensor_msgs/CompressedImage``) of a ROS 1 ``.bag`` file or a ROS 2 bag (a folder with a
``metadata.yaml``, storage ``sqlite3`` or ``mcap``). ``t`` is the image's header stamp (the
bag's record time when the stamp is zero) in seconds since the first image's;
:attr:`BagSource.stamps` keeps the stamps (integer nanoseconds) and frame ids per index. The
camera's intrinsics come from the bag's ``camera_info`` next to the image topic (else
``None``: the pose estimator's default, a 60-degree horizontal field of view, with one
warning). ``/tf`` and ``/tf_static`` fill a :class:`~withme.geometry.tf.TfTree`, so that scene
targets can follow TF frames (:class:`~withme.geometry.tf.TfTargets`): the source places them
before it yields each image.

Out: :class:`BagWriter` is a frame sink (``write(frame)``, ``close()``) that writes withme's
results (:func:`withme.io.rosmsg.frame_messages`: face and gaze TF, tracked faces, their
regions, tracked and known persons, focus, W, phase changes, and the description; each
person's ``face_id`` and ``anonymous`` when they come in view, :class:`withme.io.rosmsg.
PersonLinks`) as a bag, ROS 1 (``OUT.bag``) or ROS 2
(``sqlite3`` or ``mcap``), each message stamped with its image's stamp. A bag is complete
once closed (the command closes it also on an error or Ctrl-C).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from withme.errors import (
    ConfigurationError,
    InputFileError,
    OutputError,
    WithmeError,
    WithmeWarning,
    require_module,
)
from withme.geometry.camera import CameraIntrinsics
from withme.geometry.tf import TfTargets, TfTree
from withme.geometry.transforms import Transform
from withme.io.rosmsg import CARRIED_TYPES, Message, Time, definition, description_message

Frame = tuple[int, float, Any]

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
#: Bag formats :class:`BagWriter` writes.
BAG_FORMATS = ("rosbag1", "mcap", "sqlite3")


def is_bag(path: str | Path) -> bool:
    """A ROS 1 bag file (``.bag``) or a ROS 2 bag (a folder with ``metadata.yaml``, or a
    ``.db3``/``.mcap`` file in one)."""
    p = Path(path)
    if p.suffix == ".bag":
        return True
    if p.is_dir():
        return (p / "metadata.yaml").is_file()
    return p.suffix in (".db3", ".mcap") and (p.parent / "metadata.yaml").is_file()


def _bag_root(path: Path) -> Path:
    return path.parent if path.suffix in (".db3", ".mcap") else path


def _stored_bytes(root: Path) -> int:
    """The bytes of a bag's files: the file itself (ROS 1), or every file of its folder."""
    try:
        if root.is_dir():
            return sum(f.stat().st_size for f in root.iterdir() if f.is_file())
        return root.stat().st_size
    except OSError:
        return 0


def _count(n: int) -> str:
    """A declared count for a message: as it is, or its number of digits when huge."""
    return str(n) if n < 10**30 else f"a {len(str(n))}-digit number of"


def _typestore(ros2: bool) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    types: dict[str, Any] = {}
    for msgtype in CARRIED_TYPES:
        package, name = msgtype.split("/")
        full = f"{package}/msg/{name}"
        if full not in store.fielddefs:
            types.update(get_types_from_msg(definition(msgtype), full))
    store.register(types)
    return store


def _stamp_ns(msg: Any) -> int:
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _info_topic(image_topic: str) -> str:
    base = image_topic.removesuffix("/compressed")
    return base.rsplit("/", 1)[0] + "/camera_info"


class BagSource:
    """The images of one topic of a bag, as a frame source (see the module docstring).

    ``kind`` is ``"bag"``; ``fps`` the mean image rate; ``frame_count`` the number of
    images; ``camera`` the intrinsics of the bag's ``camera_info`` (or ``None``);
    ``frame_ids`` and ``stamps`` (ns) of the images read so far, by index.
    """

    kind = "bag"

    def __init__(self, path: Path, image_topic: str, reader: Any, connections: list[Any],
                 frame_count: int, fps: float, camera: CameraIntrinsics | None,
                 info_topic: str | None) -> None:
        self.path = path
        self.name = str(path)
        self.image_topic = image_topic
        self.info_topic = info_topic
        self._reader = reader
        self._connections = connections
        self.frame_count = frame_count
        self.fps = fps
        self.camera = camera
        self.stamps: list[int] = []
        self.frame_ids: list[str] = []
        self.first_stamp: int | None = None
        self._tf: TfTree | None = None
        self.tf_targets: TfTargets | None = None

    @property
    def is_video(self) -> bool:
        return True

    @property
    def tf(self) -> TfTree:
        """The bag's ``/tf`` and ``/tf_static``, read on first use."""
        if self._tf is None:
            self._tf = read_tf(self._reader, self.name)
        return self._tf

    def follow_tf(self, scene: Any, frames: dict[str, str]) -> TfTargets:
        """Move the scene targets in ``frames`` (target -> TF frame) from the bag's TF at each
        image's stamp, before the image is yielded."""
        self.tf_targets = TfTargets(scene, frames, self.tf.lookup)
        missing = sorted(set(frames.values()) - self.tf.frames)
        if missing:
            warnings.warn(
                f"{self.name}: TF frames {', '.join(missing)} are not in the bag's /tf "
                f"(it has: {', '.join(sorted(self.tf.frames)) or 'no TF'}); those targets "
                "keep their scene positions",
                WithmeWarning,
                stacklevel=2,
            )
        return self.tf_targets

    def stamp_of(self, index: int) -> tuple[int, str]:
        """(stamp in ns, frame_id) of image ``index``."""
        return self.stamps[index], self.frame_ids[index]

    def __iter__(self) -> Iterator[Frame]:
        from withme.io.rosimage import (
            MESSAGE_ROOM,
            check_image_bytes,
            compressed_to_bgr,
            image_to_bgr,
        )

        index = 0
        try:
            for conn, logtime, raw in self._reader.messages(connections=self._connections):
                # the bag library hands out each message's bytes whole (a ROS 1 bag's whole
                # chunk): refuse an absurd one before it is decoded and converted
                try:
                    check_image_bytes(len(raw), "a message", room=MESSAGE_ROOM)
                except WithmeError as exc:
                    raise InputFileError(f"{self.name}: {self.image_topic}, image {index}: "
                                         f"{exc}.") from None
                msg = self._reader.deserialize(raw, conn.msgtype)
                stamp = _stamp_ns(msg) or int(logtime)
                self._check_stamp(index, stamp)
                try:
                    if conn.msgtype.endswith("CompressedImage"):
                        image = compressed_to_bgr(msg.format, msg.data)
                    else:
                        image = image_to_bgr(msg.encoding, msg.width, msg.height, msg.step,
                                             msg.data)
                except WithmeError as exc:
                    raise InputFileError(
                        f"{self.name}: {self.image_topic}, image {index} "
                        f"(t={stamp / 1e9:.3f}): {exc}."
                    ) from None
                if self.first_stamp is None:
                    self.first_stamp = stamp
                t = (stamp - self.first_stamp) / 1e9
                self.stamps.append(stamp)
                self.frame_ids.append(str(msg.header.frame_id))
                if self.tf_targets is not None:
                    self.tf_targets.update(str(msg.header.frame_id), stamp, round(t, 4))
                yield index, t, image
                index += 1
        except WithmeError:
            raise
        except Exception as exc:  # rosbags' reader and deserializer errors on a damaged bag
            raise InputFileError(
                f"{self.name}: cannot read image {index} of {self.image_topic} "
                f"({type(exc).__name__}: {exc}): corrupt or truncated bag."
            ) from None
        finally:
            self.close()
        if index < self.frame_count:
            raise InputFileError(
                f"{self.name}: {self.image_topic} ends after {index} of its "
                f"{self.frame_count} images (truncated bag)."
            )

    def _check_stamp(self, index: int, stamp: int) -> None:
        """A WithmeError naming the bag and the image when its stamp (ns) is before the
        epoch, before the previous image's (stamps must not go back), or more than
        :data:`~withme.data.timeline.MAX_SESSION` (7 days) after the first image's."""
        from withme.data.timeline import MAX_SESSION

        where = f"{self.name}: {self.image_topic}, image {index}"
        if stamp < 0:
            raise InputFileError(
                f"{where}: its stamp {stamp / 1e9:.9f} s is before 1970 (a negative header stamp)."
            )
        if self.stamps and stamp < self.stamps[-1]:
            raise InputFileError(
                f"{where}: its stamp {stamp / 1e9:.9f} s comes before that of "
                f"image {index - 1} ({self.stamps[-1] / 1e9:.9f} s): the stamps "
                "of an image topic must not go back."
            )
        if self.first_stamp is not None and (stamp - self.first_stamp) / 1e9 > MAX_SESSION:
            raise InputFileError(
                f"{where}: its stamp is {(stamp - self.first_stamp) / 1e9:.0f} s "
                f"after the first image's, beyond {MAX_SESSION:.0f} s (7 days): "
                "an absurd header stamp."
            )

    def close(self) -> None:
        if self._reader is not None:
            try:
                self._reader.close()
            except Exception:
                pass
            self._reader = None


#: Largest ``metadata.yaml`` of a ROS 2 bag read (bytes), and its deepest nesting: the YAML
#: parser recurses (and a deep nesting takes it minutes), rosbag2 writes 4 levels or so.
MAX_METADATA_BYTES = 4 << 20
MAX_METADATA_DEPTH = 64


def _check_metadata(meta: Path, path: Path) -> None:
    """A WithmeError naming the bag when its ``metadata.yaml`` is too large or nests too
    deep to be parsed (brackets, or a run of ``- `` and ``? `` indicators)."""
    import re

    from withme.io.files import _bracket_depth

    try:
        size = meta.stat().st_size
        text = meta.read_bytes()[:MAX_METADATA_BYTES + 1].decode("utf-8", "replace")
    except OSError:
        return  # the reader says what is wrong
    if size > MAX_METADATA_BYTES:
        raise InputFileError(
            f"{path}: its metadata.yaml of {size:,} bytes is too large for a "
            f"ROS 2 bag's (at most {MAX_METADATA_BYTES:,})."
        )
    indicators = max((m.group(0).count("-") + m.group(0).count("?")
                      for m in re.finditer(r"(?:[-?][ \t]+)+", text)), default=0)
    depth = max(_bracket_depth(text), indicators)
    if depth > MAX_METADATA_DEPTH:
        raise InputFileError(
            f"{path}: its metadata.yaml nests {depth} deep (at most "
            f"{MAX_METADATA_DEPTH}): not a ROS 2 bag's metadata."
        )


def _open_reader(path: Path) -> Any:
    require_module("rosbags", "bags")
    from rosbags.highlevel import AnyReader

    root = _bag_root(path)
    if not root.exists():
        raise InputFileError(f"{path}: bag not found.")
    ros2 = root.is_dir()
    if ros2:
        _check_metadata(root / "metadata.yaml", path)
    try:
        reader = AnyReader([root], default_typestore=_typestore(ros2))
        reader.open()
        # the topics' message counts are summed here, not at open: a metadata.yaml whose
        # count is not a number (a string, a float) fails now, as an unreadable bag
        _ = reader.topics
    except Exception as exc:  # AnyReaderError, ReaderError, OSError, YAML errors...
        raise InputFileError(
            f"{path}: not a readable ROS {'2' if ros2 else '1'} bag "
            f"({type(exc).__name__}: {exc}) (corrupt or truncated?)."
        ) from None
    return reader


def open_bag(path: str | Path, image_topic: str | None = None,
             camera_info_topic: str | None = None) -> BagSource:
    """Open the images of ``image_topic`` in a bag (default: its only image topic).

    A bag without that topic is a :class:`~withme.errors.WithmeError` that lists the image
    topics the bag has. ``camera_info_topic`` defaults to ``camera_info`` next to the image
    topic (``/ns/image_raw[/compressed]`` -> ``/ns/camera_info``).
    """
    p = Path(path)
    reader = _open_reader(p)
    try:
        topics = reader.topics
        images = {t: i for t, i in topics.items() if i.msgtype in IMAGE_TYPES}
        listed = ", ".join(f"{t} ({i.msgtype.rsplit('/', 1)[-1]}, {i.msgcount})"
                           for t, i in sorted(images.items())) or "none"
        if image_topic is None:
            if len(images) != 1:
                raise InputFileError(
                    f"{p}: give the image topic (--image-topic); the bag's image topics: {listed}."
                )
            image_topic = next(iter(images))
        if image_topic not in images:
            what = (f"is a {topics[image_topic].msgtype}" if image_topic in topics
                    else "is not in the bag")
            raise InputFileError(
                f"{p}: topic {image_topic} {what}; the bag's image topics: {listed}."
            )
        info = images[image_topic]
        if info.msgcount == 0:
            raise InputFileError(f"{p}: topic {image_topic} holds no image.")
        room = _stored_bytes(_bag_root(p))
        if info.msgcount > room:  # every message takes at least a byte of the bag's files
            raise InputFileError(
                f"{p}: topic {image_topic} declares {_count(info.msgcount)} messages, more "
                f"than the bag's {room} bytes can hold (a corrupt metadata.yaml or index?)."
            )
        connections = [c for c in reader.connections if c.topic == image_topic]
        duration = max(reader.duration, 1) / 1e9
        fps = (info.msgcount - 1) / duration if info.msgcount > 1 else 30.0
        info_topic = camera_info_topic or _info_topic(image_topic)
        camera = _read_camera_info(reader, p, info_topic)
        if camera is None:
            warnings.warn(
                f"{p}: no camera_info on {info_topic}: the head poses assume a 60-degree "
                "horizontal field of view",
                WithmeWarning,
                stacklevel=2,
            )
    except BaseException:
        reader.close()
        raise
    return BagSource(p, image_topic, reader, connections, int(info.msgcount),
                     float(fps) if 0 < fps < 1000 else 30.0, camera,
                     info_topic if camera is not None else None)


def _read_camera_info(reader: Any, path: Path, topic: str) -> CameraIntrinsics | None:
    from withme.io.rosimage import camera_from_info

    conns = [c for c in reader.connections
             if c.topic == topic and c.msgtype == "sensor_msgs/msg/CameraInfo"]
    if not conns:
        return None
    try:
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            k = msg.k if hasattr(msg, "k") else msg.K  # ROS 2 / ROS 1 field names
            d = msg.d if hasattr(msg, "d") else msg.D
            return camera_from_info(k, d, msg.width, msg.height)
    except WithmeError as exc:
        raise InputFileError(f"{path}: {topic}: {exc}.") from None
    except Exception as exc:
        raise InputFileError(f"{path}: cannot read {topic} ({exc}): corrupt bag.") from None
    return None


def read_tf(reader: Any, name: str = "<bag>") -> TfTree:
    """The ``/tf`` and ``/tf_static`` messages of an open bag reader as a :class:`TfTree`."""
    tree = TfTree()
    conns = [c for c in reader.connections
             if c.topic in ("/tf", "/tf_static") and c.msgtype == "tf2_msgs/msg/TFMessage"]
    if not conns:
        return tree
    try:
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            for ts in msg.transforms:
                tr, q = ts.transform.translation, ts.transform.rotation
                tree.add(ts.header.frame_id, ts.child_frame_id, _stamp_ns(ts),
                         Transform.from_quaternion((q.x, q.y, q.z, q.w), (tr.x, tr.y, tr.z)),
                         static=conn.topic == "/tf_static")
    except WithmeError:
        raise
    except Exception as exc:
        raise InputFileError(
            f"{name}: cannot read its TF ({exc}): corrupt or truncated bag."
        ) from None
    return tree


# -- writing --------------------------------------------------------------------------------
def bag_format(path: str | Path, fmt: str | None = None) -> str:
    """The format of an output bag: ``fmt``, else ``rosbag1`` for ``*.bag``, else ``mcap``."""
    if fmt is not None:
        if fmt not in BAG_FORMATS:
            raise ConfigurationError(
                f"Unknown bag format {fmt!r}; expected one of {', '.join(BAG_FORMATS)}."
            )
        return fmt
    return "rosbag1" if Path(path).suffix == ".bag" else "mcap"


class RawBagWriter:
    """Neutral :class:`~withme.io.rosmsg.Message` records into a bag of ``fmt``
    (see :data:`BAG_FORMATS`); the path must not exist yet."""

    def __init__(self, path: str | Path, fmt: str | None = None) -> None:
        require_module("rosbags", "bags")
        self.path = Path(path)
        self.format = bag_format(path, fmt)
        if self.path.exists():
            raise OutputError(f"{self.path}: exists already; give a new bag path.")
        self.ros2 = self.format != "rosbag1"
        self.store = _typestore(self.ros2)
        self._connections: dict[str, Any] = {}
        self.count = 0
        self._writer: Any = None
        self._closed = False

    def _open(self) -> Any:
        """Create the bag at the first message (nothing is created by a run that fails
        before its first frame)."""
        if self.path.exists():
            raise OutputError(f"{self.path}: exists already; give a new bag path.")
        try:
            if self.ros2:
                from rosbags.rosbag2 import StoragePlugin, Writer

                plugin = StoragePlugin.MCAP if self.format == "mcap" else StoragePlugin.SQLITE3
                writer: Any = Writer(self.path, version=9, storage_plugin=plugin)
            else:
                from rosbags.rosbag1 import Writer as Writer1

                writer = Writer1(self.path)
            writer.open()
        except Exception as exc:
            raise OutputError(f"{self.path}: cannot write the bag ({exc}).") from None
        return writer

    def _full(self, msgtype: str) -> str:
        package, name = msgtype.split("/")
        return f"{package}/msg/{name}"

    def write(self, message: Message) -> None:
        if self._closed:
            raise InputFileError(f"{self.path}: the bag is closed.")
        if self._writer is None:
            self._writer = self._open()
        full = self._full(message.msgtype)
        conn = self._connections.get(message.topic)
        if conn is None:
            kwargs: dict[str, Any] = {"typestore": self.store}
            if message.latched and not self.ros2:
                kwargs["latching"] = 1  # ROS 2 bags: written once at the start, no QoS
            conn = self._writer.add_connection(message.topic, full, **kwargs)
            self._connections[message.topic] = conn
        msg = build_message(self.store, full, message.fields)
        data = (self.store.serialize_cdr(msg, full) if self.ros2
                else self.store.serialize_ros1(msg, full))
        self._writer.write(conn, int(message.stamp_ns), data)
        self.count += 1

    def close(self) -> None:
        self._closed = True
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def build_message(store: Any, msgtype: str, fields: dict[str, Any]) -> Any:
    """A rosbags message of ``msgtype`` (``pkg/msg/Name``) from neutral ``fields``."""
    from rosbags.interfaces import Nodetype

    def value(desc: tuple[Any, Any], v: Any) -> Any:
        kind, detail = desc
        if kind == Nodetype.NAME:
            if detail in ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration"):
                ns = v.ns if isinstance(v, Time) else int(v or 0)
                return store.types[detail](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
            return build_message(store, detail, v or {})
        if kind == Nodetype.BASE:
            base = detail[0]
            if v is None:
                return "" if base == "string" else False if base == "bool" else 0
            return v
        sub, size = detail  # SEQUENCE (size 0) or ARRAY (fixed size)
        items = [] if v is None else v
        if sub[0] == Nodetype.BASE and sub[1][0] not in ("string", "bool"):
            if kind == Nodetype.ARRAY and len(items) == 0:
                return np.zeros(size, dtype=_NUMPY[sub[1][0]])
            return np.asarray(items, dtype=_NUMPY[sub[1][0]])
        return [value(sub, item) for item in items]

    def given(name: str) -> Any:  # CameraInfo's K, D... are k, d... in ROS 2
        for key in (name, name.lower(), name.upper()):
            if key in fields:
                return fields[key]
        return None

    _, defs = store.fielddefs[msgtype]
    kwargs = {name: value(desc, given(name)) for name, desc in defs}
    return store.types[msgtype](**kwargs)


_NUMPY = {
    "float32": np.float32, "float64": np.float64, "int8": np.int8, "uint8": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
    "int64": np.int64, "uint64": np.uint64, "byte": np.uint8, "char": np.uint8,
    "octet": np.uint8,
}


class BagWriter:
    """A frame sink writing withme's results as a bag (see the module docstring).

    ``stamp_of(frame) -> (stamp_ns, frame_id)`` gives each frame's image stamp (a
    :class:`BagSource`'s, or ``t`` for a video); ``image_size(frame)`` its (width, height);
    ``window`` is W's window (s); ``describe``: scene, config and settings for the latched
    description (written with the first frame).
    """

    def __init__(
        self,
        path: str | Path,
        fmt: str | None,
        stamp_of: Callable[[Any], tuple[int, str]],
        window: float,
        image_size: Callable[[Any], tuple[int, int] | None] | None = None,
        describe: tuple[Any, Any, dict[str, Any], dict[str, str]] | None = None,
    ) -> None:
        self.raw = RawBagWriter(path, fmt)
        self.stamp_of = stamp_of
        self.window = float(window)
        self.image_size = image_size
        self.describe = describe
        self.frames = 0
        from withme.io.rosmsg import PersonLinks

        self.person_links = PersonLinks()

    def write(self, frame: Any) -> None:
        from withme.io.rosmsg import frame_messages

        stamp, frame_id = self.stamp_of(frame)
        if self.frames == 0 and self.describe is not None:
            scene, config, settings, tf_frames = self.describe
            self.raw.write(description_message(stamp, scene, config, settings, tf_frames))
        size = self.image_size(frame) if self.image_size is not None else None
        if size is None:
            size = getattr(frame, "image_size", None)
        for message in self.person_links.update(frame, stamp)[0]:
            self.raw.write(message)
        for message in frame_messages(frame, stamp, frame_id, size, self.window, phases=True):
            self.raw.write(message)
        self.frames += 1

    def close(self) -> None:
        self.raw.close()


def video_stamps(frame_id: str = "camera_optical_frame",
                 start_ns: int = 0) -> Callable[[Any], tuple[int, str]]:
    """``stamp_of`` for a source without stamps (a video): ``start_ns + t`` seconds."""

    def stamp_of(frame: Any) -> tuple[int, str]:
        return start_ns + round(float(frame.t) * 1e9), frame_id

    return stamp_of
