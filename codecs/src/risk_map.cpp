// voxtrav_msgs/RiskMap: quantization, the encoder's steps and the decoder's validation. See
// risk_map.hpp for the contract.
#include "voxtrav/codecs/risk_map.hpp"

#include <cmath>
#include <cstdint>

#include "voxtrav/codecs/stamp.hpp"

namespace voxtrav::codecs {
namespace {

// Records the reason and builds the Status.
template <typename... Args>
Status Fail(RiskDecodeError* error, RiskDecodeError reason, StatusCode code,
            fmt::format_string<Args...> fmt_str, Args&&... args) noexcept {
  if (error != nullptr) *error = reason;
  return Status::Error(code, fmt_str, std::forward<Args>(args)...);
}

}  // namespace

const char* RiskDecodeErrorName(RiskDecodeError error) noexcept {
  switch (error) {
    case RiskDecodeError::kNone: return "none";
    case RiskDecodeError::kNotPlanned: return "not_planned";
    case RiskDecodeError::kInvalidOptions: return "invalid_options";
    case RiskDecodeError::kInvalidView: return "invalid_view";
    case RiskDecodeError::kInvalidStamp: return "invalid_stamp";
    case RiskDecodeError::kFrameIdTooLong: return "frame_id_too_long";
    case RiskDecodeError::kInvalidResolution: return "invalid_resolution";
    case RiskDecodeError::kTooManyFields: return "too_many_fields";
    case RiskDecodeError::kUnexpectedField: return "unexpected_field";
    case RiskDecodeError::kDuplicateName: return "duplicate_name";
    case RiskDecodeError::kBadChannelName: return "bad_channel_name";
    case RiskDecodeError::kMissingXyz: return "missing_xyz";
    case RiskDecodeError::kNoChannels: return "no_channels";
    case RiskDecodeError::kTooManyChannels: return "too_many_channels";
    case RiskDecodeError::kChannelCountMismatch: return "channel_count_mismatch";
    case RiskDecodeError::kBadDatatype: return "bad_datatype";
    case RiskDecodeError::kBadCount: return "bad_count";
    case RiskDecodeError::kFieldOutsidePoint: return "field_outside_point";
    case RiskDecodeError::kOverlappingFields: return "overlapping_fields";
    case RiskDecodeError::kZeroPointStep: return "zero_point_step";
    case RiskDecodeError::kPointCountOverflow: return "point_count_overflow";
    case RiskDecodeError::kOverBudget: return "over_budget";
    case RiskDecodeError::kRowStepTooSmall: return "row_step_too_small";
    case RiskDecodeError::kDataSizeMismatch: return "data_size_mismatch";
    case RiskDecodeError::kRiskSizeMismatch: return "risk_size_mismatch";
    case RiskDecodeError::kInvalidBasePose: return "invalid_base_pose";
    case RiskDecodeError::kNonFinite: return "non_finite";
    case RiskDecodeError::kRiskOutOfRange: return "risk_out_of_range";
    case RiskDecodeError::kNotVoxelCentre: return "not_voxel_centre";
    case RiskDecodeError::kIndexOutOfRange: return "index_out_of_range";
    case RiskDecodeError::kCount: break;
  }
  return "unknown";
}

std::uint8_t QuantizeRisk(float risk) noexcept {
  // NaN and negatives -> 0, above 1 -> 255; round half to even.
  const float q = std::nearbyint((!(risk > 0.0f) ? 0.0f : risk > 1.0f ? 1.0f : risk) * 255.0f);
  return static_cast<std::uint8_t>(q);
}

// ---- encoding ------------------------------------------------------------------------------------

Status CheckRiskMapLayout(const std::vector<std::string>& channel_names,
                          std::string_view frame_id) noexcept {
  const int channels = static_cast<int>(channel_names.size());
  if (channels < 1 || channel_names.size() > kRiskMapMaxChannels) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "risk output: the model has {} channels; 1..{} are supported", channels,
                         kRiskMapMaxChannels);
  }
  for (const std::string& n : channel_names) {
    if (n.size() > kRiskMapMaxChannelName) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "risk output: channel name '{}' is longer than {} characters", n,
                           kRiskMapMaxChannelName);
    }
  }
  if (frame_id.size() > kRiskMapMaxFrameId) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "frames.odom '{}' is longer than the {} characters of a RiskMap",
                         frame_id, kRiskMapMaxFrameId);
  }
  return Status::Ok();
}

void ReserveRiskMap(std::size_t max_voxels, std::size_t channels, voxtrav_msgs::msg::RiskMap* msg) {
  const std::size_t voxels = max_voxels < kRiskMapMaxVoxels ? max_voxels : kRiskMapMaxVoxels;
  msg->voxels().reserve(voxels);
  msg->risk().reserve(voxels * channels);
  msg->channel_names().reserve(channels);
}

Status PlanRiskMapNames(const std::vector<std::string>& channel_names, std::string_view frame_id,
                        voxtrav_msgs::msg::RiskMap* msg) {
  VOXTRAV_RETURN_IF_ERROR(CheckRiskMapLayout(channel_names, frame_id));
  using ChannelName = std::decay_t<decltype(msg->channel_names())>::value_type;
  msg->frame_id(std::string(frame_id));
  std::vector<ChannelName> names;
  for (const std::string& n : channel_names) names.emplace_back(n);
  msg->channel_names(std::move(names));
  msg->channel_count(static_cast<std::uint8_t>(channel_names.size()));
  return Status::Ok();
}

VoxelIndex RiskMapOrigin(const RiskMapHeader& header) noexcept {
  const double r = header.resolution_m;
  return {static_cast<std::int32_t>(std::floor(header.base_x / r)),
          static_cast<std::int32_t>(std::floor(header.base_y / r)),
          static_cast<std::int32_t>(std::floor(header.base_z / r))};
}

Status ResizeRiskMap(std::size_t count, std::size_t channels,
                     voxtrav_msgs::msg::RiskMap* msg) noexcept {
  if (count > msg->voxels().capacity() || count * channels > msg->risk().capacity() ||
      channels != msg->channel_count()) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "risk map: {} voxels x {} channels exceed the message's {} voxels", count,
                         channels, msg->voxels().capacity());
  }
  msg->voxels().resize(count);
  msg->risk().resize(count * channels);
  return Status::Ok();
}

Status SetRiskVoxel(std::size_t i, const VoxelIndex& origin, const VoxelIndex& key,
                    const float* risks, voxtrav_msgs::msg::RiskMap* msg) noexcept {
  const std::int64_t dx = std::int64_t{key.x} - origin.x, dy = std::int64_t{key.y} - origin.y,
                     dz = std::int64_t{key.z} - origin.z;
  if (dx < -32768 || dx > 32767 || dy < -32768 || dy > 32767 || dz < -32768 || dz > 32767) {
    msg->voxels().clear();
    msg->risk().clear();
    return Status::Error(StatusCode::kOutOfRange, "risk map: voxel {} is too far from the base", i);
  }
  voxtrav_msgs::msg::RiskVoxel& v = msg->voxels()[i];
  v.x(static_cast<std::int16_t>(dx));
  v.y(static_cast<std::int16_t>(dy));
  v.z(static_cast<std::int16_t>(dz));
  const std::size_t nc = msg->channel_count();
  for (std::size_t c = 0; c < nc; ++c) msg->risk()[i * nc + c] = QuantizeRisk(risks[c]);
  return Status::Ok();
}

void SetRiskMapHeader(const RiskMapHeader& header, const VoxelIndex& origin,
                      voxtrav_msgs::msg::RiskMap* msg) noexcept {
  StampFromNs(header.stamp_ns, &msg->stamp().sec(), &msg->stamp().nanosec());
  msg->index(header.index);
  msg->resolution_m(static_cast<float>(header.resolution_m));
  msg->origin_x(origin.x);
  msg->origin_y(origin.y);
  msg->origin_z(origin.z);
  msg->base_x(static_cast<float>(header.base_x));
  msg->base_y(static_cast<float>(header.base_y));
  msg->base_z(static_cast<float>(header.base_z));
  msg->base_yaw(static_cast<float>(header.base_yaw));
}

// ---- decoding ------------------------------------------------------------------------------------

Status ValidateRiskMap(const voxtrav_msgs::msg::RiskMap& msg, std::size_t max_voxels,
                       std::size_t max_channels, RiskDecodeError* error) noexcept {
  using E = RiskDecodeError;
  using C = StatusCode;
  if (error != nullptr) *error = E::kNone;
  if (msg.stamp().nanosec() >= 1000000000u) {
    return Fail(error, E::kInvalidStamp, C::kInvalidArgument,
                "risk map: stamp.nanosec {} >= 1e9", msg.stamp().nanosec());
  }
  const std::string_view frame_id(msg.frame_id().c_str(), msg.frame_id().size());
  if (frame_id.size() > kRiskMapMaxFrameId) {
    return Fail(error, E::kFrameIdTooLong, C::kInvalidArgument,
                "risk map: frame_id of {} bytes, longer than {}", frame_id.size(), kRiskMapMaxFrameId);
  }
  if (!(msg.resolution_m() > 0.0f) || !std::isfinite(msg.resolution_m())) {
    return Fail(error, E::kInvalidResolution, C::kInvalidArgument,
                "risk map: resolution_m {} is not finite and > 0", msg.resolution_m());
  }
  const std::size_t channel_count = msg.channel_count();
  if (channel_count == 0) {
    return Fail(error, E::kNoChannels, C::kInvalidArgument, "risk map: channel_count is 0");
  }
  if (channel_count > kRiskMapMaxChannels || channel_count > max_channels) {
    return Fail(error, E::kTooManyChannels, C::kBudgetExceeded,
                "risk map: channel_count {}, the map is planned for {} (at most {})", channel_count,
                max_channels, kRiskMapMaxChannels);
  }
  if (msg.channel_names().size() != channel_count) {
    return Fail(error, E::kChannelCountMismatch, C::kInvalidArgument,
                "risk map: channel_count {} but {} channel_names", channel_count,
                msg.channel_names().size());
  }
  for (std::size_t c = 0; c < channel_count; ++c) {
    const std::string_view name(msg.channel_names()[c].c_str(), msg.channel_names()[c].size());
    if (name.empty() || name.size() > kRiskMapMaxChannelName) {
      return Fail(error, E::kBadChannelName, C::kInvalidArgument,
                  "risk map: channel {} name of {} bytes (must be 1..{})", c, name.size(),
                  kRiskMapMaxChannelName);
    }
    for (std::size_t d = 0; d < c; ++d) {
      if (std::string_view(msg.channel_names()[d].c_str()) == name) {
        return Fail(error, E::kDuplicateName, C::kInvalidArgument,
                    "risk map: channel name '{}' appears twice (channels {} and {})", name, d, c);
      }
    }
  }
  const std::size_t voxels = msg.voxels().size();
  if (voxels > max_voxels) {
    return Fail(error, E::kOverBudget, C::kBudgetExceeded,
                "risk map: {} voxels, the map is planned for {}", voxels, max_voxels);
  }
  if (msg.risk().size() != voxels * channel_count) {
    return Fail(error, E::kRiskSizeMismatch, C::kInvalidArgument,
                "risk map: risk has {} bytes, voxels {} x channel_count {} = {}", msg.risk().size(),
                voxels, channel_count, voxels * channel_count);
  }
  const float base[4] = {msg.base_x(), msg.base_y(), msg.base_z(), msg.base_yaw()};
  const bool all_nan = std::isnan(base[0]) && std::isnan(base[1]) && std::isnan(base[2]) &&
                       std::isnan(base[3]);
  const bool all_finite = std::isfinite(base[0]) && std::isfinite(base[1]) &&
                          std::isfinite(base[2]) && std::isfinite(base[3]);
  if (!all_nan && !all_finite) {
    return Fail(error, E::kInvalidBasePose, C::kInvalidArgument,
                "risk map: base pose ({}, {}, {}, yaw {}) must be all finite or all NaN", base[0],
                base[1], base[2], base[3]);
  }
  const std::int64_t origin[3] = {msg.origin_x(), msg.origin_y(), msg.origin_z()};
  // The origin plus any int16 offset must stay inside int32.
  for (int a = 0; a < 3; ++a) {
    if (origin[a] - 32768 < INT32_MIN || origin[a] + 32767 > INT32_MAX) {
      for (std::size_t v = 0; v < voxels; ++v) {
        const auto& vx = msg.voxels()[v];
        const std::int64_t off = a == 0 ? vx.x() : a == 1 ? vx.y() : vx.z();
        const std::int64_t i = origin[a] + off;
        if (i < INT32_MIN || i > INT32_MAX) {
          return Fail(error, E::kIndexOutOfRange, C::kInvalidArgument,
                      "risk map: voxel {} index {} on axis {} is outside int32", v, i, a);
        }
      }
    }
  }
  return Status::Ok();
}

}  // namespace voxtrav::codecs
