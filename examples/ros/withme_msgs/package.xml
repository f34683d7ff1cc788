<?xml version="1.0"?>
<!-- withme's messages: the focus of attention and the with-me-ness of one person after one
     image (/withme/focus, /withme/withmeness). -->
<package format="2">
  <name>withme_msgs</name>
  <version>0.2.0</version>
  <description>withme_msgs/Focus and withme_msgs/WithMeness: focus of attention and with-me-ness per person</description>
  <maintainer email="withme@example.org">withme developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>
