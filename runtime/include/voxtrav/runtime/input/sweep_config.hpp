// The sweep assembler's settings (scan_assembly.hpp): the LiDARs, the frames, the assembly's
// tolerances and the robot description used for extrinsics and the self filter. The daemon fills
// them from its configuration (pipeline::PipelineConfig::Sweep); the YAML keys are in
// docs/daemon.md.
//
// Frames (REP-105 roles): T_base_sensor maps sensor-frame points into the base frame
// (translation = sensor origin in the base frame, metres); poses are T_odom_base.
// Allocation: plain values; copying allocates (strings, vectors). Set-up only.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/cloud_decoder.hpp"

namespace voxtrav::input {

// Most LiDARs merged into one sweep.
inline constexpr std::size_t kMaxSensors = 8;

struct SensorConfig {
  std::string name;      // short name for logs and diagnostics, e.g. "front"
  std::string topic;     // ROS 2 topic of its sensor_msgs/PointCloud2
  std::string frame_id;  // expected header.frame_id; clouds in another frame are rejected
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();              // T_base_sensor, metres
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();      // T_base_sensor, base <- sensor
  std::size_t max_points = 28800;  // largest cloud accepted (width * height)
  // true: translation/rotation above came from the config; false: they are to be resolved from
  // the robot URDF (robot.urdf), where frame_id names a link rigidly attached to frames.base, or,
  // when it has no such link (or there is no URDF), from /tf_static (tf.enabled).
  bool extrinsic_from_config = true;

  Eigen::Isometry3d T_base_sensor() const noexcept;
};

// The robot description (urdfdom): sensor extrinsics and the self filter.
struct RobotConfig {
  std::string urdf_path;              // empty: no URDF (extrinsics from the config, no self filter)
  // Drop points inside the collision bodies (box, cylinder, sphere) of the links rigidly attached
  // to frames.base, and of the links on moving joints posed with the joint states at each point's
  // time (joint_states_topic), each grown by self_filter_padding_m. Needs urdf_path.
  bool self_filter = true;
  double self_filter_padding_m = 0.03;  // metres
  // sensor_msgs/JointState (best effort reader; matches reliable writers). Subscribed only when the
  // URDF has collision bodies on moving joints; empty: moving links are not filtered.
  std::string joint_states_topic = "/joint_states";
  std::size_t joint_buffer_samples = 256;  // history per joint (oldest evicted); 2..65536
  // Points whose time falls between two joint samples further apart than this are not tested
  // against the moving bodies (counted); a sweep waits (at most pose.wait_ms) for joint states
  // reaching its newest point only while the newest joint sample is at most this old.
  double joint_max_gap_ms = 100.0;
  // Moving-body poses are computed once per bucket of point time (moving_self_filter.hpp).
  double joint_bucket_ms = 1.0;
};

struct SweepConfig {
  std::string odom_frame = "odom";
  std::string base_frame = "base";
  std::vector<std::string> base_aliases = {"base", "base_link"};  // as PipelineConfig's
  bool tf_enabled = true;  // extrinsics may come from /tf_static; clouds in other frames via TF
  std::vector<SensorConfig> sensors;  // in merge order
  TimeFieldMode time_field = TimeFieldMode::kAuto;
  double merge_tolerance_ms = 50.0;  // clouds whose header stamps differ by less: one sweep
  double sensor_timeout_ms = 150.0;  // emit an incomplete sweep after waiting this long for a sensor
  double pose_wait_ms = 150.0;       // wait for poses (and transforms, joints) reaching a sweep
  double min_range_m = 0.2;          // points closer to their sensor are dropped (self hits)
  RobotConfig robot;

  // kInvalidArgument naming the first bad setting: 1..kMaxSensors sensors with unique non-empty
  // names, valid topics and frame ids, finite unit extrinsics, max_points in range; positive
  // tolerances; somewhere to take each T_base_sensor from; the robot's filter settings.
  Status Validate() const;
};

// Checks shared with the daemon's configuration: v finite and > 0; a ROS 2 topic name that maps
// to a DDS topic (dds/topic_names.hpp). The error names `key` / `what`.
Status CheckPositive(const char* key, double v);
Status CheckTopic(const std::string& what, const std::string& topic);

}  // namespace voxtrav::input
