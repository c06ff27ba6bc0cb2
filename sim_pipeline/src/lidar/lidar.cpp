#include "voxtrav/sim/lidar/lidar.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <limits>
#include <thread>

namespace voxtrav::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

// splitmix64 finaliser: a high-quality 64-bit mix, used as a counter-based generator.
inline std::uint64_t Mix(std::uint64_t z) noexcept {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Uniform in [0, 1) from the top 24 bits.
inline float Unit24(std::uint64_t bits) noexcept {
  return static_cast<float>(bits >> 40) * (1.0f / 16777216.0f);
}

// Fills azimuth steps [k_begin, k_end) of `out`; returns the number of returns.
std::size_t SimulateRange(const Scene& scene, const Trajectory& trajectory,
                          const LidarMount& mount, double t_start, std::uint64_t seed, int k_begin,
                          int k_end, SweepOutput* out) noexcept {
  const LidarPattern& pat = mount.pattern;
  const int beams = pat.beams;
  const int width = pat.azimuth_steps;
  std::array<float, LidarPattern::kMaxBeams> cos_el;
  std::array<float, LidarPattern::kMaxBeams> sin_el;
  for (int b = 0; b < beams; ++b) {
    const double el = pat.elevation_rad(b);
    cos_el[static_cast<std::size_t>(b)] = static_cast<float>(std::cos(el));
    sin_el[static_cast<std::size_t>(b)] = static_cast<float>(std::sin(el));
  }
  const double dt = 1.0 / (static_cast<double>(width) * pat.rate_hz);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::uint64_t key = Mix(seed);
  const float sigma = static_cast<float>(pat.range_noise_sigma_m);
  const float dropout = static_cast<float>(pat.dropout_probability);
  std::size_t returns = 0;

  for (int k = k_begin; k < k_end; ++k) {
    const double t = t_start + static_cast<double>(k) * dt;
    const Eigen::Isometry3d T_world_sensor = trajectory.T_world_base(t) * mount.T_base_sensor;
    out->T_world_sensor[static_cast<std::size_t>(k)] = T_world_sensor;
    const Eigen::Matrix3d R = T_world_sensor.linear();
    const Eigen::Vector3d origin = T_world_sensor.translation();
    const double az = pat.azimuth_rad(k);
    const float caz = static_cast<float>(std::cos(az));
    const float saz = static_cast<float>(std::sin(az));
    for (int b = 0; b < beams; ++b) {
      const std::size_t idx = static_cast<std::size_t>(b) * static_cast<std::size_t>(width) +
                              static_cast<std::size_t>(k);
      LidarPoint& p = out->points[idx];
      ObjectId& object = out->objects[idx];
      p.ring = static_cast<std::uint16_t>(b);
      p.timestamp = t;
      p.x = nan;
      p.y = nan;
      p.z = nan;
      p.intensity = 0.0f;
      object = kNoObject;

      const std::uint64_t counter =
          (static_cast<std::uint64_t>(k) * static_cast<std::uint64_t>(beams) +
           static_cast<std::uint64_t>(b)) *
          2u;
      const std::uint64_t r1 = Mix(key ^ counter);
      if (dropout > 0.0f && Unit24(r1) < dropout) continue;

      const float ce = cos_el[static_cast<std::size_t>(b)];
      const Eigen::Vector3f dir_sensor(ce * caz, ce * saz, sin_el[static_cast<std::size_t>(b)]);
      const Eigen::Vector3d dir_world = R * dir_sensor.cast<double>();
      // Cast from the sensor itself: a surface inside the blind zone (closer than range_min)
      // blocks the beam and gives no return, it is not seen through.
      Hit hit;
      if (!scene.Raycast(origin, dir_world, 0.0, pat.range_max_m, &hit)) continue;
      if (hit.distance < pat.range_min_m) continue;

      float range = static_cast<float>(hit.distance);
      if (sigma > 0.0f) {
        const std::uint64_t r2 = Mix(key ^ (counter + 1u));
        // Box-Muller on two 24-bit uniforms; u1 in (0, 1].
        const float u1 = static_cast<float>((r1 & 0xFFFFFFu) + 1u) * (1.0f / 16777216.0f);
        const float u2 = Unit24(r2);
        const float g = std::sqrt(-2.0f * std::log(u1)) * std::cos(6.28318530718f * u2);
        range += sigma * g;
      }
      if (range < static_cast<float>(pat.range_min_m) ||
          range > static_cast<float>(pat.range_max_m)) {
        continue;
      }
      p.x = dir_sensor.x() * range;
      p.y = dir_sensor.y() * range;
      p.z = dir_sensor.z() * range;
      const double cos_inc = -hit.normal.dot(dir_world);
      p.intensity = static_cast<float>(255.0 * std::min(1.0, std::max(0.0, cos_inc)));
      object = hit.object;
      ++returns;
    }
  }
  return returns;
}

Status CheckSweepArgs(const Scene& scene, const LidarMount& mount, const SweepOutput* out) {
  if (out == nullptr) return Status::Error(StatusCode::kInvalidArgument, "sweep: null output");
  if (!scene.built()) {
    return Status::Error(StatusCode::kInvalidArgument, "sweep: the scene is not built");
  }
  VOXTRAV_RETURN_IF_ERROR(ValidatePattern(mount.pattern).WithContext("sweep"));
  if (!out->SizedFor(mount.pattern)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "sweep: output is sized {} x {}, the pattern of '{}' needs {} x {}",
                         out->height, out->width, mount.name.c_str(), mount.pattern.beams,
                         mount.pattern.azimuth_steps);
  }
  if (!mount.T_base_sensor.matrix().allFinite()) {
    return Status::Error(StatusCode::kInvalidArgument, "sweep: T_base_sensor of '{}' is not finite",
                         mount.name.c_str());
  }
  return Status::Ok();
}

}  // namespace

double LidarPattern::elevation_rad(int beam) const noexcept {
  const double step = beams > 1 ? (elevation_max_deg - elevation_min_deg) / (beams - 1) : 0.0;
  return (elevation_min_deg + step * beam) * (kPi / 180.0);
}

double LidarPattern::azimuth_rad(int step) const noexcept {
  return 2.0 * kPi * static_cast<double>(step) / static_cast<double>(azimuth_steps);
}

Eigen::Vector3d LidarPattern::DirectionSensor(int beam, int step) const noexcept {
  // Same single-precision evaluation as the simulator, so tests can re-cast exact rays.
  const double el = elevation_rad(beam);
  const double az = azimuth_rad(step);
  const float ce = static_cast<float>(std::cos(el));
  const Eigen::Vector3f d(ce * static_cast<float>(std::cos(az)),
                          ce * static_cast<float>(std::sin(az)), static_cast<float>(std::sin(el)));
  return d.cast<double>();
}

Status ValidatePattern(const LidarPattern& p) {
  if (p.beams < 1 || p.beams > LidarPattern::kMaxBeams) {
    return Status::Error(StatusCode::kInvalidArgument, "lidar pattern: beams must be 1..{}, got {}",
                         LidarPattern::kMaxBeams, p.beams);
  }
  if (p.azimuth_steps < 1 || p.azimuth_steps > 100000) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "lidar pattern: azimuth_steps must be 1..100000, got {}", p.azimuth_steps);
  }
  if (!std::isfinite(p.elevation_min_deg) || !std::isfinite(p.elevation_max_deg) ||
      p.elevation_min_deg < -90.0 || p.elevation_max_deg > 90.0 ||
      p.elevation_min_deg > p.elevation_max_deg) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "lidar pattern: elevations must satisfy -90 <= min <= max <= 90, got "
                         "[{}, {}]",
                         p.elevation_min_deg, p.elevation_max_deg);
  }
  if (!(p.rate_hz > 0.0) || !std::isfinite(p.rate_hz)) {
    return Status::Error(StatusCode::kInvalidArgument, "lidar pattern: rate_hz must be > 0, got {}",
                         p.rate_hz);
  }
  if (!(p.range_min_m >= 0.0) || !(p.range_max_m > p.range_min_m) || !std::isfinite(p.range_max_m)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "lidar pattern: need 0 <= range_min < range_max (finite), got [{}, {}]",
                         p.range_min_m, p.range_max_m);
  }
  if (!(p.range_noise_sigma_m >= 0.0) || !std::isfinite(p.range_noise_sigma_m)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "lidar pattern: range_noise_sigma_m must be >= 0, got {}",
                         p.range_noise_sigma_m);
  }
  if (!(p.dropout_probability >= 0.0) || !(p.dropout_probability < 1.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "lidar pattern: dropout_probability must be in [0, 1), got {}",
                         p.dropout_probability);
  }
  return Status::Ok();
}

LidarMount FrontLidarMount() {
  LidarMount m;
  m.name = "front";
  m.frame_id = "lidar_front";
  Eigen::Matrix3d R;  // columns: sensor x, y, z axes expressed in the base frame
  R.col(0) = Eigen::Vector3d::UnitZ();
  R.col(1) = -Eigen::Vector3d::UnitY();
  R.col(2) = Eigen::Vector3d::UnitX();
  m.T_base_sensor.linear() = R;
  m.T_base_sensor.translation() = Eigen::Vector3d(0.4, 0.0, 0.1);
  return m;
}

LidarMount BackLidarMount() {
  LidarMount m;
  m.name = "back";
  m.frame_id = "lidar_back";
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d::UnitZ();
  R.col(1) = Eigen::Vector3d::UnitY();
  R.col(2) = -Eigen::Vector3d::UnitX();
  m.T_base_sensor.linear() = R;
  m.T_base_sensor.translation() = Eigen::Vector3d(-0.4, 0.0, 0.1);
  return m;
}

Status SweepOutput::Allocate(const LidarPattern& pattern) {
  VOXTRAV_RETURN_IF_ERROR(ValidatePattern(pattern).WithContext("sweep output"));
  height = pattern.beams;
  width = pattern.azimuth_steps;
  points.assign(pattern.rays_per_sweep(), LidarPoint{});
  objects.assign(pattern.rays_per_sweep(), kNoObject);
  T_world_sensor.assign(static_cast<std::size_t>(width), Eigen::Isometry3d::Identity());
  returns = 0;
  return Status::Ok();
}

bool SweepOutput::SizedFor(const LidarPattern& pattern) const noexcept {
  return height == pattern.beams && width == pattern.azimuth_steps &&
         points.size() == pattern.rays_per_sweep() && objects.size() == pattern.rays_per_sweep() &&
         T_world_sensor.size() == static_cast<std::size_t>(pattern.azimuth_steps);
}

Status SimulateSweep(const Scene& scene, const Trajectory& trajectory, const LidarMount& mount,
                     double t_start, std::uint64_t seed, SweepOutput* out) noexcept {
  VOXTRAV_RETURN_IF_ERROR(CheckSweepArgs(scene, mount, out));
  out->t_start = t_start;
  out->returns = SimulateRange(scene, trajectory, mount, t_start, seed, 0,
                               mount.pattern.azimuth_steps, out);
  return Status::Ok();
}

Status SimulateSweepParallel(const Scene& scene, const Trajectory& trajectory,
                             const LidarMount& mount, double t_start, std::uint64_t seed,
                             int num_threads, SweepOutput* out) {
  VOXTRAV_RETURN_IF_ERROR(CheckSweepArgs(scene, mount, out));
  const int width = mount.pattern.azimuth_steps;
  const int n = std::max(1, std::min(num_threads, width));
  out->t_start = t_start;
  std::array<std::size_t, 256> returns{};
  if (n > static_cast<int>(returns.size())) {
    return Status::Error(StatusCode::kInvalidArgument, "sweep: at most {} threads, got {}",
                         returns.size(), num_threads);
  }
  auto range_begin = [&](int i) { return static_cast<int>(static_cast<long long>(width) * i / n); };
  std::vector<std::thread> workers;
  Status status = Status::Ok();
  try {
    workers.reserve(static_cast<std::size_t>(n - 1));
    for (int i = 1; i < n; ++i) {
      workers.emplace_back([&, i]() {
        returns[static_cast<std::size_t>(i)] = SimulateRange(
            scene, trajectory, mount, t_start, seed, range_begin(i), range_begin(i + 1), out);
      });
    }
  } catch (const std::exception& e) {
    status = Status::Error(StatusCode::kUnavailable, "sweep: cannot start a worker thread: {}",
                           e.what());
  }
  returns[0] = SimulateRange(scene, trajectory, mount, t_start, seed, 0, range_begin(1), out);
  for (std::thread& w : workers) w.join();
  if (!status.ok()) return status;
  std::size_t total = 0;
  for (int i = 0; i < n; ++i) total += returns[static_cast<std::size_t>(i)];
  out->returns = total;
  return Status::Ok();
}

}  // namespace voxtrav::sim
