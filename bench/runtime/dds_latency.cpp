// dds_latency: one-way latency of a 57,600-point, 32-byte-per-point PointCloud2 published at
// 10 Hz from one process to another, over shared memory and over UDP loopback, best effort and
// reliable, with the shipped profile's transport settings.
//
// The parent process publishes; it spawns itself as the subscriber process. Latency is measured
// from the header stamp (wall clock, written immediately before DataWriter::write) to the moment
// the subscriber's WaitSet thread has taken the sample into its ring slot (wall clock, same host).
// The first kWarmup clouds are excluded from the latency figures (not from loss). Each case prints
// one JSON line:
//   {"bench":"dds_latency","transport":"shm","reliability":"best_effort","samples":..,
//    "p50_ms":..,"p99_ms":..,"max_ms":..,"loss":..}
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/runtime/dds/participant.hpp"
#include "voxtrav/runtime/dds/publisher.hpp"
#include "voxtrav/runtime/dds/subscriber.hpp"

extern char** environ;

namespace {

using CloudType = sensor_msgs::msg::PointCloud2PubSubType;
using namespace std::chrono_literals;
using voxtrav::Status;
namespace vd = voxtrav::dds;

constexpr std::uint32_t kWidth = 1800;
constexpr std::uint32_t kHeight = 32;
constexpr std::uint32_t kPointStep = 32;
// The first clouds of a case grow Fast DDS's payload pools and fault in the slot buffers; they are
// counted for loss but left out of the latency figures.
constexpr std::uint32_t kWarmup = 5;

vd::QosKind ParseQos(const std::string& r) {
  return r == "reliable" ? vd::QosKind::kReliable : vd::QosKind::kSensorData;
}

std::unique_ptr<vd::Participant> Make(const std::string& transport, int domain, const char* name) {
  vd::ParticipantOptions o;
  o.domain_id = domain;
  o.name = name;
  std::unique_ptr<vd::Participant> p;
  Status s = vd::ParseTransport(transport, &o.transport);
  if (s.ok()) s = vd::Participant::Create(o, &p);
  if (!s.ok()) {
    fmt::print(stderr, "dds_latency: {}\n", s.message());
    std::exit(2);
  }
  return p;
}

double Pct(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5))];
}

// Subscriber process: prints "<received> <lat_ms> <lat_ms> ..." on stdout when done.
int RunSubscriber(const std::string& transport, const std::string& reliability, int domain,
                  std::uint32_t count) {
  auto p = Make(transport, domain, "dds_latency_sub");
  std::unique_ptr<vd::Subscriber<CloudType>> sub;
  vd::SubscriberOptions so;
  so.ring_capacity = 4;
  const Status s = vd::Subscriber<CloudType>::Create(
      *p, "/bench/cloud", ParseQos(reliability), so,
      [](sensor_msgs::msg::PointCloud2& m) { m.data().reserve(kWidth * kHeight * kPointStep); }, &sub);
  if (!s.ok()) {
    fmt::print(stderr, "dds_latency: {}\n", s.message());
    return 2;
  }
  std::vector<double> lat_ms;
  std::vector<bool> seen(count + 1, false);
  auto last_arrival = std::chrono::steady_clock::now();
  const auto start = last_arrival;
  std::uint32_t unique = 0;
  while (unique < count) {
    sub->WaitForData(20ms);
    while (auto* sample = sub->Acquire()) {
      const auto& st = sample->msg.header().stamp();
      const std::int64_t stamp = static_cast<std::int64_t>(st.sec()) * 1000000000LL + st.nanosec();
      std::uint32_t id = 0;
      std::memcpy(&id, sample->msg.data().data(), sizeof(id));
      if (id > kWarmup) lat_ms.push_back(static_cast<double>(sample->receive_time_ns - stamp) * 1e-6);
      if (id >= 1 && id <= count && !seen[id]) {
        seen[id] = true;
        ++unique;
      }
      last_arrival = std::chrono::steady_clock::now();
    }
    const auto now = std::chrono::steady_clock::now();
    if (unique > 0 && now - last_arrival > 2s) break;
    if (now - start > std::chrono::seconds(30 + count / 5)) break;
  }
  fmt::print("{}", unique);
  for (double l : lat_ms) fmt::print(" {:.4f}", l);
  fmt::print("\n");
  return 0;
}

int RunCase(const char* self, const std::string& transport, const std::string& reliability,
            int domain, std::uint32_t count, double rate_hz) {
  // Spawn the subscriber with its stdout on a pipe.
  int fds[2];
  if (pipe(fds) != 0) return 2;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  const std::string domain_s = std::to_string(domain);
  const std::string count_s = std::to_string(count);
  std::vector<std::string> args = {self, "--role", "sub", "--transport", transport,
                                   "--reliability", reliability, "--domain", domain_s,
                                   "--count", count_s};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, "/proc/self/exe", &actions, nullptr, argv.data(), environ) != 0) return 2;
  close(fds[1]);

  auto p = Make(transport, domain, "dds_latency_pub");
  std::unique_ptr<vd::Publisher<CloudType>> pub;
  if (!vd::Publisher<CloudType>::Create(*p, "/bench/cloud", ParseQos(reliability), &pub).ok()) return 2;
  if (!pub->WaitForMatched(1, 20s)) {
    fmt::print(stderr, "dds_latency: subscriber did not match\n");
    return 2;
  }
  std::this_thread::sleep_for(500ms);  // let the reader side finish matching too

  sensor_msgs::msg::PointCloud2 msg;
  msg.header().frame_id("lidar_front");
  msg.height(kHeight);
  msg.width(kWidth);
  msg.point_step(kPointStep);
  msg.row_step(kPointStep * kWidth);
  msg.data().assign(static_cast<std::size_t>(kWidth) * kHeight * kPointStep, 0x5a);
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / rate_hz));
  auto next = std::chrono::steady_clock::now();
  for (std::uint32_t i = 1; i <= count; ++i) {
    std::this_thread::sleep_until(next);
    next += period;
    std::memcpy(msg.data().data(), &i, sizeof(i));
    const std::int64_t now = voxtrav::WallClockNs();
    msg.header().stamp().sec(static_cast<std::int32_t>(now / 1000000000LL));
    msg.header().stamp().nanosec(static_cast<std::uint32_t>(now % 1000000000LL));
    pub->Write(msg);
  }

  std::string out;
  char buf[65536];
  ssize_t n = 0;
  while ((n = read(fds[0], buf, sizeof(buf))) > 0) out.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  std::vector<double> lat;
  std::uint32_t unique = 0;
  {
    const char* c = out.c_str();
    char* end = nullptr;
    unique = static_cast<std::uint32_t>(std::strtoul(c, &end, 10));
    c = end;
    for (;;) {
      const double v = std::strtod(c, &end);
      if (end == c) break;
      lat.push_back(v);
      c = end;
    }
  }
  const double loss = 1.0 - static_cast<double>(unique) / count;
  const double max_ms = lat.empty() ? 0.0 : *std::max_element(lat.begin(), lat.end());
  fmt::print("{{\"bench\":\"dds_latency\",\"transport\":\"{}\",\"reliability\":\"{}\","
             "\"rate_hz\":{:.0f},\"bytes\":{},\"samples\":{},\"p50_ms\":{:.3f},\"p99_ms\":{:.3f},"
             "\"max_ms\":{:.3f},\"loss\":{:.4f}}}\n",
             transport, reliability, rate_hz, msg.data().size(), lat.size(), Pct(lat, 0.5),
             Pct(lat, 0.99), max_ms, loss);
  std::fflush(stdout);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dds_latency: one-way latency of 1.8 MB PointCloud2 between two processes"};
  std::string role = "pub";
  std::string transport = "all";
  std::string reliability = "all";
  int domain = 150 + static_cast<int>(getpid() % 50);
  std::uint32_t count = 100;
  double rate_hz = 10.0;
  app.add_option("--role", role, "pub (runs the cases) | sub (internal)");
  app.add_option("--transport", transport, "shm | udp | all")->capture_default_str();
  app.add_option("--reliability", reliability, "best_effort | reliable | all")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain");
  app.add_option("--count", count, "clouds per case")->capture_default_str();
  app.add_option("--rate", rate_hz, "publish rate, Hz")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (count <= kWarmup) count = kWarmup + 1;
  if (role == "sub") return RunSubscriber(transport, reliability, domain, count);

  std::vector<std::string> transports = transport == "all" ? std::vector<std::string>{"shm", "udp"}
                                                           : std::vector<std::string>{transport};
  std::vector<std::string> rels = reliability == "all"
                                      ? std::vector<std::string>{"best_effort", "reliable"}
                                      : std::vector<std::string>{reliability};
  int rc = 0;
  int d = domain;
  for (const auto& t : transports) {
    for (const auto& r : rels) rc |= RunCase(argv[0], t, r, d++ % 230, count, rate_hz);
  }
  return rc;
}
