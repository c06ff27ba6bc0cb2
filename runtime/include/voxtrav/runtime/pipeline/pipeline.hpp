// Pipeline: the voxtrav daemon's stages on their threads, from DDS scans and poses to published
// risk maps.
//
// Theory of operation
//   thread            owns                                   hands off through
//   dds-take (1/topic) the Subscriber's DataReader           Subscriber SlotRing (drop oldest)
//   assemble          PoseBuffer, PoseDecoder, SweepAssembler SlotRing<Scan>   scans_   (drop oldest)
//   map               OccupancyMap, WindowExtractor           SlotRing<Window> windows_ (drop oldest)
//   infer             Network, RiskOutputStage (fusion,      DDS: risk PointCloud2 (reliable, keep
//                     islands), both risk messages           last 1) + native RiskMap (data sharing)
//   diagnostics       DiagnosticArray, Publisher              DDS + one log line, every
//                                                            diagnostics_period_s
//
//   - DDS threads only take samples into preallocated ring slots and post a semaphore; they never
//     decode, lock or wait on the pipeline.
//   - assemble drains the pose ring into the PoseBuffer, decodes at most one pending cloud per
//     sensor (a sensor's next cloud waits in its ring, where drop-oldest applies), deskews and
//     merges a sweep into the scans_ write slot (SweepAssembler) and publishes it.
//   - map takes every scan in order (Acquire), integrates it and extracts the window at the
//     scan's base pose into the windows_ write slot.
//   - infer always takes the NEWEST window (AcquireNewest; older ones are skipped and counted),
//     runs the network into a RiskFrame, post-processes it (temporal fusion, island removal) and
//     publishes the risk cloud and the native risk map.
//   - Every ring is a wait-free SPSC SlotRing (sync/slot_ring.hpp) of slots allocated and sized at
//     Start (Plan); when a consumer falls behind, the producer drops the oldest pending item and
//     counts it. Consumers sleep on a POSIX semaphore posted after each Publish (bounded waits so
//     Stop() is noticed), so no stage thread ever takes a lock shared with another.
//   - The assemble, map and infer loops never allocate (tests/runtime/pipeline proves the stage
//     code with the counting allocator); the diagnostics thread formats strings and allocates,
//     once per period, on its own thread.
//
// Load -> Plan -> Run: Create() validates the configuration, loads the model (InferenceStage) and
// plans every buffer, ring, map and network (allocates); Start() creates DDS entities and threads;
// Stop() joins them. Thread-safety: Create/Start/Stop from one control thread; counters from any.
#pragma once

#include <semaphore.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/dds/participant.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/latency.hpp"
#include "voxtrav/runtime/pipeline/risk_output.hpp"
#include "voxtrav/runtime/pipeline/scan_assembly.hpp"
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
};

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

  const PipelineConfig& config() const noexcept { return config_; }
  const ModelIdentity& model() const noexcept { return inference_->identity(); }
  const PipelineCounters& counters() const noexcept { return counters_; }
  // The planned scan assembler: resolved extrinsics T_base_sensor, the self filter. Read-only.
  const SweepAssembler& assembler() const noexcept { return assembler_; }
  std::size_t map_brick_capacity() const noexcept { return map_stage_.map().brick_capacity(); }
  std::size_t map_memory_bytes() const noexcept { return map_stage_.map().memory_bytes(); }
  std::size_t network_planned_bytes() const noexcept {
    return inference_->network().planned_bytes();
  }

  struct Impl;

 private:
  Pipeline();

  PipelineConfig config_;
  SweepAssembler assembler_;
  MapStage map_stage_;
  std::unique_ptr<InferenceStage> inference_;
  PipelineCounters counters_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxtrav::pipeline
