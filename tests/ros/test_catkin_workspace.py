"""The ROS 1 packages of examples/ros (withme_ros, withme_msgs, hri_msgs) in a catkin
workspace built with ``catkin_make``, as a lab would drop them in (make test-ros)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

pytest.importorskip(
    "rospy", reason="rospy imports only in Debian's python3 with python3-rospy: make test-ros"
)

from conftest import ROOT

pytestmark = pytest.mark.ros


def _in_workspace(ws: Path, command: str, timeout: float = 120) -> str:
    """``command`` in bash with the workspace's ``devel/setup.bash`` sourced and Debian's
    python3 first on PATH (no venv: what a ROS user's shell has)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "PYTHON",
                                                                   "VIRTUAL_ENV"))}
    env.update(PATH="/usr/bin:/bin", ROS_HOME=str(ws / "ros_home"), PWD=str(ws))
    done = subprocess.run(["bash", "-c", f"source devel/setup.bash && {command}"], cwd=ws,
                          env=env, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, (command, done.stdout[-2000:], done.stderr[-3000:])
    return done.stdout


def test_the_packages_build_with_catkin_make(tmp_path: Path) -> None:
    if shutil.which("catkin_make") is None:
        pytest.fail("catkin_make is missing: make ros installs Debian's catkin")
    ws = tmp_path / "ws"
    (ws / "src").mkdir(parents=True)
    (ws / "src" / "withme").symlink_to(ROOT / "examples" / "ros")  # as the docs say
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env.update(PATH="/usr/bin:/bin", PWD=str(ws))  # catkin_make's base is $PWD
    done = subprocess.run(["catkin_make", "-C", str(ws), "-DPYTHON_EXECUTABLE=/usr/bin/python3"],
                          cwd=ws, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, (done.stdout[-3000:], done.stderr[-3000:])
    # the types withme publishes, known to the ROS tools and to Debian's python3 ...
    shown = _in_workspace(ws, "rosmsg show hri_msgs/IdsList")
    assert shown.split() == ["std_msgs/Header", "header", "uint32", "seq", "time", "stamp",
                             "string", "frame_id", "string[]", "ids"]
    assert "float64 w_expected" in _in_workspace(ws, "rosmsg show withme_msgs/WithMeness")
    md5 = _in_workspace(ws, "python3 -c 'from withme_msgs.msg import Focus, WithMeness; "
                            "from hri_msgs.msg import IdsList, NormalizedRegionOfInterest2D as R;"
                            " print(IdsList._md5sum, R._md5sum, Focus._md5sum, "
                            "WithMeness._md5sum)'").split()
    # ... with the MD5 sums of the definitions the node publishes (hri_msgs' for its two)
    from withme.ros.messages import message_class

    assert md5 == [message_class(t)._md5sum for t in (
        "hri_msgs/IdsList", "hri_msgs/NormalizedRegionOfInterest2D", "withme_msgs/Focus",
        "withme_msgs/WithMeness")]
    assert md5[0] == "84a63f55b5676f78b625e8a8bb809fe5"  # ROS4HRI's hri_msgs/IdsList
    # roslaunch finds the node's package, its launch files and its installed scripts
    assert _in_workspace(ws, "rospack find withme_ros").strip().endswith("withme_ros")
    nodes = _in_workspace(ws, "roslaunch --nodes withme_ros withme.launch")
    assert nodes.split() == ["/withme"]
    # every dependency the package declares is there (rospack leaves out those it cannot
    # find), and they cover the ROS packages the node imports
    import xml.etree.ElementTree as ET

    xml = ET.parse(ROOT / "examples" / "ros" / "withme_ros" / "package.xml").getroot()
    declared = {e.text for e in xml.iter("exec_depend")}
    deps = set(_in_workspace(ws, "rospack depends1 withme_ros").split())
    assert deps == declared
    assert {"rospy", "rosgraph", "genpy", "tf2_ros", "sensor_msgs", "std_msgs", "tf2_msgs",
            "diagnostic_msgs", "hri_msgs", "withme_msgs"} <= deps
