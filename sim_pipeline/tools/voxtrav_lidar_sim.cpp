// voxtrav-lidar-sim: a simulated robot with two RS-BPearl-like LiDAR domes walking the demo loop
// (default) or a loop through a generated training terrain (--terrain SEED), published over DDS as
// a real robot's drivers would.
//
// Published (ROS 2 names; QoS: sensor data, best effort keep-last 5):
//   /lidar/front/points, /lidar/back/points  sensor_msgs/PointCloud2, RoboSense XYZIRT layout,
//                                            frame lidar_front / lidar_back, organized 32 x 900,
//                                            header stamp = sweep start, per-point `timestamp`
//                                            (float64 absolute seconds) = firing time
//   /odom                                    nav_msgs/Odometry odom -> base, twist in base
//   /tf                                      tf2_msgs/TFMessage: odom -> base, base -> lidar_front,
//                                            base -> lidar_back
// The scene's world frame is `odom`.
//
// Timing theory (voxtrav/sim/lidar/publish.hpp): sweep k covers trajectory time
// [k / rate, (k + 1) / rate) and is stamped with start_stamp + k / rate (system clock, as ROS 2
// drivers stamp, unless --start-stamp fixes start_stamp: then every run publishes the same bytes).
// Like a real driver, a sweep is published only once it is complete, at wall time
// start + (k + 1) / rate; odometry and /tf are published at the same moment, stamped with that end
// time, so a subscriber holds poses bracketing every sweep it has received. If simulating a cycle
// takes longer than 1 / rate, the cycle is counted as an overrun and the next one starts at once
// (the stamps stay on the sweep grid).
//
// Recording (--record OUT.mcap): every message published is also written, as the same CDR bytes,
// to an MCAP bag (voxtrav::bag::McapWriter: profile ros2, ros2msg schemas, zstd chunks unless
// --record-compression says otherwise), log time = publish time = the message's header stamp
// (clouds: the sweep start; odometry and /tf: its end), with rosbag2's offered_qos_profiles for
// the sensor-data QoS. With --start-stamp two runs record the same bytes. The bag is closed, its
// summary written, when the tool exits, also on Ctrl-C; serializing and compressing take a few ms
// per sweep on the publishing thread, after the sweep's messages were written.
//
// Scenes:
//   default          the built-in demo scene (voxtrav/sim/lidar/demo_scene.hpp) and its loop, 1 m/s
//   --terrain SEED   labels::GenerateTerrain's patch for SEED (--terrain-size, --terrain-mode),
//                    walked on a loop with a cleared corridor at 0.5 m/s, the base 0.5 m above
//                    the smoothed ground (voxtrav/sim/lidar/terrain_walk.hpp)
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "voxtrav/bag/dds_record.hpp"
#include "voxtrav/bag/mcap_writer.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/sim/lidar/demo_scene.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/lidar/publish.hpp"
#include "voxtrav/sim/lidar/terrain_walk.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"
#include "voxtrav/sim/scene.hpp"

namespace {

using voxtrav::Status;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

// rosbag2's offered_qos_profiles for the sensor-data QoS the simulator publishes with (keep last 5,
// best effort, volatile, automatic liveliness, infinite deadline / lifespan / lease).
constexpr const char* kSensorQosYaml =
    "- history: 1\n  depth: 5\n  reliability: 2\n  durability: 2\n"
    "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  liveliness: 1\n"
    "  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  avoid_ros_namespace_conventions: false\n";

// --record: the publisher's messages into an MCAP bag. Owns the writer; one thread.
class Recorder {
 public:
  Status Open(const std::string& path, voxtrav::bag::McapCompression compression,
              const voxtrav::sim::SweepPublisher& publisher, const std::string& odom_topic,
              const std::string& tf_topic) {
    voxtrav::bag::McapWriterOptions options;
    options.compression = compression;
    VOXTRAV_RETURN_IF_ERROR(voxtrav::bag::McapWriter::Create(path, options, &writer_));
    for (std::size_t i = 0; i < publisher.sensor_count(); ++i) {
      clouds_.push_back(std::make_unique<CloudChannel>());
      VOXTRAV_RETURN_IF_ERROR(
          clouds_.back()->Create(*writer_, publisher.cloud_topic(i), kSensorQosYaml));
    }
    VOXTRAV_RETURN_IF_ERROR(odom_.Create(*writer_, odom_topic, kSensorQosYaml));
    if (publisher.tf() != nullptr) {
      VOXTRAV_RETURN_IF_ERROR(tf_.Create(*writer_, tf_topic, kSensorQosYaml));
    }
    return Status::Ok();
  }

  // The messages of the cycle just published, each at its own header stamp (a cloud's is the
  // sweep start as packed, within a microsecond of SweepCycle::stamp_ns).
  Status Write(const voxtrav::sim::SweepPublisher& publisher) {
    using voxtrav::sim::StampNs;
    for (std::size_t i = 0; i < clouds_.size(); ++i) {
      const auto& cloud = publisher.cloud(i);
      VOXTRAV_RETURN_IF_ERROR(clouds_[i]->Write(*writer_, cloud, StampNs(cloud.header().stamp())));
    }
    const auto& odom = publisher.odometry();
    VOXTRAV_RETURN_IF_ERROR(odom_.Write(*writer_, odom, StampNs(odom.header().stamp())));
    if (const tf2_msgs::msg::TFMessage* tf = publisher.tf(); tf != nullptr) {
      VOXTRAV_RETURN_IF_ERROR(
          tf_.Write(*writer_, *tf, StampNs(tf->transforms().at(0).header().stamp())));
    }
    return Status::Ok();
  }

  Status Close() { return writer_->Close(); }
  std::uint64_t messages() const { return writer_->message_count(); }

 private:
  using CloudChannel = voxtrav::bag::Ros2Channel<sensor_msgs::msg::PointCloud2PubSubType>;
  std::unique_ptr<voxtrav::bag::McapWriter> writer_;
  std::vector<std::unique_ptr<CloudChannel>> clouds_;
  voxtrav::bag::Ros2Channel<nav_msgs::msg::OdometryPubSubType> odom_;
  voxtrav::bag::Ros2Channel<tf2_msgs::msg::TFMessagePubSubType> tf_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "voxtrav-lidar-sim: two simulated RS-BPearl-like LiDARs and odometry of a robot walking the "
      "built-in demo scene or a generated terrain, published over DDS with ROS 2 names and types"};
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
  std::int64_t start_stamp_ns = 0;
  double real_time_factor = 1.0;
  std::uint64_t terrain_seed = 0;
  voxtrav::sim::TerrainWalkConfig walk_config;
  double terrain_size_m = walk_config.terrain.size_x;
  std::string terrain_mode = "smooth";
  app.add_option("--duration", duration_s, "seconds to run (0: until Ctrl-C)");
  app.add_option("--count", max_sweeps,
                 "exit after this many sweeps per sensor, one second after the last (0: no limit)");
  app.add_option("--rate", rate_hz, "sweeps per second per sensor")->capture_default_str();
  app.add_option("--speed", speed_mps,
                 "robot speed along the loop, m/s (default 1 on the demo scene, 0.5 on a terrain)");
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
  app.add_option("--start-stamp", start_stamp_ns,
                 "header stamp of the first sweep, ns since the epoch (default: the system clock); "
                 "a fixed stamp makes runs reproducible byte for byte")
      ->check(CLI::PositiveNumber);
  app.add_option("--real-time-factor", real_time_factor,
                 "simulated seconds per wall second, (0, 100]; 0.1 publishes 10 times slower "
                 "than real time, stamps unchanged")
      ->capture_default_str();
  app.add_flag("--json", json, "one JSON object per second instead of text");
  std::string record_path;
  std::string record_compression = "zstd";
  CLI::Option* record_opt = app.add_option(
      "--record", record_path,
      "also write every published message to this MCAP bag (ros2msg schemas, CDR, log time = "
      "header stamp)");
  app.add_option("--record-compression", record_compression, "--record: zstd | lz4 | none")
      ->capture_default_str()
      ->check(CLI::IsMember({"zstd", "lz4", "none"}))
      ->needs(record_opt);
  CLI::Option* terrain_opt =
      app.add_option("--terrain", terrain_seed,
                     "walk a generated training terrain (voxtrav-sim terrain's generator) with "
                     "this seed instead of the demo scene");
  app.add_option("--terrain-size", terrain_size_m, "--terrain: square patch edge, metres")
      ->capture_default_str()
      ->check(CLI::Range(12.0, 200.0))
      ->needs(terrain_opt);
  app.add_option("--terrain-mode", terrain_mode, "--terrain: ground smooth | stepped")
      ->capture_default_str()
      ->check(CLI::IsMember({"smooth", "stepped"}))
      ->needs(terrain_opt);
  CLI11_PARSE(app, argc, argv);
  const bool on_terrain = terrain_opt->count() > 0;
  if (on_terrain && app.count("--speed") == 0) speed_mps = walk_config.trajectory.speed_mps;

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

  // Load: scene and path (world frame = odom).
  voxtrav::sim::Scene demo_scene;
  voxtrav::sim::Trajectory demo_trajectory;
  voxtrav::sim::TerrainWalk walk;
  std::string scene_name = "demo scene";
  if (on_terrain) {
    walk_config.terrain.size_x = walk_config.terrain.size_y = terrain_size_m;
    walk_config.terrain.ground_mode = terrain_mode == "stepped"
                                          ? voxtrav::sim::labels::GroundMode::kStepped
                                          : voxtrav::sim::labels::GroundMode::kSmooth;
    walk_config.trajectory.speed_mps = speed_mps;
    if (const Status s = voxtrav::sim::MakeTerrainWalk(walk_config, terrain_seed, &walk); !s.ok()) {
      spdlog::error("terrain {}: {}", terrain_seed, s.message());
      return 1;
    }
    scene_name = fmt::format("terrain seed {} ({:.0f} m, {}, {} objects, {} cleared from the path)",
                             terrain_seed, terrain_size_m, terrain_mode, walk.terrain.objects.size(),
                             walk.objects_removed);
  } else {
    if (const Status s = voxtrav::sim::MakeDemoScene(&demo_scene); !s.ok()) {
      spdlog::error("demo scene: {}", s.message());
      return 1;
    }
    voxtrav::sim::TrajectoryConfig trajectory_config;
    trajectory_config.speed_mps = speed_mps;
    if (const Status s = voxtrav::sim::Trajectory::Create(
            voxtrav::sim::DemoPath(), *demo_scene.ground(), trajectory_config, &demo_trajectory);
        !s.ok()) {
      spdlog::error("demo path: {}", s.message());
      return 1;
    }
  }
  const voxtrav::sim::Scene& scene = on_terrain ? walk.scene : demo_scene;
  const voxtrav::sim::Trajectory& trajectory = on_terrain ? walk.trajectory : demo_trajectory;

  std::vector<voxtrav::sim::SimulatedLidar> lidars;
  if (sensors.find("front") != std::string::npos) {
    lidars.push_back({voxtrav::sim::FrontLidarMount(), front_topic});
  }
  if (sensors.find("back") != std::string::npos) {
    lidars.push_back({voxtrav::sim::BackLidarMount(), back_topic});
  }
  if (lidars.empty()) {
    spdlog::error("--sensors must name front and/or back, not '{}'", sensors);
    return 2;
  }
  voxtrav::sim::SweepPublisherConfig publish_config;
  publish_config.rate_hz = rate_hz;
  publish_config.seed = seed;
  publish_config.start_stamp_ns = start_stamp_ns;
  publish_config.real_time_factor = real_time_factor;
  publish_config.threads = threads;
  publish_config.odom_topic = odom_topic;
  publish_config.tf_topic = tf_topic;

  // Declared before the publisher: it holds writers of this participant, so it must be destroyed
  // first (locals are destroyed in reverse order).
  std::unique_ptr<voxtrav::dds::Participant> participant;
  if (const Status s = voxtrav::dds::Participant::Create(options, &participant); !s.ok()) {
    spdlog::error("{}", s.message());
    return 1;
  }
  std::unique_ptr<voxtrav::sim::SweepPublisher> publisher;
  if (const Status s = voxtrav::sim::SweepPublisher::Create(*participant, scene, trajectory,
                                                            std::move(lidars), publish_config,
                                                            &publisher);
      !s.ok()) {
    spdlog::error("{}", s.message());
    return s.code() == voxtrav::StatusCode::kInvalidArgument ? 2 : 1;
  }
  std::unique_ptr<Recorder> recorder;
  if (!record_path.empty()) {
    voxtrav::bag::McapCompression compression = voxtrav::bag::McapCompression::kZstd;
    (void)voxtrav::bag::ParseMcapCompression(record_compression, &compression);  // checked above
    recorder = std::make_unique<Recorder>();
    if (const Status s = recorder->Open(record_path, compression, *publisher, odom_topic, tf_topic);
        !s.ok()) {
      spdlog::error("--record: {}", s.message());
      return 1;
    }
  }
  if (wait_s > 0.0) {
    for (const std::string& topic : publisher->WaitForCloudReaders(
             1, std::chrono::milliseconds(static_cast<std::int64_t>(wait_s * 1000.0)))) {
      spdlog::warn("no subscriber on {} after {:.1f} s; publishing anyway", topic, wait_s);
    }
  }
  spdlog::info("voxtrav-lidar-sim: {}; {} sensor(s) x {} rays at {:.1f} Hz, speed {:.2f} m/s, "
               "loop {:.1f} m, {} ray-casting thread(s)",
               scene_name, publisher->sensor_count(), publisher->mount(0).pattern.rays_per_sweep(),
               rate_hz, speed_mps, trajectory.loop_length(), threads);

  const auto start_wall = std::chrono::steady_clock::now();
  auto report_wall = start_wall;
  std::uint64_t sweeps = 0;
  std::uint64_t overruns = 0;
  std::uint64_t window_sweeps = 0;
  std::uint64_t window_returns = 0;
  double window_sim_ms_max = 0.0;
  while (!g_stop.load()) {
    if (max_sweeps != 0 && sweeps >= max_sweeps) break;
    voxtrav::sim::SweepCycle cycle;
    if (const Status s = publisher->PublishNext(g_stop, &cycle); !s.ok()) {
      spdlog::error("{}", s.message());
      return 1;
    }
    if (cycle.stopped) break;
    if (recorder != nullptr) {
      if (const Status s = recorder->Write(*publisher); !s.ok()) {
        spdlog::error("--record: {}", s.message());
        return 1;
      }
    }
    overruns += cycle.overrun ? 1 : 0;
    window_returns += cycle.returns;
    window_sim_ms_max = std::max(window_sim_ms_max, cycle.sim_ms);

    ++sweeps;
    ++window_sweeps;
    const auto now = std::chrono::steady_clock::now();
    const double window_s = std::chrono::duration<double>(now - report_wall).count();
    const double elapsed_s = std::chrono::duration<double>(now - start_wall).count();
    const bool done = (duration_s > 0.0 && elapsed_s >= duration_s) ||
                      (max_sweeps != 0 && sweeps >= max_sweeps);
    if (window_s >= 1.0 || done) {
      const auto& p = cycle.T_odom_base.translation();
      const double points_per_sweep =
          static_cast<double>(window_returns) /
          static_cast<double>(window_sweeps * publisher->sensor_count());
      if (json) {
        fmt::print("{{\"tool\":\"voxtrav-lidar-sim\",\"sweeps\":{},\"rate_hz\":{:.2f},"
                   "\"returns_per_sweep\":{:.0f},\"sim_ms_max\":{:.2f},\"overruns\":{},"
                   "\"matched\":{},\"x\":{:.2f},\"y\":{:.2f},\"z\":{:.2f}}}\n",
                   sweeps, window_sweeps / window_s, points_per_sweep, window_sim_ms_max, overruns,
                   publisher->cloud_matched(0), p.x(), p.y(), p.z());
      } else {
        fmt::print("lidar-sim: {} sweeps  {:.2f} Hz  {:.0f} returns/sweep  sim {:.1f} ms max  "
                   "overruns {}  subscribers {}  base ({:.2f}, {:.2f}, {:.2f})\n",
                   sweeps, window_sweeps / window_s, points_per_sweep, window_sim_ms_max, overruns,
                   publisher->cloud_matched(0), p.x(), p.y(), p.z());
      }
      std::fflush(stdout);
      report_wall = now;
      window_sweeps = 0;
      window_returns = 0;
      window_sim_ms_max = 0.0;
    }
    if (done) break;
  }
  if (max_sweeps != 0 && sweeps >= max_sweeps) {
    // The last sweep was just written: stay on the bus for a second (interruptible) so its samples
    // reach slow readers before the writers go away.
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    while (!g_stop.load() && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  if (recorder != nullptr) {
    if (const Status s = recorder->Close(); !s.ok()) {
      spdlog::error("--record: {}", s.message());
      return 1;
    }
    spdlog::info("voxtrav-lidar-sim: recorded {} messages to {}", recorder->messages(), record_path);
  }
  return 0;
}
