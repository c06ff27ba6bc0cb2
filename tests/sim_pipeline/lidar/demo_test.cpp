// The demo scene's semantics (table, tunnel, door, poles, ground), the BVH against brute force on
// it, and the trajectory (continuity, speed, wrap, yaw tangent, corner rounding).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "../sim_testing.hpp"
#include "voxtrav/sim/lidar/demo_scene.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"
#include "voxtrav/sim/scene.hpp"

namespace voxtrav::sim {
namespace {

using test::Pose;

class DemoScene : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new Scene();
    ASSERT_TRUE(MakeDemoScene(scene_).ok());
  }
  static void TearDownTestSuite() {
    delete scene_;
    scene_ = nullptr;
  }
  // BVH cast, checked against brute force.
  static bool Cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit* h,
                   double t_max = 60.0) {
    Hit b;
    const bool a = scene_->Raycast(o, d, 0.0, t_max, h);
    const bool hb = scene_->RaycastBruteForce(o, d, 0.0, t_max, &b);
    EXPECT_EQ(test::CompareHits(a, *h, hb, b), "");
    return a;
  }
  static Scene* scene_;
};
Scene* DemoScene::scene_ = nullptr;

using sim_pipeline_demo = DemoScene;

TEST_F(sim_pipeline_demo, BuildsWithGroundAndObjects) {
  const Scene& s = *scene_;
  EXPECT_TRUE(s.built());
  ASSERT_NE(s.ground(), nullptr);
  EXPECT_EQ(s.kind(0), ObjectKind::kGround);
  EXPECT_GT(s.object_count(), 20u);
  EXPECT_EQ(s.triangle_count(), 2u * 160u * 160u + 8u);  // ground cells + the wedge
  EXPECT_GT(s.bvh_node_count(), 1000u);
  EXPECT_LE(s.bounds().min().x(), -demo::kHalfSize);
  EXPECT_GE(s.bounds().max().y(), demo::kHalfSize);
  int kinds[6] = {};
  for (ObjectId i = 0; i < s.object_count(); ++i) ++kinds[static_cast<int>(s.kind(i))];
  for (int k = 0; k < 6; ++k) EXPECT_GT(kinds[k], 0) << ObjectKindName(static_cast<ObjectKind>(k));
}

TEST_F(sim_pipeline_demo, UnderTheTable) {
  Hit h;
  const Eigen::Vector3d under(demo::kTableCenterX, demo::kTableCenterY, 0.5);
  ASSERT_TRUE(Cast(under, {0, 0, -1}, &h));
  EXPECT_EQ(scene_->kind(h.object), ObjectKind::kGround);
  EXPECT_NEAR(h.point.z(), 0.0, 1e-5);
  EXPECT_NEAR((h.normal - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-5);
  ASSERT_TRUE(Cast(under, {0, 0, 1}, &h));
  EXPECT_EQ(scene_->kind(h.object), ObjectKind::kBox);
  EXPECT_NEAR(h.point.z(), demo::kTableTopZ - demo::kTableTopThickness, 1e-9);
  EXPECT_NEAR(h.point.z(), 0.91, 1e-9);
  EXPECT_NEAR((h.normal + Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-9);
  // From above, the top surface at 0.95 m.
  ASSERT_TRUE(Cast({demo::kTableCenterX + 0.3, 0.2, 3.0}, {0, 0, -1}, &h));
  EXPECT_NEAR(h.point.z(), demo::kTableTopZ, 1e-9);
  // A horizontal ray at knee height across the table's short side hits a leg.
  const double leg_x = demo::kTableCenterX - 0.5 * demo::kTableLength + demo::kTableLegInset;
  ASSERT_TRUE(Cast({leg_x, -3.0, 0.3}, {0, 1, 0}, &h));
  EXPECT_EQ(scene_->kind(h.object), ObjectKind::kCylinder);
  EXPECT_NEAR(h.point.y(), -(0.5 * demo::kTableWidth - demo::kTableLegInset) -
                               demo::kTableLegRadius, 1e-9);
}

TEST_F(sim_pipeline_demo, UnderTheTunnelCeiling) {
  Hit h;
  const Eigen::Vector3d inside(10.5, 3.5, 0.3);
  ASSERT_TRUE(Cast(inside, {0, 0, 1}, &h));
  EXPECT_NEAR(h.point.z(), demo::kCeilingZ, 1e-9);
  EXPECT_NEAR(h.point.z(), 0.7, 1e-9);
  ASSERT_TRUE(Cast(inside, {0, 0, -1}, &h));
  EXPECT_EQ(scene_->kind(h.object), ObjectKind::kGround);
  // Open along x: a ray along the tunnel leaves it without hitting anything near.
  const bool hit = Cast({8.0, 3.5, 0.3}, {1, 0, 0}, &h);
  if (hit) {
    EXPECT_GT(h.distance, demo::kCeilingMaxX - 8.0);
  }
  // The side walls close it along y.
  ASSERT_TRUE(Cast(inside, {0, 1, 0}, &h));
  EXPECT_NEAR(h.point.y(), demo::kCeilingMaxY - demo::kCeilingWallThickness, 1e-9);
}

TEST_F(sim_pipeline_demo, DoorPassesWallBlocks) {
  Hit h;
  const double face = demo::kWallX - 0.5 * demo::kWallThickness;
  // Through the door opening at 1 m height: nothing until beyond the wall.
  for (const double y : {-0.4, 0.0, 0.4}) {
    for (const double z : {0.2, 1.0, 1.9}) {
      const bool hit = Cast({-3.0, y, z}, {1, 0, 0}, &h);
      if (hit) {
        EXPECT_GT(h.point.x(), demo::kWallX + 0.5 * demo::kWallThickness) << y << " " << z;
      }
    }
  }
  // Beside the door and above it (the lintel), the wall blocks.
  for (const double y : {-0.6, 0.6, -5.0, 9.5}) {
    ASSERT_TRUE(Cast({-3.0, y, 1.0}, {1, 0, 0}, &h)) << y;
    EXPECT_NEAR(h.point.x(), face, 1e-9);
    EXPECT_NEAR((h.normal - Eigen::Vector3d(-1, 0, 0)).norm(), 0.0, 1e-9);
  }
  ASSERT_TRUE(Cast({-3.0, 0.0, 2.2}, {1, 0, 0}, &h));
  EXPECT_NEAR(h.point.x(), face, 1e-9);
  // Over the wall: passes.
  const bool over = Cast({-3.0, 3.0, 2.6}, {1, 0, 0}, &h);
  if (over) {
    EXPECT_GT(h.point.x(), 0.2);
  }
}

TEST_F(sim_pipeline_demo, ThinPolesAreHit) {
  const std::vector<Eigen::Vector2d> poles = {{-5.0, 4.5}, {-5.0, 6.0}, {-5.5, 7.5}, {2.0, 1.2},
                                              {7.0, 5.0}};
  for (const Eigen::Vector2d& p : poles) {
    // Rays from 1.5 m away towards the pole axis, and offset laterally by up to 0.9 radius.
    for (const double offset : {0.0, 0.01, -0.02, 0.0225}) {
      const double z = scene_->GroundHeight(p.x(), p.y()) + 1.0;
      const Eigen::Vector3d o(p.x() - 1.5, p.y() + offset, z);
      Hit h;
      ASSERT_TRUE(Cast(o, {1, 0, 0}, &h)) << p.transpose() << " offset " << offset;
      EXPECT_EQ(scene_->kind(h.object), ObjectKind::kCylinder);
      const double expected = 1.5 - std::sqrt(demo::kPoleRadius * demo::kPoleRadius -
                                              offset * offset);
      EXPECT_NEAR(h.distance, expected, 1e-9);
    }
    // Just past the radius: misses the pole (hits whatever is behind, farther away).
    Hit h;
    const double z = scene_->GroundHeight(p.x(), p.y()) + 1.0;
    const bool hit = Cast({p.x() - 1.5, p.y() + demo::kPoleRadius + 1e-4, z}, {1, 0, 0}, &h);
    if (hit) {
      EXPECT_GT(h.distance, 1.6);
    }
  }
}

TEST_F(sim_pipeline_demo, GroundMatchesAnalyticHeight) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> xy(-19.0, 19.0);
  int checked = 0;
  for (int i = 0; i < 1500; ++i) {
    const double x = xy(rng);
    const double y = xy(rng);
    Hit h;
    ASSERT_TRUE(Cast({x, y, 10.0}, {0, 0, -1}, &h));
    if (scene_->kind(h.object) != ObjectKind::kGround) continue;  // under an object
    EXPECT_NEAR(h.point.z(), demo::GroundHeight(x, y), 5e-3) << x << " " << y;
    EXPECT_NEAR(h.point.z(), scene_->GroundHeight(x, y), 2e-3) << x << " " << y;
    ++checked;
  }
  EXPECT_GT(checked, 1400);
  // The hill and the ramp are really there.
  EXPECT_GT(demo::GroundHeight(-10.0, 8.0), 0.7);
  EXPECT_NEAR(demo::GroundHeight(0.0, 17.0), 0.6, 1e-12);
  EXPECT_EQ(demo::GroundHeight(5.0, 0.0), 0.0);
}

// Random rays over the whole scene, and LiDAR-like rays from along the path.
TEST_F(sim_pipeline_demo, BvhMatchesBruteForce) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> xy(-20.0, 20.0);
  std::uniform_real_distribution<double> zr(-0.2, 3.0);
  int hits = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d o(xy(rng), xy(rng), zr(rng));
    const Eigen::Vector3d d = test::RandomUnit(rng);
    Hit a;
    Hit b;
    const bool ha = scene_->Raycast(o, d, 0.0, 30.0, &a);
    const bool hb = scene_->RaycastBruteForce(o, d, 0.0, 30.0, &b);
    ASSERT_EQ(test::CompareHits(ha, a, hb, b), "") << "ray " << i << " o " << o.transpose()
                                                    << " d " << d.transpose();
    hits += ha ? 1 : 0;
  }
  EXPECT_GT(hits, n / 3);
  Trajectory traj;
  ASSERT_TRUE(Trajectory::Create(DemoPath(), *scene_->ground(), TrajectoryConfig{}, &traj).ok());
  for (int i = 0; i < 1000; ++i) {
    const double t = traj.period() * i / 1000.0;
    const Eigen::Vector3d o = traj.T_world_base(t).translation();
    Eigen::Vector3d d = test::RandomUnit(rng);
    d.z() = -std::fabs(d.z()) * 0.3;
    d.normalize();
    Hit a;
    Hit b;
    const bool ha = scene_->Raycast(o, d, 0.1, 30.0, &a);
    const bool hb = scene_->RaycastBruteForce(o, d, 0.1, 30.0, &b);
    ASSERT_EQ(test::CompareHits(ha, a, hb, b), "") << "path ray " << i;
  }
}

// DemoPath keeps >= 0.4 m clearance around the base centre from every obstacle (not the ground).
TEST_F(sim_pipeline_demo, PathClearance) {
  Trajectory traj;
  ASSERT_TRUE(Trajectory::Create(DemoPath(), *scene_->ground(), TrajectoryConfig{}, &traj).ok());
  const int samples = 2000;
  for (int i = 0; i < samples; ++i) {
    const double t = traj.period() * i / samples;
    const Eigen::Vector3d c = traj.T_world_base(t).translation();
    const double ground = scene_->GroundHeight(c.x(), c.y());
    for (const double dz : {0.1, 0.3, 0.5}) {
      for (int a = 0; a < 16; ++a) {
        const double ang = 2.0 * test::kPi * a / 16.0;
        Hit h;
        if (scene_->Raycast({c.x(), c.y(), ground + dz}, {std::cos(ang), std::sin(ang), 0.0}, 0.0,
                            0.4, &h)) {
          EXPECT_EQ(scene_->kind(h.object), ObjectKind::kGround)
              << "obstacle " << h.object << " at " << h.distance << " m from the path at t " << t
              << " (" << c.transpose() << ")";
        }
      }
    }
  }
}

TEST(sim_pipeline_trajectory, SquareLoopLengthSpeedAndCorners) {
  TrajectoryConfig cfg;
  cfg.speed_mps = 2.0;
  cfg.turn_radius_m = 1.0;
  cfg.base_height_m = 0.5;
  Trajectory traj;
  const std::vector<Eigen::Vector2d> square = {{0, 0}, {10, 0}, {10, 10}, {0, 10}};
  ASSERT_TRUE(Trajectory::Create(square, Heightfield(), cfg, &traj).ok());
  EXPECT_NEAR(traj.loop_length(), 4.0 * 8.0 + 2.0 * test::kPi, 1e-9);
  EXPECT_NEAR(traj.period(), traj.loop_length() / 2.0, 1e-12);
  // Starts after corner 0's rounding, heading +x.
  const Eigen::Isometry3d T0 = traj.T_world_base(0.0);
  EXPECT_NEAR((T0.translation() - Eigen::Vector3d(1, 0, 0.5)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(traj.Yaw(0.0), 0.0, 1e-12);
  // Mid-arc of corner 1: 45 deg into the turn, on the circle of radius 1 around (9, 1).
  const double t_arc_mid = (8.0 + 0.25 * test::kPi) / 2.0;
  const Eigen::Vector3d p = traj.T_world_base(t_arc_mid).translation();
  EXPECT_NEAR((p.head<2>() - Eigen::Vector2d(9, 1)).norm(), 1.0, 1e-9);
  EXPECT_NEAR(traj.Yaw(t_arc_mid), 0.25 * test::kPi, 1e-9);
  EXPECT_NEAR(traj.AngularVelocityWorld(t_arc_mid).z(), 2.0, 1e-9);
  EXPECT_NEAR(traj.AngularVelocityWorld(1.0).z(), 0.0, 1e-12);
  EXPECT_NEAR((traj.LinearVelocityWorld(1.0) - Eigen::Vector3d(2, 0, 0)).norm(), 0.0, 1e-12);
  // Never closer than... the rounded path stays within the square's corner cuts.
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d q = traj.T_world_base(traj.period() * i / 1000.0).translation();
    EXPECT_GE(q.x(), -1e-9);
    EXPECT_LE(q.x(), 10.0 + 1e-9);
    EXPECT_GE(q.y(), -1e-9);
    EXPECT_LE(q.y(), 10.0 + 1e-9);
  }
}

// Continuity, speed, tangent yaw, yaw rate and wrap on the demo loop over sloped ground.
TEST(sim_pipeline_trajectory, DemoLoopIsSmoothAndPeriodic) {
  Heightfield ground;
  ASSERT_TRUE(Heightfield::Sample(-demo::kHalfSize, -demo::kHalfSize, demo::kHalfSize,
                                  demo::kHalfSize, demo::kGroundSpacing, demo::GroundHeight,
                                  &ground)
                  .ok());
  TrajectoryConfig cfg;
  cfg.speed_mps = 1.5;
  Trajectory traj;
  ASSERT_TRUE(Trajectory::Create(DemoPath(), ground, cfg, &traj).ok());
  const double period = traj.period();
  ASSERT_TRUE(std::isfinite(period));
  const double dt = 1e-3;
  const int steps = static_cast<int>(period / dt);
  Eigen::Isometry3d prev = traj.T_world_base(0.0);
  double prev_yaw = traj.Yaw(0.0);
  double max_step = 0.0;
  for (int i = 1; i <= steps; ++i) {
    const double t = i * dt;
    const Eigen::Isometry3d T = traj.T_world_base(t);
    const double step_xy = (T.translation() - prev.translation()).head<2>().norm();
    max_step = std::max(max_step, step_xy);
    EXPECT_LE(step_xy, cfg.speed_mps * dt * (1.0 + 1e-9)) << t;
    EXPECT_GE(step_xy, cfg.speed_mps * dt * 0.999) << t;  // arcs: chord slightly shorter
    // Level base at base height above the ground.
    EXPECT_NEAR(T.translation().z(),
                ground.HeightAt(T.translation().x(), T.translation().y()) + cfg.base_height_m,
                1e-12);
    EXPECT_NEAR(T.linear()(2, 2), 1.0, 1e-12);
    // Yaw: continuous (modulo 2 pi at the wrap), tangent to the motion, rate as reported.
    const double yaw = traj.Yaw(t);
    double dyaw = std::remainder(yaw - prev_yaw, 2.0 * test::kPi);
    EXPECT_LE(std::fabs(dyaw), cfg.speed_mps * dt / 0.3) << t;
    const Eigen::Vector2d mid_dir = (T.translation() - prev.translation()).head<2>().normalized();
    const double heading_mid = std::atan2(mid_dir.y(), mid_dir.x());
    EXPECT_NEAR(std::remainder(heading_mid - (prev_yaw + 0.5 * dyaw), 2.0 * test::kPi), 0.0,
                1e-3)
        << t;
    const double h = 1e-6;
    const Eigen::Vector2d tangent =
        (traj.T_world_base(t + h).translation() - traj.T_world_base(t - h).translation()).head<2>();
    EXPECT_NEAR(std::remainder(std::atan2(tangent.y(), tangent.x()) - yaw, 2.0 * test::kPi), 0.0,
                1e-6)
        << t;
    EXPECT_NEAR(tangent.norm() / (2.0 * h), cfg.speed_mps, 1e-6) << t;
    const double rate = traj.AngularVelocityWorld(t - 0.5 * dt).z();
    if (std::fabs(rate) > 0.0 && std::fabs(traj.AngularVelocityWorld(t).z() - rate) < 1e-12 &&
        std::fabs(traj.AngularVelocityWorld(t - dt).z() - rate) < 1e-12) {
      EXPECT_NEAR(dyaw / dt, rate, 1e-6) << t;
    }
    EXPECT_NEAR(traj.LinearVelocityWorld(t).head<2>().norm(), cfg.speed_mps, 1e-12);
    EXPECT_NEAR(std::remainder(std::atan2(T.linear()(1, 0), T.linear()(0, 0)) - yaw,
                               2.0 * test::kPi),
                0.0, 1e-12);
    prev = T;
    prev_yaw = yaw;
    if (HasFailure()) return;
  }
  EXPECT_GT(max_step, 0.0);
  // Periodic, also for negative times.
  for (const double t : {0.0, 0.37, 12.5, period - 0.01}) {
    const Eigen::Isometry3d a = traj.T_world_base(t);
    const Eigen::Isometry3d b = traj.T_world_base(t + period);
    const Eigen::Isometry3d c = traj.T_world_base(t - 3.0 * period);
    EXPECT_LT((a.matrix() - b.matrix()).norm(), 1e-6) << t;
    EXPECT_LT((a.matrix() - c.matrix()).norm(), 1e-6) << t;
  }
  // Vertical velocity follows the slope (climbing the ramp towards +y somewhere on the loop).
  double max_vz = 0.0;
  for (int i = 0; i < 1000; ++i) {
    max_vz = std::max(max_vz, std::fabs(traj.LinearVelocityWorld(period * i / 1000.0).z()));
  }
  EXPECT_GT(max_vz, 0.05);
}

TEST(sim_pipeline_trajectory, StaticAndInvalid) {
  TrajectoryConfig cfg;
  cfg.speed_mps = 0.0;
  Trajectory traj;
  ASSERT_TRUE(Trajectory::Create({{0, 0}, {4, 0}, {4, 3}}, Heightfield(), cfg, &traj).ok());
  EXPECT_TRUE(std::isinf(traj.period()));
  const Eigen::Isometry3d a = traj.T_world_base(0.0);
  const Eigen::Isometry3d b = traj.T_world_base(1234.5);
  EXPECT_LT((a.matrix() - b.matrix()).norm(), 1e-15);
  EXPECT_EQ(traj.LinearVelocityWorld(3.0).norm(), 0.0);

  cfg.speed_mps = 1.0;
  EXPECT_EQ(Trajectory::Create({{0, 0}}, Heightfield(), cfg, &traj).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(Trajectory::Create({{0, 0}, {0, 0.001}, {1, 1}}, Heightfield(), cfg, &traj).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(Trajectory::Create({{0, 0}, {5, 0}}, Heightfield(), cfg, &traj).code(),
            StatusCode::kInvalidArgument);  // a reversal
  EXPECT_EQ(Trajectory::Create({{0, 0}, {NAN, 0}, {1, 1}}, Heightfield(), cfg, &traj).code(),
            StatusCode::kInvalidArgument);
  cfg.turn_radius_m = 0.0;
  EXPECT_EQ(Trajectory::Create({{0, 0}, {4, 0}, {4, 3}}, Heightfield(), cfg, &traj).code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace voxtrav::sim
