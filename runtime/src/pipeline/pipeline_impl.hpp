// Pipeline::Impl: what the daemon's stage threads share (rings, buffers, DDS endpoints, control
// generations), and the threads' bodies. Internal to runtime/src/pipeline (not installed):
// pipeline.cpp creates, wires and stops it; stage_threads.cpp holds the loops.
//
// Ownership and threads: created by Pipeline::Create (every buffer planned there), DDS endpoints
// added by Start on the main thread before any stage thread runs, destroyed with the Pipeline after
// Stop joined the threads. Each buffer below is written by one stage thread only (its comment, or
// pipeline.hpp's thread table, says which); the rings hand items between threads.
#pragma once

#include <semaphore.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "diagnostics_report.hpp"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "pipeline_steps.hpp"
#include "sensor_msgs/msg/JointStatePubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "service_host.hpp"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/dds/publisher.hpp"
#include "voxtrav/dds/slot_ring.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav/runtime/input/joint_state_buffer.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/input/transform_buffer.hpp"
#include "voxtrav/runtime/pipeline/pipeline.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace voxtrav::pipeline {

using CloudSub = dds::Subscriber<sensor_msgs::msg::PointCloud2PubSubType>;
using OdomSub = dds::Subscriber<nav_msgs::msg::OdometryPubSubType>;
using TfSub = dds::Subscriber<tf2_msgs::msg::TFMessagePubSubType>;
using JointSub = dds::Subscriber<sensor_msgs::msg::JointStatePubSubType>;
using CloudPub = dds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>;
using DiagPub = dds::Publisher<diagnostic_msgs::msg::DiagnosticArrayPubSubType>;
using RiskMapPub = dds::Publisher<voxtrav_msgs::msg::RiskMapPubSubType>;

struct Pipeline::Impl {
  // Plans every ring slot (allocates); the first failure is left in *status.
  Impl(std::size_t scan_ring, std::size_t window_ring, std::size_t max_rays, Status* status)
      : scans(scan_ring,
              [&](input::Scan& slot) {
                if (status->ok()) *status = slot.Plan(max_rays);
              }),
        windows(window_ring, [&](Window& slot) {
          if (status->ok()) *status = slot.Plan();
        }) {}

  dds::SlotRing<input::Scan> scans;
  dds::SlotRing<Window> windows;
  sem_t scans_sem{};
  sem_t windows_sem{};

  input::PoseBuffer poses;
  input::TransformBuffer tf;  // planned when config.tf.enabled
  input::JointStateBuffer joints;  // planned when the assembler has the moving self filter
  postprocess::RiskFrame frame;
  RiskOutputs output;
  sensor_msgs::msg::PointCloud2 risk_msg;
  voxtrav_msgs::msg::RiskMap risk_map;
  std::array<LatencyHistogram, kStageCount> latency;

  std::unique_ptr<dds::Participant> participant;
  std::vector<std::unique_ptr<CloudSub>> cloud_subs;
  std::unique_ptr<OdomSub> odom_sub;        // pose.source odom
  std::unique_ptr<TfSub> tf_sub;            // tf.enabled: /tf (and the pose for pose.source tf)
  std::unique_ptr<TfSub> tf_static_sub;     // tf.enabled: /tf_static
  std::unique_ptr<JointSub> joint_sub;      // the moving self filter: robot.joint_states_topic
  std::unique_ptr<CloudPub> risk_pub;
  std::unique_ptr<RiskMapPub> risk_map_pub;
  std::unique_ptr<DiagPub> diag_pub;

  std::atomic<bool> running{false};
  std::thread assemble_thread, map_thread, infer_thread, diag_thread;
  sem_t diag_sem{};  // posted by Stop() to end the diagnostics wait early

  // Control (pipeline.hpp): generations requested by Reset()/Snapshot() and acknowledged by the
  // map and infer threads. The snapshot buffers and the fields below them are written by their
  // stage thread before its release store of the acknowledgement and read by the requester after
  // its acquire load of it.
  std::atomic<std::uint64_t> reset_requested{0};
  std::atomic<std::uint64_t> map_reset_done{0};
  std::atomic<std::uint64_t> fusion_reset_done{0};
  std::uint64_t reset_bricks = 0;  // map thread: bricks the last reset freed
  std::atomic<std::uint64_t> snapshot_requested{0};
  std::atomic<std::uint64_t> map_snapshot_done{0};
  std::atomic<std::uint64_t> risk_snapshot_done{0};
  bool snapshots_planned = false;
  MapSnapshot map_snapshot;
  Status map_snapshot_status;      // map thread: the last capture's result
  RiskSnapshot risk_snapshot;
  bool risk_snapshot_valid = false;  // infer thread: a published frame was captured
  // Main thread -> infer / diagnostics threads (newest wins).
  dds::SlotRing<RuntimeSettings> infer_settings{1};
  dds::SlotRing<RuntimeSettings> diag_settings{1};

  // Owned by the main thread (created in Start after the stage threads, destroyed with Impl);
  // vt-diag reads its counters through `services_live`, published once Create succeeded.
  std::unique_ptr<ServiceHost> services;
  std::atomic<const ServiceHost*> services_live{nullptr};

  // The stage threads' bodies (stage_threads.cpp), each run by one thread from Start until Stop
  // clears `running`. Members of the nested class, so they reach the Pipeline's stages.
  static void AssembleLoop(Pipeline* self, Impl& m);    // poses + clouds -> scans
  static void MapLoop(Pipeline* self, Impl& m);         // scans -> windows
  static void InferLoop(Pipeline* self, Impl& m);       // newest window -> risk cloud -> DDS
  static void DiagnosticsLoop(Pipeline* self, Impl& m); // DiagnosticArray + log line each period
  // The diagnostics thread's reading of every counter into *out (diagnostics_report.hpp); takes
  // (and resets) the stage latencies. An input silent since ever counts from started_ns.
  static void Sample(const Pipeline& self, Impl& m, std::int64_t started_ns,
                     DiagnosticsSample* out) noexcept;
};

}  // namespace voxtrav::pipeline
