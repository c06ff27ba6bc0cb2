// RiskMap storage, lookup and the two decoders. See risk_map.hpp for the contract.
#include "voxtrav/client/risk_map.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <utility>

#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav_msgs/msg/RiskMap.h"

namespace voxtrav::client {
namespace {

constexpr std::uint8_t kFloat32 = 7;  // sensor_msgs/PointField FLOAT32
constexpr bool kHostBigEndian = __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__;
constexpr std::string_view kRiskName = "risk";
constexpr std::string_view kRiskPrefix = "risk_";

std::size_t TableSize(std::size_t max_voxels) {
  std::size_t n = 16;
  while (n < 2 * max_voxels) n <<= 1;
  return n;
}

std::size_t Hash(const VoxelIndex& k) noexcept {
  std::uint64_t h = static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.x)) * 73856093u;
  h ^= static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.y)) * 19349663u;
  h ^= static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.z)) * 83492791u;
  h *= 0x9E3779B97F4A7C15ull;  // Fibonacci hashing: spread into the high bits
  return static_cast<std::size_t>(h >> 29);
}

bool IsChannelFieldName(std::string_view name) noexcept {
  return name == kRiskName || name.substr(0, kRiskPrefix.size()) == kRiskPrefix;
}

// Records the failure reason, empties the map and builds the Status.
template <typename... Args>
Status Fail(RiskMap* out, RiskDecodeError* error, RiskDecodeError reason, StatusCode code,
            fmt::format_string<Args...> fmt_str, Args&&... args) noexcept {
  if (out != nullptr) out->Clear();
  if (error != nullptr) *error = reason;
  return Status::Error(code, fmt_str, std::forward<Args>(args)...);
}

// Reads a 4-byte float at p, byte-swapped when `swap`.
float ReadFloat(const std::uint8_t* p, bool swap) noexcept {
  std::uint32_t u;
  std::memcpy(&u, p, sizeof(u));
  if (swap) u = __builtin_bswap32(u);
  float f;
  std::memcpy(&f, &u, sizeof(f));
  return f;
}

// Parses "risk_<meaning>_<c>" (c decimal, no leading zeros, < kMaxCloudFields).
bool ParseChannelName(std::string_view name, std::size_t* ordinal, std::string_view* meaning) noexcept {
  if (name.substr(0, kRiskPrefix.size()) != kRiskPrefix) return false;
  const std::string_view rest = name.substr(kRiskPrefix.size());
  const std::size_t last = rest.rfind('_');
  if (last == std::string_view::npos || last == 0 || last + 1 == rest.size()) return false;
  const std::string_view digits = rest.substr(last + 1);
  if (digits.size() > 1 && digits[0] == '0') return false;
  std::size_t c = 0;
  for (const char ch : digits) {
    if (ch < '0' || ch > '9') return false;
    c = c * 10 + static_cast<std::size_t>(ch - '0');
    if (c >= kMaxCloudFields) return false;
  }
  *ordinal = c;
  *meaning = rest.substr(0, last);
  return true;
}

}  // namespace

// ---- RiskMap ------------------------------------------------------------------------------------

Status RiskMap::Plan(std::size_t max_voxels, std::size_t max_channels) {
  if (max_voxels < 1 || max_voxels > kMaxPlanVoxels) {
    return Status::Error(StatusCode::kInvalidArgument, "RiskMap::Plan: max_voxels {} not in 1..{}",
                         max_voxels, kMaxPlanVoxels);
  }
  if (max_channels < 1 || max_channels > kMaxChannels) {
    return Status::Error(StatusCode::kInvalidArgument, "RiskMap::Plan: max_channels {} not in 1..{}",
                         max_channels, kMaxChannels);
  }
  const std::size_t table = TableSize(max_voxels);
  positions_ = std::make_unique<Eigen::Vector3f[]>(max_voxels);
  indices_ = std::make_unique<VoxelIndex[]>(max_voxels);
  risks_ = std::make_unique<float[]>(max_voxels * max_channels);
  min_risk_ = std::make_unique<float[]>(max_voxels);
  table_ = std::make_unique<Slot[]>(table);
  table_mask_ = table - 1;
  max_voxels_ = max_voxels;
  max_channels_ = max_channels;
  generation_ = 0;
  Clear();
  return Status::Ok();
}

void RiskMap::Clear() noexcept {
  source_ = RiskSource::kNone;
  frame_id_[0] = '\0';
  frame_id_size_ = 0;
  stamp_ns_ = 0;
  sequence_ = 0;
  resolution_m_ = 0.0f;
  base_ = BasePose();
  channel_count_ = 0;
  size_ = 0;
  merged_duplicates_ = 0;
  if (table_ == nullptr) return;
  if (++generation_ == 0) {  // wrapped: forget every slot explicitly (once per 2^32 decodes)
    for (std::size_t s = 0; s <= table_mask_; ++s) table_[s].generation = 0;
    generation_ = 1;
  }
}

void RiskMap::swap(RiskMap& o) noexcept {
  using std::swap;
  swap(max_voxels_, o.max_voxels_);
  swap(max_channels_, o.max_channels_);
  swap(table_mask_, o.table_mask_);
  swap(generation_, o.generation_);
  swap(source_, o.source_);
  swap(frame_id_, o.frame_id_);
  swap(frame_id_size_, o.frame_id_size_);
  swap(stamp_ns_, o.stamp_ns_);
  swap(sequence_, o.sequence_);
  swap(resolution_m_, o.resolution_m_);
  swap(base_, o.base_);
  swap(channel_count_, o.channel_count_);
  swap(channel_names_, o.channel_names_);
  swap(size_, o.size_);
  swap(merged_duplicates_, o.merged_duplicates_);
  swap(positions_, o.positions_);
  swap(indices_, o.indices_);
  swap(risks_, o.risks_);
  swap(min_risk_, o.min_risk_);
  swap(table_, o.table_);
}

const Eigen::Vector3f& RiskMap::position(std::size_t i) const noexcept {
  assert(i < size_);
  return positions_[i];
}
const VoxelIndex& RiskMap::index(std::size_t i) const noexcept {
  assert(i < size_);
  return indices_[i];
}
float RiskMap::risk(std::size_t i, std::size_t c) const noexcept {
  assert(i < size_ && c < channel_count_);
  return risks_[i * channel_count_ + c];
}
const float* RiskMap::risks(std::size_t i) const noexcept {
  assert(i < size_);
  return &risks_[i * channel_count_];
}
float RiskMap::MinRisk(std::size_t i) const noexcept {
  assert(i < size_);
  return min_risk_[i];
}

std::ptrdiff_t RiskMap::Find(const VoxelIndex& key) const noexcept {
  if (size_ == 0) return -1;
  std::size_t s = Hash(key) & table_mask_;
  for (std::size_t probe = 0; probe <= table_mask_; ++probe) {
    const Slot& slot = table_[s];
    if (slot.generation != generation_) return -1;
    if (slot.key == key) return slot.voxel;
    s = (s + 1) & table_mask_;
  }
  return -1;
}

VoxelIndex RiskMap::IndexOf(const Eigen::Vector3f& p) const noexcept {
  const auto axis = [this](float v) -> std::int32_t {
    const double q = std::floor(static_cast<double>(v) / static_cast<double>(resolution_m_));
    if (!(q >= static_cast<double>(INT32_MIN))) return INT32_MIN;  // also NaN
    if (q > static_cast<double>(INT32_MAX)) return INT32_MAX;
    return static_cast<std::int32_t>(q);
  };
  if (!(resolution_m_ > 0.0f)) return {INT32_MIN, INT32_MIN, INT32_MIN};
  return {axis(p.x()), axis(p.y()), axis(p.z())};
}

std::size_t RiskMap::CountTraversable(float threshold) const noexcept {
  std::size_t n = 0;
  for (std::size_t i = 0; i < size_; ++i) n += min_risk_[i] < threshold ? 1 : 0;
  return n;
}

double RiskMap::FractionTraversable(float threshold) const noexcept {
  return size_ == 0 ? 0.0 : static_cast<double>(CountTraversable(threshold)) / static_cast<double>(size_);
}

void RiskMap::Begin(RiskSource source) noexcept {
  Clear();
  source_ = source;
}

void RiskMap::SetName(std::size_t c, std::string_view name) noexcept {
  const std::size_t n = std::min(name.size(), kMaxChannelName);
  std::memcpy(channel_names_[c].text, name.data(), n);
  channel_names_[c].text[n] = '\0';
  channel_names_[c].size = n;
}

void RiskMap::SetFrameId(std::string_view frame_id) noexcept {
  const std::size_t n = std::min(frame_id.size(), kMaxFrameId);
  std::memcpy(frame_id_, frame_id.data(), n);
  frame_id_[n] = '\0';
  frame_id_size_ = n;
}

void RiskMap::AddVoxel(const VoxelIndex& key, const Eigen::Vector3f& position,
                       const float* risks) noexcept {
  std::size_t s = Hash(key) & table_mask_;
  // The table has at least twice as many slots as the budget, so an unused slot exists.
  for (std::size_t probe = 0; probe <= table_mask_; ++probe) {
    Slot& slot = table_[s];
    if (slot.generation != generation_) {
      assert(size_ < max_voxels_);
      slot.generation = generation_;
      slot.key = key;
      slot.voxel = static_cast<std::int32_t>(size_);
      positions_[size_] = position;
      indices_[size_] = key;
      float* dst = &risks_[size_ * channel_count_];
      float lo = risks[0];
      for (std::size_t c = 0; c < channel_count_; ++c) {
        dst[c] = risks[c];
        lo = std::min(lo, risks[c]);
      }
      min_risk_[size_] = lo;
      ++size_;
      return;
    }
    if (slot.key == key) {
      const auto v = static_cast<std::size_t>(slot.voxel);
      float* dst = &risks_[v * channel_count_];
      float lo = std::max(dst[0], risks[0]);
      for (std::size_t c = 0; c < channel_count_; ++c) {
        dst[c] = std::max(dst[c], risks[c]);
        lo = std::min(lo, dst[c]);
      }
      min_risk_[v] = lo;
      ++merged_duplicates_;
      return;
    }
    s = (s + 1) & table_mask_;
  }
  assert(false && "RiskMap hash table full");
}

// ---- PointCloud2 --------------------------------------------------------------------------------

Status DecodeRiskCloud(const codecs::CloudView& cloud, const RiskCloudOptions& options, RiskMap* out,
                       RiskDecodeError* error) noexcept {
  using E = RiskDecodeError;
  using C = StatusCode;
  if (error != nullptr) *error = E::kNone;
  if (out == nullptr || !out->planned()) {
    return Fail(out, error, E::kNotPlanned, C::kInvalidArgument,
                "risk cloud: output map is null or not planned");
  }
  if (!(options.resolution_m > 0.0f) || !std::isfinite(options.resolution_m) ||
      !(options.centre_tolerance >= 0.0f)) {
    return Fail(out, error, E::kInvalidOptions, C::kInvalidArgument,
                "risk cloud: options resolution_m {} (must be finite > 0) or centre_tolerance {} "
                "(must be >= 0) invalid",
                options.resolution_m, options.centre_tolerance);
  }
  if ((cloud.data == nullptr && cloud.data_size != 0) ||
      (cloud.fields == nullptr && cloud.field_count != 0)) {
    return Fail(out, error, E::kInvalidView, C::kInvalidArgument,
                "risk cloud: null data or fields with a non-zero size");
  }
  if (cloud.stamp_nanosec >= 1000000000u) {
    return Fail(out, error, E::kInvalidStamp, C::kInvalidArgument,
                "risk cloud: header.stamp.nanosec {} >= 1e9", cloud.stamp_nanosec);
  }
  if (cloud.frame_id.size() > kMaxFrameId) {
    return Fail(out, error, E::kFrameIdTooLong, C::kInvalidArgument,
                "risk cloud: frame_id of {} bytes, longer than {}", cloud.frame_id.size(), kMaxFrameId);
  }
  if (cloud.field_count > kMaxCloudFields) {
    return Fail(out, error, E::kTooManyFields, C::kInvalidArgument,
                "risk cloud: {} fields, more than {}", cloud.field_count, kMaxCloudFields);
  }

  // Field names: x, y, z and the channels; nothing else. Channel c is the field "risk_<meaning>_c"
  // wherever it sits in the table (or the single field "risk").
  const codecs::CloudFieldView* xyz[3] = {nullptr, nullptr, nullptr};
  const codecs::CloudFieldView* channels[kMaxCloudFields] = {};
  std::size_t channel_count = 0;
  const codecs::CloudFieldView* single = nullptr;  // the field named "risk"
  std::string_view meaning;
  for (std::size_t k = 0; k < cloud.field_count; ++k) {
    const codecs::CloudFieldView& f = cloud.fields[k];
    const int axis = f.name == "x" ? 0 : f.name == "y" ? 1 : f.name == "z" ? 2 : -1;
    if (axis >= 0) {
      if (xyz[axis] != nullptr) {
        return Fail(out, error, E::kDuplicateName, C::kInvalidArgument,
                    "risk cloud: field '{}' appears twice", f.name);
      }
      xyz[axis] = &f;
      continue;
    }
    if (!IsChannelFieldName(f.name)) {
      return Fail(out, error, E::kUnexpectedField, C::kInvalidArgument,
                  "risk cloud: unexpected field '{}' (a risk cloud has x, y, z, risk or risk_*)",
                  f.name);
    }
    for (std::size_t j = 0; j < k; ++j) {
      if (cloud.fields[j].name == f.name) {
        return Fail(out, error, E::kDuplicateName, C::kInvalidArgument,
                    "risk cloud: field '{}' appears twice", f.name);
      }
    }
    if (f.name.size() > kMaxChannelName) {
      return Fail(out, error, E::kBadChannelName, C::kInvalidArgument,
                  "risk cloud: channel name '{}' longer than {} bytes", f.name, kMaxChannelName);
    }
    if ((f.name == kRiskName && channel_count > 0) || single != nullptr) {
      return Fail(out, error, E::kBadChannelName, C::kInvalidArgument,
                  "risk cloud: channel 'risk' must be the only channel, '{}' is another",
                  single != nullptr ? f.name : channels[0] != nullptr ? channels[0]->name : f.name);
    }
    ++channel_count;
    if (f.name == kRiskName) {
      single = &f;
      channels[0] = &f;
      continue;
    }
    std::size_t c = 0;
    std::string_view m;
    if (!ParseChannelName(f.name, &c, &m)) {
      return Fail(out, error, E::kBadChannelName, C::kInvalidArgument,
                  "risk cloud: channel field '{}' is not 'risk' or 'risk_<meaning>_<c>'", f.name);
    }
    if (channel_count > 1 && m != meaning) {
      return Fail(out, error, E::kBadChannelName, C::kInvalidArgument,
                  "risk cloud: channel '{}' has meaning '{}', other channels '{}'", f.name, m,
                  meaning);
    }
    meaning = m;
    if (channels[c] != nullptr) {
      return Fail(out, error, E::kDuplicateName, C::kInvalidArgument,
                  "risk cloud: channel {} appears twice ('{}')", c, f.name);
    }
    channels[c] = &f;
  }
  for (std::size_t c = 0; c < channel_count; ++c) {
    if (channels[c] == nullptr) {
      return Fail(out, error, E::kBadChannelName, C::kInvalidArgument,
                  "risk cloud: {} channels but no 'risk_{}_{}' (channels must be numbered 0..{})",
                  channel_count, meaning, c, channel_count - 1);
    }
  }
  if (xyz[0] == nullptr || xyz[1] == nullptr || xyz[2] == nullptr) {
    return Fail(out, error, E::kMissingXyz, C::kInvalidArgument, "risk cloud: no '{}' field",
                xyz[0] == nullptr ? "x" : xyz[1] == nullptr ? "y" : "z");
  }
  if (channel_count == 0) {
    return Fail(out, error, E::kNoChannels, C::kInvalidArgument,
                "risk cloud: no risk channel (a field named 'risk' or 'risk_<meaning>_<c>')");
  }
  if (channel_count > out->max_channels()) {
    return Fail(out, error, E::kTooManyChannels, C::kBudgetExceeded,
                "risk cloud: {} channels, the map is planned for {}", channel_count,
                out->max_channels());
  }

  // Geometry of the data block.
  const std::uint64_t points = std::uint64_t{cloud.width} * cloud.height;
  if (points > UINT32_MAX) {
    return Fail(out, error, E::kPointCountOverflow, C::kInvalidArgument,
                "risk cloud: width {} x height {} overflows uint32", cloud.width, cloud.height);
  }
  if (points > out->max_voxels()) {
    return Fail(out, error, E::kOverBudget, C::kBudgetExceeded,
                "risk cloud: {} points, the map is planned for {} voxels", points, out->max_voxels());
  }
  if (cloud.point_step == 0) {
    return Fail(out, error, E::kZeroPointStep, C::kInvalidArgument, "risk cloud: point_step is 0");
  }
  if (std::uint64_t{cloud.row_step} < std::uint64_t{cloud.point_step} * cloud.width) {
    return Fail(out, error, E::kRowStepTooSmall, C::kInvalidArgument,
                "risk cloud: row_step {} < point_step {} x width {}", cloud.row_step,
                cloud.point_step, cloud.width);
  }
  if (static_cast<std::uint64_t>(cloud.data_size) != std::uint64_t{cloud.row_step} * cloud.height) {
    return Fail(out, error, E::kDataSizeMismatch, C::kInvalidArgument,
                "risk cloud: data holds {} bytes, row_step {} x height {} = {}", cloud.data_size,
                cloud.row_step, cloud.height, std::uint64_t{cloud.row_step} * cloud.height);
  }

  // Field types and placement.
  const codecs::CloudFieldView* used[3 + kMaxCloudFields] = {xyz[0], xyz[1], xyz[2]};
  const std::size_t used_count = 3 + channel_count;
  for (std::size_t c = 0; c < channel_count; ++c) used[3 + c] = channels[c];
  for (std::size_t k = 0; k < used_count; ++k) {
    const codecs::CloudFieldView& f = *used[k];
    if (f.datatype != kFloat32) {
      return Fail(out, error, E::kBadDatatype, C::kInvalidArgument,
                  "risk cloud: field '{}' has datatype {}, expected 7 (FLOAT32)", f.name,
                  static_cast<int>(f.datatype));
    }
    if (f.count != 1) {
      return Fail(out, error, E::kBadCount, C::kInvalidArgument,
                  "risk cloud: field '{}' has count {}, expected 1", f.name, f.count);
    }
    if (std::uint64_t{f.offset} + 4 > cloud.point_step) {
      return Fail(out, error, E::kFieldOutsidePoint, C::kInvalidArgument,
                  "risk cloud: field '{}' at offset {} + 4 bytes exceeds point_step {}", f.name,
                  f.offset, cloud.point_step);
    }
  }
  for (std::size_t a = 0; a < used_count; ++a) {
    for (std::size_t b = a + 1; b < used_count; ++b) {
      const std::uint32_t oa = used[a]->offset;
      const std::uint32_t ob = used[b]->offset;
      if (oa < ob + 4 && ob < oa + 4) {
        return Fail(out, error, E::kOverlappingFields, C::kInvalidArgument,
                    "risk cloud: fields '{}' (offset {}) and '{}' (offset {}) overlap",
                    used[a]->name, oa, used[b]->name, ob);
      }
    }
  }

  // Header.
  out->Begin(RiskSource::kPointCloud2);
  out->SetFrameId(cloud.frame_id);
  out->stamp_ns_ = static_cast<std::int64_t>(cloud.stamp_sec) * 1000000000LL + cloud.stamp_nanosec;
  out->resolution_m_ = options.resolution_m;
  out->channel_count_ = channel_count;
  for (std::size_t c = 0; c < channel_count; ++c) out->SetName(c, channels[c]->name);

  // Points.
  const bool swap = cloud.is_bigendian != kHostBigEndian;
  const double res = options.resolution_m;
  const bool check_centre = options.centre_tolerance < 0.5f;
  static constexpr const char* kAxis[3] = {"x", "y", "z"};
  float risks[kMaxChannels];
  for (std::uint32_t row = 0; row < cloud.height; ++row) {
    for (std::uint32_t col = 0; col < cloud.width; ++col) {
      const std::uint64_t n = std::uint64_t{row} * cloud.width + col;
      const std::uint8_t* p =
          cloud.data + std::uint64_t{row} * cloud.row_step + std::uint64_t{col} * cloud.point_step;
      Eigen::Vector3f pos;
      std::int32_t idx[3];
      for (int a = 0; a < 3; ++a) {
        const float v = ReadFloat(p + xyz[a]->offset, swap);
        if (!std::isfinite(v)) {
          return Fail(out, error, E::kNonFinite, C::kInvalidArgument,
                      "risk cloud: point {} has {} = {}", n, kAxis[a], v);
        }
        const double q = static_cast<double>(v) / res;
        const double fl = std::floor(q);
        if (fl < static_cast<double>(INT32_MIN) || fl > static_cast<double>(INT32_MAX)) {
          return Fail(out, error, E::kIndexOutOfRange, C::kInvalidArgument,
                      "risk cloud: point {} {} = {} m is voxel {}, outside int32", n, kAxis[a], v, fl);
        }
        if (check_centre && std::fabs(q - fl - 0.5) > static_cast<double>(options.centre_tolerance)) {
          return Fail(out, error, E::kNotVoxelCentre, C::kInvalidArgument,
                      "risk cloud: point {} {} = {} m is not a voxel centre at resolution {} m "
                      "(wrong resolution?)",
                      n, kAxis[a], v, options.resolution_m);
        }
        pos[a] = v;
        idx[a] = static_cast<std::int32_t>(fl);
      }
      for (std::size_t c = 0; c < channel_count; ++c) {
        const float r = ReadFloat(p + channels[c]->offset, swap);
        if (!std::isfinite(r)) {
          return Fail(out, error, E::kNonFinite, C::kInvalidArgument,
                      "risk cloud: point {} has {} = {}", n, channels[c]->name, r);
        }
        if (r < 0.0f || r > 1.0f) {
          return Fail(out, error, E::kRiskOutOfRange, C::kInvalidArgument,
                      "risk cloud: point {} has {} = {}, outside [0, 1]", n, channels[c]->name, r);
        }
        risks[c] = r;
      }
      out->AddVoxel({idx[0], idx[1], idx[2]}, pos, risks);
    }
  }
  return Status::Ok();
}

Status DecodeRiskCloud(const sensor_msgs::msg::PointCloud2& cloud, const RiskCloudOptions& options,
                       RiskMap* out, RiskDecodeError* error) noexcept {
  codecs::CloudFieldView fields[kMaxCloudFields];
  codecs::CloudView view;
  if (!codecs::ViewOf(cloud, fields, kMaxCloudFields, &view)) {
    return Fail(out, error, RiskDecodeError::kTooManyFields, StatusCode::kInvalidArgument,
                "risk cloud: {} fields, more than {}", cloud.fields().size(), kMaxCloudFields);
  }
  return DecodeRiskCloud(view, options, out, error);
}

bool IsRiskCloudLayout(const sensor_msgs::msg::PointCloud2& cloud) noexcept {
  bool has[3] = {false, false, false};
  bool channel = false;
  for (const auto& f : cloud.fields()) {
    const std::string_view name = f.name();
    if (name == "x") {
      has[0] = true;
    } else if (name == "y") {
      has[1] = true;
    } else if (name == "z") {
      has[2] = true;
    } else if (IsChannelFieldName(name)) {
      channel = true;
    } else {
      return false;
    }
  }
  return has[0] && has[1] && has[2] && channel;
}

// ---- voxtrav_msgs/RiskMap -----------------------------------------------------------------------

Status DecodeRiskMap(const voxtrav_msgs::msg::RiskMap& msg, RiskMap* out,
                     RiskDecodeError* error) noexcept {
  if (error != nullptr) *error = RiskDecodeError::kNone;
  if (out == nullptr || !out->planned()) {
    return Fail(out, error, RiskDecodeError::kNotPlanned, StatusCode::kInvalidArgument,
                "risk map: output map is null or not planned");
  }
  RiskDecodeError reason = RiskDecodeError::kNone;
  const Status valid = codecs::ValidateRiskMap(msg, out->max_voxels(), out->max_channels(), &reason);
  if (!valid.ok()) {
    out->Clear();
    if (error != nullptr) *error = reason;
    return valid;
  }
  const std::string_view frame_id(msg.frame_id().c_str(), msg.frame_id().size());
  const std::size_t channel_count = msg.channel_count();
  const std::size_t voxels = msg.voxels().size();
  const float base[4] = {msg.base_x(), msg.base_y(), msg.base_z(), msg.base_yaw()};
  const bool all_finite = std::isfinite(base[0]);  // validated: all finite or all NaN

  out->Begin(RiskSource::kRiskMap);
  out->SetFrameId(frame_id);
  out->stamp_ns_ = static_cast<std::int64_t>(msg.stamp().sec()) * 1000000000LL + msg.stamp().nanosec();
  out->sequence_ = msg.index();
  out->resolution_m_ = msg.resolution_m();
  if (all_finite) out->base_ = BasePose{base[0], base[1], base[2], base[3]};
  out->channel_count_ = channel_count;
  for (std::size_t c = 0; c < channel_count; ++c) {
    out->SetName(c, std::string_view(msg.channel_names()[c].c_str(), msg.channel_names()[c].size()));
  }
  const double res = msg.resolution_m();
  const std::uint8_t* bytes = msg.risk().data();
  float risks[kMaxChannels];
  for (std::size_t v = 0; v < voxels; ++v) {
    const VoxelIndex key = codecs::RiskVoxelIndex(msg, v);
    const Eigen::Vector3f pos(static_cast<float>((key.x + 0.5) * res),
                              static_cast<float>((key.y + 0.5) * res),
                              static_cast<float>((key.z + 0.5) * res));
    for (std::size_t c = 0; c < channel_count; ++c) {
      risks[c] = codecs::DequantizeRisk(bytes[v * channel_count + c]);
    }
    out->AddVoxel(key, pos, risks);
  }
  return Status::Ok();
}

}  // namespace voxtrav::client
