// Packing a simulated sweep into sensor_msgs::msg::PointCloud2 with the RoboSense rslidar_sdk
// XYZIRT layout (little endian, point_step 32 bytes):
//   x         offset  0  FLOAT32   sensor frame at the firing time, metres (NaN: no return)
//   y         offset  4  FLOAT32
//   z         offset  8  FLOAT32
//   intensity offset 16  FLOAT32
//   ring      offset 20  UINT16    beam index
//   timestamp offset 24  FLOAT64   firing time, absolute seconds
// Bytes 12..15 and 22..23 are zero padding. The cloud is organized: height = beams, width =
// azimuth steps, row_step = point_step * width, is_dense = false (it holds NaN points).
// header.stamp = the sweep's start time; header.frame_id = the given frame (the mount's frame_id).
//
// Allocation: the message's data, fields and frame_id buffers are reused; once the message has
// been packed with a sweep of the same size and a frame_id no longer than before, PackPointCloud2
// does not allocate. Thread-safety: distinct messages may be packed concurrently.
#pragma once

#include <cstdint>
#include <string_view>

#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"

namespace voxtrav::sim {

inline constexpr std::uint32_t kXyzirtPointStep = 32;
inline constexpr std::uint32_t kXyzirtOffsetX = 0;
inline constexpr std::uint32_t kXyzirtOffsetY = 4;
inline constexpr std::uint32_t kXyzirtOffsetZ = 8;
inline constexpr std::uint32_t kXyzirtOffsetIntensity = 16;
inline constexpr std::uint32_t kXyzirtOffsetRing = 20;
inline constexpr std::uint32_t kXyzirtOffsetTimestamp = 24;

// Fails with kInvalidArgument if the sweep is empty or its buffers are inconsistent, or the stamp
// is outside builtin_interfaces/Time's range.
Status PackPointCloud2(const SweepOutput& sweep, std::string_view frame_id,
                       sensor_msgs::msg::PointCloud2& msg);

}  // namespace voxtrav::sim
