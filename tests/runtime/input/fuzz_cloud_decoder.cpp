// libFuzzer target for CloudDecoder::Decode: arbitrary bytes become a CloudView (dimensions,
// steps, field table, stamp and data all attacker-controlled) and are decoded into a planned
// buffer. Properties checked beyond "no crash, no out-of-bounds read" (AddressSanitizer):
//   - a rejected cloud leaves the buffer empty and increments exactly one reject counter;
//   - an accepted cloud keeps at most width * height points, all finite, with times inside
//     [min_time_ns, max_time_ns].
//
// Input layout (little endian; short inputs are zero-extended):
//   u8  config: bits 0-2 time mode (mod 6), bit 3 reject big-endian
//   u8  is_bigendian (bit 0)
//   u32 width, u32 height, u32 point_step, u32 row_step
//   i32 stamp sec, u32 stamp nanosec
//   u8  field count (mod 72, so "too many fields" is reachable)
//   per field: u8 name index (into kNames), u32 offset, u8 datatype, u32 count
//   rest: cloud data
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string_view>
#include <vector>

#include "voxtrav/runtime/input/cloud_decoder.hpp"

namespace {

using voxtrav::input::BigEndianPolicy;
using voxtrav::input::CloudDecoder;
using voxtrav::input::CloudDecoderConfig;
using voxtrav::input::CloudFieldView;
using voxtrav::input::CloudView;
using voxtrav::input::PointBuffer;
using voxtrav::input::TimeFieldMode;

constexpr std::size_t kMaxPoints = 4096;
constexpr std::string_view kNames[] = {"x",    "y",           "z",    "intensity", "timestamp",
                                       "t",    "time",        "offset_time", "ring", "",
                                       "xx",   "reflectivity"};

class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  template <typename T>
  T Take() {
    unsigned char bytes[sizeof(T)] = {};
    const std::size_t n = pos_ < size_ ? std::min(sizeof(T), size_ - pos_) : 0;
    if (n != 0) std::memcpy(bytes, data_ + pos_, n);
    pos_ += sizeof(T);
    T value;
    std::memcpy(&value, bytes, sizeof(T));
    return value;
  }
  const std::uint8_t* rest() const { return pos_ < size_ ? data_ + pos_ : nullptr; }
  std::size_t rest_size() const { return pos_ < size_ ? size_ - pos_ : 0; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

struct Decoders {
  std::unique_ptr<CloudDecoder> by_mode[6][2];
  PointBuffer buffer;
  Decoders() {
    for (int m = 0; m < 6; ++m) {
      for (int b = 0; b < 2; ++b) {
        CloudDecoderConfig config;
        config.max_points = kMaxPoints;
        config.time_mode = static_cast<TimeFieldMode>(m);
        config.big_endian = b != 0 ? BigEndianPolicy::kReject : BigEndianPolicy::kSwap;
        if (!CloudDecoder::Create(config, &by_mode[m][b]).ok()) std::abort();
      }
    }
    if (!by_mode[0][0]->PlanBuffer(&buffer).ok()) std::abort();
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Decoders decoders;
  Reader in(data, size);
  const auto config = in.Take<std::uint8_t>();
  CloudDecoder& decoder = *decoders.by_mode[(config & 7u) % 6][(config >> 3) & 1u];

  CloudView view;
  view.is_bigendian = (in.Take<std::uint8_t>() & 1u) != 0;
  view.width = in.Take<std::uint32_t>();
  view.height = in.Take<std::uint32_t>();
  view.point_step = in.Take<std::uint32_t>();
  view.row_step = in.Take<std::uint32_t>();
  view.stamp_sec = in.Take<std::int32_t>();
  view.stamp_nanosec = in.Take<std::uint32_t>();
  view.frame_id = "fuzz";
  const std::size_t field_count = in.Take<std::uint8_t>() % 72u;
  std::vector<CloudFieldView> fields(field_count);
  for (CloudFieldView& f : fields) {
    f.name = kNames[in.Take<std::uint8_t>() % (sizeof(kNames) / sizeof(kNames[0]))];
    f.offset = in.Take<std::uint32_t>();
    f.datatype = in.Take<std::uint8_t>();
    f.count = in.Take<std::uint32_t>();
  }
  view.fields = fields.data();
  view.field_count = fields.size();
  // Copy the data into a block of exactly its size so any overread is caught.
  std::vector<std::uint8_t> bytes(in.rest(), in.rest() + in.rest_size());
  view.data = bytes.empty() ? nullptr : bytes.data();
  view.data_size = bytes.size();

  const std::uint64_t rejected_before = decoder.counters().TotalRejected();
  const voxtrav::Status status = decoder.Decode(view, &decoders.buffer);
  const std::uint64_t rejected_after = decoder.counters().TotalRejected();
  const PointBuffer& b = decoders.buffer;
  if (!status.ok()) {
    if (rejected_after != rejected_before + 1 || b.size() != 0) std::abort();
    return 0;
  }
  if (rejected_after != rejected_before) std::abort();
  if (b.size() > std::uint64_t{view.width} * view.height) std::abort();
  for (std::size_t i = 0; i < b.size(); ++i) {
    const auto& p = b[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) std::abort();
    if (p.t_ns < b.min_time_ns() || p.t_ns > b.max_time_ns()) std::abort();
  }
  return 0;
}
