// replay_test_tool: helpers of the replay tests (test code: allocates freely).
//
//   replay_test_tool convert IN OUT FORMAT
//       Copies every message of bag IN (any storage voxtrav::bag reads) to OUT, same topics, types,
//       definitions, QoS, bytes and log times, as FORMAT: mcap-none | mcap-lz4 | mcap-zstd |
//       mcap-nosummary (zstd, no summary section) | db3 (rosbag2's SQLite layout).
//   replay_test_tool corrupt IN OUT.mcap SEED
//       As convert to mcap-zstd, but every message's bytes are damaged (a few bits flipped, every
//       third message also cut short; random from SEED): a bag whose container is valid (CRCs
//       match) and whose messages are not.
//   replay_test_tool capture OUT.mcap DOMAIN SECONDS
//       Subscribes to the daemon's outputs (/voxtrav/risk, /voxtrav/risk_map, /diagnostics) on DDS
//       domain DOMAIN for SECONDS and records every sample taken as CDR into OUT.mcap, log time =
//       the header stamp (what the live daemon sent, to compare with a replay).
//   replay_test_tool compare LIVE.mcap REPLAY.mcap MIN_MAPS SWEEPS
//       The live run is comparable when its last /diagnostics has nothing dropped, skipped,
//       undecodable or incomplete and counted SWEEPS clouds per sensor and SWEEPS poses (exit 3
//       otherwise, naming the counter). Then every live /voxtrav/risk and /voxtrav/risk_map
//       message must be byte-identical to the replay's message of the same header stamp, and at
//       least MIN_MAPS of each must have been compared (exit 1 naming the first difference).
#include <fmt/format.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/bag/bag_reader.hpp"
#include "voxtrav/bag/db3.hpp"
#include "voxtrav/bag/dds_record.hpp"
#include "voxtrav/bag/mcap_writer.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/safe_type.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace {

using voxtrav::Status;
namespace bag = voxtrav::bag;

int Fail(const std::string& what, int code = 1) {
  fmt::print(stderr, "replay_test_tool: {}\n", what);
  return code;
}

struct Message {
  std::size_t topic;
  std::int64_t log_ns, publish_ns;
  std::vector<std::uint8_t> data;
};

Status ReadAll(const std::string& path, std::vector<bag::TopicInfo>* topics,
               std::vector<Message>* out) {
  std::unique_ptr<bag::BagReader> reader;
  VOXTRAV_RETURN_IF_ERROR(bag::BagReader::Open(path, {}, &reader));
  *topics = reader->topics();
  bag::MessageView m;
  for (bool more = true;;) {
    VOXTRAV_RETURN_IF_ERROR(reader->Next(&m, &more));
    if (!more) break;
    out->push_back({m.topic, m.log_time_ns, m.publish_time_ns,
                    std::vector<std::uint8_t>(m.data, m.data + m.size)});
  }
  return Status::Ok();
}

int Convert(const std::string& in, const std::string& out, const std::string& format,
            unsigned corrupt_seed = 0) {
  std::vector<bag::TopicInfo> topics;
  std::vector<Message> messages;
  if (Status s = ReadAll(in, &topics, &messages); !s.ok()) return Fail(s.message());
  if (corrupt_seed != 0) {
    std::mt19937 rng(corrupt_seed);
    for (std::size_t i = 0; i < messages.size(); ++i) {
      std::vector<std::uint8_t>& d = messages[i].data;
      if (d.empty()) continue;
      for (int k = 0; k < 4; ++k)
        d[rng() % d.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
      if (i % 3 == 0) d.resize(rng() % d.size());
    }
  }
  if (format == "db3") {
    std::unique_ptr<bag::Db3Writer> w;
    if (Status s = bag::Db3Writer::Create(out, 4096, &w); !s.ok()) return Fail(s.message());
    std::vector<std::int64_t> ids(topics.size());
    for (std::size_t i = 0; i < topics.size(); ++i) {
      if (Status s = w->AddTopic(topics[i].name, topics[i].type, topics[i].offered_qos_profiles,
                                 topics[i].definition, &ids[i]);
          !s.ok()) {
        return Fail(s.message());
      }
    }
    for (const Message& m : messages) {
      if (Status s = w->Write(ids[m.topic], m.log_ns, m.data.data(), m.data.size()); !s.ok()) {
        return Fail(s.message());
      }
    }
    if (Status s = w->Close(); !s.ok()) return Fail(s.message());
    return 0;
  }
  bag::McapWriterOptions o;
  if (format == "mcap-none") {
    o.compression = bag::McapCompression::kNone;
  } else if (format == "mcap-lz4") {
    o.compression = bag::McapCompression::kLz4;
  } else if (format == "mcap-zstd") {
    o.compression = bag::McapCompression::kZstd;
  } else if (format == "mcap-nosummary") {
    o.summary = false;
  } else {
    return Fail("convert: unknown format " + format, 2);
  }
  o.chunk_bytes = std::size_t{1} << 20;  // several chunks
  std::unique_ptr<bag::McapWriter> w;
  if (Status s = bag::McapWriter::Create(out, o, &w); !s.ok()) return Fail(s.message());
  std::vector<std::uint16_t> channels(topics.size());
  for (std::size_t i = 0; i < topics.size(); ++i) {
    const bag::TopicInfo& t = topics[i];
    std::uint16_t schema = 0;
    if (Status s = w->AddSchema(t.type, t.definition_encoding, t.definition, &schema); !s.ok()) {
      return Fail(s.message());
    }
    if (Status s = w->AddChannel(t.name, t.serialization_format, schema,
                                 {{"offered_qos_profiles", t.offered_qos_profiles}}, &channels[i]);
        !s.ok()) {
      return Fail(s.message());
    }
  }
  for (const Message& m : messages) {
    if (Status s =
            w->Write(channels[m.topic], m.log_ns, m.publish_ns, m.data.data(), m.data.size());
        !s.ok()) {
      return Fail(s.message());
    }
  }
  if (Status s = w->Close(); !s.ok()) return Fail(s.message());
  return 0;
}

std::int64_t StampOf(const builtin_interfaces::msg::Time& t) {
  return static_cast<std::int64_t>(t.sec()) * 1000000000LL + t.nanosec();
}

int Capture(const std::string& out, int domain, double seconds) {
  namespace dds = voxtrav::dds;
  dds::ParticipantOptions po;
  po.name = "replay_capture";
  po.domain_id = domain;
  std::unique_ptr<dds::Participant> participant;
  if (Status s = dds::Participant::Create(po, &participant); !s.ok()) return Fail(s.message());
  dds::SubscriberOptions so;
  so.ring_capacity = 64;
  std::unique_ptr<dds::Subscriber<sensor_msgs::msg::PointCloud2PubSubType>> risk;
  std::unique_ptr<dds::Subscriber<voxtrav_msgs::msg::RiskMapPubSubType>> native;
  std::unique_ptr<dds::Subscriber<diagnostic_msgs::msg::DiagnosticArrayPubSubType>> diag;
  so.thread_name = "cap-risk";
  if (Status s = decltype(risk)::element_type::Create(*participant, "/voxtrav/risk",
                                                      dds::QosKind::kReliable, so, {}, &risk);
      !s.ok()) {
    return Fail(s.message());
  }
  so.thread_name = "cap-native";
  if (Status s = decltype(native)::element_type::Create(
          *participant, "/voxtrav/risk_map", dds::QosKind::kSharedLatest, so, {}, &native);
      !s.ok()) {
    return Fail(s.message());
  }
  so.thread_name = "cap-diag";
  if (Status s = decltype(diag)::element_type::Create(*participant, "/diagnostics",
                                                      dds::QosKind::kReliable, so, {}, &diag);
      !s.ok()) {
    return Fail(s.message());
  }
  std::unique_ptr<bag::McapWriter> w;
  if (Status s = bag::McapWriter::Create(out, {}, &w); !s.ok()) return Fail(s.message());
  bag::Ros2Channel<sensor_msgs::msg::PointCloud2PubSubType> risk_ch;
  bag::Ros2Channel<voxtrav_msgs::msg::RiskMapPubSubType> native_ch;
  bag::Ros2Channel<diagnostic_msgs::msg::DiagnosticArrayPubSubType> diag_ch;
  if (!risk_ch.Create(*w, "/voxtrav/risk", "").ok() ||
      !native_ch.Create(*w, "/voxtrav/risk_map", "").ok() ||
      !diag_ch.Create(*w, "/diagnostics", "").ok()) {
    return Fail("capture: channels");
  }
  std::size_t counts[3] = {0, 0, 0};
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    risk->WaitForData(std::chrono::milliseconds(5));
    while (auto* smp = risk->Acquire()) {
      if (Status s = risk_ch.Write(*w, smp->msg, StampOf(smp->msg.header().stamp())); !s.ok()) {
        return Fail(s.message());
      }
      ++counts[0];
    }
    risk->Release();
    while (auto* smp = native->Acquire()) {
      if (Status s = native_ch.Write(*w, smp->msg, StampOf(smp->msg.stamp())); !s.ok()) {
        return Fail(s.message());
      }
      ++counts[1];
    }
    native->Release();
    while (auto* smp = diag->Acquire()) {
      if (Status s = diag_ch.Write(*w, smp->msg, StampOf(smp->msg.header().stamp())); !s.ok()) {
        return Fail(s.message());
      }
      ++counts[2];
    }
    diag->Release();
  }
  risk->Stop();
  native->Stop();
  diag->Stop();
  if (Status s = w->Close(); !s.ok()) return Fail(s.message());
  fmt::print("capture: {} risk clouds ({} dropped), {} risk maps ({} dropped), {} diagnostics\n",
             counts[0], risk->dropped(), counts[1], native->dropped(), counts[2]);
  return 0;
}

int Compare(const std::string& live_path, const std::string& replay_path, std::size_t min_maps,
            std::uint64_t sweeps) {
  std::vector<bag::TopicInfo> lt, rt;
  std::vector<Message> live, replay;
  if (Status s = ReadAll(live_path, &lt, &live); !s.ok()) return Fail(s.message());
  if (Status s = ReadAll(replay_path, &rt, &replay); !s.ok()) return Fail(s.message());

  // The live run's last diagnostics: was it the same input, without drops?
  voxtrav::dds::SafePubSubType<diagnostic_msgs::msg::DiagnosticArrayPubSubType> diag_type;
  diagnostic_msgs::msg::DiagnosticArray last;
  bool have_diag = false;
  for (const Message& m : live) {
    if (lt[m.topic].name != "/diagnostics") continue;
    eprosima::fastrtps::rtps::SerializedPayload_t p(static_cast<std::uint32_t>(m.data.size()));
    std::memcpy(p.data, m.data.data(), m.data.size());
    p.length = static_cast<std::uint32_t>(m.data.size());
    if (!diag_type.deserialize(&p, &last)) return Fail("compare: live diagnostics do not decode");
    have_diag = true;
  }
  if (!have_diag || last.status().empty()) return Fail("compare: no live diagnostics", 3);
  std::map<std::string, std::string> values;
  for (const auto& kv : last.status()[0].values()) values[kv.key()] = kv.value();
  for (const auto& [key, value] : values) {
    const bool loss = key.rfind("dropped_", 0) == 0 || key.rfind("undecodable_", 0) == 0 ||
                      key == "skipped_windows" || key == "incomplete_sweeps" ||
                      key == "windows_before_reset" || key == "tf_dropped" ||
                      key == "tf_undecodable";
    if (loss && value != "0") {
      return Fail(fmt::format("live run not comparable: {} = {}", key, value), 3);
    }
    const bool want_sweeps = key.rfind("clouds_", 0) == 0 || key == "poses_received";
    if (want_sweeps && value != std::to_string(sweeps)) {
      return Fail(
          fmt::format("live run not comparable: {} = {}, the bag has {}", key, value, sweeps), 3);
    }
  }

  std::map<std::pair<std::string, std::string>, const Message*> by_stamp;  // (topic, stamp bytes)
  for (const Message& m : replay) {
    if (m.data.size() < 12) continue;
    by_stamp[{rt[m.topic].name, std::string(m.data.begin() + 4, m.data.begin() + 12)}] = &m;
  }
  std::map<std::string, std::size_t> compared;
  for (const Message& m : live) {
    const std::string& topic = lt[m.topic].name;
    if (topic != "/voxtrav/risk" && topic != "/voxtrav/risk_map") continue;
    const auto it = by_stamp.find({topic, std::string(m.data.begin() + 4, m.data.begin() + 12)});
    if (it == by_stamp.end()) {
      return Fail(fmt::format("{} at stamp {} ns: the replay has no message with that stamp", topic,
                              m.log_ns));
    }
    const std::vector<std::uint8_t>& r = it->second->data;
    if (r != m.data) {
      std::size_t at = 0;
      while (at < r.size() && at < m.data.size() && r[at] == m.data[at]) ++at;
      return Fail(
          fmt::format("{} at stamp {} ns: live ({} bytes) and replay ({} bytes) differ "
                      "from byte {}",
                      topic, m.log_ns, m.data.size(), r.size(), at));
    }
    ++compared[topic];
  }
  for (const char* topic : {"/voxtrav/risk", "/voxtrav/risk_map"}) {
    if (compared[topic] < min_maps) {
      return Fail(fmt::format("only {} {} messages compared, expected >= {}", compared[topic],
                              topic, min_maps));
    }
  }
  fmt::print(
      "compare: {} risk clouds and {} risk maps of the live run equal the replay's, byte "
      "for byte\n",
      compared["/voxtrav/risk"], compared["/voxtrav/risk_map"]);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> a(argv + 1, argv + argc);
  if (a.size() == 4 && a[0] == "convert") return Convert(a[1], a[2], a[3]);
  if (a.size() == 4 && a[0] == "corrupt") {
    return Convert(a[1], a[2], "mcap-zstd",
                   static_cast<unsigned>(std::strtoul(a[3].c_str(), nullptr, 10)) + 1);
  }
  if (a.size() == 4 && a[0] == "capture") {
    return Capture(a[1], std::atoi(a[2].c_str()), std::atof(a[3].c_str()));
  }
  if (a.size() == 5 && a[0] == "compare") {
    return Compare(a[1], a[2], std::strtoull(a[3].c_str(), nullptr, 10),
                   std::strtoull(a[4].c_str(), nullptr, 10));
  }
  return Fail(
      "usage: convert IN OUT FORMAT | corrupt IN OUT SEED | capture OUT DOMAIN SECONDS | compare "
      "LIVE REPLAY "
      "MIN_MAPS SWEEPS",
      2);
}
