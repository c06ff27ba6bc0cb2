#include "voxtrav/sim/lidar/pointcloud2.hpp"

#include <cmath>
#include <cstring>
#include <iterator>
#include <vector>

#include "voxtrav/codecs/pointcloud2.hpp"

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "PackPointCloud2 writes host-order bytes and declares is_bigendian = false"
#endif

namespace voxtrav::sim {

namespace {

using codecs::PointDatatype;
constexpr codecs::FieldSpec kFields[] = {
    {"x", kXyzirtOffsetX, PointDatatype::kFloat32},
    {"y", kXyzirtOffsetY, PointDatatype::kFloat32},
    {"z", kXyzirtOffsetZ, PointDatatype::kFloat32},
    {"intensity", kXyzirtOffsetIntensity, PointDatatype::kFloat32},
    {"ring", kXyzirtOffsetRing, PointDatatype::kUint16},
    {"timestamp", kXyzirtOffsetTimestamp, PointDatatype::kFloat64},
};

}  // namespace

Status PackPointCloud2(const SweepOutput& sweep, std::string_view frame_id,
                       sensor_msgs::msg::PointCloud2& msg) {
  const std::size_t n = static_cast<std::size_t>(sweep.height) * static_cast<std::size_t>(sweep.width);
  if (sweep.height <= 0 || sweep.width <= 0 || sweep.points.size() != n) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "pack cloud: sweep is {} x {} with {} points", sweep.height, sweep.width,
                         sweep.points.size());
  }
  const double stamp = sweep.t_start;
  if (!std::isfinite(stamp) || stamp < 0.0 || stamp >= 2147483647.0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "pack cloud: sweep start {} s is not a valid ROS time", stamp);
  }
  double sec = std::floor(stamp);
  double nsec = std::round((stamp - sec) * 1e9);
  if (nsec >= 1e9) {
    sec += 1.0;
    nsec -= 1e9;
  }
  msg.header().stamp().sec(static_cast<std::int32_t>(sec));
  msg.header().stamp().nanosec(static_cast<std::uint32_t>(nsec));
  msg.header().frame_id().assign(frame_id.data(), frame_id.size());

  codecs::SetFields(kFields, std::size(kFields), &msg);
  msg.height(static_cast<std::uint32_t>(sweep.height));
  msg.width(static_cast<std::uint32_t>(sweep.width));
  msg.is_bigendian(false);
  msg.point_step(kXyzirtPointStep);
  msg.row_step(kXyzirtPointStep * static_cast<std::uint32_t>(sweep.width));
  msg.is_dense(false);

  std::vector<std::uint8_t>& data = msg.data();
  data.resize(n * kXyzirtPointStep);
  std::uint8_t* dst = data.data();
  for (std::size_t i = 0; i < n; ++i, dst += kXyzirtPointStep) {
    const LidarPoint& p = sweep.points[i];
    std::memset(dst, 0, kXyzirtPointStep);
    std::memcpy(dst + kXyzirtOffsetX, &p.x, 4);
    std::memcpy(dst + kXyzirtOffsetY, &p.y, 4);
    std::memcpy(dst + kXyzirtOffsetZ, &p.z, 4);
    std::memcpy(dst + kXyzirtOffsetIntensity, &p.intensity, 4);
    std::memcpy(dst + kXyzirtOffsetRing, &p.ring, 2);
    std::memcpy(dst + kXyzirtOffsetTimestamp, &p.timestamp, 8);
  }
  return Status::Ok();
}

}  // namespace voxtrav::sim
