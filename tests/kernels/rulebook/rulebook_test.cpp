// Rulebooks against brute force (definitions in rulebook.hpp), built over the dense (bounded
// window) and hash (unbounded) coordinate indexes, on empty, single-voxel, border, dense-block,
// surface and uniform random sets; unions and pruning of coordinate sets; builders with a worker
// pool build the same maps and report the same errors.
#include "voxtrav/kernels/rulebook.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "alloc_counter.hpp"
#include "kernel_testing.hpp"
#include "voxtrav/kernels/worker_pool.hpp"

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
  CoordSet o = CoordSet::Copy(s.level, s.coords.data(), s.coords.size());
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
  CoordSet in = testing::Room();
  in = testing::SetOf(in.level, {{2, 3, 4}});
  CoordSet out = testing::Room();
  Rulebook rb = testing::RoomRb();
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
    RulebookBuilder b(bounds, 4096);
    for (int kernel : {2, 3, 4}) {
      for (int level : {0, 2}) {
        for (auto shape : AllShapes()) {
          CoordSet in = RandomSet(shape, kWindow, level, 2000, rng);
          if (!bounds.bounded()) in = Shifted(in, 21);
          CoordSet out = testing::Room(), bout = testing::Room();
          Rulebook rb = testing::RoomRb();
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

// The offset masks are the brute-force strided pairs' offsets, output by output, on both indexes;
// the output set is Strided's. Too small a mask buffer fails with kBudgetExceeded.
TEST(RulebookTest, StridedOffsetMasksMatchBruteForce) {
  std::mt19937 rng(31);
  for (const GridBounds& bounds : {kWindow, kUnbounded}) {
    RulebookBuilder b(bounds, 4096);
    for (int kernel : {2, 3, 4}) {
      for (int level : {0, 2}) {
        for (auto shape : AllShapes()) {
          CoordSet in = RandomSet(shape, kWindow, level, 2000, rng);
          if (!bounds.bounded()) in = Shifted(in, 21);
          CoordSet out = testing::Room(), bout = testing::Room();
          auto masks = FixedBuffer<std::uint64_t>::Owning(std::size_t{1} << 18);
          Triples bt;
          ASSERT_TRUE(b.StridedOffsetMasks(in, kernel, &out, &masks).ok());
          testing::BruteStrided(in, kernel, &bout, &bt);
          EXPECT_EQ(out.coords, bout.coords) << "kernel " << kernel << " shape " << static_cast<int>(shape);
          EXPECT_EQ(out.level, level + 1);
          std::vector<std::uint64_t> want(bout.coords.size(), 0);
          for (const auto& [k, i, o] : bt) want[static_cast<std::size_t>(o)] |= std::uint64_t{1} << k;
          ASSERT_EQ(masks.size(), want.size());
          EXPECT_TRUE(std::equal(want.begin(), want.end(), masks.begin()))
              << "kernel " << kernel << " shape " << static_cast<int>(shape);
        }
      }
    }
  }
  CoordSet in = RandomSet(testing::SetShape::kSurface, kWindow, 0, 500, rng);
  CoordSet out = testing::Room();
  auto few = FixedBuffer<std::uint64_t>::Owning(3);
  RulebookBuilder b(kWindow, 4096);
  EXPECT_EQ(b.StridedOffsetMasks(in, 4, &out, &few).code(), StatusCode::kBudgetExceeded);
  EXPECT_EQ(b.StridedOffsetMasks(in, 5, &out, &few).code(), StatusCode::kInvalidArgument);
}

TEST(RulebookTest, TransposedMatchesBruteForce) {
  std::mt19937 rng(4);
  for (const GridBounds& bounds : {kWindow, kUnbounded}) {
    RulebookBuilder b(bounds, 1 << 16);  // unbounded: up to 64 children per input voxel
    for (int kernel : {2, 4}) {
      for (int level : {1, 3}) {
        for (auto shape : AllShapes()) {
          CoordSet in = RandomSet(shape, kWindow, level, 600, rng);
          if (!bounds.bounded()) in = Shifted(in, 9);
          CoordSet out = testing::Room(), bout = testing::Room();
          Rulebook rb = testing::RoomRb();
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
    RulebookBuilder b(bounds, 4096);
    for (int kernel : {1, 3}) {
      for (auto shape : AllShapes()) {
        CoordSet in = RandomSet(shape, kWindow, 0, 3000, rng);
        if (!bounds.bounded()) in = Shifted(in, 30);
        Rulebook rb = testing::RoomRb();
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
  CoordSet mid = testing::Room(), up = testing::Room();
  Rulebook rbs = testing::RoomRb(), rbt = testing::RoomRb(), rbm = testing::RoomRb();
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
  CoordSet od = testing::Room(), oh = testing::Room();
  Rulebook rd = testing::RoomRb(), rh = testing::RoomRb();
  ASSERT_TRUE(dense.Strided(in, 4, &od, &rd).ok());
  ASSERT_TRUE(hash.Strided(in, 4, &oh, &rh).ok());
  EXPECT_EQ(od.coords, oh.coords);
  EXPECT_EQ(rd.offset_begin, rh.offset_begin);
  EXPECT_EQ(rd.in, rh.in);
  EXPECT_EQ(rd.out, rh.out);
}

// SetPool: every map, set, offset mask and validation error equals the pool-less builder's, on sets
// large enough for the parallel passes (>= 4096 rows, up to 64 chunks), on pools of 2 and 3.
TEST(RulebookTest, APooledBuilderBuildsTheSameMaps) {
  std::mt19937 rng(47);
  WorkerPool pools[2];
  ASSERT_TRUE(pools[0].Start(2, "vt-test-w").ok());
  ASSERT_TRUE(pools[1].Start(3, "vt-test-w").ok());
  RulebookBuilder plain(kWindow, 1 << 17);
  for (WorkerPool& pool : pools) {
    RulebookBuilder pooled(kWindow, 1 << 17);
    pooled.SetPool(&pool);
    for (auto shape : AllShapes()) {
      for (int level : {0, 1}) {
        const int voxels = 4096 + static_cast<int>(rng() % 20000);
        const CoordSet in = RandomSet(shape, kWindow, level, voxels, rng);
        for (int kernel : {2, 3, 4}) {
          CoordSet a = testing::Room(), b = testing::Room();
          Rulebook ra = testing::RoomRb(), rb = testing::RoomRb();
          ASSERT_TRUE(plain.Strided(in, kernel, &a, &ra).ok());
          ASSERT_TRUE(pooled.Strided(in, kernel, &b, &rb).ok());
          EXPECT_EQ(a.coords, b.coords);
          EXPECT_EQ(ra.offset_begin, rb.offset_begin) << "strided k" << kernel;
          EXPECT_EQ(ra.in, rb.in) << "strided k" << kernel;  // the same order, not just the same pairs
          EXPECT_EQ(ra.out, rb.out) << "strided k" << kernel;
          auto ma = FixedBuffer<std::uint64_t>::Owning(std::size_t{1} << 18);
          auto mb = FixedBuffer<std::uint64_t>::Owning(std::size_t{1} << 18);
          ASSERT_TRUE(plain.StridedOffsetMasks(in, kernel, &a, &ma).ok());
          ASSERT_TRUE(pooled.StridedOffsetMasks(in, kernel, &b, &mb).ok());
          EXPECT_EQ(ma, mb) << "masks, kernel " << kernel << " shape " << static_cast<int>(shape);
          if (kernel == 3 && level == 0) {
            ASSERT_TRUE(plain.Submanifold(in, 1, &ra).ok());
            ASSERT_TRUE(pooled.Submanifold(in, 1, &rb).ok());
            EXPECT_EQ(ra.offset_begin, rb.offset_begin);
            EXPECT_EQ(ra.in, rb.in) << "submanifold k1";
            EXPECT_EQ(ra.out, rb.out) << "submanifold k1";
          }
          if (level == 0 || kernel == 3) continue;
          ASSERT_TRUE(plain.Transposed(in, kernel, &a, &ra).ok());
          {
            test::AllocScope scope;
            ASSERT_TRUE(pooled.Transposed(in, kernel, &b, &rb).ok());
            EXPECT_EQ(scope.allocations(), 0u);
          }
          EXPECT_EQ(a.coords, b.coords) << "transposed k" << kernel << " shape " << static_cast<int>(shape);
          EXPECT_EQ(ra.offset_begin, rb.offset_begin);
          EXPECT_EQ(ra.in, rb.in);
          EXPECT_EQ(ra.out, rb.out);
          EXPECT_EQ(a.level, b.level);
        }
      }
    }
    // The same first error, wherever in the set it is.
    CoordSet in = RandomSet(testing::SetShape::kUniform, kWindow, 0, 12000, rng);
    for (std::size_t at : {std::size_t{1}, std::size_t{5000}, in.coords.size() - 1}) {
      CoordSet bad = CoordSet::Copy(0, in.coords.data(), in.coords.size());
      std::swap(bad.coords[at], bad.coords[at - 1]);
      bad.coords[in.coords.size() / 2].x = 1000;  // and out of bounds further on
      Rulebook ra = testing::RoomRb(), rb = testing::RoomRb();
      CoordSet a = testing::Room(), b = testing::Room();
      const Status sa = plain.Submanifold(bad, 3, &ra);
      const Status sb = pooled.Submanifold(bad, 3, &rb);
      EXPECT_FALSE(sb.ok());
      EXPECT_EQ(sa.code(), sb.code());
      EXPECT_EQ(std::string(sa.message()), std::string(sb.message()));
    }
  }
}

TEST(RulebookTest, RejectsBadArguments) {
  RulebookBuilder b(kWindow, 16);
  CoordSet in = testing::Room(), out = testing::Room();
  in = testing::SetOf(in.level, {{0, 0, 0}});
  Rulebook rb = testing::RoomRb();
  EXPECT_EQ(b.Strided(in, 5, &out, &rb).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(b.Transposed(in, 4, &out, &rb).code(), StatusCode::kInvalidArgument);  // level 0
  in.level = 1;
  EXPECT_EQ(b.Transposed(in, 3, &out, &rb).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(b.Submanifold(in, 2, &rb).code(), StatusCode::kInvalidArgument);
  in = testing::SetOf(1, {{50, 0, 0}});  // outside the level-1 window (40 cells)
  EXPECT_EQ(b.Submanifold(in, 3, &rb).code(), StatusCode::kOutOfRange);
}

TEST(RulebookTest, RebuildingAFrameDoesNotAllocate) {
  std::mt19937 rng(8);
  RulebookBuilder b(kWindow);
  const CoordSet in = RandomSet(testing::SetShape::kSurface, kWindow, 0, 12000, rng);
  CoordSet l1 = testing::Room(), l0 = testing::Room();
  Rulebook rs = testing::RoomRb(), rt = testing::RoomRb(), rm = testing::RoomRb();
  ASSERT_TRUE(b.Strided(in, 4, &l1, &rs).ok());
  ASSERT_TRUE(b.Transposed(l1, 2, &l0, &rt).ok());
  ASSERT_TRUE(b.Submanifold(in, 3, &rm).ok());
  test::AllocScope scope;
  ASSERT_TRUE(b.Strided(in, 4, &l1, &rs).ok());
  ASSERT_TRUE(b.Transposed(l1, 2, &l0, &rt).ok());
  ASSERT_TRUE(b.Submanifold(in, 3, &rm).ok());
  EXPECT_EQ(scope.allocations(), 0u);
}

// Every output has a fixed capacity; a map that could exceed it fails before writing (the memory
// plan of the network sizes them with the *Capacity bounds, checked here to be sufficient).
TEST(RulebookTest, OutputsPastCapacityFailAndTheBoundsSuffice) {
  std::mt19937 rng(12);
  const CoordSet in = RandomSet(testing::SetShape::kDenseBlock, kWindow, 0, 3000, rng);
  const auto n = static_cast<std::size_t>(in.size());
  const std::size_t l1_cells = 40 * 40 * 20;
  const MapCapacity sc = StridedCapacity(n, 4, l1_cells);
  RulebookBuilder b(kWindow, 4096);
  CoordSet l1 = CoordSet::Owning(0, sc.out_voxels);
  Rulebook rs = Rulebook::Owning(sc.pairs);
  ASSERT_TRUE(b.Strided(in, 4, &l1, &rs).ok());
  EXPECT_LE(static_cast<std::size_t>(rs.pairs()), sc.pairs);
  const MapCapacity tc = TransposedCapacity(l1.coords.size(), 4, 80 * 80 * 40);
  CoordSet l0 = CoordSet::Owning(0, tc.out_voxels);
  Rulebook rt = Rulebook::Owning(tc.pairs);
  ASSERT_TRUE(b.Transposed(l1, 4, &l0, &rt).ok());
  EXPECT_LE(static_cast<std::size_t>(rt.pairs()), tc.pairs);

  CoordSet tiny = CoordSet::Owning(0, l1.coords.size() - 1);
  EXPECT_EQ(b.Strided(in, 4, &tiny, &rs).code(), StatusCode::kBudgetExceeded);
  Rulebook short_rb = Rulebook::Owning(static_cast<std::size_t>(rt.pairs()) - 1);
  EXPECT_EQ(b.Transposed(l1, 4, &l0, &short_rb).code(), StatusCode::kBudgetExceeded);
  Rulebook one_short = Rulebook::Owning(n - 1);
  EXPECT_EQ(b.Submanifold(in, 1, &one_short).code(), StatusCode::kBudgetExceeded);
  RulebookBuilder narrow(kWindow, 4096, 10);  // candidate scratch for 10 pairs
  EXPECT_EQ(narrow.Submanifold(in, 3, &rt).code(), StatusCode::kBudgetExceeded);

  CoordSet u = CoordSet::Owning(0, n - 1);
  FixedBuffer<std::int32_t> ma = testing::Rows(), mb = testing::Rows(), kept = FixedBuffer<std::int32_t>::Owning(1);
  const CoordSet empty = CoordSet::Owning(0, 0);
  EXPECT_EQ(UnionCoords(in, empty, &u, &ma, &mb).code(), StatusCode::kBudgetExceeded);
  EXPECT_EQ(u.size(), 0);
  std::vector<std::uint8_t> all(n, 1);
  CoordSet pruned = testing::Room();
  EXPECT_EQ(PruneCoords(in, all.data(), &pruned, &kept).code(), StatusCode::kBudgetExceeded);
  EXPECT_EQ(pruned.size(), 0);
}

TEST(UnionTest, MatchesSetUnion) {
  std::mt19937 rng(9);
  for (auto sa : AllShapes()) {
    for (auto sb : {testing::SetShape::kEmpty, testing::SetShape::kUniform, testing::SetShape::kDenseBlock}) {
      const CoordSet a = RandomSet(sa, kWindow, 2, 300, rng);
      const CoordSet b = RandomSet(sb, kWindow, 2, 300, rng);
      CoordSet u = testing::Room();
      FixedBuffer<std::int32_t> ma = testing::Rows(), mb = testing::Rows();
      ASSERT_TRUE(UnionCoords(a, b, &u, &ma, &mb).ok());
      std::set<Coord> ref(a.coords.begin(), a.coords.end());
      ref.insert(b.coords.begin(), b.coords.end());
      EXPECT_EQ(testing::Vec(u.coords), std::vector<Coord>(ref.begin(), ref.end()));
      for (std::size_t i = 0; i < a.coords.size(); ++i) EXPECT_EQ(u.coords[static_cast<std::size_t>(ma[i])], a.coords[i]);
      for (std::size_t i = 0; i < b.coords.size(); ++i) EXPECT_EQ(u.coords[static_cast<std::size_t>(mb[i])], b.coords[i]);
    }
  }
  CoordSet a = testing::Room(), b = testing::Room(), u = testing::Room();
  b.level = 1;
  FixedBuffer<std::int32_t> ma = testing::Rows(), mb = testing::Rows();
  EXPECT_FALSE(UnionCoords(a, b, &u, &ma, &mb).ok());
}

// The pooled union cuts the larger set into row ranges and the other at the same coordinates:
// the same set and maps as one walk, whichever side is larger, with equal coordinates on a cut,
// and with no allocation.
TEST(UnionTest, APooledUnionMatches) {
  std::mt19937 rng(13);
  WorkerPool pools[2];
  ASSERT_TRUE(pools[0].Start(2, "vt-test-w").ok());
  ASSERT_TRUE(pools[1].Start(3, "vt-test-w").ok());
  for (WorkerPool& pool : pools) {
    for (auto [na, nb] : {std::pair{20000, 9000}, std::pair{3000, 24000}, std::pair{16000, 0}, std::pair{0, 16000}}) {
      const CoordSet a = RandomSet(testing::SetShape::kUniform, kWindow, 0, na, rng);
      // b: half of a's coordinates (so cuts land on shared ones) and nb new ones.
      std::vector<std::uint8_t> half(a.coords.size());
      for (auto& k : half) k = static_cast<std::uint8_t>(rng() % 2);
      CoordSet shared = testing::Room(), b = testing::Room();
      FixedBuffer<std::int32_t> rows = testing::Rows(), ma = testing::Rows(), mb = testing::Rows();
      ASSERT_TRUE(PruneCoords(a, half.data(), &shared, &rows).ok());
      const CoordSet extra = RandomSet(testing::SetShape::kDenseBlock, kWindow, 0, nb, rng);
      ASSERT_TRUE(UnionCoords(shared, extra, &b, &ma, &mb).ok());
      CoordSet u1 = testing::Room(), u2 = testing::Room();
      FixedBuffer<std::int32_t> a1 = testing::Rows(), b1 = testing::Rows(), a2 = testing::Rows(), b2 = testing::Rows();
      ASSERT_TRUE(UnionCoords(a, b, &u1, &a1, &b1).ok());
      {
        test::AllocScope scope;
        ASSERT_TRUE(UnionCoords(a, b, &u2, &a2, &b2, &pool).ok());
        EXPECT_EQ(scope.allocations(), 0u);
      }
      EXPECT_EQ(u1.coords, u2.coords) << na << " + " << nb;
      EXPECT_EQ(a1, a2);
      EXPECT_EQ(b1, b2);
      // Over capacity: the same error, nothing left in the output.
      CoordSet small = CoordSet::Owning(0, u1.coords.size() - 1);
      const Status s1 = UnionCoords(a, b, &small, &a1, &b1);
      const Status s2 = UnionCoords(a, b, &small, &a2, &b2, &pool);
      EXPECT_EQ(s2.code(), StatusCode::kBudgetExceeded);
      EXPECT_EQ(std::string(s1.message()), std::string(s2.message()));
      EXPECT_EQ(small.size(), 0);
    }
  }
}

TEST(PruneTest, KeepsMaskedRowsInOrder) {
  std::mt19937 rng(10);
  const CoordSet in = RandomSet(testing::SetShape::kUniform, kWindow, 0, 1000, rng);
  std::vector<std::uint8_t> keep(in.coords.size());
  for (auto& k : keep) k = static_cast<std::uint8_t>(rng() % 3 == 0 ? 0 : 1 + rng() % 200);
  CoordSet out = testing::Room();
  FixedBuffer<std::int32_t> kept = testing::Rows();
  ASSERT_TRUE(PruneCoords(in, keep.data(), &out, &kept).ok());
  std::vector<Coord> ref;
  std::vector<std::int32_t> ref_rows;
  for (std::size_t i = 0; i < keep.size(); ++i) {
    if (keep[i] != 0) {
      ref.push_back(in.coords[i]);
      ref_rows.push_back(static_cast<std::int32_t>(i));
    }
  }
  EXPECT_EQ(testing::Vec(out.coords), ref);
  EXPECT_EQ(testing::Vec(kept), ref_rows);
  EXPECT_TRUE(ValidateCoordSet(out, kWindow).ok());
  std::vector<std::uint8_t> none(in.coords.size(), 0);
  ASSERT_TRUE(PruneCoords(in, none.data(), &out, &kept).ok());
  EXPECT_EQ(out.size(), 0);
}

// On a pool, large sets are pruned in chunks: the same coordinates and rows; and the same failure
// when the result does not fit.
TEST(PruneTest, APooledPruneKeepsTheSameRows) {
  std::mt19937 rng(12);
  WorkerPool pool;
  ASSERT_TRUE(pool.Start(2, "vt-test-w").ok());
  for (int voxels : {9000, 24000}) {
    const CoordSet in = RandomSet(testing::SetShape::kUniform, kWindow, 0, voxels, rng);
    std::vector<std::uint8_t> keep(in.coords.size());
    for (auto& k : keep) k = static_cast<std::uint8_t>(rng() % 3 == 0 ? 0 : 1);
    CoordSet a = testing::Room(), b = testing::Room();
    FixedBuffer<std::int32_t> ra = testing::Rows(), rb = testing::Rows();
    ASSERT_TRUE(PruneCoords(in, keep.data(), &a, &ra).ok());
    {
      test::AllocScope scope;
      ASSERT_TRUE(PruneCoords(in, keep.data(), &b, &rb, &pool).ok());
      EXPECT_EQ(scope.allocations(), 0u);
    }
    EXPECT_EQ(a.coords, b.coords);
    EXPECT_EQ(ra, rb);
    CoordSet small = CoordSet::Owning(0, 100);
    auto few = FixedBuffer<std::int32_t>::Owning(100);
    const Status sa = PruneCoords(in, keep.data(), &small, &few);
    const Status sb = PruneCoords(in, keep.data(), &small, &few, &pool);
    EXPECT_EQ(sb.code(), StatusCode::kBudgetExceeded);
    EXPECT_EQ(std::string(sa.message()), std::string(sb.message()));
    EXPECT_EQ(small.size(), 0);
  }
}

}  // namespace
}  // namespace voxtrav::kernels
