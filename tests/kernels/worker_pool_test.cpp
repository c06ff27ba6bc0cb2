// WorkerPool (kernels/worker_pool.hpp): ForEachChunk runs every chunk exactly once on a valid
// participant, for pool sizes above and below this machine's cores and chunk counts around the
// pool size; the work a job wrote is visible after it; Run and ForEachChunk never allocate;
// Start refuses bad arguments.
#include "voxtrav/kernels/worker_pool.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <vector>

#include "alloc_counter.hpp"

namespace voxtrav::kernels {
namespace {

TEST(WorkerPoolTest, ForEachChunkRunsEveryChunkOnceOnAValidParticipant) {
  for (int threads : {1, 2, 3, 5, WorkerPool::kMaxThreads}) {
    WorkerPool pool;
    ASSERT_TRUE(pool.Start(threads, "vt-test-w").ok());
    ASSERT_EQ(pool.size(), threads);
    for (std::int32_t chunks : {0, 1, 2, 3, 7, 64, 1000}) {
      std::vector<std::atomic<int>> calls(static_cast<std::size_t>(chunks) + 1);
      std::vector<int> owner(static_cast<std::size_t>(chunks), -1);  // plain writes, read after the job
      std::atomic<int> bad_thread{0};
      auto fn = [&](std::int32_t c, int t) noexcept {
        calls[static_cast<std::size_t>(c)].fetch_add(1);
        owner[static_cast<std::size_t>(c)] = t;
        if (t < 0 || t >= threads) bad_thread.fetch_add(1);
      };
      {
        test::AllocScope scope;
        for (int rep = 0; rep < 50; ++rep) pool.ForEachChunk(chunks, fn);
        EXPECT_EQ(scope.allocations(), 0u);
      }
      for (std::int32_t c = 0; c < chunks; ++c) {
        ASSERT_EQ(calls[static_cast<std::size_t>(c)].load(), 50) << threads << " threads, chunk " << c << " of " << chunks;
        ASSERT_GE(owner[static_cast<std::size_t>(c)], 0);
      }
      EXPECT_EQ(calls[static_cast<std::size_t>(chunks)].load(), 0) << "ran a chunk past the count";
      EXPECT_EQ(bad_thread.load(), 0);
    }
  }
}

TEST(WorkerPoolTest, StartRefusesBadArguments) {
  WorkerPool pool;
  EXPECT_EQ(pool.Start(0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(pool.Start(WorkerPool::kMaxThreads + 1).code(), StatusCode::kInvalidArgument);  // WorkParts' parts
  EXPECT_EQ(pool.Start(2, "vt-name-too-long").code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(pool.size(), 1);
  // A refused Start leaves a working one-thread pool.
  int ran = 0;
  auto fn = [&](std::int32_t, int) noexcept { ++ran; };
  pool.ForEachChunk(4, fn);
  EXPECT_EQ(ran, 4);
}

}  // namespace
}  // namespace voxtrav::kernels
