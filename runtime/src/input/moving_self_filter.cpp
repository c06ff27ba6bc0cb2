#include "voxtrav/runtime/input/moving_self_filter.hpp"

#include <new>

namespace voxtrav::input {

Status MovingSelfFilter::Plan(const KinematicTree& tree, std::int64_t bucket_ns,
                              std::int64_t span_ns) {
  entries_.clear();
  body_count_ = 0;
  if (bucket_ns <= 0 || span_ns <= 0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "moving self filter: bucket ({} ns) and span ({} ns) must be > 0",
                         bucket_ns, span_ns);
  }
  bucket_ns_ = bucket_ns;
  const std::size_t bodies = tree.bodies().size();
  if (bodies == 0) return Status::Ok();
  // Buckets a span touches (+1: a span starting mid-bucket), rounded up to a power of two.
  const std::uint64_t buckets = static_cast<std::uint64_t>(span_ns / bucket_ns) + 2;
  std::size_t n = 1;
  while (n < buckets && n * bodies <= kMaxCachedBodies) n *= 2;
  if (n < buckets || n * bodies > kMaxCachedBodies) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "moving self filter: {} buckets x {} bodies exceed {} cached bodies "
                         "(raise robot.joint_bucket_ms)",
                         buckets, bodies, kMaxCachedBodies);
  }
  std::vector<CollisionBody> planned(bodies);
  for (std::size_t i = 0; i < bodies; ++i) {
    const MovingBody& b = tree.bodies()[i];
    planned[i].link = tree.links()[static_cast<std::size_t>(b.link)].name;
    planned[i].shape = b.shape;
    planned[i].T_base_collision = b.T_frame_collision;  // placeholder until the first Repose
    planned[i].half_size = b.half_size;
  }
  try {
    tree_ = tree;
    entries_ = std::vector<Entry>(n);
    q_.assign(tree.joints().size(), 0.0);
    T_base_frame_.assign(tree.joints().size(), Eigen::Isometry3d::Identity());
    T_base_body_.assign(bodies, Eigen::Isometry3d::Identity());
  } catch (const std::bad_alloc&) {
    entries_.clear();
    return Status::Error(StatusCode::kUnavailable, "moving self filter: out of memory");
  }
  for (Entry& e : entries_) {
    const Status s = e.filter.Plan(planned);
    if (!s.ok()) {
      entries_.clear();
      return s.WithContext("moving self filter");
    }
  }
  body_count_ = bodies;
  return Status::Ok();
}

void MovingSelfFilter::BeginSweep() noexcept {
  for (Entry& e : entries_) e.used = false;
}

void MovingSelfFilter::Fill(Entry* e, std::int64_t bucket, std::int64_t t_ns,
                            const JointStateBuffer& joints) noexcept {
  e->used = true;
  e->bucket = bucket;
  const std::int64_t t_mid = bucket * bucket_ns_ + bucket_ns_ / 2;
  e->has_joints = joints.TryQuery(t_mid, q_.data()) == JointQuery::kOk ||
                  joints.TryQuery(t_ns, q_.data()) == JointQuery::kOk;
  if (!e->has_joints) return;
  tree_.Forward(q_.data(), T_base_frame_.data());
  for (std::size_t i = 0; i < body_count_; ++i) {
    const MovingBody& b = tree_.bodies()[i];
    T_base_body_[i] = T_base_frame_[static_cast<std::size_t>(b.frame)] * b.T_frame_collision;
  }
  e->filter.Repose(T_base_body_.data());
}

MovingHit MovingSelfFilter::Test(const Eigen::Vector3f& p_base, std::int64_t t_ns,
                                 const JointStateBuffer& joints) noexcept {
  // Floor division: bucket b holds [b * bucket_ns, (b + 1) * bucket_ns).
  const std::int64_t bucket =
      t_ns >= 0 ? t_ns / bucket_ns_ : -((-(t_ns + 1)) / bucket_ns_) - 1;
  // Consecutive buckets take consecutive entries: a span of cache_entries() buckets never collides.
  Entry& e = entries_[static_cast<std::uint64_t>(bucket) & (entries_.size() - 1)];
  if (!e.used || e.bucket != bucket) Fill(&e, bucket, t_ns, joints);
  if (!e.has_joints) return MovingHit::kNoJoints;
  return e.filter.Contains(p_base) ? MovingHit::kInside : MovingHit::kOutside;
}

}  // namespace voxtrav::input
