// TestCloud: builds PointCloud2 clouds for the decoder tests, field by field, in either byte order.
// View() hands out a copy of the data in a heap block of exactly data.size() bytes, so any read past
// the end is caught by AddressSanitizer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/runtime/input/cloud_decoder.hpp"

namespace voxtrav::input::test {

struct Field {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;
  std::uint32_t count = 1;
};

inline constexpr std::uint8_t kI8 = 1, kU8 = 2, kI16 = 3, kU16 = 4, kI32 = 5, kU32 = 6, kF32 = 7,
                              kF64 = 8;

// Writes `value` converted to `datatype` at p, in the requested byte order.
inline void WriteNumber(std::uint8_t* p, std::uint8_t datatype, double value, bool big_endian) {
  unsigned char bytes[8] = {};
  std::size_t n = 0;
  auto put = [&](auto v) {
    n = sizeof(v);
    std::memcpy(bytes, &v, n);
  };
  switch (datatype) {
    case kI8: put(static_cast<std::int8_t>(value)); break;
    case kU8: put(static_cast<std::uint8_t>(value)); break;
    case kI16: put(static_cast<std::int16_t>(value)); break;
    case kU16: put(static_cast<std::uint16_t>(value)); break;
    case kI32: put(static_cast<std::int32_t>(value)); break;
    case kU32: put(static_cast<std::uint32_t>(value)); break;
    case kF32: put(static_cast<float>(value)); break;
    case kF64: put(value); break;
    default: throw std::invalid_argument("WriteNumber: bad datatype");
  }
  if (big_endian) {
    for (std::size_t i = 0; i < n / 2; ++i) std::swap(bytes[i], bytes[n - 1 - i]);
  }
  std::memcpy(p, bytes, n);
}

class TestCloud {
 public:
  TestCloud(std::uint32_t width_in, std::uint32_t height_in, std::uint32_t point_step_in,
            std::vector<Field> fields_in, std::uint32_t row_padding = 0, bool big_endian_in = false)
      : width(width_in),
        height(height_in),
        point_step(point_step_in),
        row_step(point_step_in * width_in + row_padding),
        big_endian(big_endian_in),
        fields(std::move(fields_in)),
        data(static_cast<std::size_t>(row_step) * height_in, 0) {}

  // Sets `field` of point (row, col) to `value`, converted to the field's datatype.
  void Set(std::uint32_t row, std::uint32_t col, std::string_view field, double value) {
    for (const Field& f : fields) {
      if (f.name != field) continue;
      const std::size_t at = static_cast<std::size_t>(row) * row_step +
                             static_cast<std::size_t>(col) * point_step + f.offset;
      WriteNumber(&data.at(at), f.datatype, value, big_endian);
      return;
    }
    throw std::invalid_argument("TestCloud::Set: no field " + std::string(field));
  }
  void SetXyz(std::uint32_t row, std::uint32_t col, double x, double y, double z) {
    Set(row, col, "x", x);
    Set(row, col, "y", y);
    Set(row, col, "z", z);
  }

  CloudView View() const {
    views_.clear();
    for (const Field& f : fields) views_.push_back({f.name, f.offset, f.datatype, f.count});
    exact_.reset(data.empty() ? nullptr : new std::uint8_t[data.size()]);
    if (!data.empty()) std::memcpy(exact_.get(), data.data(), data.size());
    CloudView v;
    v.stamp_sec = stamp_sec;
    v.stamp_nanosec = stamp_nanosec;
    v.frame_id = frame_id;
    v.height = height;
    v.width = width;
    v.fields = views_.data();
    v.field_count = views_.size();
    v.is_bigendian = big_endian;
    v.point_step = point_step;
    v.row_step = row_step;
    v.data = exact_.get();
    v.data_size = data.size();
    return v;
  }

  sensor_msgs::msg::PointCloud2 Message() const {
    sensor_msgs::msg::PointCloud2 m;
    m.header().stamp().sec(stamp_sec);
    m.header().stamp().nanosec(stamp_nanosec);
    m.header().frame_id(frame_id);
    m.height(height);
    m.width(width);
    for (const Field& f : fields) {
      sensor_msgs::msg::PointField pf;
      pf.name(f.name);
      pf.offset(f.offset);
      pf.datatype(f.datatype);
      pf.count(f.count);
      m.fields().push_back(pf);
    }
    m.is_bigendian(big_endian);
    m.point_step(point_step);
    m.row_step(row_step);
    m.data(data);
    m.is_dense(false);
    return m;
  }

  std::int32_t stamp_sec = 1'700'000'000;
  std::uint32_t stamp_nanosec = 500'000'000;
  std::string frame_id = "lidar";
  std::uint32_t width;
  std::uint32_t height;
  std::uint32_t point_step;
  std::uint32_t row_step;
  bool big_endian;
  std::vector<Field> fields;
  std::vector<std::uint8_t> data;

 private:
  mutable std::vector<CloudFieldView> views_;
  mutable std::unique_ptr<std::uint8_t[]> exact_;
};

inline constexpr std::int64_t kStampNs = 1'700'000'000'500'000'000;

// x, y, z, intensity float32 at 0, 4, 8, 12; point_step 16.
inline std::vector<Field> XyziFields() {
  return {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"intensity", 12, kF32}};
}

}  // namespace voxtrav::input::test
