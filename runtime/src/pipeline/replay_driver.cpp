#include "voxtrav/runtime/pipeline/replay_driver.hpp"

#include <fastdds/rtps/common/SerializedPayload.h>

#include <algorithm>
#include <array>
#include <limits>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "diagnostics_report.hpp"
#include "pipeline_steps.hpp"
#include "voxtrav/runtime/output/diagnostics_writer.hpp"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "sensor_msgs/msg/JointStatePubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/dds/safe_type.hpp"
#include "voxtrav/runtime/input/joint_state_buffer.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/input/pose_decoders.hpp"
#include "voxtrav/runtime/input/tf_decoder.hpp"
#include "voxtrav/runtime/input/transform_buffer.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace voxtrav::pipeline {

namespace {

constexpr const char* kCloudType = "sensor_msgs/msg/PointCloud2";
constexpr const char* kOdometryType = "nav_msgs/msg/Odometry";
constexpr const char* kTfType = "tf2_msgs/msg/TFMessage";
constexpr const char* kJointStateType = "sensor_msgs/msg/JointState";
// Deserializes `size` bytes of CDR into *msg with `type` (never throws: SafePubSubType). The
// payload only borrows the bytes: it must not free them, so its pointer is cleared before it is
// destroyed. False when the bytes do not decode (then *msg must not be used).
template <typename Safe>
bool DecodeCdr(Safe& type, const std::uint8_t* cdr, std::size_t size, void* msg) noexcept {
  if (cdr == nullptr || size > std::numeric_limits<std::uint32_t>::max()) return false;
  eprosima::fastrtps::rtps::SerializedPayload_t payload;
  payload.data = const_cast<eprosima::fastrtps::rtps::octet*>(cdr);
  payload.length = static_cast<std::uint32_t>(size);
  payload.max_size = static_cast<std::uint32_t>(size);
  const bool ok = type.deserialize(&payload, msg);
  payload.data = nullptr;
  payload.length = 0;
  payload.max_size = 0;
  return ok;
}

}  // namespace

struct ReplayDriver::Impl {
  // One sensor's intake: clouds waiting while the assembler's slot of the sensor is taken (the
  // daemon's SlotRing, without its drop-oldest). A fixed ring of planned messages.
  struct QueuedCloud {
    sensor_msgs::msg::PointCloud2 msg;
    std::int64_t time_ns = 0;  // message time it was offered at (its "receive" time)
  };
  struct CloudQueue {
    std::vector<QueuedCloud> slots;
    std::size_t head = 0;
    std::size_t count = 0;
    bool full() const noexcept { return count == slots.size(); }
    QueuedCloud& tail() noexcept { return slots[(head + count) % slots.size()]; }
    QueuedCloud& front() noexcept { return slots[head]; }
    void pop() noexcept {
      head = (head + 1) % slots.size();
      --count;
    }
  };

  PipelineConfig config;
  input::SweepAssembler assembler;
  MapStage map_stage;
  std::unique_ptr<InferenceStage> inference;
  input::PoseBuffer poses;
  input::TransformBuffer tf;  // planned when config.tf.enabled
  input::TfPoseFeed feed;     // pose.source tf: T_odom_base from the tree
  input::JointStateBuffer joints;  // planned when the assembler has the moving self filter
  RiskOutputs output;
  input::Scan scan;
  Window window;
  postprocess::RiskFrame frame;
  sensor_msgs::msg::PointCloud2 risk_msg;
  voxtrav_msgs::msg::RiskMap risk_map;

  dds::SafePubSubType<sensor_msgs::msg::PointCloud2PubSubType> cloud_type;
  dds::SafePubSubType<nav_msgs::msg::OdometryPubSubType> odom_type;
  dds::SafePubSubType<tf2_msgs::msg::TFMessagePubSubType> tf_type;
  dds::SafePubSubType<sensor_msgs::msg::JointStatePubSubType> joint_type;
  sensor_msgs::msg::JointState joint_msg;
  nav_msgs::msg::Odometry odom;
  tf2_msgs::msg::TFMessage tf_msg;
  std::vector<CloudQueue> queues;

  // Message time (ns). started: a message was offered (first_ns, now_ns valid).
  bool started = false;
  std::int64_t first_ns = 0;
  std::int64_t now_ns = 0;
  std::int64_t period_ns = 0;
  std::int64_t next_diag_ns = 0;
  std::int64_t last_diag_ns = 0;
  std::array<std::int64_t, kMaxSensors> last_cloud_ns{};  // 0: none yet
  std::int64_t last_pose_ns = 0;                          // 0: none yet
  std::uint64_t clock_jumps_seen = 0;

  ReplayCounters counters;
  output::DiagnosticsWriter diag;
  DiagnosticsSample last_sample;  // the previous diagnostics', for the problems that are changes

  const input::TransformBuffer* tf_or_null() const noexcept {
    return config.tf.enabled ? &tf : nullptr;
  }
  const input::JointStateBuffer* joints_or_null() const noexcept {
    return assembler.moving_self_filter_active() ? &joints : nullptr;
  }
  std::uint32_t PendingMask() const noexcept {
    std::uint32_t m = 0;
    for (std::size_t s = 0; s < assembler.sensor_count(); ++s) {
      if (assembler.pending(s)) m |= 1u << s;
    }
    return m;
  }

  Status Plan(const PipelineConfig& c);
  void PlanDiagnostics();
  Status Advance(std::int64_t time_ns, ReplaySink* sink) noexcept;
  Status Pump(std::int64_t assemble_now_ns, ReplaySink* sink) noexcept;
  Status MakeRoom(std::size_t s, ReplaySink* sink) noexcept;
  Status Process(ReplaySink* sink) noexcept;
  Status EmitDiagnostics(std::int64_t stamp_ns, ReplaySink* sink) noexcept;
};

Status ReplayDriver::Impl::Plan(const PipelineConfig& c) {
  VOXTRAV_RETURN_IF_ERROR(c.Validate());
  if (c.map.load_shedding && c.map.num_threads > 1) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "map: load shedding with map.threads {} depends on thread scheduling; a "
                         "replay must be deterministic (use one thread or no shedding)",
                         c.map.num_threads);
  }
  config = c;
  VOXTRAV_RETURN_IF_ERROR(InferenceStage::Load(config, &inference));
  VOXTRAV_RETURN_IF_ERROR(assembler.Plan(config.Sweep()));
  VOXTRAV_RETURN_IF_ERROR(map_stage.Plan(config));
  VOXTRAV_RETURN_IF_ERROR(scan.Plan(assembler.max_rays()));
  VOXTRAV_RETURN_IF_ERROR(window.Plan());
  VOXTRAV_RETURN_IF_ERROR(PlanInputs(config, assembler, &poses, &tf, &joints));
  if (config.tf.enabled) {
    feed.odom = tf.Find(config.odom_frame);
    feed.base = tf.Find(config.base_frame);
    feed.poses = &poses;
  }
  VOXTRAV_RETURN_IF_ERROR(PlanOutputs(config, *inference, &frame, &output, &risk_msg, &risk_map));
  // Message capacities as the daemon's ring slots (pipeline.cpp, Start).
  ReserveOdometry(&odom);
  ReserveTf(&tf_msg);
  ReserveJointState(&joint_msg);
  queues.resize(config.sensors.size());
  for (std::size_t s = 0; s < config.sensors.size(); ++s) {
    queues[s].slots.resize(std::max<std::size_t>(config.cloud_ring, 1));
    for (QueuedCloud& q : queues[s].slots) ReserveCloud(config.sensors[s], &q.msg);
  }
  period_ns = static_cast<std::int64_t>(config.diagnostics_period_s * 1e9);
  PlanDiagnostics();
  return Status::Ok();
}

void ReplayDriver::Impl::PlanDiagnostics() {
  diag.Plan(DiagnosticsLimits(config, inference->identity()), "voxtrav: replay", "voxtrav");
}

// Moves message time to time_ns (never back), before the message at time_ns is taken: what falls
// due by then is emitted first, with the state as of before that message (as the daemon's
// assemble thread, which polls its timeouts every few ms, emits a timed-out sweep before the next
// message arrives). A diagnostics period boundary passed on the way is written at the boundary,
// after what was due by it.
Status ReplayDriver::Impl::Advance(std::int64_t time_ns, ReplaySink* sink) noexcept {
  if (!started) {
    started = true;
    first_ns = time_ns;
    now_ns = time_ns;
    last_diag_ns = time_ns;
    next_diag_ns = time_ns + period_ns;
    return Status::Ok();
  }
  if (time_ns <= now_ns) return Status::Ok();
  if (period_ns > 0 && time_ns >= next_diag_ns) {
    now_ns = next_diag_ns;
    VOXTRAV_RETURN_IF_ERROR(Pump(now_ns, sink));
    VOXTRAV_RETURN_IF_ERROR(EmitDiagnostics(now_ns, sink));
    // One message per boundary crossed by this message (a gap in the bag writes one).
    const std::int64_t periods = (time_ns - next_diag_ns) / period_ns + 1;
    next_diag_ns += periods * period_ns;
  }
  now_ns = time_ns;
  return Pump(now_ns, sink);
}

// The daemon's assemble loop on one message's worth of input: offer a queued cloud to every free
// assembler slot, try to assemble at assemble_now_ns, repeat while either made progress.
Status ReplayDriver::Impl::Pump(std::int64_t assemble_now_ns, ReplaySink* sink) noexcept {
  for (;;) {
    bool progress = false;
    for (std::size_t s = 0; s < assembler.sensor_count(); ++s) {
      CloudQueue& q = queues[s];
      if (assembler.pending(s) || q.count == 0) continue;
      // A rejected cloud is counted by its decoder (reason) or the assembler (frame).
      (void)assembler.Offer(s, q.front().msg, q.front().time_ns).ok();
      q.pop();
      progress = true;
    }
    const std::uint32_t before = PendingMask();
    if (assembler.TryAssemble(assemble_now_ns, poses, &scan, tf_or_null(), joints_or_null())) {
      VOXTRAV_RETURN_IF_ERROR(Process(sink));
      progress = true;
    } else if (PendingMask() != before) {
      progress = true;  // a sweep was emitted empty (every point dropped): its slots are free
    }
    if (!progress) return Status::Ok();
  }
}

// Sensor s's queue is full: assemble the earliest pending sweep now, as if its timeouts had
// passed, until the queue has room (see the header comment).
Status ReplayDriver::Impl::MakeRoom(std::size_t s, ReplaySink* sink) noexcept {
  const std::int64_t wait_ns =
      static_cast<std::int64_t>(std::max(config.sensor_timeout_ms, config.pose_wait_ms) * 1e6);
  while (queues[s].full()) {
    const std::uint32_t before = PendingMask();
    const bool assembled =
        assembler.TryAssemble(now_ns + wait_ns + 1, poses, &scan, tf_or_null(), joints_or_null());
    if (!assembled && PendingMask() == before) {
      return Status::Error(StatusCode::kInternal,
                           "replay: sensor {}: its cloud queue is full and no sweep is pending",
                           config.sensors[s].name);
    }
    ++counters.forced_sweeps;
    if (assembled) VOXTRAV_RETURN_IF_ERROR(Process(sink));
    VOXTRAV_RETURN_IF_ERROR(Pump(now_ns, sink));
  }
  return Status::Ok();
}

// The assembled `scan` through map, network and post-processing to the sink (the daemon's map
// and infer threads, for one item each).
Status ReplayDriver::Impl::Process(ReplaySink* sink) noexcept {
  const Status ms = map_stage.Run(scan, &window);
  if (!ms.ok()) {
    ++counters.map_errors;
    return Status::Ok();
  }
  if (!inference->Run(window, &frame).ok()) {
    ++counters.inference_errors;
    return Status::Ok();
  }
  const std::uint64_t jumps = poses.counters().clock_jumps.load(std::memory_order_relaxed);
  const FrameWrite fw =
      FinishFrame(jumps != clock_jumps_seen, !config.native_risk_topic.empty(),
                  static_cast<std::uint32_t>(counters.risk_maps), &output, &frame, &risk_msg,
                  &risk_map);
  clock_jumps_seen = jumps;
  counters.fusion_overflow += fw.fusion_overflow;
  counters.islands_removed += fw.islands_removed;
  if (fw.islands_no_seed) ++counters.islands_no_seed;
  if (!fw.cloud) {
    ++counters.inference_errors;
    return Status::Ok();
  }
  if (fw.native_skipped) ++counters.native_skipped;
  VOXTRAV_RETURN_IF_ERROR(sink->OnRisk(now_ns, risk_msg, fw.native ? &risk_map : nullptr));
  ++counters.risk_maps;
  return Status::Ok();
}

Status ReplayDriver::Impl::EmitDiagnostics(std::int64_t stamp_ns, ReplaySink* sink) noexcept {
  const input::AssemblyCounters& ac = assembler.counters();
  auto silent_for = [&](std::int64_t last_ns) {
    return static_cast<double>(stamp_ns - (last_ns != 0 ? last_ns : first_ns)) * 1e-9;
  };
  DiagnosticsSample now;
  now.runner = DiagnosticsRunner::kReplay;
  now.period_s = static_cast<double>(stamp_ns - last_diag_ns) * 1e-9;
  now.risk_maps = counters.risk_maps;
  now.messages = counters.messages;
  for (std::size_t s = 0; s < config.sensors.size(); ++s) {
    now.cloud_undecodable[s] = counters.undecodable_clouds[s];
    now.sensor_silent_s[s] = silent_for(last_cloud_ns[s]);
    now.clouds_rejected += CloudsRejected(assembler, s);
  }
  now.pose_undecodable = counters.undecodable_poses;
  now.poses_received = counters.poses_received;
  now.poses_rejected = counters.poses_rejected;
  now.pose_silent_s = silent_for(last_pose_ns);
  now.pose_gap_queries = poses.counters().query_in_gap.load(std::memory_order_relaxed);
  now.pose_clock_jumps = poses.counters().clock_jumps.load(std::memory_order_relaxed);
  now.forced_sweeps = counters.forced_sweeps;
  if (assembler.moving_self_filter_active()) {
    now.joint_undecodable = counters.undecodable_joint_states;
    now.joint_stale_sweeps = ac.joint_stale_sweeps.load(std::memory_order_relaxed);
  }
  if (config.tf.enabled) {
    now.tf_undecodable = counters.undecodable_tf;
    now.tf_rejected = tf.counters().TotalRejected();
  }
  now.map_errors = counters.map_errors;
  now.inference_errors = counters.inference_errors;
  now.map_bricks_used = map_stage.map().bricks_used();
  now.map_bricks_capacity = map_stage.map().brick_capacity();
  now.window_voxels = window.count;
  now.output_voxels = static_cast<std::uint64_t>(std::max(frame.count, 0));
  now.fusion_on = output.post.fusion_enabled();
  now.islands_on = output.post.islands_enabled();
  now.fusion_overflow = counters.fusion_overflow;
  now.islands_removed_total = counters.islands_removed;
  now.islands_no_seed = counters.islands_no_seed;
  now.native_skipped = counters.native_skipped;

  DiagnosticsSources src;
  src.config = &config;
  src.model = &inference->identity();
  src.assembler = &assembler;
  src.joints = &joints.counters();
  src.tf = config.tf.enabled ? &tf.counters() : nullptr;
  src.kernel_variant = kernels::VariantName(kernels::ActiveVariant());
  const DiagnosticsVerdict v = WriteDiagnostics(src, now, last_sample, &diag);
  last_sample = now;
  last_diag_ns = stamp_ns;
  ++counters.diagnostics;
  return sink->OnDiagnostics(stamp_ns, diag.Finish(v.level(), stamp_ns));
}

ReplayDriver::ReplayDriver(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ReplayDriver::~ReplayDriver() = default;

Status ReplayDriver::Create(const PipelineConfig& config, int map_threads,
                            std::unique_ptr<ReplayDriver>* out) {
  PipelineConfig c = config;
  if (c.map.budget_threads == 0) c.map.budget_threads = c.map.num_threads;
  if (map_threads != 0) c.map.num_threads = map_threads;
  auto impl = std::make_unique<Impl>();
  VOXTRAV_RETURN_IF_ERROR(impl->Plan(c));
  out->reset(new ReplayDriver(std::move(impl)));
  return Status::Ok();
}

Status ReplayDriver::Route(std::string_view name, std::string_view ros2_type, bool* is_input,
                           InputRoute* route) const {
  const PipelineConfig& c = impl_->config;
  *is_input = false;
  auto expect = [&](const char* type, const char* key, InputRoute r) -> Status {
    if (ros2_type != type) {
      return Status::Error(
          StatusCode::kInvalidArgument, "topic {} is {} in the bag, but {} reads it as {}", name,
          ros2_type.empty() ? std::string_view("(no type)") : ros2_type, key, type);
    }
    *is_input = true;
    *route = r;
    return Status::Ok();
  };
  for (std::size_t s = 0; s < c.sensors.size(); ++s) {
    if (c.sensors[s].topic == name) {
      InputRoute r;
      r.kind = InputKind::kCloud;
      r.sensor = s;
      return expect(kCloudType, "sensors[].topic", r);
    }
  }
  if (c.pose_source == PoseSource::kOdometry && c.pose_topic == name) {
    InputRoute r;
    r.kind = InputKind::kOdometry;
    return expect(kOdometryType, "pose.topic", r);
  }
  if (c.tf.enabled && c.tf.topic == name) {
    InputRoute r;
    r.kind = InputKind::kTf;
    return expect(kTfType, "tf.topic", r);
  }
  if (c.tf.enabled && c.tf.static_topic == name) {
    InputRoute r;
    r.kind = InputKind::kTfStatic;
    return expect(kTfType, "tf.static_topic", r);
  }
  if (impl_->assembler.moving_self_filter_active() && c.robot.joint_states_topic == name) {
    InputRoute r;
    r.kind = InputKind::kJointState;
    return expect(kJointStateType, "robot.joint_states_topic", r);
  }
  return Status::Ok();
}

Status ReplayDriver::Offer(const InputRoute& route, std::int64_t time_ns, const std::uint8_t* cdr,
                           std::size_t size, ReplaySink* sink) noexcept {
  Impl& m = *impl_;
  VOXTRAV_RETURN_IF_ERROR(m.Advance(time_ns, sink));
  ++m.counters.messages;
  switch (route.kind) {
    case InputKind::kCloud: {
      const std::size_t s = route.sensor;
      if (m.queues[s].full()) VOXTRAV_RETURN_IF_ERROR(m.MakeRoom(s, sink));
      Impl::QueuedCloud& slot = m.queues[s].tail();
      if (!DecodeCdr(m.cloud_type, cdr, size, &slot.msg)) {
        ++m.counters.undecodable_clouds[s];
        return Status::Ok();
      }
      slot.time_ns = m.now_ns;
      ++m.queues[s].count;
      m.last_cloud_ns[s] = m.now_ns;
      break;
    }
    case InputKind::kOdometry:
      if (!DecodeCdr(m.odom_type, cdr, size, &m.odom)) {
        ++m.counters.undecodable_poses;
        return Status::Ok();
      }
      ++m.counters.poses_received;
      if (input::PoseDecoder::Decode(m.odom, &m.poses).ok()) {
        m.last_pose_ns = m.now_ns;
      } else {
        ++m.counters.poses_rejected;
      }
      break;
    case InputKind::kTf:
    case InputKind::kTfStatic: {
      const bool dynamic = route.kind == InputKind::kTf;
      const bool pose_from_tf = dynamic && m.config.pose_source == PoseSource::kTf;
      if (!DecodeCdr(m.tf_type, cdr, size, &m.tf_msg)) {
        ++m.counters.undecodable_tf;
        if (pose_from_tf) ++m.counters.undecodable_poses;
        return Status::Ok();
      }
      // A bad transform is counted by the buffer (by reason) and skipped, never fatal.
      input::TfDecodeStats st;
      (void)input::DecodeTf(m.tf_msg,
                            dynamic ? input::LinkKind::kDynamic : input::LinkKind::kStatic, &m.tf,
                            pose_from_tf ? &m.feed : nullptr, &st)
          .ok();
      if (pose_from_tf) {
        m.counters.poses_received += st.poses + st.pose_failures;
        m.counters.poses_rejected += st.pose_failures;
        if (st.poses != 0) m.last_pose_ns = m.now_ns;
      }
      break;
    }
    case InputKind::kJointState:
      if (!DecodeCdr(m.joint_type, cdr, size, &m.joint_msg)) {
        ++m.counters.undecodable_joint_states;
        return Status::Ok();
      }
      // A rejected message is counted by the buffer (by reason), never fatal.
      (void)m.joints.Insert(m.joint_msg).ok();
      break;
  }
  return m.Pump(m.now_ns, sink);
}

Status ReplayDriver::Finish(ReplaySink* sink) noexcept {
  Impl& m = *impl_;
  if (!m.started) VOXTRAV_RETURN_IF_ERROR(m.Advance(0, sink));
  const std::int64_t wait_ns =
      static_cast<std::int64_t>(std::max(m.config.sensor_timeout_ms, m.config.pose_wait_ms) * 1e6);
  // Every queued cloud's time is <= now, so each pending sweep is due at now + wait.
  VOXTRAV_RETURN_IF_ERROR(m.Advance(m.now_ns + wait_ns + 1, sink));
  return m.EmitDiagnostics(m.now_ns, sink);
}

std::int64_t ReplayDriver::now_ns() const noexcept { return impl_->now_ns; }
const ReplayCounters& ReplayDriver::counters() const noexcept { return impl_->counters; }
const PipelineConfig& ReplayDriver::config() const noexcept { return impl_->config; }
const input::SweepAssembler& ReplayDriver::assembler() const noexcept { return impl_->assembler; }
const ModelIdentity& ReplayDriver::model() const noexcept { return impl_->inference->identity(); }
const std::vector<std::string>& ReplayDriver::channel_names() const noexcept {
  return impl_->inference->channel_names();
}

}  // namespace voxtrav::pipeline
