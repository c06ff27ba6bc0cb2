// The MuJoCo trial runner on probe scenes: walking on a flat plane, a 40 cm wall, a high table and
// a bar at 0.4 m; determinism per seed; the near model gives the full crop's results bit for bit;
// the trial path does not allocate.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <memory>

#include "alloc_counter.hpp"
#include "voxtrav/sim/labels/mujoco_backend.hpp"
#include "temp_path.hpp"

namespace vl = voxtrav::sim::labels;

namespace {

struct Fixture {
  std::unique_ptr<vl::MujocoEvaluator> ev;
  std::unique_ptr<vl::MujocoWorker> w;
};

Fixture Make(const vl::TrialConfig& cfg = vl::TrialConfig()) {
  Fixture f;
  const voxtrav::Status st = vl::MujocoEvaluator::Load(vl::PolicySpec::AnymalCFlat(), cfg, &f.ev);
  EXPECT_TRUE(st.ok()) << st.message();
  if (!f.ev) return f;
  EXPECT_TRUE(f.ev->MakeWorker(&f.w).ok());
  return f;
}

vl::StartPose StartAtOrigin(const vl::MujocoEvaluator& ev) {
  vl::StartPose p;
  p.position = Eigen::Vector3d(0.0, 0.0, ev.nominal_base_height() + 0.02);
  return p;
}

vl::Primitive Box(const Eigen::Vector3d& centre, const Eigen::Vector3d& size) {
  vl::Primitive p;
  p.shape = vl::Shape::kBox;
  p.T_world_prim.translation() = centre;
  p.size = size;
  return p;
}

// Successes of `trials` forward trials from the origin on `scene`.
int ForwardSuccesses(Fixture& f, const vl::TerrainScene& scene, int trials, vl::Outcome* last = nullptr) {
  std::printf("nominal base height %.3f m\n", f.ev->nominal_base_height());
  EXPECT_TRUE(f.w->Prepare(scene, Eigen::Vector3d::Zero()).ok());
  const vl::Outcome stood = f.w->Stand(StartAtOrigin(*f.ev));
  EXPECT_EQ(stood, vl::Outcome::kSuccess) << vl::OutcomeName(stood);
  int ok = 0;
  for (int t = 0; t < trials; ++t) {
    const vl::TrialResult r = f.w->RunTrial(vl::Command::kForward, vl::MixSeed(42, static_cast<std::uint64_t>(t)));
    std::printf("trial %d: %s after %.2f s, error %.3f m %.3f rad, (%.3f %.3f) -> (%.3f %.3f)\n", t,
                vl::OutcomeName(r.outcome), r.time, r.position_error, r.yaw_error, r.start_xy_yaw.x(),
                r.start_xy_yaw.y(), r.final_xy_yaw.x(), r.final_xy_yaw.y());
    if (r.outcome == vl::Outcome::kSuccess) ++ok;
    if (last) *last = r.outcome;
  }
  return ok;
}

}  // namespace

TEST(sim_pipeline_labels_mujoco, LoadsRobotAndMeasuresStance) {
  Fixture f = Make();
  ASSERT_TRUE(f.ev);
  EXPECT_GT(f.ev->nominal_base_height(), 0.4);
  EXPECT_LT(f.ev->nominal_base_height(), 0.7);
  vl::PolicySpec bad = vl::PolicySpec::AnymalCFlat();
  bad.joints[0] = "NO_SUCH_JOINT";
  std::unique_ptr<vl::MujocoEvaluator> ev;
  EXPECT_EQ(vl::MujocoEvaluator::Load(bad, vl::TrialConfig(), &ev).code(), voxtrav::StatusCode::kNotFound);
}

TEST(sim_pipeline_labels_mujoco, FlatPlaneForwardSucceeds) {
  // 3 headings x 10 randomized trials (mass +-5 kg, friction 0.4-1.2): at least 90 % succeed.
  Fixture f = Make();
  ASSERT_TRUE(f.ev);
  vl::TerrainScene flat;  // no ground: the plane z = 0
  ASSERT_TRUE(f.w->Prepare(flat, Eigen::Vector3d::Zero()).ok());
  int ok = 0, trials = 0;
  for (double yaw : {0.0, 2.0, -2.5}) {
    vl::StartPose p = StartAtOrigin(*f.ev);
    p.yaw = yaw;
    ASSERT_EQ(f.w->Stand(p), vl::Outcome::kSuccess);
    for (int t = 0; t < 10; ++t, ++trials) {
      const vl::TrialResult r = f.w->RunTrial(vl::Command::kForward, vl::MixSeed(static_cast<std::uint64_t>(yaw * 100), static_cast<std::uint64_t>(t)));
      ok += r.outcome == vl::Outcome::kSuccess;
      if (r.outcome != vl::Outcome::kSuccess) std::printf("yaw %.1f trial %d: %s\n", yaw, t, vl::OutcomeName(r.outcome));
    }
  }
  std::printf("flat forward: %d of %d\n", ok, trials);
  EXPECT_GE(ok * 10, trials * 9) << ok << " of " << trials;
}

TEST(sim_pipeline_labels_mujoco, AllCommandsOnFlatHeightfield) {
  Fixture f = Make();
  ASSERT_TRUE(f.ev);
  vl::TerrainScene s;
  ASSERT_TRUE(voxtrav::sim::Heightfield::Sample(-8, -8, 8, 8, 0.1, [](double, double) { return 0.3; }, &s.ground).ok());
  ASSERT_TRUE(f.w->Prepare(s, Eigen::Vector3d::Zero()).ok());
  vl::StartPose p = StartAtOrigin(*f.ev);
  p.position.z() += 0.3;
  p.yaw = 0.7;
  ASSERT_EQ(f.w->Stand(p), vl::Outcome::kSuccess);
  int ok = 0;
  for (int c = 0; c < vl::kNumCommands; ++c) {
    const vl::TrialResult r = f.w->RunTrial(static_cast<vl::Command>(c), static_cast<std::uint64_t>(c));
    std::printf("%s: %s after %.2f s\n", vl::CommandName(static_cast<vl::Command>(c)), vl::OutcomeName(r.outcome), r.time);
    ok += r.outcome == vl::Outcome::kSuccess;
  }
  EXPECT_GE(ok, 5);
}

TEST(sim_pipeline_labels_mujoco, WallAheadMakesForwardFail) {
  Fixture f = Make();
  ASSERT_TRUE(f.ev);
  vl::TerrainScene s;
  // 40 cm high, its face 0.5 m ahead of the start (the goal is 0.4 m ahead: the legs must cross it).
  s.primitives.push_back(Box({0.65, 0.0, 0.2}, {0.3, 3.0, 0.4}));
  EXPECT_EQ(ForwardSuccesses(f, s, 3), 0);
}

TEST(sim_pipeline_labels_mujoco, HighTablePassesLowBarDoesNot) {
  Fixture f = Make();
  ASSERT_TRUE(f.ev);
  vl::TerrainScene table;  // table top 0.95..1.0 m, legs well to the sides
  table.primitives.push_back(Box({0.8, 0.0, 0.975}, {1.2, 1.6, 0.05}));
  for (double lx : {0.25, 1.35}) {
    for (double ly : {-0.75, 0.75}) table.primitives.push_back(Box({lx, ly, 0.475}, {0.05, 0.05, 0.95}));
  }
  const int ok = ForwardSuccesses(f, table, 3);
  EXPECT_GE(ok, 2);

  Fixture g = Make();
  vl::TerrainScene bar;  // horizontal bar across the path, axis at 0.4 m
  vl::Primitive b;
  b.shape = vl::Shape::kCylinder;
  b.T_world_prim.translation() = Eigen::Vector3d(0.55, 0.0, 0.4);
  b.T_world_prim.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  b.size = Eigen::Vector3d(0.03, 3.0, 0.0);
  bar.primitives.push_back(b);
  EXPECT_EQ(ForwardSuccesses(g, bar, 3), 0);
}

TEST(sim_pipeline_labels_mujoco, HeightfieldIsOrientedLikeTheScene) {
  // A 0.5 m ridge of the heightfield itself across +x: blocks forward, not backward or sideways.
  // (Were rows and columns swapped in the MuJoCo hfield, the ridge would lie across +y.)
  Fixture f = Make();
  ASSERT_TRUE(f.ev);
  vl::TerrainScene s;
  ASSERT_TRUE(voxtrav::sim::Heightfield::Sample(-8, -6, 8, 6, 0.1, [](double x, double) { return (x > 0.55 && x < 0.85) ? 0.5 : 0.0; },
                                                &s.ground).ok());
  ASSERT_TRUE(f.w->Prepare(s, Eigen::Vector3d(0.3, 0.2, 0.0)).ok());
  ASSERT_EQ(f.w->Stand(StartAtOrigin(*f.ev)), vl::Outcome::kSuccess);
  EXPECT_NE(f.w->RunTrial(vl::Command::kForward, 1).outcome, vl::Outcome::kSuccess);
  EXPECT_EQ(f.w->RunTrial(vl::Command::kLeft, 2).outcome, vl::Outcome::kSuccess);
  EXPECT_EQ(f.w->RunTrial(vl::Command::kBackward, 3).outcome, vl::Outcome::kSuccess);
}

TEST(sim_pipeline_labels_mujoco, PolicySpecFilePlugsIn) {
  // The bundled policy described by a spec file (the documented example) behaves like the
  // built-in spec.
  const std::string dir = vl::DefaultAssetDir();
  const std::string path = voxtrav::test::TempPath("policy_spec.json");
  {
    std::FILE* fp = std::fopen(path.c_str(), "w");
    ASSERT_NE(fp, nullptr);
    std::fprintf(fp, R"({
  "mjcf": "%s/anymal_c/anymal_c.mjcf.xml",
  "policy": "%s/policies/anymal_c_flat/policy_mlp.json",
  "actuator": "network",
  "actuator_network": "%s/policies/anymal_c_flat/actuator_lstm.json",
  "joints": ["LF_HAA","LF_HFE","LF_KFE","LH_HAA","LH_HFE","LH_KFE","RF_HAA","RF_HFE","RF_KFE","RH_HAA","RH_HFE","RH_KFE"],
  "default_angles": [0, 0.4, -0.8, 0, -0.4, 0.8, 0, 0.4, -0.8, 0, -0.4, 0.8],
  "base_body": "base",
  "collision_bodies": ["base","LF_THIGH","LF_SHANK","LH_THIGH","LH_SHANK","RF_THIGH","RF_SHANK","RH_THIGH","RH_SHANK"],
  "foot_geoms": ["LF_FOOT","LH_FOOT","RF_FOOT","RH_FOOT"],
  "action_scale": 0.5, "policy_dt": 0.02, "sim_dt": 0.005,
  "observation_scales": {"lin_vel": 2.0, "ang_vel": 0.25, "command": [2.0, 2.0, 0.25], "joint_pos": 1.0, "joint_vel": 0.05},
  "clip_observation": 100, "clip_action": 100
}
)", dir.c_str(), dir.c_str(), dir.c_str());
    std::fclose(fp);
  }
  vl::PolicySpec spec;
  const voxtrav::Status st = vl::PolicySpec::LoadJson(path, &spec);
  ASSERT_TRUE(st.ok()) << st.message();
  std::unique_ptr<vl::MujocoEvaluator> a, b;
  ASSERT_TRUE(vl::MujocoEvaluator::Load(spec, vl::TrialConfig(), &a).ok());
  ASSERT_TRUE(vl::MujocoEvaluator::Load(vl::PolicySpec::AnymalCFlat(), vl::TrialConfig(), &b).ok());
  EXPECT_EQ(a->policy_hash(), b->policy_hash());
  std::unique_ptr<vl::MujocoWorker> wa, wb;
  ASSERT_TRUE(a->MakeWorker(&wa).ok());
  ASSERT_TRUE(b->MakeWorker(&wb).ok());
  vl::TerrainScene flat;
  ASSERT_TRUE(wa->Prepare(flat, Eigen::Vector3d::Zero()).ok());
  ASSERT_TRUE(wb->Prepare(flat, Eigen::Vector3d::Zero()).ok());
  ASSERT_EQ(wa->Stand(StartAtOrigin(*a)), vl::Outcome::kSuccess);
  ASSERT_EQ(wb->Stand(StartAtOrigin(*b)), vl::Outcome::kSuccess);
  EXPECT_EQ(wa->RunTrial(vl::Command::kRight, 4).position_error, wb->RunTrial(vl::Command::kRight, 4).position_error);
  // A PD actuator spec falls back to kp / kd (and needs no network file).
  std::FILE* fp = std::fopen(path.c_str(), "w");
  std::fprintf(fp, R"({"mjcf": "%s/anymal_c/anymal_c.mjcf.xml", "policy": "%s/policies/anymal_c_flat/policy_mlp.json",
    "actuator": "pd", "kp": 80, "kd": 2, "joints": ["LF_HAA"], "default_angles": [0],
    "collision_bodies": ["base"], "foot_geoms": ["LF_FOOT"]})", dir.c_str(), dir.c_str());
  std::fclose(fp);
  ASSERT_TRUE(vl::PolicySpec::LoadJson(path, &spec).ok());
  EXPECT_EQ(spec.actuator, vl::PolicySpec::Actuator::kPd);
  std::unique_ptr<vl::MujocoEvaluator> c;
  EXPECT_EQ(vl::MujocoEvaluator::Load(spec, vl::TrialConfig(), &c).code(), voxtrav::StatusCode::kInvalidArgument);  // 48-input policy, 1 joint
}

TEST(sim_pipeline_labels_mujoco, DeterministicPerSeed) {
  Fixture f = Make();
  ASSERT_TRUE(f.ev);
  vl::TerrainScene flat;
  ASSERT_TRUE(f.w->Prepare(flat, Eigen::Vector3d::Zero()).ok());
  ASSERT_EQ(f.w->Stand(StartAtOrigin(*f.ev)), vl::Outcome::kSuccess);
  // A trial depends only on the standing snapshot and its seed, not on the trials run before it.
  const vl::TrialResult a = f.w->RunTrial(vl::Command::kLeft, 7);
  const vl::TrialResult between = f.w->RunTrial(vl::Command::kYawRight, 8);
  const vl::TrialResult a2 = f.w->RunTrial(vl::Command::kLeft, 7);
  EXPECT_NE(between.final_xy_yaw.z(), a.final_xy_yaw.z());
  EXPECT_EQ(a.outcome, a2.outcome);
  EXPECT_EQ(a.time, a2.time);
  EXPECT_EQ(a.position_error, a2.position_error);
  Fixture g = Make();
  ASSERT_TRUE(g.w->Prepare(flat, Eigen::Vector3d::Zero()).ok());
  ASSERT_EQ(g.w->Stand(StartAtOrigin(*g.ev)), vl::Outcome::kSuccess);
  const vl::TrialResult a3 = g.w->RunTrial(vl::Command::kLeft, 7);
  EXPECT_EQ(a.position_error, a3.position_error);
}

TEST(sim_pipeline_labels_mujoco, TrialDoesNotAllocate) {
  Fixture f = Make();
  ASSERT_TRUE(f.ev);
  vl::TerrainScene flat;
  ASSERT_TRUE(f.w->Prepare(flat, Eigen::Vector3d::Zero()).ok());
  voxtrav::test::AllocScope scope;
  const vl::Outcome o = f.w->Stand(StartAtOrigin(*f.ev));
  const vl::TrialResult r = f.w->RunTrial(vl::Command::kForward, 1);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(o, vl::Outcome::kSuccess);
  EXPECT_GT(r.time, 0.0);
}

TEST(sim_pipeline_labels_mujoco, NearModelGivesTheFullCropsResults) {
  // Runs go on a near model (the crop's primitives within 1.5 m of the prepared start) and are
  // repeated on the full crop when a robot geom leaves the near square; either way the result
  // must be the full crop's, bit for bit, whichever near model the worker compiled.
  vl::TrialConfig cfg;
  cfg.crop_cell = 4.0;  // starts at x = 0 and x = 1.5 m share the crop cell centred at the origin
  vl::TerrainScene wall;  // 40 cm wall, its face 0.52 m behind the start: backward must fail
  wall.primitives.push_back(Box({-0.67, 0.0, 0.2}, {0.3, 3.0, 0.4}));
  vl::TerrainScene wall_far = wall;  // plus objects 3.5-4.5 m ahead: in the crop, never near the robot
  for (double y : {-1.5, 0.0, 1.5}) wall_far.primitives.push_back(Box({4.0, y, 0.5}, {1.0, 0.5, 1.0}));

  struct Run {
    vl::Outcome stood = vl::Outcome::kStandFailed;
    std::array<vl::TrialResult, vl::kNumCommands> r;
    int compiles = 0;
    std::uint64_t reruns = 0;
    std::uint64_t allocations = 0;
  };
  auto run = [&cfg](const vl::TerrainScene& scene, const Eigen::Vector3d& prepared_at) {
    Fixture f = Make(cfg);
    Run out;
    if (!f.ev) return out;
    EXPECT_TRUE(f.w->Prepare(scene, prepared_at).ok());
    const vl::StartPose pose = StartAtOrigin(*f.ev);
    voxtrav::test::AllocScope scope;
    out.stood = f.w->Stand(pose);
    for (int c = 0; c < vl::kNumCommands; ++c) {
      out.r[static_cast<std::size_t>(c)] = f.w->RunTrial(static_cast<vl::Command>(c), static_cast<std::uint64_t>(10 + c));
    }
    out.allocations = scope.allocations();
    out.compiles = f.w->compiles();
    out.reruns = f.w->reruns();
    return out;
  };
  // The near square [-1.5, 1.5] m holds the wall, the whole crop: one model, nothing to repeat.
  const Run ref = run(wall, Eigen::Vector3d::Zero());
  // A near model without the far objects; the robot never leaves its square.
  const Run far = run(wall_far, Eigen::Vector3d::Zero());
  // Near square [0, 3] m: the wall is left out and the robot's rear geoms are outside from the first
  // step, so the stand and all six trials are repeated on the full crop (with the wall).
  const Run off = run(wall, Eigen::Vector3d(1.5, 0.0, 0.0));
  EXPECT_EQ(ref.compiles, 1);
  EXPECT_EQ(ref.reruns, 0u);
  EXPECT_EQ(far.compiles, 2);
  EXPECT_EQ(far.reruns, 0u);
  EXPECT_EQ(off.compiles, 2);
  EXPECT_EQ(off.reruns, 7u);
  EXPECT_EQ(off.allocations, 0u);  // repeated runs use the full crop compiled by Prepare()
  ASSERT_EQ(ref.stood, vl::Outcome::kSuccess);
  EXPECT_NE(ref.r[static_cast<std::size_t>(vl::Command::kBackward)].outcome, vl::Outcome::kSuccess);
  for (const Run* other : {&far, &off}) {
    EXPECT_EQ(other->stood, ref.stood);
    for (int c = 0; c < vl::kNumCommands; ++c) {
      const vl::TrialResult& a = ref.r[static_cast<std::size_t>(c)];
      const vl::TrialResult& b = other->r[static_cast<std::size_t>(c)];
      std::printf("%s: %s after %.2f s / %s after %.2f s\n", vl::CommandName(static_cast<vl::Command>(c)),
                  vl::OutcomeName(a.outcome), a.time, vl::OutcomeName(b.outcome), b.time);
      EXPECT_EQ(a.outcome, b.outcome);
      EXPECT_EQ(a.time, b.time);
      EXPECT_EQ(a.position_error, b.position_error);
      EXPECT_EQ(a.yaw_error, b.yaw_error);
      EXPECT_EQ(a.final_xy_yaw, b.final_xy_yaw);
      EXPECT_EQ(a.contact_body, b.contact_body);
    }
  }
}
