#include "voxtrav/runtime/input/scan_assembly.hpp"

#include <algorithm>
#include <cmath>
#include <new>
#include <string_view>

#include "sensor_msgs/msg/PointCloud2.h"

namespace voxtrav::input {

Status Scan::Plan(std::size_t max_rays) {
  try {
    rays.reset(new kernels::ScanRay[max_rays]());
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "scan: out of memory for {} rays", max_rays);
  }
  capacity = max_rays;
  count = 0;
  return Status::Ok();
}

double YawOf(const Eigen::Quaterniond& q) noexcept {
  return std::atan2(2.0 * (q.w() * q.z() + q.x() * q.y()),
                    1.0 - 2.0 * (q.y() * q.y() + q.z() * q.z()));
}

Status Deskewer::Plan() {
  try {
    cache_.reset(new Entry[kCacheEntries]());
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "deskew: out of memory");
  }
  return Status::Ok();
}

namespace {

// The self filters on one point (base frame, at its time t_ns): true when it is dropped (counted
// under the first filter containing it). Never allocates.
inline bool SelfFiltered(const Eigen::Vector3f& p_base, std::int64_t t_ns,
                         const input::SelfFilter* fixed, const MovingFilterInput& moving,
                         DeskewStats* stats) noexcept {
  if (fixed != nullptr && fixed->Contains(p_base)) {
    ++stats->self_filtered;
    return true;
  }
  if (moving.filter == nullptr) return false;
  switch (moving.filter->Test(p_base, t_ns, *moving.joints)) {
    case input::MovingHit::kInside: ++stats->self_filtered_moving; return true;
    case input::MovingHit::kNoJoints: ++stats->no_joints; return false;
    case input::MovingHit::kOutside: break;
  }
  return false;
}

}  // namespace

std::size_t Deskewer::Run(const input::PointBuffer& cloud, const input::PoseBuffer& poses,
                          const CloudTransforms& ct, double min_range_m, kernels::ScanRay* out,
                          std::size_t capacity, DeskewStats* stats,
                          const input::SelfFilter* self_filter,
                          const MovingFilterInput& moving_in) noexcept {
  for (std::size_t i = 0; i < kCacheEntries; ++i) cache_[i].used = false;
  const float min_range_sq = static_cast<float>(min_range_m * min_range_m);
  const Eigen::Isometry3d& T_base_sensor = ct.T_base_sensor;
  // The sensor-to-base map for the self filter (rigid: the same at every point time).
  const Eigen::Matrix3f R_base_sensor = T_base_sensor.linear().cast<float>();
  const Eigen::Vector3f t_base_sensor = T_base_sensor.translation().cast<float>();
  const bool sensor_frame = ct.mode == CloudFrameMode::kSensor;
  if (self_filter != nullptr && self_filter->empty()) self_filter = nullptr;
  MovingFilterInput moving = moving_in;
  if (moving.filter == nullptr || moving.joints == nullptr || moving.filter->empty()) {
    moving = MovingFilterInput{};
  }
  const bool any_filter = self_filter != nullptr || moving.filter != nullptr;
  std::size_t n = 0;
  for (const input::Point& p : cloud) {
    // Fibonacci hashing of the time: equal times share an entry; a collision recomputes.
    const std::uint64_t h = (static_cast<std::uint64_t>(p.t_ns) * 0x9E3779B97F4A7C15ull) >> 53;
    Entry& e = cache_[h & (kCacheEntries - 1)];
    if (!e.used || e.t_ns != p.t_ns) {
      Eigen::Isometry3d T_odom_base;
      e.t_ns = p.t_ns;
      e.used = true;
      e.no_transform = false;
      e.valid = poses.TryQuery(p.t_ns, &T_odom_base) == input::PoseQuery::kOk;
      if (e.valid) {
        const Eigen::Isometry3d T_odom_sensor = T_odom_base * T_base_sensor;
        e.R = T_odom_sensor.linear().cast<float>();
        e.o = T_odom_sensor.translation().cast<float>();
      }
      if (e.valid && !sensor_frame) {
        Eigen::Isometry3d T_base_F = ct.T_fixed;
        if (ct.mode == CloudFrameMode::kRobotMoving) {
          input::RigidTransform T;
          e.valid = ct.tf->TryLookup(ct.base, ct.frame, p.t_ns, &T) == input::TfLookup::kOk;
          e.no_transform = !e.valid;
          T_base_F = T.ToIsometry();
        } else if (ct.mode == CloudFrameMode::kWorld) {
          T_base_F = T_odom_base.inverse(Eigen::Isometry) * ct.T_fixed;
        }
        const Eigen::Isometry3d T_odom_F =
            ct.mode == CloudFrameMode::kWorld ? ct.T_fixed : T_odom_base * T_base_F;
        e.R = T_odom_F.linear().cast<float>();
        e.oF = T_odom_F.translation().cast<float>();
        e.Rb = T_base_F.linear().cast<float>();
        e.tb = T_base_F.translation().cast<float>();
      }
    }
    if (!e.valid) {
      if (e.no_transform) {
        ++stats->no_transform;
      } else {
        ++stats->no_pose;
      }
      continue;
    }
    const Eigen::Vector3f p_cloud(p.x, p.y, p.z);
    Eigen::Vector3f end;
    if (sensor_frame) {
      if (p_cloud.squaredNorm() < min_range_sq) {
        ++stats->too_close;
        continue;
      }
      if (any_filter &&
          SelfFiltered(R_base_sensor * p_cloud + t_base_sensor, p.t_ns, self_filter, moving, stats)) {
        continue;
      }
      end = e.R * p_cloud + e.o;
    } else {
      const Eigen::Vector3f p_base = e.Rb * p_cloud + e.tb;
      if ((p_base - t_base_sensor).squaredNorm() < min_range_sq) {
        ++stats->too_close;
        continue;
      }
      if (any_filter && SelfFiltered(p_base, p.t_ns, self_filter, moving, stats)) continue;
      end = e.R * p_cloud + e.oF;
    }
    if (n == capacity) break;  // not reached: callers size `out` for the cloud's point budget
    kernels::ScanRay& r = out[n++];
    r.ox = e.o.x();
    r.oy = e.o.y();
    r.oz = e.o.z();
    r.ex = end.x();
    r.ey = end.y();
    r.ez = end.z();
    r.no_return = 0;
    ++stats->kept;
  }
  return n;
}

const char* ExtrinsicSourceName(ExtrinsicSource s) noexcept {
  switch (s) {
    case ExtrinsicSource::kConfig: return "yaml";
    case ExtrinsicSource::kUrdf: return "urdf";
    case ExtrinsicSource::kTfStatic: return "tf_static";
  }
  return "unknown";
}

Status SweepAssembler::Plan(const SweepConfig& config) {
  VOXTRAV_RETURN_IF_ERROR(config.Validate());
  sensors_ = config.sensors;
  extrinsics_.clear();
  VOXTRAV_RETURN_IF_ERROR(self_filter_.Plan({}));
  VOXTRAV_RETURN_IF_ERROR(moving_filter_.Plan(input::KinematicTree{}, 1, 1));
  meshes_skipped_ = 0;
  robot_warning_.clear();
  slots_.clear();
  slots_.resize(sensors_.size());
  unresolvable_ = 0;
  for (std::size_t s = 0; s < kMaxSensors; ++s) {
    counters_.unresolvable[s].store(false, std::memory_order_relaxed);
  }
  max_rays_ = 0;
  odom_frame_ = config.odom_frame;
  base_frame_ = config.base_frame;
  tf_enabled_ = config.tf_enabled;

  input::RobotModel robot;
  const bool have_urdf = !config.robot.urdf_path.empty();
  if (have_urdf) {
    VOXTRAV_RETURN_IF_ERROR(robot.Load(config.robot.urdf_path, config.base_frame,
                                       config.base_aliases)
                                .WithContext("robot.urdf"));
  }
  for (std::size_t s = 0; s < sensors_.size(); ++s) {
    SensorConfig& sc = sensors_[s];
    SensorExtrinsic e;
    if (sc.extrinsic_from_config) {
      e.T_base_sensor = sc.T_base_sensor();
      e.source = ExtrinsicSource::kConfig;
      // The URDF may describe the same mount: keep the config's, but remember the difference.
      // A link on a moving joint is not an error here (the config's extrinsic is used).
      Eigen::Isometry3d T_urdf;
      if (have_urdf && robot.HasLink(sc.frame_id) && robot.TBaseLink(sc.frame_id, &T_urdf).ok()) {
        e.urdf_has_link = true;
        e.T_base_sensor_urdf = T_urdf;
        e.urdf_difference_m = (T_urdf.translation() - e.T_base_sensor.translation()).norm();
        e.urdf_difference_deg =
            Eigen::AngleAxisd(T_urdf.linear().transpose() * e.T_base_sensor.linear()).angle() *
            180.0 / M_PI;
      }
    } else if (config.tf_enabled && !(have_urdf && robot.HasLink(sc.frame_id))) {
      // Composed from /tf_static once it arrives (TryAssemble).
      e.source = ExtrinsicSource::kTfStatic;
      e.known = false;
    } else {
      // Validate() guarantees a URDF for sensors without a config extrinsic and without TF.
      Eigen::Isometry3d T_urdf;
      VOXTRAV_RETURN_IF_ERROR(robot.TBaseLink(sc.frame_id, &T_urdf)
                                  .WithContext("sensor " + sc.name + ": extrinsic from robot.urdf"));
      e.T_base_sensor = T_urdf;
      e.source = ExtrinsicSource::kUrdf;
      sc.translation = T_urdf.translation();
      sc.rotation = Eigen::Quaterniond(T_urdf.linear()).normalized();
    }
    counters_.extrinsic_known[s].store(e.known, std::memory_order_relaxed);
    extrinsics_.push_back(e);
    input::CloudDecoderConfig dc;
    dc.max_points = sensors_[s].max_points;
    dc.time_mode = config.time_field;
    VOXTRAV_RETURN_IF_ERROR(input::CloudDecoder::Create(dc, &slots_[s].decoder)
                                .WithContext("sensor " + sensors_[s].name));
    VOXTRAV_RETURN_IF_ERROR(slots_[s].decoder->PlanBuffer(&slots_[s].buffer));
    max_rays_ += sensors_[s].max_points;
  }
  if (have_urdf && config.robot.self_filter) {
    input::SelfFilterBodySet set;
    VOXTRAV_RETURN_IF_ERROR(robot.SelfFilterBodies(config.robot.self_filter_padding_m, &set)
                                .WithContext("robot.self_filter"));
    VOXTRAV_RETURN_IF_ERROR(self_filter_.Plan(set.bodies).WithContext("robot.self_filter"));
    meshes_skipped_ = set.meshes_skipped;
    robot_warning_ = set.warning;
    if (!config.robot.joint_states_topic.empty()) {
      input::KinematicTree tree;
      VOXTRAV_RETURN_IF_ERROR(robot.MovingTree(config.robot.self_filter_padding_m, &tree)
                                  .WithContext("robot.self_filter"));
      // Point times of one sweep: its clouds' stamps within merge_tolerance_ms, each cloud up to a
      // 5 Hz LiDAR's revolution (200 ms) long.
      const auto span_ns = static_cast<std::int64_t>((config.merge_tolerance_ms + 200.0) * 1e6);
      VOXTRAV_RETURN_IF_ERROR(
          moving_filter_
              .Plan(tree, static_cast<std::int64_t>(config.robot.joint_bucket_ms * 1e6), span_ns)
              .WithContext("robot.self_filter"));
      meshes_skipped_ += tree.meshes_skipped();
      if (!tree.warning().empty()) {
        robot_warning_ += (robot_warning_.empty() ? "" : "; ") + tree.warning();
      }
    }
  }
  VOXTRAV_RETURN_IF_ERROR(deskewer_.Plan());
  merge_tolerance_ns_ = static_cast<std::int64_t>(config.merge_tolerance_ms * 1e6);
  sensor_timeout_ns_ = static_cast<std::int64_t>(config.sensor_timeout_ms * 1e6);
  pose_wait_ns_ = static_cast<std::int64_t>(config.pose_wait_ms * 1e6);
  min_range_m_ = config.min_range_m;
  return Status::Ok();
}

std::vector<input::JointSpec> SweepAssembler::moving_joint_specs() const {
  std::vector<input::JointSpec> specs;
  for (const input::KinematicJoint& j : moving_filter_.tree().joints()) {
    specs.push_back(input::JointSpec{j.name, j.type == input::JointType::kContinuous});
  }
  return specs;
}

Status SweepAssembler::Offer(std::size_t s, const sensor_msgs::msg::PointCloud2& cloud,
                             std::int64_t receive_ns) noexcept {
  Slot& slot = slots_[s];
  slot.pending = false;
  const Status st = slot.decoder->Decode(cloud, &slot.buffer);
  if (!st.ok()) return st;
  if (!tf_enabled_ && slot.buffer.frame_id() != sensors_[s].frame_id) {
    counters_.frame_mismatch[s].fetch_add(1, std::memory_order_relaxed);
    return Status::Error(StatusCode::kInvalidArgument,
                         "sensor {}: cloud in frame '{}', expected '{}'", sensors_[s].name,
                         slot.buffer.frame_id(), sensors_[s].frame_id);
  }
  counters_.clouds[s].fetch_add(1, std::memory_order_relaxed);
  slot.pending = true;
  slot.receive_ns = receive_ns;
  return Status::Ok();
}

bool SweepAssembler::ResolveCloud(std::size_t s, const input::TransformBuffer* tf,
                                  CloudTransforms* out) noexcept {
  using input::TransformBuffer;
  SensorExtrinsic& e = extrinsics_[s];
  if (e.source == ExtrinsicSource::kTfStatic && tf != nullptr &&
      (!e.known || e.static_generation != tf->static_generation())) {
    input::RigidTransform T;
    if (tf->LookupStatic(tf->Find(base_frame_), tf->Find(sensors_[s].frame_id), &T).ok()) {
      e.T_base_sensor = T.ToIsometry();
      e.static_generation = tf->static_generation();
      e.known = true;
      counters_.extrinsic_known[s].store(true, std::memory_order_relaxed);
    }
  }
  if (!e.known) return false;
  *out = CloudTransforms{};
  out->T_base_sensor = e.T_base_sensor;
  const input::PointBuffer& cloud = slots_[s].buffer;
  const std::string_view frame = cloud.frame_id();
  if (frame == sensors_[s].frame_id) return true;  // kSensor
  out->mode = CloudFrameMode::kWorld;
  if (frame == odom_frame_) return true;  // already in odom: T_odom_F = identity
  if (tf == nullptr) return false;
  const TransformBuffer::FrameId f = tf->Find(frame);
  const TransformBuffer::FrameId base = tf->Find(base_frame_);
  const TransformBuffer::FrameId odom = tf->Find(odom_frame_);
  if (f == TransformBuffer::kNoFrame) return false;
  input::RigidTransform T;
  if (base != TransformBuffer::kNoFrame && tf->Connected(f, base) &&
      !(odom != TransformBuffer::kNoFrame && tf->OnPath(f, base, odom))) {
    // On the robot: T_base_F once (all links static), else per point time (Deskewer).
    const Status rigid = tf->LookupStatic(base, f, &T);
    if (!rigid.ok() && rigid.code() != StatusCode::kUnsupported) return false;
    out->mode = rigid.ok() ? CloudFrameMode::kRobotRigid : CloudFrameMode::kRobotMoving;
    out->T_fixed = T.ToIsometry();
    out->tf = tf;
    out->base = base;
    out->frame = f;
    return true;
  }
  if (odom == TransformBuffer::kNoFrame || !tf->Lookup(odom, f, cloud.stamp_ns(), &T).ok()) {
    return false;
  }
  out->T_fixed = T.ToIsometry();  // T_odom_F at the stamp
  return true;
}

bool SweepAssembler::TryAssemble(std::int64_t now_ns, const input::PoseBuffer& poses, Scan* out,
                                 const input::TransformBuffer* tf,
                                 const input::JointStateBuffer* joints) noexcept {
  const std::size_t ns = slots_.size();
  bool any = false;
  std::int64_t ref = 0;
  for (std::size_t s = 0; s < ns; ++s) {
    if (!slots_[s].pending) continue;
    if (!any || slots_[s].buffer.stamp_ns() < ref) ref = slots_[s].buffer.stamp_ns();
    any = true;
  }
  if (!any) return false;

  // Members of the earliest sweep; a sensor is settled when it contributed or moved on.
  std::uint32_t members = 0;
  std::size_t settled = 0;
  std::int64_t first_receive = 0, last_receive = 0, newest_point = 0;
  for (std::size_t s = 0; s < ns; ++s) {
    const Slot& slot = slots_[s];
    if (!slot.pending) continue;
    ++settled;
    if (slot.buffer.stamp_ns() - ref >= merge_tolerance_ns_) continue;  // a later sweep
    if (members == 0 || slot.receive_ns < first_receive) first_receive = slot.receive_ns;
    if (members == 0 || slot.receive_ns > last_receive) last_receive = slot.receive_ns;
    if (members == 0 || slot.buffer.max_time_ns() > newest_point) {
      newest_point = slot.buffer.max_time_ns();
    }
    members |= 1u << s;
  }
  const bool complete = settled == ns;
  if (!complete && now_ns - first_receive < sensor_timeout_ns_) return false;
  const bool poses_cover = !poses.empty() && poses.newest_ns() >= newest_point;
  std::array<CloudTransforms, kMaxSensors> transforms;
  std::uint32_t resolved = 0;
  bool tf_covers = true;  // every moving robot-frame cloud's links reach its newest point
  for (std::size_t s = 0; s < ns; ++s) {
    if ((members & (1u << s)) == 0 || !ResolveCloud(s, tf, &transforms[s])) continue;
    resolved |= 1u << s;
    const CloudTransforms& ct = transforms[s];
    input::RigidTransform T;
    if (ct.mode == CloudFrameMode::kRobotMoving &&
        ct.tf->TryLookup(ct.base, ct.frame, slots_[s].buffer.max_time_ns(), &T) !=
            input::TfLookup::kOk) {
      tf_covers = false;
    }
  }
  // Joint states: waited for only while they flow (a silent publisher never delays a sweep).
  const bool moving = joints != nullptr && !moving_filter_.empty();
  const bool joints_cover =
      !moving || !joints->Live(newest_point) || joints->Covers(newest_point);
  // Sensors known unresolvable (their last cloud was dropped as no_transform) are not waited for.
  const std::uint32_t awaited = members & ~unresolvable_;
  if ((!poses_cover || !tf_covers || !joints_cover || (resolved & awaited) != awaited) &&
      now_ns - last_receive < pose_wait_ns_) {
    return false;
  }

  DeskewStats stats;
  MovingFilterInput moving_input;
  if (moving) {
    moving_filter_.BeginSweep();
    moving_input = MovingFilterInput{&moving_filter_, joints};
  }
  out->count = 0;
  for (std::size_t s = 0; s < ns; ++s) {
    if ((members & (1u << s)) == 0) continue;
    slots_[s].pending = false;
    if ((resolved & (1u << s)) == 0) {
      counters_.no_transform[s].fetch_add(1, std::memory_order_relaxed);
      if ((unresolvable_ & (1u << s)) != 0) {
        counters_.no_transform_unwaited[s].fetch_add(1, std::memory_order_relaxed);
      }
      unresolvable_ |= 1u << s;
      counters_.unresolvable[s].store(true, std::memory_order_relaxed);
      continue;
    }
    if ((unresolvable_ & (1u << s)) != 0) {
      unresolvable_ &= ~(1u << s);
      counters_.unresolvable[s].store(false, std::memory_order_relaxed);
    }
    if (transforms[s].mode == CloudFrameMode::kWorld) {
      counters_.registered_clouds[s].fetch_add(1, std::memory_order_relaxed);
    }
    out->count += deskewer_.Run(slots_[s].buffer, poses, transforms[s], min_range_m_,
                                out->rays.get() + out->count, out->capacity - out->count, &stats,
                                &self_filter_, moving_input);
  }
  counters_.points_kept.fetch_add(stats.kept, std::memory_order_relaxed);
  counters_.points_no_pose.fetch_add(stats.no_pose, std::memory_order_relaxed);
  counters_.points_too_close.fetch_add(stats.too_close, std::memory_order_relaxed);
  counters_.points_self_filtered.fetch_add(stats.self_filtered, std::memory_order_relaxed);
  counters_.points_self_filtered_moving.fetch_add(stats.self_filtered_moving,
                                                  std::memory_order_relaxed);
  counters_.points_no_joints.fetch_add(stats.no_joints, std::memory_order_relaxed);
  if (stats.no_joints != 0) counters_.joint_stale_sweeps.fetch_add(1, std::memory_order_relaxed);
  counters_.points_no_transform.fetch_add(stats.no_transform, std::memory_order_relaxed);
  if (static_cast<std::size_t>(__builtin_popcount(members)) != ns) {
    counters_.incomplete_sweeps.fetch_add(1, std::memory_order_relaxed);
  }
  if (out->count == 0 || poses.empty()) {
    counters_.empty_sweeps.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const input::PoseSample& newest = poses.At(poses.size() - 1);
  out->stamp_ns = ref;
  out->newest_point_ns = newest_point;
  out->pose_ns = newest.t_ns;
  out->p_odom_base = newest.position;
  out->yaw = YawOf(newest.orientation);
  out->first_receive_ns = first_receive;
  out->assembled_ns = now_ns;
  out->sensor_mask = members;
  counters_.sweeps.fetch_add(1, std::memory_order_relaxed);
  return true;
}

}  // namespace voxtrav::input
