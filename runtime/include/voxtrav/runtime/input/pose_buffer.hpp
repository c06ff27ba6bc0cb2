// PoseBuffer: a bounded, time-ordered history of the robot pose T_odom_base, queried with
// interpolation.
//
// Frames: T_odom_base maps points expressed in the base frame into the odom frame
// (p_odom = T_odom_base * p_base); position is the base origin in odom coordinates, metres;
// orientation rotates base axes into odom axes. Times are int64 nanoseconds on the clock of the
// incoming messages' stamps.
//
// Load / Plan / Run: Plan(capacity) allocates the ring once; Insert and Query never allocate,
// never throw and run in O(1) and O(log capacity).
//
// When full, Insert overwrites the oldest sample: the buffer always holds the newest `capacity`
// samples.
//
// Gaps and clock jumps (SetLimits): a query between two samples more than max_gap_ns apart is
// refused (interpolating across a pose dropout would invent a trajectory); a sample older than the
// newest by more than clock_jump_ns is rejected, but when the next sample is on its clock too (not
// older than it, within clock_jump_ns) the source's clock jumped (a restarted simulator, a
// replayed log): the history is cleared and both samples start a new one. A single stale message
// thus never wipes the history. A smaller step back is reordering and is rejected as before.
//
// Thread-safety: NOT thread-safe. One owner thread calls Plan, Insert, Query and Clear (the pipeline
// owns the buffer on its thread); no concurrent calls of any kind. counters() may be read from any
// thread (relaxed atomics).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "voxtrav/common/status.hpp"

namespace voxtrav::input {

// Result of a query without a reason text (TryQuerySample): for the Run path's per-point queries,
// which only count their failures.
enum class PoseQuery : std::uint8_t {
  kOk = 0,
  kOutOfRange,  // empty, or the time lies outside [oldest_ns(), newest_ns()]
  kInGap,       // the time falls between two samples more than max_gap_ns apart
};

struct PoseSample {
  std::int64_t t_ns = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();                 // odom, metres
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // odom <- base, unit norm
};

// Counters since construction; relaxed atomics, readable from any thread.
struct PoseBufferCounters {
  std::atomic<std::uint64_t> inserted{0};              // new samples appended
  std::atomic<std::uint64_t> replaced{0};              // samples replaced by one of equal time
  std::atomic<std::uint64_t> evicted{0};               // oldest samples overwritten when full
  std::atomic<std::uint64_t> rejected_non_finite{0};   // NaN/Inf in position or orientation
  std::atomic<std::uint64_t> rejected_zero_quaternion{0};
  std::atomic<std::uint64_t> rejected_out_of_order{0};  // time older than the newest sample
  std::atomic<std::uint64_t> rejected_not_planned{0};   // Insert before Plan
  std::atomic<std::uint64_t> rejected_invalid_stamp{0};  // message stamps (see pose_decoders.hpp)
  std::atomic<std::uint64_t> query_out_of_range{0};     // Query outside the span or when empty
  std::atomic<std::uint64_t> query_in_gap{0};           // Query between samples > max_gap apart
  std::atomic<std::uint64_t> clock_jumps{0};            // history cleared: time went back
};

class PoseBuffer {
 public:
  static constexpr std::size_t kMaxCapacity = std::size_t{1} << 20;
  // Quaternions with a norm below this are rejected as zero.
  static constexpr double kMinQuaternionNorm = 1e-9;

  PoseBuffer() = default;
  PoseBuffer(const PoseBuffer&) = delete;
  PoseBuffer& operator=(const PoseBuffer&) = delete;

  // Plan: allocates room for `capacity` samples (1 .. kMaxCapacity) and empties the buffer.
  // kUnavailable (never an exception) when the memory is not there. Allocates.
  Status Plan(std::size_t capacity);

  // Appends T_odom_base at t_ns. `orientation` need not be normalised (it is normalised here).
  // Rejects with kInvalidArgument (and counts): not planned, non-finite values, a quaternion norm
  // below kMinQuaternionNorm, t_ns older than the newest sample. A sample at the newest sample's
  // exact time replaces it. Never allocates.
  Status Insert(std::int64_t t_ns, const Eigen::Vector3d& position,
                const Eigen::Quaterniond& orientation) noexcept;

  // T_odom_base at t_ns: position linearly interpolated and orientation slerped (shortest arc)
  // between the samples bracketing t_ns; exact at a sample's time. kOutOfRange (with the query time
  // and the span in the message) when empty or t_ns is outside [oldest_ns(), newest_ns()]; *out is
  // untouched then. Never allocates. Const, but see the thread-safety note above.
  Status Query(std::int64_t t_ns, Eigen::Isometry3d* T_odom_base) const noexcept;
  // The same pose as a sample: position and unit orientation exactly as Query computes them
  // (Query is this plus the rotation matrix), out->t_ns = t_ns. Same errors, counters and
  // guarantees as Query; *out is untouched on error. Never allocates.
  Status QuerySample(std::int64_t t_ns, PoseSample* out) const noexcept;
  // QuerySample without the reason text: the same sample, counters and guarantees; the failure's
  // kind instead of a formatted Status (nothing is formatted). Never allocates.
  PoseQuery TryQuerySample(std::int64_t t_ns, PoseSample* out) const noexcept;
  // Query without the reason text, as TryQuerySample. Never allocates.
  PoseQuery TryQuery(std::int64_t t_ns, Eigen::Isometry3d* T_odom_base) const noexcept;

  // Empties the buffer, keeping the storage. Never allocates.
  void Clear() noexcept;

  // See the header comment; <= 0 disables either check (the default). Never allocates.
  void SetLimits(std::int64_t max_gap_ns, std::int64_t clock_jump_ns) noexcept {
    max_gap_ns_ = max_gap_ns;
    clock_jump_ns_ = clock_jump_ns;
  }

  std::size_t capacity() const noexcept { return samples_.size(); }
  std::size_t size() const noexcept { return size_; }
  bool empty() const noexcept { return size_ == 0; }
  // Precondition: !empty().
  std::int64_t oldest_ns() const noexcept { return At(0).t_ns; }
  std::int64_t newest_ns() const noexcept { return At(size_ - 1).t_ns; }
  // The i-th sample from the oldest. Precondition: i < size().
  const PoseSample& At(std::size_t i) const noexcept {
    return samples_[(head_ + i) % samples_.size()];
  }

  const PoseBufferCounters& counters() const noexcept { return counters_; }
  // For the message decoders, which reject stamps before reaching Insert.
  void CountInvalidStamp() noexcept {
    counters_.rejected_invalid_stamp.fetch_add(1, std::memory_order_relaxed);
  }

 private:
  // The largest i with At(i).t_ns <= t_ns. Precondition: oldest_ns() <= t_ns. O(log size).
  std::size_t Bracket(std::int64_t t_ns) const noexcept;

  std::vector<PoseSample> samples_;  // ring storage, sized by Plan
  std::size_t head_ = 0;             // index of the oldest sample
  std::size_t size_ = 0;
  std::int64_t max_gap_ns_ = 0;
  std::int64_t clock_jump_ns_ = 0;
  PoseSample jump_candidate_;          // the last far-past sample, awaiting confirmation
  bool jump_candidate_valid_ = false;
  mutable PoseBufferCounters counters_;
};

}  // namespace voxtrav::input
