// map_vs_octomap: the same simulated frames into voxtrav's OccupancyMap (1 and 2 threads) and
// into OctoMap's insertPointCloud, side by side in one run.
//
// Frames: two RS-BPearl-like domes (FrontLidarMount, BackLidarMount: 2 x 32 x 900 = 57,600 rays
// per frame) on a robot walking the demo loop at 5 m/s (0.5 m per 0.1 s frame). Points are
// simulated at their firing-time poses and transformed to the world; every ray of one sweep
// uses the sensor origin at the sweep's middle azimuth step, so both maps get exactly the same
// rays (OctoMap's insertPointCloud takes one origin per cloud). Each sweep is one
// insertPointCloud call and one Integrate call (same dedup scope). Resolution 0.1 m, max range
// 10 m, OctoMap's default probabilities for both. Simulation is not timed.
//
// Isolation: each of the three passes runs in its own forked process, so peak RSS (VmHWM) is
// per pass; *_rss_growth_mb is the growth from just before the map was created.
// iou: occupied-cell IoU of the 80 x 80 x 40 window (window.hpp convention, the same sampling
// for both maps) summed over a window every 10 frames.
//
// Timing: *_ms_* are wall-clock per frame (both sweeps); *_cpu_ms_p50 are the calling thread's
// CPU time (robust to other load on a shared machine; for 1 thread they equal wall time on an
// idle one), speedup_cpu their ratio.
//
// Rounds (--rounds, default 3): the four passes (voxtrav 1 thread, 2 threads, OctoMap, voxtrav 1
// thread with the scalar ray walk) run back to back that many times; the times and speed-ups
// reported are the median round's (per-round ratios), speedup_min / speedup_2t_min the worst
// round's; memory, IoU, window time, the p90s, the CPU times (speedup_cpu) and the map comparison
// are round 0's.
//
// Output: one JSON line. The issue's keys: bench, rays_per_frame, voxtrav_ms_p50 (1 thread),
// voxtrav_2t_ms_p50 (2 threads), octomap_ms_p50, speedup / speedup_2t (octomap p50 over voxtrav
// p50), iou, voxtrav_peak_rss_mb / octomap_peak_rss_mb (VmHWM of the pass's process, which also
// holds the simulator), window_extract_ms_p50 (80 x 80 x 40 window, every frame). Extras: frames,
// *_ms_p90, voxtrav_map_mb (OccupancyMap::memory_bytes, fixed at Plan), *_rss_growth_mb,
// voxtrav_2t_peak_rss_mb, voxtrav_bricks_evicted, *_cpu_ms_p50, speedup_cpu; walk_variant (the
// ray-walk kernel the map chose), voxtrav_scalar_walk_ms_p50 (a fourth pass: 1 thread with the
// scalar ray walk, the kernel's reference), walk_speedup_vs_scalar, and scalar_walk_same_map
// (its windows equal the chosen variant's).
// CPU placement (--pin-cpu, default: the first CPU this process may run on; -1: none): the
// single-thread passes (voxtrav 1 thread, OctoMap, the scalar walk) are pinned to that one CPU,
// so their ratio does not depend on which core the OS picked for each process (the vCPUs of a
// cloud guest can differ by 30% in speed); the 2-thread pass is not pinned. pinned_cpu says
// which CPU was used.
// --only-voxtrav runs just one voxtrav pass in-process (for profiling; --threads 1 or 2).
#include <octomap/OcTree.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/kernels/ray_walk.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/runtime/map/window.hpp"
#include "voxtrav/sim/lidar/demo_scene.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"

namespace {

using voxtrav::map::OccupancyMap;
using voxtrav::map::ScanRay;
namespace sim = voxtrav::sim;

constexpr double kFrameS = 0.1;
constexpr double kSpeed = 5.0;  // m/s: 0.5 m per frame
constexpr int kIouEvery = 10;

double ReadStatusMb(const char* field) {
  std::ifstream f("/proc/self/status");
  std::string line;
  const std::size_t n = std::strlen(field);
  while (std::getline(f, line)) {
    if (line.compare(0, n, field) == 0) return std::stod(line.substr(n + 1)) / 1024.0;  // kB
  }
  return 0.0;
}

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

struct PassResult {
  std::vector<double> ms;              // per frame (both sweeps), wall time
  std::vector<double> cpu_ms;          // per frame, CPU time of the calling thread
  std::vector<double> window_ms;       // per frame (voxtrav only)
  std::vector<std::uint32_t> windows;  // concatenated; each window prefixed by its size
  double peak_rss_mb = 0, base_rss_mb = 0, map_mb = 0;
  double evicted = 0;
};

void WriteAll(int fd, const void* p, std::size_t n) {
  const char* c = static_cast<const char*>(p);
  while (n > 0) {
    const ssize_t w = ::write(fd, c, n);
    if (w <= 0) _exit(3);
    c += w;
    n -= static_cast<std::size_t>(w);
  }
}

template <typename T>
void WriteVec(int fd, const std::vector<T>& v) {
  const std::uint64_t n = v.size();
  WriteAll(fd, &n, sizeof n);
  WriteAll(fd, v.data(), n * sizeof(T));
}

template <typename T>
bool ReadVec(const std::vector<char>& buf, std::size_t* off, std::vector<T>* v) {
  std::uint64_t n = 0;
  if (*off + sizeof n > buf.size()) return false;
  std::memcpy(&n, buf.data() + *off, sizeof n);
  *off += sizeof n;
  if (*off + n * sizeof(T) > buf.size()) return false;
  v->resize(n);
  std::memcpy(v->data(), buf.data() + *off, n * sizeof(T));
  *off += n * sizeof(T);
  return true;
}

struct World {
  sim::Scene scene;
  sim::Trajectory trajectory;
  sim::LidarMount mounts[2] = {sim::FrontLidarMount(), sim::BackLidarMount()};
  sim::SweepOutput sweeps[2];
};

bool MakeWorld(World* w) {
  if (!sim::MakeDemoScene(&w->scene).ok()) return false;
  sim::TrajectoryConfig tc;
  tc.speed_mps = kSpeed;
  if (!sim::Trajectory::Create(sim::DemoPath(), *w->scene.ground(), tc, &w->trajectory).ok()) {
    return false;
  }
  for (int s = 0; s < 2; ++s) {
    if (!w->sweeps[s].Allocate(w->mounts[s].pattern).ok()) return false;
  }
  return true;
}

// World points of sweep s with the sweep's middle-step origin. NaN points are dropped for
// OctoMap; for voxtrav they become no-return rays (ignored: no_return_clear_range_m = 0).
void SweepRays(const World& w, int s, std::vector<ScanRay>* rays, octomap::Pointcloud* cloud,
               octomap::point3d* origin) {
  const sim::SweepOutput& sw = w.sweeps[s];
  const Eigen::Vector3d o = sw.T_world_sensor[static_cast<std::size_t>(sw.width / 2)].translation();
  *origin = octomap::point3d(static_cast<float>(o.x()), static_cast<float>(o.y()),
                             static_cast<float>(o.z()));
  rays->clear();
  cloud->clear();
  for (int ring = 0; ring < sw.height; ++ring) {
    for (int k = 0; k < sw.width; ++k) {
      const sim::LidarPoint& p = sw.at(ring, k);
      ScanRay r;
      r.ox = static_cast<float>(o.x());
      r.oy = static_cast<float>(o.y());
      r.oz = static_cast<float>(o.z());
      if (!std::isfinite(p.x)) {
        r.no_return = 1;
        r.ex = r.ox + 1.0f;
        r.ey = r.oy;
        r.ez = r.oz;
        rays->push_back(r);
        continue;
      }
      const Eigen::Vector3d e =
          sw.T_world_sensor[static_cast<std::size_t>(k)] * Eigen::Vector3d(p.x, p.y, p.z);
      r.ex = static_cast<float>(e.x());
      r.ey = static_cast<float>(e.y());
      r.ez = static_cast<float>(e.z());
      rays->push_back(r);
      cloud->push_back(r.ex, r.ey, r.ez);
    }
  }
}

enum class Pass { kVoxtrav1, kVoxtrav2, kOctomap, kVoxtrav1Scalar };

PassResult RunPass(Pass pass, int frames, std::size_t budget) {
  PassResult res;
  World w;
  if (!MakeWorld(&w)) _exit(4);
  std::vector<ScanRay> rays;
  rays.reserve(32 * 900);
  octomap::Pointcloud cloud;
  cloud.reserve(32 * 900);
  octomap::point3d origin;
  res.base_rss_mb = ReadStatusMb("VmRSS:");

  OccupancyMap map;
  voxtrav::map::WindowExtractor window;
  std::unique_ptr<octomap::OcTree> tree;
  if (pass == Pass::kOctomap) {
    tree = std::make_unique<octomap::OcTree>(0.1);
  } else {
    voxtrav::map::MapConfig c;
    c.memory_budget_bytes = budget;
    c.num_threads = pass == Pass::kVoxtrav2 ? 2 : 1;
    c.max_origin_spread_m = 0.5;
    c.max_rays_per_scan = 32 * 900;
    const voxtrav::Status st =
        pass == Pass::kVoxtrav1Scalar ? map.Plan(c, voxtrav::kernels::Variant::kScalar) : map.Plan(c);
    if (!st.ok()) {
      std::fprintf(stderr, "plan: %s\n", st.message());
      _exit(5);
    }
    if (!window.Plan().ok()) _exit(6);
    res.map_mb = static_cast<double>(map.memory_bytes()) / (1024.0 * 1024.0);
  }

  for (int f = 0; f < frames; ++f) {
    const double t0 = f * kFrameS;
    double ms = 0, cpu_ms = 0;
    for (int s = 0; s < 2; ++s) {
      if (!sim::SimulateSweep(w.scene, w.trajectory, w.mounts[s], t0,
                              1000 + static_cast<std::uint64_t>(f) * 2 + s, &w.sweeps[s])
               .ok()) {
        _exit(7);
      }
      SweepRays(w, s, &rays, &cloud, &origin);
      const double c0 = ThreadCpuMs();
      const auto a = std::chrono::steady_clock::now();
      if (pass == Pass::kOctomap) {
        tree->insertPointCloud(cloud, origin, 10.0);
      } else {
        const Eigen::Vector3d center = w.trajectory.T_world_base(t0).translation();
        if (!map.Integrate(rays.data(), rays.size(), center).ok()) _exit(8);
      }
      ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
      cpu_ms += ThreadCpuMs() - c0;
    }
    res.ms.push_back(ms);
    res.cpu_ms.push_back(cpu_ms);
    // Window at the end of the frame.
    const double t1 = t0 + kFrameS;
    const Eigen::Vector3d base = w.trajectory.T_world_base(t1).translation();
    const double yaw = w.trajectory.Yaw(t1);
    const bool record = (f + 1) % kIouEvery == 0;
    if (pass == Pass::kOctomap) {
      if (!record) continue;
      std::vector<std::uint32_t> cells;
      for (int i = 0; i < voxtrav::map::kWindowNx; ++i) {
        for (int j = 0; j < voxtrav::map::kWindowNy; ++j) {
          for (int k = 0; k < voxtrav::map::kWindowNz; ++k) {
            const voxtrav::map::VoxelKey v = voxtrav::map::WindowCellVoxel(0.1, base, yaw, i, j, k);
            const octomap::OcTreeKey key(static_cast<octomap::key_type>(v.x + 32768),
                                         static_cast<octomap::key_type>(v.y + 32768),
                                         static_cast<octomap::key_type>(v.z + 32768));
            const octomap::OcTreeNode* n = tree->search(key);
            if (n != nullptr && tree->isNodeOccupied(n)) {
              cells.push_back(voxtrav::map::PackWindowCoord(static_cast<std::uint32_t>(i),
                                                            static_cast<std::uint32_t>(j),
                                                            static_cast<std::uint32_t>(k)));
            }
          }
        }
      }
      res.windows.push_back(static_cast<std::uint32_t>(cells.size()));
      res.windows.insert(res.windows.end(), cells.begin(), cells.end());
    } else {
      const auto a = std::chrono::steady_clock::now();
      if (!window.Extract(map, base, yaw).ok()) _exit(9);
      res.window_ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
      if (record) {
        res.windows.push_back(static_cast<std::uint32_t>(window.size()));
        res.windows.insert(res.windows.end(), window.data(), window.data() + window.size());
      }
    }
  }
  res.peak_rss_mb = ReadStatusMb("VmHWM:");
  if (pass != Pass::kOctomap) res.evicted = static_cast<double>(map.counters().bricks_evicted);
  return res;
}

// The first CPU in this process's affinity mask, or -1.
int FirstAllowedCpu() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return -1;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &set)) return c;
  }
  return -1;
}

// Runs `pass` in a forked process; a single-thread pass is pinned to `pin_cpu` if it is >= 0.
bool RunForked(Pass pass, int frames, std::size_t budget, int pin_cpu, PassResult* out) {
  int fds[2];
  if (pipe(fds) != 0) return false;
  const pid_t pid = fork();
  if (pid < 0) return false;
  if (pid == 0) {
    close(fds[0]);
    if (pin_cpu >= 0 && pass != Pass::kVoxtrav2) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(pin_cpu, &set);
      if (sched_setaffinity(0, sizeof set, &set) != 0) {
        std::fprintf(stderr, "cannot pin to CPU %d: %s\n", pin_cpu, std::strerror(errno));
        _exit(11);
      }
    }
    const PassResult r = RunPass(pass, frames, budget);
    WriteVec(fds[1], r.ms);
    WriteVec(fds[1], r.cpu_ms);
    WriteVec(fds[1], r.window_ms);
    WriteVec(fds[1], r.windows);
    const std::vector<double> scalars = {r.peak_rss_mb, r.base_rss_mb, r.map_mb, r.evicted};
    WriteVec(fds[1], scalars);
    close(fds[1]);
    _exit(0);
  }
  close(fds[1]);
  std::vector<char> buf;
  char tmp[65536];
  for (;;) {
    const ssize_t n = read(fds[0], tmp, sizeof tmp);
    if (n <= 0) break;
    buf.insert(buf.end(), tmp, tmp + n);
  }
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "pass %d failed (status %d)\n", static_cast<int>(pass), status);
    return false;
  }
  std::size_t off = 0;
  std::vector<double> scalars;
  if (!ReadVec(buf, &off, &out->ms) || !ReadVec(buf, &off, &out->cpu_ms) ||
      !ReadVec(buf, &off, &out->window_ms) || !ReadVec(buf, &off, &out->windows) ||
      !ReadVec(buf, &off, &scalars) || scalars.size() != 4) {
    return false;
  }
  out->peak_rss_mb = scalars[0];
  out->base_rss_mb = scalars[1];
  out->map_mb = scalars[2];
  out->evicted = scalars[3];
  return true;
}

double WindowIoU(const std::vector<std::uint32_t>& a, const std::vector<std::uint32_t>& b) {
  std::size_t ia = 0, ib = 0, inter = 0, uni = 0;
  while (ia < a.size() && ib < b.size()) {
    const std::uint32_t na = a[ia++], nb = b[ib++];
    const std::set<std::uint32_t> sa(a.begin() + static_cast<long>(ia),
                                     a.begin() + static_cast<long>(ia + na));
    const std::set<std::uint32_t> sb(b.begin() + static_cast<long>(ib),
                                     b.begin() + static_cast<long>(ib + nb));
    ia += na;
    ib += nb;
    std::size_t i = 0;
    for (std::uint32_t k : sa) i += sb.count(k);
    inter += i;
    uni += sa.size() + sb.size() - i;
  }
  return uni == 0 ? 1.0 : static_cast<double>(inter) / static_cast<double>(uni);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"map_vs_octomap: voxtrav's map vs OctoMap insertPointCloud on the same frames"};
  int frames = 100;
  double budget_mb = 40;
  app.add_option("--frames", frames, "frames (0.5 m of walking each)")
      ->check(CLI::Range(10, 100000));
  app.add_option("--budget-mb", budget_mb, "voxtrav memory budget, MiB")
      ->check(CLI::Range(8.0, 4096.0));
  bool only_voxtrav = false;
  app.add_flag("--only-voxtrav", only_voxtrav, "run only a voxtrav pass, in-process (profiling)");
  int rounds = 3;
  app.add_option("--rounds", rounds, "times the four passes run (the median round is reported)")
      ->check(CLI::Range(1, 20));
  int only_threads = 1;
  app.add_option("--threads", only_threads, "threads of the --only-voxtrav pass")
      ->check(CLI::Range(1, 2));
  int pin_cpu = -2;
  app.add_option("--pin-cpu", pin_cpu,
                 "CPU of the single-thread passes (-2: the first allowed CPU, -1: no pinning)")
      ->check(CLI::Range(-2, CPU_SETSIZE - 1));
  CLI11_PARSE(app, argc, argv);
  if (pin_cpu == -2) pin_cpu = FirstAllowedCpu();
  const std::size_t budget = static_cast<std::size_t>(budget_mb * 1024 * 1024);
  if (only_voxtrav) {
    const PassResult r =
        RunPass(only_threads == 1 ? Pass::kVoxtrav1 : Pass::kVoxtrav2, frames, budget);
    std::printf(
        "{\"bench\":\"map_vs_octomap_voxtrav_only\",\"threads\":%d,\"voxtrav_ms_p50\":%.3f,"
        "\"voxtrav_cpu_ms_p50\":%.3f}\n",
        only_threads, Percentile(r.ms, 0.5), Percentile(r.cpu_ms, 0.5));
    return 0;
  }

  // Rounds: the four passes run back to back `rounds` times; each round gives its own ratios
  // (passes of one round are close in time, so a change in the shared machine's speed affects
  // both sides of a ratio more alike), and the line reports the median round. Memory, IoU and the
  // map comparison come from round 0 (they do not vary).
  std::vector<double> s1, s2, sw, t1, t2, to, ts;
  PassResult v1, v2, om, vs;
  for (int r = 0; r < rounds; ++r) {
    PassResult a, b, c, d;
    if (!RunForked(Pass::kVoxtrav1, frames, budget, pin_cpu, &a) ||
        !RunForked(Pass::kVoxtrav2, frames, budget, pin_cpu, &b) ||
        !RunForked(Pass::kOctomap, frames, budget, pin_cpu, &c) ||
        !RunForked(Pass::kVoxtrav1Scalar, frames, budget, pin_cpu, &d)) {
      return 1;
    }
    const double pa = Percentile(a.ms, 0.5), pb = Percentile(b.ms, 0.5),
                 pc = Percentile(c.ms, 0.5), pd = Percentile(d.ms, 0.5);
    t1.push_back(pa);
    t2.push_back(pb);
    to.push_back(pc);
    ts.push_back(pd);
    s1.push_back(pc / pa);
    s2.push_back(pc / pb);
    sw.push_back(pd / pa);
    if (r == 0) {
      v1 = std::move(a);
      v2 = std::move(b);
      om = std::move(c);
      vs = std::move(d);
    }
  }
  voxtrav::kernels::RayWalkKernel walk;
  if (!voxtrav::kernels::ResolveRayWalk(voxtrav::kernels::ActiveVariant(), &walk).ok()) return 1;
  std::printf(
      "{\"bench\":\"map_vs_octomap\",\"rays_per_frame\":%d,\"frames\":%d,\"rounds\":%d,"
      "\"voxtrav_ms_p50\":%.3f,\"voxtrav_2t_ms_p50\":%.3f,\"octomap_ms_p50\":%.3f,"
      "\"speedup\":%.2f,\"speedup_2t\":%.2f,\"iou\":%.4f,"
      "\"voxtrav_peak_rss_mb\":%.1f,\"octomap_peak_rss_mb\":%.1f,"
      "\"window_extract_ms_p50\":%.4f,"
      "\"speedup_min\":%.2f,\"speedup_2t_min\":%.2f,"
      "\"voxtrav_ms_p90\":%.3f,\"voxtrav_2t_ms_p90\":%.3f,\"octomap_ms_p90\":%.3f,"
      "\"voxtrav_map_mb\":%.1f,\"voxtrav_rss_growth_mb\":%.1f,\"voxtrav_2t_peak_rss_mb\":%.1f,"
      "\"octomap_rss_growth_mb\":%.1f,\"voxtrav_bricks_evicted\":%.0f,"
      "\"voxtrav_cpu_ms_p50\":%.3f,\"octomap_cpu_ms_p50\":%.3f,\"speedup_cpu\":%.2f,"
      "\"walk_variant\":\"%s\",\"voxtrav_scalar_walk_ms_p50\":%.3f,"
      "\"walk_speedup_vs_scalar\":%.2f,\"scalar_walk_same_map\":%s,\"pinned_cpu\":%d}\n",
      2 * 32 * 900, frames, rounds, Percentile(t1, 0.5), Percentile(t2, 0.5), Percentile(to, 0.5),
      Percentile(s1, 0.5), Percentile(s2, 0.5), WindowIoU(v1.windows, om.windows), v1.peak_rss_mb,
      om.peak_rss_mb, Percentile(v1.window_ms, 0.5), *std::min_element(s1.begin(), s1.end()),
      *std::min_element(s2.begin(), s2.end()), Percentile(v1.ms, 0.9), Percentile(v2.ms, 0.9),
      Percentile(om.ms, 0.9), v1.map_mb, v1.peak_rss_mb - v1.base_rss_mb, v2.peak_rss_mb,
      om.peak_rss_mb - om.base_rss_mb, v1.evicted, Percentile(v1.cpu_ms, 0.5),
      Percentile(om.cpu_ms, 0.5), Percentile(om.cpu_ms, 0.5) / Percentile(v1.cpu_ms, 0.5),
      voxtrav::kernels::VariantName(walk.variant), Percentile(ts, 0.5), Percentile(sw, 0.5),
      vs.windows == v1.windows ? "true" : "false", pin_cpu);
  return 0;
}
