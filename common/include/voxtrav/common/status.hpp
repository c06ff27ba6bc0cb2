// Status: the result of every fallible call at a boundary (DDS input, files, configuration, Plan).
//
// Contract:
//  - A Status is either ok() or carries a code and a human-readable reason naming what was wrong.
//  - It never allocates: the reason is formatted into a fixed inline buffer (truncated at
//    kMaxMessage - 1 bytes), so a Status can be created on a Run path without touching the heap.
//  - It is [[nodiscard]]: dropping one is a compile error under -Werror.
//  - Thread-safety: a value type; distinct objects may be used from distinct threads.
#pragma once

#include <fmt/format.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>
#include <utility>

namespace voxtrav {

enum class StatusCode : std::uint8_t {
  kOk = 0,
  kInvalidArgument,  // malformed input or configuration
  kOutOfRange,       // a query outside the data's span or bounds
  kBudgetExceeded,   // input larger than what Plan sized for
  kNotFound,         // a file, field, topic or frame that is not there
  kIoError,          // the OS refused a read, write or mapping
  kCorrupt,          // checksums or structure of stored data are wrong
  kUnsupported,      // valid input that this build cannot handle (a newer version, an ISA)
  kUnavailable,      // a resource could not be created (DDS entity, thread)
  kInternal,         // a broken invariant; a bug
};

// Stable lowercase name of a code, e.g. "invalid_argument". Never null.
constexpr const char* StatusCodeName(StatusCode code) noexcept {
  switch (code) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kInvalidArgument: return "invalid_argument";
    case StatusCode::kOutOfRange: return "out_of_range";
    case StatusCode::kBudgetExceeded: return "budget_exceeded";
    case StatusCode::kNotFound: return "not_found";
    case StatusCode::kIoError: return "io_error";
    case StatusCode::kCorrupt: return "corrupt";
    case StatusCode::kUnsupported: return "unsupported";
    case StatusCode::kUnavailable: return "unavailable";
    case StatusCode::kInternal: return "internal";
  }
  return "unknown";
}

class [[nodiscard]] Status {
 public:
  static constexpr std::size_t kMaxMessage = 240;

  Status() noexcept = default;  // ok
  static Status Ok() noexcept { return Status(); }

  // Formats `fmt_str` with fmt's syntax into the inline buffer. Does not allocate for arithmetic,
  // string_view and C-string arguments.
  template <typename... Args>
  static Status Error(StatusCode code, fmt::format_string<Args...> fmt_str, Args&&... args) {
    Status s;
    s.code_ = code;
    const auto r = fmt::format_to_n(s.message_, kMaxMessage - 1, fmt_str, std::forward<Args>(args)...);
    s.message_[r.size < kMaxMessage - 1 ? r.size : kMaxMessage - 1] = '\0';
    return s;
  }

  bool ok() const noexcept { return code_ == StatusCode::kOk; }
  StatusCode code() const noexcept { return code_; }
  // The reason; empty for ok. Valid as long as this Status lives.
  const char* message() const noexcept { return message_; }

  // Prefixes the reason with context ("loading model: " + reason), keeping the code.
  Status WithContext(std::string_view context) const noexcept {
    if (ok()) return *this;
    Status s;
    s.code_ = code_;
    const auto r = fmt::format_to_n(s.message_, kMaxMessage - 1, "{}: {}", context, message_);
    s.message_[r.size < kMaxMessage - 1 ? r.size : kMaxMessage - 1] = '\0';
    return s;
  }

 private:
  StatusCode code_ = StatusCode::kOk;
  char message_[kMaxMessage] = {};
};

}  // namespace voxtrav

// Returns the Status of `expr` from the enclosing function if it is not ok.
#define VOXTRAV_RETURN_IF_ERROR(expr)          \
  do {                                         \
    ::voxtrav::Status voxtrav_status_ = (expr); \
    if (!voxtrav_status_.ok()) return voxtrav_status_; \
  } while (false)
