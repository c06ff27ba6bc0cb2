// WorkParts: hands out the items [0, n) of one parallel phase to T threads, each thread working
// through its own contiguous part first and then taking what is left of the others.
//
// Theory of operation. The items are split into T parts (part t is thread t's). Each part is one
// 64-bit atomic holding its remaining range [lo, hi) (32 bits each), on its own cache line. Thread
// t claims from the front of part t (CAS lo += k); once part t is empty it claims from the back of
// parts t+1, t+2, ... (CAS hi -= k), so an owner and a thief of the same part work towards each
// other. Both ends of a part move only by CAS on the same word, and a claim succeeds only while lo
// < hi, so every item is claimed exactly once. Why parts rather than one shared counter: an owner's
// claims touch only its own line, and a thread's items are contiguous, so what it writes (the map's
// ray walk: its own scratch bitmap; the network's layers: the rows of its share) stays in its own
// cache and the next phase can give it back the same data; a thread the OS has not scheduled yet
// costs nothing, because the others take its part from the back. Claim sizes halve as a part
// empties (down to min_grain), so the phase ends with small claims and threads finish close
// together.
//
// Thread-safety: Reset by the owner thread while no job runs (the worker pool's release/acquire
// publishes it); Claim from any job thread concurrently. Never allocates, locks or throws. Claim is
// lock-free: a failed (strong) CAS means another claim succeeded, so the retries of one phase are
// bounded by its number of claims.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>

namespace voxtrav::kernels {

class WorkParts {
 public:
  static constexpr int kMaxParts = 16;

  // Part p is [bounds[p], bounds[p + 1]) for p < parts; bounds ascending, parts in 1..kMaxParts.
  void Reset(const std::uint32_t* bounds, int parts) noexcept {
    count_ = parts;
    for (int p = 0; p < parts; ++p) {
      parts_[p].range.store(Pack(bounds[p], bounds[p + 1]), std::memory_order_relaxed);
    }
  }

  // n items in `parts` parts whose sizes differ by at most one.
  void ResetEven(std::uint32_t n, int parts) noexcept {
    std::uint32_t bounds[kMaxParts + 1];
    for (int p = 0; p <= parts; ++p) {
      bounds[p] = static_cast<std::uint32_t>(std::uint64_t{n} * static_cast<std::uint32_t>(p) /
                                             static_cast<std::uint32_t>(parts));
    }
    Reset(bounds, parts);
  }

  // Claims items [*begin, *end) for thread t (0 <= t < parts): half of what is left of the part,
  // clamped to [min_grain, grain] (and to what is left). False once every part is empty.
  bool Claim(int t, std::uint32_t grain, std::uint32_t min_grain, std::uint32_t* begin,
             std::uint32_t* end) noexcept {
    for (int i = 0; i < count_; ++i) {
      const int p = (t + i) % count_;
      const bool front = i == 0;
      std::atomic<std::uint64_t>& range = parts_[p].range;
      std::uint64_t v = range.load(std::memory_order_relaxed);
      for (;;) {
        const std::uint32_t lo = Lo(v), hi = Hi(v);
        if (lo >= hi) break;
        const std::uint32_t left = hi - lo;
        const std::uint32_t k = std::min(left, std::clamp(left / 2, min_grain, grain));
        const std::uint64_t next = front ? Pack(lo + k, hi) : Pack(lo, hi - k);
        if (range.compare_exchange_strong(v, next, std::memory_order_relaxed)) {
          *begin = front ? lo : hi - k;
          *end = front ? lo + k : hi;
          return true;
        }
      }
    }
    return false;
  }

 private:
  static std::uint64_t Pack(std::uint32_t lo, std::uint32_t hi) noexcept {
    return std::uint64_t{lo} | (std::uint64_t{hi} << 32);
  }
  static std::uint32_t Lo(std::uint64_t v) noexcept { return static_cast<std::uint32_t>(v); }
  static std::uint32_t Hi(std::uint64_t v) noexcept { return static_cast<std::uint32_t>(v >> 32); }

  struct alignas(64) Part {
    std::atomic<std::uint64_t> range{0};
  };
  Part parts_[kMaxParts];
  int count_ = 1;
};

}  // namespace voxtrav::kernels
