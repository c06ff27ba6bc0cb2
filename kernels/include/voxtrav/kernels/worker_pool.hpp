// WorkerPool: a fixed set of threads that run one job at a time, fork-join, without mutexes. The
// map's scan integration (runtime/src/map) and the network's layers (SparseConv*::Run with a pool,
// runtime/src/network) each own one.
//
// Contract:
//  - Start(n, name) (n in 1..kMaxThreads) creates n - 1 worker threads named "<name><t>" (at
//    most 15 characters; "vt-map-w1", "vt-inf-w1"; allocates; kUnavailable if the OS refuses).
//    The calling thread is participant 0 of every job.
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
//  - ForEachChunk(chunks, fn) is Run over `chunks` independent pieces of work: fn(c, t) is called
//    once for every c in [0, chunks), on participant t, in no fixed order. The chunks are claimed
//    through WorkParts (work_parts.hpp): participant t works through the t-th contiguous share
//    first and then takes what is left of the others' from their back. So, in consecutive calls
//    over row ranges of similar sets (one layer after another), each thread mostly reads the rows
//    it wrote itself and keeps them in its own cache; with one shared counter, the two threads of
//    the 2-vCPU guest got alternate chunks and each layer read half its input from the other
//    core's cache (2 threads were slower than 1). Same guarantees as Run.
//  - Only the owner thread calls Start, Run, ForEachChunk and Stop. Stop (and the destructor)
//    joins the workers.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/work_parts.hpp"

namespace voxtrav::kernels {

class WorkerPool {
 public:
  using Job = void (*)(void* ctx, int thread_index) noexcept;

  WorkerPool() = default;
  ~WorkerPool() { Stop(); }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  Status Start(int threads, const char* name = "vt-map-w");
  void Stop() noexcept;
  int size() const noexcept { return threads_; }
  void Run(Job job, void* ctx) noexcept;
  void Wake() noexcept;  // owner thread only

  // fn: callable as fn(std::int32_t chunk, int thread_index) noexcept. Never allocates.
  template <typename Fn>
  void ForEachChunk(std::int32_t chunks, Fn& fn) noexcept {
    if (chunks <= 0) return;
    if (threads_ == 1 || chunks == 1) {
      for (std::int32_t c = 0; c < chunks; ++c) fn(c, 0);
      return;
    }
    struct Ctx {
      Fn* fn;
      WorkParts parts;
    } ctx{&fn, {}};
    ctx.parts.ResetEven(static_cast<std::uint32_t>(chunks), threads_);
    Run(
        [](void* p, int t) noexcept {
          auto* c = static_cast<Ctx*>(p);
          std::uint32_t begin = 0, end = 0;
          while (c->parts.Claim(t, kChunkClaimMax, 1, &begin, &end)) {
            for (std::uint32_t i = begin; i < end; ++i) (*c->fn)(static_cast<std::int32_t>(i), t);
          }
        },
        &ctx);
  }

  static constexpr int kMaxThreads = WorkParts::kMaxParts;

 private:
  // ForEachChunk's largest claim: claims halve from here as a part empties (WorkParts).
  static constexpr std::uint32_t kChunkClaimMax = 4;

  void WorkerLoop(int index, std::uint32_t seen) noexcept;

  char name_[12] = "vt-map-w";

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

}  // namespace voxtrav::kernels
