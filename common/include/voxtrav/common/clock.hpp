// The runtime's two clocks, and its one way of waiting.
//
//   MonotonicNs()    CLOCK_MONOTONIC, ns since an arbitrary start. Every wait, timeout, stage
//                    latency, rate and "silent for" is measured on it, so a step of the wall clock
//                    (NTP, chrony, a user's `date -s`) cannot stall or rush any stage.
//   WallClockNs()    CLOCK_REALTIME, ns since the Unix epoch (the clock ROS 2 stamps use), plus the
//                    test seam offset below. Used only where a time is compared with message stamps
//                    (a sample's receive stamp, end-to-end latency from the pose stamp).
//   WaitNs(sem, ns)  sem_clockwait on CLOCK_MONOTONIC (glibc >= 2.30): a relative wait of `ns`.
//
// Test seam: SetWallClockOffsetNs() shifts what WallClockNs() returns for the whole process, so a
// test can step the wall clock the daemon sees without root or a real clock change.
// Thread-safety: every function may be called from any thread; none allocates, locks or throws.
#pragma once

#include <semaphore.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <ctime>

namespace voxtrav {

namespace clock_detail {
inline std::atomic<std::int64_t> wall_offset_ns{0};

inline std::int64_t Read(clockid_t id) noexcept {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
}  // namespace clock_detail

inline std::int64_t MonotonicNs() noexcept { return clock_detail::Read(CLOCK_MONOTONIC); }

inline std::int64_t WallClockNs() noexcept {
  return clock_detail::Read(CLOCK_REALTIME) +
         clock_detail::wall_offset_ns.load(std::memory_order_relaxed);
}

// The seam: WallClockNs() returns CLOCK_REALTIME + offset_ns from now on (tests only).
inline void SetWallClockOffsetNs(std::int64_t offset_ns) noexcept {
  clock_detail::wall_offset_ns.store(offset_ns, std::memory_order_relaxed);
}

// Blocks up to `timeout_ns` (monotonic) for a post on `sem`; false on timeout. Retries EINTR.
inline bool WaitNs(sem_t* sem, std::int64_t timeout_ns) noexcept {
  const std::int64_t t = MonotonicNs() + timeout_ns;
  timespec deadline{};
  deadline.tv_sec = static_cast<time_t>(t / 1000000000LL);
  deadline.tv_nsec = static_cast<long>(t % 1000000000LL);
  while (sem_clockwait(sem, CLOCK_MONOTONIC, &deadline) != 0) {
    if (errno != EINTR) return false;
  }
  return true;
}

}  // namespace voxtrav
