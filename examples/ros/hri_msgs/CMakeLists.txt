cmake_minimum_required(VERSION 3.0.2)
project(hri_msgs)
find_package(catkin REQUIRED COMPONENTS message_generation std_msgs)
# msg/ links to withme's definitions (src/withme/msg/hri_msgs): one home for them
add_message_files(FILES IdsList.msg NormalizedRegionOfInterest2D.msg)
generate_messages(DEPENDENCIES std_msgs)
catkin_package(CATKIN_DEPENDS message_runtime std_msgs)
