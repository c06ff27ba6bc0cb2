// libFuzzer target: arbitrary bytes, as a DDS sample's serialized payload, through
// SafePubSubType<T>::deserialize: the exact path every voxtrav Subscriber's take runs. One source,
// one executable per subscribed type (tests/dds/CMakeLists.txt: fuzz_dds_<type>, with
// VOXTRAV_FUZZ_HEADER / VOXTRAV_FUZZ_TYPE naming the generated PubSubType).
//
// Properties checked beyond "no crash, no exception, no out-of-bounds read, no leak" (ASan):
//   - a refused payload is counted exactly once, in the type's total and in the thread's sink,
//     and an accepted one not at all;
//   - the target object is reused across inputs, as a Subscriber's ring slot is;
//   - an accepted payload re-serializes, and that serialization decodes and re-serializes to the
//     same bytes (decode -> encode is a fixed point after one step).
// Memory: each input is copied into a payload of exactly its size, so ASan sees any over-read;
// libFuzzer's -rss_limit_mb / -malloc_limit_mb (2 GB) flags any allocation the payload does not
// bound (e.g. a sequence count resize()d before its elements are read).
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "fuzz_sample.hpp"
#include "voxtrav/dds/safe_type.hpp"
#include VOXTRAV_FUZZ_HEADER

namespace {

using Generated = VOXTRAV_FUZZ_TYPE;
using Safe = voxtrav::dds::SafePubSubType<Generated>;
using Message = Generated::type;
using Payload = eprosima::fastrtps::rtps::SerializedPayload_t;

void Check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Safe safe;
  static Message slot;  // reused across inputs, like a ring slot
  static std::atomic<std::uint64_t> sink{0};
  static const voxtrav::dds::ScopedUndecodableSink scope(&sink);
  if (size > voxtrav::test::FuzzSample::kMaxBytes) return 0;

  voxtrav::test::FuzzSample sample(data, size);
  Payload& payload = sample.payload;

  const std::uint64_t total_before = safe.undecodable();
  const std::uint64_t sink_before = sink.load();
  const bool ok = safe.deserialize(&payload, &slot);
  const std::uint64_t expected = ok ? 0 : 1;
  Check(safe.undecodable() - total_before == expected);
  Check(sink.load() - sink_before == expected);
  if (!ok) return 0;

  // Round trip through the generated serializer (what a voxtrav Publisher writes).
  Payload first(safe.getSerializedSizeProvider(&slot)());
  Check(safe.serialize(&slot, &first));
  Message again;
  Check(safe.deserialize(&first, &again));
  Payload second(safe.getSerializedSizeProvider(&again)());
  Check(safe.serialize(&again, &second));
  Check(first.length == second.length && std::memcmp(first.data, second.data, first.length) == 0);
  return 0;
}
