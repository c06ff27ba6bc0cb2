#include "voxtrav/runtime/input/tf_decoder.hpp"

#include "tf2_msgs/msg/TFMessage.h"
#include "voxtrav/codecs/pose.hpp"
#include "voxtrav/codecs/stamp.hpp"

namespace voxtrav::input {

Status DecodeTf(const tf2_msgs::msg::TFMessage& msg, LinkKind kind, TransformBuffer* buffer,
                const TfPoseFeed* feed, TfDecodeStats* stats) noexcept {
  *stats = TfDecodeStats{};
  Status first_error;
  for (const auto& tf : msg.transforms()) {
    codecs::StampedPose T_parent_child;
    Status s = codecs::DecodePose(tf, &T_parent_child);
    if (!s.ok()) {
      buffer->CountInvalidStamp();
    } else {
      s = buffer->Insert(tf.header().frame_id(), tf.child_frame_id(), T_parent_child.t_ns,
                         T_parent_child.position, T_parent_child.orientation, kind);
    }
    if (s.ok()) {
      ++stats->inserted;
    } else {
      ++stats->rejected;
      if (first_error.ok()) first_error = s;
    }
  }
  if (feed == nullptr || feed->poses == nullptr || kind != LinkKind::kDynamic) return first_error;
  bool fed = false;
  std::int64_t last_fed_ns = 0;
  for (const auto& tf : msg.transforms()) {
    const TransformBuffer::FrameId child = buffer->Find(tf.child_frame_id());
    bool child_is_top = false;
    if (child == TransformBuffer::kNoFrame ||
        buffer->Kind(child) != LinkKind::kDynamic ||
        !buffer->OnPath(feed->odom, feed->base, child, &child_is_top) || child_is_top) {
      continue;  // its link is not on the odom -> base chain
    }
    std::int64_t t_ns = 0;
    if (!codecs::StampToNs(tf.header().stamp(), &t_ns).ok() || (fed && t_ns == last_fed_ns)) {
      continue;
    }
    fed = true;
    last_fed_ns = t_ns;
    RigidTransform T_odom_base;
    Status s = buffer->Lookup(feed->odom, feed->base, t_ns, &T_odom_base);
    if (s.ok()) {
      s = feed->poses->Insert(t_ns, T_odom_base.translation, T_odom_base.rotation)
              .WithContext("tf pose");
    }
    if (s.ok()) {
      ++stats->poses;
    } else {
      ++stats->pose_failures;
      if (first_error.ok()) first_error = s;
    }
  }
  return first_error;
}

}  // namespace voxtrav::input
