// Helpers for the walking scenarios (scenario_test.cpp, soak_test.cpp): simulated sweeps into the
// map, a 100 m corridor, and the fixed-memory walk check.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "map_test_util.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/runtime/map/window.hpp"
#include "voxtrav/sim/heightfield.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"

namespace voxtrav::map::test {

inline double RssMb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0.0;
}

inline sim::Heightfield FlatGround(double x0, double y0, double x1, double y1) {
  sim::Heightfield h;
  EXPECT_TRUE(sim::Heightfield::Sample(
                  x0, y0, x1, y1, 0.5, [](double, double) { return 0.0; }, &h)
                  .ok());
  return h;
}

// Integrates one sweep of `mount` at t (per-point origins).
inline void IntegrateSweep(const sim::Scene& scene, const sim::Trajectory& traj,
                           const sim::LidarMount& mount, double t, std::uint64_t seed,
                           sim::SweepOutput* sweep, std::vector<ScanRay>* rays, OccupancyMap* map) {
  ASSERT_TRUE(sim::SimulateSweep(scene, traj, mount, t, seed, sweep).ok());
  rays->clear();
  test::AppendSweepRays(*sweep, mount, rays);
  const Status st = map->Integrate(rays->data(), rays->size(), traj.T_world_base(t).translation());
  ASSERT_TRUE(st.ok()) << st.message();
}

// A 100 m corridor of boxes on flat ground; the robot walks it and back on a loop.
struct LongWalk {
  sim::Scene scene;
  sim::Trajectory traj;
};

inline void MakeLongWalk(double speed, LongWalk* w) {
  ASSERT_TRUE(w->scene.SetGround(FlatGround(-15, -15, 115, 15)).ok());
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> ux(-5.0, 105.0), uy(-8.0, 8.0), us(0.3, 2.0);
  for (int i = 0; i < 300; ++i) {
    const double y = uy(rng);
    if (y > -4.5 && y < 1.5) continue;  // keep the path clear
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    const double h = us(rng);
    T.translation() = Eigen::Vector3d(ux(rng), y, h / 2);
    ASSERT_TRUE(w->scene.AddBox(T, Eigen::Vector3d(us(rng), us(rng), h)).ok());
  }
  ASSERT_TRUE(w->scene.Build().ok());
  sim::TrajectoryConfig tc;
  tc.speed_mps = speed;
  // A thin loop: out along y = 0, back along y = -3 (clear of boxes too).
  const Status st = sim::Trajectory::Create({{0.0, 0.0}, {100.0, 0.0}, {100.0, -3.0}, {0.0, -3.0}},
                                            *w->scene.ground(), tc, &w->traj);
  ASSERT_TRUE(st.ok()) << st.message();
}

// Walks `scans` scans at `speed` with both domes (pattern reduced by `azimuth_steps`), checking
// that memory stays fixed; returns the bricks evicted.
inline std::uint64_t WalkAndCheckMemory(int scans, double speed, int azimuth_steps,
                                        std::size_t budget) {
  LongWalk w;
  MakeLongWalk(speed, &w);
  sim::LidarMount mounts[2] = {sim::FrontLidarMount(), sim::BackLidarMount()};
  for (sim::LidarMount& m : mounts) m.pattern.azimuth_steps = azimuth_steps;
  sim::SweepOutput sweep;
  EXPECT_TRUE(sweep.Allocate(mounts[0].pattern).ok());
  MapConfig c;
  c.memory_budget_bytes = budget;
  c.max_rays_per_scan = mounts[0].pattern.rays_per_sweep();
  OccupancyMap map;
  EXPECT_TRUE(map.Plan(c).ok());
  WindowExtractor window;
  EXPECT_TRUE(window.Plan().ok());
  std::vector<ScanRay> rays;
  rays.reserve(mounts[0].pattern.rays_per_sweep());
  const std::size_t planned_bytes = map.memory_bytes();
  const double rss_start = RssMb();
  double rss_after_warmup = 0;
  for (int s = 0; s < scans; ++s) {
    const double t = 0.1 * s;
    for (int m = 0; m < 2; ++m) {
      IntegrateSweep(w.scene, w.traj, mounts[m], t, 3000 + static_cast<std::uint64_t>(s) * 2 + m,
                     &sweep, &rays, &map);
    }
    EXPECT_LE(map.bricks_used(), map.brick_capacity());
    if (s == 10) rss_after_warmup = RssMb();
  }
  const double rss_end = RssMb();
  const Eigen::Vector3d end = w.traj.T_world_base(0.1 * (scans - 1)).translation();
  std::printf(
      "walk: %d scans to x = %.1f m; map %.1f MB fixed; RSS %.1f -> %.1f -> %.1f MB; "
      "%zu / %zu bricks; %llu evicted, %llu dropped\n",
      scans, end.x(), static_cast<double>(planned_bytes) / (1 << 20), rss_start, rss_after_warmup,
      rss_end, map.bricks_used(), map.brick_capacity(),
      static_cast<unsigned long long>(map.counters().bricks_evicted),
      static_cast<unsigned long long>(map.counters().bricks_dropped));
  EXPECT_EQ(map.memory_bytes(), planned_bytes);
  EXPECT_LT(planned_bytes, budget + 1);
  EXPECT_LT(rss_end - rss_after_warmup, 2.0) << "RSS grew during the walk";
  EXPECT_EQ(map.counters().bricks_dropped, 0u);
  // The map around the robot is intact at the end: the ground under the window is there.
  EXPECT_TRUE(window.Extract(map, end, 0.0).ok());
  EXPECT_GT(window.size(), 3000u);
  return map.counters().bricks_evicted;
}

}  // namespace voxtrav::map::test
