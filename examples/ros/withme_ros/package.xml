<?xml version="1.0"?>
<!-- A minimal ROS 1 package, so that roslaunch finds the withme executables (see docs/ros.md): put examples/ros on ROS_PACKAGE_PATH. -->
<package format="2">
  <name>withme_ros</name>
  <version>0.2.0</version>
  <description>Launch files for withme's ROS node (the withme Python package does the work)</description>
  <maintainer email="withme@example.org">withme developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
</package>
