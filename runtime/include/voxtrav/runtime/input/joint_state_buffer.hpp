// JointStateBuffer: a bounded time history of the robot's movable joints (sensor_msgs/JointState on
// robot.joint_states_topic), queried with interpolation at a point's time, for the moving self
// filter (moving_self_filter.hpp).
//
// Joints: Plan names the joints to keep (the URDF's movable joints, KinematicTree order); Query
// writes their positions in that order (radians for revolute / continuous, metres for prismatic).
// Times are int64 nanoseconds of the messages' header stamps (the clock of the clouds' points).
//
// Name matching: a JointState names its joints per message, in any order and any subset (a robot
// may publish each leg separately). The mapping message position -> planned joint is computed
// once per message layout and cached: a message with the same names in the same order (compared
// name by name, no hashing) reuses it; one with other names re-maps (a binary search of each name
// among the planned joints, sorted at Plan), counted in remaps. Names no planned joint has are
// counted (unknown_names, per occurrence) and skipped. At most kMaxNames names per message and
// kMaxNameBytes per name are planned for: a longer name is unknown (no URDF joint is that long:
// Plan refuses one), a message with more names is rejected.
//
// History per joint: a ring of `samples` (t_ns, position) pairs; a sample at the newest time
// replaces it; an older one is rejected (out of order) unless it is older than the newest by more
// than clock_jump_ns: then the source's clock jumped (a restarted simulator, a replayed log) and
// that joint's history starts over (counted, clock_jumps). Non-finite positions are rejected
// per joint. Query interpolates linearly between the two samples bracketing t (continuous joints
// along the shorter arc), refuses a time outside a joint's history (kOutOfRange) or between two
// samples further apart than max_gap_ns (kInGap): a joint-state dropout is not bridged.
//
// Load -> Plan -> Run: Plan allocates (the rings, the layout cache, its name strings reserved
// for kMaxNameBytes); Insert and the queries never allocate, lock or throw and run in
// O(names x log joints) and O(joints x log samples).
// Thread-safety: NOT thread-safe: one owner thread (the pipeline's assemble thread) calls
// everything; counters() may be read from any thread (relaxed atomics).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"

namespace sensor_msgs::msg {
class JointState;
}  // namespace sensor_msgs::msg

namespace voxtrav::input {

// A planned joint: its URDF name and whether its position wraps (continuous: interpolated along
// the shorter arc).
struct JointSpec {
  std::string name;
  bool continuous = false;
};

enum class JointQuery : std::uint8_t {
  kOk = 0,
  kOutOfRange,  // a joint has no sample at or around t (empty, before its oldest, after its newest)
  kInGap,       // a joint's samples bracketing t are more than max_gap_ns apart
};

// Counters since Plan; relaxed atomics, readable from any thread.
struct JointStateCounters {
  std::atomic<std::uint64_t> messages{0};               // messages taken (accepted or not)
  std::atomic<std::uint64_t> rejected_invalid_stamp{0};  // header stamp nanosec >= 1e9
  std::atomic<std::uint64_t> rejected_malformed{0};  // position shorter than name, > kMaxNames
  std::atomic<std::uint64_t> samples{0};              // joint samples stored
  std::atomic<std::uint64_t> rejected_out_of_order{0};  // joint samples older than the newest
  std::atomic<std::uint64_t> rejected_non_finite{0};    // joint samples with a NaN / Inf position
  std::atomic<std::uint64_t> unknown_names{0};          // names no planned joint has
  std::atomic<std::uint64_t> remaps{0};       // layouts (re)computed: the first and each change
  std::atomic<std::uint64_t> clock_jumps{0};  // messages whose time went back: histories cleared
  std::atomic<std::uint64_t> query_out_of_range{0};
  std::atomic<std::uint64_t> query_in_gap{0};

  std::uint64_t Rejected() const noexcept {
    return rejected_invalid_stamp.load(std::memory_order_relaxed) +
           rejected_malformed.load(std::memory_order_relaxed);
  }
};

class JointStateBuffer {
 public:
  static constexpr std::size_t kMaxJoints = 256;
  static constexpr std::size_t kMaxNames = 512;      // names per message
  static constexpr std::size_t kMaxNameBytes = 64;   // bytes per name
  static constexpr std::size_t kMaxSamples = 65536;  // history per joint

  JointStateBuffer() = default;
  JointStateBuffer(const JointStateBuffer&) = delete;
  JointStateBuffer& operator=(const JointStateBuffer&) = delete;

  // Plans the history of `joints` (1..kMaxJoints, unique names of 1..kMaxNameBytes bytes),
  // `samples` (2..kMaxSamples) each; max_gap_ns and clock_jump_ns as the header comment (<= 0:
  // that check off). kInvalidArgument naming what is wrong, kUnavailable without memory.
  // Allocates. Empties the buffer (the counters keep counting).
  Status Plan(const std::vector<JointSpec>& joints, std::size_t samples, std::int64_t max_gap_ns,
              std::int64_t clock_jump_ns);

  // Takes one message (header comment). kInvalidArgument (counted) for a bad stamp or a malformed
  // message; otherwise Ok (per-joint rejections and unknown names are only counted).
  // Never allocates.
  Status Insert(const sensor_msgs::msg::JointState& msg) noexcept;

  // Positions of every planned joint at t_ns into q[0 .. joint_count()). *q is partly written on
  // failure (the caller must not use it). Never allocates.
  JointQuery TryQuery(std::int64_t t_ns, double* q) const noexcept;

  // Whether every planned joint has a sample at or after t_ns (a query at t_ns will not be past
  // the newest), and whether every joint has one no older than t_ns - max_gap_ns (the stream is
  // live: waiting for it is worth it). Never allocate.
  bool Covers(std::int64_t t_ns) const noexcept;
  bool Live(std::int64_t t_ns) const noexcept;

  // Empties every history and the layout cache, keeping the storage. Never allocates.
  void Clear() noexcept;

  std::size_t joint_count() const noexcept { return joints_.size(); }
  const std::string& joint_name(std::size_t j) const noexcept { return joints_[j].name; }
  std::size_t size(std::size_t j) const noexcept { return size_[j]; }  // samples of joint j
  const JointStateCounters& counters() const noexcept { return counters_; }

 private:
  // Re-maps the layout cache to the message's names. Never allocates (names are copied into the
  // cache's reserved strings; longer ones are marked, not copied).
  void Remap(const std::vector<std::string>& names) noexcept;
  bool LayoutMatches(const std::vector<std::string>& names) const noexcept;
  int Find(const std::string& name) const noexcept;  // planned joint index, or -1
  void Append(std::size_t j, std::int64_t t_ns, double q, bool* jumped) noexcept;
  std::int64_t At(std::size_t j, std::size_t i) const noexcept {
    return t_[j * samples_ + (head_[j] + i) % samples_];
  }

  std::vector<JointSpec> joints_;
  std::vector<int> sorted_;  // joint indices sorted by name
  std::size_t samples_ = 0;
  std::int64_t max_gap_ns_ = 0;
  std::int64_t clock_jump_ns_ = 0;
  // Histories: joint j's ring is [j * samples_, (j + 1) * samples_).
  std::vector<std::int64_t> t_;
  std::vector<double> q_;
  std::vector<std::size_t> head_;
  std::vector<std::size_t> size_;
  // Layout cache: the last remapped message's names (layout_long_: longer than kMaxNameBytes, not
  // stored) and the planned joint of each (-1: unknown).
  bool layout_valid_ = false;
  std::size_t layout_size_ = 0;
  std::size_t layout_unknown_ = 0;
  std::vector<std::string> layout_names_;
  std::vector<char> layout_long_;
  std::vector<int> layout_index_;
  mutable JointStateCounters counters_;
};

}  // namespace voxtrav::input
