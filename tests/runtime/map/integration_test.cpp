// Scan integration against a slow, obviously correct reference; thread-count independence;
// update semantics; Plan budget; no allocation on the Run path.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "alloc_counter.hpp"
#include "map_test_util.hpp"
#include "voxtrav/kernels/cpu_features.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/runtime/map/voxel_traversal.hpp"

namespace voxtrav::map {
namespace {

using Key = std::tuple<std::int32_t, std::int32_t, std::int32_t>;

// The reference: std::map of voxels, std::set dedup per scan, the semantics written out plainly.
class ReferenceMap {
 public:
  explicit ReferenceMap(const MapConfig& c) : c_(c) {
    auto q = [](double p) {
      return static_cast<int>(std::lround(std::log(p / (1 - p)) * kLogOddsScale));
    };
    hit_ = q(c.prob_hit);
    miss_ = q(c.prob_miss);
    lo_ = q(c.clamp_min);
    hi_ = q(c.clamp_max);
  }

  void Integrate(const std::vector<ScanRay>& rays) {
    std::set<Key> free, occ;
    const double inv = 1.0 / c_.resolution_m;
    for (const ScanRay& r : rays) {
      const double o[3] = {r.ox, r.oy, r.oz};
      const double e0[3] = {r.ex, r.ey, r.ez};
      bool finite = true;
      for (int i = 0; i < 3; ++i) finite = finite && std::isfinite(o[i]) && std::isfinite(e0[i]);
      if (!finite) continue;
      const double d[3] = {e0[0] - o[0], e0[1] - o[1], e0[2] - o[2]};
      const double dist = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      double e[3];
      bool hit = false;
      if (r.no_return) {
        if (c_.no_return_clear_range_m <= 0 || dist <= 0) continue;
        for (int i = 0; i < 3; ++i) e[i] = o[i] + d[i] * (c_.no_return_clear_range_m / dist);
      } else if (dist <= c_.max_range_m) {
        for (int i = 0; i < 3; ++i) e[i] = e0[i];
        hit = true;
      } else {
        for (int i = 0; i < 3; ++i) e[i] = o[i] + d[i] * (c_.max_range_m / dist);
      }
      std::vector<Key> chain;
      TraverseSegment(
          o[0] * inv, o[1] * inv, o[2] * inv, e[0] * inv, e[1] * inv, e[2] * inv,
          [&](std::int32_t x, std::int32_t y, std::int32_t z) { chain.emplace_back(x, y, z); });
      for (std::size_t i = 0; i + 1 < chain.size(); ++i) free.insert(chain[i]);
      if (hit) occ.insert(chain.back());
    }
    for (const Key& k : occ) Update(k, hit_);
    for (const Key& k : free) {
      if (!occ.count(k)) Update(k, miss_);
    }
  }

  const std::map<Key, int>& voxels() const { return v_; }

 private:
  void Update(const Key& k, int delta) {
    auto it = v_.find(k);
    const int base = it == v_.end() ? 0 : it->second;
    v_[k] = std::min(hi_, std::max(lo_, base + delta));
  }
  MapConfig c_;
  int hit_, miss_, lo_, hi_;
  std::map<Key, int> v_;
};

using Contents = std::vector<std::pair<Key, int>>;  // sorted by key

Contents ContentsOf(const OccupancyMap& m) {
  Contents out;
  m.ForEachKnownVoxel(
      [&](const VoxelKey& k, std::int16_t v) { out.emplace_back(Key(k.x, k.y, k.z), v); });
  std::sort(out.begin(), out.end());
  return out;
}

// Random scans: per-point origins spread around a moving centre, a mix of short and long
// returns (some beyond max range), no-return beams, non-finite points.
std::vector<ScanRay> RandomScan(std::mt19937_64& rng, const Eigen::Vector3d& center, int n) {
  std::uniform_real_distribution<double> spread(-0.6, 0.6);
  std::normal_distribution<double> dir(0.0, 1.0);
  std::uniform_real_distribution<double> len(0.0, 14.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<ScanRay> rays;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d o = center + Eigen::Vector3d(spread(rng), spread(rng), spread(rng) * 0.3);
    Eigen::Vector3d d(dir(rng), dir(rng), dir(rng) * 0.5);
    d.normalize();
    // Quantize some lengths so several rays end in the same voxels (exercises hit-wins / dedup).
    double l = len(rng);
    if (u(rng) < 0.3) l = std::round(l);
    const Eigen::Vector3d e = o + d * l;
    ScanRay r{static_cast<float>(o.x()),
              static_cast<float>(o.y()),
              static_cast<float>(o.z()),
              static_cast<float>(e.x()),
              static_cast<float>(e.y()),
              static_cast<float>(e.z()),
              0};
    const double x = u(rng);
    if (x < 0.05) r.no_return = 1;
    if (x > 0.99) r.ex = std::numeric_limits<float>::quiet_NaN();
    rays.push_back(r);
  }
  return rays;
}

MapConfig SmallConfig(int threads) {
  MapConfig c;
  c.memory_budget_bytes = std::size_t{24} << 20;
  c.num_threads = threads;
  c.max_rays_per_scan = 20000;
  return c;
}

TEST(MapIntegration, EqualsReferenceAndIndependentOfThreads) {
  for (double clear : {0.0, 3.0}) {
    MapConfig c = SmallConfig(1);
    c.no_return_clear_range_m = clear;
    ReferenceMap ref(c);
    OccupancyMap m1, m2, m3;
    ASSERT_TRUE(m1.Plan(c).ok());
    c.num_threads = 2;
    ASSERT_TRUE(m2.Plan(c).ok());
    c.num_threads = 3;
    ASSERT_TRUE(m3.Plan(c).ok());
    std::mt19937_64 rng(42);
    for (int scan = 0; scan < 6; ++scan) {
      const Eigen::Vector3d center(0.3 * scan, -0.2 * scan, 0.5);
      const std::vector<ScanRay> rays = RandomScan(rng, center, 1200);
      ref.Integrate(rays);
      ScanStats s1, s2, s3;
      ASSERT_TRUE(m1.Integrate(rays.data(), rays.size(), center, &s1).ok());
      ASSERT_TRUE(m2.Integrate(rays.data(), rays.size(), center, &s2).ok());
      ASSERT_TRUE(m3.Integrate(rays.data(), rays.size(), center, &s3).ok());
      EXPECT_EQ(s1.voxels_hit, s2.voxels_hit);
      EXPECT_EQ(s1.voxels_missed, s3.voxels_missed);
      EXPECT_GT(s1.rays_cut, 0u);
      EXPECT_GT(s1.rays_skipped, 0u);
      if (clear > 0) {
        EXPECT_GT(s1.no_return_cleared, 0u);
      }
    }
    const Contents expected(ref.voxels().begin(), ref.voxels().end());
    const Contents c1 = ContentsOf(m1);
    EXPECT_GT(expected.size(), 20000u);
    EXPECT_EQ(c1.size(), expected.size());
    EXPECT_TRUE(c1 == expected) << "single-thread map differs from the reference";
    EXPECT_TRUE(ContentsOf(m2) == c1) << "2 threads differ from 1";
    EXPECT_TRUE(ContentsOf(m3) == c1) << "3 threads differ from 1";
    EXPECT_EQ(m1.counters().bricks_evicted, 0u);
  }
}

// The ray-walk kernel variant (kernels/ray_walk.hpp) changes nothing in the map: every variant
// this CPU runs, with 1 and 2 threads, gives the reference's map, and the map reports the walk
// code it planned (avx2 for avx512vnni, neon for neondot).
TEST(MapIntegration, EveryWalkVariantEqualsReference) {
  const kernels::CpuFeatures cpu = kernels::DetectCpuFeatures();
  MapConfig c = SmallConfig(1);
  ReferenceMap ref(c);
  std::vector<std::vector<ScanRay>> scans;
  std::mt19937_64 rng(99);
  for (int scan = 0; scan < 4; ++scan) {
    scans.push_back(RandomScan(rng, Eigen::Vector3d(0.4 * scan, 0.1 * scan, 0.3), 1500));
    ref.Integrate(scans.back());
  }
  const Contents expected(ref.voxels().begin(), ref.voxels().end());
  int runnable = 0;
  for (int v = 0; v < kernels::kVariantCount; ++v) {
    const auto variant = static_cast<kernels::Variant>(v);
    if (!kernels::VariantRunnable(variant, cpu)) continue;
    ++runnable;
    for (int threads : {1, 2}) {
      c.num_threads = threads;
      OccupancyMap m;
      ASSERT_TRUE(m.Plan(c, variant).ok()) << kernels::VariantName(variant);
      EXPECT_EQ(m.walk_variant(), kernels::FamilyVariant(kernels::Family::kRayWalk, variant));
      for (const auto& rays : scans) {
        ASSERT_TRUE(m.Integrate(rays.data(), rays.size(), Eigen::Vector3d::Zero()).ok());
      }
      EXPECT_TRUE(ContentsOf(m) == expected)
          << kernels::VariantName(variant) << ", " << threads << " threads";
    }
  }
  EXPECT_GE(runnable, 1);
  OccupancyMap refused;
  for (int v = 0; v < kernels::kVariantCount; ++v) {
    const auto variant = static_cast<kernels::Variant>(v);
    if (kernels::VariantRunnable(variant, cpu)) continue;
    EXPECT_EQ(refused.Plan(c, variant).code(), StatusCode::kUnsupported);
    EXPECT_FALSE(refused.planned());
  }
}

TEST(MapIntegration, HitWinsAndOnceperScan) {
  OccupancyMap m;
  ASSERT_TRUE(m.Plan(SmallConfig(2)).ok());
  // Ray A ends in voxel (10, 0, 0); ray B passes through it to (20, 0, 0); ray C ends there too.
  std::vector<ScanRay> rays = {
      {0.05f, 0.05f, 0.05f, 1.05f, 0.05f, 0.05f, 0},
      {0.05f, 0.05f, 0.05f, 2.05f, 0.05f, 0.05f, 0},
      {0.05f, 0.05f, 0.05f, 1.07f, 0.06f, 0.05f, 0},
  };
  ASSERT_TRUE(m.Integrate(rays.data(), rays.size(), Eigen::Vector3d::Zero()).ok());
  EXPECT_EQ(m.RawLogOdds({10, 0, 0}), m.hit_q());  // one hit, despite 2 hits and 1 pass
  EXPECT_EQ(m.RawLogOdds({5, 0, 0}), m.miss_q());  // one miss, despite 3 passes
  EXPECT_EQ(m.RawLogOdds({20, 0, 0}), m.hit_q());
  EXPECT_EQ(m.RawLogOdds({21, 0, 0}), kUnknownLogOdds);
  EXPECT_EQ(m.State({21, 0, 0}), VoxelState::kUnknown);
  EXPECT_EQ(m.State({10, 0, 0}), VoxelState::kOccupied);
  EXPECT_EQ(m.State({0, 0, 0}), VoxelState::kFree);
  // Clamping after many scans.
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(m.Integrate(rays.data(), rays.size(), Eigen::Vector3d::Zero()).ok());
  }
  EXPECT_EQ(m.RawLogOdds({10, 0, 0}), m.clamp_max_q());
  EXPECT_EQ(m.RawLogOdds({5, 0, 0}), m.clamp_min_q());
  // OctoMap's defaults in fixed point.
  EXPECT_NEAR(m.hit_q() / kLogOddsScale, 0.847298, 1e-3);
  EXPECT_NEAR(m.miss_q() / kLogOddsScale, -0.405465, 1e-3);
  EXPECT_NEAR(m.clamp_min_q() / kLogOddsScale, -1.992430, 1e-3);
  EXPECT_NEAR(m.clamp_max_q() / kLogOddsScale, 3.476099, 1e-3);
  EXPECT_EQ(m.threshold_q(), 0);
}

TEST(MapIntegration, MaxRangeClearsWithoutHit) {
  OccupancyMap m;
  MapConfig c = SmallConfig(1);
  ASSERT_TRUE(m.Plan(c).ok());
  const ScanRay r{0.05f, 0.05f, 0.05f, 15.05f, 0.05f, 0.05f, 0};
  ScanStats s;
  ASSERT_TRUE(m.Integrate(&r, 1, Eigen::Vector3d::Zero(), &s).ok());
  EXPECT_EQ(s.rays_cut, 1u);
  EXPECT_EQ(s.voxels_hit, 0u);
  EXPECT_EQ(m.State({99, 0, 0}), VoxelState::kFree);      // up to 10 m
  EXPECT_EQ(m.State({100, 0, 0}), VoxelState::kUnknown);  // the cut voxel is not cleared
  EXPECT_EQ(m.State({150, 0, 0}), VoxelState::kUnknown);
}

TEST(MapIntegration, LoadSheddingIsReportedAndKeepsEndpoints) {
  MapConfig c = SmallConfig(1);
  c.load_shedding = true;
  OccupancyMap m, plain;
  ASSERT_TRUE(m.Plan(c).ok());
  c.load_shedding = false;
  ASSERT_TRUE(plain.Plan(c).ok());
  std::mt19937_64 rng(5);
  std::vector<ScanRay> rays = RandomScan(rng, Eigen::Vector3d(0, 0, 0.5), 8000);
  for (ScanRay& r : rays) r.no_return = 0;
  ScanStats s, sp;
  ASSERT_TRUE(m.Integrate(rays.data(), rays.size(), Eigen::Vector3d::Zero(), &s).ok());
  ASSERT_TRUE(plain.Integrate(rays.data(), rays.size(), Eigen::Vector3d::Zero(), &sp).ok());
  EXPECT_GT(s.shed_rays, 100u);
  EXPECT_GT(s.shed_voxels, 1000u);
  EXPECT_EQ(m.counters().shed_rays, s.shed_rays);
  EXPECT_LT(s.voxels_missed, sp.voxels_missed);
  EXPECT_EQ(sp.shed_rays, 0u);
  // Hits are never shed.
  EXPECT_EQ(test::OccupiedSet(m), test::OccupiedSet(plain));
}

TEST(MapIntegration, RunPathDoesNotAllocate) {
  OccupancyMap m;
  ASSERT_TRUE(m.Plan(SmallConfig(2)).ok());
  std::mt19937_64 rng(3);
  const std::vector<ScanRay> rays = RandomScan(rng, Eigen::Vector3d::Zero(), 10000);
  ASSERT_TRUE(m.Integrate(rays.data(), rays.size(), Eigen::Vector3d::Zero()).ok());
  voxtrav::test::AllocScope scope;
  for (int i = 0; i < 3; ++i) {
    ScanStats s;
    const Status st = m.Integrate(rays.data(), rays.size(), Eigen::Vector3d(0.1 * i, 0, 0), &s);
    EXPECT_TRUE(st.ok()) << st.message();
  }
  (void)m.State({1, 2, 3});
  (void)m.Recenter(Eigen::Vector3d(1, 0, 0), 10);
  EXPECT_EQ(scope.allocations(), 0u);
}

TEST(MapIntegration, PlanAndIntegrateRejectBadInput) {
  MapConfig c;
  c.resolution_m = 0.0;
  EXPECT_EQ(OccupancyMap::Validate(c).code(), StatusCode::kInvalidArgument);
  c = MapConfig{};
  c.clamp_max = 0.99999;
  EXPECT_EQ(OccupancyMap::Validate(c).code(), StatusCode::kInvalidArgument);
  c = MapConfig{};
  c.num_threads = 0;
  EXPECT_EQ(OccupancyMap::Validate(c).code(), StatusCode::kInvalidArgument);
  // An update whose fixed-point log-odds would not fit int16 (0.9999: 9.2 * 4096 > 32767).
  c = MapConfig{};
  c.prob_hit = 0.9999;
  EXPECT_EQ(OccupancyMap::Validate(c).code(), StatusCode::kInvalidArgument);
  c.prob_hit = 0.999;  // 6.9 * 4096 = 28,290 fits
  EXPECT_TRUE(OccupancyMap::Validate(c).ok());
  c = MapConfig{};
  c.memory_budget_bytes = 1 << 20;  // smaller than the scratch
  OccupancyMap m;
  const Status st = m.Plan(c);
  EXPECT_EQ(st.code(), StatusCode::kBudgetExceeded) << st.message();
  EXPECT_FALSE(m.planned());
  const ScanRay r{};
  EXPECT_EQ(m.Integrate(&r, 1, Eigen::Vector3d::Zero()).code(), StatusCode::kInvalidArgument);

  ASSERT_TRUE(m.Plan(SmallConfig(2)).ok());
  EXPECT_LE(m.memory_bytes(), SmallConfig(2).memory_budget_bytes);
  std::vector<ScanRay> many(20001);
  EXPECT_EQ(m.Integrate(many.data(), many.size(), Eigen::Vector3d::Zero()).code(),
            StatusCode::kBudgetExceeded);
  // Origins 5 m apart in one scan exceed max_origin_spread_m (2 m): rejected, map untouched.
  const ScanRay spread[2] = {{0, 0, 0, 1, 0, 0, 0}, {5, 0, 0, 6, 0, 0, 0}};
  EXPECT_EQ(m.Integrate(spread, 2, Eigen::Vector3d::Zero()).code(), StatusCode::kBudgetExceeded);
  EXPECT_EQ(m.bricks_used(), 0u);
  EXPECT_EQ(m.counters().scans_rejected, 2u);
}

// Plans m with exactly `bricks` pool bricks (the smallest budget that gives that many).
::testing::AssertionResult PlanWithCapacity(MapConfig c, std::size_t bricks, OccupancyMap* m) {
  std::size_t lo = std::size_t{1} << 20, hi = std::size_t{64} << 20;  // capacity(hi) >= bricks
  while (lo + 1 < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    c.memory_budget_bytes = mid;
    if (m->Plan(c).ok() && m->brick_capacity() >= bricks) {
      hi = mid;
    } else {
      lo = mid;
    }
  }
  c.memory_budget_bytes = hi;
  if (!m->Plan(c).ok()) return ::testing::AssertionFailure() << "no budget plans";
  if (m->brick_capacity() != bricks) {
    return ::testing::AssertionFailure() << "capacity " << m->brick_capacity() << " != " << bricks;
  }
  return ::testing::AssertionSuccess();
}

// A pool too small for one scan: which bricks are dropped (and which evicted) does not depend on
// the thread count, because bricks are resolved in scratch order whatever thread marked them.
TEST(MapIntegration, DroppedBricksIndependentOfThreads) {
  std::vector<std::vector<ScanRay>> scans;
  std::mt19937_64 rng(5);
  for (int scan = 0; scan < 4; ++scan) {
    scans.push_back(RandomScan(rng, Eigen::Vector3d(0.7 * scan, 0, 0.5), 1500));
  }
  Contents first;
  std::vector<std::uint64_t> first_counts;
  for (int threads : {1, 2, 3}) {
    OccupancyMap m;
    ASSERT_TRUE(PlanWithCapacity(SmallConfig(threads), 400, &m)) << threads << " threads";
    std::vector<std::uint64_t> counts;
    for (const auto& rays : scans) {
      ScanStats s;
      ASSERT_TRUE(m.Integrate(rays.data(), rays.size(), Eigen::Vector3d::Zero(), &s).ok());
      EXPECT_GT(s.bricks_dropped, 0u);
      counts.insert(counts.end(), {s.bricks_touched, s.bricks_allocated, s.bricks_evicted,
                                   s.bricks_dropped, s.voxels_hit, s.voxels_missed});
    }
    if (threads == 1) {
      first = ContentsOf(m);
      first_counts = counts;
      EXPECT_GT(first.size(), 2000u);
    } else {
      EXPECT_TRUE(ContentsOf(m) == first) << threads << " threads differ from 1";
      EXPECT_EQ(counts, first_counts) << threads << " threads";
    }
  }
}

TEST(MapIntegration, EvictsFarthestBricksWhenFullAndCountsThem) {
  MapConfig c = SmallConfig(2);
  c.memory_budget_bytes = std::size_t{20} << 20;
  OccupancyMap m;
  ASSERT_TRUE(m.Plan(c).ok());
  const std::size_t cap = m.brick_capacity();
  std::mt19937_64 rng(9);
  std::uint64_t evicted = 0;
  Eigen::Vector3d center(0, 0, 0.5);
  for (int scan = 0; scan < 60; ++scan) {
    center.x() += 1.5;
    const std::vector<ScanRay> rays = RandomScan(rng, center, 1500);
    ScanStats s;
    ASSERT_TRUE(m.Integrate(rays.data(), rays.size(), center, &s).ok());
    evicted += s.bricks_evicted;
    EXPECT_LE(m.bricks_used(), cap);
    EXPECT_EQ(s.bricks_dropped, 0u);
  }
  EXPECT_GT(evicted, 0u);
  EXPECT_EQ(m.counters().bricks_evicted, evicted);
  // What remains is near the robot: nothing far behind it is left.
  double max_dist = 0;
  m.ForEachKnownVoxel([&](const VoxelKey& k, std::int16_t) {
    max_dist = std::max(max_dist, (m.CenterOf(k) - center).norm());
  });
  EXPECT_LT(max_dist, 40.0);
}

}  // namespace
}  // namespace voxtrav::map
