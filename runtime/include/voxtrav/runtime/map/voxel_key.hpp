// VoxelKey: a map voxel's integer index in the odometry frame, floor(p_odom / resolution) per
// axis (the voxel's centre is (key + 0.5) * resolution). The one key type of the map, the window
// and the risk frames. Plain value, header-only.
#pragma once

#include <cstdint>

namespace voxtrav::map {

struct VoxelKey {
  std::int32_t x = 0;
  std::int32_t y = 0;
  std::int32_t z = 0;
  friend bool operator==(const VoxelKey& a, const VoxelKey& b) noexcept {
    return a.x == b.x && a.y == b.y && a.z == b.z;
  }
  friend bool operator!=(const VoxelKey& a, const VoxelKey& b) noexcept { return !(a == b); }
  friend bool operator<(const VoxelKey& a, const VoxelKey& b) noexcept {
    if (a.x != b.x) return a.x < b.x;
    if (a.y != b.y) return a.y < b.y;
    return a.z < b.z;
  }
};

}  // namespace voxtrav::map
