// Uses the installed headers, the generated ROS 2 types and the runtime library.
#include <cstdio>
#include <string>

#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/dds/topic_names.hpp"

int main() {
  std::string dds;
  const voxtrav::Status s = voxtrav::dds::RosTopicToDds("/voxtrav/risk", &dds);
  sensor_msgs::msg::PointCloud2PubSubType type;
  std::printf("%s %s\n", dds.c_str(), type.getName());
  return s.ok() && dds == "rt/voxtrav/risk" &&
                 std::string(type.getName()) == "sensor_msgs::msg::dds_::PointCloud2_"
             ? 0
             : 1;
}
