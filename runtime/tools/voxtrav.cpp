// voxtrav: the on-robot daemon. LiDAR clouds and odometry in over DDS, per-voxel risk out.
//   voxtrav [--config FILE] [--model FILE] [--check-config] [--domain N] [--transport T]
//           [--duration S] [--keep-encoder-sets] [--lock-memory]
// Reads the YAML configuration (parsed by pipeline/config_yaml.hpp; default: the installed
// share/voxtrav/voxtrav.yaml, else the source tree's runtime/config/voxtrav.yaml), loads and plans
// everything (model, map, network, rings), then runs the pipeline
// (runtime/include/voxtrav/runtime/pipeline/pipeline.hpp) until SIGINT/SIGTERM or --duration.
// --check-config validates the file and the model and exits: 0 if the daemon would start, 1 with
// the reason otherwise. A bad configuration or model file always stops the daemon before it
// touches DDS, with a message naming the file and the field. --lock-memory locks every page of the
// process in RAM once the pipeline runs (mlockall(MCL_CURRENT | MCL_FUTURE)): no page fault can
// stall a stage; failing to lock is an error (exit 1) naming the reason and RLIMIT_MEMLOCK.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <sys/mman.h>
#include <sys/resource.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>

#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/config_yaml.hpp"
#include "voxtrav/runtime/pipeline/pipeline.hpp"
#include "voxtrav/runtime/pipeline/scan_assembly.hpp"
#include "voxtrav/runtime/pipeline/stages.hpp"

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

// `as` is planned from `c`: it holds the resolved extrinsics (config or URDF) and the self filter.
void PrintConfig(const vp::PipelineConfig& c, const vp::SweepAssembler& as) {
  fmt::print("frames: odom={} base={}\n", c.odom_frame, c.base_frame);
  fmt::print("pose: source={} topic={} buffer_samples={} wait_ms={}\n",
             c.pose_source == vp::PoseSource::kTf ? "tf" : "odom", c.pose_topic,
             c.pose_buffer_samples, c.pose_wait_ms);
  fmt::print("robot: urdf={} self_filter={} padding_m={}\n",
             c.robot.urdf_path.empty() ? "(none)" : c.robot.urdf_path,
             c.robot.self_filter ? "on" : "off", c.robot.self_filter_padding_m);
  for (std::size_t i = 0; i < c.sensors.size(); ++i) {
    const vp::SensorConfig& s = c.sensors[i];
    const vp::SensorExtrinsic& e = as.extrinsic(i);
    const Eigen::Vector3d t = e.T_base_sensor.translation();
    const Eigen::Quaterniond q(e.T_base_sensor.linear());
    fmt::print("sensor {}: topic={} frame_id={} max_points={} T_base_sensor translation=[{:.6f}, "
               "{:.6f}, {:.6f}] rotation_xyzw=[{:.6f}, {:.6f}, {:.6f}, {:.6f}] from {}\n",
               s.name, s.topic, s.frame_id, s.max_points, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(),
               q.w(),
               e.source == vp::ExtrinsicSource::kUrdf ? fmt::format("urdf link '{}'", s.frame_id)
                                                      : std::string("config"));
    if (e.DiffersFromUrdf()) {
      fmt::print("  note: sensor {}: the config extrinsic differs from urdf link '{}' by {:.1f} mm "
                 "/ {:.2f} deg; the config's is used\n",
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
  bool lock_memory = false;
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
  app.add_flag("--lock-memory", lock_memory,
               "lock all pages in RAM (mlockall) once running; needs CAP_IPC_LOCK or a large "
               "enough RLIMIT_MEMLOCK (the systemd unit sets LimitMEMLOCK=infinity)");
  CLI11_PARSE(app, argc, argv);

  if (config_path.empty()) config_path = DefaultConfigPath();
  vp::PipelineConfig config;
  if (const Status s = vp::LoadConfigFile(config_path, &config); !s.ok()) {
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
