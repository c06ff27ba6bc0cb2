#include "voxtrav/runtime/input/cloud_decoder.hpp"

#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>

#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/codecs/stamp.hpp"

namespace voxtrav::input {
namespace {

constexpr bool kHostBigEndian = __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__;

// Field slots the decoder reads; the time slots are in kAuto's search order.
enum Slot : std::size_t { kX = 0, kY, kZ, kIntensity, kTimestamp, kT, kTime, kOffsetTime, kSlots };
constexpr const char* kSlotNames[kSlots] = {"x",         "y", "z",    "intensity",
                                            "timestamp", "t", "time", "offset_time"};
constexpr TimeForm kSlotForms[kSlots] = {
    TimeForm::kNone,           TimeForm::kNone,
    TimeForm::kNone,           TimeForm::kNone,
    TimeForm::kAbsoluteSeconds, TimeForm::kRelativeNanoseconds,
    TimeForm::kRelativeSeconds, TimeForm::kRelativeOffsetNanoseconds};

// Largest magnitude of a time in ns (or seconds * 1e9) converted to int64; below INT64_MAX with
// room for adding a stamp's sub-second part.
constexpr double kMaxTimeNs = 9.2e18;

template <typename T>
T Load(const std::uint8_t* p, bool swap) noexcept {
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, p, sizeof(T));
  if (swap) {
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) {
      const unsigned char b = bytes[i];
      bytes[i] = bytes[sizeof(T) - 1 - i];
      bytes[sizeof(T) - 1 - i] = b;
    }
  }
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

// Reads one element of a validated datatype (1..8) as double (exact for every integer type).
double ReadNumber(const std::uint8_t* p, std::uint8_t datatype, bool swap) noexcept {
  switch (datatype) {
    case 1: return static_cast<double>(Load<std::int8_t>(p, swap));
    case 2: return static_cast<double>(Load<std::uint8_t>(p, swap));
    case 3: return static_cast<double>(Load<std::int16_t>(p, swap));
    case 4: return static_cast<double>(Load<std::uint16_t>(p, swap));
    case 5: return static_cast<double>(Load<std::int32_t>(p, swap));
    case 6: return static_cast<double>(Load<std::uint32_t>(p, swap));
    case 7: return static_cast<double>(Load<float>(p, swap));
    case 8: return Load<double>(p, swap);
    default: return 0.0;
  }
}

// A coordinate (float32 or float64); false if it is not a finite float.
bool ReadCoordinate(const std::uint8_t* p, std::uint8_t datatype, bool swap, float* out) noexcept {
  if (datatype == static_cast<std::uint8_t>(PointDatatype::kFloat32)) {
    const float v = Load<float>(p, swap);
    *out = v;
    return std::isfinite(v);
  }
  const double v = Load<double>(p, swap);
  if (!(std::fabs(v) <= static_cast<double>(FLT_MAX))) return false;  // NaN, Inf, beyond float
  *out = static_cast<float>(v);
  return true;
}

float ToFloatClamped(double v) noexcept {
  if (std::isnan(v)) return std::numeric_limits<float>::quiet_NaN();
  if (v > static_cast<double>(FLT_MAX)) return FLT_MAX;
  if (v < -static_cast<double>(FLT_MAX)) return -FLT_MAX;
  return static_cast<float>(v);
}

// Converts `value` (in the unit of `form`) into an absolute time; false if not representable.
bool PointTime(TimeForm form, double value, std::int64_t stamp_ns, std::int64_t* out) noexcept {
  std::int64_t offset_ns = 0;
  switch (form) {
    case TimeForm::kNone:
      *out = stamp_ns;
      return true;
    case TimeForm::kAbsoluteSeconds: {
      if (!(std::fabs(value) <= kMaxTimeNs / 1e9)) return false;
      const double whole = std::floor(value);
      const double frac_ns = std::round((value - whole) * 1e9);  // 0 .. 1e9
      *out = static_cast<std::int64_t>(whole) * codecs::kNanosPerSecond + static_cast<std::int64_t>(frac_ns);
      return true;
    }
    case TimeForm::kRelativeSeconds: {
      const double ns = value * 1e9;
      if (!(std::fabs(ns) <= kMaxTimeNs)) return false;
      offset_ns = static_cast<std::int64_t>(std::llround(ns));
      break;
    }
    case TimeForm::kRelativeNanoseconds:
    case TimeForm::kRelativeOffsetNanoseconds: {
      if (!(std::fabs(value) <= kMaxTimeNs)) return false;
      offset_ns = static_cast<std::int64_t>(std::llround(value));
      break;
    }
  }
  return !__builtin_add_overflow(stamp_ns, offset_ns, out);
}

const char* TimeFieldModeName(TimeFieldMode mode) noexcept {
  switch (mode) {
    case TimeFieldMode::kTimestamp: return "timestamp";
    case TimeFieldMode::kT: return "t";
    case TimeFieldMode::kTime: return "time";
    case TimeFieldMode::kOffsetTime: return "offset_time";
    case TimeFieldMode::kAuto: return "auto";
    case TimeFieldMode::kNone: return "none";
  }
  return "unknown";
}

TimeFieldMode ModeForSlot(std::size_t slot) noexcept {
  switch (slot) {
    case kTimestamp: return TimeFieldMode::kTimestamp;
    case kT: return TimeFieldMode::kT;
    case kTime: return TimeFieldMode::kTime;
    case kOffsetTime: return TimeFieldMode::kOffsetTime;
    default: return TimeFieldMode::kNone;
  }
}

struct Resolved {
  bool present = false;
  std::size_t index = 0;  // in the cloud's field list
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;
};

}  // namespace

const char* RejectReasonName(RejectReason reason) noexcept {
  switch (reason) {
    case RejectReason::kBufferNotPlanned: return "buffer_not_planned";
    case RejectReason::kInvalidView: return "invalid_view";
    case RejectReason::kInvalidStamp: return "invalid_stamp";
    case RejectReason::kFrameIdTooLong: return "frame_id_too_long";
    case RejectReason::kTooManyFields: return "too_many_fields";
    case RejectReason::kBigEndianRejected: return "big_endian_rejected";
    case RejectReason::kPointCountOverflow: return "point_count_overflow";
    case RejectReason::kOverBudget: return "over_budget";
    case RejectReason::kZeroPointStep: return "zero_point_step";
    case RejectReason::kRowStepTooSmall: return "row_step_too_small";
    case RejectReason::kDataSizeMismatch: return "data_size_mismatch";
    case RejectReason::kDuplicateField: return "duplicate_field";
    case RejectReason::kMissingXyz: return "missing_xyz";
    case RejectReason::kMissingTimeField: return "missing_time_field";
    case RejectReason::kUnknownDatatype: return "unknown_datatype";
    case RejectReason::kUnsupportedXyzDatatype: return "unsupported_xyz_datatype";
    case RejectReason::kZeroCount: return "zero_count";
    case RejectReason::kFieldOutsidePoint: return "field_outside_point_step";
    case RejectReason::kCount: break;
  }
  return "unknown";
}

std::uint64_t CloudDecoderCounters::TotalRejected() const noexcept {
  std::uint64_t total = 0;
  for (const auto& c : rejected) total += c.load(std::memory_order_relaxed);
  return total;
}

Status CloudDecoderConfig::Validate() const noexcept {
  if (max_points == 0 || max_points > PointBuffer::kMaxCapacity) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "cloud decoder max_points {} is outside 1..{}", max_points,
                         PointBuffer::kMaxCapacity);
  }
  if (static_cast<std::uint8_t>(time_mode) > static_cast<std::uint8_t>(TimeFieldMode::kOffsetTime)) {
    return Status::Error(StatusCode::kInvalidArgument, "cloud decoder time_mode {} is not a mode",
                         static_cast<unsigned>(time_mode));
  }
  if (static_cast<std::uint8_t>(big_endian) > static_cast<std::uint8_t>(BigEndianPolicy::kReject)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "cloud decoder big_endian policy {} is not a policy",
                         static_cast<unsigned>(big_endian));
  }
  return Status::Ok();
}

Status CloudDecoder::Create(const CloudDecoderConfig& config, std::unique_ptr<CloudDecoder>* out) {
  VOXTRAV_RETURN_IF_ERROR(config.Validate());
  out->reset(new CloudDecoder(config));
  return Status::Ok();
}

Status CloudDecoder::PlanBuffer(PointBuffer* buffer) const {
  return buffer->Plan(config_.max_points);
}

namespace {

// Counts the reject, clears the output and hands back the Status.
Status Reject(CloudDecoderCounters* counters, RejectReason why, PointBuffer* buffer,
              RejectReason* reason, Status status) noexcept {
  counters->rejected[static_cast<std::size_t>(why)].fetch_add(1, std::memory_order_relaxed);
  if (reason != nullptr) *reason = why;
  if (buffer != nullptr) buffer->Clear();
  return status;
}

}  // namespace

Status CloudDecoder::Decode(const CloudView& c, PointBuffer* buffer, RejectReason* reason) noexcept {
  CloudDecoderCounters* const k = &counters_;
  using R = RejectReason;
  using C = StatusCode;

  if (buffer == nullptr) {
    return Reject(k, R::kBufferNotPlanned, buffer, reason,
                  Status::Error(C::kInvalidArgument, "output point buffer is null"));
  }
  if (buffer->capacity() < config_.max_points) {
    return Reject(k, R::kBufferNotPlanned, buffer, reason,
                  Status::Error(C::kInvalidArgument,
                                "point buffer capacity {} is below the budget of {} points "
                                "(call PlanBuffer)",
                                buffer->capacity(), config_.max_points));
  }
  if (c.data == nullptr && c.data_size != 0) {
    return Reject(k, R::kInvalidView, buffer, reason,
                  Status::Error(C::kInvalidArgument, "cloud data is null with data size {}",
                                c.data_size));
  }
  if (c.fields == nullptr && c.field_count != 0) {
    return Reject(k, R::kInvalidView, buffer, reason,
                  Status::Error(C::kInvalidArgument, "cloud fields are null with {} fields",
                                c.field_count));
  }
  std::int64_t stamp_ns = 0;
  {
    const Status s = codecs::StampToNs(c.stamp_sec, c.stamp_nanosec, &stamp_ns);
    if (!s.ok()) return Reject(k, R::kInvalidStamp, buffer, reason, s.WithContext("cloud header"));
  }
  if (c.frame_id.size() > PointBuffer::kMaxFrameId) {
    return Reject(k, R::kFrameIdTooLong, buffer, reason,
                  Status::Error(C::kInvalidArgument, "frame_id of {} bytes is longer than {}",
                                c.frame_id.size(), PointBuffer::kMaxFrameId));
  }
  if (c.field_count > kMaxFields) {
    return Reject(k, R::kTooManyFields, buffer, reason,
                  Status::Error(C::kInvalidArgument, "cloud declares {} fields, more than {}",
                                c.field_count, kMaxFields));
  }
  if (c.is_bigendian && config_.big_endian == BigEndianPolicy::kReject) {
    return Reject(k, R::kBigEndianRejected, buffer, reason,
                  Status::Error(C::kUnsupported,
                                "big-endian cloud rejected (big_endian policy is reject)"));
  }

  // Sizes, all in uint64: products of two uint32 cannot overflow it.
  const std::uint64_t points = std::uint64_t{c.width} * c.height;
  if (points > std::numeric_limits<std::uint32_t>::max()) {
    return Reject(k, R::kPointCountOverflow, buffer, reason,
                  Status::Error(C::kInvalidArgument,
                                "width {} * height {} = {} points overflows uint32", c.width,
                                c.height, points));
  }
  if (points > config_.max_points) {
    return Reject(k, R::kOverBudget, buffer, reason,
                  Status::Error(C::kBudgetExceeded,
                                "cloud has {} points (width {} * height {}), more than the budget "
                                "of {}",
                                points, c.width, c.height, config_.max_points));
  }
  if (c.point_step == 0 && points != 0) {
    return Reject(k, R::kZeroPointStep, buffer, reason,
                  Status::Error(C::kInvalidArgument, "point_step is 0 with {} points", points));
  }
  const std::uint64_t min_row = std::uint64_t{c.point_step} * c.width;
  if (c.row_step < min_row) {
    return Reject(k, R::kRowStepTooSmall, buffer, reason,
                  Status::Error(C::kInvalidArgument,
                                "row_step {} is less than point_step {} * width {} = {}",
                                c.row_step, c.point_step, c.width, min_row));
  }
  const std::uint64_t expected_size = std::uint64_t{c.row_step} * c.height;
  if (static_cast<std::uint64_t>(c.data_size) != expected_size) {
    return Reject(k, R::kDataSizeMismatch, buffer, reason,
                  Status::Error(C::kInvalidArgument,
                                "data size {} != row_step {} * height {} = {}", c.data_size,
                                c.row_step, c.height, expected_size));
  }

  // Field resolution: find the used fields by name; bounded by kMaxFields * kSlots.
  Resolved slots[kSlots];
  for (std::size_t i = 0; i < c.field_count; ++i) {
    const CloudFieldView& f = c.fields[i];
    for (std::size_t s = 0; s < kSlots; ++s) {
      if (f.name != kSlotNames[s]) continue;
      if (slots[s].present) {
        return Reject(k, R::kDuplicateField, buffer, reason,
                      Status::Error(C::kInvalidArgument,
                                    "field '{}' appears twice (field {} and field {})",
                                    kSlotNames[s], slots[s].index, i));
      }
      slots[s].present = true;
      slots[s].index = i;
      slots[s].offset = f.offset;
      slots[s].datatype = f.datatype;
      break;
    }
  }
  for (std::size_t s = kX; s <= kZ; ++s) {
    if (!slots[s].present) {
      return Reject(k, R::kMissingXyz, buffer, reason,
                    Status::Error(C::kNotFound, "cloud has no field '{}'", kSlotNames[s]));
    }
  }
  std::size_t time_slot = kSlots;  // none
  if (config_.time_mode == TimeFieldMode::kAuto) {
    for (std::size_t s = kTimestamp; s < kSlots; ++s) {
      if (slots[s].present) {
        time_slot = s;
        break;
      }
    }
  } else if (config_.time_mode != TimeFieldMode::kNone) {
    for (std::size_t s = kTimestamp; s < kSlots; ++s) {
      if (ModeForSlot(s) == config_.time_mode) time_slot = s;
    }
    if (time_slot == kSlots || !slots[time_slot].present) {
      return Reject(k, R::kMissingTimeField, buffer, reason,
                    Status::Error(C::kNotFound, "cloud has no time field '{}' (required by the "
                                                "configured time mode)",
                                  TimeFieldModeName(config_.time_mode)));
    }
  }

  // Validate each used field: x, y, z, intensity (if present), the time field (if any).
  for (std::size_t s = 0; s < kSlots; ++s) {
    const bool used = s <= kIntensity ? slots[s].present : s == time_slot;
    if (!used) continue;
    const CloudFieldView& f = c.fields[slots[s].index];
    const std::uint32_t size = codecs::DatatypeSize(f.datatype);
    if (size == 0) {
      return Reject(k, R::kUnknownDatatype, buffer, reason,
                    Status::Error(C::kInvalidArgument, "field '{}' has unknown datatype {}",
                                  kSlotNames[s], static_cast<unsigned>(f.datatype)));
    }
    if (s <= kZ && f.datatype != static_cast<std::uint8_t>(PointDatatype::kFloat32) &&
        f.datatype != static_cast<std::uint8_t>(PointDatatype::kFloat64)) {
      return Reject(k, R::kUnsupportedXyzDatatype, buffer, reason,
                    Status::Error(C::kUnsupported,
                                  "field '{}' has datatype {} ({}); coordinates must be float32 "
                                  "or float64",
                                  kSlotNames[s], static_cast<unsigned>(f.datatype),
                                  codecs::DatatypeName(f.datatype)));
    }
    if (f.count == 0) {
      return Reject(k, R::kZeroCount, buffer, reason,
                    Status::Error(C::kInvalidArgument, "field '{}' has count 0", kSlotNames[s]));
    }
    const std::uint64_t bytes = std::uint64_t{size} * f.count;
    if (std::uint64_t{f.offset} + bytes > c.point_step) {
      return Reject(k, R::kFieldOutsidePoint, buffer, reason,
                    Status::Error(C::kInvalidArgument,
                                  "field '{}' (offset {}, {} bytes) ends beyond point_step {}",
                                  kSlotNames[s], f.offset, bytes, c.point_step));
    }
  }

  // Run: every read below is at row * row_step + col * point_step + offset with
  // offset + size <= point_step, point_step * width <= row_step and row_step * height == size.
  const bool swap = c.is_bigendian != kHostBigEndian;
  const Resolved& fx = slots[kX];
  const Resolved& fy = slots[kY];
  const Resolved& fz = slots[kZ];
  const Resolved& fi = slots[kIntensity];
  const bool has_time = time_slot != kSlots;
  const Resolved time_field = has_time ? slots[time_slot] : Resolved{};
  const TimeForm form = has_time ? kSlotForms[time_slot] : TimeForm::kNone;

  Point* const out = buffer->points_.get();
  std::size_t kept = 0;
  std::uint64_t non_finite = 0;
  std::int64_t t_min = std::numeric_limits<std::int64_t>::max();
  std::int64_t t_max = std::numeric_limits<std::int64_t>::min();
  for (std::uint32_t row = 0; row < c.height; ++row) {
    const std::uint8_t* const row_data = c.data + static_cast<std::size_t>(row) * c.row_step;
    for (std::uint32_t col = 0; col < c.width; ++col) {
      const std::uint8_t* const p = row_data + static_cast<std::size_t>(col) * c.point_step;
      Point pt;
      if (!ReadCoordinate(p + fx.offset, fx.datatype, swap, &pt.x) ||
          !ReadCoordinate(p + fy.offset, fy.datatype, swap, &pt.y) ||
          !ReadCoordinate(p + fz.offset, fz.datatype, swap, &pt.z)) {
        ++non_finite;
        continue;
      }
      const double t_value = has_time ? ReadNumber(p + time_field.offset, time_field.datatype, swap)
                                      : 0.0;
      if (!PointTime(form, t_value, stamp_ns, &pt.t_ns)) {
        ++non_finite;
        continue;
      }
      pt.intensity = fi.present ? ToFloatClamped(ReadNumber(p + fi.offset, fi.datatype, swap)) : 0.0f;
      if (pt.t_ns < t_min) t_min = pt.t_ns;
      if (pt.t_ns > t_max) t_max = pt.t_ns;
      out[kept++] = pt;
    }
  }

  buffer->size_ = kept;
  if (!c.frame_id.empty()) std::memcpy(buffer->frame_id_, c.frame_id.data(), c.frame_id.size());
  buffer->frame_id_[c.frame_id.size()] = '\0';
  buffer->frame_id_size_ = c.frame_id.size();
  buffer->stamp_ns_ = stamp_ns;
  buffer->min_time_ns_ = kept != 0 ? t_min : stamp_ns;
  buffer->max_time_ns_ = kept != 0 ? t_max : stamp_ns;
  buffer->non_finite_ = non_finite;
  buffer->height_ = c.height;
  buffer->width_ = c.width;
  buffer->time_form_ = form;

  k->accepted_clouds.fetch_add(1, std::memory_order_relaxed);
  k->points_decoded.fetch_add(kept, std::memory_order_relaxed);
  k->non_finite_skipped.fetch_add(non_finite, std::memory_order_relaxed);
  return Status::Ok();
}

Status CloudDecoder::Decode(const sensor_msgs::msg::PointCloud2& cloud, PointBuffer* buffer,
                            RejectReason* reason) noexcept {
  CloudFieldView views[kMaxFields];
  CloudView view;
  if (!codecs::ViewOf(cloud, views, kMaxFields, &view)) {
    return Reject(&counters_, RejectReason::kTooManyFields, buffer, reason,
                  Status::Error(StatusCode::kInvalidArgument, "cloud declares {} fields, more than {}",
                                cloud.fields().size(), kMaxFields));
  }
  return Decode(view, buffer, reason);
}

}  // namespace voxtrav::input
