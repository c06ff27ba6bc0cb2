// ROS 2 time (builtin_interfaces/msg/Time: int32 sec, uint32 nanosec) to int64 nanoseconds.
//
// Never allocates, never throws. Thread-safety: pure functions.
#pragma once

#include <cstdint>

#include "voxtrav/common/status.hpp"

namespace builtin_interfaces::msg {
class Time;
}  // namespace builtin_interfaces::msg

namespace voxtrav::input {

constexpr std::int64_t kNanosPerSecond = 1'000'000'000;

// *out_ns = sec * 1e9 + nanosec. Rejects (kInvalidArgument) nanosec >= 1e9; *out_ns is untouched
// then. Every int32 sec fits, so no other input fails.
Status RosTimeToNs(std::int32_t sec, std::uint32_t nanosec, std::int64_t* out_ns) noexcept;
Status RosTimeToNs(const builtin_interfaces::msg::Time& stamp, std::int64_t* out_ns) noexcept;

}  // namespace voxtrav::input
