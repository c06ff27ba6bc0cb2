// LiDAR simulator: a spinning multi-beam sensor on a moving robot base, ray-cast into a Scene.
//
// Sensor frame: beam directions are given by elevation el (from the sensor's xy plane towards +z)
// and azimuth az (about +z, from +x towards +y):
//   dir_sensor = (cos el * cos az, cos el * sin az, sin el).
// The default pattern is RS-BPearl-like: 32 beams, elevations uniform over [0, 90] deg (a dome
// around the sensor's +z axis), 900 azimuth steps over 360 deg, 10 Hz, range 0.1 - 30 m.
//
// Timing: a sweep starting at t_start fires azimuth step k (all beams together) at
//   t_k = t_start + k / (azimuth_steps * rate_hz)   [seconds].
// Each ray's origin and direction come from T_world_sensor(t_k) = T_world_base(t_k) *
// T_base_sensor, so the robot's motion during the sweep distorts the cloud as on a real robot.
// The reported point is in the sensor frame AT ITS FIRING TIME t_k (as real drivers report).
//
// Noise: each return's range gets Gaussian noise N(0, range_noise_sigma_m) along the beam; each
// ray is dropped (no return) with probability dropout_probability. Randomness is a counter-based
// hash of (seed, beam, azimuth step), so a sweep is a pure function of its inputs and does not
// depend on how azimuth ranges are split across threads.
//
// Output: organized, height = beams (row = ring = beam index, 0 = lowest elevation), width =
// azimuth steps; point (ring, k) is points[ring * width + k]. No return: x = y = z = NaN and
// intensity = 0 (ring and timestamp are still set).
//
// Allocation and threads: SweepOutput::Allocate sizes the buffers once; SimulateSweep does not
// allocate, lock or throw. SimulateSweepParallel creates threads (and so allocates). Distinct
// SweepOutputs may be filled concurrently from one Scene and Trajectory.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/StdVector>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"
#include "voxtrav/sim/scene.hpp"

namespace voxtrav::sim {

struct LidarPattern {
  static constexpr int kMaxBeams = 256;
  int beams = 32;                      // 1 .. kMaxBeams
  double elevation_min_deg = 0.0;      // lowest beam; beams are spread uniformly to the highest
  double elevation_max_deg = 90.0;     // highest beam (equals min for beams == 1)
  int azimuth_steps = 900;             // per revolution (360 deg), azimuth k at k * 360 / steps
  double rate_hz = 10.0;               // revolutions per second
  double range_min_m = 0.1;            // blind zone: a surface closer than this blocks the beam
                                       // and gives no return (nothing behind it is seen)
  double range_max_m = 30.0;           // no return beyond this; after noise, ranges outside
                                       // [range_min_m, range_max_m] are dropped too
  double range_noise_sigma_m = 0.01;   // Gaussian range noise, metres (0 = exact)
  double dropout_probability = 0.01;   // per ray, in [0, 1)

  std::size_t rays_per_sweep() const noexcept {
    return static_cast<std::size_t>(beams) * static_cast<std::size_t>(azimuth_steps);
  }
  double sweep_duration_s() const noexcept { return 1.0 / rate_hz; }
  double elevation_rad(int beam) const noexcept;
  double azimuth_rad(int step) const noexcept;
  // Unit beam direction in the sensor frame.
  Eigen::Vector3d DirectionSensor(int beam, int step) const noexcept;
};

Status ValidatePattern(const LidarPattern& pattern);

// A sensor mounted on the base. T_base_sensor maps points from the sensor frame to the base frame.
struct LidarMount {
  std::string name;      // e.g. "front"
  std::string frame_id;  // frame of the published cloud, e.g. "lidar_front"
  Eigen::Isometry3d T_base_sensor = Eigen::Isometry3d::Identity();
  LidarPattern pattern;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

// Default mounts: "front" at (0.4, 0, 0.1) m in the base frame with the dome axis (sensor +z)
// along base +x and sensor +x along base +z; "back" mirrored: at (-0.4, 0, 0.1), sensor +z along
// base -x, sensor +x along base +z.
LidarMount FrontLidarMount();
LidarMount BackLidarMount();

struct LidarPoint {
  float x = 0.0f;  // sensor frame at the firing time, metres (NaN: no return)
  float y = 0.0f;
  float z = 0.0f;
  float intensity = 0.0f;   // 0..255, 255 * cos(incidence angle); 0 for no return
  std::uint16_t ring = 0;   // beam index
  double timestamp = 0.0;   // firing time, absolute seconds
};

struct SweepOutput {
  // Sizes every buffer for `pattern` (allocates; a no-op when already sized for it).
  Status Allocate(const LidarPattern& pattern);
  bool SizedFor(const LidarPattern& pattern) const noexcept;

  int height = 0;  // beams
  int width = 0;   // azimuth steps
  double t_start = 0.0;           // seconds, the sweep's start (and its header stamp)
  std::vector<LidarPoint> points;  // [ring * width + step]
  std::vector<ObjectId> objects;   // object hit per point, kNoObject for no return
  // T_world_sensor at each azimuth step's firing time (the origin the rays were cast from).
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> T_world_sensor;
  std::size_t returns = 0;  // points with a return in the last sweep

  const LidarPoint& at(int ring, int step) const noexcept {
    return points[static_cast<std::size_t>(ring) * static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(step)];
  }
};

// Simulates one sweep of `mount` starting at t_start (seconds) into a preallocated `out`.
// Fails (without touching the scene) if the scene is not built, the pattern is invalid or `out`
// is not sized for mount.pattern. Allocation-free; thread-safe for distinct `out`.
Status SimulateSweep(const Scene& scene, const Trajectory& trajectory, const LidarMount& mount,
                     double t_start, std::uint64_t seed, SweepOutput* out) noexcept;

// The same sweep with the azimuth steps split into `num_threads` contiguous ranges (the calling
// thread takes one). Output is bit-identical to SimulateSweep. Starts threads, so it allocates;
// fails with kUnavailable if a thread cannot be created.
Status SimulateSweepParallel(const Scene& scene, const Trajectory& trajectory,
                             const LidarMount& mount, double t_start, std::uint64_t seed,
                             int num_threads, SweepOutput* out);

}  // namespace voxtrav::sim
