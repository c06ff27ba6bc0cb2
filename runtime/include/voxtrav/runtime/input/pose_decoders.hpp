// Decoders from ROS 2 pose messages into a PoseBuffer of T_world_base samples.
//
//   nav_msgs/msg/Odometry         header.stamp, pose.pose            (frames not checked)
//   geometry_msgs/msg/PoseStamped header.stamp, pose                 (frames not checked)
//   tf2_msgs/msg/TFMessage        each transform whose header.frame_id equals the configured parent
//                                 (world) frame and child_frame_id the configured child (base)
//                                 frame; other transforms are ignored, not errors.
// For Odometry and PoseStamped the caller picks a topic that carries T_world_base; the decoder does
// not compare frame ids.
//
// Stamps: builtin_interfaces/msg/Time; nanosec >= 1e9 is rejected (and counted in the buffer's
// rejected_invalid_stamp). Insert's own rejections (non-finite, zero quaternion, out of order)
// apply and are counted by the PoseBuffer.
//
// Allocation: Create allocates (copies the frame names); the Decode calls never allocate and never
// throw. Thread-safety: as PoseBuffer (the owner thread only); a decoder holds no mutable state.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"

namespace nav_msgs::msg {
class Odometry;
}  // namespace nav_msgs::msg
namespace geometry_msgs::msg {
class PoseStamped;
}  // namespace geometry_msgs::msg
namespace tf2_msgs::msg {
class TFMessage;
}  // namespace tf2_msgs::msg

namespace voxtrav::input {

struct PoseDecoderConfig {
  std::string tf_parent_frame;  // the world frame, e.g. "odom"; required, non-empty
  std::string tf_child_frame;   // the base frame, e.g. "base_link"; required, non-empty, != parent

  Status Validate() const noexcept;
};

class PoseDecoder {
 public:
  // Load: validates `config`. Allocates (copies the frame names).
  static Status Create(const PoseDecoderConfig& config, PoseDecoder* out);

  Status Decode(const nav_msgs::msg::Odometry& msg, PoseBuffer* buffer) const noexcept;
  Status Decode(const geometry_msgs::msg::PoseStamped& msg, PoseBuffer* buffer) const noexcept;
  // Inserts every matching transform in message order. Returns the first failure (later matches
  // are still tried); *inserted (if not null) is the number of matching transforms inserted.
  // A message without a matching transform is ok with *inserted == 0.
  Status Decode(const tf2_msgs::msg::TFMessage& msg, PoseBuffer* buffer,
                std::size_t* inserted = nullptr) const noexcept;

  const PoseDecoderConfig& config() const noexcept { return config_; }

 private:
  PoseDecoderConfig config_;
};

}  // namespace voxtrav::input
