// Outcome identity of the MuJoCo trial runner on a generated patch: 50 start poses of the
// sim_throughput benchmark's 32 m patch (terrain seed 1), each Prepare + Stand + the six commands
// with randomized mass and friction (264 trials from the 44 poses that stand), compared with a recorded file bit for bit: the
// stand's outcome and, per trial, outcome, decision time, position and yaw error, start and final
// (x, y, yaw) as hexadecimal floats, and the colliding body. Any change to the physics, the policy's
// arithmetic or the trial loop that moves a single bit of a final state shows here. Performance work
// on the trial path must keep this test passing without re-recording.
//
// Re-record only for an intended change of results: VOXTRAV_RECORD_GOLDEN=1 ctest -R mujoco_golden
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "voxtrav/sim/labels/mujoco_backend.hpp"
#include "voxtrav/sim/labels/start_poses.hpp"
#include "voxtrav/sim/labels/voxelize.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"

namespace vl = voxtrav::sim::labels;

namespace {

void CheckOk(const voxtrav::Status& s, const char* what) { ASSERT_TRUE(s.ok()) << what << ": " << s.message(); }

// The benchmark's placed poses (bench/sim_pipeline/labels/sim_throughput.cpp): support voxels at
// stride 8, every third of 36 headings.
void BenchPoses(const vl::TerrainScene& terrain, std::vector<vl::StartPose>* poses) {
  vl::VoxelGrid grid;
  CheckOk(vl::Voxelize(terrain, vl::VoxelizeOptions(), &grid), "voxelize");
  const vl::PolicySpec spec = vl::PolicySpec::AnymalCFlat();
  vl::RobotBodies robot;
  CheckOk(vl::LoadRobotBodies(vl::DefaultAssetDir() + "/anymal_c/anymal_c.urdf", spec.joints, spec.default_angles, &robot),
          "urdf");
  voxtrav::sim::Scene scene;
  CheckOk(terrain.BuildRaycastScene(&scene), "scene");
  vl::StartPoseOptions po;
  po.stride = 8;
  po.ground_gradient = vl::GroundMaxGradient(terrain.ground);
  for (const auto& sv : vl::FindSupportVoxels(grid, po)) {
    const Eigen::Vector3d top = grid.Center(sv.ix, sv.iy, sv.iz) + Eigen::Vector3d(0, 0, 0.5 * grid.resolution);
    for (int h = 0; h < 36; h += 3) {
      vl::StartPose p;
      if (vl::PlacePose(terrain, scene, robot, top, 2 * M_PI * h / 36, po, &p) == vl::PoseReject::kNone) poses->push_back(p);
    }
  }
}

std::string Hex(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%a", v);
  return buf;
}

}  // namespace

TEST(sim_pipeline_labels_mujoco_golden, PatchTrialsMatchTheRecording) {
  vl::TerrainScene terrain;
  CheckOk(vl::GenerateTerrain(vl::TerrainConfig(), 1, &terrain), "terrain");
  std::vector<vl::StartPose> poses;
  BenchPoses(terrain, &poses);
  ASSERT_GT(poses.size(), 100u);
  // 42 poses spread over the patch (each its own crop), then 8 consecutive ones (headings of nearby
  // voxels: crop and near model reused, as in a labelling run).
  std::vector<std::size_t> picks;
  for (std::size_t k = 0; k < 42; ++k) picks.push_back(k * poses.size() / 42);
  for (std::size_t k = 0; k < 8; ++k) picks.push_back(poses.size() / 2 + 3 + k);

  std::unique_ptr<vl::MujocoEvaluator> ev;
  CheckOk(vl::MujocoEvaluator::Load(vl::PolicySpec::AnymalCFlat(), vl::TrialConfig(), &ev), "mujoco");
  std::unique_ptr<vl::MujocoWorker> w;
  CheckOk(ev->MakeWorker(&w), "worker");
  std::ostringstream out;
  int trials = 0, successes = 0;
  for (std::size_t n = 0; n < picks.size(); ++n) {
    const vl::StartPose& p = poses[picks[n]];
    CheckOk(w->Prepare(terrain, p.position), "prepare");
    const vl::Outcome stood = w->Stand(p);
    out << "pose " << picks[n] << " stand " << vl::OutcomeName(stood) << "\n";
    if (stood != vl::Outcome::kSuccess) continue;
    for (int c = 0; c < vl::kNumCommands; ++c) {
      const std::uint64_t seed = static_cast<std::uint64_t>(picks[n] * 6 + static_cast<std::size_t>(c));
      const vl::TrialResult r = w->RunTrial(static_cast<vl::Command>(c), seed);
      out << "  " << vl::CommandName(static_cast<vl::Command>(c)) << " " << vl::OutcomeName(r.outcome) << " t "
          << Hex(r.time) << " err " << Hex(r.position_error) << " " << Hex(r.yaw_error) << " start "
          << Hex(r.start_xy_yaw.x()) << " " << Hex(r.start_xy_yaw.y()) << " " << Hex(r.start_xy_yaw.z()) << " final "
          << Hex(r.final_xy_yaw.x()) << " " << Hex(r.final_xy_yaw.y()) << " " << Hex(r.final_xy_yaw.z()) << " body "
          << (r.contact_body >= 0 ? w->BodyName(r.contact_body) : "-") << "\n";
      ++trials;
      successes += r.outcome == vl::Outcome::kSuccess;
    }
  }
  out << trials << " trials, " << successes << " successes\n";
  std::printf("%d trials, %d successes, %d compiles, %llu reruns, %llu physics steps\n", trials, successes,
              w->compiles(), static_cast<unsigned long long>(w->reruns()),
              static_cast<unsigned long long>(w->physics_steps()));
  const std::string path = VOXTRAV_MUJOCO_GOLDEN;
  const char* record = std::getenv("VOXTRAV_RECORD_GOLDEN");
  if (record != nullptr && std::string(record) == "1") {
    std::ofstream(path) << out.str();
    GTEST_SKIP() << "recorded " << path;
  }
  std::ifstream in(path);
  ASSERT_TRUE(in) << "no recording at " << path;
  std::stringstream want;
  want << in.rdbuf();
  // Line by line, so a failure names the first differing trial.
  std::istringstream a(want.str()), b(out.str());
  std::string la, lb;
  int line = 0;
  while (true) {
    const bool ga = static_cast<bool>(std::getline(a, la));
    const bool gb = static_cast<bool>(std::getline(b, lb));
    ++line;
    if (!ga && !gb) break;
    ASSERT_EQ(la, lb) << "line " << line << " of " << path;
  }
}
