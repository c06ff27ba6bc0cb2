// WorkerPool: a fixed set of threads that run one job at a time, fork-join, without mutexes.
//
// Contract:
//  - Start(n) creates n - 1 worker threads (allocates; kUnavailable if the OS refuses). The
//    calling thread is participant 0 of every job.
//  - Run(fn, ctx) calls fn(ctx, 0) on the calling thread and fn(ctx, t) on every worker t that
//    wakes up while the job is still open; the job closes when the calling thread's fn returns,
//    and Run returns when every worker that joined has returned. So fn must split its work into
//    chunks claimed through atomics (a counter, or WorkParts): whoever is running takes the next
//    chunk, and a worker the OS has not scheduled yet costs nothing (no waiting for descheduled
//    threads on a loaded machine). t identifies per-thread scratch. Everything written before Run is visible to
//    the job and everything the job wrote is visible after Run (release/acquire on the job state
//    and the completion counter). Run never allocates, locks or throws. fn must not throw.
//  - Idle workers spin for 300 us (so back-to-back phases cost no syscall) and then park on a
//    futex on the generation counter; Run wakes them only if one is parked.
//  - Wake() wakes parked workers without giving them a job: they spin again (300 us) and then
//    park again. Call it just before a job comes, so that the workers' wake-up latency (50-200 us
//    on a cloud guest) overlaps the caller's own work instead of delaying the job. One syscall if
//    a worker is parked, else nothing; never allocates, locks or throws.
//  - Only the owner thread calls Start, Run and Stop. Stop (and the destructor) joins the workers.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "voxtrav/common/status.hpp"

namespace voxtrav::map::detail {

class WorkerPool {
 public:
  using Job = void (*)(void* ctx, int thread_index) noexcept;

  WorkerPool() = default;
  ~WorkerPool() { Stop(); }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  Status Start(int threads);
  void Stop() noexcept;
  int size() const noexcept { return threads_; }
  void Run(Job job, void* ctx) noexcept;
  void Wake() noexcept;  // owner thread only

 private:
  void WorkerLoop(int index, std::uint32_t seen) noexcept;

  int threads_ = 1;
  std::vector<std::thread> workers_;
  Job job_ = nullptr;
  void* ctx_ = nullptr;
  alignas(64) std::atomic<std::uint32_t> generation_{0};  // futex word
  // Job state: generation (low 32 bits), closed flag, number of workers that joined.
  static constexpr std::uint64_t kClosed = std::uint64_t{1} << 32;
  static constexpr int kJoinedShift = 33;
  static constexpr std::uint64_t kJoinOne = std::uint64_t{1} << kJoinedShift;
  alignas(64) std::atomic<std::uint64_t> state_{0};
  alignas(64) std::atomic<std::int32_t> finished_{0};
  std::uint32_t last_generation_ = 0;
  alignas(64) std::atomic<std::int32_t> parked_{0};
  std::atomic<bool> stop_{false};
};

}  // namespace voxtrav::map::detail
