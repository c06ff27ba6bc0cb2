#include "voxtrav/runtime/input/sweep_config.hpp"

#include <cmath>
#include <set>

#include "voxtrav/dds/topic_names.hpp"
#include "voxtrav/runtime/input/joint_state_buffer.hpp"
#include "voxtrav/runtime/input/point_buffer.hpp"

namespace voxtrav::input {

Eigen::Isometry3d SensorConfig::T_base_sensor() const noexcept {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation.normalized().toRotationMatrix();
  T.translation() = translation;
  return T;
}

Status CheckPositive(const char* key, double v) {
  if (!(std::isfinite(v) && v > 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument, "{} must be > 0, got {}", key, v);
  }
  return Status::Ok();
}

Status CheckTopic(const std::string& what, const std::string& topic) {
  std::string dds;
  const Status s = dds::RosTopicToDds(topic, &dds);
  if (!s.ok()) return s.WithContext(what);
  return Status::Ok();
}

Status SweepConfig::Validate() const {
  if (odom_frame.empty() || base_frame.empty() || odom_frame == base_frame) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "frames.odom and frames.base must be non-empty and differ ('{}', '{}')",
                         odom_frame, base_frame);
  }
  VOXTRAV_RETURN_IF_ERROR(CheckPositive("pose.wait_ms", pose_wait_ms));
  if (sensors.empty() || sensors.size() > kMaxSensors) {
    return Status::Error(StatusCode::kInvalidArgument, "sensors: need 1..{} sensors, got {}",
                         kMaxSensors, sensors.size());
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const SensorConfig& s = sensors[i];
    if (s.name.empty() || !names.insert(s.name).second) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "sensors[{}].name must be non-empty and unique, got '{}'", i, s.name);
    }
    VOXTRAV_RETURN_IF_ERROR(CheckTopic("sensors[" + std::to_string(i) + "].topic", s.topic));
    if (s.frame_id.empty() || s.frame_id.size() > PointBuffer::kMaxFrameId) {
      return Status::Error(StatusCode::kInvalidArgument, "sensors[{}].frame_id must be 1..{} chars",
                           i, PointBuffer::kMaxFrameId);
    }
    if (!s.translation.allFinite() || !s.rotation.coeffs().allFinite() ||
        std::fabs(s.rotation.norm() - 1.0) > 1e-3) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "sensors[{}] ('{}'): translation must be finite and rotation_xyzw a unit "
                           "quaternion (norm {})",
                           i, s.name, s.rotation.norm());
    }
    if (s.max_points < 1 || s.max_points > PointBuffer::kMaxCapacity) {
      return Status::Error(StatusCode::kInvalidArgument, "sensors[{}].max_points must be in 1..{}",
                           i, PointBuffer::kMaxCapacity);
    }
  }
  VOXTRAV_RETURN_IF_ERROR(CheckPositive("assembly.merge_tolerance_ms", merge_tolerance_ms));
  VOXTRAV_RETURN_IF_ERROR(CheckPositive("assembly.sensor_timeout_ms", sensor_timeout_ms));
  if (!(std::isfinite(min_range_m) && min_range_m >= 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument, "assembly.min_range_m must be >= 0, got {}",
                         min_range_m);
  }
  if (robot.urdf_path.empty() && !tf_enabled) {
    for (std::size_t i = 0; i < sensors.size(); ++i) {
      if (!sensors[i].extrinsic_from_config) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "sensors[{}] ('{}'): no translation/rotation_xyzw, no robot.urdf and "
                             "tf.enabled false: nowhere to take T_base_sensor from",
                             i, sensors[i].name);
      }
    }
  }
  if (!(std::isfinite(robot.self_filter_padding_m) && robot.self_filter_padding_m >= 0.0 &&
        robot.self_filter_padding_m <= 1.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "robot.self_filter_padding_m must be in [0, 1], got {}",
                         robot.self_filter_padding_m);
  }
  if (robot.joint_buffer_samples < 2 || robot.joint_buffer_samples > JointStateBuffer::kMaxSamples) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "robot.joint_buffer_samples must be in 2..{}, got {}",
                         JointStateBuffer::kMaxSamples, robot.joint_buffer_samples);
  }
  if (!robot.joint_states_topic.empty()) {
    VOXTRAV_RETURN_IF_ERROR(CheckTopic("robot.joint_states_topic", robot.joint_states_topic));
  }
  if (!(std::isfinite(robot.joint_max_gap_ms) && robot.joint_max_gap_ms > 0.0 &&
        robot.joint_max_gap_ms <= 3.6e6)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "robot.joint_max_gap_ms must be in (0, 3.6e6], got {}",
                         robot.joint_max_gap_ms);
  }
  if (!(std::isfinite(robot.joint_bucket_ms) && robot.joint_bucket_ms >= 0.1 &&
        robot.joint_bucket_ms <= 20.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "robot.joint_bucket_ms must be in [0.1, 20], got {}", robot.joint_bucket_ms);
  }
  return Status::Ok();
}

}  // namespace voxtrav::input
