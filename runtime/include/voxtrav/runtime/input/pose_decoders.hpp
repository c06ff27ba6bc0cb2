// Decoders from ROS 2 pose messages into a PoseBuffer of T_odom_base samples: the message is
// decoded by codecs/pose.hpp (shared with the simulator's encoder), then buffered here.
//
//   nav_msgs/msg/Odometry         header.stamp, pose.pose            (frames not checked)
//   geometry_msgs/msg/PoseStamped header.stamp, pose                 (frames not checked)
// The caller picks a topic that carries T_odom_base; the decoder does not compare frame ids.
// tf2_msgs/msg/TFMessage (pose.source tf: T_odom_base composed from the TF tree) is decoded by
// DecodeTf (tf_decoder.hpp).
//
// Stamps: builtin_interfaces/msg/Time; nanosec >= 1e9 is rejected (and counted in the buffer's
// rejected_invalid_stamp). Insert's own rejections (non-finite, zero quaternion, out of order)
// apply and are counted by the PoseBuffer.
//
// Allocation: never allocates, never throws. Thread-safety: as PoseBuffer (the owner thread only);
// the decoder holds no state.
#pragma once

#include "voxtrav/codecs/pose.hpp"  // declares the message types
#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"

namespace voxtrav::input {

class PoseDecoder {
 public:
  static Status Decode(const nav_msgs::msg::Odometry& msg, PoseBuffer* buffer) noexcept;
  static Status Decode(const geometry_msgs::msg::PoseStamped& msg, PoseBuffer* buffer) noexcept;
};

}  // namespace voxtrav::input
