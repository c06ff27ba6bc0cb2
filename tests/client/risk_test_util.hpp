// Builders of risk messages for the client tests: a risk PointCloud2 (as the daemon lays it out, or
// with any field table) and a voxtrav_msgs/RiskMap. Test-only; allocates freely.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/client/risk_map.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

namespace voxtrav::client::test {

struct FieldSpec {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 7;
  std::uint32_t count = 1;
};

// A cloud in plain vectors, so tests can break any part of it before decoding.
struct CloudSpec {
  std::int32_t sec = 1700000000;
  std::uint32_t nanosec = 123456789;
  std::string frame_id = "odom";
  std::uint32_t width = 0;
  std::uint32_t height = 1;
  std::uint32_t point_step = 0;
  std::uint32_t row_step = 0;
  bool big_endian = false;
  std::vector<FieldSpec> fields;
  std::vector<std::uint8_t> data;
  std::vector<codecs::CloudFieldView> views;  // filled by View()

  // Borrows this spec; valid while it lives and is not modified.
  codecs::CloudView View() {
    views.clear();
    for (const FieldSpec& f : fields) views.push_back({f.name, f.offset, f.datatype, f.count});
    codecs::CloudView v;
    v.stamp_sec = sec;
    v.stamp_nanosec = nanosec;
    v.frame_id = frame_id;
    v.width = width;
    v.height = height;
    v.fields = views.data();
    v.field_count = views.size();
    v.is_bigendian = big_endian;
    v.point_step = point_step;
    v.row_step = row_step;
    v.data = data.empty() ? nullptr : data.data();
    v.data_size = data.size();
    return v;
  }

  sensor_msgs::msg::PointCloud2 Message() const {
    sensor_msgs::msg::PointCloud2 m;
    m.header().frame_id(frame_id);
    m.header().stamp().sec(sec);
    m.header().stamp().nanosec(nanosec);
    m.width(width);
    m.height(height);
    m.point_step(point_step);
    m.row_step(row_step);
    m.is_bigendian(big_endian);
    m.is_dense(true);
    for (const FieldSpec& f : fields) {
      sensor_msgs::msg::PointField pf;
      pf.name(f.name);
      pf.offset(f.offset);
      pf.datatype(f.datatype);
      pf.count(f.count);
      m.fields().push_back(pf);
    }
    m.data(data);
    return m;
  }

  // Writes float v at point n, field k (in the spec's byte order).
  void SetFloat(std::size_t n, std::size_t k, float v) {
    const std::size_t row = n / width;
    const std::size_t col = n % width;
    std::uint32_t u;
    std::memcpy(&u, &v, 4);
    if (big_endian) u = __builtin_bswap32(u);
    std::memcpy(&data[row * row_step + col * point_step + fields[k].offset], &u, 4);
  }
};

struct TestVoxel {
  std::int32_t x, y, z;
  std::vector<float> risk;
};

inline std::vector<std::string> ChannelNames(std::size_t channels) {
  if (channels == 1) return {"risk"};
  std::vector<std::string> names;
  for (std::size_t c = 0; c < channels; ++c) names.push_back("risk_orientation_" + std::to_string(c));
  return names;
}

// The daemon's layout: x, y, z, channels, packed, unorganized, little endian, voxel centres.
inline CloudSpec MakeRiskCloud(const std::vector<TestVoxel>& voxels, std::size_t channels,
                               float resolution = 0.1f) {
  CloudSpec s;
  std::uint32_t offset = 0;
  for (const char* n : {"x", "y", "z"}) {
    s.fields.push_back({n, offset, 7, 1});
    offset += 4;
  }
  for (const std::string& n : ChannelNames(channels)) {
    s.fields.push_back({n, offset, 7, 1});
    offset += 4;
  }
  s.point_step = offset;
  s.width = static_cast<std::uint32_t>(voxels.size());
  s.row_step = s.point_step * s.width;
  s.data.assign(std::size_t{s.row_step} * s.height, 0);
  for (std::size_t n = 0; n < voxels.size(); ++n) {
    const TestVoxel& v = voxels[n];
    s.SetFloat(n, 0, static_cast<float>((v.x + 0.5) * resolution));
    s.SetFloat(n, 1, static_cast<float>((v.y + 0.5) * resolution));
    s.SetFloat(n, 2, static_cast<float>((v.z + 0.5) * resolution));
    for (std::size_t c = 0; c < channels; ++c) s.SetFloat(n, 3 + c, v.risk[c]);
  }
  return s;
}

struct NativeVoxel {
  std::int16_t x, y, z;
  std::vector<std::uint8_t> risk;
};

inline voxtrav_msgs::msg::RiskMap MakeNativeMap(const std::vector<NativeVoxel>& voxels,
                                                std::size_t channels, float resolution = 0.1f) {
  voxtrav_msgs::msg::RiskMap m;
  m.stamp().sec(1700000001);
  m.stamp().nanosec(500);
  m.frame_id("odom");
  m.index(7);
  m.resolution_m(resolution);
  m.origin_x(-40);
  m.origin_y(-40);
  m.origin_z(-20);
  m.base_x(0.25f);
  m.base_y(-0.5f);
  m.base_z(0.6f);
  m.base_yaw(0.3f);
  m.channel_count(static_cast<std::uint8_t>(channels));
  for (const std::string& n : ChannelNames(channels)) m.channel_names().push_back(n.c_str());
  for (const NativeVoxel& v : voxels) {
    voxtrav_msgs::msg::RiskVoxel rv;
    rv.x(v.x);
    rv.y(v.y);
    rv.z(v.z);
    m.voxels().push_back(rv);
    for (std::size_t c = 0; c < channels; ++c) m.risk().push_back(v.risk[c]);
  }
  return m;
}

}  // namespace voxtrav::client::test
