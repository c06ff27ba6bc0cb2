#include "diagnostics_report.hpp"

#include <algorithm>
#include <cstring>
#include <string_view>

#include "diagnostic_msgs/msg/DiagnosticStatus.h"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/runtime/input/cloud_decoder.hpp"

namespace voxtrav::pipeline {

namespace {

using output::DiagnosticsWriter;
constexpr auto kRelaxed = std::memory_order_relaxed;

// Keys WriteDiagnostics writes at most besides the per-sensor ones and the TF rejection reasons
// (counted in WriteDiagnostics' order: 85 today), with room to grow; per sensor: clouds_, dropped_
// clouds_, undecodable_, silent_s_, rejected_<n>_frame_mismatch / _no_transform /
// _no_transform_unwaited, extrinsic_, registered_clouds_ (9) plus one per cloud rejection reason.
constexpr std::size_t kReportValues = 132;
constexpr std::size_t kReportPerSensor = 9;
// Keys AddMovingSelfFilterKeys writes, at most.
constexpr std::size_t kMovingSelfFilterKeys = 10;

void Kvu(DiagnosticsWriter* diag, std::string_view key, std::uint64_t value) noexcept {
  diag->AddF(key, "{}", value);
}

// Sensor s's keys after its intake counts: rejected_<name>_<reason> (each reason seen),
// rejected_<name>_frame_mismatch, _no_transform and _no_transform_unwaited (when non-zero; the
// last is part of the one before, not counted twice), extrinsic_<name> (where its T_base_sensor
// came from) and registered_clouds_<name>.
void AddSensorKeys(DiagnosticsWriter* diag, const PipelineConfig& config,
                   const input::SweepAssembler& assembler, std::size_t s) noexcept {
  const std::string& n = config.sensors[s].name;
  const input::AssemblyCounters& ac = assembler.counters();
  const input::CloudDecoderCounters& dc = assembler.decoder(s).counters();
  for (std::size_t r = 0; r < input::kRejectReasonCount; ++r) {
    const std::uint64_t c = dc.Rejected(static_cast<input::RejectReason>(r));
    if (c == 0) continue;
    Kvu(diag, diag->KeyF("rejected_{}_{}", n, input::RejectReasonName(static_cast<input::RejectReason>(r))), c);
  }
  if (const std::uint64_t fm = ac.frame_mismatch[s].load(kRelaxed); fm != 0) {
    Kvu(diag, diag->KeyF("rejected_{}_frame_mismatch", n), fm);
  }
  if (const std::uint64_t nt = ac.no_transform[s].load(kRelaxed); nt != 0) {
    Kvu(diag, diag->KeyF("rejected_{}_no_transform", n), nt);
  }
  // Of those, dropped at once: the sensor's frame is known unresolvable (scan_assembly.hpp).
  if (const std::uint64_t unwaited = ac.no_transform_unwaited[s].load(kRelaxed); unwaited != 0) {
    Kvu(diag, diag->KeyF("rejected_{}_no_transform_unwaited", n), unwaited);
  }
  // Where T_base_sensor came from (tf_static: composed from /tf_static once it arrived).
  const input::ExtrinsicSource src = assembler.extrinsic(s).source;
  diag->Add(diag->KeyF("extrinsic_{}", n),
            src != input::ExtrinsicSource::kTfStatic ? std::string_view(input::ExtrinsicSourceName(src))
            : ac.extrinsic_known[s].load(kRelaxed)   ? std::string_view("tf_static")
                                                     : std::string_view("tf_static (waiting)"));
  Kvu(diag, diag->KeyF("registered_clouds_{}", n), ac.registered_clouds[s].load(kRelaxed));
}

// The moving self filter's keys, when the assembler has it (nothing otherwise).
void AddMovingSelfFilterKeys(DiagnosticsWriter* diag, const input::SweepAssembler& assembler,
                             const input::JointStateCounters& jc) noexcept {
  if (!assembler.moving_self_filter_active()) return;
  const input::AssemblyCounters& ac = assembler.counters();
  Kvu(diag, "points_dropped_self_filtered_moving", ac.points_self_filtered_moving.load(kRelaxed));
  Kvu(diag, "points_self_filter_no_joints", ac.points_no_joints.load(kRelaxed));
  Kvu(diag, "self_filter_stale_joint_sweeps", ac.joint_stale_sweeps.load(kRelaxed));
  Kvu(diag, "self_filter_moving_bodies", assembler.moving_self_filter().body_count());
  Kvu(diag, "joint_states_received", jc.messages.load(kRelaxed));
  Kvu(diag, "joint_states_rejected", jc.Rejected());
  Kvu(diag, "joint_states_unknown_names", jc.unknown_names.load(kRelaxed));
  Kvu(diag, "joint_states_remaps", jc.remaps.load(kRelaxed));
  Kvu(diag, "joint_states_clock_jumps", jc.clock_jumps.load(kRelaxed));
  Kvu(diag, "joint_samples_rejected",
      jc.rejected_out_of_order.load(kRelaxed) + jc.rejected_non_finite.load(kRelaxed));
}

// The TF tree's size and intake, then tf_rejected_<reason> for each reason seen.
void AddTfKeys(DiagnosticsWriter* diag, const input::TransformBufferCounters& tc,
               const DiagnosticsSample& now) noexcept {
  Kvu(diag, "tf_frames", tc.frames.load(kRelaxed));
  Kvu(diag, "tf_static_links", tc.static_links.load(kRelaxed));
  Kvu(diag, "tf_dynamic_links", tc.dynamic_links.load(kRelaxed));
  Kvu(diag, "tf_static_transforms", tc.accepted_static.load(kRelaxed));
  Kvu(diag, "tf_transforms", tc.accepted_dynamic.load(kRelaxed));
  Kvu(diag, "tf_reclaimed_links", tc.reclaimed_links.load(kRelaxed));
  if (now.runner == DiagnosticsRunner::kDaemon) Kvu(diag, "tf_dropped", now.tf_dropped);
  Kvu(diag, "tf_undecodable", now.tf_undecodable);
  Kvu(diag, "tf_rejected", now.tf_rejected);
  for (std::size_t r = 0; r < input::kTfRejectCount; ++r) {
    const std::uint64_t c = tc.Rejected(static_cast<input::TfReject>(r));
    if (c == 0) continue;
    Kvu(diag, diag->KeyF("tf_rejected_{}", input::TfRejectName(static_cast<input::TfReject>(r))), c);
  }
}

// Every key of the period, in a fixed order.
void WriteKeys(const DiagnosticsSources& src, const DiagnosticsSample& now, double rate,
               DiagnosticsWriter* diag) noexcept {
  const PipelineConfig& cfg = *src.config;
  const input::SweepAssembler& as = *src.assembler;
  const input::AssemblyCounters& ac = as.counters();
  const bool daemon = now.runner == DiagnosticsRunner::kDaemon;
  auto kvu = [diag](std::string_view key, std::uint64_t value) { Kvu(diag, key, value); };
  auto kv = [diag](std::string_view key, std::string_view value) { diag->Add(key, value); };

  diag->AddF("risk_rate_hz", "{:.2f}", rate);
  kvu("risk_maps", now.risk_maps);
  if (daemon) {
    for (std::size_t i = 0; i < kStageCount; ++i) {
      const char* name = StageName(static_cast<Stage>(i));
      diag->AddF(diag->KeyF("{}_ms_p50", name), "{:.3f}", now.latency[i].p50_ms);
      diag->AddF(diag->KeyF("{}_ms_p99", name), "{:.3f}", now.latency[i].p99_ms);
      diag->AddF(diag->KeyF("{}_ms_max", name), "{:.3f}", now.latency[i].max_ms);
    }
  } else {
    kvu("messages", now.messages);
  }
  for (std::size_t s = 0; s < cfg.sensors.size(); ++s) {
    const std::string& n = cfg.sensors[s].name;
    kvu(diag->KeyF("clouds_{}", n), ac.clouds[s].load(kRelaxed));
    if (daemon) kvu(diag->KeyF("dropped_clouds_{}", n), now.cloud_dropped[s]);
    kvu(diag->KeyF("undecodable_{}", n), now.cloud_undecodable[s]);
    AddSensorKeys(diag, cfg, as, s);
    diag->AddF(diag->KeyF("silent_s_{}", n), "{:.2f}", now.sensor_silent_s[s]);
  }
  if (daemon) kvu("dropped_poses", now.poses_dropped);
  kvu("undecodable_poses", now.pose_undecodable);
  kvu("poses_received", now.poses_received);
  kvu("rejected_poses", now.poses_rejected);
  diag->AddF("pose_silent_s", "{:.2f}", now.pose_silent_s);
  if (daemon) {
    kvu("dropped_scans", now.scans_dropped);
    kvu("skipped_windows", now.windows_skipped);
  }
  kvu("sweeps", ac.sweeps.load(kRelaxed));
  kvu("incomplete_sweeps", ac.incomplete_sweeps.load(kRelaxed));
  kvu("empty_sweeps", ac.empty_sweeps.load(kRelaxed));
  if (!daemon) kvu("forced_sweeps", now.forced_sweeps);
  kvu("points_kept", ac.points_kept.load(kRelaxed));
  kvu("points_dropped_no_pose", ac.points_no_pose.load(kRelaxed));
  kvu("points_dropped_too_close", ac.points_too_close.load(kRelaxed));
  kvu("points_dropped_self_filtered", ac.points_self_filtered.load(kRelaxed));
  kvu("points_dropped_no_transform", ac.points_no_transform.load(kRelaxed));
  kvu("points_dropped_pose_gap_queries", now.pose_gap_queries);
  kvu("pose_clock_jumps", now.pose_clock_jumps);
  if (src.joints != nullptr) AddMovingSelfFilterKeys(diag, as, *src.joints);
  if (as.moving_self_filter_active()) {
    if (daemon) kvu("joint_states_dropped", now.joints_dropped);
    kvu("undecodable_joint_states", now.joint_undecodable);
  }
  if (src.tf != nullptr) AddTfKeys(diag, *src.tf, now);
  kvu("map_errors", now.map_errors);
  kvu("inference_errors", now.inference_errors);
  kvu("map_bricks_used", now.map_bricks_used);
  kvu("map_bricks_capacity", now.map_bricks_capacity);
  diag->AddF("map_fill_percent", "{:.1f}",
             now.map_bricks_capacity
                 ? 100.0 * static_cast<double>(now.map_bricks_used) / static_cast<double>(now.map_bricks_capacity)
                 : 0.0);
  if (daemon) {
    kvu("map_bricks_evicted", now.map_bricks_evicted);
    kvu("map_bricks_dropped", now.map_bricks_dropped);
  }
  kvu("window_voxels", now.window_voxels);
  kvu("output_voxels", now.output_voxels);
  kv("fusion", now.fusion_on ? "on" : "off");
  kvu("fusion_overflow_voxels", now.fusion_overflow);
  kv("islands", now.islands_on ? "on" : "off");
  if (daemon) kvu("islands_removed_voxels", now.islands_removed_last);
  kvu("islands_removed_total", now.islands_removed_total);
  kvu("islands_no_seed_frames", now.islands_no_seed);
  kv("native_risk_map", cfg.native_risk_topic.empty() ? std::string_view("off")
                                                      : std::string_view(cfg.native_risk_topic));
  kvu("native_risk_map_skipped", now.native_skipped);
  if (daemon) {
    kvu("write_failures", now.write_failures);
    kvu("settings_applied", now.settings_applied);
    kvu("resets", now.resets);
    kvu("windows_before_reset", now.windows_before_reset);
    kvu("scans_before_reset", now.scans_before_reset);
  }
  if (now.services) {
    kvu("service_requests", now.service_requests);
    kvu("service_failures", now.service_failures);
    kvu("maps_saved", now.maps_saved);
    kvu("undecodable_service_requests", now.service_undecodable);
  }
  const ModelIdentity& model = *src.model;
  kv("kernel_variant", src.kernel_variant);
  kv("model_path", model.path);
  kv("model_mode", model.mode);
  diag->AddF("model_output", "{} x{}", model.output_meaning, model.output_channels);
  kvu("model_file_bytes", model.file_size);
  kv("model_provenance", model.provenance);
}

// The problems, worst first; each also has its key.
void WriteProblems(const DiagnosticsSources& src, const DiagnosticsSample& now,
                   const DiagnosticsSample& before, DiagnosticsWriter* diag) noexcept {
  const PipelineConfig& cfg = *src.config;
  const input::SweepAssembler& as = *src.assembler;
  if (now.risk_maps == before.risk_maps) diag->AddProblem("no risk map in the last period");
  if (now.pose_silent_s > kSilentAfterS) {
    diag->AddProblemF("poses silent for {:.1f} s", now.pose_silent_s);
  }
  for (std::size_t s = 0; s < cfg.sensors.size(); ++s) {
    if (now.sensor_silent_s[s] > kSilentAfterS) {
      diag->AddProblemF("sensor '{}' silent for {:.1f} s", cfg.sensors[s].name, now.sensor_silent_s[s]);
    }
  }
  if (now.pose_clock_jumps != before.pose_clock_jumps) {
    diag->AddProblem("pose clock jumped back: history cleared");
  }
  if (now.clouds_rejected != before.clouds_rejected) {
    diag->AddProblemF("{} clouds rejected", now.clouds_rejected - before.clouds_rejected);
  }
  // Samples no generated type could decode (malformed CDR from some participant), per input.
  for (std::size_t s = 0; s < cfg.sensors.size(); ++s) {
    if (now.cloud_undecodable[s] == before.cloud_undecodable[s]) continue;
    diag->AddProblemF("{} undecodable samples from sensor '{}' (undecodable_{})",
                      now.cloud_undecodable[s] - before.cloud_undecodable[s], cfg.sensors[s].name,
                      cfg.sensors[s].name);
  }
  for (std::size_t s = 0; s < cfg.sensors.size(); ++s) {
    if (as.extrinsic(s).source != input::ExtrinsicSource::kTfStatic ||
        as.counters().extrinsic_known[s].load(kRelaxed)) {
      continue;
    }
    diag->AddProblemF("sensor '{}': no T_base_sensor on {} yet ({} -> {})", cfg.sensors[s].name,
                      cfg.tf.static_topic, cfg.base_frame, cfg.sensors[s].frame_id);
  }
  if (now.forced_sweeps != before.forced_sweeps) {
    diag->AddProblemF(
        "{} sweeps assembled early: more than rings.cloud = {} clouds of one sensor waited "
        "(forced_sweeps)",
        now.forced_sweeps - before.forced_sweeps, cfg.cloud_ring);
  }
  if (now.tf_rejected != before.tf_rejected) {
    diag->AddProblemF("{} TF transforms rejected (tf_rejected_<reason>)",
                      now.tf_rejected - before.tf_rejected);
  }
  if (now.tf_undecodable != before.tf_undecodable) {
    diag->AddProblemF("{} undecodable samples on {} / {} (tf_undecodable)",
                      now.tf_undecodable - before.tf_undecodable, cfg.tf.topic, cfg.tf.static_topic);
  }
  if (now.pose_undecodable != before.pose_undecodable) {
    diag->AddProblemF("{} undecodable pose samples on {} (undecodable_poses)",
                      now.pose_undecodable - before.pose_undecodable, cfg.pose_topic);
  }
  if (now.joint_undecodable != before.joint_undecodable) {
    diag->AddProblemF("{} undecodable samples on {} (undecodable_joint_states)",
                      now.joint_undecodable - before.joint_undecodable, cfg.robot.joint_states_topic);
  }
  if (now.joint_stale_sweeps != before.joint_stale_sweeps) {
    diag->AddProblemF("{} sweeps without joint states from {}: moving links not self-filtered "
                      "(self_filter_stale_joint_sweeps)",
                      now.joint_stale_sweeps - before.joint_stale_sweeps, cfg.robot.joint_states_topic);
  }
  if (now.service_undecodable != before.service_undecodable) {
    diag->AddProblemF("{} undecodable service requests (undecodable_service_requests)",
                      now.service_undecodable - before.service_undecodable);
  }
}

}  // namespace

std::uint64_t DiagnosticsSample::Dropped() const noexcept {
  std::uint64_t d = poses_dropped + scans_dropped + windows_skipped;
  for (const std::uint64_t c : cloud_dropped) d += c;
  return d;
}

std::uint8_t DiagnosticsVerdict::level() const noexcept {
  return ok ? diagnostic_msgs::msg::DiagnosticStatus_Constants::OK
            : diagnostic_msgs::msg::DiagnosticStatus_Constants::WARN;
}

output::DiagnosticsWriter::Limits DiagnosticsLimits(const PipelineConfig& config,
                                                    const ModelIdentity& model) {
  std::size_t longest_name = 0, longest_reason = 0;
  for (const SensorConfig& s : config.sensors) longest_name = std::max(longest_name, s.name.size());
  for (std::size_t r = 0; r < input::kRejectReasonCount; ++r) {
    longest_reason = std::max(
        longest_reason, std::strlen(input::RejectReasonName(static_cast<input::RejectReason>(r))));
  }
  for (std::size_t r = 0; r < input::kTfRejectCount; ++r) {
    longest_reason =
        std::max(longest_reason, std::strlen(input::TfRejectName(static_cast<input::TfReject>(r))));
  }
  const char* variant = kernels::VariantName(kernels::ActiveVariant());
  output::DiagnosticsWriter::Limits limits;
  limits.values = kReportValues + kMovingSelfFilterKeys + input::kTfRejectCount +
                  config.sensors.size() * (kReportPerSensor + input::kRejectReasonCount);
  limits.key_bytes = 64 + longest_name + longest_reason;
  limits.value_bytes = 64 + std::max({model.path.size(), model.provenance.size(), model.mode.size(),
                                      model.output_meaning.size(), config.native_risk_topic.size(),
                                      std::strlen(variant)});
  limits.message_bytes = 1024 + config.pose_topic.size() + config.tf.topic.size() +
                         config.tf.static_topic.size() + config.robot.joint_states_topic.size() +
                         config.sensors.size() * (192 + 4 * longest_name);
  return limits;
}

std::uint64_t CloudsRejected(const input::SweepAssembler& assembler, std::size_t s) noexcept {
  const input::CloudDecoderCounters& dc = assembler.decoder(s).counters();
  std::uint64_t rejected = 0;
  for (std::size_t r = 0; r < input::kRejectReasonCount; ++r) {
    rejected += dc.Rejected(static_cast<input::RejectReason>(r));
  }
  const input::AssemblyCounters& ac = assembler.counters();
  return rejected + ac.frame_mismatch[s].load(kRelaxed) + ac.no_transform[s].load(kRelaxed);
}

DiagnosticsVerdict WriteDiagnostics(const DiagnosticsSources& sources, const DiagnosticsSample& now,
                                    const DiagnosticsSample& before,
                                    output::DiagnosticsWriter* writer) noexcept {
  DiagnosticsVerdict v;
  v.rate_hz = now.period_s > 0 ? static_cast<double>(now.risk_maps - before.risk_maps) / now.period_s : 0.0;
  writer->Begin();
  WriteKeys(sources, now, v.rate_hz, writer);
  WriteProblems(sources, now, before, writer);
  v.ok = writer->problems() == 0;
  if (v.ok && now.runner == DiagnosticsRunner::kDaemon) {
    writer->SetMessageF("{:.1f} Hz, end-to-end p99 {:.1f} ms", v.rate_hz,
                        now.latency[static_cast<std::size_t>(Stage::kEndToEnd)].p99_ms);
  } else if (v.ok) {
    writer->SetMessageF("{:.1f} Hz (message time)", v.rate_hz);
  }
  return v;
}

}  // namespace voxtrav::pipeline
