// PipelineConfig: every setting of the voxtrav daemon (runtime/config/voxtrav.yaml is the shipped
// copy of these defaults; config_yaml.hpp parses that file into this struct).
//
// Frames (REP-105 roles): poses are T_odom_base (the odometry frame named frames.odom, the robot
// base named frames.base, also known by frames.base_aliases); REP-105's map frame needs no name:
// a cloud in it is placed through the TF tree (map -> odom) like a cloud in any other frame. Each
// sensor's extrinsic is T_base_sensor (maps sensor-frame points into the base frame; translation
// = sensor origin in the base frame, metres). The defaults are the mounts of voxtrav-lidar-sim
// (sim_pipeline/src/lidar/lidar.cpp FrontLidarMount / BackLidarMount).
//
// Allocation: a plain value; copying allocates (strings, the sensor vector). Set-up only.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/cloud_decoder.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/input/sweep_config.hpp"
#include "voxtrav/runtime/input/transform_buffer.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/runtime/postprocess/fusion.hpp"
#include "voxtrav/runtime/postprocess/islands.hpp"

namespace voxtrav::pipeline {

// The sweep assembler's types (input/sweep_config.hpp), named here as the daemon's settings.
using input::kMaxSensors;
using input::RobotConfig;
using input::SensorConfig;

// kOdometry: nav_msgs/Odometry on pose.topic. kTf: T_odom_base composed from the TF tree (tf.*):
// the chain frames.odom -> ... -> frames.base, sampled at each /tf stamp of a link on it.
enum class PoseSource : std::uint8_t { kOdometry = 0, kTf };

// The TF readers and the bounded transform buffer (input/transform_buffer.hpp).
struct TfConfig {
  bool enabled = true;
  std::string topic = "/tf";                // best effort, volatile (sensor-data QoS)
  // Reliable, transient local, keep last 100 (tf2's static listener): late joiners get it.
  std::string static_topic = "/tf_static";
  std::size_t max_frames = 64;              // frames in the tree; more are dropped and counted
  std::size_t max_dynamic_links = 16;       // /tf links with a history; more are dropped, counted
  std::size_t buffer_samples = 1024;        // history per /tf link (oldest evicted)
  // max_dynamic_links x buffer_samples is bounded by TransformBuffer::kMaxHistorySamples.
  // A /tf link whose newest sample is this far behind the newest /tf sample (its publisher
  // stopped) gives its history to a new link when they are all taken; seconds.
  double link_horizon_s = 10.0;
};

// ROS 2 services of the daemon (std_srvs/Trigger, dds/service.hpp; pipeline/service_host.hpp).
struct ServiceConfig {
  bool enabled = true;
  std::string reset = "/voxtrav/reset";        // clears the map and the fused risk
  std::string save_map = "/voxtrav/save_map";  // writes the map (.bt) and the last risk map (.ply)
  std::string save_directory = "/var/lib/voxtrav/maps";  // created when missing
};

struct PipelineConfig {
  // frames
  std::string odom_frame = "odom";
  std::string base_frame = "base";
  // Other names of the base frame: a TF frame, a cloud's frame_id or a URDF link with one of these
  // names is the base itself (a URDF's "base" is a ROS robot's "base_link"). An entry equal to
  // base_frame is skipped, so the default works with either name as frames.base.
  std::vector<std::string> base_aliases = {"base", "base_link"};
  // The aliases in effect: base_aliases without base_frame.
  std::vector<std::string> EffectiveBaseAliases() const;

  // TF (/tf, /tf_static)
  TfConfig tf;
  // The transform buffer's plan: tf sizes, the pose gap / clock-jump limits for /tf links, the
  // odom, base and sensor frames interned, the base aliases.
  input::TransformBufferConfig TransformBufferPlan() const;
  // The sweep assembler's settings: frames, tf.enabled, sensors, time field, assembly, pose wait,
  // robot (allocates: a copy).
  input::SweepConfig Sweep() const;

  // pose input
  PoseSource pose_source = PoseSource::kOdometry;
  std::string pose_topic = "/odom";       // nav_msgs/Odometry (kOdometry; unused for kTf)
  std::size_t pose_buffer_samples = 1024;  // history of T_odom_base
  // A sweep waits at most this long (wall clock, after its last cloud arrived) for a pose at or
  // after its newest point; points still without a pose are then dropped and counted.
  double pose_wait_ms = 150.0;
  // Points whose time falls between two poses further apart than this are dropped (a pose dropout:
  // no interpolation across it). Odometry at 50-400 Hz has gaps of 2.5-20 ms.
  double pose_max_gap_ms = 250.0;
  // A pose older than the newest by more than this is a clock jump (restarted source, replayed
  // log): the pose history and the fused risk are cleared and the stream starts over.
  double pose_clock_jump_s = 1.0;

  // sensors, in merge order
  std::vector<SensorConfig> sensors;
  input::TimeFieldMode time_field = input::TimeFieldMode::kAuto;

  // scan assembly
  double merge_tolerance_ms = 50.0;   // clouds whose header stamps differ by less: one sweep
  double sensor_timeout_ms = 150.0;   // emit an incomplete sweep after waiting this long for a sensor
  double min_range_m = 0.2;           // points closer to their sensor are dropped (self hits)

  // map (window fixed at 80 x 80 x 40 cells of map.resolution_m, see map/window.hpp)
  map::MapConfig map;

  // model and network
  std::string model_path;             // required (config or --model)
  std::int32_t max_input_voxels = 40000;
  bool keep_encoder_sets = false;     // random-weight models only (benchmarks, tests)
  // inference: threads of the network's layers, the inference thread included (NetworkConfig::
  // threads; the output is the same for any count). 0 = automatic: AutoInferenceThreads of the
  // CPUs this process may run on (its affinity mask, so systemd's CPUAffinity= counts).
  int inference_threads = 0;

  // robot description (URDF)
  RobotConfig robot;

  // post-processing of the network output: temporal fusion first, then island removal (so the
  // published traversable set is always connected to the robot)
  postprocess::FusionConfig fusion;
  postprocess::IslandConfig islands;

  // outputs
  std::string risk_topic = "/voxtrav/risk";
  // voxtrav_msgs/msg/RiskMap (bounded, data-sharing eligible); empty: not published
  std::string native_risk_topic = "/voxtrav/risk_map";
  std::string diagnostics_topic = "/diagnostics";
  double diagnostics_period_s = 1.0;

  // services (reset, save_map)
  ServiceConfig services;

  // spdlog level: trace | debug | info | warn | error | critical | off. The daemon's --log-level
  // and SPDLOG_LEVEL take precedence (runtime/tools/voxtrav.cpp).
  std::string log_level = "info";

  // stage rings (pending items before the oldest is dropped)
  std::size_t cloud_ring = 4;
  std::size_t pose_ring = 16;
  std::size_t scan_ring = 2;
  std::size_t window_ring = 1;

  // DDS
  int dds_domain = -1;              // < 0: ROS_DOMAIN_ID or 0
  std::string dds_transport = "profile";  // profile | shm | udp
  std::string dds_profile_file;     // empty: the shipped profile resolution (participant.hpp)

  // The defaults above plus the two voxtrav-lidar-sim sensors.
  static PipelineConfig Defaults();

  // kInvalidArgument naming the first bad setting (frames, pose and TF, the sweep's settings via
  // SweepConfig::Validate, ranges, map config via OccupancyMap::Validate, transport). Does not
  // check the model file.
  Status Validate() const;
};

// A log level name (log.level, --log-level): trace, debug, info, warn, error, critical, off ->
// *level = spdlog::level::level_enum's value (0 .. 6). kInvalidArgument naming the accepted names
// otherwise. Never allocates.
Status ParseLogLevel(std::string_view name, int* level) noexcept;

// inference.threads 0: one thread on machines of up to 4 CPUs (there the stages, the map's
// threads and the DDS intake already share the cores: on the 2-vCPU development machine a second
// inference thread made the end-to-end p99 worse, bench/RESULTS.md), else half the CPUs, at most
// 4 (Xavier AGX 8 -> 4, Xavier NX 6 -> 3, Orin AGX 12 -> 4). `cpus` < 1 counts as 1.
int AutoInferenceThreads(int cpus) noexcept;
// The CPUs this process may run on (sched_getaffinity; hardware_concurrency if that fails).
int AvailableCpus() noexcept;

}  // namespace voxtrav::pipeline
