// sim::LidarWindowSampler (sim_pipeline/include/voxtrav/sim/inputs/lidar_window.hpp): the window a
// robot's LiDARs and the runtime map hold on arriving at a pose. Scene: flat ground (z = 0) with a
// 2 m wall across the robot's heading (x = 2.4 .. 2.6 m) and a 0.3 m box beside it; the robot
// arrives at the origin heading +x. The checks read the window cells back as map voxels through
// map::WindowCellVoxel, the runtime's window convention.
#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <memory>
#include <set>
#include <tuple>
#include <vector>

#include "voxtrav/runtime/map/window.hpp"
#include "voxtrav/sim/inputs/lidar_window.hpp"

namespace {

using voxtrav::Status;
using voxtrav::sim::LidarWindowConfig;
using voxtrav::sim::LidarWindowSampler;
namespace labels = voxtrav::sim::labels;

constexpr double kRes = 0.1;
const Eigen::Vector3d kBase(0.0, 0.0, 0.55);  // the base at its standing height over z = 0

labels::TerrainScene WallScene(bool with_wall = true) {
  labels::TerrainScene scene;
  std::vector<double> zero(201 * 201, 0.0);
  EXPECT_TRUE(voxtrav::sim::Heightfield::Create(-10.0, -10.0, 0.1, 201, 201, zero, &scene.ground).ok());
  labels::Primitive wall;
  wall.T_world_prim.translation() = Eigen::Vector3d(2.5, 0.0, 1.0);
  wall.size = Eigen::Vector3d(0.2, 6.0, 2.0);
  labels::Primitive box;
  box.T_world_prim.translation() = Eigen::Vector3d(1.0, 1.5, 0.15);
  box.size = Eigen::Vector3d(0.6, 0.6, 0.3);
  scene.primitives = {box};
  if (with_wall) scene.primitives.push_back(wall);
  scene.size_x = scene.size_y = 20.0;
  return scene;
}

using Voxel = std::tuple<int, int, int>;

std::set<Voxel> Voxels(const std::vector<std::uint32_t>& cells, double yaw = 0.0) {
  std::set<Voxel> out;
  for (const std::uint32_t c : cells) {
    const auto v = voxtrav::map::WindowCellVoxel(
        kRes, kBase, yaw, static_cast<int>(voxtrav::map::WindowI(c)),
        static_cast<int>(voxtrav::map::WindowJ(c)), static_cast<int>(voxtrav::map::WindowK(c)));
    out.insert({v.x, v.y, v.z});
  }
  return out;
}

std::unique_ptr<LidarWindowSampler> Make(int sweeps = 5, bool with_wall = true) {
  LidarWindowConfig config;
  config.sweeps = sweeps;
  std::unique_ptr<LidarWindowSampler> s;
  const Status st = LidarWindowSampler::Create(WallScene(with_wall), config, &s);
  EXPECT_TRUE(st.ok()) << st.message();
  return s;
}

// Voxels of the ground (the layers at z = -0.1 .. 0.1 m) with x in [x0, x1) and |y| <= 2 m.
int GroundVoxels(const std::set<Voxel>& v, double x0, double x1) {
  int n = 0;
  for (const auto& [x, y, z] : v) {
    n += (z == -1 || z == 0) && x >= std::lround(x0 / kRes) && x < std::lround(x1 / kRes) &&
         std::abs(y) <= 20;
  }
  return n;
}

TEST(LidarWindow, SeesTheGroundAndTheWallNotWhatTheWallHides) {
  auto s = Make();
  std::vector<std::uint32_t> cells;
  const Status st = s->Sample(kBase, 0.0, 1, &cells);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(s->last_rays(), 5u * 2u * 32u * 900u);  // every ray of 5 sweeps of both domes
  EXPECT_EQ(s->last_bricks_dropped(), 0u);
  const std::set<Voxel> v = Voxels(cells);
  EXPECT_EQ(v.size(), cells.size());
  // The open ground in front of the wall is seen; behind the 2 m wall (the window reaches 4 m)
  // nothing of the ground is: the domes at 0.65 m cannot look over it.
  const int front = GroundVoxels(v, 0.5, 2.3), behind = GroundVoxels(v, 2.7, 4.0);
  std::printf("ground voxels in front of the wall %d, behind it %d; %zu cells\n", front, behind,
              cells.size());
  EXPECT_GT(front, 400);  // of 2 x 18 x 41 voxels
  EXPECT_EQ(behind, 0);
  // Control: without the wall, the same ground is seen.
  std::vector<std::uint32_t> open;
  ASSERT_TRUE(Make(5, false)->Sample(kBase, 0.0, 1, &open).ok());
  EXPECT_GT(GroundVoxels(Voxels(open), 2.7, 4.0), 200);
  // The wall's face towards the robot (x = 2.4 m: voxel 23) and the box's top (z = 0.3: voxel 2
  // or 3) are in the map.
  int wall = 0, box_top = 0;
  for (const auto& [x, y, z] : v) {
    wall += x == 23 && z >= 2 && z < 15;
    box_top += x >= 8 && x < 12 && y >= 13 && y < 17 && (z == 2 || z == 3);
  }
  EXPECT_GT(wall, 200);
  EXPECT_GT(box_top, 4);
}

TEST(LidarWindow, TheSameSeedTheSameCellsAnotherSeedOtherNoise) {
  auto s = Make();
  std::vector<std::uint32_t> a, b, c;
  ASSERT_TRUE(s->Sample(kBase, 0.3, 7, &a).ok());
  ASSERT_TRUE(s->Sample(kBase, 0.3, 8, &c).ok());
  ASSERT_TRUE(s->Sample(kBase, 0.3, 7, &b).ok());  // after another pose: the map starts empty
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // A second sampler (another map, the same thread count) gives the same cells.
  auto t = Make();
  std::vector<std::uint32_t> d;
  ASSERT_TRUE(t->Sample(kBase, 0.3, 7, &d).ok());
  EXPECT_EQ(a, d);
}

TEST(LidarWindow, MoreSweepsSeeMore) {
  std::vector<std::uint32_t> one, five;
  ASSERT_TRUE(Make(1)->Sample(kBase, 0.0, 1, &one).ok());
  ASSERT_TRUE(Make(5)->Sample(kBase, 0.0, 1, &five).ok());
  EXPECT_GT(five.size(), one.size() + one.size() / 10);
}

TEST(LidarWindow, RefusesBadSettingsAndPoses) {
  std::unique_ptr<LidarWindowSampler> s;
  LidarWindowConfig config;
  config.sweeps = 0;
  EXPECT_EQ(LidarWindowSampler::Create(WallScene(), config, &s).code(),
            voxtrav::StatusCode::kInvalidArgument);
  config.sweeps = 5;
  config.approach_speed_mps = 0.0;
  EXPECT_EQ(LidarWindowSampler::Create(WallScene(), config, &s).code(),
            voxtrav::StatusCode::kInvalidArgument);
  auto ok = Make();
  std::vector<std::uint32_t> cells;
  EXPECT_EQ(ok->Sample(Eigen::Vector3d(0.0, NAN, 0.5), 0.0, 1, &cells).code(),
            voxtrav::StatusCode::kInvalidArgument);
  EXPECT_EQ(ok->Sample(kBase, INFINITY, 1, &cells).code(), voxtrav::StatusCode::kInvalidArgument);
}

}  // namespace
