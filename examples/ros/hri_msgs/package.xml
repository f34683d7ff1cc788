<?xml version="1.0"?>
<!-- The two ROS4HRI (REP-155) message types withme publishes, for a workspace without
     ROS4HRI's hri_msgs (Debian does not package it). Their definitions and MD5 sums are
     hri_msgs'. With ROS4HRI's hri_msgs in the workspace, leave this one out (CATKIN_IGNORE). -->
<package format="2">
  <name>hri_msgs</name>
  <version>0.2.0</version>
  <description>hri_msgs/IdsList and hri_msgs/NormalizedRegionOfInterest2D (REP-155), as withme publishes them</description>
  <maintainer email="withme@example.org">withme developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>
