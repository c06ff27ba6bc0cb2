// Exact voxel traversal of a segment on the integer grid (Amanatides & Woo 1987).
//
// Grid: voxel (x, y, z) is the half-open cube [x, x+1) x [y, y+1) x [z, z+1) in VOXEL UNITS
// (world metres divided by the resolution). A world point p lies in voxel floor(p / resolution),
// the same convention as OctoMap's keys (key = floor(p / resolution) + 32768).
//
// Contract of SegmentWalker (a, b in voxel units, finite, |a|, |b| < 2^22, |b - a| <= 4096 per
// axis):
//  - The end points are first quantized DOWN to 1/kSubvoxel of a voxel (floor(a * kSubvoxel)),
//    which moves them by less than 1/256 voxel (0.4 mm at 0.1 m) and never changes their voxel:
//    start() = floor(a), end() = floor(b) per axis, exactly.
//  - steps() = |end - start|_1 (Manhattan distance). Calling Advance() exactly steps() times moves
//    from start() to end() through a 6-connected chain of steps() + 1 voxels, in the order the
//    quantized segment crosses them; every voxel of the chain is crossed by the quantized segment.
//  - The walk is Amanatides & Woo in exact integer arithmetic: the parametric distance to the
//    next boundary on each axis is kept as an integer numerator over the common denominator
//    prod |d_i|, so comparisons never round and the chain always ends exactly at end(). A point
//    on a boundary belongs to the upper voxel (floor), so at equal parameters an upward crossing
//    comes before a downward one; remaining exact ties (the segment passes through an edge or a
//    corner) step x before y before z.
//
// Allocation: none. Thread-safety: a value type; distinct walkers may run on distinct threads.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include "voxtrav/kernels/ray_walk.hpp"

namespace voxtrav::map {

// floor(x) as an integer, exactly, for finite |x| < 2^62 (without a libm call: baseline x86-64
// has no SSE4.1 ROUNDSD, and std::floor is then a function call per use).
inline std::int64_t FloorToInt64(double x) noexcept {
  const auto i = static_cast<std::int64_t>(x);  // truncates towards zero
  return i - (x < static_cast<double>(i) ? 1 : 0);
}

class SegmentWalker {
 public:
  static constexpr std::int64_t kSubvoxel = 256;
  static constexpr int kSubvoxelShift = 8;
  static constexpr std::uint64_t kNever = std::numeric_limits<std::uint64_t>::max();

  // a, b: segment end points in voxel units.
  void Init(double ax, double ay, double az, double bx, double by, double bz) noexcept {
    const double a[3] = {ax, ay, az};
    const double b[3] = {bx, by, bz};
    std::int64_t qa[3], moving[3];
    std::uint64_t factor[3];  // |d| on a moving axis, 1 on a still one
    steps_ = 0;
    for (int i = 0; i < 3; ++i) {
      qa[i] = FloorToInt64(a[i] * kSubvoxel);
      const std::int64_t qb = FloorToInt64(b[i] * kSubvoxel);
      start_[i] = static_cast<std::int32_t>(qa[i] >> kSubvoxelShift);
      end_[i] = static_cast<std::int32_t>(qb >> kSubvoxelShift);
      const std::int32_t diff = end_[i] - start_[i];
      step_[i] = (diff > 0) - (diff < 0);
      moving[i] = diff != 0;
      steps_ += static_cast<std::uint32_t>(diff < 0 ? -diff : diff);
      const std::int64_t ad = qb > qa[i] ? qb - qa[i] : qa[i] - qb;
      factor[i] = moving[i] ? static_cast<std::uint64_t>(ad) : 1u;
    }
    // Common denominator of axis i: the product of |d| over the OTHER moving axes.
    const std::uint64_t others[3] = {factor[1] * factor[2], factor[0] * factor[2],
                                     factor[0] * factor[1]};
    for (int i = 0; i < 3; ++i) {
      const std::int64_t base = static_cast<std::int64_t>(start_[i]) * kSubvoxel;
      const std::int64_t dist = step_[i] > 0 ? base + kSubvoxel - qa[i] : qa[i] - base;
      // Doubled, +1 for a negative step: a point ON a boundary belongs to the upper voxel
      // (floor), so a downward crossing happens just after its parameter.
      const std::uint64_t t = 2 * static_cast<std::uint64_t>(dist) * others[i] + (step_[i] < 0);
      t_[i] = moving[i] ? t : kNever;
      dt_[i] = moving[i] ? 2 * static_cast<std::uint64_t>(kSubvoxel) * others[i] : 0;
    }
  }

  const std::int32_t* start() const noexcept { return start_; }
  const std::int32_t* end() const noexcept { return end_; }
  // Signed unit step per axis (-1, 0, +1).
  const std::int32_t* step() const noexcept { return step_; }
  std::uint32_t steps() const noexcept { return steps_; }
  // The walk state (scaled parametric distance to the next boundary, and its increment), for
  // kernels that keep it in registers and step exactly like Advance().
  const std::uint64_t* t() const noexcept { return t_; }
  const std::uint64_t* dt() const noexcept { return dt_; }

  // Advances one voxel and returns the axis (0, 1, 2) that was stepped. Precondition: fewer than
  // steps() calls so far.
  int Advance() noexcept {
    const int dim = (t_[0] <= t_[1] && t_[0] <= t_[2]) ? 0 : (t_[1] <= t_[2] ? 1 : 2);
    t_[dim] += dt_[dim];
    return dim;
  }

 private:
  std::uint64_t t_[3] = {0, 0, 0};
  std::uint64_t dt_[3] = {0, 0, 0};
  std::int32_t start_[3] = {0, 0, 0};
  std::int32_t end_[3] = {0, 0, 0};
  std::int32_t step_[3] = {0, 0, 0};
  std::uint32_t steps_ = 0;
};

// The walk of `w` as the ray-walk kernels take it (kernels/ray_walk.hpp): `start_lin` is the bit
// index of w.start() in the caller's bitmap, stride_axis[i] the bit-index change of one voxel in
// +i. Never allocates.
inline kernels::WalkChain ToWalkChain(const SegmentWalker& w, std::int64_t start_lin,
                                      const std::int64_t* stride_axis, bool hit) noexcept {
  kernels::WalkChain c;
  c.lin = start_lin;
  for (int i = 0; i < 3; ++i) {
    c.t[i] = w.t()[i];
    c.dt[i] = w.dt()[i];
    c.stride[i] = stride_axis[i] * w.step()[i];
  }
  c.steps = w.steps();
  c.hit = hit ? 1u : 0u;
  return c;
}

// Calls visit(x, y, z) for every voxel of the chain from floor(a) to floor(b) inclusive, in
// order (steps() + 1 calls). a, b in voxel units. Returns the number of voxels visited.
template <typename Visit>
std::uint32_t TraverseSegment(double ax, double ay, double az, double bx, double by, double bz,
                              Visit&& visit) noexcept {
  SegmentWalker w;
  w.Init(ax, ay, az, bx, by, bz);
  std::int32_t v[3] = {w.start()[0], w.start()[1], w.start()[2]};
  visit(v[0], v[1], v[2]);
  const std::uint32_t n = w.steps();
  for (std::uint32_t i = 0; i < n; ++i) {
    const int dim = w.Advance();
    v[dim] += w.step()[dim];
    visit(v[0], v[1], v[2]);
  }
  return n + 1;
}

}  // namespace voxtrav::map
