#include "voxtrav/sim/lidar/terrain_walk.hpp"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace voxtrav::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMinLoopRadius = 2.0;     // m
constexpr double kPathSampleStep = 0.1;    // m of arc length between corridor probes
constexpr double kAngleJitter = 0.15;      // rad, per corner

// Horizontal distance from (x, y) to an axis-aligned box's footprint (0 inside it).
double FootprintDistance(const Eigen::AlignedBox3d& box, const Eigen::Vector3d& p) {
  const double dx = std::max({box.min().x() - p.x(), 0.0, p.x() - box.max().x()});
  const double dy = std::max({box.min().y() - p.y(), 0.0, p.y() - box.max().y()});
  return std::hypot(dx, dy);
}

// The terrain without the objects flagged in `remove`, primitives and indices renumbered.
labels::TerrainScene WithoutObjects(const labels::TerrainScene& in, const std::vector<bool>& remove) {
  labels::TerrainScene out;
  out.ground = in.ground;
  out.seed = in.seed;
  out.size_x = in.size_x;
  out.size_y = in.size_y;
  for (std::size_t i = 0; i < in.objects.size(); ++i) {
    if (remove[i]) continue;
    labels::PlacedObject o = in.objects[i];
    o.first_primitive = static_cast<std::uint32_t>(out.primitives.size());
    for (std::uint32_t k = 0; k < o.primitive_count; ++k) {
      labels::Primitive p = in.primitives[in.objects[i].first_primitive + k];
      p.object = static_cast<std::uint32_t>(out.objects.size());
      out.primitives.push_back(p);
    }
    out.objects.push_back(o);
  }
  return out;
}

}  // namespace

Status MakeTerrainWalk(const TerrainWalkConfig& config, std::uint64_t seed, TerrainWalk* out) {
  if (out == nullptr) return Status::Error(StatusCode::kInvalidArgument, "terrain walk: null output");
  const double half = 0.5 * std::min(config.terrain.size_x, config.terrain.size_y);
  const double radius = half - config.loop_margin_m;
  if (!(config.loop_margin_m >= 0.0) || !(radius >= kMinLoopRadius) || config.n_waypoints < 3 ||
      config.n_waypoints > 64 || !(config.corridor_half_width_m >= 0.0) ||
      !(config.headroom_m >= 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "terrain walk: need a patch edge >= 2 x ({} m margin + {} m), 3..64 "
                         "waypoints and a corridor and headroom >= 0 (got a {} x {} m patch, {} "
                         "waypoints, {} m, {} m)",
                         config.loop_margin_m, kMinLoopRadius, config.terrain.size_x,
                         config.terrain.size_y, config.n_waypoints, config.corridor_half_width_m,
                         config.headroom_m);
  }
  labels::TerrainScene generated;
  VOXTRAV_RETURN_IF_ERROR(labels::GenerateTerrain(config.terrain, seed, &generated));

  // The loop: corners around the centre, jittered in angle and radius from the path stream.
  std::uint64_t rng = labels::MixSeed(seed, kPathStream);
  std::vector<Eigen::Vector2d> path;
  const int n = config.n_waypoints;
  const double jitter = std::min(kAngleJitter, 0.25 * 2.0 * kPi / n);
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * kPi * i / n + labels::UniformRange(&rng, -jitter, jitter);
    const double r = radius * labels::UniformRange(&rng, 0.7, 1.0);
    path.emplace_back(r * std::cos(a), r * std::sin(a));
  }

  // The corridor, probed along the rounded path (unit speed: trajectory time = arc length).
  TrajectoryConfig probe_config = config.trajectory;
  probe_config.speed_mps = 1.0;
  probe_config.ground_smoothing_m = 0.0;
  Trajectory probe;
  VOXTRAV_RETURN_IF_ERROR(Trajectory::Create(path, generated.ground, probe_config, &probe));
  std::vector<Eigen::Vector3d> samples;  // (x, y, ground height)
  for (double s = 0.0; s < probe.loop_length(); s += kPathSampleStep) {
    const Eigen::Vector3d p = probe.T_world_base(s).translation();
    samples.emplace_back(p.x(), p.y(), generated.GroundHeight(p.x(), p.y()));
  }
  std::vector<bool> remove(generated.objects.size(), false);
  for (const labels::Primitive& prim : generated.primitives) {
    if (remove[prim.object]) continue;
    const Eigen::AlignedBox3d box = prim.WorldBounds();
    for (const Eigen::Vector3d& q : samples) {
      if (FootprintDistance(box, q) < config.corridor_half_width_m &&
          box.min().z() < q.z() + config.headroom_m) {
        remove[prim.object] = true;
        break;
      }
    }
  }

  TerrainWalk walk;
  walk.objects_generated = generated.objects.size();
  walk.objects_removed = static_cast<std::size_t>(std::count(remove.begin(), remove.end(), true));
  walk.terrain = WithoutObjects(generated, remove);
  walk.path = std::move(path);
  VOXTRAV_RETURN_IF_ERROR(walk.terrain.BuildRaycastScene(&walk.scene));
  VOXTRAV_RETURN_IF_ERROR(
      Trajectory::Create(walk.path, walk.terrain.ground, config.trajectory, &walk.trajectory));
  *out = std::move(walk);
  return Status::Ok();
}

}  // namespace voxtrav::sim
