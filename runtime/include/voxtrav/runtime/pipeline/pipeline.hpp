// Pipeline: the voxtrav daemon's stages on their threads, from DDS scans and poses to published
// risk maps.
//
// Theory of operation
//   thread            owns                                   hands off through
//   dds-take (1/topic) the Subscriber's DataReader           Subscriber SlotRing (drop oldest)
//   assemble          PoseBuffer, TransformBuffer,           SlotRing<Scan>   scans_   (drop oldest)
//                     SweepAssembler
//   map               OccupancyMap, WindowExtractor           SlotRing<Window> windows_ (drop oldest)
//   infer             Network, Postprocessor (fusion,        DDS: risk PointCloud2 (reliable, keep
//                     islands), RiskEncoder, both messages   last 1) + native RiskMap (data sharing)
//   diagnostics       DiagnosticArray, Publisher              DDS + one log line, every
//                                                            diagnostics_period_s
//
//   - DDS threads only take samples into preallocated ring slots and post a semaphore; they never
//     decode, lock or wait on the pipeline.
//   - assemble drains the pose ring into the PoseBuffer and the /tf and /tf_static rings into the
//     TransformBuffer (tf.enabled; with pose.source tf the /tf chain odom -> ... -> base feeds the
//     PoseBuffer, input/tf_decoder.hpp), decodes at most one pending cloud per sensor (a sensor's
//     next cloud waits in its ring, where drop-oldest applies), places each through the TF tree,
//     deskews and merges a sweep into the scans_ write slot (SweepAssembler) and publishes it.
//   - map takes every scan in order (Acquire), integrates it and extracts the window at the
//     scan's base pose into the windows_ write slot.
//   - infer always takes the NEWEST window (AcquireNewest; older ones are skipped and counted),
//     runs the network into a RiskFrame, post-processes it (temporal fusion, island removal) and
//     publishes the risk cloud and the native risk map.
//   - Every ring is a wait-free SPSC SlotRing (dds/slot_ring.hpp) of slots allocated and sized at
//     Create (Plan); when a consumer falls behind, the producer drops the oldest pending item and
//     counts it. Consumers sleep on a POSIX semaphore posted after each Publish (bounded waits so
//     Stop() is noticed), so no stage thread ever takes a lock shared with another.
//   - diagnostics reads every counter into a DiagnosticsSample and writes the report with one pure
//     function shared with the replay (src/pipeline/diagnostics_report.hpp).
//   - No thread of the process allocates after its set-up (tests/runtime/pipeline/
//     daemon_no_alloc_test.sh, over the whole daemon); the diagnostics thread formats into
//     buffers it planned once.
//   Code: this class wires (src/pipeline/pipeline.cpp); the loops of the threads above are
//   src/pipeline/stage_threads.cpp, their shared state src/pipeline/pipeline_impl.hpp.
//
// Control while running: reset, snapshot, reload (the daemon's services and SIGHUP)
//   Requests come from non-real-time threads (the vt-service thread of the ROS 2 services,
//   pipeline/service_host.hpp; the main thread for a reload) and never make a stage thread
//   allocate, lock or wait: each request is a generation number in an atomic that the owning
//   stage thread compares at the top of its loop, a safe point between two items (these loops
//   wake at least every 50 ms), and acknowledges by storing the generation it applied (release).
//   - Reset(): the map thread clears the OccupancyMap (O(pool), a few ms for 40 MiB) and starts a
//     new map epoch; scans carry the reset generation requested when they were assembled and
//     windows the map epoch they were cut in. The map thread drops scans assembled before its last
//     reset (counted in scans_before_reset); the infer thread, once it sees the map's
//     acknowledgement, forgets the fused risk, drops windows of older epochs (counted in
//     windows_before_reset) and acknowledges. A scan or window of a newer generation than its
//     consumer applied (the request came between the consumer's safe point and its take) makes
//     the consumer apply the reset before using it (pipeline_steps.hpp AdmitEpoch), so nothing
//     from before a reset meets anything after it. The caller polls the acknowledgement (2 ms
//     steps) up to its timeout.
//   - The services (service_host.hpp) start after the stage threads run, so a request never
//     meets a half-started pipeline.
//   - Snapshot(): the map thread captures the map into a MapSnapshot and the infer thread the last
//     published risk frame into a RiskSnapshot (snapshot.hpp; both planned at Create when services
//     are enabled, so capturing never allocates: one pass over the used bricks, a copy of one
//     frame). After both acknowledgements the caller owns both snapshots until its next
//     Snapshot(): the stage threads write them only when a new generation is requested. Encoding
//     and file I/O then run on the caller's thread.
//   - ApplySettings(): fusion and island settings and the diagnostics period (RuntimeSettings, a
//     trivially copyable value) go through wait-free SlotRings (newest wins) to the infer and
//     diagnostics threads, which apply them at their next loop; the infer thread reports what it
//     runs (fusion_active, islands_active, settings_applied).
//
// Load -> Plan -> Run: Create() validates the configuration, loads the model (InferenceStage) and
// plans every buffer, ring, map and network (allocates); Start() creates DDS entities and threads;
// Stop() joins them. Thread-safety: Create/Start/Stop from one control thread; counters from any;
// Reset/Snapshot from one thread at a time each, ApplySettings from one thread at a time.
#pragma once

#include <semaphore.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/latency.hpp"
#include "voxtrav/runtime/input/scan_assembly.hpp"
#include "voxtrav/runtime/pipeline/snapshot.hpp"
#include "voxtrav/runtime/pipeline/stages.hpp"

namespace voxtrav::pipeline {

// Latency of each stage (compute time unless noted), recorded by the stage threads.
enum class Stage : std::uint8_t {
  kAssembleWait = 0,  // first cloud taken from DDS -> sweep assembled (waits for sensors, poses)
  kAssemble,          // deskew + merge
  kMap,               // integrate + window
  kInference,         // network
  kPostprocess,       // fusion + island removal + writing both messages
  kPublish,           // DataWriter::write of the risk cloud and the native risk map
  kEndToEnd,          // risk cloud stamp (newest pose of the sweep) -> written, wall clock
  kCount
};
const char* StageName(Stage s) noexcept;

// Counters the diagnostics report; relaxed atomics written by the stage threads.
struct PipelineCounters {
  std::atomic<std::uint64_t> inputs_dropped{0};    // clouds + poses dropped by the DDS rings
  std::atomic<std::uint64_t> scans_dropped{0};     // mirrored from the rings
  std::atomic<std::uint64_t> windows_skipped{0};
  std::atomic<std::uint64_t> map_errors{0};
  std::atomic<std::uint64_t> inference_errors{0};
  std::atomic<std::uint64_t> risk_maps{0};           // published
  std::atomic<std::uint64_t> last_window_voxels{0};
  std::atomic<std::uint64_t> last_output_voxels{0};
  std::atomic<std::uint64_t> map_bricks_used{0};
  std::atomic<std::uint64_t> map_bricks_evicted{0};
  std::atomic<std::uint64_t> map_bricks_dropped{0};
  std::atomic<std::uint64_t> pose_rejected{0};      // pose messages the PoseBuffer refused
  std::atomic<std::uint64_t> pose_received{0};
  std::atomic<std::uint64_t> pose_clock_jumps{0};   // pose time went back: history cleared
  std::atomic<std::uint64_t> native_skipped{0};     // frames too large for a RiskMap (cloud sent)
  std::atomic<std::uint64_t> write_failures{0};     // DataWriter::write refused (both topics)
  std::atomic<std::uint64_t> fusion_overflow{0};    // voxels passed through unfused
  std::atomic<std::uint64_t> islands_removed{0};    // voxels set to risk 1 (total)
  std::atomic<std::uint64_t> islands_no_seed{0};    // frames left unfiltered: no footprint seed
  std::atomic<std::uint64_t> last_removed{0};       // in the latest frame
  // MonotonicNs of the latest cloud taken / pose accepted: silence detection in the
  // diagnostics (a rejected pose does not count as one).
  std::array<std::atomic<std::int64_t>, kMaxSensors> last_cloud_ns{};
  std::atomic<std::int64_t> last_pose_ns{0};
  // Control (see the header comment).
  std::atomic<std::uint64_t> resets{0};                // acknowledged by both threads
  std::atomic<std::uint64_t> windows_before_reset{0};  // cut before a reset, not published
  std::atomic<std::uint64_t> scans_before_reset{0};    // assembled before a reset, not mapped
  std::atomic<std::uint64_t> settings_applied{0};      // RuntimeSettings taken by the infer thread
  std::atomic<bool> fusion_active{false};              // what the infer thread runs
  std::atomic<bool> islands_active{false};
};

// What a configuration reload may change while the daemon runs (everything else needs a restart,
// config_reload.hpp). Trivially copyable (handed to stage threads through SlotRings).
struct RuntimeSettings {
  postprocess::FusionConfig fusion;   // enabled and the tunables; capacity is ignored (planned at Create)
  postprocess::IslandConfig islands;
  double diagnostics_period_s = 1.0;
};
RuntimeSettings RuntimeSettingsOf(const PipelineConfig& config) noexcept;

class Pipeline {
 public:
  // Load + Plan (no DDS yet): validates `config`, loads the model, plans every buffer. The model
  // error names the file and what is wrong with it.
  static Status Create(const PipelineConfig& config, std::unique_ptr<Pipeline>* out);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  // Creates the participant, subscribers and publishers and starts the threads.
  Status Start();
  // Stops and joins every thread. Idempotent.
  void Stop();

  // Clears the occupancy map and the fused risk at the stage threads' next safe points and waits
  // (polling) up to `timeout` for both acknowledgements; *bricks_cleared (may be null) gets the
  // map bricks freed. kUnavailable if not running or not acknowledged in time (the reset is then
  // still applied when the threads get to it). Never allocates; blocks only the caller.
  Status Reset(std::chrono::milliseconds timeout, std::uint64_t* bricks_cleared = nullptr);

  // Has the map thread capture the map and the infer thread the last published risk frame, and
  // waits up to `timeout` for both. *risk_valid: whether a risk frame was published since start or
  // the last reset (*risk is empty otherwise). The snapshots are the caller's, unchanged, until its
  // next Snapshot(). kUnsupported when services are disabled (nothing planned), kUnavailable if
  // not running or not acknowledged in time, the map capture's error (kBudgetExceeded) otherwise.
  // Never allocates; blocks only the caller.
  Status Snapshot(std::chrono::milliseconds timeout, const MapSnapshot** map,
                  const RiskSnapshot** risk, bool* risk_valid);

  // Hands `settings` to the infer and diagnostics threads (applied at their next loop, newest
  // wins). kUnsupported, nothing handed over, for fusion on when it was off at Create (its table
  // is not planned). Never allocates or blocks.
  Status ApplySettings(const RuntimeSettings& settings) noexcept;
  bool fusion_planned() const noexcept;

  // The configuration as created (ApplySettings does not change it; the diagnostics and
  // counters() show what runs).
  const PipelineConfig& config() const noexcept { return config_; }
  const ModelIdentity& model() const noexcept { return inference_->identity(); }
  // The risk channels' names ("risk", or "risk_<meaning>_<c>"), as in the risk cloud's fields.
  const std::vector<std::string>& channel_names() const noexcept {
    return inference_->channel_names();
  }
  const PipelineCounters& counters() const noexcept { return counters_; }
  // The planned scan assembler: resolved extrinsics T_base_sensor, the self filter. Read-only.
  const input::SweepAssembler& assembler() const noexcept { return assembler_; }
  std::size_t map_brick_capacity() const noexcept { return map_stage_.map().brick_capacity(); }
  std::size_t map_memory_bytes() const noexcept { return map_stage_.map().memory_bytes(); }
  std::size_t network_planned_bytes() const noexcept {
    return inference_->network().planned_bytes();
  }

  struct Impl;

 private:
  Pipeline();

  PipelineConfig config_;
  input::SweepAssembler assembler_;
  MapStage map_stage_;
  std::unique_ptr<InferenceStage> inference_;
  PipelineCounters counters_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxtrav::pipeline
