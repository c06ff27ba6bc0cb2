// Test frames for the post-processing and encoder tests (tests/runtime/postprocess, output).
#pragma once

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>

#include "voxtrav/runtime/postprocess/risk_frame.hpp"

namespace voxtrav::postprocess {

inline constexpr double kRes = 0.1;
inline constexpr std::int64_t kSec = 1000000000;

// A frame around a base at (0, 0, 0.5) m, yaw 0: window cell (i, j, k) samples map voxel
// (i - 40, j - 40, k - 15), whose centre is ((i - 39.5) * 0.1, (j - 39.5) * 0.1, (k - 14.5) * 0.1).
class FrameBuilder {
 public:
  explicit FrameBuilder(int channels = 1, std::size_t capacity = 4096) {
    EXPECT_TRUE(frame.Plan(capacity, channels).ok());
    frame.resolution_m = kRes;
    frame.p_odom_base = Eigen::Vector3d(0.0, 0.0, 0.5);
  }
  // Adds cell (i, j, k) with the same risk in every channel.
  void Add(int i, int j, int k, float risk) {
    const std::int32_t n = frame.count++;
    frame.cells[n] = kernels::Coord{i, j, k};
    frame.keys[n] = VoxelKey{i - 40, j - 40, k - 15};
    for (int c = 0; c < frame.channels; ++c) frame.Risk(n, c) = risk;
  }
  // Index of cell (i, j, k), -1 if absent.
  std::int32_t Find(int i, int j, int k) const {
    for (std::int32_t n = 0; n < frame.count; ++n) {
      if (frame.cells[n] == kernels::Coord{i, j, k}) return n;
    }
    return -1;
  }
  RiskFrame frame;
};

}  // namespace voxtrav::postprocess
