"""The ROS bag options of ``withme track``: a bag as the source, results as a bag.

``withme track BAG --image-topic /camera/image_raw`` reads a ROS 1 ``.bag`` or a ROS 2 bag
folder (``metadata.yaml``; ``sqlite3`` or ``mcap``) with the bag's stamps, its
``camera_info`` and its TF (``--tf-target NAME=FRAME``: scene target NAME follows TF frame
FRAME). ``--bag-out OUT`` writes the results (face TF, tracked faces, regions, focus, W,
phase changes) as a bag: ``OUT.bag`` is ROS 1, anything else a ROS 2 folder
(``--bag-format mcap`` by default, or ``sqlite3``). ``--ros2`` also publishes each frame's
tracked ids, focus and W as ROS-2-named DDS topics (:mod:`withme.ros2.dds`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_bag_arguments(parser: argparse.ArgumentParser) -> None:
    """The bag options (see the module docstring)."""
    group = parser.add_argument_group("ROS bags")
    group.add_argument("--image-topic", metavar="TOPIC",
                       help="image topic of a bag SOURCE (default: its only image topic)")
    group.add_argument("--camera-info-topic", metavar="TOPIC",
                       help="camera_info of a bag (default: camera_info next to the images)")
    group.add_argument("--tf-target", action="append", default=[], metavar="NAME=FRAME",
                       help="scene target NAME follows TF frame FRAME of the bag (repeatable)")
    group.add_argument("--bag-out", type=Path, metavar="OUT",
                       help="also write the results as a bag (OUT.bag: ROS 1; else ROS 2)")
    group.add_argument("--ros2", action="store_true",
                       help="also publish /humans/faces/tracked, /humans/persons/tracked "
                       "and known, each person's face_id and anonymous, /withme/focus and "
                       "/withme/withmeness as ROS 2 topics over DDS (needs withme[ros2]; "
                       "loopback unless CYCLONEDDS_URI says otherwise)")
    group.add_argument("--ros2-domain", type=int, default=None, metavar="N",
                       help="ROS 2 domain id (default: ROS_DOMAIN_ID, else 0)")
    group.add_argument("--ros2-wait", type=float, default=0.0, metavar="S",
                       help="wait up to S s for subscribers before the first frame")
    group.add_argument("--bag-format", choices=("rosbag1", "mcap", "sqlite3"), default=None,
                       help="format of --bag-out (default: rosbag1 for *.bag, else mcap)")


def parse_tf_targets(items: list[str], scene: Any = None) -> dict[str, str]:
    """``NAME=FRAME`` options, plus the scene's targets that name a ``tf_frame``."""
    from withme.errors import ConfigurationError

    frames: dict[str, str] = {}
    for name in scene.targets if scene is not None else ():
        tf_frame = getattr(scene.frames[name], "tf_frame", None)
        if tf_frame:
            frames[name] = tf_frame
    for item in items:
        name, sep, frame = item.partition("=")
        if not sep or not name.strip() or not frame.strip():
            raise ConfigurationError(f"Expected --tf-target NAME=FRAME, but got {item!r}.")
        frames[name.strip()] = frame.strip()
    return frames


def bag_input(args: argparse.Namespace, scene: Any, config: Any,
              camera: Any) -> tuple[Any, Any, list[Any]]:
    """``(source, camera, sinks)`` for ``run_tracker``: the bag source when SOURCE is a bag
    (its camera_info unless ``--camera-info`` was given), and the ``--bag-out`` sink."""
    from withme.errors import ConfigurationError
    from withme.io.rosbag import BagWriter, is_bag, open_bag, video_stamps
    from withme.pipeline.online import default_config

    source: Any = args.source
    tf_frames = parse_tf_targets(args.tf_target, scene)
    if is_bag(args.source):
        bag = open_bag(args.source, args.image_topic, args.camera_info_topic)
        if camera is None:
            camera = bag.camera
        if tf_frames:
            bag.follow_tf(scene, tf_frames)
        source = bag
    elif args.image_topic or args.camera_info_topic or args.tf_target:
        raise ConfigurationError(
            f"{args.source}: --image-topic, --camera-info-topic and --tf-target are for a ROS "
            "bag (a .bag file, or a ROS 2 bag folder with metadata.yaml)."
        )
    sinks: list[Any] = []
    if args.bag_out is not None:
        window = (config or default_config(scene)).window
        stamp_of = ((lambda frame: source.stamp_of(frame.index)) if source is not args.source
                    else video_stamps())
        settings = {"fov": args.fov, "points": args.points, "occlusion": args.occlusion,
                    "method": args.method, "source": str(args.source)}
        sinks.append(BagWriter(args.bag_out, args.bag_format, stamp_of, window,
                               describe=(scene, config or default_config(scene), settings,
                                         tf_frames)))
    if getattr(args, "ros2", False):
        from withme.ros2 import require_cyclonedds

        require_cyclonedds()
        from withme.ros2.dds import Ros2Publisher

        stamp = ((lambda frame: source.stamp_of(frame.index)) if source is not args.source
                 else None)
        ros2 = Ros2Publisher((config or default_config(scene)).window,
                             domain=args.ros2_domain, stamp=stamp)
        if args.ros2_wait > 0 and not ros2.wait_for_subscribers(args.ros2_wait):
            import warnings

            from withme.errors import ConfigurationError, WithmeWarning

            warnings.warn(f"--ros2: no subscriber to every topic after {args.ros2_wait:g} s; "
                          "publishing anyway", WithmeWarning, stacklevel=2)
        sinks.append(ros2)
    return source, camera, sinks


def bag_summary(sinks: list[Any]) -> str:
    """``, OUT (n messages)`` for the bags written."""
    return "".join(f", {s.raw.path} ({s.raw.count} messages)" for s in sinks
                   if hasattr(s, "raw"))

