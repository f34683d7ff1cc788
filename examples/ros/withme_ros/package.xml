<?xml version="1.0"?>
<!-- withme's node as a ROS 1 package: a catkin workspace with examples/ros in its src/
     (withme_ros, withme_msgs, hri_msgs) builds with catkin_make; the node itself is the
     withme Python package, which must import in the python3 that runs the scripts. -->
<package format="2">
  <name>withme_ros</name>
  <version>0.2.0</version>
  <description>withme's ROS node: faces (REP-155), focus of attention and with-me-ness from one camera</description>
  <maintainer email="withme@example.org">withme developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>rosgraph</exec_depend>
  <exec_depend>genpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>hri_msgs</exec_depend>
  <exec_depend>withme_msgs</exec_depend>
  <exec_depend>roslaunch</exec_depend>
</package>
