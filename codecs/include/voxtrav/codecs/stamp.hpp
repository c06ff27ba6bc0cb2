// builtin_interfaces/msg/Time from nanoseconds, as every voxtrav encoder writes a stamp.
//
// Allocation: none. Thread-safety: a plain function on the caller's values.
#pragma once

#include <cstdint>

namespace voxtrav::codecs {

// Splits t_ns (nanoseconds since the Unix epoch) into sec and nanosec by floor division, so that
// stamps before 1970 keep nanosec in [0, 1e9). sec is truncated to int32 (year 2038).
inline void StampFromNs(std::int64_t t_ns, std::int32_t* sec, std::uint32_t* nanosec) noexcept {
  std::int64_t s = t_ns / 1000000000, n = t_ns % 1000000000;
  if (n < 0) {
    n += 1000000000;
    --s;
  }
  *sec = static_cast<std::int32_t>(s);
  *nanosec = static_cast<std::uint32_t>(n);
}

}  // namespace voxtrav::codecs
