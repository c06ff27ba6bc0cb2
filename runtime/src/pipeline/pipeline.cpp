#include "voxtrav/runtime/pipeline/pipeline.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <thread>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "voxtrav/runtime/output/diagnostics_writer.hpp"
#include "pipeline_steps.hpp"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "sensor_msgs/msg/JointStatePubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "service_host.hpp"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/dds/publisher.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav/runtime/input/joint_state_buffer.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/input/pose_decoders.hpp"
#include "voxtrav/runtime/input/tf_decoder.hpp"
#include "voxtrav/runtime/input/transform_buffer.hpp"
#include "voxtrav/dds/slot_ring.hpp"

namespace voxtrav::pipeline {

namespace {

using CloudSub = dds::Subscriber<sensor_msgs::msg::PointCloud2PubSubType>;
using OdomSub = dds::Subscriber<nav_msgs::msg::OdometryPubSubType>;
using TfSub = dds::Subscriber<tf2_msgs::msg::TFMessagePubSubType>;
using JointSub = dds::Subscriber<sensor_msgs::msg::JointStatePubSubType>;
using CloudPub = dds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>;
using DiagPub = dds::Publisher<diagnostic_msgs::msg::DiagnosticArrayPubSubType>;
using RiskMapPub = dds::Publisher<voxtrav_msgs::msg::RiskMapPubSubType>;

constexpr std::size_t kStages = static_cast<std::size_t>(Stage::kCount);
// An input with nothing for this long is reported silent in the diagnostics (WARN).
constexpr double kSilentAfterS = 1.0;
// How often Reset() / Snapshot() look for the stage threads' acknowledgement.
constexpr auto kAckPoll = std::chrono::milliseconds(2);

// Polls until `done` reaches `generation` or `timeout` passes.
bool WaitAcknowledged(const std::atomic<std::uint64_t>& done, std::uint64_t generation,
                      std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (done.load(std::memory_order_acquire) < generation) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(kAckPoll);
  }
  return true;
}

}  // namespace

RuntimeSettings RuntimeSettingsOf(const PipelineConfig& config) noexcept {
  RuntimeSettings s;
  s.fusion = config.fusion;
  s.islands = config.islands;
  s.diagnostics_period_s = config.diagnostics_period_s;
  return s;
}

const char* StageName(Stage s) noexcept {
  switch (s) {
    case Stage::kAssembleWait: return "assemble_wait";
    case Stage::kAssemble: return "assemble";
    case Stage::kMap: return "map";
    case Stage::kInference: return "inference";
    case Stage::kPostprocess: return "postprocess";
    case Stage::kPublish: return "publish";
    case Stage::kEndToEnd: return "end_to_end";
    case Stage::kCount: break;
  }
  return "unknown";
}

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
  std::array<LatencyHistogram, kStages> latency;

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
};

Pipeline::Pipeline() = default;

Pipeline::~Pipeline() {
  Stop();
  if (impl_) {
    sem_destroy(&impl_->scans_sem);
    sem_destroy(&impl_->windows_sem);
    sem_destroy(&impl_->diag_sem);
  }
}

Status Pipeline::Create(const PipelineConfig& config, std::unique_ptr<Pipeline>* out) {
  VOXTRAV_RETURN_IF_ERROR(config.Validate());
  std::unique_ptr<Pipeline> p(new Pipeline());
  p->config_ = config;
  VOXTRAV_RETURN_IF_ERROR(InferenceStage::Load(config, &p->inference_));
  VOXTRAV_RETURN_IF_ERROR(p->assembler_.Plan(config.Sweep()));
  if (!p->assembler_.robot_warning().empty()) {
    spdlog::warn("voxtrav: robot model: {}", p->assembler_.robot_warning());
  }
  VOXTRAV_RETURN_IF_ERROR(p->map_stage_.Plan(config));
  Status planned;
  p->impl_ = std::make_unique<Impl>(config.scan_ring, config.window_ring,
                                    p->assembler_.max_rays(), &planned);
  Impl& m = *p->impl_;
  sem_init(&m.scans_sem, 0, 0);
  sem_init(&m.windows_sem, 0, 0);
  sem_init(&m.diag_sem, 0, 0);
  VOXTRAV_RETURN_IF_ERROR(planned);
  VOXTRAV_RETURN_IF_ERROR(PlanInputs(config, p->assembler_, &m.poses, &m.tf, &m.joints));
  VOXTRAV_RETURN_IF_ERROR(
      PlanOutputs(config, *p->inference_, &m.frame, &m.output, &m.risk_msg, &m.risk_map));
  if (config.services.enabled) {
    VOXTRAV_RETURN_IF_ERROR(m.map_snapshot.Plan(p->map_stage_.map().brick_capacity()));
    VOXTRAV_RETURN_IF_ERROR(m.risk_snapshot.Plan(InferenceStage::kMaxOutputVoxels,
                                                 static_cast<int>(p->inference_->channel_names().size())));
    m.snapshots_planned = true;
  }
  p->counters_.fusion_active.store(m.output.post.fusion_enabled(), std::memory_order_relaxed);
  p->counters_.islands_active.store(m.output.post.islands_enabled(), std::memory_order_relaxed);
  *out = std::move(p);
  return Status::Ok();
}

Status Pipeline::Start() {
  Impl& m = *impl_;
  dds::ParticipantOptions po;
  po.name = "voxtrav";
  po.domain_id = config_.dds_domain;
  po.profile_file = config_.dds_profile_file;
  VOXTRAV_RETURN_IF_ERROR(dds::ParseTransport(config_.dds_transport, &po.transport));
  VOXTRAV_RETURN_IF_ERROR(dds::Participant::Create(po, &m.participant));

  for (std::size_t s = 0; s < config_.sensors.size(); ++s) {
    const SensorConfig& sc = config_.sensors[s];
    dds::SubscriberOptions so;
    so.ring_capacity = config_.cloud_ring;
    so.thread_name = "take-" + sc.name;
    std::unique_ptr<CloudSub> sub;
    VOXTRAV_RETURN_IF_ERROR(CloudSub::Create(
        *m.participant, sc.topic, dds::QosKind::kSensorData, so,
        [&sc](sensor_msgs::msg::PointCloud2& msg) { ReserveCloud(sc, &msg); }, &sub));
    m.cloud_subs.push_back(std::move(sub));
  }
  dds::SubscriberOptions pso;
  pso.ring_capacity = config_.pose_ring;
  pso.thread_name = "take-pose";
  if (config_.pose_source == PoseSource::kOdometry) {
    VOXTRAV_RETURN_IF_ERROR(OdomSub::Create(
        *m.participant, config_.pose_topic, dds::QosKind::kSensorData, pso,
        [](nav_msgs::msg::Odometry& msg) { ReserveOdometry(&msg); }, &m.odom_sub));
  }
  if (config_.tf.enabled) {
    const auto reserve = [](tf2_msgs::msg::TFMessage& msg) { ReserveTf(&msg); };
    dds::SubscriberOptions tso;
    tso.ring_capacity = config_.pose_ring;
    tso.thread_name = "take-tf";
    VOXTRAV_RETURN_IF_ERROR(TfSub::Create(*m.participant, config_.tf.topic,
                                          dds::QosKind::kSensorData, tso, reserve, &m.tf_sub));
    // As deep as the reader's history: /tf_static is sent once (a drop would lose a mount for
    // good), and late-joiner delivery hands over every static publisher's sample at once.
    tso.ring_capacity = dds::kStaticReaderDepth;
    tso.thread_name = "take-tf-static";
    VOXTRAV_RETURN_IF_ERROR(TfSub::Create(*m.participant, config_.tf.static_topic,
                                          dds::QosKind::kStaticTransforms, tso, reserve,
                                          &m.tf_static_sub));
  }
  if (assembler_.moving_self_filter_active()) {
    dds::SubscriberOptions jso;
    jso.ring_capacity = config_.pose_ring;
    jso.thread_name = "take-joints";
    VOXTRAV_RETURN_IF_ERROR(JointSub::Create(
        *m.participant, config_.robot.joint_states_topic, dds::QosKind::kSensorData, jso,
        [](sensor_msgs::msg::JointState& msg) { ReserveJointState(&msg); }, &m.joint_sub));
  }
  VOXTRAV_RETURN_IF_ERROR(
      CloudPub::Create(*m.participant, config_.risk_topic, dds::QosKind::kReliable, &m.risk_pub));
  if (!config_.native_risk_topic.empty()) {
    VOXTRAV_RETURN_IF_ERROR(RiskMapPub::Create(*m.participant, config_.native_risk_topic,
                                               dds::QosKind::kSharedLatest, &m.risk_map_pub));
  }
  VOXTRAV_RETURN_IF_ERROR(DiagPub::Create(*m.participant, config_.diagnostics_topic,
                                          dds::QosKind::kReliable, &m.diag_pub));

  m.running.store(true, std::memory_order_release);
  Pipeline* self = this;

  // --- assemble: poses + clouds -> scans ---------------------------------------------------------
  m.assemble_thread = std::thread([self, &m] {
    pthread_setname_np(pthread_self(), "vt-assemble");
    input::SweepAssembler& as = self->assembler_;
    PipelineCounters& ctr = self->counters_;
    const std::size_t ns = as.sensor_count();
    const input::TransformBuffer* tf = self->config_.tf.enabled ? &m.tf : nullptr;
    // pose.source tf: T_odom_base from the tree into the pose buffer (tf_decoder.hpp).
    input::TfPoseFeed feed;
    feed.odom = m.tf.Find(self->config_.odom_frame);
    feed.base = m.tf.Find(self->config_.base_frame);
    feed.poses = &m.poses;
    const input::TfPoseFeed* pose_feed =
        self->config_.pose_source == PoseSource::kTf ? &feed : nullptr;
    while (m.running.load(std::memory_order_acquire)) {
      bool progress = false;
      // Each input ring at most its capacity per pass (what arrives meanwhile waits a pass), so
      // a fast publisher cannot hold the loop: clouds and sweeps are served every pass.
      if (m.odom_sub) {
        progress |= DrainBounded(*m.odom_sub, m.odom_sub->capacity(), [&](auto& smp) {
          ctr.pose_received.fetch_add(1, std::memory_order_relaxed);
          if (input::PoseDecoder::Decode(smp.msg, &m.poses).ok()) {
            ctr.last_pose_ns.store(smp.receive_mono_ns, std::memory_order_relaxed);
          } else {
            ctr.pose_rejected.fetch_add(1, std::memory_order_relaxed);
          }
        }) != 0;
      }
      if (m.tf_sub) {
        // A bad transform is counted by the buffer (by reason) and skipped, never fatal.
        input::TfDecodeStats st;
        progress |= DrainBounded(*m.tf_sub, m.tf_sub->capacity(), [&](auto& smp) {
          (void)input::DecodeTf(smp.msg, input::LinkKind::kDynamic, &m.tf, pose_feed, &st).ok();
          ctr.pose_received.fetch_add(st.poses + st.pose_failures, std::memory_order_relaxed);
          ctr.pose_rejected.fetch_add(st.pose_failures, std::memory_order_relaxed);
          if (st.poses != 0) ctr.last_pose_ns.store(smp.receive_mono_ns, std::memory_order_relaxed);
        }) != 0;
        progress |= DrainBounded(*m.tf_static_sub, m.tf_static_sub->capacity(), [&](auto& smp) {
          (void)input::DecodeTf(smp.msg, input::LinkKind::kStatic, &m.tf, nullptr, &st).ok();
        }) != 0;
      }
      if (m.joint_sub) {
        // A rejected message is counted by the buffer (by reason), never fatal.
        progress |= DrainBounded(*m.joint_sub, m.joint_sub->capacity(), [&](auto& smp) {
          (void)m.joints.Insert(smp.msg).ok();
        }) != 0;
      }
      for (std::size_t s = 0; s < ns; ++s) {
        if (as.pending(s)) continue;
        if (auto* smp = m.cloud_subs[s]->Acquire()) {
          ctr.last_cloud_ns[s].store(smp->receive_mono_ns, std::memory_order_relaxed);
          // A rejected cloud is counted by its decoder (reason) or the assembler (frame).
          (void)as.Offer(s, smp->msg, smp->receive_mono_ns).ok();
          m.cloud_subs[s]->Release();
          progress = true;
        }
      }
      ctr.pose_clock_jumps.store(m.poses.counters().clock_jumps.load(std::memory_order_relaxed),
                                 std::memory_order_relaxed);
      const std::int64_t t0 = MonotonicNs();
      input::Scan& slot = m.scans.write_slot();
      if (as.TryAssemble(MonotonicNs(), m.poses, &slot, tf, m.joint_sub ? &m.joints : nullptr)) {
        slot.reset_epoch = m.reset_requested.load(std::memory_order_acquire);
        m.latency[static_cast<std::size_t>(Stage::kAssemble)].Record(MonotonicNs() - t0);
        m.latency[static_cast<std::size_t>(Stage::kAssembleWait)].Record(slot.assembled_ns -
                                                                        slot.first_receive_ns);
        m.scans.Publish();
        ctr.scans_dropped.store(m.scans.dropped(), std::memory_order_relaxed);
        sem_post(&m.scans_sem);
        progress = true;
      }
      if (progress) continue;
      std::uint64_t in_dropped = m.odom_sub ? m.odom_sub->dropped() : 0;
      if (m.tf_sub) in_dropped += m.tf_sub->dropped() + m.tf_static_sub->dropped();
      if (m.joint_sub) in_dropped += m.joint_sub->dropped();
      for (std::size_t s = 0; s < ns; ++s) in_dropped += m.cloud_subs[s]->dropped();
      ctr.inputs_dropped.store(in_dropped, std::memory_order_relaxed);
      // Nothing to do: sleep until a cloud (or, with clouds pending, a pose) may have arrived.
      bool any_pending = false;
      for (std::size_t s = 0; s < ns; ++s) any_pending = any_pending || as.pending(s);
      const auto wait = std::chrono::milliseconds(any_pending ? 1 : 5);
      if (any_pending && m.odom_sub) {
        m.odom_sub->WaitForData(wait);
      } else if (any_pending) {
        m.tf_sub->WaitForData(wait);
      } else {
        m.cloud_subs[0]->WaitForData(wait);
      }
    }
  });

  // --- map: scans -> windows ------------------------------------------------------------------------
  m.map_thread = std::thread([self, &m] {
    pthread_setname_np(pthread_self(), "vt-map");
    PipelineCounters& ctr = self->counters_;
    std::uint64_t map_epoch = 0;  // resets applied by this thread
    // A reset requested since the last one applied (pipeline.hpp): clears the map, acknowledges.
    const auto apply_reset = [&] {
      const std::uint64_t g = m.reset_requested.load(std::memory_order_acquire);
      if (g == map_epoch) return;
      m.reset_bricks = self->map_stage_.map().bricks_used();
      self->map_stage_.ClearMap();
      ctr.map_bricks_used.store(0, std::memory_order_relaxed);
      map_epoch = g;
      m.map_reset_done.store(g, std::memory_order_release);
    };
    while (m.running.load(std::memory_order_acquire)) {
      // Safe point (no scan in hand): control requests (pipeline.hpp).
      apply_reset();
      if (const std::uint64_t g = m.snapshot_requested.load(std::memory_order_acquire);
          g != m.map_snapshot_done.load(std::memory_order_relaxed)) {
        m.map_snapshot_status = m.map_snapshot.Capture(self->map_stage_.map());
        m.map_snapshot_done.store(g, std::memory_order_release);
      }
      const input::Scan* scan = m.scans.Acquire();
      if (scan == nullptr) {
        WaitNs(&m.scans_sem, 50000000);
        continue;
      }
      const EpochAdmission scan_admission = AdmitEpoch(scan->reset_epoch, map_epoch);
      if (scan_admission == EpochAdmission::kBeforeReset) {
        ctr.scans_before_reset.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      if (scan_admission == EpochAdmission::kAfterReset) apply_reset();
      const std::int64_t t0 = MonotonicNs();
      Window& w = m.windows.write_slot();
      const Status s = self->map_stage_.Run(*scan, &w);
      const map::ScanStats& st = self->map_stage_.last_stats();
      ctr.map_bricks_used.store(self->map_stage_.map().bricks_used(), std::memory_order_relaxed);
      ctr.map_bricks_evicted.fetch_add(st.bricks_evicted, std::memory_order_relaxed);
      ctr.map_bricks_dropped.fetch_add(st.bricks_dropped, std::memory_order_relaxed);
      if (!s.ok()) {
        ctr.map_errors.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      m.latency[static_cast<std::size_t>(Stage::kMap)].Record(MonotonicNs() - t0);
      ctr.last_window_voxels.store(w.count, std::memory_order_relaxed);
      w.map_epoch = map_epoch;
      m.windows.Publish();
      sem_post(&m.windows_sem);
    }
    m.scans.Release();
  });

  // --- infer: newest window -> risk cloud -> DDS ---------------------------------------------------
  m.infer_thread = std::thread([self, &m] {
    pthread_setname_np(pthread_self(), "vt-infer");
    PipelineCounters& ctr = self->counters_;
    std::uint64_t clock_jumps_seen = 0;
    std::uint64_t fusion_epoch = 0;  // map resets whose fused risk this thread has forgotten
    bool frame_valid = false;        // m.frame holds the last published frame
    // A map reset acknowledged since the last one applied: forgets the fused risk, acknowledges.
    const auto apply_reset = [&] {
      const std::uint64_t g = m.map_reset_done.load(std::memory_order_acquire);
      if (g == fusion_epoch) return;
      m.output.post.ResetFusion();
      fusion_epoch = g;
      frame_valid = false;
      m.fusion_reset_done.store(g, std::memory_order_release);
    };
    while (m.running.load(std::memory_order_acquire)) {
      // Safe point (m.frame not in use): settings and control requests (pipeline.hpp).
      if (const RuntimeSettings* rs = m.infer_settings.AcquireNewest()) {
        // ApplySettings refused fusion on without a table, so this cannot fail.
        (void)m.output.post.Retune(rs->fusion, rs->islands).ok();
        m.infer_settings.Release();
        ctr.fusion_active.store(m.output.post.fusion_enabled(), std::memory_order_relaxed);
        ctr.islands_active.store(m.output.post.islands_enabled(), std::memory_order_relaxed);
        ctr.settings_applied.fetch_add(1, std::memory_order_relaxed);
      }
      apply_reset();
      if (const std::uint64_t g = m.snapshot_requested.load(std::memory_order_acquire);
          g != m.risk_snapshot_done.load(std::memory_order_relaxed)) {
        m.risk_snapshot_valid = frame_valid && m.risk_snapshot.Capture(m.frame).ok();
        m.risk_snapshot_done.store(g, std::memory_order_release);
      }
      const Window* w = m.windows.AcquireNewest();
      if (w == nullptr) {
        WaitNs(&m.windows_sem, 50000000);
        continue;
      }
      ctr.windows_skipped.store(m.windows.skipped() + m.windows.dropped(),
                                std::memory_order_relaxed);
      const EpochAdmission admission = AdmitEpoch(w->map_epoch, fusion_epoch);
      if (admission == EpochAdmission::kBeforeReset) {  // cut from the map before the last reset
        ctr.windows_before_reset.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      // Cut after a reset acknowledged since the safe point above: never fused with the history.
      if (admission == EpochAdmission::kAfterReset) apply_reset();
      frame_valid = false;
      const std::int64_t t0 = MonotonicNs();
      if (!self->inference_->Run(*w, &m.frame).ok()) {
        ctr.inference_errors.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      const std::int64_t t1 = MonotonicNs();
      const std::uint64_t jumps = ctr.pose_clock_jumps.load(std::memory_order_relaxed);
      const FrameWrite fw = FinishFrame(
          jumps != clock_jumps_seen, m.risk_map_pub != nullptr,
          static_cast<std::uint32_t>(ctr.risk_maps.load(std::memory_order_relaxed)), &m.output,
          &m.frame, &m.risk_msg, &m.risk_map);
      clock_jumps_seen = jumps;
      ctr.fusion_overflow.fetch_add(fw.fusion_overflow, std::memory_order_relaxed);
      ctr.islands_removed.fetch_add(fw.islands_removed, std::memory_order_relaxed);
      ctr.last_removed.store(fw.islands_removed, std::memory_order_relaxed);
      if (fw.islands_no_seed) ctr.islands_no_seed.fetch_add(1, std::memory_order_relaxed);
      if (!fw.cloud) {
        ctr.inference_errors.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      if (fw.native_skipped) ctr.native_skipped.fetch_add(1, std::memory_order_relaxed);
      const std::int64_t t2 = MonotonicNs();
      if (!m.risk_pub->Write(m.risk_msg)) ctr.write_failures.fetch_add(1, std::memory_order_relaxed);
      if (fw.native && !m.risk_map_pub->Write(m.risk_map)) {
        ctr.write_failures.fetch_add(1, std::memory_order_relaxed);
      }
      const std::int64_t t3 = MonotonicNs();
      m.latency[static_cast<std::size_t>(Stage::kInference)].Record(t1 - t0);
      m.latency[static_cast<std::size_t>(Stage::kPostprocess)].Record(t2 - t1);
      m.latency[static_cast<std::size_t>(Stage::kPublish)].Record(t3 - t2);
      m.latency[static_cast<std::size_t>(Stage::kEndToEnd)].Record(WallClockNs() - w->pose_ns);
      ctr.last_output_voxels.store(static_cast<std::uint64_t>(m.frame.count),
                                   std::memory_order_relaxed);
      ctr.risk_maps.fetch_add(1, std::memory_order_relaxed);
      frame_valid = true;
    }
    m.windows.Release();
  });

  // --- diagnostics: DiagnosticArray + log line each period (allocation-free after its set-up) -------
  m.diag_thread = std::thread([self, &m] {
    pthread_setname_np(pthread_self(), "vt-diag");
    const PipelineConfig& cfg = self->config_;
    const PipelineCounters& ctr = self->counters_;
    const input::SweepAssembler& as = self->assembler_;
    const ModelIdentity& model = self->inference_->identity();
    const char* variant = kernels::VariantName(kernels::ActiveVariant());
    std::uint64_t last_maps = 0, last_jumps = 0, last_rejected = 0;
    InputChanges last_inputs;
    // Per sensor: undecodable samples (dropped at the DDS boundary) as of the previous period.
    std::vector<std::uint64_t> last_undecodable(m.cloud_subs.size(), 0);
    const std::int64_t started_ns = MonotonicNs();
    auto last_t = std::chrono::steady_clock::now();
    auto period_ns = static_cast<std::int64_t>(cfg.diagnostics_period_s * 1e9);
    std::uint64_t last_service_undecodable = 0;
    // Set-up (allocates): every pair, key, value and the message, sized for this configuration;
    // the periods below reuse them (output::DiagnosticsWriter) and format the log lines in `line`.
    output::DiagnosticsWriter diag;
    std::vector<char> line;
    {
      const output::DiagnosticsWriter::Limits limits = DiagnosticsLimits(cfg, model, 132, 9);
      diag.Plan(limits, "voxtrav: pipeline", "voxtrav");
      line.resize(limits.message_bytes + 512);
    }
    while (m.running.load(std::memory_order_acquire)) {
      if (const RuntimeSettings* rs = m.diag_settings.AcquireNewest()) {  // a reload
        period_ns = static_cast<std::int64_t>(rs->diagnostics_period_s * 1e9);
        m.diag_settings.Release();
      }
      WaitNs(&m.diag_sem, period_ns);
      if (!m.running.load(std::memory_order_acquire)) break;
      const auto now = std::chrono::steady_clock::now();
      const double dt = std::chrono::duration<double>(now - last_t).count();
      last_t = now;
      const std::uint64_t maps = ctr.risk_maps.load(std::memory_order_relaxed);
      const double rate = dt > 0 ? static_cast<double>(maps - last_maps) / dt : 0.0;
      last_maps = maps;

      diag.Begin();
      auto kv = [&diag](std::string_view key, std::string_view value) { diag.Add(key, value); };
      auto kvu = [&diag](std::string_view key, std::uint64_t value) { diag.AddF(key, "{}", value); };
      diag.AddF("risk_rate_hz", "{:.2f}", rate);
      kvu("risk_maps", maps);
      std::array<LatencyHistogram::Summary, kStages> lat{};
      for (std::size_t i = 0; i < kStages; ++i) {
        lat[i] = m.latency[i].Take(true);
        const char* name = StageName(static_cast<Stage>(i));
        diag.AddF(diag.KeyF("{}_ms_p50", name), "{:.3f}", lat[i].p50_ms);
        diag.AddF(diag.KeyF("{}_ms_p99", name), "{:.3f}", lat[i].p99_ms);
        diag.AddF(diag.KeyF("{}_ms_max", name), "{:.3f}", lat[i].max_ms);
      }
      std::uint64_t dropped = 0, rejected = 0;
      for (std::size_t s = 0; s < as.sensor_count(); ++s) {
        const std::string& n = cfg.sensors[s].name;
        const auto& sub = *m.cloud_subs[s];
        kvu(diag.KeyF("clouds_{}", n), as.counters().clouds[s].load());
        kvu(diag.KeyF("dropped_clouds_{}", n), sub.dropped());
        kvu(diag.KeyF("undecodable_{}", n), sub.undecodable());
        dropped += sub.dropped();
        rejected += AddSensorKeys(&diag, cfg, as, s);
      }
      const std::uint64_t pose_dropped = m.odom_sub ? m.odom_sub->dropped() : m.tf_sub->dropped();
      dropped += pose_dropped + ctr.scans_dropped.load() + ctr.windows_skipped.load();
      const std::uint64_t pose_undecodable =
          m.odom_sub ? m.odom_sub->undecodable() : m.tf_sub->undecodable();
      kvu("dropped_poses", pose_dropped);
      kvu("undecodable_poses", pose_undecodable);
      kvu("dropped_scans", ctr.scans_dropped.load());
      kvu("skipped_windows", ctr.windows_skipped.load());
      kvu("poses_received", ctr.pose_received.load());
      kvu("rejected_poses", ctr.pose_rejected.load());
      kvu("sweeps", as.counters().sweeps.load());
      kvu("incomplete_sweeps", as.counters().incomplete_sweeps.load());
      kvu("empty_sweeps", as.counters().empty_sweeps.load());
      kvu("points_kept", as.counters().points_kept.load());
      kvu("points_dropped_no_pose", as.counters().points_no_pose.load());
      kvu("points_dropped_too_close", as.counters().points_too_close.load());
      kvu("points_dropped_self_filtered", as.counters().points_self_filtered.load());
      kvu("points_dropped_no_transform", as.counters().points_no_transform.load());
      kvu("points_dropped_pose_gap_queries",
          m.poses.counters().query_in_gap.load(std::memory_order_relaxed));
      kvu("pose_clock_jumps", ctr.pose_clock_jumps.load());
      InputChanges inputs;
      inputs.pose_undecodable = pose_undecodable;
      AddMovingSelfFilterKeys(&diag, as, m.joints.counters());
      if (m.joint_sub) {
        inputs.joint_undecodable = m.joint_sub->undecodable();
        inputs.joint_stale_sweeps = as.counters().joint_stale_sweeps.load();
        kvu("joint_states_dropped", m.joint_sub->dropped());
        kvu("undecodable_joint_states", inputs.joint_undecodable);
      }
      if (m.tf_sub) {
        const input::TransformBufferCounters& tc = m.tf.counters();
        inputs.tf_undecodable = m.tf_sub->undecodable() + m.tf_static_sub->undecodable();
        inputs.tf_rejected = tc.TotalRejected();
        AddTfTreeKeys(&diag, tc);
        kvu("tf_reclaimed_links", tc.reclaimed_links.load());
        kvu("tf_dropped", m.tf_sub->dropped() + m.tf_static_sub->dropped());
        kvu("tf_undecodable", inputs.tf_undecodable);
        kvu("tf_rejected", inputs.tf_rejected);
        AddTfRejectionKeys(&diag, tc);
      }
      kvu("map_errors", ctr.map_errors.load());
      kvu("inference_errors", ctr.inference_errors.load());
      const std::uint64_t used = ctr.map_bricks_used.load();
      const std::size_t cap = self->map_stage_.map().brick_capacity();
      kvu("map_bricks_used", used);
      kvu("map_bricks_capacity", cap);
      diag.AddF("map_fill_percent", "{:.1f}", cap ? 100.0 * static_cast<double>(used) / cap : 0.0);
      kvu("map_bricks_evicted", ctr.map_bricks_evicted.load());
      kvu("map_bricks_dropped", ctr.map_bricks_dropped.load());
      kvu("window_voxels", ctr.last_window_voxels.load());
      kvu("output_voxels", ctr.last_output_voxels.load());
      kv("fusion", ctr.fusion_active.load() ? "on" : "off");
      kvu("fusion_overflow_voxels", ctr.fusion_overflow.load());
      kv("islands", ctr.islands_active.load() ? "on" : "off");
      kvu("islands_removed_voxels", ctr.last_removed.load());
      kvu("islands_removed_total", ctr.islands_removed.load());
      kvu("islands_no_seed_frames", ctr.islands_no_seed.load());
      kv("native_risk_map", cfg.native_risk_topic.empty() ? std::string_view("off")
                                                          : std::string_view(cfg.native_risk_topic));
      kvu("native_risk_map_skipped", ctr.native_skipped.load());
      kvu("write_failures", ctr.write_failures.load());
      kvu("settings_applied", ctr.settings_applied.load());
      kvu("resets", ctr.resets.load());
      kvu("windows_before_reset", ctr.windows_before_reset.load());
      kvu("scans_before_reset", ctr.scans_before_reset.load());
      const ServiceHost* const services = m.services_live.load(std::memory_order_acquire);
      const std::uint64_t service_undecodable = services ? services->undecodable() : 0;
      if (services) {
        kvu("service_requests", services->requests());
        kvu("service_failures", services->failures());
        kvu("maps_saved", services->saves());
        kvu("undecodable_service_requests", service_undecodable);
      }
      kv("kernel_variant", variant);
      kv("model_path", model.path);
      kv("model_mode", model.mode);
      diag.AddF("model_output", "{} x{}", model.output_meaning, model.output_channels);
      kvu("model_file_bytes", model.file_size);
      kv("model_provenance", model.provenance);

      // Problems, worst first; each also has its key above. An input is silent when nothing
      // arrived for kSilentAfterS (or ever, once the daemon has run that long).
      if (rate == 0.0) diag.AddProblem("no risk map in the last period");
      const std::int64_t mono = MonotonicNs();
      auto silent_for = [&](std::int64_t last_ns) {
        const std::int64_t since = last_ns != 0 ? last_ns : started_ns;
        return static_cast<double>(mono - since) * 1e-9;
      };
      const double pose_silent = silent_for(ctr.last_pose_ns.load());
      diag.AddF("pose_silent_s", "{:.2f}", pose_silent);
      std::array<double, kMaxSensors> sensor_silent{};
      for (std::size_t s = 0; s < as.sensor_count(); ++s) {
        sensor_silent[s] = silent_for(ctr.last_cloud_ns[s].load());
        diag.AddF(diag.KeyF("silent_s_{}", cfg.sensors[s].name), "{:.2f}", sensor_silent[s]);
      }
      AddSilenceProblems(&diag, cfg, kSilentAfterS, pose_silent, sensor_silent.data());
      const std::uint64_t jumps = ctr.pose_clock_jumps.load();
      if (jumps != last_jumps) diag.AddProblem("pose clock jumped back: history cleared");
      last_jumps = jumps;
      if (rejected != last_rejected) {
        diag.AddProblemF("{} clouds rejected", rejected - last_rejected);
      }
      last_rejected = rejected;
      // Samples no generated type could decode (malformed CDR from some participant), per input.
      for (std::size_t s = 0; s < m.cloud_subs.size(); ++s) {
        const std::uint64_t u = m.cloud_subs[s]->undecodable();
        AddUndecodableCloudProblem(&diag, cfg, s, u, last_undecodable[s]);
        last_undecodable[s] = u;
      }
      for (std::size_t s = 0; s < as.sensor_count(); ++s) AddExtrinsicProblem(&diag, cfg, as, s);
      AddInputProblems(&diag, cfg, inputs, last_inputs);
      last_inputs = inputs;
      if (service_undecodable != last_service_undecodable) {
        diag.AddProblemF("{} undecodable service requests (undecodable_service_requests)",
                         service_undecodable - last_service_undecodable);
      }
      last_service_undecodable = service_undecodable;
      const bool ok = diag.problems() == 0;
      if (ok) {
        diag.SetMessageF("{:.1f} Hz, end-to-end p99 {:.1f} ms", rate,
                         lat[static_cast<std::size_t>(Stage::kEndToEnd)].p99_ms);
      }
      // The header stamp: wall clock, like every ROS stamp.
      m.diag_pub->Write(diag.Finish(ok ? diagnostic_msgs::msg::DiagnosticStatus_Constants::OK
                                       : diagnostic_msgs::msg::DiagnosticStatus_Constants::WARN,
                                    WallClockNs()));
      // Log lines formatted in place and handed to spdlog as text (its sink formats the line with
      // its prefix into a 250-byte stack buffer: longer lines would allocate there).
      auto log = [&line](spdlog::level::level_enum level, std::size_t n) {
        spdlog::default_logger_raw()->log(level,
                                          spdlog::string_view_t(line.data(), std::min(n, line.size())));
      };
      const auto& e2e = lat[static_cast<std::size_t>(Stage::kEndToEnd)];
      if (!ok) {
        log(spdlog::level::warn,
            fmt::format_to_n(line.data(), line.size(), "voxtrav: {}", diag.message()).size);
      }
      log(spdlog::level::info,
          fmt::format_to_n(line.data(), line.size(),
                           "voxtrav: {:.1f} Hz risk maps ({} total), end-to-end p50 {:.1f} / p99 "
                           "{:.1f} ms, inference p50 {:.1f} ms, map p50 {:.1f} ms, window {} -> {} "
                           "voxels, drops {}, rejected clouds {}, map fill {}/{} bricks",
                           rate, maps, e2e.p50_ms, e2e.p99_ms,
                           lat[static_cast<std::size_t>(Stage::kInference)].p50_ms,
                           lat[static_cast<std::size_t>(Stage::kMap)].p50_ms,
                           ctr.last_window_voxels.load(), ctr.last_output_voxels.load(), dropped,
                           rejected, used, cap)
              .size);
    }
  });
  // The services last: a request arriving at once finds every stage thread running.
  if (config_.services.enabled) {
    const Status services = ServiceHost::Create(*this, *m.participant, config_, &m.services);
    if (!services.ok()) {
      Stop();
      return services;
    }
    m.services_live.store(m.services.get(), std::memory_order_release);
  }
  return Status::Ok();
}

void Pipeline::Stop() {
  if (!impl_) return;
  Impl& m = *impl_;
  if (m.services) m.services->Stop();  // before the stages: a request in progress finishes first
  m.running.store(false, std::memory_order_release);
  sem_post(&m.diag_sem);
  for (std::thread* t : {&m.assemble_thread, &m.map_thread, &m.infer_thread, &m.diag_thread}) {
    if (t->joinable()) t->join();
  }
  for (auto& s : m.cloud_subs) s->Stop();
  if (m.odom_sub) m.odom_sub->Stop();
  if (m.tf_sub) m.tf_sub->Stop();
  if (m.tf_static_sub) m.tf_static_sub->Stop();
  if (m.joint_sub) m.joint_sub->Stop();
}

Status Pipeline::Reset(std::chrono::milliseconds timeout, std::uint64_t* bricks_cleared) {
  Impl& m = *impl_;
  if (!m.running.load(std::memory_order_acquire)) {
    return Status::Error(StatusCode::kUnavailable, "reset: the pipeline is not running");
  }
  const std::uint64_t g = m.reset_requested.load(std::memory_order_relaxed) + 1;
  m.reset_requested.store(g, std::memory_order_release);
  // The infer thread acknowledges after it saw the map thread's (acquire, then release): the map
  // thread's reset_bricks is visible once fusion_reset_done is.
  if (!WaitAcknowledged(m.fusion_reset_done, g, timeout)) {
    return Status::Error(StatusCode::kUnavailable,
                         "reset: the map and infer threads did not acknowledge within {} ms (it "
                         "still applies when they do)",
                         timeout.count());
  }
  if (bricks_cleared != nullptr) *bricks_cleared = m.reset_bricks;
  counters_.resets.fetch_add(1, std::memory_order_relaxed);
  return Status::Ok();
}

Status Pipeline::Snapshot(std::chrono::milliseconds timeout, const MapSnapshot** map,
                          const RiskSnapshot** risk, bool* risk_valid) {
  Impl& m = *impl_;
  if (!m.snapshots_planned) {
    return Status::Error(StatusCode::kUnsupported,
                         "snapshot: services are disabled (services.enabled false), nothing planned");
  }
  if (!m.running.load(std::memory_order_acquire)) {
    return Status::Error(StatusCode::kUnavailable, "snapshot: the pipeline is not running");
  }
  const std::uint64_t g = m.snapshot_requested.load(std::memory_order_relaxed) + 1;
  m.snapshot_requested.store(g, std::memory_order_release);
  const auto start = std::chrono::steady_clock::now();
  if (!WaitAcknowledged(m.map_snapshot_done, g, timeout)) {
    return Status::Error(StatusCode::kUnavailable,
                         "snapshot: the map thread did not hand over the map within {} ms",
                         timeout.count());
  }
  const auto left = timeout - std::chrono::duration_cast<std::chrono::milliseconds>(
                                  std::chrono::steady_clock::now() - start);
  if (!WaitAcknowledged(m.risk_snapshot_done, g, std::max(left, std::chrono::milliseconds(0)))) {
    return Status::Error(StatusCode::kUnavailable,
                         "snapshot: the infer thread did not hand over the risk map within {} ms",
                         timeout.count());
  }
  VOXTRAV_RETURN_IF_ERROR(m.map_snapshot_status);
  *map = &m.map_snapshot;
  *risk = &m.risk_snapshot;
  *risk_valid = m.risk_snapshot_valid;
  return Status::Ok();
}

bool Pipeline::fusion_planned() const noexcept { return impl_->output.post.fusion_planned(); }

Status Pipeline::ApplySettings(const RuntimeSettings& settings) noexcept {
  Impl& m = *impl_;
  if (settings.fusion.enabled && !m.output.post.fusion_planned()) {
    return Status::Error(StatusCode::kUnsupported,
                         "postprocess.fusion.enabled: fusion was off at start, its table is not "
                         "planned (needs a restart)");
  }
  m.infer_settings.write_slot() = settings;
  m.infer_settings.Publish();
  m.diag_settings.write_slot() = settings;
  m.diag_settings.Publish();
  return Status::Ok();
}

}  // namespace voxtrav::pipeline
