// LiDAR simulator: ranges against analytic geometry, noise and dropout statistics, timing, motion
// distortion, mounts, threads, allocation and determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "alloc_counter.hpp"
#include "../sim_testing.hpp"
#include "voxtrav/sim/lidar/demo_scene.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"

namespace voxtrav::sim {
namespace {

// Distance from a point inside the room along unit d to its inner surface, analytically.
double RoomRange(const test::Room& room, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  const Eigen::Vector3d lo(-room.hx, -room.hy, 0.0);
  const Eigen::Vector3d hi(room.hx, room.hy, room.h);
  double t = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    if (d[i] > 0.0) t = std::min(t, (hi[i] - o[i]) / d[i]);
    if (d[i] < 0.0) t = std::min(t, (lo[i] - o[i]) / d[i]);
  }
  return t;
}

LidarMount ExactMount(LidarMount m) {
  m.pattern.range_noise_sigma_m = 0.0;
  m.pattern.dropout_probability = 0.0;
  return m;
}

Trajectory MakeTrajectory(const std::vector<Eigen::Vector2d>& waypoints, double speed,
                          double turn_radius = 0.2) {
  TrajectoryConfig cfg;
  cfg.speed_mps = speed;
  cfg.turn_radius_m = turn_radius;
  cfg.base_height_m = 0.5;
  Trajectory traj;
  EXPECT_TRUE(Trajectory::Create(waypoints, Heightfield(), cfg, &traj).ok());
  return traj;
}

bool SamePoint(const LidarPoint& a, const LidarPoint& b) {
  return std::memcmp(&a.x, &b.x, 4) == 0 && std::memcmp(&a.y, &b.y, 4) == 0 &&
         std::memcmp(&a.z, &b.z, 4) == 0 && std::memcmp(&a.intensity, &b.intensity, 4) == 0 &&
         a.ring == b.ring && std::memcmp(&a.timestamp, &b.timestamp, 8) == 0;
}

// Number of points that differ between two sweeps (bitwise), plus pose and count differences.
std::size_t Differences(const SweepOutput& a, const SweepOutput& b) {
  std::size_t diff = 0;
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    if (!SamePoint(a.points[i], b.points[i]) || a.objects[i] != b.objects[i]) ++diff;
  }
  for (std::size_t k = 0; k < a.T_world_sensor.size(); ++k) {
    if (std::memcmp(a.T_world_sensor[k].data(), b.T_world_sensor[k].data(),
                    sizeof(double) * 16) != 0) {
      ++diff;
    }
  }
  if (a.returns != b.returns || a.t_start != b.t_start) ++diff;
  return diff;
}

Eigen::Vector3d PointVec(const LidarPoint& p) { return {p.x, p.y, p.z}; }

class RoomTest : public ::testing::Test {
 protected:
  void SetUp() override { room_ = test::MakeRoom(4.0, 3.0, 2.5, &scene_); }
  Scene scene_;
  test::Room room_;
};

using sim_pipeline_lidar = RoomTest;

TEST(sim_pipeline_lidar_pattern, DefaultsAndDirections) {
  const LidarPattern p;
  EXPECT_EQ(p.beams, 32);
  EXPECT_EQ(p.azimuth_steps, 900);
  EXPECT_EQ(p.rays_per_sweep(), 28800u);
  EXPECT_DOUBLE_EQ(p.sweep_duration_s(), 0.1);
  EXPECT_NEAR(p.elevation_rad(0), 0.0, 1e-15);
  EXPECT_NEAR(p.elevation_rad(31), 0.5 * test::kPi, 1e-15);
  EXPECT_NEAR(p.azimuth_rad(450), test::kPi, 1e-15);
  EXPECT_NEAR((p.DirectionSensor(0, 0) - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-7);
  EXPECT_NEAR((p.DirectionSensor(0, 225) - Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-7);
  EXPECT_NEAR((p.DirectionSensor(31, 100) - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-7);
  EXPECT_TRUE(ValidatePattern(p).ok());
  LidarPattern bad = p;
  bad.beams = 0;
  EXPECT_EQ(ValidatePattern(bad).code(), StatusCode::kInvalidArgument);
  bad = p;
  bad.dropout_probability = 1.0;
  EXPECT_EQ(ValidatePattern(bad).code(), StatusCode::kInvalidArgument);
  bad = p;
  bad.range_min_m = 40.0;
  EXPECT_EQ(ValidatePattern(bad).code(), StatusCode::kInvalidArgument);
  bad = p;
  bad.elevation_min_deg = 10.0;
  bad.elevation_max_deg = 5.0;
  EXPECT_EQ(ValidatePattern(bad).code(), StatusCode::kInvalidArgument);
}

TEST(sim_pipeline_lidar_pattern, DefaultMounts) {
  const LidarMount f = FrontLidarMount();
  const LidarMount b = BackLidarMount();
  EXPECT_EQ(f.frame_id, "lidar_front");
  EXPECT_EQ(b.frame_id, "lidar_back");
  EXPECT_NEAR((f.T_base_sensor.translation() - Eigen::Vector3d(0.4, 0, 0.1)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((b.T_base_sensor.translation() - Eigen::Vector3d(-0.4, 0, 0.1)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((f.T_base_sensor.linear() * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX())
                  .norm(), 0.0, 1e-15);
  EXPECT_NEAR((b.T_base_sensor.linear() * Eigen::Vector3d::UnitZ() + Eigen::Vector3d::UnitX())
                  .norm(), 0.0, 1e-15);
  EXPECT_NEAR((f.T_base_sensor.linear() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitZ())
                  .norm(), 0.0, 1e-15);
  EXPECT_NEAR((b.T_base_sensor.linear() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitZ())
                  .norm(), 0.0, 1e-15);
  EXPECT_NEAR(f.T_base_sensor.linear().determinant(), 1.0, 1e-15);
  EXPECT_NEAR(b.T_base_sensor.linear().determinant(), 1.0, 1e-15);
}

// Static robot in a closed room, no noise: every ray returns, at the analytic range.
TEST_F(sim_pipeline_lidar, StaticRoomRangesMatchGeometry) {
  const Trajectory traj = MakeTrajectory({{-1, 0}, {1, 0}, {1, 1}, {-1, 1}}, 0.0);
  // The two default mounts and an arbitrary configured extrinsic (tilted, rolled, offset).
  LidarMount tilted = FrontLidarMount();
  tilted.name = "tilted";
  tilted.T_base_sensor = test::Pose(0.1, 0.2, 0.3, 0.8, -0.35, 0.5);
  tilted.pattern.beams = 16;
  tilted.pattern.elevation_min_deg = -15.0;
  tilted.pattern.elevation_max_deg = 15.0;
  tilted.pattern.azimuth_steps = 1800;
  for (const LidarMount& base_mount : {FrontLidarMount(), BackLidarMount(), tilted}) {
    const LidarMount mount = ExactMount(base_mount);
    SweepOutput out;
    ASSERT_TRUE(out.Allocate(mount.pattern).ok());
    ASSERT_TRUE(SimulateSweep(scene_, traj, mount, 1.0, 42, &out).ok());
    EXPECT_EQ(out.returns, mount.pattern.rays_per_sweep());  // closed room, no cracks
    EXPECT_EQ(out.height, mount.pattern.beams);
    EXPECT_EQ(out.width, mount.pattern.azimuth_steps);
    const Eigen::Isometry3d T_world_base = traj.T_world_base(1.0);
    double max_err = 0.0;
    for (int ring = 0; ring < out.height; ++ring) {
      for (int k = 0; k < out.width; ++k) {
        const LidarPoint& p = out.at(ring, k);
        ASSERT_EQ(p.ring, ring);
        const Eigen::Vector3d ps = PointVec(p);
        const Eigen::Vector3d d_sensor = mount.pattern.DirectionSensor(ring, k);
        const Eigen::Isometry3d& T = out.T_world_sensor[static_cast<std::size_t>(k)];
        const Eigen::Vector3d d_world = T.linear() * d_sensor.normalized();
        const double expected = RoomRange(room_, T.translation(), d_world);
        ASSERT_TRUE(ps.allFinite()) << mount.name << " ring " << ring << " step " << k << " from "
                                    << T.translation().transpose() << " along "
                                    << d_world.transpose() << ", expected range " << expected;
        EXPECT_NEAR((ps.normalized() - d_sensor.normalized()).norm(), 0.0, 2e-6);
        max_err = std::max(max_err, std::fabs(ps.norm() - expected));
        const Eigen::Vector3d pw = T * ps;
        EXPECT_LT(room_.SurfaceDistance(pw), 2e-5);
        // The dome is in front of (front) or behind (back) the sensor along base x.
        const Eigen::Vector3d pb = T_world_base.inverse() * pw;
        if (mount.name == "front") {
          EXPECT_GE(pb.x(), 0.4 - 1e-5);
        } else if (mount.name == "back") {
          EXPECT_LE(pb.x(), -0.4 + 1e-5);
        } else {  // the ray left from the configured mount point along the configured axes
          const Eigen::Vector3d d_base = mount.T_base_sensor.linear() * d_sensor.normalized();
          const Eigen::Vector3d from_mount = pb - mount.T_base_sensor.translation();
          EXPECT_NEAR((from_mount.normalized() - d_base).norm(), 0.0, 2e-5);
        }
        // Intensity: 255 cos(incidence); on the floor cos = |d_world.z|.
        EXPECT_GE(p.intensity, 0.0f);
        EXPECT_LE(p.intensity, 255.0f);
        if (std::fabs(pw.z()) < 1e-4 && std::fabs(pw.x()) < room_.hx - 1e-3 &&
            std::fabs(pw.y()) < room_.hy - 1e-3) {  // on the floor, not at a wall's foot
          EXPECT_EQ(scene_.kind(out.objects[static_cast<std::size_t>(ring) * out.width + k]),
                    ObjectKind::kGround);
          EXPECT_NEAR(p.intensity, 255.0 * std::fabs(d_world.z()), 0.01);
        }
        if (HasFailure()) return;
      }
    }
    EXPECT_LT(max_err, 2e-5) << mount.name;
  }
}

TEST_F(sim_pipeline_lidar, RangeNoiseSigmaIsOneCentimetre) {
  const Trajectory traj = MakeTrajectory({{-1, 0}, {1, 0}, {1, 1}, {-1, 1}}, 0.0);
  LidarMount mount = FrontLidarMount();
  mount.pattern.dropout_probability = 0.0;
  ASSERT_DOUBLE_EQ(mount.pattern.range_noise_sigma_m, 0.01);
  SweepOutput out;
  ASSERT_TRUE(out.Allocate(mount.pattern).ok());
  double sum = 0.0;
  double sum2 = 0.0;
  double max_abs = 0.0;
  std::size_t within_1sigma = 0;
  std::size_t n = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    ASSERT_TRUE(SimulateSweep(scene_, traj, mount, 0.0, seed, &out).ok());
    ASSERT_EQ(out.returns, mount.pattern.rays_per_sweep());
    for (int ring = 0; ring < out.height; ++ring) {
      for (int k = 0; k < out.width; ++k) {
        const Eigen::Isometry3d& T = out.T_world_sensor[static_cast<std::size_t>(k)];
        const Eigen::Vector3d d_world =
            T.linear() * mount.pattern.DirectionSensor(ring, k).normalized();
        const double r = RoomRange(room_, T.translation(), d_world);
        const double e = PointVec(out.at(ring, k)).norm() - r;
        sum += e;
        sum2 += e * e;
        max_abs = std::max(max_abs, std::fabs(e));
        within_1sigma += std::fabs(e) < 0.01 ? 1 : 0;
        ++n;
      }
    }
  }
  const double mean = sum / static_cast<double>(n);
  const double sigma = std::sqrt(sum2 / static_cast<double>(n) - mean * mean);
  // n = 86400: the standard error of the mean is 3.4e-5 m, of sigma about 0.24 %.
  EXPECT_LT(std::fabs(mean), 1.5e-4);
  EXPECT_NEAR(sigma, 0.01, 0.0002);
  EXPECT_NEAR(static_cast<double>(within_1sigma) / static_cast<double>(n), 0.6827, 0.01);
  EXPECT_LT(max_abs, 0.065);
  EXPECT_GT(max_abs, 0.035);
}

TEST_F(sim_pipeline_lidar, DropoutRateIsOnePercent) {
  const Trajectory traj = MakeTrajectory({{-1, 0}, {1, 0}, {1, 1}, {-1, 1}}, 0.0);
  LidarMount mount = FrontLidarMount();
  mount.pattern.range_noise_sigma_m = 0.0;
  ASSERT_DOUBLE_EQ(mount.pattern.dropout_probability, 0.01);
  SweepOutput out;
  ASSERT_TRUE(out.Allocate(mount.pattern).ok());
  std::size_t dropped = 0;
  std::size_t rays = 0;
  std::vector<std::size_t> per_ring(32, 0);
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    ASSERT_TRUE(SimulateSweep(scene_, traj, mount, 0.5 * seed, seed, &out).ok());
    std::size_t nan_points = 0;
    for (std::size_t i = 0; i < out.points.size(); ++i) {
      const LidarPoint& p = out.points[i];
      if (std::isnan(p.x)) {
        ++nan_points;
        ++per_ring[p.ring];
        EXPECT_TRUE(std::isnan(p.y) && std::isnan(p.z));
        EXPECT_EQ(p.intensity, 0.0f);
        EXPECT_EQ(out.objects[i], kNoObject);
        EXPECT_EQ(p.ring, i / 900);
        EXPECT_NEAR(p.timestamp, 0.5 * seed + static_cast<double>(i % 900) / 9000.0, 1e-12);
      }
    }
    EXPECT_EQ(nan_points + out.returns, out.points.size());
    dropped += nan_points;
    rays += out.points.size();
  }
  // 288000 rays at p = 0.01: mean 2880, standard deviation 53.4.
  EXPECT_NEAR(static_cast<double>(dropped), 0.01 * rays, 250.0);
  // Spread over all rings (each expects 90, sd 9.4).
  for (std::size_t r = 0; r < per_ring.size(); ++r) {
    EXPECT_GT(per_ring[r], 45u) << r;
    EXPECT_LT(per_ring[r], 140u) << r;
  }
  mount.pattern.dropout_probability = 0.25;
  ASSERT_TRUE(SimulateSweep(scene_, traj, mount, 0.0, 77, &out).ok());
  const double n_rays = static_cast<double>(out.points.size());
  EXPECT_NEAR(n_rays - static_cast<double>(out.returns), 0.25 * n_rays,
              4.0 * std::sqrt(n_rays * 0.25 * 0.75));
  mount.pattern.dropout_probability = 0.0;
  ASSERT_TRUE(SimulateSweep(scene_, traj, mount, 0.0, 77, &out).ok());
  EXPECT_EQ(out.returns, out.points.size());
}

TEST_F(sim_pipeline_lidar, TimestampsSpanExactlyOneSweep) {
  const Trajectory traj = MakeTrajectory({{-1, 0}, {1, 0}, {1, 1}, {-1, 1}}, 1.0);
  LidarMount mount = FrontLidarMount();
  SweepOutput out;
  ASSERT_TRUE(out.Allocate(mount.pattern).ok());
  const double t0 = 12.3;
  ASSERT_TRUE(SimulateSweep(scene_, traj, mount, t0, 3, &out).ok());
  EXPECT_EQ(out.t_start, t0);
  const double period = mount.pattern.sweep_duration_s();
  const double dt = period / 900.0;
  for (int k = 0; k < out.width; ++k) {
    const double t = out.at(0, k).timestamp;
    EXPECT_NEAR(t, t0 + k * dt, 1e-12);
    for (int ring = 1; ring < out.height; ++ring) EXPECT_EQ(out.at(ring, k).timestamp, t);
    if (k > 0) {
      EXPECT_GT(t, out.at(0, k - 1).timestamp);
    }
    // The ray origin is the pose at the firing time.
    const Eigen::Isometry3d expected = traj.T_world_base(t) * mount.T_base_sensor;
    EXPECT_LT((out.T_world_sensor[static_cast<std::size_t>(k)].matrix() - expected.matrix()).norm(),
              1e-12);
  }
  EXPECT_EQ(out.at(0, 0).timestamp, t0);
  const double span = out.at(0, 899).timestamp - out.at(0, 0).timestamp;
  EXPECT_NEAR(span + dt, period, 1e-12);
  EXPECT_LT(out.at(0, 899).timestamp, t0 + period);
  // A 20 Hz pattern halves the span.
  mount.pattern.rate_hz = 20.0;
  ASSERT_TRUE(SimulateSweep(scene_, traj, mount, t0, 3, &out).ok());
  EXPECT_NEAR(out.at(5, 899).timestamp - t0, 0.05 * 899.0 / 900.0, 1e-12);
}

// Motion distortion: points transformed with the pose at their own firing time land on the true
// surface; transformed with the sweep-start pose, they do not.
void CheckDistortion(const Scene& scene, const test::Room& room, const Trajectory& traj,
                     const LidarMount& mount, double t0, double min_max_error,
                     double min_fraction_off) {
  SweepOutput out;
  ASSERT_TRUE(out.Allocate(mount.pattern).ok());
  ASSERT_TRUE(SimulateSweep(scene, traj, mount, t0, 9, &out).ok());
  ASSERT_EQ(out.returns, out.points.size());
  double max_true = 0.0;
  double max_start = 0.0;
  std::size_t off_start = 0;
  const Eigen::Isometry3d T_start = out.T_world_sensor[0];
  for (int ring = 0; ring < out.height; ++ring) {
    for (int k = 0; k < out.width; ++k) {
      const Eigen::Vector3d ps = PointVec(out.at(ring, k));
      const double e_true =
          room.SurfaceDistance(out.T_world_sensor[static_cast<std::size_t>(k)] * ps);
      const double e_start = room.SurfaceDistance(T_start * ps);
      max_true = std::max(max_true, e_true);
      max_start = std::max(max_start, e_start);
      off_start += e_start > 0.01 ? 1 : 0;
    }
  }
  EXPECT_LT(max_true, 3e-5) << mount.name;
  EXPECT_GT(max_start, min_max_error) << mount.name;
  EXPECT_GT(static_cast<double>(off_start),
            min_fraction_off * static_cast<double>(out.points.size()))
      << mount.name;
}

TEST_F(sim_pipeline_lidar, MotionDistortionStraightLine) {
  // 2 m/s along +x: the sensor moves 0.2 m during the sweep.
  const Trajectory traj = MakeTrajectory({{-3, 0}, {3, 0}, {3, 1}, {-3, 1}}, 2.0);
  SweepOutput out;
  const LidarMount mount = ExactMount(FrontLidarMount());
  ASSERT_TRUE(out.Allocate(mount.pattern).ok());
  ASSERT_TRUE(SimulateSweep(scene_, traj, mount, 0.0, 1, &out).ok());
  const Eigen::Vector3d moved =
      out.T_world_sensor[899].translation() - out.T_world_sensor[0].translation();
  EXPECT_NEAR((moved - Eigen::Vector3d(0.2 * 899.0 / 900.0, 0, 0)).norm(), 0.0, 1e-12);
  // Floor and side-wall points slide along their surfaces; the front wall's do not.
  CheckDistortion(scene_, room_, traj, mount, 0.0, 0.15, 0.1);
}

TEST_F(sim_pipeline_lidar, MotionDistortionTurningBothMounts) {
  // A square with 1 m corner radius at 1 m/s: t in [1, 1.1] s lies on the first arc, where the
  // base yaws at 1 rad/s (0.1 rad during the sweep).
  const Trajectory traj =
      MakeTrajectory({{-1.5, -1.5}, {1.5, -1.5}, {1.5, 1.5}, {-1.5, 1.5}}, 1.0, 1.0);
  ASSERT_NEAR(traj.AngularVelocityWorld(1.05).z(), 1.0, 1e-9);
  CheckDistortion(scene_, room_, traj, ExactMount(FrontLidarMount()), 1.0, 0.2, 0.3);
  CheckDistortion(scene_, room_, traj, ExactMount(BackLidarMount()), 1.0, 0.2, 0.3);
}

TEST_F(sim_pipeline_lidar, RangeLimits) {
  const Trajectory traj = MakeTrajectory({{-1, 0}, {1, 0}, {1, 1}, {-1, 1}}, 0.0);
  LidarMount mount = ExactMount(FrontLidarMount());
  mount.pattern.range_min_m = 1.0;
  mount.pattern.range_max_m = 3.0;
  SweepOutput out;
  ASSERT_TRUE(out.Allocate(mount.pattern).ok());
  ASSERT_TRUE(SimulateSweep(scene_, traj, mount, 0.0, 1, &out).ok());
  std::size_t returns = 0;
  std::size_t expected_returns = 0;
  for (int ring = 0; ring < out.height; ++ring) {
    for (int k = 0; k < out.width; ++k) {
      const LidarPoint& p = out.at(ring, k);
      const Eigen::Isometry3d& T = out.T_world_sensor[static_cast<std::size_t>(k)];
      const double r = RoomRange(room_, T.translation(),
                                 T.linear() * mount.pattern.DirectionSensor(ring, k).normalized());
      const bool in_range = r >= 1.0 + 1e-4 && r <= 3.0 - 1e-4;
      const bool edge = std::fabs(r - 1.0) < 1e-4 || std::fabs(r - 3.0) < 1e-4;
      if (std::isfinite(p.x)) {
        ++returns;
        const double range = PointVec(p).norm();
        EXPECT_GE(range, 1.0 - 1e-5);
        EXPECT_LE(range, 3.0 + 1e-5);
      }
      if (!edge) {
        EXPECT_EQ(std::isfinite(p.x), in_range) << r;
      }
      expected_returns += in_range ? 1 : 0;
    }
  }
  EXPECT_EQ(returns, out.returns);
  EXPECT_GT(expected_returns, 1000u);
  EXPECT_LT(returns, out.points.size());
}

// Surfaces closer than range_min block the beam (a blind zone): no return, and nothing behind them
// is seen through it.
TEST(sim_pipeline_lidar_range, MinRangeBlocksTheBeam) {
  Scene scene;
  // A 2 m thick block whose front face is 0.5 m ahead of the front sensor (at x = -0.4).
  ASSERT_TRUE(scene.AddBox(test::Pose(1.1, 0, 1.0), {2.0, 6.0, 2.0}).ok());
  ASSERT_TRUE(scene.Build().ok());
  const Trajectory traj = MakeTrajectory({{-1, 0}, {1, 0}, {1, 1}, {-1, 1}}, 0.0);
  LidarMount mount = ExactMount(FrontLidarMount());
  mount.pattern.range_min_m = 1.0;
  SweepOutput out;
  ASSERT_TRUE(out.Allocate(mount.pattern).ok());
  ASSERT_TRUE(SimulateSweep(scene, traj, mount, 0.0, 1, &out).ok());
  const Eigen::Isometry3d T = out.T_world_sensor[0];
  ASSERT_NEAR(T.translation().x(), -0.4, 1e-12);
  std::size_t blind = 0;
  for (int ring = 0; ring < out.height; ++ring) {
    for (int k = 0; k < out.width; ++k) {
      const LidarPoint& p = out.at(ring, k);
      const Eigen::Vector3d d = T.linear() * mount.pattern.DirectionSensor(ring, k).normalized();
      const double face = d.x() > 0.0 ? 0.5 / d.x() : std::numeric_limits<double>::infinity();
      const Eigen::Vector3d at = T.translation() + face * d;
      const bool hits_face = std::fabs(at.y()) < 3.0 && at.z() > 0.0 && at.z() < 2.0;
      if (hits_face && face < 1.0 - 1e-6) {
        EXPECT_TRUE(std::isnan(p.x)) << "ring " << ring << " step " << k << " range "
                                     << PointVec(p).norm();
        ++blind;
      }
      if (std::isfinite(p.x)) {
        EXPECT_NEAR((T * PointVec(p)).x(), 0.1, 1e-5);  // only the front face is ever seen
      }
    }
  }
  EXPECT_GT(blind, 1000u);
  EXPECT_GT(out.returns, 1000u);
}

class DemoLidar : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new Scene();
    ASSERT_TRUE(MakeDemoScene(scene_).ok());
    traj_ = new Trajectory();
    ASSERT_TRUE(Trajectory::Create(DemoPath(), *scene_->ground(), TrajectoryConfig{}, traj_).ok());
  }
  static void TearDownTestSuite() {
    delete scene_;
    delete traj_;
  }
  static Scene* scene_;
  static Trajectory* traj_;
};
Scene* DemoLidar::scene_ = nullptr;
Trajectory* DemoLidar::traj_ = nullptr;

using sim_pipeline_lidar_demo = DemoLidar;

TEST_F(sim_pipeline_lidar_demo, ParallelIsBitIdentical) {
  for (const LidarMount& mount : {FrontLidarMount(), BackLidarMount()}) {
    SweepOutput serial;
    ASSERT_TRUE(serial.Allocate(mount.pattern).ok());
    ASSERT_TRUE(SimulateSweep(*scene_, *traj_, mount, 3.7, 11, &serial).ok());
    EXPECT_GT(serial.returns, 5000u);
    EXPECT_LT(serial.returns, serial.points.size());
    for (const int threads : {1, 2, 3, 8}) {
      SweepOutput par;
      ASSERT_TRUE(par.Allocate(mount.pattern).ok());
      ASSERT_TRUE(SimulateSweepParallel(*scene_, *traj_, mount, 3.7, 11, threads, &par).ok());
      EXPECT_EQ(Differences(serial, par), 0u) << mount.name << " threads " << threads;
    }
  }
}

TEST_F(sim_pipeline_lidar_demo, DeterministicPerSeed) {
  const LidarMount mount = FrontLidarMount();
  SweepOutput a;
  SweepOutput b;
  ASSERT_TRUE(a.Allocate(mount.pattern).ok());
  ASSERT_TRUE(b.Allocate(mount.pattern).ok());
  ASSERT_TRUE(SimulateSweep(*scene_, *traj_, mount, 20.0, 5, &a).ok());
  ASSERT_TRUE(SimulateSweep(*scene_, *traj_, mount, 20.0, 5, &b).ok());
  EXPECT_EQ(Differences(a, b), 0u);
  ASSERT_TRUE(SimulateSweep(*scene_, *traj_, mount, 20.0, 6, &b).ok());
  // Another seed: different noise on (nearly) every return, different dropouts.
  EXPECT_GT(Differences(a, b), a.returns * 9 / 10);
}

TEST_F(sim_pipeline_lidar_demo, SimulateSweepDoesNotAllocate) {
  const LidarMount front = FrontLidarMount();
  const LidarMount back = BackLidarMount();
  SweepOutput a;
  SweepOutput b;
  ASSERT_TRUE(a.Allocate(front.pattern).ok());
  ASSERT_TRUE(b.Allocate(back.pattern).ok());
  voxtrav::test::AllocScope scope;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(SimulateSweep(*scene_, *traj_, front, 0.1 * i, 1, &a).ok());
    ASSERT_TRUE(SimulateSweep(*scene_, *traj_, back, 0.1 * i, 2, &b).ok());
  }
  // Errors do not allocate either.
  LidarMount bad = front;
  bad.pattern.beams = 16;
  EXPECT_EQ(SimulateSweep(*scene_, *traj_, bad, 0.0, 1, &a).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_GT(a.returns, 0u);
  EXPECT_GT(b.returns, 0u);
}

TEST_F(sim_pipeline_lidar_demo, RejectsBadArguments) {
  const LidarMount mount = FrontLidarMount();
  SweepOutput out;
  EXPECT_EQ(SimulateSweep(*scene_, *traj_, mount, 0.0, 1, &out).code(),
            StatusCode::kInvalidArgument);  // not allocated
  ASSERT_TRUE(out.Allocate(mount.pattern).ok());
  EXPECT_TRUE(out.SizedFor(mount.pattern));
  EXPECT_EQ(SimulateSweep(*scene_, *traj_, mount, 0.0, 1, nullptr).code(),
            StatusCode::kInvalidArgument);
  Scene unbuilt;
  ASSERT_TRUE(unbuilt.AddSphere(test::Pose(0, 0, 0), 1.0).ok());
  EXPECT_EQ(SimulateSweep(unbuilt, *traj_, mount, 0.0, 1, &out).code(),
            StatusCode::kInvalidArgument);
  LidarMount bad = mount;
  bad.pattern.rate_hz = 0.0;
  EXPECT_EQ(SimulateSweep(*scene_, *traj_, bad, 0.0, 1, &out).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(out.Allocate(bad.pattern).code(), StatusCode::kInvalidArgument);
  bad = mount;
  bad.T_base_sensor.translation().x() = NAN;
  EXPECT_EQ(SimulateSweep(*scene_, *traj_, bad, 0.0, 1, &out).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(SimulateSweepParallel(*scene_, *traj_, mount, 0.0, 1, 1000, &out).code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace voxtrav::sim
