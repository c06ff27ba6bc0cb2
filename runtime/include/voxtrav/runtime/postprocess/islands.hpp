// IslandFilter: removes traversable islands, i.e. voxels predicted traversable that the robot
// cannot reach from where it stands without crossing non-traversable space.
//
// Theory of operation
//   Traversable: a voxel whose lowest channel risk is below config.traversable_risk. Seeds: the
//   traversable voxels of the frame within seed_radius_m (horizontally) of the base and between
//   seed_below_m below the base and the base height, i.e. the ground the robot stands on. A
//   breadth-first flood fill from the seeds over the 26-neighbourhood of window cells, through
//   traversable voxels only, marks what is connected; every traversable voxel it does not reach
//   (a tabletop, a roof, a ledge seen through a window) gets risk 1 in all channels. A frame with
//   no seed (the robot's footprint unseen, e.g. at start-up) is left unchanged and counted.
//   The fill runs on a dense index of the 80 x 80 x 40 window (voxel number per cell, -1 empty)
//   that is set and cleared only at the frame's own cells, so a frame costs O(26 x count).
//
// Load / Plan / Run: Plan allocates the dense index and the queue; Apply never allocates, never
// throws, visits each voxel at most once. Thread-safety: one owner thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/postprocess/risk_frame.hpp"

namespace voxtrav::postprocess {

// Removal of traversable islands: voxels predicted traversable that no 26-connected path of
// traversable voxels links to the robot's footprint are reported as not traversable (risk 1).
struct IslandConfig {
  bool enabled = true;
  double traversable_risk = 0.5;  // a voxel is traversable when its lowest channel risk is below
  double seed_radius_m = 0.6;     // traversable voxels this close (horizontally) to the base seed
  double seed_below_m = 1.2;      // ... and at most this far below the base (metres)
};

struct IslandStats {
  std::int32_t seeds = 0;
  std::int32_t connected = 0;  // traversable voxels reached (seeds included)
  std::int32_t removed = 0;    // traversable voxels set to risk 1
  bool no_seed = false;
};

class IslandFilter {
 public:
  // Allocates for frames of up to max_voxels voxels.
  Status Plan(const IslandConfig& config, std::size_t max_voxels);
  // Never allocates. Frame cells must lie inside the window (the network's output does).
  void Apply(RiskFrame* frame) noexcept;
  // Takes traversable_risk, seed_radius_m and seed_below_m from `config` for the next Apply (a
  // configuration reload). Never allocates.
  void Retune(const IslandConfig& config) noexcept { config_ = config; }

  const IslandStats& last_stats() const noexcept { return last_; }

 private:
  IslandConfig config_;
  std::size_t max_voxels_ = 0;
  std::unique_ptr<std::int32_t[]> index_;   // window cell -> voxel number, -1 = none
  std::unique_ptr<std::int32_t[]> queue_;   // BFS queue of voxel numbers
  std::unique_ptr<std::uint8_t[]> state_;   // per voxel: 0 blocked, 1 traversable, 2 reached
  IslandStats last_;
};

}  // namespace voxtrav::postprocess
