#include "voxtrav/bag/ros2_definitions.hpp"

#include <algorithm>
#include <cstddef>
#include <string>

namespace voxtrav::bag {

namespace {

struct Definition {
  std::string_view type;
  std::string_view text;
};

// Field for field as ddsidl/idl (and ROS 2's common_interfaces); constants as there.
constexpr Definition kDefinitions[] = {
    {"builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec\n"},
    {"std_msgs/msg/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"},
    {"sensor_msgs/msg/PointField",
     "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\n"
     "uint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\n"
     "string name\nuint32 offset\nuint8 datatype\nuint32 count\n"},
    {"sensor_msgs/msg/PointCloud2",
     "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\n"
     "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n"},
    {"geometry_msgs/msg/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"},
    {"geometry_msgs/msg/Point", "float64 x\nfloat64 y\nfloat64 z\n"},
    {"geometry_msgs/msg/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"},
    {"geometry_msgs/msg/Pose",
     "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"},
    {"geometry_msgs/msg/PoseStamped", "std_msgs/Header header\ngeometry_msgs/Pose pose\n"},
    {"geometry_msgs/msg/PoseWithCovariance", "geometry_msgs/Pose pose\nfloat64[36] covariance\n"},
    {"geometry_msgs/msg/Twist", "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"},
    {"geometry_msgs/msg/TwistWithCovariance",
     "geometry_msgs/Twist twist\nfloat64[36] covariance\n"},
    {"geometry_msgs/msg/Transform",
     "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"},
    {"geometry_msgs/msg/TransformStamped",
     "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"},
    {"nav_msgs/msg/Odometry",
     "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
     "geometry_msgs/TwistWithCovariance twist\n"},
    {"nav_msgs/msg/Path", "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n"},
    {"tf2_msgs/msg/TFMessage", "geometry_msgs/TransformStamped[] transforms\n"},
    {"diagnostic_msgs/msg/KeyValue", "string key\nstring value\n"},
    {"diagnostic_msgs/msg/DiagnosticStatus",
     "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n"
     "byte level\nstring name\nstring message\nstring hardware_id\n"
     "diagnostic_msgs/KeyValue[] values\n"},
    {"diagnostic_msgs/msg/DiagnosticArray",
     "std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n"},
    {"voxtrav_msgs/msg/RiskVoxel", "int16 x\nint16 y\nint16 z\n"},
    {"voxtrav_msgs/msg/RiskMap",
     "uint32 MAX_VOXELS=65536\nuint32 MAX_CHANNELS=18\nuint32 MAX_RISK_BYTES=1179648\n"
     "builtin_interfaces/Time stamp\nstring<=63 frame_id\nuint32 index\nfloat32 resolution_m\n"
     "int32 origin_x\nint32 origin_y\nint32 origin_z\n"
     "float32 base_x\nfloat32 base_y\nfloat32 base_z\nfloat32 base_yaw\nuint8 channel_count\n"
     "string<=31[<=18] channel_names\nvoxtrav_msgs/RiskVoxel[<=65536] voxels\n"
     "uint8[<=1179648] risk\n"},
};

const Definition* Find(std::string_view type) noexcept {
  for (const Definition& d : kDefinitions) {
    if (d.type == type) return &d;
  }
  return nullptr;
}

// The complex field types of a definition, in order, as written ("pkg/Name": the texts above
// always name the package). Constants and primitives are skipped.
std::vector<std::string_view> FieldTypes(std::string_view text) {
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    std::string_view type = line.substr(0, line.find(' '));
    type = type.substr(0, type.find('['));
    if (type.find('/') != std::string_view::npos) out.push_back(type);
  }
  return out;
}

// "pkg/Name" -> "pkg/msg/Name".
std::string Qualified(std::string_view type) {
  const std::size_t slash = type.find('/');
  std::string full(type.substr(0, slash));
  full += "/msg/";
  full += type.substr(slash + 1);
  return full;
}

// Appends each dependency of `type` not in *seen: the separator, "MSG: " + the name as the field
// refers to it (pkg/Name, as rosbag2 writes it and Foxglove's parser matches it), its text, then
// its own dependencies.
void AppendDependencies(std::string_view type, std::vector<std::string>* seen, std::string* out) {
  const Definition* d = Find(type);
  if (d == nullptr) return;
  for (const std::string_view dep : FieldTypes(d->text)) {
    const std::string full = Qualified(dep);
    if (std::find(seen->begin(), seen->end(), full) != seen->end()) continue;
    seen->push_back(full);
    const Definition* dd = Find(full);
    if (dd == nullptr) continue;  // every built-in dependency is defined (tests/bag checks)
    out->append(80, '=');
    out->append("\nMSG: ");
    out->append(dep);
    out->push_back('\n');
    out->append(dd->text);
    AppendDependencies(full, seen, out);
  }
}

}  // namespace

Status Ros2MessageDefinition(std::string_view type, std::string* out) {
  const Definition* d = Find(type);
  if (d == nullptr) {
    return Status::Error(StatusCode::kNotFound, "no built-in ROS 2 message definition for '{}'",
                         type);
  }
  out->assign(d->text);
  std::vector<std::string> seen{std::string(type)};
  AppendDependencies(type, &seen, out);
  return Status::Ok();
}

std::string_view Ros2OwnDefinition(std::string_view type) noexcept {
  const Definition* d = Find(type);
  return d == nullptr ? std::string_view() : d->text;
}

std::vector<std::string_view> Ros2DefinitionTypes() {
  std::vector<std::string_view> out;
  for (const Definition& d : kDefinitions) out.push_back(d.type);
  return out;
}

Status DdsTypeToRos2(std::string_view dds_name, std::string* out) {
  // <pkg>::msg::dds_::<Name>_
  const std::size_t sep = dds_name.find("::msg::dds_::");
  if (sep == std::string_view::npos || sep == 0 || dds_name.size() < sep + 15 ||
      dds_name.back() != '_') {
    return Status::Error(StatusCode::kInvalidArgument,
                         "'{}' is not a ROS 2 DDS type name (pkg::msg::dds_::Name_)", dds_name);
  }
  const std::string_view pkg = dds_name.substr(0, sep);
  const std::string_view name = dds_name.substr(sep + 13, dds_name.size() - sep - 14);
  if (name.empty() || name.find(':') != std::string_view::npos) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "'{}' is not a ROS 2 DDS type name (pkg::msg::dds_::Name_)", dds_name);
  }
  out->assign(pkg);
  out->append("/msg/");
  out->append(name);
  return Status::Ok();
}

}  // namespace voxtrav::bag
