// Rulebooks against brute force (definitions in rulebook.hpp), built over the dense (bounded
// window) and hash (unbounded) coordinate indexes, on empty, single-voxel, border, dense-block,
// surface and uniform random sets; unions and pruning of coordinate sets.
#include "voxtrav/kernels/rulebook.hpp"

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "kernel_testing.hpp"

namespace voxtrav::kernels {
namespace {

using testing::AllShapes;
using testing::kWindow;
using testing::RandomSet;
using testing::Triples;
using testing::TriplesOf;

const GridBounds kUnbounded{};

// The same set moved into negative coordinates (exercises floor division in hash mode).
CoordSet Shifted(const CoordSet& s, int by) {
  CoordSet o = s;
  for (Coord& c : o.coords) {
    c.x -= by;
    c.y -= by / 2;
    c.z -= by;
  }
  return o;
}

TEST(RulebookTest, KernelOffsetConvention) {
  EXPECT_EQ(KernelOffsetMin(1), 0);
  EXPECT_EQ(KernelOffsetMin(2), 0);
  EXPECT_EQ(KernelOffsetMin(3), -1);
  EXPECT_EQ(KernelOffsetMin(4), -1);
  EXPECT_EQ(KernelOffsetIndex(4, -1, -1, -1), 0);
  EXPECT_EQ(KernelOffsetIndex(4, 2, 2, 2), 63);
  EXPECT_EQ(KernelOffsetIndex(3, 0, 0, 0), 13);
  EXPECT_EQ(KernelOffsetIndex(2, 1, 0, 1), 5);
}

// Strided k4 by hand: fine voxel (2,3,4) -> coarse (1,1,2); output (1,1,2) reads 2o + d with
// d = (0, 1, 0), so the pair uses offset index of (0,1,0).
TEST(RulebookTest, StridedHandExample) {
  RulebookBuilder b(kWindow, 16);
  CoordSet in;
  in.coords = {{2, 3, 4}};
  CoordSet out;
  Rulebook rb;
  ASSERT_TRUE(b.Strided(in, 4, &out, &rb).ok());
  ASSERT_EQ(out.size(), 1);
  EXPECT_EQ(out.coords[0], (Coord{1, 1, 2}));
  EXPECT_EQ(out.level, 1);
  // x = 2: d in {0, 2} -> o = 1 or 0; only o = 1 exists. y = 3: d in {-1, 1} -> o = 2 or 1.
  ASSERT_EQ(rb.pairs(), 1);
  const int k = KernelOffsetIndex(4, 0, 1, 0);
  EXPECT_EQ(rb.offset_begin[static_cast<std::size_t>(k) + 1] - rb.offset_begin[static_cast<std::size_t>(k)], 1);
}

TEST(RulebookTest, StridedMatchesBruteForce) {
  std::mt19937 rng(3);
  for (const GridBounds& bounds : {kWindow, kUnbounded}) {
    RulebookBuilder b(bounds, 64);
    for (int kernel : {2, 3, 4}) {
      for (int level : {0, 2}) {
        for (auto shape : AllShapes()) {
          CoordSet in = RandomSet(shape, kWindow, level, 2000, rng);
          if (!bounds.bounded()) in = Shifted(in, 21);
          CoordSet out, bout;
          Rulebook rb;
          Triples bt;
          ASSERT_TRUE(b.Strided(in, kernel, &out, &rb).ok());
          testing::BruteStrided(in, kernel, &bout, &bt);
          EXPECT_EQ(out.coords, bout.coords) << "kernel " << kernel << " shape " << static_cast<int>(shape);
          EXPECT_EQ(out.level, level + 1);
          EXPECT_EQ(TriplesOf(rb), bt) << "kernel " << kernel << " shape " << static_cast<int>(shape);
          EXPECT_EQ(rb.n_in, in.size());
          EXPECT_EQ(rb.n_out, out.size());
          EXPECT_EQ(rb.kvol, kernel * kernel * kernel);
        }
      }
    }
  }
}

TEST(RulebookTest, TransposedMatchesBruteForce) {
  std::mt19937 rng(4);
  for (const GridBounds& bounds : {kWindow, kUnbounded}) {
    RulebookBuilder b(bounds, 64);
    for (int kernel : {2, 4}) {
      for (int level : {1, 3}) {
        for (auto shape : AllShapes()) {
          CoordSet in = RandomSet(shape, kWindow, level, 600, rng);
          if (!bounds.bounded()) in = Shifted(in, 9);
          CoordSet out, bout;
          Rulebook rb;
          Triples bt;
          ASSERT_TRUE(b.Transposed(in, kernel, &out, &rb).ok());
          testing::BruteTransposed(in, kernel, bounds, &bout, &bt);
          EXPECT_EQ(out.coords, bout.coords) << "kernel " << kernel << " shape " << static_cast<int>(shape);
          EXPECT_EQ(out.level, level - 1);
          EXPECT_EQ(TriplesOf(rb), bt);
        }
      }
    }
  }
}

TEST(RulebookTest, SubmanifoldMatchesBruteForce) {
  std::mt19937 rng(5);
  for (const GridBounds& bounds : {kWindow, kUnbounded}) {
    RulebookBuilder b(bounds, 64);
    for (int kernel : {1, 3}) {
      for (auto shape : AllShapes()) {
        CoordSet in = RandomSet(shape, kWindow, 0, 3000, rng);
        if (!bounds.bounded()) in = Shifted(in, 30);
        Rulebook rb;
        Triples bt;
        ASSERT_TRUE(b.Submanifold(in, kernel, &rb).ok());
        testing::BruteSubmanifold(in, kernel, &bt);
        EXPECT_EQ(TriplesOf(rb), bt);
        EXPECT_EQ(rb.n_out, in.size());
      }
    }
  }
}

// Within one offset an output row appears at most once, and pairs are in ascending input and
// output order: the compute kernels rely on all three.
TEST(RulebookTest, OffsetGroupsHaveDistinctOutputsAndSortedInputs) {
  std::mt19937 rng(6);
  RulebookBuilder b(kWindow);
  const CoordSet in = RandomSet(testing::SetShape::kSurface, kWindow, 0, 12000, rng);
  CoordSet mid, up;
  Rulebook rbs, rbt, rbm;
  ASSERT_TRUE(b.Strided(in, 4, &mid, &rbs).ok());
  ASSERT_TRUE(b.Transposed(mid, 4, &up, &rbt).ok());
  ASSERT_TRUE(b.Submanifold(in, 3, &rbm).ok());
  for (const Rulebook* rb : {&rbs, &rbt, &rbm}) {
    for (int k = 0; k < rb->kvol; ++k) {
      std::set<std::int32_t> outs;
      for (auto p = rb->offset_begin[static_cast<std::size_t>(k)]; p < rb->offset_begin[static_cast<std::size_t>(k) + 1]; ++p) {
        EXPECT_TRUE(outs.insert(rb->out[static_cast<std::size_t>(p)]).second);
        if (p > rb->offset_begin[static_cast<std::size_t>(k)]) {
          EXPECT_LT(rb->in[static_cast<std::size_t>(p) - 1], rb->in[static_cast<std::size_t>(p)]);
          EXPECT_LT(rb->out[static_cast<std::size_t>(p) - 1], rb->out[static_cast<std::size_t>(p)]);
        }
      }
    }
  }
  // Strided k4 then transposed k4 covers every original voxel.
  const auto rows = testing::RowMap(up);
  for (const Coord& c : in.coords) EXPECT_TRUE(rows.count(c) == 1);
}

TEST(RulebookTest, DenseAndHashBuildIdenticalRulebooks) {
  std::mt19937 rng(7);
  RulebookBuilder dense(kWindow), hash(kUnbounded);
  const CoordSet in = RandomSet(testing::SetShape::kSurface, kWindow, 0, 8000, rng);
  CoordSet od, oh;
  Rulebook rd, rh;
  ASSERT_TRUE(dense.Strided(in, 4, &od, &rd).ok());
  ASSERT_TRUE(hash.Strided(in, 4, &oh, &rh).ok());
  EXPECT_EQ(od.coords, oh.coords);
  EXPECT_EQ(rd.offset_begin, rh.offset_begin);
  EXPECT_EQ(rd.in, rh.in);
  EXPECT_EQ(rd.out, rh.out);
}

TEST(RulebookTest, RejectsBadArguments) {
  RulebookBuilder b(kWindow, 16);
  CoordSet in, out;
  in.coords = {{0, 0, 0}};
  Rulebook rb;
  EXPECT_EQ(b.Strided(in, 5, &out, &rb).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(b.Transposed(in, 4, &out, &rb).code(), StatusCode::kInvalidArgument);  // level 0
  in.level = 1;
  EXPECT_EQ(b.Transposed(in, 3, &out, &rb).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(b.Submanifold(in, 2, &rb).code(), StatusCode::kInvalidArgument);
  in.coords = {{50, 0, 0}};  // outside the level-1 window (40 cells)
  EXPECT_EQ(b.Submanifold(in, 3, &rb).code(), StatusCode::kOutOfRange);
}

TEST(RulebookTest, RebuildingAFrameDoesNotAllocate) {
  std::mt19937 rng(8);
  RulebookBuilder b(kWindow);
  const CoordSet in = RandomSet(testing::SetShape::kSurface, kWindow, 0, 12000, rng);
  CoordSet l1, l0;
  Rulebook rs, rt, rm;
  ASSERT_TRUE(b.Strided(in, 4, &l1, &rs).ok());
  ASSERT_TRUE(b.Transposed(l1, 2, &l0, &rt).ok());
  ASSERT_TRUE(b.Submanifold(in, 3, &rm).ok());
  test::AllocScope scope;
  ASSERT_TRUE(b.Strided(in, 4, &l1, &rs).ok());
  ASSERT_TRUE(b.Transposed(l1, 2, &l0, &rt).ok());
  ASSERT_TRUE(b.Submanifold(in, 3, &rm).ok());
  EXPECT_EQ(scope.allocations(), 0u);
}

TEST(UnionTest, MatchesSetUnion) {
  std::mt19937 rng(9);
  for (auto sa : AllShapes()) {
    for (auto sb : {testing::SetShape::kEmpty, testing::SetShape::kUniform, testing::SetShape::kDenseBlock}) {
      const CoordSet a = RandomSet(sa, kWindow, 2, 300, rng);
      const CoordSet b = RandomSet(sb, kWindow, 2, 300, rng);
      CoordSet u;
      std::vector<std::int32_t> ma, mb;
      ASSERT_TRUE(UnionCoords(a, b, &u, &ma, &mb).ok());
      std::set<Coord> ref(a.coords.begin(), a.coords.end());
      ref.insert(b.coords.begin(), b.coords.end());
      EXPECT_EQ(u.coords, std::vector<Coord>(ref.begin(), ref.end()));
      for (std::size_t i = 0; i < a.coords.size(); ++i) EXPECT_EQ(u.coords[static_cast<std::size_t>(ma[i])], a.coords[i]);
      for (std::size_t i = 0; i < b.coords.size(); ++i) EXPECT_EQ(u.coords[static_cast<std::size_t>(mb[i])], b.coords[i]);
    }
  }
  CoordSet a, b, u;
  b.level = 1;
  std::vector<std::int32_t> ma, mb;
  EXPECT_FALSE(UnionCoords(a, b, &u, &ma, &mb).ok());
}

TEST(PruneTest, KeepsMaskedRowsInOrder) {
  std::mt19937 rng(10);
  const CoordSet in = RandomSet(testing::SetShape::kUniform, kWindow, 0, 1000, rng);
  std::vector<std::uint8_t> keep(in.coords.size());
  for (auto& k : keep) k = static_cast<std::uint8_t>(rng() % 3 == 0 ? 0 : 1 + rng() % 200);
  CoordSet out;
  std::vector<std::int32_t> kept;
  ASSERT_TRUE(PruneCoords(in, keep.data(), &out, &kept).ok());
  std::vector<Coord> ref;
  std::vector<std::int32_t> ref_rows;
  for (std::size_t i = 0; i < keep.size(); ++i) {
    if (keep[i] != 0) {
      ref.push_back(in.coords[i]);
      ref_rows.push_back(static_cast<std::int32_t>(i));
    }
  }
  EXPECT_EQ(out.coords, ref);
  EXPECT_EQ(kept, ref_rows);
  EXPECT_TRUE(ValidateCoordSet(out, kWindow).ok());
  std::vector<std::uint8_t> none(in.coords.size(), 0);
  ASSERT_TRUE(PruneCoords(in, none.data(), &out, &kept).ok());
  EXPECT_EQ(out.size(), 0);
}

}  // namespace
}  // namespace voxtrav::kernels
