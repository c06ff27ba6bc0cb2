#include "voxtrav/runtime/input/pose_decoders.hpp"

#include "geometry_msgs/msg/PoseStamped.h"
#include "nav_msgs/msg/Odometry.h"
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

Status PoseDecoder::Decode(const nav_msgs::msg::Odometry& msg, PoseBuffer* buffer) noexcept {
  return InsertPose(msg.header(), msg.pose().pose(), "odometry", buffer);
}

Status PoseDecoder::Decode(const geometry_msgs::msg::PoseStamped& msg,
                           PoseBuffer* buffer) noexcept {
  return InsertPose(msg.header(), msg.pose(), "pose_stamped", buffer);
}

}  // namespace voxtrav::input
