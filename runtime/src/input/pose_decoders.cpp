#include "voxtrav/runtime/input/pose_decoders.hpp"

#include "geometry_msgs/msg/PoseStamped.h"
#include "nav_msgs/msg/Odometry.h"
#include "tf2_msgs/msg/TFMessage.h"
#include "voxtrav/runtime/input/ros_time.hpp"

namespace voxtrav::input {
namespace {

Status InsertStamped(const builtin_interfaces::msg::Time& stamp, const Eigen::Vector3d& position,
                     const Eigen::Quaterniond& orientation, std::string_view what,
                     PoseBuffer* buffer) noexcept {
  std::int64_t t_ns = 0;
  const Status s = RosTimeToNs(stamp, &t_ns);
  if (!s.ok()) {
    buffer->CountInvalidStamp();
    return s.WithContext(what);
  }
  return buffer->Insert(t_ns, position, orientation).WithContext(what);
}

Status InsertPose(const std_msgs::msg::Header& header, const geometry_msgs::msg::Pose& pose,
                  std::string_view what, PoseBuffer* buffer) noexcept {
  const auto& p = pose.position();
  const auto& q = pose.orientation();
  return InsertStamped(header.stamp(), Eigen::Vector3d(p.x(), p.y(), p.z()),
                       Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()), what, buffer);
}

}  // namespace

Status PoseDecoderConfig::Validate() const noexcept {
  if (tf_parent_frame.empty() || tf_child_frame.empty()) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "pose decoder tf frames must be non-empty (parent '{}', child '{}')",
                         std::string_view(tf_parent_frame), std::string_view(tf_child_frame));
  }
  if (tf_parent_frame == tf_child_frame) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "pose decoder tf parent and child frames are both '{}'",
                         std::string_view(tf_parent_frame));
  }
  return Status::Ok();
}

Status PoseDecoder::Create(const PoseDecoderConfig& config, PoseDecoder* out) {
  VOXTRAV_RETURN_IF_ERROR(config.Validate());
  out->config_ = config;
  return Status::Ok();
}

Status PoseDecoder::Decode(const nav_msgs::msg::Odometry& msg, PoseBuffer* buffer) const noexcept {
  return InsertPose(msg.header(), msg.pose().pose(), "odometry", buffer);
}

Status PoseDecoder::Decode(const geometry_msgs::msg::PoseStamped& msg,
                           PoseBuffer* buffer) const noexcept {
  return InsertPose(msg.header(), msg.pose(), "pose_stamped", buffer);
}

Status PoseDecoder::Decode(const tf2_msgs::msg::TFMessage& msg, PoseBuffer* buffer,
                           std::size_t* inserted) const noexcept {
  Status first_error;
  std::size_t count = 0;
  for (const auto& tf : msg.transforms()) {
    if (tf.header().frame_id() != config_.tf_parent_frame ||
        tf.child_frame_id() != config_.tf_child_frame) {
      continue;
    }
    const auto& t = tf.transform().translation();
    const auto& q = tf.transform().rotation();
    const Status s = InsertStamped(tf.header().stamp(), Eigen::Vector3d(t.x(), t.y(), t.z()),
                                   Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()), "tf", buffer);
    if (s.ok()) {
      ++count;
    } else if (first_error.ok()) {
      first_error = s;
    }
  }
  if (inserted != nullptr) *inserted = count;
  return first_error;
}

}  // namespace voxtrav::input
