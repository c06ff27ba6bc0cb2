// voxtrav-lidar-sim: a simulated robot with two RS-BPearl-like LiDAR domes walking the demo loop,
// published over DDS as a real robot's drivers would.
//
// Published (ROS 2 names; QoS: sensor data, best effort keep-last 5):
//   /lidar/front/points, /lidar/back/points  sensor_msgs/PointCloud2, RoboSense XYZIRT layout,
//                                            frame lidar_front / lidar_back, organized 32 x 900,
//                                            header stamp = sweep start, per-point `timestamp`
//                                            (float64 absolute seconds) = firing time
//   /odom                                    nav_msgs/Odometry odom -> base, twist in base
//   /tf                                      tf2_msgs/TFMessage: odom -> base, base -> lidar_front,
//                                            base -> lidar_back
//
// Timing theory: sweep k covers trajectory time [k / rate, (k + 1) / rate) and is stamped with
// start_stamp + k / rate (system clock, as ROS 2 drivers stamp). Like a real driver, a sweep is
// published only once it is complete, at wall time start + (k + 1) / rate; odometry and /tf are
// published at the same moment, stamped with that end time, so a subscriber holds poses bracketing
// every sweep it has received. If simulating a cycle takes longer than 1 / rate, the cycle is
// counted as an overrun and the next one starts at once (the stamps stay on the sweep grid).
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/runtime/dds/participant.hpp"
#include "voxtrav/runtime/dds/publisher.hpp"
#include "voxtrav/sim/demo_scene.hpp"
#include "voxtrav/sim/lidar.hpp"
#include "voxtrav/sim/pointcloud2.hpp"
#include "voxtrav/sim/scene.hpp"
#include "voxtrav/sim/trajectory.hpp"

namespace {

using voxtrav::Status;
using CloudPublisher = voxtrav::dds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>;
using OdomPublisher = voxtrav::dds::Publisher<nav_msgs::msg::OdometryPubSubType>;
using TfPublisher = voxtrav::dds::Publisher<tf2_msgs::msg::TFMessagePubSubType>;

constexpr const char* kOdomFrame = "odom";
constexpr const char* kBaseFrame = "base";

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

void SetStamp(std::int64_t ns, builtin_interfaces::msg::Time* t) {
  t->sec(static_cast<std::int32_t>(ns / 1000000000));
  t->nanosec(static_cast<std::uint32_t>(ns % 1000000000));
}

void SetPose(const Eigen::Isometry3d& T, geometry_msgs::msg::Pose* pose) {
  const Eigen::Quaterniond q(T.rotation());
  pose->position().x(T.translation().x());
  pose->position().y(T.translation().y());
  pose->position().z(T.translation().z());
  pose->orientation().x(q.x());
  pose->orientation().y(q.y());
  pose->orientation().z(q.z());
  pose->orientation().w(q.w());
}

geometry_msgs::msg::TransformStamped Transform(const Eigen::Isometry3d& T_parent_child,
                                               const std::string& parent,
                                               const std::string& child, std::int64_t stamp_ns) {
  geometry_msgs::msg::TransformStamped t;
  SetStamp(stamp_ns, &t.header().stamp());
  t.header().frame_id(parent);
  t.child_frame_id(child);
  const Eigen::Quaterniond q(T_parent_child.rotation());
  t.transform().translation().x(T_parent_child.translation().x());
  t.transform().translation().y(T_parent_child.translation().y());
  t.transform().translation().z(T_parent_child.translation().z());
  t.transform().rotation().x(q.x());
  t.transform().rotation().y(q.y());
  t.transform().rotation().z(q.z());
  t.transform().rotation().w(q.w());
  return t;
}

struct Sensor {
  voxtrav::sim::LidarMount mount;
  std::string topic;
  voxtrav::sim::SweepOutput sweep;
  sensor_msgs::msg::PointCloud2 msg;
  std::unique_ptr<CloudPublisher> publisher;
};

std::int64_t SystemNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "voxtrav-lidar-sim: two simulated RS-BPearl-like LiDARs and odometry of a robot walking the "
      "built-in demo scene, published over DDS with ROS 2 names and types"};
  double duration_s = 0.0;
  std::uint64_t max_sweeps = 0;
  double rate_hz = 10.0;
  double speed_mps = 1.0;
  std::uint64_t seed = 1;
  int threads = 2;
  std::string transport = "profile";
  std::string sensors = "front,back";
  std::string front_topic = "/lidar/front/points";
  std::string back_topic = "/lidar/back/points";
  std::string odom_topic = "/odom";
  std::string tf_topic = "/tf";
  int domain = -1;
  bool json = false;
  double wait_s = 0.0;
  app.add_option("--duration", duration_s, "seconds to run (0: until Ctrl-C)");
  app.add_option("--count", max_sweeps, "exit after this many sweeps per sensor (0: no limit)");
  app.add_option("--rate", rate_hz, "sweeps per second per sensor")->capture_default_str();
  app.add_option("--speed", speed_mps, "robot speed along the demo loop, m/s")->capture_default_str();
  app.add_option("--seed", seed, "noise and dropout seed")->capture_default_str();
  app.add_option("--threads", threads, "ray-casting threads per sweep")->capture_default_str();
  app.add_option("--sensors", sensors, "front,back | front | back")->capture_default_str();
  app.add_option("--transport", transport, "profile | shm | udp")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain (default: ROS_DOMAIN_ID or 0)");
  app.add_option("--front-topic", front_topic)->capture_default_str();
  app.add_option("--back-topic", back_topic)->capture_default_str();
  app.add_option("--odom-topic", odom_topic)->capture_default_str();
  app.add_option("--tf-topic", tf_topic)->capture_default_str();
  app.add_option("--wait-for-subscribers", wait_s,
                 "seconds to wait for a subscriber on every cloud topic before the first sweep");
  app.add_flag("--json", json, "one JSON object per second instead of text");
  CLI11_PARSE(app, argc, argv);

  if (!(rate_hz > 0.0 && rate_hz <= 100.0)) {
    spdlog::error("--rate must be in (0, 100] Hz, not {}", rate_hz);
    return 2;
  }
  if (!(speed_mps >= 0.0 && speed_mps <= 5.0)) {
    spdlog::error("--speed must be in [0, 5] m/s, not {}", speed_mps);
    return 2;
  }
  if (threads < 1 || threads > 64) {
    spdlog::error("--threads must be in 1..64, not {}", threads);
    return 2;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  voxtrav::dds::ParticipantOptions options;
  options.name = "voxtrav-lidar-sim";
  options.domain_id = domain;
  if (const Status s = voxtrav::dds::ParseTransport(transport, &options.transport); !s.ok()) {
    spdlog::error("--transport: {}", s.message());
    return 2;
  }

  // Load: scene, path, sensors.
  voxtrav::sim::Scene scene;
  if (const Status s = voxtrav::sim::MakeDemoScene(&scene); !s.ok()) {
    spdlog::error("demo scene: {}", s.message());
    return 1;
  }
  voxtrav::sim::TrajectoryConfig trajectory_config;
  trajectory_config.speed_mps = speed_mps;
  voxtrav::sim::Trajectory trajectory;
  if (const Status s = voxtrav::sim::Trajectory::Create(voxtrav::sim::DemoPath(), *scene.ground(),
                                                        trajectory_config, &trajectory);
      !s.ok()) {
    spdlog::error("demo path: {}", s.message());
    return 1;
  }

  // Declared before the rig: the sensors' publishers hold writers of this participant, so they
  // must be destroyed first (members and locals are destroyed in reverse order).
  std::unique_ptr<voxtrav::dds::Participant> participant;
  std::vector<std::unique_ptr<Sensor>> rig;
  for (const char* name : {"front", "back"}) {
    if (sensors.find(name) == std::string::npos) continue;
    auto sensor = std::make_unique<Sensor>();
    sensor->mount = std::string(name) == "front" ? voxtrav::sim::FrontLidarMount()
                                                 : voxtrav::sim::BackLidarMount();
    sensor->mount.pattern.rate_hz = rate_hz;
    sensor->topic = std::string(name) == "front" ? front_topic : back_topic;
    if (const Status s = voxtrav::sim::ValidatePattern(sensor->mount.pattern); !s.ok()) {
      spdlog::error("{} lidar: {}", name, s.message());
      return 2;
    }
    // Plan: buffers sized once; packing an empty sweep-sized message reserves its data.
    if (const Status s = sensor->sweep.Allocate(sensor->mount.pattern); !s.ok()) {
      spdlog::error("{} lidar: {}", name, s.message());
      return 1;
    }
    rig.push_back(std::move(sensor));
  }
  if (rig.empty()) {
    spdlog::error("--sensors must name front and/or back, not '{}'", sensors);
    return 2;
  }

  if (const Status s = voxtrav::dds::Participant::Create(options, &participant); !s.ok()) {
    spdlog::error("{}", s.message());
    return 1;
  }
  for (auto& sensor : rig) {
    if (const Status s = CloudPublisher::Create(*participant, sensor->topic,
                                                voxtrav::dds::QosKind::kSensorData,
                                                &sensor->publisher);
        !s.ok()) {
      spdlog::error("{}", s.message());
      return 1;
    }
  }
  std::unique_ptr<OdomPublisher> odom_pub;
  std::unique_ptr<TfPublisher> tf_pub;
  if (const Status s = OdomPublisher::Create(*participant, odom_topic,
                                             voxtrav::dds::QosKind::kSensorData, &odom_pub);
      !s.ok()) {
    spdlog::error("{}", s.message());
    return 1;
  }
  if (const Status s = TfPublisher::Create(*participant, tf_topic,
                                           voxtrav::dds::QosKind::kSensorData, &tf_pub);
      !s.ok()) {
    spdlog::error("{}", s.message());
    return 1;
  }
  if (wait_s > 0.0) {
    for (auto& sensor : rig) {
      if (!sensor->publisher->WaitForMatched(
              1, std::chrono::milliseconds(static_cast<std::int64_t>(wait_s * 1000.0)))) {
        spdlog::warn("no subscriber on {} after {:.1f} s; publishing anyway", sensor->topic, wait_s);
      }
    }
  }
  spdlog::info("voxtrav-lidar-sim: {} sensor(s) x {} rays at {:.1f} Hz, speed {:.2f} m/s, loop "
               "{:.1f} m, {} ray-casting thread(s)",
               rig.size(), rig.front()->mount.pattern.rays_per_sweep(), rate_hz, speed_mps,
               trajectory.loop_length(), threads);

  nav_msgs::msg::Odometry odom;
  odom.header().frame_id(kOdomFrame);
  odom.child_frame_id(kBaseFrame);
  tf2_msgs::msg::TFMessage tf;

  const std::int64_t period_ns = static_cast<std::int64_t>(std::llround(1e9 / rate_hz));
  const std::int64_t start_stamp_ns = SystemNowNs();
  const auto start_wall = std::chrono::steady_clock::now();
  auto report_wall = start_wall;
  std::uint64_t sweeps = 0;
  std::uint64_t overruns = 0;
  std::uint64_t window_sweeps = 0;
  std::uint64_t window_returns = 0;
  double window_sim_ms_max = 0.0;
  while (!g_stop.load()) {
    if (max_sweeps != 0 && sweeps >= max_sweeps) break;
    const double t_start = static_cast<double>(sweeps) / rate_hz;  // trajectory time, s
    const std::int64_t stamp_ns = start_stamp_ns + static_cast<std::int64_t>(sweeps) * period_ns;
    const auto sim_begin = std::chrono::steady_clock::now();
    for (auto& sensor : rig) {
      // The simulator's absolute-time field carries the ROS stamp: trajectory time + offset.
      const double t_abs = static_cast<double>(stamp_ns) * 1e-9;
      Status s = threads > 1
                     ? voxtrav::sim::SimulateSweepParallel(scene, trajectory, sensor->mount,
                                                           t_start, seed, threads, &sensor->sweep)
                     : voxtrav::sim::SimulateSweep(scene, trajectory, sensor->mount, t_start, seed,
                                                   &sensor->sweep);
      if (!s.ok()) {
        spdlog::error("{} sweep: {}", sensor->mount.name, s.message());
        return 1;
      }
      // Shift the sweep's times from trajectory time to ROS (system clock) time.
      const double offset = t_abs - t_start;
      for (auto& p : sensor->sweep.points) p.timestamp += offset;
      sensor->sweep.t_start = t_abs;
      s = voxtrav::sim::PackPointCloud2(sensor->sweep, sensor->mount.frame_id, sensor->msg);
      if (!s.ok()) {
        spdlog::error("{} pack: {}", sensor->mount.name, s.message());
        return 1;
      }
      window_returns += sensor->sweep.returns;
    }
    const double sim_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - sim_begin)
            .count();
    window_sim_ms_max = std::max(window_sim_ms_max, sim_ms);

    // The sweep is complete at its end time: wait for it on the wall clock, then publish.
    const auto due = start_wall + std::chrono::nanoseconds(
                                      static_cast<std::int64_t>(sweeps + 1) * period_ns);
    if (std::chrono::steady_clock::now() > due) {
      ++overruns;
    } else {
      while (!g_stop.load() && std::chrono::steady_clock::now() < due) {
        std::this_thread::sleep_until(std::min(due, std::chrono::steady_clock::now() +
                                                        std::chrono::milliseconds(50)));
      }
    }
    if (g_stop.load()) break;
    for (auto& sensor : rig) sensor->publisher->Write(sensor->msg);

    const double t_end = static_cast<double>(sweeps + 1) / rate_hz;
    const std::int64_t end_stamp_ns = stamp_ns + period_ns;
    const Eigen::Isometry3d T_odom_base = trajectory.T_world_base(t_end);
    const Eigen::Matrix3d R_base_odom = T_odom_base.rotation().transpose();
    SetStamp(end_stamp_ns, &odom.header().stamp());
    SetPose(T_odom_base, &odom.pose().pose());
    const Eigen::Vector3d v_base = R_base_odom * trajectory.LinearVelocityWorld(t_end);
    const Eigen::Vector3d w_base = R_base_odom * trajectory.AngularVelocityWorld(t_end);
    odom.twist().twist().linear().x(v_base.x());
    odom.twist().twist().linear().y(v_base.y());
    odom.twist().twist().linear().z(v_base.z());
    odom.twist().twist().angular().x(w_base.x());
    odom.twist().twist().angular().y(w_base.y());
    odom.twist().twist().angular().z(w_base.z());
    odom_pub->Write(odom);

    tf.transforms().clear();
    tf.transforms().push_back(Transform(T_odom_base, kOdomFrame, kBaseFrame, end_stamp_ns));
    for (const auto& sensor : rig) {
      tf.transforms().push_back(Transform(sensor->mount.T_base_sensor, kBaseFrame,
                                          sensor->mount.frame_id, end_stamp_ns));
    }
    tf_pub->Write(tf);

    ++sweeps;
    ++window_sweeps;
    const auto now = std::chrono::steady_clock::now();
    const double window_s = std::chrono::duration<double>(now - report_wall).count();
    const double elapsed_s = std::chrono::duration<double>(now - start_wall).count();
    const bool done = (duration_s > 0.0 && elapsed_s >= duration_s) ||
                      (max_sweeps != 0 && sweeps >= max_sweeps);
    if (window_s >= 1.0 || done) {
      const auto& p = T_odom_base.translation();
      const double points_per_sweep =
          static_cast<double>(window_returns) / static_cast<double>(window_sweeps * rig.size());
      if (json) {
        fmt::print("{{\"tool\":\"voxtrav-lidar-sim\",\"sweeps\":{},\"rate_hz\":{:.2f},"
                   "\"returns_per_sweep\":{:.0f},\"sim_ms_max\":{:.2f},\"overruns\":{},"
                   "\"matched\":{},\"x\":{:.2f},\"y\":{:.2f},\"z\":{:.2f}}}\n",
                   sweeps, window_sweeps / window_s, points_per_sweep, window_sim_ms_max, overruns,
                   rig.front()->publisher->matched(), p.x(), p.y(), p.z());
      } else {
        fmt::print("lidar-sim: {} sweeps  {:.2f} Hz  {:.0f} returns/sweep  sim {:.1f} ms max  "
                   "overruns {}  subscribers {}  base ({:.2f}, {:.2f}, {:.2f})\n",
                   sweeps, window_sweeps / window_s, points_per_sweep, window_sim_ms_max, overruns,
                   rig.front()->publisher->matched(), p.x(), p.y(), p.z());
      }
      std::fflush(stdout);
      report_wall = now;
      window_sweeps = 0;
      window_returns = 0;
      window_sim_ms_max = 0.0;
    }
    if (done) break;
  }
  return 0;
}
