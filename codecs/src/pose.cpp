#include "voxtrav/codecs/pose.hpp"

#include "geometry_msgs/msg/PoseStamped.h"
#include "geometry_msgs/msg/TransformStamped.h"
#include "nav_msgs/msg/Odometry.h"
#include "voxtrav/codecs/stamp.hpp"

namespace voxtrav::codecs {
namespace {

template <typename Xyz>
Eigen::Vector3d Xyz3(const Xyz& v) noexcept {
  return {v.x(), v.y(), v.z()};
}

Eigen::Quaterniond Wxyz(const geometry_msgs::msg::Quaternion& q) noexcept {
  return {q.w(), q.x(), q.y(), q.z()};
}

// Sets the x, y, z of a message with those three setters (Point, Vector3).
template <typename Xyz>
void SetXyz(const Eigen::Vector3d& v, Xyz* out) noexcept {
  out->x(v.x());
  out->y(v.y());
  out->z(v.z());
}

void SetQuaternion(const Eigen::Quaterniond& q, geometry_msgs::msg::Quaternion* out) noexcept {
  SetXyz(q.vec(), out);
  out->w(q.w());
}

Status Decode(const builtin_interfaces::msg::Time& stamp, const Eigen::Vector3d& position,
              const Eigen::Quaterniond& orientation, StampedPose* out) noexcept {
  std::int64_t t_ns = 0;
  VOXTRAV_RETURN_IF_ERROR(StampToNs(stamp, &t_ns));
  out->t_ns = t_ns;
  out->position = position;
  out->orientation = orientation;
  return Status::Ok();
}

}  // namespace

Status DecodePose(const nav_msgs::msg::Odometry& msg, StampedPose* out) noexcept {
  const geometry_msgs::msg::Pose& p = msg.pose().pose();
  return Decode(msg.header().stamp(), Xyz3(p.position()), Wxyz(p.orientation()), out);
}

Status DecodePose(const geometry_msgs::msg::PoseStamped& msg, StampedPose* out) noexcept {
  return Decode(msg.header().stamp(), Xyz3(msg.pose().position()), Wxyz(msg.pose().orientation()),
                out);
}

Status DecodePose(const geometry_msgs::msg::TransformStamped& msg, StampedPose* out) noexcept {
  const geometry_msgs::msg::Transform& t = msg.transform();
  return Decode(msg.header().stamp(), Xyz3(t.translation()), Wxyz(t.rotation()), out);
}

void EncodePose(const Eigen::Isometry3d& T_parent_child, geometry_msgs::msg::Pose* out) noexcept {
  SetXyz(T_parent_child.translation(), &out->position());
  SetQuaternion(Eigen::Quaterniond(T_parent_child.rotation()), &out->orientation());
}

void EncodeTransform(const Eigen::Isometry3d& T_parent_child,
                     geometry_msgs::msg::Transform* out) noexcept {
  SetXyz(T_parent_child.translation(), &out->translation());
  SetQuaternion(Eigen::Quaterniond(T_parent_child.rotation()), &out->rotation());
}

void EncodeVector3(const Eigen::Vector3d& v, geometry_msgs::msg::Vector3* out) noexcept {
  SetXyz(v, out);
}

}  // namespace voxtrav::codecs
