// Simulated scenarios: free space under the demo table, a person walking through, memory over a
// long walk (short here; 1,000 scans over 100 m in runtime_map_soak_test), re-centring.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "map_test_util.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/runtime/map/window.hpp"
#include "voxtrav/sim/heightfield.hpp"
#include "voxtrav/sim/lidar/demo_scene.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"
#include "walk_util.hpp"

namespace voxtrav::map {
namespace {

using Key = std::tuple<std::int32_t, std::int32_t, std::int32_t>;
using test::FlatGround;
using test::IntegrateSweep;
using test::WalkAndCheckMemory;

TEST(MapScenario, FreeUnderTableStaysFreeTabletopStaysOccupied) {
  sim::Scene scene;
  ASSERT_TRUE(sim::MakeDemoScene(&scene).ok());
  sim::Trajectory traj;
  ASSERT_TRUE(
      sim::Trajectory::Create(sim::DemoPath(), *scene.ground(), sim::TrajectoryConfig{}, &traj)
          .ok());
  const sim::LidarMount mounts[2] = {sim::FrontLidarMount(), sim::BackLidarMount()};
  sim::SweepOutput sweep;
  ASSERT_TRUE(sweep.Allocate(mounts[0].pattern).ok());
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(MapConfig{}).ok());
  std::vector<ScanRay> rays;

  namespace d = sim::demo;
  const double r = map.resolution();
  // Inside the legs, with a margin; under: 0.2 .. 0.8 m; top: the voxel layer of the top slab.
  const int x0 = static_cast<int>(std::ceil((d::kTableCenterX - d::kTableLength / 2 + 0.15) / r));
  const int x1 =
      static_cast<int>(std::floor((d::kTableCenterX + d::kTableLength / 2 - 0.15) / r)) - 1;
  const int y0 = static_cast<int>(std::ceil((d::kTableCenterY - d::kTableWidth / 2 + 0.12) / r));
  const int y1 =
      static_cast<int>(std::floor((d::kTableCenterY + d::kTableWidth / 2 - 0.12) / r)) - 1;
  const int top_z = static_cast<int>(std::floor((d::kTableTopZ - d::kTableTopThickness / 2) / r));

  int poses_checked = 0;
  bool established = false;
  // Poses approaching, under and past the table (the path runs along y = 0 at 1 m/s).
  for (double t = 7.0; t <= 14.0; t += 1.0) {
    for (int s = 0; s < 2; ++s) {
      IntegrateSweep(scene, traj, mounts[s], t, 500 + static_cast<std::uint64_t>(t * 10) + s,
                     &sweep, &rays, &map);
    }
    int under_known = 0, under_occupied = 0, under_total = 0;
    int top_known = 0, top_occupied = 0, top_total = 0;
    for (int x = x0; x <= x1; ++x) {
      for (int y = y0; y <= y1; ++y) {
        for (int z = 2; z <= 7; ++z) {
          const VoxelState st = map.State({x, y, z});
          ++under_total;
          under_known += st != VoxelState::kUnknown;
          under_occupied += st == VoxelState::kOccupied;
        }
        const VoxelState st = map.State({x, y, top_z});
        ++top_total;
        top_known += st != VoxelState::kUnknown;
        top_occupied += st == VoxelState::kOccupied;
      }
    }
    std::printf("t=%.0f under: %d/%d known, %d occupied; top: %d/%d known, %d occupied\n", t,
                under_known, under_total, under_occupied, top_known, top_total, top_occupied);
    EXPECT_EQ(under_occupied, 0) << "t=" << t;
    // Once the tabletop is fully occupied (seen from close by), it stays so (a few grazing rays
    // may flip single voxels, hence 95 %) while the space under it stays observed and free.
    if (established || top_occupied == top_total) {
      established = true;
      ++poses_checked;
      EXPECT_GT(under_known, under_total * 8 / 10) << "t=" << t;
      EXPECT_GE(top_occupied * 100, top_total * 95) << "t=" << t;
    }
  }
  EXPECT_GE(poses_checked, 5);
}

// A static robot at the origin looking along +x; a person (0.4 x 0.4 x 1.7 m box) walks across
// at x = 3 m from y = -3 to +3 m at 1.5 m/s; a wall at x = 8 m gives the rays behind a return.
TEST(MapScenario, PersonWalkingThroughClearsWithinAFewScans) {
  const sim::Heightfield ground = FlatGround(-10, -10, 10, 10);
  sim::Trajectory traj;
  sim::TrajectoryConfig tc;
  tc.speed_mps = 0.0;
  ASSERT_TRUE(
      sim::Trajectory::Create({{0.0, 0.0}, {5.0, 0.0}, {5.0, -3.0}, {0.0, -3.0}}, ground, tc, &traj)
          .ok());
  const sim::LidarMount mount = sim::FrontLidarMount();
  sim::SweepOutput sweep;
  ASSERT_TRUE(sweep.Allocate(mount.pattern).ok());
  MapConfig c;
  c.max_rays_per_scan = mount.pattern.rays_per_sweep();
  // Beams that hit the person's upper body see only sky once it has gone: without no-return
  // clearing nothing would ever clear those voxels (OctoMap ignores such beams too).
  c.no_return_clear_range_m = 5.0;
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(c).ok());
  std::vector<ScanRay> rays;
  const double r = map.resolution();

  auto make_scene = [&](bool with_person, double py, sim::Scene* scene) {
    ASSERT_TRUE(scene->SetGround(ground).ok());
    Eigen::Isometry3d wall = Eigen::Isometry3d::Identity();
    wall.translation() = Eigen::Vector3d(8.0, 0.0, 1.5);
    ASSERT_TRUE(scene->AddBox(wall, Eigen::Vector3d(0.2, 16.0, 3.0)).ok());
    if (with_person) {
      Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
      p.translation() = Eigen::Vector3d(3.0, py, 0.85);
      ASSERT_TRUE(scene->AddBox(p, Eigen::Vector3d(0.4, 0.4, 1.7)).ok());
    }
    ASSERT_TRUE(scene->Build().ok());
  };
  // Occupied voxels in the person's corridor (x 2.7 .. 3.3, z 0.3 .. 1.5); the largest |y - py|.
  auto corridor = [&](double py, double* farthest) {
    int n = 0;
    *farthest = 0.0;
    for (int x = static_cast<int>(std::floor(2.7 / r)); x <= static_cast<int>(std::floor(3.3 / r));
         ++x) {
      for (int y = static_cast<int>(std::floor(-4.0 / r));
           y <= static_cast<int>(std::floor(4.0 / r)); ++y) {
        for (int z = 3; z <= 14; ++z) {
          if (map.State({x, y, z}) != VoxelState::kOccupied) continue;
          ++n;
          *farthest = std::max(*farthest, std::fabs((y + 0.5) * r - py));
        }
      }
    }
    return n;
  };

  int scan = 0;
  int max_seen = 0;
  double trail_max = 0;
  for (double py = -3.0; py <= 3.0; py += 0.15, ++scan) {
    sim::Scene scene;
    make_scene(true, py, &scene);
    IntegrateSweep(scene, traj, mount, 0.1 * scan, 900 + static_cast<std::uint64_t>(scan), &sweep,
                   &rays, &map);
    double farthest = 0;
    const int n = corridor(py, &farthest);
    max_seen = std::max(max_seen, n);
    // The trail behind the person: a voxel hit in k consecutive scans needs about 2k misses
    // (OctoMap's hit 0.85 / miss -0.41), and the body covers a voxel for about 3 scans, so
    // nothing may stay occupied more than 9 scans (1.35 m) + half a body (0.2 m) behind.
    trail_max = std::max(trail_max, farthest);
    if (scan >= 10) {
      EXPECT_LE(farthest, 0.2 + 9 * 0.15) << "scan " << scan << " py " << py;
    }
  }
  std::printf("person: trail up to %.2f m behind the body centre\n", trail_max);
  EXPECT_GT(max_seen, 20);
  // The person has left: the corridor is clear within a few scans.
  int scans_to_clear = -1;
  for (int k = 1; k <= 10; ++k, ++scan) {
    sim::Scene scene;
    make_scene(false, 0, &scene);
    IntegrateSweep(scene, traj, mount, 0.1 * scan, 900 + static_cast<std::uint64_t>(scan), &sweep,
                   &rays, &map);
    double farthest = 0;
    if (corridor(0, &farthest) == 0) {
      scans_to_clear = k;
      break;
    }
  }
  std::printf("person: up to %d occupied voxels; corridor clear %d scans after leaving\n", max_seen,
              scans_to_clear);
  EXPECT_GE(scans_to_clear, 1);
  EXPECT_LE(scans_to_clear, 4);
}

TEST(MapScenario, MemoryFlatOverALongWalkShort) {
  // 100 scans at 10 m/s = 100 m, reduced azimuth resolution, a small budget so eviction runs.
  const std::uint64_t evicted = WalkAndCheckMemory(100, 10.0, 300, std::size_t{16} << 20);
  EXPECT_GT(evicted, 0u);
}

TEST(MapScenario, RecenterKeepsTheVoxelsThatStay) {
  MapConfig c;
  c.memory_budget_bytes = std::size_t{24} << 20;
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(c).ok());
  std::mt19937_64 rng(17);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> len(0.5, 9.0);
  // Scans at A = (0, 0) and B = (12, 0).
  for (double cx : {0.0, 12.0}) {
    std::vector<ScanRay> rays;
    for (int i = 0; i < 20000; ++i) {
      Eigen::Vector3d d(n01(rng), n01(rng), 0.3 * n01(rng));
      d.normalize();
      const Eigen::Vector3d e = Eigen::Vector3d(cx, 0, 0.5) + d * len(rng);
      rays.push_back(ScanRay{static_cast<float>(cx), 0.0f, 0.5f, static_cast<float>(e.x()),
                             static_cast<float>(e.y()), static_cast<float>(e.z()), 0});
    }
    ASSERT_TRUE(map.Integrate(rays.data(), rays.size(), Eigen::Vector3d(cx, 0, 0.5)).ok());
  }
  std::map<Key, std::int16_t> before;
  map.ForEachKnownVoxel([&](const VoxelKey& k, std::int16_t v) { before[Key(k.x, k.y, k.z)] = v; });
  const std::size_t used = map.bricks_used();
  ASSERT_GT(used, 1000u);
  // Re-centre on B, freeing half of the used bricks: the half farthest from B goes.
  const Eigen::Vector3d b(12, 0, 0.5);
  const std::size_t free_before = map.brick_capacity() - used;
  const std::size_t evicted = map.Recenter(b, free_before + used / 2);
  EXPECT_EQ(evicted, used / 2);
  EXPECT_EQ(map.bricks_used(), used - used / 2);
  EXPECT_EQ(map.counters().bricks_evicted, evicted);
  std::map<Key, std::int16_t> after;
  map.ForEachKnownVoxel([&](const VoxelKey& k, std::int16_t v) { after[Key(k.x, k.y, k.z)] = v; });
  // Every voxel that stayed is unchanged; the kept region is nearer to B than the dropped one.
  double kept_max = 0, dropped_min = 1e9;
  const double brick = 8 * map.resolution();
  auto brick_dist = [&](const Key& k) {
    const Eigen::Vector3d cb((std::floor(std::get<0>(k) / 8.0) + 0.5) * brick,
                             (std::floor(std::get<1>(k) / 8.0) + 0.5) * brick,
                             (std::floor(std::get<2>(k) / 8.0) + 0.5) * brick);
    return (cb - b).norm();
  };
  for (const auto& [k, v] : before) {
    auto it = after.find(k);
    if (it == after.end()) {
      dropped_min = std::min(dropped_min, brick_dist(k));
    } else {
      EXPECT_EQ(it->second, v);
      kept_max = std::max(kept_max, brick_dist(k));
    }
  }
  for (const auto& [k, v] : after) EXPECT_TRUE(before.count(k));
  EXPECT_LE(kept_max, dropped_min + 1e-9);
  // Everything within 5 m of B stayed.
  for (const auto& [k, v] : before) {
    if (brick_dist(k) < 5.0) {
      EXPECT_TRUE(after.count(k));
    }
  }
}

}  // namespace
}  // namespace voxtrav::map
