#include "voxtrav/runtime/input/pose_decoders.hpp"

#include "voxtrav/codecs/pose.hpp"

namespace voxtrav::input {
namespace {

// Decodes with the codec, then buffers; both failures carry `what`.
template <typename PoseMessage>
Status DecodeInto(const PoseMessage& msg, std::string_view what, PoseBuffer* buffer) noexcept {
  codecs::StampedPose pose;
  const Status s = codecs::DecodePose(msg, &pose);
  if (!s.ok()) {
    buffer->CountInvalidStamp();
    return s.WithContext(what);
  }
  return buffer->Insert(pose.t_ns, pose.position, pose.orientation).WithContext(what);
}

}  // namespace

Status PoseDecoder::Decode(const nav_msgs::msg::Odometry& msg, PoseBuffer* buffer) noexcept {
  return DecodeInto(msg, "odometry", buffer);
}

Status PoseDecoder::Decode(const geometry_msgs::msg::PoseStamped& msg,
                           PoseBuffer* buffer) noexcept {
  return DecodeInto(msg, "pose_stamped", buffer);
}

}  // namespace voxtrav::input
