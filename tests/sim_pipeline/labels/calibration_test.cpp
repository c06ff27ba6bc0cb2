// Agreement between the kinematic and mujoco backends on simple probe scenes (steps, bars,
// ceilings, a gap, flat ground), before and after fitting the kinematic limits; reported on
// stdout as JSON. A short probe set here; `voxtrav-sim calibrate` runs the full one.
#include <gtest/gtest.h>

#include <cstdio>

#include "voxtrav/sim/labels/calibration.hpp"

namespace vl = voxtrav::sim::labels;

TEST(sim_pipeline_labels_calibration, FittedKinematicAgreesWithMujoco) {
  const vl::PolicySpec spec = vl::PolicySpec::AnymalCFlat();
  std::unique_ptr<vl::MujocoEvaluator> mj;
  ASSERT_TRUE(vl::MujocoEvaluator::Load(spec, vl::TrialConfig(), &mj).ok());
  vl::RobotBodies robot;
  ASSERT_TRUE(vl::LoadRobotBodies(vl::DefaultAssetDir() + "/anymal_c/anymal_c.urdf", spec.joints, spec.default_angles, &robot).ok());
  vl::CalibrationOptions o;
  o.trials_mujoco = 2;
  o.trials_kinematic = 10;
  o.threads = 2;
  vl::CalibrationReport r;
  // Start from hand-set, uncalibrated limits.
  vl::KinematicLimits initial;
  initial.step_up = 0.10;
  initial.body_height = 0.75;
  const voxtrav::Status st = vl::Calibrate(vl::DefaultProbes(3), *mj, robot, initial, o, &r);
  ASSERT_TRUE(st.ok()) << st.message();
  std::printf("%s\n", vl::CalibrationJson(r).c_str());
  EXPECT_LT(r.mean_abs_after, r.mean_abs_before);
  EXPECT_GE(r.binary_agreement_after, 0.8);
  // The probes are not trivial: physics passes some and fails others.
  int pass = 0, fail = 0;
  for (const auto& p : r.probes) {
    pass += p.mujoco >= 0.5;
    fail += p.mujoco < 0.5;
  }
  EXPECT_GT(pass, 0);
  EXPECT_GT(fail, 0);
}
