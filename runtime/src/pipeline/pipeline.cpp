// The daemon's wiring: Create plans every stage and buffer (Pipeline::Impl, pipeline_impl.hpp);
// Start creates the DDS endpoints and starts the stage threads (their loops: stage_threads.cpp);
// Stop joins them; Reset, Snapshot and ApplySettings post requests the threads take at their safe
// points.
#include "voxtrav/runtime/pipeline/pipeline.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <thread>

#include "pipeline_impl.hpp"

namespace voxtrav::pipeline {

namespace {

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

  m.assemble_thread = std::thread(&Impl::AssembleLoop, this, std::ref(m));
  m.map_thread = std::thread(&Impl::MapLoop, this, std::ref(m));
  m.infer_thread = std::thread(&Impl::InferLoop, this, std::ref(m));
  m.diag_thread = std::thread(&Impl::DiagnosticsLoop, this, std::ref(m));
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
