// ray_walk: the ray-walk kernels (kernels/ray_walk.hpp) on one synthetic LiDAR sweep, every
// compiled variant this CPU runs side by side with the scalar reference, in one run.
//
// Sweep: a 32 x 900 dome (elevations -45 .. +45 degrees, as the RS-BPearl) from a sensor 0.6 m
// above flat ground at 0.1 m voxels; rays that point down end on the ground (a hit), the others
// at a pseudo-random 2 .. 15 m and are cut at the 10 m maximum range (no hit), as the map does.
// The chains are prepared once with the map's SegmentWalker into a 256 x 240 x 240 scratch grid
// (the map's for 10 m); each timed pass marks all of them into cleared bitmaps (clearing is not
// timed). Every variant's bitmaps must equal scalar's ("equal").
// One JSON line per variant:
//   {"bench":"ray_walk","variant":"avx2","chains":..,"steps":..,"ms_p50":..,"ns_per_step":..,
//    "speedup_vs_scalar":..,"equal":true}
//   bench_ray_walk [--reps N]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/cpu_features.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/kernels/ray_walk.hpp"
#include "voxtrav/runtime/map/voxel_traversal.hpp"

namespace {

using namespace voxtrav::kernels;

constexpr std::int64_t kNx = 256, kNy = 240, kNz = 240;
constexpr std::int64_t kVoxels = kNx * kNy * kNz;
constexpr double kRes = 0.1, kMaxRange = 10.0;

std::vector<WalkChain> SweepChains(std::uint64_t* steps) {
  std::vector<WalkChain> chains;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> far(2.0, 15.0);
  const double o[3] = {12.83, 12.41, 12.6};  // metres, inside the grid's middle
  const double pi = std::acos(-1.0);
  const std::int64_t stride[3] = {1, kNx, kNx * kNy};
  *steps = 0;
  for (int ring = 0; ring < 32; ++ring) {
    const double el = (-45.0 + 90.0 * ring / 31.0) * pi / 180.0;
    for (int k = 0; k < 900; ++k) {
      const double az = 2.0 * pi * k / 900.0;
      const double d[3] = {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
      double len = far(rng);
      bool hit = false;
      if (d[2] < -1e-3) {
        const double ground = 0.6 / -d[2];
        if (ground < len) {
          len = ground;
          hit = len <= kMaxRange;
        }
      }
      len = std::min(len, kMaxRange);
      voxtrav::map::SegmentWalker w;
      w.Init(o[0] / kRes, o[1] / kRes, o[2] / kRes, (o[0] + d[0] * len) / kRes,
             (o[1] + d[1] * len) / kRes, (o[2] + d[2] * len) / kRes);
      const std::int64_t lin =
          (static_cast<std::int64_t>(w.start()[2]) * kNy + w.start()[1]) * kNx + w.start()[0];
      chains.push_back(voxtrav::map::ToWalkChain(w, lin, stride, hit));
      *steps += chains.back().steps;
    }
  }
  return chains;
}

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 50;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--reps") == 0) reps = std::max(3, std::atoi(argv[i + 1]));
  }
  std::uint64_t steps = 0;
  const std::vector<WalkChain> chains = SweepChains(&steps);
  const std::size_t bytes = static_cast<std::size_t>(kVoxels / 8 + 8);
  std::vector<std::uint8_t> miss(bytes), hit(bytes), ref_miss, ref_hit;
  const CpuFeatures cpu = DetectCpuFeatures();
  double scalar_ms = 0;
  for (int v = 0; v < kVariantCount; ++v) {
    const auto variant = static_cast<Variant>(v);
    if (!VariantRunnable(variant, cpu)) continue;
    RayWalkKernel k;
    if (!ResolveRayWalk(variant, &k).ok()) return 1;
    if (k.variant != variant) continue;  // avx512vnni / neondot run the avx2 / neon walk
    std::vector<double> ms;
    for (int r = 0; r < reps; ++r) {
      std::memset(miss.data(), 0, bytes);
      std::memset(hit.data(), 0, bytes);
      const WalkBitmaps bm{miss.data(), hit.data(), kVoxels, nullptr};
      const auto a = std::chrono::steady_clock::now();
      k.mark(chains.data(), chains.size(), bm);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
    }
    // The junk bit's byte and the padding after it are not part of the result.
    std::fill(miss.begin() + kVoxels / 8, miss.end(), 0);
    std::fill(hit.begin() + kVoxels / 8, hit.end(), 0);
    if (variant == Variant::kScalar) {
      ref_miss = miss;
      ref_hit = hit;
    }
    const double p50 = Percentile(ms, 0.5);
    if (variant == Variant::kScalar) scalar_ms = p50;
    std::printf(
        "{\"bench\":\"ray_walk\",\"variant\":\"%s\",\"chains\":%zu,\"steps\":%llu,"
        "\"ms_p50\":%.3f,\"ns_per_step\":%.3f,\"speedup_vs_scalar\":%.2f,\"equal\":%s}\n",
        VariantName(variant), chains.size(), static_cast<unsigned long long>(steps), p50,
        p50 * 1e6 / static_cast<double>(steps), scalar_ms / p50,
        miss == ref_miss && hit == ref_hit ? "true" : "false");
  }
  return 0;
}
