// RiskMap: one decoded voxtrav risk map, for planners and other consumers of the daemon's output.
//
// Theory of operation
//   The daemon publishes the same content twice: as the risk PointCloud2 (/voxtrav/risk; layout in
//   runtime/include/voxtrav/runtime/pipeline/stages.hpp) and as the compact voxtrav_msgs/RiskMap
//   (/voxtrav/risk_map; ddsidl/idl/voxtrav_msgs/msg/RiskMap.idl). Both decode into the same value:
//     - header: frame_id (the odometry frame), stamp_ns, resolution_m, base pose (x, y, z, yaw of
//       T_odom_base at the stamp; NaN when the source does not carry it, i.e. PointCloud2),
//       channel names (e.g. "risk", or "risk_orientation_0" .. "risk_orientation_17");
//     - per voxel i: the centre position (float metres in frame_id), the integer map voxel index
//       floor(centre / resolution_m), risk per channel in [0, 1] (risk = 1 - traversability) and
//       the minimum risk over channels;
//     - a hash index from map voxel index to i, built while decoding.
//   Duplicates: the daemon's window is rotated by the base yaw, so two window cells may sample the
//   same map voxel and both appear in the message. Decoding merges them into one voxel whose risk
//   is the per-channel MAXIMUM (the conservative choice for a planner); merged_duplicates() counts
//   them. Voxels keep the order of their first occurrence in the message.
//
// Load / Plan / Run
//   Plan   RiskMap::Plan(max_voxels, max_channels) allocates every array for the budget (positions,
//          indices, risks, the hash table). The only allocation a RiskMap ever makes.
//   Run    DecodeRiskCloud / DecodeRiskMap validate the whole message, then fill a planned map.
//          They never allocate, never throw, never read outside the message's buffers, and run
//          loops bounded by the (validated) message size. Input that is malformed or over budget
//          returns a Status naming the field, point or number at fault (and, optionally, a
//          RiskDecodeError) and leaves the map empty (size() == 0).
//   Queries (risk, MinRisk, Find, ...) are const, noexcept and allocation-free.
//
// Thread-safety: a RiskMap is a value; one thread may decode into it, any number may read it
// concurrently when nobody decodes. Not copyable (a copy would allocate); movable and swappable
// (swap exchanges buffers, never allocates), e.g. to keep the last good map while decoding the next.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <string_view>
#include <utility>

#include "voxtrav/codecs/pointcloud2.hpp"
#include "voxtrav/codecs/risk_map.hpp"
#include "voxtrav/common/status.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

namespace sensor_msgs::msg {
class PointCloud2;
}  // namespace sensor_msgs::msg

namespace voxtrav::client {

// The native message's bounds and the map voxel index (codecs/risk_map.hpp).
inline constexpr std::size_t kMaxChannels = codecs::kRiskMapMaxChannels;
inline constexpr std::size_t kMaxChannelName = codecs::kRiskMapMaxChannelName;
inline constexpr std::size_t kMaxFrameId = codecs::kRiskMapMaxFrameId;
inline constexpr std::size_t kNativeMaxVoxels = codecs::kRiskMapMaxVoxels;
inline constexpr std::size_t kMaxPlanVoxels = 1u << 22;  // largest budget Plan accepts
inline constexpr std::size_t kMaxCloudFields = 64;       // fields a risk cloud may declare
using codecs::VoxelIndex;
// Why a message was rejected, shared with the native map's validation (codecs/risk_map.hpp).
using codecs::RiskDecodeError;
using codecs::RiskDecodeErrorName;

// T_odom_base at the map's stamp: metres in frame_id, yaw in radians about +z. NaN when unknown.
struct BasePose {
  float x = std::numeric_limits<float>::quiet_NaN();
  float y = std::numeric_limits<float>::quiet_NaN();
  float z = std::numeric_limits<float>::quiet_NaN();
  float yaw = std::numeric_limits<float>::quiet_NaN();
  bool known() const noexcept {
    return !std::isnan(x) && !std::isnan(y) && !std::isnan(z) && !std::isnan(yaw);
  }
  Eigen::Vector3f position() const noexcept { return {x, y, z}; }
};

enum class RiskSource : std::uint8_t {
  kNone = 0,     // empty / nothing decoded yet / the last decode failed
  kRiskMap,      // voxtrav_msgs/msg/RiskMap
  kPointCloud2,  // the risk sensor_msgs/msg/PointCloud2
};

// What a risk PointCloud2 does not carry and the decoder must be told.
struct RiskCloudOptions {
  float resolution_m = 0.1f;  // the daemon's map.resolution_m
  // Largest accepted |p / resolution_m - (floor(p / resolution_m) + 0.5)| per axis, in voxels:
  // every point must be a voxel centre (this catches a wrong resolution_m). In [0, 0.5); 0.5 or
  // more disables the check.
  float centre_tolerance = 0.1f;
};

class RiskMap {
 public:
  RiskMap() = default;
  RiskMap(RiskMap&&) noexcept = default;
  RiskMap& operator=(RiskMap&&) noexcept = default;
  RiskMap(const RiskMap&) = delete;
  RiskMap& operator=(const RiskMap&) = delete;

  // Plan: sizes every buffer for up to `max_voxels` voxels (1 .. kMaxPlanVoxels) of up to
  // `max_channels` channels (1 .. kMaxChannels). Allocates (about 40 + 4 * max_channels bytes per
  // voxel). Re-planning discards the content. kInvalidArgument for out-of-range budgets.
  Status Plan(std::size_t max_voxels, std::size_t max_channels);
  bool planned() const noexcept { return max_voxels_ != 0; }
  std::size_t max_voxels() const noexcept { return max_voxels_; }
  std::size_t max_channels() const noexcept { return max_channels_; }

  // Empties the map (keeps the buffers). Never allocates.
  void Clear() noexcept;
  // Exchanges content and buffers with `other`. Never allocates.
  void swap(RiskMap& other) noexcept;

  // Header.
  RiskSource source() const noexcept { return source_; }
  std::string_view frame_id() const noexcept { return {frame_id_, frame_id_size_}; }
  std::int64_t stamp_ns() const noexcept { return stamp_ns_; }  // ns since the Unix epoch
  // voxtrav_msgs RiskMap.index (maps the daemon published before this one); 0 for PointCloud2.
  std::uint32_t sequence() const noexcept { return sequence_; }
  float resolution_m() const noexcept { return resolution_m_; }
  const BasePose& base() const noexcept { return base_; }
  std::size_t channel_count() const noexcept { return channel_count_; }
  // Name of channel c < channel_count(); the view lives as long as the map's content.
  std::string_view channel_name(std::size_t c) const noexcept {
    return {channel_names_[c].text, channel_names_[c].size};
  }
  // Voxels the message listed twice or more (merged, see the top of this file).
  std::size_t merged_duplicates() const noexcept { return merged_duplicates_; }

  // Voxels. i < size(); c < channel_count(). Undefined for out-of-range arguments (asserted).
  std::size_t size() const noexcept { return size_; }
  bool empty() const noexcept { return size_ == 0; }
  const Eigen::Vector3f& position(std::size_t i) const noexcept;  // centre, metres, frame_id
  const VoxelIndex& index(std::size_t i) const noexcept;
  float risk(std::size_t i, std::size_t c) const noexcept;
  const float* risks(std::size_t i) const noexcept;  // channel_count() values
  float MinRisk(std::size_t i) const noexcept;        // over channels, precomputed
  // T = 1 - risk: of channel c, and of the best channel (1 - MinRisk(i)).
  float Traversability(std::size_t i, std::size_t c) const noexcept { return 1.0f - risk(i, c); }
  float Traversability(std::size_t i) const noexcept { return 1.0f - MinRisk(i); }

  // Lookup by map voxel index: the voxel's i, or -1. O(1) expected (open addressing, load <= 1/2).
  std::ptrdiff_t Find(const VoxelIndex& key) const noexcept;
  // The map voxel index containing point p (metres, frame_id): floor(p / resolution_m). Saturates
  // at the int32 range; NaN maps to INT32_MIN.
  VoxelIndex IndexOf(const Eigen::Vector3f& p) const noexcept;
  // Find(IndexOf(p)).
  std::ptrdiff_t FindContaining(const Eigen::Vector3f& p) const noexcept { return Find(IndexOf(p)); }

  // Voxels with MinRisk(i) < threshold, and their share of size() (0 for an empty map).
  std::size_t CountTraversable(float threshold = 0.5f) const noexcept;
  double FractionTraversable(float threshold = 0.5f) const noexcept;

 private:
  friend Status DecodeRiskCloud(const codecs::CloudView& cloud, const RiskCloudOptions& options,
                                RiskMap* out, RiskDecodeError* error) noexcept;
  friend Status DecodeRiskMap(const voxtrav_msgs::msg::RiskMap& msg, RiskMap* out,
                              RiskDecodeError* error) noexcept;

  struct Name {
    char text[kMaxChannelName + 1] = {};
    std::size_t size = 0;
  };
  struct Slot {
    VoxelIndex key;
    std::uint32_t generation = 0;  // slot is used iff generation == generation_
    std::int32_t voxel = -1;
  };

  // Decoding helpers (the friends above): start a decode, then add voxels. Never allocate.
  void Begin(RiskSource source) noexcept;
  void SetName(std::size_t c, std::string_view name) noexcept;
  void SetFrameId(std::string_view frame_id) noexcept;
  // Adds voxel `key` with channel_count_ risks, or merges it into an existing one (per-channel max).
  void AddVoxel(const VoxelIndex& key, const Eigen::Vector3f& position, const float* risks) noexcept;

  std::size_t max_voxels_ = 0;
  std::size_t max_channels_ = 0;
  std::size_t table_mask_ = 0;
  std::uint32_t generation_ = 0;

  RiskSource source_ = RiskSource::kNone;
  char frame_id_[kMaxFrameId + 1] = {};
  std::size_t frame_id_size_ = 0;
  std::int64_t stamp_ns_ = 0;
  std::uint32_t sequence_ = 0;
  float resolution_m_ = 0.0f;
  BasePose base_;
  std::size_t channel_count_ = 0;
  Name channel_names_[kMaxChannels];
  std::size_t size_ = 0;
  std::size_t merged_duplicates_ = 0;

  std::unique_ptr<Eigen::Vector3f[]> positions_;
  std::unique_ptr<VoxelIndex[]> indices_;
  std::unique_ptr<float[]> risks_;     // size_ * channel_count_, voxel-major
  std::unique_ptr<float[]> min_risk_;
  std::unique_ptr<Slot[]> table_;      // table_mask_ + 1 slots
};

// Decodes a risk PointCloud2: fields x, y, z then one per channel, all FLOAT32 with count 1, at
// any non-overlapping offsets inside point_step; channel fields named "risk" (the only channel) or
// "risk_<meaning>_<c>" with c = 0, 1, ... in field order and one <meaning>; no other fields.
// Organized or not, either endianness (byte-swapped as needed). Every point must be finite, a
// voxel centre at options.resolution_m, with risks in [0, 1]. Into a planned map; see the top of
// this file for the contract. `error`, when not null, receives the reason (kNone on success).
Status DecodeRiskCloud(const codecs::CloudView& cloud, const RiskCloudOptions& options, RiskMap* out,
                       RiskDecodeError* error = nullptr) noexcept;
// Forwards to the view overload, borrowing the message's fields and data.
Status DecodeRiskCloud(const sensor_msgs::msg::PointCloud2& cloud, const RiskCloudOptions& options,
                       RiskMap* out, RiskDecodeError* error = nullptr) noexcept;

// Decodes a voxtrav_msgs/RiskMap validated by codecs::ValidateRiskMap for the planned budget
// (channel_count in 1 .. planned channels and equal to channel_names.size(), names non-empty and
// distinct, voxels.size() <= planned voxels, risk.size() == voxels.size() * channel_count,
// resolution_m finite > 0, base pose all finite or all NaN (unknown), origin + voxel within
// int32). Risk = codecs::DequantizeRisk(byte) = byte / 255.
Status DecodeRiskMap(const voxtrav_msgs::msg::RiskMap& msg, RiskMap* out,
                     RiskDecodeError* error = nullptr) noexcept;

// Whether a cloud's field table is the risk layout (x, y, z and at least one field named "risk"
// or "risk_*", nothing else). Only names are looked at; DecodeRiskCloud validates the rest.
// Never allocates.
bool IsRiskCloudLayout(const sensor_msgs::msg::PointCloud2& cloud) noexcept;

}  // namespace voxtrav::client
