// Soak (ctest label "soak"): 1,000 scans of both full-resolution domes along a 100 m path with
// the default memory budget; memory must stay fixed.
#include <gtest/gtest.h>

#include "walk_util.hpp"

namespace voxtrav::map {
namespace {

TEST(MapSoak, MemoryFlatOver1000ScansAlong100m) {
  // 1 m/s, 0.1 s per scan: 1,000 scans = 100 m.
  test::WalkAndCheckMemory(1000, 1.0, 900, MapConfig{}.memory_budget_bytes);
}

TEST(MapSoak, MemoryFlatOver1000ScansWithEviction) {
  // The same walk with a 16 MiB budget, so the pool fills and the far bricks are evicted.
  EXPECT_GT(test::WalkAndCheckMemory(1000, 1.0, 900, std::size_t{16} << 20), 0u);
}

}  // namespace
}  // namespace voxtrav::map
