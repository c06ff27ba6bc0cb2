// Test helper of leg_filter_e2e_test.sh: a legged robot standing still while it swings one leg
// through its LiDAR's view, as separate-process ROS 2 publishers would show it to voxtrav.
//
//   leg_helper DOMAIN SECONDS [--joints]
//       Robot: data/test_leg.urdf (tests/runtime/input), base 0.9 m above the odom origin, over flat
//       ground at z 0.05; the hip swings q(t) = 0.9 + 0.6 sin(2 pi t / 1 s) rad (t: wall-clock seconds),
//       the knee stays at 0. Publishes, on wall-clock stamps:
//         /odom          nav_msgs/Odometry at 100 Hz (odom -> base, constant);
//         /lidar/points  sensor_msgs/PointCloud2 at 10 Hz in frame `lidar` (the URDF's lidar link:
//                        base + (0.6, 0, 0.3), axes of base): x, y, z float32 and `timestamp`
//                        float64 absolute seconds, each cloud spanning the 100 ms before its
//                        publication: the ground, one point at the centre of every 0.1 m cell
//                        of x, y in [-3, 3] at z 0.05 (cell centres: no aliasing), and 300 points
//                        inside the leg's thigh and foot at each point's own time;
//         /joint_states  sensor_msgs/JointState at 200 Hz, names {knee, hip} (not the URDF's
//                        order), only with --joints.
//       Waits (up to 20 s) for a reader of the clouds first. Prints "published N clouds" at exit.
// Test code: allocates freely.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>

#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "sensor_msgs/msg/JointStatePubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/common/clock.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/publisher.hpp"

namespace {

namespace vdds = voxtrav::dds;
using voxtrav::Status;

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

constexpr double kPi = 3.14159265358979323846;
constexpr double kBaseZ = 0.9;                // base above the odom origin, metres
constexpr double kGroundZ = 0.05;             // the ground's points: the centre of the cells 0..0.1 m
const Eigen::Vector3d kLidar(0.6, 0.0, 0.3);  // T_base_lidar translation (identity rotation)
const Eigen::Vector3d kHip(0.3, 0.2, 0.0);    // hip joint in base

double Hip(std::int64_t t_ns) { return 0.9 + 0.6 * std::sin(2.0 * kPi * static_cast<double>(t_ns) * 1e-9); }

void Stamp(std::int64_t t_ns, builtin_interfaces::msg::Time* s) {
  s->sec(static_cast<std::int32_t>(t_ns / 1000000000));
  s->nanosec(static_cast<std::uint32_t>(t_ns % 1000000000));
}

struct CloudWriter {
  sensor_msgs::msg::PointCloud2 msg;
  std::size_t n = 0;
  void Add(const Eigen::Vector3d& p_base, std::int64_t t_ns) {
    const Eigen::Vector3f p = (p_base - kLidar).cast<float>();
    const double t = static_cast<double>(t_ns) * 1e-9;
    std::uint8_t rec[24] = {};
    std::memcpy(rec, p.data(), 12);
    std::memcpy(rec + 16, &t, 8);
    msg.data().insert(msg.data().end(), rec, rec + 24);
    ++n;
  }
};

sensor_msgs::msg::PointField Field(const char* name, std::uint32_t offset, std::uint8_t type) {
  sensor_msgs::msg::PointField f;
  f.name(name);
  f.offset(offset);
  f.datatype(type);
  f.count(1);
  return f;
}

void BuildCloud(std::int64_t end_ns, std::uint64_t seq, CloudWriter* w) {
  const std::int64_t start_ns = end_ns - 100000000;
  w->msg.data().clear();
  w->n = 0;
  std::size_t k = 0;
  // One point at the centre of every 0.1 m ground cell (points on the cell edges would land on
  // either side by rounding and leave an aliased, holey ground).
  const std::size_t ground = 60 * 60;
  for (int i = 0; i < 60; ++i) {
    for (int j = 0; j < 60; ++j, ++k) {
      const std::int64_t t = start_ns + static_cast<std::int64_t>(k * 100000000 / ground);
      w->Add(Eigen::Vector3d(-2.95 + 0.1 * i, -2.95 + 0.1 * j, kGroundZ - kBaseZ), t);
    }
  }
  for (int i = 0; i < 300; ++i) {
    const std::int64_t t = start_ns + static_cast<std::int64_t>(i) * 100000000 / 300;
    const double a = Hip(t);
    const Eigen::Vector3d down(-std::sin(a), 0.0, -std::cos(a));  // the leg's direction
    const double phase = 2.399963 * static_cast<double>(i + seq);  // golden angle: spread around
    const Eigen::Vector3d side = Eigen::Vector3d::UnitY() * std::cos(phase) +
                                 down.cross(Eigen::Vector3d::UnitY()) * std::sin(phase);
    if (i % 2 == 0) {  // inside the foot sphere (radius 0.05, centre 0.6 m down the leg)
      w->Add(kHip + 0.6 * down + 0.035 * side, t);
    } else {           // inside the thigh cylinder (radius 0.03, 0 .. 0.3 m down the leg)
      w->Add(kHip + (0.05 + 0.2 * ((i * 37) % 100) / 100.0) * down + 0.02 * side, t);
    }
  }
  auto& m = w->msg;
  Stamp(start_ns, &m.header().stamp());
  m.header().frame_id("lidar");
  m.height(1);
  m.width(static_cast<std::uint32_t>(w->n));
  m.fields({Field("x", 0, 7), Field("y", 4, 7), Field("z", 8, 7), Field("timestamp", 16, 8)});
  m.is_bigendian(false);
  m.point_step(24);
  m.row_step(static_cast<std::uint32_t>(24 * w->n));
  m.is_dense(true);
}

int Fail(const std::string& what) {
  std::fprintf(stderr, "leg_helper: %s\n", what.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: leg_helper DOMAIN SECONDS [--joints]\n");
    return 64;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const bool joints = argc > 3 && std::strcmp(argv[3], "--joints") == 0;
  vdds::ParticipantOptions po;
  po.name = "leg_helper";
  po.domain_id = std::atoi(argv[1]);
  const double seconds = std::atof(argv[2]);
  std::unique_ptr<vdds::Participant> participant;
  if (const Status s = vdds::Participant::Create(po, &participant); !s.ok()) return Fail(s.message());
  using CloudPub = vdds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>;
  using OdomPub = vdds::Publisher<nav_msgs::msg::OdometryPubSubType>;
  using JointPub = vdds::Publisher<sensor_msgs::msg::JointStatePubSubType>;
  std::unique_ptr<CloudPub> cloud_pub;
  std::unique_ptr<OdomPub> odom_pub;
  std::unique_ptr<JointPub> joint_pub;
  if (Status s = CloudPub::Create(*participant, "/lidar/points", vdds::QosKind::kSensorData, &cloud_pub);
      !s.ok()) {
    return Fail(s.message());
  }
  if (Status s = OdomPub::Create(*participant, "/odom", vdds::QosKind::kSensorData, &odom_pub); !s.ok()) {
    return Fail(s.message());
  }
  if (joints) {
    if (Status s = JointPub::Create(*participant, "/joint_states", vdds::QosKind::kReliable, &joint_pub);
        !s.ok()) {
      return Fail(s.message());
    }
  }
  if (!cloud_pub->WaitForMatched(1, std::chrono::seconds(20))) return Fail("no cloud reader");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the other readers match too

  nav_msgs::msg::Odometry odom;
  odom.header().frame_id("odom");
  odom.child_frame_id("base");
  odom.pose().pose().position().z(kBaseZ);
  odom.pose().pose().orientation().w(1.0);
  sensor_msgs::msg::JointState js;
  js.name({"knee", "hip"});
  CloudWriter cloud;
  std::uint64_t clouds = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  std::int64_t next_cloud = voxtrav::WallClockNs() + 100000000;
  for (std::uint64_t tick = 0; g_stop == 0 && std::chrono::steady_clock::now() < end; ++tick) {
    const std::int64_t now = voxtrav::WallClockNs();
    if (joint_pub) {
      Stamp(now, &js.header().stamp());
      js.position({0.0, Hip(now)});
      (void)joint_pub->Write(js);
    }
    if (tick % 2 == 0) {
      Stamp(now, &odom.header().stamp());
      (void)odom_pub->Write(odom);
    }
    if (now >= next_cloud) {
      BuildCloud(now, clouds, &cloud);
      (void)cloud_pub->Write(cloud.msg);
      ++clouds;
      next_cloud += 100000000;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::printf("published %llu clouds\n", static_cast<unsigned long long>(clouds));
  return 0;
}
