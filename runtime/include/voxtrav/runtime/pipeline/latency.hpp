// LatencyHistogram: wait-free recording of durations into fixed log-spaced buckets, read as
// percentiles by another thread.
//
// Buckets: 8 per octave from 1 us to about 17 s (bucket b covers [2^(b/8), 2^((b+1)/8)) us), so a
// reported percentile is the bucket's upper edge, at most 9 % above the true value. Durations
// below 1 us fall into bucket 0, above the top into the last bucket.
//
// Thread-safety: Record() from one thread at a time (the stage that owns the histogram; counts are
// relaxed atomic increments, the maximum a relaxed store); Take() from any thread. A snapshot taken while records land is not atomic across buckets (each count is
// exact). Never allocates, never locks.
#pragma once

#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace voxtrav::pipeline {

class LatencyHistogram {
 public:
  static constexpr int kPerOctave = 8;
  static constexpr int kBuckets = 24 * kPerOctave;

  void Record(std::int64_t ns) noexcept {
    const double us = static_cast<double>(ns) * 1e-3;
    int b = us <= 1.0 ? 0 : static_cast<int>(std::log2(us) * kPerOctave);
    if (b >= kBuckets) b = kBuckets - 1;
    counts_[static_cast<std::size_t>(b)].fetch_add(1, std::memory_order_relaxed);
    if (ns > max_ns_.load(std::memory_order_relaxed)) max_ns_.store(ns, std::memory_order_relaxed);
  }

  struct Summary {
    std::uint64_t count = 0;
    double p50_ms = 0.0;
    double p99_ms = 0.0;
    double max_ms = 0.0;
  };

  // Percentiles over everything recorded since the last call with reset = true.
  Summary Take(bool reset) noexcept {
    std::array<std::uint64_t, kBuckets> c{};
    Summary s;
    for (int b = 0; b < kBuckets; ++b) {
      auto& a = counts_[static_cast<std::size_t>(b)];
      c[static_cast<std::size_t>(b)] = reset ? a.exchange(0, std::memory_order_relaxed)
                                             : a.load(std::memory_order_relaxed);
      s.count += c[static_cast<std::size_t>(b)];
    }
    s.max_ms = static_cast<double>(reset ? max_ns_.exchange(0, std::memory_order_relaxed)
                                         : max_ns_.load(std::memory_order_relaxed)) * 1e-6;
    if (s.count == 0) return s;
    s.p50_ms = Quantile(c, s.count, 0.50);
    s.p99_ms = Quantile(c, s.count, 0.99);
    if (s.p50_ms > s.max_ms) s.p50_ms = s.max_ms;
    if (s.p99_ms > s.max_ms) s.p99_ms = s.max_ms;
    return s;
  }

 private:
  static double Quantile(const std::array<std::uint64_t, kBuckets>& c, std::uint64_t total,
                         double q) noexcept {
    const double want = q * static_cast<double>(total);
    std::uint64_t seen = 0;
    for (int b = 0; b < kBuckets; ++b) {
      seen += c[static_cast<std::size_t>(b)];
      if (static_cast<double>(seen) >= want) {
        return std::exp2(static_cast<double>(b + 1) / kPerOctave) * 1e-3;  // upper edge, ms
      }
    }
    return std::exp2(static_cast<double>(kBuckets) / kPerOctave) * 1e-3;
  }

  std::array<std::atomic<std::uint64_t>, kBuckets> counts_{};
  std::atomic<std::int64_t> max_ns_{0};
};

}  // namespace voxtrav::pipeline
