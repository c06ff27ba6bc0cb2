#include "voxtrav/dds/slot_ring.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <set>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"

namespace voxtrav::dds {
namespace {

struct Item {
  std::uint64_t seq = 0;
  std::vector<std::uint64_t> payload;  // every element == seq when published
};

TEST(SlotRing, DeliversInOrderWhenConsumerKeepsUp) {
  SlotRing<Item> ring(3);
  for (std::uint64_t i = 1; i <= 10; ++i) {
    ring.write_slot().seq = i;
    EXPECT_TRUE(ring.Publish());
    Item* got = ring.Acquire();
    ASSERT_NE(got, nullptr);
    EXPECT_EQ(got->seq, i);
  }
  EXPECT_EQ(ring.Acquire(), nullptr);
  EXPECT_EQ(ring.published(), 10u);
  EXPECT_EQ(ring.dropped(), 0u);
}

TEST(SlotRing, DropsOldestWhenFullAndCounts) {
  SlotRing<Item> ring(3);
  for (std::uint64_t i = 1; i <= 5; ++i) {
    ring.write_slot().seq = i;
    EXPECT_EQ(ring.Publish(), i <= 3) << "publish " << i;
  }
  EXPECT_EQ(ring.dropped(), 2u);
  EXPECT_EQ(ring.pending(), 3u);
  std::vector<std::uint64_t> seen;
  while (Item* it = ring.Acquire()) seen.push_back(it->seq);
  EXPECT_EQ(seen, (std::vector<std::uint64_t>{3, 4, 5}));
}

TEST(SlotRing, AcquiredSlotIsNotOverwrittenWhileHeld) {
  SlotRing<Item> ring(2);
  ring.write_slot().seq = 1;
  ASSERT_TRUE(ring.Publish());
  Item* held = ring.Acquire();
  ASSERT_NE(held, nullptr);
  for (std::uint64_t i = 2; i <= 20; ++i) {
    ring.write_slot().seq = i;
    ring.Publish();
    EXPECT_NE(&ring.write_slot(), held);
  }
  EXPECT_EQ(held->seq, 1u);
}

TEST(SlotRing, AcquireNewestSkipsOlderAndCountsThem) {
  SlotRing<Item> ring(4);
  for (std::uint64_t i = 1; i <= 3; ++i) {
    ring.write_slot().seq = i;
    ring.Publish();
  }
  Item* newest = ring.AcquireNewest();
  ASSERT_NE(newest, nullptr);
  EXPECT_EQ(newest->seq, 3u);
  EXPECT_EQ(ring.skipped(), 2u);
  EXPECT_EQ(ring.AcquireNewest(), nullptr);
}

TEST(SlotRing, InitReservesEverySlotOnceAndRunPathDoesNotAllocate) {
  int inits = 0;
  SlotRing<Item> ring(3, [&inits](Item& it) {
    it.payload.reserve(64);
    ++inits;
  });
  EXPECT_EQ(inits, 6);  // capacity + 3
  test::AllocScope scope;
  for (std::uint64_t i = 1; i <= 100; ++i) {
    Item& w = ring.write_slot();
    w.payload.assign(64, i);
    ring.Publish();
    if (i % 3 == 0) {
      ASSERT_NE(ring.Acquire(), nullptr);
    }
  }
  ring.Release();
  EXPECT_EQ(scope.allocations(), 0u);
}

// Two threads at full speed: every slot the consumer sees is complete (no torn payload), sequence
// numbers strictly increase, and published == consumed + dropped + skipped + still pending.
TEST(SlotRing, ConcurrentProducerConsumerNeverTearsOrDuplicates) {
  constexpr std::uint64_t kItems = 200000;
  constexpr std::size_t kPayload = 16;
  SlotRing<Item> ring(4, [](Item& it) { it.payload.resize(kPayload); });
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (std::uint64_t i = 1; i <= kItems; ++i) {
      Item& w = ring.write_slot();
      w.seq = i;
      for (auto& v : w.payload) v = i;
      ring.Publish();
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t consumed = 0;
  std::uint64_t last = 0;
  std::uint64_t torn = 0;
  std::uint64_t out_of_order = 0;
  auto consume = [&](Item* it) {
    ++consumed;
    for (auto v : it->payload) torn += (v != it->seq);
    out_of_order += (it->seq <= last);
    last = it->seq;
  };
  for (std::uint64_t n = 0;; ++n) {
    Item* it = (n % 7 == 0) ? ring.AcquireNewest() : ring.Acquire();
    if (it != nullptr) {
      consume(it);
    } else if (done.load(std::memory_order_acquire)) {
      while (Item* rest = ring.Acquire()) consume(rest);
      break;
    }
  }
  producer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_EQ(last, kItems);
  EXPECT_EQ(ring.published(), kItems);
  EXPECT_EQ(consumed + ring.dropped() + ring.skipped(), kItems);
}

}  // namespace
}  // namespace voxtrav::dds
