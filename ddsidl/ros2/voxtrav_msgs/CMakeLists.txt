# voxtrav_msgs as a ROS 2 interface package (colcon / ament_cmake). Generates the ROS 2 type support
# for voxtrav_msgs/msg/RiskMap and RiskVoxel; their wire form is what the voxtrav daemon publishes
# (ddsidl/idl/voxtrav_msgs/msg/RiskMap.idl, checked by the test ddsidl_ros2_msg_decode).
cmake_minimum_required(VERSION 3.8)
project(voxtrav_msgs)

find_package(ament_cmake REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/RiskVoxel.msg"
  "msg/RiskMap.msg"
  DEPENDENCIES builtin_interfaces)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
