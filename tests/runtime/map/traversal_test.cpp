// Voxel traversal against dense brute-force sampling of the segment.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "voxtrav/runtime/map/voxel_traversal.hpp"

namespace voxtrav::map {
namespace {

using Key = std::tuple<std::int32_t, std::int32_t, std::int32_t>;

// Does the closed unit voxel v (in voxel units) intersect the segment a-b, with slack eps?
bool SegmentTouchesVoxel(const double* a, const double* b, const Key& v, double eps) {
  const double lo[3] = {static_cast<double>(std::get<0>(v)), static_cast<double>(std::get<1>(v)),
                        static_cast<double>(std::get<2>(v))};
  double t0 = 0.0, t1 = 1.0;
  for (int i = 0; i < 3; ++i) {
    const double d = b[i] - a[i];
    const double l = lo[i] - eps, h = lo[i] + 1.0 + eps;
    if (std::fabs(d) < 1e-300) {
      if (a[i] < l || a[i] > h) return false;
      continue;
    }
    double ta = (l - a[i]) / d, tb = (h - a[i]) / d;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

void CheckSegment(const double* a, const double* b) {
  std::vector<Key> chain;
  TraverseSegment(
      a[0], a[1], a[2], b[0], b[1], b[2],
      [&](std::int32_t x, std::int32_t y, std::int32_t z) { chain.emplace_back(x, y, z); });
  ASSERT_FALSE(chain.empty());
  // Starts and ends in the end points' voxels.
  EXPECT_EQ(chain.front(), Key(static_cast<std::int32_t>(std::floor(a[0])),
                               static_cast<std::int32_t>(std::floor(a[1])),
                               static_cast<std::int32_t>(std::floor(a[2]))));
  EXPECT_EQ(chain.back(), Key(static_cast<std::int32_t>(std::floor(b[0])),
                              static_cast<std::int32_t>(std::floor(b[1])),
                              static_cast<std::int32_t>(std::floor(b[2]))));
  // 6-connected, no repeats, every voxel touched by the segment.
  std::set<Key> set(chain.begin(), chain.end());
  EXPECT_EQ(set.size(), chain.size());
  for (std::size_t i = 1; i < chain.size(); ++i) {
    const int d = std::abs(std::get<0>(chain[i]) - std::get<0>(chain[i - 1])) +
                  std::abs(std::get<1>(chain[i]) - std::get<1>(chain[i - 1])) +
                  std::abs(std::get<2>(chain[i]) - std::get<2>(chain[i - 1]));
    ASSERT_EQ(d, 1) << "step " << i;
  }
  // The walker quantizes the end points down to 1/256 voxel: allow that much slack.
  constexpr double kSlack = 2.0 / SegmentWalker::kSubvoxel;
  for (const Key& k : chain) EXPECT_TRUE(SegmentTouchesVoxel(a, b, k, kSlack));
  // Dense sampling: every voxel the segment passes through (farther than the quantization from
  // voxel boundaries, where the sample's voxel is ambiguous) must be in the chain.
  const double len = std::sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) +
                               (b[2] - a[2]) * (b[2] - a[2]));
  const int samples = static_cast<int>(len * 200) + 2;
  for (int s = 0; s <= samples; ++s) {
    const double t = static_cast<double>(s) / samples;
    double p[3];
    bool near_boundary = false;
    for (int i = 0; i < 3; ++i) {
      p[i] = a[i] + t * (b[i] - a[i]);
      const double f = p[i] - std::floor(p[i]);
      near_boundary = near_boundary || f < kSlack || f > 1 - kSlack;
    }
    if (near_boundary) continue;
    const Key k(static_cast<std::int32_t>(std::floor(p[0])),
                static_cast<std::int32_t>(std::floor(p[1])),
                static_cast<std::int32_t>(std::floor(p[2])));
    ASSERT_TRUE(set.count(k)) << "sample t=" << t << " voxel missing from the traversal";
  }
}

TEST(MapTraversal, RandomSegmentsMatchBruteForce) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(-30.0, 30.0);
  std::uniform_real_distribution<double> off(-40.0, 40.0);
  for (int n = 0; n < 3000; ++n) {
    const double a[3] = {pos(rng), pos(rng), pos(rng)};
    const double b[3] = {a[0] + off(rng), a[1] + off(rng), a[2] + off(rng)};
    CheckSegment(a, b);
  }
}

TEST(MapTraversal, AxisAlignedAndDegenerateSegments) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> pos(-5.0, 5.0);
  for (int n = 0; n < 500; ++n) {
    const double a[3] = {pos(rng), pos(rng), pos(rng)};
    double b[3] = {a[0], a[1], a[2]};
    b[n % 3] += pos(rng) * 3;  // along one axis
    CheckSegment(a, b);
    double c[3] = {a[0], a[1], a[2]};
    c[(n + 1) % 3] += pos(rng);
    c[(n + 2) % 3] += pos(rng);  // in an axis plane
    CheckSegment(a, c);
    CheckSegment(a, a);  // a point
  }
}

TEST(MapTraversal, IntegerEndPointsAndExactCorners) {
  // Segments starting and ending on voxel boundaries and passing exactly through corners.
  for (int dx = -3; dx <= 3; ++dx) {
    for (int dy = -3; dy <= 3; ++dy) {
      for (int dz = -3; dz <= 3; ++dz) {
        const double a[3] = {0.0, 0.0, 0.0};
        const double b[3] = {static_cast<double>(dx), static_cast<double>(dy),
                             static_cast<double>(dz)};
        CheckSegment(a, b);
        const double c[3] = {0.5, 0.5, 0.5};
        const double d[3] = {0.5 + 2 * dx, 0.5 + 2 * dy, 0.5 + 2 * dz};
        CheckSegment(c, d);
      }
    }
  }
}

TEST(MapTraversal, StepsIsManhattanDistance) {
  SegmentWalker w;
  w.Init(0.2, 0.3, 0.4, 10.7, -5.2, 3.9);
  EXPECT_EQ(w.steps(), 10u + 6u + 3u);
  w.Init(-0.5, -0.5, -0.5, -0.4, -0.4, -0.4);
  EXPECT_EQ(w.steps(), 0u);
  EXPECT_EQ(w.start()[0], -1);
}

}  // namespace
}  // namespace voxtrav::map
