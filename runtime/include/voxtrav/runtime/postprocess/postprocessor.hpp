// Postprocessor: the infer thread's work on a RiskFrame between the network and the encoders
// (output/risk_encoder.hpp): temporal fusion, then island removal; each can be switched off, and
// both retuned by a configuration reload.
//
// Load / Plan / Run: Plan allocates (fusion's table is the large part; island removal is always
// planned, so a reload can switch it on); Apply, ResetFusion and Retune never allocate, lock or
// throw. Thread-safety: one owner thread.
#pragma once

#include <cstddef>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/postprocess/fusion.hpp"
#include "voxtrav/runtime/postprocess/islands.hpp"
#include "voxtrav/runtime/postprocess/risk_frame.hpp"

namespace voxtrav::postprocess {

class Postprocessor {
 public:
  // Plans fusion (when fusion.enabled) for `channels` risks per voxel and island removal for
  // frames of up to max_voxels voxels. Allocates.
  Status Plan(const FusionConfig& fusion, const IslandConfig& islands, int channels,
              std::size_t max_voxels);

  // Fusion (if enabled) then island removal (if enabled), in place. Never allocates.
  void Apply(RiskFrame* frame) noexcept;
  // Forgets the fused history (after a clock jump or a reset). Never allocates.
  void ResetFusion() noexcept;
  // A configuration reload: fusion and island removal on or off, with their tunables (fusion's
  // capacity is Plan's). kUnsupported, nothing changed, for fusion on when it was not planned.
  // Switching fusion on starts from an empty history. Never allocates; O(fusion capacity) when
  // fusion is switched on.
  Status Retune(const FusionConfig& fusion, const IslandConfig& islands) noexcept;

  bool fusion_enabled() const noexcept { return fusion_on_; }
  bool fusion_planned() const noexcept { return fusion_planned_; }
  bool islands_enabled() const noexcept { return islands_on_; }
  const FusionStats& fusion_stats() const noexcept { return fusion_.last_stats(); }
  const IslandStats& island_stats() const noexcept { return islands_.last_stats(); }

 private:
  bool fusion_on_ = false;
  bool fusion_planned_ = false;
  bool islands_on_ = false;
  TemporalFusion fusion_;
  IslandFilter islands_;
};

}  // namespace voxtrav::postprocess
