// Steps shared by the two runners of the stages: the daemon's stage threads (pipeline.cpp) and the
// replay on message time (replay_driver.cpp). One definition each, so the replay does exactly the
// daemon's per-message work: planning the input and output buffers and the intake messages, the
// window step after the network (post-processing and the published forms), and (daemon) reset
// epochs and bounded draining. Their diagnostics report is diagnostics_report.hpp.
// Internal to runtime/src/pipeline (not installed).
//
// Load -> Plan -> Run: the Plan* and Reserve* functions allocate (set-up); everything else never
// allocates, locks or throws and runs a bounded number of steps. Thread-safety: each call on the
// thread that owns the objects it is given; AdmitEpoch is pure.
#pragma once

#include <cstddef>
#include <cstdint>

#include "nav_msgs/msg/Odometry.h"
#include "sensor_msgs/msg/JointState.h"
#include "sensor_msgs/msg/PointCloud2.h"
#include "tf2_msgs/msg/TFMessage.h"
#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/joint_state_buffer.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/input/transform_buffer.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/output/risk_encoder.hpp"
#include "voxtrav/runtime/postprocess/postprocessor.hpp"
#include "voxtrav/runtime/input/scan_assembly.hpp"
#include "voxtrav/runtime/pipeline/stages.hpp"
#include "voxtrav/runtime/postprocess/risk_frame.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

namespace voxtrav::pipeline {

// --- Plan -------------------------------------------------------------------------------------

// The pose history (pose.buffer_samples, with pose.max_gap_ms / clock_jump_s), when tf.enabled,
// the transform buffer (PipelineConfig::TransformBufferPlan), and, when the planned `assembler`
// has the moving self filter, the joint history (its joints, robot.joint_buffer_samples,
// robot.joint_max_gap_ms, pose.clock_jump_s). Errors as their Plan's (prefixed "tf", "robot").
// Allocates.
Status PlanInputs(const PipelineConfig& config, const input::SweepAssembler& assembler,
                  input::PoseBuffer* poses, input::TransformBuffer* tf,
                  input::JointStateBuffer* joints);

// The stages after the network, owned by the infer thread (or the replay driver's one thread).
struct RiskOutputs {
  postprocess::Postprocessor post;  // fusion, island removal
  output::RiskEncoder encoder;      // the risk cloud and the native risk map
};

// Everything after the network: the frame it writes (InferenceStage::PlanFrame), post-processing
// (config.fusion, config.islands), the encoders and both published messages, sized for
// InferenceStage::kMaxOutputVoxels. Allocates.
Status PlanOutputs(const PipelineConfig& config, const InferenceStage& inference,
                   postprocess::RiskFrame* frame, RiskOutputs* output,
                   sensor_msgs::msg::PointCloud2* cloud, voxtrav_msgs::msg::RiskMap* native);

// Intake message capacities (one DDS ring slot or replay queue slot each), so that taking a
// message of the configured worst case does not allocate: a cloud of `sensor.max_points` x 48
// bytes (every common driver layout), 16 fields and the longest frame id; an odometry message's
// and a TFMessage's frame names (64 bytes, 64 transforms); a JointState's sequences for 64 joints.
// Strings inside sequences (joint names, TF frame names) are built by the first message that
// holds them in each slot; the DirectDecoders (dds/safe_type.hpp) decode every later one in place.
// Allocate.
void ReserveCloud(const SensorConfig& sensor, sensor_msgs::msg::PointCloud2* msg);
void ReserveOdometry(nav_msgs::msg::Odometry* msg);
void ReserveTf(tf2_msgs::msg::TFMessage* msg);
void ReserveJointState(sensor_msgs::msg::JointState* msg);

// --- Run: the window step ----------------------------------------------------------------------

// What FinishFrame did with one frame.
struct FrameWrite {
  bool cloud = false;           // the risk cloud is written (false: count an inference error)
  bool native = false;          // the native risk map is written too
  bool native_skipped = false;  // wanted, but the frame has more voxels than a RiskMap holds
  std::uint64_t fusion_overflow = 0;  // voxels fusion could not keep (its table was full)
  std::uint64_t islands_removed = 0;  // voxels island removal cut
  bool islands_no_seed = false;       // island removal on, and no seed near the base
};

// The work after InferenceStage::Run wrote *frame: fusion forgets its history first when
// `clock_jumped` (the pose clock jumped back since the last frame), then post-processing in place
// (Postprocessor::Apply), then the risk cloud into *cloud and, when `want_native` (and the
// cloud was written), the native map numbered `index` into *native. Never allocates.
FrameWrite FinishFrame(bool clock_jumped, bool want_native, std::uint32_t index,
                       RiskOutputs* output, postprocess::RiskFrame* frame,
                       sensor_msgs::msg::PointCloud2* cloud,
                       voxtrav_msgs::msg::RiskMap* native) noexcept;

// --- Run: the daemon's control and intake --------------------------------------------------------

// Where a work item (a scan, a window) cut in reset generation `item_epoch` stands for a consumer
// that has applied the resets up to `applied_epoch` (Pipeline::Reset, pipeline.hpp):
//   kCurrent      the same generation: use it;
//   kAfterReset   cut after a reset the consumer has not applied yet (the reset was posted between
//                 the consumer's safe point and its take): apply the reset first, then use it, so
//                 nothing from before the reset meets it (the map, the fused risk);
//   kBeforeReset  cut before the consumer's last reset: drop it.
enum class EpochAdmission : std::uint8_t { kCurrent = 0, kAfterReset, kBeforeReset };

constexpr EpochAdmission AdmitEpoch(std::uint64_t item_epoch, std::uint64_t applied_epoch) noexcept {
  return item_epoch < applied_epoch   ? EpochAdmission::kBeforeReset
         : item_epoch > applied_epoch ? EpochAdmission::kAfterReset
                                      : EpochAdmission::kCurrent;
}

// Takes at most `max` samples from `ring` (a dds::Subscriber or dds::SlotRing: Acquire() until
// nullptr, then Release()) and hands each to `use`, so one pass of a loop stays bounded while a
// producer keeps publishing (what arrives meanwhile waits for the next pass; the ring drops the
// oldest if it fills). Returns the number taken.
template <typename Ring, typename Use>
std::size_t DrainBounded(Ring& ring, std::size_t max, Use&& use) noexcept {
  std::size_t n = 0;
  while (n < max) {
    auto* sample = ring.Acquire();
    if (sample == nullptr) break;
    use(*sample);
    ++n;
  }
  ring.Release();
  return n;
}

}  // namespace voxtrav::pipeline
