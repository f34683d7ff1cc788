"""withme on a ROS 1 bus (rospy): the node of ``withme ros`` and a video-as-camera publisher.

Needs rospy, which imports only in Debian's own ``python3`` (``make ros`` makes a venv of it
with ``--system-site-packages``). The message names, types and the neutral form of withme's
results live in :mod:`withme.io.rosmsg` (ROS-free); this package turns them into rospy
messages (:mod:`withme.ros.messages`) and runs the node (:mod:`withme.ros.node`).
"""


def require_rospy() -> None:
    """A clear error when rospy cannot be imported (it is not on PyPI)."""
    import importlib.util

    from withme.errors import BackendUnavailable

    if importlib.util.find_spec("rospy") is None:
        raise BackendUnavailable(
            "This command needs rospy (ROS 1), which comes from Debian's python3-rospy and "
            "imports only in Debian's python3: run `make ros` and use .venv-ros/bin/withme "
            "(see docs/ros.md, 'Setup')."
        )
