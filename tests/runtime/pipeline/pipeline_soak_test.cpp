// The voxtrav Pipeline (the daemon's library: every stage on its own thread) end to end over DDS,
// in one process, for a long time:
//   simulator thread   voxtrav-lidar-sim's two domes on the robot walking the demo loop, each
//                      sweep published once complete, then the odometry stamped with its end
//                      (as bench/runtime/e2e_latency.cpp), on its own participant
//   Pipeline           the default configuration and a random model (decoder keeps encoder sets)
//   subscribers        /voxtrav/risk (reliable) and /diagnostics, on a third participant
// Intra-process delivery is off, so every sample crosses the shipped profile's transport.
//
// Tests (one binary; tests/runtime/pipeline/CMakeLists.txt registers each with its own label):
//   PipelineSoak.Short  30 s at 10 Hz, full-resolution sweeps (CI; RUN_SERIAL, timing matters)
//   PipelineSoak.Long   10 min at 10 Hz (label "soak"; VOXTRAV_SOAK_SECONDS overrides the length)
//   PipelineThreads.*   5 s of small sweeps: functional checks only, no timing or memory bounds,
//                       so it also runs under ThreadSanitizer (scripts/test-tsan)
// Asserted after the warm-up (first seconds excluded): sweeps without a risk map (drops) within a
// bound; sweep written -> risk map received latency p50 / p99 bounded (measured from when the
// simulator actually wrote the sweep, so a CPU-starved simulator running late does not count); heap bytes in use
// (mallinfo2) and resident set size flat; and, after a drain, the daemon's own counters (from its
// last /diagnostics message and Pipeline::counters()) add up: every sweep assembled either became
// a risk map or was counted as dropped, skipped or failed, every cloud and pose published was
// received or counted as dropped, nothing rejected. One "soak:" line with the measured numbers is
// printed (and recorded as gtest properties).
#include <gtest/gtest.h>
#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav/runtime/pipeline/pipeline.hpp"
#include "voxtrav/sim/lidar/demo_scene.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/lidar/publish.hpp"
#include "voxtrav/sim/scene.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"
#include "voxtrav/weights_format/model_file.hpp"
#include "temp_path.hpp"

namespace {

using voxtrav::Status;
namespace vd = voxtrav::dds;
namespace vp = voxtrav::pipeline;
using CloudSub = vd::Subscriber<sensor_msgs::msg::PointCloud2PubSubType>;
using DiagSub = vd::Subscriber<diagnostic_msgs::msg::DiagnosticArrayPubSubType>;

constexpr double kMiB = 1048576.0;

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// Resident set size of this process, bytes.
double RssBytes() {
  long pages_total = 0, pages_resident = 0;
  std::ifstream statm("/proc/self/statm");
  statm >> pages_total >> pages_resident;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE));
}

// Heap bytes in use (malloc arenas + mmapped blocks).
double HeapInUseBytes() {
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
  const struct mallinfo2 mi = mallinfo2();
  return static_cast<double>(mi.uordblks) + static_cast<double>(mi.hblkhd);
#else
  const struct mallinfo mi = mallinfo();
  return static_cast<double>(static_cast<unsigned>(mi.uordblks)) +
         static_cast<double>(static_cast<unsigned>(mi.hblkhd));
#endif
}

// voxtrav-lidar-sim's two domes and odometry (voxtrav/sim/lidar/publish.hpp), published from one
// thread (as e2e_latency); sweep k uses noise seed k + 1.
struct Simulator {
  Status Init(int domain, double rate, int beams, int azimuth_steps) {
    VOXTRAV_RETURN_IF_ERROR(voxtrav::sim::MakeDemoScene(&scene));
    VOXTRAV_RETURN_IF_ERROR(voxtrav::sim::Trajectory::Create(
        voxtrav::sim::DemoPath(), *scene.ground(), voxtrav::sim::TrajectoryConfig{}, &trajectory));
    vd::ParticipantOptions po;
    po.name = "soak-sim";
    po.domain_id = domain;
    VOXTRAV_RETURN_IF_ERROR(vd::Participant::Create(po, &participant));
    std::vector<voxtrav::sim::SimulatedLidar> lidars{
        {voxtrav::sim::FrontLidarMount(), "/lidar/front/points"},
        {voxtrav::sim::BackLidarMount(), "/lidar/back/points"}};
    for (auto& lidar : lidars) {
      lidar.mount.pattern.beams = beams;
      lidar.mount.pattern.azimuth_steps = azimuth_steps;
    }
    voxtrav::sim::SweepPublisherConfig pc;
    pc.rate_hz = rate;
    pc.seed = 1;
    pc.new_seed_per_sweep = true;
    return voxtrav::sim::SweepPublisher::Create(*participant, scene, trajectory, std::move(lidars),
                                                pc, &publisher);
  }

  // Publishes one sweep per period until `stop`; sent[] gets every sweep's end stamp.
  void Run(const std::atomic<bool>& stop) {
    voxtrav::sim::SweepCycle cycle;
    while (!stop.load()) {
      if (!publisher->PublishNext(stop, &cycle).ok()) {
        failed.store(true);
        return;
      }
      if (cycle.stopped) return;
      if (sent.size() < sent.capacity()) {
        sent.push_back(cycle.end_stamp_ns);
        sent_wall.push_back(cycle.written_wall_ns);
      }
      published.store(cycle.index + 1);
    }
  }

  voxtrav::sim::Scene scene;
  voxtrav::sim::Trajectory trajectory;
  // Declared before the publisher, which holds writers of it (destroyed in reverse order).
  std::unique_ptr<vd::Participant> participant;
  std::unique_ptr<voxtrav::sim::SweepPublisher> publisher;
  // Per sweep: its end stamp and when it was written (later than the stamp when this thread was
  // starved of CPU). Reserved before Run; read after the thread is joined.
  std::vector<std::int64_t> sent;
  std::vector<std::int64_t> sent_wall;
  std::atomic<std::uint64_t> published{0};
  std::atomic<bool> failed{false};
};

struct SoakParams {
  double seconds = 30.0;     // measured, after the warm-up
  double warmup_s = 5.0;
  double rate_hz = 10.0;
  int beams = 32;            // per dome (voxtrav-lidar-sim: 32 x 900)
  int azimuth_steps = 900;
  int domain = 76;
  bool check_timing_and_memory = true;
  // Bounds (only with check_timing_and_memory).
  double max_drop_fraction = 0.01;
  // Twice the benchmark's recorded figures for this case (bench/RESULTS.md, e2e_latency, random
  // model at 10 Hz: p50 19.5 ms, p99 36.1 ms): a regression of the pipeline fails CI.
  double max_p50_ms = 39.0;
  double max_p99_ms = 72.0;
  double max_heap_growth_mib = 2.0;
  double max_rss_growth_mib = 8.0;  // over the second half of the measured interval
};

// Key -> value of the last "voxtrav: pipeline" DiagnosticStatus.
using Diagnostics = std::map<std::string, std::string>;

std::uint64_t Value(const Diagnostics& d, const std::string& key) {
  const auto it = d.find(key);
  if (it == d.end()) {
    ADD_FAILURE() << "diagnostics lack " << key;
    return 0;
  }
  return std::strtoull(it->second.c_str(), nullptr, 10);
}

bool TakeDiagnostics(DiagSub* sub, Diagnostics* out) {
  bool any = false;
  while (auto* smp = sub->Acquire()) {
    for (const auto& status : smp->msg.status()) {
      if (status.name() != "voxtrav: pipeline") continue;
      out->clear();
      for (const auto& kv : status.values()) (*out)[kv.key()] = kv.value();
      any = true;
    }
  }
  return any;
}

void RunSoak(const SoakParams& p) {
  vd::Participant::SetIntraprocessDelivery(false);
  const std::string model = voxtrav::test::TempPath("voxtrav_soak.vxw");
  {
    voxtrav::weights::ModelWriter writer;
    ASSERT_TRUE(voxtrav::weights::GenerateRandomModel(voxtrav::weights::Architecture{}, 7, &writer).ok());
    ASSERT_TRUE(writer.WriteFile(model).ok());
  }
  vp::PipelineConfig cfg = vp::PipelineConfig::Defaults();
  cfg.model_path = model;
  cfg.keep_encoder_sets = true;
  cfg.dds_domain = p.domain;
  cfg.diagnostics_period_s = 1.0;
  std::unique_ptr<vp::Pipeline> pipeline;
  Status s = vp::Pipeline::Create(cfg, &pipeline);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_TRUE((s = pipeline->Start()).ok()) << s.message();
  auto sim = std::make_unique<Simulator>();
  ASSERT_TRUE((s = sim->Init(p.domain, p.rate_hz, p.beams, p.azimuth_steps)).ok()) << s.message();
  const std::size_t max_sweeps =
      static_cast<std::size_t>((p.seconds + p.warmup_s + 30.0) * p.rate_hz) + 16;
  sim->sent.reserve(max_sweeps);
  sim->sent_wall.reserve(max_sweeps);

  vd::ParticipantOptions po;
  po.name = "soak-sub";
  po.domain_id = p.domain;
  std::unique_ptr<vd::Participant> sub_participant;
  ASSERT_TRUE((s = vd::Participant::Create(po, &sub_participant)).ok()) << s.message();
  vd::SubscriberOptions so;
  so.ring_capacity = 16;
  std::unique_ptr<CloudSub> risk_sub;
  ASSERT_TRUE((s = CloudSub::Create(*sub_participant, cfg.risk_topic, vd::QosKind::kReliable, so,
                                    [](sensor_msgs::msg::PointCloud2& m) { m.data().reserve(8u << 20); },
                                    &risk_sub))
                  .ok())
      << s.message();
  std::unique_ptr<DiagSub> diag_sub;
  ASSERT_TRUE((s = DiagSub::Create(*sub_participant, cfg.diagnostics_topic, vd::QosKind::kReliable, so,
                                   [](diagnostic_msgs::msg::DiagnosticArray&) {}, &diag_sub))
                  .ok())
      << s.message();
  // Discovery: every writer has its reader before the first sweep.
  const auto matched_by = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  auto matched = [&] {
    return sim->publisher->min_matched() >= 1 && risk_sub->matched() >= 1 &&
           diag_sub->matched() >= 1;
  };
  while (!matched() && std::chrono::steady_clock::now() < matched_by) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(matched()) << "DDS discovery did not complete in 15 s";

  const std::int64_t t_begin = voxtrav::WallClockNs();
  const std::int64_t from = t_begin + static_cast<std::int64_t>(p.warmup_s * 1e9);
  const std::int64_t to = from + static_cast<std::int64_t>(p.seconds * 1e9);
  const std::int64_t half = from + (to - from) / 2;
  std::atomic<bool> stop{false};
  std::thread sim_thread([&] { sim->Run(stop); });

  std::vector<std::pair<std::int64_t, std::int64_t>> received;  // (stamp, received) in [from, to)
  received.reserve(max_sweeps);
  std::uint64_t risk_samples = 0;
  Diagnostics diag;
  double heap0 = -1.0, heap_max = 0.0, rss0 = -1.0, rss_half = -1.0, rss_max = 0.0, rss_half_max = 0.0;
  std::int64_t next_sample = from;
  while (voxtrav::WallClockNs() < to && !sim->failed.load()) {
    risk_sub->WaitForData(std::chrono::milliseconds(20));
    while (auto* smp = risk_sub->Acquire()) {
      ++risk_samples;
      const std::int64_t stamp = voxtrav::sim::StampNs(smp->msg.header().stamp());
      if (stamp >= from && stamp < to) received.emplace_back(stamp, smp->receive_time_ns);
    }
    TakeDiagnostics(diag_sub.get(), &diag);
    const std::int64_t now = voxtrav::WallClockNs();
    if (now >= next_sample) {
      next_sample = now + 1000000000LL;
      const double heap = HeapInUseBytes(), rss = RssBytes();
      if (heap0 < 0.0) {
        heap0 = heap;
        rss0 = rss;
      }
      heap_max = std::max(heap_max, heap);
      rss_max = std::max(rss_max, rss);
      if (now >= half) {
        if (rss_half < 0.0) rss_half = rss;
        rss_half_max = std::max(rss_half_max, rss);
      }
    }
  }
  // Drain: stop the input, let the last sweeps through, wait for a diagnostics message that
  // reports every risk map the pipeline published.
  stop.store(true);
  sim_thread.join();
  ASSERT_FALSE(sim->failed.load()) << "the simulator failed";
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const std::uint64_t risk_maps = pipeline->counters().risk_maps.load();
  const auto drain_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  bool drained = false;
  while (!drained && std::chrono::steady_clock::now() < drain_deadline) {
    diag_sub->WaitForData(std::chrono::milliseconds(100));
    if (TakeDiagnostics(diag_sub.get(), &diag) && diag.count("risk_maps") != 0 &&
        Value(diag, "risk_maps") == risk_maps) {
      drained = true;
    }
  }
  while (risk_sub->Acquire() != nullptr) ++risk_samples;
  const vp::PipelineCounters& c = pipeline->counters();
  const std::uint64_t inputs_dropped = c.inputs_dropped.load();
  risk_sub->Stop();
  diag_sub->Stop();
  pipeline->Stop();
  std::remove(model.c_str());
  ASSERT_TRUE(drained) << "no diagnostics reported the final " << risk_maps << " risk maps";

  // --- the daemon's counters add up ---------------------------------------------------------------
  const std::uint64_t published = sim->published.load();
  const std::uint64_t sweeps = Value(diag, "sweeps");
  EXPECT_EQ(Value(diag, "risk_maps"), risk_maps);
  EXPECT_EQ(Value(diag, "map_errors"), 0u);
  EXPECT_EQ(Value(diag, "inference_errors"), 0u);
  EXPECT_EQ(Value(diag, "rejected_poses"), 0u);
  EXPECT_EQ(c.map_errors.load(), 0u);
  EXPECT_EQ(c.inference_errors.load(), 0u);
  // Every assembled sweep became a risk map or was counted where it was lost.
  EXPECT_EQ(sweeps, risk_maps + Value(diag, "skipped_windows") + Value(diag, "dropped_scans") +
                        Value(diag, "map_errors") + Value(diag, "inference_errors"))
      << "sweeps " << sweeps << " risk maps " << risk_maps;
  std::uint64_t dropped_inputs = Value(diag, "dropped_poses");
  std::uint64_t clouds_sum = 0, clouds_max = 0;
  for (const char* sensor : {"front", "back"}) {
    const std::uint64_t clouds = Value(diag, std::string("clouds_") + sensor);
    const std::uint64_t dropped = Value(diag, std::string("dropped_clouds_") + sensor);
    dropped_inputs += dropped;
    clouds_sum += clouds;
    clouds_max = std::max(clouds_max, clouds);
    // Published clouds arrive (best effort, but matched before the first one over the local
    // transport) or are counted as dropped.
    EXPECT_LE(clouds + dropped, published) << sensor;
    EXPECT_GE(clouds + dropped + 2, published) << sensor;
  }
  EXPECT_EQ(dropped_inputs, inputs_dropped);
  // Every accepted cloud went into exactly one sweep (emitted, or empty and counted), each sweep
  // holding at most one cloud per sensor.
  const std::uint64_t all_sweeps = sweeps + Value(diag, "empty_sweeps");
  EXPECT_LE(all_sweeps, clouds_sum);
  EXPECT_GE(all_sweeps, clouds_max);
  for (const auto& [key, value] : diag) {  // rejected_<sensor>_<reason> appear once non-zero
    if (key != "rejected_poses") {
      EXPECT_NE(key.rfind("rejected_", 0), 0u) << key << " = " << value;
    }
  }
  const std::uint64_t poses = Value(diag, "poses_received");
  EXPECT_LE(poses + Value(diag, "dropped_poses"), published);
  EXPECT_GE(poses + Value(diag, "dropped_poses") + 2, published);
  // The subscriber saw what the pipeline published (reliable and matched before the first, but
  // the writer keeps last 1: allow a few replaced while our reader lagged).
  EXPECT_LE(risk_samples, risk_maps);
  EXPECT_GE(risk_samples + risk_maps / 100 + 2, risk_maps);

  // --- drops, latency, memory ---------------------------------------------------------------------
  // Latency: the sweep written (clouds, then the odometry that completes it) -> its risk map
  // taken by our reader. Age: the sweep's end stamp -> taken (adds the simulator's own lateness).
  std::sort(received.begin(), received.end());
  std::vector<double> latency_ms, age_ms;
  std::uint64_t in_window = 0, drops = 0;
  for (std::size_t i = 0; i < sim->sent.size(); ++i) {
    const std::int64_t e = sim->sent[i];
    if (e < from || e >= to) continue;
    ++in_window;
    const auto it = std::lower_bound(received.begin(), received.end(), std::make_pair(e, std::int64_t{0}));
    if (it == received.end() || it->first != e) {
      ++drops;
      continue;
    }
    latency_ms.push_back(static_cast<double>(it->second - sim->sent_wall[i]) * 1e-6);
    age_ms.push_back(static_cast<double>(it->second - e) * 1e-6);
  }
  const double p50 = Percentile(latency_ms, 0.50), p99 = Percentile(latency_ms, 0.99);
  const double max_ms = latency_ms.empty() ? 0.0 : *std::max_element(latency_ms.begin(), latency_ms.end());
  const double age_p99 = Percentile(age_ms, 0.99);
  const double heap_growth = (heap_max - heap0) / kMiB;
  const double rss_growth_half = (rss_half_max - rss_half) / kMiB;
  std::printf(
      "soak: {\"seconds\":%.0f,\"rate_hz\":%.0f,\"points_per_sweep\":%d,\"sweeps_measured\":%llu,"
      "\"drops\":%llu,\"p50_ms\":%.2f,\"p99_ms\":%.2f,\"max_ms\":%.2f,\"age_p99_ms\":%.2f,\"heap_mib_start\":%.2f,"
      "\"heap_growth_mib\":%.3f,\"rss_mib_start\":%.1f,\"rss_mib_max\":%.1f,"
      "\"rss_growth_second_half_mib\":%.2f,\"sweeps\":%llu,\"risk_maps\":%llu,"
      "\"skipped_windows\":%llu,\"dropped_scans\":%llu,\"inputs_dropped\":%llu,"
      "\"incomplete_sweeps\":%llu}\n",
      p.seconds, p.rate_hz, 2 * p.beams * p.azimuth_steps, static_cast<unsigned long long>(in_window),
      static_cast<unsigned long long>(drops), p50, p99, max_ms, age_p99, heap0 / kMiB, heap_growth,
      rss0 / kMiB, rss_max / kMiB, rss_growth_half, static_cast<unsigned long long>(sweeps),
      static_cast<unsigned long long>(risk_maps),
      static_cast<unsigned long long>(Value(diag, "skipped_windows")),
      static_cast<unsigned long long>(Value(diag, "dropped_scans")),
      static_cast<unsigned long long>(inputs_dropped),
      static_cast<unsigned long long>(Value(diag, "incomplete_sweeps")));
  std::fflush(stdout);
  ::testing::Test::RecordProperty("drops", static_cast<int>(drops));
  ::testing::Test::RecordProperty("p99_us", static_cast<int>(p99 * 1000.0));
  ::testing::Test::RecordProperty("heap_growth_kib", static_cast<int>(heap_growth * 1024.0));

  const double expected = p.seconds * p.rate_hz;
  if (!p.check_timing_and_memory) {
    EXPECT_GE(risk_maps, 5u);
    return;
  }
  EXPECT_GE(static_cast<double>(in_window), 0.95 * expected) << "the simulator fell behind";
  EXPECT_LE(static_cast<double>(drops), p.max_drop_fraction * static_cast<double>(in_window) + 1.0);
  EXPECT_LE(static_cast<double>(Value(diag, "incomplete_sweeps")),
            p.max_drop_fraction * static_cast<double>(sweeps) + 1.0);
  EXPECT_LE(p50, p.max_p50_ms);
  EXPECT_LE(p99, p.max_p99_ms);
  EXPECT_LE(heap_growth, p.max_heap_growth_mib) << "heap in use grew from " << heap0 / kMiB << " MiB";
  EXPECT_LE(rss_growth_half, p.max_rss_growth_mib)
      << "RSS grew over the second half from " << rss_half / kMiB << " MiB";
}

TEST(PipelineSoak, Short) {
  SoakParams p;
  p.seconds = 25.0;
  p.warmup_s = 5.0;
  p.domain = 76;
  RunSoak(p);
}

TEST(PipelineSoak, Long) {
  SoakParams p;
  const char* env = std::getenv("VOXTRAV_SOAK_SECONDS");
  p.seconds = (env != nullptr ? std::atof(env) : 600.0) - 30.0;
  ASSERT_GT(p.seconds, 0.0) << "VOXTRAV_SOAK_SECONDS must be > 30";
  p.warmup_s = 30.0;
  p.domain = 77;
  RunSoak(p);
}

// Every stage thread, DDS take thread and the diagnostics thread running together, briefly and
// with small sweeps (2 x 8 x 225 points): for ThreadSanitizer and as a quick functional check.
TEST(PipelineThreads, SmallSweepsFlowAndTheCountersAddUp) {
  SoakParams p;
  p.seconds = 4.0;
  p.warmup_s = 1.0;
  p.beams = 8;
  p.azimuth_steps = 225;
  p.domain = 78;
  p.check_timing_and_memory = false;
  RunSoak(p);
}

}  // namespace
