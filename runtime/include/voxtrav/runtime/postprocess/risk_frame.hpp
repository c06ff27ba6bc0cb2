// RiskFrame: one network output in the pipeline's own form, between inference and the writers.
//
// For every kept voxel i (count of them): its window cell (the network's grid, window.hpp), its map
// voxel index in the odometry frame (the voxel the cell samples: centre = (key + 0.5) * resolution)
// and one risk per output channel (risk = 1 - traversability, in [0, 1]). The post-processing steps
// (fusion.hpp, islands.hpp) rewrite the risks in place; the encoders (output/risk_encoder.hpp) turn
// the frame into the PointCloud2 and the native RiskMap.
//
// Load / Plan / Run: Plan allocates for `capacity` voxels x `channels`; everything else is plain
// access and never allocates. Thread-safety: one owner thread.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <memory>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/coords.hpp"
#include "voxtrav/runtime/map/voxel_key.hpp"

namespace voxtrav::postprocess {

using map::VoxelKey;  // map/voxel_key.hpp

struct RiskFrame {
  std::size_t capacity = 0;  // voxels planned
  int channels = 0;          // risks per voxel (the model's output channels)
  std::int32_t count = 0;    // voxels in this frame
  std::unique_ptr<kernels::Coord[]> cells;  // window cells, ascending (the network's order)
  std::unique_ptr<VoxelKey[]> keys;         // map voxel of each cell
  std::unique_ptr<float[]> risk;            // count x channels, row-major

  // Where and when: the window's base pose (T_odom_base at pose_ns, yaw only).
  double resolution_m = 0.1;
  std::int64_t pose_ns = 0;
  Eigen::Vector3d p_odom_base = Eigen::Vector3d::Zero();  // metres, odom
  double yaw = 0.0;                                        // radians about odom +z

  // Allocates. kInvalidArgument for channels outside 1..255 or capacity 0.
  Status Plan(std::size_t max_voxels, int channel_count);

  float& Risk(std::int32_t i, int c) noexcept {
    return risk[static_cast<std::size_t>(i) * static_cast<std::size_t>(channels) +
                static_cast<std::size_t>(c)];
  }
  float Risk(std::int32_t i, int c) const noexcept {
    return risk[static_cast<std::size_t>(i) * static_cast<std::size_t>(channels) +
                static_cast<std::size_t>(c)];
  }
  // The lowest risk over the channels (the voxel's risk for the best channel: for an orientation
  // model, the best heading).
  float MinRisk(std::int32_t i) const noexcept {
    float r = Risk(i, 0);
    for (int c = 1; c < channels; ++c) r = Risk(i, c) < r ? Risk(i, c) : r;
    return r;
  }
  // Centre of voxel i in the odometry frame, metres.
  Eigen::Vector3d Centre(std::int32_t i) const noexcept {
    const VoxelKey& k = keys[i];
    return Eigen::Vector3d(k.x + 0.5, k.y + 0.5, k.z + 0.5) * resolution_m;
  }
};

}  // namespace voxtrav::postprocess
