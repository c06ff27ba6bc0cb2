// Built-in ROS 2 message definitions (.msg text) of every type voxtrav reads or writes
// (ddsidl/idl: builtin_interfaces, std_msgs, sensor_msgs, geometry_msgs, nav_msgs, tf2_msgs,
// diagnostic_msgs, voxtrav_msgs), for the `ros2msg` schemas of the MCAP files voxtrav writes.
//
// Format (rosbag2's ros2msg encoding, as its message definition cache writes it): the type's own
// definition first, then each type it depends on, directly or not, once, in depth-first order of
// first use, each after a line of 80 '=' and a line "MSG: <pkg>/<Name>" (the name as the fields
// refer to it, which is what Foxglove's parser matches). The definitions list the fields and
// constants only (no comments); field by field they match the IDL in ddsidl/idl (tests/bag checks
// that, and decodes the project's CDR bytes with Foxglove's decoder against them).
//
// Thread-safety: every function is; the texts are static. Allocation: the out strings only.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "voxtrav/common/status.hpp"

namespace voxtrav::bag {

// The complete ros2msg definition of `type` ("sensor_msgs/msg/PointCloud2") into *out;
// kNotFound if there is no built-in definition for it.
Status Ros2MessageDefinition(std::string_view type, std::string* out);

// The definition of `type` alone (no dependencies), or an empty view if unknown.
std::string_view Ros2OwnDefinition(std::string_view type) noexcept;

// Every type with a built-in definition, in a fixed order.
std::vector<std::string_view> Ros2DefinitionTypes();

// The ROS 2 name of a type registered with Fast DDS the way ROS 2 does it
// ("sensor_msgs::msg::dds_::PointCloud2_" -> "sensor_msgs/msg/PointCloud2"); kInvalidArgument for
// a name not of that form.
Status DdsTypeToRos2(std::string_view dds_name, std::string* out);

}  // namespace voxtrav::bag
