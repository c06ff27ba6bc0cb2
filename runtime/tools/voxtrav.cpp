// voxtrav: the on-robot daemon. LiDAR clouds and odometry in over DDS, per-voxel risk out.
//   voxtrav [--config FILE] [--model FILE] [--check-config] [--domain N] [--transport T]
//           [--duration S] [--keep-encoder-sets]
// Reads the YAML configuration (default: the installed share/voxtrav/voxtrav.yaml, else the
// source tree's runtime/config/voxtrav.yaml), loads and plans everything (model, map, network,
// rings), then runs the pipeline (runtime/include/voxtrav/runtime/pipeline/pipeline.hpp) until
// SIGINT/SIGTERM or --duration. --check-config validates the file and the model and exits: 0 if
// the daemon would start, 1 with the reason otherwise. A bad configuration or model file always
// stops the daemon before it touches DDS, with a message naming the file and the field.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <fstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/pipeline.hpp"
#include "voxtrav/runtime/pipeline/stages.hpp"

namespace {

using voxtrav::Status;
using voxtrav::StatusCode;
namespace vp = voxtrav::pipeline;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

// A configuration error: thrown by the parser below, caught in LoadConfig.
struct ConfigError {
  std::string message;
};

std::string Where(const YAML::Node& n) {
  return n.Mark().is_null() ? std::string() : fmt::format(" (line {})", n.Mark().line + 1);
}

// Rejects keys of `node` (a map) not in `allowed`; `path` names it in messages.
void CheckKeys(const YAML::Node& node, const std::string& path, const std::set<std::string>& allowed) {
  if (!node.IsMap()) throw ConfigError{path + " must be a mapping" + Where(node)};
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    if (allowed.count(key) == 0) {
      std::string known;
      for (const auto& a : allowed) known += (known.empty() ? "" : ", ") + a;
      throw ConfigError{fmt::format("unknown key {}.{}{} (known: {})", path, key, Where(kv.first), known)};
    }
  }
}

template <typename T>
void Get(const YAML::Node& node, const std::string& path, const char* key, T* out) {
  const YAML::Node v = node[key];
  if (!v) return;
  try {
    *out = v.as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError{fmt::format("{}.{}{}: cannot read '{}' as {}", path, key, Where(v),
                                  v.IsScalar() ? v.Scalar() : std::string("(not a scalar)"),
                                  std::is_same<T, std::string>::value ? "a string"
                                  : std::is_same<T, bool>::value      ? "a boolean"
                                  : std::is_integral<T>::value        ? "an integer"
                                                                      : "a number")};
  }
}

std::vector<double> GetVector(const YAML::Node& node, const std::string& path, const char* key,
                              std::size_t n) {
  const YAML::Node v = node[key];
  std::vector<double> out;
  if (!v) return out;
  if (!v.IsSequence() || v.size() != n) {
    throw ConfigError{fmt::format("{}.{}{}: expected a list of {} numbers", path, key, Where(v), n)};
  }
  for (const auto& e : v) {
    try {
      out.push_back(e.as<double>());
    } catch (const YAML::Exception&) {
      throw ConfigError{fmt::format("{}.{}{}: '{}' is not a number", path, key, Where(e), e.Scalar())};
    }
  }
  return out;
}

voxtrav::input::TimeFieldMode ParseTimeField(const std::string& s, const YAML::Node& where) {
  using voxtrav::input::TimeFieldMode;
  if (s == "auto") return TimeFieldMode::kAuto;
  if (s == "none") return TimeFieldMode::kNone;
  if (s == "timestamp") return TimeFieldMode::kTimestamp;
  if (s == "t") return TimeFieldMode::kT;
  if (s == "time") return TimeFieldMode::kTime;
  if (s == "offset_time") return TimeFieldMode::kOffsetTime;
  throw ConfigError{"assembly.time_field" + Where(where) + ": '" + s +
                    "' is not auto, none, timestamp, t, time or offset_time"};
}

void Parse(const YAML::Node& root, vp::PipelineConfig* c) {
  if (root.IsNull()) return;
  CheckKeys(root, "(top level)",
            {"frames", "pose", "sensors", "assembly", "map", "window", "model", "outputs", "rings",
             "dds"});
  if (const YAML::Node n = root["frames"]) {
    CheckKeys(n, "frames", {"odom", "base"});
    Get(n, "frames", "odom", &c->odom_frame);
    Get(n, "frames", "base", &c->base_frame);
  }
  if (const YAML::Node n = root["pose"]) {
    CheckKeys(n, "pose", {"source", "topic", "buffer_samples", "wait_ms"});
    std::string source = c->pose_source == vp::PoseSource::kTf ? "tf" : "odom";
    Get(n, "pose", "source", &source);
    if (source != "odom" && source != "tf") {
      throw ConfigError{"pose.source" + Where(n["source"]) + ": '" + source + "' is not odom or tf"};
    }
    c->pose_source = source == "tf" ? vp::PoseSource::kTf : vp::PoseSource::kOdometry;
    Get(n, "pose", "topic", &c->pose_topic);
    Get(n, "pose", "buffer_samples", &c->pose_buffer_samples);
    Get(n, "pose", "wait_ms", &c->pose_wait_ms);
  }
  if (const YAML::Node n = root["sensors"]) {
    if (!n.IsSequence() || n.size() == 0) {
      throw ConfigError{"sensors" + Where(n) + ": expected a non-empty list of sensors"};
    }
    c->sensors.clear();
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string path = fmt::format("sensors[{}]", i);
      const YAML::Node s = n[i];
      CheckKeys(s, path, {"name", "topic", "frame_id", "translation", "rotation_xyzw", "max_points"});
      vp::SensorConfig sc;
      for (const char* required : {"name", "topic", "frame_id", "translation", "rotation_xyzw"}) {
        if (!s[required]) throw ConfigError{fmt::format("{}{}: missing {}", path, Where(s), required)};
      }
      Get(s, path, "name", &sc.name);
      Get(s, path, "topic", &sc.topic);
      Get(s, path, "frame_id", &sc.frame_id);
      Get(s, path, "max_points", &sc.max_points);
      const auto t = GetVector(s, path, "translation", 3);
      sc.translation = Eigen::Vector3d(t[0], t[1], t[2]);
      const auto q = GetVector(s, path, "rotation_xyzw", 4);
      sc.rotation = Eigen::Quaterniond(q[3], q[0], q[1], q[2]);
      c->sensors.push_back(sc);
    }
  }
  if (const YAML::Node n = root["assembly"]) {
    CheckKeys(n, "assembly", {"time_field", "merge_tolerance_ms", "sensor_timeout_ms", "min_range_m"});
    if (n["time_field"]) {
      std::string tf;
      Get(n, "assembly", "time_field", &tf);
      c->time_field = ParseTimeField(tf, n["time_field"]);
    }
    Get(n, "assembly", "merge_tolerance_ms", &c->merge_tolerance_ms);
    Get(n, "assembly", "sensor_timeout_ms", &c->sensor_timeout_ms);
    Get(n, "assembly", "min_range_m", &c->min_range_m);
  }
  if (const YAML::Node n = root["map"]) {
    CheckKeys(n, "map", {"resolution_m", "memory_budget_mb", "max_range_m", "threads",
                         "max_origin_spread_m", "prob_hit", "prob_miss", "clamp_min", "clamp_max",
                         "occupancy_threshold"});
    Get(n, "map", "resolution_m", &c->map.resolution_m);
    if (n["memory_budget_mb"]) {
      double mb = 0.0;
      Get(n, "map", "memory_budget_mb", &mb);
      if (!(mb > 0.0 && mb < 1e6)) {
        throw ConfigError{fmt::format("map.memory_budget_mb{}: must be in (0, 1e6), got {}",
                                      Where(n["memory_budget_mb"]), mb)};
      }
      c->map.memory_budget_bytes = static_cast<std::size_t>(mb * 1048576.0);
    }
    Get(n, "map", "max_range_m", &c->map.max_range_m);
    Get(n, "map", "threads", &c->map.num_threads);
    Get(n, "map", "max_origin_spread_m", &c->map.max_origin_spread_m);
    Get(n, "map", "prob_hit", &c->map.prob_hit);
    Get(n, "map", "prob_miss", &c->map.prob_miss);
    Get(n, "map", "clamp_min", &c->map.clamp_min);
    Get(n, "map", "clamp_max", &c->map.clamp_max);
    Get(n, "map", "occupancy_threshold", &c->map.occupancy_threshold);
  }
  if (const YAML::Node n = root["window"]) {
    CheckKeys(n, "window", {"cells"});
    const auto cells = GetVector(n, "window", "cells", 3);
    if (!cells.empty() && (cells[0] != voxtrav::map::kWindowNx || cells[1] != voxtrav::map::kWindowNy ||
                           cells[2] != voxtrav::map::kWindowNz)) {
      throw ConfigError{fmt::format("window.cells{}: this build's window is fixed at {}x{}x{}",
                                    Where(n["cells"]), voxtrav::map::kWindowNx,
                                    voxtrav::map::kWindowNy, voxtrav::map::kWindowNz)};
    }
  }
  if (const YAML::Node n = root["model"]) {
    CheckKeys(n, "model", {"path", "max_input_voxels", "keep_encoder_sets"});
    Get(n, "model", "path", &c->model_path);
    Get(n, "model", "max_input_voxels", &c->max_input_voxels);
    Get(n, "model", "keep_encoder_sets", &c->keep_encoder_sets);
  }
  if (const YAML::Node n = root["outputs"]) {
    CheckKeys(n, "outputs", {"risk_topic", "diagnostics_topic", "diagnostics_period_s"});
    Get(n, "outputs", "risk_topic", &c->risk_topic);
    Get(n, "outputs", "diagnostics_topic", &c->diagnostics_topic);
    Get(n, "outputs", "diagnostics_period_s", &c->diagnostics_period_s);
  }
  if (const YAML::Node n = root["rings"]) {
    CheckKeys(n, "rings", {"cloud", "pose", "scan", "window"});
    Get(n, "rings", "cloud", &c->cloud_ring);
    Get(n, "rings", "pose", &c->pose_ring);
    Get(n, "rings", "scan", &c->scan_ring);
    Get(n, "rings", "window", &c->window_ring);
  }
  if (const YAML::Node n = root["dds"]) {
    CheckKeys(n, "dds", {"domain", "transport", "profile_file"});
    Get(n, "dds", "domain", &c->dds_domain);
    Get(n, "dds", "transport", &c->dds_transport);
    Get(n, "dds", "profile_file", &c->dds_profile_file);
  }
}

Status LoadConfig(const std::string& path, vp::PipelineConfig* out) {
  *out = vp::PipelineConfig::Defaults();
  std::ifstream probe(path);
  if (!probe) return Status::Error(StatusCode::kNotFound, "config '{}': cannot open the file", path);
  try {
    Parse(YAML::LoadFile(path), out);
  } catch (const ConfigError& e) {
    return Status::Error(StatusCode::kInvalidArgument, "config '{}': {}", path, e.message);
  } catch (const YAML::Exception& e) {
    return Status::Error(StatusCode::kInvalidArgument, "config '{}': YAML error at line {}: {}",
                         path, e.mark.line + 1, e.msg);
  }
  return out->Validate().WithContext("config '" + path + "'");
}

std::string DefaultConfigPath() {
  const std::string installed = std::string(VOXTRAV_INSTALL_CONFIG_DIR) + "/voxtrav.yaml";
  if (std::ifstream(installed)) return installed;
  return std::string(VOXTRAV_BUILD_CONFIG_DIR) + "/voxtrav.yaml";
}

void PrintConfig(const vp::PipelineConfig& c) {
  fmt::print("frames: odom={} base={}\n", c.odom_frame, c.base_frame);
  fmt::print("pose: source={} topic={} buffer_samples={} wait_ms={}\n",
             c.pose_source == vp::PoseSource::kTf ? "tf" : "odom", c.pose_topic,
             c.pose_buffer_samples, c.pose_wait_ms);
  for (const auto& s : c.sensors) {
    fmt::print("sensor {}: topic={} frame_id={} max_points={} T_base_sensor translation=[{}, {}, {}] "
               "rotation_xyzw=[{:.6f}, {:.6f}, {:.6f}, {:.6f}]\n",
               s.name, s.topic, s.frame_id, s.max_points, s.translation.x(), s.translation.y(),
               s.translation.z(), s.rotation.x(), s.rotation.y(), s.rotation.z(), s.rotation.w());
  }
  fmt::print("map: resolution_m={} budget_mb={:.1f} max_range_m={} threads={}\n",
             c.map.resolution_m, static_cast<double>(c.map.memory_budget_bytes) / 1048576.0,
             c.map.max_range_m, c.map.num_threads);
  fmt::print("window: {}x{}x{} cells\n", voxtrav::map::kWindowNx, voxtrav::map::kWindowNy,
             voxtrav::map::kWindowNz);
  fmt::print("model: path={} max_input_voxels={} keep_encoder_sets={}\n",
             c.model_path.empty() ? "(none)" : c.model_path, c.max_input_voxels, c.keep_encoder_sets);
  fmt::print("outputs: risk={} diagnostics={} every {} s\n", c.risk_topic, c.diagnostics_topic,
             c.diagnostics_period_s);
  fmt::print("dds: domain={} transport={}\n", c.dds_domain, c.dds_transport);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"voxtrav: LiDAR scans and odometry in over DDS, per-voxel traversability risk out"};
  std::string config_path;
  std::string model_path;
  bool check_only = false;
  bool keep_encoder_sets = false;
  int domain = -2;
  std::string transport;
  double duration_s = 0.0;
  app.add_option("--config", config_path, "YAML configuration (default: the shipped voxtrav.yaml)");
  app.add_option("--model", model_path, "model file; overrides model.path");
  app.add_flag("--check-config", check_only,
               "validate the configuration and the model, print the effective settings, exit");
  app.add_option("--domain", domain, "DDS domain; overrides dds.domain");
  app.add_option("--transport", transport, "profile | shm | udp; overrides dds.transport");
  app.add_option("--duration", duration_s, "exit after this many seconds (0: until Ctrl-C)");
  app.add_flag("--keep-encoder-sets", keep_encoder_sets,
               "random-weight models only (tests, benchmarks): decoder levels keep the encoder "
               "sets instead of pruning; overrides model.keep_encoder_sets");
  CLI11_PARSE(app, argc, argv);

  if (config_path.empty()) config_path = DefaultConfigPath();
  vp::PipelineConfig config;
  if (const Status s = LoadConfig(config_path, &config); !s.ok()) {
    fmt::print(stderr, "voxtrav: {}\n", s.message());
    return 1;
  }
  if (!model_path.empty()) config.model_path = model_path;
  if (keep_encoder_sets) config.keep_encoder_sets = true;
  if (domain != -2) config.dds_domain = domain;
  if (!transport.empty()) config.dds_transport = transport;
  if (const Status s = config.Validate(); !s.ok()) {
    fmt::print(stderr, "voxtrav: {}\n", s.message());
    return 1;
  }

  std::unique_ptr<vp::Pipeline> pipeline;
  if (const Status s = vp::Pipeline::Create(config, &pipeline); !s.ok()) {
    fmt::print(stderr, "voxtrav: refusing to start: {}\n", s.message());
    return 1;
  }
  const vp::ModelIdentity& model = pipeline->model();
  if (check_only) {
    PrintConfig(config);
    fmt::print("model ok: {} ({}, {} x{}, {} bytes); map {:.1f} MiB, network {:.1f} MiB planned\n",
               model.path, model.mode, model.output_meaning, model.output_channels,
               model.file_size, static_cast<double>(pipeline->map_memory_bytes()) / 1048576.0,
               static_cast<double>(pipeline->network_planned_bytes()) / 1048576.0);
    fmt::print("config ok: {}\n", config_path);
    return 0;
  }

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  if (const Status s = pipeline->Start(); !s.ok()) {
    fmt::print(stderr, "voxtrav: {}\n", s.message());
    return 1;
  }
  spdlog::info("voxtrav: running ({} sensors, model {} ({}, {} x{}), risk on {}, diagnostics on {})",
               config.sensors.size(), model.path, model.mode, model.output_meaning,
               model.output_channels, config.risk_topic, config.diagnostics_topic);
  const auto start = std::chrono::steady_clock::now();
  while (!g_stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (duration_s > 0.0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= duration_s) {
      break;
    }
  }
  pipeline->Stop();
  const auto& c = pipeline->counters();
  spdlog::info("voxtrav: stopped after {} risk maps", c.risk_maps.load());
  return 0;
}
