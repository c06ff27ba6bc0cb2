#include "voxtrav/sim/inputs/lidar_window.hpp"

#include <cmath>
#include <utility>

#include "voxtrav/runtime/map/window.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/sim/heightfield.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"
#include "voxtrav/sim/scene.hpp"

namespace voxtrav::sim {

namespace {

// The approach path is a closed triangle whose first edge runs from kLead m behind the start pose
// to kLead m beyond it (the trajectory refuses reversals), so its rounded corners (radius kTurn)
// are far from the straight part the sweeps use.
constexpr double kLead = 20.0;
constexpr double kTurn = 0.05;
constexpr double kBaseHeight = 0.5;  // the trajectory's base above its (flat) reference ground

}  // namespace

struct LidarWindowSampler::Impl {
  LidarWindowConfig config;
  Scene scene;
  map::OccupancyMap map;
  map::WindowExtractor window;
  std::vector<SweepOutput> sweeps;  // one per mount
  std::vector<map::ScanRay> rays;   // one sweep of every mount
  std::uint64_t rays_last = 0, no_return_last = 0, dropped_last = 0;
};

LidarWindowSampler::LidarWindowSampler(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LidarWindowSampler::~LidarWindowSampler() = default;

Status LidarWindowSampler::Create(const labels::TerrainScene& scene,
                                  const LidarWindowConfig& config,
                                  std::unique_ptr<LidarWindowSampler>* out) {
  if (config.sweeps < 1 || config.sweeps > 100) {
    return Status::Error(StatusCode::kInvalidArgument, "lidar window: sweeps {} not in 1 .. 100",
                         config.sweeps);
  }
  if (!(config.approach_speed_mps > 0.0) || !std::isfinite(config.approach_speed_mps)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "lidar window: approach speed {} m/s must be finite and > 0",
                         config.approach_speed_mps);
  }
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  if (impl->config.mounts.empty()) impl->config.mounts = {FrontLidarMount(), BackLidarMount()};
  std::size_t rays = 0;
  for (const LidarMount& m : impl->config.mounts) {
    VOXTRAV_RETURN_IF_ERROR(ValidatePattern(m.pattern));
    impl->sweeps.emplace_back();
    VOXTRAV_RETURN_IF_ERROR(impl->sweeps.back().Allocate(m.pattern));
    rays += m.pattern.rays_per_sweep();
  }
  impl->rays.resize(rays);
  VOXTRAV_RETURN_IF_ERROR(scene.BuildRaycastScene(&impl->scene));
  map::MapConfig map_config =
      config.map ? *config.map : pipeline::PipelineConfig::Defaults().map;
  if (map_config.max_rays_per_scan < rays) map_config.max_rays_per_scan = rays;
  VOXTRAV_RETURN_IF_ERROR(impl->map.Plan(map_config));
  VOXTRAV_RETURN_IF_ERROR(impl->window.Plan());
  out->reset(new LidarWindowSampler(std::move(impl)));
  return Status::Ok();
}

Status LidarWindowSampler::Sample(const Eigen::Vector3d& p_world_base, double yaw,
                                  std::uint64_t seed, std::vector<std::uint32_t>* cells) {
  Impl& m = *impl_;
  if (!p_world_base.allFinite() || !std::isfinite(yaw)) {
    return Status::Error(StatusCode::kInvalidArgument, "lidar window: non-finite start pose");
  }
  // A level base walking along `yaw` through p_world_base at the configured speed (see kLead),
  // over a flat reference ground kBaseHeight below the base.
  const Eigen::Vector2d dir(std::cos(yaw), std::sin(yaw));
  const Eigen::Vector2d left(-dir.y(), dir.x());
  const Eigen::Vector2d p = p_world_base.head<2>();
  Heightfield ground;
  VOXTRAV_RETURN_IF_ERROR(Heightfield::Sample(
      p.x() - 2.0 * kLead, p.y() - 2.0 * kLead, p.x() + 2.0 * kLead, p.y() + 2.0 * kLead, 4.0 * kLead,
      [&](double, double) { return p_world_base.z() - kBaseHeight; }, &ground));
  TrajectoryConfig tc;
  tc.speed_mps = m.config.approach_speed_mps;
  tc.base_height_m = kBaseHeight;
  tc.turn_radius_m = kTurn;
  Trajectory trajectory;
  VOXTRAV_RETURN_IF_ERROR(
      Trajectory::Create({p - kLead * dir, p + kLead * dir, p + kLead * left}, ground, tc, &trajectory));
  // The base is at p at t_end (kLead m along the first segment); the last sweep ends there.
  const double t_end = kLead / m.config.approach_speed_mps;

  m.map.Clear();
  m.rays_last = m.no_return_last = m.dropped_last = 0;
  for (int s = 0; s < m.config.sweeps; ++s) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < m.config.mounts.size(); ++i) {
      const LidarMount& mount = m.config.mounts[i];
      const double t_start = t_end - (m.config.sweeps - s) * mount.pattern.sweep_duration_s();
      SweepOutput& out = m.sweeps[i];
      VOXTRAV_RETURN_IF_ERROR(SimulateSweep(m.scene, trajectory, mount, t_start,
                                            labels::MixSeed(labels::MixSeed(seed, s), i), &out));
      for (int ring = 0; ring < out.height; ++ring) {
        for (int step = 0; step < out.width; ++step) {
          const LidarPoint& pt = out.at(ring, step);
          const Eigen::Isometry3d& T = out.T_world_sensor[static_cast<std::size_t>(step)];
          const Eigen::Vector3d o = T.translation();
          const bool hit = std::isfinite(pt.x);
          const Eigen::Vector3d e =
              hit ? Eigen::Vector3d(T * Eigen::Vector3d(pt.x, pt.y, pt.z))
                  : Eigen::Vector3d(o + T.linear() * mount.pattern.DirectionSensor(ring, step));
          map::ScanRay& r = m.rays[n++];
          r.ox = static_cast<float>(o.x());
          r.oy = static_cast<float>(o.y());
          r.oz = static_cast<float>(o.z());
          r.ex = static_cast<float>(e.x());
          r.ey = static_cast<float>(e.y());
          r.ez = static_cast<float>(e.z());
          r.no_return = hit ? 0u : 1u;
          m.no_return_last += hit ? 0u : 1u;
        }
      }
    }
    map::ScanStats stats;
    const Eigen::Vector3d centre = trajectory.T_world_base(t_end).translation();
    VOXTRAV_RETURN_IF_ERROR(m.map.Integrate(m.rays.data(), n, centre, &stats));
    m.rays_last += n;
    m.dropped_last += stats.bricks_dropped;
  }
  VOXTRAV_RETURN_IF_ERROR(m.window.Extract(m.map, p_world_base, yaw));
  cells->assign(m.window.data(), m.window.data() + m.window.size());
  return Status::Ok();
}

std::uint64_t LidarWindowSampler::last_rays() const noexcept { return impl_->rays_last; }
std::uint64_t LidarWindowSampler::last_no_return() const noexcept { return impl_->no_return_last; }
std::uint64_t LidarWindowSampler::last_bricks_dropped() const noexcept {
  return impl_->dropped_last;
}

}  // namespace voxtrav::sim
