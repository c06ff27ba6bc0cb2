// voxtrav-replay: a recorded ROS 2 bag through the daemon's pipeline on message time.
//
//   voxtrav-replay BAG [--config FILE] [--model FILE] [--rate 0|1|X] [--out OUT.mcap]
//                  [--threads N] [--inputs] [--compression zstd|lz4|none] [--json]
//
// BAG: a .mcap or .db3 file or a rosbag2 bag directory. The configuration is the daemon's
// (runtime/config/voxtrav.yaml; default: the installed share/voxtrav/voxtrav.yaml, else the source
// tree's), so the same keys pick the topics (sensors[].topic, pose.topic, tf.*) and tune every
// stage; --model overrides model.path; --threads N integrates the map on N threads (default
// map.threads; the map is planned for map.threads either way, so N does not change the output).
// The pipeline runs on message time (voxtrav/replay/bag_replay.hpp,
// voxtrav/runtime/pipeline/replay_driver.hpp): --rate 0 as fast as possible (nothing is
// dropped), 1 real time, X X times real time; the output is the same at every rate and thread
// count, byte for byte. --out writes the risk maps (outputs.risk_topic
// PointCloud2 and outputs.native_risk_topic RiskMap), the diagnostics and, with --inputs, a copy
// of the bag's messages to an MCAP file for Foxglove or `ros2 bag play`.
// Prints a summary when done (--json: one JSON object), and the configured inputs the bag lacks.
// Exit status: 0 replayed to the end (or stopped by SIGINT / SIGTERM, the output then closed
// with what was replayed); 1 the bag was refused (a malformed or truncated file, topics that do
// not fit the configuration) or failed while read, or the output could not be written (the
// reason names the file and the record; no output file is left); 2 a bad configuration or model.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <utility>

#include "voxtrav/replay/bag_replay.hpp"
#include "voxtrav/runtime/pipeline/config_yaml.hpp"

namespace {

using voxtrav::Status;
namespace vp = voxtrav::pipeline;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

std::string DefaultConfigPath() {
  const std::string installed = std::string(VOXTRAV_INSTALL_CONFIG_DIR) + "/voxtrav.yaml";
  if (std::ifstream(installed)) return installed;
  return std::string(VOXTRAV_BUILD_CONFIG_DIR) + "/voxtrav.yaml";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "voxtrav-replay: a ROS 2 bag (MCAP, .db3 or a rosbag2 directory) through the "
      "voxtrav pipeline on message time; risk maps and diagnostics out to MCAP"};
  voxtrav::replay::ReplayOptions options;
  std::string config_path;
  std::string model_path;
  std::string compression = "zstd";
  int threads = 0;
  bool keep_encoder_sets = false;
  bool json = false;
  app.add_option("BAG", options.bag_path, "a .mcap / .db3 file or a rosbag2 bag directory")
      ->required();
  app.add_option("--config", config_path, "YAML configuration (default: the shipped voxtrav.yaml)");
  app.add_option("--model", model_path, "model file; overrides model.path");
  app.add_option("--rate", options.rate,
                 "0: as fast as possible; 1: real time; X: X times real time (message time)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--out", options.out_path, "output MCAP file: risk maps, diagnostics (, inputs)");
  app.add_option("--threads", threads,
                 "map integration threads (default: map.threads); the output is the same for any N")
      ->check(CLI::Range(1, voxtrav::map::MapConfig::kMaxThreads));
  app.add_flag("--inputs", options.record_inputs, "also copy the bag's messages into --out");
  app.add_option("--compression", compression, "--out chunks: zstd | lz4 | none")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}))
      ->capture_default_str();
  app.add_flag("--keep-encoder-sets", keep_encoder_sets,
               "random-weight models only (tests, benchmarks); overrides model.keep_encoder_sets");
  app.add_flag("--json", json, "print the summary as one JSON object");
  CLI11_PARSE(app, argc, argv);
  if (options.record_inputs && options.out_path.empty()) {
    fmt::print(stderr, "voxtrav-replay: --inputs needs --out\n");
    return 2;
  }
  (void)voxtrav::bag::ParseMcapCompression(compression, &options.compression);  // checked above

  if (config_path.empty()) config_path = DefaultConfigPath();
  vp::PipelineConfig config;
  if (const Status s = vp::LoadConfigFile(config_path, &config); !s.ok()) {
    fmt::print(stderr, "voxtrav-replay: {}\n", s.message());
    return 2;
  }
  if (!model_path.empty()) config.model_path = model_path;
  if (keep_encoder_sets) config.keep_encoder_sets = true;
  spdlog::set_level(spdlog::level::warn);

  std::unique_ptr<vp::ReplayDriver> driver;
  if (const Status s = vp::ReplayDriver::Create(config, threads, &driver); !s.ok()) {
    fmt::print(stderr, "voxtrav-replay: refusing to start: {}\n", s.message());
    return 2;
  }
  std::unique_ptr<voxtrav::replay::BagReplay> replay;
  if (const Status s = voxtrav::replay::BagReplay::Open(options, std::move(driver), &replay);
      !s.ok()) {
    fmt::print(stderr, "voxtrav-replay: {}\n", s.message());
    return 1;
  }
  for (const std::string& m : replay->missing_inputs()) {
    fmt::print(stderr, "voxtrav-replay: note: {} is not in the bag\n", m);
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  voxtrav::replay::ReplayResult r;
  if (const Status s = replay->Run(&g_stop, &r); !s.ok()) {
    fmt::print(stderr, "voxtrav-replay: {}\n", s.message());
    return 1;
  }
  const vp::ReplayDriver& d = replay->driver();
  const auto& ac = d.assembler().counters();
  const double span_s = static_cast<double>(r.last_ns - r.first_ns) * 1e-9;
  const double sweeps_per_s = r.wall_s > 0 ? static_cast<double>(r.sweeps) / r.wall_s : 0.0;
  const double speed = r.wall_s > 0 ? span_s / r.wall_s : 0.0;
  if (json) {
    fmt::print(
        "{{\"tool\":\"voxtrav-replay\",\"messages\":{},\"inputs\":{},\"sweeps\":{},"
        "\"incomplete_sweeps\":{},\"empty_sweeps\":{},\"forced_sweeps\":{},\"risk_maps\":{},"
        "\"diagnostics\":{},\"message_span_s\":{:.3f},\"wall_s\":{:.3f},"
        "\"sweeps_per_s\":{:.2f},\"real_time_factor\":{:.2f},\"threads\":{},"
        "\"stopped\":{}}}\n",
        r.messages, r.inputs, r.sweeps, ac.incomplete_sweeps.load(), ac.empty_sweeps.load(),
        d.counters().forced_sweeps, r.risk_maps, r.diagnostics, span_s, r.wall_s, sweeps_per_s,
        speed, d.config().map.num_threads, r.stopped ? "true" : "false");
  } else {
    fmt::print(
        "voxtrav-replay: {}: {} messages ({} inputs), {} sweeps ({} incomplete, {} empty, "
        "{} forced), {} risk maps, {} diagnostics; {:.2f} s of message time in {:.2f} s "
        "({:.1f} sweeps/s, {:.1f}x real time, {} map threads){}{}\n",
        options.bag_path, r.messages, r.inputs, r.sweeps, ac.incomplete_sweeps.load(),
        ac.empty_sweeps.load(), d.counters().forced_sweeps, r.risk_maps, r.diagnostics, span_s,
        r.wall_s, sweeps_per_s, speed, d.config().map.num_threads,
        options.out_path.empty() ? "" : " -> ", options.out_path);
    if (r.stopped) fmt::print("voxtrav-replay: stopped by a signal before the end of the bag\n");
  }
  return 0;
}
