// The built-in ROS 2 message definitions: complete (every dependency once, after its separator),
// in rosbag2's layout, one for every type ddsidl generates, and the Fast DDS -> ROS 2 type names.
// (That the texts decode the project's CDR bytes is checked by foxglove_read_test.sh.)
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>
#include <vector>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "geometry_msgs/msg/PoseStampedPubSubTypes.h"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "nav_msgs/msg/PathPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/bag/ros2_definitions.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace {

using voxtrav::StatusCode;
using voxtrav::bag::Ros2MessageDefinition;

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t end = text.find('\n', pos);
    out.push_back(text.substr(pos, end - pos));
    pos = end == std::string::npos ? text.size() : end + 1;
  }
  return out;
}

TEST(Ros2Definitions, EveryDependencyOnceAfterItsSeparator) {
  const std::string sep(80, '=');
  for (const std::string_view type : voxtrav::bag::Ros2DefinitionTypes()) {
    SCOPED_TRACE(std::string(type));
    std::string text;
    ASSERT_TRUE(Ros2MessageDefinition(type, &text).ok());
    const std::vector<std::string> lines = Lines(text);
    std::set<std::string> sections{std::string(type)};
    std::set<std::string> used;
    for (std::size_t i = 0; i < lines.size(); ++i) {
      if (lines[i] == sep) {
        ASSERT_LT(i + 1, lines.size());
        ASSERT_EQ(lines[i + 1].rfind("MSG: ", 0), 0u) << lines[i + 1];
        std::string dep = lines[i + 1].substr(5);
        ASSERT_NE(dep.find('/'), std::string::npos) << dep;
        dep.insert(dep.find('/'), "/msg");
        EXPECT_TRUE(sections.insert(dep).second) << dep << " twice";
        EXPECT_EQ(voxtrav::bag::Ros2OwnDefinition(dep).empty(), false) << dep;
        ++i;
        continue;
      }
      ASSERT_FALSE(lines[i].empty());
      std::string field_type = lines[i].substr(0, lines[i].find(' '));
      field_type = field_type.substr(0, field_type.find('['));
      const std::size_t slash = field_type.find('/');
      if (slash != std::string::npos) {
        used.insert(field_type.substr(0, slash) + "/msg/" + field_type.substr(slash + 1));
      }
    }
    for (const std::string& u : used) EXPECT_TRUE(sections.count(u)) << u << " has no section";
    for (const std::string& s : sections) {
      EXPECT_TRUE(s == type || used.count(s)) << s << " is not used";
    }
  }
}

TEST(Ros2Definitions, ConcatenatedAsRosbag2Does) {
  std::string text;
  ASSERT_TRUE(Ros2MessageDefinition("geometry_msgs/msg/PoseStamped", &text).ok());
  const std::string sep(80, '=');
  EXPECT_EQ(text, "std_msgs/Header header\ngeometry_msgs/Pose pose\n" + sep +
                      "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n" +
                      sep + "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n" + sep +
                      "\nMSG: geometry_msgs/Pose\ngeometry_msgs/Point position\n"
                      "geometry_msgs/Quaternion orientation\n" +
                      sep + "\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n" + sep +
                      "\nMSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\n"
                      "float64 w 1\n");
  EXPECT_EQ(Ros2MessageDefinition("std_msgs/msg/String", &text).code(), StatusCode::kNotFound);
}

TEST(Ros2Definitions, EveryGeneratedTopicTypeHasOne) {
  const std::string names[] = {
      sensor_msgs::msg::PointCloud2PubSubType().getName(),
      nav_msgs::msg::OdometryPubSubType().getName(),
      nav_msgs::msg::PathPubSubType().getName(),
      tf2_msgs::msg::TFMessagePubSubType().getName(),
      geometry_msgs::msg::PoseStampedPubSubType().getName(),
      diagnostic_msgs::msg::DiagnosticArrayPubSubType().getName(),
      voxtrav_msgs::msg::RiskMapPubSubType().getName(),
  };
  for (const std::string& dds : names) {
    std::string ros2;
    ASSERT_TRUE(voxtrav::bag::DdsTypeToRos2(dds, &ros2).ok()) << dds;
    std::string text;
    EXPECT_TRUE(Ros2MessageDefinition(ros2, &text).ok()) << dds << " -> " << ros2;
  }
  std::string ros2;
  ASSERT_TRUE(voxtrav::bag::DdsTypeToRos2("sensor_msgs::msg::dds_::PointCloud2_", &ros2).ok());
  EXPECT_EQ(ros2, "sensor_msgs/msg/PointCloud2");
  for (const char* bad : {"PointCloud2", "sensor_msgs::msg::PointCloud2", "::msg::dds_::X_",
                          "a::msg::dds_::_", "a::msg::dds_::X"}) {
    EXPECT_EQ(voxtrav::bag::DdsTypeToRos2(bad, &ros2).code(), StatusCode::kInvalidArgument) << bad;
  }
}

}  // namespace
