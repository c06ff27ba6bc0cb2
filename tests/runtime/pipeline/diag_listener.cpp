// Test helper: prints every /diagnostics message the voxtrav daemon publishes as one JSON line,
//   {"wall": <receive time, s since the epoch>, "level": L, "message": "...", "values": {k: v, ...}}
// so the multi-process tests (services_e2e_test.sh, reload_e2e_test.sh) can follow a key such as
// map_fill_percent or fusion over time. Values are strings, as on the wire.
// Usage: diag_listener DOMAIN SECONDS
#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/subscriber.hpp"

namespace {

std::string Json(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += fmt::format("\\u{:04x}", static_cast<int>(c));
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: diag_listener DOMAIN SECONDS\n");
    return 64;
  }
  voxtrav::dds::ParticipantOptions po;
  po.name = "diag_listener";
  po.domain_id = std::atoi(argv[1]);
  std::unique_ptr<voxtrav::dds::Participant> participant;
  if (const voxtrav::Status s = voxtrav::dds::Participant::Create(po, &participant); !s.ok()) {
    std::fprintf(stderr, "diag_listener: %s\n", s.message());
    return 2;
  }
  using Sub = voxtrav::dds::Subscriber<diagnostic_msgs::msg::DiagnosticArrayPubSubType>;
  std::unique_ptr<Sub> sub;
  voxtrav::dds::SubscriberOptions so;
  so.ring_capacity = 8;
  if (const voxtrav::Status s = Sub::Create(*participant, "/diagnostics", voxtrav::dds::QosKind::kReliable,
                                            so, nullptr, &sub);
      !s.ok()) {
    std::fprintf(stderr, "diag_listener: %s\n", s.message());
    return 2;
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(std::atof(argv[2]));
  std::uint64_t received = 0;
  while (std::chrono::steady_clock::now() < end) {
    sub->WaitForData(std::chrono::milliseconds(50));
    while (auto* sample = sub->Acquire()) {
      for (const auto& st : sample->msg.status()) {
        std::string values;
        for (const auto& kv : st.values()) {
          values += fmt::format("{}{}: {}", values.empty() ? "" : ", ", Json(kv.key()), Json(kv.value()));
        }
        fmt::print("{{\"wall\": {:.3f}, \"name\": {}, \"level\": {}, \"message\": {}, \"values\": {{{}}}}}\n",
                   static_cast<double>(sample->receive_time_ns) * 1e-9, Json(st.name()),
                   static_cast<int>(st.level()), Json(st.message()), values);
      }
      std::fflush(stdout);
      ++received;
    }
  }
  return received > 0 ? 0 : 1;
}
