// CloudDecoder: sensor_msgs/msg/PointCloud2 -> PointBuffer, with full validation.
//
// Load / Plan / Run:
//   Load  CloudDecoder::Create(config, &decoder) validates the configuration (allocates the
//         decoder).
//   Plan  decoder->PlanBuffer(&buffer) sizes a PointBuffer for the point budget (allocates).
//   Run   decoder->Decode(cloud, &buffer) never allocates, never throws, never reads outside the
//         cloud's data, and runs loops bounded by the cloud's own (validated) size.
//
// Output: x, y, z (metres, in the cloud's frame_id), intensity (float, 0 if the cloud has none) and
// the absolute time of each point in int64 ns: the header stamp plus the point's relative time, the
// point's absolute time, or the header stamp when the cloud has no per-point time.
//
// Accepted input:
//   - x, y, z as FLOAT32 or FLOAT64, each independently; intensity of any numeric datatype.
//   - per-point time, by TimeFieldMode; in kAuto the first of these fields present is used:
//       "timestamp"   absolute seconds          (RoboSense, Hesai; float64)
//       "t"           ns after the stamp        (Ouster; uint32)
//       "time"        seconds after the stamp   (Velodyne, Hesai; float32)
//       "offset_time" ns after the stamp        (Livox; uint32)
//     any numeric datatype is accepted for these, read in the form's unit.
//   - organized (height > 1, rows padded to row_step) and unorganized clouds.
//   - big-endian data, byte-swapped (BigEndianPolicy::kSwap) or rejected (kReject).
// Fields with other names ("ring", "reflectivity", ...) are ignored and never validated or read.
// A field with count > 1 is read from its first element.
//
// Points whose x, y or z is NaN/Inf (no-return points in organized clouds), or whose time is NaN/Inf
// or not representable in int64 ns, are skipped and counted (PointBuffer::non_finite()).
//
// Every rejected cloud returns a Status naming the field or number at fault, increments the counter
// of its RejectReason, and leaves the buffer empty (size() == 0, metadata cleared).
//
// Thread-safety: Decode may be called by one thread at a time per decoder. counters() may be read
// from any thread at any time (relaxed atomics: each value is exact, values are not a snapshot).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string_view>

#include "voxtrav/codecs/pointcloud2.hpp"
#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/point_buffer.hpp"

namespace sensor_msgs::msg {
class PointCloud2;
}  // namespace sensor_msgs::msg

namespace voxtrav::input {

enum class TimeFieldMode : std::uint8_t {
  kAuto = 0,          // the first of timestamp, t, time, offset_time present; none -> header stamp
  kNone,              // ignore any per-point time: every point gets the header stamp
  kTimestamp,         // require "timestamp", absolute seconds
  kT,                 // require "t", ns relative to the stamp
  kTime,              // require "time", seconds relative to the stamp
  kOffsetTime,        // require "offset_time", ns relative to the stamp
};

enum class BigEndianPolicy : std::uint8_t {
  kSwap = 0,  // byte-swap big-endian clouds (default)
  kReject,    // reject them (RejectReason::kBigEndianRejected)
};

struct CloudDecoderConfig {
  // Largest cloud accepted, in points (width * height, kept or skipped); 1 .. PointBuffer::kMaxCapacity.
  std::size_t max_points = 0;
  TimeFieldMode time_mode = TimeFieldMode::kAuto;
  BigEndianPolicy big_endian = BigEndianPolicy::kSwap;

  // kInvalidArgument naming the bad setting. Does not allocate.
  Status Validate() const noexcept;
};

// Why a cloud was rejected. Values index CloudDecoderCounters::rejected; names are stable.
enum class RejectReason : std::uint8_t {
  kBufferNotPlanned = 0,     // null output, or a buffer smaller than the budget
  kInvalidView,              // null data or fields pointer with a non-zero size
  kInvalidStamp,             // header stamp nanosec >= 1e9
  kFrameIdTooLong,           // frame_id longer than PointBuffer::kMaxFrameId
  kTooManyFields,            // more than CloudDecoder::kMaxFields fields
  kBigEndianRejected,        // big-endian data with BigEndianPolicy::kReject
  kPointCountOverflow,       // width * height does not fit in uint32
  kOverBudget,               // width * height > max_points
  kZeroPointStep,            // point_step == 0 with points
  kRowStepTooSmall,          // row_step < point_step * width
  kDataSizeMismatch,         // data size != row_step * height
  kDuplicateField,           // a used field name appears twice
  kMissingXyz,               // no x, y or z field
  kMissingTimeField,         // the explicit TimeFieldMode's field is absent
  kUnknownDatatype,          // a used field's datatype is not 1..8
  kUnsupportedXyzDatatype,   // x, y or z not FLOAT32/FLOAT64
  kZeroCount,                // a used field with count 0
  kFieldOutsidePoint,        // offset + size * count > point_step on a used field
  kCount                     // number of reasons; not a reason
};
constexpr std::size_t kRejectReasonCount = static_cast<std::size_t>(RejectReason::kCount);

// Stable lowercase name, e.g. "field_outside_point_step". Never null.
const char* RejectReasonName(RejectReason reason) noexcept;

// Counters since construction. All relaxed atomics, readable from any thread.
struct CloudDecoderCounters {
  std::array<std::atomic<std::uint64_t>, kRejectReasonCount> rejected{};
  std::atomic<std::uint64_t> accepted_clouds{0};
  std::atomic<std::uint64_t> points_decoded{0};       // points written to buffers
  std::atomic<std::uint64_t> non_finite_skipped{0};   // points skipped as non-finite

  std::uint64_t Rejected(RejectReason reason) const noexcept {
    return rejected[static_cast<std::size_t>(reason)].load(std::memory_order_relaxed);
  }
  std::uint64_t TotalRejected() const noexcept;
};

// The view a cloud is decoded from (codecs/pointcloud2.hpp), with its PointField datatypes.
using codecs::CloudFieldView;
using codecs::CloudView;
using codecs::PointDatatype;

class CloudDecoder {
 public:
  // Most fields a cloud may declare (real drivers publish at most about a dozen).
  static constexpr std::size_t kMaxFields = 64;

  // Load: validates `config` and creates the decoder. Allocates.
  static Status Create(const CloudDecoderConfig& config, std::unique_ptr<CloudDecoder>* out);

  CloudDecoder(const CloudDecoder&) = delete;
  CloudDecoder& operator=(const CloudDecoder&) = delete;

  // Plan: sizes `buffer` for config().max_points. Allocates.
  Status PlanBuffer(PointBuffer* buffer) const;

  // Run: decodes `cloud` into `buffer` (which must have capacity >= max_points). On success the
  // buffer holds the kept points in row-major input order plus the cloud's metadata; on failure it
  // is empty, the reason's counter is incremented and, if `reason` is not null, *reason is set.
  // Never allocates, never throws.
  Status Decode(const CloudView& cloud, PointBuffer* buffer, RejectReason* reason = nullptr) noexcept;
  // Forwards to the view overload (borrowing the message's fields and data).
  Status Decode(const sensor_msgs::msg::PointCloud2& cloud, PointBuffer* buffer,
                RejectReason* reason = nullptr) noexcept;

  const CloudDecoderConfig& config() const noexcept { return config_; }
  const CloudDecoderCounters& counters() const noexcept { return counters_; }

 private:
  explicit CloudDecoder(const CloudDecoderConfig& config) noexcept : config_(config) {}

  CloudDecoderConfig config_;
  CloudDecoderCounters counters_;
};

}  // namespace voxtrav::input
