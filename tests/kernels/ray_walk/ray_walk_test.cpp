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

#include "ray_walk/ray_walk_testing.hpp"
#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/cpu_features.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/kernels/ray_walk.hpp"

namespace voxtrav::kernels {
namespace {

using namespace testing;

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

// Every runnable variant marks exactly the reference's bits.
TEST(RayWalk, EveryVariantEqualsScalar) {
  const CpuFeatures cpu = DetectCpuFeatures();
  std::mt19937_64 rng(7);
  int compared = 0;
  for (int v = 0; v < kVariantCount; ++v) {
    const auto variant = static_cast<Variant>(v);
    if (!VariantRunnable(variant, cpu)) continue;
    ExpectWalkEqualsScalar(variant, rng);
    ++compared;
  }
  EXPECT_GE(compared, 1);
}

// --- PrepChains ----------------------------------------------------------------------------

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

TEST(RayPrep, EveryVariantEqualsScalar) {
  const CpuFeatures cpu = DetectCpuFeatures();
  std::mt19937_64 rng(13);
  int compared = 0;
  for (int v = 0; v < kVariantCount; ++v) {
    const auto variant = static_cast<Variant>(v);
    if (!VariantRunnable(variant, cpu)) continue;
    ExpectPrepEqualsScalar(variant, rng);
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
