// dds_latency: one-way latency of a 57,600-point, 32-byte-per-point PointCloud2 published at
// 10 Hz from one process to another, over shared memory and over UDP loopback, best effort and
// reliable, with the shipped profile's transport and QoS settings; voxtrav's Publisher/Subscriber
// side by side with a bare Fast DDS DataWriter/DataReader pair (the baseline) in the same run.
//
// Implementations ("impl" in every row):
//   voxtrav      voxtrav::dds::Publisher / Subscriber: the SafePubSubType-registered type, the
//                subscriber's WaitSet thread taking into a SlotRing slot (reserved by the same
//                reserve function as the daemon's cloud subscribers), then handed to the consumer.
//   fastdds_raw  Fast DDS at its best for this type: the generated PointCloud2PubSubType, a plain
//                DataWriter and a DataReader whose listener (on_data_available, on Fast DDS's
//                receive thread: no thread hand-off at all) take_next_sample()s into one reused
//                sample whose data vector is pre-sized to the cloud (warm, never grows, never
//                zero-filled). Same participant configuration (voxtrav::dds::Participant: the
//                shipped profile's transports, 16 MiB SHM segment, 4 MiB socket buffers) and the
//                same DataReaderQos / DataWriterQos (the profile's: keep last 5 best effort or
//                reliable with readers keeping last 10 and writers last 1, volatile,
//                PREALLOCATED_WITH_REALLOC history memory).
//   fastdds_waitset  diagnostic, only with --impl fastdds_waitset or all3: the same bare reader
//                taken on its own WaitSet thread (voxtrav's structure without voxtrav's code), which
//                separates the cost of that hand-off from the cost of voxtrav's own code.
//
// The parent process publishes; it spawns itself as the subscriber process (one per case and
// implementation). Latency is measured from the header stamp (wall clock, written immediately
// before DataWriter::write) to the moment the sample has been taken into its destination (voxtrav:
// the ring slot, stamped by the WaitSet thread; raw: the listener's sample), wall clock, same host.
// The first --warmup clouds are excluded from the latency figures (not from loss). Each case
// prints one JSON line per implementation and repetition:
//   {"bench":"dds_latency","impl":"voxtrav","transport":"shm","reliability":"best_effort","rep":0,
//    "rate_hz":10,"bytes":..,"samples":..,"p50_ms":..,"p99_ms":..,"max_ms":..,"loss":..}
// and, with --reps > 1, one pooled line per case and implementation ("rep":"pooled": all
// repetitions' samples together; "loss": the total).
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/StatusCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/common/clock.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/publisher.hpp"
#include "voxtrav/dds/subscriber.hpp"

extern char** environ;

namespace {

using CloudType = sensor_msgs::msg::PointCloud2PubSubType;
using Cloud = sensor_msgs::msg::PointCloud2;
using namespace std::chrono_literals;
using voxtrav::Status;
namespace vd = voxtrav::dds;
namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

constexpr std::uint32_t kWidth = 1800;
constexpr std::uint32_t kHeight = 32;
constexpr std::uint32_t kPointStep = 32;
constexpr std::size_t kBytes = static_cast<std::size_t>(kWidth) * kHeight * kPointStep;
constexpr const char* kTopic = "/bench/cloud";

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

double Pct(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5))];
}

std::int64_t StampNs(const Cloud& m) {
  const auto& st = m.header().stamp();
  return static_cast<std::int64_t>(st.sec()) * 1000000000LL + st.nanosec();
}

std::uint32_t CloudId(const Cloud& m) {
  std::uint32_t id = 0;
  if (m.data().size() >= sizeof(id)) std::memcpy(&id, m.data().data(), sizeof(id));
  return id;
}

// What a subscriber process records: per cloud id (1..count), the latency of its first arrival.
struct Arrivals {
  explicit Arrivals(std::uint32_t count) : lat_ns(count + 1, -1) {}
  // Returns true if `id` is new.
  bool Record(std::uint32_t id, std::int64_t lat) {
    if (id < 1 || id >= lat_ns.size() || lat_ns[id] >= 0) return false;
    lat_ns[id] = lat;
    unique.fetch_add(1, std::memory_order_release);
    last_arrival_ns.store(voxtrav::MonotonicNs(), std::memory_order_release);
    return true;
  }
  std::vector<std::int64_t> lat_ns;
  std::atomic<std::uint32_t> unique{0};
  std::atomic<std::int64_t> last_arrival_ns{0};
};

// Prints "<unique> <id>:<lat_ms> ..." on stdout (every arrival, warm-up included).
void PrintArrivals(const Arrivals& a) {
  fmt::print("{}", a.unique.load());
  for (std::size_t id = 1; id < a.lat_ns.size(); ++id) {
    if (a.lat_ns[id] >= 0) fmt::print(" {}:{:.4f}", id, static_cast<double>(a.lat_ns[id]) * 1e-6);
  }
  fmt::print("\n");
}

// Waits until every cloud arrived, or 2 s of silence after the first, or an overall deadline.
void WaitForArrivals(const Arrivals& a, std::uint32_t count) {
  const std::int64_t start = voxtrav::MonotonicNs();
  const std::int64_t overall = (30 + count / 5) * 1000000000LL;
  while (a.unique.load(std::memory_order_acquire) < count) {
    std::this_thread::sleep_for(20ms);
    const std::int64_t now = voxtrav::MonotonicNs();
    const std::int64_t last = a.last_arrival_ns.load(std::memory_order_acquire);
    if (a.unique.load() > 0 && now - last > 2000000000LL) break;
    if (now - start > overall) break;
  }
}

int RunVoxtravSubscriber(vd::Participant& p, const std::string& reliability, std::uint32_t count) {
  std::unique_ptr<vd::Subscriber<CloudType>> sub;
  vd::SubscriberOptions so;
  so.ring_capacity = 4;
  // The daemon's cloud reserve (runtime/src/pipeline/pipeline.cpp).
  const Status s = vd::Subscriber<CloudType>::Create(
      p, kTopic, ParseQos(reliability), so,
      [](Cloud& m) {
        m.data().reserve(kBytes);
        m.fields().reserve(16);
        m.header().frame_id().reserve(64);
      },
      &sub);
  if (!s.ok()) {
    fmt::print(stderr, "dds_latency: {}\n", s.message());
    return 2;
  }
  Arrivals arrivals(count);
  const std::int64_t start = voxtrav::MonotonicNs();
  const std::int64_t overall = (30 + count / 5) * 1000000000LL;
  while (arrivals.unique.load() < count) {
    sub->WaitForData(20ms);
    while (auto* sample = sub->Acquire()) {
      arrivals.Record(CloudId(sample->msg), sample->receive_time_ns - StampNs(sample->msg));
    }
    const std::int64_t now = voxtrav::MonotonicNs();
    if (arrivals.unique.load() > 0 && now - arrivals.last_arrival_ns.load() > 2000000000LL) break;
    if (now - start > overall) break;
  }
  PrintArrivals(arrivals);
  return 0;
}

// The baseline reader: takes on Fast DDS's receive thread into one warm, pre-sized sample.
class RawListener final : public fdds::DataReaderListener {
 public:
  explicit RawListener(Arrivals* arrivals) : arrivals_(arrivals) {
    sample_.data().resize(kBytes);  // warm and at full size: deserialization never grows it
    sample_.fields().reserve(16);
    sample_.header().frame_id().reserve(64);
  }
  void on_data_available(fdds::DataReader* reader) override {
    std::lock_guard<std::mutex> lock(mutex_);  // listener calls may come from several threads
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const std::int64_t now = voxtrav::WallClockNs();
      arrivals_->Record(CloudId(sample_), now - StampNs(sample_));
    }
  }

 private:
  Arrivals* arrivals_;
  std::mutex mutex_;
  Cloud sample_;
};

// The diagnostic variant (--impl fastdds_waitset): the same bare reader, but taken on a WaitSet
// thread, as voxtrav's Subscriber does: separates the cost of that thread hand-off (a design
// choice: no work on Fast DDS's receive threads) from the cost of voxtrav's own code.
void RawWaitSetLoop(fdds::DataReader* reader, Arrivals* arrivals, std::atomic<bool>* running,
                    fdds::GuardCondition* stop) {
  Cloud sample;
  sample.data().resize(kBytes);
  sample.fields().reserve(16);
  sample.header().frame_id().reserve(64);
  fdds::WaitSet waitset;
  reader->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
  waitset.attach_condition(reader->get_statuscondition());
  waitset.attach_condition(*stop);
  fdds::ConditionSeq triggered;
  fdds::SampleInfo info;
  while (running->load()) {
    if (waitset.wait(triggered, eprosima::fastrtps::Duration_t(0, 200000000)) != ReturnCode_t::RETCODE_OK) {
      continue;
    }
    while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const std::int64_t now = voxtrav::WallClockNs();
      arrivals->Record(CloudId(sample), now - StampNs(sample));
    }
  }
}

int RunRawSubscriber(vd::Participant& p, const std::string& reliability, std::uint32_t count,
                     bool waitset) {
  fdds::Topic* topic = nullptr;
  const Status s = p.GetTopic(kTopic, fdds::TypeSupport(new CloudType()), &topic);
  if (!s.ok()) {
    fmt::print(stderr, "dds_latency: {}\n", s.message());
    return 2;
  }
  Arrivals arrivals(count);
  RawListener listener(&arrivals);
  fdds::DataReader* reader =
      waitset ? p.subscriber()->create_datareader(topic, p.ReaderQos(ParseQos(reliability)))
              : p.subscriber()->create_datareader(topic, p.ReaderQos(ParseQos(reliability)), &listener,
                                                  fdds::StatusMask::data_available());
  if (reader == nullptr) {
    fmt::print(stderr, "dds_latency: could not create the raw reader\n");
    return 2;
  }
  std::atomic<bool> running{true};
  fdds::GuardCondition stop;
  std::thread taker;
  if (waitset) taker = std::thread(RawWaitSetLoop, reader, &arrivals, &running, &stop);
  WaitForArrivals(arrivals, count);
  if (waitset) {
    running.store(false);
    stop.set_trigger_value(true);
    taker.join();
  } else {
    reader->set_listener(nullptr);
  }
  p.subscriber()->delete_datareader(reader);
  PrintArrivals(arrivals);
  return 0;
}

int RunSubscriber(const std::string& impl, const std::string& transport,
                  const std::string& reliability, int domain, std::uint32_t count) {
  auto p = Make(transport, domain, "dds_latency_sub");
  if (impl == "voxtrav") return RunVoxtravSubscriber(*p, reliability, count);
  return RunRawSubscriber(*p, reliability, count, impl == "fastdds_waitset");
}

// The writer side of either implementation: Write(msg) and matched().
class Writer {
 public:
  virtual ~Writer() = default;
  virtual bool Write(Cloud& msg) = 0;
  virtual int matched() const = 0;
};

class VoxtravWriter final : public Writer {
 public:
  explicit VoxtravWriter(std::unique_ptr<vd::Publisher<CloudType>> pub) : pub_(std::move(pub)) {}
  bool Write(Cloud& msg) override { return pub_->Write(msg); }
  int matched() const override { return pub_->matched(); }

 private:
  std::unique_ptr<vd::Publisher<CloudType>> pub_;
};

class RawWriter final : public Writer {
 public:
  RawWriter(vd::Participant& p, fdds::DataWriter* w) : p_(p), w_(w) {}
  ~RawWriter() override { p_.publisher()->delete_datawriter(w_); }
  bool Write(Cloud& msg) override { return w_->write(&msg); }
  int matched() const override {
    fdds::PublicationMatchedStatus st;
    w_->get_publication_matched_status(st);
    return st.current_count;
  }

 private:
  vd::Participant& p_;
  fdds::DataWriter* w_;
};

std::unique_ptr<Writer> MakeWriter(vd::Participant& p, const std::string& impl,
                                   const std::string& reliability) {
  if (impl != "voxtrav") {
    fdds::Topic* topic = nullptr;
    if (!p.GetTopic(kTopic, fdds::TypeSupport(new CloudType()), &topic).ok()) return nullptr;
    fdds::DataWriter* w = p.publisher()->create_datawriter(topic, p.WriterQos(ParseQos(reliability)));
    if (w == nullptr) return nullptr;
    return std::make_unique<RawWriter>(p, w);
  }
  std::unique_ptr<vd::Publisher<CloudType>> pub;
  if (!vd::Publisher<CloudType>::Create(p, kTopic, ParseQos(reliability), &pub).ok()) return nullptr;
  return std::make_unique<VoxtravWriter>(std::move(pub));
}

struct CaseResult {
  std::uint32_t unique = 0;
  std::vector<std::pair<std::uint32_t, double>> arrivals;  // id, latency ms
  bool ok = false;
};

CaseResult RunCase(const std::string& impl, const std::string& transport,
                   const std::string& reliability, int domain, std::uint32_t count,
                   double rate_hz) {
  CaseResult result;
  // Spawn the subscriber with its stdout on a pipe.
  int fds[2];
  if (pipe(fds) != 0) return result;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  const std::string domain_s = std::to_string(domain);
  const std::string count_s = std::to_string(count);
  std::vector<std::string> args = {"bench_dds_latency", "--role", "sub", "--impl", impl,
                                   "--transport", transport, "--reliability", reliability,
                                   "--domain", domain_s, "--count", count_s};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int spawn_rc = posix_spawn(&pid, "/proc/self/exe", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fds[1]);
  if (spawn_rc != 0) {
    close(fds[0]);
    return result;
  }

  {
    auto p = Make(transport, domain, "dds_latency_pub");
    std::unique_ptr<Writer> writer = MakeWriter(*p, impl, reliability);
    if (writer == nullptr) {
      fmt::print(stderr, "dds_latency: could not create the {} writer\n", impl);
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
      close(fds[0]);
      return result;
    }
    const auto match_deadline = std::chrono::steady_clock::now() + 20s;
    while (writer->matched() < 1 && std::chrono::steady_clock::now() < match_deadline) {
      std::this_thread::sleep_for(5ms);
    }
    if (writer->matched() < 1) {
      fmt::print(stderr, "dds_latency: subscriber did not match\n");
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
      close(fds[0]);
      return result;
    }
    std::this_thread::sleep_for(500ms);  // let the reader side finish matching too

    Cloud msg;
    msg.header().frame_id("lidar_front");
    msg.height(kHeight);
    msg.width(kWidth);
    msg.point_step(kPointStep);
    msg.row_step(kPointStep * kWidth);
    msg.data().assign(kBytes, 0x5a);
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
      writer->Write(msg);
    }

    // Read the subscriber's report; give up (and kill it) 10 s after the last write.
    std::string out;
    char buf[65536];
    const auto read_deadline = std::chrono::steady_clock::now() + 10s;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          read_deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) {
        fmt::print(stderr, "dds_latency: {} subscriber did not report in time; killed\n", impl);
        kill(pid, SIGKILL);
        break;
      }
      pollfd pfd{fds[0], POLLIN, 0};
      if (poll(&pfd, 1, static_cast<int>(left.count())) <= 0) continue;
      const ssize_t n = read(fds[0], buf, sizeof(buf));
      if (n <= 0) break;
      out.append(buf, static_cast<std::size_t>(n));
    }
    close(fds[0]);
    // The writer (and its participant) stay alive until the reader has reported: a reliable
    // writer that vanished early would make the reader's last samples look lost.
    const char* c = out.c_str();
    char* end = nullptr;
    result.unique = static_cast<std::uint32_t>(std::strtoul(c, &end, 10));
    c = end;
    for (;;) {
      const unsigned long id = std::strtoul(c, &end, 10);
      if (end == c || *end != ':') break;
      c = end + 1;
      const double v = std::strtod(c, &end);
      if (end == c) break;
      result.arrivals.emplace_back(static_cast<std::uint32_t>(id), v);
      c = end;
    }
  }
  int status = 0;
  waitpid(pid, &status, 0);
  result.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  return result;
}

void PrintRow(const std::string& impl, const std::string& transport, const std::string& reliability,
              const std::string& rep, double rate_hz, const std::vector<double>& lat, double loss) {
  const double max_ms = lat.empty() ? 0.0 : *std::max_element(lat.begin(), lat.end());
  fmt::print("{{\"bench\":\"dds_latency\",\"impl\":\"{}\",\"transport\":\"{}\",\"reliability\":\"{}\","
             "\"rep\":{},\"rate_hz\":{:.0f},\"bytes\":{},\"samples\":{},\"p50_ms\":{:.3f},"
             "\"p99_ms\":{:.3f},\"max_ms\":{:.3f},\"loss\":{:.4f}}}\n",
             impl, transport, reliability, rep, rate_hz, kBytes, lat.size(), Pct(lat, 0.5),
             Pct(lat, 0.99), max_ms, loss);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dds_latency: one-way latency of 1.8 MB PointCloud2 between two processes, voxtrav "
               "and bare Fast DDS"};
  std::string role = "pub";
  std::string impl = "all";
  std::string transport = "all";
  std::string reliability = "all";
  int domain = 150 + static_cast<int>(getpid() % 50);
  std::uint32_t count = 100;
  std::uint32_t warmup = 5;
  int reps = 1;
  double rate_hz = 10.0;
  std::string per_sample;
  app.add_option("--role", role, "pub (runs the cases) | sub (internal)");
  app.add_option("--impl", impl,
                 "voxtrav | fastdds_raw | fastdds_waitset (diagnostic) | all (voxtrav and fastdds_raw) | "
                 "all3")
      ->capture_default_str();
  app.add_option("--transport", transport, "shm | udp | all")->capture_default_str();
  app.add_option("--reliability", reliability, "best_effort | reliable | all")->capture_default_str();
  app.add_option("--domain", domain, "first DDS domain (one per case run)");
  app.add_option("--count", count, "clouds per case")->capture_default_str();
  app.add_option("--warmup", warmup, "first clouds left out of the latency figures")
      ->capture_default_str();
  app.add_option("--reps", reps, "repetitions of every case (implementations alternate first)")
      ->capture_default_str();
  app.add_option("--rate", rate_hz, "publish rate, Hz")->capture_default_str();
  app.add_option("--per-sample", per_sample,
                 "append 'impl transport reliability rep id latency_ms' lines to this file");
  CLI11_PARSE(app, argc, argv);
  if (count <= warmup) count = warmup + 1;
  if (role == "sub") return RunSubscriber(impl, transport, reliability, domain, count);

  const std::vector<std::string> impls =
      impl == "all"    ? std::vector<std::string>{"voxtrav", "fastdds_raw"}
      : impl == "all3" ? std::vector<std::string>{"voxtrav", "fastdds_raw", "fastdds_waitset"}
                       : std::vector<std::string>{impl};
  for (const auto& im : impls) {
    if (im != "voxtrav" && im != "fastdds_raw" && im != "fastdds_waitset") {
      fmt::print(stderr, "dds_latency: unknown --impl '{}'\n", im);
      return 2;
    }
  }
  const std::vector<std::string> transports =
      transport == "all" ? std::vector<std::string>{"shm", "udp"} : std::vector<std::string>{transport};
  const std::vector<std::string> rels = reliability == "all"
                                            ? std::vector<std::string>{"best_effort", "reliable"}
                                            : std::vector<std::string>{reliability};
  std::FILE* dump = per_sample.empty() ? nullptr : std::fopen(per_sample.c_str(), "a");
  struct Pool {
    std::vector<double> lat;
    std::uint64_t sent = 0;
    std::uint64_t unique = 0;
  };
  std::map<std::string, Pool> pooled;
  int rc = 0;
  int d = domain;
  for (int rep = 0; rep < std::max(reps, 1); ++rep) {
    for (const auto& t : transports) {
      for (const auto& r : rels) {
        for (std::size_t k = 0; k < impls.size(); ++k) {
          // Alternate which implementation runs first, so drift in machine load favours neither.
          const std::string& im = impls[(k + static_cast<std::size_t>(rep)) % impls.size()];
          const CaseResult res = RunCase(im, t, r, d++ % 230, count, rate_hz);
          if (!res.ok) rc = 1;
          std::vector<double> lat;
          for (const auto& [id, ms] : res.arrivals) {
            if (id > warmup) lat.push_back(ms);
            if (dump != nullptr) fmt::print(dump, "{} {} {} {} {} {:.4f}\n", im, t, r, rep, id, ms);
          }
          const double loss = 1.0 - static_cast<double>(res.unique) / count;
          PrintRow(im, t, r, std::to_string(rep), rate_hz, lat, loss);
          Pool& pool = pooled[im + " " + t + " " + r];
          pool.lat.insert(pool.lat.end(), lat.begin(), lat.end());
          pool.sent += count;
          pool.unique += res.unique;
        }
      }
    }
  }
  if (dump != nullptr) std::fclose(dump);
  if (reps > 1) {
    for (const auto& t : transports) {
      for (const auto& r : rels) {
        for (const auto& im : impls) {
          const Pool& pool = pooled[im + " " + t + " " + r];
          PrintRow(im, t, r, "\"pooled\"", rate_hz, pool.lat,
                   1.0 - static_cast<double>(pool.unique) / static_cast<double>(pool.sent));
        }
      }
    }
  }
  return rc;
}
