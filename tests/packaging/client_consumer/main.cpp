// Decodes a voxtrav_msgs/RiskMap with the installed client, as a planner would.
#include <cstdio>

#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/dds/topic_names.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

int main() {
  voxtrav::client::RiskMap map;
  if (!map.Plan(16, 1).ok()) return 1;
  voxtrav_msgs::msg::RiskMap msg;
  msg.frame_id("odom");
  msg.resolution_m(0.1f);
  msg.channel_count(1);
  msg.channel_names().push_back("risk");
  voxtrav_msgs::msg::RiskVoxel v;
  v.x(3);
  msg.voxels().push_back(v);
  msg.risk().push_back(51);  // risk 0.2
  const voxtrav::Status s = voxtrav::client::DecodeRiskMap(msg, &map);
  std::string dds;
  const bool topic_ok = voxtrav::dds::RosTopicToDds("/voxtrav/risk_map", &dds).ok();
  std::printf("decode: %s, frame %.*s, %zu voxel(s), topic %s\n",
              s.ok() ? "ok" : s.message(), static_cast<int>(map.frame_id().size()),
              map.frame_id().data(), map.size(), dds.c_str());
  return s.ok() && topic_ok && map.frame_id() == "odom" && map.size() == 1 &&
                 map.risk(0, 0) > 0.199f && map.risk(0, 0) < 0.201f
             ? 0
             : 1;
}
