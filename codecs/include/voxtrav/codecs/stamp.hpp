// builtin_interfaces/msg/Time <-> nanoseconds since the Unix epoch, as every voxtrav decoder reads
// a stamp and every encoder writes one.
//
// Allocation: none; never throws. Thread-safety: plain functions on the caller's values.
#pragma once

#include <cstdint>

#include "voxtrav/common/status.hpp"

namespace builtin_interfaces::msg {
class Time;
}  // namespace builtin_interfaces::msg

namespace voxtrav::codecs {

inline constexpr std::int64_t kNanosPerSecond = 1'000'000'000;

// sec * 1e9 + nanosec into *out_ns. kInvalidArgument (naming both values, *out_ns untouched) when
// nanosec >= 1e9, which ROS 2 never writes.
[[nodiscard]] Status StampToNs(std::int32_t sec, std::uint32_t nanosec,
                               std::int64_t* out_ns) noexcept;
[[nodiscard]] Status StampToNs(const builtin_interfaces::msg::Time& stamp,
                               std::int64_t* out_ns) noexcept;

// Splits t_ns into sec and nanosec by floor division, so that stamps before 1970 keep nanosec in
// [0, 1e9). sec is truncated to int32 (year 2038).
inline void StampFromNs(std::int64_t t_ns, std::int32_t* sec, std::uint32_t* nanosec) noexcept {
  std::int64_t s = t_ns / kNanosPerSecond, n = t_ns % kNanosPerSecond;
  if (n < 0) {
    n += kNanosPerSecond;
    --s;
  }
  *sec = static_cast<std::int32_t>(s);
  *nanosec = static_cast<std::uint32_t>(n);
}
void StampFromNs(std::int64_t t_ns, builtin_interfaces::msg::Time* stamp) noexcept;

}  // namespace voxtrav::codecs
