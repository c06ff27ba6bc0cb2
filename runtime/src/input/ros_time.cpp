#include "voxtrav/runtime/input/ros_time.hpp"

#include "builtin_interfaces/msg/Time.h"

namespace voxtrav::input {

Status RosTimeToNs(std::int32_t sec, std::uint32_t nanosec, std::int64_t* out_ns) noexcept {
  if (nanosec >= static_cast<std::uint32_t>(kNanosPerSecond)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "stamp nanosec {} is not below 1e9 (sec {})", nanosec, sec);
  }
  *out_ns = static_cast<std::int64_t>(sec) * kNanosPerSecond + static_cast<std::int64_t>(nanosec);
  return Status::Ok();
}

Status RosTimeToNs(const builtin_interfaces::msg::Time& stamp, std::int64_t* out_ns) noexcept {
  return RosTimeToNs(stamp.sec(), stamp.nanosec(), out_ns);
}

}  // namespace voxtrav::input
