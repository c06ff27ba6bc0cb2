// ray_walk: the ray-walk kernels (kernels/ray_walk.hpp) on one synthetic LiDAR sweep, every
// compiled variant this CPU runs side by side with the scalar reference, in one run.
//
// Sweep: a 32 x 900 dome (elevations -45 .. +45 degrees, as the RS-BPearl) from a sensor 0.6 m
// above flat ground at 0.1 m voxels; rays that point down return from the ground, the others at
// a pseudo-random 2 .. 15 m, and PrepChains cuts those beyond the 10 m maximum range (no hit), as
// the map does. Scratch grid 256 x 240 x 240 (the map's for 10 m). Each timed pass of a variant
// prepares all rays (PrepChains, "prep_ms_p50") and, separately, marks all chains into cleared
// bitmaps (MarkChains, "ms_p50"; clearing is not timed). Every variant's chains and bitmaps must
// equal scalar's ("equal").
// One JSON line per variant:
//   {"bench":"ray_walk","variant":"avx2","rays":..,"chains":..,"steps":..,"ms_p50":..,
//    "ns_per_step":..,"speedup_vs_scalar":..,"prep_ms_p50":..,"prep_ns_per_ray":..,
//    "prep_speedup_vs_scalar":..,"equal":true}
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

namespace {

using namespace voxtrav::kernels;

constexpr std::int64_t kNx = 256, kNy = 240, kNz = 240;
constexpr std::int64_t kVoxels = kNx * kNy * kNz;
constexpr double kRes = 0.1, kMaxRange = 10.0;

std::vector<ScanRay> SweepRays() {
  std::vector<ScanRay> rays;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> far(2.0, 15.0);
  const double o[3] = {12.83, 12.41, 12.6};  // metres, inside the grid's middle
  const double pi = std::acos(-1.0);
  for (int ring = 0; ring < 32; ++ring) {
    const double el = (-45.0 + 90.0 * ring / 31.0) * pi / 180.0;
    for (int k = 0; k < 900; ++k) {
      const double az = 2.0 * pi * k / 900.0;
      const double d[3] = {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
      double len = far(rng);
      if (d[2] < -1e-3) len = std::min(len, 0.6 / -d[2]);
      ScanRay r;
      r.ox = static_cast<float>(o[0]);
      r.oy = static_cast<float>(o[1]);
      r.oz = static_cast<float>(o[2]);
      r.ex = static_cast<float>(o[0] + d[0] * len);
      r.ey = static_cast<float>(o[1] + d[1] * len);
      r.ez = static_cast<float>(o[2] + d[2] * len);
      rays.push_back(r);
    }
  }
  return rays;
}

RayPrepParams SweepParams() {
  RayPrepParams p;
  p.inv_res = 1.0 / kRes;
  p.range_m = kMaxRange;
  p.grid_limit = 4194304.0;
  p.nx = static_cast<std::int32_t>(kNx);
  p.ny = static_cast<std::int32_t>(kNy);
  return p;
}

bool SameChains(const std::vector<WalkChain>& a, const std::vector<WalkChain>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(WalkChain)) == 0);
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
  const std::vector<ScanRay> rays = SweepRays();
  const RayPrepParams params = SweepParams();
  const std::size_t bytes = static_cast<std::size_t>(kVoxels / 8 + 8);
  std::vector<std::uint8_t> miss(bytes), hit(bytes), ref_miss, ref_hit;
  std::vector<WalkChain> chains(rays.size()), ref_chains;
  const CpuFeatures cpu = DetectCpuFeatures();
  double scalar_ms = 0, scalar_prep_ms = 0;
  for (int v = 0; v < kVariantCount; ++v) {
    const auto variant = static_cast<Variant>(v);
    if (!VariantRunnable(variant, cpu)) continue;
    RayWalkKernel k;
    if (!ResolveRayWalk(variant, &k).ok()) return 1;
    if (k.variant != variant) continue;  // avx512vnni / neondot run the avx2 / neon walk
    std::vector<double> prep_ms, ms;
    std::size_t n = 0;
    for (int r = 0; r < reps; ++r) {
      RayPrepStats stats;
      const auto a = std::chrono::steady_clock::now();
      n = k.prep(rays.data(), rays.size(), params, chains.data(), &stats);
      prep_ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
    }
    const std::vector<WalkChain> mine(chains.begin(), chains.begin() + static_cast<long>(n));
    std::uint64_t steps = 0;
    for (const WalkChain& c : mine) steps += c.steps;
    for (int r = 0; r < reps; ++r) {
      std::memset(miss.data(), 0, bytes);
      std::memset(hit.data(), 0, bytes);
      const WalkBitmaps bm{miss.data(), hit.data(), kVoxels, nullptr};
      const auto a = std::chrono::steady_clock::now();
      k.mark(mine.data(), mine.size(), bm);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
    }
    // The junk bit's byte and the padding after it are not part of the result.
    std::fill(miss.begin() + kVoxels / 8, miss.end(), 0);
    std::fill(hit.begin() + kVoxels / 8, hit.end(), 0);
    const double p50 = Percentile(ms, 0.5), prep_p50 = Percentile(prep_ms, 0.5);
    if (variant == Variant::kScalar) {
      ref_miss = miss;
      ref_hit = hit;
      ref_chains = mine;
      scalar_ms = p50;
      scalar_prep_ms = prep_p50;
    }
    std::printf(
        "{\"bench\":\"ray_walk\",\"variant\":\"%s\",\"rays\":%zu,\"chains\":%zu,"
        "\"steps\":%llu,\"ms_p50\":%.3f,\"ns_per_step\":%.3f,\"speedup_vs_scalar\":%.2f,"
        "\"prep_ms_p50\":%.3f,\"prep_ns_per_ray\":%.2f,\"prep_speedup_vs_scalar\":%.2f,"
        "\"equal\":%s}\n",
        VariantName(variant), rays.size(), mine.size(), static_cast<unsigned long long>(steps), p50,
        p50 * 1e6 / static_cast<double>(steps), scalar_ms / p50, prep_p50,
        prep_p50 * 1e6 / static_cast<double>(rays.size()), scalar_prep_ms / prep_p50,
        miss == ref_miss && hit == ref_hit && SameChains(mine, ref_chains) ? "true" : "false");
  }
  return 0;
}
