// Scan assembly: decoded LiDAR clouds + the pose history -> one deskewed, merged sweep of rays in
// the odometry frame, ready for OccupancyMap::Integrate.
//
// Deskew (per point, exact): with T_odom_base(t) interpolated by PoseBuffer::Query at the point's
// own time t (PointBuffer's per-point t_ns),
//   T_odom_sensor(t) = T_odom_base(t) * T_base_sensor
//   ray end    = T_odom_sensor(t) * p_sensor
//   ray origin = T_odom_sensor(t).translation()
// Points are dropped (and counted) when no pose brackets their time (before the oldest or after
// the newest pose), when they lie closer than min_range_m to their sensor (self hits, dust on the
// window), or when the self filter is on and the point, in the base frame
// (p_base = T_base_sensor * p_sensor, the robot at the point's own time, before deskew into odom),
// lies inside a collision body of a link rigidly attached to the base (input/robot_model.hpp; the
// legs, on revolute joints, are not filtered). A dropped point is counted once, under the first
// of these reasons in this order. Non-finite points were already dropped by the CloudDecoder.
//
// Extrinsics: T_base_sensor of each sensor is resolved once, in Plan, and T_base_sensor(s) is the
// single source of it: from the config (SensorConfig::extrinsic_from_config), else from the URDF
// link named the sensor's frame_id (robot.urdf_path). Callers must not use
// PipelineConfig::sensors[s].T_base_sensor(), which is unset for URDF-resolved sensors.
// Poses of equal time are computed once: a small direct-mapped cache keyed by t_ns holds
// T_odom_sensor, so a cloud whose beams fire together (one time per azimuth step) costs one pose
// query per distinct time. The cache is exact (it never reuses a pose for another time).
//
// Merge: a sweep is the set of at most one cloud per sensor whose header stamps lie within
// merge_tolerance_ms of the earliest pending one. It is emitted once every sensor has contributed
// (or has moved on to a later sweep), or incomplete once sensor_timeout_ms passed since its first
// cloud arrived (a silent sensor); either way only once the pose history reaches its newest point,
// or pose_wait_ms passed since its last cloud arrived.
//
// Load / Plan / Run: Plan() allocates every buffer (decoders, one PointBuffer per sensor, the pose
// cache); Offer() and TryAssemble() never allocate, lock or throw, and run loops bounded by the
// configured point budgets.
// Thread-safety: one owner thread calls Plan, Offer, TryAssemble; counters() may be read from any
// thread (relaxed atomics).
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
#include "voxtrav/runtime/input/point_buffer.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/input/robot_model.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"

namespace sensor_msgs::msg {
class PointCloud2;
}  // namespace sensor_msgs::msg

namespace voxtrav::pipeline {

// One merged, deskewed sweep. Owns its ray storage (Plan allocates it once).
struct Scan {
  std::unique_ptr<map::ScanRay[]> rays;  // odom frame, metres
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

  Status Plan(std::size_t max_rays);  // allocates
};

struct DeskewStats {
  std::uint64_t kept = 0;
  std::uint64_t no_pose = 0;    // no pose brackets the point's time
  std::uint64_t too_close = 0;  // closer than min_range_m to the sensor
  std::uint64_t self_filtered = 0;  // inside the robot's own (base-fixed) collision bodies
};

// Deskews one decoded cloud (frame = its sensor) into rays written at out[0..]. Returns the
// number written; at most `capacity` (the caller sizes out for the cloud's point budget, so no
// point is cut). self_filter: null (off), or tested with each point in the base frame. Adds to
// *stats. Never allocates.
class Deskewer {
 public:
  static constexpr std::size_t kCacheEntries = 2048;  // power of two

  Status Plan();  // allocates the pose cache
  std::size_t Run(const input::PointBuffer& cloud, const input::PoseBuffer& poses,
                  const Eigen::Isometry3d& T_base_sensor, double min_range_m, map::ScanRay* out,
                  std::size_t capacity, DeskewStats* stats,
                  const input::SelfFilter* self_filter = nullptr) noexcept;

 private:
  struct Entry {
    std::int64_t t_ns = 0;
    bool valid = false;  // a pose was found for t_ns
    bool used = false;   // entry filled in this Run
    Eigen::Matrix3f R;   // odom <- sensor
    Eigen::Vector3f o;   // sensor origin, odom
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
  std::atomic<std::uint64_t> points_self_filtered{0};  // inside the robot's own collision bodies
};

// Where a sensor's resolved T_base_sensor came from.
enum class ExtrinsicSource : std::uint8_t { kConfig = 0, kUrdf };
const char* ExtrinsicSourceName(ExtrinsicSource s) noexcept;  // "config" | "urdf"

struct SensorExtrinsic {
  Eigen::Isometry3d T_base_sensor = Eigen::Isometry3d::Identity();  // the one used
  ExtrinsicSource source = ExtrinsicSource::kConfig;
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
  // (resolving the extrinsics of sensors without one in the config, and building the self filter
  // when config.robot.self_filter), creates one CloudDecoder per sensor and plans every buffer.
  // Errors name the sensor and the URDF (file, link, joint). Allocates.
  Status Plan(const PipelineConfig& config);

  std::size_t sensor_count() const noexcept { return sensors_.size(); }
  // Rays a Scan must hold: the sum of the sensors' point budgets.
  std::size_t max_rays() const noexcept { return max_rays_; }

  // Whether sensor s holds a decoded cloud not yet emitted. While it does, the caller keeps the
  // sensor's next cloud in its intake ring (where drop-oldest applies).
  bool pending(std::size_t s) const noexcept { return slots_[s].pending; }

  // Decodes a cloud of sensor s (precondition: !pending(s)) into its slot. A rejected cloud
  // (decoder reason, or a frame other than the sensor's) is counted and leaves the slot empty.
  // receive_ns: MonotonicNs when DDS delivered it. Never allocates.
  Status Offer(std::size_t s, const sensor_msgs::msg::PointCloud2& cloud,
               std::int64_t receive_ns) noexcept;

  // Emits the earliest sweep into *out when it is due (see the header comment), deskewed with
  // `poses`. Returns true if *out holds a sweep with at least one ray. now_ns: MonotonicNs, so a
  // wall-clock step neither times sweeps out nor holds them back.
  // Never allocates.
  bool TryAssemble(std::int64_t now_ns, const input::PoseBuffer& poses, Scan* out) noexcept;

  const AssemblyCounters& counters() const noexcept { return counters_; }
  // The decoder of sensor s (its counters hold the rejected clouds by reason).
  const input::CloudDecoder& decoder(std::size_t s) const noexcept { return *slots_[s].decoder; }
  // Sensor s's settings; translation/rotation hold the resolved T_base_sensor.
  const SensorConfig& sensor(std::size_t s) const noexcept { return sensors_[s]; }
  // The resolved extrinsic of sensor s (maps sensor-frame points into the base frame): the single
  // source of T_base_sensor for the daemon. Valid after a successful Plan.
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
  std::size_t meshes_skipped_ = 0;
  std::string robot_warning_;
  std::vector<Slot> slots_;
  Deskewer deskewer_;
  std::size_t max_rays_ = 0;
  std::int64_t merge_tolerance_ns_ = 0;
  std::int64_t sensor_timeout_ns_ = 0;
  std::int64_t pose_wait_ns_ = 0;
  double min_range_m_ = 0.0;
  AssemblyCounters counters_;
};

// Yaw (radians about +z) of a rotation, for the gravity-aligned window.
double YawOf(const Eigen::Quaterniond& q) noexcept;

}  // namespace voxtrav::pipeline
