// PointBuffer: the preallocated output of CloudDecoder, one decoded lidar cloud.
//
// Units and frames: positions in metres in the cloud's own frame (frame_id(), the PointCloud2
// header.frame_id); times are absolute, int64 nanoseconds on the clock of the cloud's header stamp.
//
// Ownership: owns its storage. Plan() allocates it once; nothing else allocates. Move-only.
// Thread-safety: a plain value; one thread writes it (CloudDecoder::Decode), readers must be
// synchronised with that writer by the caller.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string_view>

#include "voxtrav/common/status.hpp"

namespace voxtrav::input {

class CloudDecoder;

// One decoded point. 24 bytes.
struct Point {
  float x = 0.0f;          // metres, cloud frame
  float y = 0.0f;          // metres, cloud frame
  float z = 0.0f;          // metres, cloud frame
  float intensity = 0.0f;  // driver units converted to float; 0 when the cloud has no intensity
  std::int64_t t_ns = 0;   // absolute time of the point, ns (the header stamp if no per-point time)
};

// Which per-point time field a decoded cloud used.
enum class TimeForm : std::uint8_t {
  kNone = 0,                  // no per-point time: every point carries the header stamp
  kAbsoluteSeconds,           // "timestamp": absolute seconds (RoboSense, Hesai), float64 usually
  kRelativeNanoseconds,       // "t": ns after the header stamp (Ouster), uint32 usually
  kRelativeSeconds,           // "time": seconds after the header stamp (Velodyne, Hesai), float32
  kRelativeOffsetNanoseconds  // "offset_time": ns after the header stamp (Livox), uint32 usually
};

// Stable lowercase name, e.g. "relative_nanoseconds". Never null.
const char* TimeFormName(TimeForm form) noexcept;

class PointBuffer {
 public:
  // Longest frame_id kept; CloudDecoder rejects clouds with longer frame ids.
  static constexpr std::size_t kMaxFrameId = 127;
  // Upper bound on Plan()'s capacity (about 200 MB of points).
  static constexpr std::size_t kMaxCapacity = std::size_t{1} << 23;

  PointBuffer() noexcept = default;
  PointBuffer(PointBuffer&&) noexcept = default;
  PointBuffer& operator=(PointBuffer&&) noexcept = default;
  PointBuffer(const PointBuffer&) = delete;
  PointBuffer& operator=(const PointBuffer&) = delete;

  // Plan: allocates room for `capacity` points (1 .. kMaxCapacity) and clears the buffer.
  // Allocates; call at set-up, not on a Run path.
  Status Plan(std::size_t capacity);

  // Empties the buffer (keeps the storage). Never allocates.
  void Clear() noexcept;

  std::size_t capacity() const noexcept { return capacity_; }
  std::size_t size() const noexcept { return size_; }
  bool empty() const noexcept { return size_ == 0; }
  const Point* data() const noexcept { return points_.get(); }
  const Point* begin() const noexcept { return points_.get(); }
  const Point* end() const noexcept { return points_.get() + size_; }
  // Precondition: i < size().
  const Point& operator[](std::size_t i) const noexcept { return points_[i]; }

  // Metadata of the last successfully decoded cloud (all zero / empty after Clear or a reject).
  std::string_view frame_id() const noexcept { return std::string_view(frame_id_, frame_id_size_); }
  std::int64_t stamp_ns() const noexcept { return stamp_ns_; }        // header stamp, ns
  std::int64_t min_time_ns() const noexcept { return min_time_ns_; }  // earliest point time, ns
  std::int64_t max_time_ns() const noexcept { return max_time_ns_; }  // latest point time, ns
  // (min and max equal stamp_ns() when no point was kept.)
  std::uint64_t non_finite() const noexcept { return non_finite_; }  // points skipped as non-finite
  std::uint32_t height() const noexcept { return height_; }          // input rows
  std::uint32_t width() const noexcept { return width_; }            // input columns
  TimeForm time_form() const noexcept { return time_form_; }

 private:
  friend class CloudDecoder;

  std::unique_ptr<Point[]> points_;
  std::size_t capacity_ = 0;
  std::size_t size_ = 0;
  char frame_id_[kMaxFrameId + 1] = {};
  std::size_t frame_id_size_ = 0;
  std::int64_t stamp_ns_ = 0;
  std::int64_t min_time_ns_ = 0;
  std::int64_t max_time_ns_ = 0;
  std::uint64_t non_finite_ = 0;
  std::uint32_t height_ = 0;
  std::uint32_t width_ = 0;
  TimeForm time_form_ = TimeForm::kNone;
};

}  // namespace voxtrav::input
