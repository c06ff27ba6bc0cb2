// Shared helpers of the ray-walk tests (ray_walk_test.cpp, registry_test.cpp): a bitmap cube,
// chains from the map's own SegmentWalker (header-only, runtime/include) as the map prepares them,
// random chains and rays of the shapes that matter, and the comparison of one variant's MarkChains
// and PrepChains with the scalar reference's, bit for bit.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/kernels/ray_walk.hpp"
#include "voxtrav/runtime/map/voxel_traversal.hpp"

namespace voxtrav::kernels::testing {

// A cube of kEdge^3 voxels, x fastest, one bit each, plus one guard byte holding the junk bit.
inline constexpr std::int64_t kEdge = 64;
inline constexpr std::int64_t kVoxels = kEdge * kEdge * kEdge;
inline constexpr std::int64_t kJunkBit = kVoxels;
inline constexpr std::size_t kBytes = kVoxels / 8 + 1;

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

inline std::int64_t Lin(std::int64_t x, std::int64_t y, std::int64_t z) { return (z * kEdge + y) * kEdge + x; }

inline Variant Mark(const RayWalkKernel& k, const std::vector<WalkChain>& chains, Bits* b) {
  Variant ran = Variant::kNeon;
  const WalkBitmaps bm{b->miss.data(), b->hit.data(), kJunkBit, &ran};
  k.mark(chains.data(), chains.size(), bm);
  return ran;
}

// The variant whose ray-walk code runs for `v` (the registry's table).
inline Variant RayWalkCode(Variant v) { return FamilyVariant(Family::kRayWalk, v); }

inline RayWalkKernel Resolve(Variant v) {
  RayWalkKernel k;
  const Status st = ResolveRayWalk(v, &k);
  EXPECT_TRUE(st.ok()) << st.message();
  return k;
}

// The chain of segment a -> b (voxel units, inside the cube) as the map prepares it.
inline WalkChain SegmentChain(const double a[3], const double b[3], bool hit) {
  map::SegmentWalker w;
  w.Init(a[0], a[1], a[2], b[0], b[1], b[2]);
  const std::int64_t stride[3] = {1, kEdge, kEdge * kEdge};
  return map::ToWalkChain(w, Lin(w.start()[0], w.start()[1], w.start()[2]), stride, hit);
}

// Random segments of the shapes that matter: oblique, in a plane, along an axis, through exact
// voxel corners and edges (integer and half-integer end points give equal t values), zero length.
inline std::vector<WalkChain> RandomChains(std::mt19937_64& rng, int n) {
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

// 0.1 m voxels; the bitmap's voxel 0 is (-256, -256, -256), 512 voxels per axis (+-25 m).
inline RayPrepParams PrepParams(double clear_range_m) {
  RayPrepParams p;
  p.inv_res = 10.0;
  p.range_m = 10.0;
  p.clear_range_m = clear_range_m;
  p.grid_limit = 4194304.0;
  p.lo[0] = p.lo[1] = p.lo[2] = -256;
  p.nx = p.ny = 512;
  return p;
}

inline std::int64_t PrepLin(const RayPrepParams& p, std::int64_t x, std::int64_t y, std::int64_t z) {
  return ((z - p.lo[2]) * p.ny + (y - p.lo[1])) * p.nx + (x - p.lo[0]);
}

inline ScanRay Ray(float ox, float oy, float oz, float ex, float ey, float ez, std::uint32_t nr = 0) {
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

inline Prepared Prep(const RayWalkKernel& k, const std::vector<ScanRay>& rays, RayPrepParams p) {
  Prepared out;
  out.chains.resize(rays.size());
  p.ran = &out.ran;
  out.chains.resize(k.prep(rays.data(), rays.size(), p, out.chains.data(), &out.stats));
  return out;
}

// Random rays of every kind the rules tell apart, origins in a few metres, some exactly on voxel
// boundaries.
inline std::vector<ScanRay> RandomRays(std::mt19937_64& rng, int n) {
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

// Variant `v`'s MarkChains marks exactly the reference's bits and reports the code that ran, for
// batch sizes 0 .. 9 (idle lanes at the start and the end) and for long batches.
inline void ExpectWalkEqualsScalar(Variant v, std::mt19937_64& rng) {
  const RayWalkKernel ref = Resolve(Variant::kScalar);
  const RayWalkKernel k = Resolve(v);
  EXPECT_EQ(k.variant, RayWalkCode(v));
  for (int n : {0, 1, 2, 3, 4, 5, 7, 9, 300, 3000}) {
    const std::vector<WalkChain> chains = RandomChains(rng, n);
    Bits want, got;
    Mark(ref, chains, &want);
    EXPECT_EQ(Mark(k, chains, &got), k.variant);
    ASSERT_TRUE(got.Visible(got.miss) == want.Visible(want.miss))
        << VariantName(v) << " miss bits differ, " << n << " chains";
    ASSERT_TRUE(got.Visible(got.hit) == want.Visible(want.hit))
        << VariantName(v) << " hit bits differ, " << n << " chains";
  }
}

// Variant `v`'s PrepChains writes the reference's chains, counts and box and reports the code that
// ran, on random rays of every kind, with and without clearing and with a small grid limit.
inline void ExpectPrepEqualsScalar(Variant v, std::mt19937_64& rng) {
  const RayWalkKernel ref = Resolve(Variant::kScalar);
  const RayWalkKernel k = Resolve(v);
  RayPrepParams small = PrepParams(0.0);
  small.grid_limit = 40.0;
  const RayPrepParams params[] = {PrepParams(0.0), PrepParams(1.5), small};
  for (const RayPrepParams& p : params) {
    for (int n : {0, 1, 2, 3, 4, 5, 6, 7, 9, 256, 3001}) {
      const std::vector<ScanRay> rays = RandomRays(rng, n);
      const Prepared want = Prep(ref, rays, p);
      const Prepared got = Prep(k, rays, p);
      EXPECT_EQ(got.ran, k.variant) << VariantName(v);
      ASSERT_EQ(got.chains.size(), want.chains.size()) << VariantName(v) << " n " << n;
      for (std::size_t i = 0; i < want.chains.size(); ++i) {
        const WalkChain& a = want.chains[i];
        const WalkChain& b = got.chains[i];
        ASSERT_EQ(b.lin, a.lin) << VariantName(v) << " chain " << i;
        ASSERT_EQ(b.steps, a.steps) << VariantName(v) << " chain " << i;
        ASSERT_EQ(b.hit, a.hit) << VariantName(v) << " chain " << i;
        for (int j = 0; j < 3; ++j) {
          ASSERT_EQ(b.t[j], a.t[j]) << VariantName(v) << " chain " << i << " axis " << j;
          ASSERT_EQ(b.dt[j], a.dt[j]) << VariantName(v) << " chain " << i << " axis " << j;
          ASSERT_EQ(b.stride[j], a.stride[j]) << VariantName(v) << " chain " << i;
        }
      }
      EXPECT_EQ(got.stats.skipped, want.stats.skipped) << VariantName(v);
      EXPECT_EQ(got.stats.cut, want.stats.cut) << VariantName(v);
      EXPECT_EQ(got.stats.no_return_cleared, want.stats.no_return_cleared);
      for (int j = 0; j < 3; ++j) {
        EXPECT_EQ(got.stats.box_lo[j], want.stats.box_lo[j]) << VariantName(v);
        EXPECT_EQ(got.stats.box_hi[j], want.stats.box_hi[j]) << VariantName(v);
      }
    }
  }
}

}  // namespace voxtrav::kernels::testing
