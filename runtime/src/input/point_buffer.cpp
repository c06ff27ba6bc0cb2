#include "voxtrav/runtime/input/point_buffer.hpp"

#include <new>

namespace voxtrav::input {

const char* TimeFormName(TimeForm form) noexcept {
  switch (form) {
    case TimeForm::kNone: return "none";
    case TimeForm::kAbsoluteSeconds: return "absolute_seconds";
    case TimeForm::kRelativeNanoseconds: return "relative_nanoseconds";
    case TimeForm::kRelativeSeconds: return "relative_seconds";
    case TimeForm::kRelativeOffsetNanoseconds: return "relative_offset_nanoseconds";
  }
  return "unknown";
}

Status PointBuffer::Plan(std::size_t capacity) {
  if (capacity == 0 || capacity > kMaxCapacity) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "point buffer capacity {} is outside 1..{}", capacity, kMaxCapacity);
  }
  std::unique_ptr<Point[]> points(new (std::nothrow) Point[capacity]);
  if (!points) {
    return Status::Error(StatusCode::kUnavailable, "cannot allocate {} points", capacity);
  }
  points_ = std::move(points);
  capacity_ = capacity;
  Clear();
  return Status::Ok();
}

void PointBuffer::Clear() noexcept {
  size_ = 0;
  frame_id_[0] = '\0';
  frame_id_size_ = 0;
  stamp_ns_ = 0;
  min_time_ns_ = 0;
  max_time_ns_ = 0;
  non_finite_ = 0;
  height_ = 0;
  width_ = 0;
  time_form_ = TimeForm::kNone;
}

}  // namespace voxtrav::input
