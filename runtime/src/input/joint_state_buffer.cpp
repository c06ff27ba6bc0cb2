#include "voxtrav/runtime/input/joint_state_buffer.hpp"

#include <algorithm>
#include <cmath>
#include <new>
#include <set>

#include "sensor_msgs/msg/JointState.h"
#include "voxtrav/codecs/stamp.hpp"

namespace voxtrav::input {
namespace {

void Bump(std::atomic<std::uint64_t>* counter, std::uint64_t n = 1) noexcept {
  counter->fetch_add(n, std::memory_order_relaxed);
}

// Differences of ordered int64 times, exact in uint64.
std::uint64_t Span(std::int64_t a, std::int64_t b) noexcept {
  return static_cast<std::uint64_t>(b) - static_cast<std::uint64_t>(a);
}

}  // namespace

Status JointStateBuffer::Plan(const std::vector<JointSpec>& joints, std::size_t samples,
                              std::int64_t max_gap_ns, std::int64_t clock_jump_ns) {
  if (joints.empty() || joints.size() > kMaxJoints) {
    return Status::Error(StatusCode::kInvalidArgument, "joint states: {} joints, need 1..{}",
                         joints.size(), kMaxJoints);
  }
  if (samples < 2 || samples > kMaxSamples) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "joint states: {} samples per joint, need 2..{}", samples, kMaxSamples);
  }
  std::set<std::string> seen;
  for (const JointSpec& j : joints) {
    if (j.name.empty() || j.name.size() > kMaxNameBytes || !seen.insert(j.name).second) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "joint states: joint name '{}' must be unique and 1..{} bytes", j.name,
                           kMaxNameBytes);
    }
  }
  try {
    joints_ = joints;
    sorted_.resize(joints.size());
    for (std::size_t i = 0; i < sorted_.size(); ++i) sorted_[i] = static_cast<int>(i);
    std::sort(sorted_.begin(), sorted_.end(),
              [this](int a, int b) { return joints_[a].name < joints_[b].name; });
    t_.assign(joints.size() * samples, 0);
    q_.assign(joints.size() * samples, 0.0);
    head_.assign(joints.size(), 0);
    size_.assign(joints.size(), 0);
    layout_names_.assign(kMaxNames, std::string());
    for (std::string& n : layout_names_) n.reserve(kMaxNameBytes);
    layout_long_.assign(kMaxNames, 0);
    layout_index_.assign(kMaxNames, -1);
  } catch (const std::bad_alloc&) {
    joints_.clear();
    return Status::Error(StatusCode::kUnavailable, "joint states: out of memory for {} x {} samples",
                         joints.size(), samples);
  }
  samples_ = samples;
  max_gap_ns_ = max_gap_ns;
  clock_jump_ns_ = clock_jump_ns;
  Clear();
  return Status::Ok();
}

void JointStateBuffer::Clear() noexcept {
  std::fill(head_.begin(), head_.end(), 0);
  std::fill(size_.begin(), size_.end(), 0);
  layout_valid_ = false;
  layout_size_ = 0;
  layout_unknown_ = 0;
}

int JointStateBuffer::Find(const std::string& name) const noexcept {
  const auto it = std::lower_bound(sorted_.begin(), sorted_.end(), name,
                                   [this](int a, const std::string& n) { return joints_[a].name < n; });
  return it != sorted_.end() && joints_[*it].name == name ? *it : -1;
}

bool JointStateBuffer::LayoutMatches(const std::vector<std::string>& names) const noexcept {
  if (!layout_valid_ || names.size() != layout_size_) return false;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (layout_long_[i] ? names[i].size() <= kMaxNameBytes : names[i] != layout_names_[i]) {
      return false;
    }
  }
  return true;
}

void JointStateBuffer::Remap(const std::vector<std::string>& names) noexcept {
  layout_size_ = names.size();
  layout_unknown_ = 0;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const bool too_long = names[i].size() > kMaxNameBytes;
    layout_long_[i] = too_long ? 1 : 0;
    if (too_long) {
      layout_names_[i].clear();
    } else {
      layout_names_[i].assign(names[i]);  // within the reserved capacity: no allocation
    }
    layout_index_[i] = too_long ? -1 : Find(names[i]);
    if (layout_index_[i] < 0) ++layout_unknown_;
  }
  layout_valid_ = true;
  Bump(&counters_.remaps);
}

void JointStateBuffer::Append(std::size_t j, std::int64_t t_ns, double q, bool* jumped) noexcept {
  const std::size_t base = j * samples_;
  std::size_t& head = head_[j];
  std::size_t& n = size_[j];
  if (n != 0) {
    const std::int64_t newest = At(j, n - 1);
    if (t_ns < newest) {
      if (clock_jump_ns_ <= 0 || Span(t_ns, newest) <= static_cast<std::uint64_t>(clock_jump_ns_)) {
        Bump(&counters_.rejected_out_of_order);
        return;
      }
      *jumped = true;
      head = 0;
      n = 0;
    } else if (t_ns == newest) {
      q_[base + (head + n - 1) % samples_] = q;
      Bump(&counters_.samples);
      return;
    }
  }
  std::size_t slot;
  if (n == samples_) {
    slot = head;
    head = (head + 1) % samples_;
  } else {
    slot = (head + n) % samples_;
    ++n;
  }
  t_[base + slot] = t_ns;
  q_[base + slot] = q;
  Bump(&counters_.samples);
}

Status JointStateBuffer::Insert(const sensor_msgs::msg::JointState& msg) noexcept {
  Bump(&counters_.messages);
  if (joints_.empty()) {
    Bump(&counters_.rejected_malformed);
    return Status::Error(StatusCode::kInvalidArgument, "joint states: not planned");
  }
  std::int64_t t_ns = 0;
  if (const Status s = codecs::StampToNs(msg.header().stamp(), &t_ns); !s.ok()) {
    Bump(&counters_.rejected_invalid_stamp);
    return s;
  }
  const std::vector<std::string>& names = msg.name();
  const std::vector<double>& position = msg.position();
  if (names.size() > kMaxNames || position.size() < names.size()) {
    Bump(&counters_.rejected_malformed);
    return Status::Error(StatusCode::kInvalidArgument,
                         "joint states: {} names (at most {}) and {} positions", names.size(),
                         kMaxNames, position.size());
  }
  if (!LayoutMatches(names)) Remap(names);
  if (layout_unknown_ != 0) Bump(&counters_.unknown_names, layout_unknown_);
  bool jumped = false;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const int j = layout_index_[i];
    if (j < 0) continue;
    if (!std::isfinite(position[i])) {
      Bump(&counters_.rejected_non_finite);
      continue;
    }
    Append(static_cast<std::size_t>(j), t_ns, position[i], &jumped);
  }
  if (jumped) Bump(&counters_.clock_jumps);
  return Status::Ok();
}

JointQuery JointStateBuffer::TryQuery(std::int64_t t_ns, double* q) const noexcept {
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    const std::size_t n = size_[j];
    if (n == 0 || t_ns < At(j, 0) || t_ns > At(j, n - 1)) {
      Bump(&counters_.query_out_of_range);
      return JointQuery::kOutOfRange;
    }
    // The largest i with At(j, i) <= t_ns.
    std::size_t lo = 0, hi = n - 1;
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo + 1) / 2;
      if (At(j, mid) <= t_ns) {
        lo = mid;
      } else {
        hi = mid - 1;
      }
    }
    const std::size_t base = j * samples_;
    const double qa = q_[base + (head_[j] + lo) % samples_];
    const std::int64_t ta = At(j, lo);
    if (ta == t_ns || lo + 1 == n) {
      q[j] = qa;
      continue;
    }
    const std::int64_t tb = At(j, lo + 1);
    if (max_gap_ns_ > 0 && Span(ta, tb) > static_cast<std::uint64_t>(max_gap_ns_)) {
      Bump(&counters_.query_in_gap);
      return JointQuery::kInGap;
    }
    double d = q_[base + (head_[j] + lo + 1) % samples_] - qa;
    if (joints_[j].continuous) d = std::remainder(d, 2.0 * M_PI);  // the shorter arc
    q[j] = qa + d * (static_cast<double>(Span(ta, t_ns)) / static_cast<double>(Span(ta, tb)));
  }
  return JointQuery::kOk;
}

bool JointStateBuffer::Covers(std::int64_t t_ns) const noexcept {
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    if (size_[j] == 0 || At(j, size_[j] - 1) < t_ns) return false;
  }
  return !joints_.empty();
}

bool JointStateBuffer::Live(std::int64_t t_ns) const noexcept {
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    if (size_[j] == 0) return false;
    const std::int64_t newest = At(j, size_[j] - 1);
    if (newest < t_ns && max_gap_ns_ > 0 && Span(newest, t_ns) > static_cast<std::uint64_t>(max_gap_ns_)) {
      return false;
    }
  }
  return !joints_.empty();
}

}  // namespace voxtrav::input
