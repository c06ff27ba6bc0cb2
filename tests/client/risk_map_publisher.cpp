// Test-only publisher for the tool smoke test (tools_smoke_test.sh): publishes a synthetic risk
// map at 10 Hz, as voxtrav_msgs/RiskMap on /voxtrav/risk_map and as the risk PointCloud2 on
// /voxtrav/risk, both reliable keep-last-1 like the daemon. The map: a 6 x 6 m ground plane at
// z = 0 around the base (0.05, 0.05, 0.55), risk 0.1, with a wall of risk 0.9 along x = 1.0 m
// for y < 2.0 m (so a path from the base to (2.5, 0, 0) must detour).
//   risk_map_publisher DOMAIN SECONDS
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <thread>

#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/publisher.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: risk_map_publisher DOMAIN SECONDS\n");
    return 2;
  }
  namespace vdds = voxtrav::dds;
  vdds::ParticipantOptions options;
  options.domain_id = std::atoi(argv[1]);
  options.name = "risk_map_publisher";
  const double seconds = std::atof(argv[2]);
  std::unique_ptr<vdds::Participant> participant;
  if (!vdds::Participant::Create(options, &participant).ok()) return 2;
  std::unique_ptr<vdds::Publisher<voxtrav_msgs::msg::RiskMapPubSubType>> native;
  std::unique_ptr<vdds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>> cloud;
  if (!vdds::Publisher<voxtrav_msgs::msg::RiskMapPubSubType>::Create(
           *participant, "/voxtrav/risk_map", vdds::QosKind::kReliable, &native)
           .ok() ||
      !vdds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>::Create(
          *participant, "/voxtrav/risk", vdds::QosKind::kReliable, &cloud)
          .ok()) {
    return 2;
  }

  constexpr float kRes = 0.1f;
  voxtrav_msgs::msg::RiskMap map;
  map.frame_id("odom");
  map.resolution_m(kRes);
  map.origin_x(-30);
  map.origin_y(-30);
  map.origin_z(0);
  map.base_x(0.05f);
  map.base_y(0.05f);
  map.base_z(0.55f);
  map.base_yaw(0.0f);
  map.channel_count(1);
  map.channel_names().push_back("risk");
  sensor_msgs::msg::PointCloud2 pc;
  pc.header().frame_id("odom");
  pc.height(1);
  pc.point_step(16);
  pc.is_bigendian(false);
  pc.is_dense(true);
  std::uint32_t offset = 0;
  for (const char* name : {"x", "y", "z", "risk"}) {
    sensor_msgs::msg::PointField f;
    f.name(name);
    f.offset(offset);
    f.datatype(7);
    f.count(1);
    pc.fields().push_back(f);
    offset += 4;
  }
  for (std::int16_t x = 0; x < 60; ++x) {
    for (std::int16_t y = 0; y < 60; ++y) {
      voxtrav_msgs::msg::RiskVoxel v;
      v.x(x);
      v.y(y);
      v.z(0);
      map.voxels().push_back(v);
      const bool wall = x - 30 == 10 && y - 30 < 20;
      const std::uint8_t risk = wall ? 230 : 25;
      map.risk().push_back(risk);
      const float point[4] = {(x - 30 + 0.5f) * kRes, (y - 30 + 0.5f) * kRes, 0.5f * kRes,
                              static_cast<float>(risk) / 255.0f};
      const std::size_t at = pc.data().size();
      pc.data().resize(at + sizeof(point));
      std::memcpy(&pc.data()[at], point, sizeof(point));
    }
  }
  pc.width(static_cast<std::uint32_t>(map.voxels().size()));
  pc.row_step(pc.width() * pc.point_step());

  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  std::uint32_t index = 0;
  while (std::chrono::steady_clock::now() < end) {
    const std::int64_t now = voxtrav::WallClockNs();
    map.stamp().sec(static_cast<std::int32_t>(now / 1000000000LL));
    map.stamp().nanosec(static_cast<std::uint32_t>(now % 1000000000LL));
    map.index(index++);
    pc.header().stamp() = map.stamp();
    native->Write(map);
    cloud->Write(pc);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return 0;
}
