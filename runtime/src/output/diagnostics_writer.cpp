#include "voxtrav/runtime/output/diagnostics_writer.hpp"

namespace voxtrav::output {

void DiagnosticsWriter::Plan(const Limits& limits, std::string_view name,
                             std::string_view hardware_id) {
  array_ = diagnostic_msgs::msg::DiagnosticArray();
  array_.header().frame_id().clear();
  array_.status().resize(1);
  diagnostic_msgs::msg::DiagnosticStatus& status = array_.status()[0];
  status.name(std::string(name));
  status.hardware_id(std::string(hardware_id));
  status.message().reserve(limits.message_bytes);
  capacity_ = limits.values;
  status.values().clear();
  status.values().reserve(capacity_);
  spare_.clear();
  spare_.reserve(capacity_);
  for (std::size_t i = 0; i < capacity_; ++i) {
    diagnostic_msgs::msg::KeyValue kv;
    kv.key().reserve(limits.key_bytes);
    kv.value().reserve(limits.value_bytes);
    spare_.push_back(std::move(kv));
  }
  key_scratch_.assign(limits.key_bytes, '\0');
  value_scratch_.assign(limits.value_bytes, '\0');
  message_scratch_.assign(limits.message_bytes, '\0');
  count_ = 0;
  problems_ = 0;
  truncated_ = 0;
}

void DiagnosticsWriter::Begin() noexcept {
  count_ = 0;
  problems_ = 0;
  mutable_message().clear();
}

void DiagnosticsWriter::Append(std::string* s, std::string_view text) noexcept {
  const std::size_t room = s->capacity() - s->size();
  if (text.size() > room) {
    ++truncated_;
    text = text.substr(0, room);
  }
  s->append(text.data(), text.size());
}

void DiagnosticsWriter::Add(std::string_view key, std::string_view value) noexcept {
  if (count_ == capacity_) {
    ++truncated_;
    return;
  }
  std::vector<diagnostic_msgs::msg::KeyValue>& v = values();
  if (count_ == v.size()) {
    v.push_back(std::move(spare_.back()));  // within the reserved capacity; moves the buffers
    spare_.pop_back();
  }
  diagnostic_msgs::msg::KeyValue& kv = v[count_++];
  kv.key().clear();
  Append(&kv.key(), key);
  kv.value().clear();
  Append(&kv.value(), value);
}

void DiagnosticsWriter::AddProblem(std::string_view text) noexcept {
  if (problems_++ != 0) Append(&mutable_message(), "; ");
  Append(&mutable_message(), text);
}

const diagnostic_msgs::msg::DiagnosticArray& DiagnosticsWriter::Finish(std::uint8_t level,
                                                                      std::int64_t stamp_ns) noexcept {
  std::vector<diagnostic_msgs::msg::KeyValue>& v = values();
  while (v.size() > count_) {
    spare_.push_back(std::move(v.back()));
    v.pop_back();
  }
  array_.status()[0].level(level);
  array_.header().stamp().sec(static_cast<std::int32_t>(stamp_ns / 1000000000));
  array_.header().stamp().nanosec(static_cast<std::uint32_t>(stamp_ns % 1000000000));
  return array_;
}

}  // namespace voxtrav::output
