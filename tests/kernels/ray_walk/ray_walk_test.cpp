// Ray-walk kernels: the scalar reference against hand-worked chains, and every compiled variant
// against the scalar reference bit for bit on random chains (oblique, axis-aligned, exact ties,
// never-stepping axes, zero steps, hits and misses, batch sizes that leave lanes idle). Chains come
// from the map's own SegmentWalker (header-only, runtime/include), as in the map. The same for
// PrepChains: hand-worked rays (hit, cut, no-return cleared or skipped, non-finite, outside the
// grid), and every variant against the scalar one on random rays of every kind.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/cpu_features.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/kernels/ray_walk.hpp"
#include "voxtrav/runtime/map/voxel_traversal.hpp"

namespace voxtrav::kernels {
namespace {

// A cube of kEdge^3 voxels, x fastest, one bit each, plus one guard byte holding the junk bit.
constexpr std::int64_t kEdge = 64;
constexpr std::int64_t kVoxels = kEdge * kEdge * kEdge;
constexpr std::int64_t kJunkBit = kVoxels;
constexpr std::size_t kBytes = kVoxels / 8 + 1;

struct Bits {
  std::vector<std::uint8_t> miss = std::vector<std::uint8_t>(kBytes, 0);
  std::vector<std::uint8_t> hit = std::vector<std::uint8_t>(kBytes, 0);
  bool Miss(std::int64_t i) const { return (miss[static_cast<std::size_t>(i >> 3)] >> (i & 7)) & 1; }
  bool Hit(std::int64_t i) const { return (hit[static_cast<std::size_t>(i >> 3)] >> (i & 7)) & 1; }
  // Bitmaps without the guard byte (what the caller may read).
  std::vector<std::uint8_t> Visible(const std::vector<std::uint8_t>& b) const {
    return std::vector<std::uint8_t>(b.begin(), b.end() - 1);
  }
};

std::int64_t Lin(std::int64_t x, std::int64_t y, std::int64_t z) { return (z * kEdge + y) * kEdge + x; }

Variant Mark(const RayWalkKernel& k, const std::vector<WalkChain>& chains, Bits* b) {
  Variant ran = Variant::kNeon;
  const WalkBitmaps bm{b->miss.data(), b->hit.data(), kJunkBit, &ran};
  k.mark(chains.data(), chains.size(), bm);
  return ran;
}

// The variant whose ray-walk code runs for `v` (the registry's table).
Variant RayWalkCode(Variant v) { return FamilyVariant(Family::kRayWalk, v); }

RayWalkKernel Resolve(Variant v) {
  RayWalkKernel k;
  const Status st = ResolveRayWalk(v, &k);
  EXPECT_TRUE(st.ok()) << st.message();
  return k;
}

// The chain of segment a -> b (voxel units, inside the cube) as the map prepares it.
WalkChain SegmentChain(const double a[3], const double b[3], bool hit) {
  map::SegmentWalker w;
  w.Init(a[0], a[1], a[2], b[0], b[1], b[2]);
  const std::int64_t stride[3] = {1, kEdge, kEdge * kEdge};
  return map::ToWalkChain(w, Lin(w.start()[0], w.start()[1], w.start()[2]), stride, hit);
}

// Random segments of the shapes that matter: oblique, in a plane, along an axis, through exact
// voxel corners and edges (integer and half-integer end points give equal t values), zero length.
std::vector<WalkChain> RandomChains(std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<double> pos(24.0, 40.0);
  std::uniform_real_distribution<double> len(-23.0, 23.0);
  std::uniform_int_distribution<int> kind(0, 5);
  std::vector<WalkChain> out;
  for (int i = 0; i < n; ++i) {
    double a[3], b[3];
    const int k = kind(rng);
    for (int j = 0; j < 3; ++j) {
      a[j] = pos(rng);
      b[j] = a[j] + len(rng);
    }
    if (k == 1) b[2] = a[2];  // in a plane
    if (k == 2) {             // along x
      b[1] = a[1];
      b[2] = a[2];
    }
    if (k == 3) {  // integer end points: crossings through voxel edges and corners tie
      for (int j = 0; j < 3; ++j) {
        a[j] = std::floor(a[j]);
        b[j] = std::floor(b[j]);
      }
    }
    if (k == 4) {  // an exact diagonal from a half-integer point
      const double d = std::floor(len(rng));
      for (int j = 0; j < 3; ++j) {
        a[j] = std::floor(a[j]) + 0.5;
        b[j] = a[j] + (j == 1 ? -d : d);
      }
    }
    if (k == 5 && i % 3 == 0) {  // zero length
      for (int j = 0; j < 3; ++j) b[j] = a[j];
    }
    out.push_back(SegmentChain(a, b, (rng() & 3) != 0));
  }
  return out;
}

TEST(RayWalk, ScalarMarksTheChainAndTheHitVoxel) {
  const RayWalkKernel k = Resolve(Variant::kScalar);
  EXPECT_EQ(k.variant, Variant::kScalar);
  // Along +x from (10, 20, 30), 3 steps, a hit: misses at x = 10, 11, 12, hit (and miss) at 13.
  WalkChain along;
  along.lin = Lin(10, 20, 30);
  along.t[0] = 5;
  along.dt[0] = 10;
  along.t[1] = along.t[2] = kNeverSteps;
  along.stride[0] = 1;
  along.steps = 3;
  along.hit = 1;
  // A cut ray (no hit): from (40, 40, 40) one step -y then one -z at equal times (tie: y first).
  WalkChain cut;
  cut.lin = Lin(40, 40, 40);
  cut.t[0] = kNeverSteps;
  cut.t[1] = cut.t[2] = 7;
  cut.dt[1] = cut.dt[2] = 100;
  cut.stride[1] = -kEdge;
  cut.stride[2] = -kEdge * kEdge;
  cut.steps = 2;
  cut.hit = 0;
  // Zero steps with a hit marks just the start voxel.
  WalkChain point;
  point.lin = Lin(5, 6, 7);
  point.t[0] = point.t[1] = point.t[2] = kNeverSteps;
  point.hit = 1;
  Bits b;
  EXPECT_EQ(Mark(k, {along, cut, point}, &b), Variant::kScalar);
  for (int x = 10; x <= 13; ++x) EXPECT_TRUE(b.Miss(Lin(x, 20, 30))) << x;
  EXPECT_FALSE(b.Miss(Lin(14, 20, 30)));
  EXPECT_TRUE(b.Hit(Lin(13, 20, 30)));
  EXPECT_FALSE(b.Hit(Lin(12, 20, 30)));
  EXPECT_TRUE(b.Miss(Lin(40, 40, 40)));
  EXPECT_TRUE(b.Miss(Lin(40, 39, 40)));   // y stepped first
  EXPECT_FALSE(b.Miss(Lin(40, 40, 39)));  // not z first
  EXPECT_FALSE(b.Miss(Lin(40, 39, 39)));  // end of a cut ray: not marked
  EXPECT_TRUE(b.Miss(Lin(5, 6, 7)));
  EXPECT_TRUE(b.Hit(Lin(5, 6, 7)));
  std::size_t misses = 0, hits = 0;
  for (std::int64_t i = 0; i < kVoxels; ++i) {
    misses += b.Miss(i);
    hits += b.Hit(i);
  }
  EXPECT_EQ(misses, 4u + 2u + 1u);
  EXPECT_EQ(hits, 2u);
}

// Every runnable variant marks exactly the reference's bits, for batch sizes 0 .. 9 (idle lanes
// at the start and the end) and for long batches.
TEST(RayWalk, EveryVariantEqualsScalar) {
  const CpuFeatures cpu = DetectCpuFeatures();
  const RayWalkKernel ref = Resolve(Variant::kScalar);
  std::mt19937_64 rng(7);
  int compared = 0;
  for (int v = 0; v < kVariantCount; ++v) {
    const auto variant = static_cast<Variant>(v);
    if (!VariantRunnable(variant, cpu)) continue;
    const RayWalkKernel k = Resolve(variant);
    EXPECT_EQ(k.variant, RayWalkCode(variant));
    for (int n : {0, 1, 2, 3, 4, 5, 7, 9, 300, 3000}) {
      const std::vector<WalkChain> chains = RandomChains(rng, n);
      Bits want, got;
      Mark(ref, chains, &want);
      EXPECT_EQ(Mark(k, chains, &got), k.variant);
      ASSERT_TRUE(got.Visible(got.miss) == want.Visible(want.miss))
          << VariantName(variant) << " miss bits differ, " << n << " chains";
      ASSERT_TRUE(got.Visible(got.hit) == want.Visible(want.hit))
          << VariantName(variant) << " hit bits differ, " << n << " chains";
    }
    ++compared;
  }
  EXPECT_GE(compared, 1);
}

// --- PrepChains ----------------------------------------------------------------------------

// 0.1 m voxels; the bitmap's voxel 0 is (-256, -256, -256), 512 voxels per axis (+-25 m).
RayPrepParams PrepParams(double clear_range_m) {
  RayPrepParams p;
  p.inv_res = 10.0;
  p.range_m = 10.0;
  p.clear_range_m = clear_range_m;
  p.grid_limit = 4194304.0;
  p.lo[0] = p.lo[1] = p.lo[2] = -256;
  p.nx = p.ny = 512;
  return p;
}

std::int64_t PrepLin(const RayPrepParams& p, std::int64_t x, std::int64_t y, std::int64_t z) {
  return ((z - p.lo[2]) * p.ny + (y - p.lo[1])) * p.nx + (x - p.lo[0]);
}

ScanRay Ray(float ox, float oy, float oz, float ex, float ey, float ez, std::uint32_t nr = 0) {
  ScanRay r;
  r.ox = ox;
  r.oy = oy;
  r.oz = oz;
  r.ex = ex;
  r.ey = ey;
  r.ez = ez;
  r.no_return = nr;
  return r;
}

struct Prepared {
  std::vector<WalkChain> chains;
  RayPrepStats stats;
  Variant ran = Variant::kNeondot;
};

Prepared Prep(const RayWalkKernel& k, const std::vector<ScanRay>& rays, RayPrepParams p) {
  Prepared out;
  out.chains.resize(rays.size());
  p.ran = &out.ran;
  out.chains.resize(k.prep(rays.data(), rays.size(), p, out.chains.data(), &out.stats));
  return out;
}

TEST(RayPrep, ScalarFollowsTheRules) {
  const RayWalkKernel k = Resolve(Variant::kScalar);
  const float nan = std::nanf("");
  const std::vector<ScanRay> rays = {
      Ray(0.05f, 0.05f, 0.05f, 0.35f, 0.05f, 0.05f),      // hit 3 voxels along +x
      Ray(0.05f, 0.05f, 0.05f, 0.05f, -20.0f, 0.05f),     // cut at 10 m: 100 voxels along -y
      Ray(0.05f, 0.05f, 0.05f, 0.05f, 0.05f, 5.0f, 1),    // no return: skipped without clearing
      Ray(nan, 0.0f, 0.0f, 1.0f, 1.0f, 1.0f),              // non-finite: skipped
      Ray(0.0f, 0.0f, 0.0f, 1.0f, HUGE_VALF, 1.0f),        // non-finite: skipped
  };
  const Prepared a = Prep(k, rays, PrepParams(0.0));
  EXPECT_EQ(a.ran, Variant::kScalar);
  ASSERT_EQ(a.chains.size(), 2u);
  EXPECT_EQ(a.stats.skipped, 3u);
  EXPECT_EQ(a.stats.cut, 1u);
  EXPECT_EQ(a.stats.no_return_cleared, 0u);
  const RayPrepParams p = PrepParams(0.0);
  EXPECT_EQ(a.chains[0].lin, PrepLin(p, 0, 0, 0));
  EXPECT_EQ(a.chains[0].steps, 3u);
  EXPECT_EQ(a.chains[0].hit, 1u);
  EXPECT_EQ(a.chains[0].stride[0], 1);
  EXPECT_EQ(a.chains[0].t[1], kNeverSteps);
  EXPECT_EQ(a.chains[1].steps, 100u);
  EXPECT_EQ(a.chains[1].hit, 0u);
  EXPECT_EQ(a.chains[1].stride[1], -512);
  // Box of both chains' start and end voxels.
  EXPECT_EQ(a.stats.box_lo[0], 0);
  EXPECT_EQ(a.stats.box_hi[0], 3);
  EXPECT_EQ(a.stats.box_lo[1], -100);
  EXPECT_EQ(a.stats.box_hi[1], 0);
  EXPECT_EQ(a.stats.box_lo[2], 0);
  EXPECT_EQ(a.stats.box_hi[2], 0);

  // With clearing, the no-return beam clears 1.5 m (15 voxels along +z), without a hit; a
  // no-return beam whose point equals its origin is skipped.
  const Prepared b = Prep(k, {rays[2], Ray(1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1)}, PrepParams(1.5));
  ASSERT_EQ(b.chains.size(), 1u);
  EXPECT_EQ(b.stats.no_return_cleared, 1u);
  EXPECT_EQ(b.stats.skipped, 1u);
  EXPECT_EQ(b.chains[0].steps, 15u);
  EXPECT_EQ(b.chains[0].hit, 0u);

  // Outside the grid: skipped after the cut is counted.
  RayPrepParams small = PrepParams(0.0);
  small.grid_limit = 50.0;  // 5 m
  const Prepared c = Prep(k, {rays[0], rays[1]}, small);
  ASSERT_EQ(c.chains.size(), 1u);
  EXPECT_EQ(c.stats.skipped, 1u);
  EXPECT_EQ(c.stats.cut, 1u);
}

// Random rays of every kind the rules tell apart, origins in a few metres, some exactly on voxel
// boundaries.
std::vector<ScanRay> RandomRays(std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<float> pos(-3.0f, 3.0f), len(0.0f, 16.0f), unit(-1.0f, 1.0f);
  std::uniform_int_distribution<int> kind(0, 19);
  std::vector<ScanRay> out;
  for (int i = 0; i < n; ++i) {
    float o[3], e[3], d[3];
    for (int j = 0; j < 3; ++j) {
      o[j] = pos(rng);
      d[j] = unit(rng);
    }
    const float l = len(rng) / std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + 1e-6f);
    for (int j = 0; j < 3; ++j) e[j] = o[j] + d[j] * l;
    std::uint32_t nr = 0;
    const int k = kind(rng);
    if (k < 5) nr = 1;                            // no return
    if (k == 5) e[0] = o[0], e[1] = o[1], e[2] = o[2];  // zero length (skipped if no return)
    if (k == 6) nr = 1, e[0] = o[0], e[1] = o[1], e[2] = o[2];
    if (k == 7) o[rng() % 3] = std::nanf("");
    if (k == 8) e[rng() % 3] = (rng() & 1) != 0 ? HUGE_VALF : -HUGE_VALF;
    if (k == 9) {  // on voxel boundaries
      for (int j = 0; j < 3; ++j) {
        o[j] = std::round(o[j] * 10.0f) / 10.0f;
        e[j] = std::round(e[j] * 10.0f) / 10.0f;
      }
    }
    if (k == 10) e[1] = o[1], e[2] = o[2];  // along x
    out.push_back(Ray(o[0], o[1], o[2], e[0], e[1], e[2], nr));
  }
  return out;
}

TEST(RayPrep, EveryVariantEqualsScalar) {
  const CpuFeatures cpu = DetectCpuFeatures();
  const RayWalkKernel ref = Resolve(Variant::kScalar);
  std::mt19937_64 rng(13);
  RayPrepParams small = PrepParams(0.0);
  small.grid_limit = 40.0;
  const RayPrepParams params[] = {PrepParams(0.0), PrepParams(1.5), small};
  int compared = 0;
  for (int v = 0; v < kVariantCount; ++v) {
    const auto variant = static_cast<Variant>(v);
    if (!VariantRunnable(variant, cpu)) continue;
    const RayWalkKernel k = Resolve(variant);
    for (const RayPrepParams& p : params) {
      for (int n : {0, 1, 2, 3, 4, 5, 6, 7, 9, 256, 3001}) {
        const std::vector<ScanRay> rays = RandomRays(rng, n);
        const Prepared want = Prep(ref, rays, p);
        const Prepared got = Prep(k, rays, p);
        ASSERT_EQ(got.chains.size(), want.chains.size()) << VariantName(variant) << " n " << n;
        for (std::size_t i = 0; i < want.chains.size(); ++i) {
          const WalkChain& a = want.chains[i];
          const WalkChain& b = got.chains[i];
          ASSERT_EQ(b.lin, a.lin) << VariantName(variant) << " chain " << i;
          ASSERT_EQ(b.steps, a.steps) << VariantName(variant) << " chain " << i;
          ASSERT_EQ(b.hit, a.hit) << VariantName(variant) << " chain " << i;
          for (int j = 0; j < 3; ++j) {
            ASSERT_EQ(b.t[j], a.t[j]) << VariantName(variant) << " chain " << i << " axis " << j;
            ASSERT_EQ(b.dt[j], a.dt[j]) << VariantName(variant) << " chain " << i << " axis " << j;
            ASSERT_EQ(b.stride[j], a.stride[j]) << VariantName(variant) << " chain " << i;
          }
        }
        EXPECT_EQ(got.stats.skipped, want.stats.skipped) << VariantName(variant);
        EXPECT_EQ(got.stats.cut, want.stats.cut) << VariantName(variant);
        EXPECT_EQ(got.stats.no_return_cleared, want.stats.no_return_cleared);
        for (int j = 0; j < 3; ++j) {
          EXPECT_EQ(got.stats.box_lo[j], want.stats.box_lo[j]) << VariantName(variant);
          EXPECT_EQ(got.stats.box_hi[j], want.stats.box_hi[j]) << VariantName(variant);
        }
      }
    }
    ++compared;
  }
  EXPECT_GE(compared, 1);
}

TEST(RayWalk, VariantMapping) {
  EXPECT_EQ(RayWalkCode(Variant::kScalar), Variant::kScalar);
  const CpuFeatures cpu = DetectCpuFeatures();
  if (VariantCompiled(Variant::kAvx2)) {
    EXPECT_EQ(RayWalkCode(Variant::kAvx2), Variant::kAvx2);
    EXPECT_EQ(RayWalkCode(Variant::kAvx512vnni), Variant::kAvx2);
  }
  if (VariantCompiled(Variant::kNeon)) {
    EXPECT_EQ(RayWalkCode(Variant::kNeon), Variant::kNeon);
    EXPECT_EQ(RayWalkCode(Variant::kNeondot), Variant::kNeon);
  }
  // A variant this CPU cannot run is refused with a reason.
  for (int v = 0; v < kVariantCount; ++v) {
    const auto variant = static_cast<Variant>(v);
    if (VariantRunnable(variant, cpu)) continue;
    RayWalkKernel k;
    const Status st = ResolveRayWalk(variant, &k);
    EXPECT_EQ(st.code(), StatusCode::kUnsupported) << VariantName(variant);
  }
}

// The walk the process takes by default. Under the ARM / x86-emulation CI jobs
// VOXTRAV_EXPECT_KERNELS names the kernel variant the emulated CPU must take.
TEST(RayWalk, ActiveVariantRuns) {
  const RayWalkKernel k = Resolve(ActiveVariant());
  std::mt19937_64 rng(11);
  Bits b;
  const Variant ran = Mark(k, RandomChains(rng, 50), &b);
  EXPECT_EQ(ran, RayWalkCode(ActiveVariant()));
  const Variant prep_ran = Prep(k, RandomRays(rng, 50), PrepParams(0.0)).ran;
  EXPECT_EQ(prep_ran, RayWalkCode(ActiveVariant()));
  std::printf("active kernel variant: %s, ray walk ran: %s, ray prep ran: %s\n",
              VariantName(ActiveVariant()), VariantName(ran), VariantName(prep_ran));
  if (const char* expect = std::getenv("VOXTRAV_EXPECT_KERNELS")) {
    Variant e = Variant::kScalar;
    ASSERT_TRUE(ParseVariant(expect, &e)) << expect;
    EXPECT_EQ(ran, RayWalkCode(e));
    EXPECT_EQ(prep_ran, RayWalkCode(e));
  }
}

}  // namespace
}  // namespace voxtrav::kernels
