// replay: sweeps per second through the whole pipeline at --rate 0 (voxtrav-replay's offline
// throughput), on one core and on two.
//
// The bag: --bag FILE, or (default) one recorded for the run by voxtrav-lidar-sim --record
// (--terrain 42, --sweeps sweeps at 10 Hz, a fixed --start-stamp, 100x real time, shared memory on
// a private DDS domain), i.e. 2 x 28,800 rays per sweep as the demo publishes them. Each case
// restricts the process to the first `cores` CPUs it may run on (sched_setaffinity, what taskset
// does; the map's worker threads, created afterwards, inherit it), creates the replay driver with
// map.threads = cores (the shipped configuration and model; the map planned for map.threads 2
// either way, so every case computes the same output) and replays the bag through BagReplay into
// an MCAP file (zstd) as voxtrav-replay --out does: bag reading and decompression, CDR decoding,
// deskew and merge, map integration, window, network, fusion, islands, both risk messages and
// their serialization and compression. Timed: BagReplay::Run only (the model load and planning
// are outside). One JSON line per case and repetition plus one summary per case:
//   {"bench":"replay","case":"1core","cores":1,"map_threads":1,"rep":0,"sweeps":..,
//    "risk_maps":..,"wall_s":..,"sweeps_per_s":..,"real_time_factor":..,"cpu_s":..}
//   {"bench":"replay","case":"1core","rep":"median",...,"sweeps_per_s_best":..,"identical":true,
//    "load_avg_1m":..,"variant":..,"model":..}
// "identical": every repetition of every case wrote the same bytes. load_avg_1m: the machine's
// load when the case ended (the benchmark shares the machine with whatever else runs).
// Options: --bag, --sweeps, --reps, --model, --config, --domain (for the recording).
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <sched.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/replay/bag_replay.hpp"
#include "voxtrav/runtime/pipeline/config_yaml.hpp"
#include "voxtrav/runtime/pipeline/replay_driver.hpp"

namespace {

using voxtrav::Status;

double ProcessCpuSeconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

double LoadAverage() {
  double l = 0.0;
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf", &l) != 1) l = 0.0;
    std::fclose(f);
  }
  return l;
}

std::string ReadFile(const std::string& path) {
  std::string out;
  if (FILE* f = std::fopen(path.c_str(), "rb")) {
    char buf[1 << 16];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof(buf), f)) > 0;) out.append(buf, n);
    std::fclose(f);
  }
  return out;
}

// The first `n` CPUs of those this process may run on; false if it has fewer.
bool RestrictToCpus(const cpu_set_t& allowed, int n) {
  cpu_set_t set;
  CPU_ZERO(&set);
  int taken = 0;
  for (int c = 0; c < CPU_SETSIZE && taken < n; ++c) {
    if (CPU_ISSET(c, &allowed)) {
      CPU_SET(c, &set);
      ++taken;
    }
  }
  return taken == n && sched_setaffinity(0, sizeof(set), &set) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_replay: sweeps per second through voxtrav-replay's pipeline at --rate 0"};
  std::string bag_path, model_path = VOXTRAV_SHIPPED_MODEL, config_path = VOXTRAV_SHIPPED_CONFIG;
  int sweeps = 100, reps = 3, domain = 67;
  app.add_option("--bag", bag_path, "bag to replay (default: record one with voxtrav-lidar-sim)");
  app.add_option("--sweeps", sweeps, "sweeps of the recorded bag")->capture_default_str();
  app.add_option("--reps", reps, "repetitions per case")->capture_default_str();
  app.add_option("--model", model_path, "model file")->capture_default_str();
  app.add_option("--config", config_path, "daemon configuration")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain of the recording simulator")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);

  char dir_template[] = "/tmp/bench_replay_XXXXXX";
  const char* dir = mkdtemp(dir_template);
  if (dir == nullptr) return 1;
  const std::string tmp = dir;
  if (bag_path.empty()) {
    bag_path = tmp + "/sim.mcap";
    const std::string cmd = fmt::format(
        "'{}' --terrain 42 --count {} --start-stamp 1700000000000000000 --real-time-factor 100 "
        "--transport shm --domain {} --record '{}' >'{}/sim.log' 2>&1",
        VOXTRAV_LIDAR_SIM, sweeps, domain, bag_path, tmp);
    if (std::system(cmd.c_str()) != 0) {
      fmt::print(stderr, "bench_replay: recording failed: {}\n", ReadFile(tmp + "/sim.log"));
      return 1;
    }
  }
  voxtrav::pipeline::PipelineConfig config;
  if (Status s = voxtrav::pipeline::LoadConfigFile(config_path, &config); !s.ok()) {
    fmt::print(stderr, "bench_replay: {}\n", s.message());
    return 1;
  }
  config.model_path = model_path;
  config.map.budget_threads = 2;  // the same map (and output) whatever the case's thread count

  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  sched_getaffinity(0, sizeof(allowed), &allowed);
  std::string reference;  // the first run's output bytes
  bool identical = true;
  for (int cores : {1, 2}) {
    if (!RestrictToCpus(allowed, cores)) {
      fmt::print(stderr, "bench_replay: fewer than {} CPUs available; case skipped\n", cores);
      continue;
    }
    std::vector<double> rates;
    double cpu_sum = 0.0;
    voxtrav::replay::ReplayResult r;
    for (int rep = 0; rep < reps; ++rep) {
      std::unique_ptr<voxtrav::pipeline::ReplayDriver> driver;
      if (Status s = voxtrav::pipeline::ReplayDriver::Create(config, cores, &driver); !s.ok()) {
        fmt::print(stderr, "bench_replay: {}\n", s.message());
        return 1;
      }
      voxtrav::replay::ReplayOptions options;
      options.bag_path = bag_path;
      options.out_path = tmp + "/out.mcap";
      std::unique_ptr<voxtrav::replay::BagReplay> replay;
      if (Status s = voxtrav::replay::BagReplay::Open(options, std::move(driver), &replay);
          !s.ok()) {
        fmt::print(stderr, "bench_replay: {}\n", s.message());
        return 1;
      }
      const double cpu0 = ProcessCpuSeconds();
      if (Status s = replay->Run(nullptr, &r); !s.ok()) {
        fmt::print(stderr, "bench_replay: {}\n", s.message());
        return 1;
      }
      const double cpu = ProcessCpuSeconds() - cpu0;
      const double rate = static_cast<double>(r.sweeps) / r.wall_s;
      const double span = static_cast<double>(r.last_ns - r.first_ns) * 1e-9;
      rates.push_back(rate);
      cpu_sum += cpu;
      fmt::print(
          "{{\"bench\":\"replay\",\"case\":\"{}core\",\"cores\":{},\"map_threads\":{},"
          "\"rep\":{},\"sweeps\":{},\"risk_maps\":{},\"wall_s\":{:.3f},"
          "\"sweeps_per_s\":{:.2f},\"real_time_factor\":{:.2f},\"cpu_s\":{:.3f}}}\n",
          cores, cores, cores, rep, r.sweeps, r.risk_maps, r.wall_s, rate, span / r.wall_s, cpu);
      std::fflush(stdout);
      const std::string bytes = ReadFile(options.out_path);
      if (reference.empty()) reference = bytes;
      identical = identical && bytes == reference;
    }
    const double span_s = static_cast<double>(r.last_ns - r.first_ns) * 1e-9;
    std::vector<double> sorted = rates;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted[sorted.size() / 2];
    fmt::print(
        "{{\"bench\":\"replay\",\"case\":\"{}core\",\"cores\":{},\"map_threads\":{},"
        "\"rep\":\"median\",\"reps\":{},\"sweeps\":{},\"risk_maps\":{},"
        "\"sweeps_per_s\":{:.2f},\"sweeps_per_s_best\":{:.2f},\"real_time_factor\":{:.2f},"
        "\"cpu_per_sweep_ms\":{:.2f},\"identical\":{},\"load_avg_1m\":{:.2f},"
        "\"variant\":\"{}\",\"model\":\"{}\",\"bag_bytes\":{}}}\n",
        cores, cores, cores, reps, r.sweeps, r.risk_maps, median, sorted.back(),
        median * span_s / static_cast<double>(r.sweeps),
        1e3 * cpu_sum / (static_cast<double>(r.sweeps) * reps), identical ? "true" : "false",
        LoadAverage(), voxtrav::kernels::VariantName(voxtrav::kernels::ActiveVariant()), model_path,
        ReadFile(bag_path).size());
    std::fflush(stdout);
  }
  std::remove((tmp + "/out.mcap").c_str());
  std::remove((tmp + "/sim.mcap").c_str());
  std::remove((tmp + "/sim.log").c_str());
  rmdir(tmp.c_str());
  return identical ? 0 : 1;
}
