// DecodeTf: tf2_msgs/msg/TFMessage (/tf or /tf_static) -> TransformBuffer, and, for pose.source
// tf, the robot pose T_odom_base composed from the tree into a PoseBuffer.
//
// Each TransformStamped is T_parent_child (parent = header.frame_id, child = child_frame_id) at
// header.stamp; it is inserted as a link of `kind` (kStatic for /tf_static, kDynamic for /tf).
// Stamps: builtin_interfaces/msg/Time, nanosec >= 1e9 is rejected and counted
// (TfReject::kInvalidStamp). Every other rejection is the TransformBuffer's (counted there by
// reason). Bad transforms are skipped, never fatal: the rest of the message is still inserted.
//
// Pose feed (TfPoseFeed): after the whole message is inserted, for each /tf transform whose link
// lies on the tree path between the feed's odom and base frames (e.g. odom -> base_footprint in
// odom -> base_footprint -> base_link), T_odom_base is looked up at that transform's stamp (every
// link of the chain at that time: static ones as stored, dynamic ones interpolated) and inserted
// into the PoseBuffer. A direct odom -> base transform thus gives exactly its own pose. While odom
// and base are not connected (a static link of the chain not received yet) nothing is fed. A
// lookup that fails (another dynamic link of the chain does not cover the stamp) is counted in
// TfDecodeStats::pose_failures, as is a sample the PoseBuffer refuses (its own counters say why).
//
// Allocation: never allocates, never throws. Thread-safety: as TransformBuffer and PoseBuffer
// (their owner thread only); the function holds no state.
#pragma once

#include <cstddef>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/input/transform_buffer.hpp"

namespace tf2_msgs::msg {
class TFMessage;
}  // namespace tf2_msgs::msg

namespace voxtrav::input {

// Where T_odom_base samples go (pose.source tf). Not owned.
struct TfPoseFeed {
  TransformBuffer::FrameId odom = TransformBuffer::kNoFrame;  // the odometry frame (frames.odom)
  TransformBuffer::FrameId base = TransformBuffer::kNoFrame;  // the robot base (frames.base)
  PoseBuffer* poses = nullptr;
};

struct TfDecodeStats {
  std::size_t inserted = 0;       // transforms stored in the buffer
  std::size_t rejected = 0;       // transforms dropped (stamp, or the buffer's reason)
  std::size_t poses = 0;          // T_odom_base samples the PoseBuffer accepted
  std::size_t pose_failures = 0;  // chain lookups that failed, samples the PoseBuffer refused
};

// Inserts every transform of `msg` as a `kind` link (kStatic or kDynamic), then feeds poses
// (feed may be null: no pose feed; it is only used for kDynamic). Returns the first failure
// (later transforms are still tried); *stats (not null) is overwritten. Never allocates.
Status DecodeTf(const tf2_msgs::msg::TFMessage& msg, LinkKind kind, TransformBuffer* buffer,
                const TfPoseFeed* feed, TfDecodeStats* stats) noexcept;

}  // namespace voxtrav::input
