#!/bin/sh
# The ROS 1 (Noetic) environment of `withme ros`: Debian's ROS packages, and a venv made from
# Debian's own python3 (rospy imports only there) that sees them (--system-site-packages),
# with withme installed into it. Used by `make ros` and `make test-ros`.
#
#   tools/ros_setup.sh VENV           set up (or check) the environment; any failure: exit 1
#   tools/ros_setup.sh --or-skip VENV the same, but exit 3 with a reason when the Debian
#                                     packages are missing and cannot be installed here
#                                     (no apt-get, or not root)
set -eu
OR_SKIP=0
if [ "${1:-}" = "--or-skip" ]; then OR_SKIP=1; shift; fi
VENV=${1:-.venv-ros}
# roscore/rosmaster, rospy, tf2 and the message packages the node publishes and reads; the
# command-line tools the docs use (rosrun & co., tf's and tf2's tools); catkin and message
# generation, and the message packages' definitions, for the catkin workspace of examples/ros
DEBS=${ROS_DEBS:-"ros-core python3-rospy python3-tf2-ros python3-tf2-msgs python3-sensor-msgs \
python3-diagnostic-msgs python3-geometry-msgs python3-std-msgs python3-genpy \
rosbash tf-tools tf2-tools catkin ros-message-generation ros-std-msgs libstd-msgs-dev \
libsensor-msgs-dev libdiagnostic-msgs-dev libgeometry-msgs-dev libtf2-msgs-dev libtf2-ros-dev"}
PY=/usr/bin/python3

missing=""
for p in $DEBS; do
    status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
    [ "$status" = "install ok installed" ] || missing="$missing $p"
done
if [ -n "$missing" ]; then
    why=""
    if ! command -v apt-get >/dev/null 2>&1; then
        why="apt-get not found (ROS 1 comes from Debian's packages)"
    elif [ "$(id -u)" != 0 ]; then
        why="not root: run 'sudo make ros' once"
    fi
    if [ -n "$why" ]; then
        echo "ROS packages missing:$missing; $why" >&2
        [ "$OR_SKIP" = 1 ] && { echo "skipped: the ROS tests ($why)" >&2; exit 3; }
        exit 1
    fi
    echo "installing Debian's ROS packages:$missing" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null
    apt-get install -y -q --no-install-recommends $missing >/dev/null
fi

stamp="$VENV/.installed"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    "$PY" -m venv --system-site-packages "$VENV"
    "$VENV/bin/python" -m pip install --quiet --upgrade "pip>=23" "setuptools>=77,<81" wheel
    "$VENV/bin/python" -m pip install --quiet -e '.[pose,mesh,video,dev,bags,live]'
    touch "$stamp"
fi
# hri_msgs and withme_msgs as Python packages of the venv, for rostopic & co. (every time:
# they follow the definitions in src/withme/msg)
site=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
"$VENV/bin/python" -m withme.ros.messages "$site" >/dev/null
"$VENV/bin/python" -c "import rospy, tf2_ros, genpy, sensor_msgs.msg, tf2_msgs.msg" || {
    echo "error: rospy does not import in $VENV" >&2; exit 1; }
