// garbage_publisher: a hostile participant for the multi-process tests. Publishes bytes that no
// generated type can decode, under the real ROS 2 type names (sensor_msgs::msg::dds_::PointCloud2_
// & co.), on the given topics at a given rate, with the QoS of the project's DDS profile; and
// optionally records a /diagnostics topic meanwhile, so a test can line the daemon's reports up
// with the garbage.
//
//   garbage_publisher --domain D --corpus DIR --topic TOPIC=KIND[:sensor|:reliable] ...
//                     [--rate HZ] [--delay S] [--duration S] [--tail S] [--seed N]
//                     [--wait-matched S] [--transport profile|shm|udp] [--diagnostics TOPIC]
//                     [--after-maps N] [--valid]
//   KIND: pointcloud2 | odometry | tf_message | pose_stamped | risk_map | diagnostic_array | path
//   :sensor   the sensor-data writer profile (best effort), for the daemon's inputs
//   :reliable the reliable writer profile (default; matches reliable and best-effort readers)
//   --valid   control run: the same writers and rate, each type's valid seed instead of garbage
//
// Payloads. Built from the fuzzers' seed of each type (DIR/dds_<KIND>/, a valid CDR sample, see
// tests/dds/CMakeLists.txt), rotating over these cases, one per write and topic:
//   bad_initial_byte (the sample that used to abort the daemon), bad_cdr_kind, shorter_than_header,
//   header_only, truncated (a random cut), huge_length (0xfffffff0 written over each 4-byte word of
//   the seed in turn: every string and sequence length), random_bytes, random_body (a valid header
//   and random bytes), other_type (another type's seed).
// Every payload is checked, before it is sent, to fail SafePubSubType<T>::deserialize of the
// topic's real type (the subscribers' own decode path) both as it is and as readers receive it:
// Fast DDS pads a DATA submessage to 4 bytes and the reader's payload length includes the zero
// padding, so a body cut 1-3 bytes short of a valid message can arrive decodable. What is sent is
// undecodable, never a well-formed message with odd contents. Candidates that would decode are
// skipped (random ones are drawn again).
//
// Timeline: create every writer and wait until each has matched a reader and, with --after-maps,
// until a diagnostics report counts N risk maps (a baseline of the daemon's rate before the
// garbage), both within --wait-matched seconds of start; then, no sooner than --delay seconds
// after start, publish for --duration seconds; keep recording diagnostics for --tail seconds
// more; exit.
//
// Output: JSON lines on stdout.
//   {"event":"matched","topic":..,"after_s":..}              per topic, once matched
//   {"event":"garbage_start","t":0} / {"event":"garbage_stop","t":..}
//   {"event":"diagnostics","t":..,"phase":"before|during|after","name":..,"level":..,
//    "message":..,"values":{key:value,..}}                   per status received (t: seconds since
//                                                              garbage_start, null before)
//   {"event":"sent","topic":..,"kind":..,"type":..,"sent":..,"write_failures":..,"cases":{..}}
// Exit code: 0 if every writer matched (and --after-maps was reached) and every write succeeded;
// 1 otherwise; 2 on bad arguments or a set-up error.
#include <CLI/CLI.hpp>
#include <dirent.h>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "geometry_msgs/msg/PoseStampedPubSubTypes.h"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "nav_msgs/msg/PathPubSubTypes.h"
#include "raw_bytes_type.hpp"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/safe_type.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace {

using voxtrav::Status;
namespace vd = voxtrav::dds;
using Bytes = std::vector<std::uint8_t>;
using Clock = std::chrono::steady_clock;

// One subscribed message type: its fuzz-corpus key, DDS type name, and whether bytes decode
// through the subscribers' own path (SafePubSubType<T>::deserialize).
struct Kind {
  std::string key;
  std::string type_name;
  std::function<bool(const Bytes&)> decodes;
};

template <class PS>
Kind MakeKind(const char* key) {
  PS generated;
  return {key, generated.getName(), [](const Bytes& b) {
            vd::SafePubSubType<PS> safe;
            typename PS::type msg;
            eprosima::fastrtps::rtps::SerializedPayload_t p(static_cast<std::uint32_t>(b.empty() ? 1 : b.size()));
            if (!b.empty()) std::copy(b.begin(), b.end(), p.data);
            p.length = static_cast<std::uint32_t>(b.size());
            return safe.deserialize(&p, &msg);
          }};
}

// The types of tests/dds/CMakeLists.txt's fuzz table (keys = corpus directory suffixes).
std::vector<Kind> Kinds() {
  return {MakeKind<sensor_msgs::msg::PointCloud2PubSubType>("pointcloud2"),
          MakeKind<nav_msgs::msg::OdometryPubSubType>("odometry"),
          MakeKind<geometry_msgs::msg::PoseStampedPubSubType>("pose_stamped"),
          MakeKind<tf2_msgs::msg::TFMessagePubSubType>("tf_message"),
          MakeKind<voxtrav_msgs::msg::RiskMapPubSubType>("risk_map"),
          MakeKind<diagnostic_msgs::msg::DiagnosticArrayPubSubType>("diagnostic_array"),
          MakeKind<nav_msgs::msg::PathPubSubType>("path")};
}

// The first file (by name) of DIR/dds_<key>/.
Status ReadSeed(const std::string& corpus, const std::string& key, Bytes* out) {
  const std::string dir = corpus + "/dds_" + key;
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) return Status::Error(voxtrav::StatusCode::kNotFound, "no corpus directory {}", dir);
  std::vector<std::string> names;
  while (const dirent* e = readdir(d)) {
    if (e->d_name[0] != '.') names.emplace_back(e->d_name);
  }
  closedir(d);
  if (names.empty()) return Status::Error(voxtrav::StatusCode::kNotFound, "{} is empty", dir);
  std::sort(names.begin(), names.end());
  std::FILE* f = std::fopen((dir + "/" + names.front()).c_str(), "rb");
  if (f == nullptr) return Status::Error(voxtrav::StatusCode::kIoError, "cannot read {}/{}", dir, names.front());
  out->clear();
  std::uint8_t buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) out->insert(out->end(), buf, buf + n);
  std::fclose(f);
  if (out->size() < 8) return Status::Error(voxtrav::StatusCode::kCorrupt, "{}/{}: too short", dir, names.front());
  return Status::Ok();
}

std::string JsonString(const std::string& s) {
  std::string o = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      o += fmt::format("\\u{:04x}", static_cast<unsigned>(static_cast<unsigned char>(c)));
    } else {
      o += c;
    }
  }
  return o + "\"";
}

// Whether a reader of `kind` cannot decode `b`: neither as sent nor zero-padded to 4 bytes (see
// the top of the file).
bool Undecodable(const Kind& kind, const Bytes& b) {
  if (kind.decodes(b)) return false;
  Bytes padded = b;
  padded.resize((b.size() + 3) / 4 * 4, 0);
  return padded.size() == b.size() || !kind.decodes(padded);
}

// Garbage for one topic: the case rotation over its kind's seed.
class Garbage {
 public:
  Garbage(const Kind& kind, Bytes seed, std::vector<Bytes> other_seeds, std::uint64_t rng_seed)
      : kind_(kind), seed_(std::move(seed)), rng_(rng_seed) {
    for (Bytes& o : other_seeds) {
      if (Undecodable(kind_, o)) others_.push_back(std::move(o));
    }
    for (std::size_t at = 4; at + 4 <= seed_.size(); at += 4) {
      Bytes b = seed_;
      for (std::size_t i = 0; i < 4; ++i) b[at + i] = i == 0 ? 0xf0 : 0xff;
      if (Undecodable(kind_, b)) huge_.push_back(std::move(b));
    }
  }

  static constexpr const char* kCases[] = {"bad_initial_byte", "bad_cdr_kind", "shorter_than_header",
                                           "header_only",      "truncated",    "huge_length",
                                           "random_bytes",     "random_body",  "other_type"};
  static constexpr std::size_t kCaseCount = sizeof(kCases) / sizeof(kCases[0]);

  // The next undecodable payload and its case name; false if this case has none (skipped).
  bool Next(Bytes* out, const char** name) {
    const std::size_t c = next_case_++ % kCaseCount;
    *name = kCases[c];
    for (int attempt = 0; attempt < 16; ++attempt) {
      if (!Make(c, out)) return false;
      if (Undecodable(kind_, *out)) return true;
    }
    return false;
  }

 private:
  bool Make(std::size_t c, Bytes* out) {
    auto random_tail = [this](Bytes b) {
      const std::size_t n = 1 + rng_() % 256;
      for (std::size_t i = 0; i < n; ++i) b.push_back(static_cast<std::uint8_t>(rng_()));
      return b;
    };
    switch (c) {
      case 0: *out = seed_; (*out)[0] = 0x01; return true;
      case 1: *out = seed_; (*out)[1] = 0x07; return true;
      case 2: *out = Bytes{0x00, 0x01}; return true;
      case 3: *out = Bytes(seed_.begin(), seed_.begin() + 4); return true;
      case 4:
        *out = Bytes(seed_.begin(), seed_.begin() + static_cast<std::ptrdiff_t>(4 + rng_() % (seed_.size() - 4)));
        return true;
      case 5:
        if (huge_.empty()) return false;
        *out = huge_[next_huge_++ % huge_.size()];
        return true;
      case 6: *out = random_tail({}); return true;
      case 7: *out = random_tail({0x00, 0x01, 0x00, 0x00}); return true;
      case 8:
        if (others_.empty()) return false;
        *out = others_[next_other_++ % others_.size()];
        return true;
    }
    return false;
  }

  const Kind& kind_;
  Bytes seed_;
  std::mt19937_64 rng_;
  std::vector<Bytes> others_;
  std::vector<Bytes> huge_;
  std::size_t next_case_ = 0, next_huge_ = 0, next_other_ = 0;
};

struct Target {
  std::string topic;
  const Kind* kind = nullptr;
  vd::QosKind qos = vd::QosKind::kReliable;
  std::unique_ptr<voxtrav::test::RawWriter> writer;
  std::unique_ptr<Garbage> garbage;
  bool matched = false;
  std::uint64_t sent = 0, failures = 0;
  std::map<std::string, std::uint64_t> cases;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"garbage_publisher: undecodable payloads under real ROS 2 type names (test tool)"};
  int domain = -1;
  std::string corpus;
  std::vector<std::string> specs;
  double rate_hz = 50.0, delay_s = 0.0, duration_s = 5.0, tail_s = 0.0, wait_matched_s = 15.0;
  std::uint64_t seed = 1;
  std::string transport = "profile";
  std::string diagnostics_topic;
  bool valid = false;
  std::uint64_t after_maps = 0;
  app.add_option("--domain", domain, "DDS domain (default: ROS_DOMAIN_ID or 0)");
  app.add_option("--corpus", corpus, "the fuzz corpus directory (tests/dds/corpus)")->required();
  app.add_option("--topic", specs, "TOPIC=KIND[:sensor|:reliable], repeatable")->required();
  app.add_option("--rate", rate_hz, "samples per second per topic")->capture_default_str();
  app.add_option("--delay", delay_s, "seconds after start before publishing")->capture_default_str();
  app.add_option("--duration", duration_s, "seconds of publishing")->capture_default_str();
  app.add_option("--tail", tail_s, "seconds of recording after publishing")->capture_default_str();
  app.add_option("--seed", seed, "random seed")->capture_default_str();
  app.add_option("--wait-matched", wait_matched_s,
                 "seconds from start to wait for every writer to match (and for --after-maps)")
      ->capture_default_str();
  app.add_option("--transport", transport, "profile | shm | udp")->capture_default_str();
  app.add_option("--diagnostics", diagnostics_topic, "record this DiagnosticArray topic meanwhile");
  app.add_option("--after-maps", after_maps,
                 "publish once a diagnostics report counts this many risk_maps (needs --diagnostics)");
  app.add_flag("--valid", valid, "control run: send each type's valid seed instead of garbage");
  CLI11_PARSE(app, argc, argv);
  if (after_maps > 0 && diagnostics_topic.empty()) {
    std::fprintf(stderr, "--after-maps needs --diagnostics\n");
    return 2;
  }
  if (!(rate_hz > 0 && rate_hz <= 1000)) {
    std::fprintf(stderr, "--rate must be in (0, 1000]\n");
    return 2;
  }
  const auto start = Clock::now();

  vd::ParticipantOptions po;
  po.domain_id = domain;
  if (const Status s = vd::ParseTransport(transport, &po.transport); !s.ok()) {
    std::fprintf(stderr, "--transport: %s\n", s.message());
    return 2;
  }
  auto make_participant = [&po](const std::string& name, std::unique_ptr<vd::Participant>* out) {
    vd::ParticipantOptions o = po;
    o.name = name;
    return vd::Participant::Create(o, out);
  };

  const std::vector<Kind> kinds = Kinds();
  std::map<std::string, Bytes> seeds;
  for (const Kind& k : kinds) {
    if (const Status s = ReadSeed(corpus, k.key, &seeds[k.key]); !s.ok()) {
      std::fprintf(stderr, "%s\n", s.message());
      return 2;
    }
  }

  std::vector<Target> targets;
  for (const std::string& spec : specs) {
    const auto eq = spec.find('=');
    if (eq == std::string::npos) {
      std::fprintf(stderr, "--topic %s: want TOPIC=KIND[:sensor|:reliable]\n", spec.c_str());
      return 2;
    }
    Target t;
    t.topic = spec.substr(0, eq);
    std::string key = spec.substr(eq + 1);
    if (const auto colon = key.find(':'); colon != std::string::npos) {
      const std::string q = key.substr(colon + 1);
      key.resize(colon);
      if (q == "sensor") {
        t.qos = vd::QosKind::kSensorData;
      } else if (q != "reliable") {
        std::fprintf(stderr, "--topic %s: QoS must be sensor or reliable\n", spec.c_str());
        return 2;
      }
    }
    for (const Kind& k : kinds) {
      if (k.key == key) t.kind = &k;
    }
    if (t.kind == nullptr) {
      std::fprintf(stderr, "--topic %s: unknown kind '%s'\n", spec.c_str(), key.c_str());
      return 2;
    }
    std::vector<Bytes> others;
    for (const Kind& k : kinds) {
      if (&k != t.kind) others.push_back(seeds[k.key]);
    }
    t.garbage = std::make_unique<Garbage>(*t.kind, seeds[key], std::move(others),
                                          seed + targets.size());
    // One participant per writer: it registers the raw type under the real type's name.
    std::unique_ptr<vd::Participant> p;
    if (const Status s = make_participant("garbage_" + key, &p); !s.ok()) {
      std::fprintf(stderr, "%s\n", s.message());
      return 2;
    }
    t.writer = std::make_unique<voxtrav::test::RawWriter>(
        std::move(p), t.topic, t.kind->type_name.c_str(),
        t.qos == vd::QosKind::kSensorData ? vd::kSensorDepth : vd::kReliableDepth, t.qos);
    if (!t.writer->status().ok()) return 2;
    targets.push_back(std::move(t));
  }

  using DiagType = diagnostic_msgs::msg::DiagnosticArrayPubSubType;
  std::unique_ptr<vd::Participant> io;
  std::unique_ptr<vd::Subscriber<DiagType>> diag;
  if (!diagnostics_topic.empty()) {
    vd::SubscriberOptions so;
    so.ring_capacity = 16;
    so.thread_name = "garbage-diag";
    Status s = make_participant("garbage_diagnostics", &io);
    if (s.ok()) {
      s = vd::Subscriber<DiagType>::Create(*io, diagnostics_topic, vd::QosKind::kReliable, so,
                                           [](diagnostic_msgs::msg::DiagnosticArray&) {}, &diag);
    }
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.message());
      return 2;
    }
  }

  Clock::time_point garbage_start{}, garbage_stop{};
  bool started = false, stopped = false;
  std::uint64_t maps_seen = 0;  // the largest risk_maps value reported
  auto seconds = [](Clock::duration d) { return std::chrono::duration<double>(d).count(); };
  auto drain_diagnostics = [&]() {
    if (!diag) return;
    while (auto* d = diag->Acquire()) {
      const auto now = Clock::now();
      const char* phase = !started ? "before" : !stopped ? "during" : "after";
      // t: seconds since garbage_start (null before it).
      const std::string t = started ? fmt::format("{:.3f}", seconds(now - garbage_start)) : "null";
      for (const auto& st : d->msg.status()) {
        std::string values;
        for (const auto& kv : st.values()) {
          if (kv.key() == "risk_maps") {
            maps_seen = std::max<std::uint64_t>(maps_seen, std::strtoull(kv.value().c_str(), nullptr, 10));
          }
          values += fmt::format("{}{}:{}", values.empty() ? "" : ",", JsonString(kv.key()),
                                JsonString(kv.value()));
        }
        fmt::print("{{\"event\":\"diagnostics\",\"t\":{},\"since_start\":{:.3f},\"phase\":\"{}\","
                   "\"name\":{},\"level\":{},\"message\":{},\"values\":{{{}}}}}\n",
                   t, seconds(now - start), phase, JsonString(st.name()),
                   static_cast<int>(st.level()), JsonString(st.message()), values);
      }
    }
    std::fflush(stdout);
  };

  // Match every writer (and let the readers' side of discovery settle).
  const auto match_deadline = start + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(wait_matched_s));
  bool all_matched = true;
  for (Target& t : targets) {
    while (!t.matched && Clock::now() < match_deadline) {
      t.matched = t.writer->WaitForMatched(std::chrono::milliseconds(50));
      drain_diagnostics();
    }
    if (t.matched) {
      fmt::print("{{\"event\":\"matched\",\"topic\":{},\"after_s\":{:.3f}}}\n", JsonString(t.topic),
                 seconds(Clock::now() - start));
    } else {
      std::fprintf(stderr, "garbage_publisher: no reader matched on %s\n", t.topic.c_str());
      all_matched = false;
    }
  }
  bool ready = all_matched;
  while (ready && maps_seen < after_maps && Clock::now() < match_deadline) {
    diag->WaitForData(std::chrono::milliseconds(50));
    drain_diagnostics();
  }
  if (maps_seen < after_maps) {
    std::fprintf(stderr, "garbage_publisher: diagnostics counted %llu risk maps, not %llu\n",
                 static_cast<unsigned long long>(maps_seen), static_cast<unsigned long long>(after_maps));
    ready = false;
  }
  std::fflush(stdout);
  // Publish from --delay after start, and no sooner than 300 ms after the last match (discovery is
  // asymmetric: the readers' side may not have matched the writers yet).
  const auto publish_at = std::max(start + std::chrono::duration_cast<Clock::duration>(
                                               std::chrono::duration<double>(delay_s)),
                                   Clock::now() + std::chrono::milliseconds(300));
  while (Clock::now() < publish_at) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    drain_diagnostics();
  }

  started = true;
  garbage_start = Clock::now();
  fmt::print("{{\"event\":\"garbage_start\",\"t\":0,\"since_start\":{:.3f}}}\n",
             seconds(garbage_start - start));
  std::fflush(stdout);
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate_hz));
  const auto end = garbage_start + std::chrono::duration_cast<Clock::duration>(
                                       std::chrono::duration<double>(duration_s));
  auto tick = garbage_start;
  Bytes payload;
  while (Clock::now() < end) {
    for (Target& t : targets) {
      if (!t.matched) continue;
      const char* name = "valid_seed";
      if (valid) {
        payload = seeds[t.kind->key];
      } else if (!t.garbage->Next(&payload, &name)) {
        continue;
      }
      if (t.writer->Write(payload)) {
        ++t.sent;
        ++t.cases[name];
      } else {
        ++t.failures;
      }
    }
    drain_diagnostics();
    tick += period;
    std::this_thread::sleep_until(tick);
  }
  stopped = true;
  garbage_stop = Clock::now();
  fmt::print("{{\"event\":\"garbage_stop\",\"t\":{:.3f}}}\n", seconds(garbage_stop - garbage_start));
  std::fflush(stdout);
  const auto tail_end = garbage_stop + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(tail_s));
  while (Clock::now() < tail_end) {
    if (diag) diag->WaitForData(std::chrono::milliseconds(50));
    else std::this_thread::sleep_for(std::chrono::milliseconds(50));
    drain_diagnostics();
  }

  bool ok = ready;
  for (const Target& t : targets) {
    std::string cases;
    for (const auto& [name, n] : t.cases) cases += fmt::format("{}\"{}\":{}", cases.empty() ? "" : ",", name, n);
    fmt::print("{{\"event\":\"sent\",\"topic\":{},\"kind\":\"{}\",\"type\":\"{}\",\"sent\":{},"
               "\"write_failures\":{},\"cases\":{{{}}}}}\n",
               JsonString(t.topic), t.kind->key, t.kind->type_name, t.sent, t.failures, cases);
    ok = ok && t.failures == 0 && t.sent > 0;
  }
  std::fflush(stdout);
  if (diag) diag->Stop();
  return ok ? 0 : 1;
}
