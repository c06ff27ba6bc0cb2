// sim_throughput: labelling throughput.
//
// Cases (one JSON line each; keys bench, backend, trials_per_s, threads, plus case details):
//   voxelize           Voxelize() of a generated 32 x 32 m patch (seed 1): ms_per_patch
//   start_poses        PlacePose() over support voxels x headings of that patch: poses_per_s
//   kinematic          KinematicEvaluator::Run() on placed poses x 6 commands, 1 and 2 threads
//   mujoco_flat        MujocoWorker::RunTrial() forward trials on a flat plane (after one Stand)
//   mujoco_patch       Prepare + Stand + 6 commands x mujoco_trials per placed pose on the
//                      generated patch, 1 and 2 threads: everything a labelling run pays per pose
//                      (its scene compilations, the stand, every command). The poses are spread
//                      over the patch, so each compiles its own full crop and near model, which a
//                      labelling run shares between the headings of a voxel and nearby voxels.
//                      compiles: model compilations; reruns: runs repeated on the full crop (the
//                      robot left the near square); trials_per_cpu_s: trials per second of process
//                      CPU time (per core, less sensitive to other jobs on a shared machine)
//   patch_estimate     hours to label one patch at the paper's density (1e5 support voxels x
//                      36 headings x 6 commands x 10 trials) per backend on `threads` threads
// Usage: bench_sim_throughput [mujoco_poses [kinematic_seconds [mujoco_trials]]]
//   (default 6 poses, 1.0 s, 1 trial per command and pose; labelling runs default to 10)

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <thread>
#include <vector>

#include "voxtrav/sim/labels/kinematic_backend.hpp"
#include "voxtrav/sim/labels/mujoco_backend.hpp"
#include "voxtrav/sim/labels/start_poses.hpp"
#include "voxtrav/sim/labels/voxelize.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"

namespace {

using Clock = std::chrono::steady_clock;
namespace vl = voxtrav::sim::labels;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

void Check(const voxtrav::Status& s, const char* what) {
  if (!s.ok()) {
    std::fprintf(stderr, "sim_throughput: %s: %s\n", what, s.message());
    std::exit(1);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const int mujoco_poses = argc > 1 ? std::atoi(argv[1]) : 6;
  const double kin_seconds = argc > 2 ? std::atof(argv[2]) : 1.0;
  const int mujoco_trials = argc > 3 ? std::max(1, std::atoi(argv[3])) : 1;
  vl::TerrainScene terrain;
  Check(vl::GenerateTerrain(vl::TerrainConfig(), 1, &terrain), "terrain");
  vl::VoxelGrid grid;
  auto t0 = Clock::now();
  Check(vl::Voxelize(terrain, vl::VoxelizeOptions(), &grid), "voxelize");
  const double vox_s = Seconds(Clock::now() - t0);
  std::printf("{\"bench\":\"sim_throughput\",\"case\":\"voxelize\",\"backend\":\"none\",\"trials_per_s\":0,\"threads\":1,"
              "\"ms_per_patch\":%.1f,\"voxels\":%d,\"occupied\":%zu,\"objects\":%zu}\n",
              vox_s * 1e3, grid.nx * grid.ny * grid.nz, grid.CountOccupied(), terrain.objects.size());

  const vl::PolicySpec spec = vl::PolicySpec::AnymalCFlat();
  vl::RobotBodies robot;
  Check(vl::LoadRobotBodies(vl::DefaultAssetDir() + "/anymal_c/anymal_c.urdf", spec.joints, spec.default_angles, &robot), "urdf");
  voxtrav::sim::Scene scene;
  Check(terrain.BuildRaycastScene(&scene), "scene");
  vl::StartPoseOptions po;
  po.stride = 8;
  po.ground_gradient = vl::GroundMaxGradient(terrain.ground);
  const auto support = vl::FindSupportVoxels(grid, po);
  std::vector<vl::StartPose> poses;
  std::size_t attempts = 0;
  t0 = Clock::now();
  for (const auto& sv : support) {
    const Eigen::Vector3d top = grid.Center(sv.ix, sv.iy, sv.iz) + Eigen::Vector3d(0, 0, 0.5 * grid.resolution);
    for (int h = 0; h < 36; h += 3) {
      vl::StartPose p;
      ++attempts;
      if (vl::PlacePose(terrain, scene, robot, top, 2 * M_PI * h / 36, po, &p) == vl::PoseReject::kNone) poses.push_back(p);
    }
  }
  const double place_s = Seconds(Clock::now() - t0);
  std::printf("{\"bench\":\"sim_throughput\",\"case\":\"start_poses\",\"backend\":\"none\",\"trials_per_s\":0,\"threads\":1,"
              "\"poses_per_s\":%.0f,\"attempts\":%zu,\"placed\":%zu}\n",
              attempts / place_s, attempts, poses.size());
  if (poses.empty()) return 1;

  const vl::TrialConfig tc;
  const vl::KinematicEvaluator kin(grid, robot, vl::KinematicLimits(), tc);
  double kin_rate_1 = 0.0, kin_rate_best = 0.0;
  for (int threads : {1, 2}) {
    std::atomic<std::uint64_t> total{0}, succ{0};
    t0 = Clock::now();
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) {
      pool.emplace_back([&, t] {
        std::uint64_t n = 0, s = 0;
        const auto start = Clock::now();
        std::size_t i = static_cast<std::size_t>(t);
        while (Seconds(Clock::now() - start) < kin_seconds) {
          for (int rep = 0; rep < 64; ++rep, i += static_cast<std::size_t>(threads)) {
            const vl::StartPose& p = poses[i % poses.size()];
            for (int c = 0; c < vl::kNumCommands; ++c) {
              s += kin.Run(p, static_cast<vl::Command>(c), i * 6 + static_cast<std::size_t>(c)).outcome == vl::Outcome::kSuccess;
              ++n;
            }
          }
        }
        total += n;
        succ += s;
      });
    }
    for (auto& th : pool) th.join();
    const double rate = total.load() / Seconds(Clock::now() - t0);
    if (threads == 1) kin_rate_1 = rate;
    kin_rate_best = std::max(kin_rate_best, rate);
    std::printf("{\"bench\":\"sim_throughput\",\"case\":\"kinematic\",\"backend\":\"kinematic\",\"trials_per_s\":%.0f,"
                "\"threads\":%d,\"trials\":%llu,\"success_rate\":%.3f}\n",
                rate, threads, static_cast<unsigned long long>(total.load()), static_cast<double>(succ) / std::max<std::uint64_t>(1, total));
  }

  std::unique_ptr<vl::MujocoEvaluator> ev;
  Check(vl::MujocoEvaluator::Load(spec, tc, &ev), "mujoco");
  {
    std::unique_ptr<vl::MujocoWorker> w;
    Check(ev->MakeWorker(&w), "worker");
    vl::TerrainScene flat;
    Check(w->Prepare(flat, Eigen::Vector3d::Zero()), "prepare");
    vl::StartPose p;
    p.position.z() = ev->nominal_base_height() + 0.02;
    if (w->Stand(p) != vl::Outcome::kSuccess) return 1;
    const std::uint64_t steps0 = w->physics_steps();
    t0 = Clock::now();
    int n = 0, ok = 0;
    for (; n < 40; ++n) ok += w->RunTrial(static_cast<vl::Command>(n % 6), static_cast<std::uint64_t>(n)).outcome == vl::Outcome::kSuccess;
    const double s = Seconds(Clock::now() - t0);
    std::printf("{\"bench\":\"sim_throughput\",\"case\":\"mujoco_flat\",\"backend\":\"mujoco\",\"trials_per_s\":%.1f,"
                "\"threads\":1,\"trials\":%d,\"success_rate\":%.3f,\"physics_steps_per_s\":%.0f,\"realtime_factor\":%.1f}\n",
                n / s, n, static_cast<double>(ok) / n, (w->physics_steps() - steps0) / s,
                (w->physics_steps() - steps0) * spec.sim_dt / s);
  }
  double mj_rate_best = 0.0;
  for (int threads : {1, 2}) {
    std::atomic<int> next{0}, compiles{0};
    std::atomic<std::uint64_t> trials{0}, succ{0}, steps{0}, reruns{0};
    const std::clock_t cpu0 = std::clock();
    t0 = Clock::now();
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) {
      pool.emplace_back([&] {
        std::unique_ptr<vl::MujocoWorker> w;
        Check(ev->MakeWorker(&w), "worker");
        for (;;) {
          const int k = next.fetch_add(1);
          if (k >= mujoco_poses) break;
          const vl::StartPose& p = poses[static_cast<std::size_t>(k) * poses.size() / static_cast<std::size_t>(mujoco_poses)];
          Check(w->Prepare(terrain, p.position), "prepare");
          if (w->Stand(p) != vl::Outcome::kSuccess) {
            trials += static_cast<std::uint64_t>(6 * mujoco_trials);  // a failed standing check decides them all
            continue;
          }
          for (int c = 0; c < vl::kNumCommands; ++c) {
            for (int i = 0; i < mujoco_trials; ++i) {
              // Trial 0 keeps the seed of the one-trial runs (k * 6 + c).
              const std::uint64_t seed = static_cast<std::uint64_t>(k * 6 + c) + 1000003u * static_cast<std::uint64_t>(i);
              succ += w->RunTrial(static_cast<vl::Command>(c), seed).outcome == vl::Outcome::kSuccess;
              ++trials;
            }
          }
        }
        steps += w->physics_steps();
        compiles += w->compiles();
        reruns += w->reruns();
      });
    }
    for (auto& th : pool) th.join();
    const double s = Seconds(Clock::now() - t0);
    const double cpu_s = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
    const double rate = trials.load() / s;
    mj_rate_best = std::max(mj_rate_best, rate);
    std::printf("{\"bench\":\"sim_throughput\",\"case\":\"mujoco_patch\",\"backend\":\"mujoco\",\"trials_per_s\":%.1f,"
                "\"threads\":%d,\"trials\":%llu,\"success_rate\":%.3f,\"physics_steps_per_s\":%.0f,\"poses\":%d,"
                "\"trials_per_command\":%d,\"compiles\":%d,\"reruns\":%llu,\"trials_per_cpu_s\":%.1f}\n",
                rate, threads, static_cast<unsigned long long>(trials.load()),
                static_cast<double>(succ) / std::max<std::uint64_t>(1, trials), steps.load() / s, mujoco_poses,
                mujoco_trials, compiles.load(), static_cast<unsigned long long>(reruns.load()),
                trials.load() / std::max(cpu_s, 1e-9));
  }
  const double paper_trials = 1e5 * 36 * 6 * 10;
  std::printf("{\"bench\":\"sim_throughput\",\"case\":\"patch_estimate\",\"backend\":\"kinematic\",\"trials_per_s\":%.0f,"
              "\"threads\":2,\"hours_per_patch\":%.3f,\"hours_per_patch_1core\":%.3f}\n",
              kin_rate_best, paper_trials / kin_rate_best / 3600.0, paper_trials / kin_rate_1 / 3600.0);
  std::printf("{\"bench\":\"sim_throughput\",\"case\":\"patch_estimate\",\"backend\":\"mujoco\",\"trials_per_s\":%.1f,"
              "\"threads\":2,\"hours_per_patch\":%.0f}\n",
              mj_rate_best, paper_trials / mj_rate_best / 3600.0);
  return 0;
}
