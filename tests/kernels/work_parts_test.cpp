// WorkParts (kernels/include/voxtrav/kernels/work_parts.hpp): owners start at the front of their
// own part, thieves take from the back of the others, claim sizes halve within [min_grain, grain],
// and under concurrency (including a thread that never runs) every item is claimed exactly once.
#include "voxtrav/kernels/work_parts.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>
#include <utility>
#include <vector>

namespace voxtrav::kernels {
namespace {

using Range = std::pair<std::uint32_t, std::uint32_t>;

std::vector<Range> Drain(WorkParts& w, int t, std::uint32_t grain, std::uint32_t min_grain) {
  std::vector<Range> out;
  std::uint32_t b = 0, e = 0;
  while (w.Claim(t, grain, min_grain, &b, &e)) out.emplace_back(b, e);
  return out;
}

TEST(KernelsWorkParts, OwnerTakesHalvingClaimsFromTheFront) {
  WorkParts w;
  w.ResetEven(200, 2);  // parts [0, 100) and [100, 200)
  // Left 100: half is 50, clamped to 32; left 68: 34 -> 32; left 36: 18; left 18: 9; left 9:
  // 4 -> 8 (min 8); left 1: 0 -> 8, but only 1 left.
  const std::vector<Range> own = {{0, 32}, {32, 64}, {64, 82}, {82, 91}, {91, 99}, {99, 100}};
  std::vector<Range> got;
  std::uint32_t b = 0, e = 0;
  for (std::size_t i = 0; i < own.size(); ++i) {
    ASSERT_TRUE(w.Claim(0, 32, 8, &b, &e));
    got.emplace_back(b, e);
  }
  EXPECT_EQ(got, own);
  // Part 0 is empty: thread 0 now steals from the back of part 1, with halving claims too.
  ASSERT_TRUE(w.Claim(0, 32, 8, &b, &e));
  EXPECT_EQ(Range(b, e), Range(168, 200));
  // Thread 1 still starts at the front of its own part.
  ASSERT_TRUE(w.Claim(1, 32, 8, &b, &e));
  EXPECT_EQ(Range(b, e), Range(100, 132));
}

TEST(KernelsWorkParts, ThievesVisitTheOtherPartsInTurn) {
  WorkParts w;
  const std::uint32_t bounds[] = {0, 3, 3, 7, 9};  // part 1 is empty
  w.Reset(bounds, 4);
  // Thread 2 (part [3, 7)) with unit claims: its own part front to back, then part 3 from the
  // back, then part 0 from the back (part 1 has nothing).
  const std::vector<Range> expected = {{3, 4}, {4, 5}, {5, 6}, {6, 7}, {8, 9},
                                       {7, 8}, {2, 3}, {1, 2}, {0, 1}};
  EXPECT_EQ(Drain(w, 2, 1, 1), expected);
  EXPECT_TRUE(Drain(w, 0, 1, 1).empty());
}

TEST(KernelsWorkParts, EmptyAndUneven) {
  WorkParts w;
  w.ResetEven(0, 3);
  EXPECT_TRUE(Drain(w, 1, 64, 8).empty());
  w.ResetEven(5, 3);  // parts of 1, 2, 2 items
  std::vector<Range> got = Drain(w, 0, 64, 1);
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got.front(), Range(0, 1));
  std::uint32_t total = 0;
  for (const Range& r : got) total += r.second - r.first;
  EXPECT_EQ(total, 5u);
}

// kThreads threads claim concurrently from kThreads + 1 parts: the last part has no thread, so the
// others must take all of it. Every item exactly once, in every round.
TEST(KernelsWorkParts, EveryItemExactlyOnceUnderConcurrency) {
  constexpr int kThreads = 4;
  constexpr int kParts = kThreads + 1;
  constexpr std::uint32_t kItems = 200003;
  std::vector<std::atomic<std::uint8_t>> seen(kItems);
  WorkParts w;
  for (int round = 0; round < 20; ++round) {
    for (auto& s : seen) s.store(0, std::memory_order_relaxed);
    w.ResetEven(kItems, kParts);
    std::atomic<int> ready{0};
    std::vector<std::uint64_t> claimed(kThreads, 0);
    std::vector<std::thread> threads;
    for (int t = 0; t < kThreads; ++t) {
      threads.emplace_back([&, t] {
        ready.fetch_add(1);
        while (ready.load() < kThreads) {
        }
        std::uint32_t b = 0, e = 0;
        while (w.Claim(t, 512, 4, &b, &e)) {
          for (std::uint32_t i = b; i < e; ++i) seen[i].fetch_add(1, std::memory_order_relaxed);
          claimed[static_cast<std::size_t>(t)] += e - b;
        }
      });
    }
    for (std::thread& th : threads) th.join();
    std::uint64_t total = 0;
    for (std::uint64_t c : claimed) total += c;
    ASSERT_EQ(total, kItems) << "round " << round;
    std::uint32_t wrong = 0;
    for (auto& s : seen) wrong += s.load() != 1 ? 1u : 0u;
    ASSERT_EQ(wrong, 0u) << "round " << round;
  }
}

}  // namespace
}  // namespace voxtrav::kernels
