<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- voxtrav_msgs: the voxtrav daemon's own message types as a ROS 2 interface package, so ROS 2
     tools (ros2 topic echo, ros2 bag, rclcpp / rclpy nodes) can decode /voxtrav/risk_map. The
     daemon itself does not use this package: it is built from ddsidl/idl/voxtrav_msgs/msg/*.idl,
     which these .msg files match field for field. Build it in a colcon workspace (docs/ros2.md).
     The version follows the voxtrav project's (CMakeLists.txt project()). -->
<package format="3">
  <name>voxtrav_msgs</name>
  <version>0.1.0</version>
  <description>Message types of the voxtrav traversability daemon (voxtrav_msgs/RiskMap, RiskVoxel)</description>
  <maintainer email="voxtrav@localhost">voxtrav maintainers</maintainer>
  <license>Unspecified</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
