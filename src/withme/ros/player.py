"""A recorded video as a ROS camera: images, ``camera_info``, TF and phases on the bus.

:class:`CameraPublisher` publishes BGR frames as ``sensor_msgs/Image`` (any encoding of
:mod:`withme.io.rosimage`) or ``sensor_msgs/CompressedImage`` (JPEG), each with its
``camera_info``; TF transforms and phase strings too. ``withme ros-play VIDEO`` uses it to
stand in for a camera (the demo and the tests use it the same way).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from withme.geometry.camera import CameraIntrinsics
from withme.geometry.transforms import Transform
from withme.io.rosmsg import Message, header, transform_fields


class CameraPublisher:
    """Publishes frames on ``image_topic`` (and ``camera_info`` next to it, unless
    ``camera_info=False``), stamped by the caller, in the optical frame ``frame_id``;
    ``compressed`` (``"jpeg"`` or ``"png"``): as ``CompressedImage`` on ``.../compressed``."""

    def __init__(
        self,
        image_topic: str = "camera/image_raw",
        encoding: str = "bgr8",
        frame_id: str = "camera_optical_frame",
        camera: CameraIntrinsics | None = None,
        camera_info: bool = True,
        phase_topic: str = "withme/phase",
        compressed: str | None = None,
        queue_size: int = 100,
    ) -> None:
        import rospy
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image
        from std_msgs.msg import String
        from tf2_msgs.msg import TFMessage

        self.encoding = encoding
        self.frame_id = frame_id
        self.camera = camera
        self.compressed = compressed
        topic = image_topic + ("/compressed" if compressed and not image_topic.endswith(
            "/compressed") else "")
        self.image_topic = topic
        self.image_pub = rospy.Publisher(topic, CompressedImage if compressed else Image,
                                         queue_size=queue_size)
        base = image_topic[: -len("/compressed")] if image_topic.endswith("/compressed") \
            else image_topic
        self.info_pub = (rospy.Publisher(base.rsplit("/", 1)[0] + "/camera_info", CameraInfo,
                                         queue_size=queue_size) if camera_info else None)
        self.tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=queue_size)
        self.phase_pub = rospy.Publisher(phase_topic, String, queue_size=queue_size)

    def wait_for_subscribers(self, timeout: float = 10.0) -> bool:
        """Wait until the image topic has a subscriber (True) or ``timeout`` s pass."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.image_pub.get_num_connections() > 0:
                return True
            time.sleep(0.02)
        return False

    def image_message(self, bgr: Any, stamp_ns: int) -> Any:
        """The image message of a BGR frame stamped ``stamp_ns``."""
        import cv2
        from sensor_msgs.msg import CompressedImage, Image

        from withme.ros.messages import build

        hdr = header(stamp_ns, self.frame_id)
        if self.compressed:
            params = [cv2.IMWRITE_JPEG_QUALITY, 95] if self.compressed == "jpeg" else []
            _, data = cv2.imencode("." + self.compressed, bgr, params)
            return build(CompressedImage, {"header": hdr, "format": self.compressed,
                                           "data": np.asarray(data).tobytes()})
        from withme.io.rosimage import bgr_to_image

        w, h, step, pixels = bgr_to_image(bgr, self.encoding)
        return build(Image, {"header": hdr, "height": h, "width": w, "encoding": self.encoding,
                             "is_bigendian": 0, "step": step, "data": pixels})

    def publish(self, bgr: Any, stamp_ns: int) -> None:
        """One frame (and its camera_info)."""
        from sensor_msgs.msg import CameraInfo

        from withme.ros.messages import build

        if self.info_pub is not None:
            h, w = bgr.shape[:2]
            cam = (self.camera.scaled_to(w, h) if self.camera is not None
                   else CameraIntrinsics.from_image_size(w, h))
            k = [cam.fx, 0.0, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0]
            p = [cam.fx, 0.0, cam.cx, 0.0, 0.0, cam.fy, cam.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
            self.info_pub.publish(build(CameraInfo, {
                "header": header(stamp_ns, self.frame_id), "height": h, "width": w,
                "distortion_model": "plumb_bob", "D": [float(v) for v in cam.dist],
                "K": k, "R": [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], "P": p}))
        self.image_pub.publish(self.image_message(bgr, stamp_ns))

    def publish_tf(self, parent: str, child: str, transform: Transform, stamp_ns: int) -> None:
        """One ``T_parent_child`` on ``/tf``."""
        from withme.ros.messages import to_ros

        self.tf_pub.publish(to_ros(Message("/tf", "tf2_msgs/TFMessage", stamp_ns, {
            "transforms": [transform_fields(stamp_ns, parent, child, transform)]})))

    def publish_phase(self, line: str) -> None:
        """A phase change, a line of the ``--phases -`` protocol (``phase NAME``...)."""
        from std_msgs.msg import String

        self.phase_pub.publish(String(line))
