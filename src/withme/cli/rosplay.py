"""``withme ros-play [VIDEO]``: a recorded video as a ROS camera (images and camera_info)."""

from __future__ import annotations

import argparse
import signal
import threading
from pathlib import Path
from typing import Any

DESCRIPTION = """\
Publish a video file (default: withme's built-in demo video) as a ROS 1 camera, at the
video's own frame rate: sensor_msgs/Image (or CompressedImage) on --image-topic, stamped
with the wall clock, and sensor_msgs/CameraInfo next to it (the calibration of
--camera-info, else withme's 60-degree default). --phases FILE (start,end,phase) also
publishes the phase changes, on time, on /withme/phase. Stands in for a camera in the demo
(`make ros-demo`) and for trying `withme ros` without a robot.
"""


def add_parser(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "ros-play", help="publish a video as a ROS camera (needs rospy)",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("video", nargs="?", metavar="VIDEO",
                        help="video file (default: the built-in demo video)")
    parser.add_argument("--image-topic", default="camera/image_raw", metavar="TOPIC",
                        help="topic the frames are published on (default: camera/image_raw, "
                        "in the node's namespace)")
    parser.add_argument("--encoding", default="bgr8",
                        help="bgr8, rgb8, mono8, bgra8, rgba8, yuv422, yuv422_yuy2 "
                        "(default: bgr8)")
    parser.add_argument("--compressed", choices=("jpeg", "png"),
                        help="publish CompressedImage on TOPIC/compressed instead")
    parser.add_argument("--frame-id", default="camera_optical_frame", metavar="FRAME",
                        help="the images' frame_id, the camera's optical frame "
                        "(default: camera_optical_frame)")
    parser.add_argument("--camera-info", type=Path, metavar="FILE",
                        help="calibration to publish (default: 60-degree field of view)")
    parser.add_argument("--phases", type=Path, metavar="FILE",
                        help="start,end,phase CSV: phase changes published on /withme/phase")
    parser.add_argument("--loop", action="store_true", help="start again at the end")
    parser.add_argument("remaps", nargs="*", metavar="NAME:=VALUE",
                        help="ROS remapping arguments (for rospy)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.data.phases import PhaseFeed
    from withme.errors import ConfigurationError
    from withme.io.camerafile import read_camera_info
    from withme.io.phases import read_phases_csv
    from withme.io.rosimage import ENCODINGS
    from withme.io.rosmsg import phase_text
    from withme.ros import require_rospy

    if args.video is not None and ":=" in args.video:  # a remapping (roslaunch's __name:=)
        args.remaps.insert(0, args.video)
        args.video = None
    bad = [r for r in args.remaps if ":=" not in r]
    if bad:
        raise ConfigurationError(
            f"Unexpected arguments {' '.join(bad)} (ROS remappings are NAME:=VALUE)."
        )
    if args.encoding not in ENCODINGS:
        raise ConfigurationError(
            f"Unknown encoding {args.encoding!r}; expected one of {', '.join(ENCODINGS)}."
        )
    camera = read_camera_info(args.camera_info) if args.camera_info else None
    intervals = read_phases_csv(args.phases) if args.phases else []
    require_rospy()
    import rospy

    from withme.ros.player import CameraPublisher

    # rospy's own SIGINT handler shuts rospy down from the signal, in the main thread,
    # possibly in the middle of publish(): a deadlock (rospy's locks). Here the signal only
    # sets a flag; the loop stops between two frames and shuts rospy down itself.
    rospy.init_node("withme_camera", anonymous=True, disable_signals=True)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    try:
        pub = CameraPublisher(args.image_topic, args.encoding, args.frame_id, camera,
                              compressed=args.compressed)
        frames = _frames(args.video)
        while not stop.is_set() and not rospy.is_shutdown():
            feed = PhaseFeed.from_intervals(intervals)
            start = rospy.Time.now()
            wall = rospy.get_time()
            for _, t, image in frames():
                delay = wall + t - rospy.get_time()
                if delay > 0 and stop.wait(delay):
                    return 0
                if stop.is_set() or rospy.is_shutdown():
                    return 0
                for _, phase in feed.due(t):
                    pub.publish_phase(phase_text(phase))
                pub.publish(image, (start + rospy.Duration.from_sec(t)).to_nsec())
            if not args.loop:
                break
        return 0
    finally:
        rospy.signal_shutdown("stopped" if stop.is_set() else "done")


def _frames(video: str | None) -> Any:
    """A function giving the ``(index, t, bgr)`` of the video (again at each call)."""
    if video is None:
        from withme.synthetic.session import demo_frames

        return lambda: demo_frames(120, 10.0, (640, 360))
    from withme.io.video import open_source

    src = open_source(video)
    return lambda: iter(src)
