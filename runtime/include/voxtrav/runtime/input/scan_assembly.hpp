// Scan assembly: decoded LiDAR clouds + the pose history (+ the TF tree) -> one deskewed, merged
// sweep of rays in the odometry frame, ready for OccupancyMap::Integrate.
//
// Frames: the cloud's frame F (its header.frame_id) and the sensor's frame S
// (sensors[].frame_id, whose extrinsic T_base_sensor gives every ray's origin) may differ. Each
// cloud is resolved once, when its sweep is assembled, into one of four cases:
//   sensor  F = S (the usual driver output):
//             T_odom_sensor(t) = T_odom_base(t) * T_base_sensor
//             ray end    = T_odom_sensor(t) * p_sensor
//             ray origin = T_odom_sensor(t).translation()
//   robot   F is connected to the base in the TF tree without passing through frames.odom (base
//           itself or an alias, base_footprint, a mount link; a driver that already transformed
//           into base_link): ray end = T_odom_base(t) * T_base_F(t) * p_F, origin as above.
//           T_base_F is composed once per cloud when its chain is all static, else looked up at
//           every point time (points whose time no /tf sample brackets are dropped, counted as
//           no_transform).
//   world   F is frames.odom, or reaches the base only through frames.odom (map, a registration
//           node's frame): the points are already registered (the driver deskewed them), so they
//           are NOT deskewed: ray end = T_odom_F(stamp) * p_F with the one transform at the
//           cloud's header stamp (identity for odom itself); ray origin = T_odom_sensor(t) at each
//           point's own time as above. Counted per sensor (registered_clouds).
//   none    F or T_base_sensor cannot be resolved yet (a frame not in the tree, /tf_static not
//           received): the sweep waits up to pose_wait_ms as for a pose, then the cloud is
//           dropped and counted (no_transform), and the sensor is known unresolvable
//           (counters().unresolvable): its later clouds are still resolved at every sweep (a few
//           hash and tree lookups), but a sweep no longer waits for them; one that does not
//           resolve is dropped at once (also counted in no_transform_unwaited) until one
//           resolves again. Without TF (tf.enabled false) a cloud in another frame than S is
//           rejected at Offer (frame_mismatch), as before TF support.
// with T_odom_base(t) interpolated by PoseBuffer::Query at the point's own time t (PointBuffer's
// per-point t_ns). Points are dropped (and counted) when no pose brackets their time (before the
// oldest or after the newest pose), when they lie closer than min_range_m to their sensor origin
// (self hits, dust on the window), or when the self filter is on and the point, in the base frame
// (p_base = T_base_F * p_F, the robot at the point's own time, before deskew into odom), lies
// inside a collision body of a link rigidly attached to the base (input/robot_model.hpp), or, with
// joint states (robot.joint_states_topic), inside a body of a link on a moving joint posed at the
// point's time (input/moving_self_filter.hpp; counted apart: self_filtered_moving). A point whose
// time the joint history does not answer is tested against the fixed bodies only (counted:
// no_joints, and the sweep in joint_stale_sweeps). A dropped point is counted once, under the
// first of these reasons in this order. Non-finite points were already dropped by the CloudDecoder. The sensor
// case computes exactly what it computed before the other cases existed (bit for bit).
//
// Extrinsics: T_base_sensor of each sensor comes from, in this order: the YAML
// (SensorConfig::extrinsic_from_config), the URDF link named the sensor's frame_id
// (robot.urdf_path; resolved in Plan), else /tf_static (tf.enabled): the chain of static links
// between the base and the sensor frame, composed by TransformBuffer::LookupStatic when a sweep is
// assembled, again whenever the static tree changed, never before it arrived (the sensor's clouds
// wait, then are dropped as no_transform). T_base_sensor(s) is the single source of it: callers
// must not use SweepConfig::sensors[s].T_base_sensor(), which is unset for the other sources.
// Poses of equal time are computed once: a small direct-mapped cache keyed by t_ns holds the
// per-time transforms, so a cloud whose beams fire together (one time per azimuth step) costs one
// pose query per distinct time. The cache is exact (it never reuses a pose for another time).
//
// Merge: a sweep is the set of at most one cloud per sensor whose header stamps lie within
// merge_tolerance_ms of the earliest pending one. It is emitted once every sensor has contributed
// (or has moved on to a later sweep), or incomplete once sensor_timeout_ms passed since its first
// cloud arrived (a silent sensor); either way only once the pose history reaches its newest point,
// every cloud's frame resolves (but a sensor known unresolvable's, see "none"), every robot
// cloud on a moving chain has its /tf links' samples reach the cloud's newest point time and, with
// the moving self filter, the joint states reach the newest point time (waited for only while
// they are live: JointStateBuffer::Live; a silent joint-state publisher never delays a sweep), or
// pose_wait_ms passed since its last cloud arrived.
//
// Load / Plan / Run: Plan() allocates every buffer (decoders, one PointBuffer per sensor, the pose
// cache); Offer() and TryAssemble() never allocate, lock or throw, format nothing per point (pose
// and transform lookups use PoseBuffer::TryQuery / TransformBuffer::TryLookup), and run loops
// bounded by the configured point budgets.
// Thread-safety: one owner thread calls Plan, Offer, TryAssemble (and owns the PoseBuffer and
// TransformBuffer it passes); counters() may be read from any thread (relaxed atomics).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/cloud_decoder.hpp"
#include "voxtrav/runtime/input/joint_state_buffer.hpp"
#include "voxtrav/runtime/input/moving_self_filter.hpp"
#include "voxtrav/runtime/input/point_buffer.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/input/robot_model.hpp"
#include "voxtrav/runtime/input/transform_buffer.hpp"
#include "voxtrav/kernels/ray_walk.hpp"
#include "voxtrav/runtime/input/sweep_config.hpp"

namespace sensor_msgs::msg {
class PointCloud2;
}  // namespace sensor_msgs::msg

namespace voxtrav::input {

// One merged, deskewed sweep. Owns its ray storage (Plan allocates it once).
struct Scan {
  std::unique_ptr<kernels::ScanRay[]> rays;  // odom frame, metres
  std::size_t capacity = 0;
  std::size_t count = 0;
  std::int64_t stamp_ns = 0;         // earliest header stamp of its clouds (sweep start), ns
  std::int64_t newest_point_ns = 0;  // latest point time, ns
  // T_odom_base at pose_ns, the newest pose when the sweep was assembled: the window centre.
  std::int64_t pose_ns = 0;
  Eigen::Vector3d p_odom_base = Eigen::Vector3d::Zero();  // metres, odom
  double yaw = 0.0;                                        // radians about odom +z
  std::int64_t first_receive_ns = 0;  // MonotonicNs: first cloud of the sweep taken from DDS
  std::int64_t assembled_ns = 0;      // MonotonicNs
  std::uint32_t sensor_mask = 0;      // bit i: sensor i contributed
  // The daemon's reset generation requested when it was assembled (pipeline.hpp); 0 otherwise.
  std::uint64_t reset_epoch = 0;

  Status Plan(std::size_t max_rays);  // allocates
};

struct DeskewStats {
  std::uint64_t kept = 0;
  std::uint64_t no_pose = 0;    // no pose brackets the point's time
  std::uint64_t no_transform = 0;  // a robot-frame cloud: no /tf sample brackets the point's time
  std::uint64_t too_close = 0;  // closer than min_range_m to the sensor
  std::uint64_t self_filtered = 0;  // inside the robot's own (base-fixed) collision bodies
  std::uint64_t self_filtered_moving = 0;  // inside a moving link's body at the point's time
  std::uint64_t no_joints = 0;  // moving bodies not tested: no joint state at the point's time
};

// How a cloud's frame F relates to the base and odom (see the header comment).
enum class CloudFrameMode : std::uint8_t { kSensor = 0, kRobotRigid, kRobotMoving, kWorld };

// What Deskewer::Run needs to place one cloud's points.
struct CloudTransforms {
  CloudFrameMode mode = CloudFrameMode::kSensor;
  Eigen::Isometry3d T_base_sensor = Eigen::Isometry3d::Identity();  // ray origins
  // kRobotRigid: T_base_F; kWorld: T_odom_F at the cloud's stamp; unused otherwise.
  Eigen::Isometry3d T_fixed = Eigen::Isometry3d::Identity();
  // kRobotMoving: T_base_F(t) is looked up in `tf` per point time (not owned).
  const input::TransformBuffer* tf = nullptr;
  input::TransformBuffer::FrameId base = input::TransformBuffer::kNoFrame;
  input::TransformBuffer::FrameId frame = input::TransformBuffer::kNoFrame;
};

// The moving self filter and the joint history it poses its bodies with (neither owned).
struct MovingFilterInput {
  input::MovingSelfFilter* filter = nullptr;
  const input::JointStateBuffer* joints = nullptr;
};

// Deskews one decoded cloud into rays written at out[0..]. Returns the number written; at most
// `capacity` (the caller sizes out for the cloud's point budget, so no point is cut). self_filter:
// null (off), or tested with each point in the base frame; moving: the moving bodies (both members
// non-null: on; tested after the fixed bodies, at each point's time). Adds to *stats. Never
// allocates.
class Deskewer {
 public:
  static constexpr std::size_t kCacheEntries = 2048;  // power of two

  Status Plan();  // allocates the pose cache
  std::size_t Run(const input::PointBuffer& cloud, const input::PoseBuffer& poses,
                  const CloudTransforms& transforms, double min_range_m, kernels::ScanRay* out,
                  std::size_t capacity, DeskewStats* stats,
                  const input::SelfFilter* self_filter = nullptr,
                  const MovingFilterInput& moving = {}) noexcept;

 private:
  struct Entry {
    std::int64_t t_ns = 0;
    bool valid = false;         // a pose (and, kRobotMoving, a transform) was found for t_ns
    bool no_transform = false;  // kRobotMoving: the pose was found, the transform was not
    bool used = false;          // entry filled in this Run
    Eigen::Matrix3f R;   // odom <- F (sensor case: odom <- sensor)
    Eigen::Vector3f o;   // sensor origin, odom
    Eigen::Vector3f oF;  // F's origin, odom (other cases; the sensor case uses o)
    Eigen::Matrix3f Rb;  // base <- F (other cases)
    Eigen::Vector3f tb;  // F's origin, base (other cases)
  };
  std::unique_ptr<Entry[]> cache_;
};

// Counters since Plan; relaxed atomics, readable from any thread.
struct AssemblyCounters {
  std::array<std::atomic<std::uint64_t>, kMaxSensors> clouds{};          // accepted per sensor
  std::array<std::atomic<std::uint64_t>, kMaxSensors> frame_mismatch{};  // wrong header.frame_id
  std::atomic<std::uint64_t> sweeps{0};             // emitted with at least one ray
  std::atomic<std::uint64_t> incomplete_sweeps{0};  // emitted without every sensor
  std::atomic<std::uint64_t> empty_sweeps{0};       // every point dropped (e.g. before any pose)
  std::atomic<std::uint64_t> points_kept{0};
  std::atomic<std::uint64_t> points_no_pose{0};
  std::atomic<std::uint64_t> points_too_close{0};
  std::atomic<std::uint64_t> points_self_filtered{0};  // inside the robot's base-fixed bodies
  std::atomic<std::uint64_t> points_self_filtered_moving{0};  // inside a moving link's body
  std::atomic<std::uint64_t> points_no_joints{0};  // moving bodies untested: no joint state
  // Sweeps with at least one such point (joint states missing or stale: fixed bodies only).
  std::atomic<std::uint64_t> joint_stale_sweeps{0};
  std::atomic<std::uint64_t> points_no_transform{0};   // robot-frame clouds: no /tf at the time
  // Clouds whose frame or T_base_sensor could not be resolved in time (dropped whole).
  std::array<std::atomic<std::uint64_t>, kMaxSensors> no_transform{};
  // Of those, dropped without waiting: the sensor was known unresolvable (header comment, none).
  std::array<std::atomic<std::uint64_t>, kMaxSensors> no_transform_unwaited{};
  // Whether the sensor's last cloud could not be resolved (sweeps do not wait for it).
  std::array<std::atomic<bool>, kMaxSensors> unresolvable{};
  // Clouds taken in a world frame (odom, or beyond it: already registered, not deskewed).
  std::array<std::atomic<std::uint64_t>, kMaxSensors> registered_clouds{};
  // Whether the sensor's T_base_sensor is known (always for yaml and urdf; tf_static once it
  // arrived).
  std::array<std::atomic<bool>, kMaxSensors> extrinsic_known{};
};

// Where a sensor's resolved T_base_sensor came from.
enum class ExtrinsicSource : std::uint8_t { kConfig = 0, kUrdf, kTfStatic };
const char* ExtrinsicSourceName(ExtrinsicSource s) noexcept;  // "yaml" | "urdf" | "tf_static"

struct SensorExtrinsic {
  Eigen::Isometry3d T_base_sensor = Eigen::Isometry3d::Identity();  // the one used
  ExtrinsicSource source = ExtrinsicSource::kConfig;
  // kTfStatic: whether T_base_sensor was composed from /tf_static yet, and from which static
  // tree (TransformBuffer::static_generation) it was last composed. Always true otherwise.
  bool known = true;
  std::uint64_t static_generation = 0;
  // A config extrinsic whose frame_id is also a URDF link rigidly attached to the base: the URDF's
  // value and how far the config's is from it (the config's is used either way).
  bool urdf_has_link = false;
  Eigen::Isometry3d T_base_sensor_urdf = Eigen::Isometry3d::Identity();
  double urdf_difference_m = 0.0;    // translation difference, metres
  double urdf_difference_deg = 0.0;  // rotation angle between the two, degrees
  // Mounts differing by more than 1 mm or 0.1 deg.
  bool DiffersFromUrdf() const noexcept {
    return urdf_has_link && (urdf_difference_m > 1e-3 || urdf_difference_deg > 0.1);
  }
};

class SweepAssembler {
 public:
  // Plan: copies the sensor settings, loads the robot URDF when config.robot.urdf_path is set
  // (its base link is frames.base or, failing that, the first of frames.base_aliases it has;
  // resolving the extrinsics of sensors without one in the config whose frame is a URDF link, and
  // building the self filter when config.robot.self_filter: the fixed bodies, and the moving ones
  // when robot.joint_states_topic is set and the URDF has any), leaves the others to /tf_static
  // (config.tf.enabled), creates one CloudDecoder per sensor and plans every buffer.
  // Errors name the sensor and the URDF (file, link, joint). Allocates.
  Status Plan(const SweepConfig& config);

  std::size_t sensor_count() const noexcept { return sensors_.size(); }
  // Rays a Scan must hold: the sum of the sensors' point budgets.
  std::size_t max_rays() const noexcept { return max_rays_; }

  // Whether sensor s holds a decoded cloud not yet emitted. While it does, the caller keeps the
  // sensor's next cloud in its intake ring (where drop-oldest applies).
  bool pending(std::size_t s) const noexcept { return slots_[s].pending; }

  // Decodes a cloud of sensor s (precondition: !pending(s)) into its slot. A rejected cloud
  // (decoder reason, or, without TF, a frame other than the sensor's) is counted and leaves the
  // slot empty. With TF a cloud in any frame is kept; its frame is resolved by TryAssemble.
  // receive_ns: when it arrived, on the clock TryAssemble's now_ns runs on (the daemon: MonotonicNs
  // when DDS delivered it; the replay, replay_driver.hpp: its message time). Never allocates.
  Status Offer(std::size_t s, const sensor_msgs::msg::PointCloud2& cloud,
               std::int64_t receive_ns) noexcept;

  // Emits the earliest sweep into *out when it is due (see the header comment), deskewed with
  // `poses` (T_odom_base) and the TF tree `tf` (null: no TF; only clouds in their sensor's frame
  // with a yaml or urdf extrinsic, or in frames.odom, can be placed). Returns true if *out holds a
  // sweep with at least one ray. now_ns: the clock of Offer's receive_ns (the daemon: MonotonicNs,
  // so a wall-clock step neither times sweeps out nor holds them back; the replay: message time).
  // Resolves /tf_static extrinsics (extrinsic()). Never allocates.
  // joints: the joint history (planned with moving_joint_specs()); null, or the moving self
  // filter off: moving bodies not tested.
  bool TryAssemble(std::int64_t now_ns, const input::PoseBuffer& poses, Scan* out,
                   const input::TransformBuffer* tf = nullptr,
                   const input::JointStateBuffer* joints = nullptr) noexcept;

  const AssemblyCounters& counters() const noexcept { return counters_; }
  // The decoder of sensor s (its counters hold the rejected clouds by reason).
  const input::CloudDecoder& decoder(std::size_t s) const noexcept { return *slots_[s].decoder; }
  // Sensor s's settings; translation/rotation hold the resolved T_base_sensor.
  const SensorConfig& sensor(std::size_t s) const noexcept { return sensors_[s]; }
  // The resolved extrinsic of sensor s (maps sensor-frame points into the base frame): the single
  // source of T_base_sensor for the daemon. Valid after a successful Plan; for a tf_static sensor
  // once extrinsic(s).known (set by TryAssemble on the owner thread; other threads read
  // counters().extrinsic_known).
  const Eigen::Isometry3d& T_base_sensor(std::size_t s) const noexcept {
    return extrinsics_[s].T_base_sensor;
  }
  const SensorExtrinsic& extrinsic(std::size_t s) const noexcept { return extrinsics_[s]; }
  // The self filter in use: empty when off (no URDF, robot.self_filter false, or no bodies).
  const input::SelfFilter& self_filter() const noexcept { return self_filter_; }
  bool self_filter_active() const noexcept { return !self_filter_.empty(); }
  // Mesh collision bodies the self filter skipped, and the warning naming their links (empty when
  // none).
  std::size_t self_filter_meshes_skipped() const noexcept { return meshes_skipped_; }
  // The moving self filter: planned (non-empty) when the URDF has collision bodies on moving
  // joints, robot.self_filter is on and robot.joint_states_topic is set. Its joints, in the order
  // the JointStateBuffer must be planned with (allocates).
  bool moving_self_filter_active() const noexcept { return !moving_filter_.empty(); }
  const input::MovingSelfFilter& moving_self_filter() const noexcept { return moving_filter_; }
  std::vector<input::JointSpec> moving_joint_specs() const;
  const std::string& robot_warning() const noexcept { return robot_warning_; }

 private:
  struct Slot {
    std::unique_ptr<input::CloudDecoder> decoder;
    input::PointBuffer buffer;
    bool pending = false;
    std::int64_t receive_ns = 0;
  };

  std::vector<SensorConfig> sensors_;
  std::vector<SensorExtrinsic, Eigen::aligned_allocator<SensorExtrinsic>> extrinsics_;
  input::SelfFilter self_filter_;
  input::MovingSelfFilter moving_filter_;
  std::size_t meshes_skipped_ = 0;
  std::string robot_warning_;
  std::string odom_frame_;
  std::string base_frame_;
  bool tf_enabled_ = false;
  std::vector<Slot> slots_;
  Deskewer deskewer_;
  std::size_t max_rays_ = 0;
  std::int64_t merge_tolerance_ns_ = 0;
  std::int64_t sensor_timeout_ns_ = 0;
  std::int64_t pose_wait_ns_ = 0;
  double min_range_m_ = 0.0;
  std::uint32_t unresolvable_ = 0;  // bit s: sensor s's last cloud did not resolve
  AssemblyCounters counters_;

  // Resolves sensor s's T_base_sensor (tf_static) and its pending cloud's frame into *out; false
  // when either is not available (yet). Never allocates.
  bool ResolveCloud(std::size_t s, const input::TransformBuffer* tf, CloudTransforms* out) noexcept;
};

// Yaw (radians about +z) of a rotation, for the gravity-aligned window.
double YawOf(const Eigen::Quaterniond& q) noexcept;

}  // namespace voxtrav::input
