// Coordinate sets and the coordinate index against brute force (definitions in coords.hpp), for
// the dense (bounded window) and hash (unbounded) indexes, on empty, single-voxel, border,
// dense-block, surface and uniform random sets.
#include "voxtrav/kernels/coords.hpp"

#include <gtest/gtest.h>

#include "kernel_testing.hpp"
#include "voxtrav/kernels/rulebook.hpp"

namespace voxtrav::kernels {
namespace {

using testing::AllShapes;
using testing::kWindow;
using testing::RandomSet;
using testing::Triples;
using testing::TriplesOf;

const GridBounds kUnbounded{};

TEST(CoordIndexTest, DenseAndHashFindExactlyTheSet) {
  std::mt19937 rng(1);
  for (auto shape : AllShapes()) {
    const CoordSet s = RandomSet(shape, kWindow, 0, 3000, rng);
    for (const GridBounds& b : {kWindow, kUnbounded}) {
      CoordIndex ix;
      ix.Reset(b, 0, 4096);
      ASSERT_TRUE(ix.Build(s.coords.data(), s.size()).ok());
      EXPECT_EQ(ix.dense(), b.bounded());
      for (std::int32_t i = 0; i < s.size(); ++i) EXPECT_EQ(ix.Find(s.coords[static_cast<std::size_t>(i)]), i);
      const auto rows = testing::RowMap(s);
      for (int t = 0; t < 2000; ++t) {
        const Coord c{static_cast<int>(rng() % 84) - 2, static_cast<int>(rng() % 84) - 2, static_cast<int>(rng() % 44) - 2};
        const auto it = rows.find(c);
        EXPECT_EQ(ix.Find(c), it == rows.end() ? -1 : it->second);
      }
    }
  }
}

TEST(CoordIndexTest, RebuildForgetsThePreviousSet) {
  std::mt19937 rng(2);
  for (const GridBounds& b : {kWindow, kUnbounded}) {
    CoordIndex ix;
    ix.Reset(b, 1, 1024);
    const CoordSet a = RandomSet(testing::SetShape::kUniform, kWindow, 1, 500, rng);
    const CoordSet c = RandomSet(testing::SetShape::kUniform, kWindow, 1, 500, rng);
    ASSERT_TRUE(ix.Build(a.coords.data(), a.size()).ok());
    ASSERT_TRUE(ix.Build(c.coords.data(), c.size()).ok());
    const auto rows = testing::RowMap(c);
    for (const Coord& p : a.coords) {
      const auto it = rows.find(p);
      EXPECT_EQ(ix.Find(p), it == rows.end() ? -1 : it->second);
    }
  }
}

// A bounded grid too large for a dense volume falls back to the hash table, bounds still enforced.
TEST(CoordIndexTest, HugeBoundedGridUsesHash) {
  const GridBounds huge{4096, 4096, 2048};
  CoordIndex ix;
  ix.Reset(huge, 0, 16);
  EXPECT_FALSE(ix.dense());
  const Coord cs[] = {{0, 0, 0}, {4095, 17, 2047}, {100, 4000, 5}};
  ASSERT_TRUE(ix.Build(cs, 3).ok());
  EXPECT_EQ(ix.Find(Coord{4095, 17, 2047}), 1);
  EXPECT_EQ(ix.Find(Coord{-1, 0, 0}), -1);
  const Coord outside[] = {{4096, 0, 0}};
  EXPECT_EQ(ix.Build(outside, 1).code(), StatusCode::kOutOfRange);
  std::mt19937 rng(31);
  RulebookBuilder b(huge, 2048);
  const CoordSet in = RandomSet(testing::SetShape::kUniform, kWindow, 0, 1500, rng);
  CoordSet out = testing::Room(), bout = testing::Room();
  Rulebook rb = testing::RoomRb();
  Triples bt;
  ASSERT_TRUE(b.Strided(in, 4, &out, &rb).ok());
  testing::BruteStrided(in, 4, &bout, &bt);
  EXPECT_EQ(out.coords, bout.coords);
  EXPECT_EQ(TriplesOf(rb), bt);
}

TEST(CoordIndexTest, OutOfBoundsBuildFails) {
  CoordIndex ix;
  ix.Reset(kWindow, 0, 4);
  const Coord bad[] = {{0, 0, 0}, {80, 0, 0}};
  const Status s = ix.Build(bad, 2);
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_EQ(ix.Find(Coord{0, 0, 0}), -1);
}

// Capacities are fixed at Reset: past them building fails (kBudgetExceeded) and leaves the index
// empty and reusable, instead of growing.
TEST(CoordIndexTest, PastItsCapacityFailsInsteadOfGrowing) {
  CoordIndex hash;
  hash.Reset(kUnbounded, 0, 16);  // 64 slots: room for 32 voxels
  std::vector<Coord> many;
  for (int i = 0; i < 40; ++i) many.push_back(Coord{i, -i, 2 * i});
  EXPECT_EQ(hash.Build(many.data(), 40).code(), StatusCode::kBudgetExceeded);
  EXPECT_EQ(hash.Find(many[0]), -1);
  ASSERT_TRUE(hash.Build(many.data(), 32).ok());
  EXPECT_EQ(hash.Find(many[31]), 31);

  CoordIndex dense;
  dense.Reset(kWindow, 0, 4);
  FixedBuffer<Coord> small = FixedBuffer<Coord>::Owning(2);
  dense.BeginUnique();
  for (int i = 0; i < 3; ++i) dense.Add(Coord{i, 0, 0});
  EXPECT_EQ(dense.FinishUnique(&small).code(), StatusCode::kBudgetExceeded);
  EXPECT_EQ(small.size(), 0u);
  EXPECT_EQ(dense.Find(Coord{0, 0, 0}), -1);
  // The failed set left no marks behind: the next set is exactly what was added.
  dense.BeginUnique();
  dense.Add(Coord{5, 5, 5});
  ASSERT_TRUE(dense.FinishUnique(&small).ok());
  ASSERT_EQ(small.size(), 1u);
  EXPECT_EQ(small[0], (Coord{5, 5, 5}));
  EXPECT_EQ(dense.Find(Coord{5, 5, 5}), 0);
  EXPECT_EQ(dense.Find(Coord{1, 0, 0}), -1);
}

TEST(CoordSetTest, ValidateRejectsUnsortedAndOutside) {
  CoordSet s = testing::Room();
  s = testing::SetOf(s.level, {{1, 0, 0}, {0, 0, 0}});
  EXPECT_EQ(ValidateCoordSet(s, kWindow).code(), StatusCode::kInvalidArgument);
  s = testing::SetOf(s.level, {{0, 0, 0}, {0, 0, 0}});
  EXPECT_EQ(ValidateCoordSet(s, kWindow).code(), StatusCode::kInvalidArgument);
  s = testing::SetOf(s.level, {{0, 0, 40}});
  EXPECT_EQ(ValidateCoordSet(s, kWindow).code(), StatusCode::kOutOfRange);
  s.level = 1;
  s = testing::SetOf(s.level, {{39, 39, 19}});
  EXPECT_TRUE(ValidateCoordSet(s, kWindow).ok());
  s = testing::SetOf(s.level, {{40, 0, 0}});
  EXPECT_FALSE(ValidateCoordSet(s, kWindow).ok());
}

}  // namespace
}  // namespace voxtrav::kernels
