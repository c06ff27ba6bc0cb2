// Window extraction: equals per-cell sampling by the documented convention, sorted, fast, and
// allocation-free.
#include "voxtrav/runtime/map/window.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "map_test_util.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/sim/lidar/demo_scene.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"

namespace voxtrav::map {
namespace {

class MapWindowTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new sim::Scene();
    ASSERT_TRUE(sim::MakeDemoScene(scene_).ok());
    traj_ = new sim::Trajectory();
    ASSERT_TRUE(
        sim::Trajectory::Create(sim::DemoPath(), *scene_->ground(), sim::TrajectoryConfig{}, traj_)
            .ok());
    map_ = new OccupancyMap();
    ASSERT_TRUE(map_->Plan(MapConfig{}).ok());
    const sim::LidarMount mounts[2] = {sim::FrontLidarMount(), sim::BackLidarMount()};
    sim::SweepOutput sweep;
    ASSERT_TRUE(sweep.Allocate(mounts[0].pattern).ok());
    std::vector<ScanRay> rays;
    for (double t = 8.0; t <= 12.0; t += 1.0) {
      for (int s = 0; s < 2; ++s) {
        ASSERT_TRUE(sim::SimulateSweep(*scene_, *traj_, mounts[s], t, 40 + s, &sweep).ok());
        rays.clear();
        test::AppendSweepRays(sweep, mounts[s], &rays);
        ASSERT_TRUE(
            map_->Integrate(rays.data(), rays.size(), traj_->T_world_base(t).translation()).ok());
      }
    }
  }
  static void TearDownTestSuite() {
    delete map_;
    delete traj_;
    delete scene_;
  }
  static sim::Scene* scene_;
  static sim::Trajectory* traj_;
  static OccupancyMap* map_;
};

sim::Scene* MapWindowTest::scene_ = nullptr;
sim::Trajectory* MapWindowTest::traj_ = nullptr;
OccupancyMap* MapWindowTest::map_ = nullptr;

TEST_F(MapWindowTest, EqualsPerCellSamplingAndIsSorted) {
  WindowExtractor w;
  ASSERT_TRUE(w.Plan().ok());
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> yaw(-3.2, 3.2), jitter(-0.3, 0.3);
  for (int n = 0; n < 8; ++n) {
    const double t = 9.0 + 0.4 * n;
    const Eigen::Vector3d base = traj_->T_world_base(t).translation() +
                                 Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng));
    const double psi = n == 0 ? 0.0 : yaw(rng);
    ASSERT_TRUE(w.Extract(*map_, base, psi).ok());
    std::vector<std::uint32_t> expected;
    for (int i = 0; i < kWindowNx; ++i) {
      for (int j = 0; j < kWindowNy; ++j) {
        for (int k = 0; k < kWindowNz; ++k) {
          const VoxelKey v = WindowCellVoxel(map_->resolution(), base, psi, i, j, k);
          if (map_->State(v) == VoxelState::kOccupied) {
            expected.push_back(PackWindowCoord(static_cast<std::uint32_t>(i),
                                               static_cast<std::uint32_t>(j),
                                               static_cast<std::uint32_t>(k)));
          }
        }
      }
    }
    ASSERT_GT(expected.size(), 2000u);
    ASSERT_EQ(w.size(), expected.size()) << "yaw " << psi;
    EXPECT_TRUE(std::equal(expected.begin(), expected.end(), w.data()));
    for (std::size_t i = 1; i < w.size(); ++i) ASSERT_LT(w.data()[i - 1], w.data()[i]);
  }
}

TEST_F(MapWindowTest, ConventionIsTheRotatedCellCentre) {
  // Yaw 0 at a base exactly on a voxel corner: cell (i, j, k) samples voxel base + (i-40, j-40,
  // k-20). Yaw 90 deg: forward is world +y, left is world -x.
  const double r = 0.1;
  const Eigen::Vector3d base(1.0, 2.0, 0.5);
  VoxelKey v = WindowCellVoxel(r, base, 0.0, 0, 0, 0);
  EXPECT_EQ(v, (VoxelKey{10 - 40, 20 - 40, 5 - 20}));
  v = WindowCellVoxel(r, base, 0.0, 79, 79, 39);
  EXPECT_EQ(v, (VoxelKey{10 + 39, 20 + 39, 5 + 19}));
  const double quarter = std::acos(0.0);
  v = WindowCellVoxel(r, base, quarter, 45, 40, 20);  // centre 5.5 voxels ahead, 0.5 left
  EXPECT_EQ(v, (VoxelKey{10 - 1, 20 + 5, 5}));
  EXPECT_EQ(WindowI(PackWindowCoord(79, 3, 39)), 79u);
  EXPECT_EQ(WindowJ(PackWindowCoord(79, 3, 39)), 3u);
  EXPECT_EQ(WindowK(PackWindowCoord(79, 3, 39)), 39u);
}

TEST_F(MapWindowTest, FastAndAllocationFree) {
  WindowExtractor w;
  ASSERT_TRUE(w.Plan().ok());
  const Eigen::Vector3d base = traj_->T_world_base(11.0).translation();
  std::vector<double> ms;
  ms.reserve(50);
  {
    voxtrav::test::AllocScope scope;
    for (int n = 0; n < 50; ++n) {
      const auto a = std::chrono::steady_clock::now();
      const Status st = w.Extract(*map_, base, 0.01 * n);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
      ASSERT_TRUE(st.ok());
    }
    EXPECT_EQ(scope.allocations(), 0u);
  }
  std::sort(ms.begin(), ms.end());
  std::printf("window extract: %zu occupied cells, min %.3f ms, median %.3f ms\n", w.size(), ms[0],
              ms[ms.size() / 2]);
  EXPECT_GT(w.size(), 2000u);
  // The minimum is robust to other load on the machine; the goal is < 0.5 ms.
  EXPECT_LT(ms[0], 0.5);
}

TEST_F(MapWindowTest, RejectsBadInput) {
  WindowExtractor w;
  EXPECT_EQ(w.Extract(*map_, Eigen::Vector3d::Zero(), 0).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(w.Plan().ok());
  EXPECT_EQ(w.Extract(*map_, Eigen::Vector3d(NAN, 0, 0), 0).code(), StatusCode::kInvalidArgument);
  OccupancyMap unplanned;
  EXPECT_EQ(w.Extract(unplanned, Eigen::Vector3d::Zero(), 0).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace voxtrav::map
