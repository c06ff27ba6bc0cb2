// The kinematic backend on the same probe scenes as the mujoco backend: flat plane, 40 cm wall,
// high table, bar at 0.4 m, a gap; randomization per seed; no allocation.
#include <algorithm>
#include <cmath>
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "voxtrav/sim/labels/kinematic_backend.hpp"
#include "voxtrav/sim/labels/mujoco_backend.hpp"

namespace vl = voxtrav::sim::labels;

namespace {

struct Probe {
  vl::TerrainScene scene;
  vl::VoxelGrid grid;
  vl::RobotBodies robot;
};

vl::Primitive Box(const Eigen::Vector3d& c, const Eigen::Vector3d& size) {
  vl::Primitive p;
  p.shape = vl::Shape::kBox;
  p.T_world_prim.translation() = c;
  p.size = size;
  return p;
}

void Finish(Probe* p) {
  ASSERT_TRUE(voxtrav::sim::Heightfield::Sample(-4, -4, 4, 4, 0.1, [](double, double) { return 0.0; }, &p->scene.ground).ok());
  ASSERT_TRUE(vl::Voxelize(p->scene, vl::VoxelizeOptions(), &p->grid).ok());
  const vl::PolicySpec spec = vl::PolicySpec::AnymalCFlat();
  ASSERT_TRUE(vl::LoadRobotBodies(vl::DefaultAssetDir() + "/anymal_c/anymal_c.urdf", spec.joints, spec.default_angles, &p->robot).ok());
}

int Successes(const Probe& p, vl::Command c, int trials) {
  const vl::KinematicEvaluator ev(p.grid, p.robot, vl::KinematicLimits(), vl::TrialConfig());
  vl::StartPose s;
  s.position = Eigen::Vector3d(0.0, 0.0, p.robot.base_height);
  int ok = 0;
  for (int t = 0; t < trials; ++t) ok += ev.Run(s, c, static_cast<std::uint64_t>(t)).outcome == vl::Outcome::kSuccess;
  return ok;
}

}  // namespace

TEST(sim_pipeline_labels_kinematic, FlatPlaneAllCommandsSucceed) {
  Probe p;
  Finish(&p);
  for (int c = 0; c < vl::kNumCommands; ++c) EXPECT_EQ(Successes(p, static_cast<vl::Command>(c), 20), 20) << c;
}

TEST(sim_pipeline_labels_kinematic, WallBlocksForwardOnly) {
  Probe p;
  p.scene.primitives.push_back(Box({0.65, 0.0, 0.2}, {0.3, 3.0, 0.4}));
  Finish(&p);
  EXPECT_EQ(Successes(p, vl::Command::kForward, 20), 0);
  EXPECT_EQ(Successes(p, vl::Command::kBackward, 20), 20);
}

TEST(sim_pipeline_labels_kinematic, HighTablePassesLowBarBlocks) {
  Probe table;
  table.scene.primitives.push_back(Box({0.8, 0.0, 0.975}, {1.2, 1.6, 0.05}));
  Finish(&table);
  EXPECT_EQ(Successes(table, vl::Command::kForward, 20), 20);
  Probe bar;
  vl::Primitive b;
  b.shape = vl::Shape::kCylinder;
  b.T_world_prim.translation() = Eigen::Vector3d(0.55, 0.0, 0.4);
  b.T_world_prim.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  b.size = Eigen::Vector3d(0.03, 3.0, 0.0);
  bar.scene.primitives.push_back(b);
  Finish(&bar);
  EXPECT_EQ(Successes(bar, vl::Command::kForward, 20), 0);
}

TEST(sim_pipeline_labels_kinematic, GapMakesTheRobotFall) {
  Probe p;
  Finish(&p);
  // Carve a 0.6 m wide trench ahead out of the ground voxels.
  for (int iy = 0; iy < p.grid.ny; ++iy) {
    for (int ix = 0; ix < p.grid.nx; ++ix) {
      const double x = p.grid.Center(ix, iy, 0).x();
      if (x > 0.45 && x < 1.05) {
        for (int iz = 0; iz < p.grid.nz; ++iz) p.grid.occupancy[p.grid.Index(ix, iy, iz)] = 0;
      }
    }
  }
  const vl::KinematicEvaluator ev(p.grid, p.robot, vl::KinematicLimits(), vl::TrialConfig());
  vl::StartPose s;
  s.position = Eigen::Vector3d(0.0, 0.0, p.robot.base_height);
  EXPECT_EQ(ev.Run(s, vl::Command::kForward, 1).outcome, vl::Outcome::kFall);
}

TEST(sim_pipeline_labels_kinematic, StepOutcomesFollowTheRandomizedStepLimit) {
  // Steps from 2 to 20 cm in 5 mm increments, 200 randomized trials each. On the 0.1 m grid a box
  // up to 0.1 m tall shares the ground's voxel layer (every trial passes), one below 0.2 m adds one
  // voxel (and one of 0.2 m two, which no trial passes): a 0.1 m step, which a trial passes when its randomized step_up (uniform within
  // +-randomize of the default) reaches 0.1 m. With the fitted defaults (0.105 +- 27.5 %) that is
  // about 59 % of trials, so the randomization itself makes a ledge's label fractional
  // (docs/sim_pipeline.md). Deterministic per seed.
  const vl::KinematicLimits lim;
  const double p_pass = std::clamp((1.0 - (0.1 / lim.step_up - 1.0) / lim.randomize) / 2.0, 0.0, 1.0);
  ASSERT_GT(p_pass, 0.2);
  ASSERT_LT(p_pass, 0.8);
  const double sigma = std::sqrt(200.0 * p_pass * (1.0 - p_pass));
  for (int mm = 20; mm <= 200; mm += 5) {
    Probe p;
    const double h = 0.001 * mm;
    p.scene.primitives.push_back(Box({1.2, 0.0, 0.5 * h}, {1.5, 3.0, h}));
    Finish(&p);
    const int ok = Successes(p, vl::Command::kForward, 200);
    if (mm < 100) {
      EXPECT_EQ(ok, 200) << "step " << h << " m";
    } else if (mm < 200) {
      EXPECT_NEAR(ok, 200.0 * p_pass, 4.0 * sigma) << "step " << h << " m";
    } else {
      EXPECT_EQ(ok, 0) << "step " << h << " m";  // two voxels: above any trial's step_up
    }
    EXPECT_EQ(ok, Successes(p, vl::Command::kForward, 200)) << "step " << h << " m";
  }
}

TEST(sim_pipeline_labels_kinematic, RunDoesNotAllocate) {
  Probe p;
  Finish(&p);
  const vl::KinematicEvaluator ev(p.grid, p.robot, vl::KinematicLimits(), vl::TrialConfig());
  vl::StartPose s;
  s.position = Eigen::Vector3d(0.0, 0.0, p.robot.base_height);
  voxtrav::test::AllocScope scope;
  for (int c = 0; c < vl::kNumCommands; ++c) (void)ev.Run(s, static_cast<vl::Command>(c), 3);
  EXPECT_EQ(scope.allocations(), 0u);
}
