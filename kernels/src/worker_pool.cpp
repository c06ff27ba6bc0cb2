#include "voxtrav/kernels/worker_pool.hpp"

#include <linux/futex.h>
#include <pthread.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <chrono>
#include <climits>
#include <cstdio>
#include <cstring>
#include <exception>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace voxtrav::kernels {

namespace {

static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t),
              "futex needs a plain 32-bit atomic");

inline void CpuRelax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#elif defined(__aarch64__)
  asm volatile("yield" ::: "memory");
#endif
}

void FutexWait(std::atomic<std::uint32_t>* word, std::uint32_t expected) noexcept {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(word), FUTEX_WAIT_PRIVATE, expected, nullptr,
          nullptr, 0);
}

void FutexWakeAll(std::atomic<std::uint32_t>* word) noexcept {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(word), FUTEX_WAKE_PRIVATE, INT_MAX, nullptr,
          nullptr, 0);
}

// How long an idle worker spins before parking. Measured in time, not iterations: one PAUSE is
// ~65 cycles on Zen, one YIELD a cycle or two on Arm cores. The clock (vDSO, no syscall) is read
// every kSpinCheck iterations.
constexpr std::chrono::microseconds kSpinTime{300};
constexpr unsigned kSpinCheck = 64;

}  // namespace

Status WorkerPool::Start(int threads, const char* name) {
  Stop();
  if (threads < 1 || threads > kMaxThreads) {
    return Status::Error(StatusCode::kInvalidArgument, "worker pool: {} threads (1..{})", threads,
                         kMaxThreads);
  }
  if (std::strlen(name) >= sizeof(name_)) {
    return Status::Error(StatusCode::kInvalidArgument, "worker pool: thread name '{}' is longer than {}", name,
                         sizeof(name_) - 1);
  }
  std::memcpy(name_, name, std::strlen(name) + 1);
  stop_.store(false);
  threads_ = threads;
  workers_.reserve(static_cast<std::size_t>(threads - 1));
  // Each worker starts from the generation current now, so a Run issued before the thread gets
  // scheduled is not missed.
  const std::uint32_t start_generation = last_generation_;
  for (int i = 1; i < threads; ++i) {
    try {
      workers_.emplace_back([this, i, start_generation] { WorkerLoop(i, start_generation); });
    } catch (const std::exception& e) {
      Stop();
      return Status::Error(StatusCode::kUnavailable, "worker pool: cannot start thread {}: {}", i,
                           e.what());
    }
  }
  return Status::Ok();
}

void WorkerPool::Stop() noexcept {
  if (workers_.empty()) {
    threads_ = 1;
    return;
  }
  stop_.store(true);
  generation_.store(++last_generation_);
  FutexWakeAll(&generation_);
  for (std::thread& t : workers_) {
    if (t.joinable()) t.join();
  }
  workers_.clear();
  threads_ = 1;
}

void WorkerPool::Wake() noexcept {
  if (threads_ > 1 && parked_.load(std::memory_order_seq_cst) > 0) FutexWakeAll(&generation_);
}

void WorkerPool::Run(Job job, void* ctx) noexcept {
  if (threads_ == 1) {
    job(ctx, 0);
    return;
  }
  job_ = job;
  ctx_ = ctx;
  finished_.store(0, std::memory_order_relaxed);
  const std::uint32_t g = ++last_generation_;
  state_.store(g, std::memory_order_release);  // open, nobody joined
  generation_.store(g, std::memory_order_seq_cst);
  if (parked_.load(std::memory_order_seq_cst) > 0) FutexWakeAll(&generation_);
  job(ctx, 0);
  // Close the job: workers that have not joined yet will not; wait for those that did.
  const std::uint64_t s = state_.fetch_or(kClosed, std::memory_order_acq_rel);
  const std::int32_t joined = static_cast<std::int32_t>((s >> kJoinedShift) & 0x7FFF);
  while (finished_.load(std::memory_order_acquire) != joined) CpuRelax();
}

void WorkerPool::WorkerLoop(int index, std::uint32_t seen) noexcept {
  // Named like the pipeline's threads (vt-*), so tools and the whole-process allocation test
  // (tests/runtime/pipeline/daemon_no_alloc_test.sh) tell it from Fast DDS's threads.
  char name[16];
  std::snprintf(name, sizeof(name), "%s%d", name_, index);
  pthread_setname_np(pthread_self(), name);
  std::uint32_t last_joined = seen;
  for (;;) {
    std::uint32_t now = generation_.load(std::memory_order_acquire);
    while (now == seen) {
      const auto spin_end = std::chrono::steady_clock::now() + kSpinTime;
      for (unsigned spin = 1; now == seen; ++spin) {
        CpuRelax();
        now = generation_.load(std::memory_order_acquire);
        if (spin % kSpinCheck == 0 && std::chrono::steady_clock::now() >= spin_end) break;
      }
      if (now != seen) break;
      parked_.fetch_add(1, std::memory_order_seq_cst);
      if (generation_.load(std::memory_order_seq_cst) == seen) FutexWait(&generation_, seen);
      parked_.fetch_sub(1, std::memory_order_seq_cst);
      now = generation_.load(std::memory_order_acquire);
    }
    seen = now;
    if (stop_.load(std::memory_order_acquire)) return;
    std::uint64_t s = state_.load(std::memory_order_acquire);
    while ((s & kClosed) == 0 && static_cast<std::uint32_t>(s) != last_joined) {
      if (state_.compare_exchange_weak(s, s + kJoinOne, std::memory_order_acq_rel,
                                       std::memory_order_acquire)) {
        last_joined = static_cast<std::uint32_t>(s);
        job_(ctx_, index);
        finished_.fetch_add(1, std::memory_order_release);
        break;
      }
    }
  }
}

}  // namespace voxtrav::kernels
