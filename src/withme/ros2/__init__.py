"""withme's results as ROS 2 topics through Cyclone DDS (the ``ros2`` extra), without rclpy.

ROS 2's default middleware on Humble and Jazzy for Cyclone DDS (``rmw_cyclonedds_cpp``)
maps a topic ``/withme/focus`` to the DDS topic ``rt/withme/focus`` and a message type
``withme_msgs/msg/Focus`` to the DDS type ``withme_msgs::msg::dds_::Focus_``, serialised
as plain CDR (XCDR1). :mod:`withme.ros2.dds` builds those types from the ``.msg``
definitions withme carries and publishes the core's frames with them, so that a ROS 2
node that has the same message packages could subscribe. What was and was not checked
against a real ROS 2 graph: docs/ros-robot.md.
"""


def require_cyclonedds() -> None:
    """A clear error when Cyclone DDS's Python binding is missing."""
    import importlib.util

    from withme.errors import BackendUnavailable

    if importlib.util.find_spec("cyclonedds") is None:
        raise BackendUnavailable(
            "ROS 2 output needs Cyclone DDS's Python binding: pip install "
            "'withme[ros2]' (the cyclonedds package)."
        )
