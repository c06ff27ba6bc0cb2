#include "voxtrav/codecs/stamp.hpp"

#include "builtin_interfaces/msg/Time.h"

namespace voxtrav::codecs {

Status StampToNs(std::int32_t sec, std::uint32_t nanosec, std::int64_t* out_ns) noexcept {
  if (nanosec >= static_cast<std::uint32_t>(kNanosPerSecond)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "stamp nanosec {} is not below 1e9 (sec {})", nanosec, sec);
  }
  *out_ns = static_cast<std::int64_t>(sec) * kNanosPerSecond + static_cast<std::int64_t>(nanosec);
  return Status::Ok();
}

Status StampToNs(const builtin_interfaces::msg::Time& stamp, std::int64_t* out_ns) noexcept {
  return StampToNs(stamp.sec(), stamp.nanosec(), out_ns);
}

void StampFromNs(std::int64_t t_ns, builtin_interfaces::msg::Time* stamp) noexcept {
  StampFromNs(t_ns, &stamp->sec(), &stamp->nanosec());
}

}  // namespace voxtrav::codecs
