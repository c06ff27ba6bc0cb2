// RiskEncoder: a post-processed RiskFrame into the two published forms.
//
// Risk cloud (sensor_msgs/PointCloud2, frame = the odom frame, unorganized, little-endian,
// dense): fields x, y, z FLOAT32 voxel centres (metres, odom; the map voxel each window cell
// samples, map/window.hpp), then one FLOAT32 risk per channel (risk = 1 - traversability in
// [0, 1]), named as the model's channels: "risk" for one channel, else "risk_<meaning>_<c>" with
// the model's arch.output.meaning (risk_orientation_0 .. 17). header.stamp = the window's base
// pose time (the newest pose when the sweep was assembled).
// Native risk map (voxtrav_msgs/msg/RiskMap, ddsidl/idl/voxtrav_msgs/msg/RiskMap.idl): the same
// voxels as int16 offsets from origin = the base's map voxel, and risks quantized to uint8; the
// layout and quantization are codecs/risk_map.hpp's (shared with the client's decoder); bounded,
// so Fast DDS may deliver it by data sharing. A frame with more voxels than RiskMap_Constants::MAX_VOXELS is not
// written (kBudgetExceeded, counted by the caller) while the cloud still is.
//
// Load / Plan / Run: Plan, PlanCloud and PlanRiskMap allocate (names, message capacities for the
// worst case); the Write* calls never allocate, lock or throw. Thread-safety: one owner thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/postprocess/risk_frame.hpp"

namespace sensor_msgs::msg {
class PointCloud2;
}  // namespace sensor_msgs::msg
namespace voxtrav_msgs::msg {
class RiskMap;
}  // namespace voxtrav_msgs::msg

namespace voxtrav::output {

class RiskEncoder {
 public:
  // Remembers the channel names (1 .. RiskMap MAX_CHANNELS, each at most 31 bytes), the odom
  // frame (at most 63 bytes) and the largest frame (max_voxels); kInvalidArgument otherwise, as
  // the native message's bounds require. Allocates.
  Status Plan(const std::vector<std::string>& channel_names, const std::string& odom_frame,
              std::size_t max_voxels);
  // Sizes `msg` for a full frame. Allocates.
  void PlanCloud(sensor_msgs::msg::PointCloud2* msg) const;
  Status PlanRiskMap(voxtrav_msgs::msg::RiskMap* msg) const;

  // Writes the frame into a planned message. Never allocate.
  Status WriteCloud(const postprocess::RiskFrame& frame,
                    sensor_msgs::msg::PointCloud2* msg) const noexcept;
  Status WriteRiskMap(const postprocess::RiskFrame& frame, std::uint32_t index,
                      voxtrav_msgs::msg::RiskMap* msg) const noexcept;

 private:
  std::vector<std::string> channel_names_;
  std::string odom_frame_;
  std::size_t max_voxels_ = 0;
};

}  // namespace voxtrav::output
