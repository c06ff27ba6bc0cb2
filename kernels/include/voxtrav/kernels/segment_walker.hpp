// Segment preparation for the ray walk: the exact integer voxel traversal (Amanatides & Woo 1987)
// and the per-ray rules of the occupancy map's scan integration (range cut, no-return clearing).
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
//
// INLINE CODE FOR BASELINE UNITS ONLY: this header defines inline functions, so only units built
// without ISA flags may include it (the runtime, tests, kernels/src/ray_walk/walk_scalar.cpp);
// a variant built with -mavx2 that included it could have its copy picked by the linker for
// every caller (see src/sparse_conv/sparse_conv_ops.hpp).
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include "voxtrav/kernels/ray_walk.hpp"

namespace voxtrav::kernels {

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

// The per-ray rules of scan integration (the occupancy map's, kernels/ray_walk.hpp's PrepChains):
// turns `ray` into a segment a -> b in voxel units, or returns false if the ray is skipped (and
// counts it in stats->skipped). In order:
//  - skipped: a no-return beam when p.clear_range_m is not > 0, and any non-finite coordinate;
//  - a no-return beam: b at clear_range_m along the beam (counted in no_return_cleared), skipped
//    if its end equals its origin;
//  - a return within range_m of its origin: b = the return, *hit = true;
//  - a farther return: b at range_m along the ray (counted in cut);
//  - then skipped if a or b has a coordinate with |v| >= grid_limit (voxels).
// All arithmetic in double, in this order (the SIMD variants repeat it operation for operation).
inline bool PrepareSegment(const ScanRay& ray, const RayPrepParams& p, double a[3], double b[3],
                           bool* hit, RayPrepStats* stats) noexcept {
  *hit = false;
  const bool clears = p.clear_range_m > 0.0;
  if ((ray.no_return != 0 && !clears) || !std::isfinite(ray.ox) || !std::isfinite(ray.oy) ||
      !std::isfinite(ray.oz) || !std::isfinite(ray.ex) || !std::isfinite(ray.ey) ||
      !std::isfinite(ray.ez)) {
    ++stats->skipped;
    return false;
  }
  const double o[3] = {ray.ox, ray.oy, ray.oz};
  const double d[3] = {static_cast<double>(ray.ex) - o[0], static_cast<double>(ray.ey) - o[1],
                       static_cast<double>(ray.ez) - o[2]};
  const double dist2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
  double e[3];
  if (ray.no_return != 0) {
    if (!(dist2 > 0.0)) {
      ++stats->skipped;
      return false;
    }
    const double f = p.clear_range_m / std::sqrt(dist2);
    for (int i = 0; i < 3; ++i) e[i] = o[i] + d[i] * f;
    ++stats->no_return_cleared;
  } else if (dist2 <= p.range_m * p.range_m) {
    e[0] = ray.ex;
    e[1] = ray.ey;
    e[2] = ray.ez;
    *hit = true;
  } else {
    const double f = p.range_m / std::sqrt(dist2);
    for (int i = 0; i < 3; ++i) e[i] = o[i] + d[i] * f;
    ++stats->cut;
  }
  for (int i = 0; i < 3; ++i) {
    a[i] = o[i] * p.inv_res;
    b[i] = e[i] * p.inv_res;
  }
  for (int i = 0; i < 3; ++i) {
    if (!(std::fabs(a[i]) < p.grid_limit) || !(std::fabs(b[i]) < p.grid_limit)) {
      ++stats->skipped;
      return false;
    }
  }
  return true;
}

// Grows stats' box to the first and last voxel of `w`.
inline void GrowBox(const SegmentWalker& w, RayPrepStats* stats) noexcept {
  for (int i = 0; i < 3; ++i) {
    const std::int32_t lo = w.start()[i] < w.end()[i] ? w.start()[i] : w.end()[i];
    const std::int32_t hi = w.start()[i] < w.end()[i] ? w.end()[i] : w.start()[i];
    if (lo < stats->box_lo[i]) stats->box_lo[i] = lo;
    if (hi > stats->box_hi[i]) stats->box_hi[i] = hi;
  }
}

// Bit index of voxel v in the bitmap of `p` (see RayPrepParams).
inline std::int64_t BitIndex(const RayPrepParams& p, const std::int32_t* v) noexcept {
  return (static_cast<std::int64_t>(v[2] - p.lo[2]) * p.ny + (v[1] - p.lo[1])) * p.nx +
         (v[0] - p.lo[0]);
}

// The walk of `w` as the ray-walk kernels take it: `start_lin` is the bit index of w.start() in
// the caller's bitmap, stride_axis[i] the bit-index change of one voxel in +i.
inline WalkChain ToWalkChain(const SegmentWalker& w, std::int64_t start_lin,
                             const std::int64_t* stride_axis, bool hit) noexcept {
  WalkChain c;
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

}  // namespace voxtrav::kernels
