// Start poses: the URDF's collision bodies through urdfdom, support voxels, terrain-aligned
// placement for 36 headings, and the spawn check under tables and inside objects.
#include <gtest/gtest.h>

#include <cmath>

#include "voxtrav/sim/labels/mujoco_backend.hpp"
#include "voxtrav/sim/labels/start_poses.hpp"

namespace vl = voxtrav::sim::labels;

namespace {

vl::RobotBodies Robot() {
  const vl::PolicySpec spec = vl::PolicySpec::AnymalCFlat();
  vl::RobotBodies r;
  const voxtrav::Status st =
      vl::LoadRobotBodies(vl::DefaultAssetDir() + "/anymal_c/anymal_c.urdf", spec.joints, spec.default_angles, &r);
  EXPECT_TRUE(st.ok()) << st.message();
  return r;
}

vl::TerrainScene Ground(double slope_x) {
  vl::TerrainScene s;
  EXPECT_TRUE(voxtrav::sim::Heightfield::Sample(-3, -3, 3, 3, 0.1, [slope_x](double x, double) { return slope_x * x; }, &s.ground).ok());
  return s;
}

vl::Primitive Box(const Eigen::Vector3d& c, const Eigen::Vector3d& size) {
  vl::Primitive p;
  p.shape = vl::Shape::kBox;
  p.T_world_prim.translation() = c;
  p.size = size;
  return p;
}

}  // namespace

TEST(sim_pipeline_labels_start_poses, UrdfBodiesMatchTheMujocoModel) {
  const vl::RobotBodies r = Robot();
  EXPECT_EQ(r.bodies.size(), 13u);
  EXPECT_EQ(r.feet.size(), 4u);
  std::unique_ptr<vl::MujocoEvaluator> ev;
  ASSERT_TRUE(vl::MujocoEvaluator::Load(vl::PolicySpec::AnymalCFlat(), vl::TrialConfig(), &ev).ok());
  std::printf("base height: urdf %.4f m, mjcf %.4f m\n", r.base_height, ev->nominal_base_height());
  EXPECT_NEAR(r.base_height, ev->nominal_base_height(), 0.02);
  // Feet: front ahead, left on +y.
  int front_left = 0;
  for (const auto& f : r.feet) front_left += f.x() > 0.2 && f.y() > 0.1;
  EXPECT_EQ(front_left, 1);
}

TEST(sim_pipeline_labels_start_poses, FlatGroundEveryHeadingIsValid) {
  const vl::RobotBodies robot = Robot();
  vl::TerrainScene t = Ground(0.0);
  vl::VoxelGrid g;
  ASSERT_TRUE(vl::Voxelize(t, vl::VoxelizeOptions(), &g).ok());
  vl::StartPoseOptions o;
  const auto support = vl::FindSupportVoxels(g, o);
  EXPECT_EQ(support.size(), static_cast<std::size_t>(g.nx * g.ny));
  o.stride = 4;
  EXPECT_EQ(vl::FindSupportVoxels(g, o).size(), static_cast<std::size_t>(((g.nx + 3) / 4) * ((g.ny + 3) / 4)));
  voxtrav::sim::Scene scene;
  ASSERT_TRUE(t.BuildRaycastScene(&scene).ok());
  for (int h = 0; h < o.headings; ++h) {
    vl::StartPose p;
    const vl::PoseReject rj = vl::PlacePose(t, scene, robot, Eigen::Vector3d(0.05, 0.05, 0.0), 2 * M_PI * h / 36, o, &p);
    ASSERT_EQ(rj, vl::PoseReject::kNone) << vl::PoseRejectName(rj) << " heading " << h;
    EXPECT_NEAR(p.position.z(), robot.base_height, 1e-6);
    EXPECT_NEAR(p.pitch, 0.0, 1e-9);
    EXPECT_NEAR(p.roll, 0.0, 1e-9);
  }
}

TEST(sim_pipeline_labels_start_poses, AlignsToSlope) {
  const vl::RobotBodies robot = Robot();
  vl::TerrainScene t = Ground(0.3);  // rising along +x
  voxtrav::sim::Scene scene;
  ASSERT_TRUE(t.BuildRaycastScene(&scene).ok());
  vl::StartPoseOptions o;
  vl::StartPose up, side;
  ASSERT_EQ(vl::PlacePose(t, scene, robot, Eigen::Vector3d(0, 0, 0), 0.0, o, &up), vl::PoseReject::kNone);
  EXPECT_NEAR(up.pitch, -std::atan(0.3), 1e-6);  // nose up
  EXPECT_NEAR(up.roll, 0.0, 1e-6);
  ASSERT_EQ(vl::PlacePose(t, scene, robot, Eigen::Vector3d(0, 0, 0), M_PI / 2, o, &side), vl::PoseReject::kNone);
  EXPECT_NEAR(side.pitch, 0.0, 1e-6);
  EXPECT_NEAR(side.roll, -std::atan(0.3), 1e-6);  // facing +y, the ground falls to the left (+x is right)
  o.max_tilt = 0.2;
  EXPECT_EQ(vl::PlacePose(t, scene, robot, Eigen::Vector3d(0, 0, 0), 0.0, o, &up), vl::PoseReject::kTilt);
}

TEST(sim_pipeline_labels_start_poses, SpawnCheckUnderTablesAndInsideObjects) {
  const vl::RobotBodies robot = Robot();
  vl::StartPoseOptions o;
  for (double top : {0.45, 1.0}) {
    vl::TerrainScene t = Ground(0.0);
    t.primitives.push_back(Box({0, 0, top + 0.025}, {1.5, 1.0, 0.05}));
    voxtrav::sim::Scene scene;
    ASSERT_TRUE(t.BuildRaycastScene(&scene).ok());
    vl::StartPose p;
    const vl::PoseReject r = vl::PlacePose(t, scene, robot, Eigen::Vector3d(0, 0, 0), 0.0, o, &p);
    EXPECT_EQ(r, top < 0.7 ? vl::PoseReject::kSpawnCollision : vl::PoseReject::kNone) << top;
  }
  // A slab lower than the foot search (0.5 m): the feet stay on the floor under it, the body
  // collides. Foot rays from above the slab's top would have placed the pose on the slab.
  for (double underside : {0.25, 0.38}) {
    vl::TerrainScene t = Ground(0.0);
    t.primitives.push_back(Box({0, 0, underside + 0.05}, {3.0, 3.0, 0.1}));
    voxtrav::sim::Scene scene;
    ASSERT_TRUE(t.BuildRaycastScene(&scene).ok());
    vl::StartPose p;
    EXPECT_EQ(vl::PlacePose(t, scene, robot, Eigen::Vector3d(0, 0, 0), 0.0, o, &p), vl::PoseReject::kSpawnCollision)
        << underside << ": placed at z " << p.position.z();
    vl::VoxelGrid g;
    ASSERT_TRUE(vl::Voxelize(t, vl::VoxelizeOptions(), &g).ok());
    const vl::GridPlacer placer(g);
    // The floor's support voxel in the column of (0.05, 0.05) (the slab's top is another one).
    Eigen::Vector3d floor_top(0, 0, 1e9);
    for (const vl::SupportVoxel& v : vl::FindSupportVoxels(g, o)) {
      const Eigen::Vector3d c = g.Center(v.ix, v.iy, v.iz);
      if (std::abs(c.x() - 0.05) < 0.01 && std::abs(c.y() - 0.05) < 0.01 && c.z() < floor_top.z()) {
        floor_top = c + Eigen::Vector3d(0, 0, 0.5 * g.resolution);
      }
    }
    ASSERT_LT(floor_top.z(), underside);
    EXPECT_EQ(placer.Place(robot, floor_top, 0.0, o, &p), vl::PoseReject::kSpawnCollision)
        << underside << " (grid): placed at z " << p.position.z();
  }
  vl::TerrainScene t = Ground(0.0);
  t.primitives.push_back(Box({0.2, 0, 0.5}, {0.2, 0.2, 1.0}));  // a post through the body
  voxtrav::sim::Scene scene;
  ASSERT_TRUE(t.BuildRaycastScene(&scene).ok());
  vl::StartPose p;
  EXPECT_EQ(vl::PlacePose(t, scene, robot, Eigen::Vector3d(0, 0, 0), 0.0, o, &p), vl::PoseReject::kSpawnCollision);
  // No ground under a foot: at the patch edge.
  EXPECT_EQ(vl::PlacePose(t, scene, robot, Eigen::Vector3d(2.95, 0, 0), 0.0, o, &p), vl::PoseReject::kNoGround);
}

TEST(sim_pipeline_labels_start_poses, GradientSkipGivesTheSameVerdicts) {
  const vl::RobotBodies robot = Robot();
  vl::TerrainConfig c;
  c.size_x = c.size_y = 8.0;
  vl::TerrainScene t;
  ASSERT_TRUE(vl::GenerateTerrain(c, 13, &t).ok());
  const double G = vl::GroundMaxGradient(t.ground);
  EXPECT_GT(G, 0.0);
  std::uint64_t rng = 3;
  int collide = 0;
  for (int i = 0; i < 400; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    const double x = vl::UniformRange(&rng, -3, 3), y = vl::UniformRange(&rng, -3, 3);
    T.translation() = Eigen::Vector3d(x, y, t.GroundHeight(x, y) + robot.base_height + vl::UniformRange(&rng, -0.1, 0.3));
    T.linear() = Eigen::AngleAxisd(vl::UniformRange(&rng, -3, 3), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const bool full = vl::SpawnCollides(t, robot, T, 0.02);
    EXPECT_EQ(full, vl::SpawnCollides(t, robot, T, 0.02, G)) << i;
    collide += full;
  }
  EXPECT_GT(collide, 0);
  EXPECT_LT(collide, 400);
}
