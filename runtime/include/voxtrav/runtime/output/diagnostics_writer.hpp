// DiagnosticsWriter: the daemon's DiagnosticArray (one DiagnosticStatus) built in place, period
// after period, without allocating once planned.
//
//   writer.Plan(limits, "voxtrav: pipeline", "voxtrav");     // allocates everything, once
//   writer.Begin();                                            // each period:
//   writer.AddF("risk_rate_hz", "{:.2f}", rate);
//   writer.AddF(writer.KeyF("clouds_{}", name), "{}", n);
//   writer.AddProblemF("sensor '{}' silent for {:.1f} s", name, s);   // joined with "; "
//   publisher.Write(writer.Finish(level, stamp_ns));
//
// Theory: Plan reserves `limits.values` KeyValue pairs whose key and value strings each hold
// `key_bytes` / `value_bytes`, and the message string. Text is formatted with fmt::format_to_n
// into fixed scratch buffers and assigned within a string's capacity, which never allocates. The
// number of pairs changes between periods (rejection reasons appear once non-zero): pairs beyond
// this period's count are moved to a spare list (a move keeps a string's buffer) and moved back
// when needed, so the status' sequence has exactly the pairs added and no string is ever freed or
// reallocated. Text longer than planned is cut and counted (truncated()); the caller plans sizes
// from its configuration so that never happens.
//
// Thread-safety: one thread at a time. Plan allocates; everything else is noexcept and allocation
// free. Formatting with a format string checked at compile time does not throw.
#pragma once

#include <fmt/format.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "diagnostic_msgs/msg/DiagnosticArray.h"

namespace voxtrav::output {

class DiagnosticsWriter {
 public:
  struct Limits {
    std::size_t values = 128;       // pairs per status
    std::size_t key_bytes = 64;     // longest key
    std::size_t value_bytes = 64;   // longest value
    std::size_t message_bytes = 1024;
  };

  // Allocates the status, every pair and every buffer. Call once before the first Begin().
  void Plan(const Limits& limits, std::string_view name, std::string_view hardware_id);

  // Starts a status: no pairs, empty message.
  void Begin() noexcept;

  // Appends one pair (cut to the planned sizes).
  void Add(std::string_view key, std::string_view value) noexcept;
  template <typename... Args>
  void AddF(std::string_view key, fmt::format_string<Args...> f, Args&&... args) noexcept {
    Add(key, Format(&value_scratch_, f, std::forward<Args>(args)...));
  }
  // A formatted key, valid until the next KeyF (pass it straight to Add / AddF).
  template <typename... Args>
  std::string_view KeyF(fmt::format_string<Args...> f, Args&&... args) noexcept {
    return Format(&key_scratch_, f, std::forward<Args>(args)...);
  }

  // Appends one problem to the message; problems are joined with "; ".
  void AddProblem(std::string_view text) noexcept;
  template <typename... Args>
  void AddProblemF(fmt::format_string<Args...> f, Args&&... args) noexcept {
    AddProblem(Format(&message_scratch_, f, std::forward<Args>(args)...));
  }
  std::size_t problems() const noexcept { return problems_; }
  // Sets the message outright (the no-problem message).
  template <typename... Args>
  void SetMessageF(fmt::format_string<Args...> f, Args&&... args) noexcept {
    mutable_message().clear();
    Append(&mutable_message(), Format(&message_scratch_, f, std::forward<Args>(args)...));
  }

  // Ends the status: level, header stamp (ns since the epoch), exactly the pairs added.
  const diagnostic_msgs::msg::DiagnosticArray& Finish(std::uint8_t level, std::int64_t stamp_ns) noexcept;

  const diagnostic_msgs::msg::DiagnosticArray& array() const noexcept { return array_; }
  const std::string& message() const noexcept { return array_.status()[0].message(); }
  // Texts cut because they were longer than planned, since Plan (0 when planned right).
  std::uint64_t truncated() const noexcept { return truncated_; }

 private:
  std::string& mutable_message() noexcept { return array_.status()[0].message(); }
  std::vector<diagnostic_msgs::msg::KeyValue>& values() noexcept {
    return array_.status()[0].values();
  }
  void Append(std::string* s, std::string_view text) noexcept;

  template <typename... Args>
  std::string_view Format(std::vector<char>* buf, fmt::format_string<Args...> f,
                          Args&&... args) noexcept {
    const auto r = fmt::format_to_n(buf->data(), buf->size(), f, std::forward<Args>(args)...);
    if (r.size > buf->size()) ++truncated_;
    return {buf->data(), std::min(r.size, buf->size())};
  }

  diagnostic_msgs::msg::DiagnosticArray array_;
  std::vector<diagnostic_msgs::msg::KeyValue> spare_;  // planned pairs not in this status
  std::size_t capacity_ = 0;                          // pairs planned
  std::size_t count_ = 0;                             // pairs added to this status
  std::size_t problems_ = 0;
  std::vector<char> key_scratch_, value_scratch_, message_scratch_;
  std::uint64_t truncated_ = 0;
};

}  // namespace voxtrav::output
