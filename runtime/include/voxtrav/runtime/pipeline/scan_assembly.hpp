// Scan assembly: decoded LiDAR clouds + the pose history -> one deskewed, merged sweep of rays in
// the odometry frame, ready for OccupancyMap::Integrate.
//
// Deskew (per point, exact): with T_odom_base(t) interpolated by PoseBuffer::Query at the point's
// own time t (PointBuffer's per-point t_ns),
//   T_odom_sensor(t) = T_odom_base(t) * T_base_sensor
//   ray end    = T_odom_sensor(t) * p_sensor
//   ray origin = T_odom_sensor(t).translation()
// Points are dropped (and counted) when no pose brackets their time (before the oldest or after
// the newest pose) or when they lie closer than min_range_m to their sensor (self hits, dust on the
// window). Non-finite points were already dropped by the CloudDecoder.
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
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/cloud_decoder.hpp"
#include "voxtrav/runtime/input/point_buffer.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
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
  std::int64_t first_receive_ns = 0;  // wall clock, ns: first cloud of the sweep taken from DDS
  std::int64_t assembled_ns = 0;      // wall clock, ns
  std::uint32_t sensor_mask = 0;      // bit i: sensor i contributed

  Status Plan(std::size_t max_rays);  // allocates
};

struct DeskewStats {
  std::uint64_t kept = 0;
  std::uint64_t no_pose = 0;    // no pose brackets the point's time
  std::uint64_t too_close = 0;  // closer than min_range_m to the sensor
};

// Deskews one decoded cloud (frame = its sensor) into rays written at out[0..]. Returns the
// number written; at most `capacity` (the caller sizes out for the cloud's point budget, so no
// point is cut). Adds to *stats. Never allocates.
class Deskewer {
 public:
  static constexpr std::size_t kCacheEntries = 2048;  // power of two

  Status Plan();  // allocates the pose cache
  std::size_t Run(const input::PointBuffer& cloud, const input::PoseBuffer& poses,
                  const Eigen::Isometry3d& T_base_sensor, double min_range_m, map::ScanRay* out,
                  std::size_t capacity, DeskewStats* stats) noexcept;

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
};

class SweepAssembler {
 public:
  // Plan: copies the sensor settings, creates one CloudDecoder per sensor and plans every buffer.
  // Allocates.
  Status Plan(const PipelineConfig& config);

  std::size_t sensor_count() const noexcept { return sensors_.size(); }
  // Rays a Scan must hold: the sum of the sensors' point budgets.
  std::size_t max_rays() const noexcept { return max_rays_; }

  // Whether sensor s holds a decoded cloud not yet emitted. While it does, the caller keeps the
  // sensor's next cloud in its intake ring (where drop-oldest applies).
  bool pending(std::size_t s) const noexcept { return slots_[s].pending; }

  // Decodes a cloud of sensor s (precondition: !pending(s)) into its slot. A rejected cloud
  // (decoder reason, or a frame other than the sensor's) is counted and leaves the slot empty.
  // receive_ns: wall clock when DDS delivered it. Never allocates.
  Status Offer(std::size_t s, const sensor_msgs::msg::PointCloud2& cloud,
               std::int64_t receive_ns) noexcept;

  // Emits the earliest sweep into *out when it is due (see the header comment), deskewed with
  // `poses`. Returns true if *out holds a sweep with at least one ray. now_ns: wall clock.
  // Never allocates.
  bool TryAssemble(std::int64_t now_ns, const input::PoseBuffer& poses, Scan* out) noexcept;

  const AssemblyCounters& counters() const noexcept { return counters_; }
  // The decoder of sensor s (its counters hold the rejected clouds by reason).
  const input::CloudDecoder& decoder(std::size_t s) const noexcept { return *slots_[s].decoder; }
  const SensorConfig& sensor(std::size_t s) const noexcept { return sensors_[s]; }

 private:
  struct Slot {
    std::unique_ptr<input::CloudDecoder> decoder;
    input::PointBuffer buffer;
    bool pending = false;
    std::int64_t receive_ns = 0;
  };

  std::vector<SensorConfig> sensors_;
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> T_base_sensor_;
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
