# ROS 2 integration files (docs/ros2.md), installed under share/voxtrav/: the RViz 2 view
# (rviz/voxtrav.rviz), the Foxglove layout (foxglove/voxtrav_layout.json) and the ROS 2 launch file
# of the daemon (launch/voxtrav.launch.py). Checked by tests/deploy. The systemd unit and the
# Debian package scripts next to them are used by cmake/VoxtravPackaging.cmake.
install(DIRECTORY ros2/rviz ros2/foxglove ros2/launch DESTINATION ${VOXTRAV_DATA_INSTALL_DIR})
