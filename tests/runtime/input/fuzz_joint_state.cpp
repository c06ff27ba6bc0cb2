// libFuzzer target: arbitrary bytes, as a /joint_states sample's serialized payload, through the
// daemon's joint-state intake: SafePubSubType<JointState>::deserialize (what the take thread runs)
// and, when that accepts it, JointStateBuffer::Insert into a small buffer (what the assemble thread
// runs), twice (the second meets the cached layout and existing histories), then queries.
//
// Properties checked beyond "no crash, no exception, no out-of-bounds read, no leak" (ASan/UBSan):
//   - a message is counted once (messages), and its unknown names at most once each per Insert;
//   - the histories stay within their planned size;
//   - every query that succeeds gives finite positions, within the range of the samples stored
//     (linear interpolation never leaves it; the continuous joint is only checked finite).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "sensor_msgs/msg/JointStatePubSubTypes.h"
#include "fuzz_sample.hpp"
#include "voxtrav/dds/safe_type.hpp"
#include "voxtrav/runtime/input/joint_state_buffer.hpp"

namespace {

using Safe = voxtrav::dds::SafePubSubType<sensor_msgs::msg::JointStatePubSubType>;
using voxtrav::input::JointQuery;
using voxtrav::input::JointStateBuffer;

void Check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Safe safe;
  static sensor_msgs::msg::JointState slot;  // reused across inputs, like a ring slot
  if (size > voxtrav::test::FuzzSample::kMaxBytes) return 0;
  voxtrav::test::FuzzSample sample(data, size);
  if (!safe.deserialize(&sample.payload, &slot)) return 0;

  JointStateBuffer b;
  Check(b.Plan({{"hip", false}, {"knee", false}, {"wheel", true}}, 4, 1000000000, 1000000000).ok());
  double lo = INFINITY, hi = -INFINITY;
  for (std::size_t i = 0; i < slot.name().size() && i < slot.position().size(); ++i) {
    const std::string& n = slot.name()[i];
    if ((n == "hip" || n == "knee") && std::isfinite(slot.position()[i])) {
      lo = std::fmin(lo, slot.position()[i]);
      hi = std::fmax(hi, slot.position()[i]);
    }
  }
  for (int pass = 0; pass < 2; ++pass) {
    const std::uint64_t unknown = b.counters().unknown_names.load();
    (void)b.Insert(slot);
    Check(b.counters().messages.load() == static_cast<std::uint64_t>(pass + 1));
    Check(b.counters().unknown_names.load() - unknown <= slot.name().size());
    for (std::size_t j = 0; j < b.joint_count(); ++j) Check(b.size(j) <= 4);
  }
  const std::int64_t t = static_cast<std::int64_t>(slot.header().stamp().sec()) * 1000000000 +
                         slot.header().stamp().nanosec();
  for (const std::int64_t dt : {std::int64_t{-1}, std::int64_t{0}, std::int64_t{1}}) {
    double q[3];
    if (b.TryQuery(t + dt, q) == JointQuery::kOk) {
      for (int j = 0; j < 3; ++j) Check(std::isfinite(q[j]));
      for (int j = 0; j < 2; ++j) Check(q[j] >= lo && q[j] <= hi);
    }
  }
  return 0;
}
