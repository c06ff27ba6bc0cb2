#include "pipeline_steps.hpp"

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

}  // namespace voxtrav::pipeline
