// The brick store on its own: sizing, hash lookup (against a std::map through allocations and
// evictions), pool exhaustion, eviction order (farthest first, ties by key, protected stamp),
// slot reuse, the Reader and the iteration, Clear and Release; no allocation after Plan.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "alloc_counter.hpp"
#include "voxtrav/runtime/map/brick_store.hpp"

namespace voxtrav::map {
namespace {

using Brick = std::tuple<std::int32_t, std::int32_t, std::int32_t>;

constexpr double kRes = 0.1;                 // metres; a brick is 0.8 m
constexpr std::int16_t kThreshold = 100;     // fixed point
constexpr BrickStore::Sizing kEight{8, 16};  // 8 bricks, 16 hash slots

std::uint64_t Key(std::int32_t bx, std::int32_t by, std::int32_t bz) {
  return BrickStore::PackBrick(bx, by, bz);
}

std::set<Brick> Allocated(const BrickStore& s) {
  std::set<Brick> out;
  s.ForEachBrick([&](std::int32_t bx, std::int32_t by, std::int32_t bz, const BrickData&) {
    out.emplace(bx, by, bz);
  });
  return out;
}

TEST(MapBrickStore, SizeForFitsTheBytesWithAHalfEmptyHash) {
  for (std::size_t bytes :
       {std::size_t{70'000}, std::size_t{1} << 20, std::size_t{5'000'001}, std::size_t{40} << 20}) {
    const BrickStore::Sizing s = BrickStore::SizeFor(bytes);
    EXPECT_LE(BrickStore::BytesFor(s), bytes) << bytes;
    EXPECT_GT(s.bricks, 0u) << bytes;
    EXPECT_EQ(s.hash_capacity & (s.hash_capacity - 1), 0u) << "power of two, " << bytes;
    EXPECT_GE(s.hash_capacity, 2 * s.bricks) << bytes;
    // Maximal: one brick more does not fit, or would need a larger hash.
    const BrickStore::Sizing more{s.bricks + 1, s.hash_capacity};
    EXPECT_TRUE(BrickStore::BytesFor(more) > bytes || 2 * more.bricks > s.hash_capacity) << bytes;
  }
  // The default map budget's order of magnitude (occupancy_map.hpp: about 30,000 bricks).
  const BrickStore::Sizing d = BrickStore::SizeFor(std::size_t{38} << 20);
  EXPECT_GT(d.bricks, 25'000u);
  EXPECT_LT(d.bricks, 40'000u);
}

TEST(MapBrickStore, PackUnpackRoundTripsNegativeAndExtremeCoordinates) {
  const std::int32_t lim = (1 << 20) - 1;
  for (const Brick& b : {Brick{0, 0, 0}, Brick{-1, 2, -3}, Brick{lim, -lim, 7},
                         Brick{-(1 << 20), lim, -(1 << 20)}}) {
    std::int32_t out[3];
    BrickStore::UnpackBrick(Key(std::get<0>(b), std::get<1>(b), std::get<2>(b)), out);
    EXPECT_EQ(Brick(out[0], out[1], out[2]), b);
  }
  EXPECT_NE(Key(1, 0, 0), Key(0, 1, 0));
  EXPECT_NE(Key(0, 1, 0), Key(0, 0, 1));
  EXPECT_NE(Key(-1, 0, 0), BrickStore::kEmptyKey);
}

TEST(MapBrickStore, AllocatesInSlotOrderUntilThePoolIsExhausted) {
  BrickStore s;
  ASSERT_TRUE(s.Plan(kEight, kRes, kThreshold).ok());
  EXPECT_TRUE(s.planned());
  EXPECT_EQ(s.capacity(), 8u);
  EXPECT_EQ(s.used(), 0u);
  for (std::int32_t i = 0; i < 8; ++i) {
    EXPECT_EQ(s.Find(Key(i, -i, 2 * i)), -1);
    EXPECT_EQ(s.Allocate(Key(i, -i, 2 * i)), i);
    EXPECT_EQ(s.used(), static_cast<std::size_t>(i + 1));
  }
  EXPECT_EQ(s.free_count(), 0u);
  EXPECT_EQ(s.Allocate(Key(100, 0, 0)), -1) << "full: Allocate never evicts";
  EXPECT_EQ(s.Find(Key(100, 0, 0)), -1);
  EXPECT_EQ(s.used(), 8u);
  for (std::int32_t i = 0; i < 8; ++i) EXPECT_EQ(s.Find(Key(i, -i, 2 * i)), i);
}

TEST(MapBrickStore, ReaderReadsThroughTheHashWithFloorDivision) {
  BrickStore s;
  ASSERT_TRUE(s.Plan(kEight, kRes, kThreshold).ok());
  const std::int32_t a = s.Allocate(Key(-1, 0, 2));
  ASSERT_GE(a, 0);
  BrickData& b = s.brick(a);
  for (std::int16_t v : b.v) ASSERT_EQ(v, kUnknownLogOdds) << "a new brick is unknown";
  // Voxel (-1, 3, 23): brick (-1, 0, 2), local (7, 3, 7).
  b.v[7 + 8 * 3 + 64 * 7] = kThreshold;
  // Voxel (-8, 0, 16): brick (-1, 0, 2), local (0, 0, 0).
  b.v[0] = kThreshold - 1;

  BrickStore::Reader r(s);
  EXPECT_EQ(r.RawLogOdds({-1, 3, 23}), kThreshold);
  EXPECT_EQ(r.State({-1, 3, 23}), VoxelState::kOccupied) << "threshold itself is occupied";
  EXPECT_EQ(r.RawLogOdds({-8, 0, 16}), kThreshold - 1);
  EXPECT_EQ(r.State({-8, 0, 16}), VoxelState::kFree);
  EXPECT_EQ(r.State({-2, 3, 23}), VoxelState::kUnknown) << "unobserved voxel of the brick";
  EXPECT_EQ(r.State({1, 3, 23}), VoxelState::kUnknown) << "voxel 1 is in brick 0, not -1";
  EXPECT_EQ(r.RawLogOdds({-1, 3, 23 + kMaxVoxelCoord}), kUnknownLogOdds) << "outside the grid";
  EXPECT_EQ(r.Brick(-1, 0, 2), &s.brick(a));
  EXPECT_EQ(r.Brick(0, 0, 2), nullptr);
  EXPECT_EQ(r.Brick(-1, 0, 2), &s.brick(a)) << "after a miss the cache moves on";
}

TEST(MapBrickStore, EvictsTheFarthestFirstTiesByLargerKey) {
  BrickStore s;
  ASSERT_TRUE(s.Plan(kEight, kRes, kThreshold).ok());
  // Brick (bx, 0, 0)'s centre is ((bx + 0.5) 0.8, 0.4, 0.4) m; from the centre (0, 0.4, 0.4) its
  // distance is |bx + 0.5| 0.8 m, so bx and -1 - bx tie exactly.
  s.set_center(Eigen::Vector3d(0.0, 0.4, 0.4));
  for (std::int32_t bx : {0, -1, 1, -2, 2, -3, 5, -5}) ASSERT_GE(s.Allocate(Key(bx, 0, 0)), 0);
  ASSERT_GT(Key(2, 0, 0), Key(-3, 0, 0)) << "PackBrick is monotonic in bx";
  // Farthest: 5 (5.5), -5 (4.5), then of the tie 2 / -3 (2.5) the larger key, 2.
  EXPECT_EQ(s.EvictFarthest(3, 0), 3u);
  EXPECT_EQ(Allocated(s),
            (std::set<Brick>{{0, 0, 0}, {-1, 0, 0}, {1, 0, 0}, {-2, 0, 0}, {-3, 0, 0}}));
  EXPECT_EQ(s.used(), 5u);
  EXPECT_EQ(s.EvictFarthest(1, 0), 1u);
  EXPECT_EQ(s.Find(Key(-3, 0, 0)), -1);
  // The tie 1 / -2 (1.5): brick 1 goes, -2 stays.
  EXPECT_EQ(s.EvictFarthest(1, 0), 1u);
  EXPECT_EQ(s.Find(Key(1, 0, 0)), -1);
  EXPECT_GE(s.Find(Key(-2, 0, 0)), 0);
  // The eviction follows the centre: from x = -10 m brick 0 is now the farthest.
  s.set_center(Eigen::Vector3d(-10.0, 0.4, 0.4));
  EXPECT_EQ(s.EvictFarthest(1, 0), 1u);
  EXPECT_EQ(Allocated(s), (std::set<Brick>{{-1, 0, 0}, {-2, 0, 0}}));
  // More than allocated: evicts what there is.
  EXPECT_EQ(s.EvictFarthest(100, 0), 2u);
  EXPECT_EQ(s.used(), 0u);
  EXPECT_EQ(s.EvictFarthest(1, 0), 0u);
}

TEST(MapBrickStore, ProtectedStampIsNeverEvictedAndAllocateResetsTheStamp) {
  BrickStore s;
  ASSERT_TRUE(s.Plan(kEight, kRes, kThreshold).ok());
  const std::int32_t far = s.Allocate(Key(50, 0, 0));
  const std::int32_t near = s.Allocate(Key(1, 0, 0));
  ASSERT_GE(far, 0);
  ASSERT_GE(near, 0);
  s.Stamp(far, 7);
  EXPECT_EQ(s.EvictFarthest(1, 7), 1u);
  EXPECT_GE(s.Find(Key(50, 0, 0)), 0) << "stamped 7: protected";
  EXPECT_EQ(s.Find(Key(1, 0, 0)), -1);
  EXPECT_EQ(s.EvictFarthest(1, 7), 0u) << "only protected bricks left";
  EXPECT_EQ(s.EvictFarthest(1, 8), 1u) << "another stamp protects nothing here";
  // A re-allocated slot starts at stamp 0: stamp 7 does not protect it.
  const std::int32_t again = s.Allocate(Key(60, 0, 0));
  ASSERT_GE(again, 0);
  EXPECT_EQ(s.EvictFarthest(1, 7), 1u);
  EXPECT_EQ(s.used(), 0u);
}

TEST(MapBrickStore, FreedSlotsAreReusedLastFreedFirst) {
  BrickStore s;
  ASSERT_TRUE(s.Plan(kEight, kRes, kThreshold).ok());
  for (std::int32_t bx = 0; bx < 8; ++bx) ASSERT_EQ(s.Allocate(Key(bx, 0, 0)), bx);
  s.set_center(Eigen::Vector3d::Zero());
  const std::int32_t slot7 = s.Find(Key(7, 0, 0));
  s.brick(slot7).v[5] = 42;
  s.brick(slot7).occupied_columns[5] = 1;
  ASSERT_EQ(s.EvictFarthest(1, 0), 1u);  // brick 7
  const std::int32_t reused = s.Allocate(Key(-3, 1, 1));
  EXPECT_EQ(reused, slot7);
  EXPECT_EQ(s.brick(reused).v[5], kUnknownLogOdds) << "a reused slot starts unknown";
  EXPECT_EQ(s.brick(reused).occupied_columns[5], 0);
  EXPECT_EQ(s.Find(Key(7, 0, 0)), -1);
  EXPECT_EQ(s.Find(Key(-3, 1, 1)), slot7);
}

// Random allocations and evictions of clustered keys (long probe runs in a small table) against
// a std::map: every present key is found at its slot, every absent one is not, after each step.
TEST(MapBrickStore, HashAgreesWithAReferenceThroughEvictions) {
  BrickStore s;
  const BrickStore::Sizing sizing{48, 128};
  ASSERT_TRUE(s.Plan(sizing, kRes, kThreshold).ok());
  std::map<Brick, std::int32_t> ref;
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> coord(-3, 3);
  std::uniform_real_distribution<double> pos(-3.0, 3.0);
  for (int step = 0; step < 3000; ++step) {
    const Brick b{coord(rng), coord(rng), coord(rng)};
    if (ref.count(b) == 0) {
      const std::int32_t i = s.Allocate(Key(std::get<0>(b), std::get<1>(b), std::get<2>(b)));
      if (ref.size() == sizing.bricks) {
        ASSERT_EQ(i, -1);
      } else {
        ASSERT_GE(i, 0);
        for (const auto& kv : ref) ASSERT_NE(kv.second, i) << "slot handed out twice";
        ref[b] = i;
      }
    }
    if (step % 7 == 0) {
      s.set_center(Eigen::Vector3d(pos(rng), pos(rng), pos(rng)));
      const std::size_t before = s.used();
      const std::size_t n = s.EvictFarthest(1 + step % 5, 0);
      ASSERT_EQ(s.used(), before - n);
      const std::set<Brick> now = Allocated(s);
      for (auto it = ref.begin(); it != ref.end();) {
        it = now.count(it->first) != 0 ? std::next(it) : ref.erase(it);
      }
      ASSERT_EQ(ref.size(), now.size());
    }
    ASSERT_EQ(s.used(), ref.size());
    for (int x = -3; x <= 3; ++x) {
      for (int y = -3; y <= 3; ++y) {
        for (int z = -3; z <= 3; ++z) {
          const auto it = ref.find(Brick{x, y, z});
          ASSERT_EQ(s.Find(Key(x, y, z)), it == ref.end() ? -1 : it->second)
              << "step " << step << " brick " << x << " " << y << " " << z;
        }
      }
    }
  }
}

TEST(MapBrickStore, IteratesKnownVoxelsWithOdomVoxelKeys) {
  BrickStore s;
  ASSERT_TRUE(s.Plan(kEight, kRes, kThreshold).ok());
  const std::int32_t a = s.Allocate(Key(2, -1, 0));
  const std::int32_t b = s.Allocate(Key(0, 0, -5));
  ASSERT_GE(a, 0);
  ASSERT_GE(b, 0);
  s.brick(a).v[1 + 8 * 2 + 64 * 3] = 5;  // voxel (17, -6, 3)
  s.brick(b).v[511] = -7;                // voxel (7, 7, -33)
  std::map<Brick, std::int16_t> seen;
  s.ForEachKnownVoxel([&](const VoxelKey& k, std::int16_t v) { seen[Brick{k.x, k.y, k.z}] = v; });
  EXPECT_EQ(seen, (std::map<Brick, std::int16_t>{{{17, -6, 3}, 5}, {{7, 7, -33}, -7}}));
  EXPECT_EQ(Allocated(s), (std::set<Brick>{{2, -1, 0}, {0, 0, -5}}));
}

TEST(MapBrickStore, ClearEmptiesAndRestartsTheSlotOrderReleaseUnplans) {
  BrickStore s;
  ASSERT_TRUE(s.Plan(kEight, kRes, kThreshold).ok());
  for (std::int32_t bx = 0; bx < 5; ++bx) ASSERT_GE(s.Allocate(Key(bx, 0, 0)), 0);
  s.brick(s.Find(Key(0, 0, 0))).v[0] = 9;  // slot 0
  s.Clear();
  EXPECT_EQ(s.used(), 0u);
  EXPECT_EQ(s.Find(Key(0, 0, 0)), -1);
  EXPECT_TRUE(Allocated(s).empty());
  EXPECT_EQ(s.Allocate(Key(9, 9, 9)), 0) << "slot order restarts at 0";
  EXPECT_EQ(BrickStore::Reader(s).RawLogOdds({72, 72, 72}), kUnknownLogOdds) << "data reset";

  s.Release();
  EXPECT_FALSE(s.planned());
  EXPECT_EQ(s.capacity(), 0u);
  BrickStore::Reader r(s);
  EXPECT_EQ(r.Brick(9, 9, 9), nullptr);
  EXPECT_EQ(r.State({72, 72, 72}), VoxelState::kUnknown);
  EXPECT_TRUE(Allocated(s).empty());
  // Plan again from scratch.
  ASSERT_TRUE(s.Plan(kEight, kRes, kThreshold).ok());
  EXPECT_EQ(s.capacity(), 8u);
  EXPECT_EQ(s.used(), 0u);
}

TEST(MapBrickStore, RunPathDoesNotAllocate) {
  BrickStore s;
  ASSERT_TRUE(s.Plan(BrickStore::SizeFor(std::size_t{1} << 20), kRes, kThreshold).ok());
  voxtrav::test::AllocScope scope;
  for (std::int32_t i = 0; i < 500; ++i) (void)s.Allocate(Key(i % 23, i / 23, -i));
  s.set_center(Eigen::Vector3d(1, 2, 3));
  (void)s.EvictFarthest(200, 0);
  BrickStore::Reader r(s);
  (void)r.State({1, 2, 3});
  (void)s.Find(Key(1, 1, 1));
  s.Clear();
  EXPECT_EQ(scope.allocations(), 0u);
}

}  // namespace
}  // namespace voxtrav::map
