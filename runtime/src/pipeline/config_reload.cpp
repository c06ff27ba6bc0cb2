#include "voxtrav/runtime/pipeline/config_reload.hpp"

#include <fmt/format.h>

#include <string_view>

namespace voxtrav::pipeline {

namespace {

std::string Show(const std::string& v) { return fmt::format("'{}'", v); }
std::string Show(bool v) { return v ? "true" : "false"; }
template <typename T>
std::string Show(const T& v) {
  return fmt::format("{}", v);
}
std::string Show(const Eigen::Vector3d& v) { return fmt::format("[{}, {}, {}]", v.x(), v.y(), v.z()); }
std::string Show(const Eigen::Quaterniond& q) {
  return fmt::format("[{}, {}, {}, {}]", q.x(), q.y(), q.z(), q.w());
}

bool Same(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return a == b; }
bool Same(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.coeffs() == b.coeffs();
}
template <typename T>
bool Same(const T& a, const T& b) {
  return a == b;
}

// Appends "key (a -> b)" to *out when the values differ; returns whether they do.
template <typename T>
bool Diff(std::vector<std::string>* out, std::string_view key, const T& a, const T& b) {
  if (Same(a, b)) return false;
  out->push_back(fmt::format("{} ({} -> {})", key, Show(a), Show(b)));
  return true;
}

const char* TimeFieldName(input::TimeFieldMode m) {
  switch (m) {
    case input::TimeFieldMode::kAuto: return "auto";
    case input::TimeFieldMode::kNone: return "none";
    case input::TimeFieldMode::kTimestamp: return "timestamp";
    case input::TimeFieldMode::kT: return "t";
    case input::TimeFieldMode::kTime: return "time";
    case input::TimeFieldMode::kOffsetTime: return "offset_time";
  }
  return "?";
}

void DiffRestartKeys(const PipelineConfig& a, const PipelineConfig& b,
                     std::vector<std::string>* r) {
  Diff(r, "frames.odom", a.odom_frame, b.odom_frame);
  Diff(r, "frames.base", a.base_frame, b.base_frame);
  if (a.base_aliases != b.base_aliases) {
    auto join = [](const std::vector<std::string>& v) {
      std::string out;
      for (const std::string& x : v) out += (out.empty() ? "" : ", ") + x;
      return "[" + out + "]";
    };
    r->push_back(fmt::format("frames.base_aliases ({} -> {})", join(a.base_aliases),
                             join(b.base_aliases)));
  }
  Diff(r, "tf.enabled", a.tf.enabled, b.tf.enabled);
  Diff(r, "tf.topic", a.tf.topic, b.tf.topic);
  Diff(r, "tf.static_topic", a.tf.static_topic, b.tf.static_topic);
  Diff(r, "tf.max_frames", a.tf.max_frames, b.tf.max_frames);
  Diff(r, "tf.max_dynamic_links", a.tf.max_dynamic_links, b.tf.max_dynamic_links);
  Diff(r, "tf.buffer_samples", a.tf.buffer_samples, b.tf.buffer_samples);
  Diff(r, "tf.link_horizon_s", a.tf.link_horizon_s, b.tf.link_horizon_s);
  Diff(r, "pose.source", std::string(a.pose_source == PoseSource::kTf ? "tf" : "odom"),
       std::string(b.pose_source == PoseSource::kTf ? "tf" : "odom"));
  Diff(r, "pose.topic", a.pose_topic, b.pose_topic);
  Diff(r, "pose.buffer_samples", a.pose_buffer_samples, b.pose_buffer_samples);
  Diff(r, "pose.wait_ms", a.pose_wait_ms, b.pose_wait_ms);
  Diff(r, "pose.max_gap_ms", a.pose_max_gap_ms, b.pose_max_gap_ms);
  Diff(r, "pose.clock_jump_s", a.pose_clock_jump_s, b.pose_clock_jump_s);
  Diff(r, "robot.urdf", a.robot.urdf_path, b.robot.urdf_path);
  Diff(r, "robot.self_filter", a.robot.self_filter, b.robot.self_filter);
  Diff(r, "robot.self_filter_padding_m", a.robot.self_filter_padding_m,
       b.robot.self_filter_padding_m);
  Diff(r, "robot.joint_states_topic", a.robot.joint_states_topic, b.robot.joint_states_topic);
  Diff(r, "robot.joint_buffer_samples", a.robot.joint_buffer_samples, b.robot.joint_buffer_samples);
  Diff(r, "robot.joint_max_gap_ms", a.robot.joint_max_gap_ms, b.robot.joint_max_gap_ms);
  Diff(r, "robot.joint_bucket_ms", a.robot.joint_bucket_ms, b.robot.joint_bucket_ms);
  if (a.sensors.size() != b.sensors.size()) {
    r->push_back(fmt::format("sensors ({} -> {} sensors)", a.sensors.size(), b.sensors.size()));
  } else {
    for (std::size_t i = 0; i < a.sensors.size(); ++i) {
      const SensorConfig& x = a.sensors[i];
      const SensorConfig& y = b.sensors[i];
      const std::string p = fmt::format("sensors[{}].", i);
      Diff(r, p + "name", x.name, y.name);
      Diff(r, p + "topic", x.topic, y.topic);
      Diff(r, p + "frame_id", x.frame_id, y.frame_id);
      Diff(r, p + "max_points", x.max_points, y.max_points);
      if (x.extrinsic_from_config != y.extrinsic_from_config) {
        r->push_back(fmt::format("{}translation/rotation_xyzw ({} -> {})", p,
                                 x.extrinsic_from_config ? "yaml" : "urdf or tf_static",
                                 y.extrinsic_from_config ? "yaml" : "urdf or tf_static"));
      } else if (x.extrinsic_from_config) {
        Diff(r, p + "translation", x.translation, y.translation);
        Diff(r, p + "rotation_xyzw", x.rotation, y.rotation);
      }
    }
  }
  Diff(r, "assembly.time_field", std::string(TimeFieldName(a.time_field)),
       std::string(TimeFieldName(b.time_field)));
  Diff(r, "assembly.merge_tolerance_ms", a.merge_tolerance_ms, b.merge_tolerance_ms);
  Diff(r, "assembly.sensor_timeout_ms", a.sensor_timeout_ms, b.sensor_timeout_ms);
  Diff(r, "assembly.min_range_m", a.min_range_m, b.min_range_m);
  Diff(r, "map.resolution_m", a.map.resolution_m, b.map.resolution_m);
  Diff(r, "map.memory_budget_mb", static_cast<double>(a.map.memory_budget_bytes) / 1048576.0,
       static_cast<double>(b.map.memory_budget_bytes) / 1048576.0);
  Diff(r, "map.max_range_m", a.map.max_range_m, b.map.max_range_m);
  Diff(r, "map.threads", a.map.num_threads, b.map.num_threads);
  Diff(r, "map.max_origin_spread_m", a.map.max_origin_spread_m, b.map.max_origin_spread_m);
  Diff(r, "map.prob_hit", a.map.prob_hit, b.map.prob_hit);
  Diff(r, "map.prob_miss", a.map.prob_miss, b.map.prob_miss);
  Diff(r, "map.clamp_min", a.map.clamp_min, b.map.clamp_min);
  Diff(r, "map.clamp_max", a.map.clamp_max, b.map.clamp_max);
  Diff(r, "map.occupancy_threshold", a.map.occupancy_threshold, b.map.occupancy_threshold);
  Diff(r, "model.path", a.model_path, b.model_path);
  Diff(r, "model.max_input_voxels", a.max_input_voxels, b.max_input_voxels);
  Diff(r, "model.keep_encoder_sets", a.keep_encoder_sets, b.keep_encoder_sets);
  Diff(r, "inference.threads", a.inference_threads, b.inference_threads);
  Diff(r, "postprocess.fusion.capacity", a.fusion.capacity, b.fusion.capacity);
  Diff(r, "outputs.risk_topic", a.risk_topic, b.risk_topic);
  Diff(r, "outputs.native_risk_topic", a.native_risk_topic, b.native_risk_topic);
  Diff(r, "outputs.diagnostics_topic", a.diagnostics_topic, b.diagnostics_topic);
  Diff(r, "services.enabled", a.services.enabled, b.services.enabled);
  Diff(r, "services.reset", a.services.reset, b.services.reset);
  Diff(r, "services.save_map", a.services.save_map, b.services.save_map);
  Diff(r, "services.save_directory", a.services.save_directory, b.services.save_directory);
  Diff(r, "rings.cloud", a.cloud_ring, b.cloud_ring);
  Diff(r, "rings.pose", a.pose_ring, b.pose_ring);
  Diff(r, "rings.scan", a.scan_ring, b.scan_ring);
  Diff(r, "rings.window", a.window_ring, b.window_ring);
  Diff(r, "dds.domain", a.dds_domain, b.dds_domain);
  Diff(r, "dds.transport", a.dds_transport, b.dds_transport);
  Diff(r, "dds.profile_file", a.dds_profile_file, b.dds_profile_file);
}

}  // namespace

ReloadPlan PlanReload(const PipelineConfig& running, const PipelineConfig& next,
                      bool fusion_planned) {
  ReloadPlan plan;
  plan.settings = RuntimeSettingsOf(running);
  RuntimeSettings& s = plan.settings;
  std::vector<std::string>* applied = &plan.applied;

  const postprocess::FusionConfig& fa = running.fusion;
  const postprocess::FusionConfig& fb = next.fusion;
  if (fb.enabled && !fa.enabled && !fusion_planned) {
    plan.restart.push_back(
        "postprocess.fusion.enabled (false -> true; fusion was off at start, its table is planned "
        "at start)");
  } else if (Diff(applied, "postprocess.fusion.enabled", fa.enabled, fb.enabled)) {
    s.fusion.enabled = fb.enabled;
  }
  if (Diff(applied, "postprocess.fusion.time_constant_s", fa.time_constant_s, fb.time_constant_s)) {
    s.fusion.time_constant_s = fb.time_constant_s;
  }
  if (Diff(applied, "postprocess.fusion.max_weight", fa.max_weight, fb.max_weight)) {
    s.fusion.max_weight = fb.max_weight;
  }
  if (Diff(applied, "postprocess.fusion.max_age_s", fa.max_age_s, fb.max_age_s)) {
    s.fusion.max_age_s = fb.max_age_s;
  }
  const postprocess::IslandConfig& ia = running.islands;
  const postprocess::IslandConfig& ib = next.islands;
  if (Diff(applied, "postprocess.islands.enabled", ia.enabled, ib.enabled)) {
    s.islands.enabled = ib.enabled;
  }
  if (Diff(applied, "postprocess.islands.traversable_risk", ia.traversable_risk,
           ib.traversable_risk)) {
    s.islands.traversable_risk = ib.traversable_risk;
  }
  if (Diff(applied, "postprocess.islands.seed_radius_m", ia.seed_radius_m, ib.seed_radius_m)) {
    s.islands.seed_radius_m = ib.seed_radius_m;
  }
  if (Diff(applied, "postprocess.islands.seed_below_m", ia.seed_below_m, ib.seed_below_m)) {
    s.islands.seed_below_m = ib.seed_below_m;
  }
  if (Diff(applied, "outputs.diagnostics_period_s", running.diagnostics_period_s,
           next.diagnostics_period_s)) {
    s.diagnostics_period_s = next.diagnostics_period_s;
  }
  plan.log_level_changed = Diff(applied, "log.level", running.log_level, next.log_level);
  DiffRestartKeys(running, next, &plan.restart);
  return plan;
}

void CommitReload(const ReloadPlan& plan, const PipelineConfig& next, PipelineConfig* running) {
  const std::size_t capacity = running->fusion.capacity;
  running->fusion = plan.settings.fusion;
  running->fusion.capacity = capacity;
  running->islands = plan.settings.islands;
  running->diagnostics_period_s = plan.settings.diagnostics_period_s;
  if (plan.log_level_changed) running->log_level = next.log_level;
}

}  // namespace voxtrav::pipeline
