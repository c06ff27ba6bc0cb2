// libFuzzer target for client::DecodeRiskCloud: arbitrary bytes become a CloudView (dimensions,
// steps, field table, endianness, stamp, resolution and data all attacker-controlled) and are
// decoded into a planned map. Properties checked beyond "no crash, no out-of-bounds read"
// (AddressSanitizer):
//   - a rejected cloud leaves the map empty (size 0, no channels, source kNone) with a reason;
//   - an accepted cloud has at most width * height voxels and 1 .. planned channels; every voxel is
//     finite, its index is floor(position / resolution), Find(index) finds it, its risks are in
//     [0, 1] and MinRisk is their minimum.
//
// Input layout (little endian; short inputs are zero-extended):
//   u8  flags: bit 0 is_bigendian, bit 1 loose centre tolerance (0.5, check off), bits 2-3
//       resolution (0.1, 0.05, 0.2, 0)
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
#include <string_view>
#include <vector>

#include "voxtrav/client/risk_map.hpp"

namespace {

using voxtrav::client::DecodeRiskCloud;
using voxtrav::client::RiskCloudOptions;
using voxtrav::codecs::CloudView;
using voxtrav::client::RiskDecodeError;
using voxtrav::codecs::CloudFieldView;
using voxtrav::client::RiskMap;
using voxtrav::client::RiskSource;

constexpr std::size_t kMaxVoxels = 4096;
constexpr std::size_t kMaxChannels = 4;
constexpr std::string_view kNames[] = {
    "x", "y", "z", "risk", "risk_orientation_0", "risk_orientation_1", "risk_orientation_2",
    "risk_orientation_3", "risk_orientation_4", "risk_total_1", "risk_", "intensity", "", "risk_a_01"};
constexpr float kResolutions[] = {0.1f, 0.05f, 0.2f, 0.0f};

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

RiskMap& Map() {
  static RiskMap map;
  static const bool planned = map.Plan(kMaxVoxels, kMaxChannels).ok();
  if (!planned) std::abort();
  return map;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  RiskMap& map = Map();
  Reader in(data, size);
  const auto flags = in.Take<std::uint8_t>();
  RiskCloudOptions options;
  options.resolution_m = kResolutions[(flags >> 2) & 3u];
  if ((flags & 2u) != 0) options.centre_tolerance = 0.5f;
  CloudView view;
  view.is_bigendian = (flags & 1u) != 0;
  view.width = in.Take<std::uint32_t>();
  view.height = in.Take<std::uint32_t>();
  view.point_step = in.Take<std::uint32_t>();
  view.row_step = in.Take<std::uint32_t>();
  view.stamp_sec = in.Take<std::int32_t>();
  view.stamp_nanosec = in.Take<std::uint32_t>();
  view.frame_id = "odom";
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

  RiskDecodeError error = RiskDecodeError::kCount;
  const voxtrav::Status status = DecodeRiskCloud(view, options, &map, &error);
  if (!status.ok()) {
    if (error == RiskDecodeError::kNone || error == RiskDecodeError::kCount) std::abort();
    if (status.message()[0] == '\0') std::abort();
    if (map.size() != 0 || map.channel_count() != 0 || map.source() != RiskSource::kNone) std::abort();
    return 0;
  }
  if (error != RiskDecodeError::kNone) std::abort();
  if (map.size() > std::uint64_t{view.width} * view.height) std::abort();
  if (map.channel_count() < 1 || map.channel_count() > kMaxChannels) std::abort();
  for (std::size_t i = 0; i < map.size(); ++i) {
    const Eigen::Vector3f& p = map.position(i);
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) std::abort();
    if (map.IndexOf(p) != map.index(i)) std::abort();
    if (map.Find(map.index(i)) != static_cast<std::ptrdiff_t>(i)) std::abort();
    float lo = 1.0f;
    for (std::size_t c = 0; c < map.channel_count(); ++c) {
      const float r = map.risk(i, c);
      if (!(r >= 0.0f && r <= 1.0f)) std::abort();
      lo = std::min(lo, r);
    }
    if (map.MinRisk(i) != lo) std::abort();
  }
  return 0;
}
