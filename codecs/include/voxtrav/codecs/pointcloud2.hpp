// sensor_msgs/msg/PointCloud2 as every voxtrav codec sees it: the PointField datatypes, one
// borrowed view of a cloud (CloudView) for the decoders, and field tables for the encoders.
//
// Users: the runtime's input decoder (runtime/input/cloud_decoder.hpp: any LiDAR layout), the risk
// cloud's encoder (runtime/output/risk_encoder.hpp) and decoder (client/risk_map.hpp), and the
// simulator's XYZIRT packer (sim/lidar/pointcloud2.hpp). Decoders take a CloudView so that tests
// and fuzzers can feed arbitrary bytes without the generated type; ViewOf makes one from a message.
//
// Allocation: ViewOf and FieldsMatch never allocate; SetFields allocates only when the message's
// field table differs from the one asked for (so a message reused for the same layout does not).
// Thread-safety: plain functions on the caller's objects.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace sensor_msgs::msg {
class PointCloud2;
}  // namespace sensor_msgs::msg

namespace voxtrav::codecs {

// sensor_msgs/msg/PointField datatypes.
enum class PointDatatype : std::uint8_t {
  kInt8 = 1,
  kUint8 = 2,
  kInt16 = 3,
  kUint16 = 4,
  kInt32 = 5,
  kUint32 = 6,
  kFloat32 = 7,
  kFloat64 = 8,
};

// Size in bytes of a PointField datatype; 0 for values that are not a datatype.
std::uint32_t DatatypeSize(std::uint8_t datatype) noexcept;
// "int8" .. "float64"; "unknown" for values that are not a datatype. Never null.
const char* DatatypeName(std::uint8_t datatype) noexcept;

// One field of a cloud, as in sensor_msgs/msg/PointField. `name` is borrowed.
struct CloudFieldView {
  std::string_view name;
  std::uint32_t offset = 0;   // bytes from the start of a point
  std::uint8_t datatype = 0;  // PointDatatype value
  std::uint32_t count = 0;    // elements
};

// A PointCloud2 without the generated type. Everything is borrowed for one decode call.
struct CloudView {
  std::int32_t stamp_sec = 0;       // header.stamp.sec
  std::uint32_t stamp_nanosec = 0;  // header.stamp.nanosec (decoders check < 1e9)
  std::string_view frame_id;        // header.frame_id
  std::uint32_t height = 0;
  std::uint32_t width = 0;
  const CloudFieldView* fields = nullptr;
  std::size_t field_count = 0;
  bool is_bigendian = false;
  std::uint32_t point_step = 0;  // bytes per point
  std::uint32_t row_step = 0;    // bytes per row
  const std::uint8_t* data = nullptr;  // null when data_size is 0
  std::size_t data_size = 0;           // bytes at `data`
};

// The view of `cloud`, with its field table written to fields[0 .. field_count). False (nothing
// written) when the cloud has more than `capacity` fields. Never allocates; the view borrows
// `cloud` and `fields`.
bool ViewOf(const sensor_msgs::msg::PointCloud2& cloud, CloudFieldView* fields,
            std::size_t capacity, CloudView* view) noexcept;

// One field an encoder writes: count 1, at `offset` bytes into the point.
struct FieldSpec {
  std::string_view name;
  std::uint32_t offset = 0;
  PointDatatype datatype = PointDatatype::kFloat32;
};

// Whether `cloud`'s field table is exactly `spec` (names, offsets, datatypes, count 1, in order).
// Never allocates.
bool FieldsMatch(const sensor_msgs::msg::PointCloud2& cloud, const FieldSpec* spec,
                 std::size_t count) noexcept;
// Makes `cloud`'s field table `spec`; allocates only when it does not match already.
void SetFields(const FieldSpec* spec, std::size_t count, sensor_msgs::msg::PointCloud2* cloud);

}  // namespace voxtrav::codecs
