// libFuzzer target: arbitrary bytes, as a /tf or /tf_static sample's serialized payload, through
// the daemon's whole TF intake: SafePubSubType<TFMessage>::deserialize (what the take thread
// runs) and, when that accepts it, DecodeTf into a small TransformBuffer, once as /tf_static and
// once as /tf with the pose feed (what the assemble thread runs). The buffers are planned fresh
// per input (reproducible) and tiny (8 frames, 2 /tf links, 4 samples each), so inputs reach the
// full-table and eviction paths.
//
// Properties checked beyond "no crash, no exception, no out-of-bounds read, no leak" (ASan/UBSan):
//   - every transform is either inserted or rejected, and each rejection is counted once by
//     reason in the buffer (TfDecodeStats vs TransformBufferCounters);
//   - the tables stay within their planned sizes;
//   - every lookup between known frames either fails with a Status or gives a finite transform
//     with a unit rotation, and a static lookup composed both ways gives the identity;
//   - every pose fed is finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "fuzz_sample.hpp"
#include "voxtrav/dds/safe_type.hpp"
#include "voxtrav/runtime/input/tf_decoder.hpp"
#include "voxtrav/runtime/input/transform_buffer.hpp"

namespace {

using Safe = voxtrav::dds::SafePubSubType<tf2_msgs::msg::TFMessagePubSubType>;
using voxtrav::input::LinkKind;
using voxtrav::input::RigidTransform;
using voxtrav::input::TransformBuffer;

void Check(bool ok) {
  if (!ok) std::abort();
}

bool Finite(const RigidTransform& T) {
  return T.translation.allFinite() && T.rotation.coeffs().allFinite() &&
         std::fabs(T.rotation.norm() - 1.0) < 1e-6;
}

void CheckBuffer(const TransformBuffer& b, const voxtrav::input::TfDecodeStats& st,
                 std::size_t transforms, std::uint64_t rejected_before) {
  Check(st.inserted + st.rejected == transforms);
  Check(b.counters().TotalRejected() - rejected_before == st.rejected);
  Check(b.frame_count() <= 8);
  Check(b.counters().dynamic_links.load() <= 2);
  const auto n = static_cast<TransformBuffer::FrameId>(b.frame_count());
  for (TransformBuffer::FrameId i = 0; i < n; ++i) {
    for (TransformBuffer::FrameId j = 0; j < n; ++j) {
      for (const std::int64_t t : {std::int64_t{0}, std::int64_t{1} << 40, INT64_MAX}) {
        RigidTransform T;
        if (b.Lookup(i, j, t, &T).ok()) Check(Finite(T));
      }
      RigidTransform a, c;
      if (b.LookupStatic(i, j, &a).ok()) {
        Check(Finite(a));
        Check(b.LookupStatic(j, i, &c).ok());
        const RigidTransform id = a * c;
        Check(id.translation.norm() < 1e-3 * (1.0 + a.translation.norm()));
        Check(std::fabs(std::fabs(id.rotation.w()) - 1.0) < 1e-6);
      }
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Safe safe;
  static tf2_msgs::msg::TFMessage slot;  // reused across inputs, like a ring slot
  if (size > voxtrav::test::FuzzSample::kMaxBytes) return 0;
  voxtrav::test::FuzzSample sample(data, size);
  if (!safe.deserialize(&sample.payload, &slot)) return 0;

  voxtrav::input::TransformBufferConfig config;
  config.max_frames = 8;
  config.max_dynamic_links = 2;
  config.history_samples = 4;
  config.max_gap_ns = 1000000000;
  config.clock_jump_ns = 1000000000;
  config.frames = {"odom", "base"};
  config.aliases = {{"base_link", "base"}};
  const std::size_t transforms = slot.transforms().size();

  TransformBuffer statics;
  Check(statics.Plan(config).ok());
  voxtrav::input::TfDecodeStats st;
  (void)voxtrav::input::DecodeTf(slot, LinkKind::kStatic, &statics, nullptr, &st);
  CheckBuffer(statics, st, transforms, 0);

  TransformBuffer dynamics;
  Check(dynamics.Plan(config).ok());
  voxtrav::input::PoseBuffer poses;
  Check(poses.Plan(8).ok());
  const voxtrav::input::TfPoseFeed feed{dynamics.Find("odom"), dynamics.Find("base"), &poses};
  // The same message twice: the second pass meets existing links (replacements, out of order).
  for (int pass = 0; pass < 2; ++pass) {
    const std::uint64_t before = dynamics.counters().TotalRejected();
    (void)voxtrav::input::DecodeTf(slot, LinkKind::kDynamic, &dynamics, &feed, &st);
    CheckBuffer(dynamics, st, transforms, before);
    Check(st.poses <= transforms);
  }
  for (std::size_t i = 0; i < poses.size(); ++i) {
    Check(poses.At(i).position.allFinite() && poses.At(i).orientation.coeffs().allFinite());
  }
  return 0;
}
