#include "voxtrav/runtime/pipeline/config.hpp"

#include <sched.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <set>
#include <thread>

#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/topic_names.hpp"
#include "voxtrav/runtime/input/joint_state_buffer.hpp"
#include "voxtrav/runtime/network/network.hpp"

namespace voxtrav::pipeline {

std::vector<std::string> PipelineConfig::EffectiveBaseAliases() const {
  std::vector<std::string> out;
  for (const std::string& a : base_aliases) {
    if (a != base_frame) out.push_back(a);
  }
  return out;
}

input::TransformBufferConfig PipelineConfig::TransformBufferPlan() const {
  input::TransformBufferConfig c;
  c.max_frames = tf.max_frames;
  c.max_dynamic_links = tf.max_dynamic_links;
  c.history_samples = tf.buffer_samples;
  c.max_gap_ns = static_cast<std::int64_t>(pose_max_gap_ms * 1e6);
  c.clock_jump_ns = static_cast<std::int64_t>(pose_clock_jump_s * 1e9);
  c.link_horizon_ns = static_cast<std::int64_t>(tf.link_horizon_s * 1e9);
  c.frames = {odom_frame, base_frame};
  for (const SensorConfig& s : sensors) c.frames.push_back(s.frame_id);
  for (const std::string& a : EffectiveBaseAliases()) c.aliases.emplace_back(a, base_frame);
  return c;
}

input::SweepConfig PipelineConfig::Sweep() const {
  input::SweepConfig c;
  c.odom_frame = odom_frame;
  c.base_frame = base_frame;
  c.base_aliases = base_aliases;
  c.tf_enabled = tf.enabled;
  c.sensors = sensors;
  c.time_field = time_field;
  c.merge_tolerance_ms = merge_tolerance_ms;
  c.sensor_timeout_ms = sensor_timeout_ms;
  c.pose_wait_ms = pose_wait_ms;
  c.min_range_m = min_range_m;
  c.robot = robot;
  return c;
}

PipelineConfig PipelineConfig::Defaults() {
  PipelineConfig c;
  // voxtrav-lidar-sim's mounts: front at (0.4, 0, 0.1) with sensor axes (x, y, z) = base
  // (z, -y, x); back at (-0.4, 0, 0.1) with sensor axes = base (z, y, -x).
  SensorConfig front;
  front.name = "front";
  front.topic = "/lidar/front/points";
  front.frame_id = "lidar_front";
  front.translation = Eigen::Vector3d(0.4, 0.0, 0.1);
  front.rotation = Eigen::Quaterniond(0.0, std::sqrt(0.5), 0.0, std::sqrt(0.5));  // w, x, y, z
  SensorConfig back;
  back.name = "back";
  back.topic = "/lidar/back/points";
  back.frame_id = "lidar_back";
  back.translation = Eigen::Vector3d(-0.4, 0.0, 0.1);
  back.rotation = Eigen::Quaterniond(std::sqrt(0.5), 0.0, -std::sqrt(0.5), 0.0);
  c.sensors = {front, back};
  return c;
}

namespace {

using input::CheckTopic;

Status CheckService(const std::string& what, const std::string& service) {
  std::string rq, rr;
  const Status s = dds::RosServiceToDds(service, &rq, &rr);
  if (!s.ok()) return s.WithContext(what);
  return Status::Ok();
}

using input::CheckPositive;

}  // namespace

Status ParseLogLevel(std::string_view name, int* level) noexcept {
  // spdlog::level::level_enum order; spdlog's own from_str maps unknown names to "off".
  static constexpr std::string_view kNames[] = {"trace", "debug", "info", "warn",
                                                "error", "critical", "off"};
  for (int i = 0; i < static_cast<int>(std::size(kNames)); ++i) {
    if (name == kNames[i]) {
      *level = i;
      return Status::Ok();
    }
  }
  return Status::Error(StatusCode::kInvalidArgument,
                       "'{}' is not trace, debug, info, warn, error, critical or off", name);
}

Status PipelineConfig::Validate() const {
  if (odom_frame.empty() || base_frame.empty() || odom_frame == base_frame) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "frames.odom and frames.base must be non-empty and differ ('{}', '{}')",
                         odom_frame, base_frame);
  }
  if (base_aliases.size() > 8) {
    return Status::Error(StatusCode::kInvalidArgument, "frames.base_aliases: at most 8 names, got {}",
                         base_aliases.size());
  }
  for (const std::string& a : base_aliases) {
    if (a.empty() || a.size() > input::TransformBuffer::kMaxFrameName || a == odom_frame) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "frames.base_aliases: '{}' must be 1..{} chars and not frames.odom", a,
                           input::TransformBuffer::kMaxFrameName);
    }
    for (const SensorConfig& sc : sensors) {
      if (sc.frame_id == a) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "frames.base_aliases: '{}' is also sensor '{}''s frame_id", a, sc.name);
      }
    }
  }
  if (pose_source == PoseSource::kOdometry) {
    VOXTRAV_RETURN_IF_ERROR(CheckTopic("pose.topic", pose_topic));
  } else if (!tf.enabled) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "pose.source tf needs tf.enabled (the pose comes from the TF tree)");
  }
  if (tf.enabled) {
    VOXTRAV_RETURN_IF_ERROR(CheckTopic("tf.topic", tf.topic));
    VOXTRAV_RETURN_IF_ERROR(CheckTopic("tf.static_topic", tf.static_topic));
    if (tf.topic == tf.static_topic) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "tf.topic and tf.static_topic must differ, both are '{}'", tf.topic);
    }
    if (tf.buffer_samples < 2 || tf.buffer_samples > 65536) {
      return Status::Error(StatusCode::kInvalidArgument, "tf.buffer_samples must be in 2..65536, got {}",
                           tf.buffer_samples);
    }
    VOXTRAV_RETURN_IF_ERROR(CheckPositive("tf.link_horizon_s", tf.link_horizon_s));
    if (tf.link_horizon_s > 3.6e6) {
      return Status::Error(StatusCode::kInvalidArgument, "tf.link_horizon_s must be <= 3.6e6, got {}",
                           tf.link_horizon_s);
    }
  }
  if (pose_buffer_samples < 2 || pose_buffer_samples > input::PoseBuffer::kMaxCapacity) {
    return Status::Error(StatusCode::kInvalidArgument, "pose.buffer_samples must be in 2..{}, got {}",
                         input::PoseBuffer::kMaxCapacity, pose_buffer_samples);
  }
  VOXTRAV_RETURN_IF_ERROR(CheckPositive("pose.wait_ms", pose_wait_ms));
  VOXTRAV_RETURN_IF_ERROR(CheckPositive("pose.max_gap_ms", pose_max_gap_ms));
  VOXTRAV_RETURN_IF_ERROR(CheckPositive("pose.clock_jump_s", pose_clock_jump_s));
  // Upper bounds keep the nanosecond conversions far inside int64.
  if (pose_max_gap_ms > 3.6e6 || pose_clock_jump_s > 3.6e6 || pose_wait_ms > 3.6e6) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "pose.wait_ms, pose.max_gap_ms (<= 3.6e6) and pose.clock_jump_s "
                         "(<= 3.6e6) are out of range");
  }
  VOXTRAV_RETURN_IF_ERROR(Sweep().Validate());
  std::size_t total_points = 0;
  for (const SensorConfig& sc : sensors) total_points += sc.max_points;
  if (total_points > map.max_rays_per_scan) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "the sensors' max_points sum to {}, more than map.max_rays_per_scan {}",
                         total_points, map.max_rays_per_scan);
  }
  VOXTRAV_RETURN_IF_ERROR(map::OccupancyMap::Validate(map).WithContext("map"));
  if (max_input_voxels < 1) {
    return Status::Error(StatusCode::kInvalidArgument, "model.max_input_voxels must be >= 1");
  }
  if (inference_threads < 0 || inference_threads > network::NetworkConfig::kMaxThreads) {
    return Status::Error(StatusCode::kInvalidArgument, "inference.threads must be in 0..{} (0: automatic), got {}",
                         network::NetworkConfig::kMaxThreads, inference_threads);
  }
  if (!(std::isfinite(islands.traversable_risk) && islands.traversable_risk > 0.0 &&
        islands.traversable_risk <= 1.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "postprocess.islands.traversable_risk must be in (0, 1], got {}",
                         islands.traversable_risk);
  }
  VOXTRAV_RETURN_IF_ERROR(CheckPositive("postprocess.islands.seed_radius_m", islands.seed_radius_m));
  VOXTRAV_RETURN_IF_ERROR(CheckPositive("postprocess.islands.seed_below_m", islands.seed_below_m));
  VOXTRAV_RETURN_IF_ERROR(CheckPositive("postprocess.fusion.time_constant_s", fusion.time_constant_s));
  VOXTRAV_RETURN_IF_ERROR(CheckPositive("postprocess.fusion.max_age_s", fusion.max_age_s));
  if (fusion.max_age_s > 3.6e6 || fusion.time_constant_s > 3.6e6) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "postprocess.fusion.max_age_s and time_constant_s must be <= 3.6e6 s");
  }
  if (!(std::isfinite(fusion.max_weight) && fusion.max_weight >= 1.0 && fusion.max_weight <= 1e6)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "postprocess.fusion.max_weight must be in [1, 1e6], got {}",
                         fusion.max_weight);
  }
  if (fusion.capacity < 1024 || fusion.capacity > (std::size_t{1} << 24) ||
      (fusion.capacity & (fusion.capacity - 1)) != 0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "postprocess.fusion.capacity must be a power of two in 1024..2^24, got {}",
                         fusion.capacity);
  }
  VOXTRAV_RETURN_IF_ERROR(CheckTopic("outputs.risk_topic", risk_topic));
  if (!native_risk_topic.empty()) {
    VOXTRAV_RETURN_IF_ERROR(CheckTopic("outputs.native_risk_topic", native_risk_topic));
  }
  VOXTRAV_RETURN_IF_ERROR(CheckTopic("outputs.diagnostics_topic", diagnostics_topic));
  VOXTRAV_RETURN_IF_ERROR(CheckPositive("outputs.diagnostics_period_s", diagnostics_period_s));
  if (services.enabled) {
    VOXTRAV_RETURN_IF_ERROR(CheckService("services.reset", services.reset));
    VOXTRAV_RETURN_IF_ERROR(CheckService("services.save_map", services.save_map));
    if (services.reset == services.save_map) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "services.reset and services.save_map must differ, both are '{}'",
                           services.reset);
    }
    if (services.save_directory.empty()) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "services.save_directory must name a directory");
    }
  }
  int level = 0;
  VOXTRAV_RETURN_IF_ERROR(ParseLogLevel(log_level, &level).WithContext("log.level"));
  for (const std::size_t ring : {cloud_ring, pose_ring, scan_ring, window_ring}) {
    if (ring < 1 || ring > 1024) {
      return Status::Error(StatusCode::kInvalidArgument, "rings.* must be in 1..1024, got {}", ring);
    }
  }
  if (tf.enabled) {
    VOXTRAV_RETURN_IF_ERROR(TransformBufferPlan().Validate().WithContext("tf"));
  }
  dds::Transport transport;
  VOXTRAV_RETURN_IF_ERROR(dds::ParseTransport(dds_transport, &transport).WithContext("dds.transport"));
  return Status::Ok();
}

int AutoInferenceThreads(int cpus) noexcept {
  if (cpus <= 4) return 1;
  return std::min(4, cpus / 2);
}

int AvailableCpus() noexcept {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

}  // namespace voxtrav::pipeline
