// MovingSelfFilter: the self filter of the robot's moving links (the legs): whether a point, in the
// base frame at its own time, lies inside a collision body of a link on a moving joint, with the
// joints as the JointStateBuffer has them at that time.
//
// Time buckets: body poses are not computed per point. Point times are grouped into buckets of
// bucket_ns (robot.joint_bucket_ms); the first point of a bucket queries the joint positions at
// the bucket's middle, runs the forward kinematics (KinematicTree::Forward) and moves a planned
// SelfFilter's bodies there (SelfFilter::Repose); the bucket's other points only run its
// Contains. A body is thus placed with the joints of at most bucket_ns / 2 from the point's time
// (at 5 rad/s on a 0.5 m leg and 1 ms buckets: 1.25 mm, within the padding); when the joint
// history ends before the bucket's middle (the sweep's newest points), at the time of the bucket's
// first point instead (at most bucket_ns away). The buckets live in
// a direct-mapped cache keyed by the bucket number, planned for `span_ns` of point times (a
// sweep's worst case) without two buckets sharing an entry; a longer sweep stays exact (an evicted
// bucket is recomputed when met again), only slower. BeginSweep forgets every bucket (the joint
// history grows between sweeps).
//
// Missing joints: a bucket whose time the JointStateBuffer cannot answer (no sample around it, a
// gap) tests no moving body (kNoJoints): the caller falls back to the fixed bodies and counts it.
//
// Load -> Plan -> Run: Plan allocates (the cache: entries x bodies, bounded by kMaxCachedBodies,
// and the forward-kinematics scratch); BeginSweep and Test never allocate, lock or throw.
// Thread-safety: one owner thread (the assemble thread); the KinematicTree is copied at Plan.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/joint_state_buffer.hpp"
#include "voxtrav/runtime/input/robot_model.hpp"

namespace voxtrav::input {

enum class MovingHit : std::uint8_t {
  kOutside = 0,  // no moving body contains the point
  kInside,       // a moving body (padded) contains it
  kNoJoints,     // the joint positions at its time are unknown: nothing tested
};

class MovingSelfFilter {
 public:
  // Cache entries x bodies: 2^18 bodies (~16 MiB) at most.
  static constexpr std::size_t kMaxCachedBodies = std::size_t{1} << 18;

  // Copies `tree` (its bodies become the filter's), plans buckets of bucket_ns (> 0) and a cache
  // for span_ns (> 0) of point times. An empty tree (no moving body) plans an empty filter.
  // kInvalidArgument for bad times, kBudgetExceeded when entries x bodies exceed kMaxCachedBodies.
  // Allocates.
  Status Plan(const KinematicTree& tree, std::int64_t bucket_ns, std::int64_t span_ns);

  bool empty() const noexcept { return body_count_ == 0; }
  std::size_t body_count() const noexcept { return body_count_; }
  std::size_t cache_entries() const noexcept { return entries_.size(); }
  const KinematicTree& tree() const noexcept { return tree_; }

  // Forgets every cached bucket. Never allocates.
  void BeginSweep() noexcept;

  // The test of p_base (metres, base frame) at t_ns against the moving bodies posed with `joints`
  // (planned for tree().joints(), in that order). Precondition: !empty(). Never allocates, locks
  // or throws.
  MovingHit Test(const Eigen::Vector3f& p_base, std::int64_t t_ns,
                 const JointStateBuffer& joints) noexcept;

 private:
  struct Entry {
    std::int64_t bucket = 0;
    bool used = false;
    bool has_joints = false;
    SelfFilter filter;  // the bodies at the bucket's middle time
  };
  // Poses e's bodies for `bucket` at its middle time or, when the joint history does not reach
  // that, at t_ns (the time of the bucket's first point). Never allocates.
  void Fill(Entry* e, std::int64_t bucket, std::int64_t t_ns, const JointStateBuffer& joints) noexcept;

  KinematicTree tree_;
  std::size_t body_count_ = 0;
  std::int64_t bucket_ns_ = 1000000;
  std::vector<Entry> entries_;  // power-of-two count
  std::vector<double> q_;       // joint positions, tree order
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> T_base_frame_;
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> T_base_body_;
};

}  // namespace voxtrav::input
