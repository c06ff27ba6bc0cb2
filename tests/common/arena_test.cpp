// FixedBuffer and the arena carver (common/arena.hpp): capacities are hard limits, the measuring
// and carving passes agree, spans are aligned, disjoint and initialised.
#include "voxtrav/common/arena.hpp"

#include <gtest/gtest.h>

#include <cstdint>

namespace voxtrav {
namespace {

struct Triple {
  std::int32_t x = 7, y = 8, z = 9;
};

TEST(FixedBufferTest, CapacityIsAHardLimit) {
  FixedBuffer<int> b = FixedBuffer<int>::Owning(3);
  EXPECT_EQ(b.capacity(), 3u);
  EXPECT_TRUE(b.empty());
  EXPECT_TRUE(b.PushBack(1));
  EXPECT_TRUE(b.PushBack(2));
  EXPECT_TRUE(b.PushBack(3));
  EXPECT_FALSE(b.PushBack(4));
  EXPECT_EQ(b.size(), 3u);
  EXPECT_EQ(b[2], 3);
  EXPECT_FALSE(b.Resize(4));
  EXPECT_EQ(b.size(), 3u);
  const int five[] = {5, 5, 5, 5, 5};
  EXPECT_FALSE(b.Assign(five, 5));
  EXPECT_EQ(b[0], 1);  // unchanged by the failed Assign
  EXPECT_TRUE(b.Assign(five, 2));
  EXPECT_EQ(b.size(), 2u);
  EXPECT_EQ(b[1], 5);
  b.Clear();
  EXPECT_EQ(b.size(), 0u);
  EXPECT_EQ(b.capacity(), 3u);
}

TEST(FixedBufferTest, MoveTransfersTheMemory) {
  FixedBuffer<int> a = FixedBuffer<int>::Owning(4);
  ASSERT_TRUE(a.PushBack(42));
  const int* data = a.data();
  FixedBuffer<int> b = std::move(a);
  EXPECT_EQ(b.data(), data);
  EXPECT_EQ(b.size(), 1u);
  EXPECT_EQ(a.capacity(), 0u);  // NOLINT(bugprone-use-after-move): the moved-from state is the contract
  EXPECT_FALSE(a.PushBack(1));
  FixedBuffer<int> c = FixedBuffer<int>::Owning(1);
  ASSERT_TRUE(c.PushBack(1));
  EXPECT_FALSE(b == c);
  ASSERT_TRUE(b.Assign(c.data(), 1));
  EXPECT_TRUE(b == c);
}

TEST(ArenaTest, MeasureThenCarveGivesAlignedDisjointInitialisedSpans) {
  auto plan = [](ArenaCarver* a, FixedBuffer<std::uint8_t>* b1, FixedBuffer<Triple>* b2, FixedBuffer<double>* b3) {
    *b1 = a->Take<std::uint8_t>(5);
    *b2 = a->Take<Triple>(10);
    *b3 = a->Take<double>(3);
  };
  FixedBuffer<std::uint8_t> b1;
  FixedBuffer<Triple> b2;
  FixedBuffer<double> b3;
  ArenaCarver measure;
  plan(&measure, &b1, &b2, &b3);
  EXPECT_EQ(b2.capacity(), 0u);  // measuring hands out nothing
  EXPECT_EQ(measure.bytes(), 3 * kArenaAlign + 3 * sizeof(double));  // 5 B | 120 B | 24 B, each at 64
  Arena arena;
  arena.Allocate(measure.bytes());
  ArenaCarver carve(&arena);
  plan(&carve, &b1, &b2, &b3);
  EXPECT_FALSE(carve.overflowed());
  EXPECT_EQ(carve.bytes(), measure.bytes());
  EXPECT_EQ(b1.capacity(), 5u);
  EXPECT_EQ(b2.capacity(), 10u);
  EXPECT_EQ(b3.capacity(), 3u);
  for (const void* p : {static_cast<const void*>(b1.data()), static_cast<const void*>(b2.data()),
                        static_cast<const void*>(b3.data())}) {
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % kArenaAlign, 0u);
  }
  EXPECT_GE(reinterpret_cast<const unsigned char*>(b2.data()), reinterpret_cast<const unsigned char*>(b1.data() + 5));
  EXPECT_GE(reinterpret_cast<const unsigned char*>(b3.data()), reinterpret_cast<const unsigned char*>(b2.data() + 10));
  ASSERT_TRUE(b2.Resize(10));
  EXPECT_EQ(b2[9].z, 9);  // elements are constructed (default member initialisers ran)
}

TEST(ArenaTest, CarvingPastTheArenaHandsOutNothingAndSaysSo) {
  Arena arena;
  arena.Allocate(100);
  ArenaCarver carve(&arena);
  const FixedBuffer<std::int32_t> fits = carve.Take<std::int32_t>(25);
  EXPECT_EQ(fits.capacity(), 25u);
  EXPECT_FALSE(carve.overflowed());
  const FixedBuffer<std::int32_t> past = carve.Take<std::int32_t>(1);
  EXPECT_EQ(past.capacity(), 0u);
  EXPECT_TRUE(carve.overflowed());
}

}  // namespace
}  // namespace voxtrav
