// bag_write_fixture OUT.mcap none|lz4|zstd: an MCAP file written by voxtrav::bag::McapWriter with
// messages of known values, serialized by the project's Fast DDS types (voxtrav::bag_dds), for
// node/check_mcap.js (the independent reader and decoders) to check. Together the topics use every
// built-in ROS 2 definition (ros2_definitions.cpp), most of them nested.
//
// The known values (node/check_mcap.js expects exactly these; change both together), for
// i = 0 .. 39 and t_i = 1700000000 s + i * 100 ms (log time = publish time = the header stamp):
//   /lidar/points  sensor_msgs/PointCloud2 at t_i: frame "lidar_front", height 1, width 3, fields
//                  x y z intensity (FLOAT32 at 0 4 8 12, count 1), point_step 16, row_step 48,
//                  point k = (i + k, -i - k, 0.5 k, 10 i + k) as float32, is_dense true
//   /odom          nav_msgs/Odometry at t_i + 50 ms: frame "odom", child "base", position
//                  (0.1 i, -2.5, 0.75), orientation (0, 0, sin(i / 100), cos(i / 100)), pose
//                  covariance[k] = 0.01 k, twist linear (0.5, 0, 0) angular (0, 0, 0.1), twist
//                  covariance[35] = 1, others 0
//   /tf            tf2_msgs/TFMessage at t_i + 50 ms: odom -> base translation (0.1 i, 0, 0.5),
//                  base -> lidar_front translation (0.4, 0, 0.2), rotations identity
//   every 8th i:   /voxtrav/risk_map voxtrav_msgs/RiskMap at t_i: frame "odom", index i / 8,
//                  resolution 0.1, origin (10, -20, 3), base (1.5, 2.5, 0.5, 0.25), 2 channels
//                  "risk_a" "risk_b", voxels (0, 0, 0) (1, -1, 2), risk [0, 255, 128, 7];
//                  /diagnostics diagnostic_msgs/DiagnosticArray at t_i: frame "", one status level
//                  1 name "voxtrav" message "slow" hardware_id "cpu", values
//                  [risk_rate_hz = "9.8", sweep = "<i>"]
//   once at t_0:   /goal_pose geometry_msgs/PoseStamped frame "odom" position (3, 4, 0), identity;
//                  /voxtrav/path nav_msgs/Path frame "odom", 3 poses at x = 0, 1, 2 (y = z = 0)
// Chunks of 4 KiB, so the file has many; messages are written topic by topic within each i (the
// log times interleave across chunks).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "geometry_msgs/msg/PoseStampedPubSubTypes.h"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "nav_msgs/msg/PathPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/bag/dds_record.hpp"
#include "voxtrav/bag/mcap_writer.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace {

using voxtrav::Status;

constexpr std::int64_t kT0 = 1700000000LL * 1000000000LL;
constexpr const char* kQos = "- history: 3\n  depth: 0\n  reliability: 2\n  durability: 2\n";

void Stamp(std::int64_t ns, builtin_interfaces::msg::Time* t) {
  t->sec(static_cast<std::int32_t>(ns / 1000000000));
  t->nanosec(static_cast<std::uint32_t>(ns % 1000000000));
}

sensor_msgs::msg::PointCloud2 Cloud(int i, std::int64_t t) {
  sensor_msgs::msg::PointCloud2 c;
  Stamp(t, &c.header().stamp());
  c.header().frame_id("lidar_front");
  c.height(1);
  c.width(3);
  const char* names[] = {"x", "y", "z", "intensity"};
  for (std::uint32_t f = 0; f < 4; ++f) {
    sensor_msgs::msg::PointField pf;
    pf.name(names[f]);
    pf.offset(4 * f);
    pf.datatype(7);
    pf.count(1);
    c.fields().push_back(pf);
  }
  c.is_bigendian(false);
  c.point_step(16);
  c.row_step(48);
  std::vector<std::uint8_t> data(48);
  for (int k = 0; k < 3; ++k) {
    const float v[4] = {static_cast<float>(i + k), static_cast<float>(-i - k), 0.5f * k,
                        static_cast<float>(10 * i + k)};
    std::memcpy(data.data() + 16 * k, v, sizeof(v));
  }
  c.data(data);
  c.is_dense(true);
  return c;
}

nav_msgs::msg::Odometry Odom(int i, std::int64_t t) {
  nav_msgs::msg::Odometry o;
  Stamp(t, &o.header().stamp());
  o.header().frame_id("odom");
  o.child_frame_id("base");
  o.pose().pose().position().x(0.1 * i);
  o.pose().pose().position().y(-2.5);
  o.pose().pose().position().z(0.75);
  o.pose().pose().orientation().x(0.0);
  o.pose().pose().orientation().y(0.0);
  o.pose().pose().orientation().z(std::sin(i / 100.0));
  o.pose().pose().orientation().w(std::cos(i / 100.0));
  for (int k = 0; k < 36; ++k) o.pose().covariance()[k] = 0.01 * k;
  o.twist().twist().linear().x(0.5);
  o.twist().twist().angular().z(0.1);
  o.twist().covariance()[35] = 1.0;
  return o;
}

tf2_msgs::msg::TFMessage Tf(int i, std::int64_t t) {
  tf2_msgs::msg::TFMessage m;
  m.transforms().resize(2);
  const char* parents[] = {"odom", "base"};
  const char* children[] = {"base", "lidar_front"};
  const double tx[] = {0.1 * i, 0.4};
  const double tz[] = {0.5, 0.2};
  for (int k = 0; k < 2; ++k) {
    geometry_msgs::msg::TransformStamped& ts = m.transforms()[k];
    Stamp(t, &ts.header().stamp());
    ts.header().frame_id(parents[k]);
    ts.child_frame_id(children[k]);
    ts.transform().translation().x(tx[k]);
    ts.transform().translation().z(tz[k]);
    ts.transform().rotation().w(1.0);
  }
  return m;
}

voxtrav_msgs::msg::RiskMap Risk(int i, std::int64_t t) {
  voxtrav_msgs::msg::RiskMap r;
  Stamp(t, &r.stamp());
  r.frame_id("odom");
  r.index(static_cast<std::uint32_t>(i / 8));
  r.resolution_m(0.1f);
  r.origin_x(10);
  r.origin_y(-20);
  r.origin_z(3);
  r.base_x(1.5f);
  r.base_y(2.5f);
  r.base_z(0.5f);
  r.base_yaw(0.25f);
  r.channel_count(2);
  r.channel_names({"risk_a", "risk_b"});
  voxtrav_msgs::msg::RiskVoxel a, b;
  b.x(1);
  b.y(-1);
  b.z(2);
  r.voxels({a, b});
  r.risk({0, 255, 128, 7});
  return r;
}

diagnostic_msgs::msg::DiagnosticArray Diagnostics(int i, std::int64_t t) {
  diagnostic_msgs::msg::DiagnosticArray d;
  Stamp(t, &d.header().stamp());
  diagnostic_msgs::msg::DiagnosticStatus s;
  s.level(1);
  s.name("voxtrav");
  s.message("slow");
  s.hardware_id("cpu");
  diagnostic_msgs::msg::KeyValue k1, k2;
  k1.key("risk_rate_hz");
  k1.value("9.8");
  k2.key("sweep");
  k2.value(std::to_string(i));
  s.values({k1, k2});
  d.status({s});
  return d;
}

Status Run(const std::string& path, const std::string& compression) {
  voxtrav::bag::McapWriterOptions options;
  VOXTRAV_RETURN_IF_ERROR(voxtrav::bag::ParseMcapCompression(compression, &options.compression));
  options.chunk_bytes = 4096;
  std::unique_ptr<voxtrav::bag::McapWriter> w;
  VOXTRAV_RETURN_IF_ERROR(voxtrav::bag::McapWriter::Create(path, options, &w));
  voxtrav::bag::Ros2Channel<sensor_msgs::msg::PointCloud2PubSubType> points;
  voxtrav::bag::Ros2Channel<nav_msgs::msg::OdometryPubSubType> odom;
  voxtrav::bag::Ros2Channel<tf2_msgs::msg::TFMessagePubSubType> tf;
  voxtrav::bag::Ros2Channel<voxtrav_msgs::msg::RiskMapPubSubType> risk;
  voxtrav::bag::Ros2Channel<diagnostic_msgs::msg::DiagnosticArrayPubSubType> diagnostics;
  voxtrav::bag::Ros2Channel<geometry_msgs::msg::PoseStampedPubSubType> goal;
  voxtrav::bag::Ros2Channel<nav_msgs::msg::PathPubSubType> path_channel;
  VOXTRAV_RETURN_IF_ERROR(points.Create(*w, "/lidar/points", kQos));
  VOXTRAV_RETURN_IF_ERROR(odom.Create(*w, "/odom", kQos));
  VOXTRAV_RETURN_IF_ERROR(tf.Create(*w, "/tf", kQos));
  VOXTRAV_RETURN_IF_ERROR(risk.Create(*w, "/voxtrav/risk_map", kQos));
  VOXTRAV_RETURN_IF_ERROR(diagnostics.Create(*w, "/diagnostics", kQos));
  VOXTRAV_RETURN_IF_ERROR(goal.Create(*w, "/goal_pose", kQos));
  VOXTRAV_RETURN_IF_ERROR(path_channel.Create(*w, "/voxtrav/path", kQos));

  geometry_msgs::msg::PoseStamped g;
  Stamp(kT0, &g.header().stamp());
  g.header().frame_id("odom");
  g.pose().position().x(3.0);
  g.pose().position().y(4.0);
  g.pose().orientation().w(1.0);
  VOXTRAV_RETURN_IF_ERROR(goal.Write(*w, g, kT0));
  nav_msgs::msg::Path p;
  Stamp(kT0, &p.header().stamp());
  p.header().frame_id("odom");
  for (int k = 0; k < 3; ++k) {
    geometry_msgs::msg::PoseStamped ps;
    Stamp(kT0, &ps.header().stamp());
    ps.header().frame_id("odom");
    ps.pose().position().x(k);
    ps.pose().orientation().w(1.0);
    p.poses().push_back(ps);
  }
  VOXTRAV_RETURN_IF_ERROR(path_channel.Write(*w, p, kT0));

  for (int i = 0; i < 40; ++i) {
    const std::int64_t t = kT0 + i * 100000000LL;
    const std::int64_t t_pose = t + 50000000LL;
    VOXTRAV_RETURN_IF_ERROR(odom.Write(*w, Odom(i, t_pose), t_pose));
    VOXTRAV_RETURN_IF_ERROR(tf.Write(*w, Tf(i, t_pose), t_pose));
    VOXTRAV_RETURN_IF_ERROR(points.Write(*w, Cloud(i, t), t));
    if (i % 8 == 0) {
      VOXTRAV_RETURN_IF_ERROR(risk.Write(*w, Risk(i, t), t));
      VOXTRAV_RETURN_IF_ERROR(diagnostics.Write(*w, Diagnostics(i, t), t));
    }
  }
  return w->Close();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: bag_write_fixture OUT.mcap none|lz4|zstd\n");
    return 2;
  }
  const Status s = Run(argv[1], argv[2]);
  if (!s.ok()) {
    std::fprintf(stderr, "bag_write_fixture: %s\n", s.message());
    return 1;
  }
  return 0;
}
