// TemporalFusion: per-voxel risk filtered over successive risk frames, in the odometry frame.
//
// Theory of operation
//   A fixed-capacity open-addressing table maps a map voxel (VoxelKey) to its filtered risks, a
//   weight w and the time it was last refreshed. For each voxel of a new frame at time t:
//     dt = t - last;  w <- min(w * exp(-dt / time_constant), max_weight - 1)
//                                                     (dt < 0, a clock jump, or dt > max_age: w <- 0)
//     r_c <- (w * r_c + r_new_c) / (w + 1) for every channel;  w <- w + 1
//   i.e. the new frame always weighs at least 1 / max_weight (max_weight 1: no smoothing).
//   and the frame's risks are replaced by the filtered ones. A voxel seen once reports the raw
//   prediction; a voxel seen steadily converges to a weighted mean over about max_weight frames
//   (tau-limited), so single-frame flicker (a few noisy LiDAR returns flipping a voxel) is damped
//   while real changes come through within a few frames.
//   Entries not refreshed for max_age_s are stale: lookups treat them as absent and inserts reuse
//   them. Probing is linear and bounded (kMaxProbe slots); a voxel that finds neither its entry nor
//   a free slot within the bound passes through unfiltered and is counted (overflow).
//   A map voxel listed twice in one frame (the yaw-rotated window samples a few voxels with two
//   cells) is filtered once; its second occurrence reports the same value.
//   Keys are packed into 63 bits (21 bits per axis, two's complement): +-2^20 voxels = +-104 km at
//   0.1 m; a key outside that range also passes through and is counted.
//
// Load / Plan / Run: Plan allocates the table (capacity x (channels + 4) words); Apply and Reset
// never allocate and never throw; Apply does at most count x kMaxProbe probes, Reset is
// O(capacity). Thread-safety: one owner.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/postprocess/risk_frame.hpp"

namespace voxtrav::postprocess {

// Temporal fusion: per-voxel risk filtered over time in the odometry frame (fixed-capacity table).
//   w <- min(w * exp(-dt / time_constant_s), max_weight - 1);  r <- (w * r + r_new) / (w + 1);
//   w <- w + 1. Entries not refreshed for max_age_s are free for reuse.
struct FusionConfig {
  bool enabled = true;
  double time_constant_s = 0.5;   // how fast old evidence fades
  double max_weight = 4.0;        // the new frame weighs >= 1 / max_weight (1 = no smoothing)
  double max_age_s = 5.0;
  std::size_t capacity = 262144;  // voxels remembered (power of two)
};

struct FusionStats {
  std::uint64_t fused = 0;     // voxels combined with earlier evidence
  std::uint64_t fresh = 0;     // voxels without (live) earlier evidence
  std::uint64_t overflow = 0;  // voxels passed through: no slot within kMaxProbe or key too far
  std::uint64_t duplicates = 0;  // second occurrences of a voxel in the frame (same value)
};

class TemporalFusion {
 public:
  static constexpr int kMaxProbe = 32;

  // Allocates the table for `channels` risks per voxel. config.capacity must be a power of two.
  Status Plan(const FusionConfig& config, int channels);
  // Filters frame->risk in place (frame->pose_ns is the time). Never allocates.
  void Apply(RiskFrame* frame) noexcept;
  // Forgets everything (a clock jump, a map reset). Never allocates; O(capacity).
  void Reset() noexcept;
  // Takes time_constant_s, max_weight and max_age_s from `config` for the next Apply (a
  // configuration reload); the table (capacity) and its entries stay. Never allocates.
  void Retune(const FusionConfig& config) noexcept;

  const FusionStats& last_stats() const noexcept { return last_; }
  std::size_t capacity() const noexcept { return mask_ + 1; }

 private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};

  FusionConfig config_;
  int channels_ = 0;
  std::size_t mask_ = 0;
  std::unique_ptr<std::uint64_t[]> keys_;   // packed key or kEmpty
  std::unique_ptr<std::int64_t[]> last_ns_;
  std::unique_ptr<std::uint32_t[]> frame_of_;  // frame_ of the slot's last update
  std::uint32_t frame_ = 0;                    // Apply calls since Reset
  std::unique_ptr<float[]> weight_;
  std::unique_ptr<float[]> risk_;           // capacity x channels
  std::int64_t max_age_ns_ = 0;
  FusionStats last_;
};

}  // namespace voxtrav::postprocess
