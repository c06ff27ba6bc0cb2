// Exact voxel traversal of a segment on the integer grid (Amanatides & Woo 1987): the map's view
// of kernels/segment_walker.hpp, where SegmentWalker (grid convention, contract) is defined, plus
// TraverseSegment for callers that want every voxel.
//
// Allocation: none. Thread-safety: value types and pure functions.
#pragma once

#include <cstdint>

#include "voxtrav/kernels/segment_walker.hpp"

namespace voxtrav::map {

using kernels::SegmentWalker;
using kernels::ToWalkChain;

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
