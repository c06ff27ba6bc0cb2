#include "voxtrav/runtime/pipeline/config_yaml.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <exception>
#include <fstream>
#include <set>
#include <type_traits>
#include <vector>

#include "voxtrav/runtime/map/window.hpp"

namespace voxtrav::pipeline {

namespace {

// A configuration error: thrown by the helpers below, caught in ParseConfig (never escapes it).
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
    if (!kv.first.IsScalar()) {
      throw ConfigError{fmt::format("{}{}: keys must be plain names", path, Where(kv.first))};
    }
    const std::string& key = kv.first.Scalar();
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
    // yaml-cpp 0.6 (Debian 11's, in the JetPack package) reads "-1" as an unsigned integer by
    // wrapping it around; later versions refuse it. Refused here whatever the version.
    if (std::is_unsigned<T>::value && !std::is_same<T, bool>::value && v.IsScalar() &&
        !v.Scalar().empty() && v.Scalar()[0] == '-') {
      throw YAML::BadConversion(v.Mark());
    }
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
      throw ConfigError{fmt::format("{}.{}{}: '{}' is not a number", path, key, Where(e),
                                    e.IsScalar() ? e.Scalar() : std::string("(not a scalar)"))};
    }
  }
  return out;
}

std::vector<std::string> GetStrings(const YAML::Node& node, const std::string& path,
                                    const char* key) {
  const YAML::Node v = node[key];
  std::vector<std::string> out;
  if (!v.IsSequence()) {
    throw ConfigError{fmt::format("{}.{}{}: expected a list of names", path, key, Where(v))};
  }
  for (const auto& e : v) {
    if (!e.IsScalar()) {
      throw ConfigError{fmt::format("{}.{}{}: expected a name", path, key, Where(e))};
    }
    out.push_back(e.Scalar());
  }
  return out;
}

input::TimeFieldMode ParseTimeField(const std::string& s, const YAML::Node& where) {
  using input::TimeFieldMode;
  if (s == "auto") return TimeFieldMode::kAuto;
  if (s == "none") return TimeFieldMode::kNone;
  if (s == "timestamp") return TimeFieldMode::kTimestamp;
  if (s == "t") return TimeFieldMode::kT;
  if (s == "time") return TimeFieldMode::kTime;
  if (s == "offset_time") return TimeFieldMode::kOffsetTime;
  throw ConfigError{"assembly.time_field" + Where(where) + ": '" + s +
                    "' is not auto, none, timestamp, t, time or offset_time"};
}

void ParseSensors(const YAML::Node& n, PipelineConfig* c) {
  if (!n.IsSequence() || n.size() == 0) {
    throw ConfigError{"sensors" + Where(n) + ": expected a non-empty list of sensors"};
  }
  if (n.size() > kMaxSensors) {
    throw ConfigError{fmt::format("sensors{}: at most {} sensors, got {}", Where(n), kMaxSensors,
                                  n.size())};
  }
  c->sensors.clear();
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string path = fmt::format("sensors[{}]", i);
    const YAML::Node s = n[i];
    CheckKeys(s, path, {"name", "topic", "frame_id", "translation", "rotation_xyzw", "max_points"});
    SensorConfig sc;
    for (const char* required : {"name", "topic", "frame_id"}) {
      if (!s[required]) throw ConfigError{fmt::format("{}{}: missing {}", path, Where(s), required)};
    }
    // The extrinsic: both keys, or neither (then from the URDF, checked in Validate).
    if (static_cast<bool>(s["translation"]) != static_cast<bool>(s["rotation_xyzw"])) {
      throw ConfigError{fmt::format("{}{}: give translation and rotation_xyzw together, or neither "
                                    "(extrinsic from robot.urdf)",
                                    path, Where(s))};
    }
    Get(s, path, "name", &sc.name);
    Get(s, path, "topic", &sc.topic);
    Get(s, path, "frame_id", &sc.frame_id);
    Get(s, path, "max_points", &sc.max_points);
    sc.extrinsic_from_config = static_cast<bool>(s["translation"]);
    if (sc.extrinsic_from_config) {
      const auto t = GetVector(s, path, "translation", 3);
      sc.translation = Eigen::Vector3d(t[0], t[1], t[2]);
      const auto q = GetVector(s, path, "rotation_xyzw", 4);
      sc.rotation = Eigen::Quaterniond(q[3], q[0], q[1], q[2]);
    }
    c->sensors.push_back(sc);
  }
}

void ParseMap(const YAML::Node& n, map::MapConfig* m) {
  CheckKeys(n, "map", {"resolution_m", "memory_budget_mb", "max_range_m", "threads",
                       "max_origin_spread_m", "prob_hit", "prob_miss", "clamp_min", "clamp_max",
                       "occupancy_threshold"});
  Get(n, "map", "resolution_m", &m->resolution_m);
  if (n["memory_budget_mb"]) {
    double mb = 0.0;
    Get(n, "map", "memory_budget_mb", &mb);
    if (!(mb > 0.0 && mb < 1e6)) {
      throw ConfigError{fmt::format("map.memory_budget_mb{}: must be in (0, 1e6), got {}",
                                    Where(n["memory_budget_mb"]), mb)};
    }
    m->memory_budget_bytes = static_cast<std::size_t>(mb * 1048576.0);
  }
  Get(n, "map", "max_range_m", &m->max_range_m);
  Get(n, "map", "threads", &m->num_threads);
  Get(n, "map", "max_origin_spread_m", &m->max_origin_spread_m);
  Get(n, "map", "prob_hit", &m->prob_hit);
  Get(n, "map", "prob_miss", &m->prob_miss);
  Get(n, "map", "clamp_min", &m->clamp_min);
  Get(n, "map", "clamp_max", &m->clamp_max);
  Get(n, "map", "occupancy_threshold", &m->occupancy_threshold);
}

void Parse(const YAML::Node& root, PipelineConfig* c) {
  if (root.IsNull()) return;
  CheckKeys(root, "(top level)",
            {"frames", "pose", "tf", "robot", "sensors", "assembly", "map", "window", "model", "inference",
             "postprocess", "outputs", "services", "log", "rings", "dds"});
  if (const YAML::Node n = root["frames"]) {
    CheckKeys(n, "frames", {"odom", "base", "base_aliases"});
    Get(n, "frames", "odom", &c->odom_frame);
    Get(n, "frames", "base", &c->base_frame);
    if (n["base_aliases"]) c->base_aliases = GetStrings(n, "frames", "base_aliases");
  }
  if (const YAML::Node n = root["tf"]) {
    CheckKeys(n, "tf",
              {"enabled", "topic", "static_topic", "max_frames", "max_dynamic_links",
               "buffer_samples", "link_horizon_s"});
    Get(n, "tf", "enabled", &c->tf.enabled);
    Get(n, "tf", "topic", &c->tf.topic);
    Get(n, "tf", "static_topic", &c->tf.static_topic);
    Get(n, "tf", "max_frames", &c->tf.max_frames);
    Get(n, "tf", "max_dynamic_links", &c->tf.max_dynamic_links);
    Get(n, "tf", "buffer_samples", &c->tf.buffer_samples);
    Get(n, "tf", "link_horizon_s", &c->tf.link_horizon_s);
  }
  if (const YAML::Node n = root["pose"]) {
    CheckKeys(n, "pose",
              {"source", "topic", "buffer_samples", "wait_ms", "max_gap_ms", "clock_jump_s"});
    std::string source = c->pose_source == PoseSource::kTf ? "tf" : "odom";
    Get(n, "pose", "source", &source);
    if (source != "odom" && source != "tf") {
      throw ConfigError{"pose.source" + Where(n["source"]) + ": '" + source + "' is not odom or tf"};
    }
    c->pose_source = source == "tf" ? PoseSource::kTf : PoseSource::kOdometry;
    Get(n, "pose", "topic", &c->pose_topic);
    Get(n, "pose", "buffer_samples", &c->pose_buffer_samples);
    Get(n, "pose", "wait_ms", &c->pose_wait_ms);
    Get(n, "pose", "max_gap_ms", &c->pose_max_gap_ms);
    Get(n, "pose", "clock_jump_s", &c->pose_clock_jump_s);
  }
  if (const YAML::Node n = root["robot"]) {
    CheckKeys(n, "robot", {"urdf", "self_filter", "self_filter_padding_m", "joint_states_topic",
                           "joint_buffer_samples", "joint_max_gap_ms", "joint_bucket_ms"});
    Get(n, "robot", "urdf", &c->robot.urdf_path);
    Get(n, "robot", "self_filter", &c->robot.self_filter);
    Get(n, "robot", "self_filter_padding_m", &c->robot.self_filter_padding_m);
    Get(n, "robot", "joint_states_topic", &c->robot.joint_states_topic);
    Get(n, "robot", "joint_buffer_samples", &c->robot.joint_buffer_samples);
    Get(n, "robot", "joint_max_gap_ms", &c->robot.joint_max_gap_ms);
    Get(n, "robot", "joint_bucket_ms", &c->robot.joint_bucket_ms);
  }
  if (const YAML::Node n = root["sensors"]) ParseSensors(n, c);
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
  if (const YAML::Node n = root["map"]) ParseMap(n, &c->map);
  if (const YAML::Node n = root["window"]) {
    CheckKeys(n, "window", {"cells"});
    const auto cells = GetVector(n, "window", "cells", 3);
    if (!cells.empty() && (cells[0] != map::kWindowNx || cells[1] != map::kWindowNy ||
                           cells[2] != map::kWindowNz)) {
      throw ConfigError{fmt::format("window.cells{}: this build's window is fixed at {}x{}x{}",
                                    Where(n["cells"]), map::kWindowNx, map::kWindowNy,
                                    map::kWindowNz)};
    }
  }
  if (const YAML::Node n = root["model"]) {
    CheckKeys(n, "model", {"path", "max_input_voxels", "keep_encoder_sets"});
    Get(n, "model", "path", &c->model_path);
    Get(n, "model", "max_input_voxels", &c->max_input_voxels);
    Get(n, "model", "keep_encoder_sets", &c->keep_encoder_sets);
  }
  if (const YAML::Node n = root["inference"]) {
    CheckKeys(n, "inference", {"threads"});
    Get(n, "inference", "threads", &c->inference_threads);
  }
  if (const YAML::Node n = root["postprocess"]) {
    CheckKeys(n, "postprocess", {"islands", "fusion"});
    if (const YAML::Node i = n["islands"]) {
      const std::string p = "postprocess.islands";
      CheckKeys(i, p, {"enabled", "traversable_risk", "seed_radius_m", "seed_below_m"});
      Get(i, p, "enabled", &c->islands.enabled);
      Get(i, p, "traversable_risk", &c->islands.traversable_risk);
      Get(i, p, "seed_radius_m", &c->islands.seed_radius_m);
      Get(i, p, "seed_below_m", &c->islands.seed_below_m);
    }
    if (const YAML::Node f = n["fusion"]) {
      const std::string p = "postprocess.fusion";
      CheckKeys(f, p, {"enabled", "time_constant_s", "max_weight", "max_age_s", "capacity"});
      Get(f, p, "enabled", &c->fusion.enabled);
      Get(f, p, "time_constant_s", &c->fusion.time_constant_s);
      Get(f, p, "max_weight", &c->fusion.max_weight);
      Get(f, p, "max_age_s", &c->fusion.max_age_s);
      Get(f, p, "capacity", &c->fusion.capacity);
    }
  }
  if (const YAML::Node n = root["outputs"]) {
    CheckKeys(n, "outputs",
              {"risk_topic", "native_risk_topic", "diagnostics_topic", "diagnostics_period_s"});
    Get(n, "outputs", "risk_topic", &c->risk_topic);
    Get(n, "outputs", "native_risk_topic", &c->native_risk_topic);
    Get(n, "outputs", "diagnostics_topic", &c->diagnostics_topic);
    Get(n, "outputs", "diagnostics_period_s", &c->diagnostics_period_s);
  }
  if (const YAML::Node n = root["services"]) {
    CheckKeys(n, "services", {"enabled", "reset", "save_map", "save_directory"});
    Get(n, "services", "enabled", &c->services.enabled);
    Get(n, "services", "reset", &c->services.reset);
    Get(n, "services", "save_map", &c->services.save_map);
    Get(n, "services", "save_directory", &c->services.save_directory);
  }
  if (const YAML::Node n = root["log"]) {
    CheckKeys(n, "log", {"level"});
    Get(n, "log", "level", &c->log_level);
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

}  // namespace

Status ParseConfig(std::string_view yaml_text, PipelineConfig* out) noexcept {
  if (yaml_text.size() > kMaxConfigBytes) {
    return Status::Error(StatusCode::kInvalidArgument, "{} bytes, more than the {} accepted",
                         yaml_text.size(), kMaxConfigBytes);
  }
  try {
    *out = PipelineConfig::Defaults();
    Parse(YAML::Load(std::string(yaml_text)), out);
  } catch (const ConfigError& e) {
    return Status::Error(StatusCode::kInvalidArgument, "{}", e.message);
  } catch (const YAML::Exception& e) {
    if (e.mark.is_null()) {
      return Status::Error(StatusCode::kInvalidArgument, "YAML error: {}", e.msg);
    }
    return Status::Error(StatusCode::kInvalidArgument, "YAML error at line {}: {}", e.mark.line + 1,
                         e.msg);
  } catch (const std::exception& e) {
    return Status::Error(StatusCode::kInvalidArgument, "cannot parse: {}", e.what());
  }
  return Status::Ok();
}

Status LoadConfigFile(const std::string& path, PipelineConfig* out) noexcept {
  Status s;
  try {
    std::ifstream in(path, std::ios::binary);
    if (!in) return Status::Error(StatusCode::kNotFound, "config '{}': cannot open the file", path);
    std::string text;
    char chunk[4096];
    while (in.read(chunk, sizeof(chunk)) || in.gcount() > 0) {
      text.append(chunk, static_cast<std::size_t>(in.gcount()));
      if (text.size() > kMaxConfigBytes) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "config '{}': larger than the {} bytes accepted", path, kMaxConfigBytes);
      }
    }
    if (in.bad()) return Status::Error(StatusCode::kIoError, "config '{}': read error", path);
    s = ParseConfig(text, out);
    if (s.ok()) s = out->Validate();
  } catch (const std::exception& e) {
    s = Status::Error(StatusCode::kInternal, "cannot read: {}", e.what());
  }
  if (s.ok()) return s;
  return Status::Error(s.code(), "config '{}': {}", path, s.message());
}

}  // namespace voxtrav::pipeline
