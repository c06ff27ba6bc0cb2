// lidar_sim: ray-casting throughput of the LiDAR simulator on the demo scene.
//
// A "frame" is one 10 Hz sweep of both default sensors (front + back, 2 x 32 x 900 = 57,600 rays)
// with the robot walking DemoPath at 1 m/s, noise and dropouts on. Frames are taken at times
// spread over the whole loop, so every part of the scene is seen. Cases (one JSON line each):
//   demo_scene_1thread    SimulateSweep, both sensors, on the calling thread
//   demo_scene_2threads   SimulateSweepParallel with 2 threads per sensor
//   raycast_bvh           Scene::Raycast on a fixed sample of the frames' rays
//   raycast_brute_force   Scene::RaycastBruteForce on the same rays (the baseline), with the
//                         BVH's speed-up over it (ratio of the CPU-time rates)
// Keys: rays (per frame, or in the sample), rays_per_s, ms_per_sweep_p50, threads. The frames
// are run in `passes` identical passes (the same work each time); demo_scene_* report rays_per_s
// and ms_per_sweep_p50 (median wall time of one frame, both sensors) of the fastest pass, the one
// least disturbed by other processes on a shared machine, and rays_per_s_median_pass alongside.
// rays_per_cpu_s divides by the process CPU time of that pass instead of wall time (for one thread:
// the throughput of one core while it runs this code, insensitive to time-slicing by other load).
// raycast_* report rays_per_s over all repetitions.
//
// Usage: bench_lidar_sim [frames [passes]]   (default 60 frames, 3 passes)

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <vector>

#include "voxtrav/sim/lidar/demo_scene.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"
#include "voxtrav/sim/scene.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using voxtrav::Status;
namespace vs = voxtrav::sim;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// CPU time of the whole process (all threads), seconds.
double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

void Check(const Status& s, const char* what) {
  if (!s.ok()) {
    std::fprintf(stderr, "lidar_sim: %s: %s\n", what, s.message());
    std::exit(1);
  }
}

struct Ray {
  Eigen::Vector3d origin;
  Eigen::Vector3d dir;
};

}  // namespace

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::max(1, std::atoi(argv[1])) : 60;
  const int passes = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  vs::Scene scene;
  Check(vs::MakeDemoScene(&scene), "demo scene");
  vs::Trajectory traj;
  Check(vs::Trajectory::Create(vs::DemoPath(), *scene.ground(), vs::TrajectoryConfig{}, &traj),
        "trajectory");
  const vs::LidarMount mounts[2] = {vs::FrontLidarMount(), vs::BackLidarMount()};
  vs::SweepOutput out[2];
  for (int m = 0; m < 2; ++m) Check(out[m].Allocate(mounts[m].pattern), "allocate");
  const std::size_t rays_per_frame =
      mounts[0].pattern.rays_per_sweep() + mounts[1].pattern.rays_per_sweep();
  std::fprintf(stderr, "lidar_sim: %zu objects, %zu triangles, %zu BVH nodes, depth %d\n",
               scene.object_count(), scene.triangle_count(), scene.bvh_node_count(),
               scene.bvh_depth());

  auto frame_time = [&](int f) { return traj.period() * f / frames; };
  std::size_t returns = 0;
  for (const int threads : {1, 2}) {
    // Warm up (page in the scene and the outputs).
    for (int m = 0; m < 2; ++m) {
      Check(vs::SimulateSweep(scene, traj, mounts[m], 0.0, 1, &out[m]), "sweep");
    }
    std::vector<double> best_ms;
    std::vector<double> pass_rates;
    double best_total = 0.0;
    double best_cpu = 0.0;
    for (int pass = 0; pass < passes; ++pass) {
      std::vector<double> ms;
      double total = 0.0;
      returns = 0;
      const double cpu0 = ProcessCpuSeconds();
      for (int f = 0; f < frames; ++f) {
        const auto t0 = Clock::now();
        for (int m = 0; m < 2; ++m) {
          if (threads == 1) {
            Check(vs::SimulateSweep(scene, traj, mounts[m], frame_time(f), f, &out[m]), "sweep");
          } else {
            Check(vs::SimulateSweepParallel(scene, traj, mounts[m], frame_time(f), f, threads,
                                            &out[m]),
                  "sweep");
          }
        }
        const double sec = Seconds(Clock::now() - t0);
        total += sec;
        ms.push_back(1e3 * sec);
        returns += out[0].returns + out[1].returns;
      }
      const double cpu = ProcessCpuSeconds() - cpu0;
      pass_rates.push_back(static_cast<double>(rays_per_frame) * frames / total);
      if (pass == 0 || total < best_total) {
        best_total = total;
        best_cpu = cpu;
        best_ms = ms;
      }
    }
    const double rays = static_cast<double>(rays_per_frame);
    std::printf(
        "{\"bench\":\"lidar_sim\",\"case\":\"demo_scene_%s\",\"rays\":%zu,\"rays_per_s\":%.0f,"
        "\"ms_per_sweep_p50\":%.3f,\"threads\":%d,\"rays_per_s_median_pass\":%.0f,"
        "\"rays_per_cpu_s\":%.0f,\"frames\":%d,\"passes\":%d,\"return_fraction\":%.3f}\n",
        threads == 1 ? "1thread" : "2threads", rays_per_frame, rays * frames / best_total,
        Median(best_ms), threads, Median(pass_rates), rays * frames / best_cpu, frames, passes,
        static_cast<double>(returns) / (rays * frames));
    std::fflush(stdout);
  }

  // The same rays for the BVH and the brute-force baseline: every 97th ray of each frame's sweeps
  // (origins and directions exactly as the simulator casts them).
  std::vector<Ray> rays;
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < 2; ++m) {
      Check(vs::SimulateSweep(scene, traj, mounts[m], frame_time(f), f, &out[m]), "sweep");
      const vs::LidarPattern& p = mounts[m].pattern;
      for (std::size_t i = static_cast<std::size_t>(f) % 97; i < p.rays_per_sweep(); i += 97 * 8) {
        const int ring = static_cast<int>(i / static_cast<std::size_t>(p.azimuth_steps));
        const int k = static_cast<int>(i % static_cast<std::size_t>(p.azimuth_steps));
        const Eigen::Isometry3d& T = out[m].T_world_sensor[static_cast<std::size_t>(k)];
        rays.push_back({T.translation(), T.linear() * p.DirectionSensor(ring, k)});
      }
    }
  }
  const double t_min = mounts[0].pattern.range_min_m;
  const double t_max = mounts[0].pattern.range_max_m;
  // Returns wall seconds; *cpu_s gets the process CPU seconds.
  auto run = [&](bool bvh, int reps, std::size_t* hits, double* cpu_s) {
    const double cpu0 = ProcessCpuSeconds();
    const auto t0 = Clock::now();
    std::size_t h = 0;
    for (int r = 0; r < reps; ++r) {
      for (const Ray& ray : rays) {
        vs::Hit hit;
        const bool ok = bvh ? scene.Raycast(ray.origin, ray.dir, t_min, t_max, &hit)
                            : scene.RaycastBruteForce(ray.origin, ray.dir, t_min, t_max, &hit);
        h += ok ? 1 : 0;
      }
    }
    *hits = h;
    const double wall = Seconds(Clock::now() - t0);
    *cpu_s = ProcessCpuSeconds() - cpu0;
    return wall;
  };
  std::size_t hits_bvh = 0;
  std::size_t hits_brute = 0;
  const int bvh_reps = 200;
  double cpu_bvh = 0.0;
  double cpu_brute = 0.0;
  const double s_bvh = run(true, bvh_reps, &hits_bvh, &cpu_bvh);
  const double s_brute = run(false, 1, &hits_brute, &cpu_brute);
  const double n = static_cast<double>(rays.size());
  const double bvh_cpu_rate = n * bvh_reps / cpu_bvh;
  const double brute_cpu_rate = n / cpu_brute;
  std::printf(
      "{\"bench\":\"lidar_sim\",\"case\":\"raycast_bvh\",\"rays\":%zu,\"rays_per_s\":%.0f,"
      "\"rays_per_cpu_s\":%.0f,\"threads\":1,\"hit_fraction\":%.3f}\n",
      rays.size(), n * bvh_reps / s_bvh, bvh_cpu_rate,
      static_cast<double>(hits_bvh) / (n * bvh_reps));
  // The speed-up compares CPU-time rates: both cases ran at different moments on a shared machine.
  std::printf(
      "{\"bench\":\"lidar_sim\",\"case\":\"raycast_brute_force\",\"rays\":%zu,"
      "\"rays_per_s\":%.0f,\"rays_per_cpu_s\":%.0f,\"threads\":1,\"hit_fraction\":%.3f,"
      "\"bvh_speedup\":%.1f}\n",
      rays.size(), n / s_brute, brute_cpu_rate, static_cast<double>(hits_brute) / n,
      bvh_cpu_rate / brute_cpu_rate);
  if (hits_brute * bvh_reps != hits_bvh) {
    std::fprintf(stderr, "lidar_sim: BVH and brute force disagree on the hit count\n");
    return 1;
  }
  return 0;
}
