#include "pipeline_steps.hpp"

#include <algorithm>
#include <cstring>

#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/runtime/input/cloud_decoder.hpp"
#include "voxtrav/runtime/input/point_buffer.hpp"

namespace voxtrav::pipeline {

Status PlanInputs(const PipelineConfig& config, const input::SweepAssembler& assembler,
                  input::PoseBuffer* poses, input::TransformBuffer* tf,
                  input::JointStateBuffer* joints) {
  VOXTRAV_RETURN_IF_ERROR(poses->Plan(config.pose_buffer_samples));
  poses->SetLimits(static_cast<std::int64_t>(config.pose_max_gap_ms * 1e6),
                   static_cast<std::int64_t>(config.pose_clock_jump_s * 1e9));
  if (config.tf.enabled) {
    VOXTRAV_RETURN_IF_ERROR(tf->Plan(config.TransformBufferPlan()).WithContext("tf"));
  }
  if (assembler.moving_self_filter_active()) {
    VOXTRAV_RETURN_IF_ERROR(
        joints
            ->Plan(assembler.moving_joint_specs(), config.robot.joint_buffer_samples,
                   static_cast<std::int64_t>(config.robot.joint_max_gap_ms * 1e6),
                   static_cast<std::int64_t>(config.pose_clock_jump_s * 1e9))
            .WithContext("robot.joint_states_topic"));
  }
  return Status::Ok();
}

Status PlanOutputs(const PipelineConfig& config, const InferenceStage& inference,
                   postprocess::RiskFrame* frame, RiskOutputs* output,
                   sensor_msgs::msg::PointCloud2* cloud, voxtrav_msgs::msg::RiskMap* native) {
  VOXTRAV_RETURN_IF_ERROR(inference.PlanFrame(frame));
  VOXTRAV_RETURN_IF_ERROR(output->encoder.Plan(inference.channel_names(), config.odom_frame,
                                               InferenceStage::kMaxOutputVoxels));
  VOXTRAV_RETURN_IF_ERROR(output->post.Plan(config.fusion, config.islands,
                                            static_cast<int>(inference.channel_names().size()),
                                            InferenceStage::kMaxOutputVoxels));
  output->encoder.PlanCloud(cloud);
  return output->encoder.PlanRiskMap(native);
}

void ReserveCloud(const SensorConfig& sensor, sensor_msgs::msg::PointCloud2* msg) {
  msg->data().reserve(sensor.max_points * 48);
  msg->fields().reserve(16);
  msg->header().frame_id().reserve(input::PointBuffer::kMaxFrameId + 1);
}

void ReserveOdometry(nav_msgs::msg::Odometry* msg) {
  msg->header().frame_id().reserve(64);
  msg->child_frame_id().reserve(64);
}

void ReserveTf(tf2_msgs::msg::TFMessage* msg) { msg->transforms().reserve(64); }

void ReserveJointState(sensor_msgs::msg::JointState* msg) {
  msg->header().frame_id().reserve(64);
  msg->name().reserve(64);
  msg->position().reserve(64);
  msg->velocity().reserve(64);
  msg->effort().reserve(64);
}

FrameWrite FinishFrame(bool clock_jumped, bool want_native, std::uint32_t index,
                       RiskOutputs* output, postprocess::RiskFrame* frame,
                       sensor_msgs::msg::PointCloud2* cloud,
                       voxtrav_msgs::msg::RiskMap* native) noexcept {
  FrameWrite w;
  if (clock_jumped) output->post.ResetFusion();
  output->post.Apply(frame);
  w.fusion_overflow = output->post.fusion_stats().overflow;
  const postprocess::IslandStats& isl = output->post.island_stats();
  w.islands_removed = static_cast<std::uint64_t>(isl.removed);
  w.islands_no_seed = output->post.islands_enabled() && isl.no_seed;
  w.cloud = output->encoder.WriteCloud(*frame, cloud).ok();
  if (!w.cloud) return w;
  w.native = want_native && output->encoder.WriteRiskMap(*frame, index, native).ok();
  w.native_skipped = want_native && !w.native;
  return w;
}

// Keys AddMovingSelfFilterKeys writes, at most.
constexpr std::size_t kMovingSelfFilterKeys = 10;

output::DiagnosticsWriter::Limits DiagnosticsLimits(const PipelineConfig& config,
                                            const ModelIdentity& model, std::size_t values,
                                            std::size_t per_sensor) {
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
  limits.values = values + kMovingSelfFilterKeys + input::kTfRejectCount +
                  config.sensors.size() * (per_sensor + input::kRejectReasonCount);
  limits.key_bytes = 64 + longest_name + longest_reason;
  limits.value_bytes = 64 + std::max({model.path.size(), model.provenance.size(), model.mode.size(),
                                      model.output_meaning.size(), config.native_risk_topic.size(),
                                      std::strlen(variant)});
  limits.message_bytes = 1024 + config.pose_topic.size() + config.tf.topic.size() +
                         config.tf.static_topic.size() + config.robot.joint_states_topic.size() +
                         config.sensors.size() * (192 + 4 * longest_name);
  return limits;
}

std::uint64_t AddSensorKeys(output::DiagnosticsWriter* diag, const PipelineConfig& config,
                            const input::SweepAssembler& assembler, std::size_t s) noexcept {
  const std::string& n = config.sensors[s].name;
  const input::AssemblyCounters& ac = assembler.counters();
  auto kvu = [diag](std::string_view key, std::uint64_t value) { diag->AddF(key, "{}", value); };
  std::uint64_t rejected = 0;
  const input::CloudDecoderCounters& dc = assembler.decoder(s).counters();
  for (std::size_t r = 0; r < input::kRejectReasonCount; ++r) {
    const std::uint64_t c = dc.Rejected(static_cast<input::RejectReason>(r));
    if (c == 0) continue;
    rejected += c;
    kvu(diag->KeyF("rejected_{}_{}", n,
                   input::RejectReasonName(static_cast<input::RejectReason>(r))),
        c);
  }
  const std::uint64_t fm = ac.frame_mismatch[s].load(std::memory_order_relaxed);
  if (fm != 0) {
    rejected += fm;
    kvu(diag->KeyF("rejected_{}_frame_mismatch", n), fm);
  }
  const std::uint64_t nt = ac.no_transform[s].load(std::memory_order_relaxed);
  if (nt != 0) {
    rejected += nt;
    kvu(diag->KeyF("rejected_{}_no_transform", n), nt);
  }
  // Of those, dropped at once: the sensor's frame is known unresolvable (scan_assembly.hpp).
  const std::uint64_t unwaited = ac.no_transform_unwaited[s].load(std::memory_order_relaxed);
  if (unwaited != 0) kvu(diag->KeyF("rejected_{}_no_transform_unwaited", n), unwaited);
  // Where T_base_sensor came from (tf_static: composed from /tf_static once it arrived).
  const input::ExtrinsicSource src = assembler.extrinsic(s).source;
  diag->Add(diag->KeyF("extrinsic_{}", n),
            src != input::ExtrinsicSource::kTfStatic ? std::string_view(input::ExtrinsicSourceName(src))
            : ac.extrinsic_known[s].load(std::memory_order_relaxed)
                ? std::string_view("tf_static")
                : std::string_view("tf_static (waiting)"));
  kvu(diag->KeyF("registered_clouds_{}", n), ac.registered_clouds[s].load(std::memory_order_relaxed));
  return rejected;
}

void AddMovingSelfFilterKeys(output::DiagnosticsWriter* diag, const input::SweepAssembler& assembler,
                             const input::JointStateCounters& jc) noexcept {
  if (!assembler.moving_self_filter_active()) return;
  const input::AssemblyCounters& ac = assembler.counters();
  auto kvu = [diag](std::string_view key, std::uint64_t value) { diag->AddF(key, "{}", value); };
  constexpr auto relaxed = std::memory_order_relaxed;
  kvu("points_dropped_self_filtered_moving", ac.points_self_filtered_moving.load(relaxed));
  kvu("points_self_filter_no_joints", ac.points_no_joints.load(relaxed));
  kvu("self_filter_stale_joint_sweeps", ac.joint_stale_sweeps.load(relaxed));
  kvu("self_filter_moving_bodies", assembler.moving_self_filter().body_count());
  kvu("joint_states_received", jc.messages.load(relaxed));
  kvu("joint_states_rejected", jc.Rejected());
  kvu("joint_states_unknown_names", jc.unknown_names.load(relaxed));
  kvu("joint_states_remaps", jc.remaps.load(relaxed));
  kvu("joint_states_clock_jumps", jc.clock_jumps.load(relaxed));
  kvu("joint_samples_rejected",
      jc.rejected_out_of_order.load(relaxed) + jc.rejected_non_finite.load(relaxed));
}

void AddTfTreeKeys(output::DiagnosticsWriter* diag, const input::TransformBufferCounters& tc) noexcept {
  diag->AddF("tf_frames", "{}", tc.frames.load(std::memory_order_relaxed));
  diag->AddF("tf_static_links", "{}", tc.static_links.load(std::memory_order_relaxed));
  diag->AddF("tf_dynamic_links", "{}", tc.dynamic_links.load(std::memory_order_relaxed));
  diag->AddF("tf_static_transforms", "{}", tc.accepted_static.load(std::memory_order_relaxed));
  diag->AddF("tf_transforms", "{}", tc.accepted_dynamic.load(std::memory_order_relaxed));
}

void AddTfRejectionKeys(output::DiagnosticsWriter* diag,
                        const input::TransformBufferCounters& tc) noexcept {
  for (std::size_t r = 0; r < input::kTfRejectCount; ++r) {
    const std::uint64_t c = tc.Rejected(static_cast<input::TfReject>(r));
    if (c == 0) continue;
    diag->AddF(diag->KeyF("tf_rejected_{}", input::TfRejectName(static_cast<input::TfReject>(r))),
               "{}", c);
  }
}

void AddSilenceProblems(output::DiagnosticsWriter* diag, const PipelineConfig& config,
                        double silent_after_s, double pose_silent_s,
                        const double* sensor_silent_s) noexcept {
  if (pose_silent_s > silent_after_s) diag->AddProblemF("poses silent for {:.1f} s", pose_silent_s);
  for (std::size_t s = 0; s < config.sensors.size(); ++s) {
    if (sensor_silent_s[s] > silent_after_s) {
      diag->AddProblemF("sensor '{}' silent for {:.1f} s", config.sensors[s].name,
                        sensor_silent_s[s]);
    }
  }
}

void AddUndecodableCloudProblem(output::DiagnosticsWriter* diag, const PipelineConfig& config,
                                std::size_t s, std::uint64_t now, std::uint64_t before) noexcept {
  if (now == before) return;
  diag->AddProblemF("{} undecodable samples from sensor '{}' (undecodable_{})", now - before,
                    config.sensors[s].name, config.sensors[s].name);
}

void AddExtrinsicProblem(output::DiagnosticsWriter* diag, const PipelineConfig& config,
                         const input::SweepAssembler& assembler, std::size_t s) noexcept {
  if (assembler.extrinsic(s).source != input::ExtrinsicSource::kTfStatic ||
      assembler.counters().extrinsic_known[s].load(std::memory_order_relaxed)) {
    return;
  }
  diag->AddProblemF("sensor '{}': no T_base_sensor on {} yet ({} -> {})", config.sensors[s].name,
                    config.tf.static_topic, config.base_frame, config.sensors[s].frame_id);
}

void AddInputProblems(output::DiagnosticsWriter* diag, const PipelineConfig& config,
                      const InputChanges& now, const InputChanges& before) noexcept {
  if (now.tf_rejected != before.tf_rejected) {
    diag->AddProblemF("{} TF transforms rejected (tf_rejected_<reason>)",
                      now.tf_rejected - before.tf_rejected);
  }
  if (now.tf_undecodable != before.tf_undecodable) {
    diag->AddProblemF("{} undecodable samples on {} / {} (tf_undecodable)",
                      now.tf_undecodable - before.tf_undecodable, config.tf.topic,
                      config.tf.static_topic);
  }
  if (now.pose_undecodable != before.pose_undecodable) {
    diag->AddProblemF("{} undecodable pose samples on {} (undecodable_poses)",
                      now.pose_undecodable - before.pose_undecodable, config.pose_topic);
  }
  if (now.joint_undecodable != before.joint_undecodable) {
    diag->AddProblemF("{} undecodable samples on {} (undecodable_joint_states)",
                      now.joint_undecodable - before.joint_undecodable,
                      config.robot.joint_states_topic);
  }
  if (now.joint_stale_sweeps != before.joint_stale_sweeps) {
    diag->AddProblemF("{} sweeps without joint states from {}: moving links not self-filtered "
                      "(self_filter_stale_joint_sweeps)",
                      now.joint_stale_sweeps - before.joint_stale_sweeps,
                      config.robot.joint_states_topic);
  }
}

}  // namespace voxtrav::pipeline
