#include "voxtrav/runtime/input/pose_buffer.hpp"

#include <new>

namespace voxtrav::input {
namespace {

void Bump(std::atomic<std::uint64_t>* counter) noexcept {
  counter->fetch_add(1, std::memory_order_relaxed);
}

void Assign(const PoseSample& sample, Eigen::Isometry3d* out) noexcept {
  out->setIdentity();
  out->linear() = sample.orientation.toRotationMatrix();
  out->translation() = sample.position;
}

}  // namespace

Status PoseBuffer::Plan(std::size_t capacity) {
  if (capacity == 0 || capacity > kMaxCapacity) {
    return Status::Error(StatusCode::kInvalidArgument, "pose buffer capacity {} is outside 1..{}",
                         capacity, kMaxCapacity);
  }
  try {
    samples_.assign(capacity, PoseSample{});
  } catch (const std::bad_alloc&) {
    samples_.clear();
    samples_.shrink_to_fit();
    Clear();
    return Status::Error(StatusCode::kUnavailable, "pose buffer: out of memory for {} samples",
                         capacity);
  }
  Clear();
  return Status::Ok();
}

void PoseBuffer::Clear() noexcept {
  head_ = 0;
  size_ = 0;
}

Status PoseBuffer::Insert(std::int64_t t_ns, const Eigen::Vector3d& position,
                          const Eigen::Quaterniond& orientation) noexcept {
  if (samples_.empty()) {
    Bump(&counters_.rejected_not_planned);
    return Status::Error(StatusCode::kInvalidArgument,
                         "pose buffer has no capacity (Plan was not called)");
  }
  if (!position.allFinite() || !orientation.coeffs().allFinite()) {
    Bump(&counters_.rejected_non_finite);
    return Status::Error(StatusCode::kInvalidArgument,
                         "pose at {} ns is not finite: position ({}, {}, {}), orientation "
                         "(x {}, y {}, z {}, w {})",
                         t_ns, position.x(), position.y(), position.z(), orientation.x(),
                         orientation.y(), orientation.z(), orientation.w());
  }
  const double norm = orientation.norm();
  if (!(norm >= kMinQuaternionNorm)) {
    Bump(&counters_.rejected_zero_quaternion);
    return Status::Error(StatusCode::kInvalidArgument,
                         "pose at {} ns has a zero orientation quaternion (norm {})", t_ns, norm);
  }
  PoseSample sample;
  sample.t_ns = t_ns;
  sample.position = position;
  sample.orientation.coeffs() = orientation.coeffs() / norm;

  const std::size_t cap = samples_.size();
  if (size_ != 0) {
    const std::int64_t newest = newest_ns();
    if (clock_jump_ns_ > 0 && t_ns < newest &&
        static_cast<std::uint64_t>(newest) - static_cast<std::uint64_t>(t_ns) >
            static_cast<std::uint64_t>(clock_jump_ns_)) {
      // Far in the past. One such sample is a stale or replayed message (rejected); a second in a
      // row, on the first one's clock (not older, within clock_jump_ns of it), is a jump.
      const bool confirms = jump_candidate_valid_ && t_ns >= jump_candidate_.t_ns &&
                            static_cast<std::uint64_t>(t_ns) -
                                    static_cast<std::uint64_t>(jump_candidate_.t_ns) <=
                                static_cast<std::uint64_t>(clock_jump_ns_);
      if (!confirms) {
        jump_candidate_ = sample;
        jump_candidate_valid_ = true;
        Bump(&counters_.rejected_out_of_order);
        return Status::Error(StatusCode::kInvalidArgument,
                             "pose at {} ns is {} ns older than the newest sample: a stale message, "
                             "or a clock jump if the next pose confirms it",
                             t_ns,
                             static_cast<std::uint64_t>(newest) - static_cast<std::uint64_t>(t_ns));
      }
      Bump(&counters_.clock_jumps);
      Clear();
      if (cap >= 2 && jump_candidate_.t_ns < t_ns) {
        samples_[0] = jump_candidate_;
        samples_[1] = sample;
        size_ = 2;
      } else {
        samples_[0] = sample;
        size_ = 1;
      }
      jump_candidate_valid_ = false;
      Bump(&counters_.inserted);
      return Status::Ok();
    }
    jump_candidate_valid_ = false;
    if (t_ns < newest) {
      Bump(&counters_.rejected_out_of_order);
      return Status::Error(StatusCode::kInvalidArgument,
                           "pose at {} ns is out of order: older than the newest sample at {} ns "
                           "by {} ns",
                           t_ns, newest,
                           static_cast<std::uint64_t>(newest) - static_cast<std::uint64_t>(t_ns));
    }
    if (t_ns == newest) {
      samples_[(head_ + size_ - 1) % cap] = sample;
      Bump(&counters_.replaced);
      return Status::Ok();
    }
  }
  if (size_ == cap) {
    samples_[head_] = sample;
    head_ = (head_ + 1) % cap;
    Bump(&counters_.evicted);
  } else {
    samples_[(head_ + size_) % cap] = sample;
    ++size_;
  }
  Bump(&counters_.inserted);
  return Status::Ok();
}

Status PoseBuffer::Query(std::int64_t t_ns, Eigen::Isometry3d* T_odom_base) const noexcept {
  PoseSample sample;
  VOXTRAV_RETURN_IF_ERROR(QuerySample(t_ns, &sample));
  Assign(sample, T_odom_base);
  return Status::Ok();
}

PoseQuery PoseBuffer::TryQuery(std::int64_t t_ns, Eigen::Isometry3d* T_odom_base) const noexcept {
  PoseSample sample;
  const PoseQuery q = TryQuerySample(t_ns, &sample);
  if (q == PoseQuery::kOk) Assign(sample, T_odom_base);
  return q;
}

Status PoseBuffer::QuerySample(std::int64_t t_ns, PoseSample* out) const noexcept {
  switch (TryQuerySample(t_ns, out)) {
    case PoseQuery::kOk: return Status::Ok();
    case PoseQuery::kOutOfRange:
      if (size_ == 0) {
        return Status::Error(StatusCode::kOutOfRange,
                             "pose query at {} ns: the pose buffer is empty", t_ns);
      }
      return Status::Error(StatusCode::kOutOfRange,
                           "pose query at {} ns is outside the buffer's span [{}, {}] ns ({} "
                           "samples)",
                           t_ns, oldest_ns(), newest_ns(), size_);
    case PoseQuery::kInGap: break;
  }
  const std::size_t lo = Bracket(t_ns);
  return Status::Error(StatusCode::kOutOfRange,
                       "pose query at {} ns falls in a gap of the pose stream: [{}, {}] ns", t_ns,
                       At(lo).t_ns, At(lo + 1).t_ns);
}

std::size_t PoseBuffer::Bracket(std::int64_t t_ns) const noexcept {
  std::size_t lo = 0;
  std::size_t hi = size_ - 1;
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo + 1) / 2;
    if (At(mid).t_ns <= t_ns) {
      lo = mid;
    } else {
      hi = mid - 1;
    }
  }
  return lo;
}

PoseQuery PoseBuffer::TryQuerySample(std::int64_t t_ns, PoseSample* out) const noexcept {
  if (size_ == 0 || t_ns < oldest_ns() || t_ns > newest_ns()) {
    Bump(&counters_.query_out_of_range);
    return PoseQuery::kOutOfRange;
  }
  const std::size_t lo = Bracket(t_ns);
  const PoseSample& a = At(lo);
  if (a.t_ns == t_ns || lo + 1 == size_) {
    *out = a;
    out->t_ns = t_ns;
    return PoseQuery::kOk;
  }
  const PoseSample& b = At(lo + 1);
  if (max_gap_ns_ > 0 && static_cast<std::uint64_t>(b.t_ns) - static_cast<std::uint64_t>(a.t_ns) >
                             static_cast<std::uint64_t>(max_gap_ns_)) {
    Bump(&counters_.query_in_gap);
    return PoseQuery::kInGap;
  }
  // Differences in uint64: exact for any ordered pair of int64 times.
  const double span = static_cast<double>(static_cast<std::uint64_t>(b.t_ns) -
                                          static_cast<std::uint64_t>(a.t_ns));
  const double alpha = static_cast<double>(static_cast<std::uint64_t>(t_ns) -
                                           static_cast<std::uint64_t>(a.t_ns)) /
                       span;
  out->t_ns = t_ns;
  out->orientation = a.orientation.slerp(alpha, b.orientation).normalized();
  out->position = a.position + alpha * (b.position - a.position);
  return PoseQuery::kOk;
}

}  // namespace voxtrav::input
