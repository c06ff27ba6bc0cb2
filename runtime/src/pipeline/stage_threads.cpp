// The daemon's stage threads (Pipeline::Impl's loops, pipeline_impl.hpp): what each does per
// item, between its safe points. pipeline.cpp starts them; none allocates, locks or throws after
// its set-up (proved over the whole process by tests/runtime/pipeline/daemon_no_alloc_test.sh).
#include <fmt/format.h>
#include <pthread.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>

#include "pipeline_impl.hpp"
#include "voxtrav/common/clock.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/runtime/input/pose_decoders.hpp"
#include "voxtrav/runtime/input/tf_decoder.hpp"

namespace voxtrav::pipeline {

// --- assemble: poses + clouds -> scans
void Pipeline::Impl::AssembleLoop(Pipeline* self, Impl& m) {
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
}

// --- map: scans -> windows
void Pipeline::Impl::MapLoop(Pipeline* self, Impl& m) {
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
}

// --- infer: newest window -> risk cloud -> DDS
void Pipeline::Impl::InferLoop(Pipeline* self, Impl& m) {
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
}

// --- diagnostics: DiagnosticArray + log line each period (allocation-free after its set-up)
void Pipeline::Impl::Sample(const Pipeline& self, Impl& m, std::int64_t started_ns,
                            DiagnosticsSample* out) noexcept {
  constexpr auto relaxed = std::memory_order_relaxed;
  const PipelineCounters& ctr = self.counters_;
  const input::SweepAssembler& as = self.assembler_;
  DiagnosticsSample& d = *out;
  d.runner = DiagnosticsRunner::kDaemon;
  d.risk_maps = ctr.risk_maps.load(relaxed);
  for (std::size_t i = 0; i < kStageCount; ++i) d.latency[i] = m.latency[i].Take(true);
  const std::int64_t mono = MonotonicNs();
  // Silent: nothing arrived for that long (or ever, since started_ns).
  auto silent_for = [&](std::int64_t last_ns) {
    return static_cast<double>(mono - (last_ns != 0 ? last_ns : started_ns)) * 1e-9;
  };
  for (std::size_t s = 0; s < as.sensor_count(); ++s) {
    d.cloud_dropped[s] = m.cloud_subs[s]->dropped();
    d.cloud_undecodable[s] = m.cloud_subs[s]->undecodable();
    d.sensor_silent_s[s] = silent_for(ctr.last_cloud_ns[s].load(relaxed));
    d.clouds_rejected += CloudsRejected(as, s);
  }
  // The pose reader: odometry, or /tf (pose.source tf).
  d.poses_dropped = m.odom_sub ? m.odom_sub->dropped() : m.tf_sub->dropped();
  d.pose_undecodable = m.odom_sub ? m.odom_sub->undecodable() : m.tf_sub->undecodable();
  d.poses_received = ctr.pose_received.load(relaxed);
  d.poses_rejected = ctr.pose_rejected.load(relaxed);
  d.pose_clock_jumps = ctr.pose_clock_jumps.load(relaxed);
  d.pose_gap_queries = m.poses.counters().query_in_gap.load(relaxed);
  d.pose_silent_s = silent_for(ctr.last_pose_ns.load(relaxed));
  if (m.joint_sub) {
    d.joint_undecodable = m.joint_sub->undecodable();
    d.joint_stale_sweeps = as.counters().joint_stale_sweeps.load(relaxed);
    d.joints_dropped = m.joint_sub->dropped();
  }
  if (m.tf_sub) {
    d.tf_undecodable = m.tf_sub->undecodable() + m.tf_static_sub->undecodable();
    d.tf_rejected = m.tf.counters().TotalRejected();
    d.tf_dropped = m.tf_sub->dropped() + m.tf_static_sub->dropped();
  }
  d.scans_dropped = ctr.scans_dropped.load(relaxed);
  d.windows_skipped = ctr.windows_skipped.load(relaxed);
  d.scans_before_reset = ctr.scans_before_reset.load(relaxed);
  d.windows_before_reset = ctr.windows_before_reset.load(relaxed);
  d.map_errors = ctr.map_errors.load(relaxed);
  d.inference_errors = ctr.inference_errors.load(relaxed);
  d.map_bricks_used = ctr.map_bricks_used.load(relaxed);
  d.map_bricks_capacity = self.map_stage_.map().brick_capacity();
  d.map_bricks_evicted = ctr.map_bricks_evicted.load(relaxed);
  d.map_bricks_dropped = ctr.map_bricks_dropped.load(relaxed);
  d.window_voxels = ctr.last_window_voxels.load(relaxed);
  d.output_voxels = ctr.last_output_voxels.load(relaxed);
  d.fusion_on = ctr.fusion_active.load(relaxed);
  d.islands_on = ctr.islands_active.load(relaxed);
  d.fusion_overflow = ctr.fusion_overflow.load(relaxed);
  d.islands_removed_last = ctr.last_removed.load(relaxed);
  d.islands_removed_total = ctr.islands_removed.load(relaxed);
  d.islands_no_seed = ctr.islands_no_seed.load(relaxed);
  d.native_skipped = ctr.native_skipped.load(relaxed);
  d.write_failures = ctr.write_failures.load(relaxed);
  d.settings_applied = ctr.settings_applied.load(relaxed);
  d.resets = ctr.resets.load(relaxed);
  if (const ServiceHost* const services = m.services_live.load(std::memory_order_acquire)) {
    d.services = true;
    d.service_requests = services->requests();
    d.service_failures = services->failures();
    d.maps_saved = services->saves();
    d.service_undecodable = services->undecodable();
  }
}

void Pipeline::Impl::DiagnosticsLoop(Pipeline* self, Impl& m) {
  pthread_setname_np(pthread_self(), "vt-diag");
  const PipelineConfig& cfg = self->config_;
  const ModelIdentity& model = self->inference_->identity();
  DiagnosticsSources src;
  src.config = &cfg;
  src.model = &model;
  src.assembler = &self->assembler_;
  src.joints = &m.joints.counters();
  src.tf = m.tf_sub ? &m.tf.counters() : nullptr;
  src.kernel_variant = kernels::VariantName(kernels::ActiveVariant());
  const std::int64_t started_ns = MonotonicNs();
  auto last_t = std::chrono::steady_clock::now();
  auto period_ns = static_cast<std::int64_t>(cfg.diagnostics_period_s * 1e9);
  DiagnosticsSample before, now;
  // Set-up (allocates): every pair, key, value and the message, sized for this configuration;
  // the periods below reuse them (output::DiagnosticsWriter) and format the log lines in `line`.
  output::DiagnosticsWriter diag;
  std::vector<char> line;
  {
    const output::DiagnosticsWriter::Limits limits = DiagnosticsLimits(cfg, model);
    diag.Plan(limits, "voxtrav: pipeline", "voxtrav");
    line.resize(limits.message_bytes + 512);
  }
  // Log lines formatted in place and handed to spdlog as text (its sink formats the line with its
  // prefix into a 250-byte stack buffer: longer lines would allocate there).
  auto log = [&line](spdlog::level::level_enum level, std::size_t n) {
    spdlog::default_logger_raw()->log(level, spdlog::string_view_t(line.data(), std::min(n, line.size())));
  };
  while (m.running.load(std::memory_order_acquire)) {
    if (const RuntimeSettings* rs = m.diag_settings.AcquireNewest()) {  // a reload
      period_ns = static_cast<std::int64_t>(rs->diagnostics_period_s * 1e9);
      m.diag_settings.Release();
    }
    WaitNs(&m.diag_sem, period_ns);
    if (!m.running.load(std::memory_order_acquire)) break;
    const auto t = std::chrono::steady_clock::now();
    now = DiagnosticsSample{};
    now.period_s = std::chrono::duration<double>(t - last_t).count();
    last_t = t;
    Sample(*self, m, started_ns, &now);
    const DiagnosticsVerdict v = WriteDiagnostics(src, now, before, &diag);
    // The header stamp: wall clock, like every ROS stamp.
    m.diag_pub->Write(diag.Finish(v.level(), WallClockNs()));
    const auto& lat = now.latency;
    if (!v.ok) {
      log(spdlog::level::warn,
          fmt::format_to_n(line.data(), line.size(), "voxtrav: {}", diag.message()).size);
    }
    log(spdlog::level::info,
        fmt::format_to_n(line.data(), line.size(),
                         "voxtrav: {:.1f} Hz risk maps ({} total), end-to-end p50 {:.1f} / p99 "
                         "{:.1f} ms, inference p50 {:.1f} ms, map p50 {:.1f} ms, window {} -> {} "
                         "voxels, drops {}, rejected clouds {}, map fill {}/{} bricks",
                         v.rate_hz, now.risk_maps, lat[static_cast<std::size_t>(Stage::kEndToEnd)].p50_ms,
                         lat[static_cast<std::size_t>(Stage::kEndToEnd)].p99_ms,
                         lat[static_cast<std::size_t>(Stage::kInference)].p50_ms,
                         lat[static_cast<std::size_t>(Stage::kMap)].p50_ms, now.window_voxels,
                         now.output_voxels, now.Dropped(), now.clouds_rejected, now.map_bricks_used,
                         now.map_bricks_capacity)
            .size);
    before = now;
  }
}

}  // namespace voxtrav::pipeline
