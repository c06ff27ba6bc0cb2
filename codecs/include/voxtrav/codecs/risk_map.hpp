// voxtrav_msgs/msg/RiskMap (ddsidl/idl/voxtrav_msgs/msg/RiskMap.idl) as both sides of the wire see
// it: the message's bounds, the risk quantization, the encoder's pieces (runtime
// output/risk_encoder.hpp) and the decoder's validation (client/risk_map.hpp), so that the daemon
// and its consumers share one definition of the layout.
//
// Layout: voxel v is map voxel index origin + (v.x, v.y, v.z) (int16 offsets), its centre
// ((origin + v) + 0.5) * resolution_m metres in frame_id (the odometry frame); origin is the map
// voxel of the base position, floor(base / resolution_m). risk[v * channel_count + c] is channel
// c's risk (1 - traversability) quantized to uint8: risk * 255 rounded half to even, clamped to
// [0, 1] first, NaN as 0; decoded as byte / 255.
//
// Allocation: ReserveRiskMap and PlanRiskMapNames allocate; every other function never allocates,
// never throws and reads only inside the message's sequences. Thread-safety: plain functions on the
// caller's objects.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

namespace voxtrav::codecs {

// The message's bounds, from the generated type.
inline constexpr std::size_t kRiskMapMaxVoxels = voxtrav_msgs::msg::RiskMap_Constants::MAX_VOXELS;
inline constexpr std::size_t kRiskMapMaxChannels =
    voxtrav_msgs::msg::RiskMap_Constants::MAX_CHANNELS;
// Bytes of a channel name and of frame_id: the IDL's string<31> and string<63>.
inline constexpr std::size_t kRiskMapMaxChannelName = std::decay_t<decltype(
    std::declval<const voxtrav_msgs::msg::RiskMap&>().channel_names())>::value_type::max_size;
inline constexpr std::size_t kRiskMapMaxFrameId =
    std::decay_t<decltype(std::declval<const voxtrav_msgs::msg::RiskMap&>().frame_id())>::max_size;

// Integer map voxel index: floor(p / resolution_m) of any point p inside the voxel.
struct VoxelIndex {
  std::int32_t x = 0;
  std::int32_t y = 0;
  std::int32_t z = 0;
  friend bool operator==(const VoxelIndex& a, const VoxelIndex& b) noexcept {
    return a.x == b.x && a.y == b.y && a.z == b.z;
  }
  friend bool operator!=(const VoxelIndex& a, const VoxelIndex& b) noexcept { return !(a == b); }
};

// Why a risk message (this native map, or the risk PointCloud2 the client also decodes) was
// rejected. Names are stable (RiskDecodeErrorName).
enum class RiskDecodeError : std::uint8_t {
  kNone = 0,
  kNotPlanned,            // null output map, or a map that was never planned
  kInvalidOptions,        // RiskCloudOptions out of range
  kInvalidView,           // null data / fields pointer with a non-zero size
  kInvalidStamp,          // stamp nanosec >= 1e9
  kFrameIdTooLong,        // frame_id longer than kRiskMapMaxFrameId
  kInvalidResolution,     // resolution_m not finite and > 0
  kTooManyFields,         // more than the decoder's field limit
  kUnexpectedField,       // a field other than x, y, z, risk, risk_*
  kDuplicateName,         // a field or channel name appears twice
  kBadChannelName,        // empty, too long, or not "risk" / "risk_<meaning>_<c>"
  kMissingXyz,            // no x, y or z field
  kNoChannels,            // no risk channel
  kTooManyChannels,       // more channels than planned for (or than kRiskMapMaxChannels)
  kChannelCountMismatch,  // RiskMap.channel_count != channel_names.size()
  kBadDatatype,           // a field that is not FLOAT32
  kBadCount,              // a field whose count is not 1
  kFieldOutsidePoint,     // offset + 4 > point_step
  kOverlappingFields,     // two fields share bytes
  kZeroPointStep,         // point_step == 0
  kPointCountOverflow,    // width * height does not fit in uint32
  kOverBudget,            // more voxels than planned for
  kRowStepTooSmall,       // row_step < point_step * width
  kDataSizeMismatch,      // data size != row_step * height
  kRiskSizeMismatch,      // RiskMap.risk.size() != voxels.size() * channel_count
  kInvalidBasePose,       // base pose partly NaN, or infinite
  kNonFinite,             // a coordinate or a risk is NaN / Inf
  kRiskOutOfRange,        // a risk outside [0, 1]
  kNotVoxelCentre,        // a point that is not a voxel centre at the given resolution
  kIndexOutOfRange,       // a voxel index that does not fit in int32
  kCount                  // number of values; not an error
};

// Stable lowercase name, e.g. "data_size_mismatch". Never null.
const char* RiskDecodeErrorName(RiskDecodeError error) noexcept;

// ---- risk values ---------------------------------------------------------------------------------

// risk in [0, 1] -> byte: NaN and negatives 0, above 1 255, else risk * 255 rounded half to even
// (in the current rounding mode, round-to-nearest by default).
std::uint8_t QuantizeRisk(float risk) noexcept;
inline float DequantizeRisk(std::uint8_t q) noexcept { return static_cast<float>(q) / 255.0f; }

// ---- encoding ------------------------------------------------------------------------------------

// Whether a model's channel names (1 .. kRiskMapMaxChannels, each at most kRiskMapMaxChannelName
// bytes) and the odom frame (at most kRiskMapMaxFrameId bytes) fit the message;
// kInvalidArgument naming the one that does not. Never allocates.
[[nodiscard]] Status CheckRiskMapLayout(const std::vector<std::string>& channel_names,
                                        std::string_view frame_id) noexcept;

// Reserves `msg`'s sequences for min(max_voxels, kRiskMapMaxVoxels) voxels of `channels` channels
// (and `channels` names), so that decoding into or encoding into it does not allocate. Allocates.
void ReserveRiskMap(std::size_t max_voxels, std::size_t channels, voxtrav_msgs::msg::RiskMap* msg);

// Writes the fixed part of an encoder's message: frame_id, channel_names and channel_count.
// kInvalidArgument (msg untouched) when CheckRiskMapLayout refuses them. Allocates.
[[nodiscard]] Status PlanRiskMapNames(const std::vector<std::string>& channel_names,
                                      std::string_view frame_id, voxtrav_msgs::msg::RiskMap* msg);

// What a RiskMap carries besides its voxels.
struct RiskMapHeader {
  std::int64_t stamp_ns = 0;     // the window's base pose time, ns since the Unix epoch
  std::uint32_t index = 0;       // risk frames the daemon computed before this one
  double resolution_m = 0.1;     // > 0
  double base_x = 0.0;           // T_odom_base at stamp_ns: metres, odom
  double base_y = 0.0;
  double base_z = 0.0;
  double base_yaw = 0.0;         // radians about odom +z
};

// The map voxel of the base position: floor(base / resolution_m) per axis.
VoxelIndex RiskMapOrigin(const RiskMapHeader& header) noexcept;

// Encodes `count` voxels of `channels` risks into a message planned with PlanRiskMapNames and
// ReserveRiskMap: keys[i] (map voxel indices; any type with int32 x, y, z) become offsets from
// RiskMapOrigin(header), risks[i * channels + c] are quantized (QuantizeRisk); then the header is
// written. kBudgetExceeded (msg untouched) when the voxels or risks exceed the sequences' reserved
// capacity or `channels` is not the message's channel_count; kOutOfRange when a key lies more than
// an int16 from the origin (voxels and risk left empty, the header untouched). Never allocates.
template <typename Key>
[[nodiscard]] Status EncodeRiskMap(const RiskMapHeader& header, const Key* keys, const float* risks,
                                   std::size_t count, std::size_t channels,
                                   voxtrav_msgs::msg::RiskMap* msg) noexcept;

// EncodeRiskMap's steps, for other key types: ResizeRiskMap checks the capacity and sizes the
// sequences, SetRiskVoxel writes voxel i (on kOutOfRange it empties voxels and risk),
// SetRiskMapHeader writes the header with the given origin. Never allocate.
[[nodiscard]] Status ResizeRiskMap(std::size_t count, std::size_t channels,
                                   voxtrav_msgs::msg::RiskMap* msg) noexcept;
[[nodiscard]] Status SetRiskVoxel(std::size_t i, const VoxelIndex& origin, const VoxelIndex& key,
                                  const float* risks, voxtrav_msgs::msg::RiskMap* msg) noexcept;
void SetRiskMapHeader(const RiskMapHeader& header, const VoxelIndex& origin,
                      voxtrav_msgs::msg::RiskMap* msg) noexcept;

template <typename Key>
Status EncodeRiskMap(const RiskMapHeader& header, const Key* keys, const float* risks,
                     std::size_t count, std::size_t channels,
                     voxtrav_msgs::msg::RiskMap* msg) noexcept {
  const VoxelIndex origin = RiskMapOrigin(header);
  VOXTRAV_RETURN_IF_ERROR(ResizeRiskMap(count, channels, msg));
  for (std::size_t i = 0; i < count; ++i) {
    VOXTRAV_RETURN_IF_ERROR(
        SetRiskVoxel(i, origin, {keys[i].x, keys[i].y, keys[i].z}, risks + i * channels, msg));
  }
  SetRiskMapHeader(header, origin, msg);
  return Status::Ok();
}

// ---- decoding ------------------------------------------------------------------------------------

// Validates a received message for a decoder planned for `max_voxels` x `max_channels`:
// stamp.nanosec < 1e9, frame_id within bounds, resolution_m finite > 0, channel_count in
// 1 .. min(max_channels, kRiskMapMaxChannels) and equal to channel_names.size(), names non-empty,
// within bounds and distinct, voxels.size() <= max_voxels, risk.size() == voxels.size() *
// channel_count, base pose all finite or all NaN (unknown), origin + every voxel offset within
// int32. On failure the Status names the field and value at fault and `error` (when not null)
// receives the reason; kNone on success. Never allocates.
[[nodiscard]] Status ValidateRiskMap(const voxtrav_msgs::msg::RiskMap& msg, std::size_t max_voxels,
                                     std::size_t max_channels, RiskDecodeError* error) noexcept;

// Map voxel index of voxel v < voxels.size() of a validated message: origin + offset.
inline VoxelIndex RiskVoxelIndex(const voxtrav_msgs::msg::RiskMap& msg, std::size_t v) noexcept {
  const voxtrav_msgs::msg::RiskVoxel& vx = msg.voxels()[v];
  return {static_cast<std::int32_t>(std::int64_t{msg.origin_x()} + vx.x()),
          static_cast<std::int32_t>(std::int64_t{msg.origin_y()} + vx.y()),
          static_cast<std::int32_t>(std::int64_t{msg.origin_z()} + vx.z())};
}

}  // namespace voxtrav::codecs
