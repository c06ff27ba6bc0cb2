// Poses on the wire: nav_msgs/msg/Odometry, geometry_msgs/msg/PoseStamped and the transforms of
// tf2_msgs/msg/TFMessage, decoded by the runtime's input (pose_decoders.hpp, tf_decoder.hpp) and
// encoded by the simulator's publisher (sim/lidar/publish.hpp).
//
// Convention: a pose message carries T_parent_child (header.frame_id -> child frame): position =
// the child origin in the parent frame (metres), orientation = the rotation taking child
// coordinates into parent coordinates, as ROS 2 does. Frame ids are neither read nor written here
// (the callers name and check their frames). Quaternions are passed through as they are (w, x, y,
// z); normalising and refusing a zero quaternion is the consumer's business (PoseBuffer,
// TransformBuffer).
//
// Allocation: none; never throws. Thread-safety: plain functions on the caller's objects.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>

#include "voxtrav/common/status.hpp"

namespace geometry_msgs::msg {
class Pose;
class PoseStamped;
class Transform;
class TransformStamped;
class Vector3;
}  // namespace geometry_msgs::msg
namespace nav_msgs::msg {
class Odometry;
}  // namespace nav_msgs::msg

namespace voxtrav::codecs {

// One decoded pose sample: T_parent_child at t_ns.
struct StampedPose {
  std::int64_t t_ns = 0;  // header.stamp, ns since the Unix epoch
  Eigen::Vector3d position = Eigen::Vector3d::Zero();              // metres, parent frame
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // as received, not normalised
};

// header.stamp and pose.pose (Odometry) / pose (PoseStamped) / transform (TransformStamped).
// kInvalidArgument naming the stamp when nanosec >= 1e9 (*out untouched).
[[nodiscard]] Status DecodePose(const nav_msgs::msg::Odometry& msg, StampedPose* out) noexcept;
[[nodiscard]] Status DecodePose(const geometry_msgs::msg::PoseStamped& msg,
                                StampedPose* out) noexcept;
[[nodiscard]] Status DecodePose(const geometry_msgs::msg::TransformStamped& msg,
                                StampedPose* out) noexcept;

// T_parent_child into a Pose (position, orientation) or a Transform (translation, rotation); the
// rotation part of T must be a rotation (it is converted to a unit quaternion).
void EncodePose(const Eigen::Isometry3d& T_parent_child, geometry_msgs::msg::Pose* out) noexcept;
void EncodeTransform(const Eigen::Isometry3d& T_parent_child,
                     geometry_msgs::msg::Transform* out) noexcept;
// A vector (e.g. a twist's linear or angular part, in the frame the message names).
void EncodeVector3(const Eigen::Vector3d& v, geometry_msgs::msg::Vector3* out) noexcept;

}  // namespace voxtrav::codecs
