// The generated-terrain walk of voxtrav-lidar-sim --terrain (voxtrav/sim/lidar/terrain_walk.hpp):
// built deterministically from the seed, the corridor along the path is clear, and the base walks
// at 0.5 m/s at the standing height above the ground under it, smoothly, inside the patch; plus the
// trajectory's ground smoothing (TrajectoryConfig::ground_smoothing_m) on its own.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "voxtrav/sim/heightfield.hpp"
#include "voxtrav/sim/lidar/terrain_walk.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"
#include "voxtrav/sim/scene.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"

namespace voxtrav::sim {
namespace {

constexpr double kDt = 0.05;  // s between trajectory samples (2.5 cm of travel at 0.5 m/s)

TerrainWalk Make(std::uint64_t seed, labels::GroundMode mode = labels::GroundMode::kSmooth,
                 double smoothing_m = TerrainWalkConfig{}.trajectory.ground_smoothing_m) {
  TerrainWalkConfig c;
  c.terrain.ground_mode = mode;
  c.trajectory.ground_smoothing_m = smoothing_m;
  TerrainWalk w;
  const Status s = MakeTerrainWalk(c, seed, &w);
  EXPECT_TRUE(s.ok()) << s.message();
  return w;
}

// Over one loop: the largest |base z - ground z - standing height| and the steepest slope of the
// base height along the path (|dz| / horizontal distance between samples kDt apart).
struct HeightStats {
  double max_error_m = 0.0;
  double max_slope = 0.0;
};
HeightStats Heights(const TerrainWalk& w) {
  HeightStats h;
  const double standing = w.trajectory.config().base_height_m;
  Eigen::Vector3d prev = w.trajectory.T_world_base(0.0).translation();
  for (double t = 0.0; t <= w.trajectory.period(); t += kDt) {
    const Eigen::Vector3d p = w.trajectory.T_world_base(t).translation();
    h.max_error_m = std::max(h.max_error_m, std::fabs(p.z() - w.terrain.GroundHeight(p.x(), p.y()) - standing));
    const double run = (p - prev).head<2>().norm();
    if (run > 0.0) h.max_slope = std::max(h.max_slope, std::fabs(p.z() - prev.z()) / run);
    prev = p;
  }
  std::printf("max |base z - ground - standing| %.4f m, steepest base slope %.3f\n", h.max_error_m,
              h.max_slope);
  return h;
}

TEST(sim_pipeline_terrain_walk, DeterministicPerSeed) {
  const TerrainWalk a = Make(7), b = Make(7), other = Make(8);
  EXPECT_EQ(labels::FormatScene(a.terrain), labels::FormatScene(b.terrain));
  EXPECT_NE(labels::FormatScene(a.terrain), labels::FormatScene(other.terrain));
  ASSERT_EQ(a.path.size(), b.path.size());
  for (std::size_t i = 0; i < a.path.size(); ++i) EXPECT_EQ(a.path[i], b.path[i]) << i;
  EXPECT_NE(a.path[0], other.path[0]);
  EXPECT_EQ(a.objects_removed, b.objects_removed);
  EXPECT_EQ(a.scene.object_count(), b.scene.object_count());
  EXPECT_EQ(a.scene.triangle_count(), b.scene.triangle_count());
  EXPECT_EQ(a.scene.bvh_node_count(), b.scene.bvh_node_count());
  // The ray-cast scenes answer alike: a fan of rays from above the path.
  for (int i = 0; i < 64; ++i) {
    const double t = i * a.trajectory.period() / 64.0;
    const Eigen::Vector3d o = a.trajectory.T_world_base(t).translation() + Eigen::Vector3d(0, 0, 0.3);
    const double az = 0.7 * i, el = -0.05 * (i % 10);
    const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    Hit ha, hb;
    const bool hit_a = a.scene.Raycast(o, d, 0.0, 30.0, &ha);
    ASSERT_EQ(hit_a, b.scene.Raycast(o, d, 0.0, 30.0, &hb)) << i;
    if (hit_a) {
      EXPECT_EQ(ha.distance, hb.distance) << i;
      EXPECT_EQ(ha.object, hb.object) << i;
    }
    EXPECT_EQ(a.trajectory.T_world_base(t).matrix(), b.trajectory.T_world_base(t).matrix()) << t;
  }
}

TEST(sim_pipeline_terrain_walk, TheTerrainIsTheGeneratorsMinusTheCorridor) {
  const TerrainWalkConfig c;
  const TerrainWalk w = Make(7);
  labels::TerrainScene generated;
  ASSERT_TRUE(labels::GenerateTerrain(c.terrain, 7, &generated).ok());
  EXPECT_EQ(w.objects_generated, generated.objects.size());
  EXPECT_EQ(w.terrain.objects.size() + w.objects_removed, generated.objects.size());
  EXPECT_GT(w.objects_removed, 0u);
  EXPECT_GT(w.terrain.objects.size(), generated.objects.size() / 2);  // still a cluttered patch
  EXPECT_EQ(labels::FormatScene(labels::TerrainScene{generated.ground, {}, {}, 7, c.terrain.size_x,
                                                     c.terrain.size_y}),
            labels::FormatScene(labels::TerrainScene{w.terrain.ground, {}, {}, 7, c.terrain.size_x,
                                                     c.terrain.size_y}));
  // Nothing left within the corridor below the headroom, and the ground is what the base sees
  // straight down.
  for (double t = 0.0; t < w.trajectory.period(); t += 0.2) {
    const Eigen::Vector3d p = w.trajectory.T_world_base(t).translation();
    const double ground = w.terrain.GroundHeight(p.x(), p.y());
    for (const labels::Primitive& prim : w.terrain.primitives) {
      const Eigen::AlignedBox3d box = prim.WorldBounds();
      const double dx = std::max({box.min().x() - p.x(), 0.0, p.x() - box.max().x()});
      const double dy = std::max({box.min().y() - p.y(), 0.0, p.y() - box.max().y()});
      EXPECT_TRUE(std::hypot(dx, dy) >= c.corridor_half_width_m ||
                  box.min().z() >= ground + c.headroom_m)
          << "object " << prim.object << " blocks the path at t = " << t;
    }
    Hit h;
    ASSERT_TRUE(w.scene.Raycast(p, -Eigen::Vector3d::UnitZ(), 0.0, 5.0, &h)) << t;
    EXPECT_EQ(w.scene.kind(h.object), ObjectKind::kGround) << t;
    EXPECT_NEAR(h.point.z(), ground, 2e-3) << t;
  }
}

TEST(sim_pipeline_terrain_walk, BaseAtStandingHeightAboveTheGroundAtWalkingSpeedInsideThePatch) {
  const TerrainWalkConfig c;
  const TerrainWalk w = Make(7);
  EXPECT_DOUBLE_EQ(w.trajectory.config().base_height_m, 0.5);
  EXPECT_DOUBLE_EQ(w.trajectory.config().speed_mps, 0.5);
  const HeightStats h = Heights(w);
  EXPECT_LE(h.max_error_m, 0.05);
  EXPECT_LE(h.max_slope, 0.5);
  const double inside = 0.5 * c.terrain.size_x - c.loop_margin_m;
  double ground_min = 1e9, ground_max = -1e9;
  for (double t = 0.0; t <= w.trajectory.period(); t += kDt) {
    const Eigen::Vector3d p = w.trajectory.T_world_base(t).translation();
    EXPECT_LE(std::max(std::fabs(p.x()), std::fabs(p.y())), inside + 1e-9) << t;
    EXPECT_NEAR(w.trajectory.LinearVelocityWorld(t).head<2>().norm(), 0.5, 1e-9) << t;
    const double g = w.terrain.GroundHeight(p.x(), p.y());
    ground_min = std::min(ground_min, g);
    ground_max = std::max(ground_max, g);
  }
  EXPECT_GT(ground_max - ground_min, 0.1) << "the walk should cross uneven ground";
  EXPECT_GT(w.trajectory.loop_length(), 2.0 * 3.14159 * 0.7 * 2.0);
}

TEST(sim_pipeline_terrain_walk, SteppedGroundIsFollowedSmoothly) {
  const HeightStats raw = Heights(Make(7, labels::GroundMode::kStepped, 0.0));
  const HeightStats smooth = Heights(Make(7, labels::GroundMode::kStepped));
  // Without smoothing the base climbs every 15 cm terrace edge within one 0.1 m ground cell
  // (slope 1.5); with it, it does not, and stays within about half a step of the standing height
  // above the ground under it.
  EXPECT_GE(raw.max_slope, 1.0);
  EXPECT_LE(raw.max_error_m, 1e-9);
  EXPECT_LE(smooth.max_slope, 0.5);
  EXPECT_LE(smooth.max_error_m, 0.12);
}

TEST(sim_pipeline_terrain_walk, RefusesAPatchTooSmallForALoop) {
  TerrainWalkConfig c;
  c.terrain.size_x = c.terrain.size_y = 10.0;  // 5 m half edge - 4 m margin < 2 m radius
  TerrainWalk w;
  EXPECT_EQ(MakeTerrainWalk(c, 1, &w).code(), StatusCode::kInvalidArgument);
  c = TerrainWalkConfig{};
  c.n_waypoints = 2;
  EXPECT_EQ(MakeTerrainWalk(c, 1, &w).code(), StatusCode::kInvalidArgument);
}

TEST(sim_pipeline_terrain_walk, TrajectoryGroundSmoothing) {
  // A 0.2 m step at x = 0 on a 0.1 m grid.
  Heightfield step;
  ASSERT_TRUE(Heightfield::Sample(-5.0, -2.0, 5.0, 2.0, 0.1,
                                  [](double x, double) { return x < 0.0 ? 0.0 : 0.2; }, &step)
                  .ok());
  const std::vector<Eigen::Vector2d> line{{-4.0, 0.0}, {4.0, 0.0}, {4.0, 1.0}, {-4.0, 1.0}};
  TrajectoryConfig c;
  c.speed_mps = 0.5;
  Trajectory raw, smooth;
  ASSERT_TRUE(Trajectory::Create(line, step, c, &raw).ok());
  c.ground_smoothing_m = 0.3;
  ASSERT_TRUE(Trajectory::Create(line, step, c, &smooth).ok());
  // The loop starts 0.5 m past the corner at (-4, 0) (rounding cut, limited by the 1 m side), so
  // the base reaches x = 0 after 3.5 m.
  const double t_step = 3.5 / 0.5;
  EXPECT_NEAR(raw.T_world_base(t_step + 0.5).translation().z() -
                  raw.T_world_base(t_step - 0.5).translation().z(),
              0.2, 1e-9);
  double max_step = 0.0;
  for (double t = t_step - 4.0; t < t_step + 4.0; t += kDt) {
    max_step = std::max(max_step, std::fabs(smooth.T_world_base(t + kDt).translation().z() -
                                            smooth.T_world_base(t).translation().z()));
  }
  EXPECT_LE(max_step, 0.01);
  EXPECT_NEAR(smooth.T_world_base(t_step).translation().z(), 0.5 + 0.1, 0.02);
  // Far from the step the smoothed ground is the ground.
  EXPECT_NEAR(smooth.T_world_base(2.0).translation().z(), 0.5, 1e-9);
  EXPECT_NEAR(smooth.height_reference().HeightAt(3.0, 0.0), 0.2, 1e-9);
  EXPECT_GT(smooth.LinearVelocityWorld(t_step).z(), 0.0);  // climbing, from the smoothed slope
  for (double bad : {-0.1, std::nan(""), 60.0}) {
    c.ground_smoothing_m = bad;
    Trajectory t;
    EXPECT_EQ(Trajectory::Create(line, step, c, &t).code(), StatusCode::kInvalidArgument) << bad;
  }
}

}  // namespace
}  // namespace voxtrav::sim
