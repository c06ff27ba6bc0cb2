// The diagnostics report: one period's DiagnosticStatus, for both runners of the stages (the
// daemon's diagnostics thread, pipeline.cpp, and the replay on message time, replay_driver.cpp),
// from one definition. Internal to runtime/src/pipeline (not installed).
//
//   writer.Plan(DiagnosticsLimits(config, model), "voxtrav: pipeline", "voxtrav");  // set-up
//   each period:
//     DiagnosticsSample now = ...;                    // plain values read from the runner's counters
//     const DiagnosticsVerdict v = WriteDiagnostics(sources, now, before, &writer);
//     publisher.Write(writer.Finish(v.level(), stamp_ns));
//     before = now;
//
// Theory: the runner reads its counters (atomics written by the stage threads, or the replay's
// plain ones) into a DiagnosticsSample, a copyable struct of values. WriteDiagnostics is a pure
// function: every key, value and problem follows from its arguments, the problems that are changes
// ("3 clouds rejected") from `now` against `before`. The input stages' per-reason counters (cloud
// rejections, TF rejections, the joint history) are read through `sources`, which the function only
// reads. It writes nothing but *writer, so the report is tested from hand-built samples.
//
// Load -> Plan -> Run: DiagnosticsLimits is set-up; WriteDiagnostics and CloudsRejected never
// allocate (a writer planned with DiagnosticsLimits holds every key and value), lock or throw.
// Thread-safety: call on the thread that owns the writer; `sources`' counters may be written
// concurrently (relaxed reads: a period may see a count one message early or late).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "voxtrav/runtime/input/joint_state_buffer.hpp"
#include "voxtrav/runtime/input/scan_assembly.hpp"
#include "voxtrav/runtime/input/transform_buffer.hpp"
#include "voxtrav/runtime/output/diagnostics_writer.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/latency.hpp"
#include "voxtrav/runtime/pipeline/pipeline.hpp"
#include "voxtrav/runtime/pipeline/stages.hpp"

namespace voxtrav::pipeline {

// An input with nothing for longer than this (seconds, on the runner's clock) is reported silent.
constexpr double kSilentAfterS = 1.0;

// Which runner took the sample: the keys only it has are written for it alone.
enum class DiagnosticsRunner : std::uint8_t {
  kDaemon,  // wall-clock stage latencies, DDS ring drops, stage hand-over drops, control, services
  kReplay,  // message-time rate; messages read, sweeps forced by a full queue
};

constexpr std::size_t kStageCount = static_cast<std::size_t>(Stage::kCount);

// One period's readings. Counts are totals since start (the report takes differences against the
// previous sample where a change is the problem); "(daemon)" fields stay 0 for the replay.
struct DiagnosticsSample {
  DiagnosticsRunner runner = DiagnosticsRunner::kDaemon;
  double period_s = 0.0;  // since the previous sample: steady clock (daemon), message time (replay)
  std::uint64_t risk_maps = 0;
  std::array<LatencyHistogram::Summary, kStageCount> latency{};  // (daemon) over the period

  // Per sensor, in config.sensors order.
  std::array<std::uint64_t, kMaxSensors> cloud_undecodable{};  // malformed CDR, never decoded
  std::array<std::uint64_t, kMaxSensors> cloud_dropped{};      // (daemon) the DDS ring's drops
  std::array<double, kMaxSensors> sensor_silent_s{};
  std::uint64_t clouds_rejected = 0;  // every sensor, every reason: CloudsRejected

  std::uint64_t poses_received = 0;
  std::uint64_t poses_rejected = 0;
  std::uint64_t pose_undecodable = 0;
  std::uint64_t poses_dropped = 0;     // (daemon) the pose reader's ring (odometry, or /tf)
  std::uint64_t pose_clock_jumps = 0;  // the pose history was cleared
  std::uint64_t pose_gap_queries = 0;  // points dropped: their time fell in a pose gap
  double pose_silent_s = 0.0;

  // With the moving self filter.
  std::uint64_t joint_undecodable = 0;
  std::uint64_t joint_stale_sweeps = 0;  // sweeps filtered by the fixed bodies only
  std::uint64_t joints_dropped = 0;      // (daemon)
  // With tf.enabled: /tf and /tf_static.
  std::uint64_t tf_undecodable = 0;
  std::uint64_t tf_rejected = 0;  // transforms the buffer refused, every reason
  std::uint64_t tf_dropped = 0;   // (daemon)

  // Between the stages (daemon).
  std::uint64_t scans_dropped = 0;
  std::uint64_t windows_skipped = 0;
  std::uint64_t scans_before_reset = 0;
  std::uint64_t windows_before_reset = 0;
  // The replay's intake.
  std::uint64_t messages = 0;
  std::uint64_t forced_sweeps = 0;

  std::uint64_t map_errors = 0;
  std::uint64_t inference_errors = 0;
  std::uint64_t map_bricks_used = 0;
  std::uint64_t map_bricks_capacity = 0;
  std::uint64_t map_bricks_evicted = 0;  // (daemon)
  std::uint64_t map_bricks_dropped = 0;  // (daemon)
  std::uint64_t window_voxels = 0;       // the latest window's
  std::uint64_t output_voxels = 0;       // the latest frame's
  bool fusion_on = false;
  bool islands_on = false;
  std::uint64_t fusion_overflow = 0;
  std::uint64_t islands_removed_last = 0;  // (daemon) in the latest frame
  std::uint64_t islands_removed_total = 0;
  std::uint64_t islands_no_seed = 0;
  std::uint64_t native_skipped = 0;
  std::uint64_t write_failures = 0;    // (daemon)
  std::uint64_t settings_applied = 0;  // (daemon)
  std::uint64_t resets = 0;            // (daemon)

  bool services = false;  // (daemon) the service host runs: the four counts below are reported
  std::uint64_t service_requests = 0;
  std::uint64_t service_failures = 0;
  std::uint64_t maps_saved = 0;
  std::uint64_t service_undecodable = 0;

  // Everything the daemon's stages and readers dropped: clouds, poses, scans, windows.
  std::uint64_t Dropped() const noexcept;
};

// What WriteDiagnostics reads besides the samples. References, valid for the call.
struct DiagnosticsSources {
  const PipelineConfig* config = nullptr;
  const ModelIdentity* model = nullptr;
  const input::SweepAssembler* assembler = nullptr;        // clouds, sweeps, points, rejections
  const input::JointStateCounters* joints = nullptr;       // with the moving self filter
  const input::TransformBufferCounters* tf = nullptr;      // tf.enabled, else nullptr
  const char* kernel_variant = "";
};

struct DiagnosticsVerdict {
  bool ok = false;       // no problem: level OK, else WARN
  double rate_hz = 0.0;  // risk maps per second over the period
  std::uint8_t level() const noexcept;
};

// The writer's capacities for `config` and `model`: every key WriteDiagnostics writes (per sensor,
// one per cloud rejection reason; one per TF rejection reason), keys for the sensors' names and
// the longest reason, values for the model's identity, the native topic and the kernel variant,
// the message for every problem of every sensor and input topic. Allocates nothing itself.
output::DiagnosticsWriter::Limits DiagnosticsLimits(const PipelineConfig& config,
                                                    const ModelIdentity& model);

// Sensor s's cloud rejections (decoder reasons, frame mismatches, missing transforms).
std::uint64_t CloudsRejected(const input::SweepAssembler& assembler, std::size_t s) noexcept;

// Begins a status on *writer and writes the period's keys, then its problems, worst first (no
// risk map; silent inputs; a pose clock jump; rejected and undecodable clouds; sensors waiting for
// their T_base_sensor; sweeps forced early (replay); TF, pose and joint-state problems; undecodable
// service requests (daemon)), or, with none, the OK message. The caller finishes the status.
DiagnosticsVerdict WriteDiagnostics(const DiagnosticsSources& sources, const DiagnosticsSample& now,
                                    const DiagnosticsSample& before,
                                    output::DiagnosticsWriter* writer) noexcept;

}  // namespace voxtrav::pipeline
