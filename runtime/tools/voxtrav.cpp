// voxtrav: the on-robot daemon. LiDAR clouds and odometry in over DDS, per-voxel risk out.
//   voxtrav [--config FILE] [--model FILE] [--check-config] [--domain N] [--transport T]
//           [--duration S] [--keep-encoder-sets] [--lock-memory] [--log-level L]
// Reads the YAML configuration (parsed by pipeline/config_yaml.hpp; default: the installed
// share/voxtrav/voxtrav.yaml, else the source tree's runtime/config/voxtrav.yaml), loads and plans
// everything (model, map, network, rings), then runs the pipeline
// (runtime/include/voxtrav/runtime/pipeline/pipeline.hpp) until SIGINT/SIGTERM or --duration.
// --check-config validates the file and the model and exits: 0 if the daemon would start, 1 with
// the reason otherwise. A bad configuration or model file always stops the daemon before it
// touches DDS, with a message naming the file and the field. --lock-memory locks every page of the
// process in RAM once the pipeline runs (mlockall(MCL_CURRENT | MCL_FUTURE)): no page fault can
// stall a stage; failing to lock is an error (exit 1) naming the reason and RLIMIT_MEMLOCK.
//
// Log level: --log-level if given, else SPDLOG_LEVEL (spdlog::cfg::load_env_levels: "debug", or
// per-logger "voxtrav=debug,..." forms), else the configuration's log.level.
// SIGHUP re-reads the configuration file (the command-line overrides still apply): the keys that
// are safe at run time (pipeline/config_reload.hpp: fusion, islands, diagnostics period, log
// level) are applied, every other changed key is named in a WARN line and left unchanged; a file
// that does not load or validate changes nothing (ERROR line with the reason). The reload reads
// and parses on the main thread (allocates there); the stage threads pick the settings up at
// their next loop without allocating.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/cfg/env.h>
#include <spdlog/spdlog.h>

#include <sys/mman.h>
#include <sys/resource.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/config_reload.hpp"
#include "voxtrav/runtime/pipeline/config_yaml.hpp"
#include "voxtrav/runtime/pipeline/pipeline.hpp"
#include "voxtrav/runtime/input/scan_assembly.hpp"
#include "voxtrav/runtime/pipeline/stages.hpp"

namespace {

using voxtrav::Status;
namespace vp = voxtrav::pipeline;

std::atomic<bool> g_stop{false};
std::atomic<bool> g_reload{false};
void OnSignal(int) { g_stop.store(true); }
void OnHangup(int) { g_reload.store(true); }

// Where the log level comes from (the first that is set).
enum class LevelSource { kCommandLine, kEnvironment, kConfig };

void SetLevel(const std::string& name) {
  int level = 0;
  if (vp::ParseLogLevel(name, &level).ok()) {
    spdlog::set_level(static_cast<spdlog::level::level_enum>(level));
  }
}

// The command-line overrides of the configuration file (main() and every reload apply them).
struct Overrides {
  std::string model_path;
  bool keep_encoder_sets = false;
  int domain = -2;
  std::string transport;

  void ApplyTo(vp::PipelineConfig* c) const {
    if (!model_path.empty()) c->model_path = model_path;
    if (keep_encoder_sets) c->keep_encoder_sets = true;
    if (domain != -2) c->dds_domain = domain;
    if (!transport.empty()) c->dds_transport = transport;
  }
};

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& i : items) out += (out.empty() ? "" : ", ") + i;
  return out.empty() ? "nothing" : out;
}

// SIGHUP: re-reads `path` and hands what is safe at run time to the pipeline (see the file comment).
void Reload(const std::string& path, const Overrides& overrides, LevelSource level_source,
            vp::Pipeline* pipeline, vp::PipelineConfig* running) {
  vp::PipelineConfig next;
  Status s = vp::LoadConfigFile(path, &next);
  if (s.ok()) {
    overrides.ApplyTo(&next);
    s = next.Validate();
  }
  if (!s.ok()) {
    spdlog::error("voxtrav: reload refused, the running configuration is unchanged: {}",
                  s.message());
    return;
  }
  vp::ReloadPlan plan = vp::PlanReload(*running, next, pipeline->fusion_planned());
  for (const std::string& key : plan.restart) {
    spdlog::warn("voxtrav: reload: {} needs a restart; left unchanged", key);
  }
  if (const Status a = pipeline->ApplySettings(plan.settings); !a.ok()) {
    spdlog::error("voxtrav: reload: {}; nothing applied", a.message());
    return;
  }
  if (plan.log_level_changed && level_source != LevelSource::kConfig) {
    plan.applied.back() += level_source == LevelSource::kCommandLine
                               ? " [not in effect: --log-level given]"
                               : " [not in effect: SPDLOG_LEVEL set]";
  }
  vp::CommitReload(plan, next, running);
  // Logged before a new level takes effect, so the line is there whatever the new level is.
  spdlog::info("voxtrav: reloaded {}: applied {}; needs a restart: {}", path, Join(plan.applied),
               Join(plan.restart));
  if (plan.log_level_changed && level_source == LevelSource::kConfig) SetLevel(next.log_level);
}

std::string DefaultConfigPath() {
  const std::string installed = std::string(VOXTRAV_INSTALL_CONFIG_DIR) + "/voxtrav.yaml";
  if (std::ifstream(installed)) return installed;
  return std::string(VOXTRAV_BUILD_CONFIG_DIR) + "/voxtrav.yaml";
}

// `as` is planned from `c`: it holds the resolved extrinsics (config or URDF) and the self filter.
void PrintConfig(const vp::PipelineConfig& c, const voxtrav::input::SweepAssembler& as) {
  std::string aliases;
  for (const std::string& a : c.EffectiveBaseAliases()) aliases += (aliases.empty() ? "" : ",") + a;
  fmt::print("frames: odom={} base={} base_aliases=[{}]\n", c.odom_frame, c.base_frame, aliases);
  if (c.pose_source == vp::PoseSource::kTf) {
    fmt::print("pose: source=tf ({} -> {} composed from {} and {}) buffer_samples={} wait_ms={}\n",
               c.odom_frame, c.base_frame, c.tf.topic, c.tf.static_topic, c.pose_buffer_samples,
               c.pose_wait_ms);
  } else {
    fmt::print("pose: source=odom topic={} buffer_samples={} wait_ms={}\n", c.pose_topic,
               c.pose_buffer_samples, c.pose_wait_ms);
  }
  if (c.tf.enabled) {
    fmt::print("tf: topic={} static_topic={} max_frames={} max_dynamic_links={} buffer_samples={}\n",
               c.tf.topic, c.tf.static_topic, c.tf.max_frames, c.tf.max_dynamic_links,
               c.tf.buffer_samples);
  } else {
    fmt::print("tf: off (clouds must be in their sensor's frame or {})\n", c.odom_frame);
  }
  fmt::print("robot: urdf={} self_filter={} padding_m={}\n",
             c.robot.urdf_path.empty() ? "(none)" : c.robot.urdf_path,
             c.robot.self_filter ? "on" : "off", c.robot.self_filter_padding_m);
  for (std::size_t i = 0; i < c.sensors.size(); ++i) {
    const vp::SensorConfig& s = c.sensors[i];
    const voxtrav::input::SensorExtrinsic& e = as.extrinsic(i);
    if (e.source == voxtrav::input::ExtrinsicSource::kTfStatic) {
      fmt::print("sensor {}: topic={} frame_id={} max_points={} T_base_sensor from tf_static (the "
                 "static chain {} -> {} on {}, composed at run time)\n",
                 s.name, s.topic, s.frame_id, s.max_points, c.base_frame, s.frame_id,
                 c.tf.static_topic);
      continue;
    }
    const Eigen::Vector3d t = e.T_base_sensor.translation();
    const Eigen::Quaterniond q(e.T_base_sensor.linear());
    fmt::print("sensor {}: topic={} frame_id={} max_points={} T_base_sensor translation=[{:.6f}, "
               "{:.6f}, {:.6f}] rotation_xyzw=[{:.6f}, {:.6f}, {:.6f}, {:.6f}] from {}\n",
               s.name, s.topic, s.frame_id, s.max_points, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(),
               q.w(),
               e.source == voxtrav::input::ExtrinsicSource::kUrdf ? fmt::format("urdf link '{}'", s.frame_id)
                                                      : std::string("yaml"));
    if (e.DiffersFromUrdf()) {
      fmt::print("  note: sensor {}: the yaml extrinsic differs from urdf link '{}' by {:.1f} mm "
                 "/ {:.2f} deg; the yaml's is used\n",
                 s.name, s.frame_id, e.urdf_difference_m * 1e3, e.urdf_difference_deg);
    }
  }
  if (as.self_filter_active()) {
    fmt::print("self filter: on, bodies={} (collision boxes, cylinders, spheres of the links "
               "fixed to {}), meshes_skipped={}; legs on moving joints are not filtered\n",
               as.self_filter().size(), c.base_frame, as.self_filter_meshes_skipped());
  } else {
    fmt::print("self filter: off ({})\n",
               c.robot.urdf_path.empty() ? "no robot.urdf"
               : !c.robot.self_filter    ? "robot.self_filter false"
                                         : "no box, cylinder or sphere collision bodies");
  }
  if (!as.robot_warning().empty()) fmt::print("  warning: {}\n", as.robot_warning());
  fmt::print("map: resolution_m={} budget_mb={:.1f} max_range_m={} threads={}\n",
             c.map.resolution_m, static_cast<double>(c.map.memory_budget_bytes) / 1048576.0,
             c.map.max_range_m, c.map.num_threads);
  fmt::print("window: {}x{}x{} cells\n", voxtrav::map::kWindowNx, voxtrav::map::kWindowNy,
             voxtrav::map::kWindowNz);
  fmt::print("model: path={} max_input_voxels={} keep_encoder_sets={}\n",
             c.model_path.empty() ? "(none)" : c.model_path, c.max_input_voxels, c.keep_encoder_sets);
  fmt::print("outputs: risk={} diagnostics={} every {} s\n", c.risk_topic, c.diagnostics_topic,
             c.diagnostics_period_s);
  if (c.services.enabled) {
    fmt::print("services: reset={} save_map={} save_directory={}\n", c.services.reset,
               c.services.save_map, c.services.save_directory);
  } else {
    fmt::print("services: off\n");
  }
  fmt::print("log: level={}\n", c.log_level);
  fmt::print("dds: domain={} transport={}\n", c.dds_domain, c.dds_transport);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"voxtrav: LiDAR scans and odometry in over DDS, per-voxel traversability risk out"};
  std::string config_path;
  Overrides ov;
  bool check_only = false;
  double duration_s = 0.0;
  bool lock_memory = false;
  std::string log_level;
  app.add_option("--config", config_path, "YAML configuration (default: the shipped voxtrav.yaml)");
  app.add_option("--model", ov.model_path, "model file; overrides model.path");
  app.add_flag("--check-config", check_only,
               "validate the configuration and the model, print the effective settings, exit");
  app.add_option("--domain", ov.domain, "DDS domain; overrides dds.domain");
  app.add_option("--transport", ov.transport, "profile | shm | udp; overrides dds.transport");
  app.add_option("--duration", duration_s, "exit after this many seconds (0: until Ctrl-C)");
  app.add_flag("--keep-encoder-sets", ov.keep_encoder_sets,
               "random-weight models only (tests, benchmarks): decoder levels keep the encoder "
               "sets instead of pruning; overrides model.keep_encoder_sets");
  app.add_flag("--lock-memory", lock_memory,
               "lock all pages in RAM (mlockall) once running; needs CAP_IPC_LOCK or a large "
               "enough RLIMIT_MEMLOCK (the systemd unit sets LimitMEMLOCK=infinity)");
  app.add_option("--log-level", log_level,
                 "trace | debug | info | warn | error | critical | off; overrides SPDLOG_LEVEL "
                 "and log.level")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  CLI11_PARSE(app, argc, argv);
  // From here on a SIGHUP (whose default action ends the process) only asks for a reload, which
  // the main loop carries out once the pipeline runs.
  std::signal(SIGHUP, OnHangup);

  if (config_path.empty()) config_path = DefaultConfigPath();
  vp::PipelineConfig config;
  if (const Status s = vp::LoadConfigFile(config_path, &config); !s.ok()) {
    fmt::print(stderr, "voxtrav: {}\n", s.message());
    return 1;
  }
  ov.ApplyTo(&config);
  if (const Status s = config.Validate(); !s.ok()) {
    fmt::print(stderr, "voxtrav: {}\n", s.message());
    return 1;
  }
  const char* env_level = std::getenv("SPDLOG_LEVEL");
  const LevelSource level_source = !log_level.empty()                       ? LevelSource::kCommandLine
                                   : env_level != nullptr && *env_level != '\0' ? LevelSource::kEnvironment
                                                                              : LevelSource::kConfig;
  switch (level_source) {
    case LevelSource::kCommandLine: SetLevel(log_level); break;
    case LevelSource::kEnvironment: spdlog::cfg::load_env_levels(); break;
    case LevelSource::kConfig: SetLevel(config.log_level); break;
  }

  std::unique_ptr<vp::Pipeline> pipeline;
  if (const Status s = vp::Pipeline::Create(config, &pipeline); !s.ok()) {
    fmt::print(stderr, "voxtrav: refusing to start: {}\n", s.message());
    return 1;
  }
  const vp::ModelIdentity& model = pipeline->model();
  if (check_only) {
    PrintConfig(config, pipeline->assembler());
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
  if (lock_memory) {
    // After Start: the pipeline's buffers, the DDS entities and every thread's stack exist, so
    // MCL_CURRENT pins them; MCL_FUTURE pins whatever Fast DDS maps later.
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
      const int err = errno;
      rlimit lim{};
      getrlimit(RLIMIT_MEMLOCK, &lim);
      fmt::print(stderr, "voxtrav: --lock-memory: mlockall failed: {} (RLIMIT_MEMLOCK {} bytes)\n",
                 std::strerror(err),
                 lim.rlim_cur == RLIM_INFINITY ? std::string("unlimited") : std::to_string(lim.rlim_cur));
      pipeline->Stop();
      return 1;
    }
    spdlog::info("voxtrav: memory locked (mlockall)");
  }
  spdlog::info("voxtrav: running ({} sensors, model {} ({}, {} x{}), risk on {}, diagnostics on {})",
               config.sensors.size(), model.path, model.mode, model.output_meaning,
               model.output_channels, config.risk_topic, config.diagnostics_topic);
  const auto start = std::chrono::steady_clock::now();
  while (!g_stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (g_reload.exchange(false)) Reload(config_path, ov, level_source, pipeline.get(), &config);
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
