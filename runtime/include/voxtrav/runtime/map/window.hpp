// WindowExtractor: the occupied voxels of the network's input window, as sorted packed integer
// coordinates in a preallocated buffer.
//
// Window: kWindowNx x kWindowNy x kWindowNz = 80 x 80 x 40 cells of the map's resolution r
// (8 x 8 x 4 m at 0.1 m), centred on the robot base, rotated to the base's yaw about odom +z,
// z gravity-aligned (not rotated by roll or pitch). Cell (i, j, k): i along the base's heading
// (forward), j to its left, k up.
//
// Sampling convention (exact; training crops must do the same, in double precision):
//   b = p_odom_base / r                              (base position in voxel units)
//   u = i + 0.5 - kWindowNx / 2,  v = j + 0.5 - kWindowNy / 2
//   map voxel x = floor(b.x + cos(yaw) * u - sin(yaw) * v)
//   map voxel y = floor(b.y + sin(yaw) * u + cos(yaw) * v)
//   map voxel z = floor(b.z + 0.5 - kWindowNz / 2) + k
// i.e. each window cell centre, rotated into odom, samples the map voxel that contains it
// (nearest neighbour; z is an exact integer shift). The cell is occupied iff that voxel is
// occupied (known and log-odds >= threshold). Unknown and free voxels are not listed.
//
// Output: PackWindowCoord(i, j, k) = (i << 16) | (j << 8) | k for every occupied cell, strictly
// ascending (so sorted by i, then j, then k).
//
// Allocation: Plan allocates the buffer for the worst case (every cell occupied); Extract never
// allocates, locks or throws and runs a bounded loop (one pass over the 80 x 80 columns).
// Thread-safety: Extract only reads the map (const); one extractor per thread.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "voxtrav/common/status.hpp"
#include "voxtrav/common/window_geometry.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"

namespace voxtrav::map {

// The window's size in cells (common/window_geometry.hpp).
using voxtrav::kWindowCells;
using voxtrav::kWindowNx;
using voxtrav::kWindowNy;
using voxtrav::kWindowNz;

constexpr std::uint32_t PackWindowCoord(std::uint32_t i, std::uint32_t j,
                                        std::uint32_t k) noexcept {
  return (i << 16) | (j << 8) | k;
}
constexpr std::uint32_t WindowI(std::uint32_t packed) noexcept { return packed >> 16; }
constexpr std::uint32_t WindowJ(std::uint32_t packed) noexcept { return (packed >> 8) & 0xFF; }
constexpr std::uint32_t WindowK(std::uint32_t packed) noexcept { return packed & 0xFF; }

// The map voxel that window cell (i, j, k) samples (the convention above).
VoxelKey WindowCellVoxel(double resolution, const Eigen::Vector3d& p_odom_base, double yaw, int i,
                         int j, int k) noexcept;

class WindowExtractor {
 public:
  // Allocates the output buffer (kWindowCells entries). Allocates.
  Status Plan();

  // Extracts the occupied cells of the window at base position p_odom_base (metres, odom) and
  // yaw (radians about odom +z). kInvalidArgument if not planned, the map is not planned, or the
  // inputs are not finite. Never allocates.
  Status Extract(const OccupancyMap& map, const Eigen::Vector3d& p_odom_base, double yaw) noexcept;

  const std::uint32_t* data() const noexcept { return coords_.get(); }
  std::size_t size() const noexcept { return size_; }

 private:
  std::unique_ptr<std::uint32_t[]> coords_;
  std::size_t size_ = 0;
};

}  // namespace voxtrav::map
