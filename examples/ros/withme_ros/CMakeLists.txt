cmake_minimum_required(VERSION 3.0.2)
project(withme_ros)
# the node is withme's Python package (pip install withme[pose], or the ROS venv of
# `make ros`); this package holds its launch files and the two scripts that run it
find_package(catkin REQUIRED)
catkin_package()
catkin_install_python(PROGRAMS scripts/withme_node scripts/camera_node
                      DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
