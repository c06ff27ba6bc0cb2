// e2e_latency: the voxtrav pipeline end to end over DDS at LiDAR rate and above.
//
// In one process, on separate DDS participants with intra-process delivery off (so every sample
// crosses the shipped profile's transport, shared memory on this host):
//   simulator thread   two RS-BPearl-like domes (2 x 28,800 = 57,600 rays per sweep) on the robot
//                      walking the demo scene, published as voxtrav-lidar-sim does: each sweep
//                      once complete, then the odometry stamped with the sweep's end time
//   voxtrav Pipeline   the daemon's library with the default configuration (fusion and island
//                      removal on, both risk topics) and a random model (voxtrav-model generate's
//                      weights; decoder levels keep the encoder sets) or, with --model, a trained one
//   subscriber         /voxtrav/risk, reliable
// Latency = risk map taken by the subscriber's WaitSet thread - the risk map's stamp (the sweep's
// end pose, i.e. the moment the sweep is complete and published), wall clock. The first
// `--warmup` seconds are excluded. drops = sweeps published in the measured interval without a
// risk map for them. cpu_percent = CPU time of the process minus the simulator thread, over wall
// time (100 = one core). One JSON line per rate:
//   {"bench":"e2e_latency","rate_hz":10,"sweeps":..,"risk_maps":..,"p50_ms":..,"p99_ms":..,
//    "max_ms":..,"drops":..,"cpu_percent":..,"window_voxels":..,"output_voxels":..,"model":..,
//    "variant":..,"map_threads":..,"inference_threads":..}   (model: "random", or the trained
//    file's mode, fp32 | int8)
// Options: --rates, --seconds, --warmup, --domain, --model FILE (a trained model instead of the
// random one), --map-threads N (override map.threads), --inference-threads N (override
// inference.threads).
// Goal (issue 8) on the 2-core machine: p99 <= 25 ms with zero drops at 10 Hz.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav/runtime/pipeline/pipeline.hpp"
#include "voxtrav/sim/lidar/demo_scene.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/lidar/publish.hpp"
#include "voxtrav/sim/scene.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"
#include "voxtrav/weights_format/model_file.hpp"

namespace {

using voxtrav::Status;
namespace vd = voxtrav::dds;
using CloudSub = vd::Subscriber<sensor_msgs::msg::PointCloud2PubSubType>;

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

double ProcessCpuSeconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The simulator of voxtrav-lidar-sim (voxtrav/sim/lidar/publish.hpp), one ray-casting thread, on
// its own participant.
struct Simulator {
  Status Init(int domain, double rate) {
    VOXTRAV_RETURN_IF_ERROR(voxtrav::sim::MakeDemoScene(&scene));
    voxtrav::sim::TrajectoryConfig tc;
    VOXTRAV_RETURN_IF_ERROR(voxtrav::sim::Trajectory::Create(voxtrav::sim::DemoPath(), *scene.ground(),
                                                             tc, &trajectory));
    vd::ParticipantOptions po;
    po.name = "bench-sim";
    po.domain_id = domain;
    VOXTRAV_RETURN_IF_ERROR(vd::Participant::Create(po, &participant));
    voxtrav::sim::SweepPublisherConfig pc;
    pc.rate_hz = rate;
    return voxtrav::sim::SweepPublisher::Create(
        *participant, scene, trajectory,
        {{voxtrav::sim::FrontLidarMount(), "/lidar/front/points"},
         {voxtrav::sim::BackLidarMount(), "/lidar/back/points"}},
        pc, &publisher);
  }

  // Publishes until `stop`; records the end stamps of the sweeps published in [from_ns, to_ns).
  void Run(const std::atomic<bool>& stop, std::int64_t from_ns, std::int64_t to_ns) {
    voxtrav::sim::SweepCycle cycle;
    while (!stop.load()) {
      if (!publisher->PublishNext(stop, &cycle).ok() || cycle.stopped) return;
      if (cycle.end_stamp_ns >= from_ns && cycle.end_stamp_ns < to_ns) sent.push_back(cycle.end_stamp_ns);
      cpu_s = ThreadCpuSeconds();
    }
  }

  voxtrav::sim::Scene scene;
  voxtrav::sim::Trajectory trajectory;
  // Declared before the publisher, which holds writers of it (destroyed in reverse order).
  std::unique_ptr<vd::Participant> participant;
  std::unique_ptr<voxtrav::sim::SweepPublisher> publisher;
  std::vector<std::int64_t> sent;
  std::atomic<double> cpu_s{0.0};
};

int RunRate(double rate, double seconds, double warmup, int domain, const std::string& model,
            bool random_model, int map_threads, int inference_threads) {
  voxtrav::pipeline::PipelineConfig cfg = voxtrav::pipeline::PipelineConfig::Defaults();
  cfg.model_path = model;
  cfg.keep_encoder_sets = random_model;
  cfg.dds_domain = domain;
  if (map_threads > 0) cfg.map.num_threads = map_threads;
  if (inference_threads > 0) cfg.inference_threads = inference_threads;
  std::unique_ptr<voxtrav::pipeline::Pipeline> pipeline;
  Status s = voxtrav::pipeline::Pipeline::Create(cfg, &pipeline);
  if (s.ok()) s = pipeline->Start();
  auto sim = std::make_unique<Simulator>();
  if (s.ok()) s = sim->Init(domain, rate);
  vd::ParticipantOptions po;
  po.name = "bench-sub";
  po.domain_id = domain;
  std::unique_ptr<vd::Participant> sub_participant;
  if (s.ok()) s = vd::Participant::Create(po, &sub_participant);
  std::unique_ptr<CloudSub> sub;
  vd::SubscriberOptions so;
  so.ring_capacity = 16;
  if (s.ok()) {
    s = CloudSub::Create(*sub_participant, cfg.risk_topic, vd::QosKind::kReliable, so,
                         [](sensor_msgs::msg::PointCloud2& m) { m.data().reserve(8u << 20); }, &sub);
  }
  if (!s.ok()) {
    fmt::print(stderr, "bench_e2e_latency: {}\n", s.message());
    return 1;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // discovery

  const std::int64_t t_begin = voxtrav::WallClockNs();
  const std::int64_t from = t_begin + static_cast<std::int64_t>(warmup * 1e9);
  const std::int64_t to = t_begin + static_cast<std::int64_t>((warmup + seconds) * 1e9);
  std::atomic<bool> stop{false};
  std::thread sim_thread([&] { sim->Run(stop, from, to); });
  std::vector<double> latency_ms;
  std::set<std::int64_t> received;
  double cpu0 = -1.0, sim_cpu0 = 0.0;
  const auto wall0 = std::chrono::steady_clock::now();
  auto wall_from = wall0;
  while (voxtrav::WallClockNs() < to + 500000000LL) {
    if (cpu0 < 0.0 && voxtrav::WallClockNs() >= from) {
      cpu0 = ProcessCpuSeconds();
      sim_cpu0 = sim->cpu_s.load();
      wall_from = std::chrono::steady_clock::now();
    }
    sub->WaitForData(std::chrono::milliseconds(20));
    while (auto* smp = sub->Acquire()) {
      const auto& st = smp->msg.header().stamp();
      const std::int64_t stamp = static_cast<std::int64_t>(st.sec()) * 1000000000LL + st.nanosec();
      if (stamp >= from && stamp < to) {
        latency_ms.push_back(static_cast<double>(smp->receive_time_ns - stamp) * 1e-6);
        received.insert(stamp);
      }
    }
    if (voxtrav::WallClockNs() >= to && cpu0 >= 0.0 && !stop.load()) {
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_from).count();
      const double cpu = ProcessCpuSeconds() - cpu0 - (sim->cpu_s.load() - sim_cpu0);
      stop.store(true);
      sim_thread.join();
      std::uint64_t drops = 0;
      for (std::int64_t e : sim->sent) drops += received.count(e) == 0 ? 1 : 0;
      const double max_ms = latency_ms.empty() ? 0.0 : *std::max_element(latency_ms.begin(), latency_ms.end());
      fmt::print("{{\"bench\":\"e2e_latency\",\"rate_hz\":{:.0f},\"points_per_sweep\":57600,"
                 "\"sweeps\":{},\"risk_maps\":{},\"p50_ms\":{:.3f},\"p99_ms\":{:.3f},\"max_ms\":{:.3f},"
                 "\"drops\":{},\"cpu_percent\":{:.1f},\"window_voxels\":{},\"output_voxels\":{},"
                 "\"model\":\"{}\",\"variant\":\"{}\",\"map_threads\":{},\"inference_threads\":{}}}\n",
                 rate, sim->sent.size(), received.size(), Percentile(latency_ms, 0.5),
                 Percentile(latency_ms, 0.99), max_ms, drops, 100.0 * cpu / wall,
                 pipeline->counters().last_window_voxels.load(),
                 pipeline->counters().last_output_voxels.load(),
                 random_model ? "random" : pipeline->model().mode,
                 voxtrav::kernels::VariantName(voxtrav::kernels::ActiveVariant()), cfg.map.num_threads,
                 cfg.inference_threads);
      std::fflush(stdout);
    }
  }
  if (sim_thread.joinable()) {
    stop.store(true);
    sim_thread.join();
  }
  sub->Stop();
  pipeline->Stop();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_e2e_latency: sweep complete -> risk map received, through the voxtrav pipeline"};
  std::vector<double> rates{10.0, 20.0, 40.0};
  double seconds = 8.0;
  double warmup = 2.0;
  int domain = 73;
  app.add_option("--rates", rates, "sweep rates to run, Hz")->delimiter(',')->capture_default_str();
  app.add_option("--seconds", seconds, "measured seconds per rate")->capture_default_str();
  app.add_option("--warmup", warmup, "seconds excluded at the start of each rate")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain")->capture_default_str();
  int map_threads = 0;
  app.add_option("--map-threads", map_threads, "map integration threads (0: the configuration's)");
  int inference_threads = 0;
  app.add_option("--inference-threads", inference_threads, "network threads (0: the configuration's)");
  std::string trained;
  app.add_option("--model", trained,
                 "a trained model file (e.g. models/voxtrav.vxw); default: a random model whose "
                 "decoder keeps the encoder sets");
  CLI11_PARSE(app, argc, argv);

  // The pipeline's 1 Hz log lines would interleave with the JSON lines on stdout.
  spdlog::set_level(spdlog::level::warn);
  vd::Participant::SetIntraprocessDelivery(false);
  const bool random_model = trained.empty();
  const std::string model =
      random_model ? fmt::format("/tmp/bench_e2e_latency_{}.vxw", static_cast<long>(getpid())) : trained;
  Status s;
  if (random_model) {
    voxtrav::weights::ModelWriter writer;
    s = voxtrav::weights::GenerateRandomModel(voxtrav::weights::Architecture{}, 7, &writer);
    if (s.ok()) s = writer.WriteFile(model);
  }
  if (!s.ok()) {
    fmt::print(stderr, "bench_e2e_latency: {}\n", s.message());
    return 1;
  }
  int rc = 0;
  for (double r : rates) {
    if (!(r > 0.0 && r <= 100.0)) {
      fmt::print(stderr, "bench_e2e_latency: rate {} Hz is not in (0, 100]\n", r);
      rc = 2;
      break;
    }
    rc = RunRate(r, seconds, warmup, domain, model, random_model, map_threads, inference_threads);
    if (rc != 0) break;
  }
  if (random_model) std::remove(model.c_str());
  return rc;
}
