// RiskOutputStage: the infer thread's work after the network: post-processing of the RiskFrame
// (temporal fusion, then island removal; each can be switched off) and the two published forms.
//
// Risk cloud (sensor_msgs/PointCloud2; layout in stages.hpp): x, y, z FLOAT32 voxel centres in the
// odom frame, then one FLOAT32 risk per channel.
// Native risk map (voxtrav_msgs/msg/RiskMap, ddsidl/idl/voxtrav_msgs/msg/RiskMap.idl): the same
// voxels as int16 offsets from origin = the base's map voxel, and risks quantized to uint8
// (risk * 255 rounded half to even, clamped to [0, 1] first, NaN as 0); bounded, so Fast DDS may deliver it by data sharing. A frame with more
// voxels than RiskMap_Constants::MAX_VOXELS is not written (kBudgetExceeded, counted by the caller)
// while the cloud still is.
//
// Load / Plan / Run: Plan* allocate (tables, message capacities for the worst case); Postprocess
// and the Write* calls never allocate, lock or throw. Thread-safety: one owner thread.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/postprocess/fusion.hpp"
#include "voxtrav/runtime/postprocess/islands.hpp"
#include "voxtrav/runtime/postprocess/risk_frame.hpp"

namespace sensor_msgs::msg {
class PointCloud2;
}  // namespace sensor_msgs::msg
namespace voxtrav_msgs::msg {
class RiskMap;
}  // namespace voxtrav_msgs::msg

namespace voxtrav::pipeline {

class RiskOutputStage {
 public:
  // Plans fusion (when enabled in `config`: its table is the large part) and island removal
  // (always, so a reload can switch it on) for frames of up to max_voxels voxels of
  // `channel_names.size()` channels, and remembers the names and the odom frame. Allocates.
  Status Plan(const PipelineConfig& config, const std::vector<std::string>& channel_names,
              std::size_t max_voxels);
  // Sizes `msg` for a full frame. Allocates.
  void PlanCloud(sensor_msgs::msg::PointCloud2* msg) const;
  Status PlanRiskMap(voxtrav_msgs::msg::RiskMap* msg) const;

  // Fusion (if enabled) then island removal (if enabled), in place. Never allocates.
  void Postprocess(postprocess::RiskFrame* frame) noexcept;
  // Forgets the fused history (after a clock jump or a reset). Never allocates.
  void ResetFusion() noexcept;
  // A configuration reload: fusion and island removal on or off, with their tunables (fusion's
  // capacity is Plan's). kUnsupported, nothing changed, for fusion on when it was not planned.
  // Switching fusion on starts from an empty history. Never allocates; O(fusion capacity) when
  // fusion is switched on.
  Status Retune(const FusionConfig& fusion, const IslandConfig& islands) noexcept;

  // Writes the frame into a planned message. Never allocate.
  Status WriteCloud(const postprocess::RiskFrame& frame,
                    sensor_msgs::msg::PointCloud2* msg) const noexcept;
  Status WriteRiskMap(const postprocess::RiskFrame& frame, std::uint32_t index,
                      voxtrav_msgs::msg::RiskMap* msg) const noexcept;

  bool fusion_enabled() const noexcept { return fusion_on_; }
  bool fusion_planned() const noexcept { return fusion_planned_; }
  bool islands_enabled() const noexcept { return islands_on_; }
  const postprocess::FusionStats& fusion_stats() const noexcept { return fusion_.last_stats(); }
  const postprocess::IslandStats& island_stats() const noexcept { return islands_.last_stats(); }

 private:
  bool fusion_on_ = false;
  bool fusion_planned_ = false;
  bool islands_on_ = false;
  postprocess::TemporalFusion fusion_;
  postprocess::IslandFilter islands_;
  std::vector<std::string> channel_names_;
  std::string odom_frame_;
  std::size_t max_voxels_ = 0;
};

}  // namespace voxtrav::pipeline
